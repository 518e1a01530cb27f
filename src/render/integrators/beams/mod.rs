//! Photon points gathered along a whole camera ray: the beam radiance
//! estimate (Jarosz, Zwicker & Jensen, "The beam radiance estimate for
//! volumetric photon mapping", Eurographics 2008; the "point–beam (2-D)"
//! estimator of Jarosz, Nowrouzezahrai, Sadeghi & Jensen, "A comprehensive
//! theory of volumetric radiance estimation using photon points and beams",
//! ACM TOG 2011).
//!
//! Why: the point estimate looks up k neighbours at every segment of a ray,
//! so neighbouring lookups share most of their photons, each lookup pays for
//! a k-nearest search, and the segment's sample point adds noise of its own.
//! Here every photon carries a radius fixed once from the local density, and
//! a ray collects each photon whose disc it pierces exactly once:
//!
//!   L(x, ω) = Σ_i Φ_i β̃(ω_i → ω) K_i(d_i) T(x, x + t_i ω) / M_i
//!
//! with d_i the photon's distance from the ray, t_i where it projects onto
//! the ray, K the 2-D kernel of [`kernel`] and M_i the kernel's mass inside
//! the water there. The photons sit in a bounding-volume hierarchy over
//! their spheres; the propagation area is periodic (as in pass 1), so
//! photons near its edges are copied across them, and a ray is cut where it
//! crosses an edge and each piece gathered in the central copy of the area.

pub mod kernel;

use crate::render::photon::StoredPhoton;
use crate::render::photon_map::{PhotonMap, morton_key};
use glam::DVec3;
use rayon::prelude::*;

/// A photon with the radius of its disc.
#[derive(Clone, Copy, Debug)]
pub struct BeamPhoton {
    pub photon: StoredPhoton,
    /// Kernel radius, m.
    pub radius: f32,
}

/// Photons per leaf of the hierarchy.
const LEAF: usize = 8;
/// The radius comes from a k-nearest search at one photon in this many
/// (consecutive in Morton order, so close together): the radius is a smooth
/// function of the density, and a search per photon would cost more than
/// the whole camera.
const PILOT_STRIDE: usize = 32;
/// Photons in the pilot search; the radius for k photons is scaled from it
/// by (k / k₀)^{1/3} (the same density).
const PILOT_K: usize = 64;
const LEAF_BIT: u32 = 1 << 31;

#[derive(Clone, Copy, Debug)]
struct Node {
    /// The box of the photons' spheres.
    lo: [f32; 3],
    hi: [f32; 3],
    /// The smallest radius below it: the photons' positions lie within the
    /// box shrunk by it, which a short piece of ray must reach along its
    /// own direction (see [`in_slab`]).
    r_min: f32,
    /// Inner node: left child. Leaf: first photon | LEAF_BIT.
    a: u32,
    /// Inner node: right child. Leaf: photon count.
    b: u32,
}

/// The photons of the volume map, with radii, in a hierarchy for ray gathers.
pub struct BeamIndex {
    photons: Vec<BeamPhoton>,
    nodes: Vec<Node>,
    origin: DVec3,
    /// Low corner of the periodic area in local coordinates, and its side.
    area_lo: [f64; 2],
    side: f64,
    real: usize,
    /// The k the radii were sized for.
    pub k: usize,
}

impl std::fmt::Debug for BeamIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BeamIndex")
            .field("photons", &self.real)
            .field("with_copies", &self.photons.len())
            .field("k", &self.k)
            .finish()
    }
}

