//! The boundary map: density estimation near the surface, the bottom and
//! objects.
//!
//! Why: a search sphere that crosses a boundary includes a region where no
//! photon can be (air above the surface, sediment below the bottom), so the
//! photon-map estimate `Σ Φ / V` is biased low there — by up to 50 % right at
//! a flat surface. Goodenough et al. store, during pass 1, a sparse k-d tree
//! of *boundary nodes*, each holding the distance to the nearest boundary
//! along the six axial directions; at query time the sphere of radius R is
//! cut by those six distances and the sum is divided by the volume that is
//! actually inside the medium.
//!
//! * [`effective_volume`]: the volume of the ball ∩ the axis-aligned box the
//!   six distances define. Accurate to better than 1e-9 relative (24 vs 64
//!   nodes per piece agree to 6e-10 over 2000 random cut sets): the area of a disk ∩
//!   a rectangle in closed form, integrated along one axis with Gauss–Legendre
//!   quadrature on the pieces between the kinks (where the disk radius
//!   passes an edge or a corner), each piece mapped through a smoothstep
//!   substitution that turns the `(z − z_k)^{3/2}` behaviour at a kink into
//!   a polynomial. Cuts along one axis only (the common case: near the flat
//!   surface or a flat bottom) take an exact closed form. The paper's advice
//!   to tabulate is unnecessary at this cost (~µs).
//! * [`BoundaryMap`]: the node tree (kiddo `ImmutableKdTree<f64, 3>`, world
//!   coordinates in f64) with distances computed by a caller closure (a ray
//!   cast against the scene) at node creation.

use glam::DVec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::OnceLock;
use thiserror::Error;

/// Axis-direction indices of the six distances: −x, +x, −y, +y, −z, +z.
pub const AXIS_DIRECTIONS: [DVec3; 6] = [
    DVec3::NEG_X,
    DVec3::X,
    DVec3::NEG_Y,
    DVec3::Y,
    DVec3::NEG_Z,
    DVec3::Z,
];

/// Volume of the ball of radius `r` centred at the query point intersected
/// with the box `{−d[0] ≤ x ≤ d[1], −d[2] ≤ y ≤ d[3], −d[4] ≤ z ≤ d[5]}`
/// (coordinates relative to the centre).
///
/// Each `d[i]` is clamped to [0, r]: `d ≥ r` (or +∞, or NaN, read as "no
/// boundary known") means no cut, `d ≤ 0` a cut through the centre. A
/// non-positive or non-finite `r` gives 0.
pub fn effective_volume(r: f64, d: [f64; 6]) -> f64 {
    if !(r.is_finite() && r > 0.0) {
        return 0.0;
    }
    let d = d.map(|v| if v.is_nan() { r } else { v.clamp(0.0, r) });
    let cuts = [0, 1, 2].map(|a| (d[2 * a] < r) as usize + (d[2 * a + 1] < r) as usize);
    let n_axes_cut = cuts.iter().filter(|&&c| c > 0).count();
    if n_axes_cut == 0 {
        return 4.0 / 3.0 * PI * r * r * r;
    }
    if n_axes_cut == 1 {
        // A slab −lo ≤ t ≤ hi of the ball: ∫ π (r² − t²) dt, exact.
        let a = cuts.iter().position(|&c| c > 0).unwrap_or(0);
        let (lo, hi) = (d[2 * a], d[2 * a + 1]);
        return (PI * (r * r * (hi + lo) - (hi.powi(3) + lo.powi(3)) / 3.0)).max(0.0);
    }
    // General case: integrate along the axis with the most cuts, so the
    // cross-section rectangle has the fewest edges (fewest kinks).
    let ax = (0..3).max_by_key(|&a| (cuts[a], 2 - a)).unwrap_or(2);
    let others: Vec<usize> = (0..3).filter(|&a| a != ax).collect();
    let (ux0, ux1) = (d[2 * others[0]], d[2 * others[0] + 1]);
    let (uy0, uy1) = (d[2 * others[1]], d[2 * others[1] + 1]);
    let (z0, z1) = (-d[2 * ax], d[2 * ax + 1]);
    integrate_sections(r, z0, z1, [ux0, ux1, uy0, uy1], gauss_legendre(GL_NODES))
}

