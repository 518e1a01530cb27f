//! The phase function of a mixture of scatterers, per band.
//!
//! Linear mixing rule (Mobley 1994, *Light and Water*, §3.10; Goodenough et al.
//! 2006, the source paper): with scattering coefficients bᵢ(λ) of the
//! constituents and b = Σ bᵢ,
//!
//!   β̃(λ, ψ) = Σ wᵢ(λ) β̃ᵢ(ψ),   wᵢ = bᵢ / b.
//!
//! Sampling first picks a component with probability wᵢ, then samples it; the
//! density of the result is therefore exactly the mixture's β̃. Where b = 0 the
//! weights are all zero (no scattering happens there): eval gives 0 and
//! sampling falls back to isotropic so that it still returns a valid cosine.

use super::PhaseFunction;
use crate::optics::constituents::mixture_weights;
use crate::scene::ir;

/// Components and their per-band weights `weights[band][component] = bᵢ/b`.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseMixture {
    components: Vec<PhaseFunction>,
    weights: Vec<Vec<f64>>,
}

impl PhaseMixture {
    /// From components and weights. Each row must have one finite non-negative
    /// weight per component, summing to 1 (within 1e-9; rows are renormalised to
    /// exactly 1) or to 0 (a band without scattering).
    pub fn new(
        components: Vec<PhaseFunction>,
        weights: Vec<Vec<f64>>,
    ) -> Result<PhaseMixture, String> {
        let mut weights = weights;
        for (band, row) in weights.iter_mut().enumerate() {
            if row.len() != components.len() {
                return Err(format!(
                    "phase mixture band {band}: {} weights for {} components",
                    row.len(),
                    components.len()
                ));
            }
            if row.iter().any(|w| !w.is_finite() || *w < 0.0) {
                return Err(format!(
                    "phase mixture band {band}: weights must be finite and non-negative"
                ));
            }
            let sum: f64 = row.iter().sum();
            if sum == 0.0 {
                continue;
            }
            if (sum - 1.0).abs() > 1e-9 {
                return Err(format!(
                    "phase mixture band {band}: weights sum to {sum}, not 1 (or 0)"
                ));
            }
            row.iter_mut().for_each(|w| *w /= sum);
        }
        Ok(PhaseMixture {
            components,
            weights,
        })
    }

    /// From components and their scattering coefficients `b[component][band]`
    /// (1/m): weights bᵢ/b per band, zero where b = 0.
    pub fn from_scattering(
        components: Vec<PhaseFunction>,
        b: &[Vec<f64>],
    ) -> Result<PhaseMixture, String> {
        if b.len() != components.len() {
            return Err(format!(
                "phase mixture: {} scattering spectra for {} components",
                b.len(),
                components.len()
            ));
        }
        let bands = b.first().map_or(0, Vec::len);
        if b.iter().any(|row| row.len() != bands) {
            return Err("phase mixture: scattering spectra have different band counts".into());
        }
        if b.iter().flatten().any(|v| !v.is_finite() || *v < 0.0) {
            return Err("phase mixture: scattering coefficients must be finite and ≥ 0".into());
        }
        let weights = (0..bands)
            .map(|k| mixture_weights(&b.iter().map(|row| row[k]).collect::<Vec<_>>()))
            .collect();
        PhaseMixture::new(components, weights)
    }

    /// From the scatterers of a slab of the scene IR.
    pub fn from_scatterers(scatterers: &[ir::Scatterer]) -> Result<PhaseMixture, String> {
        let comps = scatterers
            .iter()
            .map(|s| PhaseFunction::new(&s.phase).map_err(|e| format!("{}: {e}", s.name)))
            .collect::<Result<Vec<_>, _>>()?;
        let b: Vec<Vec<f64>> = scatterers.iter().map(|s| s.b.clone()).collect();
        PhaseMixture::from_scattering(comps, &b)
    }

    /// Number of bands.
    pub fn bands(&self) -> usize {
        self.weights.len()
    }

    /// The components.
    pub fn components(&self) -> &[PhaseFunction] {
        &self.components
    }

    /// The weights of one band (empty slice for a band out of range).
    pub fn weights(&self, band: usize) -> &[f64] {
        self.weights.get(band).map_or(&[], Vec::as_slice)
    }

    /// Mixture β̃ in 1/sr; 0 for a band out of range or without scattering.
    pub fn eval(&self, band: usize, cos_psi: f64) -> f64 {
        self.weights(band)
            .iter()
            .zip(&self.components)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, c)| w * c.eval(cos_psi))
            .sum()
    }

    /// Mixture β̃ at t = 1 − cos ψ (precise near the forward peak).
    pub fn eval_t(&self, band: usize, t: f64) -> f64 {
        self.weights(band)
            .iter()
            .zip(&self.components)
            .filter(|(w, _)| **w > 0.0)
            .map(|(w, c)| w * c.eval_t(t))
            .sum()
    }

    /// Index of the component chosen by `u_pick` ∈ [0, 1) with probability wᵢ;
    /// None where the band has no scattering.
    pub fn pick(&self, band: usize, u_pick: f64) -> Option<usize> {
        let w = self.weights(band);
        let u = if u_pick.is_nan() {
            0.5
        } else {
            u_pick.clamp(0.0, 1.0)
        };
        let mut acc = 0.0;
        let mut last = None;
        for (i, &wi) in w.iter().enumerate() {
            if wi <= 0.0 {
                continue;
            }
            acc += wi;
            last = Some(i);
            if u < acc {
                return Some(i);
            }
        }
        last
    }

    /// Samples cos ψ from the band's mixture: `u_pick` chooses the component,
    /// `u` samples it. Isotropic where the band has no scattering.
    pub fn sample_cos(&self, band: usize, u_pick: f64, u: f64) -> f64 {
        match self.pick(band, u_pick) {
            Some(i) => self.components[i].sample_cos(u),
            None => PhaseFunction::isotropic().sample_cos(u),
        }
    }

    /// Backscatter fraction of the band's mixture, Σ wᵢ Bᵢ.
    pub fn backscatter_fraction(&self, band: usize) -> f64 {
        self.weights(band)
            .iter()
            .zip(&self.components)
            .map(|(w, c)| w * c.backscatter_fraction())
            .sum()
    }
}
