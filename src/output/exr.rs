//! Multi-channel spectral OpenEXR output, in the spectral OpenEXR layout.
//!
//! Why EXR: it is the lingua franca of HDR imagery (Python's OpenEXR, Nuke,
//! oiiotool read it) and holds any number of named f32 channels losslessly.
//! Why this layout (Fichet, Pacanowski and Wilkie 2021, "An OpenEXR Layout
//! for Spectral Images", JCGT 10(3)): spectral viewers and renderers (the
//! spectral-exr tools, ART, pbrt-v4's spectral film, colour-science) find
//! the bands by it, rather than by a private convention:
//! - one channel per band named `S0.<λ>nm`, the wavelength with six
//!   decimals and a comma for the decimal point (a dot separates layers in
//!   EXR): `S0.550,000000nm`. `S0` is the first Stokes component: the
//!   radiance is unpolarised;
//! - the attributes `spectralLayoutVersion` = `1.0` and `emissiveUnits` =
//!   `W.m^-2.sr^-1` (the layout's spelling; the samples are per nm of
//!   wavelength, as `units` says);
//! - `R`, `G`, `B`: linear sRGB (Rec. 709 primaries) from the CIE 1931
//!   colour matching functions integrated over each band, equal-energy
//!   white, so an ordinary EXR viewer shows the image (a single band is
//!   grey: its radiance in each channel).
//!
//! The band grid is also written as custom text attributes
//! (`wavelengths_nm`, `bandwidths_nm`, comma separated, shortest round-trip
//! decimal) plus `units`, so a reader need not parse channel names and the
//! widths survive. Compression: ZIP16, lossless.

use super::atomic::write_atomic_bytes;
use super::image::{ImageError, SpectralImage, band_names};
use super::preview::display_rgb;
use crate::output::cie::WhiteBalance;
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer, LayerAttributes,
    ReadChannels, ReadLayers, SmallVec, Text, WritableImage, read,
};
use std::path::Path;
use thiserror::Error;

