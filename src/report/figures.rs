//! Publication figures for gaitsweep reports.
//!
//! Three figure kinds are drawn with [`plotters`] and every figure is written twice,
//! as `<stem>.svg` and `<stem>.png` (1200 × 800 px, white background):
//!
//! * [`line_chart`]: breakdown curves (line + markers + 95 % CI error bars) with
//!   optional horizontal / vertical reference lines and optional log axes;
//! * [`heat_map`]: a categorical grid coloured by a value, with a colour bar;
//! * [`learning_curves`]: two stacked panels sharing the stride axis, with protocol
//!   phases drawn as shaded bands.
//!
//! # Conventions
//!
//! * **Font.** Text is rendered with DejaVu Sans, embedded in the binary
//!   (`assets/DejaVuSans.ttf`, licence in `assets/DejaVuSans-LICENSE.txt`) and registered
//!   once with plotters' `ab_glyph` backend, so no system font / fontconfig is needed at
//!   run time. The SVG names the font as `font-family="DejaVu Sans, sans-serif"`; all
//!   layout (label widths, margins, tick thinning) is computed from the embedded font's
//!   metrics, and SVG font sizes are scaled so that a viewer with DejaVu Sans shows the
//!   same layout as the PNG.
//! * **Colours.** Series use the Okabe–Ito colour-blind-safe palette (yellow omitted: too
//!   little contrast on white) and, in line charts, also distinct marker shapes, so the
//!   figures survive grey-scale printing. The heat map uses viridis.
//! * **Numbers.** Tick labels are compact (`0.125`, `2.5e−4`, `1e4`); an axis switches
//!   to scientific notation when any of its non-zero labels has |x| < 1e−3 or |x| > 1e4.
//!   A true minus sign (U+2212) is used.
//! * **Robustness.** Non-finite points are skipped and break lines; empty series, empty
//!   inputs and all-equal data are drawn (with padded axes or a "no data" note) instead of
//!   failing. Mismatched vector lengths are reported as [`FigureError::InvalidInput`].
//!   Nothing in this module panics on user data.
//! * **Determinism.** The same input produces byte-identical SVG and PNG files (no
//!   timestamps, no hash-map iteration, no randomness).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontDesc, FontFamily, FontStyle, FontTransform, RGBAColor};

// ---------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------

/// One curve with optional symmetric or asymmetric confidence bounds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend entry, e.g. `"α = 1e-4"`.
    pub label: String,
    /// x coordinates (same length as `y`).
    pub x: Vec<f64>,
    /// y coordinates; non-finite values are skipped and break the line.
    pub y: Vec<f64>,
    /// Lower 95 % CI bound per point (same length as `y`), if known.
    pub y_low: Option<Vec<f64>>,
    /// Upper 95 % CI bound per point (same length as `y`), if known.
    pub y_high: Option<Vec<f64>>,
}

/// Title, axis labels and axis scales of a [`line_chart`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Axes {
    /// Figure title (wrapped to at most two lines, shrunk if needed).
    pub title: String,
    /// x-axis label including units, e.g. "unresolved motor noise / exploration noise σ".
    pub x_label: String,
    /// y-axis label including units.
    pub y_label: String,
    /// Logarithmic x axis (base 10).
    pub log_x: bool,
    /// Logarithmic y axis (base 10).
    pub log_y: bool,
}

/// Errors of the figure functions.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The input data is inconsistent (e.g. `x` and `y` of different lengths).
    #[error("invalid figure input: {0}")]
    InvalidInput(String),
    /// The embedded font could not be loaded by plotters.
    #[error("font error: {0}")]
    Font(String),
    /// plotters reported a drawing error.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// A file or folder could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder that failed.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding failed for {}: {message}", path.display())]
    Png {
        /// The PNG file being written.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

/// Breakdown curves: one line + markers per series, 95 % CI error bars from
/// `y_low`/`y_high`, optional horizontal reference lines `(y, label)` and vertical
/// reference lines `(x, label)`; reference lines are dashed grey and explained in the legend.
///
/// Writes `<path_stem>.svg` and `<path_stem>.png` (parent folders are created).
///
/// * Series are distinguished by Okabe–Ito colour *and* marker shape; when several series
///   are drawn, their points are offset horizontally by a few pixels (at most ±8 px,
///   purely visual) so that overlapping error bars stay readable.
/// * **Zero on a log axis:** with `log_x` (or `log_y`), values ≤ 0 cannot be placed on the
///   log scale. They are drawn in a separate slot at the left (bottom) end of the axis,
///   labelled with a tick `"0"` (or `"≤0"` if some values are negative), separated from the
///   log range by an axis-break mark (`//`) and a faint dashed separator. Points in the
///   slot get markers and error bars but are not joined by lines to the log-range points.
///   A lower CI bound ≤ 0 on a log axis is clamped to the axis end.
/// * Ticks on log axes are the data's own x values when there are 3–12 of them (e.g.
///   0.125, 0.25, …, 8), else 1-2-5 or decade ticks; they are thinned until labels do not
///   overlap.
pub fn line_chart(
    path_stem: &Path,
    axes: &Axes,
    series: &[Series],
    h_lines: &[(f64, String)],
    v_lines: &[(f64, String)],
) -> Result<(), FigureError> {
    for s in series {
        validate_series(s)?;
    }
    let fig = LineChart { axes, series, h_lines, v_lines };
    render(path_stem, &fig)
}

/// Heat map over a categorical grid.
///
/// `x_values` label the columns, `y_values` the rows (row 0 at the bottom), and
/// `z[row][col]` is the colour value (viridis, with a colour bar labelled `z_label`).
/// Non-finite values (NaN) are drawn as grey hatched cells and explained in a note below
/// the plot. Cells are annotated with their value when the text fits. Tick labels are the
/// compactly formatted `x_values` / `y_values` (`1e−4`, `2.5e−4`, `0`, `0.125`), thinned if
/// they would overlap. An all-equal `z` gets a padded colour range.
///
/// Writes `<path_stem>.svg` and `<path_stem>.png` (parent folders are created).
#[allow(clippy::too_many_arguments)]
pub fn heat_map(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    z_label: &str,
    x_values: &[f64],
    y_values: &[f64],
    z: &[Vec<f64>],
) -> Result<(), FigureError> {
    if z.len() != y_values.len() {
        return Err(FigureError::InvalidInput(format!(
            "heat map has {} rows of z but {} y values",
            z.len(),
            y_values.len()
        )));
    }
    for (i, row) in z.iter().enumerate() {
        if row.len() != x_values.len() {
            return Err(FigureError::InvalidInput(format!(
                "heat map row {i} has {} values but there are {} x values",
                row.len(),
                x_values.len()
            )));
        }
    }
    let fig = HeatMap { title, x_label, y_label, z_label, x_values, y_values, z };
    render(path_stem, &fig)
}

/// Learning curves: two stacked panels sharing the x axis (stride number).
///
/// The top panel shows `top` against `y_label_top`, the bottom panel `bottom` against
/// `y_label_bottom`. Series with the same label get the same colour in both panels and a
/// single legend (above the panels) lists every label once. `y_low`/`y_high`, if given, are
/// drawn as a translucent band. Protocol phases `(start_x, end_x, name)` are drawn as
/// alternating grey bands behind the curves in both panels, with the phase names in a strip
/// directly above the top panel (names that do not fit side by side go to a second row).
/// Each panel has a horizontal line at y = 0 (the y range always includes 0). The x axis
/// is linear and tight to the data and phases.
///
/// Writes `<path_stem>.svg` and `<path_stem>.png` (parent folders are created).
#[allow(clippy::too_many_arguments)]
pub fn learning_curves(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    y_label_top: &str,
    top: &[Series],
    y_label_bottom: &str,
    bottom: &[Series],
    phases: &[(f64, f64, String)],
) -> Result<(), FigureError> {
    for s in top.iter().chain(bottom) {
        validate_series(s)?;
    }
    let fig = LearningCurves { title, x_label, y_label_top, top, y_label_bottom, bottom, phases };
    render(path_stem, &fig)
}

// ---------------------------------------------------------------------------------------
// Output: one drawing routine, two backends
// ---------------------------------------------------------------------------------------

/// Canvas width in pixels (SVG user units and PNG pixels).
const WIDTH: u32 = 1200;
/// Canvas height in pixels.
const HEIGHT: u32 = 800;

/// Name under which the embedded font is registered; it is also written verbatim into
/// the SVG `font-family` attribute, hence the CSS fallback list.
const FONT_FAMILY: &str = "DejaVu Sans, sans-serif";
static FONT_BYTES: &[u8] = include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/DejaVuSans.ttf"));

/// plotters' SVG backend writes `font-size = size / 1.24`, while its ab_glyph raster
/// backend scales DejaVu so that ascent − descent (1.1641 em) equals `size`. Multiplying
/// the SVG size by this factor makes both show the same em size.
const SVG_FONT_SCALE: f64 = 1.24 / 1.1641;

/// Registers the embedded font with plotters (once per process).
fn ensure_font() -> Result<(), FigureError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the embedded DejaVuSans.ttf could not be parsed".to_string())
        })
        .clone()
        .map_err(FigureError::Font)
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Svg,
    Png,
}

/// Something that can draw itself on either backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, c: &Canvas<'_, DB>) -> DResult;
}

type DResult = Result<(), String>;

fn de<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

fn with_extension(stem: &Path, ext: &str) -> PathBuf {
    // Append rather than `with_extension`, so that stems like "fig_0.5" keep their dot.
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn render(stem: &Path, fig: &impl Figure) -> Result<(), FigureError> {
    if stem.file_name().is_none() {
        return Err(FigureError::InvalidInput(format!("path stem {} has no file name", stem.display())));
    }
    ensure_font()?;
    if let Some(parent) = stem.parent()
        && !parent.as_os_str().is_empty()
    {
        std::fs::create_dir_all(parent).map_err(|source| FigureError::Io { path: parent.to_path_buf(), source })?;
    }

    // SVG, rendered into memory and written in one go.
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| FigureError::Draw(de(e)))?;
        fig.draw(&Canvas { area: &root, kind: Kind::Svg }).map_err(FigureError::Draw)?;
        root.present().map_err(|e| FigureError::Draw(de(e)))?;
    }
    let svg_path = with_extension(stem, "svg");
    std::fs::write(&svg_path, svg.as_bytes()).map_err(|source| FigureError::Io { path: svg_path.clone(), source })?;

    // PNG, rendered into an RGB buffer and encoded with the `png` crate.
    let mut buf = vec![255u8; WIDTH as usize * HEIGHT as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| FigureError::Draw(de(e)))?;
        fig.draw(&Canvas { area: &root, kind: Kind::Png }).map_err(FigureError::Draw)?;
        root.present().map_err(|e| FigureError::Draw(de(e)))?;
    }
    let png_path = with_extension(stem, "png");
    write_png(&png_path, &buf)
}

