//! The sky dome: quads of the dome for emission (each sends the flux of its
//! radiance integrated over its solid angle), and the model's radiance for
//! rays that look at the sky.
//!
//! The quads and the radiance come from the same model in `optics::sky`, so a
//! camera looking at the sky and the photons that came from it agree (a test
//! below integrates the radiance over each quad).

use crate::optics::sky::{SkyDome, SkyQuad};
use crate::scene::ir;
use glam::DVec3;

/// The scene's sky.
#[derive(Clone, Debug)]
pub struct Sky {
    pub model: ir::SkyModel,
    /// Zenith radiance L₀ per band, W m⁻² sr⁻¹ nm⁻¹.
    pub radiance: Vec<f64>,
    /// The dome's quads (empty when the dome cannot be built).
    pub quads: Vec<SkyQuad>,
    /// Direction toward the sun for the CIE distribution, clamped to the
    /// horizon (as the dome is), so radiance and quads agree.
    cie_sun: Option<DVec3>,
}

impl Sky {
    /// The scene's sky, if it has one.
    pub fn new(scene: &ir::Scene) -> Option<Sky> {
        let sky = scene.sky()?;
        let (sz, sa) = scene
            .sun()
            .map_or((0.0, 0.0), |s| (s.zenith_deg, s.azimuth_deg));
        // The compiler bounds the quad count and the sun is clamped to the
        // horizon, so the dome cannot fail for a compiled scene; a failure
        // would mean no sky photons, never a different sky.
        let quads = SkyDome::new(
            &sky.model,
            sky.quads[0] as usize,
            sky.quads[1] as usize,
            sz.min(90.0),
            sa,
        )
        .map(|d| d.quads)
        .unwrap_or_default();
        let cie_sun = scene
            .sun()
            .map(|s| -super::travel_direction(s.zenith_deg.min(90.0), s.azimuth_deg));
        Some(Sky {
            model: sky.model.clone(),
            radiance: sky.radiance.clone(),
            quads,
            cie_sun,
        })
    }

    /// Flux of quad `q` through a horizontal unit area per band, W m⁻² nm⁻¹.
    pub fn quad_irradiance(&self, q: usize) -> Vec<f64> {
        let f = self.quads[q].irradiance_factor;
        self.radiance.iter().map(|l| l * f).collect()
    }

    /// Horizontal irradiance of the whole dome per band, W m⁻² nm⁻¹.
    pub fn horizontal_irradiance(&self) -> Vec<f64> {
        let mut e = vec![0.0; self.radiance.len()];
        for q in 0..self.quads.len() {
            for (e, f) in e.iter_mut().zip(self.quad_irradiance(q)) {
                *e += f;
            }
        }
        e
    }

    /// A direction of travel for a photon from quad `q` (uniform in solid
    /// angle over the quad; the photon travels opposite to the sky direction).
    pub fn sample_emission(&self, q: usize, u: [f64; 2]) -> DVec3 {
        -self.quads[q].sample_direction(u[0], u[1])
    }

    /// Radiance relative to L₀ looking along `dir` (dir.z > 0).
    pub fn relative(&self, dir: DVec3) -> f64 {
        let mu = dir.z;
        match &self.model {
            ir::SkyModel::Uniform => 1.0,
            ir::SkyModel::Cardioidal => (1.0 + 2.0 * mu) / 3.0,
            ir::SkyModel::CieClear => match &self.cie_sun {
                Some(toward) => crate::optics::sky::cie_clear_relative(
                    mu.clamp(-1.0, 1.0).acos(),
                    dir.dot(*toward).clamp(-1.0, 1.0).acos(),
                    toward.z.clamp(-1.0, 1.0).acos(),
                ),
                None => 1.0,
            },
            ir::SkyModel::Tabulated {
                zenith_deg,
                relative,
            } => crate::optics::sky::tabulated_relative(
                zenith_deg,
                relative,
                mu.clamp(-1.0, 1.0).acos().to_degrees(),
            ),
        }
    }

    /// Adds `weight ×` the sky's radiance looking along `dir` to `out`
    /// (nothing below the horizon).
    pub fn add_radiance(&self, dir: DVec3, weight: f64, out: &mut [f64]) {
        if dir.z <= 0.0 {
            return;
        }
        let f = self.relative(dir);
        for (o, l) in out.iter_mut().zip(&self.radiance) {
            *o += weight * f * l;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The radiance a camera sees and the flux the dome's photons carry are
    /// one model: ∫ L(dir)/L₀ · μ dΩ over each quad, by a fine midpoint rule
    /// on the camera's radiance, equals the quad's irradiance factor (which
    /// the dome integrates on its own, in its own azimuth convention). A sky
    /// turned the wrong way, or a CIE sun on the wrong side, fails.
    #[test]
    fn camera_radiance_integrates_to_the_dome_quads() {
        let (zs, az) = (40.0, 120.0);
        let models = [
            ir::SkyModel::Uniform,
            ir::SkyModel::Cardioidal,
            ir::SkyModel::CieClear,
            ir::SkyModel::Tabulated {
                zenith_deg: vec![0.0, 45.0, 90.0],
                relative: vec![1.0, 1.5, 3.0],
            },
        ];
        for model in models {
            let dome = SkyDome::new(&model, 6, 8, zs, az).unwrap();
            let sky = Sky {
                model: model.clone(),
                radiance: vec![1.0],
                quads: dome.quads.clone(),
                cie_sun: Some(-super::super::travel_direction(zs, az)),
            };
            let n = 160;
            for q in &dome.quads {
                let mut e = 0.0;
                let (dmu, dphi) = (
                    (q.mu_hi - q.mu_lo) / n as f64,
                    (q.phi_hi - q.phi_lo) / n as f64,
                );
                for i in 0..n {
                    let mu = q.mu_lo + (i as f64 + 0.5) * dmu;
                    let s = (1.0 - mu * mu).sqrt();
                    for j in 0..n {
                        let phi = q.phi_lo + (j as f64 + 0.5) * dphi;
                        let d = DVec3::new(s * phi.cos(), s * phi.sin(), mu);
                        e += sky.relative(d) * mu * dmu * dphi;
                    }
                }
                let rel = (e - q.irradiance_factor).abs() / q.irradiance_factor.max(1e-12);
                assert!(
                    rel < 2e-3,
                    "{model:?} quad {}/{}: camera {e}, dome {}",
                    q.ring,
                    q.sector,
                    q.irradiance_factor
                );
            }
        }
    }
}
