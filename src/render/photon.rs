//! The compact stored photon.
//!
//! Why compact: the photon map is the renderer's largest data structure
//! (millions of records, reused for every sensor), and density estimation is
//! memory-bound, so every byte per photon counts. A record holds what the
//! estimator `(1/V) Σ Φ_i β̃(ω_i→ω)` needs: position, incoming direction,
//! flux and band — plus the scattering order, which fits in padding that
//! would otherwise be wasted and lets validation isolate single scattering.
//!
//! **Local-origin rule.** Positions are stored as `f32` *relative to a local
//! origin* (a `DVec3` owned by the photon map, typically the centre of the
//! propagation area). Scenes may sit 10⁶ m from the world origin (projected
//! coordinates), where `f32` resolves only ~0.06 m; relative to a local
//! origin within a few km, `f32` resolves < 0.5 mm. Callers subtract the
//! origin in `f64` *before* rounding ([`StoredPhoton::new`] does it), and add
//! it back in `f64` when reading ([`StoredPhoton::world_position`]).
//!
//! **Direction** is the photon's direction of travel when it arrived (unit
//! vector, pointing along propagation), octahedral-encoded in 2 × 16 bits
//! (Cigolle, Donow, Evangelakos, Mara, McGuire & Meyer, "A Survey of
//! Efficient Representations for Independent Unit Vectors", JCGT 3(2), 2014):
//! worst-case angular error ≈ 4e-5 rad (4.3e-5 measured over 3·10⁵ random
//! directions with the "precise" nearest-of-four-neighbours encoder),
//! nearly uniform over the sphere, no trigonometry.
//!
//! **Memory accounting per photon.** A `StoredPhoton` is 24 bytes
//! (12 position + 4 direction + 4 flux + 2 band + 2 order). Inside the photon
//! map the position lives only in the k-d tree's leaves (12 bytes) next to
//! the tree's `u32` item index (4 bytes), and the other fields in a parallel
//! [`PhotonAttributes`] array (12 bytes): 28 bytes per photon, plus the
//! tree's stems and leaf extents (≈ 0.5–1 byte per photon for 32-point
//! leaves) — see `PhotonMap::memory_bytes`.

use glam::DVec3;

/// An incoming direction, octahedral-encoded: high 16 bits u, low 16 bits v.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[repr(transparent)]
pub struct OctDir(pub u32);

impl OctDir {
    /// Encodes a direction. It need not be normalised; a zero or non-finite
    /// vector encodes +z (documented clamp).
    pub fn encode(d: DVec3) -> Self {
        let l1 = d.x.abs() + d.y.abs() + d.z.abs();
        if !(l1.is_finite() && l1 > 0.0) {
            return Self::encode(DVec3::Z);
        }
        let (mut px, mut py) = (d.x / l1, d.y / l1);
        if d.z < 0.0 {
            let (ax, ay) = (px.abs(), py.abs());
            px = (1.0 - ay) * sign_nz(px);
            py = (1.0 - ax) * sign_nz(py);
        }
        // Of the four lattice neighbours of (px, py), keep the one decoding
        // closest to d ("precise" variant of Cigolle et al., §3.2): the error
        // bound then holds everywhere, including near the folded edges.
        let target = d / d.length();
        let fx = to_unorm_floor(px);
        let fy = to_unorm_floor(py);
        let mut best = OctDir(pack(fx, fy));
        let mut best_dot = f64::NEG_INFINITY;
        for qx in [fx, fx.saturating_add(1)] {
            for qy in [fy, fy.saturating_add(1)] {
                let cand = OctDir(pack(qx, qy));
                let dot = cand.decode().dot(target);
                if dot > best_dot {
                    best_dot = dot;
                    best = cand;
                }
            }
        }
        best
    }

