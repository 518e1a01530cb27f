//! The scene graph (IR) and the effects plan.
pub mod asc;
pub mod ir;
pub mod plan;
