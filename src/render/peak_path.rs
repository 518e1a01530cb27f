//! The forward peak on the way up to a water-leaving view, followed as real
//! scattering instead of delta-M.
//!
//! Why: the water-leaving estimate caps β̃ inside a cone (a photon moving
//! almost along the view would otherwise carry HG(0.9)'s 15 sr⁻¹ peak, or
//! Petzold's 10¹⁰) and delta-M drops the capped-off peak f·b from the
//! extinction, as if light scattered into the view by the peak equalled
//! light scattered out of it. That holds only where the radiance is the same
//! across the cone; the upwelling field brightens away from the nadir, so on
//! the validation slab the estimate read 1 % low (docs/accuracy.md).
//!
//! The exact transport along the view line, going down from the surface,
//! is dL/ds = −c L + S_cap + b ∫ (β̃ − cap)⁺ L dΩ. Drawing the peak's events
//! at their own rate σ = f b and its direction from (β̃ − cap)⁺/f makes the
//! expectation exact with weight 1 at every event and e^{−(c − σ)s} between
//! them: the view line becomes a random path of straight legs, each
//! deflected by the peak. An event at depth z then connects, with the capped
//! β̃, to the leg of the path at z (in a horizontally averaged field the
//! path's position does not matter, only its direction and its optical
//! depth there). One path per photon and view, drawn from a stream of its
//! own as deep as its events need, keeps photons independent and pass 1's
//! random numbers unchanged.

use crate::render::integrators::march::Truncation;
use crate::render::integrators::peak::sample_band_peak;
use crate::render::medium::Column;
use crate::render::rng::Rng;
use glam::{DVec2, DVec3};

/// A deflection that would turn a leg this close to horizontal (cosine of
/// its zenith angle) or further is not taken: the path goes on straight,
/// which is delta-M for that sliver of the peak. Following it would need
/// legs that climb back to the surface and reflect there; the sliver is
/// 0.01 % of the corners on the validation slab at 30° for a nadir view,
/// 0.2 % for a 50° view (docs/accuracy.md).
const MIN_MU: f64 = 0.05;

/// Corners a path may have; past them it goes on straight (far more than
/// the optical depth of any column that lets light back out).
const MAX_LEGS: usize = 512;

/// One slab's forward peak, as the walk draws it.
#[derive(Clone, Debug)]
struct SlabPeak {
    /// Each phase component's probability inside the cone.
    component_cone: Vec<f64>,
}

/// What drawing the peak paths of a column needs, prepared once.
#[derive(Clone, Debug)]
pub struct PeakWalk {
    trunc: Vec<Truncation>,
    slabs: Vec<SlabPeak>,
}

impl PeakWalk {
    /// The walk of `column`, whose slabs are truncated as `trunc`.
    pub fn new(column: &Column, trunc: &[Truncation]) -> PeakWalk {
        let slabs = column
            .slabs
            .iter()
            .zip(trunc)
            .map(|(s, t)| SlabPeak {
                component_cone: s
                    .phase
                    .components()
                    .iter()
                    .map(|c| c.cdf_t(1.0 - t.cos_theta))
                    .collect(),
            })
            .collect();
        PeakWalk {
            trunc: trunc.to_vec(),
            slabs,
        }
    }

    /// The slabs' truncation.
    pub fn trunc(&self) -> &[Truncation] {
        &self.trunc
    }
}

/// A corner of a path: where a leg starts going down.
#[derive(Clone, Copy, Debug)]
struct Vertex {
    depth: f64,
    /// Vertical truncated optical depth from the surface to here.
    tau_vertical: f64,
    /// Truncated optical depth along the path from the surface to here.
    tau_path: f64,
    /// Direction the light travels on this leg (up, toward the view).
    up: DVec3,
    /// Horizontal displacement from here to where the path meets the surface.
    to_exit: DVec2,
}

/// Where a path is at one depth.
#[derive(Clone, Copy, Debug)]
pub struct Leg {
    /// Direction the light travels there toward the view.
    pub up: DVec3,
    /// Truncated optical depth along the path up to the surface.
    pub tau: f64,
    /// Horizontal displacement to where the light leaves the surface.
    pub to_exit: DVec2,
}

