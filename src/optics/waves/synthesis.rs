//! Height-field synthesis by inverse FFT with seeded random phases.
//!
//! The spectral (random-phase) method of J. Tessendorf, "Simulating ocean
//! water", SIGGRAPH course notes (2001), on a periodic Lx × Ly patch sampled on an
//! Nx × Ny grid, at one instant. Each wavenumber k = (2πm/Lx, 2πn/Ly) gets the
//! amplitude that carries its share of the spectrum and a random phase φ:
//!
//!   ĥ(k) = √(½ (Ψ(k) + Ψ(−k)) Δkₓ Δk_y) e^{iφ(k)},   ĥ(−k) = ĥ(k)*,
//!
//! so the field is real and (Parseval) its variance is exactly
//! Σ Ψ Δkₓ Δk_y over the resolved modes: the discretised m₀. A frozen surface
//! cannot tell waves travelling along k from −k, hence Ψ(k) + Ψ(−k). The
//! amplitudes are deterministic (the random-phase model) rather than Rayleigh
//! distributed (Tessendorf's choice), which gives the same ensemble spectrum
//! with no sampling scatter in the patch's m₀. Slopes are the spectral
//! derivatives ∂h/∂x ↔ i kₓ ĥ, ∂h/∂y ↔ i k_y ĥ, exact for the band-limited field.
//! The mean (k = 0) and the Nyquist rows/columns of even grids (whose derivative
//! is undefined) are left empty; "resolved" means the remaining modes, all with
//! |kₓ| < π/Δx and |k_y| < π/Δy.
//!
//! Phases come from a counter-based hash of (seed, m, n) — the signed mode
//! numbers, not array positions — so a finer grid over the same patch keeps the
//! same long waves and the field is reproducible without any generator state.

use super::directional::DirectionalSpectrum;
use crate::scene::ir;
use glam::DVec3;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use std::f64::consts::PI;

/// Largest Nx·Ny accepted (2²⁴ points: three f64 fields of 400 MB).
pub const MAX_GRID_POINTS: usize = 1 << 24;

/// SplitMix64's finaliser (Steele, Lea & Flood 2014), a strong 64-bit mixer.
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in [0, 1) keyed by (seed, m, n): counter-based, no state.
pub fn hash_uniform(seed: u64, m: i64, n: i64) -> f64 {
    let a = mix64((m as u64).wrapping_mul(0xD1B5_4A32_D192_ED03) ^ 0x243F_6A88_85A3_08D3);
    let b = mix64((n as u64).wrapping_mul(0xABC9_8388_FB8F_AC03) ^ a);
    let h = mix64(seed.wrapping_add(0x9E37_79B9_7F4A_7C15) ^ b);
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Signed mode number of FFT index i on an n-point grid (n/2 → −n/2 for even n).
fn signed(i: usize, n: usize) -> i64 {
    if i < n.div_ceil(2) {
        i as i64
    } else {
        i as i64 - n as i64
    }
}

/// Unnormalised inverse 2-D DFT, rows (x, contiguous) then columns.
fn ifft2(data: &mut [Complex<f64>], nx: usize, ny: usize, planner: &mut FftPlanner<f64>) {
    planner.plan_fft_inverse(nx).process(data);
    let mut t = vec![Complex::new(0.0, 0.0); nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            t[i * ny + j] = data[j * nx + i];
        }
    }
    planner.plan_fft_inverse(ny).process(&mut t);
    for j in 0..ny {
        for i in 0..nx {
            data[j * nx + i] = t[i * ny + j];
        }
    }
}

/// A synthesised, periodic height field with its slopes.
#[derive(Clone, Debug, PartialEq)]
pub struct WaveField {
    nx: usize,
    ny: usize,
    lx: f64,
    ly: f64,
    height: Vec<f64>,
    slope_x: Vec<f64>,
    slope_y: Vec<f64>,
    resolved_m0: f64,
    resolved_slope_variance: f64,
}