fn write_png(path: &Path, rgb: &[u8]) -> Result<(), FigureError> {
    let file = std::fs::File::create(path).map_err(|source| FigureError::Io { path: path.to_path_buf(), source })?;
    let png_err = |e: png::EncodingError| FigureError::Png { path: path.to_path_buf(), message: e.to_string() };
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), WIDTH, HEIGHT);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Balanced);
    let mut writer = enc.write_header().map_err(png_err)?;
    writer.write_image_data(rgb).map_err(png_err)?;
    writer.finish().map_err(png_err)
}

fn validate_series(s: &Series) -> Result<(), FigureError> {
    if s.x.len() != s.y.len() {
        return Err(FigureError::InvalidInput(format!(
            "series {:?}: {} x values but {} y values",
            s.label,
            s.x.len(),
            s.y.len()
        )));
    }
    for (name, b) in [("y_low", &s.y_low), ("y_high", &s.y_high)] {
        if let Some(b) = b
            && b.len() != s.y.len()
        {
            return Err(FigureError::InvalidInput(format!(
                "series {:?}: {} {name} values but {} y values",
                s.label,
                b.len(),
                s.y.len()
            )));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Style constants
// ---------------------------------------------------------------------------------------

const MARGIN: f64 = 22.0;
const TITLE_SIZE: f64 = 30.0;
const LABEL_SIZE: f64 = 25.0;
const TICK_SIZE: f64 = 21.0;
const LEGEND_SIZE: f64 = 20.0;
const NOTE_SIZE: f64 = 18.0;
const MIN_TEXT_SIZE: f64 = 15.0;
const TICK_LEN: f64 = 7.0;
const LINE_SPACING: f64 = 1.22;

/// Okabe & Ito (2008) colour-blind-safe palette, without yellow.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
];
const TEXT: RGBColor = RGBColor(0, 0, 0);
const NOTE_TEXT: RGBColor = RGBColor(80, 80, 80);
const AXIS: RGBColor = RGBColor(0, 0, 0);
const GRID: RGBColor = RGBColor(222, 222, 222);
const GRID_MINOR: RGBColor = RGBColor(240, 240, 240);
const MISSING_FILL: RGBColor = RGBColor(214, 214, 214);
const MISSING_HATCH: RGBColor = RGBColor(140, 140, 140);
/// Reference-line styles: colour and (dash, gap) in px.
const REF_STYLES: [(RGBColor, (f64, f64)); 4] = [
    (RGBColor(40, 40, 40), (12.0, 7.0)),
    (RGBColor(40, 40, 40), (3.0, 5.0)),
    (RGBColor(110, 110, 110), (18.0, 6.0)),
    (RGBColor(110, 110, 110), (6.0, 4.0)),
];
/// Phase band fills (alternating).
const PHASE_FILLS: [RGBColor; 2] = [RGBColor(238, 238, 238), RGBColor(222, 222, 222)];

#[derive(Clone, Copy, Debug, PartialEq)]
enum Marker {
    Circle,
    Square,
    TriangleUp,
    Diamond,
    TriangleDown,
}
const MARKERS: [Marker; 5] =
    [Marker::Circle, Marker::Square, Marker::TriangleUp, Marker::Diamond, Marker::TriangleDown];

fn series_color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}
fn series_marker(i: usize) -> Marker {
    MARKERS[i % MARKERS.len()]
}
fn rgba(c: RGBColor, a: f64) -> RGBAColor {
    RGBAColor(c.0, c.1, c.2, a)
}
fn solid(c: RGBColor) -> RGBAColor {
    rgba(c, 1.0)
}

// ---------------------------------------------------------------------------------------
// Canvas: thin wrapper over a drawing area, in pixel coordinates
// ---------------------------------------------------------------------------------------

struct Canvas<'a, DB: DrawingBackend> {
    area: &'a DrawingArea<DB, Shift>,
    kind: Kind,
}

fn ip(x: f64, y: f64) -> (i32, i32) {
    // `as` saturates and maps NaN to 0, so this never panics.
    (x.round() as i32, y.round() as i32)
}

fn shape(c: RGBAColor, filled: bool, w: u32) -> ShapeStyle {
    ShapeStyle { color: c, filled, stroke_width: w }
}

fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_FAMILY), size, FontStyle::Normal)
}

/// Width in px of `s` at font size `size` (embedded-font metrics, as drawn in the PNG).
fn text_width(s: &str, size: f64) -> f64 {
    match font(size).box_size(s) {
        Ok((w, _)) => f64::from(w),
        Err(_) => 0.6 * size * s.chars().count() as f64,
    }
}

