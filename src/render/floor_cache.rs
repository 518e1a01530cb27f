//! The sea floor's diffuse irradiance from a cache: a profile in depth
//! times a ratio that varies slowly across the water.
//!
//! Why: a camera ray that ends on the floor reads E(x, λ) at one point. The
//! k-nearest estimate ([`crate::render::floor_light`]) holds what its search
//! radius can reach; over a harbour (≈ 20 floor photons per m², a radius
//! ceiling of 1.6 m) that is some 150 photons, 8 % noise in the shallows'
//! brightest light. Widening the disc trades that noise for bias, since the
//! diffuse light falls steeply with depth and the floor shelves.
//!
//! So the light is split into what depends on depth alone and what does
//! not: E(x) = Ē(z(x)) · R(x). The profile Ē(z), per band, is every floor
//! photon's flux in a depth bin over the floor's area in that bin (sampled
//! from the bathymetry), so it pools thousands of photons per band. The
//! ratio R is a Nadaraya–Watson estimate on a periodic grid
//! ([`crate::render::periodic_grid`]): each photon deposits Φ / Ē_total(z)
//! of its own depth, the floor's area is deposited under the same kernel,
//! and R = their ratio. If the profile were off by a factor f(z) at some
//! depth, R would average f over the kernel and put it back; what R smooths
//! away is only the horizontal variation at scales finer than the kernel —
//! the soft edge of an object's diffuse shade, a turbid patch. The kernel
//! holds `k` photons, so R's noise is about 1/√k.
//!
//! Lamps light the floor in pools a few metres wide, which R would smear:
//! scenes with lamps keep the k-nearest estimate (see
//! [`crate::render::light_field`]). Objects' faces keep it too.

use crate::render::periodic_grid::{PeriodicGrid, blur};
use crate::render::photon::StoredPhoton;
use glam::DVec3;
use rayon::prelude::*;

/// Depth bins of the profile, m, where the floor's depths span less than
/// [`MAX_BINS`] of them.
const BIN_M: f64 = 0.25;
/// Depth bins at most: each bin's fit may reach over all of them when the
/// photons are few, so the profile's cost grows as their square.
const MAX_BINS: usize = 512;
/// Photons a bin's fit for one band is drawn from, at least (neighbour
/// bins are added until there are this many).
const MIN_PER_BAND: usize = 1000;
/// Floor samples per side of the area, for its area by depth and by cell.
const SAMPLES: usize = 512;
/// Blur passes of the ratio's kernel.
const PASSES: usize = 2;
/// Cells per side at most.
const MAX_SIDE: usize = 256;
/// A floor photon lies this close to the floor's depth at its (x, y), m
/// (positions are stored as f32 relative to the area's centre).
const ON_FLOOR_M: f64 = 1e-3;

/// What the floor is and where the cache lies.
pub struct FloorCacheInputs<'a> {
    /// The floor's depth (m, positive down) and the vertical component of
    /// its upward normal at scene (x, y).
    pub floor: &'a (dyn Fn(f64, f64) -> (f64, f64) + Sync),
    /// The propagation area's centre (x, y) and side, m.
    pub area_center: [f64; 2],
    /// The side of the area, m.
    pub area_side: f64,
    /// The photons' local origin.
    pub origin: DVec3,
    /// Bands.
    pub nb: usize,
    /// Photons the ratio's kernel should hold.
    pub k: usize,
}

/// The floor's area, by depth bin and by grid cell.
struct FloorArea {
    min_depth: f64,
    /// The depth bins' width, m.
    bin_m: f64,
    /// m² of floor per depth bin.
    by_bin: Vec<f64>,
    /// Every sample's (x, y), depth and area, m².
    samples: Vec<([f64; 2], f64, f64)>,
}

