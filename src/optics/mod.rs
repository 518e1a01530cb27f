//! Optical models: pure functions, no rendering.
//!
//! One concept per module, each citing its source next to the numbers it uses.
pub mod constituents;
pub mod fresnel;
pub mod phase;
pub mod special;
pub mod sun;
#[cfg(test)]
pub(crate) mod testutil;
pub mod water;
pub mod waves;
