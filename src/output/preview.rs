//! sRGB PNG preview of a spectral image.
//!
//! Why: a quick look at a render must not need an EXR viewer. Pipeline per
//! pixel: band radiances → CIE XYZ (band-integrated matching functions,
//! [`super::cie`]) → white balance (Bradford to D65) → linear sRGB
//! (IEC 61966-2-1) → exposure scale → clip to \[0, 1\] → sRGB transfer curve →
//! 8 bits, encoded with `png` and written atomically.
//!
//! **Exposure.** [`Exposure::Auto`] scales so that the given percentile of
//! each pixel's brightest linear channel maps to `white` (default: the
//! 99th percentile to 1.0, so about 1 % of pixels clip — robust to a few
//! glints, unlike scaling by the maximum). The brightest channel, not the
//! luminance: a saturated blue sky through Snell's window has a modest Y but
//! a blue channel far above it, and a luminance rule let a tenth of a
//! diver's image clip. If that percentile is zero the
//! maximum is used; an all-black image keeps scale 1. [`Exposure::Manual`]
//! multiplies XYZ by a fixed factor (for consistent exposure across frames).
//!
//! Out-of-gamut colours (negative linear components, e.g. monochromatic
//! light) are clipped to 0 per channel; non-finite radiances count as 0.
//!
//! **One band** has no colour: its preview is grey (the band's radiance on
//! every channel), not the matching functions' hue of that wavelength.

use super::atomic::write_atomic_bytes;
use super::cie::{WhiteBalance, band_weights, mat_vec, srgb_encode, xyz_to_rgb_balanced};
use super::image::SpectralImage;
use std::path::Path;
use thiserror::Error;

/// Why a preview could not be produced.
#[derive(Debug, Error)]
pub enum PreviewError {
    /// File-system error.
    #[error("i/o error: {0}")]
    Io(#[from] std::io::Error),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
    /// The image is too large for PNG (dimensions beyond u32).
    #[error("image too large for PNG: {0} x {1}")]
    TooLarge(usize, usize),
    /// A white-balance spectrum with the wrong number of bands.
    #[error("white-balance illuminant has {0} values for {1} bands")]
    IlluminantLength(usize, usize),
}

/// How to map radiance to display brightness (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exposure {
    /// Scale so that the `percentile` (0–1) of luminance maps to `white`.
    Auto {
        /// Fraction of pixels at or below the reference luminance, e.g. 0.99.
        percentile: f64,
        /// Linear display value the reference luminance maps to, e.g. 1.0.
        white: f64,
    },
    /// Fixed multiplier on XYZ (display linear = scale × XYZ-derived RGB).
    Manual(f64),
}

impl Default for Exposure {
    fn default() -> Self {
        Exposure::Auto {
            percentile: 0.99,
            white: 1.0,
        }
    }
}

/// Preview settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewOptions {
    /// Exposure rule.
    pub exposure: Exposure,
    /// Which spectrum renders neutral.
    pub white_balance: WhiteBalance,
}

impl Default for PreviewOptions {
    fn default() -> Self {
        PreviewOptions {
            exposure: Exposure::default(),
            white_balance: WhiteBalance::EqualEnergy,
        }
    }
}

/// An 8-bit sRGB image, row-major RGB triplets, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Srgb8 {
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `3 · width · height` bytes.
    pub rgb: Vec<u8>,
    /// The exposure multiplier applied to XYZ.
    pub scale: f64,
}

/// Linear (balanced, unexposed) sRGB of every pixel.
pub fn linear_rgb(image: &SpectralImage, wb: &WhiteBalance) -> Result<Vec<[f64; 3]>, PreviewError> {
    if let WhiteBalance::Illuminant(s) = wb
        && s.len() != image.bands()
    {
        return Err(PreviewError::IlluminantLength(s.len(), image.bands()));
    }
    let weights = band_weights(image.center_nm(), image.width_nm());
    let m = xyz_to_rgb_balanced(wb, &weights);
    let n = image.width() * image.height();
    let mut xyz = vec![[0.0f64; 3]; n];
    for (b, w) in weights.iter().enumerate() {
        for (p, &v) in xyz.iter_mut().zip(image.band(b)) {
            let v = if v.is_finite() { v as f64 } else { 0.0 };
            p[0] += v * w[0];
            p[1] += v * w[1];
            p[2] += v * w[2];
        }
    }
    Ok(xyz.into_iter().map(|p| mat_vec(&m, p)).collect())
}