impl BeamIndex {
    /// Builds the index over `photons` (positions relative to `origin`, as in
    /// `map`, which the radii are searched in). Each photon's radius holds
    /// about `k` photons at the local density, no more than `max_radius` nor
    /// a quarter of the area's side.
    pub fn build(
        photons: &[StoredPhoton],
        map: &PhotonMap,
        area_center: [f64; 2],
        side: f64,
        k: usize,
        max_radius: f64,
    ) -> BeamIndex {
        let origin = map.origin();
        let h = side / 2.0;
        let area_lo = [area_center[0] - origin.x - h, area_center[1] - origin.y - h];
        let cap = max_radius.min(side / 4.0).max(1e-6);
        // Sorted twice (without and with the periodic copies), each time
        // dropping what is no longer needed: the build's peak is about
        // 70 bytes per photon, the index 37.
        let sorted = morton_sorted(photons);
        let radii = pilot_radii(&sorted, map, k.max(1), cap);
        let all: Vec<BeamPhoton> = sorted
            .into_iter()
            .zip(radii)
            .map(|(p, r)| BeamPhoton {
                photon: p,
                radius: r,
            })
            .collect();
        let real = all.len();
        let copies = if side.is_finite() && side > 0.0 {
            periodic_copies(&all, area_lo, side)
        } else {
            Vec::new()
        };
        let photons = morton_sorted_beams(all, copies);
        let nodes = build_nodes(&photons);
        BeamIndex {
            photons,
            nodes,
            origin,
            area_lo,
            side,
            real,
            k,
        }
    }

    /// Photons indexed (without the periodic copies).
    pub fn len(&self) -> usize {
        self.real
    }

    /// True when no photon is indexed.
    pub fn is_empty(&self) -> bool {
        self.real == 0
    }

    /// Heap bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.photons.len() * std::mem::size_of::<BeamPhoton>()
            + self.nodes.len() * std::mem::size_of::<Node>()
    }

    /// Calls `visit(photon, t, d²)` for every photon whose disc the ray
    /// `origin + t·dir`, 0 ≤ t < `t_end` (world coordinates, `dir` unit)
    /// pierces, with t where it projects onto the ray and d² its squared
    /// distance from it. Each photon is visited once (a periodic copy
    /// stands for its original across an edge of the area). The order is
    /// fixed, so sums over it do not depend on threads.
    pub fn gather(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_end: f64,
        mut visit: impl FnMut(&BeamPhoton, f64, f64),
    ) {
        if self.nodes.is_empty() || !(t_end > 0.0) || !origin.is_finite() || !dir.is_finite() {
            return;
        }
        let o = origin - self.origin;
        if !(self.side.is_finite() && self.side > 0.0) {
            self.gather_piece(o, dir, 0.0, t_end, &mut visit);
            return;
        }
        // Walk the periodic cells the ray crosses in x and y.
        let side = self.side;
        let cell = |v: f64, lo: f64| ((v - lo) / side).floor();
        let mut ix = cell(o.x, self.area_lo[0]);
        let mut iy = cell(o.y, self.area_lo[1]);
        let next = |i: f64, lo: f64, ov: f64, dv: f64| {
            if dv > 0.0 {
                (lo + (i + 1.0) * side - ov) / dv
            } else if dv < 0.0 {
                (lo + i * side - ov) / dv
            } else {
                f64::INFINITY
            }
        };
        let mut t = 0.0;
        for _ in 0..100_000 {
            let tx = next(ix, self.area_lo[0], o.x, dir.x);
            let ty = next(iy, self.area_lo[1], o.y, dir.y);
            let t1 = tx.min(ty).min(t_end).max(t);
            let shift = DVec3::new(ix * side, iy * side, 0.0);
            self.gather_piece(o - shift, dir, t, t1, &mut visit);
            if t1 >= t_end {
                return;
            }
            if tx <= ty {
                ix += dir.x.signum();
            }
            if ty <= tx {
                iy += dir.y.signum();
            }
            t = t1;
        }
    }

    /// Gathers over `[t0, t1)` of the ray `o + t·dir` in local coordinates.
    fn gather_piece(
        &self,
        o: DVec3,
        dir: DVec3,
        t0: f64,
        t1: f64,
        visit: &mut impl FnMut(&BeamPhoton, f64, f64),
    ) {
        if !(t1 > t0) {
            return;
        }
        let od = [o.x, o.y, o.z];
        let dd = [dir.x, dir.y, dir.z];
        let inv = dd.map(|d| if d != 0.0 { 1.0 / d } else { f64::INFINITY });
        let mut stack = [0u32; 64];
        let mut top = 1;
        stack[0] = (self.nodes.len() - 1) as u32;
        while top > 0 {
            top -= 1;
            let n = &self.nodes[stack[top] as usize];
            if !in_slab(o, dir, n, t0, t1) || !hits_box(&od, &dd, &inv, n, t0, t1) {
                continue;
            }
            if n.a & LEAF_BIT != 0 {
                let first = (n.a & !LEAF_BIT) as usize;
                for bp in &self.photons[first..first + n.b as usize] {
                    let p = bp.photon.local_position() - o;
                    let t = p.dot(dir);
                    if !(t >= t0 && t < t1) {
                        continue;
                    }
                    let d2 = (p.length_squared() - t * t).max(0.0);
                    let r = bp.radius as f64;
                    if d2 < r * r {
                        visit(bp, t, d2);
                    }
                }
            } else if top + 2 <= stack.len() {
                stack[top] = n.a;
                stack[top + 1] = n.b;
                top += 2;
            }
        }
    }
}