impl WaveField {
    /// Synthesises the field of `spec` over `extent_m` = [Lx, Ly] on `grid` =
    /// [Nx, Ny] points (x east, y north; sample (i, j) at (i Lx/Nx, j Ly/Ny)).
    /// Errors for a non-positive extent, fewer than 2 points along an axis, or
    /// more than [`MAX_GRID_POINTS`].
    pub fn synthesize(
        spec: &DirectionalSpectrum,
        extent_m: [f64; 2],
        grid: [usize; 2],
        seed: u64,
    ) -> Result<WaveField, String> {
        let [lx, ly] = extent_m;
        let [nx, ny] = grid;
        if !(lx > 0.0 && ly > 0.0 && lx.is_finite() && ly.is_finite()) {
            return Err(format!(
                "wave patch extent {lx} m × {ly} m must be positive"
            ));
        }
        if nx < 2 || ny < 2 {
            return Err(format!(
                "wave grid {nx} × {ny} needs at least 2 points per axis"
            ));
        }
        if nx.checked_mul(ny).is_none_or(|n| n > MAX_GRID_POINTS) {
            return Err(format!(
                "wave grid {nx} × {ny} exceeds {MAX_GRID_POINTS} points"
            ));
        }
        let (dkx, dky) = (2.0 * PI / lx, 2.0 * PI / ly);
        let zero = Complex::new(0.0, 0.0);
        let mut h = vec![zero; nx * ny];
        let mut sx = vec![zero; nx * ny];
        let mut sy = vec![zero; nx * ny];
        let (mut m0, mut ms) = (0.0, 0.0);
        for j in 0..ny {
            let n = signed(j, ny);
            if ny % 2 == 0 && j == ny / 2 {
                continue;
            }
            for i in 0..nx {
                let m = signed(i, nx);
                if nx % 2 == 0 && i == nx / 2 {
                    continue;
                }
                // One representative per (k, −k) pair; skips k = 0.
                if !(n > 0 || (n == 0 && m > 0)) {
                    continue;
                }
                let (kx, ky) = (m as f64 * dkx, n as f64 * dky);
                let psi = spec.density(kx, ky) + spec.density(-kx, -ky);
                if !(psi > 0.0) {
                    continue;
                }
                let var = psi * dkx * dky; // the pair's share of m₀
                m0 += var;
                ms += (kx * kx + ky * ky) * var;
                let amp = (0.5 * var).sqrt();
                let phi = 2.0 * PI * hash_uniform(seed, m, n);
                let c = Complex::from_polar(amp, phi);
                let idx = j * nx + i;
                let pidx = ((ny - j) % ny) * nx + (nx - i) % nx;
                let cx = Complex::new(0.0, kx) * c;
                let cy = Complex::new(0.0, ky) * c;
                h[idx] = c;
                h[pidx] = c.conj();
                sx[idx] = cx;
                sx[pidx] = cx.conj();
                sy[idx] = cy;
                sy[pidx] = cy.conj();
            }
        }
        let mut planner = FftPlanner::new();
        for f in [&mut h, &mut sx, &mut sy] {
            ifft2(f, nx, ny, &mut planner);
        }
        let re = |v: Vec<Complex<f64>>| v.into_iter().map(|c| c.re).collect::<Vec<f64>>();
        Ok(WaveField {
            nx,
            ny,
            lx,
            ly,
            height: re(h),
            slope_x: re(sx),
            slope_y: re(sy),
            resolved_m0: m0,
            resolved_slope_variance: ms,
        })
    }

    /// From the scene IR's height field (Mitsuyasu spreading, see
    /// [`DirectionalSpectrum::from_ir`]).
    pub fn from_ir(hf: &ir::HeightField) -> Result<WaveField, String> {
        let spec = DirectionalSpectrum::from_ir(hf)?;
        WaveField::synthesize(
            &spec,
            hf.extent_m,
            [hf.grid[0] as usize, hf.grid[1] as usize],
            hf.seed,
        )
    }

