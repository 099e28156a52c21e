//! Criterion benchmarks of the geometry code.

fn main() {}