/// Nodes per piece in the production quadrature.
const GL_NODES: usize = 24;

fn integrate_sections(
    r: f64,
    z0: f64,
    z1: f64,
    e: [f64; 4],
    (xs, ws): &(Vec<f64>, Vec<f64>),
) -> f64 {
    if z1 <= z0 {
        return 0.0;
    }
    // Kinks: the disk radius √(r² − z²) equals an edge distance e_i or a
    // corner distance √(e_i² + e_j²) (adjacent edges: one of x, one of y).
    let mut crit: Vec<f64> = Vec::with_capacity(16);
    let mut add = |rho2: f64| {
        let t = r * r - rho2;
        if t > 0.0 {
            let zk = t.sqrt();
            crit.push(zk);
            crit.push(-zk);
        }
    };
    for &v in &e {
        if v < r {
            add(v * v);
        }
    }
    for &a in &e[0..2] {
        for &b in &e[2..4] {
            if a < r && b < r {
                add(a * a + b * b);
            }
        }
    }
    let mut pts = vec![z0, z1];
    pts.extend(crit.into_iter().filter(|&z| z > z0 && z < z1));
    pts.sort_by(|a, b| a.total_cmp(b));
    pts.dedup();
    let mut vol = 0.0;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let h = b - a;
        if h <= 0.0 {
            continue;
        }
        let mut s = 0.0;
        for (&x, &wt) in xs.iter().zip(ws) {
            // u ∈ [0,1]; z = a + h (3u² − 2u³), dz = 6 h u (1 − u) du.
            let u = 0.5 * (x + 1.0);
            let z = a + h * u * u * (3.0 - 2.0 * u);
            let jac = 6.0 * h * u * (1.0 - u);
            let rho2 = (r * r - z * z).max(0.0);
            s += wt * 0.5 * jac * disk_rect_area(rho2.sqrt(), e);
        }
        vol += s;
    }
    vol.max(0.0)
}

/// Area of the disk of radius `rho` centred at the origin intersected with
/// the rectangle `[−e0, e1] × [−e2, e3]` (all `e ≥ 0`): sum of the four
/// quadrant pieces, each in closed form.
pub fn disk_rect_area(rho: f64, e: [f64; 4]) -> f64 {
    if rho.is_nan() || rho <= 0.0 {
        return 0.0;
    }
    quadrant_area(rho, e[1], e[3])
        + quadrant_area(rho, e[0], e[3])
        + quadrant_area(rho, e[1], e[2])
        + quadrant_area(rho, e[0], e[2])
}

/// Area of `{x² + y² ≤ ρ², 0 ≤ x ≤ a, 0 ≤ y ≤ b}`.
fn quadrant_area(rho: f64, a: f64, b: f64) -> f64 {
    let a = a.clamp(0.0, rho);
    let b = b.clamp(0.0, rho);
    if a * a + b * b <= rho * rho {
        return a * b;
    }
    // Circle height equals b at x_c; x_c < a here.
    let xc = (rho * rho - b * b).max(0.0).sqrt();
    let f = |x: f64| {
        let s = (rho * rho - x * x).max(0.0).sqrt();
        0.5 * (x * s + rho * rho * (x / rho).clamp(-1.0, 1.0).asin())
    };
    (b * xc + f(a) - f(xc)).max(0.0)
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton iteration on P_n,
/// Golub–Welsch-free; accurate to rounding for n ≤ 100). Cached per n used.
fn gauss_legendre(n: usize) -> &'static (Vec<f64>, Vec<f64>) {
    static GL24: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    static GL64: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    match n {
        24 => GL24.get_or_init(|| compute_gl(24)),
        _ => GL64.get_or_init(|| compute_gl(64)),
    }
}

fn compute_gl(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut xs = vec![0.0; n];
    let mut ws = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        // Tricomi's initial guess, then Newton.
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        xs[i] = -x;
        xs[n - 1 - i] = x;
        ws[i] = w;
        ws[n - 1 - i] = w;
    }
    (xs, ws)
}

