//! Fournier–Forand phase function, set by its backscatter fraction.
//!
//! Form: G. R. Fournier, J. L. Forand, "Analytic phase function for ocean water",
//! Proc. SPIE 2258, 194–201 (1994), in the revised form of G. R. Fournier,
//! M. Jonasz, "Computer-based underwater imaging analysis", Proc. SPIE 3761, 62–70
//! (1999), as written by C. D. Mobley, L. K. Sundman, E. Boss, "Phase function
//! effects on oceanic light fields", Appl. Opt. 41, 1035–1050 (2002), Eqs. 4–7:
//!
//!   β̃(ψ) = 1/(4π(1−δ)²δ^ν) [ν(1−δ) − (1−δ^ν) + (δ(1−δ^ν) − ν(1−δ)) / sin²(ψ/2)]
//!          + (1−δ₁₈₀^ν)/(16π(δ₁₈₀−1)δ₁₈₀^ν) (3cos²ψ − 1),
//!
//!   ν = (3 − μ)/2,  δ = 4 sin²(ψ/2) / (3(n−1)²),  δ₁₈₀ = δ(180°),
//!
//! with n the particles' relative refractive index and μ the slope of their
//! hyperbolic (Junge) size distribution. Its cumulative distribution is closed
//! (Fournier & Jonasz 1999):
//!
//!   P(ψ' ≤ ψ) = [1 − δ^{ν+1} − (1−δ^ν) sin²(ψ/2)] / ((1−δ)δ^ν)
//!               + (1/8)(1−δ₁₈₀^ν)/((δ₁₈₀−1)δ₁₈₀^ν) cos ψ sin²ψ,
//!
//! and its backscatter fraction is B = 1 − P(ψ' ≤ 90°). Mobley et al. (2002) tie
//! n to μ along the line n = 1.01 + 0.1542 (μ − 3) (their fit through the (n, μ)
//! pairs that reproduce measured phase functions; the pair n = 1.10, μ = 3.5835
//! gives Petzold's B = 0.0183), so that B alone selects the function. Here μ is
//! found by bisection on that line, so B of the instance equals the parameter to
//! ~1e-15.
//!
//! Numerics: everything is in t = 1 − cos ψ (sin²(ψ/2) = t/2, δ = k t/2 with
//! k = δ₁₈₀ = 4/(3(n−1)²)). Both β̃ and the CDF have a removable 0/0 at δ = 1 (an
//! angle of a few degrees); within |δ − 1| < 1e-4 they are interpolated
//! quadratically through the analytic limit and two points at δ = 1 ± 1e-4
//! (relative error ~1e-12). β̃ is singular at ψ = 0 (β̃ ~ t^{ν−1}… integrable);
//! eval clamps t ≥ 2⁻⁵⁴, the f64 rounding width of cos ψ = 1.
//! Sampling inverts the closed-form CDF: a 257-node table in ln t brackets the
//! root, then safeguarded Newton on ln t converges to ~1e-14, so the density of
//! the samples is the evaluated β̃, not an approximation of it.

use crate::optics::special::integrate;
use std::f64::consts::PI;

/// Slope of the Mobley et al. (2002) line n = 1.01 + 0.1542 (μ − 3).
const N_LINE_SLOPE: f64 = 0.1542;
/// Intercept of that line (n at μ = 3).
const N_LINE_AT_3: f64 = 1.01;
/// Junge slopes searched: μ ∈ (3, 5) maps to B ∈ (0, 0.5) monotonically.
const MU_MIN: f64 = 3.0 + 1e-9;
const MU_MAX: f64 = 5.0;
/// Accepted backscatter fractions (documented on `PhaseFunction::new`).
pub(crate) const BB_MIN: f64 = 1e-6;
pub(crate) const BB_MAX: f64 = 0.45;
/// Half-width in δ of the interpolated window around the removable 0/0 at δ = 1.
const H: f64 = 1e-4;
/// Smallest t of the sampling table; below it cos ψ = 1 − t rounds to 1 anyway.
const T_TABLE_MIN: f64 = 1e-18;
/// Nodes of the CDF table in ln t. Dense enough that cubic Hermite
/// interpolation of the inverse starts Newton's iteration within ~1e-10 of
/// the root, so the first step confirms it: one CDF evaluation per sample
/// (257 nodes and a linear guess took four or five, a quarter of
/// harbor.shoal's pass 1).
const TABLE_N: usize = 2049;
/// Entries of the sampling guide table (see `FournierForand::guide`).
const GUIDE_N: usize = 1024;

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FournierForand {
    pub bb_ratio: f64,
    /// Junge slope μ.
    pub junge_slope: f64,
    /// Relative refractive index n.
    pub n: f64,
    nu: f64,
    /// δ₁₈₀ = 4/(3(n−1)²).
    k: f64,
    /// Coefficient of (3cos²ψ − 1).
    c2: f64,
    ln_t: Vec<f64>,
    cdf: Vec<f64>,
    /// d ln t / dF at the table's nodes (the inverse CDF's slope), for a
    /// cubic Hermite first guess.
    dx_du: Vec<f64>,
    /// Guide table: `guide[k]` is the last node with cdf ≤ k/GUIDE_N, so the
    /// node below any u is found by a short scan from `guide[⌊u·GUIDE_N⌋]`.
    guide: Vec<u32>,
    pub mean_cosine: f64,
}