    /// [Nx, Ny].
    pub fn grid(&self) -> [usize; 2] {
        [self.nx, self.ny]
    }

    /// [Lx, Ly], m.
    pub fn extent(&self) -> [f64; 2] {
        [self.lx, self.ly]
    }

    /// Heights, m, row-major: index j·Nx + i at (i Δx, j Δy).
    pub fn heights(&self) -> &[f64] {
        &self.height
    }

    /// ∂h/∂x and ∂h/∂y on the grid, same layout as [`WaveField::heights`].
    pub fn slopes(&self) -> (&[f64], &[f64]) {
        (&self.slope_x, &self.slope_y)
    }

    /// Σ Ψ Δkₓ Δk_y over the resolved modes (m²): the field's variance.
    pub fn resolved_m0(&self) -> f64 {
        self.resolved_m0
    }

    /// Σ k² Ψ Δkₓ Δk_y over the resolved modes: the mean square slope
    /// ⟨(∂h/∂x)² + (∂h/∂y)²⟩ of the field (wavenumbers below the Nyquist limit).
    pub fn resolved_slope_variance(&self) -> f64 {
        self.resolved_slope_variance
    }

    /// Sample variance of the grid heights, m².
    pub fn height_variance(&self) -> f64 {
        variance(&self.height)
    }

    /// Sample mean square slope of the grid, ⟨sₓ² + s_y²⟩.
    pub fn slope_variance(&self) -> f64 {
        let n = self.slope_x.len() as f64;
        self.slope_x
            .iter()
            .zip(&self.slope_y)
            .map(|(a, b)| a * a + b * b)
            .sum::<f64>()
            / n
    }

    fn bilinear(&self, f: &[f64], x: f64, y: f64) -> f64 {
        let x = if x.is_finite() { x } else { 0.0 };
        let y = if y.is_finite() { y } else { 0.0 };
        let u = x / self.lx * self.nx as f64;
        let v = y / self.ly * self.ny as f64;
        let (fu, fv) = (u.floor(), v.floor());
        let (tu, tv) = (u - fu, v - fv);
        let i0 = (fu as i64).rem_euclid(self.nx as i64) as usize;
        let j0 = (fv as i64).rem_euclid(self.ny as i64) as usize;
        let i1 = (i0 + 1) % self.nx;
        let j1 = (j0 + 1) % self.ny;
        let at = |i: usize, j: usize| f[j * self.nx + i];
        (1.0 - tv) * ((1.0 - tu) * at(i0, j0) + tu * at(i1, j0))
            + tv * ((1.0 - tu) * at(i0, j1) + tu * at(i1, j1))
    }

    /// Height at (x, y), m, bilinear between grid points, periodic.
    pub fn height(&self, x: f64, y: f64) -> f64 {
        self.bilinear(&self.height, x, y)
    }

    /// Slopes (∂h/∂x, ∂h/∂y) at (x, y): the spectral slopes, bilinear.
    pub fn slope(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.bilinear(&self.slope_x, x, y),
            self.bilinear(&self.slope_y, x, y),
        )
    }

    /// Upward unit normal (−∂h/∂x, −∂h/∂y, 1)/‖·‖ at (x, y).
    pub fn normal(&self, x: f64, y: f64) -> DVec3 {
        let (a, b) = self.slope(x, y);
        DVec3::new(-a, -b, 1.0).normalize()
    }
}

fn variance(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n
}

#[cfg(test)]
mod tests {
    use super::super::spectrum::FrequencySpectrum;
    use super::super::spreading::Spreading;
    use super::*;