impl<DB: DrawingBackend> Canvas<'_, DB> {
    fn polyline(&self, pts: &[(f64, f64)], c: RGBAColor, w: u32) -> DResult {
        if pts.len() < 2 {
            return Ok(());
        }
        let v: Vec<(i32, i32)> = pts.iter().map(|&(x, y)| ip(x, y)).collect();
        if self.kind == Kind::Png && w > 1 && v.len() > 2 {
            // plotters' raster backend joins wide polylines with unbounded mitres, which
            // produces spikes and stray pixels on zig-zagging data; drawing the segments
            // one by one (each a plain rectangle) avoids that.
            for seg in v.windows(2) {
                if seg[0] != seg[1] {
                    self.area.draw(&PathElement::new(seg.to_vec(), shape(c, false, w))).map_err(de)?;
                }
            }
            return Ok(());
        }
        self.area.draw(&PathElement::new(v, shape(c, false, w))).map_err(de)
    }

    fn dashed(&self, pts: &[(f64, f64)], c: RGBAColor, w: u32, dash: (f64, f64)) -> DResult {
        if pts.len() < 2 {
            return Ok(());
        }
        let v: Vec<(i32, i32)> = pts.iter().map(|&(x, y)| ip(x, y)).collect();
        let el = DashedPathElement::new(v, dash.0.round() as i32, dash.1.round() as i32, shape(c, false, w));
        self.area.draw(&el).map_err(de)
    }

    #[allow(clippy::too_many_arguments)]
    fn rect(&self, x0: f64, y0: f64, x1: f64, y1: f64, c: RGBAColor, filled: bool, w: u32) -> DResult {
        let el = Rectangle::new([ip(x0, y0), ip(x1, y1)], shape(c, filled, w));
        self.area.draw(&el).map_err(de)
    }

    fn polygon(&self, pts: &[(f64, f64)], c: RGBAColor) -> DResult {
        if pts.len() < 3 {
            return Ok(());
        }
        let v: Vec<(i32, i32)> = pts.iter().map(|&(x, y)| ip(x, y)).collect();
        self.area.draw(&Polygon::new(v, shape(c, true, 0))).map_err(de)
    }

    fn circle(&self, x: f64, y: f64, r: f64, c: RGBAColor, filled: bool, w: u32) -> DResult {
        let el = Circle::new(ip(x, y), r.round() as i32, shape(c, filled, w));
        self.area.draw(&el).map_err(de)
    }

    /// Draws one line of text. `(x, y)`: horizontal anchor per `h`, and `y` is the
    /// vertical middle of the capital letters. `vertical` rotates the text to read
    /// bottom-to-top, with `(x, y)` then meaning the same in the rotated frame.
    #[allow(clippy::too_many_arguments)]
    fn text(&self, s: &str, x: f64, y: f64, size: f64, h: HPos, vertical: bool, c: RGBColor) -> DResult {
        if s.is_empty() {
            return Ok(());
        }
        // Offset from the cap-height middle to the anchor plotters uses (VPos::Top):
        //  * raster (ab_glyph): baseline = top + 0.5 size, cap height 0.626 size;
        //  * SVG: baseline = top + 0.76 em with em = 0.859 size (after SVG_FONT_SCALE).
        let (fs, up) = match self.kind {
            Kind::Png => (size, 0.187 * size),
            Kind::Svg => (size * SVG_FONT_SCALE, 0.340 * size),
        };
        let mut style = font(fs).color(&c).pos(Pos::new(h, VPos::Top));
        let pos = if vertical {
            style = style.transform(FontTransform::Rotate270);
            // In the rotated frame "up" points to the left.
            ip(x - up, y)
        } else {
            ip(x, y - up)
        };
        self.area.draw(&Text::new(s.to_string(), pos, style)).map_err(de)
    }

    /// Several lines of text; line 0 on top (or leftmost when vertical), centred on (x, y).
    #[allow(clippy::too_many_arguments)]
    fn text_block(&self, lines: &[String], x: f64, y: f64, size: f64, h: HPos, vertical: bool, c: RGBColor) -> DResult {
        let step = size * LINE_SPACING;
        let n = lines.len() as f64;
        for (i, l) in lines.iter().enumerate() {
            let d = (i as f64 - (n - 1.0) / 2.0) * step;
            if vertical {
                self.text(l, x + d, y, size, h, true, c)?;
            } else {
                self.text(l, x, y + d, size, h, false, c)?;
            }
        }
        Ok(())
    }

    fn marker(&self, m: Marker, x: f64, y: f64, r: f64, c: RGBColor) -> DResult {
        let outline = solid(WHITE);
        match m {
            Marker::Circle => {
                self.circle(x, y, r, solid(c), true, 0)?;
                self.circle(x, y, r, outline, false, 1)
            }
            _ => {
                let pts: Vec<(f64, f64)> = match m {
                    Marker::Square => {
                        let a = r * 0.88;
                        vec![(x - a, y - a), (x + a, y - a), (x + a, y + a), (x - a, y + a)]
                    }
                    Marker::TriangleUp => {
                        vec![(x, y - 1.25 * r), (x + 1.1 * r, y + 0.75 * r), (x - 1.1 * r, y + 0.75 * r)]
                    }
                    Marker::TriangleDown => {
                        vec![(x, y + 1.25 * r), (x + 1.1 * r, y - 0.75 * r), (x - 1.1 * r, y - 0.75 * r)]
                    }
                    _ => vec![(x, y - 1.3 * r), (x + 1.05 * r, y), (x, y + 1.3 * r), (x - 1.05 * r, y)],
                };
                self.polygon(&pts, solid(c))?;
                let mut closed = pts.clone();
                closed.push(pts[0]);
                self.polyline(&closed, outline, 1)
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Text layout helpers
// ---------------------------------------------------------------------------------------

/// Greedy word wrap of `text` (explicit '\n' respected) to lines of at most `max_w` px.
fn wrap(text: &str, size: f64, max_w: f64) -> Vec<String> {
    let mut out = Vec::new();
    for para in text.split('\n') {
        let mut line = String::new();
        for word in para.split_whitespace() {
            let cand = if line.is_empty() { word.to_string() } else { format!("{line} {word}") };
            if line.is_empty() || text_width(&cand, size) <= max_w {
                line = cand;
            } else {
                out.push(std::mem::take(&mut line));
                line = word.to_string();
            }
        }
        out.push(line);
    }
    out
}

/// Shortens `s` with a trailing "…" until it fits in `max_w` px.
fn ellipsize(s: &str, size: f64, max_w: f64) -> String {
    if text_width(s, size) <= max_w {
        return s.to_string();
    }
    let chars: Vec<char> = s.chars().collect();
    for n in (0..chars.len()).rev() {
        let cand: String = chars[..n].iter().collect::<String>() + "…";
        if text_width(&cand, size) <= max_w {
            return cand;
        }
    }
    String::new()
}

/// Chooses a font size in `[min, pref]` and a wrapping so that `text` fits in `max_w` px
/// on at most `max_lines` lines; as a last resort lines are ellipsized.
fn fit_text(text: &str, pref: f64, min: f64, max_w: f64, max_lines: usize) -> (f64, Vec<String>) {
    if text.trim().is_empty() {
        return (pref, Vec::new());
    }
    let mut size = pref;
    loop {
        let lines = wrap(text, size, max_w);
        let fits = lines.len() <= max_lines && lines.iter().all(|l| text_width(l, size) <= max_w);
        if fits {
            return (size, lines);
        }
        if size <= min {
            let mut lines = lines;
            if lines.len() > max_lines {
                let rest = lines[max_lines - 1..].join(" ");
                lines.truncate(max_lines - 1);
                lines.push(rest);
            }
            let lines = lines.iter().map(|l| ellipsize(l, size, max_w)).collect();
            return (size, lines);
        }
        size = (size - 1.0).max(min);
    }
}

fn block_height(lines: usize, size: f64) -> f64 {
    if lines == 0 { 0.0 } else { lines as f64 * size * LINE_SPACING }
}

// ---------------------------------------------------------------------------------------
// Number formatting
// ---------------------------------------------------------------------------------------

fn trim_mantissa(m: &str) -> String {
    if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.').to_string() } else { m.to_string() }
}

fn with_minus(s: String) -> String {
    s.replace('-', "\u{2212}")
}

/// Scientific notation with up to `sig` significant digits: `1e-4`, `2.5e-4`, `1.25e4`.
fn fmt_sci(v: f64, sig: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let s = format!("{:.*e}", sig.saturating_sub(1), v);
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{}", trim_mantissa(m), e),
        None => s,
    }
}

/// Plain decimal with up to `sig` significant digits, trailing zeros removed.
fn fmt_plain(v: f64, sig: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() { "0".into() } else { format!("{v}") };
    }
    let mag = v.abs().log10().floor() as i32;
    let dec = (sig as i32 - 1 - mag).clamp(0, 12) as usize;
    let s = trim_mantissa(&format!("{v:.dec$}"));
    if s == "-0" { "0".into() } else { s }
}

fn needs_sci(values: &[f64]) -> bool {
    values.iter().any(|&v| v.is_finite() && v != 0.0 && (v.abs() < 1e-3 || v.abs() > 1e4))
}

/// Formats the labels of one axis consistently: scientific notation for the whole axis if
/// any non-zero value has |v| < 1e-3 or |v| > 1e4; otherwise `decimals` fixed decimals
/// (linear ticks) or the shortest form with ≤ 4 significant digits (`None`).
fn fmt_axis(values: &[f64], decimals: Option<usize>) -> Vec<String> {
    let sci = needs_sci(values);
    values
        .iter()
        .map(|&v| {
            let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
            let s = if sci {
                fmt_sci(v, 4)
            } else if let Some(d) = decimals {
                format!("{v:.d$}")
            } else {
                fmt_plain(v, 4)
            };
            with_minus(s)
        })
        .collect()
}

/// Cell annotation: one format for the whole map, with 3 significant digits of the
/// largest |value| as fixed decimals (`0.97`, `0.05`, `12.3`), or scientific notation
/// (3 significant digits) when the map's values need it.
fn fmt_cell(v: f64, all: &[f64]) -> String {
    let max = all.iter().map(|x| x.abs()).filter(|x| x.is_finite()).fold(0.0, f64::max);
    let s = if needs_sci(&[max]) {
        fmt_sci(v, 3)
    } else {
        let mag = if max > 0.0 { max.log10().floor() as i32 } else { 0 };
        let d = (2 - mag).clamp(0, 6) as usize;
        let v = if v == 0.0 { 0.0 } else { v };
        let s = format!("{v:.d$}");
        // "-0.00" for tiny negative values reads as a sign error; show it as 0.
        if s.trim_start_matches('-').chars().all(|ch| ch == '0' || ch == '.') {
            s.trim_start_matches('-').to_string()
        } else {
            s
        }
    };
    with_minus(s)
}

// ---------------------------------------------------------------------------------------
// Axes: ranges, log transform with a slot for values <= 0, tick selection
// ---------------------------------------------------------------------------------------

/// One axis: data → transformed units `u` (log10 for log axes) → pixels.
#[derive(Clone, Debug)]
struct Axis {
    log: bool,
    u0: f64,
    u1: f64,
    /// Log axes with values ≤ 0: where those are drawn.
    zero_u: Option<f64>,
    /// Log axes with values ≤ 0: where the axis break is drawn.
    break_u: Option<f64>,
    zero_label: String,
    p0: f64,
    p1: f64,
    ticks: Vec<(f64, String)>,
    minor: Vec<f64>,
}

impl Axis {
    /// Builds the range of an axis. `main`: data coordinates (on a log axis, values ≤ 0
    /// among them create the zero slot); `extra`: values that only widen the range
    /// (CI bounds, reference lines; ignored on a log axis when ≤ 0).
    /// `pad`: fraction of the span added on each side.
    fn from_values(main: &[f64], extra: &[f64], log: bool, pad: f64) -> Axis {
        let mut ax = Axis {
            log,
            u0: 0.0,
            u1: 1.0,
            zero_u: None,
            break_u: None,
            zero_label: "0".into(),
            p0: 0.0,
            p1: 1.0,
            ticks: Vec::new(),
            minor: Vec::new(),
        };
        let finite: Vec<f64> = main.iter().chain(extra).copied().filter(|v| v.is_finite()).collect();
        if !log {
            let (mut lo, mut hi) = min_max(&finite).unwrap_or((0.0, 1.0));
            if hi - lo <= 1e-12 * lo.abs().max(hi.abs()) {
                let d = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
                lo -= d;
                hi += d;
            }
            let span = hi - lo;
            ax.u0 = lo - pad * span;
            ax.u1 = hi + pad * span;
            return ax;
        }
        let mut logs: Vec<f64> = finite.iter().filter(|&&v| v > 0.0).map(|v| v.log10()).collect();
        logs.sort_by(f64::total_cmp);
        logs.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let (mut lo, mut hi) = match (logs.first(), logs.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (0.0, 1.0),
        };
        if hi - lo < 1e-9 {
            lo -= 0.5;
            hi += 0.5;
        }
        let span = hi - lo;
        let mut u0 = lo - pad * span;
        let u1 = hi + pad * span;
        let nonpos: Vec<f64> = main.iter().copied().filter(|&v| v.is_finite() && v <= 0.0).collect();
        if !nonpos.is_empty() {
            let min_gap = logs.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
            let gap = if min_gap.is_finite() { min_gap.clamp(0.10 * span, 0.20 * span) } else { 0.15 * span };
            let zero_u = u0 - gap;
            ax.zero_u = Some(zero_u);
            ax.break_u = Some((zero_u + lo) / 2.0);
            if nonpos.iter().any(|&v| v < 0.0) {
                ax.zero_label = "\u{2264}0".into();
            }
            u0 = zero_u - pad.max(0.03) * span;
        }
        ax.u0 = u0;
        ax.u1 = u1;
        ax
    }

    fn set_pixels(&mut self, p0: f64, p1: f64) {
        self.p0 = p0;
        self.p1 = p1;
    }

    /// Data value → transformed unit, `None` if not drawable.
    fn u(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            None
        } else if !self.log {
            Some(v)
        } else if v > 0.0 {
            Some(v.log10())
        } else {
            self.zero_u
        }
    }

    fn px(&self, u: f64) -> f64 {
        let d = self.u1 - self.u0;
        if d.abs() < f64::MIN_POSITIVE {
            return (self.p0 + self.p1) / 2.0;
        }
        self.p0 + (u - self.u0) / d * (self.p1 - self.p0)
    }

    fn map(&self, v: f64) -> Option<f64> {
        self.u(v).map(|u| self.px(u))
    }

    /// Like `map`, but a CI bound ≤ 0 on a log axis is clamped to the axis start.
    fn map_bound(&self, v: f64) -> Option<f64> {
        if self.log && v.is_finite() && v <= 0.0 { Some(self.p0) } else { self.map(v) }
    }

    fn is_zero_slot(&self, v: f64) -> bool {
        self.log && self.zero_u.is_some() && v.is_finite() && v <= 0.0
    }

    /// Chooses ticks so that labels do not overlap. `extent(label)` is the label's size
    /// along the axis in px, `gap` the minimum free space between labels, `max_n` the
    /// maximum number of ticks, and `data_ticks` values to prefer as ticks on log axes.
    fn choose_ticks(&mut self, extent: &dyn Fn(&str) -> f64, gap: f64, max_n: usize, data_ticks: &[f64]) {
        let fits = |ticks: &[(f64, String)]| -> bool {
            let mut v: Vec<(f64, f64)> = ticks.iter().map(|(u, l)| (self.px(*u), extent(l))).collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v.windows(2).all(|w| (w[1].0 - w[0].0).abs() >= (w[0].1 + w[1].1) / 2.0 + gap)
        };
        let (lo, hi) = (self.u0.min(self.u1), self.u0.max(self.u1));
        let mut candidates: Vec<TickCandidate> = Vec::new();
        if !self.log {
            for (step, vals) in linear_candidates(lo, hi) {
                let labels = fmt_axis(&vals, Some(decimals_for(step)));
                candidates.push((vals.into_iter().zip(labels).collect(), Vec::new(), 2));
            }
        } else {
            let lo_pos = self.break_u.unwrap_or(lo);
            let in_range = |u: f64| u > lo_pos + 1e-9 && u >= lo - 1e-9 && u <= hi + 1e-9;
            let mk = |vals: Vec<f64>| -> Vec<(f64, String)> {
                let labels = fmt_axis(&vals, None);
                vals.iter().map(|v| v.log10()).zip(labels).collect()
            };
            // (a) the data's own values
            let mut dv: Vec<f64> =
                data_ticks.iter().copied().filter(|&v| v.is_finite() && v > 0.0 && in_range(v.log10())).collect();
            dv.sort_by(f64::total_cmp);
            dv.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(b.abs()));
            if (3..=12).contains(&dv.len()) {
                candidates.push((mk(dv), Vec::new(), 3));
            }
            let k0 = lo_pos.floor() as i64 - 1;
            let k1 = hi.ceil() as i64 + 1;
            let span = hi - lo_pos;
            // (b) narrow ranges: linear ticks in value space
            if span < 1.0 {
                for (_, vals) in linear_candidates(10f64.powf(lo_pos), 10f64.powf(hi)) {
                    let vals: Vec<f64> = vals.into_iter().filter(|&v| v > 0.0 && in_range(v.log10())).collect();
                    candidates.push((mk(vals), Vec::new(), 2));
                }
            }
            let decade_vals = |mult: &[f64], every: i64| -> Vec<f64> {
                let mut out = Vec::new();
                for k in k0..=k1 {
                    if k.rem_euclid(every) != 0 {
                        continue;
                    }
                    for &m in mult {
                        let v = m * 10f64.powi(k as i32);
                        if in_range(v.log10()) {
                            out.push(v);
                        }
                    }
                }
                out
            };
            let minor_of = |every: i64| -> Vec<f64> {
                let mut out = Vec::new();
                for k in k0..=k1 {
                    if every == 1 {
                        for m in 2..=9 {
                            let u = (f64::from(m) * 10f64.powi(k as i32)).log10();
                            if in_range(u) {
                                out.push(u);
                            }
                        }
                    } else if k.rem_euclid(every) != 0 && in_range(k as f64) {
                        out.push(k as f64);
                    }
                }
                out
            };
            // (c) 1-2-5 per decade, (d) decades, (e) every n-th decade
            if span <= 4.0 {
                candidates.push((mk(decade_vals(&[1.0, 2.0, 5.0], 1)), Vec::new(), 2));
            }
            let minor1 = if span <= 8.0 { minor_of(1) } else { Vec::new() };
            candidates.push((mk(decade_vals(&[1.0], 1)), minor1, 2));
            for every in [2, 3, 5, 10, 20, 50, 100] {
                candidates.push((mk(decade_vals(&[1.0], every)), minor_of(every), 2));
            }
        }
        let zero_tick = self.zero_u.map(|u| (u, self.zero_label.clone()));
        let with_zero = |t: &[(f64, String)]| -> Vec<(f64, String)> {
            let mut v = t.to_vec();
            if let Some(z) = &zero_tick {
                v.insert(0, z.clone());
            }
            v
        };
        for (ticks, minor, min_count) in &candidates {
            let all = with_zero(ticks);
            if ticks.len() >= *min_count && all.len() <= max_n && fits(&all) {
                self.ticks = all;
                self.minor = minor.clone();
                return;
            }
        }
        // Nothing fits with enough ticks: take the sparsest candidate that fits at all.
        for (ticks, minor, _) in candidates.iter().rev() {
            let all = with_zero(ticks);
            if !ticks.is_empty() && fits(&all) {
                self.ticks = all;
                self.minor = minor.clone();
                return;
            }
        }
        self.ticks = zero_tick.into_iter().collect();
        self.minor = Vec::new();
    }

    fn max_label_width(&self, size: f64) -> f64 {
        self.ticks.iter().map(|(_, l)| text_width(l, size)).fold(0.0, f64::max)
    }
}

