//! Solid geometry the light meets besides the air/water surface: the sea
//! floor (flat or a bathymetry height field) and mesh objects.
//!
//! Everything here answers one question for pass 1, pass 2 and the
//! reference tracer alike: where does a ray first hit something solid, and
//! which way does that surface face? Coordinates are the scene's: x east,
//! y north, z up, z = 0 the mean water surface.

pub mod bathymetry;
pub mod bvh;
pub mod glb_writer;
pub mod mesh;

pub use mesh::{Mesh, MeshError, Placement};

use glam::DVec3;

/// Which solid a ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolidId {
    /// The sea floor.
    Bottom,
    /// Object `k` in the scene's object list.
    Object(u32),
}

/// The first intersection of a ray with a solid.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray direction, m.
    pub t: f64,
    /// Unit geometric normal, turned to face the side the ray came from.
    pub normal: DVec3,
    /// What was hit.
    pub solid: SolidId,
}

/// Turns `n` to face against `dir` (the side a ray along `dir` arrives from).
pub fn facing(n: DVec3, dir: DVec3) -> DVec3 {
    if n.dot(dir) > 0.0 { -n } else { n }
}
