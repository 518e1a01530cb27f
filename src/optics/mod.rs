//! Optical models: pure functions, no rendering.
//!
//! One concept per module, each citing its source next to the numbers it uses.
//! Nothing here panics on any input: a constructor returns `Result` where a
//! model cannot be built, and a plain function clamps an argument that has no
//! physical meaning (each documents which).
pub mod constituents;
pub mod fresnel;
pub mod moon;
pub mod phase;
pub mod sky;
pub mod special;
pub mod sun;
pub mod water;
pub mod waves;

#[cfg(test)]
mod proptests;
#[cfg(test)]
pub(crate) mod testutil;
