//! The cameras' multiply scattered light from a cache on a grid: every
//! photon is gathered once, into the cells around it, and every camera ray
//! reads the cells it passes.
//!
//! Why: the beam estimate ([`crate::render::integrators::beams`]) gathers
//! each photon once per ray that passes within its disc. Over a harbour (a
//! 224 m square seen at 256², where a 3 m disc spans ≈ 45 pixels) a pixel's
//! noise is set by the photons its discs hold and the gather's time by the
//! same count, so noise² × camera time is a constant of that estimator
//! (docs/accuracy.md, "Where the harbour's noise comes from"). Here the cost
//! of a ray does not grow with the photons its kernel holds, so the kernel
//! can hold many more: wide across the water, where the light of a coastal
//! water column changes slowly, thin in depth, where it falls exponentially.
//!
//! What a cell holds, per unit volume of water (a Nadaraya–Watson ratio:
//! the photons' sums and the water's volume under the same kernel, so the
//! kernel is cut at the surface and at the floor as the beam's mass is):
//!
//! - per direction bin (a cube map, [`EDGE`] × [`EDGE`] per face) the flux F
//!   and its first moment M = Σ Φ ω of the photons that arrived travelling
//!   in it. The in-scatter toward ω by a phase function β is then, to first
//!   order in each photon's offset from its bin's direction ω_b,
//!   T(ω) = Σ_b F_b [β(ω_b·ω) − β′(ω_b·ω) ω_b·ω] + β′(ω_b·ω) M_b·ω;
//! - g = S / T(ẑ): the in-scatter toward the zenith with every photon's own
//!   band's phase function over that of the reference band T uses, so that
//!   g·T(ω) is exact toward ẑ and carries T's angular shape elsewhere;
//! - per band, its share q_j of S, from a kernel four times as wide (a
//!   band's photons are 1/31 of all; the colour of the light changes more
//!   slowly than its brightness).
//!
//! A band's in-scatter toward ω is g·T(ω)·q_j. Cells are trilinearly
//! interpolated; depth levels are closer near the surface, where the
//! camera's light comes from. The grid is periodic with the propagation
//! area, as pass 1 is.

use crate::render::integrators::march::CappedTable;
use crate::render::medium::Column;
use crate::render::periodic_grid::{PeriodicGrid, blur, kernel_area_cells2};
use crate::render::photon::StoredPhoton;
use glam::DVec3;
use rayon::prelude::*;

/// Bins per cube face edge: 6 × EDGE² direction bins.
const EDGE: usize = 3;
const BINS: usize = 6 * EDGE * EDGE;
/// Floats per cell in the direction part: F, Mx, My, Mz per bin, then g.
const DIR_FLOATS: usize = BINS * 4 + 1;
/// Depth levels.
const LEVELS: usize = 48;
/// The top level's thickness, in optical depths of the surface water's mean
/// extinction.
const SURFACE_TAU: f64 = 0.1;
/// Binomial [1 2 1]/4 passes per axis of the brightness kernel; the colour
/// kernel has sixteen times as many (four times as wide: on the harbour at
/// 256² per-pixel noise 3.6 % → 3.1 % at 550 nm for at most 0.4 % of colour
/// carried across the shelf; eight times as wide, 2.9 % for 1 %;
/// docs/accuracy.md).
const PASSES: usize = 2;
const SHAPE_PASSES: usize = 16 * PASSES;
/// Columns per side at most.
const MAX_SIDE: usize = 256;
/// Bytes the cache may hold.
const MAX_BYTES: f64 = 256.0e6;

/// The in-scatter cache (see the module doc).
pub struct InScatterCache {
    /// The columns over the periodic area.
    cols: PeriodicGrid,
    /// Depths of the levels, m, from 0, increasing.
    levels: Vec<f64>,
    nb: usize,
    /// [level][row][column][DIR_FLOATS], per m³ of water.
    dirs: Vec<f32>,
    /// [level][row][column][band]: each band's share of the in-scatter.
    shares: Vec<f32>,
    /// Per slab, the reference band's capped phase function (the camera's
    /// truncation) at CappedTable's points in cos ψ.
    ref_tables: Vec<Vec<f64>>,
    /// Bin directions.
    bin_dir: [DVec3; BINS],
    /// The photons the brightness kernel holds (over all bands) at the
    /// surface water's mean density, asked for and as built.
    pub k: usize,
    pub k_built: f64,
}

