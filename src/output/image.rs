//! The in-memory spectral image every output writer consumes.
//!
//! Why one type: EXR, ENVI and the PNG preview all need the same facts (size,
//! band centres and widths, the samples), and validating them once here means
//! the writers cannot disagree about layout.
//!
//! Layout: band-sequential (BSQ), `data[b·W·H + y·W + x]`, row 0 at the
//! top of the image (as EXR and ENVI store it), values in the sensor's unit
//! (spectral radiance, W m⁻² sr⁻¹ nm⁻¹, for cameras).

use thiserror::Error;

/// Why a spectral image is malformed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ImageError {
    /// Width or height is zero.
    #[error("image has zero size ({0} x {1})")]
    ZeroSize(usize, usize),
    /// No band.
    #[error("image has no band")]
    NoBands,
    /// Band centres and widths differ in count.
    #[error("{0} band centres but {1} band widths")]
    BandMismatch(usize, usize),
    /// Band centres not finite, positive and strictly increasing, or a width
    /// not finite and positive.
    #[error(
        "band grid invalid at band {0}: centres must be finite, positive, increasing; widths finite and positive"
    )]
    BadBands(usize),
    /// Data length differs from width × height × bands.
    #[error("data has {got} samples, expected {expected} (width x height x bands)")]
    DataLength {
        /// Samples supplied.
        got: usize,
        /// Samples required.
        expected: usize,
    },
}

/// A spectral image: one f32 plane per band, BSQ layout (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SpectralImage {
    width: usize,
    height: usize,
    center_nm: Vec<f64>,
    width_nm: Vec<f64>,
    data: Vec<f32>,
}

impl SpectralImage {
    /// Validates and wraps the planes.
    pub fn new(
        width: usize,
        height: usize,
        center_nm: Vec<f64>,
        width_nm: Vec<f64>,
        data: Vec<f32>,
    ) -> Result<Self, ImageError> {
        if width == 0 || height == 0 {
            return Err(ImageError::ZeroSize(width, height));
        }
        if center_nm.is_empty() {
            return Err(ImageError::NoBands);
        }
        if center_nm.len() != width_nm.len() {
            return Err(ImageError::BandMismatch(center_nm.len(), width_nm.len()));
        }
        for (i, (&c, &w)) in center_nm.iter().zip(&width_nm).enumerate() {
            let increasing = i == 0 || c > center_nm[i - 1];
            if !(c.is_finite() && c > 0.0 && w.is_finite() && w > 0.0 && increasing) {
                return Err(ImageError::BadBands(i));
            }
        }
        let expected = width
            .checked_mul(height)
            .and_then(|p| p.checked_mul(center_nm.len()))
            .unwrap_or(usize::MAX);
        if data.len() != expected {
            return Err(ImageError::DataLength {
                got: data.len(),
                expected,
            });
        }
        Ok(SpectralImage {
            width,
            height,
            center_nm,
            width_nm,
            data,
        })
    }

    /// A zero-filled image.
    pub fn zeros(
        width: usize,
        height: usize,
        center_nm: Vec<f64>,
        width_nm: Vec<f64>,
    ) -> Result<Self, ImageError> {
        let n = width.saturating_mul(height).saturating_mul(center_nm.len());
        if n > (1usize << 34) {
            return Err(ImageError::DataLength {
                got: 0,
                expected: n,
            });
        }
        Self::new(width, height, center_nm, width_nm, vec![0.0; n])
    }

    /// Pixels per row.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Number of bands.
    pub fn bands(&self) -> usize {
        self.center_nm.len()
    }
    /// Band centres, nm.
    pub fn center_nm(&self) -> &[f64] {
        &self.center_nm
    }
    /// Band widths, nm.
    pub fn width_nm(&self) -> &[f64] {
        &self.width_nm
    }
    /// All samples, BSQ.
    pub fn data(&self) -> &[f32] {
        &self.data
    }
    /// All samples, BSQ, mutable.
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }
    /// The plane of band `b` (row-major, top row first); empty if out of range.
    pub fn band(&self, b: usize) -> &[f32] {
        let n = self.width * self.height;
        self.data.get(b * n..(b + 1) * n).unwrap_or(&[])
    }
    /// Sample at pixel (x, y) of band b; 0 when out of range.
    pub fn get(&self, x: usize, y: usize, b: usize) -> f32 {
        if x >= self.width || y >= self.height || b >= self.bands() {
            return 0.0;
        }
        self.data[b * self.width * self.height + y * self.width + x]
    }
    /// Sets the sample at (x, y, b); ignored when out of range.
    pub fn set(&mut self, x: usize, y: usize, b: usize, v: f32) {
        if x < self.width && y < self.height && b < self.bands() {
            let i = b * self.width * self.height + y * self.width + x;
            self.data[i] = v;
        }
    }
}

/// Channel / band name for a wavelength: `L_0440.0nm`. Zero-padded to four
/// integer digits so that lexicographic order (EXR sorts channels by name)
/// is wavelength order for every λ < 10 000 nm. `decimals` ≥ 1.
pub fn band_name(center_nm: f64, decimals: usize) -> String {
    let d = decimals.max(1);
    format!("L_{:0width$.prec$}nm", center_nm, width = 5 + d, prec = d)
}

/// Names for all bands, with the fewest decimals (1 to 6) that keep them
/// distinct; more decimals only when two centres would round alike.
pub fn band_names(center_nm: &[f64]) -> Vec<String> {
    for d in 1..=6 {
        let names: Vec<String> = center_nm.iter().map(|&c| band_name(c, d)).collect();
        if names.windows(2).all(|w| w[0] != w[1]) {
            return names;
        }
    }
    center_nm
        .iter()
        .enumerate()
        .map(|(i, &c)| format!("{}_{i}", band_name(c, 6)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_sort_like_wavelengths() {
        let wl = [380.0, 400.0, 440.0, 555.5, 700.0, 999.9, 1000.0, 2500.0];
        let names = band_names(&wl);
        assert_eq!(names[2], "L_0440.0nm");
        assert_eq!(names[6], "L_1000.0nm");
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(sorted, names);
        let close = band_names(&[440.01, 440.04, 441.0]);
        assert_eq!(close[0], "L_0440.01nm");
        assert_ne!(close[0], close[1]);
    }

    #[test]
    fn validation() {
        assert!(SpectralImage::new(0, 1, vec![500.0], vec![10.0], vec![]).is_err());
        assert!(SpectralImage::new(1, 1, vec![], vec![], vec![]).is_err());
        assert!(
            SpectralImage::new(1, 1, vec![500.0, 490.0], vec![10.0, 10.0], vec![0.0; 2]).is_err()
        );
        assert!(SpectralImage::new(1, 1, vec![500.0], vec![0.0], vec![0.0]).is_err());
        assert!(SpectralImage::new(2, 1, vec![500.0], vec![10.0], vec![0.0]).is_err());
        let mut im = SpectralImage::zeros(3, 2, vec![500.0, 510.0], vec![10.0, 10.0]).unwrap();
        im.set(2, 1, 1, 5.0);
        assert_eq!(im.get(2, 1, 1), 5.0);
        assert_eq!(im.data()[6 + 3 + 2], 5.0);
        assert_eq!(im.get(9, 9, 9), 0.0);
        assert_eq!(im.band(1).len(), 6);
        assert!(im.band(2).is_empty());
    }
}
