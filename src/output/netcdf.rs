//! NetCDF-3 output with CF conventions, for xarray and the ocean-colour
//! tools built on it.
//!
//! Why NetCDF-3 (classic, 64-bit offsets): every NetCDF reader opens it
//! (xarray through scipy or netCDF4, Panoply, ncdump), and the `netcdf3`
//! crate writes it in pure Rust, so nothing needs a C library. Layout:
//! - a radiometer: dimensions `depth` and `wavelength`, coordinate
//!   variables of both (`depth` positive down, m; `wavelength`, nm, with
//!   `bandwidth`), one variable per quantity and product `Q(depth,
//!   wavelength)` and `Q_stderr`, and the values just above the surface as
//!   `Q_above_surface(wavelength)`; undefined products are `_FillValue`;
//! - a camera: `radiance(wavelength, y, x)` (f32) with `wavelength`, and
//!   `x`, `y` as pixel-centre positions on the sea surface (m east and
//!   north in the scene's frame) where the camera looks straight down with
//!   north up, pixel indices otherwise.
//!
//! Units are CF/UDUNITS strings (`W m-2 nm-1`); each variable's `comment`
//! is how it was estimated. Global attributes: `Conventions = CF-1.8`,
//! `title`, `source` (Shoal and its version), `references`.

use crate::render::sensors::radiometer::RadiometerResult;
use netcdf3::{DataSet, FileWriter, NC_FILL_F64, Version};
use std::path::Path;

/// A unit as UDUNITS writes it: `W m^-2 nm^-1` → `W m-2 nm-1`.
pub fn cf_units(u: &str) -> String {
    u.replace('^', "")
}

fn err(e: impl std::fmt::Debug) -> String {
    format!("NetCDF: {e:?}")
}

fn io(e: impl std::fmt::Debug) -> std::io::Error {
    std::io::Error::other(format!("NetCDF: {e:?}"))
}

fn globals(ds: &mut DataSet, title: &str) -> Result<(), String> {
    ds.add_global_attr_string("Conventions", "CF-1.8")
        .map_err(err)?;
    ds.add_global_attr_string("title", title).map_err(err)?;
    ds.add_global_attr_string("source", format!("Shoal {}", env!("CARGO_PKG_VERSION")))
        .map_err(err)?;
    ds.add_global_attr_string(
        "references",
        "Goodenough et al., photon mapping for littoral hydrologic optics, SPIE 6204 (2006)",
    )
    .map_err(err)
}

/// The variables of a radiometer's result, (name, dims, values, units,
/// comment), in writing order.
type Var = (String, Vec<&'static str>, Vec<f64>, String, String);

fn radiometer_vars(r: &RadiometerResult) -> Vec<Var> {
    let unit = |q: &str| cf_units(r.units.get(q).map_or("1", String::as_str));
    let method = |q: &str| r.methods.get(q).cloned().unwrap_or_default();
    let mut vars: Vec<Var> = Vec::new();
    let flat = |rows: &Vec<Vec<f64>>| rows.iter().flatten().copied().collect::<Vec<_>>();
    for (q, rows) in &r.quantities {
        vars.push((
            q.clone(),
            vec!["depth", "wavelength"],
            flat(rows),
            unit(q),
            method(q),
        ));
        if let Some(e) = r.stderr.get(q) {
            let c = format!("standard error of {q}");
            vars.push((
                format!("{q}_stderr"),
                vec!["depth", "wavelength"],
                flat(e),
                unit(q),
                c,
            ));
        }
    }
    let fill = |rows: &Vec<Vec<Option<f64>>>| {
        rows.iter()
            .flatten()
            .map(|v| v.unwrap_or(NC_FILL_F64))
            .collect::<Vec<_>>()
    };
    for (q, rows) in &r.products {
        let m = method(&format!("products.{q}"));
        vars.push((
            q.clone(),
            vec!["depth", "wavelength"],
            fill(rows),
            unit(q),
            m,
        ));
        if let Some(e) = r.products_stderr.get(q) {
            let c = format!("standard error of {q}");
            vars.push((
                format!("{q}_stderr"),
                vec!["depth", "wavelength"],
                fill(e),
                unit(q),
                c,
            ));
        }
    }
    for (q, v) in &r.above_surface {
        let m = method(&format!("above_surface.{q}"));
        let name = format!("{q}_above_surface");
        vars.push((name.clone(), vec!["wavelength"], v.clone(), unit(q), m));
        if let Some(e) = r.above_surface_stderr.get(q) {
            let c = format!("standard error of {name}");
            vars.push((
                format!("{name}_stderr"),
                vec!["wavelength"],
                e.clone(),
                unit(q),
                c,
            ));
        }
    }
    vars
}

/// A coordinate variable: name, dimensions, values, attributes.
type Coord<'a> = (&'a str, &'a [&'a str], Vec<f64>, &'a [(&'a str, &'a str)]);

