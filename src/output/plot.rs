//! Line plots (PNG and SVG) for benchmarks and reports.
//!
//! Why plotters with a bundled font: `shoal bench` writes accuracy-versus-time
//! plots on machines that have no fontconfig/freetype, so plotters is built
//! without its system-font features (`ab_glyph` only) and DejaVu Sans
//! (Bitstream Vera licence, redistributable; text in
//! `assets/DejaVuSans-LICENSE.txt`) is embedded with `include_bytes!` and
//! registered once as "sans-serif". Bitmaps are drawn into an RGB buffer and
//! encoded with `png`; both formats are written atomically.
//!
//! Data hygiene (no panics on any input): non-finite points are dropped, and
//! on a log axis so are non-positive values; an empty plot gets a unit range;
//! a degenerate range is widened.

use super::atomic::write_atomic_bytes;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;
use thiserror::Error;

/// The embedded font (DejaVu Sans, see module docs).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
/// Font family name the plots use.
const FAMILY: &str = "sans-serif";

/// Why a plot could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// File-system error.
    #[error("i/o error: {0}")]
    Io(#[from] std::io::Error),
    /// Drawing failed inside plotters.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The bundled font could not be registered.
    #[error("bundled font could not be loaded")]
    Font,
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
    /// Zero or absurd image size.
    #[error("bad plot size {0} x {1}")]
    Size(u32, u32),
}

fn ensure_font() -> Result<(), PlotError> {
    static OK: OnceLock<bool> = OnceLock::new();
    let ok =
        *OK.get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// One named line.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// (x, y) points, drawn in order.
    pub points: Vec<(f64, f64)>,
}

/// A line plot description.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LinePlot {
    /// Caption above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The lines.
    pub series: Vec<Series>,
}

impl LinePlot {
    /// An empty plot with a title and axis labels.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Default::default()
        }
    }

    /// Adds a series (builder style).
    pub fn with_series(mut self, name: &str, points: Vec<(f64, f64)>) -> Self {
        self.series.push(Series {
            name: name.into(),
            points,
        });
        self
    }

    /// Sets log axes (builder style).
    pub fn log_log(mut self, log_x: bool, log_y: bool) -> Self {
        self.log_x = log_x;
        self.log_y = log_y;
        self
    }

    fn clean(&self) -> Vec<(String, Vec<(f64, f64)>)> {
        self.series
            .iter()
            .map(|s| {
                let pts = s
                    .points
                    .iter()
                    .cloned()
                    .filter(|&(x, y)| {
                        x.is_finite()
                            && y.is_finite()
                            && (!self.log_x || x > 0.0)
                            && (!self.log_y || y > 0.0)
                    })
                    .collect();
                (s.name.clone(), pts)
            })
            .collect()
    }

    /// Renders to PNG bytes of `width × height` pixels.
    pub fn to_png(&self, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
        check_size(width, height)?;
        ensure_font()?;
        let mut buf = vec![0u8; width as usize * height as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
            self.draw_on(&root)?;
            root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
        }
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, width, height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc
                .write_header()
                .map_err(|e| PlotError::Png(e.to_string()))?;
            w.write_image_data(&buf)
                .map_err(|e| PlotError::Png(e.to_string()))?;
            w.finish().map_err(|e| PlotError::Png(e.to_string()))?;
        }
        Ok(out)
    }

    /// Renders to an SVG document.
    pub fn to_svg(&self, width: u32, height: u32) -> Result<String, PlotError> {
        check_size(width, height)?;
        ensure_font()?;
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, (width, height)).into_drawing_area();
            self.draw_on(&root)?;
            root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
        }
        Ok(s)
    }

    /// Writes a PNG atomically.
    pub fn write_png(&self, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
        let bytes = self.to_png(width, height)?;
        write_atomic_bytes(path, &bytes)?;
        Ok(())
    }

    /// Writes an SVG atomically.
    pub fn write_svg(&self, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
        let s = self.to_svg(width, height)?;
        write_atomic_bytes(path, s.as_bytes())?;
        Ok(())
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE)
            .map_err(|e| PlotError::Draw(e.to_string()))?;
        // Log axes are drawn as linear axes of log10 values, labelled with
        // the values themselves: plotters' own log axes leave narrow ranges
        // without any labelled tick.
        let (lx, ly) = (self.log_x, self.log_y);
        let data: Vec<(String, Vec<(f64, f64)>)> = self
            .clean()
            .into_iter()
            .map(|(n, p)| {
                let p = p
                    .into_iter()
                    .map(|(x, y)| {
                        (
                            if lx { x.log10() } else { x },
                            if ly { y.log10() } else { y },
                        )
                    })
                    .collect();
                (n, p)
            })
            .collect();
        let xs = data.iter().flat_map(|(_, p)| p.iter().map(|q| q.0));
        let ys = data.iter().flat_map(|(_, p)| p.iter().map(|q| q.1));
        let xr = axis_range(xs);
        let yr = axis_range(ys);
        draw_chart(root, self, &data, xr, yr)
    }
}

