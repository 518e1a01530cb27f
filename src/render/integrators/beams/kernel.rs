//! The 2-D kernel of the beam radiance estimate and its boundary correction.
//!
//! A photon gathered by a ray counts with a kernel of its distance d to the
//! ray, normalised over the disc of radius r perpendicular to the ray. The
//! Epanechnikov kernel K(d) = 2/(π r²)·(1 − d²/r²) is used rather than the
//! flat 1/(π r²): it gives the same bias order with less variance (photons
//! at the rim, which come and go between neighbouring rays, weigh nothing).
//!
//! Near the surface or the bottom part of the disc lies outside the water,
//! where no photon can be, so the estimate there would be low by that part's
//! kernel mass. [`water_mass`] is the mass of the disc between two horizontal
//! planes; the estimate divides by it (the beam counterpart of the boundary
//! correction of the point estimate, docs/accuracy.md).

use std::f64::consts::PI;

/// K(d²) for a disc of radius² `r2`: 2/(π r²)·(1 − d²/r²), 0 outside.
pub fn epanechnikov_2d(d2: f64, r2: f64) -> f64 {
    if !(d2 < r2) || r2 <= 0.0 {
        return 0.0;
    }
    2.0 / (PI * r2) * (1.0 - d2 / r2)
}

/// The kernel's mass on one side of a chord: the fraction of K over the
/// disc lying at in-plane coordinate u ≤ x·r (x clamped to [−1, 1]). The
/// marginal of the 2-D Epanechnikov kernel along one axis is
/// (8 / 3π)·(1 − x²)^{3/2}, whose integral is closed form.
pub fn mass_below(x: f64) -> f64 {
    let x = x.clamp(-1.0, 1.0);
    let s = (1.0 - x * x).max(0.0).sqrt();
    let prim = x * (5.0 - 2.0 * x * x) * s / 8.0 + 3.0 / 8.0 * x.asin();
    (8.0 / (3.0 * PI) * (prim + 3.0 * PI / 16.0)).clamp(0.0, 1.0)
}

/// Mass of the kernel of radius `r` on the disc centred at depth `depth`
/// (m, positive down) perpendicular to a ray with vertical component
/// `dir_z`, that lies in the water between the surface (depth 0) and
/// `floor` (depth, may be infinite). A vertical ray's disc is horizontal:
/// all of it is in the water.
pub fn water_mass(depth: f64, floor: f64, r: f64, dir_z: f64) -> f64 {
    // Depth changes by s per unit in-plane distance along the disc's
    // steepest direction.
    let s = (1.0 - dir_z * dir_z).max(0.0).sqrt();
    let reach = s * r;
    if reach < 1e-12 || (reach <= depth && reach <= floor - depth) {
        return 1.0;
    }
    // In-plane coordinate u (toward depth): the surface at u = −depth/s,
    // the floor at u = (floor − depth)/s.
    let up = mass_below(-depth / (s * r));
    let down = if floor.is_finite() {
        mass_below((floor - depth) / (s * r))
    } else {
        1.0
    };
    (down - up).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel integrates to 1 over its disc, and the chord mass matches
    /// a direct quadrature of the kernel over the cut disc.
    #[test]
    fn kernel_and_chord_mass_agree_with_quadrature() {
        let r: f64 = 0.7;
        let n = 800;
        let h = 2.0 * r / n as f64;
        let mut total = 0.0;
        let cuts = [-0.9, -0.3, 0.0, 0.4, 0.95];
        let mut below = [0.0; 5];
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (-r + (i as f64 + 0.5) * h, -r + (j as f64 + 0.5) * h);
                let k = epanechnikov_2d(x * x + y * y, r * r) * h * h;
                total += k;
                for (c, b) in cuts.iter().zip(below.iter_mut()) {
                    if y <= c * r {
                        *b += k;
                    }
                }
            }
        }
        assert!((total - 1.0).abs() < 1e-4, "∫K = {total}");
        for (c, b) in cuts.iter().zip(below) {
            assert!(
                (mass_below(*c) - b).abs() < 2e-3,
                "cut {c}: {} vs {b}",
                mass_below(*c)
            );
        }
        assert_eq!(mass_below(-1.0), 0.0);
        assert!((mass_below(1.0) - 1.0).abs() < 1e-12);
        assert!((mass_below(0.0) - 0.5).abs() < 1e-12);
    }

    /// A horizontal ray at the surface has half its disc in the water; a
    /// vertical one all of it; a thin layer holds a small, positive share.
    #[test]
    fn water_mass_at_boundaries() {
        assert!((water_mass(0.0, f64::INFINITY, 1.0, 0.0) - 0.5).abs() < 1e-12);
        assert!((water_mass(0.0, 5.0, 1.0, 1.0) - 1.0).abs() < 1e-12);
        assert!((water_mass(3.0, 10.0, 1.0, 0.0) - 1.0).abs() < 1e-12);
        let thin = water_mass(0.05, 0.1, 1.0, 0.0);
        assert!(thin > 0.0 && thin < 0.2, "{thin}");
    }
}
