//! The truncated forward peak followed as real scattering by a camera ray
//! (`MarchSettings::peak_deflection`): where to deflect, in which
//! direction, and with what weight per band.

use super::march::Truncation;
use crate::render::rng::Rng;
use glam::DVec3;

/// The forward peak a [`Truncation`] caps off one slab's phase functions,
/// (β̃ − cap)⁺ inside the cone per band, followed as real scattering by a
/// camera ray (see [`super::march::MarchSettings::peak_deflection`]).
///
/// One geometric ray serves every band, and each band's peak scatters at
/// its own rate σ_β = f_β b_β. The ray is deflected at one rate σ̄ (the
/// bands' mean) and each band reweighted (ratio tracking): between events
/// it is attenuated by c_β − σ̄ instead of c_β − σ_β, and at an event its
/// weight is b_β (β̃_β − cap_β)⁺(ψ) / (σ̄ q(ψ)), q the density the deflection
/// was drawn from: a band's peak chosen ∝ σ_β, then an angle from that
/// band's mixture inside the cone, kept with probability (β̃ − cap)/β̃.
/// The expectation per band is then exactly the transport with the full
/// phase function: the capped part from the photons, the peak by the walk.
///
/// Where the cone around the ray holds the direction toward the sun, a
/// deflection is also drawn, with probability `PEAK_GUIDE`, from the
/// phase function around that direction, and the weight uses the mixture
/// of both densities (one-sample MIS). Without it, the sun's next-event
/// estimate along a ray deflected to face the sun carries β̃ near 0° (15
/// sr⁻¹ for HG(0.9), thousands for Fournier–Forand) found by rare rays:
/// bright specks over a diver's image. With it, the weight falls as β̃
/// rises, and their product stays bounded by 1/PEAK_GUIDE.
#[derive(Clone, Debug, Default)]
pub struct Peak {
    /// σ̄, the mean over bands of σ_β, 1/m (0: nothing to follow).
    pub rate: f64,
    /// b_β, 1/m.
    scatter: Vec<f64>,
    /// Cumulative probabilities of the band whose peak is drawn (∝ σ_β).
    band_cdf: Vec<f64>,
    /// Each component's probability inside the cone (band-independent).
    component_cone: Vec<f64>,
    /// 1 − cos θt.
    t_cone: f64,
    /// The band with the largest peak rate: its phase function is the one
    /// the guided draw toward the sun follows.
    guide_band: usize,
}

/// Tries of the rejection step before a deflection is given up (the ray
/// then goes on straight; acceptance is f/P(cone), near 1 for the forward
/// peaks that truncation is for).
const PEAK_TRIES: usize = 64;

/// Below this weight in every band a deflected ray plays Russian roulette
/// (survivors reweighted), so the walk does not follow light that no
/// longer matters.
pub(crate) const PEAK_ROULETTE: f64 = 0.05;

/// Probability of drawing a deflection around the direction toward the
/// sun rather than around the ray, where the cone holds the sun (see
/// [`Peak`]).
const PEAK_GUIDE: f64 = 0.25;

impl Peak {
    /// The peak of one slab from its truncation and its extinction and
    /// scattering coefficients. Where some band's extinction is below the
    /// bands' mean peak rate (a band with next to no scatterers or
    /// absorption beside bands that scatter), the march's net extinction
    /// c − σ̄ would be negative there and that band's weight would grow
    /// between deflections without bound: the slab then has no peak to
    /// follow, and its march falls back to delta-M (at the same angle).
    pub fn new(
        mix: &crate::optics::phase::PhaseMixture,
        t: &Truncation,
        extinction: &[f64],
        scatter: Vec<f64>,
    ) -> Peak {
        let sigma: Vec<f64> = scatter
            .iter()
            .enumerate()
            .map(|(b, s)| s * t.fraction.get(b).copied().unwrap_or(0.0))
            .collect();
        let total: f64 = sigma.iter().sum();
        if !(total > 0.0) || sigma.is_empty() {
            return Peak::default();
        }
        let rate = total / sigma.len() as f64;
        if extinction.iter().any(|c| !(*c >= rate)) {
            return Peak::default();
        }
        let mut acc = 0.0;
        let band_cdf = sigma
            .iter()
            .map(|s| {
                acc += s / total;
                acc
            })
            .collect();
        let t_cone = 1.0 - t.cos_theta;
        let strongest = (0..sigma.len())
            .max_by(|a, b| sigma[*a].total_cmp(&sigma[*b]))
            .unwrap_or(0);
        Peak {
            rate,
            scatter,
            band_cdf,
            component_cone: mix.components().iter().map(|c| c.cdf_t(t_cone)).collect(),
            t_cone,
            guide_band: strongest,
        }
    }

