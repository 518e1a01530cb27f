//! Depth importance for pass 1: splitting and Russian roulette at depth
//! planes, to keep the photon population at depth.
//!
//! An analog photon reaches optical depth τ with probability ~e^(−Kτ), so
//! radiometer values 10 optical depths down come from a handful of photons
//! however long the run (docs/accuracy.md, "Deep values"). Each band gets a
//! target weight t(z) that falls with depth as the light does, and planes
//! where t halves. A photon crossing one going down goes on as two of half
//! the weight; one crossing going up goes on at twice the weight with
//! probability ½. The expected weight is unchanged, so every estimator stays
//! unbiased; what changes is that as many photons reach 20 m as 2 m, each
//! carrying less.
//!
//! Why planes and not weight windows at collisions: the deep light is
//! carried by long flights, and a photon's weight ratio after a free path s
//! straight down is e^(Ks). Where K is near the extinction (absorbing
//! water), E[e^(Ks)] diverges, so splitting at the next collision makes
//! families of 10⁴ copies from one photon and an error that grows with
//! depth (measured: 15 % at 20 m where the planes give 1 %). At a plane the
//! split is always in two, and each copy's next free path is its own.
//!
//! t(z) is the mean flux per photon shot, Ed + Eu, read off a short unsplit
//! pilot on a fine depth grid, and extrapolated below where the pilot has
//! photons with its deepest slope (scaled by the local absorption in layered
//! water, never below it: net flux falls at least as fast as e^(−a z)).
//! A poor t costs time, never bias; a copy cap per photon bounds the cost
//! where the extrapolation overshoots.

use crate::render::integrators::photon_pass::PassOne;
use crate::render::medium::Column;
use std::f64::consts::LN_2;

/// Most copies one shot photon may make in all (then it only goes on).
pub const MAX_COPIES: u32 = 1 << 16;
/// Depth planes of the importance pilot.
pub const GRID_PLANES: usize = 64;
/// The lowest target weight: light below 1e-12 of the incident is beyond
/// any radiometer, so the planes stop following it down.
pub const DEEPEST: f64 = 1e-12;
/// A pilot value this precise (relative standard error) sets the target.
const RELIABLE: f64 = 0.1;
/// Planes the extrapolated slope is measured over (fewer where the pilot
/// reaches fewer): adjacent planes' difference would carry their noise.
const SLOPE_SPAN: usize = 8;
/// Splitting is worth its cost once the asked-for light falls below this
/// fraction of the incident.
pub const WORTH_SPLITTING: f64 = 0.125;

/// Per band, the target weight as a function of depth.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImportance {
    /// Knot depths, m, increasing from 0.
    depths: Vec<f64>,
    /// [band][knot]: ln of the target weight (0 at the surface).
    ln_target: Vec<Vec<f64>>,
    /// [band]: the depths where the target weight halves, increasing.
    planes: Vec<Vec<f64>>,
}

impl DepthImportance {
    /// The depth grid an importance pilot tallies: [`GRID_PLANES`] planes
    /// from 0 to `deepest` m.
    pub fn grid(deepest: f64) -> Vec<f64> {
        let n = GRID_PLANES - 1;
        (0..=n).map(|i| deepest * i as f64 / n as f64).collect()
    }

    /// The importance from a pilot over [`Self::grid`]: `pilot`'s Ed + Eu
    /// per photon shot at each plane, in each band.
    pub fn from_pilot(pilot: &PassOne, depths: &[f64], column: &Column) -> DepthImportance {
        let n = pilot.budget.shot.max(1) as f64;
        let t = &pilot.tally;
        let nb = column.n.len();
        let ln_target = (0..nb)
            .map(|b| {
                let flux: Vec<Option<f64>> = (0..depths.len())
                    .map(|p| {
                        let s = t.sum[0][p][b] + t.sum[1][p][b];
                        let s2 = t.sum_sq[0][p][b] + t.sum_sq[1][p][b];
                        let (mean, se) = crate::render::sensors::radiometer::mean_err(s, s2, n);
                        (mean > 0.0 && se < RELIABLE * mean).then_some(mean)
                    })
                    .collect();
                let absorption = |z: f64| {
                    let s = &column.slabs[column.slab_index(z, true)];
                    s.c[b] * (1.0 - s.albedo[b])
                };
                profile(depths, &flux, absorption)
            })
            .collect();
        DepthImportance::new(depths.to_vec(), ln_target)
    }

