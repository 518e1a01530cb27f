//! Irradiance on a shaped sea floor, from the photons that arrived there in
//! pass 1.
//!
//! A camera ray that ends on the floor needs E(x, λ) at one point, with no
//! averaging along the ray to hide noise. Two estimates split the work:
//! the total over all bands comes from the density of the k nearest floor
//! photons (Σ Φ / π r², spatial detail at the scale of r), and the spectral
//! shape comes from every floor photon that arrived at about the same depth
//! (thousands, so colour noise is small). Over a floor whose colour of
//! light is set mainly by the water above it, the depth fixes the shape; the
//! cost is that two points at one depth with differently filtered light
//! (shade of a ridge, a turbid patch) share a shape, while their totals still
//! differ. This is the floor's version of the two-step spectral collection.
//!
//! Where the sun's direct beam on the floor comes by next-event estimation
//! (sharp shadows, no noise), the photons that arrived straight from the sun
//! must not be counted again: a second estimate is built from the others
//! alone, its k nearest spread over the diffuse light's own density.
//!
//! Where the scene allows it, points on the floor itself read a cache
//! instead ([`crate::render::floor_cache`]: a depth profile times a smooth
//! horizontal ratio, far less noisy than the k nearest a search radius can
//! reach); objects' faces keep the k-nearest estimate.

use crate::render::floor_cache::{FloorCache, FloorCacheInputs, FloorCaches};
use crate::render::photon::StoredPhoton;
use crate::render::photon_map::{PhotonMap, PhotonMapError};
use glam::DVec3;

/// Depth bins of the spectral shape, m.
const BIN_M: f64 = 0.25;
/// Photons per band that a bin's shape is pooled from, at least (neighbour
/// bins are added until there are this many times the band count).
const MIN_PER_BAND: usize = 200;

/// The floor's photons and their depth-binned spectral shape: of all of
/// them, and of those that did not come straight from the sun.
pub struct FloorLight {
    all: FloorEstimate,
    /// None when no photon came straight from the sun (then `all` is it).
    diffuse: Option<FloorEstimate>,
    /// The floor's own points, when a cache was asked for and built.
    cache: Option<FloorCaches>,
}

/// One set of floor photons, indexed.
struct FloorEstimate {
    map: PhotonMap,
    min_depth: f64,
    /// Per bin, the fraction of the flux in each band.
    shape: Vec<Vec<f64>>,
}

impl FloorLight {
    /// Builds from the floor arrivals (direction = the floor's normal),
    /// stored relative to `origin`, over `nb` bands; with `cache`, also the
    /// floor cache for points on the floor.
    pub fn build(
        photons: &[StoredPhoton],
        origin: DVec3,
        nb: usize,
        cache: Option<&FloorCacheInputs>,
    ) -> Result<Self, PhotonMapError> {
        let all = FloorEstimate::build(photons, origin, nb)?;
        let diffuse = if photons.iter().any(StoredPhoton::is_direct) {
            let rest: Vec<StoredPhoton> =
                photons.iter().filter(|p| !p.is_direct()).copied().collect();
            Some(FloorEstimate::build(&rest, origin, nb)?)
        } else {
            None
        };
        let cache = cache.and_then(|inputs| FloorCaches::build(photons, inputs));
        Ok(FloorLight {
            all,
            diffuse,
            cache,
        })
    }

    /// The cache that points on the floor read (of all photons, or of those
    /// not straight from the sun), if one was built.
    pub fn cache(&self, without_direct_sun: bool) -> Option<&FloorCache> {
        let c = self.cache.as_ref()?;
        match (&c.diffuse, without_direct_sun) {
            (Some(d), true) => Some(d),
            _ => Some(&c.all),
        }
    }

    /// Photons stored.
    pub fn len(&self) -> usize {
        self.all.map.len()
    }

    /// Whether no photon reached the floor.
    pub fn is_empty(&self) -> bool {
        self.all.map.is_empty()
    }

    /// Irradiance at floor point `p` (area-wrapped, world coordinates) with
    /// upward normal `n`, per band in W m⁻² nm⁻¹ (`widths_nm` per band):
    /// the k nearest photons on faces turned the same way set the total,
    /// or on the floor itself (`on_floor`) the floor cache where there is
    /// one. With `without_direct_sun`, only the photons that did not arrive
    /// straight from the sun count (the caller adds the sun's beam itself).
    #[allow(clippy::too_many_arguments)]
    pub fn irradiance(
        &self,
        p: DVec3,
        n: DVec3,
        on_floor: bool,
        k: usize,
        max_radius: f64,
        widths_nm: &[f64],
        without_direct_sun: bool,
        out: &mut [f64],
    ) {
        if let (true, Some(c)) = (on_floor, self.cache(without_direct_sun)) {
            c.irradiance(p, widths_nm, out);
            return;
        }
        let e = match (&self.diffuse, without_direct_sun) {
            (Some(d), true) => d,
            _ => &self.all,
        };
        e.irradiance(p, n, k, max_radius, widths_nm, out);
    }
}

impl FloorEstimate {
    fn build(photons: &[StoredPhoton], origin: DVec3, nb: usize) -> Result<Self, PhotonMapError> {
        let map = PhotonMap::build(photons, origin)?;
        let depth = |p: &StoredPhoton| -p.world_position(origin).z;
        let (lo, hi) = photons
            .iter()
            .map(depth)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
                (a.min(d), b.max(d))
            });
        let bins = if lo.is_finite() {
            (((hi - lo) / BIN_M) as usize + 1).min(100_000)
        } else {
            1
        };
        let min_depth = if lo.is_finite() { lo } else { 0.0 };
        let mut flux = vec![vec![0.0; nb]; bins];
        let mut count = vec![0usize; bins];
        for p in photons {
            let i = (((depth(p) - min_depth) / BIN_M) as usize).min(bins - 1);
            if let Some(f) = flux[i].get_mut(p.band as usize) {
                *f += p.flux as f64;
                count[i] += 1;
            }
        }
        let need = MIN_PER_BAND * nb.max(1);
        let shape = (0..bins)
            .map(|i| {
                // Grow a window around bin i until it holds enough photons.
                let (mut a, mut b) = (i, i);
                let mut n = count[i];
                while n < need && (a > 0 || b + 1 < bins) {
                    if a > 0 {
                        a -= 1;
                        n += count[a];
                    }
                    if b + 1 < bins {
                        b += 1;
                        n += count[b];
                    }
                }
                let mut s = vec![0.0; nb];
                for row in &flux[a..=b] {
                    for (t, v) in s.iter_mut().zip(row) {
                        *t += v;
                    }
                }
                let total: f64 = s.iter().sum();
                if total > 0.0 {
                    s.iter_mut().for_each(|v| *v /= total);
                }
                s
            })
            .collect();
        Ok(FloorEstimate {
            map,
            min_depth,
            shape,
        })
    }

    fn irradiance(
        &self,
        p: DVec3,
        n: DVec3,
        k: usize,
        max_radius: f64,
        widths_nm: &[f64],
        out: &mut [f64],
    ) {
        let same_side = |ph: &StoredPhoton| {
            if ph.direction().dot(n) > 0.7 {
                1.0
            } else {
                0.0
            }
        };
        let area = |r: f64| std::f64::consts::PI * r * r;
        let total = self.map.estimate(p, k, max_radius, same_side, area).value;
        let i = (((-p.z - self.min_depth) / BIN_M).max(0.0) as usize).min(self.shape.len() - 1);
        for ((o, s), w) in out.iter_mut().zip(&self.shape[i]).zip(widths_nm) {
            *o = total * s / w;
        }
    }
}