impl FloorArea {
    fn sample(inputs: &FloorCacheInputs, photon_depths: (f64, f64)) -> Option<FloorArea> {
        let side = inputs.area_side;
        let step = side / SAMPLES as f64;
        let lo = [
            inputs.area_center[0] - side / 2.0,
            inputs.area_center[1] - side / 2.0,
        ];
        let samples: Vec<([f64; 2], f64, f64, f64)> = (0..SAMPLES * SAMPLES)
            .into_par_iter()
            .map(|i| {
                let x = lo[0] + ((i % SAMPLES) as f64 + 0.5) * step;
                let y = lo[1] + ((i / SAMPLES) as f64 + 0.5) * step;
                let (d, nz) = (inputs.floor)(x, y);
                let nz = nz.clamp(0.05, 1.0);
                // Area of the floor itself, not of its shadow on the plane,
                // and the depths its cell spans along the slope.
                let span = step * (1.0 - nz * nz).sqrt() / nz;
                ([x, y], d, step * step / nz, span)
            })
            .collect();
        let (lo_d, hi_d) = samples
            .iter()
            .map(|s| s.1)
            .fold(photon_depths, |(a, b), d| (a.min(d), b.max(d)));
        if !(lo_d.is_finite() && hi_d.is_finite() && hi_d >= lo_d) {
            return None;
        }
        let bin_m = BIN_M.max((hi_d - lo_d) / (MAX_BINS - 1) as f64);
        let bins = (((hi_d - lo_d) / bin_m) as usize + 1).min(MAX_BINS);
        let mut by_bin = vec![0.0; bins];
        for s in &samples {
            spread(&mut by_bin, (s.1 - lo_d) / bin_m, s.3 / bin_m, s.2);
        }
        let samples = samples.into_iter().map(|s| (s.0, s.1, s.2)).collect();
        Some(FloorArea {
            min_depth: lo_d,
            bin_m,
            by_bin,
            samples,
        })
    }
}

/// Adds `area` spread evenly over bins [u − w/2, u + w/2] (in bin units),
/// clamped to the bins: a sample on a slope stands for a cell whose depths
/// span several bins, and counting it whole at its centre's depth would
/// alias a steady slope into a comb of over- and under-filled bins.
fn spread(by_bin: &mut [f64], u: f64, w: f64, area: f64) {
    let last = by_bin.len() - 1;
    let clamp = |v: f64| v.clamp(0.0, (last + 1) as f64);
    let (a, b) = (clamp(u - w / 2.0), clamp(u + w / 2.0));
    if b - a < 1e-9 {
        by_bin[(a as usize).min(last)] += area;
        return;
    }
    let per = area / (b - a);
    let mut x = a;
    while x < b {
        let i = (x as usize).min(last);
        let next = ((i + 1) as f64).min(b);
        by_bin[i] += per * (next - x);
        if next <= x {
            break;
        }
        x = next;
    }
}

fn bin_of(depth: f64, area: &FloorArea) -> usize {
    (((depth - area.min_depth) / area.bin_m).max(0.0) as usize).min(area.by_bin.len() - 1)
}

/// Per band, the floor's mean irradiance at each depth bin, W m⁻² (band
/// integrated), read linearly between bin centres.
///
/// Each bin's value is fitted over a window of neighbouring bins holding
/// enough photons: E(z) = E_c exp(−K (z − z_c)), with E_c and K from the
/// window's flux and flux-weighted mean depth (the moment equations of a
/// Poisson intensity of that form). A plain window average would be biased
/// wherever the light falls steeply, worst at the shallow end of the floor,
/// where the window can only reach deeper; the fit is exact for light that
/// falls exponentially and leaves the ratio only the curvature of ln E to
/// take back.
struct Profile {
    min_depth: f64,
    bin_m: f64,
    /// [bin][band].
    per_band: Vec<Vec<f64>>,
    /// [bin]: the sum over bands.
    total: Vec<f64>,
}

/// One band's flux and photon count in one bin.
#[derive(Clone, Copy, Default)]
struct BinFlux {
    flux: f64,
    count: usize,
}