    fn jonswap_case() -> DirectionalSpectrum {
        // U = 10 m/s, F = 100 km: ω_p ≈ 1.0 rad/s, λ_p ≈ 60 m, Hs ≈ 1.5 m.
        let j = FrequencySpectrum::jonswap(10.0, 100e3, 3.3).unwrap();
        DirectionalSpectrum::new(
            j.clone(),
            Spreading::Mitsuyasu {
                omega_p: j.omega_peak(),
                wind_mps: 10.0,
            },
            45.0,
            None,
        )
    }

    #[test]
    fn jonswap_field_variance_matches_m0() {
        let spec = jonswap_case();
        let f = WaveField::synthesize(&spec, [1000.0, 1000.0], [256, 256], 42).unwrap();
        let m0 = spec.spectrum.m0();
        let var = f.height_variance();
        // Parseval: the field carries exactly the resolved share.
        assert!(
            (var / f.resolved_m0() - 1.0).abs() < 1e-9,
            "{var} vs {}",
            f.resolved_m0()
        );
        // The grid resolves the peak (16 Δk per k_p) and the tail to 2.7 ω_p.
        let ratio = var / m0;
        eprintln!("JONSWAP 10 m/s 100 km, 1000 m / 256²: var {var} m², m0 {m0} m², ratio {ratio}");
        assert!((ratio - 1.0).abs() < 0.05, "variance / m0 = {ratio}");
        let hs = 4.0 * var.sqrt();
        assert!((hs / spec.spectrum.significant_height() - 1.0).abs() < 0.03);
        // Heights have no mean (k = 0 empty) and are real.
        let mean = f.heights().iter().sum::<f64>() / f.heights().len() as f64;
        assert!(mean.abs() < 1e-12);
    }

    #[test]
    fn slopes_are_the_derivative_of_the_heights() {
        let spec = jonswap_case();
        let (nx, ny) = (128, 96);
        let f = WaveField::synthesize(&spec, [400.0, 300.0], [nx, ny], 3).unwrap();
        // Sample slope variance equals the spectral Σ k²Ψ Δk² (Parseval).
        assert!((f.slope_variance() / f.resolved_slope_variance() - 1.0).abs() < 1e-9);
        // Central differences of the heights see each mode's slope scaled by
        // sin(kΔx)/(kΔx) ≤ 1: strongly correlated with the spectral slope, with a
        // regression ratio a little below 1 (a wrong axis, sign or 2π would not be).
        let (dx, dy) = (400.0 / nx as f64, 300.0 / ny as f64);
        let h = f.heights();
        let (sx, sy) = f.slopes();
        let (mut sxy, mut sss, mut fff) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for j in 0..ny {
            for i in 0..nx {
                let dxh = (h[j * nx + (i + 1) % nx] - h[j * nx + (i + nx - 1) % nx]) / (2.0 * dx);
                let dyh =
                    (h[((j + 1) % ny) * nx + i] - h[((j + ny - 1) % ny) * nx + i]) / (2.0 * dy);
                for (a, (d, s)) in [(dxh, sx[j * nx + i]), (dyh, sy[j * nx + i])]
                    .into_iter()
                    .enumerate()
                {
                    sxy[a] += d * s;
                    sss[a] += s * s;
                    fff[a] += d * d;
                }
            }
        }
        for a in 0..2 {
            let corr = sxy[a] / (sss[a] * fff[a]).sqrt();
            let ratio = sxy[a] / sss[a];
            assert!(corr > 0.9, "axis {a}: correlation {corr}");
            assert!(ratio > 0.7 && ratio <= 1.0, "axis {a}: regression {ratio}");
        }
    }

