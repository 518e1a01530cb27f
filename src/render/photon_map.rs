//! The photon map: stored photons in a k-d tree, and the density estimators
//! pass 2 evaluates on it.
//!
//! Why a k-d tree independent of geometry: the map depends only on sources
//! and scene, so it is built once and queried for every sensor position
//! (Goodenough et al. 2006). Positions live in a kiddo 6
//! `ImmutableKdTree<f32, 3>` (leaves hold 3 × f32 + a u32 item); the other
//! fields live in a parallel `Vec<PhotonAttributes>` indexed by that item.
//! Before building, photons are sorted along a Morton (Z-order) curve, so
//! the attribute array is in spatial order too: the photons of one query sit
//! in a few cache lines of it instead of being scattered over the whole array.
//!
//! Estimators (all return finite numbers, 0 when nothing is found):
//! * [`PhotonMap::estimate`]: `Σ Φ_i w_i / V`, with `w_i` from a caller
//!   callback (the phase function `β̃(ω_i→ω)` of the photon's band) and `V`
//!   from a volume callback (the full ball `4/3 π r³`, or the boundary-cut
//!   volume of `boundary::effective_volume`).
//! * [`PhotonMap::estimate_spectral`]: the two-step spectral collection
//!   (DESIGN §1): a core k-nearest search over all bands fixes the radius
//!   and the total (weighted) flux density; an expanded fixed-radius search
//!   gives the relative spectral shape; band estimate = core total × shape.
//!   With s bands this needs k photons per query, not s·k, and keeps the
//!   search local.
//!
//! **The k−1 rule.** When the search stops at the k-th neighbour, that
//! photon lies *on* the sphere by construction; counting it biases the
//! estimate high by k/(k−1) (for a Poisson cloud `ρ V(r_k)` is Gamma(k, 1)
//! distributed and `E[(k−1)/V(r_k)] = ρ` exactly). So the k-th photon sets
//! the radius and is left out of the sum. When fewer than k photons lie
//! within the maximum radius, the estimate is the plain fixed-radius one:
//! all found photons over `V(r_max)`, also unbiased.

use crate::render::photon::{PhotonAttributes, StoredPhoton, TREE_LEAF_BYTES_PER_PHOTON};
use glam::DVec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZero;
use thiserror::Error;

/// Why a photon map could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PhotonMapError {
    /// A photon has a non-finite position or flux.
    #[error("photon {index} has a non-finite position or flux")]
    NonFinite {
        /// Index in the input slice.
        index: usize,
    },
    /// More photons than a `u32` item index can address.
    #[error("too many photons for one map: {0} (max {max})", max = u32::MAX)]
    TooMany(usize),
    /// The k-d tree rejected the input.
    #[error("k-d tree construction failed: {0}")]
    Tree(String),
}

/// A photon found by a query, with its squared distance (m²) to the query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Found {
    /// The photon (position relative to the map's origin).
    pub photon: StoredPhoton,
    /// Squared distance to the query point, m².
    pub dist2: f64,
}

/// Result of a k-nearest search.
#[derive(Clone, Debug, PartialEq)]
pub struct Neighbourhood {
    /// Photons found, nearest first.
    pub photons: Vec<Found>,
    /// Radius actually used: the distance to the k-th photon if k were
    /// found within the maximum radius, else the maximum radius.
    pub radius: f64,
    /// True when k photons were found (the radius is the k-th distance).
    pub reached_k: bool,
}

/// A density estimate and what it was computed from.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DensityEstimate {
    /// `Σ Φ_i w_i / V` (W m⁻³ times the weight's unit); 0 when nothing found.
    pub value: f64,
    /// Search radius used, m.
    pub radius: f64,
    /// Volume the sum was divided by, m³.
    pub volume: f64,
    /// Photons summed (k − 1 when the k-th set the radius).
    pub n_photons: usize,
}

/// Parameters of the two-step spectral collection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectralQuery {
    /// Photons in the core search (over all bands). 0 = fixed radius.
    pub k_core: usize,
    /// Largest core radius, m.
    pub max_radius: f64,
    /// Expanded radius / core radius, clamped to ≥ 1.
    pub expansion: f64,
    /// Half-width, in bands, of the triangular kernel the spectral shape is
    /// smoothed with (0 = none): density estimation in wavelength as well as
    /// in space. Each photon's flux is spread over its band and K
    /// neighbours on each side with weights ∝ K + 1 − |j| (renormalised at
    /// the ends of the band grid, so no flux is lost); with K = 1 the noise
    /// of a band's shape falls to 0.61 of the unsmoothed one, at the cost of
    /// blurring spectral features narrower than about 2 bands.
    pub band_kernel: usize,
}

/// Statistics of a two-step spectral estimate; the per-band values go to the
/// caller's output slice.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SpectralEstimate {
    /// Core estimate over all bands (the sum of the per-band outputs, unless
    /// the expanded search found no weight, in which case outputs are 0).
    pub core: DensityEstimate,
    /// Expanded search radius, m.
    pub expanded_radius: f64,
    /// Photons in the expanded search.
    pub n_expanded: usize,
}

