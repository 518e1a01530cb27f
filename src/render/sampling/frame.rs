//! Orthonormal frames around a unit vector.
//!
//! Why: the disk, cone and hemisphere samplers produce directions in a local
//! frame whose z axis is the sun direction or a surface normal; they need a
//! rotation to that axis that is continuous, branch-light and exact for every
//! input (including axes near ±z, where the textbook cross-product choice
//! degenerates). This is the construction of Duff, Burgess, Christensen,
//! Hery, Kensler, Liani & Villemin, "Building an Orthonormal Basis,
//! Revisited", JCGT 6(1), 2017 (listing 3), which is exact to rounding for all
//! unit inputs.

use glam::DVec3;

/// Two unit vectors `(t, b)` such that `(t, b, n)` is a right-handed
/// orthonormal basis. `n` must be unit length; a zero or non-finite `n` is
/// replaced by +z (documented clamp, no panic).
pub fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let n = if n.is_finite() && n.length_squared() > 0.0 {
        n.normalize()
    } else {
        DVec3::Z
    };
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = DVec3::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

/// Rotates a vector given in the local frame (z = `axis`) to world space.
pub fn local_to_world(axis: DVec3, local: DVec3) -> DVec3 {
    let (t, b) = orthonormal_basis(axis);
    let n = if axis.is_finite() && axis.length_squared() > 0.0 {
        axis.normalize()
    } else {
        DVec3::Z
    };
    t * local.x + b * local.y + n * local.z
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal_and_right_handed() {
        let dirs = [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(1e-12, 0.0, -1.0).normalize(),
            DVec3::new(0.3, -0.4, 0.866).normalize(),
            DVec3::new(-0.7, 0.1, -0.2).normalize(),
        ];
        for n in dirs {
            let (t, b) = orthonormal_basis(n);
            assert!((t.length() - 1.0).abs() < 1e-12);
            assert!((b.length() - 1.0).abs() < 1e-12);
            assert!(t.dot(b).abs() < 1e-12 && t.dot(n).abs() < 1e-12 && b.dot(n).abs() < 1e-12);
            assert!(
                (t.cross(b) - n).length() < 1e-12,
                "not right-handed for {n}"
            );
        }
        let (t, b) = orthonormal_basis(DVec3::ZERO);
        assert!((t.cross(b) - DVec3::Z).length() < 1e-12);
    }
}
