//! Scattering phase functions β̃(ψ): evaluation, exact importance sampling,
//! backscatter fraction and mean cosine, for every [`ir::Phase`] variant, plus
//! the per-band mixture of several scatterers and the direction update after a
//! scattering event.
//!
//! Conventions (the same for every variant):
//! - β̃ is in 1/sr and normalised, ∫ β̃ dΩ = 1 over the sphere.
//! - The natural variable is t = 1 − cos ψ ∈ [0, 2] (and s = 1 + cos ψ): forward
//!   peaks of ocean phase functions live at t ~ 1e-6 … 1e-12, where cos ψ itself has
//!   lost the digits. `eval_t`/`sample_t`/`cdf_t` work in t; `eval`/`sample_cos`
//!   are the cos ψ convenience forms.
//! - Sampling maps u ∈ [0, 1] monotonically from forward (u = 0 → ψ = 0) to
//!   backward (u = 1 → ψ = 180°), and the density of the samples is exactly the
//!   evaluated β̃ (closed-form inverses for HG, two-term HG, Rayleigh/water, the
//!   tabulated form; root-finding on the closed-form CDF for Fournier–Forand).
//! - Out-of-domain arguments are clamped, never a panic: u to [0, 1] (NaN → 0.5),
//!   cos ψ to [−1, 1] (NaN → 0, i.e. 90°).
//!
//! Sources (details and formulas in each variant's file):
//! - Henyey–Greenstein (`hg.rs`): Henyey & Greenstein, Astrophys. J. 93, 70 (1941).
//! - Rayleigh and pure water (`quadratic.rs`): 3/(16π)(1 + cos²ψ); β̃_w ∝
//!   1 + 0.835 cos²ψ (Morel 1974; Mobley 1994, *Light and Water*, Eq. 3.29).
//! - Fournier–Forand (`fournier_forand.rs`): Fournier & Forand, Proc. SPIE 2258
//!   (1994); Fournier & Jonasz, Proc. SPIE 3761 (1999); n(μ) and bb/b as in Mobley,
//!   Sundman & Boss, Appl. Opt. 41, 1035 (2002).
//! - Tabulated (`tabulated.rs`): log-log interpolation, power law to 0° (as Mobley
//!   1994 §3.8 does for Petzold 1972).
//! - Mixtures (`mixture.rs`): the linear rule β̃ = Σ (bᵢ/b) β̃ᵢ.
pub(crate) mod fournier_forand;
mod hg;
mod mixture;
mod quadratic;
pub mod tabulated;
#[cfg(test)]
mod tests;

pub use mixture::PhaseMixture;

use crate::scene::ir;
use glam::DVec3;
use std::f64::consts::PI;

use fournier_forand::FournierForand;
use hg::Hg;
use quadratic::Quadratic;
use tabulated::Tabulated;

/// t = 1 − cos ψ at which phase functions singular at ψ = 0 (Fournier–Forand,
/// power-law tables) are evaluated for ψ = 0 exactly: 2⁻⁵⁴, the f64 rounding
/// width of cos ψ at 1, so `eval(1.0)` is finite and equals β̃ at the smallest
/// angle cos ψ can resolve. Any t > 0 is evaluated as given (floored at 1e-290
/// against overflow), so `eval_t` stays exact deep inside the peak.
pub(crate) const T_FLOOR: f64 = 5.551_115_123_125_783e-17;
/// Smallest positive t evaluated as given.
const T_TINY: f64 = 1e-290;

/// Depolarisation-corrected anisotropy of pure-water molecular scattering,
/// β̃_w ∝ 1 + 0.835 cos²ψ (Morel 1974; Mobley 1994, Eq. 3.29).
pub const WATER_ANISOTROPY: f64 = 0.835;

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    Isotropic,
    Hg(Hg),
    TwoTermHg { alpha: f64, a: Hg, b: Hg },
    FournierForand(FournierForand),
    Quadratic(Quadratic),
    Tabulated(Tabulated),
}

/// A normalised phase function, built from the scene IR's [`ir::Phase`].
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseFunction {
    kind: Kind,
}

fn clamp_u(u: f64) -> f64 {
    if u.is_nan() { 0.5 } else { u.clamp(0.0, 1.0) }
}

fn clamp_cos(c: f64) -> f64 {
    if c.is_nan() { 0.0 } else { c.clamp(-1.0, 1.0) }
}

