//! Criterion benchmarks of the perception code.

fn main() {}