/// A candidate tick set: (ticks as (u, label), minor grid positions, minimum tick count).
type TickCandidate = (Vec<(f64, String)>, Vec<f64>, usize);

fn min_max(v: &[f64]) -> Option<(f64, f64)> {
    let mut it = v.iter().copied().filter(|x| x.is_finite());
    let first = it.next()?;
    Some(it.fold((first, first), |(a, b), x| (a.min(x), b.max(x))))
}

/// Candidate linear tick sets for `[lo, hi]`, densest first: steps 1, 2, 2.5, 5 × 10^k.
fn linear_candidates(lo: f64, hi: f64) -> Vec<(f64, Vec<f64>)> {
    let span = hi - lo;
    let mut out = Vec::new();
    if !(span.is_finite() && span > 0.0) {
        return out;
    }
    let e0 = (span / 40.0).log10().floor() as i32;
    for e in e0..e0 + 5 {
        for m in [1.0, 2.0, 2.5, 5.0] {
            let step = m * 10f64.powi(e);
            let i0 = (lo / step - 1e-9).ceil() as i64;
            let i1 = (hi / step + 1e-9).floor() as i64;
            if i1 < i0 || i1.checked_sub(i0).is_none_or(|d| d > 60) {
                continue;
            }
            let vals: Vec<f64> = (i0..=i1)
                .map(|i| {
                    let v = i as f64 * step;
                    if v.abs() < step * 1e-9 { 0.0 } else { v }
                })
                .collect();
            out.push((step, vals));
        }
    }
    out
}

/// Number of decimals needed to print multiples of `step` exactly.
fn decimals_for(step: f64) -> usize {
    for d in 0..=12 {
        let s = step * 10f64.powi(d as i32);
        if (s - s.round()).abs() < 1e-6 * s.abs().max(1.0) {
            return d;
        }
    }
    12
}

/// The plot rectangle in pixels.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    fn h(&self) -> f64 {
        self.y1 - self.y0
    }
}

/// Draws grid lines (major + minor) of both axes inside `r`.
fn draw_grid<DB: DrawingBackend>(c: &Canvas<'_, DB>, r: Rect, xa: Option<&Axis>, ya: Option<&Axis>) -> DResult {
    for (ax, vertical) in [(xa, true), (ya, false)] {
        let Some(ax) = ax else { continue };
        for (list, col) in [(&ax.minor, GRID_MINOR), (&ax.ticks.iter().map(|t| t.0).collect(), GRID)] {
            for &u in list.iter() {
                if ax.zero_u.is_some_and(|z| (z - u).abs() < 1e-12) {
                    continue; // no grid line through the zero slot
                }
                let p = ax.px(u);
                if vertical {
                    c.polyline(&[(p, r.y0), (p, r.y1)], solid(col), 1)?;
                } else {
                    c.polyline(&[(r.x0, p), (r.x1, p)], solid(col), 1)?;
                }
            }
        }
    }
    Ok(())
}

/// Draws the frame, outward tick marks, tick labels and axis-break marks.
/// `x_labels == false` draws x ticks without labels (upper panel of stacked plots).
fn draw_frame<DB: DrawingBackend>(c: &Canvas<'_, DB>, r: Rect, xa: &Axis, ya: &Axis, x_labels: bool) -> DResult {
    c.rect(r.x0, r.y0, r.x1, r.y1, solid(AXIS), false, 1)?;
    for (u, label) in &xa.ticks {
        let p = xa.px(*u);
        c.polyline(&[(p, r.y1), (p, r.y1 + TICK_LEN)], solid(AXIS), 1)?;
        if x_labels {
            c.text(label, p, r.y1 + TICK_LEN + 5.0 + 0.5 * TICK_SIZE, TICK_SIZE, HPos::Center, false, TEXT)?;
        }
    }
    for (u, label) in &ya.ticks {
        let p = ya.px(*u);
        c.polyline(&[(r.x0 - TICK_LEN, p), (r.x0, p)], solid(AXIS), 1)?;
        c.text(label, r.x0 - TICK_LEN - 6.0, p, TICK_SIZE, HPos::Right, false, TEXT)?;
    }
    if let Some(b) = xa.break_u {
        let p = xa.px(b);
        for y in [r.y0, r.y1] {
            axis_break(c, p, y, false)?;
        }
    }
    if let Some(b) = ya.break_u {
        let p = ya.px(b);
        for x in [r.x0, r.x1] {
            axis_break(c, x, p, true)?;
        }
    }
    Ok(())
}

/// A "//" axis-break mark centred at (x, y) on a horizontal (or vertical) axis line.
fn axis_break<DB: DrawingBackend>(c: &Canvas<'_, DB>, x: f64, y: f64, on_vertical: bool) -> DResult {
    if on_vertical {
        c.rect(x - 3.0, y - 4.0, x + 3.0, y + 4.0, solid(WHITE), true, 0)?;
        for d in [-4.0, 4.0] {
            c.polyline(&[(x - 7.0, y + d + 4.0), (x + 7.0, y + d - 4.0)], solid(AXIS), 1)?;
        }
    } else {
        c.rect(x - 4.0, y - 3.0, x + 4.0, y + 3.0, solid(WHITE), true, 0)?;
        for d in [-4.0, 4.0] {
            c.polyline(&[(x + d - 4.0, y + 7.0), (x + d + 4.0, y - 7.0)], solid(AXIS), 1)?;
        }
    }
    Ok(())
}

/// Draws the title (centred, up to two lines) and returns the y below it.
fn draw_title<DB: DrawingBackend>(c: &Canvas<'_, DB>, title: &str) -> Result<f64, String> {
    let max_w = f64::from(WIDTH) - 2.0 * MARGIN;
    let (size, lines) = fit_text(title, TITLE_SIZE, 20.0, max_w, 2);
    if lines.is_empty() {
        return Ok(MARGIN);
    }
    let h = block_height(lines.len(), size);
    c.text_block(&lines, f64::from(WIDTH) / 2.0, MARGIN + h / 2.0, size, HPos::Center, false, TEXT)?;
    Ok(MARGIN + h + 10.0)
}

/// A vertical-axis label block: returns (size, lines, width of the block).
fn y_label_layout(label: &str, avail_h: f64) -> (f64, Vec<String>, f64) {
    let (size, lines) = fit_text(label, LABEL_SIZE, MIN_TEXT_SIZE, avail_h.max(50.0), 2);
    let w = block_height(lines.len(), size);
    (size, lines, w)
}

// ---------------------------------------------------------------------------------------
// Legends
// ---------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug)]
enum Swatch {
    Series { color: RGBColor, marker: Option<Marker>, band: bool },
    Ref { color: RGBColor, dash: (f64, f64), vertical: bool },
    ErrorBar,
    Band,
}

#[derive(Clone, Debug)]
struct LegendItem {
    text: String,
    swatch: Swatch,
}

const SWATCH_W: f64 = 44.0;

