//! A bounding volume hierarchy over triangles, and the watertight ray/triangle
//! test it runs at the leaves.
//!
//! Why these choices:
//! - **Binned SAH** (16 bins; Wald, "On fast construction of SAH-based
//!   bounding volume hierarchies", 2007) builds in O(n log n) and traces
//!   about as fast as a full sweep for the few-thousand-triangle objects a
//!   harbour scene holds.
//! - **One flat node array** in depth-first order: the left child of node `i`
//!   is `i + 1`, so a node stores one index (the right child, or the first
//!   triangle of a leaf). Traversal needs no pointers and no allocation.
//! - **f64 throughout** and the **watertight** ray/triangle test of Woop,
//!   Benthin & Wald ("Watertight ray/triangle intersection", JCGT 2013): the
//!   edge functions of two triangles that share an edge are computed from the
//!   same sheared vertices and differ exactly in sign, so a ray through a
//!   shared edge or vertex is never reported by neither triangle. A photon
//!   that slipped through a pier's edge would appear inside a solid.
//! - Node boxes are **padded** by a tiny amount relative to the scene's size
//!   so the rounding of the slab test can never cull a box whose triangle
//!   the (exact-sign) triangle test would hit.

use glam::DVec3;

/// Triangles per leaf below which a node is not split.
const MIN_SPLIT: usize = 3;
/// Leaves larger than this are split even when the SAH prefers a leaf.
const MAX_LEAF: usize = 8;
/// Deepest tree built; the traversal stack holds this many entries.
const MAX_DEPTH: usize = 60;
/// SAH bins per axis.
const BINS: usize = 16;

/// One node of the flat hierarchy.
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: index of its first triangle. Interior: index of the right child
    /// (the left child is the next node).
    index: u32,
    /// Leaf: number of triangles (> 0). Interior: 0.
    count: u32,
    /// Interior: the split axis, to visit the nearer child first.
    axis: u8,
}

/// The hierarchy. It owns no triangles: [`Bvh::build`] reorders the caller's
/// triangle list so that each leaf's triangles are contiguous.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
}

/// A ray prepared for the watertight test: the axis permutation and shear
/// that map the direction onto +z, and the reciprocal direction for boxes.
pub struct Ray {
    org: DVec3,
    dir: DVec3,
    inv: DVec3,
    k: [usize; 3],
    shear: [f64; 3],
}

impl Ray {
    /// Prepares a ray. `dir` must be finite and non-zero.
    pub fn new(org: DVec3, dir: DVec3) -> Ray {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        // Keep the winding of the projected triangle (a mirror would flip
        // the signs of all edge functions, which the test allows anyway, but
        // keeping it makes `det` and the normal agree).
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Ray {
            org,
            dir,
            inv: DVec3::ONE / dir,
            k: [kx, ky, kz],
            shear: [dir[kx] / dir[kz], dir[ky] / dir[kz], 1.0 / dir[kz]],
        }
    }

    /// Parametric distance of the hit with triangle `(a, b, c)`, when it
    /// lies in `(t_min, t_max)`. Edges and vertices count as inside, the
    /// same way for every triangle that shares them.
    #[inline]
    pub fn triangle(&self, tri: &[DVec3; 3], t_min: f64, t_max: f64) -> Option<f64> {
        let [kx, ky, kz] = self.k;
        let [sx, sy, sz] = self.shear;
        let a = tri[0] - self.org;
        let b = tri[1] - self.org;
        let c = tri[2] - self.org;
        let ax = a[kx] - sx * a[kz];
        let ay = a[ky] - sy * a[kz];
        let bx = b[kx] - sx * b[kz];
        let by = b[ky] - sy * b[kz];
        let cx = c[kx] - sx * c[kz];
        let cy = c[ky] - sy * c[kz];
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let t = (u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz])) / det;
        (t > t_min && t < t_max).then_some(t)
    }

    /// Entry distance into the box `[lo, hi]` when the ray meets it within
    /// `[t_min, t_max]`. An axis the ray runs parallel to is decided by
    /// whether the origin lies in the slab (no 0·∞ NaN).
    #[inline]
    fn slab(&self, lo: DVec3, hi: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
        let mut near = t_min;
        let mut far = t_max;
        for i in 0..3 {
            if self.dir[i] == 0.0 {
                if self.org[i] < lo[i] || self.org[i] > hi[i] {
                    return None;
                }
                continue;
            }
            let t0 = (lo[i] - self.org[i]) * self.inv[i];
            let t1 = (hi[i] - self.org[i]) * self.inv[i];
            let (a, b) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
            near = near.max(a);
            far = far.min(b);
            if near > far {
                return None;
            }
        }
        Some(near)
    }
}

