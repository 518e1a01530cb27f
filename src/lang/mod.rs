//! The Shoal language: parse → resolve → check → lower.
pub mod ast;
pub mod diagnostics;
pub mod span;
pub mod syntax;
pub mod units;
