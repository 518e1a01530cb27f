//! Writing results: atomic files, radiometer JSON/CSV, the run report.
pub mod atomic;
pub mod report;