/// Why an EXR could not be written or read.
#[derive(Debug, Error)]
pub enum ExrError {
    /// File-system error.
    #[error("i/o error: {0}")]
    Io(#[from] std::io::Error),
    /// The exr crate failed.
    #[error("EXR encoding/decoding failed: {0}")]
    Exr(String),
    /// Attribute text outside EXR's Latin-1 character set.
    #[error("EXR text attribute contains unsupported characters: {0:?}")]
    BadText(String),
    /// The file is not a Shoal spectral EXR (missing channels/attributes).
    #[error("not a spectral EXR: {0}")]
    Format(String),
    /// The decoded image is inconsistent.
    #[error(transparent)]
    Image(#[from] ImageError),
}

/// Attribute holding the comma-separated band centres, nm.
pub const ATTR_WAVELENGTHS: &str = "wavelengths_nm";
/// Attribute holding the comma-separated band widths, nm.
pub const ATTR_BANDWIDTHS: &str = "bandwidths_nm";
/// Attribute holding the unit of the samples.
pub const ATTR_UNITS: &str = "units";
/// The spectral layout's version attribute and the version written.
pub const ATTR_LAYOUT: (&str, &str) = ("spectralLayoutVersion", "1.0");
/// The spectral layout's unit attribute for emissive (radiance) images.
pub const ATTR_EMISSIVE_UNITS: (&str, &str) = ("emissiveUnits", "W.m^-2.sr^-1");

/// The spectral layout's channel name for band centre `nm`:
/// `S0.550,000000nm`.
pub fn spectral_channel(nm: f64) -> String {
    format!("S0.{}nm", format!("{nm:.6}").replace('.', ","))
}

fn text(s: &str) -> Result<Text, ExrError> {
    Text::new_or_none(s).ok_or_else(|| ExrError::BadText(s.to_string()))
}

fn join(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Encodes `image` as EXR bytes: layer `layer_name`, one f32 channel per
/// band, `units` stored as an attribute (e.g. "W m^-2 sr^-1 nm^-1").
pub fn encode_exr(
    image: &SpectralImage,
    layer_name: &str,
    units: &str,
) -> Result<Vec<u8>, ExrError> {
    let mut channels: Vec<AnyChannel<FlatSamples>> = image
        .center_nm()
        .iter()
        .enumerate()
        .map(|(b, &nm)| {
            Ok(AnyChannel::new(
                text(&spectral_channel(nm))?,
                FlatSamples::F32(image.band(b).to_vec()),
            ))
        })
        .collect::<Result<_, ExrError>>()?;
    let rgb =
        display_rgb(image, &WhiteBalance::EqualEnergy).map_err(|e| ExrError::Exr(e.to_string()))?;
    for (k, name) in ["R", "G", "B"].iter().enumerate() {
        let v: Vec<f32> = rgb.iter().map(|p| p[k] as f32).collect();
        channels.push(AnyChannel::new(text(name)?, FlatSamples::F32(v)));
    }
    let mut attrs = LayerAttributes::named(text(layer_name)?);
    for (k, v) in [ATTR_LAYOUT, ATTR_EMISSIVE_UNITS] {
        attrs.other.insert(text(k)?, AttributeValue::Text(text(v)?));
    }
    attrs.other.insert(
        text(ATTR_WAVELENGTHS)?,
        AttributeValue::Text(text(&join(image.center_nm()))?),
    );
    attrs.other.insert(
        text(ATTR_BANDWIDTHS)?,
        AttributeValue::Text(text(&join(image.width_nm()))?),
    );
    attrs
        .other
        .insert(text(ATTR_UNITS)?, AttributeValue::Text(text(units)?));
    let layer = Layer::new(
        (image.width(), image.height()),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let img = Image::from_layer(layer);
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write()
        .to_buffered(&mut buf)
        .map_err(|e| ExrError::Exr(e.to_string()))?;
    let mut bytes = buf.into_inner();
    sort_header_attributes(&mut bytes);
    Ok(bytes)
}

/// Puts the attributes of a single-part EXR header in name order, in place.
///
/// Why: the exr crate keeps custom attributes in a `HashMap` and writes them
/// in its (per-process random) iteration order, so the same image gave
/// different bytes from run to run. Attribute order carries no meaning in
/// EXR, and reordering keeps the header's length, so the offset table after
/// it stays valid. Files it cannot parse are left as they are.
pub fn sort_header_attributes(bytes: &mut [u8]) {
    const MULTIPART: u32 = 0x1000;
    if bytes.len() < 8 || bytes[..4] != [0x76, 0x2f, 0x31, 0x01] {
        return;
    }
    let flags = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    if flags & MULTIPART != 0 {
        return;
    }
    let mut at = 8;
    let mut attrs: Vec<(Vec<u8>, std::ops::Range<usize>)> = Vec::new();
    let cstr = |b: &[u8], from: usize| b[from..].iter().position(|c| *c == 0).map(|n| from + n);
    loop {
        let Some(&first) = bytes.get(at) else { return };
        if first == 0 {
            break;
        }
        let start = at;
        let Some(name_end) = cstr(bytes, at) else {
            return;
        };
        let Some(type_end) = cstr(bytes, name_end + 1) else {
            return;
        };
        let size_at = type_end + 1;
        let Some(size) = bytes.get(size_at..size_at + 4) else {
            return;
        };
        let size = i32::from_le_bytes([size[0], size[1], size[2], size[3]]);
        if size < 0 {
            return;
        }
        let end = size_at + 4 + size as usize;
        if end > bytes.len() {
            return;
        }
        attrs.push((bytes[start..name_end].to_vec(), start..end));
        at = end;
    }
    let header_end = at;
    let mut sorted = attrs.clone();
    sorted.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out = Vec::with_capacity(header_end - 8);
    for (_, r) in &sorted {
        out.extend_from_slice(&bytes[r.clone()]);
    }
    bytes[8..header_end].copy_from_slice(&out);
}

/// Writes `image` to `path` atomically (see [`encode_exr`]).
pub fn write_exr(
    path: &Path,
    image: &SpectralImage,
    layer_name: &str,
    units: &str,
) -> Result<(), ExrError> {
    let bytes = encode_exr(image, layer_name, units)?;
    write_atomic_bytes(path, &bytes)?;
    Ok(())
}

/// Every layer and channel of an EXR file, at full resolution.
fn read_flat(path: &Path) -> Result<exr::image::FlatImage, ExrError> {
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| ExrError::Exr(e.to_string()))
}

/// Reads a spectral EXR written by [`write_exr`] back: the first layer's
/// band grid from its attributes, channels looked up by name.
pub fn read_exr(path: &Path) -> Result<(SpectralImage, String), ExrError> {
    let img = read_flat(path)?;
    let layer = img
        .layer_data
        .first()
        .ok_or_else(|| ExrError::Format("no layer".into()))?;
    let get = |key: &str| -> Result<String, ExrError> {
        match layer.attributes.other.get(&text(key)?) {
            Some(AttributeValue::Text(t)) => Ok(t.to_string()),
            _ => Err(ExrError::Format(format!("missing text attribute {key}"))),
        }
    };
    let parse = |s: String| -> Result<Vec<f64>, ExrError> {
        s.split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|e| ExrError::Format(format!("bad number {v:?}: {e}")))
            })
            .collect()
    };
    let centers = parse(get(ATTR_WAVELENGTHS)?)?;
    let widths = parse(get(ATTR_BANDWIDTHS)?)?;
    let units = get(ATTR_UNITS).unwrap_or_default();
    let (w, h) = (layer.size.width(), layer.size.height());
    // Files before the spectral layout named bands `L_0440.0nm`.
    let old_names = band_names(&centers);
    let mut data = Vec::with_capacity(w * h * centers.len());
    for (b, &nm) in centers.iter().enumerate() {
        let name = spectral_channel(nm);
        let ch = layer
            .channel_data
            .list
            .iter()
            .find(|c| {
                let c = c.name.to_string();
                c == name || c == old_names[b]
            })
            .ok_or_else(|| ExrError::Format(format!("missing channel {name}")))?;
        data.extend(ch.sample_data.values_as_f32());
    }
    Ok((SpectralImage::new(w, h, centers, widths, data)?, units))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_image_gives_the_same_bytes() {
        let mut im = SpectralImage::zeros(4, 3, vec![440.0, 550.0], vec![10.0, 10.0]).unwrap();
        im.set(1, 2, 1, 0.5);
        let first = encode_exr(&im, "radiance", "W m^-2 sr^-1 nm^-1").unwrap();
        // Each encode builds a fresh attribute HashMap with its own random order.
        for _ in 0..20 {
            assert_eq!(
                encode_exr(&im, "radiance", "W m^-2 sr^-1 nm^-1").unwrap(),
                first
            );
        }
        // Sorting keeps a valid file.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        std::fs::write(&p, &first).unwrap();
        let (back, _) = read_exr(&p).unwrap();
        assert_eq!(back.get(1, 2, 1), 0.5);
        // Garbage is left alone, never a panic.
        let mut junk = vec![
            0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0, b'a', 0, b'b', 0, 0xff, 0xff,
        ];
        sort_header_attributes(&mut junk);
        sort_header_attributes(&mut []);
    }