fn draw_swatch<DB: DrawingBackend>(c: &Canvas<'_, DB>, s: Swatch, x: f64, cy: f64) -> DResult {
    let (x0, x1) = (x, x + SWATCH_W);
    match s {
        Swatch::Series { color, marker, band } => {
            if band {
                c.rect(x0, cy - 8.0, x1, cy + 8.0, rgba(color, 0.25), true, 0)?;
            }
            c.polyline(&[(x0, cy), (x1, cy)], solid(color), 2)?;
            if let Some(m) = marker {
                c.marker(m, (x0 + x1) / 2.0, cy, 6.0, color)?;
            }
        }
        Swatch::Ref { color, dash, vertical } => {
            if vertical {
                let xm = (x0 + x1) / 2.0;
                c.dashed(&[(xm, cy - 12.0), (xm, cy + 12.0)], solid(color), 2, (dash.0.min(8.0), dash.1.min(5.0)))?;
            } else {
                c.dashed(&[(x0, cy), (x1, cy)], solid(color), 2, dash)?;
            }
        }
        Swatch::ErrorBar => {
            let xm = (x0 + x1) / 2.0;
            let col = solid(RGBColor(90, 90, 90));
            c.polyline(&[(xm, cy - 11.0), (xm, cy + 11.0)], col, 2)?;
            c.polyline(&[(xm - 5.0, cy - 11.0), (xm + 5.0, cy - 11.0)], col, 2)?;
            c.polyline(&[(xm - 5.0, cy + 11.0), (xm + 5.0, cy + 11.0)], col, 2)?;
        }
        Swatch::Band => {
            c.rect(x0, cy - 8.0, x1, cy + 8.0, rgba(RGBColor(90, 90, 90), 0.25), true, 0)?;
        }
    }
    Ok(())
}

/// Vertical legend box layout: wrapped lines per item, box width and height.
struct VLegend {
    size: f64,
    items: Vec<(Vec<String>, Swatch)>,
    w: f64,
    h: f64,
}

const LEGEND_PAD: f64 = 12.0;

fn vlegend_layout(items: &[LegendItem], max_w: f64, max_h: f64) -> Option<VLegend> {
    if items.is_empty() {
        return None;
    }
    let mut size = LEGEND_SIZE;
    loop {
        let text_w = max_w - 2.0 * LEGEND_PAD - SWATCH_W - 10.0;
        let laid: Vec<(Vec<String>, Swatch)> = items
            .iter()
            .map(|it| {
                let lines = wrap(&it.text, size, text_w).iter().map(|l| ellipsize(l, size, text_w)).collect();
                (lines, it.swatch)
            })
            .collect();
        let widest = laid.iter().flat_map(|(ls, _)| ls.iter()).map(|l| text_width(l, size)).fold(0.0, f64::max);
        let w = 2.0 * LEGEND_PAD + SWATCH_W + 10.0 + widest;
        let h = 2.0 * LEGEND_PAD + laid.iter().map(|(ls, _)| vitem_height(ls.len(), size)).sum::<f64>();
        if h <= max_h || size <= MIN_TEXT_SIZE {
            return Some(VLegend { size, items: laid, w, h });
        }
        size -= 1.0;
    }
}

fn vitem_height(lines: usize, size: f64) -> f64 {
    (block_height(lines.max(1), size) + 8.0).max(30.0)
}

fn draw_vlegend<DB: DrawingBackend>(c: &Canvas<'_, DB>, lg: &VLegend, x: f64, y: f64) -> DResult {
    c.rect(x, y, x + lg.w, y + lg.h, solid(WHITE), true, 0)?;
    c.rect(x, y, x + lg.w, y + lg.h, solid(RGBColor(170, 170, 170)), false, 1)?;
    let mut cy = y + LEGEND_PAD;
    for (lines, sw) in &lg.items {
        let ih = vitem_height(lines.len(), lg.size);
        let mid = cy + ih / 2.0;
        draw_swatch(c, *sw, x + LEGEND_PAD, mid)?;
        c.text_block(lines, x + LEGEND_PAD + SWATCH_W + 10.0, mid, lg.size, HPos::Left, false, TEXT)?;
        cy += ih;
    }
    Ok(())
}

/// Horizontal legend (rows of items, centred); returns its height. With `draw == false`
/// only measures.
fn hlegend<DB: DrawingBackend>(c: &Canvas<'_, DB>, items: &[LegendItem], y: f64, draw: bool) -> Result<f64, String> {
    if items.is_empty() {
        return Ok(0.0);
    }
    let size = LEGEND_SIZE;
    let max_w = f64::from(WIDTH) - 2.0 * MARGIN;
    let item_w = |it: &LegendItem| SWATCH_W + 8.0 + text_width(&it.text, size);
    let gap = 30.0;
    let mut rows: Vec<Vec<&LegendItem>> = vec![Vec::new()];
    let mut row_w = 0.0;
    for it in items {
        let w = item_w(it).min(max_w);
        let last = rows.len() - 1;
        if !rows[last].is_empty() && row_w + gap + w > max_w {
            rows.push(Vec::new());
            row_w = 0.0;
        }
        let last = rows.len() - 1;
        if !rows[last].is_empty() {
            row_w += gap;
        }
        row_w += w;
        rows[last].push(it);
    }
    let row_h = 32.0;
    if draw {
        for (ri, row) in rows.iter().enumerate() {
            let total: f64 = row.iter().map(|it| item_w(it).min(max_w)).sum::<f64>() + gap * (row.len() as f64 - 1.0);
            let mut x = (f64::from(WIDTH) - total) / 2.0;
            let cy = y + (ri as f64 + 0.5) * row_h;
            for it in row {
                draw_swatch(c, it.swatch, x, cy)?;
                let tw = max_w - SWATCH_W - 8.0;
                let t = ellipsize(&it.text, size, tw);
                c.text(&t, x + SWATCH_W + 8.0, cy, size, HPos::Left, false, TEXT)?;
                x += item_w(it).min(max_w) + gap;
            }
        }
    }
    Ok(rows.len() as f64 * row_h)
}

// ---------------------------------------------------------------------------------------
// Series geometry
// ---------------------------------------------------------------------------------------

/// Splits a series into runs of drawable points (pixel coordinates); a point that is not
/// drawable, or that lies in a log axis' zero slot, ends the run.
fn runs(s: &Series, xa: &Axis, ya: &Axis, dx: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (&x, &y) in s.x.iter().zip(&s.y) {
        let slot = xa.is_zero_slot(x) || ya.is_zero_slot(y);
        match (xa.map(x), ya.map(y)) {
            (Some(px), Some(py)) if !slot => cur.push((px + dx, py)),
            _ => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// A point in pixels with its optional CI (low, high) in pixels.
type PxPoint = (f64, f64, Option<(f64, f64)>);

/// All drawable points of a series (including zero-slot points) with their CI bounds.
fn points(s: &Series, xa: &Axis, ya: &Axis, dx: f64) -> Vec<PxPoint> {
    let mut out = Vec::new();
    for i in 0..s.x.len().min(s.y.len()) {
        let (Some(px), Some(py)) = (xa.map(s.x[i]), ya.map(s.y[i])) else {
            continue;
        };
        let lo = s.y_low.as_ref().and_then(|v| v.get(i)).and_then(|&v| ya.map_bound(v));
        let hi = s.y_high.as_ref().and_then(|v| v.get(i)).and_then(|&v| ya.map_bound(v));
        let ci = match (lo, hi) {
            (Some(a), Some(b)) => Some((a, b)),
            (Some(a), None) => Some((a, py)),
            (None, Some(b)) => Some((py, b)),
            _ => None,
        };
        out.push((px + dx, py, ci));
    }
    out
}

fn has_ci(s: &Series) -> bool {
    s.y_low.is_some() || s.y_high.is_some()
}

/// Coordinates of the points that can be drawn (x and y both finite): their x values,
/// their y values, and their finite CI bounds.
fn drawable_values(series: &[Series]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut xs, mut ys, mut bounds) = (Vec::new(), Vec::new(), Vec::new());
    for s in series {
        for (i, (&x, &y)) in s.x.iter().zip(&s.y).enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            xs.push(x);
            ys.push(y);
            for b in [&s.y_low, &s.y_high].into_iter().flatten() {
                if let Some(&v) = b.get(i)
                    && v.is_finite()
                {
                    bounds.push(v);
                }
            }
        }
    }
    (xs, ys, bounds)
}

fn no_data_note<DB: DrawingBackend>(c: &Canvas<'_, DB>, r: Rect) -> DResult {
    let (x, y) = ((r.x0 + r.x1) / 2.0, r.y0 + 0.35 * r.h());
    let w = text_width("no data", LABEL_SIZE);
    c.rect(x - w / 2.0 - 8.0, y - 0.6 * LABEL_SIZE, x + w / 2.0 + 8.0, y + 0.6 * LABEL_SIZE, solid(WHITE), true, 0)?;
    c.text("no data", x, y, LABEL_SIZE, HPos::Center, false, NOTE_TEXT)
}

// ---------------------------------------------------------------------------------------
// Line chart
// ---------------------------------------------------------------------------------------

struct LineChart<'a> {
    axes: &'a Axes,
    series: &'a [Series],
    h_lines: &'a [(f64, String)],
    v_lines: &'a [(f64, String)],
}