    /// Draws a direction from the guide's phase function around `axis`.
    fn sample_around(
        &self,
        mix: &crate::optics::phase::PhaseMixture,
        axis: DVec3,
        rng: &mut Rng,
    ) -> DVec3 {
        let comps = mix.components();
        // The guide band scatters (its peak rate is the largest, > 0), so
        // it has a component to pick.
        let ci = mix.pick(self.guide_band, rng.next_f64()).unwrap_or(0);
        let tt = comps[ci].sample_t(rng.next_f64());
        let phi = std::f64::consts::TAU * rng.next_f64();
        crate::optics::phase::scatter_direction(axis, 1.0 - tt, phi)
    }

    /// The guide's density at `d` around `axis`, per sr.
    fn guide_density(
        &self,
        mix: &crate::optics::phase::PhaseMixture,
        axis: DVec3,
        d: DVec3,
    ) -> f64 {
        mix.eval_t(self.guide_band, 0.5 * (d - axis).length_squared())
    }

    /// Draws a deflection of a ray travelling along `dir`: the new direction
    /// and each band's event weight into `weight` (see [`Peak`]); None where
    /// the rejection step gave up. `toward_sun`: the direction toward the
    /// sun in the water, where its next-event estimate is on.
    pub fn deflect(
        &self,
        mix: &crate::optics::phase::PhaseMixture,
        t: &Truncation,
        dir: DVec3,
        toward_sun: Option<DVec3>,
        rng: &mut Rng,
        weight: &mut [f64],
    ) -> Option<DVec3> {
        let guide = toward_sun.filter(|s| 0.5 * (*s - dir).length_squared() <= self.t_cone);
        let alpha = if guide.is_some() { PEAK_GUIDE } else { 0.0 };
        let new_dir = match guide {
            Some(axis) if rng.next_f64() < alpha => self.sample_around(mix, axis, rng),
            _ => self.sample_peak(mix, t, dir, rng)?,
        };
        let tt = 0.5 * (new_dir - dir).length_squared();
        let comps = mix.components();
        let p_comp: Vec<f64> = comps.iter().map(|c| c.eval_t(tt)).collect();
        let peak = |b: usize| -> f64 {
            if tt > self.t_cone {
                return 0.0;
            }
            let p: f64 = mix.weights(b).iter().zip(&p_comp).map(|(a, v)| a * v).sum();
            (p - t.cap.get(b).copied().unwrap_or(f64::INFINITY)).max(0.0)
        };
        // The densities of both draws at new_dir, per sr: the peak's,
        // Σ b peak / Σ σ, and the guide's.
        let mut norm = 0.0;
        for (b, v) in weight.iter_mut().enumerate() {
            *v = self.scatter.get(b).copied().unwrap_or(0.0) * peak(b);
            norm += *v;
        }
        let total_sigma = self.rate * weight.len() as f64;
        let q_peak = norm / total_sigma;
        let q_guide = guide.map_or(0.0, |axis| self.guide_density(mix, axis, new_dir));
        let q = (1.0 - alpha) * q_peak + alpha * q_guide;
        if !(q > 0.0) {
            // A guided draw outside the cone: this path carries nothing.
            weight.iter_mut().for_each(|v| *v = 0.0);
            return Some(new_dir);
        }
        let scale = 1.0 / (self.rate * q);
        weight.iter_mut().for_each(|v| *v *= scale);
        Some(new_dir)
    }

    /// A direction drawn from the peak around `dir` (density Σ b peak / Σ σ):
    /// a band ∝ σ_β, then an angle from that band's peak. None where it
    /// gave up.
    fn sample_peak(
        &self,
        mix: &crate::optics::phase::PhaseMixture,
        t: &Truncation,
        dir: DVec3,
        rng: &mut Rng,
    ) -> Option<DVec3> {
        let u = rng.next_f64();
        let band = self
            .band_cdf
            .partition_point(|c| *c <= u)
            .min(self.band_cdf.len() - 1);
        sample_band_peak(mix, t, &self.component_cone, band, dir, rng)
    }
}