/// The photon map.
pub struct PhotonMap {
    /// `None` for an empty map (queries then return nothing).
    tree: Option<ImmutableKdTree<f32, 3>>,
    attrs: Vec<PhotonAttributes>,
    origin: DVec3,
    n_bands: usize,
}

impl std::fmt::Debug for PhotonMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhotonMap")
            .field("photons", &self.attrs.len())
            .field("origin", &self.origin)
            .field("n_bands", &self.n_bands)
            .finish()
    }
}

impl PhotonMap {
    /// Builds the map. `photons` hold positions relative to `origin` (see the
    /// local-origin rule in [`crate::render::photon`]). Non-finite positions
    /// or fluxes are rejected. An empty slice gives an empty map.
    pub fn build(photons: &[StoredPhoton], origin: DVec3) -> Result<Self, PhotonMapError> {
        if photons.len() >= u32::MAX as usize {
            return Err(PhotonMapError::TooMany(photons.len()));
        }
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (index, p) in photons.iter().enumerate() {
            if !(p.position.iter().all(|c| c.is_finite()) && p.flux.is_finite()) {
                return Err(PhotonMapError::NonFinite { index });
            }
            for a in 0..3 {
                lo[a] = lo[a].min(p.position[a]);
                hi[a] = hi[a].max(p.position[a]);
            }
        }
        let n_bands = photons
            .iter()
            .map(|p| p.band as usize + 1)
            .max()
            .unwrap_or(0);
        if photons.is_empty() {
            return Ok(PhotonMap {
                tree: None,
                attrs: Vec::new(),
                origin,
                n_bands,
            });
        }
        // Morton order (21 bits per axis over the bounding box).
        let mut keyed: Vec<(u64, u32)> = photons
            .iter()
            .enumerate()
            .map(|(i, p)| (morton_key(p.position, lo, hi), i as u32))
            .collect();
        keyed.sort_unstable();
        let points: Vec<[f32; 3]> = keyed
            .iter()
            .map(|&(_, i)| photons[i as usize].position)
            .collect();
        let attrs: Vec<PhotonAttributes> = keyed
            .iter()
            .map(|&(_, i)| photons[i as usize].attributes())
            .collect();
        drop(keyed);
        let tree = ImmutableKdTree::<f32, 3>::new_from_slice(&points)
            .map_err(|e| PhotonMapError::Tree(format!("{e:?}")))?;
        Ok(PhotonMap {
            tree: Some(tree),
            attrs,
            origin,
            n_bands,
        })
    }

    /// Number of photons.
    pub fn len(&self) -> usize {
        self.attrs.len()
    }

    /// True when the map holds no photon.
    pub fn is_empty(&self) -> bool {
        self.attrs.is_empty()
    }

    /// The local origin positions are relative to.
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// One more than the largest band index stored (0 for an empty map).
    pub fn n_bands(&self) -> usize {
        self.n_bands
    }

    /// Heap bytes held by the map (estimate of kiddo's internals from its
    /// documented layout): per photon 16 bytes of tree leaf (3 × f32 + u32
    /// item) + 12 bytes of attributes; per leaf a 16-byte extent record; per
    /// stem one f32 in an Eytzinger array of the next power of two ≥ the leaf
    /// count; plus the struct itself. Tile alignment padding (< 4 bytes per
    /// leaf) is ignored.
    pub fn memory_bytes(&self) -> usize {
        let n = self.attrs.len();
        let (leaves, stems) = match &self.tree {
            Some(t) => {
                let l = t.leaf_count();
                (l, l.next_power_of_two())
            }
            None => (0, 0),
        };
        std::mem::size_of::<Self>()
            + n * (TREE_LEAF_BYTES_PER_PHOTON + std::mem::size_of::<PhotonAttributes>())
            + leaves * 16
            + stems * std::mem::size_of::<f32>()
    }

