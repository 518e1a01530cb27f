//! Test helpers: a deterministic generator and independent quadrature rules, so
//! that tests never compare a model against numbers it produced itself.

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny, well-mixed test stream.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Composite Simpson rule with n (even) intervals — deliberately a different
/// rule from the Gauss–Legendre used inside the models.
pub fn simpson<F: Fn(f64) -> f64>(f: F, a: f64, b: f64, n: usize) -> f64 {
    let n = n + n % 2;
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let x = a + h * i as f64;
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
    }
    s * h / 3.0
}

/// χ² statistic of observed counts against expected probabilities, merging
/// adjacent bins until each merged bin expects at least `min_expected` counts.
/// Returns (χ², degrees of freedom).
pub fn chi2(counts: &[f64], probs: &[f64], n: f64, min_expected: f64) -> (f64, usize) {
    let mut chi = 0.0;
    let mut bins = 0usize;
    let (mut o, mut e) = (0.0, 0.0);
    for (c, p) in counts.iter().zip(probs) {
        o += c;
        e += p * n;
        if e >= min_expected {
            chi += (o - e) * (o - e) / e;
            bins += 1;
            o = 0.0;
            e = 0.0;
        }
    }
    if e > 0.0 || o > 0.0 {
        // Fold the remainder into the statistic as one more bin.
        let e = e.max(1e-300);
        chi += (o - e) * (o - e) / e;
        bins += 1;
    }
    (chi, bins.saturating_sub(1))
}

/// Passing threshold for a χ² with `df` degrees of freedom: df + 5√(2 df).
pub fn chi2_limit(df: usize) -> f64 {
    let d = df as f64;
    d + 5.0 * (2.0 * d).sqrt()
}

/// A one-band mixture of a single scatterer (b = 1 /m) with phase `p`.
pub fn one_phase(p: crate::scene::ir::Phase) -> crate::optics::phase::PhaseMixture {
    crate::optics::phase::PhaseMixture::from_scatterers(&[crate::scene::ir::Scatterer {
        name: "x".into(),
        phase: p,
        b: vec![1.0],
    }])
    .unwrap()
}