impl Profile {
    fn build(photons: &[(&StoredPhoton, f64)], area: &FloorArea, nb: usize) -> Profile {
        let bins = area.by_bin.len();
        let mut flux = vec![vec![BinFlux::default(); nb]; bins];
        for (p, depth) in photons {
            let i = bin_of(*depth, area);
            if let Some(f) = flux[i].get_mut(p.band as usize) {
                f.flux += p.flux as f64;
                f.count += 1;
            }
        }
        let per_band: Vec<Vec<f64>> = (0..bins)
            .map(|i| {
                (0..nb)
                    .map(|b| {
                        let (lo, hi) = window(i, |j| flux[j][b].count, &area.by_bin);
                        let rows: Vec<(f64, f64, f64)> = (lo..=hi)
                            .map(|j| {
                                (
                                    (j as f64 - i as f64) * area.bin_m,
                                    flux[j][b].flux,
                                    area.by_bin[j],
                                )
                            })
                            .collect();
                        exponential_fit(&rows)
                    })
                    .collect()
            })
            .collect();
        let total = per_band.iter().map(|e| e.iter().sum()).collect();
        Profile {
            min_depth: area.min_depth,
            bin_m: area.bin_m,
            per_band,
            total,
        }
    }

    /// The bins about `depth` and the weight of the deeper one.
    fn at(&self, depth: f64) -> (usize, usize, f64) {
        let last = self.total.len() - 1;
        let u = ((depth - self.min_depth) / self.bin_m - 0.5).clamp(0.0, last as f64);
        let i = (u as usize).min(last);
        ((i), (i + 1).min(last), u - i as f64)
    }

    fn total_at(&self, depth: f64) -> f64 {
        let (i, j, w) = self.at(depth);
        (1.0 - w) * self.total[i] + w * self.total[j]
    }
}

/// The bins about `i` whose photons (`count`) reach [`MIN_PER_BAND`] and
/// that hold some floor, grown a bin each way at a time.
fn window(i: usize, count: impl Fn(usize) -> usize, area: &[f64]) -> (usize, usize) {
    let bins = area.len();
    let (mut a, mut b) = (i, i);
    let (mut n, mut m2) = (count(i), area[i]);
    while (n < MIN_PER_BAND || m2 <= 0.0) && (a > 0 || b + 1 < bins) {
        if a > 0 {
            a -= 1;
            n += count(a);
            m2 += area[a];
        }
        if b + 1 < bins {
            b += 1;
            n += count(b);
            m2 += area[b];
        }
    }
    (a, b)
}

/// E_c of E(d) = E_c exp(−K d) from rows (depth offset d, flux, floor area)
/// by the moment equations Σ Φ = E_c Σ A e^{−K d} and
/// Σ Φ d = E_c Σ A d e^{−K d}. Their mean-depth condition falls
/// monotonically in K (its slope is minus a variance), so bisection finds
/// K; it is bounded where all the flux sits at one end of the window.
fn exponential_fit(rows: &[(f64, f64, f64)]) -> f64 {
    let flux: f64 = rows.iter().map(|r| r.1).sum();
    let area: f64 = rows.iter().map(|r| r.2).sum();
    let reach = rows.iter().map(|r| r.0.abs()).fold(0.0, f64::max);
    if flux <= 0.0 || area <= 0.0 {
        return 0.0;
    }
    if reach <= 0.0 {
        return flux / area;
    }
    let mean_d = rows.iter().map(|r| r.0 * r.1).sum::<f64>() / flux;
    let weighted = |k: f64| {
        rows.iter().fold((0.0, 0.0), |(s, sd), (d, _, a)| {
            let w = a * (-k * d).exp();
            (s + w, sd + w * d)
        })
    };
    // e^{K d} stays below e^{40}.
    let (mut lo, mut hi) = (-40.0 / reach, 40.0 / reach);
    for _ in 0..60 {
        let k = 0.5 * (lo + hi);
        let (s, sd) = weighted(k);
        if sd / s > mean_d {
            lo = k;
        } else {
            hi = k;
        }
    }
    let (s, _) = weighted(0.5 * (lo + hi));
    if s > 0.0 { flux / s } else { 0.0 }
}

