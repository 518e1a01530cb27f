//! ESRI ASCII grids (`.asc`, "AAIGrid"): the plain-text raster format most
//! bathymetry sources export (NOAA DEMs, GEBCO, any GIS via
//! `gdal_translate -of AAIGrid`), and a format that diffs well in git.
//!
//! Header keys (case-insensitive): `ncols`, `nrows`, `xllcorner|xllcenter`,
//! `yllcorner|yllcenter`, `cellsize` (or GDAL's `dx` and `dy`), optional
//! `nodata_value`; then `nrows` rows of `ncols` numbers, the northernmost
//! row first.

use crate::scene::ir::Bathymetry;

/// What the grid's numbers mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Values {
    /// Depth below the mean surface, positive down.
    Depth,
    /// Elevation, positive up (negative under water), as DEMs store it.
    Elevation,
}

/// A parse or validation failure, with the 1-based line it concerns (0 = the
/// file as a whole).
#[derive(Debug, Clone, PartialEq)]
pub struct AscError {
    pub line: usize,
    pub message: String,
    pub help: Option<String>,
}

fn err(line: usize, message: impl Into<String>) -> AscError {
    AscError {
        line,
        message: message.into(),
        help: None,
    }
}

/// The finest cell a grid may have, m. Rays step through the floor in
/// half-cell strides, so the cost of a crossing grows as 1/cell: 1 µm cells
/// hung a render of 100 photons.
pub const MIN_CELL_M: f64 = 0.01;

/// The farthest a grid may reach from the origin, m.
pub const MAX_COORDINATE_M: f64 = 1e8;

/// Largest grid accepted (cells): keeps the IR and the render's memory sane.
pub const MAX_CELLS: usize = 4_000_000;