impl Figure for LineChart<'_> {
    fn draw<DB: DrawingBackend>(&self, c: &Canvas<'_, DB>) -> DResult {
        let (w, h) = (f64::from(WIDTH), f64::from(HEIGHT));
        let top = draw_title(c, &self.axes.title)?;

        // Legend entries: series, reference lines, CI note.
        let mut items: Vec<LegendItem> = Vec::new();
        for (i, s) in self.series.iter().enumerate() {
            if !s.label.is_empty() {
                items.push(LegendItem {
                    text: s.label.clone(),
                    swatch: Swatch::Series { color: series_color(i), marker: Some(series_marker(i)), band: false },
                });
            }
        }
        let refs: Vec<(f64, &str, bool)> = self
            .h_lines
            .iter()
            .map(|(v, l)| (*v, l.as_str(), false))
            .chain(self.v_lines.iter().map(|(v, l)| (*v, l.as_str(), true)))
            .collect();
        for (k, (_, label, vertical)) in refs.iter().enumerate() {
            if !label.is_empty() {
                let (color, dash) = REF_STYLES[k % REF_STYLES.len()];
                items.push(LegendItem {
                    text: label.to_string(),
                    swatch: Swatch::Ref { color, dash, vertical: *vertical },
                });
            }
        }
        if self.series.iter().any(has_ci) {
            items.push(LegendItem { text: "95% confidence interval".into(), swatch: Swatch::ErrorBar });
        }

        // Vertical layout.
        let x_label_avail = w - 2.0 * MARGIN - 300.0;
        let (xl_size, xl_lines) = fit_text(&self.axes.x_label, LABEL_SIZE, MIN_TEXT_SIZE, x_label_avail, 2);
        let xl_h = block_height(xl_lines.len(), xl_size);
        let y0 = top + 14.0;
        let y1 = h - MARGIN - xl_h - 10.0 - TICK_SIZE - 5.0 - TICK_LEN;
        let legend = vlegend_layout(&items, 0.28 * w, y1 - y0);

        // y axis.
        let (data_x, data_y, mut y_extra) = drawable_values(self.series);
        y_extra.extend(self.h_lines.iter().map(|l| l.0));
        let mut ya = Axis::from_values(&data_y, &y_extra, self.axes.log_y, 0.05);
        ya.set_pixels(y1, y0);
        ya.choose_ticks(&|_| TICK_SIZE, 0.9 * TICK_SIZE, 9, &[]);
        let (yl_size, yl_lines, yl_w) = y_label_layout(&self.axes.y_label, y1 - y0);
        let x0 = MARGIN + yl_w + 10.0 + ya.max_label_width(TICK_SIZE) + 6.0 + TICK_LEN;

        // x axis; the right edge leaves room for the legend and for the last tick label.
        let x_extra: Vec<f64> = self.v_lines.iter().map(|l| l.0).collect();
        let xa_base = Axis::from_values(&data_x, &x_extra, self.axes.log_x, 0.04);
        let legend_w = legend.as_ref().map_or(0.0, |l| l.w + 20.0);
        let mut right_pad = 24.0;
        let mut xa = xa_base.clone();
        let mut x1 = w - MARGIN - legend_w - right_pad;
        for _ in 0..3 {
            x1 = w - MARGIN - legend_w - right_pad;
            xa = xa_base.clone();
            xa.set_pixels(x0, x1);
            xa.choose_ticks(&|l| text_width(l, TICK_SIZE), 14.0, 11, &data_x);
            // How far does the last label stick out beyond x1?
            let over =
                xa.ticks.iter().map(|(u, l)| xa.px(*u) + text_width(l, TICK_SIZE) / 2.0 - x1).fold(0.0, f64::max);
            let needed = over + 4.0;
            if needed <= right_pad {
                break;
            }
            right_pad = needed;
        }
        let r = Rect { x0, y0, x1, y1 };

        // Dodge: small horizontal offsets so that several series' error bars stay visible.
        let n = self.series.len();
        let mut xs_px: Vec<f64> = Vec::new();
        for s in self.series {
            xs_px.extend(s.x.iter().filter_map(|&v| xa.map(v)));
        }
        xs_px.sort_by(f64::total_cmp);
        xs_px.dedup_by(|a, b| (*a - *b).abs() < 0.5);
        let min_sp = xs_px.windows(2).map(|p| p[1] - p[0]).fold(f64::INFINITY, f64::min);
        let step = if n > 1 && min_sp.is_finite() {
            (0.35 * min_sp / n as f64).min(16.0 / (n as f64 - 1.0)).min(5.0)
        } else {
            0.0
        };
        let dodge = |i: usize| (i as f64 - (n as f64 - 1.0) / 2.0) * step;

        // Plot contents.
        draw_grid(c, r, Some(&xa), Some(&ya))?;
        if let Some(b) = xa.break_u {
            let p = xa.px(b);
            c.dashed(&[(p, r.y0), (p, r.y1)], solid(RGBColor(190, 190, 190)), 1, (4.0, 4.0))?;
        }
        if let Some(b) = ya.break_u {
            let p = ya.px(b);
            c.dashed(&[(r.x0, p), (r.x1, p)], solid(RGBColor(190, 190, 190)), 1, (4.0, 4.0))?;
        }
        for (k, (v, _, vertical)) in refs.iter().enumerate() {
            let (color, dash) = REF_STYLES[k % REF_STYLES.len()];
            if *vertical {
                if let Some(p) = xa.map(*v) {
                    c.dashed(&[(p, r.y0), (p, r.y1)], solid(color), 2, dash)?;
                }
            } else if let Some(p) = ya.map(*v) {
                c.dashed(&[(r.x0, p), (r.x1, p)], solid(color), 2, dash)?;
            }
        }
        let mut any_point = false;
        for (i, s) in self.series.iter().enumerate() {
            let col = series_color(i);
            for (px, _, ci) in points(s, &xa, &ya, dodge(i)) {
                if let Some((a, b)) = ci {
                    let ca = rgba(col, 0.85);
                    c.polyline(&[(px, a), (px, b)], ca, 2)?;
                    c.polyline(&[(px - 5.0, a), (px + 5.0, a)], ca, 2)?;
                    c.polyline(&[(px - 5.0, b), (px + 5.0, b)], ca, 2)?;
                }
            }
        }
        for (i, s) in self.series.iter().enumerate() {
            for run in runs(s, &xa, &ya, dodge(i)) {
                c.polyline(&run, solid(series_color(i)), 2)?;
            }
        }
        for (i, s) in self.series.iter().enumerate() {
            for (px, py, _) in points(s, &xa, &ya, dodge(i)) {
                any_point = true;
                c.marker(series_marker(i), px, py, 7.0, series_color(i))?;
            }
        }
        if !any_point {
            no_data_note(c, r)?;
        }

        // Axes, labels, legend.
        draw_frame(c, r, &xa, &ya, true)?;
        let xl_y = r.y1 + TICK_LEN + 5.0 + TICK_SIZE + 10.0 + xl_h / 2.0;
        c.text_block(&xl_lines, (r.x0 + r.x1) / 2.0, xl_y, xl_size, HPos::Center, false, TEXT)?;
        c.text_block(&yl_lines, MARGIN + yl_w / 2.0, (r.y0 + r.y1) / 2.0, yl_size, HPos::Center, true, TEXT)?;
        if let Some(lg) = &legend {
            draw_vlegend(c, lg, w - MARGIN - lg.w, r.y0)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Heat map
// ---------------------------------------------------------------------------------------

struct HeatMap<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    z_label: &'a str,
    x_values: &'a [f64],
    y_values: &'a [f64],
    z: &'a [Vec<f64>],
}

/// Viridis (matplotlib), 9 anchors, linear interpolation in sRGB.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 45, 123),
    (59, 82, 139),
    (44, 114, 142),
    (33, 145, 140),
    (40, 174, 128),
    (94, 201, 98),
    (173, 220, 48),
    (253, 231, 37),
];

fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let f = t * (VIRIDIS.len() - 1) as f64;
    let i = (f.floor() as usize).min(VIRIDIS.len() - 2);
    let a = f - i as f64;
    let (p, q) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |x: u8, y: u8| (f64::from(x) + a * (f64::from(y) - f64::from(x))).round() as u8;
    RGBColor(mix(p.0, q.0), mix(p.1, q.1), mix(p.2, q.2))
}

fn luminance(c: RGBColor) -> f64 {
    (0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2)) / 255.0
}

/// Diagonal hatching of a rectangle (pixel coordinates), lines `/` every `step` px.
fn hatch<DB: DrawingBackend>(c: &Canvas<'_, DB>, x0: f64, y0: f64, x1: f64, y1: f64, step: f64) -> DResult {
    let mut k = x0 + y0 + step / 2.0;
    while k < x1 + y1 {
        // Line x + y = k intersected with the rectangle.
        let xa = x0.max(k - y1);
        let xb = x1.min(k - y0);
        if xb > xa {
            c.polyline(&[(xa, k - xa), (xb, k - xb)], solid(MISSING_HATCH), 1)?;
        }
        k += step;
    }
    Ok(())
}

/// Shows every k-th category label, with k the smallest value avoiding overlaps.
fn thin_categories(labels: &[String], spacing: f64, extent: &dyn Fn(&str) -> f64, gap: f64) -> usize {
    let max_e = labels.iter().map(|l| extent(l)).fold(0.0, f64::max);
    let mut k = 1usize;
    while (k as f64) * spacing < max_e + gap && k < labels.len().max(1) {
        k += 1;
    }
    k
}

