//! O(1) sampling of a discrete distribution: Walker's alias method with
//! Vose's numerically stable construction.
//!
//! Why: photon generation picks a sky element by its flux and then a band by
//! that element's spectral flux, once per photon (Goodenough et al. 2006,
//! `P(e_i) = W(e_i) / Σ W`). The paper scans a sorted cumulative vector,
//! O(log n) per draw; the alias table gives the same distribution in O(1)
//! with one uniform number (M. D. Vose, "A linear algorithm for generating
//! random numbers with a given distribution", IEEE TSE 17(9), 1991).
//!
//! Guarantees: a zero weight is never chosen (its acceptance probability is
//! exactly 0 and its alias always points to a positive weight, also after
//! rounding leftovers), and the reported probability is `w_i / Σ w` computed
//! directly from the weights, not from the table.

use thiserror::Error;

/// Why a weight vector cannot define a distribution.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AliasError {
    /// No weights at all.
    #[error("alias table needs at least one weight")]
    Empty,
    /// More weights than a `u32` index can address.
    #[error("alias table supports at most 2^32 - 1 weights, got {0}")]
    TooMany(usize),
    /// A weight is negative, NaN or infinite.
    #[error("weight {index} is {value}: weights must be finite and non-negative")]
    BadWeight {
        /// Position of the offending weight.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Every weight is zero (or the sum underflows to zero).
    #[error("all weights are zero: nothing can be sampled")]
    AllZero,
}

/// A table for O(1) sampling of index `i` with probability `w_i / Σ w`.
#[derive(Clone, Debug)]
pub struct AliasTable {
    /// Acceptance threshold of each slot, in \[0, 1\].
    accept: Vec<f64>,
    /// Index used when the slot's own index is rejected.
    alias: Vec<u32>,
    /// Normalised probabilities `w_i / Σ w`.
    pmf: Vec<f64>,
    total: f64,
}

impl AliasTable {
    /// Builds the table from non-negative weights (not necessarily normalised).
    pub fn new(weights: &[f64]) -> Result<Self, AliasError> {
        let n = weights.len();
        if n == 0 {
            return Err(AliasError::Empty);
        }
        if n >= u32::MAX as usize {
            return Err(AliasError::TooMany(n));
        }
        for (index, &value) in weights.iter().enumerate() {
            if !value.is_finite() || value < 0.0 {
                return Err(AliasError::BadWeight { index, value });
            }
        }
        // Sum with the largest weight factored out, so huge weights cannot
        // overflow the sum to infinity.
        let max = weights.iter().cloned().fold(0.0f64, f64::max);
        if max <= 0.0 {
            return Err(AliasError::AllZero);
        }
        let total_scaled: f64 = weights.iter().map(|w| w / max).sum();
        let total = total_scaled * max;
        let pmf: Vec<f64> = weights.iter().map(|w| (w / max) / total_scaled).collect();

        // Vose: scaled probabilities p_i·n, split into small (< 1) and large.
        let mut scaled: Vec<f64> = pmf.iter().map(|p| p * n as f64).collect();
        let mut accept = vec![0.0f64; n];
        let mut alias: Vec<u32> = (0..n as u32).collect();
        let mut small: Vec<u32> = Vec::with_capacity(n);
        let mut large: Vec<u32> = Vec::with_capacity(n);
        for (i, &s) in scaled.iter().enumerate() {
            if s < 1.0 {
                small.push(i as u32);
            } else {
                large.push(i as u32);
            }
        }
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            accept[s as usize] = scaled[s as usize];
            alias[s as usize] = l;
            scaled[l as usize] = (scaled[l as usize] + scaled[s as usize]) - 1.0;
            if scaled[l as usize] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // Leftovers are 1 up to rounding. A positive-weight leftover takes
        // its own slot; a zero-weight leftover (possible only through
        // rounding) must never be drawn, so it defers to the largest weight.
        let argmax = weights
            .iter()
            .enumerate()
            .fold(0usize, |b, (i, &w)| if w > weights[b] { i } else { b });
        for i in large.into_iter().chain(small) {
            if weights[i as usize] > 0.0 {
                accept[i as usize] = 1.0;
            } else {
                accept[i as usize] = 0.0;
                alias[i as usize] = argmax as u32;
            }
        }
        // A zero weight has scaled 0 → accept 0: its own index is never
        // returned. Its alias was a large entry, which has positive weight.
        Ok(AliasTable {
            accept,
            alias,
            pmf,
            total,
        })
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.pmf.len()
    }