fn check_size(w: u32, h: u32) -> Result<(), PlotError> {
    if (16..=16384).contains(&w) && (16..=16384).contains(&h) {
        Ok(())
    } else {
        Err(PlotError::Size(w, h))
    }
}

/// A short tick label: at most 3 significant digits, no float noise.
fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let s = format!("{:.*}", (2 - a.log10().floor() as i32).max(0) as usize, v);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Data range padded by 5 %; unit range if empty.
fn axis_range(vals: impl Iterator<Item = f64>) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    if hi <= lo {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return lo - d..hi + d;
    }
    let pad = 0.05 * (hi - lo);
    lo - pad..hi + pad
}

fn draw_chart<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
    data: &[(String, Vec<(f64, f64)>)],
    xr: X,
    yr: Y,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: &dyn std::fmt::Display| PlotError::Draw(e.to_string());
    let mut chart = ChartBuilder::on(root)
        .caption(&plot.title, (FAMILY, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(&plot.x_label)
        .y_desc(&plot.y_label)
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v: &f64| tick_label(if plot.log_x { 10f64.powf(*v) } else { *v }))
        .y_label_formatter(&|v: &f64| tick_label(if plot.log_y { 10f64.powf(*v) } else { *v }))
        .draw()
        .map_err(|e| err(&e))?;
    let mut any_named = false;
    for (i, (name, pts)) in data.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let style = ShapeStyle::from(&color).stroke_width(2);
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 3, style.filled())))
            .map_err(|e| err(&e))?;
        let s = chart
            .draw_series(LineSeries::new(pts.iter().cloned(), style))
            .map_err(|e| err(&e))?;
        if !name.is_empty() {
            any_named = true;
            s.label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    if any_named {
        chart
            .configure_series_labels()
            .label_font((FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> LinePlot {
        let pts = |p: f64| {
            (1..=20)
                .map(|i| (i as f64 * 1e3, 1.0 / (i as f64).powf(p)))
                .collect()
        };
        LinePlot::new("error vs photons", "photons", "relative error")
            .with_series("k = 50", pts(0.5))
            .with_series("k = 200", pts(0.6))
    }

    #[test]
    fn png_and_svg_are_written_and_valid() {
        let dir = tempfile::tempdir().unwrap();
        for (log_x, log_y) in [(false, false), (true, true), (true, false), (false, true)] {
            let plot = demo().log_log(log_x, log_y);
            let p = dir.path().join(format!("plot_{log_x}_{log_y}.png"));
            plot.write_png(&p, 640, 400).unwrap();
            let bytes = std::fs::read(&p).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            let mut r = png::Decoder::new(std::io::Cursor::new(bytes))
                .read_info()
                .unwrap();
            let mut buf = vec![0; r.output_buffer_size().unwrap()];
            let info = r.next_frame(&mut buf).unwrap();
            assert_eq!((info.width, info.height), (640, 400));
            // Something was drawn: not all pixels white.
            assert!(buf.iter().any(|&v| v < 128));
            let s = dir.path().join(format!("plot_{log_x}_{log_y}.svg"));
            plot.write_svg(&s, 640, 400).unwrap();
            let svg = std::fs::read_to_string(&s).unwrap();
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            assert!(svg.contains("relative error") && svg.contains("k = 200"));
            assert!(svg.contains("<polyline") || svg.contains("<path"));
        }
    }

    #[test]
    fn degenerate_data_does_not_panic() {
        let plots = [
            LinePlot::new("empty", "x", "y"),
            LinePlot::new("nan", "x", "y")
                .with_series("s", vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)]),
            LinePlot::new("flat", "x", "y").with_series("", vec![(1.0, 2.0), (1.0, 2.0)]),
            LinePlot::new("neg on log", "x", "y")
                .with_series("s", vec![(-1.0, -2.0), (0.0, 0.0)])
                .log_log(true, true),
        ];
        for p in plots {
            assert!(p.to_png(200, 150).is_ok(), "{}", p.title);
            assert!(p.to_svg(200, 150).is_ok(), "{}", p.title);
        }
        assert!(demo().to_png(0, 10).is_err());
    }
}