    /// [`memory_bytes`](Self::memory_bytes) per photon (0 for an empty map).
    pub fn bytes_per_photon(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.memory_bytes() as f64 / self.len() as f64
        }
    }

    fn local(&self, q: DVec3) -> [f32; 3] {
        let l = q - self.origin;
        [l.x as f32, l.y as f32, l.z as f32]
    }

    /// What every query starts from: the tree, the query point in map
    /// coordinates and the squared radius; None for an empty map, a
    /// non-finite point or a radius that finds nothing (already sanitised).
    fn query_at(&self, q: DVec3, radius: f64) -> Option<(&ImmutableKdTree<f32, 3>, [f32; 3], f32)> {
        let tree = self.tree.as_ref()?;
        if !q.is_finite() || radius <= 0.0 {
            return None;
        }
        Some((tree, self.local(q), (radius * radius) as f32))
    }

    /// The `k` nearest photons to world point `q` within `max_radius`,
    /// nearest first. `k == 0`, a non-finite point or a non-positive radius
    /// find nothing (radius reported as `max(max_radius, 0)`).
    pub fn nearest(&self, q: DVec3, k: usize, max_radius: f64) -> Neighbourhood {
        let max_radius = sanitize_radius(max_radius);
        let empty = Neighbourhood {
            photons: Vec::new(),
            radius: max_radius,
            reached_k: false,
        };
        // More than the map holds cannot be found (and kiddo sizes buffers by k).
        let (Some((tree, ql, r2)), Some(kk)) = (
            self.query_at(q, max_radius),
            NonZero::new(k.min(self.attrs.len())),
        ) else {
            return empty;
        };
        // kiddo 6.3's `nearest_n(..).with_points()` falls back to scanning
        // the whole tree (≈ 200 queries/s at 1e5 photons), so the k nearest
        // are found without points, and their positions are then collected
        // by one fixed-radius visit (fast path) at the k-th distance, inflated
        // by 1e-5 so f32 rounding cannot drop the k-th photon.
        let res = tree
            .query(&ql)
            .nearest_n::<SquaredEuclidean<f32>>(kk)
            .within(r2)
            .execute();
        let Some(last) = res.last() else {
            return empty;
        };
        let reach = last.distance * (1.0 + 1e-5) + f32::MIN_POSITIVE;
        let mut slots: Vec<(u32, u32)> = res
            .iter()
            .enumerate()
            .map(|(j, r)| (r.item, j as u32))
            .collect();
        slots.sort_unstable();
        // Fallback position (never expected to be used): the query point.
        let mut pos = vec![ql; res.len()];
        tree.query(&ql)
            .within::<SquaredEuclidean<f32>>(reach)
            .unsorted()
            .with_points()
            .visit(|r| {
                if let Ok(ix) = slots.binary_search_by_key(&r.item, |e| e.0) {
                    pos[slots[ix].1 as usize] = r.point;
                }
            });
        let photons: Vec<Found> = res
            .iter()
            .zip(pos)
            .map(|(r, p)| Found {
                photon: StoredPhoton::from_parts(p, self.attrs[r.item as usize]),
                dist2: r.distance as f64,
            })
            .collect();
        let reached_k = photons.len() >= k;
        let radius = if reached_k {
            photons
                .last()
                .map_or(max_radius, |f| f.dist2.sqrt().min(max_radius))
        } else {
            max_radius
        };
        Neighbourhood {
            photons,
            radius,
            reached_k,
        }
    }

    /// All photons within `radius` of world point `q`, in no particular order.
    pub fn within(&self, q: DVec3, radius: f64) -> Vec<Found> {
        let mut out = Vec::new();
        self.visit_within(q, radius, |f| out.push(f));
        out
    }

    /// Calls `visit` for every photon within `radius` of `q` (no allocation).
    pub fn visit_within(&self, q: DVec3, radius: f64, mut visit: impl FnMut(Found)) {
        let Some((tree, ql, r2)) = self.query_at(q, sanitize_radius(radius)) else {
            return;
        };
        tree.query(&ql)
            .within::<SquaredEuclidean<f32>>(r2)
            .unsorted()
            .with_points()
            .visit(|r| {
                visit(Found {
                    photon: StoredPhoton::from_parts(r.point, self.attrs[r.item as usize]),
                    dist2: r.distance as f64,
                })
            });
    }

    /// Calls `visit` for every photon within `radius` of `q`, placed at `q`:
    /// the estimates' weights read no position, and leaving it in the tree
    /// is faster.
    fn visit_at_query(&self, q: DVec3, radius: f64, mut visit: impl FnMut(&StoredPhoton)) {
        let Some((tree, ql, r2)) = self.query_at(q, sanitize_radius(radius)) else {
            return;
        };
        tree.query(&ql)
            .within::<SquaredEuclidean<f32>>(r2)
            .unsorted()
            .visit(|r| visit(&StoredPhoton::from_parts(ql, self.attrs[r.item as usize])));
    }

    /// Density estimate at `q`: `Σ Φ_i · weight(photon_i) / volume(r)` over
    /// the `k` nearest photons within `max_radius`, with the k−1 rule (module
    /// docs). `k == 0` gives the fixed-radius estimate over all photons
    /// within `max_radius`.
    ///
    /// `weight` is e.g. the phase function β̃(ω_i→ω) for the photon's band;
    /// it sees each photon's direction, flux, band and order, but not its
    /// position (left in the k-d tree, which is faster: the photon reads as
    /// lying at `q`); negative or non-finite weights count as 0. `volume(r)` is the search
    /// volume for radius r (e.g. `4/3 π r³` or the boundary-cut volume); a
    /// non-positive or non-finite volume gives 0. The radius is floored at
    /// `1e-9 · max_radius` so coincident photons cannot divide by zero.
    pub fn estimate<W, V>(
        &self,
        q: DVec3,
        k: usize,
        max_radius: f64,
        weight: W,
        volume: V,
    ) -> DensityEstimate
    where
        W: Fn(&StoredPhoton) -> f64,
        V: Fn(f64) -> f64,
    {
        let (sum, n, radius) = self.core_sum(q, k, max_radius, &weight);
        finish_estimate(sum, n, radius, max_radius, &volume)
    }

    /// Sum of `Φ w` over the core set; returns (sum, count, radius).
    fn core_sum<W: Fn(&StoredPhoton) -> f64>(
        &self,
        q: DVec3,
        k: usize,
        max_radius: f64,
        weight: &W,
    ) -> (f64, usize, f64) {
        let max_radius = sanitize_radius(max_radius);
        if k == 0 {
            let (mut sum, mut n) = (0.0, 0);
            self.visit_at_query(q, max_radius, |photon| {
                sum += photon.flux as f64 * clean_weight(weight(photon));
                n += 1;
            });
            return (sum, n, max_radius);
        }
        // The k nearest by index and distance only: the weights read no
        // position, so the tree's second visit that fetches them is spared.
        let (Some((tree, ql, r2)), Some(kk)) = (
            self.query_at(q, max_radius),
            NonZero::new(k.min(self.attrs.len())),
        ) else {
            return (0.0, 0, max_radius);
        };
        let res = tree
            .query(&ql)
            .nearest_n::<SquaredEuclidean<f32>>(kk)
            .within(r2)
            .execute();
        let reached_k = res.len() >= k;
        let (used, radius) = match res.last() {
            Some(last) if reached_k => (
                &res[..res.len() - 1],
                (last.distance as f64).sqrt().min(max_radius),
            ),
            _ => (&res[..], max_radius),
        };
        let sum = used
            .iter()
            .map(|r| {
                let photon = StoredPhoton::from_parts(ql, self.attrs[r.item as usize]);
                photon.flux as f64 * clean_weight(weight(&photon))
            })
            .sum();
        (sum, used.len(), radius)
    }

    /// Two-step spectral collection at `q` (module docs). Writes the band
    /// estimates to `out` (`out[b]` for band `b`; photons of bands ≥
    /// `out.len()` are ignored in both steps) and returns the statistics.
    /// `weight` and `volume` are as in [`estimate`](Self::estimate).
    pub fn estimate_spectral<W, V>(
        &self,
        q: DVec3,
        query: &SpectralQuery,
        weight: W,
        volume: V,
        out: &mut [f64],
    ) -> SpectralEstimate
    where
        W: Fn(&StoredPhoton) -> f64,
        V: Fn(f64) -> f64,
    {
        out.iter_mut().for_each(|v| *v = 0.0);
        let nb = out.len();
        let w = |p: &StoredPhoton| {
            if (p.band as usize) < nb {
                weight(p)
            } else {
                0.0
            }
        };
        let (sum, n, radius) = self.core_sum(q, query.k_core, query.max_radius, &w);
        let core = finish_estimate(sum, n, radius, query.max_radius, &volume);
        let expansion = if query.expansion.is_finite() {
            query.expansion.max(1.0)
        } else {
            1.0
        };
        let r_exp = core.radius * expansion;
        let mut stats = SpectralEstimate {
            core,
            expanded_radius: r_exp,
            n_expanded: 0,
        };
        if core.value == 0.0 || nb == 0 {
            return stats;
        }
        if nb == 1 {
            // One band: the core search alone gives the estimate (the plan's
            // `spectral_collection` is off), no expanded search.
            out[0] = core.value;
            return stats;
        }
        // Step 2: relative spectral shape from the expanded ball.
        let mut n_exp = 0;
        self.visit_at_query(q, r_exp, |photon| {
            let b = photon.band as usize;
            if b < nb {
                out[b] += photon.flux as f64 * clean_weight(weight(photon));
            }
            n_exp += 1;
        });
        stats.n_expanded = n_exp;
        smooth_bands(out, query.band_kernel);
        let total: f64 = out.iter().sum();
        if total > 0.0 && total.is_finite() {
            let scale = core.value / total;
            out.iter_mut().for_each(|v| *v *= scale);
        } else {
            out.iter_mut().for_each(|v| *v = 0.0);
        }
        stats
    }
}