    /// Always false: construction rejects empty weight vectors.
    pub fn is_empty(&self) -> bool {
        self.pmf.is_empty()
    }

    /// Sum of the weights the table was built from.
    pub fn total_weight(&self) -> f64 {
        self.total
    }

    /// Probability of index `i` (`w_i / Σ w`); 0 for an out-of-range index.
    pub fn pdf(&self, i: usize) -> f64 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }

    /// Draws an index from one uniform `u` in [0, 1) and returns it with its
    /// probability. `u` outside [0, 1) or NaN is clamped into range.
    pub fn sample(&self, u: f64) -> (usize, f64) {
        let n = self.pmf.len();
        let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
        let scaled = u * n as f64;
        let slot = (scaled as usize).min(n - 1);
        let frac = scaled - slot as f64;
        let i = if frac < self.accept[slot] {
            slot
        } else {
            self.alias[slot] as usize
        };
        (i, self.pmf[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::rng::Rng;

    #[test]
    fn frequencies_match_weights() {
        let w = [0.0, 1.0, 2.0, 3.0, 0.0, 10.0, 0.5, 7.25, 1e-3, 0.0, 4.0];
        let t = AliasTable::new(&w).unwrap();
        let sum: f64 = w.iter().sum();
        let n = 400_000;
        let mut counts = vec![0u64; w.len()];
        let mut r = Rng::new(21, 0);
        for _ in 0..n {
            let (i, p) = t.sample(r.next_f64());
            assert!((p - w[i] / sum).abs() < 1e-15);
            counts[i] += 1;
        }
        let mut x = 0.0;
        let mut dof = 0;
        for (i, &c) in counts.iter().enumerate() {
            if w[i] == 0.0 {
                assert_eq!(c, 0, "zero weight {i} chosen");
                continue;
            }
            let e = n as f64 * w[i] / sum;
            x += (c as f64 - e).powi(2) / e;
            dof += 1;
        }
        dof -= 1;
        // dof = 7: p = 1e-5 at ≈ 35.
        assert_eq!(dof, 7);
        assert!(x < 35.0, "chi2 {x}");
        for (i, &wi) in w.iter().enumerate() {
            assert!((t.pdf(i) - wi / sum).abs() < 1e-15);
        }
        assert_eq!(t.pdf(99), 0.0);
    }

    #[test]
    fn zero_weights_never_chosen_at_any_u() {
        // Exhaustive sweep of u, including the edges of every slot.
        let w = [0.0, 0.0, 5.0, 0.0, 1e-300, 0.0];
        let t = AliasTable::new(&w).unwrap();
        for k in 0..=60_000 {
            let u = k as f64 / 60_000.0;
            let (i, _) = t.sample(u);
            assert!(w[i] > 0.0, "u {u} gave zero-weight {i}");
        }
        for u in [f64::NAN, -1.0, 2.0, 1.0 - 1e-17, f64::INFINITY] {
            let (i, _) = t.sample(u);
            assert!(w[i] > 0.0);
        }
        // Many near-equal weights, where Vose's leftovers are due to rounding.
        let w: Vec<f64> = (0..1000)
            .map(|i| {
                if i % 3 == 0 {
                    0.0
                } else {
                    0.1 + 1e-17 * i as f64
                }
            })
            .collect();
        let t = AliasTable::new(&w).unwrap();
        for k in 0..=100_000 {
            let (i, _) = t.sample(k as f64 / 100_000.0);
            assert!(w[i] > 0.0);
        }
    }

    #[test]
    fn errors() {
        assert_eq!(AliasTable::new(&[]).unwrap_err(), AliasError::Empty);
        assert_eq!(
            AliasTable::new(&[0.0, 0.0]).unwrap_err(),
            AliasError::AllZero
        );
        assert!(matches!(
            AliasTable::new(&[1.0, -1.0]),
            Err(AliasError::BadWeight { index: 1, .. })
        ));
        assert!(matches!(
            AliasTable::new(&[f64::NAN]),
            Err(AliasError::BadWeight { .. })
        ));
        assert!(matches!(
            AliasTable::new(&[f64::INFINITY]),
            Err(AliasError::BadWeight { .. })
        ));
        // Huge finite weights do not overflow.
        let t = AliasTable::new(&[f64::MAX, f64::MAX]).unwrap();
        assert!((t.pdf(0) - 0.5).abs() < 1e-15);
        let one = AliasTable::new(&[3.0]).unwrap();
        assert_eq!(one.sample(0.999), (0, 1.0));
    }
}
