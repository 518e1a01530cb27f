//! The sensors: what each kind reads from the light field and the
//! integrators. Cameras march rays per pixel; radiometers assemble their
//! profiles from the pass-1 tallies, the march (`Lu_march`), the
//! surface-reflected sky (`Lsr`) and the water-leaving estimate.
pub mod camera;
pub mod products;
pub mod radiometer;
pub mod response;
pub mod sky_reflection;
