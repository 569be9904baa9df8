//! The two backends every figure is drawn on (SVG text and PNG pixels), the
//! embedded font, and the files they become.
//!
//! Text is DejaVu Sans, embedded in the binary (`assets/DejaVuSans.ttf`,
//! licence in `assets/DejaVuSans-LICENSE.txt`) and registered once with
//! plotters' `ab_glyph` backend, so no system font or fontconfig is needed at
//! run time. The SVG names it `DejaVu Sans, sans-serif`.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontDesc, FontFamily, FontStyle};

use super::FigureError;
use super::style::{LEGEND_SIZE, MARGIN, MIN_TEXT_SIZE, NOTE_TEXT};
use super::text::esc;

/// Canvas width in pixels (SVG user units and PNG pixels).
pub const WIDTH: u32 = 1200;
/// Canvas height in pixels.
pub const HEIGHT: u32 = 800;

/// Name under which the embedded font is registered; it is also written
/// verbatim into the SVG `font-family` attribute, hence the CSS fallback.
const FONT_FAMILY: &str = "DejaVu Sans, sans-serif";
static FONT_BYTES: &[u8] = include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/DejaVuSans.ttf"));

/// plotters' SVG backend writes `font-size = size / 1.24`, while its ab_glyph
/// raster backend scales DejaVu so that ascent − descent (1.1641 em) equals
/// `size`. Multiplying the SVG size by this factor shows both at one em size.
const SVG_FONT_SCALE: f64 = 1.24 / 1.1641;

/// Which backend a drawing goes to.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Kind {
    Svg,
    Png,
}

/// The root drawing area of one backend: what every figure draws on.
pub struct Canvas<DB: DrawingBackend> {
    pub root: DrawingArea<DB, Shift>,
    pub kind: Kind,
    /// The hover targets placed so far (SVG only).
    hovers: RefCell<Vec<Hover>>,
}

/// An invisible target over a drawn value, in root pixels, and the text a
/// pointer over it shows (an SVG `<title>`).
#[derive(Debug, Clone, PartialEq)]
pub enum Hover {
    Circle { cx: i32, cy: i32, r: i32, text: String },
    Rect { x: i32, y: i32, w: i32, h: i32, text: String },
}

impl Hover {
    fn svg(&self) -> String {
        match self {
            Hover::Circle { cx, cy, r, text } => {
                format!("<circle cx=\"{cx}\" cy=\"{cy}\" r=\"{r}\"><title>{}</title></circle>\n", esc(text))
            }
            Hover::Rect { x, y, w, h, text } => {
                format!("<rect x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\"><title>{}</title></rect>\n", esc(text))
            }
        }
    }
}

impl<DB: DrawingBackend> Canvas<DB> {
    fn new(root: DrawingArea<DB, Shift>, kind: Kind) -> Canvas<DB> {
        Canvas { root, kind, hovers: RefCell::new(Vec::new()) }
    }

    /// Places a hover target (kept on the SVG only; a PNG has no pointer).
    /// An empty text places none.
    pub fn hover(&self, h: Hover) {
        let (Hover::Circle { text, .. } | Hover::Rect { text, .. }) = &h;
        if self.kind == Kind::Svg && !text.is_empty() {
            self.hovers.borrow_mut().push(h);
        }
    }

    /// The embedded font at `size` px (the PNG's em box), as this backend must be told.
    pub fn font(&self, size: f64) -> FontDesc<'static> {
        let size = match self.kind {
            Kind::Png => size,
            Kind::Svg => size * SVG_FONT_SCALE,
        };
        FontDesc::new(FontFamily::Name(FONT_FAMILY), size, FontStyle::Normal)
    }

    /// Text in the embedded font at `size` px and `color`.
    pub fn text(&self, size: f64, color: RGBColor) -> TextStyle<'static> {
        self.font(size).color(&color)
    }

    /// A line through `points` (data coordinates). plotters' raster backend
    /// joins wide polylines with unbounded mitres, which leaves spikes on
    /// zig-zagging data; on the PNG a wide line is drawn segment by segment.
    pub fn polyline(&self, points: Vec<(f64, f64)>, style: ShapeStyle) -> Vec<PathElement<(f64, f64)>> {
        if self.kind == Kind::Png && style.stroke_width > 1 && points.len() > 2 {
            points.windows(2).map(|w| PathElement::new(w.to_vec(), style)).collect()
        } else {
            vec![PathElement::new(points, style)]
        }
    }
}

/// Width in px of `s` at font size `size`: the embedded font's metrics, as
/// drawn in the PNG. Layout is computed with these on both backends.
pub fn text_width(s: &str, size: f64) -> f64 {
    let font = FontDesc::new(FontFamily::Name(FONT_FAMILY), size, FontStyle::Normal);
    match font.box_size(s) {
        Ok((w, _)) => f64::from(w),
        Err(_) => 0.6 * size * s.chars().count() as f64,
    }
}

/// Registers the embedded font with plotters (once per process).
fn ensure_font() -> Result<(), FigureError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let registered =
        REGISTERED.get_or_init(|| plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    if *registered { Ok(()) } else { Err(FigureError::Font) }
}