/// A direction drawn from one band's peak (β̃ − cap)⁺ around `dir`, density
/// (β̃ − cap)⁺/f per sr: an angle from the band's mixture inside the cone,
/// kept with probability (β̃ − cap)/β̃. `component_cone`: each component's
/// probability inside the cone. None where the rejection step gave up.
pub(crate) fn sample_band_peak(
    mix: &crate::optics::phase::PhaseMixture,
    t: &Truncation,
    component_cone: &[f64],
    band: usize,
    dir: DVec3,
    rng: &mut Rng,
) -> Option<DVec3> {
    let comps = mix.components();
    let t_cone = 1.0 - t.cos_theta;
    let w = mix.weights(band);
    let cone: f64 = w.iter().zip(component_cone).map(|(a, b)| a * b).sum();
    let cap = t.cap.get(band).copied().unwrap_or(f64::INFINITY);
    for _ in 0..PEAK_TRIES {
        // A component by its weight inside the cone, then t inside it.
        let mut pick = rng.next_f64() * cone;
        let mut ci = comps.len() - 1;
        for (i, (a, b)) in w.iter().zip(component_cone).enumerate() {
            if pick < a * b {
                ci = i;
                break;
            }
            pick -= a * b;
        }
        let tt = comps[ci].sample_t(rng.next_f64() * component_cone[ci]);
        if !(tt >= 0.0 && tt <= t_cone) {
            continue;
        }
        let p_band = mix.eval_t(band, tt);
        if !(rng.next_f64() * p_band < (p_band - cap).max(0.0)) {
            continue;
        }
        let phi = std::f64::consts::TAU * rng.next_f64();
        return Some(crate::optics::phase::scatter_direction(dir, 1.0 - tt, phi));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::testutil::one_phase as mixture;
    use crate::scene::ir;

    /// The deflection's weights integrate the peak: E[w·g(d')] =
    /// ∫ b (β̃ − cap)⁺ g dΩ / σ for g = 1, cos ψ and the sun's next-event
    /// phase β̃(∠(d', toward the sun)) (by quadrature), drawn around the ray
    /// alone and with the guided draw toward a sun 20° off the ray; and
    /// the guide lowers the spread of the heavy next-event term.
    #[test]
    fn deflection_weights_integrate_the_peak() {
        let m = mixture(ir::Phase::HenyeyGreenstein { g: 0.9 });
        let t = Truncation::new(&m, 60f64.to_radians());
        let b = 2.0;
        let peak = Peak::new(&m, &t, &[b + 0.1], vec![b]);
        let dir = DVec3::Z;
        let sun = crate::optics::phase::scatter_direction(dir, 20f64.to_radians().cos(), 0.3);
        let g = |d: DVec3| {
            [
                1.0,
                d.dot(dir),
                m.eval_t(0, 0.5 * (d - sun).length_squared()),
            ]
        };
        // Quadrature over the cone around dir, in (t = 1 − cos ψ, φ).
        let (nt, nphi) = (4000, 720);
        let mut want = [0.0; 3];
        for i in 0..nt {
            let tt = peak.t_cone * (i as f64 + 0.5) / nt as f64;
            let p = (m.eval_t(0, tt) - t.cap[0]).max(0.0) * b;
            for j in 0..nphi {
                let phi = std::f64::consts::TAU * (j as f64 + 0.5) / nphi as f64;
                let d = crate::optics::phase::scatter_direction(dir, 1.0 - tt, phi);
                let dw = peak.t_cone / nt as f64 * std::f64::consts::TAU / nphi as f64;
                for (w, v) in want.iter_mut().zip(g(d)) {
                    *w += p * v * dw / peak.rate;
                }
            }
        }
        assert!((want[0] - 1.0).abs() < 1e-3, "{want:?}");
        let mut spread = Vec::new();
        for toward in [None, Some(sun)] {
            let mut rng = Rng::new(7, 0);
            let n = 400_000;
            let (mut sum, mut sq) = ([0.0; 3], [0.0; 3]);
            let mut w = [0.0];
            for _ in 0..n {
                let d = peak.deflect(&m, &t, dir, toward, &mut rng, &mut w).unwrap();
                for (k, v) in g(d).iter().enumerate() {
                    sum[k] += w[0] * v;
                    sq[k] += (w[0] * v).powi(2);
                }
            }
            for k in 0..3 {
                let mean = sum[k] / n as f64;
                let se = ((sq[k] / n as f64 - mean * mean) / n as f64).sqrt();
                assert!(
                    (mean - want[k]).abs() < 4.0 * se + 1e-4 * want[k].abs(),
                    "guide {toward:?}, g{k}: {mean} ± {se}, want {}",
                    want[k]
                );
                if k == 2 {
                    spread.push(se);
                }
            }
        }
        assert!(spread[1] < spread[0], "the guide does not help: {spread:?}");
    }

    /// A band whose extinction is below the bands' mean peak rate (no
    /// scatterers, clear water, beside a band that scatters) would gain
    /// weight between deflections: the slab follows no peak (delta-M), and
    /// where every band's extinction covers the rate it does.
    #[test]
    fn a_band_below_the_mean_peak_rate_turns_deflection_off() {
        let m = crate::optics::phase::PhaseMixture::from_scatterers(&[ir::Scatterer {
            name: "x".into(),
            phase: ir::Phase::HenyeyGreenstein { g: 0.9 },
            b: vec![2.0, 0.0],
        }])
        .unwrap();
        let t = Truncation::new(&m, 60f64.to_radians());
        assert_eq!(Peak::new(&m, &t, &[2.3, 0.01], vec![2.0, 0.0]).rate, 0.0);
        let p = Peak::new(&m, &t, &[2.3, 1.5], vec![2.0, 0.0]);
        assert!(p.rate > 0.0 && p.rate <= 1.5, "{}", p.rate);
    }
}
