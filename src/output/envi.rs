//! ENVI `.hdr` + `.img` output.
//!
//! Why ENVI: it is what remote-sensing tools (ENVI, QGIS/GDAL, spectral
//! Python, MATLAB's hypercube) open directly as a hyperspectral cube with its
//! wavelength list — the natural hand-off to people comparing renders with
//! airborne imagery. Layout: raw band-sequential (`interleave = bsq`)
//! 32-bit IEEE floats (`data type = 4`), little-endian (`byte order = 0`),
//! first line = top row; the header carries `wavelength = {…}`,
//! `wavelength units = Nanometers`, `fwhm` (band widths) and
//! `band names` (the same names as the EXR channels). Reference: the ENVI
//! header format (NV5 / L3Harris Geospatial documentation, "ENVI Header
//! Files").

use super::atomic::write_atomic;
use super::image::{SpectralImage, band_names};
use std::io;
use std::path::{Path, PathBuf};

/// Paths of the header and data files for base path `base` (`base.hdr`,
/// `base.img`; an extension on `base` is replaced).
pub fn envi_paths(base: &Path) -> (PathBuf, PathBuf) {
    (base.with_extension("hdr"), base.with_extension("img"))
}

/// The header text for `image`. Braces in `description` are replaced by
/// parentheses (ENVI uses braces as delimiters).
pub fn envi_header(image: &SpectralImage, description: &str) -> String {
    let desc: String = description
        .chars()
        .map(|c| match c {
            '{' => '(',
            '}' => ')',
            '\n' | '\r' => ' ',
            c => c,
        })
        .collect();
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.6}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let names = band_names(image.center_nm()).join(", ");
    format!(
        "ENVI\n\
         description = {{{desc}}}\n\
         samples = {}\n\
         lines = {}\n\
         bands = {}\n\
         header offset = 0\n\
         file type = ENVI Standard\n\
         data type = 4\n\
         interleave = bsq\n\
         byte order = 0\n\
         wavelength units = Nanometers\n\
         wavelength = {{{}}}\n\
         fwhm = {{{}}}\n\
         band names = {{{names}}}\n",
        image.width(),
        image.height(),
        image.bands(),
        list(image.center_nm()),
        list(image.width_nm()),
    )
}

/// Writes `base.img` (data) then `base.hdr` (header), each atomically.
pub fn write_envi(base: &Path, image: &SpectralImage, description: &str) -> io::Result<()> {
    let (hdr, img) = envi_paths(base);
    write_atomic(&img, |w| {
        // BSQ is exactly our in-memory layout; write in chunks.
        let mut buf = Vec::with_capacity(64 * 1024);
        for chunk in image.data().chunks(16 * 1024) {
            buf.clear();
            for v in chunk {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            w.write_all(&buf)?;
        }
        Ok(())
    })?;
    let header = envi_header(image, description);
    write_atomic(&hdr, |w| w.write_all(header.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// A small ENVI header parser, written from the format description
    /// (`key = value`, `{…}` values may span lines), independent of the writer.
    fn parse_header(text: &str) -> HashMap<String, String> {
        let mut lines = text.lines();
        assert_eq!(lines.next().map(str::trim), Some("ENVI"));
        let mut out = HashMap::new();
        let rest: Vec<&str> = lines.collect();
        let mut i = 0;
        while i < rest.len() {
            let line = rest[i];
            i += 1;
            let Some((k, v)) = line.split_once('=') else {
                continue;
            };
            let mut v = v.trim().to_string();
            if v.starts_with('{') {
                while !v.ends_with('}') && i < rest.len() {
                    v.push_str(rest[i].trim());
                    i += 1;
                }
                v = v.trim_start_matches('{').trim_end_matches('}').to_string();
            }
            out.insert(k.trim().to_lowercase(), v);
        }
        out
    }

    #[test]
    fn header_and_data_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path().join("aerial");
        let centers = vec![400.0, 410.0, 420.5];
        let widths = vec![10.0, 10.0, 5.0];
        let (w, h) = (4, 2);
        let mut im = SpectralImage::zeros(w, h, centers.clone(), widths.clone()).unwrap();
        for b in 0..3 {
            for y in 0..h {
                for x in 0..w {
                    im.set(x, y, b, -1.5 + (b * 8 + y * 4 + x) as f32 * 0.125);
                }
            }
        }
        write_envi(&base, &im, "Shoal radiance {W m^-2 sr^-1 nm^-1}").unwrap();
        let (hdr, img) = envi_paths(&base);
        let kv = parse_header(&std::fs::read_to_string(&hdr).unwrap());
        assert_eq!(kv["samples"], "4");
        assert_eq!(kv["lines"], "2");
        assert_eq!(kv["bands"], "3");
        assert_eq!(kv["data type"], "4");
        assert_eq!(kv["byte order"], "0");
        assert_eq!(kv["interleave"], "bsq");
        assert_eq!(kv["header offset"], "0");
        assert_eq!(kv["wavelength units"], "Nanometers");
        let wl: Vec<f64> = kv["wavelength"]
            .split(',')
            .map(|s| s.trim().parse().unwrap())
            .collect();
        assert_eq!(wl, centers);
        let fw: Vec<f64> = kv["fwhm"]
            .split(',')
            .map(|s| s.trim().parse().unwrap())
            .collect();
        assert_eq!(fw, widths);
        let names: Vec<&str> = kv["band names"].split(',').map(str::trim).collect();
        assert_eq!(names, ["L_0400.0nm", "L_0410.0nm", "L_0420.5nm"]);
        assert!(!kv["description"].contains('{'));
        // Data: BSQ float32 LE; pixel (x=3, y=1) of band 2 at (2·8 + 1·4 + 3)·4.
        let bytes = std::fs::read(&img).unwrap();
        assert_eq!(bytes.len(), w * h * 3 * 4);
        let at = (2 * 8 + 4 + 3) * 4;
        let v = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        assert_eq!(v, -1.5 + 23.0 * 0.125);
    }
}
