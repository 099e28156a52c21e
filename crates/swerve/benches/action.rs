//! Criterion benchmarks of the action code.

fn main() {}