/// Parses an ESRI ASCII grid of sea-floor depths. `file` is recorded in the
/// result. Every cell must hold water: depth > 0 after the sign convention.
pub fn parse(file: &str, text: &str, values: Values) -> Result<Bathymetry, AscError> {
    // Editors on Windows save a byte-order mark before `ncols`.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().peekable();
    let mut header = std::collections::BTreeMap::new();
    while let Some((i, l)) = lines.peek() {
        let mut parts = l.split_whitespace();
        let Some(key) = parts.next() else {
            lines.next();
            continue;
        };
        if key.parse::<f64>().is_ok() {
            break;
        }
        let key = key.to_ascii_lowercase();
        let val = parts
            .next()
            .and_then(|v| v.parse::<f64>().ok())
            .ok_or_else(|| err(i + 1, format!("header `{key}` has no numeric value")))?;
        header.insert(key, (val, i + 1));
        lines.next();
    }
    let get = |k: &str| header.get(k).map(|v| v.0);
    let need = |k: &str| {
        get(k).ok_or_else(|| AscError {
            line: 0,
            message: format!("the header has no `{k}`"),
            help: Some(
                "an ESRI ASCII grid starts with ncols, nrows, xllcorner, yllcorner, cellsize"
                    .into(),
            ),
        })
    };
    let whole = |k: &str| -> Result<usize, AscError> {
        let v = need(k)?;
        if v.fract() != 0.0 || v < 1.0 {
            return Err(err(
                header[k].1,
                format!("`{k}` must be a whole number ≥ 1, found {v}"),
            ));
        }
        if v > MAX_CELLS as f64 {
            return Err(AscError {
                line: header[k].1,
                message: format!("`{k}` is {v}, more than the {MAX_CELLS} cells Shoal accepts"),
                help: Some("resample the grid coarser, e.g. `gdal_translate -tr 5 5 ...`".into()),
            });
        }
        Ok(v as usize)
    };
    let (nx, ny) = (whole("ncols")?, whole("nrows")?);
    if nx.saturating_mul(ny) > MAX_CELLS {
        return Err(AscError {
            line: 0,
            message: format!("{nx} × {ny} cells is more than the {MAX_CELLS} Shoal accepts"),
            help: Some("resample the grid coarser, e.g. `gdal_translate -tr 5 5 ...`".into()),
        });
    }
    let (dx, dy) = match (get("cellsize"), get("dx"), get("dy")) {
        (Some(c), _, _) => (c, c),
        (None, Some(dx), Some(dy)) => (dx, dy),
        _ => return Err(need("cellsize").unwrap_err()),
    };
    if !(dx > 0.0 && dy > 0.0 && dx.is_finite() && dy.is_finite()) {
        return Err(err(
            0,
            format!("cell size must be positive, found {dx} × {dy}"),
        ));
    }
    if dx.min(dy) < MIN_CELL_M {
        return Err(AscError {
            help: Some(
                "resample the grid to cells of 1 cm or more (e.g. gdalwarp -tr 0.01 0.01)".into(),
            ),
            ..err(
                0,
                format!(
                    "cells of {} m are finer than the {MIN_CELL_M} m Shoal accepts",
                    dx.min(dy)
                ),
            )
        });
    }
    let corner = |c: &str| -> Result<f64, AscError> {
        let d = if c == "x" { dx } else { dy };
        match (get(&format!("{c}llcorner")), get(&format!("{c}llcenter"))) {
            (Some(v), _) => Ok(v + 0.5 * d),
            (None, Some(v)) => Ok(v),
            _ => Err(need(&format!("{c}llcorner")).unwrap_err()),
        }
    };
    let origin = [corner("x")?, corner("y")?];
    // Projected coordinates (UTM, national grids) stay below 10⁷ m; beyond
    // 10⁸ m a grid is a mistake, and near 10³⁰⁸ its far edge overflows.
    let far = (0..2).map(|k| origin[k].abs() + [dx, dy][k] * [nx, ny][k] as f64);
    if let Some(edge) = far
        .clone()
        .find(|e| !(e.is_finite() && *e <= MAX_COORDINATE_M))
    {
        return Err(AscError {
            line: 0,
            message: format!(
                "the grid reaches {edge:e} m from the origin, beyond the {MAX_COORDINATE_M:e} m Shoal accepts"
            ),
            help: Some(
                "check xllcorner, yllcorner and cellsize: they are metres in a projected system"
                    .into(),
            ),
        });
    }
    let nodata = get("nodata_value");
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(ny);
    let mut row = Vec::with_capacity(nx);
    let mut last_line = 0;
    for (i, l) in lines {
        last_line = i + 1;
        let count = l.split_whitespace().count();
        if count != 0 && count != nx && rows.len() < ny {
            return Err(AscError {
                line: i + 1,
                message: format!(
                    "row {} has {count} values, the header says ncols {nx}",
                    rows.len() + 1
                ),
                help: Some("each row of the grid is one line of ncols numbers".into()),
            });
        }
        for tok in l.split_whitespace() {
            let v: f64 = tok
                .parse()
                .map_err(|_| err(i + 1, format!("`{tok}` is not a number")))?;
            if rows.len() == ny {
                return Err(err(i + 1, format!("more than {ny} rows of {nx} values")));
            }
            if nodata == Some(v) {
                return Err(AscError {
                    line: i + 1,
                    message: format!("cell (column {}, row {}) has no data", row.len() + 1, rows.len() + 1),
                    help: Some("fill the gaps first (e.g. `gdal_fillnodata`): Shoal needs a depth everywhere".into()),
                });
            }
            let depth = match values {
                Values::Depth => v,
                Values::Elevation => -v,
            };
            if !(depth.is_finite() && depth > 0.0) {
                let (c, r) = (row.len() + 1, rows.len() + 1);
                return Err(AscError {
                    line: i + 1,
                    message: format!("cell (column {c}, row {r}) is {v}: not under water (depth {depth} m)"),
                    help: Some(match values {
                        Values::Depth if v < 0.0 => "negative numbers look like elevations: write `values = \"elevation\"`; land is not simulated, so raise the cell to a small depth".into(),
                        _ => "Shoal's water covers the whole grid: every cell needs a depth > 0 (land is not simulated yet)".into(),
                    }),
                });
            }
            if depth > 1.2e4 {
                return Err(err(
                    i + 1,
                    format!("depth {depth} m is deeper than any ocean (12000 m)"),
                ));
            }
            row.push(depth);
            if row.len() == nx {
                rows.push(std::mem::take(&mut row));
            }
        }
    }
    if rows.len() < ny || !row.is_empty() {
        return Err(err(
            last_line,
            format!(
                "the grid has {} full rows of {nx} values, the header says {ny}",
                rows.len()
            ),
        ));
    }
    // File rows run north to south; the IR stores them south to north.
    rows.reverse();
    Ok(Bathymetry {
        file: file.to_string(),
        origin_m: origin,
        cell_m: [dx, dy],
        size: [nx, ny],
        depths_m: rows.concat(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRID: &str = "ncols 3\nnrows 2\nxllcorner -3\nyllcorner 0\ncellsize 2\nNODATA_value -9999\n1 2 3\n4 5 6\n";

    #[test]
    fn reads_header_and_flips_rows_to_south_first() {
        let b = parse("g.asc", GRID, Values::Depth).unwrap();
        assert_eq!(b.size, [3, 2]);
        assert_eq!(b.origin_m, [-2.0, 1.0]);
        assert_eq!(b.depths_m, vec![4.0, 5.0, 6.0, 1.0, 2.0, 3.0]);
        // Cell centres are exact; midway is the bilinear mean.
        assert_eq!(b.depth_at(-2.0, 1.0), 4.0);
        assert_eq!(b.depth_at(2.0, 3.0), 3.0);
        assert!((b.depth_at(-1.0, 2.0) - 3.0).abs() < 1e-12);
        // Beyond the grid the edge continues.
        assert_eq!(b.depth_at(-100.0, -100.0), 4.0);
        assert_eq!(b.extent_m(), ([-3.0, 0.0], [3.0, 4.0]));
    }

    /// A byte-order mark is read past; a count too large for memory names
    /// its header line and the number as written, not a saturated integer.
    #[test]
    fn a_byte_order_mark_is_skipped_and_huge_counts_are_named() {
        let bom = format!("\u{feff}{GRID}");
        assert_eq!(parse("g", &bom, Values::Depth).unwrap().size, [3, 2]);
        let huge = GRID.replace("ncols 3", "ncols 99999999999999999999");
        let e = parse("g", &huge, Values::Depth).unwrap_err();
        assert_eq!(e.line, 1);
        assert!(
            e.message.contains("`ncols` is 100000000000000000000"),
            "{}",
            e.message
        );
    }

    #[test]
    fn elevations_flip_sign_and_mistakes_name_the_line() {
        let e = GRID
            .replace("1 2 3", "-1 -2 -3")
            .replace("4 5 6", "-4 -5 -6");
        assert_eq!(parse("g", &e, Values::Elevation).unwrap().depths_m[0], 4.0);
        let land = parse("g", &e, Values::Depth).unwrap_err();
        assert_eq!(land.line, 7);
        assert!(land.help.unwrap().contains("elevation"));
        let gap = parse("g", &GRID.replace(" 5 ", " -9999 "), Values::Depth).unwrap_err();
        assert!(gap.message.contains("column 2, row 2"), "{}", gap.message);
        let short = parse("g", &GRID.replace("4 5 6\n", ""), Values::Depth).unwrap_err();
        assert!(short.message.contains("1 full rows"), "{}", short.message);
        // Six numbers, as the header asks, but not three to a row.
        let ragged = GRID.replace("1 2 3\n4 5 6\n", "1 2 3 4\n5 6\n");
        let e = parse("g", &ragged, Values::Depth).unwrap_err();
        assert_eq!(e.line, 7);
        assert!(e.message.contains("row 1 has 4 values"), "{}", e.message);
        let e = parse("g", &GRID.replace("4 5 6\n", "4 5\n"), Values::Depth).unwrap_err();
        assert!(e.message.contains("row 2 has 2 values"), "{}", e.message);
        let far = parse(
            "g",
            &GRID.replace("xllcorner -3", "xllcorner 1e308"),
            Values::Depth,
        );
        assert!(far.unwrap_err().message.contains("from the origin"));
        let wide = parse(
            "g",
            &GRID.replace("cellsize 2", "cellsize 1e300"),
            Values::Depth,
        );
        assert!(wide.unwrap_err().message.contains("from the origin"));
        let nan = parse("g", &GRID.replace(" 2 ", " x "), Values::Depth).unwrap_err();
        assert!(nan.message.contains("`x`"));
        assert!(
            parse("g", "nrows 2\n1 2", Values::Depth)
                .unwrap_err()
                .message
                .contains("ncols")
        );
    }
}
