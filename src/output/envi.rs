//! ENVI `.hdr` + `.img` output.
//!
//! Why ENVI: it is what remote-sensing tools (ENVI, QGIS/GDAL, spectral
//! Python, MATLAB's hypercube) open directly as a hyperspectral cube with its
//! wavelength list — the natural hand-off to people comparing renders with
//! airborne imagery. Layout: raw band-sequential (`interleave = bsq`)
//! 32-bit IEEE floats (`data type = 4`), little-endian (`byte order = 0`),
//! first line = top row; the header carries `wavelength = {…}`,
//! `wavelength units = Nanometers`, `fwhm` (band widths) and
//! `band names` (`L_0440.0nm`), `default bands` (the bands nearest 640,
//! 550 and 460 nm, so ENVI and QGIS open a true-colour view; one band for a
//! single-band image), `data ignore value` (-9999, never a sample: every
//! written sample is a finite radiance ≥ 0) and, for a camera looking
//! straight down from above the water with north up, `map info`: the
//! image is then an exact linear map of the sea surface (z = 0) in the
//! scene's own east/north metres (projection `Arbitrary`: a scene has no
//! geodetic datum; put its origin at a UTM easting/northing and the numbers
//! are UTM). Reference: the ENVI header format (NV5 / L3Harris Geospatial
//! documentation, "ENVI Header Files").

use super::atomic::write_atomic;
use super::image::{SpectralImage, band_names};
use std::io;
use std::path::{Path, PathBuf};

/// Paths of the header and data files for base path `base` (`base.hdr`,
/// `base.img`; an extension on `base` is replaced).
pub fn envi_paths(base: &Path) -> (PathBuf, PathBuf) {
    (base.with_extension("hdr"), base.with_extension("img"))
}

/// Where the image lies on the sea surface: the upper-left corner of the
/// upper-left pixel (east, north, m) and the pixel size (m), north up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapInfo {
    pub upper_left_m: [f64; 2],
    pub pixel_m: [f64; 2],
}

/// The value `data ignore value` declares (never written as a sample).
pub const IGNORE_VALUE: f64 = -9999.0;

/// 1-based band numbers for a true-colour view: the bands nearest 640, 550
/// and 460 nm, or the one nearest 550 nm when there are fewer than three.
pub fn default_bands(center_nm: &[f64]) -> Vec<usize> {
    let nearest = |nm: f64| {
        (0..center_nm.len())
            .min_by(|a, b| {
                (center_nm[*a] - nm)
                    .abs()
                    .total_cmp(&(center_nm[*b] - nm).abs())
            })
            .map_or(1, |i| i + 1)
    };
    if center_nm.len() < 3 {
        vec![nearest(550.0)]
    } else {
        vec![nearest(640.0), nearest(550.0), nearest(460.0)]
    }
}

/// The header text for `image`. Braces in `description` are replaced by
/// parentheses (ENVI uses braces as delimiters).
pub fn envi_header(
    image: &SpectralImage,
    description: &str,
    map: Option<&MapInfo>,
    names: Option<&[String]>,
) -> String {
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
    let names = match names {
        Some(n) => n
            .iter()
            .map(|s| s.replace([',', '{', '}'], " "))
            .collect::<Vec<_>>()
            .join(", "),
        None => band_names(image.center_nm()).join(", "),
    };
    let defaults: Vec<String> = default_bands(image.center_nm())
        .iter()
        .map(|b| b.to_string())
        .collect();
    let map = map.map_or(String::new(), |m| {
        format!(
            "map info = {{Arbitrary, 1.0, 1.0, {}, {}, {}, {}, units=Meters}}\n",
            m.upper_left_m[0], m.upper_left_m[1], m.pixel_m[0], m.pixel_m[1]
        )
    });
    let head = format!(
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
         band names = {{{names}}}\n\
         default bands = {{{}}}\n\
         data ignore value = {IGNORE_VALUE}\n",
        image.width(),
        image.height(),
        image.bands(),
        list(image.center_nm()),
        list(image.width_nm()),
        defaults.join(", "),
    );
    head + &map
}

/// Writes `base.img` (data) then `base.hdr` (header), each atomically.
pub fn write_envi(
    base: &Path,
    image: &SpectralImage,
    description: &str,
    map: Option<&MapInfo>,
) -> io::Result<()> {
    write_envi_named(base, image, description, map, None)
}

/// [`write_envi`] with band names of the caller's (a sensor's bands).
pub fn write_envi_named(
    base: &Path,
    image: &SpectralImage,
    description: &str,
    map: Option<&MapInfo>,
    names: Option<&[String]>,
) -> io::Result<()> {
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
    let header = envi_header(image, description, map, names);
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
    fn default_bands_are_the_nearest_to_red_green_blue() {
        let wl: Vec<f64> = (0..31).map(|i| 400.0 + 10.0 * i as f64).collect();
        assert_eq!(default_bands(&wl), vec![25, 16, 7]);
        assert_eq!(default_bands(&[550.0]), vec![1]);
        assert_eq!(default_bands(&[450.0, 560.0]), vec![2]);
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
        let map = MapInfo {
            upper_left_m: [500000.5, 4649776.25],
            pixel_m: [0.5, 0.5],
        };
        write_envi(
            &base,
            &im,
            "Shoal radiance {W m^-2 sr^-1 nm^-1}",
            Some(&map),
        )
        .unwrap();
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
        // Bands at 400–420.5 nm: the last is the nearest to 640, 550 and
        // 460 nm alike.
        assert_eq!(kv["default bands"], "3, 3, 3");
        assert_eq!(
            kv["data ignore value"].parse::<f64>().unwrap(),
            IGNORE_VALUE
        );
        let info: Vec<&str> = kv["map info"].split(',').map(str::trim).collect();
        assert_eq!(info[0], "Arbitrary");
        let nums: Vec<f64> = info[1..7].iter().map(|s| s.parse().unwrap()).collect();
        assert_eq!(nums, [1.0, 1.0, 500000.5, 4649776.25, 0.5, 0.5]);
        assert_eq!(info[7], "units=Meters");
        // Data: BSQ float32 LE; pixel (x=3, y=1) of band 2 at (2·8 + 1·4 + 3)·4.
        let bytes = std::fs::read(&img).unwrap();
        assert_eq!(bytes.len(), w * h * 3 * 4);
        let at = (2 * 8 + 4 + 3) * 4;
        let v = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        assert_eq!(v, -1.5 + 23.0 * 0.125);
    }
}