/// Bounds of one triangle.
fn tri_bounds(t: &[DVec3; 3]) -> (DVec3, DVec3) {
    (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

/// Half the surface area of a box (the SAH only compares ratios).
fn half_area(lo: DVec3, hi: DVec3) -> f64 {
    let d = (hi - lo).max(DVec3::ZERO);
    d.x * d.y + d.y * d.z + d.z * d.x
}

struct Builder<'a> {
    boxes: &'a [(DVec3, DVec3)],
    centroids: &'a [DVec3],
    nodes: Vec<Node>,
    pad: f64,
}

impl Builder<'_> {
    /// Builds the subtree over `idx` (whose triangles will occupy positions
    /// `first..first + idx.len()` of the reordered list); returns its node.
    fn build(&mut self, idx: &mut [u32], first: usize, depth: usize) -> usize {
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        let (mut clo, mut chi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for &i in idx.iter() {
            let (a, b) = self.boxes[i as usize];
            lo = lo.min(a);
            hi = hi.max(b);
            let c = self.centroids[i as usize];
            clo = clo.min(c);
            chi = chi.max(c);
        }
        let me = self.nodes.len();
        self.nodes.push(Node {
            lo: lo - DVec3::splat(self.pad),
            hi: hi + DVec3::splat(self.pad),
            index: first as u32,
            count: idx.len() as u32,
            axis: 0,
        });
        let n = idx.len();
        if n < MIN_SPLIT || depth >= MAX_DEPTH {
            return me;
        }
        let split = self.sah_split(idx, clo, chi, half_area(lo, hi));
        let (axis, mid) = match split {
            Some(s) => s,
            None if n <= MAX_LEAF => return me,
            None => {
                // No useful SAH split (or the SAH prefers a leaf) but the leaf
                // would be large: split at the median centroid of the widest
                // axis; any partition is correct, this one keeps depth log n.
                let axis = (chi - clo).max_position();
                idx.sort_unstable_by(|&a, &b| {
                    self.centroids[a as usize][axis].total_cmp(&self.centroids[b as usize][axis])
                });
                (axis, n / 2)
            }
        };
        let (left, right) = idx.split_at_mut(mid);
        self.build(left, first, depth + 1);
        let r = self.build(right, first + mid, depth + 1);
        let node = &mut self.nodes[me];
        node.index = r as u32;
        node.count = 0;
        node.axis = axis as u8;
        me
    }

    /// The binned-SAH split of `idx`, partitioned in place: `(axis, number
    /// on the left)`, or `None` when a leaf is cheaper or nothing separates.
    fn sah_split(
        &self,
        idx: &mut [u32],
        clo: DVec3,
        chi: DVec3,
        parent_area: f64,
    ) -> Option<(usize, usize)> {
        let n = idx.len();
        let mut best: Option<(f64, usize, usize)> = None; // cost, axis, bins left
        for axis in 0..3 {
            let ext = chi[axis] - clo[axis];
            if !(ext > 0.0) {
                continue;
            }
            let scale = BINS as f64 / ext;
            let mut counts = [0usize; BINS];
            let mut blo = [DVec3::INFINITY; BINS];
            let mut bhi = [DVec3::NEG_INFINITY; BINS];
            for &i in idx.iter() {
                let b = self.bin(i, axis, clo[axis], scale);
                counts[b] += 1;
                let (a, c) = self.boxes[i as usize];
                blo[b] = blo[b].min(a);
                bhi[b] = bhi[b].max(c);
            }
            // Sweep from the right, then from the left.
            let mut right_cost = [0.0; BINS];
            let (mut lo, mut hi, mut cnt) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0);
            for b in (1..BINS).rev() {
                lo = lo.min(blo[b]);
                hi = hi.max(bhi[b]);
                cnt += counts[b];
                right_cost[b] = if cnt > 0 {
                    half_area(lo, hi) * cnt as f64
                } else {
                    0.0
                };
            }
            let (mut lo, mut hi, mut cnt) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0);
            for b in 0..BINS - 1 {
                lo = lo.min(blo[b]);
                hi = hi.max(bhi[b]);
                cnt += counts[b];
                if cnt == 0 || cnt == n {
                    continue;
                }
                let cost = half_area(lo, hi) * cnt as f64 + right_cost[b + 1];
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, b + 1));
                }
            }
        }
        let (cost, axis, bins_left) = best?;
        // Traversal costs about one triangle test per node visited.
        let leaf_cost = n as f64 * parent_area;
        if n <= MAX_LEAF && cost + parent_area >= leaf_cost {
            return None;
        }
        let scale = BINS as f64 / (chi[axis] - clo[axis]);
        let mut mid = 0;
        for j in 0..n {
            if self.bin(idx[j], axis, clo[axis], scale) < bins_left {
                idx.swap(j, mid);
                mid += 1;
            }
        }
        (mid > 0 && mid < n).then_some((axis, mid))
    }

    #[inline]
    fn bin(&self, i: u32, axis: usize, lo: f64, scale: f64) -> usize {
        let x = (self.centroids[i as usize][axis] - lo) * scale;
        (x as usize).min(BINS - 1)
    }
}