/// A drawing error of plotters: its message. Each backend has an error type
/// of its own (the SVG's and the bitmap's), and a figure is drawn on both
/// by one generic function, so the error it returns is the message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct DrawError(pub String);

/// What drawing returns.
pub type Drawn = Result<(), DrawError>;

/// plotters' drawing errors as [`DrawError`]s.
pub trait OrDraw<T> {
    fn or_draw(self) -> Result<T, DrawError>;
}

impl<T, E: std::error::Error + Send + Sync> OrDraw<T> for Result<T, DrawingAreaErrorKind<E>> {
    fn or_draw(self) -> Result<T, DrawError> {
        self.map_err(|e| DrawError(e.to_string()))
    }
}

/// A figure kind: checks its input, then draws itself on either backend.
pub trait Figure {
    fn validate(&self) -> Result<(), FigureError>;
    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> Drawn;
    /// A line below the plot that says what stands behind it (how many
    /// replicates per point, how many jobs fell); "" for none.
    fn footnote(&self) -> &str {
        ""
    }
}

/// Height of the footnote strip at the bottom of a figure that has one, px.
pub const FOOTNOTE_H: f64 = 30.0;

/// Draws `fig` on `root`: into the whole area, or, with a footnote, into the
/// area above a [`FOOTNOTE_H`] px strip that holds the footnote (one line,
/// shrunk then shortened to fit, left-aligned at the margin).
/// Returns the hover targets placed.
fn draw_on<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    kind: Kind,
    fig: &impl Figure,
) -> Result<Vec<Hover>, DrawError> {
    let note = fig.footnote().split_whitespace().collect::<Vec<_>>().join(" ");
    if note.is_empty() {
        let c = Canvas::new(root, kind);
        fig.draw(&c)?;
        return Ok(c.hovers.into_inner());
    }
    let (w, h) = root.dim_in_pixel();
    let (body, strip) = root.split_vertically((f64::from(h) - FOOTNOTE_H).round() as i32);
    let c = Canvas::new(body, kind);
    fig.draw(&c)?;
    let fitted = super::text::Fitted::new(&note, LEGEND_SIZE - 2.0, MIN_TEXT_SIZE, f64::from(w) - 2.0 * MARGIN);
    let style = c.text(fitted.size, NOTE_TEXT).pos(Pos::new(HPos::Left, VPos::Center));
    let y = (FOOTNOTE_H / 2.0 - 2.0).round() as i32;
    strip.draw(&Text::new(fitted.text, (MARGIN as i32, y), style)).or_draw()?;
    Ok(c.hovers.into_inner())
}

/// A figure as drawn: its SVG text (the bytes of its `.svg` file) and how
/// many hover targets it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    pub svg: String,
    pub hovers: usize,
}