    /// Decodes to a unit vector.
    pub fn decode(self) -> DVec3 {
        let u = (self.0 >> 16) as u16;
        let v = (self.0 & 0xFFFF) as u16;
        let px = u as f64 / 65535.0 * 2.0 - 1.0;
        let py = v as f64 / 65535.0 * 2.0 - 1.0;
        let z = 1.0 - px.abs() - py.abs();
        let (x, y) = if z < 0.0 {
            (
                (1.0 - py.abs()) * sign_nz(px),
                (1.0 - px.abs()) * sign_nz(py),
            )
        } else {
            (px, py)
        };
        DVec3::new(x, y, z).normalize()
    }
}

fn sign_nz(v: f64) -> f64 {
    if v >= 0.0 { 1.0 } else { -1.0 }
}

fn to_unorm_floor(p: f64) -> u16 {
    ((p.clamp(-1.0, 1.0) * 0.5 + 0.5) * 65535.0)
        .floor()
        .clamp(0.0, 65535.0) as u16
}

fn pack(u: u16, v: u16) -> u32 {
    ((u as u32) << 16) | v as u32
}

/// The bit of [`StoredPhoton::order`] marking a photon straight from a
/// light whose direct light the march adds by next-event estimation (the
/// sun; a lamp under water, or one above it on objects in the air).
pub const DIRECT: u16 = 0x8000;
/// The bits of [`StoredPhoton::order`] holding the scattering order.
pub const ORDER_MASK: u16 = 0x7FFF;

/// A photon record as pass 1 produces it and density estimation consumes it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct StoredPhoton {
    /// Position relative to the photon map's local origin, metres.
    pub position: [f32; 3],
    /// Direction of travel on arrival, octahedral-encoded.
    pub direction: OctDir,
    /// Band-integrated power carried, W.
    pub flux: f32,
    /// Index into the scene's band grid.
    pub band: u16,
    /// Number of scattering events up to this record (1 = single
    /// scattering) in the low 15 bits, saturating; 0 when not tracked. The
    /// top bit ([`DIRECT`]) marks a photon that came straight from such a
    /// light (no scattering, bottom or object on the way): its contribution
    /// is that light's single scattering, which a march can add exactly by
    /// next-event estimation instead.
    pub order: u16,
}

impl StoredPhoton {
    /// A record at world position `world`, stored relative to `origin`
    /// (subtracted in `f64` before rounding to `f32`).
    pub fn new(world: DVec3, origin: DVec3, direction: DVec3, flux: f64, band: u16) -> Self {
        let local = world - origin;
        StoredPhoton {
            position: [local.x as f32, local.y as f32, local.z as f32],
            direction: OctDir::encode(direction),
            flux: flux as f32,
            band,
            order: 0,
        }
    }

    /// The same record with its scattering order set (saturating at
    /// 15 bits; the direct mark is kept).
    pub fn with_order(mut self, order: u16) -> Self {
        self.order = (self.order & DIRECT) | order.min(ORDER_MASK);
        self
    }

    /// The same record marked as arrived straight from a light (see [`DIRECT`]).
    pub fn with_direct(mut self) -> Self {
        self.order |= DIRECT;
        self
    }

    /// Scattering events up to this record (1 = single scattering).
    pub fn scatter_order(&self) -> u16 {
        self.order & ORDER_MASK
    }

    /// True for a photon that arrived straight from a light (see [`DIRECT`]).
    pub fn is_direct(&self) -> bool {
        self.order & DIRECT != 0
    }

    /// Position relative to the local origin, as `f64`.
    pub fn local_position(&self) -> DVec3 {
        DVec3::new(
            self.position[0] as f64,
            self.position[1] as f64,
            self.position[2] as f64,
        )
    }

    /// World position, given the origin it was stored against.
    pub fn world_position(&self, origin: DVec3) -> DVec3 {
        origin + self.local_position()
    }

    /// Unit direction of travel on arrival.
    pub fn direction(&self) -> DVec3 {
        self.direction.decode()
    }