fn check_g(g: f64, what: &str) -> Result<Hg, String> {
    if g.is_finite() && g.abs() < 1.0 {
        Ok(Hg { g })
    } else {
        Err(format!(
            "Henyey–Greenstein asymmetry {what} = {g} must lie strictly between −1 and 1"
        ))
    }
}

impl PhaseFunction {
    /// Builds the phase function. Errors (with a message naming the problem) for:
    /// HG |g| ≥ 1 or non-finite; two-term HG α outside [0, 1]; Fournier–Forand
    /// bb/b outside [1e-6, 0.45] (the Mobley et al. 2002 line spans (0, 0.5));
    /// tabulated tables that are malformed (fewer than 2 points, lengths that
    /// differ, angles not increasing within [0°, 180°], negative or non-finite
    /// values, all zeros, or a power law to 0° steeper than ψ⁻², which is not
    /// integrable).
    pub fn new(phase: &ir::Phase) -> Result<PhaseFunction, String> {
        let kind = match phase {
            ir::Phase::Isotropic => Kind::Isotropic,
            ir::Phase::HenyeyGreenstein { g } => Kind::Hg(check_g(*g, "g")?),
            ir::Phase::TwoTermHg { alpha, g1, g2 } => {
                if !(alpha.is_finite() && (0.0..=1.0).contains(alpha)) {
                    return Err(format!(
                        "two-term Henyey–Greenstein weight alpha = {alpha} must lie in [0, 1]"
                    ));
                }
                Kind::TwoTermHg {
                    alpha: *alpha,
                    a: check_g(*g1, "g1")?,
                    b: check_g(*g2, "g2")?,
                }
            }
            ir::Phase::FournierForand { bb_ratio } => {
                Kind::FournierForand(FournierForand::new(*bb_ratio)?)
            }
            ir::Phase::Water => Kind::Quadratic(Quadratic {
                a: WATER_ANISOTROPY,
            }),
            ir::Phase::Rayleigh => Kind::Quadratic(Quadratic { a: 1.0 }),
            ir::Phase::Tabulated {
                name,
                angles_deg,
                values,
            } => Kind::Tabulated(Tabulated::new(name, angles_deg, values)?),
        };
        Ok(PhaseFunction { kind })
    }

    /// The isotropic phase function 1/(4π).
    pub fn isotropic() -> PhaseFunction {
        PhaseFunction {
            kind: Kind::Isotropic,
        }
    }

    /// β̃(ψ) in 1/sr at cos ψ (clamped to [−1, 1]).
    pub fn eval(&self, cos_psi: f64) -> f64 {
        let c = clamp_cos(cos_psi);
        self.eval_ts(1.0 - c, 1.0 + c)
    }