/// The brightest linear channel: what clips first.
fn brightest(c: [f64; 3]) -> f64 {
    c[0].max(c[1]).max(c[2])
}

/// The exposure multiplier for `rgb` under `exposure`.
pub fn exposure_scale(rgb: &[[f64; 3]], exposure: Exposure) -> f64 {
    match exposure {
        Exposure::Manual(s) => {
            if s.is_finite() && s >= 0.0 {
                s
            } else {
                1.0
            }
        }
        Exposure::Auto { percentile, white } => {
            let white = if white.is_finite() && white > 0.0 {
                white
            } else {
                1.0
            };
            let p = if percentile.is_finite() {
                percentile.clamp(0.0, 1.0)
            } else {
                0.99
            };
            let mut ys: Vec<f64> = rgb
                .iter()
                .map(|&c| brightest(c).max(0.0))
                .filter(|y| y.is_finite())
                .collect();
            if ys.is_empty() {
                return 1.0;
            }
            let k = ((p * (ys.len() - 1) as f64).round() as usize).min(ys.len() - 1);
            let (_, yp, _) = ys.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
            let mut y_ref = *yp;
            if y_ref <= 0.0 {
                y_ref = ys.iter().cloned().fold(0.0, f64::max);
            }
            if y_ref > 0.0 { white / y_ref } else { 1.0 }
        }
    }
}

/// Linear sRGB for display: [`linear_rgb`], except that a single band is
/// grey (its value in each channel) rather than that wavelength's hue.
pub fn display_rgb(
    image: &SpectralImage,
    wb: &WhiteBalance,
) -> Result<Vec<[f64; 3]>, PreviewError> {
    Ok(if image.bands() == 1 {
        image
            .band(0)
            .iter()
            .map(|&v| {
                let v = if v.is_finite() {
                    (v as f64).max(0.0)
                } else {
                    0.0
                };
                [v; 3]
            })
            .collect()
    } else {
        linear_rgb(image, wb)?
    })
}

/// Converts a spectral image to 8-bit sRGB.
pub fn to_srgb8(image: &SpectralImage, opts: &PreviewOptions) -> Result<Srgb8, PreviewError> {
    let lin = display_rgb(image, &opts.white_balance)?;
    let scale = exposure_scale(&lin, opts.exposure);
    let mut rgb = Vec::with_capacity(lin.len() * 3);
    for c in &lin {
        for v in c {
            rgb.push((srgb_encode(v * scale) * 255.0).round() as u8);
        }
    }
    Ok(Srgb8 {
        width: image.width(),
        height: image.height(),
        rgb,
        scale,
    })
}

/// PNG bytes (8-bit RGB, with an sRGB chunk) of an sRGB image.
pub fn encode_png(img: &Srgb8) -> Result<Vec<u8>, PreviewError> {
    let (w, h) = (
        u32::try_from(img.width).map_err(|_| PreviewError::TooLarge(img.width, img.height))?,
        u32::try_from(img.height).map_err(|_| PreviewError::TooLarge(img.width, img.height))?,
    );
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut wr = enc
            .write_header()
            .map_err(|e| PreviewError::Png(e.to_string()))?;
        wr.write_image_data(&img.rgb)
            .map_err(|e| PreviewError::Png(e.to_string()))?;
        wr.finish().map_err(|e| PreviewError::Png(e.to_string()))?;
    }
    Ok(out)
}