impl std::fmt::Debug for InScatterCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InScatterCache")
            .field("columns", &self.cols.n)
            .field("cell_m", &self.cols.cell)
            .field("levels", &self.levels.len())
            .finish()
    }
}

/// What the photons of the cache are weighed by: the capped phase function
/// per slab (the cameras' truncation) and which photons count.
pub struct CacheInputs<'a> {
    pub column: &'a Column,
    /// Per slab, as the camera march weighs photons.
    pub tables: &'a [CappedTable],
    pub area_center: [f64; 2],
    pub area_side: f64,
    /// The photons' positions are relative to this.
    pub origin: DVec3,
    /// Photons the brightness kernel should hold at the surface water's
    /// mean density.
    pub k: usize,
}

/// Per-leg weights of the bins toward one direction (see [`InScatterCache::weights`]).
pub struct BinWeights {
    a: [f64; BINS],
    b: [[f64; 3]; BINS],
}

impl InScatterCache {
    /// The cache over `photons` (those `counted` says), or None when none
    /// counts or the area is not periodic.
    pub fn build(
        photons: &[StoredPhoton],
        inputs: &CacheInputs,
        counted: impl Fn(&StoredPhoton) -> bool + Sync,
    ) -> Option<InScatterCache> {
        let side = inputs.area_side;
        let column = inputs.column;
        if !(side.is_finite() && side > 0.0) || column.slabs.is_empty() || inputs.tables.is_empty()
        {
            return None;
        }
        let origin = inputs.origin;
        let used: Vec<&StoredPhoton> = photons.iter().filter(|p| counted(p)).collect();
        let nb = column.slabs[0].c.len();
        if used.is_empty() || nb == 0 {
            return None;
        }
        let depth_of = |p: &StoredPhoton| (-p.world_position(origin).z).max(0.0);
        let deepest = used.iter().map(|p| depth_of(p)).fold(0.0f64, f64::max);
        let c_top = column.slabs[0].c.iter().sum::<f64>() / nb as f64;
        let levels = level_depths(deepest.max(1e-3), c_top);
        // The columns' width from the photons within an attenuation length
        // of the surface (where the camera's light comes from).
        let reach = if c_top > 0.0 { 1.0 / c_top } else { deepest };
        let near = used.iter().filter(|p| depth_of(p) <= reach).count().max(1);
        let per_m2 = near as f64 / (side * side);
        let per_cell = (DIR_FLOATS + nb) as f64 * 4.0 * levels.len() as f64;
        let by_bytes = (MAX_BYTES / per_cell).sqrt().floor() as usize;
        let cols = PeriodicGrid::for_kernel(
            inputs.area_center,
            side,
            inputs.k,
            per_m2,
            PASSES,
            (4, MAX_SIDE.min(by_bytes.max(4))),
        );
        let n = cols.n;
        let ref_band = nb / 2;
        let ref_tables: Vec<Vec<f64>> = inputs.tables.iter().map(|t| t.row(ref_band)).collect();
        let bin_dir = bin_directions();
        let grid = Grid {
            cols,
            levels: &levels,
        };
        // Each photon's place: columns and weights, level and weight.
        let placed: Vec<Placed> = used
            .iter()
            .map(|p| grid.place(p.world_position(origin)))
            .collect();
        // Photons by lower level (stable: the deposit order is fixed).
        let nz = levels.len();
        let mut by_level: Vec<Vec<u32>> = vec![Vec::new(); nz];
        for (i, pl) in placed.iter().enumerate() {
            by_level[pl.level].push(i as u32);
        }
        let water = grid.water_volumes(column);
        let cells = n * n;
        let mut dirs = vec![0.0f32; nz * cells * DIR_FLOATS];
        let mut shares = vec![0.0f32; nz * cells * nb];
        dirs.par_chunks_mut(cells * DIR_FLOATS)
            .zip(shares.par_chunks_mut(cells * nb))
            .enumerate()
            .for_each(|(lvl, (dir_out, share_out))| {
                let mut level = LevelSums::new(cells, nb);
                let below = by_level[lvl].iter().map(|&i| (i, false));
                let above = lvl
                    .checked_sub(1)
                    .map(|l| by_level[l].as_slice())
                    .unwrap_or(&[])
                    .iter()
                    .map(|&i| (i, true));
                for (i, upper) in below.chain(above) {
                    let (p, pl) = (used[i as usize], &placed[i as usize]);
                    let wz = if upper { pl.fz } else { 1.0 - pl.fz };
                    if wz <= 0.0 {
                        continue;
                    }
                    let depth =
                        levels[pl.level] + pl.fz * (levels[pl.level + 1] - levels[pl.level]);
                    let slab = column.slab_index(depth, true).min(inputs.tables.len() - 1);
                    let band = (p.band as usize).min(nb - 1);
                    let w_dir = p.direction();
                    let own = inputs.tables[slab].eval(band, w_dir.z);
                    level.add(pl, wz, p.flux as f64, w_dir, band, own);
                }
                let slab = column
                    .slab_index(levels[lvl], true)
                    .min(ref_tables.len() - 1);
                level.finish(
                    n,
                    &water[lvl * cells..(lvl + 1) * cells],
                    &ref_tables[slab],
                    &bin_dir,
                    dir_out,
                    share_out,
                );
            });
        let k_built = per_m2 * kernel_area_cells2(PASSES) * cols.cell * cols.cell;
        Some(InScatterCache {
            cols,
            levels,
            nb,
            dirs,
            shares,
            ref_tables,
            bin_dir,
            k: inputs.k,
            k_built,
        })
    }