/// Spreads each band's value over its neighbours with the triangular
/// kernel of half-width `k` (see [`SpectralQuery::band_kernel`]); the sum
/// is unchanged.
pub(crate) fn smooth_bands(v: &mut [f64], k: usize) {
    let nb = v.len();
    if k == 0 || nb < 2 {
        return;
    }
    let k = k.min(nb - 1) as isize;
    let src = v.to_vec();
    v.iter_mut().for_each(|x| *x = 0.0);
    for (b, &x) in src.iter().enumerate() {
        if x == 0.0 {
            continue;
        }
        let range = (-k..=k).filter(|j| (0..nb as isize).contains(&(b as isize + j)));
        let norm: f64 = range.clone().map(|j| (k + 1 - j.abs()) as f64).sum();
        for j in range {
            v[(b as isize + j) as usize] += x * (k + 1 - j.abs()) as f64 / norm;
        }
    }
}

fn sanitize_radius(r: f64) -> f64 {
    if r.is_finite() && r > 0.0 {
        // Beyond f32 range the squared radius would overflow: clamp.
        r.min(1e18)
    } else {
        0.0
    }
}

fn clean_weight(w: f64) -> f64 {
    if w.is_finite() && w > 0.0 { w } else { 0.0 }
}

fn finish_estimate<V: Fn(f64) -> f64>(
    sum: f64,
    n: usize,
    radius: f64,
    max_radius: f64,
    volume: &V,
) -> DensityEstimate {
    let max_radius = sanitize_radius(max_radius);
    let radius = radius.max(1e-9 * max_radius);
    if n == 0 || radius <= 0.0 {
        return DensityEstimate {
            value: 0.0,
            radius,
            volume: 0.0,
            n_photons: n,
        };
    }
    let v = volume(radius);
    let value = if v.is_finite() && v > 0.0 && sum.is_finite() {
        sum / v
    } else {
        0.0
    };
    DensityEstimate {
        value,
        radius,
        volume: if v.is_finite() { v } else { 0.0 },
        n_photons: n,
    }
}

