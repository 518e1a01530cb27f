//! Optical models: pure functions, no rendering.
pub mod sun;
pub mod water;
