//! The moon: a second disk on the sky.
//!
//! Why it is the sun's disk with another brightness: a uniform disk's
//! emission, radiance and refracted beam do not depend on what makes it
//! bright, so the moon is a [`Sun`] disk whose irradiance the compiler set
//! from its phase and distance (measured, or the labelled placeholder of
//! `optics::moon`). At night it is also the disk that next-event estimation
//! follows ([`super::Lights::disk`]); beside a risen sun its light, a
//! millionth of the sun's, comes by photons and the paths that meet it.

use super::sun::Sun;
use crate::scene::ir;

/// The moon above the horizon.
#[derive(Clone, Debug)]
pub struct Moon {
    /// Its disk (direction, size, radiance).
    pub disk: Sun,
    /// Phase angle, degrees (0 full, 180 new), for the report.
    pub phase_angle_deg: f64,
    /// Whether its irradiance is the placeholder reflection.
    pub placeholder: bool,
}

impl Moon {
    /// The scene's moon, when it is above the horizon.
    pub fn new(scene: &ir::Scene) -> Option<Moon> {
        let m = scene.moon().filter(|m| m.zenith_deg < 90.0)?;
        Some(Moon {
            disk: Sun::disk(m.zenith_deg, m.azimuth_deg, m.half_angle_deg, &m.irradiance),
            phase_angle_deg: m.phase_angle_deg,
            placeholder: m.placeholder,
        })
    }
}