    /// Heap bytes held.
    pub fn memory_bytes(&self) -> usize {
        (self.dirs.len() + self.shares.len()) * 4
    }

    /// Columns per side, their width (m) and the depth levels.
    pub fn shape(&self) -> (usize, f64, usize) {
        (self.cols.n, self.cols.cell, self.levels.len())
    }

    /// The brightness kernel's effective width, m: the side of the square
    /// holding as many photons.
    pub fn kernel_width_m(&self) -> f64 {
        self.cols.kernel_width_m(PASSES)
    }

    /// The depth step of the levels at `depth`, m.
    pub fn level_step(&self, depth: f64) -> f64 {
        let l = &self.levels;
        let j = l.partition_point(|z| *z <= depth).clamp(1, l.len() - 1);
        l[j] - l[j - 1]
    }

    /// The bins' weights toward `w_out` by slab `slab`'s reference phase
    /// function, once per stretch of a ray.
    pub fn weights(&self, slab: usize, w_out: DVec3) -> BinWeights {
        let table = &self.ref_tables[slab.min(self.ref_tables.len() - 1)];
        let mut w = BinWeights {
            a: [0.0; BINS],
            b: [[0.0; 3]; BINS],
        };
        for (k, d) in self.bin_dir.iter().enumerate() {
            let cos = d.dot(w_out);
            let (v, slope) = value_and_slope(table, cos);
            w.a[k] = v - slope * cos;
            w.b[k] = [slope * w_out.x, slope * w_out.y, slope * w_out.z];
        }
        w
    }

