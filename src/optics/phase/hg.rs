//! Henyey–Greenstein phase function.
//!
//! L. G. Henyey, J. L. Greenstein, "Diffuse radiation in the galaxy",
//! Astrophys. J. 93, 70–83 (1941):
//!
//!   β̃(ψ) = (1 − g²) / (4π (1 + g² − 2g cos ψ)^{3/2}),   mean cosine = g.
//!
//! Every expression here is written in t = 1 − cos ψ and s = 1 + cos ψ so that it
//! stays accurate for |g| → 1 (peaks of width ~(1 − |g|)²) and for g → 0 (no
//! division by g anywhere: the textbook inverse-CDF formula divides by g and
//! loses all digits near g = 0).

use std::f64::consts::PI;

/// A Henyey–Greenstein lobe with asymmetry g, |g| < 1.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Hg {
    pub g: f64,
}

impl Hg {
    /// 1 + g² − 2g cos ψ, from t and s without cancellation:
    /// (1 − g)² + 2g t for g ≥ 0, (1 + g)² − 2g s for g < 0.
    #[inline]
    fn denom(&self, t: f64, s: f64) -> f64 {
        let g = self.g;
        if g >= 0.0 {
            (1.0 - g) * (1.0 - g) + 2.0 * g * t
        } else {
            (1.0 + g) * (1.0 + g) - 2.0 * g * s
        }
    }

    /// β̃ in 1/sr.
    #[inline]
    pub fn eval_ts(&self, t: f64, s: f64) -> f64 {
        let g = self.g;
        let d = self.denom(t, s);
        (1.0 - g) * (1.0 + g) / (4.0 * PI * d * d.sqrt())
    }

    /// Probability that 1 − cos ψ ≤ t:
    /// F(t) = (1 + g) t / ((√D + 1 − g) √D), D = (1 − g)² + 2g t
    /// (the closed-form integral rearranged to avoid dividing by g).
    pub fn cdf_ts(&self, t: f64, s: f64) -> f64 {
        let g = self.g;
        let d = self.denom(t, s);
        let sd = d.sqrt();
        ((1.0 + g) * t / ((sd + 1.0 - g) * sd)).clamp(0.0, 1.0)
    }

    /// Exact inverse of [`Hg::cdf_ts`]: t(u) = u (1 − g)(q + 1 − g)/w with
    /// w = 1 + g − 2gu and q = (1 − g²)/w (derived from F(t) = u without a 1/g).
    pub fn sample_t(&self, u: f64) -> f64 {
        let g = self.g;
        // w = 1 + g − 2gu, written so that it is accurate where it is small.
        let w = if g >= 0.0 {
            (1.0 - g) + 2.0 * g * (1.0 - u)
        } else {
            (1.0 + g) - 2.0 * g * u
        };
        let q = (1.0 - g) * (1.0 + g) / w;
        (u * (1.0 - g) * (q + 1.0 - g) / w).clamp(0.0, 2.0)
    }

    /// Fraction scattered into ψ > 90°:
    /// 1 − F(1) = (1 − g) / (√(1 + g²) (1 + g + √(1 + g²))).
    pub fn backscatter_fraction(&self) -> f64 {
        let g = self.g;
        let r = (1.0 + g * g).sqrt();
        (1.0 - g) / (r * (1.0 + g + r))
    }
}