/// One view's path for the photon under way.
#[derive(Clone, Debug, Default)]
pub struct Path {
    vertices: Vec<Vertex>,
    /// No more legs are needed: the last goes on to the column's end.
    complete: bool,
}

impl Path {
    /// Starts a path at the surface along `up` (the view refracted into the
    /// water); `follow`: false makes it one straight leg (delta-M).
    pub fn start(&mut self, up: DVec3, follow: bool) {
        self.vertices.clear();
        self.vertices.push(Vertex {
            depth: 0.0,
            tau_vertical: 0.0,
            tau_path: 0.0,
            up,
            to_exit: DVec2::ZERO,
        });
        self.complete = !follow;
    }

    /// The leg at `depth` (whose vertical truncated optical depth is `tau`)
    /// in `band`, drawing further legs from `rng` as needed.
    pub fn leg_at(
        &mut self,
        column: &Column,
        walk: &PeakWalk,
        depth: f64,
        tau: f64,
        band: usize,
        rng: &mut Rng,
    ) -> Leg {
        while !self.complete && self.vertices.last().is_some_and(|v| v.depth <= depth) {
            self.extend(column, walk, band, rng);
        }
        let i = self.vertices.partition_point(|v| v.depth <= depth);
        let v = self.vertices[i.saturating_sub(1)];
        let rise = depth - v.depth;
        Leg {
            up: v.up,
            tau: v.tau_path + (tau - v.tau_vertical).max(0.0) / v.up.z,
            to_exit: v.to_exit + DVec2::new(v.up.x, v.up.y) * (rise / v.up.z),
        }
    }

    /// Draws the next corner: an exponential free path at the peak's rate
    /// f·b along the last leg (down), then a direction from the peak.
    fn extend(&mut self, column: &Column, walk: &PeakWalk, band: usize, rng: &mut Rng) {
        let Some(&last) = self.vertices.last() else {
            self.complete = true;
            return;
        };
        let mu = last.up.z;
        let mut need = -(1.0 - rng.next_f64()).ln();
        let mut depth = last.depth;
        let mut s = column.slab_index(depth, true);
        let found = loop {
            let Some(slab) = column.slabs.get(s) else {
                break None;
            };
            let f = walk.trunc[s].fraction.get(band).copied().unwrap_or(0.0);
            let sigma = f * slab.albedo[band] * slab.c[band];
            let room = slab.bottom - depth.max(slab.top);
            let reach = if sigma > 0.0 {
                need * mu / sigma
            } else {
                f64::INFINITY
            };
            if reach < room {
                break Some((s, depth.max(slab.top) + reach));
            }
            if !room.is_finite() {
                break None;
            }
            need -= sigma * room / mu;
            depth = slab.bottom;
            s += 1;
        };
        let Some((s, depth)) = found else {
            self.complete = true;
            return;
        };
        let slab = &column.slabs[s];
        let up = sample_band_peak(
            &slab.phase,
            &walk.trunc[s],
            &walk.slabs[s].component_cone,
            band,
            last.up,
            rng,
        )
        .filter(|u| u.z >= MIN_MU)
        .unwrap_or(last.up);
        let tau_vertical = truncated_optical_depth(column, &walk.trunc, depth, band);
        let rise = depth - last.depth;
        self.vertices.push(Vertex {
            depth,
            tau_vertical,
            tau_path: last.tau_path + (tau_vertical - last.tau_vertical).max(0.0) / mu,
            up,
            to_exit: last.to_exit + DVec2::new(last.up.x, last.up.y) * (rise / mu),
        });
        if self.vertices.len() >= MAX_LEGS {
            self.complete = true;
        }
    }
}