    /// Adds each band's in-scatter at world point `p` toward the direction
    /// `w` was made for (flux sr⁻¹ m⁻³) to `out`.
    pub fn add_in_scatter(&self, p: DVec3, w: &BinWeights, out: &mut [f64]) {
        let n = self.cols.n;
        let Some(([x0, x1], [y0, y1], [fx, fy])) = self.cols.corners(p.x, p.y) else {
            return;
        };
        if !p.z.is_finite() {
            return;
        }
        let depth = (-p.z).max(0.0);
        let l = &self.levels;
        let j = l.partition_point(|z| *z <= depth).clamp(1, l.len() - 1) - 1;
        let fz = ((depth - l[j]) / (l[j + 1] - l[j])).clamp(0.0, 1.0);
        let mut tg = 0.0;
        let mut q = [0.0f64; 64];
        let q = &mut q[..self.nb.min(64)];
        let mut q_vec;
        let q: &mut [f64] = if self.nb <= 64 {
            q
        } else {
            q_vec = vec![0.0; self.nb];
            &mut q_vec
        };
        for (lvl, wl) in [(j, 1.0 - fz), (j + 1, fz)] {
            for (iy, wy) in [(y0, 1.0 - fy), (y1, fy)] {
                for (ix, wx) in [(x0, 1.0 - fx), (x1, fx)] {
                    let wt = wl * wy * wx;
                    if wt <= 0.0 {
                        continue;
                    }
                    let c = (lvl * n + iy) * n + ix;
                    let d = &self.dirs[c * DIR_FLOATS..(c + 1) * DIR_FLOATS];
                    let mut t = 0.0;
                    for k in 0..BINS {
                        let f = &d[4 * k..4 * k + 4];
                        t += w.a[k] * f[0] as f64
                            + w.b[k][0] * f[1] as f64
                            + w.b[k][1] * f[2] as f64
                            + w.b[k][2] * f[3] as f64;
                    }
                    tg += wt * t.max(0.0) * d[BINS * 4] as f64;
                    let s = &self.shares[c * self.nb..(c + 1) * self.nb];
                    for (qb, sb) in q.iter_mut().zip(s) {
                        *qb += wt * *sb as f64;
                    }
                }
            }
        }
        if tg > 0.0 {
            for (o, qb) in out.iter_mut().zip(q.iter()) {
                *o += tg * qb;
            }
        }
    }
}

/// The levels' depths from 0 to `deepest`: the first `SURFACE_TAU / c` thick,
/// each next one a fixed ratio thicker (or all equal where that fits).
fn level_depths(deepest: f64, c: f64) -> Vec<f64> {
    let m = (LEVELS - 1) as f64;
    let first = if c > 0.0 {
        (SURFACE_TAU / c).min(deepest / m)
    } else {
        deepest / m
    };
    let total = |r: f64| {
        if (r - 1.0).abs() < 1e-12 {
            first * m
        } else {
            first * (r.powf(m) - 1.0) / (r - 1.0)
        }
    };
    let (mut lo, mut hi) = (1.0f64, 2.0f64);
    while total(hi) < deepest && hi < 1e6 {
        hi *= 2.0;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if total(mid) < deepest {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let r = hi;
    let mut z = vec![0.0];
    let mut step = first;
    for _ in 1..LEVELS {
        let next = z[z.len() - 1] + step;
        z.push(next);
        step *= r;
    }
    let scale = deepest / z[LEVELS - 1];
    z.iter().map(|v| v * scale).collect()
}

/// The bins' central directions.
fn bin_directions() -> [DVec3; BINS] {
    let mut out = [DVec3::ZERO; BINS];
    for (k, d) in out.iter_mut().enumerate() {
        let face = k / (EDGE * EDGE);
        let (iu, iv) = ((k / EDGE) % EDGE, k % EDGE);
        let u = -1.0 + (2.0 * iu as f64 + 1.0) / EDGE as f64;
        let v = -1.0 + (2.0 * iv as f64 + 1.0) / EDGE as f64;
        let (axis, sign) = (face / 2, if face.is_multiple_of(2) { 1.0 } else { -1.0 });
        let mut a = [0.0; 3];
        a[axis] = sign;
        a[(axis + 1) % 3] = u;
        a[(axis + 2) % 3] = v;
        *d = DVec3::from_array(a).normalize();
    }
    out
}

/// The bin a direction falls in (see [`bin_directions`]).
fn bin_of(w: DVec3) -> usize {
    let a = w.to_array();
    let axis = (0..3)
        .max_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
        .unwrap_or(2);
    let m = a[axis].abs().max(1e-300);
    let face = 2 * axis + usize::from(a[axis] < 0.0);
    let cell = |x: f64| (((x / m + 1.0) * 0.5 * EDGE as f64) as usize).min(EDGE - 1);
    let (iu, iv) = (cell(a[(axis + 1) % 3]), cell(a[(axis + 2) % 3]));
    face * EDGE * EDGE + iu * EDGE + iv
}

/// A tabulated phase function's value and slope in cos ψ (central
/// difference over two table steps; one-sided at the ends).
fn value_and_slope(table: &[f64], cos: f64) -> (f64, f64) {
    let n = table.len() - 1;
    let x = ((cos.clamp(-1.0, 1.0) + 1.0) * 0.5 * n as f64).min(n as f64 - 1e-9);
    let i = x as usize;
    let f = x - i as f64;
    let v = table[i] + (table[i + 1] - table[i]) * f;
    let (a, b) = (i.saturating_sub(1), (i + 2).min(n));
    let slope = (table[b] - table[a]) / ((b - a) as f64 * 2.0 / n as f64);
    (v, slope)
}

/// The grid's geometry.
struct Grid<'a> {
    cols: PeriodicGrid,
    levels: &'a [f64],
}

/// Where a photon deposits: the four columns around it with their bilinear
/// weights, its lower level and the weight of the one above it.
struct Placed {
    cols: [u32; 4],
    wxy: [f32; 4],
    level: usize,
    fz: f64,
}

impl Grid<'_> {
    fn place(&self, p: DVec3) -> Placed {
        // A photon off the grid (not finite) deposits nothing.
        let (cells, w) = self.cols.tent(p.x, p.y).unwrap_or(([0; 4], [0.0; 4]));
        let l = self.levels;
        let depth = (-p.z).max(0.0);
        let j = l.partition_point(|z| *z <= depth).clamp(1, l.len() - 1) - 1;
        let fz = ((depth - l[j]) / (l[j + 1] - l[j])).clamp(0.0, 1.0);
        Placed {
            cols: cells.map(|c| c as u32),
            wxy: w.map(|v| v as f32),
            level: j,
            fz,
        }
    }

    /// Per level and column, the water under the level's tent kernel, m³
    /// (the floor's depth sampled 4 × 4 times per column).
    fn water_volumes(&self, column: &Column) -> Vec<f64> {
        const SUB: usize = 4;
        let PeriodicGrid { n, cell, lo } = self.cols;
        let depths: Vec<[f64; SUB * SUB]> = (0..n * n)
            .into_par_iter()
            .map(|c| {
                let (ix, iy) = (c % n, c / n);
                let mut d = [0.0; SUB * SUB];
                for (s, v) in d.iter_mut().enumerate() {
                    let x = lo[0] + (ix as f64 + (s % SUB) as f64 / SUB as f64 + 0.125) * cell;
                    let y = lo[1] + (iy as f64 + (s / SUB) as f64 / SUB as f64 + 0.125) * cell;
                    *v = column.floor_depth_at(x, y);
                }
                d
            })
            .collect();
        let l = self.levels;
        let nz = l.len();
        let area = cell * cell / (SUB * SUB) as f64;
        let mut out = vec![0.0; nz * n * n];
        out.par_chunks_mut(n * n).enumerate().for_each(|(j, row)| {
            for (v, d) in row.iter_mut().zip(&depths) {
                *v = d.iter().map(|&f| tent_in_water(l, j, f)).sum::<f64>() * area;
            }
        });
        out
    }
}