/// Calls of [`effective_volume`] per second on the calling thread, over
/// `n` random general cut configurations (most with several axes cut, the
/// slow path). For `shoal bench`.
pub fn bench_effective_volume(n: usize) -> f64 {
    let configs: Vec<(f64, [f64; 6])> = (0..n.max(1))
        .map(|i| {
            let mut r = crate::render::rng::Rng::new(0xB0B, i as u64);
            let rad = 0.5 + r.next_f64();
            (
                rad,
                std::array::from_fn(|_| {
                    if r.next_f64() < 0.3 {
                        f64::INFINITY
                    } else {
                        r.next_f64() * rad
                    }
                }),
            )
        })
        .collect();
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for (rad, d) in &configs {
        acc += effective_volume(*rad, *d);
    }
    std::hint::black_box(acc);
    configs.len() as f64 / t.elapsed().as_secs_f64().max(1e-12)
}

/// Why a boundary map could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BoundaryMapError {
    /// Grid parameters are not finite/positive or the box is inverted.
    #[error("invalid boundary grid: {0}")]
    BadGrid(String),
    /// The grid would have more points than the limit.
    #[error("boundary grid has {0} points, more than the limit {1}")]
    TooManyPoints(u64, u64),
    /// A node position is not finite.
    #[error("boundary node {0} has a non-finite position")]
    NonFinite(usize),
    /// The k-d tree rejected the input.
    #[error("k-d tree construction failed: {0}")]
    Tree(String),
}

/// Most grid points [`BoundaryMap::on_grid`] will evaluate.
pub const MAX_GRID_POINTS: u64 = 200_000_000;

/// A sparse set of nodes near the boundaries, each with its six axial
/// distances to the nearest boundary, queried at arbitrary points.
pub struct BoundaryMap {
    tree: Option<ImmutableKdTree<f64, 3>>,
    positions: Vec<DVec3>,
    distances: Vec<[f64; 6]>,
    max_offset: f64,
}

impl std::fmt::Debug for BoundaryMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BoundaryMap")
            .field("nodes", &self.positions.len())
            .field("max_offset", &self.max_offset)
            .finish()
    }
}

