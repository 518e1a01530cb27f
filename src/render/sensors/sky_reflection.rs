//! Surface-reflected radiance Lsr: the sky and the sun seen in the water
//! surface from a sensor above it — the part of the total upwelling radiance
//! Lt = Lw + Lsr that carries no information about the water.
//!
//! A flat surface is a Fresnel mirror: Lsr = R(θv)·L_sky(reflected view),
//! the sun's disk included when the reflected view meets it. On a rough
//! surface the sky is averaged over facets sampled as a camera ray from the
//! sensor samples them (same facet weights, so the estimate is unbiased),
//! and the sun's glint comes by next-event estimation through the Cox–Munk
//! facet density, as in the camera.

use crate::render::lights::Lights;
use crate::render::medium::Column;
use crate::render::rng::Rng;
use glam::DVec3;

/// Facet samples averaged on a rough surface.
pub const SAMPLES: u64 = 16_384;

/// Side of the square over which a resolved wave field is sampled, m.
const SPREAD_M: f64 = 200.0;

/// Lsr toward `view` (unit, from the water toward the sensor) at the
/// horizontal position `at`, per band, and its standard error (0 on a flat
/// surface, where it is exact).
pub fn surface_reflected(
    lights: &Lights,
    column: &Column,
    view: DVec3,
    at: [f64; 2],
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    let nb = column.n.len();
    let mut one = vec![0.0; nb];
    if column.surface.is_flat() {
        let mut out = vec![0.0; nb];
        for (b, o) in out.iter_mut().enumerate() {
            let c = column
                .surface
                .cross(at[0], at[1], -view, column.n[b], [0.5, 0.5]);
            if let Some(r) = c.reflected {
                one.iter_mut().for_each(|v| *v = 0.0);
                lights.add_radiance(r, c.weight * c.reflectance, &mut one);
                *o = one[b];
            }
        }
        return (out, vec![0.0; nb]);
    }
    let n_mean = column.n.iter().sum::<f64>() / nb.max(1) as f64;
    let (mut sum, mut sq) = (vec![0.0; nb], vec![0.0; nb]);
    for k in 0..SAMPLES {
        let mut rng = Rng::new(seed ^ 0x5_5EF1_EC7E, k);
        let x = at[0] + (rng.next_f64() - 0.5) * SPREAD_M;
        let y = at[1] + (rng.next_f64() - 0.5) * SPREAD_M;
        one.iter_mut().for_each(|v| *v = 0.0);
        let c = column.surface.cross(x, y, -view, n_mean, rng.next_2d());
        if let (Some(r), true) = (c.reflected, c.weight > 0.0) {
            lights.add_diffuse_radiance(r, c.weight * c.reflectance, &mut one);
        }
        if let Some(sun) = lights.disk() {
            let g = column.surface.glint(x, y, -view, sun.toward(), n_mean);
            let omega = sun.solid_angle();
            for b in 0..nb {
                one[b] += g * sun.radiance[b] * omega;
            }
        }
        for b in 0..nb {
            sum[b] += one[b];
            sq[b] += one[b] * one[b];
        }
    }
    (0..nb)
        .map(|b| crate::render::sensors::radiometer::mean_err(sum[b], sq[b], SAMPLES as f64))
        .unzip()
}