/// The floor's irradiance: a depth profile times a horizontal ratio.
pub struct FloorCache {
    grid: PeriodicGrid,
    /// [cell]: R.
    ratio: Vec<f64>,
    profile: Profile,
    /// Photons the ratio's kernel holds at the floor photons' mean density.
    pub k_built: f64,
}

/// Floor photons with their depths, and caches over them.
pub struct FloorCaches {
    /// From every floor photon.
    pub all: FloorCache,
    /// From those that did not come straight from the sun or a lamp (None
    /// when none did).
    pub diffuse: Option<FloorCache>,
}

impl FloorCaches {
    /// Builds from the surface photons (floor and objects), keeping those
    /// that lie on the floor; None when none do or the area is degenerate.
    pub fn build(photons: &[StoredPhoton], inputs: &FloorCacheInputs) -> Option<FloorCaches> {
        let side = inputs.area_side;
        if !(side.is_finite() && side > 0.0) || inputs.nb == 0 {
            return None;
        }
        let on_floor: Vec<(&StoredPhoton, f64)> = photons
            .iter()
            .filter_map(|p| {
                let w = p.world_position(inputs.origin);
                let depth = -w.z;
                let floor = (inputs.floor)(w.x, w.y).0;
                ((depth - floor).abs() <= ON_FLOOR_M).then_some((p, depth))
            })
            .collect();
        if on_floor.is_empty() {
            return None;
        }
        let range = on_floor
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, d)| {
                (a.min(*d), b.max(*d))
            });
        let area = FloorArea::sample(inputs, range)?;
        let all = FloorCache::build(&on_floor, &area, inputs)?;
        let diffuse = if on_floor.iter().any(|(p, _)| p.is_direct()) {
            let rest: Vec<(&StoredPhoton, f64)> = on_floor
                .iter()
                .filter(|(p, _)| !p.is_direct())
                .copied()
                .collect();
            FloorCache::build(&rest, &area, inputs)
        } else {
            None
        };
        Some(FloorCaches { all, diffuse })
    }
}

impl FloorCache {
    fn build(
        photons: &[(&StoredPhoton, f64)],
        area: &FloorArea,
        inputs: &FloorCacheInputs,
    ) -> Option<FloorCache> {
        if photons.is_empty() {
            return None;
        }
        let profile = Profile::build(photons, area, inputs.nb);
        let side = inputs.area_side;
        let per_m2 = photons.len() as f64 / (side * side);
        let grid = PeriodicGrid::for_kernel(
            inputs.area_center,
            side,
            inputs.k,
            per_m2,
            PASSES,
            (1, MAX_SIDE),
        );
        let cells = grid.n * grid.n;
        let mut sum = vec![0.0; cells];
        for (p, depth) in photons {
            let e = profile.total_at(*depth);
            let w = p.world_position(inputs.origin);
            if let (true, Some((c, t))) = (e > 0.0, grid.tent(w.x, w.y)) {
                for (ci, ti) in c.iter().zip(t) {
                    sum[*ci] += ti * p.flux as f64 / e;
                }
            }
        }
        let mut m2 = vec![0.0; cells];
        for (xy, _, a) in &area.samples {
            if let Some((c, t)) = grid.tent(xy[0], xy[1]) {
                for (ci, ti) in c.iter().zip(t) {
                    m2[*ci] += ti * a;
                }
            }
        }
        blur(&mut sum, grid.n, 1, PASSES);
        blur(&mut m2, grid.n, 1, PASSES);
        let ratio = sum
            .iter()
            .zip(&m2)
            .map(|(s, a)| if *a > 0.0 { s / a } else { 0.0 })
            .collect();
        let k_built = per_m2
            * crate::render::periodic_grid::kernel_area_cells2(PASSES)
            * grid.cell
            * grid.cell;
        Some(FloorCache {
            grid,
            ratio,
            profile,
            k_built,
        })
    }

