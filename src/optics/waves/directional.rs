//! The directional wavenumber spectrum Ψ(k) (m⁴), from a frequency spectrum, a
//! spreading function and the dispersion relation.
//!
//! Energy in dω dθ equals energy in the wavenumber plane, S(ω) D(θ) dω dθ =
//! Ψ(k) k dk dθ, so Ψ(kₓ, k_y) = S(ω(k)) (dω/dk) D(θ; ω) / k with θ the angle of
//! k from the wind (e.g. L. H. Holthuijsen, *Waves in Oceanic and Coastal Waters*,
//! Cambridge, 2007, §3.5.7). Then m₀ = ∫∫ Ψ dkₓ dk_y and the mean square slope
//! of the resolved waves is ∫∫ k² Ψ dkₓ dk_y.

use super::dispersion::{group_velocity, omega};
use super::spectrum::FrequencySpectrum;
use super::spreading::Spreading;
use crate::scene::ir;

#[derive(Clone, Debug, PartialEq)]
pub struct DirectionalSpectrum {
    pub spectrum: FrequencySpectrum,
    pub spreading: Spreading,
    /// Unit vector the wind blows toward, (east, north).
    pub wind_dir: [f64; 2],
    /// Water depth for the dispersion relation, m; None = deep.
    pub depth_m: Option<f64>,
}

impl DirectionalSpectrum {
    /// `wind_dir_deg`: clockwise from north, the direction the wind blows toward
    /// (the IR's convention); non-finite is taken as 0 (north).
    pub fn new(
        spectrum: FrequencySpectrum,
        spreading: Spreading,
        wind_dir_deg: f64,
        depth_m: Option<f64>,
    ) -> Self {
        let a = if wind_dir_deg.is_finite() {
            wind_dir_deg.to_radians()
        } else {
            0.0
        };
        DirectionalSpectrum {
            spectrum,
            spreading,
            wind_dir: [a.sin(), a.cos()],
            depth_m: depth_m.filter(|h| *h > 0.0 && h.is_finite()),
        }
    }

    /// From the IR's height field, with Mitsuyasu spreading (the IR has no
    /// spreading field; Mitsuyasu's s(ω) is the standard choice for wind seas).
    pub fn from_ir(hf: &ir::HeightField) -> Result<Self, String> {
        let spectrum = FrequencySpectrum::from_ir(&hf.spectrum)?;
        let spreading = Spreading::Mitsuyasu {
            omega_p: spectrum.omega_peak(),
            wind_mps: spectrum.wind_mps(),
        };
        Ok(Self::new(spectrum, spreading, hf.wind_dir_deg, hf.depth_m))
    }

    /// Ψ(kₓ, k_y), m⁴ (kₓ east, k_y north, rad/m). 0 at k = 0.
    pub fn density(&self, kx: f64, ky: f64) -> f64 {
        let k = kx.hypot(ky);
        if !(k > 0.0) || !k.is_finite() {
            return 0.0;
        }
        let w = omega(k, self.depth_m);
        let cos_t = (kx * self.wind_dir[0] + ky * self.wind_dir[1]) / k;
        let sin_t = (kx * self.wind_dir[1] - ky * self.wind_dir[0]) / k;
        let theta = sin_t.atan2(cos_t);
        let v = self.spectrum.density(w)
            * group_velocity(k, self.depth_m)
            * self.spreading.density(theta, w)
            / k;
        if v.is_finite() { v } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dispersion::wavenumber;
    use super::*;
    use crate::optics::testutil::simpson;
    use std::f64::consts::PI;

    fn spectra() -> Vec<DirectionalSpectrum> {
        let j = FrequencySpectrum::jonswap(10.0, 50e3, 3.3).unwrap();
        let p = FrequencySpectrum::pierson_moskowitz(7.0).unwrap();
        vec![
            DirectionalSpectrum::new(
                j.clone(),
                Spreading::Mitsuyasu {
                    omega_p: j.omega_peak(),
                    wind_mps: 10.0,
                },
                30.0,
                None,
            ),
            DirectionalSpectrum::new(j, Spreading::Cos2, 200.0, Some(8.0)),
            DirectionalSpectrum::new(p, Spreading::Cos2s { s: 4.0 }, -90.0, None),
        ]
    }

    /// ∫∫ Ψ kⁿ dkₓ dk_y for k ≤ k_max, polar coordinates (ln k, θ), Simpson.
    fn polar(d: &DirectionalSpectrum, power: i32, k_max: f64) -> f64 {
        simpson(
            |x| {
                let k = x.exp();
                let ring = simpson(|t| d.density(k * t.cos(), k * t.sin()), -PI, PI, 360);
                ring * k.powi(power) * k * k // dk = k d(ln k); area k dk dθ
            },
            (1e-3f64).ln(),
            k_max.ln(),
            1500,
        )
    }

    #[test]
    fn wavenumber_spectrum_conserves_variance() {
        for d in spectra() {
            let m0 = d.spectrum.m0();
            let i = polar(&d, 0, 200.0);
            assert!(
                (i / m0 - 1.0).abs() < 1e-5,
                "{:?}: ∫Ψ = {i}, m0 = {m0}",
                d.spreading
            );
        }
    }

    #[test]
    fn slope_moment_matches_one_dimensional_integral() {
        // ∫∫_{k<kc} k² Ψ = ∫_{ω<ω(kc)} k(ω)² S(ω) dω.
        for d in spectra() {
            let kc = 1.5;
            let wc = omega(kc, d.depth_m);
            let one_d = simpson(
                |x| {
                    let w = x.exp();
                    wavenumber(w, d.depth_m).powi(2) * d.spectrum.density(w) * w
                },
                (0.05f64).ln(),
                wc.ln(),
                20_000,
            );
            let two_d = polar(&d, 2, kc);
            assert!((two_d / one_d - 1.0).abs() < 1e-5, "{two_d} vs {one_d}");
        }
    }

    #[test]
    fn wind_direction_convention() {
        // Wind toward east (90°): energy travels along +x, none along −x (cos²).
        let j = FrequencySpectrum::jonswap(10.0, 50e3, 3.3).unwrap();
        let kp = j.omega_peak().powi(2) / super::super::spectrum::GRAVITY;
        let d = DirectionalSpectrum::new(j, Spreading::Cos2, 90.0, None);
        assert!(d.density(kp, 0.0) > 0.0);
        assert_eq!(d.density(-kp, 0.0), 0.0);
        assert!(d.density(0.0, kp) < 1e-12 * d.density(kp, 0.0));
    }
}