    /// β̃ in 1/sr at t = 1 − cos ψ (clamped to [0, 2]); use this near the forward
    /// peak, where cos ψ cannot resolve the angle.
    pub fn eval_t(&self, t: f64) -> f64 {
        let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 2.0) };
        self.eval_ts(t, 2.0 - t)
    }

    fn eval_ts(&self, t: f64, s: f64) -> f64 {
        let t = if t > 0.0 { t.max(T_TINY) } else { T_FLOOR };
        match &self.kind {
            Kind::Isotropic => 1.0 / (4.0 * PI),
            Kind::Hg(h) => h.eval_ts(t, s),
            Kind::TwoTermHg { alpha, a, b } => {
                alpha * a.eval_ts(t, s) + (1.0 - alpha) * b.eval_ts(t, s)
            }
            Kind::FournierForand(f) => f.eval_ts(t, s),
            Kind::Quadratic(q) => q.eval_mu(if t < 1.0 { 1.0 - t } else { s - 1.0 }),
            Kind::Tabulated(tab) => tab.eval_t(t),
        }
    }

    /// P(1 − cos ψ' ≤ t): the fraction scattered within angle ψ of forward.
    pub fn cdf_t(&self, t: f64) -> f64 {
        let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 2.0) };
        let s = 2.0 - t;
        match &self.kind {
            Kind::Isotropic => t / 2.0,
            Kind::Hg(h) => h.cdf_ts(t, s),
            Kind::TwoTermHg { alpha, a, b } => {
                alpha * a.cdf_ts(t, s) + (1.0 - alpha) * b.cdf_ts(t, s)
            }
            Kind::FournierForand(f) => f.cdf_ts(t, s),
            Kind::Quadratic(q) => q.cdf_t(t),
            Kind::Tabulated(tab) => tab.cdf_t(t),
        }
    }

    /// Samples t = 1 − cos ψ with density 2π β̃ (per unit t), u ∈ [0, 1] (clamped).
    pub fn sample_t(&self, u: f64) -> f64 {
        let u = clamp_u(u);
        match &self.kind {
            Kind::Isotropic => 2.0 * u,
            Kind::Hg(h) => h.sample_t(u),
            Kind::TwoTermHg { alpha, a, b } => {
                if *alpha > 0.0 && (u < *alpha || *alpha >= 1.0) {
                    a.sample_t((u / alpha).min(1.0))
                } else {
                    b.sample_t(((u - alpha) / (1.0 - alpha)).clamp(0.0, 1.0))
                }
            }
            Kind::FournierForand(f) => f.sample_t(u),
            Kind::Quadratic(q) => 1.0 - q.sample_mu(u),
            Kind::Tabulated(tab) => tab.sample_t(u),
        }
    }

    /// Samples cos ψ with density β̃ (per unit solid angle; the azimuth is uniform
    /// and left to the caller). Always in [−1, 1].
    pub fn sample_cos(&self, u: f64) -> f64 {
        match &self.kind {
            // Direct form keeps full precision near cos ψ = −1 too.
            Kind::Quadratic(q) => q.sample_mu(clamp_u(u)),
            _ => (1.0 - self.sample_t(u)).clamp(-1.0, 1.0),
        }
    }

    /// Backscatter fraction B = b_b/b = 2π ∫_{90°}^{180°} β̃ sin ψ dψ.
    pub fn backscatter_fraction(&self) -> f64 {
        match &self.kind {
            Kind::Isotropic | Kind::Quadratic(_) => 0.5,
            Kind::Hg(h) => h.backscatter_fraction(),
            Kind::TwoTermHg { alpha, a, b } => {
                alpha * a.backscatter_fraction() + (1.0 - alpha) * b.backscatter_fraction()
            }
            Kind::FournierForand(f) => 1.0 - f.cdf_ts(1.0, 1.0),
            Kind::Tabulated(tab) => tab.backscatter,
        }
    }

    /// Mean cosine ⟨cos ψ⟩ (the asymmetry parameter g): analytic for HG (= g),
    /// two-term HG, isotropic and the symmetric forms (0); exact per segment for
    /// tables; by quadrature of the closed-form CDF for Fournier–Forand.
    pub fn mean_cosine(&self) -> f64 {
        match &self.kind {
            Kind::Isotropic | Kind::Quadratic(_) => 0.0,
            Kind::Hg(h) => h.g,
            Kind::TwoTermHg { alpha, a, b } => alpha * a.g + (1.0 - alpha) * b.g,
            Kind::FournierForand(f) => f.mean_cosine,
            Kind::Tabulated(tab) => tab.mean_cosine,
        }
    }

    /// For Fournier–Forand: the (Junge slope μ, refractive index n) selected by
    /// bb/b on the Mobley et al. (2002) line; None for other variants.
    pub fn fournier_forand_parameters(&self) -> Option<(f64, f64)> {
        match &self.kind {
            Kind::FournierForand(f) => Some((f.junge_slope, f.n)),
            _ => None,
        }
    }
}

/// An orthonormal pair (e1, e2) perpendicular to the unit vector n, continuous and
/// accurate for every n including ±z: T. Duff et al., "Building an orthonormal
/// basis, revisited", J. Computer Graphics Techniques 6(1), 1–8 (2017), Listing 3.
pub fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// The unit direction at angle ψ (given by cos ψ, clamped to [−1, 1]) from `dir`,
/// at azimuth φ (radians) about it. `dir` need not be normalised; a zero or
/// non-finite `dir` is taken as +z, so the result is always a unit vector.
pub fn scatter_direction(dir: DVec3, cos_psi: f64, phi: f64) -> DVec3 {
    let d = dir.try_normalize().unwrap_or(DVec3::Z);
    let c = clamp_cos(cos_psi);
    let s = ((1.0 - c) * (1.0 + c)).max(0.0).sqrt();
    let (e1, e2) = orthonormal_basis(d);
    let (sp, cp) = if phi.is_finite() {
        phi.sin_cos()
    } else {
        (0.0, 1.0)
    };
    (e1 * (s * cp) + e2 * (s * sp) + d * c)
        .try_normalize()
        .unwrap_or(d)
}
