//! Benchmarks a user runs from the command line: `shoal bench accuracy`
//! (what accuracy costs in time) and `shoal bench --skip` (what the effects
//! plan saves); throughput figures are `shoal bench`'s default ([`perf`]);
//! the front end has `cargo bench --bench compile`.
pub mod accuracy;
pub mod perf;
pub mod skip;

pub use skip::*;