    /// The non-positional part, as the photon map stores it.
    pub fn attributes(&self) -> PhotonAttributes {
        PhotonAttributes {
            direction: self.direction,
            flux: self.flux,
            band: self.band,
            order: self.order,
        }
    }

    /// Reassembles a record from a tree point and its attributes.
    pub fn from_parts(position: [f32; 3], a: PhotonAttributes) -> Self {
        StoredPhoton {
            position,
            direction: a.direction,
            flux: a.flux,
            band: a.band,
            order: a.order,
        }
    }
}

/// The fields of a photon other than its position: what the photon map keeps
/// beside the k-d tree (which holds the positions), 12 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct PhotonAttributes {
    /// Direction of travel on arrival.
    pub direction: OctDir,
    /// Band-integrated power, W.
    pub flux: f32,
    /// Band index.
    pub band: u16,
    /// Scattering order.
    pub order: u16,
}

/// Bytes the k-d tree keeps per photon in its leaves: three `f32`
/// coordinates plus a `u32` item index.
pub const TREE_LEAF_BYTES_PER_PHOTON: usize = 3 * 4 + 4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;
    use crate::render::sampling::SphereSection;

    #[test]
    fn sizes() {
        assert_eq!(std::mem::size_of::<OctDir>(), 4);
        assert_eq!(std::mem::size_of::<StoredPhoton>(), 24);
        assert_eq!(std::mem::size_of::<PhotonAttributes>(), 12);
        // What the map keeps per photon: tree leaf entry + attributes.
        let per_photon = TREE_LEAF_BYTES_PER_PHOTON + std::mem::size_of::<PhotonAttributes>();
        assert_eq!(per_photon, 28);
        assert!(per_photon <= 32);
    }

    #[test]
    fn octahedral_error_below_1e_4_rad() {
        let sphere =
            SphereSection::new(0.0, std::f64::consts::PI, 0.0, std::f64::consts::TAU).unwrap();
        let mut r = Rng::new(17, 0);
        let mut worst = 0.0f64;
        let mut check = |d: DVec3| {
            let e = OctDir::encode(d).decode();
            // Angle via atan2(|a×b|, a·b): accurate for tiny angles.
            let ang = e.cross(d).length().atan2(e.dot(d));
            worst = worst.max(ang);
        };
        for _ in 0..300_000 {
            check(sphere.sample(r.next_2d()));
        }
        // Axes, octant diagonals, fold edges.
        for d in [
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
            DVec3::ONE.normalize(),
            -DVec3::ONE.normalize(),
            DVec3::new(1.0, 1.0, -1e-9).normalize(),
            DVec3::new(-1.0, 1e-9, -0.0).normalize(),
        ] {
            check(d);
        }
        eprintln!("octahedral worst error {worst:.3e} rad");
        assert!(worst < 1e-4, "worst {worst}");
        assert_eq!(OctDir::encode(DVec3::ZERO), OctDir::encode(DVec3::Z));
        assert!(OctDir::encode(DVec3::NAN).decode().is_finite());
    }

    #[test]
    fn local_origin_keeps_precision_far_from_world_origin() {
        let origin = DVec3::new(4.5e5, 5.1e6, 0.0);
        let world = origin + DVec3::new(123.456789, -987.654321, -3.25);
        let p = StoredPhoton::new(world, origin, DVec3::Z, 1.5, 3).with_order(2);
        let back = p.world_position(origin);
        // f32 relative to origin: |Δ| ≤ 1e3 · 6e-8 ≈ 6e-5 m.
        assert!(
            (back - world).length() < 1e-4,
            "{}",
            (back - world).length()
        );
        // Without the rule, f32 at 5e6 m would be off by up to 0.25 m.
        assert_eq!(p.band, 3);
        assert_eq!(p.order, 2);
        assert_eq!(StoredPhoton::from_parts(p.position, p.attributes()), p);
    }
}