/// ∫ over depths 0..`floor` of level `j`'s tent (1 at its depth, 0 at its
/// neighbours'), m.
fn tent_in_water(l: &[f64], j: usize, floor: f64) -> f64 {
    let part = |a: f64, b: f64, rising: bool| -> f64 {
        // ∫ of the linear ramp from a to b (0→1 if rising) over [a, min(b, floor)].
        if !(floor > a) || !(b > a) {
            return 0.0;
        }
        let e = floor.min(b);
        let (u0, u1) = (0.0, (e - a) / (b - a));
        let len = b - a;
        if rising {
            len * (u1 * u1 - u0 * u0) / 2.0
        } else {
            len * (u1 - u1 * u1 / 2.0)
        }
    };
    let mut v = 0.0;
    if j > 0 {
        v += part(l[j - 1], l[j], true);
    }
    if j + 1 < l.len() {
        v += part(l[j], l[j + 1], false);
    }
    v
}

/// One level's sums while it is built.
struct LevelSums {
    /// [column][BINS × 4 + 2]: the bins, S (own-phase in-scatter toward ẑ), then unused.
    narrow: Vec<f64>,
    /// [column][band]: each band's S.
    wide: Vec<f64>,
    nb: usize,
}

const NARROW: usize = BINS * 4 + 1;

