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
//!
//! Lamps in the air are seen in the surface too. Unlike the sun's, their
//! reflection depends on where the surface is looked at, so it is averaged
//! over the radiometer's footprint (as Lw is): in a flat surface a lamp's
//! sphere is mirrored over the ellipse where the reflected view meets it,
//! so its share of the footprint is exact; on a rough surface each lamp's
//! glint comes by next-event estimation at points drawn over the footprint.

use crate::render::lights::Lights;
use crate::render::lights::lamp::Lamp;
use crate::render::medium::Column;
use crate::render::rng::Rng;
use glam::DVec3;

/// Facet samples averaged on a rough surface.
pub const SAMPLES: u64 = 16_384;

/// Side of the square over which a resolved wave field is sampled, m.
const SPREAD_M: f64 = 200.0;

/// Salt of the random stream that draws the points of a lamp's glint (its
/// own, so the sky's facets are those of a scene without lamps).
const LAMP_STREAM: u64 = 0x1A_3B_61_17;

/// Lsr toward `view` (unit, from the water toward the sensor) at the
/// horizontal position `at`, per band, and its standard error (0 on a flat
/// surface, where it is exact). Lamps in the air are averaged over the
/// footprint square of side `footprint` centred on `at`.
pub fn surface_reflected(
    lights: &Lights,
    column: &Column,
    view: DVec3,
    at: [f64; 2],
    footprint: f64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    let nb = column.n.len();
    let mut one = vec![0.0; nb];
    let lamps: Vec<&Lamp> = lights.lamps().filter(|l| !l.in_water()).collect();
    if column.surface.is_flat() {
        let mut out = vec![0.0; nb];
        for (b, o) in out.iter_mut().enumerate() {
            let c = column
                .surface
                .cross(at[0], at[1], -view, column.n[b], [0.5, 0.5]);
            if let Some(r) = c.reflected {
                one.iter_mut().for_each(|v| *v = 0.0);
                lights.add_radiance(r, c.weight * c.reflectance, &mut one);
                for l in &lamps {
                    add_mirrored_lamp(
                        l,
                        column,
                        r,
                        at,
                        footprint,
                        c.weight * c.reflectance,
                        &mut one,
                    );
                }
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
        if !lamps.is_empty() {
            let mut rng = Rng::new(seed ^ LAMP_STREAM, k);
            let hit = DVec3::new(
                at[0] + (rng.next_f64() - 0.5) * footprint,
                at[1] + (rng.next_f64() - 0.5) * footprint,
                0.0,
            );
            for l in &lamps {
                l.add_glint(column, hit, -view, n_mean, 1.0, &mut one);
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

/// Adds a lamp mirrored in flat water, averaged over the footprint: the
/// points whose reflected view `r` meets the sphere fill its shadow along
/// `r` on the surface, an ellipse of area πR²/r_z, each seeing the sphere's
/// radiance I/(πR²); so the footprint's mean is `weight` × I/(r_z w²) when
/// the ellipse's centre lies in it (an ellipse across the footprint's edge
/// counts whole or not at all), unless an object shades it.
fn add_mirrored_lamp(
    lamp: &Lamp,
    column: &Column,
    r: DVec3,
    at: [f64; 2],
    footprint: f64,
    weight: f64,
    out: &mut [f64],
) {
    if r.z <= 0.0 || footprint <= 0.0 {
        return;
    }
    let centre = lamp.position - r * (lamp.position.z / r.z);
    let half = 0.5 * footprint;
    if (centre.x - at[0]).abs() > half || (centre.y - at[1]).abs() > half {
        return;
    }
    let reach = (lamp.position - centre).length() - lamp.radius;
    if column.solids.object_hit(centre, r, reach).is_some() {
        return;
    }
    let w = weight * lamp.relative(-r) / (r.z * footprint * footprint);
    for (o, i) in out.iter_mut().zip(&lamp.intensity) {
        *o += w * i;
    }
}
