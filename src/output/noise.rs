//! A detector's noise: how many photoelectrons a pixel collects from the
//! radiance the camera computed, and the signal-to-noise ratio that shot
//! and read noise leave, so a sensor designer sees SNR per band.
//!
//! Per pixel and band: N = L Δλ · A · Ω · t · QE · λ/(h c), with L the
//! spectral radiance (W m⁻² sr⁻¹ nm⁻¹), Δλ the band width, A = π D²/4 the
//! entrance pupil, Ω the pixel's solid angle through a pinhole,
//! (2 tan(fov/2)/W)² cos³θ at θ off axis, t the exposure and QE the quantum
//! efficiency; λ/(hc) turns joules into photons. Shot noise is Poisson
//! (variance N), read noise Gaussian (σᵣ electrons rms): SNR = N / √(N + σᵣ²).
//! Not modelled: dark current, quantisation, full-well saturation, optics
//! transmission, the Monte Carlo noise of L itself.

use crate::output::image::SpectralImage;
use crate::scene::ir::Detector;

/// Planck's constant, J s (exact, SI 2019).
const PLANCK: f64 = 6.626_070_15e-34;
/// The speed of light, m s⁻¹ (exact).
const LIGHT: f64 = 299_792_458.0;

/// Photoelectrons per pixel and band, band-sequential like `si`.
pub fn electrons(si: &SpectralImage, det: &Detector, fov_deg: f64) -> Vec<f64> {
    let (w, h) = (si.width(), si.height());
    let tan_half = (fov_deg.to_radians() / 2.0).tan();
    let step = 2.0 * tan_half / w as f64;
    let plane =
        |x: f64, y: f64| crate::render::sensors::camera::pinhole_plane(x, y, w, h, tan_half);
    let area = std::f64::consts::PI * det.aperture_m * det.aperture_m / 4.0;
    let mut out = Vec::with_capacity(w * h * si.bands());
    for b in 0..si.bands() {
        let nm = si.center_nm()[b];
        let per_joule = nm * 1e-9 / (PLANCK * LIGHT);
        let k = si.width_nm()[b] * area * det.exposure_s * det.qe[b] * per_joule;
        for (p, l) in si.band(b).iter().enumerate() {
            let (u, v) = plane((p % w) as f64 + 0.5, (p / w) as f64 + 0.5);
            let cos = 1.0 / (1.0 + u * u + v * v).sqrt();
            out.push(*l as f64 * k * step * step * cos.powi(3));
        }
    }
    out
}

/// SNR of `n` electrons with read noise `read_e` (electrons rms).
pub fn snr(n: f64, read_e: f64) -> f64 {
    if n <= 0.0 {
        0.0
    } else {
        n / (n + read_e * read_e).sqrt()
    }
}

/// The SNR image (band-sequential, same bands as `si`).
pub fn snr_image(si: &SpectralImage, det: &Detector, fov_deg: f64) -> SpectralImage {
    let data: Vec<f32> = electrons(si, det, fov_deg)
        .iter()
        .map(|n| snr(*n, det.read_noise_e) as f32)
        .collect();
    SpectralImage::new(
        si.width(),
        si.height(),
        si.center_nm().to_vec(),
        si.width_nm().to_vec(),
        data,
    )
    .expect("same shape as the radiance image")
}

/// Per band: the median SNR and electrons, and the least and greatest SNR.
pub fn summary(si: &SpectralImage, det: &Detector, fov_deg: f64) -> serde_json::Value {
    let n = electrons(si, det, fov_deg);
    let px = si.width() * si.height();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut rows = Vec::new();
    for b in 0..si.bands() {
        let e: Vec<f64> = n[b * px..(b + 1) * px].to_vec();
        let s: Vec<f64> = e.iter().map(|x| snr(*x, det.read_noise_e)).collect();
        rows.push(serde_json::json!({
            "band_nm": si.center_nm()[b],
            "median_electrons": median(e),
            "median_snr": median(s.clone()),
            "min_snr": s.iter().copied().fold(f64::INFINITY, f64::min),
            "max_snr": s.iter().copied().fold(0.0, f64::max),
        }));
    }
    serde_json::json!({
        "detector": det,
        "method": "N = L Δλ A Ω t QE λ/(hc) per pixel (pinhole Ω with cos³ falloff), SNR = N/√(N + σ_read²): shot and read noise only",
        "bands": rows,
    })
}