    #[test]
    fn finer_grid_keeps_the_long_waves() {
        // Phases are keyed by mode number: a finer grid over the same patch adds
        // short waves but keeps the long ones (the coarse grid's modes).
        let spec = jonswap_case();
        let c = WaveField::synthesize(&spec, [400.0, 300.0], [128, 96], 3).unwrap();
        let fine = WaveField::synthesize(&spec, [400.0, 300.0], [512, 96], 3).unwrap();
        let other = WaveField::synthesize(&spec, [400.0, 300.0], [512, 96], 4).unwrap();
        let (mut d_same, mut d_other) = (0.0, 0.0);
        for j in 0..96 {
            for i in 0..128 {
                let hc = c.heights()[j * 128 + i];
                d_same += (hc - fine.heights()[j * 512 + 4 * i]).powi(2);
                d_other += (hc - other.heights()[j * 512 + 4 * i]).powi(2);
            }
        }
        let n = (96 * 128) as f64;
        let sd = c.height_variance().sqrt();
        let (rs, ro) = ((d_same / n).sqrt() / sd, (d_other / n).sqrt() / sd);
        assert!(rs < 0.25, "same seed, finer grid: rms difference {rs} σ");
        assert!(ro > 1.0, "another seed should be uncorrelated: {ro} σ");
    }

    #[test]
    fn interpolation_is_periodic_and_exact_at_nodes() {
        let spec = jonswap_case();
        let f = WaveField::synthesize(&spec, [200.0, 100.0], [64, 32], 9).unwrap();
        let h = f.heights();
        let (dx, dy) = (200.0 / 64.0, 100.0 / 32.0);
        assert!((f.height(5.0 * dx, 7.0 * dy) - h[7 * 64 + 5]).abs() < 1e-12);
        assert!((f.height(5.0 * dx + 200.0, 7.0 * dy - 300.0) - h[7 * 64 + 5]).abs() < 1e-9);
        let mid = f.height(5.5 * dx, 7.0 * dy);
        assert!((mid - 0.5 * (h[7 * 64 + 5] + h[7 * 64 + 6])).abs() < 1e-12);
        let n = f.normal(13.0, -4.0);
        assert!((n.length() - 1.0).abs() < 1e-12 && n.z > 0.0);
        assert!(f.height(f64::NAN, 1.0).is_finite());
    }

    #[test]
    fn different_seeds_differ_same_seed_repeats() {
        let spec = jonswap_case();
        let a = WaveField::synthesize(&spec, [200.0, 200.0], [32, 32], 1).unwrap();
        let b = WaveField::synthesize(&spec, [200.0, 200.0], [32, 32], 1).unwrap();
        let c = WaveField::synthesize(&spec, [200.0, 200.0], [32, 32], 2).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.heights(), c.heights());
    }

    #[test]
    fn bad_grids_are_errors() {
        let spec = jonswap_case();
        assert!(WaveField::synthesize(&spec, [0.0, 1.0], [8, 8], 0).is_err());
        assert!(WaveField::synthesize(&spec, [1.0, 1.0], [1, 8], 0).is_err());
        assert!(WaveField::synthesize(&spec, [1.0, 1.0], [1 << 13, 1 << 12], 0).is_err());
        let hf = ir::HeightField {
            spectrum: ir::WaveSpectrum::Jonswap {
                wind_mps: 8.0,
                fetch_m: 15e3,
                gamma: 3.3,
            },
            wind_dir_deg: 10.0,
            extent_m: [100.0, 100.0],
            grid: [32, 32],
            seed: 4,
            depth_m: Some(10.0),
        };
        let f = WaveField::from_ir(&hf).unwrap();
        assert_eq!(f.grid(), [32, 32]);
        let bad = ir::HeightField {
            spectrum: ir::WaveSpectrum::PiersonMoskowitz { wind_mps: -1.0 },
            ..hf
        };
        assert!(WaveField::from_ir(&bad).is_err());
    }

    #[test]
    fn hash_is_uniform_enough() {
        // Mean and variance of 10⁴ hashed values: 1/2 and 1/12 within 4σ.
        let n = 10_000;
        let v: Vec<f64> = (0..n)
            .map(|i| hash_uniform(7, i % 100 - 50, i / 100))
            .collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 4.0 * (1.0 / 12.0 / n as f64).sqrt());
        assert!((var - 1.0 / 12.0).abs() < 0.005);
    }
}
