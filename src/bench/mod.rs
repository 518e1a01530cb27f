//! Benchmarks a user runs from the command line (`shoal bench …`): what
//! accuracy costs in time. (Throughput figures are in `main.rs`'s
//! `bench` default; the front end has `cargo bench --bench compile`.)
pub mod accuracy;