/// Renders and writes the preview PNG atomically; returns the exposure scale used.
pub fn write_preview_png(
    path: &Path,
    image: &SpectralImage,
    opts: &PreviewOptions,
) -> Result<f64, PreviewError> {
    let img = to_srgb8(image, opts)?;
    let bytes = encode_png(&img)?;
    write_atomic_bytes(path, &bytes)?;
    Ok(img.scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_image(value: f32) -> SpectralImage {
        // 360–830 nm in 5 nm bands, covering the whole table.
        let centers: Vec<f64> = (0..94).map(|i| 362.5 + 5.0 * i as f64).collect();
        let widths = vec![5.0; centers.len()];
        let n = centers.len();
        SpectralImage::new(2, 2, centers, widths, vec![value; 4 * n]).unwrap()
    }

    /// One band previews grey: equal channels, brighter pixels lighter.
    #[test]
    fn a_single_band_is_grey() {
        let data = vec![0.1f32, 0.2, 0.4, 0.8];
        let im = SpectralImage::new(2, 2, vec![550.0], vec![10.0], data).unwrap();
        let s = to_srgb8(&im, &PreviewOptions::default()).unwrap();
        for p in s.rgb.chunks(3) {
            assert!(p[0] == p[1] && p[1] == p[2], "not grey: {p:?}");
        }
        assert!(s.rgb[0] < s.rgb[3] && s.rgb[3] < s.rgb[6]);
    }

    /// Auto exposure clips about 1 % of pixels in any channel: a saturated
    /// blue covering a fifth of the image (modest luminance, bright blue
    /// channel) must not clip wholesale, as a luminance rule would.
    #[test]
    fn auto_exposure_clips_few_pixels_of_a_saturated_colour() {
        let centers: Vec<f64> = (0..31).map(|i| 400.0 + 10.0 * i as f64).collect();
        let (w, h) = (20, 20);
        let mut data = vec![0f32; w * h * centers.len()];
        for (b, c) in centers.iter().enumerate() {
            for p in 0..w * h {
                // A fifth of the pixels deep blue, the rest a dim grey.
                let v = if p % 5 == 0 {
                    // Blue pixels of graded brightness, 0.5 to 1.
                    if *c < 480.0 {
                        0.5 + 0.5 * p as f32 / (w * h) as f32
                    } else {
                        0.0
                    }
                } else {
                    0.05
                };
                data[b * w * h + p] = v;
            }
        }
        let im = SpectralImage::new(w, h, centers.clone(), vec![10.0; 31], data).unwrap();
        let s = to_srgb8(&im, &PreviewOptions::default()).unwrap();
        let clipped = s.rgb.chunks(3).filter(|p| p.contains(&255)).count();
        assert!(
            clipped <= (w * h) / 50,
            "{clipped} of {} pixels clip",
            w * h
        );
    }

    #[test]
    fn equal_energy_is_neutral_grey_with_e_white_balance() {
        let im = flat_image(0.01);
        let lin = linear_rgb(&im, &WhiteBalance::EqualEnergy).unwrap();
        let c = lin[0];
        let mean = (c[0] + c[1] + c[2]) / 3.0;
        for v in c {
            assert!((v / mean - 1.0).abs() < 1e-3, "not neutral: {c:?}");
        }
        // Without balancing, E is pinkish in sRGB (R > G > B; E's chromaticity
        // (1/3, 1/3) lies toward red/magenta of D65's (0.3127, 0.3290)).
        let raw = linear_rgb(&im, &WhiteBalance::None).unwrap()[0];
        assert!(raw[0] > raw[1] && raw[1] > raw[2], "{raw:?}");
        // Auto exposure: the 99th percentile (all pixels equal) → white → 255.
        let s = to_srgb8(&im, &PreviewOptions::default()).unwrap();
        assert!(s.rgb.iter().all(|&v| v >= 254), "{:?}", &s.rgb[..3]);
        // Manual exposure to mid grey: equal 8-bit channels (±1).
        let opts = PreviewOptions {
            exposure: Exposure::Manual(0.18 / (mean * 1.0)),
            white_balance: WhiteBalance::EqualEnergy,
        };
        let s = to_srgb8(&im, &opts).unwrap();
        let (r, g, b) = (s.rgb[0] as i32, s.rgb[1] as i32, s.rgb[2] as i32);
        assert!((r - g).abs() <= 1 && (g - b).abs() <= 1, "{r} {g} {b}");
        assert!((r - 118).abs() <= 2, "mid grey encodes to ≈ 118, got {r}");
    }

    #[test]
    fn illuminant_white_balance_neutralises_that_spectrum() {
        // A blue-tilted illuminant renders neutral when it is the white.
        let centers: Vec<f64> = (0..31).map(|i| 400.0 + 10.0 * i as f64).collect();
        let widths = vec![10.0; 31];
        let spec: Vec<f64> = centers.iter().map(|c| 2.0 - (c - 400.0) / 300.0).collect();
        let data: Vec<f32> = spec.iter().map(|&v| v as f32).collect();
        let im = SpectralImage::new(1, 1, centers, widths, data).unwrap();
        let c = linear_rgb(&im, &WhiteBalance::Illuminant(spec.clone())).unwrap()[0];
        let mean = (c[0] + c[1] + c[2]) / 3.0;
        for v in c {
            assert!((v / mean - 1.0).abs() < 1e-3, "{c:?}");
        }
        let raw = linear_rgb(&im, &WhiteBalance::EqualEnergy).unwrap()[0];
        assert!(
            raw[2] > raw[0],
            "blue-tilted spectrum should look blue under E: {raw:?}"
        );
        assert!(linear_rgb(&im, &WhiteBalance::Illuminant(vec![1.0; 3])).is_err());
    }

    #[test]
    fn monochromatic_610_is_red() {
        let centers: Vec<f64> = (0..31).map(|i| 400.0 + 10.0 * i as f64).collect();
        let widths = vec![10.0; 31];
        let mut data = vec![0.0f32; 31];
        data[21] = 1.0; // 610 nm
        assert_eq!(centers[21], 610.0);
        let im = SpectralImage::new(1, 1, centers, widths, data).unwrap();
        let s = to_srgb8(&im, &PreviewOptions::default()).unwrap();
        let (r, g, b) = (s.rgb[0], s.rgb[1], s.rgb[2]);
        assert!(
            r > 200 && r as u32 > 2 * g as u32 && r as u32 > 2 * b as u32,
            "{r} {g} {b}"
        );
        // And 460 nm is blue, 530 nm green.
        for (band, ch) in [(6usize, 2usize), (13, 1)] {
            let mut d = vec![0.0f32; 31];
            d[band] = 1.0;
            let im = SpectralImage::new(
                1,
                1,
                (0..31).map(|i| 400.0 + 10.0 * i as f64).collect(),
                vec![10.0; 31],
                d,
            )
            .unwrap();
            let s = to_srgb8(&im, &PreviewOptions::default()).unwrap();
            let max = (0..3).max_by_key(|&k| s.rgb[k]).unwrap();
            assert_eq!(max, ch, "band {band}: {:?}", &s.rgb);
        }
    }

    #[test]
    fn png_is_valid_and_decodes_to_the_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("preview.png");
        let mut im = flat_image(0.0);
        // Left column bright, right dark; NaN and ∞ must not break it.
        for b in 0..im.bands() {
            im.set(0, 0, b, 1.0);
            im.set(0, 1, b, 1.0);
            im.set(1, 1, b, f32::NAN);
        }
        im.set(1, 0, 3, f32::INFINITY);
        write_preview_png(&p, &im, &PreviewOptions::default()).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (2, 2));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert!(
            buf[0] > 200 && buf[3] == 0 && buf[9] == 0,
            "{:?}",
            &buf[..12]
        );
        // All-black image: finite, scale 1, all zeros.
        let s = to_srgb8(&flat_image(0.0), &PreviewOptions::default()).unwrap();
        assert_eq!(s.scale, 1.0);
        assert!(s.rgb.iter().all(|&v| v == 0));
    }
}
