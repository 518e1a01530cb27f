//! Uniform sampling of a triangle facet.
//!
//! Why: mesh geometry (piers, hulls, bathymetry facets) is sampled by area,
//! e.g. to emit from or to place probe points on a facet. The square-root
//! map `s = √ξ1`, `p = (1−s) a + s(1−ξ2) b + s ξ2 c` (Turk, "Generating
//! random points in triangles", Graphics Gems 1990; Osada et al. 2002) is
//! area preserving: its Jacobian is constant (`2·area`), so uniform
//! unit-square samples give uniform points and stratification carries over.

use super::sphere_section::clamp01;
use glam::DVec3;

/// Barycentric weights `(w_a, w_b, w_c)` of the sample `u` under the
/// square-root map. They are non-negative and sum to 1.
pub fn triangle_barycentric(u: [f64; 2]) -> [f64; 3] {
    let s = clamp01(u[0]).sqrt();
    let v = clamp01(u[1]);
    [1.0 - s, s * (1.0 - v), s * v]
}

/// A point uniformly distributed by area on the triangle `(a, b, c)`.
/// Degenerate triangles return points on the segment/point they collapse to.
pub fn sample_triangle(a: DVec3, b: DVec3, c: DVec3, u: [f64; 2]) -> DVec3 {
    let [wa, wb, wc] = triangle_barycentric(u);
    a * wa + b * wb + c * wc
}

/// Area of the triangle `(a, b, c)`; the sampling density is `1 / area`.
pub fn triangle_area(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    0.5 * (b - a).cross(c - a).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;

    #[test]
    fn uniform_over_sixteen_congruent_subtriangles() {
        // Split the triangle into k² = 16 congruent sub-triangles (midpoint
        // subdivision twice). Each has area 1/16: equal expected counts.
        let (a, b, c) = (
            DVec3::new(1.0, 2.0, 0.5),
            DVec3::new(4.0, 2.5, -1.0),
            DVec3::new(2.0, 6.0, 3.0),
        );
        let k = 4usize;
        let n = 160_000;
        // Slot 2·(i·k + j) + {0 up, 1 down} for the cell (i, j) of the
        // scaled (β, γ) grid; valid: up with i + j ≤ k − 1, down with i + j ≤ k − 2.
        let mut counts = vec![0u64; 2 * k * k];
        let mut r = Rng::new(4, 4);
        // Recover barycentrics from the point independently of the sampler
        // (solve p − a = β (b − a) + γ (c − a) by least squares).
        let e1 = b - a;
        let e2 = c - a;
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let det = d11 * d22 - d12 * d12;
        for _ in 0..n {
            let p = sample_triangle(a, b, c, r.next_2d());
            let q = p - a;
            let (q1, q2) = (q.dot(e1), q.dot(e2));
            let beta = (d22 * q1 - d12 * q2) / det;
            let gamma = (d11 * q2 - d12 * q1) / det;
            assert!(beta >= -1e-9 && gamma >= -1e-9 && beta + gamma <= 1.0 + 1e-9);
            let (fb, fg) = (beta * k as f64, gamma * k as f64);
            let (i, j) = ((fb as usize).min(k - 1), (fg as usize).min(k - 1));
            let down = (fb - i as f64) + (fg - j as f64) >= 1.0;
            counts[2 * (i * k + j) + down as usize] += 1;
        }
        let e = n as f64 / (k * k) as f64;
        let mut x = 0.0;
        let mut cells = 0;
        for i in 0..k {
            for j in 0..k {
                for down in [0usize, 1] {
                    let c = counts[2 * (i * k + j) + down];
                    let valid = if down == 0 { i + j < k } else { i + j + 1 < k };
                    if valid {
                        x += (c as f64 - e).powi(2) / e;
                        cells += 1;
                    } else {
                        // Only rounding at the hypotenuse can land here.
                        assert!(c <= 2, "cell ({i},{j},{down}) outside the triangle: {c}");
                    }
                }
            }
        }
        assert_eq!(cells, k * k);
        // 15 dof: p = 1e-5 at ≈ 48.
        assert!(x < 48.0, "chi2 {x}, counts {counts:?}");
        assert!((triangle_area(a, b, c) - 0.5 * e1.cross(e2).length()).abs() < 1e-12);
    }

    #[test]
    fn mean_is_centroid() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X * 3.0, DVec3::Y * 2.0);
        let n = 100_000;
        let mut r = Rng::new(5, 5);
        let mut m = DVec3::ZERO;
        for _ in 0..n {
            m += sample_triangle(a, b, c, r.next_2d());
        }
        m /= n as f64;
        let centroid = (a + b + c) / 3.0;
        // Var of x for uniform triangle ≤ 3²/18 → se ≤ 0.0023; 5 se.
        assert!((m - centroid).length() < 0.012, "{m} vs {centroid}");
    }
}