/// Backscatter fraction on the Mobley et al. (2002) line, as a function of μ.
fn bb_of_mu(mu: f64) -> f64 {
    let nu = (3.0 - mu) / 2.0;
    let nm1 = N_LINE_AT_3 - 1.0 + N_LINE_SLOPE * (mu - 3.0);
    let d90 = 2.0 / (3.0 * nm1 * nm1);
    let ln_d = d90.ln();
    let d_nu = (nu * ln_d).exp();
    let one_m_dnu1 = -((nu + 1.0) * ln_d).exp_m1();
    let one_m_dnu = -(nu * ln_d).exp_m1();
    1.0 - (one_m_dnu1 - 0.5 * one_m_dnu) / ((1.0 - d90) * d_nu)
}

impl FournierForand {
    pub fn new(bb_ratio: f64) -> Result<Self, String> {
        if !(BB_MIN..=BB_MAX).contains(&bb_ratio) {
            return Err(format!(
                "Fournier–Forand backscatter fraction bb/b = {bb_ratio} is outside the supported range [{BB_MIN}, {BB_MAX}]"
            ));
        }
        // Bisection: bb_of_mu is increasing on (3, 5).
        let (mut lo, mut hi) = (MU_MIN, MU_MAX);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if bb_of_mu(mid) < bb_ratio {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-15 {
                break;
            }
        }
        let mu = 0.5 * (lo + hi);
        let n = N_LINE_AT_3 + N_LINE_SLOPE * (mu - 3.0);
        let nu = (3.0 - mu) / 2.0;
        let k = 4.0 / (3.0 * (n - 1.0) * (n - 1.0));
        let k_nu = (nu * k.ln()).exp();
        let c2 = -(nu * k.ln()).exp_m1() / (16.0 * PI * (k - 1.0) * k_nu);
        let mut ff = FournierForand {
            bb_ratio,
            junge_slope: mu,
            n,
            nu,
            k,
            c2,
            ln_t: Vec::new(),
            cdf: Vec::new(),
            dx_du: Vec::new(),
            guide: Vec::new(),
            mean_cosine: 0.0,
        };
        let (a, b) = (T_TABLE_MIN.ln(), 2f64.ln());
        let mut prev = 0.0;
        for i in 0..TABLE_N {
            let x = if i + 1 == TABLE_N {
                b
            } else {
                a + (b - a) * i as f64 / (TABLE_N - 1) as f64
            };
            let t = x.exp().min(2.0);
            let c = ff.cdf_ts(t, 2.0 - t);
            if c < prev || !c.is_finite() {
                return Err(format!(
                    "Fournier–Forand with bb/b = {bb_ratio} has a non-monotone distribution (negative β̃)"
                ));
            }
            prev = c;
            ff.ln_t.push(x);
            ff.cdf.push(c);
            let df = 2.0 * PI * ff.eval_ts(t, 2.0 - t) * t;
            ff.dx_du
                .push(if df > 0.0 { 1.0 / df } else { f64::INFINITY });
        }
        if let Some(last) = ff.cdf.last_mut() {
            *last = 1.0;
        }
        ff.guide = (0..=GUIDE_N)
            .map(|k| {
                let u = k as f64 / GUIDE_N as f64;
                ff.cdf.partition_point(|&c| c <= u).saturating_sub(1) as u32
            })
            .collect();
        // ⟨cos ψ⟩ = 1 − ⟨t⟩ = ∫₀² F(t) dt − 1 (integration by parts), in ln t.
        // ∫₀^{t_min} F dt ≤ t_min = 1e-18 is negligible.
        let int = integrate(
            |x| {
                let t = x.exp();
                ff.cdf_ts(t, 2.0 - t) * t
            },
            T_TABLE_MIN.ln(),
            2f64.ln(),
            400,
            8,
        );
        ff.mean_cosine = (int - 1.0).clamp(-1.0, 1.0);
        Ok(ff)
    }

    /// First (size-distribution) term of β̃ as a function of δ, direct formula.
    fn first_raw(&self, d: f64) -> f64 {
        let nu = self.nu;
        let ln_d = d.ln();
        let d_nu = (nu * ln_d).exp();
        let x = -(nu * ln_d).exp_m1(); // 1 − δ^ν
        let one_m_d = 1.0 - d;
        let s = d / self.k; // sin²(ψ/2)
        let num = nu * one_m_d - x + (d * x - nu * one_m_d) / s;
        num / (4.0 * PI * one_m_d * one_m_d * d_nu)
    }

    /// Limit of the first term at δ = 1: N''(1)/(8π), N'' = ν(ν−1)(1−k) − 2kν.
    fn first_at_1(&self) -> f64 {
        let (nu, k) = (self.nu, self.k);
        (nu * (nu - 1.0) * (1.0 - k) - 2.0 * k * nu) / (8.0 * PI)
    }