    fn new(depths: Vec<f64>, ln_target: Vec<Vec<f64>>) -> DepthImportance {
        let planes = ln_target
            .iter()
            .map(|k| halving_depths(&depths, k))
            .collect();
        DepthImportance {
            depths,
            ln_target,
            planes,
        }
    }

    /// The smallest target weight over the bands at the deepest knot: how
    /// far the window follows the light down.
    pub fn deepest_target(&self) -> f64 {
        self.ln_target
            .iter()
            .filter_map(|k| k.last())
            .fold(0.0f64, |a, &b| a.min(b))
            .exp()
    }

    /// Splitting planes, summed over the bands.
    pub fn plane_count(&self) -> usize {
        self.planes.iter().map(Vec::len).sum()
    }

    /// Whether splitting pays here: some band's light falls below
    /// [`WORTH_SPLITTING`] of the incident within the grid.
    pub fn worth_it(&self) -> bool {
        self.deepest_target() < WORTH_SPLITTING
    }

    /// The target weight in `band` at `depth` (log-linear between knots,
    /// constant beyond the ends).
    pub fn target(&self, band: usize, depth: f64) -> f64 {
        let k = &self.ln_target[band];
        let d = &self.depths;
        let i = d.partition_point(|x| *x <= depth);
        if i == 0 {
            return k[0].exp();
        }
        if i >= d.len() {
            return k[d.len() - 1].exp();
        }
        let f = (depth - d[i - 1]) / (d[i] - d[i - 1]);
        (k[i - 1] + f * (k[i] - k[i - 1])).exp()
    }

    /// The next importance plane from `depth` (strictly) going down or up
    /// in `band`.
    pub fn next_plane(&self, band: usize, depth: f64, down: bool) -> Option<f64> {
        let p = &self.planes[band];
        if down {
            p.get(p.partition_point(|z| *z <= depth)).copied()
        } else {
            p[..p.partition_point(|z| *z < depth)].last().copied()
        }
    }
}

/// Where ln `target` (piecewise linear over `depths`) falls through
/// −k·ln 2, k = 1, 2, …: the depths at which the target weight halves.
fn halving_depths(depths: &[f64], ln_target: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut k = 1.0;
    for i in 1..depths.len() {
        let (a, b) = (ln_target[i - 1], ln_target[i]);
        while b <= -k * LN_2 {
            let level = -k * LN_2;
            let f = if a > b { (a - level) / (a - b) } else { 0.0 };
            out.push(depths[i - 1] + f.clamp(0.0, 1.0) * (depths[i] - depths[i - 1]));
            k += 1.0;
        }
    }
    out.dedup();
    out
}