/// A radiometer's result as a CF NetCDF-3 file at `path` (atomically).
pub fn write_radiometer(
    path: &Path,
    r: &RadiometerResult,
    bandwidth_nm: &[f64],
) -> Result<(), String> {
    let mut ds = DataSet::new();
    ds.add_fixed_dim("depth", r.depths_m.len()).map_err(err)?;
    ds.add_fixed_dim("wavelength", r.bands_nm.len())
        .map_err(err)?;
    globals(&mut ds, &format!("Shoal radiometer {}", r.sensor))?;
    let coords: [Coord; 3] = [
        (
            "depth",
            &["depth"],
            r.depths_m.clone(),
            &[
                ("units", "m"),
                ("standard_name", "depth"),
                ("positive", "down"),
                ("axis", "Z"),
            ],
        ),
        (
            "wavelength",
            &["wavelength"],
            r.bands_nm.clone(),
            &[("units", "nm"), ("long_name", "band centre wavelength")],
        ),
        (
            "bandwidth",
            &["wavelength"],
            bandwidth_nm.to_vec(),
            &[("units", "nm"), ("long_name", "band width")],
        ),
    ];
    let vars = radiometer_vars(r);
    for (name, dims, _, attrs) in &coords {
        ds.add_var_f64(name, dims).map_err(err)?;
        for (k, v) in attrs.iter() {
            ds.add_var_attr_string(name, k, v).map_err(err)?;
        }
    }
    for (name, dims, _, units, comment) in &vars {
        ds.add_var_f64(name, dims).map_err(err)?;
        ds.add_var_attr_string(name, "units", units).map_err(err)?;
        ds.add_var_attr_f64(name, "_FillValue", vec![NC_FILL_F64])
            .map_err(err)?;
        if !comment.is_empty() {
            ds.add_var_attr_string(name, "comment", comment)
                .map_err(err)?;
        }
    }
    crate::output::atomic::write_atomic_via(path, |tmp| {
        let mut w = FileWriter::open(tmp).map_err(io)?;
        w.set_def(&ds, Version::Offset64Bit, 0).map_err(io)?;
        for (name, _, data, _) in &coords {
            w.write_var_f64(name, data).map_err(io)?;
        }
        for (name, _, data, _, _) in &vars {
            w.write_var_f64(name, data).map_err(io)?;
        }
        w.close().map_err(io)
    })
    .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A camera's spectral image as a CF NetCDF-3 file at `path` (atomically):
/// `radiance(wavelength, y, x)`; `map` places the pixels on the sea surface.
pub fn write_camera(
    path: &Path,
    name: &str,
    si: &crate::output::image::SpectralImage,
    map: Option<&crate::output::envi::MapInfo>,
) -> Result<(), String> {
    let (w, h, nb) = (si.width(), si.height(), si.bands());
    let mut ds = DataSet::new();
    ds.add_fixed_dim("wavelength", nb).map_err(err)?;
    ds.add_fixed_dim("y", h).map_err(err)?;
    ds.add_fixed_dim("x", w).map_err(err)?;
    globals(&mut ds, &format!("Shoal camera {name}"))?;
    let (xs, ys, xy_units, x_name, y_name): (Vec<f64>, Vec<f64>, &str, &str, &str) = match map {
        Some(m) => (
            (0..w)
                .map(|i| m.upper_left_m[0] + (i as f64 + 0.5) * m.pixel_m[0])
                .collect(),
            (0..h)
                .map(|j| m.upper_left_m[1] - (j as f64 + 0.5) * m.pixel_m[1])
                .collect(),
            "m",
            "east of the scene origin on the sea surface (pixel centres)",
            "north of the scene origin on the sea surface (pixel centres)",
        ),
        None => (
            (0..w).map(|i| i as f64).collect(),
            (0..h).map(|j| j as f64).collect(),
            "1",
            "pixel column",
            "pixel row, from the top",
        ),
    };
    for (v, dims, units, long) in [
        ("wavelength", "wavelength", "nm", "band centre wavelength"),
        ("bandwidth", "wavelength", "nm", "band width"),
        ("x", "x", xy_units, x_name),
        ("y", "y", xy_units, y_name),
    ] {
        ds.add_var_f64(v, &[dims]).map_err(err)?;
        ds.add_var_attr_string(v, "units", units).map_err(err)?;
        ds.add_var_attr_string(v, "long_name", long).map_err(err)?;
    }
    ds.add_var_f32("radiance", &["wavelength", "y", "x"])
        .map_err(err)?;
    ds.add_var_attr_string("radiance", "units", "W m-2 sr-1 nm-1")
        .map_err(err)?;
    ds.add_var_attr_string(
        "radiance",
        "long_name",
        "spectral radiance reaching the camera",
    )
    .map_err(err)?;
    crate::output::atomic::write_atomic_via(path, |tmp| {
        let mut wr = FileWriter::open(tmp).map_err(io)?;
        wr.set_def(&ds, Version::Offset64Bit, 0).map_err(io)?;
        wr.write_var_f64("wavelength", si.center_nm()).map_err(io)?;
        wr.write_var_f64("bandwidth", si.width_nm()).map_err(io)?;
        wr.write_var_f64("x", &xs).map_err(io)?;
        wr.write_var_f64("y", &ys).map_err(io)?;
        wr.write_var_f32("radiance", si.data()).map_err(io)?;
        wr.close().map_err(io)
    })
    .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