/// Volume of the full ball of radius `r`, `4/3 π r³`: the volume callback
/// away from boundaries.
pub fn ball_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Interleaves the top 21 bits of each normalised coordinate.
pub(crate) fn morton_key(p: [f32; 3], lo: [f32; 3], hi: [f32; 3]) -> u64 {
    let mut key = 0u64;
    for a in 0..3 {
        let ext = (hi[a] - lo[a]) as f64;
        let t = if ext > 0.0 {
            ((p[a] - lo[a]) as f64 / ext).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = (t * ((1u64 << 21) - 1) as f64) as u64;
        key |= spread3(q) << a;
    }
    key
}

/// Spreads the low 21 bits of `v` to every third bit.
fn spread3(v: u64) -> u64 {
    let mut x = v & 0x1F_FFFF;
    x = (x | x << 32) & 0x001F_0000_0000_FFFF;
    x = (x | x << 16) & 0x001F_0000_FF00_00FF;
    x = (x | x << 8) & 0x100F_00F0_0F00_F00F;
    x = (x | x << 4) & 0x10C3_0C30_C30C_30C3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// Timings of [`bench_queries`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QueryBench {
    /// Photons in the map.
    pub n_photons: usize,
    /// k of the k-nearest queries.
    pub k: usize,
    /// Seconds to build the map (Morton sort + tree).
    pub build_s: f64,
    /// k-nearest density estimates per second, one thread.
    pub queries_per_s: f64,
    /// Two-step spectral estimates (expansion 1.5, 30 bands) per second, one thread.
    pub spectral_queries_per_s: f64,
    /// Map memory per photon, bytes.
    pub bytes_per_photon: f64,
}

/// Builds a map of `n_photons` uniform random photons (unit density per m³
/// in a cube, 30 bands) and times `n_queries` k-nearest estimates and
/// spectral estimates at random interior points, on the calling thread.
/// For `shoal bench`; deterministic input (fixed seed).
pub fn bench_queries(n_photons: usize, k: usize, n_queries: usize) -> QueryBench {
    use crate::render::rng::Rng;
    let side = (n_photons.max(1) as f64).cbrt();
    let photons: Vec<StoredPhoton> = (0..n_photons)
        .map(|i| {
            let mut r = Rng::new(0xBE4C, i as u64);
            let p = DVec3::new(r.next_f64(), r.next_f64(), r.next_f64()) * side;
            StoredPhoton::new(p, DVec3::ZERO, DVec3::Z, 1.0, (r.next_below(30)) as u16)
        })
        .collect();
    let t0 = std::time::Instant::now();
    let map = match PhotonMap::build(&photons, DVec3::ZERO) {
        Ok(m) => m,
        Err(_) => {
            return QueryBench {
                n_photons,
                k,
                build_s: 0.0,
                queries_per_s: 0.0,
                spectral_queries_per_s: 0.0,
                bytes_per_photon: 0.0,
            };
        }
    };
    let build_s = t0.elapsed().as_secs_f64();
    drop(photons);
    let queries: Vec<DVec3> = (0..n_queries)
        .map(|i| {
            let mut r = Rng::new(0xBE4D, i as u64);
            (DVec3::new(r.next_f64(), r.next_f64(), r.next_f64()) * 0.8 + 0.1) * side
        })
        .collect();
    // Unit density: the k-th neighbour lies at ≈ (3k / 4π)^(1/3); allow 3×.
    let max_r = 3.0 * (3.0 * k.max(1) as f64 / (4.0 * std::f64::consts::PI)).cbrt();
    let t1 = std::time::Instant::now();
    let mut acc = 0.0;
    for &q in &queries {
        acc += map.estimate(q, k, max_r, |_| 1.0, ball_volume).value;
    }
    let dt = t1.elapsed().as_secs_f64().max(1e-12);
    let sq = SpectralQuery {
        k_core: k,
        max_radius: max_r,
        expansion: 1.5,
        band_kernel: 0,
    };
    let mut out = vec![0.0; 30];
    let t2 = std::time::Instant::now();
    for &q in &queries {
        map.estimate_spectral(q, &sq, |_| 1.0, ball_volume, &mut out);
        acc += out[0];
    }
    let dt2 = t2.elapsed().as_secs_f64().max(1e-12);
    std::hint::black_box(acc);
    QueryBench {
        n_photons,
        k,
        build_s,
        queries_per_s: n_queries as f64 / dt,
        spectral_queries_per_s: n_queries as f64 / dt2,
        bytes_per_photon: map.bytes_per_photon(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;

    /// A uniform Poisson-like cloud: `n` photons in the cube [0, side)³,
    /// fluxes 1, bands drawn with probabilities `band_p`.
    fn cloud(n: usize, side: f64, band_p: &[f64], seed: u64) -> Vec<StoredPhoton> {
        let cum: Vec<f64> = band_p
            .iter()
            .scan(0.0, |s, p| {
                *s += p;
                Some(*s)
            })
            .collect();
        (0..n)
            .map(|i| {
                let mut r = Rng::new(seed, i as u64);
                let p = DVec3::new(r.next_f64(), r.next_f64(), r.next_f64()) * side;
                let u = r.next_f64() * cum.last().unwrap();
                let band = cum.iter().position(|&c| u < c).unwrap_or(cum.len() - 1);
                StoredPhoton::new(p, DVec3::ZERO, DVec3::Z, 1.0, band as u16)
            })
            .collect()
    }

    #[test]
    fn knn_density_of_uniform_cloud_is_unbiased() {
        // 200 000 photons in a 20 m cube: ρ = 25 m⁻³. For the k−1 estimator
        // (k−1)/V(r_k), ρV ~ Gamma(k): E = ρ, sd = ρ/√(k−2). Queries on a grid
        // 1.5 m apart (> 2 r_k, mean r_k ≈ 0.65 m) see (almost always) disjoint photons, so the mean of
        // N is a mean of independent estimates with se ρ/√((k−2)N).
        let side: f64 = 20.0;
        let n = 200_000;
        let rho = n as f64 / side.powi(3);
        let map = PhotonMap::build(&cloud(n, side, &[1.0], 1), DVec3::ZERO).unwrap();
        let k = 30;
        let mut vals = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                for l in 0..10 {
                    let q = DVec3::new(i as f64, j as f64, l as f64) * 1.5 + 3.0;
                    let e = map.estimate(q, k, 5.0, |_| 1.0, ball_volume);
                    assert_eq!(e.n_photons, k - 1);
                    assert!(e.radius < 1.0);
                    vals.push(e.value);
                }
            }
        }
        let nq = vals.len();
        let mean = vals.iter().sum::<f64>() / nq as f64;
        let se = rho / (((k - 2) * nq) as f64).sqrt();
        eprintln!("knn density mean {mean:.3} expected {rho} se {se:.3}");
        assert!(
            (mean - rho).abs() < 4.0 * se,
            "mean {mean} vs {rho} (se {se})"
        );
        // The naive k/V estimator is biased by k/(k−1) (3.4 %, ≈ 5.8 se here):
        // the test can tell the two apart.
        assert!((mean * k as f64 / (k - 1) as f64 - rho) > 3.0 * se);
    }

    #[test]
    fn fixed_radius_density_and_within() {
        let side: f64 = 10.0;
        let n = 50_000;
        let rho = n as f64 / side.powi(3);
        let photons = cloud(n, side, &[1.0], 3);
        let map = PhotonMap::build(&photons, DVec3::ZERO).unwrap();
        let q = DVec3::splat(5.0);
        let r = 1.5;
        // Independent count by brute force.
        let brute = photons
            .iter()
            .filter(|p| (p.local_position() - q).length_squared() <= r * r)
            .count();
        let w = map.within(q, r);
        assert_eq!(w.len(), brute);
        // Poisson: count ~ ρV ± √(ρV).
        let e = map.estimate(q, 0, r, |_| 1.0, ball_volume);
        assert_eq!(e.n_photons, brute);
        let expect = rho;
        let se = (rho / ball_volume(r)).sqrt();
        assert!(
            (e.value - expect).abs() < 5.0 * se,
            "{} vs {expect}",
            e.value
        );
    }

    #[test]
    fn nearest_matches_brute_force_and_reports_radius() {
        let photons = cloud(5_000, 10.0, &[1.0, 1.0], 4);
        let map = PhotonMap::build(&photons, DVec3::ZERO).unwrap();
        let q = DVec3::new(3.3, 4.4, 5.5);
        let mut d: Vec<f64> = photons
            .iter()
            .map(|p| (p.local_position() - q).length_squared())
            .collect();
        d.sort_by(|a, b| a.total_cmp(b));
        let nb = map.nearest(q, 10, 100.0);
        assert!(nb.reached_k);
        assert_eq!(nb.photons.len(), 10);
        for (f, &e) in nb.photons.iter().zip(&d) {
            assert!((f.dist2 - e).abs() < 1e-4 * e.max(1.0));
        }
        assert!((nb.radius - d[9].sqrt()).abs() < 1e-4);
        // Max radius below the 10th distance: fewer found, radius = max.
        let rmax = (d[4].sqrt() + d[5].sqrt()) / 2.0;
        let nb = map.nearest(q, 10, rmax);
        assert_eq!(nb.photons.len(), 5);
        assert!(!nb.reached_k);
        assert_eq!(nb.radius, rmax);
        // Found photons carry their attributes.
        let f = nb.photons[0];
        let orig = photons
            .iter()
            .find(|p| p.position == f.photon.position)
            .expect("photon position not in input");
        assert_eq!(*orig, f.photon);
    }

    #[test]
    fn spectral_two_step_is_unbiased() {
        // Known per-band densities: total ρ = 25 m⁻³ split 0.5 / 0.3 / 0.2.
        let p = [0.5, 0.3, 0.2];
        let side: f64 = 20.0;
        let n = 200_000;
        let rho = n as f64 / side.powi(3);
        let map = PhotonMap::build(&cloud(n, side, &p, 5), DVec3::ZERO).unwrap();
        let sq = SpectralQuery {
            k_core: 20,
            max_radius: 5.0,
            expansion: 2.0,
            band_kernel: 0,
        };
        // Queries on a grid 2.4 m apart (≈ 2 r_exp, mean r_exp ≈ 1.15 m): nearly independent.
        let mut sums = [0.0; 3];
        let mut sq_sums = [0.0; 3];
        let mut out = [0.0; 3];
        let mut nq = 0;
        for i in 0..6 {
            for j in 0..6 {
                for l in 0..6 {
                    let q = DVec3::new(i as f64, j as f64, l as f64) * 2.4 + 4.0;
                    let st = map.estimate_spectral(q, &sq, |_| 1.0, ball_volume, &mut out);
                    assert!(st.n_expanded > sq.k_core);
                    assert!(st.expanded_radius < 1.6);
                    assert!((out.iter().sum::<f64>() - st.core.value).abs() < 1e-9 * st.core.value);
                    for b in 0..3 {
                        sums[b] += out[b];
                        sq_sums[b] += out[b] * out[b];
                    }
                    nq += 1;
                }
            }
        }
        for b in 0..3 {
            let mean = sums[b] / nq as f64;
            let var = sq_sums[b] / nq as f64 - mean * mean;
            let se = (var / nq as f64).sqrt();
            let expect = rho * p[b];
            eprintln!("band {b}: {mean:.3} expected {expect:.3} se {se:.3}");
            assert!(
                (mean - expect).abs() < 4.0 * se,
                "band {b}: {mean} vs {expect}"
            );
        }
    }

    #[test]
    fn weight_callback_scales_estimate() {
        // Weight = 2 for band 1, 0 for band 0: estimate = 2 ρ_1 on average.
        let map = PhotonMap::build(&cloud(100_000, 10.0, &[0.5, 0.5], 7), DVec3::ZERO).unwrap();
        let rho1 = 100_000.0 / 1000.0 * 0.5;
        let e = map.estimate(
            DVec3::splat(5.0),
            0,
            2.0,
            |p| if p.band == 1 { 2.0 } else { 0.0 },
            ball_volume,
        );
        let se = 2.0 * (rho1 / ball_volume(2.0)).sqrt();
        assert!((e.value - 2.0 * rho1).abs() < 5.0 * se, "{}", e.value);
        // Negative / NaN weights count as zero, never NaN out.
        let e = map.estimate(DVec3::splat(5.0), 10, 2.0, |_| f64::NAN, ball_volume);
        assert_eq!(e.value, 0.0);
        let e = map.estimate(DVec3::splat(5.0), 10, 2.0, |_| -1.0, ball_volume);
        assert_eq!(e.value, 0.0);
    }

    #[test]
    fn empty_and_far_queries_are_finite_zero() {
        let empty = PhotonMap::build(&[], DVec3::ZERO).unwrap();
        assert!(empty.is_empty());
        let e = empty.estimate(DVec3::ZERO, 50, 1.0, |_| 1.0, ball_volume);
        assert_eq!(e.value, 0.0);
        assert!(empty.within(DVec3::ZERO, 1.0).is_empty());
        let mut out = [1.0; 4];
        let s = empty.estimate_spectral(
            DVec3::ZERO,
            &SpectralQuery {
                k_core: 5,
                max_radius: 1.0,
                expansion: 2.0,
                band_kernel: 0,
            },
            |_| 1.0,
            ball_volume,
            &mut out,
        );
        assert_eq!(out, [0.0; 4]);
        assert_eq!(s.core.value, 0.0);

        let map = PhotonMap::build(&cloud(1000, 1.0, &[1.0], 8), DVec3::ZERO).unwrap();
        let far = DVec3::splat(1e6);
        let e = map.estimate(far, 50, 1.0, |_| 1.0, ball_volume);
        assert_eq!(e.value, 0.0);
        assert_eq!(e.n_photons, 0);
        let s = map.estimate_spectral(
            far,
            &SpectralQuery {
                k_core: 5,
                max_radius: 1.0,
                expansion: 2.0,
                band_kernel: 0,
            },
            |_| 1.0,
            ball_volume,
            &mut out,
        );
        assert_eq!(out, [0.0; 4]);
        assert!(s.core.value == 0.0);
        // k beyond the map size: all photons, no huge allocation.
        let nb = map.nearest(DVec3::splat(0.5), usize::MAX, 10.0);
        assert_eq!(nb.photons.len(), 1000);
        assert!(!nb.reached_k);
        // Degenerate arguments.
        for (q, k, r) in [
            (DVec3::NAN, 5, 1.0),
            (DVec3::ZERO, 5, f64::NAN),
            (DVec3::ZERO, 5, -1.0),
            (DVec3::ZERO, 0, 0.0),
        ] {
            let e = map.estimate(q, k, r, |_| 1.0, ball_volume);
            assert!(e.value.is_finite() && e.value == 0.0);
        }
        // Volume callback returning garbage.
        let e = map.estimate(DVec3::splat(0.5), 5, 1.0, |_| 1.0, |_| 0.0);
        assert_eq!(e.value, 0.0);
        let e = map.estimate(DVec3::splat(0.5), 5, 1.0, |_| 1.0, |_| f64::NAN);
        assert_eq!(e.value, 0.0);
    }

    #[test]
    fn one_photon_and_coincident_photons() {
        let one = [StoredPhoton::new(
            DVec3::new(0.1, 0.0, 0.0),
            DVec3::ZERO,
            DVec3::Z,
            2.0,
            0,
        )];
        let map = PhotonMap::build(&one, DVec3::ZERO).unwrap();
        // k = 50 but one photon within max radius 1: Φ / V(1).
        let e = map.estimate(DVec3::ZERO, 50, 1.0, |_| 1.0, ball_volume);
        assert!((e.value - 2.0 / ball_volume(1.0)).abs() < 1e-6);
        // k = 1: the one photon sets the radius and is excluded → 0.
        let e = map.estimate(DVec3::ZERO, 1, 1.0, |_| 1.0, ball_volume);
        assert_eq!(e.value, 0.0);
        // Many photons at the query point: finite.
        let same: Vec<_> = (0..10)
            .map(|_| StoredPhoton::new(DVec3::ZERO, DVec3::ZERO, DVec3::Z, 1.0, 0))
            .collect();
        let map = PhotonMap::build(&same, DVec3::ZERO).unwrap();
        let e = map.estimate(DVec3::ZERO, 5, 1.0, |_| 1.0, ball_volume);
        assert!(e.value.is_finite() && e.value > 0.0);
    }

    #[test]
    fn build_rejects_non_finite_and_far_origin_works() {
        let mut ps = cloud(10, 1.0, &[1.0], 9);
        ps[3].position[1] = f32::NAN;
        assert_eq!(
            PhotonMap::build(&ps, DVec3::ZERO).unwrap_err(),
            PhotonMapError::NonFinite { index: 3 }
        );
        let mut ps = cloud(10, 1.0, &[1.0], 9);
        ps[4].flux = f32::INFINITY;
        assert!(PhotonMap::build(&ps, DVec3::ZERO).is_err());
        // A scene 1e6 m from the world origin, queried in world coordinates.
        let origin = DVec3::new(1e6, -2e6, 0.0);
        let world = origin + DVec3::new(0.25, 0.5, -0.75);
        let map = PhotonMap::build(
            &[StoredPhoton::new(world, origin, DVec3::X, 1.0, 2)],
            origin,
        )
        .unwrap();
        let nb = map.nearest(world + DVec3::new(1e-3, 0.0, 0.0), 1, 1.0);
        assert_eq!(nb.photons.len(), 1);
        assert!((nb.radius - 1e-3).abs() < 1e-6, "{}", nb.radius);
        assert_eq!(map.n_bands(), 3);
    }

    #[test]
    fn memory_accounting() {
        let map = PhotonMap::build(&cloud(100_000, 10.0, &[1.0], 10), DVec3::ZERO).unwrap();
        let bpp = map.bytes_per_photon();
        eprintln!("bytes per photon {bpp:.2}");
        assert!((28.0..=32.0).contains(&bpp), "{bpp}");
    }

    #[test]
    fn morton_spread_interleaves() {
        assert_eq!(spread3(0b1), 0b1);
        assert_eq!(spread3(0b11), 0b1001);
        assert_eq!(spread3(0x1F_FFFF).count_ones(), 21);
        assert_eq!(spread3(0x1F_FFFF), 0x1249_2492_4924_9249);
    }
}

#[cfg(test)]
mod bench {
    /// `cargo test --release -- --ignored --nocapture bench_1m`
    #[test]
    #[ignore]
    fn bench_1m() {
        let b = super::bench_queries(1_000_000, 50, 100_000);
        eprintln!("{b:?}");
    }
}