/// ln of the target weight at each of `depths` from the reliable pilot
/// fluxes (None where the pilot is too thin): the measured ln flux down to
/// the first plane that is not reliable, never rising with depth; below, the
/// slope over the last [`SLOPE_SPAN`] measured planes continues, scaled by
/// the local absorption and at least as steep as it; floored at ln [`DEEPEST`].
fn profile(depths: &[f64], flux: &[Option<f64>], absorption: impl Fn(f64) -> f64) -> Vec<f64> {
    let floor = DEEPEST.ln();
    let mut out: Vec<f64> = Vec::with_capacity(depths.len());
    for f in flux.iter().map_while(|f| *f) {
        let prev = out.last().copied().unwrap_or(0.0);
        out.push(f.ln().min(prev));
    }
    if out.is_empty() {
        out.push(0.0);
    }
    let last = out.len() - 1;
    let first = last.saturating_sub(SLOPE_SPAN);
    let (slope, a_ref) = if last > first && depths[last] > depths[first] {
        (
            (out[last] - out[first]) / (depths[last] - depths[first]),
            absorption((depths[first] + depths[last]) / 2.0),
        )
    } else {
        (0.0, 0.0)
    };
    for p in out.len()..depths.len() {
        let dz = depths[p] - depths[p - 1];
        let a = absorption(depths[p] - dz / 2.0);
        let s = if a_ref > 0.0 {
            slope * a / a_ref
        } else {
            slope
        };
        out.push(out[p - 1] + s.min(-a) * dz);
    }
    out.iter().map(|v| v.max(floor)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planes_sit_where_the_target_halves() {
        let ln10 = 10f64.ln();
        let i = DepthImportance::new(vec![0.0, 10.0], vec![vec![0.0, -ln10]]);
        assert!((i.target(0, 10.0) - 0.1).abs() < 1e-12);
        assert!((i.target(0, 5.0) - 0.1f64.sqrt()).abs() < 1e-12);
        assert_eq!(i.target(0, 50.0), i.target(0, 10.0));
        // 0.1 = 2^−3.32: three halvings, at 10·k·ln 2/ln 10 m.
        assert_eq!(i.planes[0].len(), 3);
        for (k, z) in i.planes[0].iter().enumerate() {
            let want = 10.0 * (k + 1) as f64 * LN_2 / ln10;
            assert!((z - want).abs() < 1e-9, "{z} vs {want}");
            assert!((i.target(0, *z) - 0.5f64.powi(k as i32 + 1)).abs() < 1e-12);
        }
        let z1 = i.planes[0][0];
        assert_eq!(i.next_plane(0, 0.0, true), Some(z1));
        // Strictly: a photon on a plane goes on to the next one.
        assert_eq!(i.next_plane(0, z1, true), Some(i.planes[0][1]));
        assert_eq!(i.next_plane(0, z1, false), None);
        assert_eq!(i.next_plane(0, 9.9, true), None);
        assert_eq!(i.next_plane(0, 9.9, false), Some(i.planes[0][2]));
        // A flat stretch makes no plane; a steep one several.
        let i = DepthImportance::new(
            vec![0.0, 1.0, 2.0, 3.0],
            vec![vec![0.0, 0.0, -3.0 * LN_2, -3.0 * LN_2]],
        );
        assert_eq!(i.planes[0].len(), 3);
        assert!(i.planes[0].iter().all(|z| (1.0..=2.0).contains(z)));
    }

    #[test]
    fn the_profile_follows_the_pilot_then_its_slope_and_never_the_absorption_less() {
        let d: Vec<f64> = (0..6).map(|i| i as f64).collect();
        let e = |z: f64| (-0.5 * z).exp();
        // Reliable to 2 m: the 1→2 m slope (−0.5 /m) goes on below.
        let flux = [Some(1.0), Some(e(1.0)), Some(e(2.0)), None, None, None];
        let p = profile(&d, &flux, |_| 0.1);
        for (z, v) in d.iter().zip(&p) {
            assert!((v - -0.5 * z).abs() < 1e-12, "{z}: {v}");
        }
        // In water that absorbs more than the slope says, absorption rules.
        let p = profile(&d, &flux, |_| 0.8);
        assert!((p[5] - (-1.0 - 0.8 * 3.0)).abs() < 1e-12, "{}", p[5]);
        // Nothing reliable below the surface: absorption alone.
        let flux = [Some(1.0), None, None, None, None, None];
        let p = profile(&d, &flux, |_| 0.3);
        assert!((p[5] + 1.5).abs() < 1e-12);
        // A noisy rise is flattened; the floor holds.
        let flux = [Some(1.0), Some(1.2), None, None, None, None];
        let p = profile(&d, &flux, |_| 30.0);
        assert_eq!(p[1], 0.0);
        assert_eq!(p[5], DEEPEST.ln());
    }
}
