//! The integrators: how light is carried from the lights to the sensors.
//!
//! - `photon_pass` — pass 1, forward photon transport with plane-crossing
//!   tallies and the stored photons of the maps;
//! - `march` — pass 2, rays marched through the column, in-scatter from the
//!   photon map (point estimate per segment) or from `beams` (the beam
//!   radiance estimate along the whole ray) or from `inscatter` (a cache of
//!   the in-scattered light on a grid, for cameras above the water);
//! - `peak` — the truncated forward peak that camera marches follow by
//!   deflecting the ray;
//! - `path` — the reference backward path tracer that the photon map is
//!   measured against.
pub mod beams;
pub mod inscatter;
pub mod march;
pub mod path;
pub mod peak;
pub mod photon_pass;
