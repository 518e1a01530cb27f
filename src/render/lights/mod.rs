//! Lights as the integrators see them. Today: the sun's refracted beam for
//! next-event estimation below a flat surface, shared by the reference path
//! tracer and the camera march. The emitting side of every light (photons
//! for pass 1) is still `render::sources`; docs/architecture of the full
//! `Light` interface (emit, sample toward a point, radiance, power) is the
//! lights issue's work.
pub mod sun;