impl Bvh {
    /// Builds the hierarchy and reorders `tris` to match it. The triangles
    /// must be finite; `tris` must hold fewer than 2³² of them.
    pub fn build(tris: &mut Vec<[DVec3; 3]>) -> Bvh {
        if tris.is_empty() {
            return Bvh { nodes: Vec::new() };
        }
        let boxes: Vec<(DVec3, DVec3)> = tris.iter().map(tri_bounds).collect();
        let centroids: Vec<DVec3> = boxes.iter().map(|(a, b)| (*a + *b) * 0.5).collect();
        let scale = boxes
            .iter()
            .map(|(a, b)| a.abs().max(b.abs()).max_element())
            .fold(0.0, f64::max);
        let mut idx: Vec<u32> = (0..tris.len() as u32).collect();
        let mut b = Builder {
            boxes: &boxes,
            centroids: &centroids,
            nodes: Vec::with_capacity(2 * tris.len() / MIN_SPLIT + 1),
            // Relative rounding of the slab test is ~1e-16; this pad covers
            // rays from 10⁶ scene sizes away.
            pad: 1e-10 * (1.0 + scale),
        };
        b.build(&mut idx, 0, 0);
        let nodes = b.nodes;
        *tris = idx.iter().map(|&i| tris[i as usize]).collect();
        Bvh { nodes }
    }

    /// Number of nodes (for tests and statistics).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The nearest triangle the ray hits with `t` in `(t_min, t_max)`:
    /// `(t, index into the reordered triangles)`. With `any`, returns the
    /// first hit found instead of the nearest.
    pub fn traverse(
        &self,
        tris: &[[DVec3; 3]],
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        any: bool,
    ) -> Option<(f64, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best: Option<(f64, u32)> = None;
        let mut t_far = t_max;
        let mut stack = [0u32; MAX_DEPTH + 2];
        let mut sp = 0;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if ray.slab(n.lo, n.hi, t_min, t_far).is_some() {
                if n.count > 0 {
                    let first = n.index as usize;
                    for (j, tri) in tris[first..first + n.count as usize].iter().enumerate() {
                        if let Some(t) = ray.triangle(tri, t_min, t_far) {
                            best = Some((t, (first + j) as u32));
                            if any {
                                return best;
                            }
                            t_far = t;
                        }
                    }
                } else {
                    // Visit the child on the near side of the split first:
                    // later hits then cull more of the far one.
                    let (near, far) = if ray.dir[n.axis as usize] < 0.0 {
                        (n.index as usize, node + 1)
                    } else {
                        (node + 1, n.index as usize)
                    };
                    stack[sp] = far as u32;
                    sp += 1;
                    node = near;
                    continue;
                }
            }
            if sp == 0 {
                return best;
            }
            sp -= 1;
            node = stack[sp] as usize;
        }
    }
}