impl BoundaryMap {
    /// Nodes at `positions`; `distance(p, i)` gives the distance from `p` to
    /// the nearest boundary along axis direction `i` (0..6 = −x, +x, −y, +y,
    /// −z, +z; [`AXIS_DIRECTIONS`]), `f64::INFINITY` when there is none. It
    /// is called 6 times per node, in parallel. A query farther than
    /// `max_offset` from every node reports no boundary (all +∞).
    pub fn new<F>(
        positions: &[DVec3],
        max_offset: f64,
        distance: F,
    ) -> Result<Self, BoundaryMapError>
    where
        F: Fn(DVec3, usize) -> f64 + Sync,
    {
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(BoundaryMapError::NonFinite(i));
        }
        let distances: Vec<[f64; 6]> = positions
            .par_iter()
            .map(|&p| std::array::from_fn(|i| clean_distance(distance(p, i))))
            .collect();
        Self::from_nodes(positions.to_vec(), distances, max_offset)
    }

    /// Nodes with precomputed distances (e.g. stored by pass 1 as it went).
    pub fn from_nodes(
        positions: Vec<DVec3>,
        distances: Vec<[f64; 6]>,
        max_offset: f64,
    ) -> Result<Self, BoundaryMapError> {
        if positions.len() != distances.len() {
            return Err(BoundaryMapError::BadGrid(format!(
                "{} positions but {} distance sets",
                positions.len(),
                distances.len()
            )));
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(BoundaryMapError::NonFinite(i));
        }
        if positions.len() >= u32::MAX as usize {
            return Err(BoundaryMapError::TooManyPoints(
                positions.len() as u64,
                u32::MAX as u64,
            ));
        }
        let distances = distances
            .into_iter()
            .map(|d| d.map(clean_distance))
            .collect();
        let max_offset = if max_offset.is_nan() {
            0.0
        } else {
            max_offset.max(0.0)
        };
        let tree = if positions.is_empty() {
            None
        } else {
            let pts: Vec<[f64; 3]> = positions.iter().map(|p| p.to_array()).collect();
            Some(
                ImmutableKdTree::<f64, 3>::new_from_slice(&pts)
                    .map_err(|e| BoundaryMapError::Tree(format!("{e:?}")))?,
            )
        };
        Ok(BoundaryMap {
            tree,
            positions,
            distances,
            max_offset,
        })
    }

    /// Nodes on the regular grid `lo + spacing · (i, j, k)` inside the box
    /// `[lo, hi]`, kept where the smallest of the six distances is ≤ `band`.
    /// Choose `band ≥` the largest search radius `+ spacing`, so every query
    /// whose sphere can reach a boundary has a node within `spacing·√3/2`;
    /// queries farther than `spacing·√3` from every node report no boundary.
    pub fn on_grid<F>(
        lo: DVec3,
        hi: DVec3,
        spacing: f64,
        band: f64,
        distance: F,
    ) -> Result<Self, BoundaryMapError>
    where
        F: Fn(DVec3, usize) -> f64 + Sync,
    {
        if !(lo.is_finite()
            && hi.is_finite()
            && spacing.is_finite()
            && spacing > 0.0
            && band.is_finite()
            && band >= 0.0)
        {
            return Err(BoundaryMapError::BadGrid(format!(
                "lo {lo}, hi {hi}, spacing {spacing}, band {band}"
            )));
        }
        if hi.cmplt(lo).any() {
            return Err(BoundaryMapError::BadGrid(format!("hi {hi} below lo {lo}")));
        }
        let counts = ((hi - lo) / spacing).floor();
        let n = [
            counts.x as u64 + 1,
            counts.y as u64 + 1,
            counts.z as u64 + 1,
        ];
        let total = n[0].saturating_mul(n[1]).saturating_mul(n[2]);
        if total > MAX_GRID_POINTS {
            return Err(BoundaryMapError::TooManyPoints(total, MAX_GRID_POINTS));
        }
        let slabs: Vec<Vec<(DVec3, [f64; 6])>> = (0..n[2])
            .into_par_iter()
            .map(|k| {
                let mut v = Vec::new();
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        let p = lo + DVec3::new(i as f64, j as f64, k as f64) * spacing;
                        let d: [f64; 6] = std::array::from_fn(|a| clean_distance(distance(p, a)));
                        if d.iter().cloned().fold(f64::INFINITY, f64::min) <= band {
                            v.push((p, d));
                        }
                    }
                }
                v
            })
            .collect();
        let (positions, distances): (Vec<DVec3>, Vec<[f64; 6]>) =
            slabs.into_iter().flatten().unzip();
        Self::from_nodes(positions, distances, spacing * 3f64.sqrt())
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there is no node (every query reports no boundary).
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Heap bytes held (positions, distances, tree leaf entries).
    pub fn memory_bytes(&self) -> usize {
        self.positions.len() * (24 + 48 + 24 + 4) + std::mem::size_of::<Self>()
    }

    /// The six axial distances from `p` to the boundaries, estimated from the
    /// nearest node: each node distance adjusted by the node→`p` offset along
    /// its axis (`d_−x + Δx`, `d_+x − Δx`, …), floored at 0. Exact for planar
    /// boundaries perpendicular to the axis (and for any boundary that is
    /// locally a translate along the other two axes); `f64::INFINITY` stays
    /// infinite. No node within reach, or a non-finite `p`, gives all +∞.
    pub fn query(&self, p: DVec3) -> [f64; 6] {
        let none = [f64::INFINITY; 6];
        let Some(tree) = &self.tree else { return none };
        if !p.is_finite() {
            return none;
        }
        let nn = tree
            .query(&p.to_array())
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        if nn.distance > self.max_offset * self.max_offset {
            return none;
        }
        let i = nn.item as usize;
        let (c, d) = (self.positions[i], self.distances[i]);
        let o = p - c;
        let off = [o.x, -o.x, o.y, -o.y, o.z, -o.z];
        std::array::from_fn(|a| {
            if d[a].is_infinite() {
                f64::INFINITY
            } else {
                (d[a] + off[a]).max(0.0)
            }
        })
    }

    /// Convenience: the effective search volume at `p` for radius `r`,
    /// `effective_volume(r, self.query(p))`.
    pub fn volume(&self, p: DVec3, r: f64) -> f64 {
        effective_volume(r, self.query(p))
    }
}

