//! Optical models: pure functions, no rendering.
pub mod constituents;
pub mod fresnel;
pub mod phase;
pub mod special;
pub mod sun;
#[cfg(test)]
pub(crate) mod testutil;
pub mod water;