impl LevelSums {
    fn new(cells: usize, nb: usize) -> LevelSums {
        LevelSums {
            narrow: vec![0.0; cells * NARROW],
            wide: vec![0.0; cells * nb],
            nb,
        }
    }

    fn add(&mut self, pl: &Placed, wz: f64, flux: f64, w: DVec3, band: usize, own: f64) {
        let bin = bin_of(w);
        for (c, wxy) in pl.cols.iter().zip(pl.wxy) {
            let wt = wz * wxy as f64 * flux;
            if wt == 0.0 {
                continue;
            }
            let c = *c as usize;
            let d = &mut self.narrow[c * NARROW..(c + 1) * NARROW];
            d[4 * bin] += wt;
            d[4 * bin + 1] += wt * w.x;
            d[4 * bin + 2] += wt * w.y;
            d[4 * bin + 3] += wt * w.z;
            d[BINS * 4] += wt * own;
            self.wide[c * self.nb + band] += wt * own;
        }
    }

    /// Blurs, divides by the water and writes the level's cells.
    fn finish(
        mut self,
        n: usize,
        water: &[f64],
        ref_table: &[f64],
        bin_dir: &[DVec3; BINS],
        dir_out: &mut [f32],
        share_out: &mut [f32],
    ) {
        let mut water = water.to_vec();
        blur(&mut self.narrow, n, NARROW, PASSES);
        blur(&mut water, n, 1, PASSES);
        blur(&mut self.wide, n, self.nb, SHAPE_PASSES);
        let up: Vec<(f64, f64)> = bin_dir
            .iter()
            .map(|d| value_and_slope(ref_table, d.z))
            .collect();
        let most = water.iter().cloned().fold(0.0f64, f64::max);
        for c in 0..n * n {
            let d = &self.narrow[c * NARROW..(c + 1) * NARROW];
            let out = &mut dir_out[c * DIR_FLOATS..(c + 1) * DIR_FLOATS];
            let v = water[c];
            if !(v > 1e-9 * most) {
                continue;
            }
            // T(ẑ) by the reference phase function, for g.
            let mut t_up = 0.0;
            for (k, (val, slope)) in up.iter().enumerate() {
                let cos = bin_dir[k].z;
                t_up += d[4 * k] * (val - slope * cos) + slope * d[4 * k + 3];
            }
            for k in 0..BINS * 4 {
                out[k] = (d[k] / v) as f32;
            }
            out[BINS * 4] = if t_up > 0.0 {
                (d[BINS * 4] / t_up) as f32
            } else {
                0.0
            };
            let s = &self.wide[c * self.nb..(c + 1) * self.nb];
            let sum: f64 = s.iter().sum();
            if sum > 0.0 {
                for (o, sv) in share_out[c * self.nb..(c + 1) * self.nb].iter_mut().zip(s) {
                    *o = (sv / sum) as f32;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_hold_their_directions() {
        let dirs = bin_directions();
        for (k, d) in dirs.iter().enumerate() {
            assert_eq!(bin_of(*d), k, "{d}");
        }
        let mut rng = crate::render::rng::Rng::new(3, 0);
        let mut count = [0usize; BINS];
        for _ in 0..60_000 {
            let z: f64 = 2.0 * rng.next_f64() - 1.0;
            let phi = std::f64::consts::TAU * rng.next_f64();
            let s = (1.0 - z * z).max(0.0).sqrt();
            let w = DVec3::new(s * phi.cos(), s * phi.sin(), z);
            let b = bin_of(w);
            count[b] += 1;
            // The bin's direction is the nearest of the face's centres' cones.
            assert!(dirs[b].dot(w) > 0.5, "{w} in bin {b}");
        }
        // A cube map's corner cells subtend about half the solid angle of its
        // face centres; none may be empty or starved.
        let mean = 60_000 / BINS;
        assert!(count.iter().all(|c| *c > mean / 2), "{count:?}");
    }

    #[test]
    fn levels_start_thin_and_end_at_the_deepest() {
        let l = level_depths(12.0, 2.0);
        assert_eq!(l.len(), LEVELS);
        assert_eq!(l[0], 0.0);
        assert!((l[LEVELS - 1] - 12.0).abs() < 1e-9);
        assert!((l[1] - 0.05).abs() < 1e-3, "{}", l[1]);
        assert!(l.windows(3).all(|w| w[2] - w[1] >= w[1] - w[0] - 1e-12));
        // Shallow: equal steps.
        let l = level_depths(1.0, 2.0);
        assert!((l[1] - 1.0 / (LEVELS - 1) as f64).abs() < 1e-9);
    }

    #[test]
    fn tents_fill_the_water_column() {
        let l = level_depths(5.0, 1.0);
        // The tents partition unity: their integrals over the column sum to its depth.
        for floor in [0.3, 2.0, 5.0, 9.0] {
            let total: f64 = (0..l.len()).map(|j| tent_in_water(&l, j, floor)).sum();
            assert!((total - floor.min(5.0)).abs() < 1e-9, "{floor}: {total}");
        }
    }

    /// Photons spread uniformly through a 3 m slab, with directions from a
    /// lopsided distribution: the cache's in-scatter toward several
    /// directions, at mid-depth and at the surface and floor (where the
    /// kernel is cut), against the photons' own sum (1/V) Σ Φ β̃(ω_i·ω) per
    /// band. A water volume off by the cut tent (×2 at the surface), a bin's
    /// first moment dropped (the bins' centres alone: 5–15 % off here), the
    /// ratio g or the bands' shares mixed up all fail.
    #[test]
    fn in_scatter_matches_the_photons_own_sum() {
        let s = crate::scene::compile_for_test(
            "import std.water\nbands [500 nm, 600 nm]\n\
             sun { zenith = 30 deg irradiance = 1 W/m^2/nm }\n\
             medium m { base = water.slab(a = 0.1 /m, b = 0.8 /m, phase = hg(0.8)) }\n\
             bottom { depth = 3 m reflectance = 0 }\n\
             sensor p = radiometer { depths = [0 m] }\n",
        );
        let column = Column::new(&s).unwrap();
        let tables = CappedTable::per_slab(&column, 60.0);
        let (side, depth, n) = (20.0, 3.0, 400_000);
        let mut rng = crate::render::rng::Rng::new(7, 0);
        let photons: Vec<StoredPhoton> = (0..n)
            .map(|i| {
                let p = DVec3::new(
                    (rng.next_f64() - 0.5) * side,
                    (rng.next_f64() - 0.5) * side,
                    -rng.next_f64() * depth,
                );
                let z: f64 = 2.0 * rng.next_f64() - 1.0;
                let phi = std::f64::consts::TAU * rng.next_f64();
                let r = (1.0 - z * z).max(0.0).sqrt();
                let u = DVec3::new(r * phi.cos(), r * phi.sin(), z);
                let w = (u + DVec3::new(0.3, 0.0, -1.2)).normalize();
                let band = (i % 2) as u16;
                StoredPhoton::new(p, DVec3::ZERO, w, 1.0 - 0.5 * band as f64, band)
            })
            .collect();
        let inputs = CacheInputs {
            column: &column,
            tables: &tables,
            area_center: [0.0, 0.0],
            area_side: side,
            origin: DVec3::ZERO,
            k: 1_000_000,
        };
        let cache = InScatterCache::build(&photons, &inputs, |_| true).unwrap();
        let volume = side * side * depth;
        for dir in [
            DVec3::Z,
            DVec3::new(0.5, 0.0, 0.866),
            DVec3::new(0.0, -0.866, 0.5),
            DVec3::X,
            DVec3::new(0.6, 0.0, -0.8),
        ] {
            let mut want = [0.0; 2];
            for p in &photons {
                let b = p.band as usize;
                want[b] += p.flux as f64 * tables[0].eval(b, p.direction().dot(dir)) / volume;
            }
            let w = cache.weights(0, dir);
            for z in [0.0, 1.5, 2.99] {
                let mut got = [0.0; 2];
                cache.add_in_scatter(DVec3::new(1.3, -2.1, -z), &w, &mut got);
                for b in 0..2 {
                    let rel = got[b] / want[b] - 1.0;
                    assert!(
                        rel.abs() < 0.04,
                        "toward {dir} at {z} m, band {b}: {} vs {} ({rel:+.3})",
                        got[b],
                        want[b]
                    );
                }
            }
        }
    }
}
