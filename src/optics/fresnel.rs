//! Fresnel reflection and refraction at a flat interface between two
//! non-absorbing media (air/water either way).
//!
//! Unpolarised reflectance is the mean of the s and p reflectances from the
//! Fresnel equations (M. Born, E. Wolf, *Principles of Optics*, 7th ed., §1.5.2,
//! Eqs. 20–21; Mobley 1994, *Light and Water*, §4.2):
//!
//!   r_s = (n₁cos θᵢ − n₂cos θₜ)/(n₁cos θᵢ + n₂cos θₜ),
//!   r_p = (n₂cos θᵢ − n₁cos θₜ)/(n₂cos θᵢ + n₁cos θₜ),   R = (r_s² + r_p²)/2,
//!
//! with Snell's law n₁ sin θᵢ = n₂ sin θₜ; beyond the critical angle
//! θ_c = asin(n₂/n₁) (only for n₁ > n₂, e.g. water → air at 48.6°) R = 1.
//! Transmittance is T = 1 − R (no absorption in the interface). Radiance crossing
//! the interface obeys the n² law L₂/n₂² = T L₁/n₁² (Mobley 1994, Eq. 4.13),
//! because the solid angle is compressed by (n₁/n₂)² cos θᵢ/cos θₜ.
//!
//! Indices must be positive and finite; where one is not, the interface is
//! treated as a perfect reflector (R = 1, no transmitted direction), so energy is
//! still conserved and nothing panics. Cosines are taken in absolute value and
//! clamped to [0, 1].

use glam::DVec3;

fn valid(n1: f64, n2: f64) -> bool {
    n1 > 0.0 && n2 > 0.0 && n1.is_finite() && n2.is_finite()
}

fn clamp_cos(c: f64) -> f64 {
    if c.is_nan() { 0.0 } else { c.abs().min(1.0) }
}

/// cos θₜ of the refracted ray for incidence cos θᵢ from n₁ into n₂; None beyond
/// the critical angle (total internal reflection) or for invalid indices.
pub fn cos_transmitted(cos_i: f64, n1: f64, n2: f64) -> Option<f64> {
    if !valid(n1, n2) {
        return None;
    }
    let c = clamp_cos(cos_i);
    let eta = n1 / n2;
    let sin2_i = (1.0 - c) * (1.0 + c);
    let sin2_t = eta * eta * sin2_i;
    if sin2_t > 1.0 {
        None
    } else {
        Some(((1.0 - sin2_t).max(0.0)).sqrt())
    }
}