/// Optical depth from the surface to `depth` with the truncated extinction
/// c (1 − f ω₀) of each slab.
pub fn truncated_optical_depth(col: &Column, trunc: &[Truncation], depth: f64, band: usize) -> f64 {
    col.slabs
        .iter()
        .zip(trunc)
        .take_while(|(s, _)| s.top < depth)
        .map(|(s, t)| {
            let f = t.fraction.get(band).copied().unwrap_or(0.0);
            s.c[band] * (1.0 - f * s.albedo[band]) * (s.bottom.min(depth) - s.top)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::compile_for_test as scene;

    fn column(phase: &str) -> (Column, Vec<Truncation>) {
        let s = scene(&format!(
            "import std.water\nbands [550 nm]\n\
             sun {{ zenith = 30 deg irradiance = 1 W/m^2/nm }}\n\
             medium m {{ base = water.slab(a = 0.1 /m, b = 0.8 /m, phase = {phase}) }}\n\
             bottom {{ depth = 20 m reflectance = 0 }}\n\
             sensor p = radiometer {{ depths = [0 m] }}\n"
        ));
        let column = Column::new(&s).unwrap();
        let trunc = column
            .slabs
            .iter()
            .map(|sl| Truncation::new(&sl.phase, 30f64.to_radians()))
            .collect();
        (column, trunc)
    }

    /// The path's first corner is where the peak first scatters: depths
    /// exponential with mean μ/σ, σ = f·b (f the truncated fraction). A
    /// wrong rate, or free paths measured vertically instead of along the
    /// slanted leg, moves the mean by far more than 4 standard errors.
    #[test]
    fn corners_come_at_the_peaks_rate_along_the_leg() {
        let (col, trunc) = column("hg(0.9)");
        let walk = PeakWalk::new(&col, &trunc);
        let f = trunc[0].fraction[0];
        let sigma = f * col.slabs[0].albedo[0] * col.slabs[0].c[0];
        assert!(f > 0.3, "HG(0.9) has a peak inside 30°: f = {f}");
        let up = DVec3::new(0.6, 0.0, 0.8);
        let mut rng = Rng::new(3, 0);
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let mut p = Path::default();
            p.start(up, true);
            p.extend(&col, &walk, 0, &mut rng);
            let d = p.vertices[1].depth;
            sum += d;
            sq += d * d;
        }
        let mean = sum / n as f64;
        let se = ((sq / n as f64 - mean * mean) / n as f64).sqrt();
        let want = up.z / sigma;
        assert!(
            (mean - want).abs() < 4.0 * se,
            "first corner at {mean} ± {se} m, expected {want}"
        );
    }

    /// Where nothing is capped off (an isotropic phase function: f = 0) the
    /// path is the straight view line, and a leg's optical depth is the
    /// vertical one over μ, as delta-M's; with the peak followed, legs
    /// below a corner take their own direction and keep adding up the
    /// optical depth along the path.
    #[test]
    fn legs_carry_direction_and_optical_depth_along_the_path() {
        let (col, trunc) = column("isotropic");
        let walk = PeakWalk::new(&col, &trunc);
        let up = DVec3::new(0.0, 0.6, 0.8);
        let mut rng = Rng::new(5, 0);
        let mut p = Path::default();
        p.start(up, true);
        let leg = p.leg_at(&col, &walk, 7.0, 0.9, 0, &mut rng);
        assert_eq!(p.vertices.len(), 1, "no corners without a peak");
        assert_eq!(leg.up, up);
        assert!((leg.tau - 0.9 / 0.8).abs() < 1e-12);
        assert!((leg.to_exit.y - 7.0 * 0.6 / 0.8).abs() < 1e-12);

        let (col, trunc) = column("hg(0.95)");
        let walk = PeakWalk::new(&col, &trunc);
        let mut p = Path::default();
        p.start(DVec3::Z, true);
        let depth = 12.0;
        let tau = truncated_optical_depth(&col, &trunc, depth, 0);
        let leg = p.leg_at(&col, &walk, depth, tau, 0, &mut rng);
        assert!(p.vertices.len() > 2, "HG(0.95) scatters often in 12 m");
        // Re-add the optical depth leg by leg.
        let mut want = 0.0;
        let mut prev = p.vertices[0];
        for v in p.vertices.iter().skip(1).filter(|v| v.depth <= depth) {
            want += (v.tau_vertical - prev.tau_vertical) / prev.up.z;
            prev = *v;
        }
        want += (tau - prev.tau_vertical) / prev.up.z;
        assert!(
            (leg.tau - want).abs() < 1e-9 * want,
            "{} vs {want}",
            leg.tau
        );
        assert_eq!(leg.up, prev.up);
        assert!(leg.up.z >= MIN_MU && leg.up.z < 1.0);
    }
}