    /// Irradiance at floor point `p` (world coordinates), per band in
    /// W m⁻² nm⁻¹ (`widths_nm` per band), into `out`.
    pub fn irradiance(&self, p: DVec3, widths_nm: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let Some((c, t)) = self.grid.tent(p.x, p.y) else {
            return;
        };
        let r: f64 = c.iter().zip(t).map(|(ci, ti)| ti * self.ratio[*ci]).sum();
        let (i, j, w) = self.profile.at(-p.z);
        let (a, b) = (&self.profile.per_band[i], &self.profile.per_band[j]);
        for (((o, ea), eb), wd) in out.iter_mut().zip(a).zip(b).zip(widths_nm) {
            let e = (1.0 - w) * ea + w * eb;
            *o = (r * e / wd).max(0.0);
        }
    }

    /// Cells per side and their width, m.
    pub fn shape(&self) -> (usize, f64) {
        (self.grid.n, self.grid.cell)
    }

    /// The ratio's kernel's effective width, m.
    pub fn kernel_width_m(&self) -> f64 {
        self.grid.kernel_width_m(PASSES)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;

    /// A floor shelving from 0.4 to 10 m and back across a 200 m periodic
    /// area, lit by E_b(x) = E_b0 exp(−K_b z(x)) per unit floor area in two
    /// bands: photons drawn from that field, the cache read back.
    fn shelf_errors(n: usize, k: usize, seed: u64) -> Vec<(f64, [f64; 2])> {
        let side = 200.0;
        let depth = |x: f64| 5.2 - 4.8 * (std::f64::consts::TAU * x / side).cos();
        let slope =
            |x: f64| 4.8 * std::f64::consts::TAU / side * (std::f64::consts::TAU * x / side).sin();
        let floor = move |x: f64, _y: f64| (depth(x), 1.0 / (1.0 + slope(x).powi(2)).sqrt());
        let (e0, kd) = ([1.0, 0.5], [0.3, 0.6]);
        let field = |x: f64, b: usize| e0[b] * (-kd[b] * depth(x)).exp();
        // Flux per unit horizontal area ∝ E / n_z.
        let horiz = |x: f64, b: usize| field(x, b) / floor(x, 0.0).1;
        let xs: Vec<f64> = (0..4000)
            .map(|i| -100.0 + (i as f64 + 0.5) * 0.05)
            .collect();
        let total: [f64; 2] = [0, 1].map(|b| xs.iter().map(|x| horiz(*x, b) * 0.05 * side).sum());
        let most = xs
            .iter()
            .map(|x| horiz(*x, 0) + horiz(*x, 1))
            .fold(0.0, f64::max);
        let mut rng = Rng::new(seed, 0);
        let flux = (total[0] + total[1]) / n as f64;
        let mut photons = Vec::with_capacity(n);
        while photons.len() < n {
            let x = (rng.next_f64() - 0.5) * side;
            let y = (rng.next_f64() - 0.5) * side;
            let u = rng.next_f64() * most;
            let (h0, h1) = (horiz(x, 0), horiz(x, 1));
            if u < h0 + h1 {
                let band = if u < h0 { 0 } else { 1 };
                let p = DVec3::new(x, y, -depth(x));
                photons.push(StoredPhoton::new(p, DVec3::ZERO, DVec3::Z, flux, band));
            }
        }
        let inputs = FloorCacheInputs {
            floor: &floor,
            area_center: [0.0, 0.0],
            area_side: side,
            origin: DVec3::ZERO,
            nb: 2,
            k,
        };
        let c = FloorCaches::build(&photons, &inputs).unwrap();
        (0..16)
            .map(|i| {
                let x = -100.0 + (i as f64 + 0.5) * side / 16.0;
                let mut out = [0.0; 2];
                c.all
                    .irradiance(DVec3::new(x, 7.0, -depth(x)), &[1.0, 1.0], &mut out);
                (depth(x), [0, 1].map(|b| out[b] / field(x, b) - 1.0))
            })
            .collect()
    }

    /// The cache is unbiased where the light is a function of depth: at
    /// every probe, over eight seeds, the mean error stays within four of
    /// its standard errors plus 0.5 % (the linear read between bin centres
    /// of a falling exponential: at most K²h²/8 ≈ 0.3 % here). Before the
    /// floor's area was spread along its slope the 1-D shelf aliased into
    /// ±15 % bins and the band-0 read-back was off by 7 %.
    #[test]
    fn a_shelving_floor_reads_back_its_light() {
        const SEEDS: usize = 8;
        let runs: Vec<Vec<(f64, [f64; 2])>> = (0..SEEDS as u64)
            .map(|s| shelf_errors(200_000, 20_000, 11 + s))
            .collect();
        for (i, (z, _)) in runs[0].iter().enumerate() {
            for b in 0..2 {
                let e: Vec<f64> = runs.iter().map(|r| r[i].1[b]).collect();
                let mean = e.iter().sum::<f64>() / SEEDS as f64;
                let var = e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (SEEDS - 1) as f64;
                let se = (var / SEEDS as f64).sqrt();
                eprintln!(
                    "{z:5.2} m band {b}: {mean:+.4} ± {se:.4} (sd {:.4})",
                    var.sqrt()
                );
                assert!(
                    mean.abs() <= 4.0 * se + 0.005,
                    "{z:.2} m, band {b}: mean error {mean:+.4}, standard error {se:.4}"
                );
            }
        }
    }

    /// A floor plunging from 10 m to 5 km and back across 200 m (slopes far
    /// past the 0.05 clamp of its normal) with 3000 photons over 31 bands:
    /// the profile keeps to [`MAX_BINS`] bins, builds in a moment, reads
    /// back finite and non-negative values everywhere, and what it reads,
    /// summed over the floor's area, is the photons' flux per band within
    /// 2 % (the profile and the ratio share the area's normalisation;
    /// measured −0.3 %).
    #[test]
    fn a_plunging_floor_with_few_photons_stays_finite_and_keeps_the_flux() {
        let side = 200.0;
        let depth = |x: f64| 2505.0 - 2495.0 * (std::f64::consts::TAU * x / side).cos();
        let floor = move |x: f64, _y: f64| {
            let s =
                2495.0 * std::f64::consts::TAU / side * (std::f64::consts::TAU * x / side).sin();
            (depth(x), 1.0 / (1.0 + s * s).sqrt())
        };
        let nb = 31;
        let mut rng = Rng::new(3, 0);
        let photons: Vec<StoredPhoton> = (0..3000)
            .map(|i| {
                let x = (rng.next_f64() - 0.5) * side;
                let y = (rng.next_f64() - 0.5) * side;
                let p = DVec3::new(x, y, -depth(x));
                StoredPhoton::new(p, DVec3::ZERO, DVec3::Z, 1.0, (i % nb) as u16)
            })
            .collect();
        let inputs = FloorCacheInputs {
            floor: &floor,
            area_center: [0.0, 0.0],
            area_side: side,
            origin: DVec3::ZERO,
            nb,
            k: 500,
        };
        let start = std::time::Instant::now();
        let c = FloorCaches::build(&photons, &inputs).unwrap();
        assert!(start.elapsed().as_secs_f64() < 30.0);
        assert!(c.all.profile.total.len() <= MAX_BINS);
        let area = FloorArea::sample(&inputs, (10.0, 5000.0)).unwrap();
        let mut held = vec![0.0; nb];
        let mut out = vec![0.0; nb];
        for (xy, d, a) in &area.samples {
            c.all
                .irradiance(DVec3::new(xy[0], xy[1], -d), &vec![1.0; nb], &mut out);
            assert!(out.iter().all(|v| v.is_finite() && *v >= 0.0), "{out:?}");
            held.iter_mut().zip(&out).for_each(|(h, o)| *h += o * a);
        }
        for (b, h) in held.iter().enumerate() {
            let want = photons.iter().filter(|p| p.band as usize == b).count() as f64;
            assert!((h / want - 1.0).abs() < 0.02, "band {b}: {h:.1} of {want}");
        }
    }
}