impl Figure for HeatMap<'_> {
    fn draw<DB: DrawingBackend>(&self, c: &Canvas<'_, DB>) -> DResult {
        let (w, h) = (f64::from(WIDTH), f64::from(HEIGHT));
        let top = draw_title(c, self.title)?;
        let (nx, ny) = (self.x_values.len(), self.y_values.len());
        let has_missing = self.z.iter().flatten().any(|v| !v.is_finite());

        let xlabels = fmt_axis(self.x_values, None);
        let ylabels = fmt_axis(self.y_values, None);

        // z range.
        let finite: Vec<f64> = self.z.iter().flatten().copied().filter(|v| v.is_finite()).collect();
        let (mut zlo, mut zhi) = min_max(&finite).unwrap_or((0.0, 1.0));
        if zhi - zlo <= 1e-12 * zlo.abs().max(zhi.abs()) {
            let d = if zlo.abs() > 0.0 { 0.1 * zlo.abs() } else { 0.5 };
            zlo -= d;
            zhi += d;
        }

        // Vertical layout.
        let (xl_size, xl_lines) = fit_text(self.x_label, LABEL_SIZE, MIN_TEXT_SIZE, w - 2.0 * MARGIN - 300.0, 2);
        let xl_h = block_height(xl_lines.len(), xl_size);
        let note_h = if has_missing { 34.0 } else { 0.0 };
        let y0 = top + 14.0;
        let y1 = h - MARGIN - note_h - xl_h - 10.0 - TICK_SIZE - 5.0 - TICK_LEN;

        // Colour bar on the right.
        let mut za = Axis::from_values(&[zlo, zhi], &[], false, 0.0);
        za.set_pixels(y1, y0);
        za.choose_ticks(&|_| TICK_SIZE, 0.9 * TICK_SIZE, 9, &[]);
        let (zl_size, zl_lines, zl_w) = y_label_layout(self.z_label, y1 - y0);
        let bar_w = 28.0;
        let show_bar = !finite.is_empty();
        let cb_block =
            if show_bar { bar_w + TICK_LEN + 6.0 + za.max_label_width(TICK_SIZE) + 14.0 + zl_w } else { 0.0 };
        let cb_x0 = w - MARGIN - cb_block;

        // Left side.
        let (yl_size, yl_lines, yl_w) = y_label_layout(self.y_label, y1 - y0);
        let ylab_w = ylabels.iter().map(|l| text_width(l, TICK_SIZE)).fold(0.0, f64::max);
        let x0 = MARGIN + yl_w + 10.0 + ylab_w + 6.0 + TICK_LEN;
        let x1 = if show_bar { cb_x0 - 36.0 } else { w - MARGIN - 10.0 };
        let r = Rect { x0, y0, x1, y1 };

        if nx == 0 || ny == 0 {
            c.rect(r.x0, r.y0, r.x1, r.y1, solid(AXIS), false, 1)?;
            no_data_note(c, r)?;
        } else {
            let cw = r.w() / nx as f64;
            let ch = r.h() / ny as f64;
            let cell = |col: usize, row: usize| -> (f64, f64, f64, f64) {
                // row 0 at the bottom
                (
                    r.x0 + col as f64 * cw,
                    r.y1 - (row + 1) as f64 * ch,
                    r.x0 + (col + 1) as f64 * cw,
                    r.y1 - row as f64 * ch,
                )
            };
            // Annotation size: largest that fits every finite cell.
            let annotations: Vec<Vec<String>> = self
                .z
                .iter()
                .map(|row| {
                    row.iter().map(|&v| if v.is_finite() { fmt_cell(v, &finite) } else { "n/a".into() }).collect()
                })
                .collect();
            let widest = annotations.iter().flatten().map(|s| text_width(s, 1.0)).fold(0.0, f64::max);
            let mut ann_size = 20.0f64;
            while ann_size >= 12.0 && (widest * ann_size > cw - 8.0 || ann_size * 1.1 > ch - 6.0) {
                ann_size -= 1.0;
            }
            let annotate = ann_size >= 12.0;
            for (row, zrow) in self.z.iter().enumerate() {
                for (col, &v) in zrow.iter().enumerate() {
                    let (a, b, cc, d) = cell(col, row);
                    if v.is_finite() {
                        let colr = viridis((v - zlo) / (zhi - zlo));
                        c.rect(a, b, cc, d, solid(colr), true, 0)?;
                        if annotate {
                            let tc = if luminance(colr) > 0.45 { BLACK } else { WHITE };
                            c.text(
                                &annotations[row][col],
                                (a + cc) / 2.0,
                                (b + d) / 2.0,
                                ann_size,
                                HPos::Center,
                                false,
                                tc,
                            )?;
                        }
                    } else {
                        c.rect(a, b, cc, d, solid(MISSING_FILL), true, 0)?;
                        hatch(c, a, b, cc, d, 12.0)?;
                        if annotate {
                            c.text(
                                "n/a",
                                (a + cc) / 2.0,
                                (b + d) / 2.0,
                                ann_size,
                                HPos::Center,
                                false,
                                RGBColor(60, 60, 60),
                            )?;
                        }
                    }
                }
            }
            // Cell separators.
            if cw >= 6.0 {
                for col in 1..nx {
                    let x = r.x0 + col as f64 * cw;
                    c.polyline(&[(x, r.y0), (x, r.y1)], solid(WHITE), 2)?;
                }
            }
            if ch >= 6.0 {
                for row in 1..ny {
                    let y = r.y1 - row as f64 * ch;
                    c.polyline(&[(r.x0, y), (r.x1, y)], solid(WHITE), 2)?;
                }
            }
            c.rect(r.x0, r.y0, r.x1, r.y1, solid(AXIS), false, 1)?;
            // Category ticks.
            let kx = thin_categories(&xlabels, cw, &|l| text_width(l, TICK_SIZE), 12.0);
            for (col, l) in xlabels.iter().enumerate() {
                let x = r.x0 + (col as f64 + 0.5) * cw;
                c.polyline(&[(x, r.y1), (x, r.y1 + TICK_LEN)], solid(AXIS), 1)?;
                if col % kx == 0 {
                    c.text(l, x, r.y1 + TICK_LEN + 5.0 + 0.5 * TICK_SIZE, TICK_SIZE, HPos::Center, false, TEXT)?;
                }
            }
            let ky = thin_categories(&ylabels, ch, &|_| TICK_SIZE, 0.5 * TICK_SIZE);
            for (row, l) in ylabels.iter().enumerate() {
                let y = r.y1 - (row as f64 + 0.5) * ch;
                c.polyline(&[(r.x0 - TICK_LEN, y), (r.x0, y)], solid(AXIS), 1)?;
                if row % ky == 0 {
                    c.text(l, r.x0 - TICK_LEN - 6.0, y, TICK_SIZE, HPos::Right, false, TEXT)?;
                }
            }
        }

        // Colour bar: 256 strips, frame, ticks, label.
        let strips = if show_bar { 256 } else { 0 };
        for i in 0..strips {
            let t0 = i as f64 / strips as f64;
            let t1 = (i + 1) as f64 / strips as f64;
            let ya = r.y1 - t0 * r.h();
            let yb = r.y1 - t1 * r.h();
            c.rect(cb_x0, yb.floor(), cb_x0 + bar_w, ya.ceil(), solid(viridis((t0 + t1) / 2.0)), true, 0)?;
        }
        if show_bar {
            c.rect(cb_x0, r.y0, cb_x0 + bar_w, r.y1, solid(AXIS), false, 1)?;
            let bx = cb_x0 + bar_w;
            for (u, l) in &za.ticks {
                let p = za.px(*u);
                c.polyline(&[(bx, p), (bx + TICK_LEN, p)], solid(AXIS), 1)?;
                c.text(l, bx + TICK_LEN + 6.0, p, TICK_SIZE, HPos::Left, false, TEXT)?;
            }
            let zl_x = w - MARGIN - zl_w / 2.0;
            c.text_block(&zl_lines, zl_x, (r.y0 + r.y1) / 2.0, zl_size, HPos::Center, true, TEXT)?;
        }

        // Axis labels and missing-data note.
        let xl_y = r.y1 + TICK_LEN + 5.0 + TICK_SIZE + 10.0 + xl_h / 2.0;
        c.text_block(&xl_lines, (r.x0 + r.x1) / 2.0, xl_y, xl_size, HPos::Center, false, TEXT)?;
        c.text_block(&yl_lines, MARGIN + yl_w / 2.0, (r.y0 + r.y1) / 2.0, yl_size, HPos::Center, true, TEXT)?;
        if has_missing {
            let note = "hatched grey cells (n/a): no data (missing or non-finite value)";
            let tw = text_width(note, NOTE_SIZE);
            let sw = 30.0;
            let total = sw + 10.0 + tw;
            let nx0 = ((r.x0 + r.x1) / 2.0 - total / 2.0).max(MARGIN);
            let ny_mid = h - MARGIN - note_h / 2.0 + 4.0;
            c.rect(nx0, ny_mid - 10.0, nx0 + sw, ny_mid + 10.0, solid(MISSING_FILL), true, 0)?;
            hatch(c, nx0, ny_mid - 10.0, nx0 + sw, ny_mid + 10.0, 8.0)?;
            c.rect(nx0, ny_mid - 10.0, nx0 + sw, ny_mid + 10.0, solid(MISSING_HATCH), false, 1)?;
            c.text(note, nx0 + sw + 10.0, ny_mid, NOTE_SIZE, HPos::Left, false, NOTE_TEXT)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Learning curves
// ---------------------------------------------------------------------------------------

struct LearningCurves<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label_top: &'a str,
    top: &'a [Series],
    y_label_bottom: &'a str,
    bottom: &'a [Series],
    phases: &'a [(f64, f64, String)],
}

/// A placed phase name: centre x, row, font size, text, and the visible band's centre
/// when the name is wider than its band (a leader line then joins the two).
struct PhaseLabel {
    x: f64,
    row: usize,
    size: f64,
    text: String,
    leader: Option<f64>,
}

fn layout_phase_labels(phases: &[(f64, f64, String)], xa: &Axis) -> (Vec<PhaseLabel>, usize) {
    let mut placed: Vec<(PhaseLabel, f64, f64)> = Vec::new(); // label, left, right
    let (pl, pr) = (xa.p0.min(xa.p1), xa.p0.max(xa.p1));
    for (a, b, name) in phases {
        let (Some(pa), Some(pb)) = (xa.map(*a), xa.map(*b)) else {
            continue;
        };
        let (l, r) = (pa.min(pb).max(pl), pa.max(pb).min(pr));
        if r <= l || name.is_empty() {
            continue;
        }
        // Shrink a little if that makes the name fit its band; otherwise keep the size.
        let band_w = (r - l) - 6.0;
        let mut size = LEGEND_SIZE;
        while size > 17.0 && text_width(name, size) > band_w {
            size -= 1.0;
        }
        if text_width(name, size) > band_w {
            size = LEGEND_SIZE;
        }
        let text = ellipsize(name, size, (pr - pl).max(20.0));
        let leader = if text_width(&text, size) > band_w { Some((l + r) / 2.0) } else { None };
        let tw = text_width(&text, size);
        let cx = ((l + r) / 2.0).clamp(pl + tw / 2.0, pr - tw / 2.0);
        let (tl, tr) = (cx - tw / 2.0, cx + tw / 2.0);
        let mut row = 0;
        while placed.iter().any(|(p, ol, or)| p.row == row && tl < or + 10.0 && tr > ol - 10.0) {
            row += 1;
        }
        placed.push((PhaseLabel { x: cx, row, size, text, leader }, tl, tr));
    }
    let rows = placed.iter().map(|p| p.0.row + 1).max().unwrap_or(0);
    (placed.into_iter().map(|p| p.0).collect(), rows)
}

impl Figure for LearningCurves<'_> {
    fn draw<DB: DrawingBackend>(&self, c: &Canvas<'_, DB>) -> DResult {
        let (w, h) = (f64::from(WIDTH), f64::from(HEIGHT));
        let mut y = draw_title(c, self.title)?;

        // Colour per label (first appearance, top panel first).
        let mut labels: Vec<&str> = Vec::new();
        for s in self.top.iter().chain(self.bottom) {
            if !labels.contains(&s.label.as_str()) {
                labels.push(&s.label);
            }
        }
        let color_of = |s: &Series| series_color(labels.iter().position(|l| *l == s.label).unwrap_or(0));
        let any_ci = self.top.iter().chain(self.bottom).any(has_ci);
        let label_has_ci = |l: &str| self.top.iter().chain(self.bottom).any(|s| s.label == l && has_ci(s));
        let mut items: Vec<LegendItem> = labels
            .iter()
            .enumerate()
            .filter(|(_, l)| !l.is_empty())
            .map(|(i, l)| LegendItem {
                text: l.to_string(),
                swatch: Swatch::Series { color: series_color(i), marker: None, band: label_has_ci(l) },
            })
            .collect();
        if any_ci {
            items.push(LegendItem { text: "95% confidence interval".into(), swatch: Swatch::Band });
        }
        let lh = hlegend(c, &items, y, true)?;
        if lh > 0.0 {
            y += lh + 4.0;
        }

        // x axis (shared); tight to data and phases.
        let (mut xvals, yv_top, mut ex_top) = drawable_values(self.top);
        let (xv_bot, yv_bot, mut ex_bot) = drawable_values(self.bottom);
        xvals.extend(xv_bot);
        let phase_x: Vec<f64> = self.phases.iter().flat_map(|(a, b, _)| [*a, *b]).collect();
        let xa_base = Axis::from_values(&xvals, &phase_x, false, 0.0);

        // Panel y axes (include 0 for the zero line).
        ex_top.push(0.0);
        ex_bot.push(0.0);

        let (xl_size, xl_lines) = fit_text(self.x_label, LABEL_SIZE, MIN_TEXT_SIZE, w - 2.0 * MARGIN - 300.0, 2);
        let xl_h = block_height(xl_lines.len(), xl_size);
        let bottom_edge = h - MARGIN - xl_h - 10.0 - TICK_SIZE - 5.0 - TICK_LEN;

        // Phase strip height needs the x pixel range; estimate with a provisional axis first.
        let provisional_x0 = MARGIN + 2.0 * LABEL_SIZE + 80.0;
        let mut xa = xa_base.clone();
        xa.set_pixels(provisional_x0, w - MARGIN - 30.0);
        let (_, rows) = layout_phase_labels(self.phases, &xa);
        let strip_h = if rows > 0 { rows as f64 * LEGEND_SIZE * 1.35 + 6.0 } else { 0.0 };
        let panel_gap = 18.0;
        let top_y0 = y + strip_h + 8.0;
        let panel_h = ((bottom_edge - top_y0 - panel_gap) / 2.0).max(40.0);
        let top_y1 = top_y0 + panel_h;
        let bot_y0 = top_y1 + panel_gap;
        let bot_y1 = bottom_edge;

        let mut ya_top = Axis::from_values(&yv_top, &ex_top, false, 0.06);
        ya_top.set_pixels(top_y1, top_y0);
        ya_top.choose_ticks(&|_| TICK_SIZE, 0.9 * TICK_SIZE, 7, &[]);
        let mut ya_bot = Axis::from_values(&yv_bot, &ex_bot, false, 0.06);
        ya_bot.set_pixels(bot_y1, bot_y0);
        ya_bot.choose_ticks(&|_| TICK_SIZE, 0.9 * TICK_SIZE, 7, &[]);
        let (tl_size, tl_lines, tl_w) = y_label_layout(self.y_label_top, panel_h);
        let (bl_size, bl_lines, bl_w) = y_label_layout(self.y_label_bottom, panel_h);
        let yl_w = tl_w.max(bl_w);
        let tick_w = ya_top.max_label_width(TICK_SIZE).max(ya_bot.max_label_width(TICK_SIZE));
        let x0 = MARGIN + yl_w + 10.0 + tick_w + 6.0 + TICK_LEN;
        let mut right_pad = 10.0;
        let mut x1 = w - MARGIN - right_pad;
        for _ in 0..3 {
            x1 = w - MARGIN - right_pad;
            xa = xa_base.clone();
            xa.set_pixels(x0, x1);
            xa.choose_ticks(&|l| text_width(l, TICK_SIZE), 16.0, 11, &[]);
            let over =
                xa.ticks.iter().map(|(u, l)| xa.px(*u) + text_width(l, TICK_SIZE) / 2.0 - x1).fold(0.0, f64::max);
            if over + 2.0 <= right_pad {
                break;
            }
            right_pad = over + 2.0;
        }
        let panels = [
            (Rect { x0, y0: top_y0, x1, y1: top_y1 }, &ya_top, self.top, false, tl_size, &tl_lines),
            (Rect { x0, y0: bot_y0, x1, y1: bot_y1 }, &ya_bot, self.bottom, true, bl_size, &bl_lines),
        ];

        for (r, ya, series, x_labels, ls, ll) in panels {
            // Phase bands and their boundaries.
            for (k, (a, b, _)) in self.phases.iter().enumerate() {
                let (Some(pa), Some(pb)) = (xa.map(*a), xa.map(*b)) else {
                    continue;
                };
                let (l, rr) = (pa.min(pb).max(r.x0), pa.max(pb).min(r.x1));
                if rr > l {
                    c.rect(l, r.y0, rr, r.y1, solid(PHASE_FILLS[k % 2]), true, 0)?;
                }
            }
            draw_grid(c, r, Some(&xa), Some(ya))?;
            for (a, b, _) in self.phases {
                for v in [*a, *b] {
                    if let Some(p) = xa.map(v)
                        && p > r.x0 + 1.0
                        && p < r.x1 - 1.0
                    {
                        c.polyline(&[(p, r.y0), (p, r.y1)], solid(RGBColor(150, 150, 150)), 1)?;
                    }
                }
            }
            if let Some(p) = ya.map(0.0) {
                c.polyline(&[(r.x0, p), (r.x1, p)], solid(RGBColor(60, 60, 60)), 1)?;
            }
            // CI bands, then lines.
            for s in series {
                if !has_ci(s) {
                    continue;
                }
                let col = rgba(color_of(s), 0.22);
                let mut upper: Vec<(f64, f64)> = Vec::new();
                let mut lower: Vec<(f64, f64)> = Vec::new();
                let flush = |upper: &mut Vec<(f64, f64)>, lower: &mut Vec<(f64, f64)>| -> DResult {
                    if upper.len() >= 2 {
                        let mut poly = std::mem::take(upper);
                        poly.extend(lower.iter().rev());
                        c.polygon(&poly, col)?;
                    }
                    upper.clear();
                    lower.clear();
                    Ok(())
                };
                for (px, py, ci) in points(s, &xa, ya, 0.0) {
                    match ci {
                        Some((lo, hi)) => {
                            upper.push((px, hi));
                            lower.push((px, lo));
                        }
                        None => {
                            let _ = py;
                            flush(&mut upper, &mut lower)?;
                        }
                    }
                }
                flush(&mut upper, &mut lower)?;
            }
            let mut any = false;
            for s in series {
                for run in runs(s, &xa, ya, 0.0) {
                    any = true;
                    if run.len() == 1 {
                        c.circle(run[0].0, run[0].1, 2.0, solid(color_of(s)), true, 0)?;
                    } else if run.len() as f64 > 0.5 * r.w() {
                        // Dense (stride-by-stride) data: thin, slightly translucent lines so
                        // that overlapping series remain visible.
                        c.polyline(&run, rgba(color_of(s), 0.8), 1)?;
                    } else {
                        c.polyline(&run, solid(color_of(s)), 2)?;
                    }
                }
            }
            if !any {
                no_data_note(c, r)?;
            }
            draw_frame(c, r, &xa, ya, x_labels)?;
            c.text_block(ll, MARGIN + yl_w / 2.0, (r.y0 + r.y1) / 2.0, ls, HPos::Center, true, TEXT)?;
        }

        // Phase names above the top panel.
        let (labels_placed, _) = layout_phase_labels(self.phases, &xa);
        let row_h = LEGEND_SIZE * 1.35;
        // Row 0 is next to the panel; further rows stack upwards.
        let row_cy = |row: usize| top_y0 - 6.0 - (row as f64 + 0.5) * row_h;
        let boxes: Vec<(f64, f64, f64, f64)> = labels_placed
            .iter()
            .map(|pl| {
                let hw = 0.5 * text_width(&pl.text, pl.size) + 3.0;
                let cy = row_cy(pl.row);
                (pl.x - hw, cy - 0.6 * pl.size, pl.x + hw, cy + 0.6 * pl.size)
            })
            .collect();
        for (i, pl) in labels_placed.iter().enumerate() {
            let cy = row_cy(pl.row);
            c.text(&pl.text, pl.x, cy, pl.size, HPos::Center, false, TEXT)?;
            if let Some(bx) = pl.leader {
                // Vertical leader from just below the name to the panel, at the band's
                // centre; left out if it would cross another name.
                let ya = cy + 0.45 * pl.size;
                let hw = 0.5 * text_width(&pl.text, pl.size);
                let xa = bx.clamp(pl.x - hw, pl.x + hw);
                let crosses = boxes
                    .iter()
                    .enumerate()
                    .any(|(j, b)| j != i && b.0 <= bx.max(xa) && b.2 >= bx.min(xa) && b.1 <= top_y0 && b.3 >= ya);
                if !crosses {
                    c.polyline(&[(xa, ya), (bx, top_y0 - 1.0)], solid(RGBColor(120, 120, 120)), 1)?;
                }
            }
        }

        let xl_y = bot_y1 + TICK_LEN + 5.0 + TICK_SIZE + 10.0 + xl_h / 2.0;
        c.text_block(&xl_lines, (x0 + x1) / 2.0, xl_y, xl_size, HPos::Center, false, TEXT)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Unit tests of the private helpers (file-level tests live in tests/figures.rs)
// ---------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_formats() {
        assert_eq!(fmt_axis(&[1e-4, 2.5e-4, 0.0], None), vec!["1e\u{2212}4", "2.5e\u{2212}4", "0"]);
        assert_eq!(fmt_axis(&[0.0, 0.125, 0.25, 8.0], None), vec!["0", "0.125", "0.25", "8"]);
        assert_eq!(fmt_axis(&[0.0, 20000.0, 40000.0], Some(0)), vec!["0", "2e4", "4e4"]);
        assert_eq!(fmt_axis(&[-0.5, 0.0, 0.5], Some(1)), vec!["\u{2212}0.5", "0.0", "0.5"]);
        assert_eq!(fmt_axis(&[10000.0], None), vec!["10000"]);
        assert_eq!(fmt_cell(0.87312, &[1.0]), "0.87");
        assert_eq!(fmt_cell(-0.0512, &[1.0]), "\u{2212}0.05");
        assert_eq!(fmt_cell(-0.001, &[1.0]), "0.00");
        assert_eq!(fmt_cell(12.345, &[50.0]), "12.3");
        assert_eq!(fmt_cell(2.5e-5, &[5e-4]), "2.5e\u{2212}5");
        assert_eq!(decimals_for(0.25), 2);
        assert_eq!(decimals_for(500.0), 0);
    }

    #[test]
    fn log_axis_zero_slot() {
        let xs = [0.0, 0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0];
        let mut ax = Axis::from_values(&xs, &[], true, 0.04);
        ax.set_pixels(100.0, 1000.0);
        ax.choose_ticks(&|l| text_width(l, TICK_SIZE), 14.0, 11, &xs);
        assert!(ax.zero_u.is_some());
        assert_eq!(ax.ticks[0].1, "0");
        assert_eq!(ax.ticks.len(), 8);
        let z = ax.map(0.0).expect("zero maps");
        let first = ax.map(0.125).expect("positive maps");
        assert!(z < first && z >= 100.0);
    }

    #[test]
    fn degenerate_ranges() {
        let ax = Axis::from_values(&[3.0, 3.0], &[], false, 0.05);
        assert!(ax.u1 > ax.u0);
        let ax = Axis::from_values(&[], &[], true, 0.05);
        assert!(ax.u1 > ax.u0);
        let ax = Axis::from_values(&[f64::NAN], &[], false, 0.05);
        assert!(ax.u1 > ax.u0);
        // CI bounds <= 0 do not create a zero slot on a log axis.
        let ax = Axis::from_values(&[1.0, 10.0], &[-1.0, 0.0], true, 0.05);
        assert!(ax.zero_u.is_none());
        let ax = Axis::from_values(&[0.0, 1.0, 10.0], &[-1.0], true, 0.05);
        assert_eq!(ax.zero_label, "0");
    }
}
