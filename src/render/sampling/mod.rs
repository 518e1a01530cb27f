//! Sampling: unit-square sample generation and the area-preserving
//! projections that turn those samples into points and directions.
//!
//! Split one concept per file (after pbrt-v4): the hybrid stratified +
//! Latin-hypercube generator ([`hybrid`]), its yardstick ([`discrepancy`]),
//! the projections ([`sphere_section`], [`disk`], [`triangle`],
//! [`hemisphere`]), the frame they rotate with ([`frame`]) and discrete
//! importance sampling ([`alias`]). Every projection takes a `[f64; 2]` in
//! [0,1)² and is area preserving, so the uniformity of the hybrid samples
//! carries over to the sky, the sun disk and the geometry.

pub mod alias;
pub mod discrepancy;
pub mod disk;
pub mod frame;
pub mod hemisphere;
pub mod hybrid;
pub mod sphere_section;
pub mod triangle;

pub use alias::{AliasError, AliasTable};
pub use discrepancy::star_discrepancy_2d;
pub use disk::{cone_solid_angle, sample_cone, sample_disk};
pub use frame::{local_to_world, orthonormal_basis};
pub use hemisphere::{cosine_hemisphere_pdf, sample_cosine_hemisphere};
pub use hybrid::{SamplerDiscrepancy, compare_samplers, hybrid_2d, hybrid_grid, jittered_2d};
pub use sphere_section::{SphereSection, SphereSectionError};
pub use triangle::{sample_triangle, triangle_area, triangle_barycentric};