    fn first(&self, d: f64) -> f64 {
        let e = d - 1.0;
        if e.abs() < H {
            let fm = self.first_raw(1.0 - H);
            let fp = self.first_raw(1.0 + H);
            let f0 = self.first_at_1();
            f0 + (fp - fm) / (2.0 * H) * e + (fp - 2.0 * f0 + fm) / (2.0 * H * H) * e * e
        } else {
            self.first_raw(d)
        }
    }

    /// Size-distribution part of the CDF, G(δ) = [1 − δ^{ν+1} − (1−δ^ν)δ/k]/((1−δ)δ^ν).
    fn g_raw(&self, d: f64) -> f64 {
        let nu = self.nu;
        let ln_d = d.ln();
        let d_nu = (nu * ln_d).exp();
        let a = -((nu + 1.0) * ln_d).exp_m1();
        let x = -(nu * ln_d).exp_m1();
        (a - x * d / self.k) / ((1.0 - d) * d_nu)
    }

    fn g(&self, d: f64) -> f64 {
        if d <= 0.0 {
            return 0.0;
        }
        let e = d - 1.0;
        if e.abs() < H {
            let gm = self.g_raw(1.0 - H);
            let gp = self.g_raw(1.0 + H);
            let g0 = (self.nu + 1.0) - self.nu / self.k;
            g0 + (gp - gm) / (2.0 * H) * e + (gp - 2.0 * g0 + gm) / (2.0 * H * H) * e * e
        } else {
            self.g_raw(d)
        }
    }

    /// β̃ in 1/sr at t = 1 − cos ψ, s = 1 + cos ψ.
    pub fn eval_ts(&self, t: f64, s: f64) -> f64 {
        let mu = if t < 1.0 { 1.0 - t } else { s - 1.0 };
        let d = self.k * t / 2.0;
        self.first(d) + self.c2 * (3.0 * mu * mu - 1.0)
    }

    /// P(1 − cos ψ' ≤ t).
    pub fn cdf_ts(&self, t: f64, s: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        if s <= 0.0 {
            return 1.0;
        }
        let mu = if t < 1.0 { 1.0 - t } else { s - 1.0 };
        let d = self.k * t / 2.0;
        (self.g(d) + 2.0 * PI * self.c2 * mu * t * s).clamp(0.0, 1.0)
    }

    /// Exact inverse of the CDF (see the module doc).
    pub fn sample_t(&self, u: f64) -> f64 {
        let c0 = self.cdf[0];
        if u <= c0 {
            // Below the table: F ∝ t^{−ν} near 0; cos ψ rounds to 1 here anyway.
            if u <= 0.0 || c0 <= 0.0 {
                return 0.0;
            }
            return T_TABLE_MIN * (u / c0).powf(-1.0 / self.nu);
        }
        if u >= 1.0 {
            return 2.0;
        }
        // cdf[i] <= u < cdf[i+1], scanning up from the guide.
        let last = self.cdf.len() - 2;
        let mut i = (self.guide[((u * GUIDE_N as f64) as usize).min(GUIDE_N)] as usize).min(last);
        while i < last && self.cdf[i + 1] <= u {
            i += 1;
        }
        let (mut lo, mut hi) = (self.ln_t[i], self.ln_t[i + 1]);
        let (c_lo, c_hi) = (self.cdf[i], self.cdf[i + 1]);
        let h = c_hi - c_lo;
        let mut x = if h > 0.0 {
            // Cubic Hermite in u through the nodes and the inverse's slopes:
            // within ~1e-10 of the root, so the first Newton step confirms it.
            let s = (u - c_lo) / h;
            let (m0, m1) = (self.dx_du[i], self.dx_du[i + 1]);
            let linear = lo + (hi - lo) * s;
            if m0.is_finite() && m1.is_finite() {
                let (s2, s3) = (s * s, s * s * s);
                let x = (2.0 * s3 - 3.0 * s2 + 1.0) * lo
                    + (s3 - 2.0 * s2 + s) * h * m0
                    + (-2.0 * s3 + 3.0 * s2) * hi
                    + (s3 - s2) * h * m1;
                if x > lo && x < hi { x } else { linear }
            } else {
                linear
            }
        } else {
            0.5 * (lo + hi)
        };
        for _ in 0..100 {
            let t = x.exp();
            let f = self.cdf_ts(t, 2.0 - t) - u;
            if f < 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let df = 2.0 * PI * self.eval_ts(t, 2.0 - t) * t;
            let mut xn = x - f / df;
            if !(xn > lo && xn < hi && df.is_finite() && df > 0.0) {
                xn = 0.5 * (lo + hi);
            }
            // Newton converges quadratically: a step this small leaves an
            // error of order its square.
            let done = (xn - x).abs() < 1e-8 || hi - lo < 1e-14;
            x = xn;
            if done || f == 0.0 {
                break;
            }
        }
        x.exp().clamp(0.0, 2.0)
    }
}