/// Unpolarised Fresnel reflectance for light in medium n₁ incident on n₂ at
/// cos θᵢ (the angle between the ray and the normal, either orientation).
pub fn reflectance(cos_i: f64, n1: f64, n2: f64) -> f64 {
    let Some(ct) = cos_transmitted(cos_i, n1, n2) else {
        return 1.0;
    };
    let ci = clamp_cos(cos_i);
    let rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
    let rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
    let r = 0.5 * (rs * rs + rp * rp);
    if r.is_finite() {
        r.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Unpolarised Fresnel transmittance T = 1 − R (energy, not radiance).
pub fn transmittance(cos_i: f64, n1: f64, n2: f64) -> f64 {
    1.0 - reflectance(cos_i, n1, n2)
}

/// Critical angle θ_c = asin(n₂/n₁) in radians, for n₁ > n₂; None otherwise.
pub fn critical_angle(n1: f64, n2: f64) -> Option<f64> {
    if valid(n1, n2) && n1 > n2 {
        Some((n2 / n1).asin())
    } else {
        None
    }
}

/// Mirror reflection of the propagation direction `d` about the normal `n`
/// (either orientation, unit length): d − 2(d·n)n.
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - 2.0 * d.dot(n) * n
}

/// Refracted propagation direction for a ray travelling along unit `d` from
/// medium n₁ into n₂ through a surface with unit normal `n` (either
/// orientation). None for total internal reflection or invalid indices.
/// Standard vector form of Snell's law: t = η d + (η cos θᵢ − cos θₜ) n̂ with
/// n̂ facing the incident side and η = n₁/n₂.
pub fn refract(d: DVec3, n: DVec3, n1: f64, n2: f64) -> Option<DVec3> {
    let mut nn = n;
    let mut cos_i = -d.dot(nn);
    if cos_i < 0.0 {
        nn = -nn;
        cos_i = -cos_i;
    }
    let cos_t = cos_transmitted(cos_i.min(1.0), n1, n2)?;
    let eta = n1 / n2;
    let t = eta * d + (eta * cos_i.min(1.0) - cos_t) * nn;
    t.try_normalize()
}

/// Radiance gain across the interface apart from the Fresnel loss:
/// L₂ = T (n₂/n₁)² L₁, so this returns (n₂/n₁)² (1 for invalid indices).
pub fn radiance_n2_factor(n1: f64, n2: f64) -> f64 {
    if valid(n1, n2) {
        (n2 / n1) * (n2 / n1)
    } else {
        1.0
    }
}

/// Radiance transmitted from n₁ into n₂ at incidence cos θᵢ:
/// L₂ = T(θᵢ) (n₂/n₁)² L₁ (Mobley 1994, Eq. 4.13). Zero beyond the critical angle.
pub fn transmitted_radiance(l1: f64, cos_i: f64, n1: f64, n2: f64) -> f64 {
    transmittance(cos_i, n1, n2) * radiance_n2_factor(n1, n2) * l1
}

#[cfg(test)]
mod tests {
    use super::*;

    const NW: f64 = 1.34;

    /// Independent form: R_s = sin²(θᵢ−θₜ)/sin²(θᵢ+θₜ), R_p = tan²(θᵢ−θₜ)/tan²(θᵢ+θₜ).
    fn fresnel_trig(theta_i: f64, n1: f64, n2: f64) -> f64 {
        let theta_t = (n1 / n2 * theta_i.sin()).asin();
        let rs = ((theta_i - theta_t).sin() / (theta_i + theta_t).sin()).powi(2);
        let rp = ((theta_i - theta_t).tan() / (theta_i + theta_t).tan()).powi(2);
        0.5 * (rs + rp)
    }

    #[test]
    fn normal_incidence_is_exact_both_ways() {
        let e = ((1.0 - NW) / (1.0 + NW)).powi(2);
        assert!((reflectance(1.0, 1.0, NW) - e).abs() < 1e-15);
        assert!((reflectance(1.0, NW, 1.0) - e).abs() < 1e-15);
        assert!((reflectance(-1.0, 1.0, NW) - e).abs() < 1e-15);
        // 0.0211118… for n = 1.34
        assert!((e - 0.021_111_8).abs() < 1e-7);
    }

    #[test]
    fn oblique_incidence_matches_trigonometric_form() {
        for deg in [10.0, 30.0, 45.0, 60.0, 80.0, 89.0, 89.999] {
            let th: f64 = f64::to_radians(deg);
            let a = reflectance(th.cos(), 1.0, NW);
            let b = fresnel_trig(th, 1.0, NW);
            assert!((a - b).abs() < 1e-10, "air→water {deg}°: {a} vs {b}");
            assert!((a + transmittance(th.cos(), 1.0, NW) - 1.0).abs() < 1e-12);
        }
        for deg in [10.0, 30.0, 45.0, 48.0] {
            let th: f64 = f64::to_radians(deg);
            let a = reflectance(th.cos(), NW, 1.0);
            let b = fresnel_trig(th, NW, 1.0);
            assert!((a - b).abs() < 1e-10, "water→air {deg}°: {a} vs {b}");
        }
        // Grazing air→water: R → 1.
        let g = reflectance(f64::to_radians(89.999).cos(), 1.0, NW);
        assert!(g > 0.999 && g < 1.0, "{g}");
        assert_eq!(reflectance(0.0, 1.0, NW), 1.0);
    }

    #[test]
    fn total_internal_reflection_beyond_the_critical_angle() {
        let tc = critical_angle(NW, 1.0).unwrap();
        assert!((tc - (1.0 / NW).asin()).abs() < 1e-15);
        assert!((tc.to_degrees() - 48.268).abs() < 0.001); // asin(1/1.34)
        let above = reflectance((tc + 1e-9).cos(), NW, 1.0);
        assert_eq!(above, 1.0);
        assert_eq!(transmittance((tc + 1e-9).cos(), NW, 1.0), 0.0);
        let below = reflectance((tc - 1e-9).cos(), NW, 1.0);
        assert!(below.is_finite() && below < 1.0 && below > 0.99, "{below}");
        assert!(critical_angle(1.0, NW).is_none());
        assert!(cos_transmitted((tc + 1e-9).cos(), NW, 1.0).is_none());
    }

    #[test]
    fn refraction_obeys_snell_and_reflection_mirrors() {
        let n = DVec3::new(0.3, -0.2, 1.0).normalize();
        for deg in [0.0, 20.0, 45.0, 70.0, 89.0] {
            for &(n1, n2) in &[(1.0, NW), (NW, 1.0)] {
                let th: f64 = f64::to_radians(deg);
                // A direction travelling against n at angle th, in a generic plane.
                let (e1, _) = crate::optics::phase::orthonormal_basis(n);
                let d = (-th.cos() * n + th.sin() * e1).normalize();
                let r = reflect(d, n);
                assert!((r.dot(n) + d.dot(n)).abs() < 1e-12);
                assert!((r.cross(n).length() - d.cross(n).length()).abs() < 1e-12);
                match refract(d, n, n1, n2) {
                    Some(t) => {
                        assert!((t.length() - 1.0).abs() < 1e-12);
                        let si = d.cross(n).length();
                        let st = t.cross(n).length();
                        assert!((n1 * si - n2 * st).abs() < 1e-12, "Snell {deg}° {n1}→{n2}");
                        assert!(t.dot(n) < 0.0, "transmitted ray crosses the surface");
                        assert!(t.dot(d.cross(n)).abs() < 1e-12, "coplanar");
                        // Flipping the normal changes nothing.
                        let t2 = refract(d, -n, n1, n2).unwrap();
                        assert!((t - t2).length() < 1e-12);
                    }
                    None => assert!(n1 > n2 && th > critical_angle(n1, n2).unwrap()),
                }
            }
        }
    }

    #[test]
    fn radiance_follows_the_n_squared_law() {
        assert!((radiance_n2_factor(1.0, NW) - NW * NW).abs() < 1e-15);
        let l = transmitted_radiance(1.0, 1.0, 1.0, NW);
        let e = (1.0 - ((1.0 - NW) / (1.0 + NW)).powi(2)) * NW * NW;
        assert!((l - e).abs() < 1e-14);
        // Round trip at normal incidence: T² from both sides, n² cancels.
        let back = transmitted_radiance(l, 1.0, NW, 1.0);
        let t = 1.0 - ((1.0 - NW) / (1.0 + NW)).powi(2);
        assert!((back - t * t).abs() < 1e-14);
    }

    #[test]
    fn invalid_inputs_do_not_panic() {
        assert_eq!(reflectance(0.5, 0.0, 1.33), 1.0);
        assert_eq!(reflectance(0.5, f64::NAN, 1.33), 1.0);
        assert!(reflectance(f64::NAN, 1.0, 1.33).is_finite());
        assert!(refract(DVec3::Z, DVec3::Z, -1.0, 1.0).is_none());
        let r = reflectance(5.0, 1.0, 1.33);
        assert!((0.0..=1.0).contains(&r));
    }
}