/// Whether some position in the node's box (shrunk by its least radius)
/// projects onto the ray within [t0, t1]: a photon is visited only where it
/// does, and the box of spheres alone lets a piece much shorter than the
/// radii meet every node within a radius of it, before or after.
fn in_slab(o: DVec3, dir: DVec3, n: &Node, t0: f64, t1: f64) -> bool {
    let r = n.r_min as f64;
    let lo = DVec3::new(n.lo[0] as f64, n.lo[1] as f64, n.lo[2] as f64) + r;
    let hi = DVec3::new(n.hi[0] as f64, n.hi[1] as f64, n.hi[2] as f64) - r;
    let c = 0.5 * (lo + hi) - o;
    let h = (0.5 * (hi - lo)).max(DVec3::ZERO);
    let (tc, reach) = (c.dot(dir), h.dot(dir.abs()));
    // A margin for the f32 box: it is widened by ~1e-6 of the coordinates.
    let eps = 1e-5 * (1.0 + c.abs().max_element());
    tc + reach + eps >= t0 && tc - reach - eps <= t1
}

/// Slab test of the ray against a node's box over [t0, t1].
fn hits_box(o: &[f64; 3], d: &[f64; 3], inv: &[f64; 3], n: &Node, t0: f64, t1: f64) -> bool {
    let (mut lo_t, mut hi_t) = (t0, t1);
    for a in 0..3 {
        let (lo, hi) = (n.lo[a] as f64, n.hi[a] as f64);
        if d[a] == 0.0 {
            if o[a] < lo || o[a] > hi {
                return false;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo - o[a]) * inv[a], (hi - o[a]) * inv[a]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        lo_t = lo_t.max(ta);
        hi_t = hi_t.min(tb);
        if lo_t > hi_t {
            return false;
        }
    }
    true
}

/// Photons in Morton order of their positions.
fn morton_sorted(v: &[StoredPhoton]) -> Vec<StoredPhoton> {
    morton_order(v.len(), |i| v[i].position)
        .into_iter()
        .map(|i| v[i as usize])
        .collect()
}

/// The photons of `a` then `b`, together in Morton order (without
/// concatenating them first: the index's build is its peak of memory).
fn morton_sorted_beams(a: Vec<BeamPhoton>, b: Vec<BeamPhoton>) -> Vec<BeamPhoton> {
    let at = |i: usize| if i < a.len() { &a[i] } else { &b[i - a.len()] };
    morton_order_cubic(a.len() + b.len(), |i| at(i).photon.position)
        .into_iter()
        .map(|i| *at(i as usize))
        .collect()
}

/// The indices 0..n sorted by the Morton key of `position(i)` over their
/// bounding box (ties by index, so the order is unique).
fn morton_order(n: usize, position: impl Fn(usize) -> [f32; 3]) -> Vec<u32> {
    let (lo, hi) = bounds((0..n).map(&position));
    let mut keyed: Vec<(u64, u32)> = (0..n)
        .map(|i| (morton_key(position(i), lo, hi), i as u32))
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// As [`morton_order`] over a cube (the box's largest side on every axis),
/// so that the cells of the order, and the hierarchy's leaves cut from it,
/// are cubes: over a harbour (224 m square, 10 m deep) per-axis cells are
/// flat tiles 3 m wide and 0.14 m thick, whose boxes a ray meets far more
/// often than the discs inside them.
fn morton_order_cubic(n: usize, position: impl Fn(usize) -> [f32; 3]) -> Vec<u32> {
    let (lo, hi) = bounds((0..n).map(&position));
    let side = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f32, f32::max);
    let hi = lo.map(|l| l + side);
    let mut keyed: Vec<(u64, u32)> = (0..n)
        .map(|i| (morton_key(position(i), lo, hi), i as u32))
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

fn bounds(points: impl Iterator<Item = [f32; 3]>) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

/// One radius per photon (in the given Morton order): the k-th neighbour
/// distance at a pilot photon of every run of [`PILOT_STRIDE`], scaled from
/// [`PILOT_K`] neighbours, at most `cap`.
fn pilot_radii(sorted: &[StoredPhoton], map: &PhotonMap, k: usize, cap: f64) -> Vec<f32> {
    let k0 = PILOT_K.min(k);
    let scale = (k as f64 / k0 as f64).cbrt();
    let origin = map.origin();
    sorted
        .par_chunks(PILOT_STRIDE)
        .flat_map_iter(|run| {
            let pilot = run[run.len() / 2].world_position(origin);
            let nb = map.nearest(pilot, k0, cap);
            let r = if nb.reached_k {
                (nb.radius * scale).min(cap)
            } else {
                cap
            };
            std::iter::repeat_n(r.max(1e-6) as f32, run.len())
        })
        .collect()
}

/// Copies of the photons whose discs reach across an edge of the periodic
/// area, shifted by the side (corners get three).
fn periodic_copies(all: &[BeamPhoton], lo: [f64; 2], side: f64) -> Vec<BeamPhoton> {
    let hi = [lo[0] + side, lo[1] + side];
    let mut out = Vec::new();
    for &bp in all {
        let p = bp.photon.position;
        let r = bp.radius as f64;
        // The shifts that bring a copy within reach of the area's far side.
        let shifts = |a: usize| -> Vec<f64> {
            let v = p[a] as f64;
            let mut s = vec![0.0];
            if v - r < lo[a] {
                s.push(side);
            }
            if v + r > hi[a] {
                s.push(-side);
            }
            s
        };
        let (sx, sy) = (shifts(0), shifts(1));
        if sx.len() == 1 && sy.len() == 1 {
            continue;
        }
        for &dx in &sx {
            for &dy in &sy {
                if dx == 0.0 && dy == 0.0 {
                    continue;
                }
                let mut c = bp;
                c.photon.position[0] = (p[0] as f64 + dx) as f32;
                c.photon.position[1] = (p[1] as f64 + dy) as f32;
                out.push(c);
            }
        }
    }
    out
}

/// The hierarchy: leaves of [`LEAF`] consecutive photons, then each level
/// pairs consecutive nodes (Morton order keeps them close), root last.
fn build_nodes(photons: &[BeamPhoton]) -> Vec<Node> {
    if photons.is_empty() {
        return Vec::new();
    }
    let mut nodes: Vec<Node> = photons
        .par_chunks(LEAF)
        .enumerate()
        .map(|(c, run)| {
            let mut n = Node {
                lo: [f32::INFINITY; 3],
                hi: [f32::NEG_INFINITY; 3],
                a: (c * LEAF) as u32 | LEAF_BIT,
                b: run.len() as u32,
                r_min: f32::INFINITY,
            };
            for bp in run {
                let r = bp.radius;
                n.r_min = n.r_min.min(r);
                for a in 0..3 {
                    // Widened by an ulp-scale margin so f32 rounding never
                    // drops a photon on the box's face.
                    let v = bp.photon.position[a];
                    let m = r + v.abs() * 1e-6;
                    n.lo[a] = n.lo[a].min(v - m);
                    n.hi[a] = n.hi[a].max(v + m);
                }
            }
            n
        })
        .collect();
    let (mut start, mut end) = (0, nodes.len());
    while end - start > 1 {
        let mut i = start;
        while i < end {
            if i + 1 < end {
                let (l, r) = (nodes[i], nodes[i + 1]);
                let mut n = Node {
                    lo: [0.0; 3],
                    hi: [0.0; 3],
                    a: i as u32,
                    b: (i + 1) as u32,
                    r_min: l.r_min.min(r.r_min),
                };
                for a in 0..3 {
                    n.lo[a] = l.lo[a].min(r.lo[a]);
                    n.hi[a] = l.hi[a].max(r.hi[a]);
                }
                nodes.push(n);
            } else {
                // An odd node out is carried up as it is.
                let n = nodes[i];
                nodes.push(n);
            }
            i += 2;
        }
        start = end;
        end = nodes.len();
    }
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;

    fn cloud(n: usize, side: f64, depth: f64, seed: u64) -> Vec<StoredPhoton> {
        let mut rng = Rng::new(seed, 0);
        (0..n)
            .map(|i| {
                let p = DVec3::new(
                    (rng.next_f64() - 0.5) * side,
                    (rng.next_f64() - 0.5) * side,
                    -rng.next_f64() * depth,
                );
                StoredPhoton::new(p, DVec3::ZERO, DVec3::Z, 1.0 + i as f64 * 1e-6, 0)
            })
            .collect()
    }

    /// A ray that crosses the periodic area's edges several times gathers
    /// exactly the photons a brute-force search over the periodic images
    /// finds (each once, with the same t and d²); so does a piece of ray
    /// much shorter than the radii (every other ray here), which the nodes'
    /// slab test prunes.
    #[test]
    fn gather_matches_brute_force_over_periodic_images() {
        let side = 4.0;
        let photons = cloud(4000, side, 3.0, 3);
        let map = PhotonMap::build(&photons, DVec3::ZERO).unwrap();
        let idx = BeamIndex::build(&photons, &map, [0.0, 0.0], side, 20, 0.6);
        assert_eq!(idx.len(), photons.len());
        let mut rng = Rng::new(5, 1);
        for ray in 0..40 {
            let o = DVec3::new(rng.next_f64() * 30.0 - 15.0, rng.next_f64() * 8.0, -0.2);
            let d = DVec3::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5, -0.3).normalize();
            let long = ray % 2 == 0;
            let t_end = if long {
                2.5 / -d.z
            } else {
                0.02 + 0.2 * rng.next_f64()
            };
            let mut got: Vec<(f64, f64)> = Vec::new();
            idx.gather(o, d, t_end, |_, t, d2| got.push((t, d2)));
            // Brute force: every photon's images within reach, with the
            // radius the index gave it (looked up by flux, which is unique).
            let radius_of = |flux: f32| {
                idx.photons
                    .iter()
                    .find(|b| b.photon.flux == flux)
                    .map(|b| b.radius as f64)
                    .unwrap()
            };
            let mut want: Vec<(f64, f64)> = Vec::new();
            for p in &photons {
                let r = radius_of(p.flux);
                for ix in -6..=6 {
                    for iy in -6..=6 {
                        let q = p.local_position()
                            + DVec3::new(ix as f64 * side, iy as f64 * side, 0.0)
                            - o;
                        let t = q.dot(d);
                        let d2 = (q.length_squared() - t * t).max(0.0);
                        if (0.0..t_end).contains(&t) && d2 < r * r {
                            want.push((t, d2));
                        }
                    }
                }
            }
            got.sort_by(|a, b| a.0.total_cmp(&b.0));
            want.sort_by(|a, b| a.0.total_cmp(&b.0));
            assert_eq!(got.len(), want.len(), "ray {ray}");
            assert!(
                !long || !want.is_empty(),
                "ray {ray} found nothing to compare"
            );
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g.0 - w.0).abs() < 1e-4 && (g.1 - w.1).abs() < 1e-4,
                    "ray {ray}"
                );
            }
        }
    }

    /// The radii hold about k photons: at a uniform density n the disc's
    /// ball holds k = n·4/3·π·r³ (within the pilot's noise).
    #[test]
    fn radii_follow_the_density() {
        let (side, depth, n) = (6.0, 6.0, 60_000);
        let photons = cloud(n, side, depth, 9);
        let map = PhotonMap::build(&photons, DVec3::ZERO).unwrap();
        let idx = BeamIndex::build(&photons, &map, [0.0, 0.0], side, 100, 1.5);
        let density = n as f64 / (side * side * depth);
        let want = (100.0 / (density * 4.0 / 3.0 * std::f64::consts::PI)).cbrt();
        // Median over photons away from the top and bottom faces.
        let mut r: Vec<f64> = idx
            .photons
            .iter()
            .filter(|b| b.photon.position[2] < -1.5 && b.photon.position[2] > -4.5)
            .map(|b| b.radius as f64)
            .collect();
        r.sort_by(f64::total_cmp);
        let med = r[r.len() / 2];
        assert!(
            (med / want - 1.0).abs() < 0.05,
            "median radius {med} vs {want}"
        );
    }

    /// Projected coordinates (an area 10⁶ m from the world origin) gather
    /// the same photons at the same t as the same scene at the origin, and
    /// a horizontal ray and a ray along an axis find their photons too.
    #[test]
    fn huge_coordinates_and_axis_rays_gather_alike() {
        let side = 4.0;
        let far = DVec3::new(1.0e6, -2.0e6, 0.0);
        let near_photons = cloud(3000, side, 3.0, 11);
        let far_photons: Vec<StoredPhoton> = near_photons
            .iter()
            .map(|p| StoredPhoton::new(p.local_position() + far, far, DVec3::Z, p.flux as f64, 0))
            .collect();
        let near_map = PhotonMap::build(&near_photons, DVec3::ZERO).unwrap();
        let far_map = PhotonMap::build(&far_photons, far).unwrap();
        let near = BeamIndex::build(&near_photons, &near_map, [0.0, 0.0], side, 20, 0.6);
        let far_idx = BeamIndex::build(&far_photons, &far_map, [far.x, far.y], side, 20, 0.6);
        for (o, d) in [
            (DVec3::new(-1.0, 0.3, -0.5), DVec3::X),
            (DVec3::new(0.2, -1.0, -1.5), DVec3::new(0.0, 1.0, 0.0)),
            (DVec3::new(0.1, 0.1, -0.01), DVec3::new(0.6, 0.8, 0.0)),
            (DVec3::new(0.0, 0.0, -0.2), -DVec3::Z),
        ] {
            let mut a = Vec::new();
            near.gather(o, d, 9.0, |_, t, _| a.push(t));
            let mut b = Vec::new();
            far_idx.gather(o + far, d, 9.0, |_, t, _| b.push(t));
            a.sort_by(f64::total_cmp);
            b.sort_by(f64::total_cmp);
            assert!(!a.is_empty(), "ray {o} {d} found nothing");
            assert_eq!(a.len(), b.len(), "ray {o} {d}");
            for (x, y) in a.iter().zip(&b) {
                assert!(x.is_finite() && (x - y).abs() < 1e-3, "{x} vs {y}");
            }
        }
    }
}