fn clean_distance(d: f64) -> f64 {
    if d.is_nan() {
        f64::INFINITY
    } else {
        d.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::photon::StoredPhoton;
    use crate::render::photon_map::{PhotonMap, ball_volume};
    use crate::render::rng::Rng;

    const INF: f64 = f64::INFINITY;

    fn ball(r: f64) -> f64 {
        4.0 / 3.0 * PI * r * r * r
    }

    /// Cap of height h cut from a ball of radius r: π h² (3r − h) / 3.
    fn cap(r: f64, h: f64) -> f64 {
        PI * h * h * (3.0 * r - h) / 3.0
    }

    #[test]
    fn exact_cases() {
        let r = 1.7;
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(effective_volume(r, [INF; 6]), ball(r)) < 1e-14);
        assert!(rel(effective_volume(r, [r, 5.0, r, r, 1e9, r]), ball(r)) < 1e-14);
        // One cut through the centre: half, along every axis.
        for a in 0..6 {
            let mut d = [INF; 6];
            d[a] = 0.0;
            assert!(
                rel(effective_volume(r, d), ball(r) / 2.0) < 1e-14,
                "axis {a}"
            );
        }
        // Two opposite cuts through the centre: 0.
        assert_eq!(effective_volume(r, [0.0, 0.0, INF, INF, INF, INF]), 0.0);
        assert_eq!(effective_volume(r, [INF, INF, INF, INF, 0.0, 0.0]), 0.0);
        // Octants: three orthogonal cuts through the centre (general path).
        assert!(
            rel(
                effective_volume(r, [0.0, INF, 0.0, INF, INF, INF]),
                ball(r) / 4.0
            ) < 1e-10
        );
        assert!(
            rel(
                effective_volume(r, [0.0, INF, 0.0, INF, 0.0, INF]),
                ball(r) / 8.0
            ) < 1e-10
        );
        assert!(
            rel(
                effective_volume(r, [INF, 0.0, 0.0, INF, INF, 0.0]),
                ball(r) / 8.0
            ) < 1e-10
        );
        // All six through the centre: nothing left.
        assert_eq!(effective_volume(r, [0.0; 6]), 0.0);
        // One cut at distance d: ball minus a cap of height r − d.
        for d in [0.1, 0.5, 1.0, 1.69] {
            for a in 0..6 {
                let mut dd = [INF; 6];
                dd[a] = d;
                assert!(rel(effective_volume(r, dd), ball(r) - cap(r, r - d)) < 1e-13);
            }
        }
        // A cut through the centre on x plus a cap cut on y (general path):
        // by symmetry, half of (ball − cap).
        let v = effective_volume(r, [0.0, INF, 0.6, INF, INF, INF]);
        assert!(rel(v, (ball(r) - cap(r, r - 0.6)) / 2.0) < 1e-10, "{v}");
        // Two caps on x (slab) plus a centre cut on z: half the slab.
        let slab = ball(r) - cap(r, r - 0.4) - cap(r, r - 1.1);
        let v = effective_volume(r, [0.4, 1.1, INF, INF, 0.0, INF]);
        assert!(rel(v, slab / 2.0) < 1e-10, "{v} vs {}", slab / 2.0);
        // Degenerate input.
        assert_eq!(effective_volume(0.0, [INF; 6]), 0.0);
        assert_eq!(effective_volume(f64::NAN, [INF; 6]), 0.0);
        assert!(rel(effective_volume(r, [f64::NAN; 6]), ball(r)) < 1e-14);
        assert_eq!(effective_volume(r, [-1.0, -1.0, INF, INF, INF, INF]), 0.0);
    }

    #[test]
    fn quadrature_converged_to_1e_9() {
        // Production (24 nodes per piece) against 64 nodes per piece, for
        // random general configurations: the smoothstep substitution must
        // make the pieces smooth enough that both agree to ~1e-12.
        let mut rng = Rng::new(31, 0);
        let mut worst = 0.0f64;
        for _ in 0..2000 {
            let r = 0.5 + rng.next_f64();
            let d: [f64; 6] = std::array::from_fn(|_| {
                if rng.next_f64() < 0.2 {
                    INF
                } else {
                    rng.next_f64() * 1.1 * r
                }
            });
            let dd = d.map(|v| v.clamp(0.0, r));
            let v24 = effective_volume(r, d);
            let cuts = [0, 1, 2].map(|a| (dd[2 * a] < r) as usize + (dd[2 * a + 1] < r) as usize);
            let ax = (0..3).max_by_key(|&a| (cuts[a], 2 - a)).unwrap();
            let o: Vec<usize> = (0..3).filter(|&a| a != ax).collect();
            let v64 = integrate_sections(
                r,
                -dd[2 * ax],
                dd[2 * ax + 1],
                [
                    dd[2 * o[0]],
                    dd[2 * o[0] + 1],
                    dd[2 * o[1]],
                    dd[2 * o[1] + 1],
                ],
                gauss_legendre(64),
            );
            if v64 > 1e-6 * ball(r) {
                worst = worst.max(((v24 - v64) / v64).abs());
            }
        }
        eprintln!("effective_volume: worst relative difference 24 vs 64 nodes {worst:.2e}");
        assert!(worst < 1e-9, "{worst}");
    }

    #[test]
    fn matches_monte_carlo() {
        // 60 random configurations (including all six cut at once); MC with
        // 200 000 points in the bounding cube; tolerance 4.5 standard errors
        // of the binomial hit fraction.
        let mut rng = Rng::new(32, 0);
        for case in 0..60 {
            let r = 0.3 + rng.next_f64() * 2.0;
            let d: [f64; 6] = std::array::from_fn(|_| {
                let u = rng.next_f64();
                if case % 3 == 0 || u < 0.85 {
                    rng.next_f64() * r
                } else {
                    INF
                }
            });
            let v = effective_volume(r, d);
            let dd = d.map(|x| x.min(r));
            let n = 200_000;
            let mut hits = 0u32;
            let mut mc = Rng::new(33, case as u64);
            // Sample the box ∩ cube directly (tighter than the cube).
            let lo = [-dd[0], -dd[2], -dd[4]];
            let hi = [dd[1], dd[3], dd[5]];
            let box_vol: f64 = (0..3).map(|a| hi[a] - lo[a]).product();
            for _ in 0..n {
                let p: [f64; 3] = std::array::from_fn(|a| lo[a] + (hi[a] - lo[a]) * mc.next_f64());
                if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= r * r {
                    hits += 1;
                }
            }
            let f = hits as f64 / n as f64;
            let est = f * box_vol;
            // Binomial se; floored at the 1-in-n resolution when f is 0 or 1.
            let se = box_vol * ((f * (1.0 - f)).max(1.0 / n as f64) / n as f64).sqrt();
            assert!(
                (v - est).abs() <= 4.5 * se + 1e-12,
                "case {case}: r {r} d {d:?}: exact {v} MC {est} ± {se}"
            );
        }
    }

    #[test]
    #[ignore]
    fn bench_volume() {
        eprintln!(
            "effective_volume: {:.0} calls/s",
            bench_effective_volume(200_000)
        );
    }

    #[test]
    fn disk_rect_area_cases() {
        let rho = 2.0;
        let full = PI * rho * rho;
        assert!((disk_rect_area(rho, [INF; 4]) - full).abs() < 1e-12);
        assert!((disk_rect_area(rho, [0.0, INF, INF, INF]) - full / 2.0).abs() < 1e-12);
        assert!((disk_rect_area(rho, [0.0, INF, 0.0, INF]) - full / 4.0).abs() < 1e-12);
        // Small rectangle fully inside.
        assert!((disk_rect_area(rho, [0.5, 0.5, 0.5, 0.5]) - 1.0).abs() < 1e-12);
        // Circular segment: disk minus the part beyond x = 1.
        let seg = rho * rho * (1.0f64 / rho).acos() - 1.0 * (rho * rho - 1.0f64).sqrt();
        assert!((disk_rect_area(rho, [INF, 1.0, INF, INF]) - (full - seg)).abs() < 1e-12);
    }

    fn plane_distance(p: DVec3, axis: usize) -> f64 {
        // Water below the flat surface z = 0, bottom at z = −6.
        match axis {
            4 => p.z + 6.0, // −z: to the bottom
            5 => -p.z,      // +z: to the surface
            _ => INF,
        }
    }

    #[test]
    fn flat_plane_query_is_exact() {
        let map = BoundaryMap::on_grid(
            DVec3::new(-5.0, -5.0, -6.0),
            DVec3::new(5.0, 5.0, 0.0),
            0.25,
            0.8,
            plane_distance,
        )
        .unwrap();
        assert!(!map.is_empty());
        let mut r = Rng::new(40, 0);
        for _ in 0..2000 {
            let p = DVec3::new(
                r.next_f64() * 8.0 - 4.0,
                r.next_f64() * 8.0 - 4.0,
                -r.next_f64() * 0.7,
            );
            let d = map.query(p);
            assert!((d[5] - (-p.z)).abs() < 1e-12, "{p}: {d:?}");
            assert!((d[4] - (p.z + 6.0)).abs() < 1e-12);
            assert!(d[..4].iter().all(|v| v.is_infinite()));
        }
        // Far from every node (mid-depth, outside the band): no boundary.
        let d = map.query(DVec3::new(0.0, 0.0, -3.0));
        assert!(d.iter().all(|v| v.is_infinite()), "{d:?}");
        assert!(
            map.query(DVec3::new(100.0, 0.0, -0.1))
                .iter()
                .all(|v| v.is_infinite())
        );
        assert!(map.query(DVec3::NAN).iter().all(|v| v.is_infinite()));
    }

    #[test]
    fn boundary_correction_unbiases_density_near_surface() {
        // Uniform photons in the half space below z = 0 (a 24 × 24 × 6 m
        // slab). Queries just under the surface (depth 0 … 0.3 m, where the
        // k-NN sphere, r_k ≈ 0.6 m, crosses it). Corrected estimate:
        // (k−1)/V_eff(r_k) is exactly unbiased (ρ V_eff(r_k) ~ Gamma(k)).
        let (side, depth) = (24.0, 6.0);
        let n = 400_000;
        let rho = n as f64 / (side * side * depth);
        let photons: Vec<StoredPhoton> = (0..n)
            .map(|i| {
                let mut r = Rng::new(50, i as u64);
                let p = DVec3::new(
                    (r.next_f64() - 0.5) * side,
                    (r.next_f64() - 0.5) * side,
                    -r.next_f64() * depth,
                );
                StoredPhoton::new(p, DVec3::ZERO, DVec3::Z, 1.0, 0)
            })
            .collect();
        let pmap = PhotonMap::build(&photons, DVec3::ZERO).unwrap();
        let bmap = BoundaryMap::on_grid(
            DVec3::new(-12.0, -12.0, -6.0),
            DVec3::new(12.0, 12.0, 0.0),
            0.5,
            2.0,
            |p, a| if a == 5 { -p.z } else { INF },
        )
        .unwrap();
        let k = 30;
        let (mut with, mut without) = (Vec::new(), Vec::new());
        // Grid of queries 1.5 m apart in x, y (> 2 r_k): independent.
        let mut rng = Rng::new(51, 0);
        for i in 0..12 {
            for j in 0..12 {
                let q = DVec3::new(
                    -8.25 + 1.5 * i as f64,
                    -8.25 + 1.5 * j as f64,
                    -0.3 * rng.next_f64(),
                );
                let e = pmap.estimate(q, k, 3.0, |_| 1.0, |r| bmap.volume(q, r));
                with.push(e.value);
                let e0 = pmap.estimate(q, k, 3.0, |_| 1.0, ball_volume);
                without.push(e0.value);
            }
        }
        let nq = with.len() as f64;
        let mean_w = with.iter().sum::<f64>() / nq;
        let mean_0 = without.iter().sum::<f64>() / nq;
        let se = rho / (((k - 2) as f64) * nq).sqrt();
        eprintln!(
            "near-surface density: corrected {mean_w:.3}, uncorrected {mean_0:.3}, true {rho:.3}, se {se:.3}"
        );
        assert!(
            (mean_w - rho).abs() < 4.0 * se,
            "corrected {mean_w} vs {rho}"
        );
        assert!(
            mean_0 < rho - 10.0 * se,
            "uncorrected {mean_0} not biased low"
        );
    }
}