    #[test]
    fn round_trip_with_names_and_attributes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cam.exr");
        // Bands deliberately spanning 3- and 4-digit wavelengths.
        let centers = vec![445.0, 550.0, 905.5, 1020.0];
        let widths = vec![10.0, 10.0, 1.0, 20.0];
        let (w, h) = (5, 3);
        let mut im = SpectralImage::zeros(w, h, centers.clone(), widths.clone()).unwrap();
        for b in 0..4 {
            for y in 0..h {
                for x in 0..w {
                    im.set(x, y, b, (b * 100 + y * 10 + x) as f32 + 0.25);
                }
            }
        }
        write_exr(&p, &im, "radiance", "W m^-2 sr^-1 nm^-1").unwrap();
        // Independent read with the raw exr API: channel names, order, values.
        let raw = read_flat(&p).unwrap();
        let layer = &raw.layer_data[0];
        let names: Vec<String> = layer
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        assert_eq!(
            names,
            [
                "B",
                "G",
                "R",
                "S0.1020,000000nm",
                "S0.445,000000nm",
                "S0.550,000000nm",
                "S0.905,500000nm"
            ]
        );
        let c = &layer.channel_data.list[6];
        let v: Vec<f32> = c.sample_data.values_as_f32().collect();
        assert_eq!(
            v[w + 4],
            200.0 + 10.0 + 4.0 + 0.25,
            "row-major, top row first"
        );
        match layer.attributes.other.get(&Text::from(ATTR_WAVELENGTHS)) {
            Some(AttributeValue::Text(t)) => assert_eq!(t.to_string(), "445,550,905.5,1020"),
            other => panic!("wavelength attribute: {other:?}"),
        }
        assert_eq!(
            layer
                .attributes
                .layer_name
                .as_ref()
                .map(|t| t.to_string())
                .as_deref(),
            Some("radiance")
        );
        for (k, v) in [ATTR_LAYOUT, ATTR_EMISSIVE_UNITS] {
            match layer.attributes.other.get(&Text::from(k)) {
                Some(AttributeValue::Text(t)) => assert_eq!(t.to_string(), v),
                other => panic!("{k}: {other:?}"),
            }
        }
        let (back, units) = read_exr(&p).unwrap();
        assert_eq!(back, im);
        assert_eq!(units, "W m^-2 sr^-1 nm^-1");
    }

    /// The RGB channels: a flat spectrum over the visible range is neutral
    /// (R = G = B to 0.3 %: the bands stop at 780 nm, the white point does
    /// not; equal-energy white) with Y = the CIE ȳ integral times the
    /// radiance; a single band is grey; light only at 620 nm is red.
    #[test]
    fn rgb_channels_are_linear_srgb_of_the_spectrum() {
        let rgb_of = |centers: Vec<f64>, widths: Vec<f64>, v: Vec<f32>| {
            let mut im = SpectralImage::zeros(1, 1, centers, widths).unwrap();
            for (b, x) in v.iter().enumerate() {
                im.set(0, 0, b, *x);
            }
            let dir = tempfile::tempdir().unwrap();
            let p = dir.path().join("c.exr");
            write_exr(&p, &im, "radiance", "u").unwrap();
            let raw = read_flat(&p).unwrap();
            let get = |n: &str| {
                let c = raw.layer_data[0]
                    .channel_data
                    .list
                    .iter()
                    .find(|c| c.name.to_string() == n)
                    .unwrap();
                c.sample_data.values_as_f32().next().unwrap() as f64
            };
            [get("R"), get("G"), get("B")]
        };
        let centers: Vec<f64> = (0..40).map(|i| 385.0 + 10.0 * i as f64).collect();
        let flat = rgb_of(centers.clone(), vec![10.0; 40], vec![0.5; 40]);
        assert!((flat[0] - flat[1]).abs() < 3e-3 * flat[1], "{flat:?}");
        assert!((flat[2] - flat[1]).abs() < 3e-3 * flat[1], "{flat:?}");
        let y_bar = crate::output::cie::cmf_integral(380.0, 780.0)[1];
        assert!(
            (flat[1] / (0.5 * y_bar) - 1.0).abs() < 0.01,
            "{flat:?} vs {}",
            0.5 * y_bar
        );
        let one = rgb_of(vec![550.0], vec![10.0], vec![2.0]);
        assert!(
            one[0] > 0.0
                && (one[0] - one[1]).abs() < 1e-6 * one[1]
                && (one[2] - one[1]).abs() < 1e-6 * one[1],
            "{one:?}"
        );
        let mut red = vec![0.0f32; 40];
        red[(620 - 385) / 10] = 1.0;
        let r = rgb_of(centers, vec![10.0; 40], red);
        assert!(r[0] > 5.0 * r[1].abs() && r[0] > 5.0 * r[2].abs(), "{r:?}");
    }

    #[test]
    fn bad_text_is_an_error() {
        let im = SpectralImage::zeros(1, 1, vec![500.0], vec![1.0]).unwrap();
        assert!(matches!(
            encode_exr(&im, "radiance", "W·m⁻²"),
            Err(ExrError::BadText(_))
        ));
        let dir = tempfile::tempdir().unwrap();
        assert!(read_exr(&dir.path().join("missing.exr")).is_err());
    }
}
