//! The Shoal language: parse → resolve/evaluate (with dimensions) → lower to the scene graph.
pub mod ast;
pub mod band_mean;
pub mod builtins;
pub mod diagnostics;
pub mod eval;
pub mod excerpt;
pub mod format;
pub mod lower;
pub mod query;
pub mod span;
pub mod stdlib;
pub mod syntax;
pub mod tokens;
pub mod units;
pub mod value;