/// `svg` with every `font-size` rounded to 2 decimals (plotters writes all
/// 17 digits of `size / 1.24`): the same text to the eye, in fewer bytes.
fn round_font_sizes(svg: &str) -> String {
    const ATTR: &str = "font-size=\"";
    let mut out = String::with_capacity(svg.len());
    let mut rest = svg;
    while let Some(at) = rest.find(ATTR) {
        let (head, tail) = rest.split_at(at + ATTR.len());
        out.push_str(head);
        let end = tail.find('"').unwrap_or(tail.len());
        match tail[..end].parse::<f64>() {
            Ok(v) => out.push_str(&format!("{}", (v * 100.0).round() / 100.0)),
            Err(_) => out.push_str(&tail[..end]),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

/// `svg` with the hover targets as one invisible group before its closing
/// tag: drawn last, so that they are on top, and caught by the pointer
/// though transparent.
fn with_hovers(mut svg: String, hovers: &[Hover]) -> String {
    if hovers.is_empty() {
        return svg;
    }
    let at = svg.rfind("</svg>").unwrap_or(svg.len());
    let mut g = String::from(
        "<g class=\"gs-hover\" fill=\"#000\" fill-opacity=\"0\" stroke=\"none\" pointer-events=\"all\">\n",
    );
    hovers.iter().for_each(|h| g.push_str(&h.svg()));
    g.push_str("</g>\n");
    svg.insert_str(at, &g);
    svg
}

/// The files of a figure: `<stem>.svg` and `<stem>.png`. The extension is
/// appended, so that stems like `fig_0.5` keep their dot.
pub fn files(stem: &Path) -> [PathBuf; 2] {
    ["svg", "png"].map(|ext| {
        let mut s = stem.as_os_str().to_owned();
        s.push(".");
        s.push(ext);
        PathBuf::from(s)
    })
}

/// Validates `fig`, then writes it as SVG and PNG (parent folders created).
pub fn render(stem: &Path, fig: &impl Figure) -> Result<Rendered, FigureError> {
    if stem.file_name().is_none() {
        return Err(FigureError::InvalidInput(format!("path stem {} has no file name", stem.display())));
    }
    fig.validate()?;
    ensure_font()?;
    if let Some(parent) = stem.parent()
        && !parent.as_os_str().is_empty()
    {
        std::fs::create_dir_all(parent).map_err(|source| FigureError::Io { path: parent.to_path_buf(), source })?;
    }
    let [svg_path, png_path] = files(stem);

    // SVG, rendered into memory and written in one go.
    let mut svg = String::new();
    let hovers = {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).or_draw().map_err(FigureError::Draw)?;
        let hovers = draw_on(root.clone(), Kind::Svg, fig).map_err(FigureError::Draw)?;
        root.present().or_draw().map_err(FigureError::Draw)?;
        hovers
    };
    let svg = with_hovers(round_font_sizes(&svg), &hovers);
    std::fs::write(&svg_path, svg.as_bytes()).map_err(|source| FigureError::Io { path: svg_path.clone(), source })?;

    // PNG, rendered into an RGB buffer and encoded with the `png` crate.
    let mut buf = vec![255u8; WIDTH as usize * HEIGHT as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).or_draw().map_err(FigureError::Draw)?;
        draw_on(root.clone(), Kind::Png, fig).map_err(FigureError::Draw)?;
        root.present().or_draw().map_err(FigureError::Draw)?;
    }
    write_png(&png_path, &buf)?;
    Ok(Rendered { hovers: hovers.len(), svg })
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

/// What the figures' unit tests share: a figure's SVG text, and a colour as
/// an SVG attribute.
#[cfg(test)]
pub(super) mod testing {
    use super::*;

    /// The SVG text `render` writes for `fig` (into a scratch folder).
    pub fn svg(fig: &impl Figure) -> String {
        let dir = tempfile::tempdir().unwrap();
        render(&dir.path().join("f"), fig).unwrap().svg
    }

    /// `attr="#RRGGBB"` for colour `c` (`fill`, `stroke`), as plotters writes it.
    pub fn colour(attr: &str, c: RGBColor) -> String {
        format!("{attr}=\"#{:02X}{:02X}{:02X}\"", c.0, c.1, c.2)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Axes, LineChart, Series};
    use super::*;

    /// The y of the `<text>` element holding `needle`, if any.
    fn text_y(svg: &str, needle: &str) -> Option<f64> {
        let end = svg.find(&format!(">\n{needle}\n</text>"))?;
        let start = svg[..end].rfind("<text")?;
        let y = svg[start..end].split(" y=\"").nth(1)?.split('"').next()?;
        y.parse().ok()
    }

    #[test]
    fn a_footnote_is_drawn_below_the_plot() {
        let dir = tempfile::tempdir().unwrap();
        let series = vec![Series { label: "a".into(), x: vec![1.0, 2.0], y: vec![0.5, 0.7], ..Default::default() }];
        let axes = Axes { title: "t".into(), x_label: "the x axis".into(), y_label: "y".into(), ..Default::default() };
        let note = "mean ± 95 % CI of 3 replicates per point; 2 of 12 jobs fell";
        let plain = LineChart { axes, series, ..Default::default() };
        let noted = LineChart { footnote: note.into(), ..plain.clone() };
        render(&dir.path().join("plain"), &plain).unwrap();
        render(&dir.path().join("noted"), &noted).unwrap();
        let read = |n: &str| std::fs::read_to_string(dir.path().join(format!("{n}.svg"))).unwrap();
        let (plain_svg, noted_svg) = (read("plain"), read("noted"));
        assert_eq!(text_y(&plain_svg, note), None);
        let y = text_y(&noted_svg, note).expect("the footnote is drawn");
        assert!(y > f64::from(HEIGHT) - FOOTNOTE_H && y < f64::from(HEIGHT), "{y}");
        // The plot makes room for it: its x-axis label sits higher.
        let (x_plain, x_noted) = (text_y(&plain_svg, "the x axis").unwrap(), text_y(&noted_svg, "the x axis").unwrap());
        assert!(x_noted < y - 10.0 && (x_plain - x_noted - FOOTNOTE_H).abs() < 2.0, "{x_plain} {x_noted} {y}");
        // The PNG differs too, and the same input gives the same bytes.
        let png = |n: &str| std::fs::read(dir.path().join(format!("{n}.png"))).unwrap();
        assert_ne!(png("plain"), png("noted"));
        let again = render(&dir.path().join("again"), &noted).unwrap();
        assert_eq!((read("again"), again.hovers), (noted_svg.clone(), 0));
        assert_eq!(again.svg, noted_svg, "what render returns is the file's text");
    }

    #[test]
    fn svg_font_sizes_are_rounded_to_two_decimals() {
        let dir = tempfile::tempdir().unwrap();
        let axes = Axes { title: "a title".into(), x_label: "x".into(), y_label: "y".into(), ..Default::default() };
        let r = render(&dir.path().join("f"), &LineChart { axes, footnote: "n".into(), ..Default::default() }).unwrap();
        let sizes: Vec<&str> = r.svg.split("font-size=\"").skip(1).map(|t| t.split('"').next().unwrap()).collect();
        assert!(sizes.len() > 3);
        for s in sizes {
            let decimals = s.split('.').nth(1).map_or(0, str::len);
            assert!(decimals <= 2 && s.parse::<f64>().is_ok(), "font-size {s}");
        }
    }
}
