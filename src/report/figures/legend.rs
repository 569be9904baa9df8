//! Legends through plotters' series labels (`configure_series_labels`), and
//! the small shapes drawn around one point: series markers, legend swatches,
//! the hatch of cells without data.
//!
//! Entries are registered in legend order as labelled empty series, so the
//! legend lists series, reference lines and the CI note in one box whatever
//! order things were drawn in. The shapes are one element of our own,
//! [`Mark`]: plotters' composed elements carry the backend in their type,
//! which its series and legend calls accept only for backends that live for
//! the whole program (ours draw into a buffer); and plotters has no hatch fill.

use std::borrow::Borrow;

use plotters::chart::{ChartContext, SeriesLabelPosition};
use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::element::{DashedPathElement, Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};

use super::canvas::{Canvas, Drawn, OrDraw, text_width};
use super::scale::Coord;
use super::style::{CI_SWATCH, LEGEND_BORDER, LEGEND_SIZE, MARGIN, MISSING_FILL, MISSING_HATCH, Marker, TEXT};

/// A chart in scale units on both axes.
pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Coord, Coord>>;

/// Width of the swatch column, px.
pub const SWATCH_W: i32 = 44;
/// Padding inside the legend box, px.
const PAD: i32 = 12;

/// What a legend entry shows left of its text.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Swatch {
    /// A series: its line, its marker, its CI band.
    Series { color: RGBColor, marker: Option<Marker>, band: bool },
    /// A dashed reference line (vertical for a line at a fixed x).
    Reference { color: RGBColor, dash: (u32, u32), vertical: bool },
    /// The error bars of a line chart.
    ErrorBar,
    /// The CI bands of learning curves.
    Band,
    /// A hatched grey cell: no data.
    Missing,
    /// A grey ×: a point where every replicate fell.
    Fell,
}

/// One legend entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub label: String,
    pub swatch: Swatch,
}

/// Width of the legend box of `entries` as plotters lays it out, px (0 without entries).
pub fn width(entries: &[Entry]) -> f64 {
    let widest = entries.iter().map(|e| text_width(&e.label, LEGEND_SIZE)).fold(0.0, f64::max);
    if entries.is_empty() { 0.0 } else { widest + f64::from(SWATCH_W + 2 * PAD) }
}

/// Draws the legend box of `entries` in `area`, `at` px from its top left
/// corner: a chart of its own, with the entries as labelled empty series
/// (plotters clips a chart's legend to its plot, so a legend beside a plot
/// needs an area of its own).
pub fn draw<DB: DrawingBackend>(
    c: &Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    at: (i32, i32),
) -> Drawn {
    draw_styled(c, area, entries, at, (WHITE.filled(), LEGEND_BORDER.stroke_width(1)))
}

/// [`draw`] with a background and a border style.
fn draw_styled<DB: DrawingBackend>(
    c: &Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    at: (i32, i32),
    (background, border): (ShapeStyle, ShapeStyle),
) -> Drawn {
    if entries.is_empty() {
        return Ok(());
    }
    let mut chart = ChartBuilder::on(area).build_cartesian_2d(0.0..1.0, 0.0..1.0).or_draw()?;
    for e in entries {
        let shape = Shape::Swatch(e.swatch);
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .or_draw()?
            .label(e.label.clone())
            .legend(move |p| Mark { at: p, shape });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::Coordinate(at.0, at.1))
        .legend_area_size(SWATCH_W)
        .margin(PAD)
        .label_font(c.text(LEGEND_SIZE, TEXT))
        .background_style(background)
        .border_style(border)
        .draw()
        .or_draw()
}

/// Height of a row of a legend in rows, px.
const ROW_H: f64 = LEGEND_SIZE * 1.6;

/// `entries` in rows of at most `max_w` px: the entries' indices per row.
fn rows(entries: &[Entry], max_w: f64) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut row_w = f64::INFINITY;
    for (i, e) in entries.iter().enumerate() {
        let w = width(std::slice::from_ref(e));
        if row_w + w > max_w {
            rows.push(Vec::new());
            row_w = 0.0;
        }
        rows.last_mut().expect("a row was started").push(i);
        row_w += w;
    }
    rows
}

/// Height of the legend of `entries` in rows across `max_w` px (0 without entries).
pub fn rows_height(entries: &[Entry], max_w: f64) -> f64 {
    let n = rows(entries, max_w).len();
    if n == 0 { 0.0 } else { n as f64 * ROW_H + 4.0 }
}

/// Draws `entries` in unframed rows centred across the top of `area`.
/// plotters' legend stacks its entries in one column, so
/// the rows are laid out here and each entry is drawn by plotters' series labels.
pub fn draw_rows<DB: DrawingBackend>(c: &Canvas<DB>, area: &DrawingArea<DB, Shift>, entries: &[Entry]) -> Drawn {
    let area_w = f64::from(area.dim_in_pixel().0);
    for (r, row) in rows(entries, area_w - 2.0 * MARGIN).iter().enumerate() {
        let total: f64 = row.iter().map(|&i| width(std::slice::from_ref(&entries[i]))).sum();
        let mut x = (area_w - total) / 2.0;
        let y = r as f64 * ROW_H;
        for &i in row {
            let e = std::slice::from_ref(&entries[i]);
            let at = (x.round() as i32, y.round() as i32);
            draw_styled(c, area, e, at, (TRANSPARENT.filled(), TRANSPARENT.stroke_width(1)))?;
            x += width(e);
        }
    }
    Ok(())
}

/// What a [`Mark`] draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A series marker of radius `r` px, filled, with a white outline.
    Marker { marker: Marker, r: f64, color: RGBColor },
    /// A legend swatch, drawn rightwards from the point.
    Swatch(Swatch),
    /// A grey rectangle `size` px hatched with `/` lines every `step` px,
    /// framed, drawn from its top left corner: a heat-map cell without data.
    Hatch { size: (i32, i32), step: i32 },
}

/// A [`Shape`] at a point `at` (data coordinates in a chart, pixels in a legend).
pub struct Mark<C> {
    pub at: C,
    pub shape: Shape,
}

impl<'a, C> PointCollection<'a, C> for &'a Mark<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

type Put<DB> = Result<(), DrawingErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Draws a plotters element given in backend coordinates.
fn put<DB: DrawingBackend, E>(backend: &mut DB, ps: (u32, u32), e: &E) -> Put<DB>
where
    E: Drawable<DB>,
    for<'b> &'b E: PointCollection<'b, BackendCoord>,
{
    e.draw(e.point_iter().into_iter().map(|p| *p.borrow()), backend, ps)
}

impl<C, DB: DrawingBackend> Drawable<DB> for Mark<C> {
    fn draw<I: Iterator<Item = BackendCoord>>(&self, mut points: I, b: &mut DB, ps: (u32, u32)) -> Put<DB> {
        let Some((x, y)) = points.next() else { return Ok(()) };
        match self.shape {
            Shape::Marker { marker, r, color } => draw_marker(b, ps, (x, y), marker, r, color),
            Shape::Swatch(s) => draw_swatch(b, ps, (x, y), s),
            Shape::Hatch { size, step } => draw_hatch(b, (x, y), size, step),
        }
    }
}

fn draw_marker<DB: DrawingBackend>(
    b: &mut DB,
    ps: (u32, u32),
    (x, y): BackendCoord,
    m: Marker,
    r: f64,
    color: RGBColor,
) -> Put<DB> {
    let p = |dx: f64, dy: f64| (x + (dx * r).round() as i32, y + (dy * r).round() as i32);
    let pts = match m {
        Marker::Cross => {
            let style = color.stroke_width(3);
            put(b, ps, &PathElement::new(vec![p(-1.0, -1.0), p(1.0, 1.0)], style))?;
            return put(b, ps, &PathElement::new(vec![p(-1.0, 1.0), p(1.0, -1.0)], style));
        }
        Marker::Circle => {
            let r = r.round() as i32;
            put(b, ps, &Circle::new((x, y), r, color.filled()))?;
            return put(b, ps, &Circle::new((x, y), r, WHITE.stroke_width(1)));
        }
        Marker::Square => vec![p(-0.88, -0.88), p(0.88, -0.88), p(0.88, 0.88), p(-0.88, 0.88)],
        Marker::TriangleUp => vec![p(0.0, -1.25), p(1.1, 0.75), p(-1.1, 0.75)],
        Marker::TriangleDown => vec![p(0.0, 1.25), p(1.1, -0.75), p(-1.1, -0.75)],
        Marker::Diamond => vec![p(0.0, -1.3), p(1.05, 0.0), p(0.0, 1.3), p(-1.05, 0.0)],
    };
    let mut closed = pts.clone();
    closed.push(pts[0]);
    put(b, ps, &Polygon::new(pts, color.filled()))?;
    put(b, ps, &PathElement::new(closed, WHITE.stroke_width(1)))
}

/// A swatch from `(x, y)`: the left end of its legend row's middle.
fn draw_swatch<DB: DrawingBackend>(b: &mut DB, ps: (u32, u32), (x, y): BackendCoord, s: Swatch) -> Put<DB> {
    let (x1, xm) = (x + SWATCH_W - 8, x + (SWATCH_W - 8) / 2);
    match s {
        Swatch::Series { color, marker, band } => {
            if band {
                put(b, ps, &Rectangle::new([(x, y - 8), (x1, y + 8)], color.mix(0.25).filled()))?;
            }
            put(b, ps, &PathElement::new(vec![(x, y), (x1, y)], color.stroke_width(2)))?;
            match marker {
                Some(m) => draw_marker(b, ps, (xm, y), m, 6.0, color),
                None => Ok(()),
            }
        }
        Swatch::Reference { color, dash, vertical } => {
            let (pts, (d, g)) = if vertical {
                (vec![(xm, y - 11), (xm, y + 11)], (dash.0.min(8), dash.1.min(5)))
            } else {
                (vec![(x, y), (x1, y)], dash)
            };
            put(b, ps, &DashedPathElement::new(pts, d as i32, g as i32, color.stroke_width(2)))
        }
        Swatch::ErrorBar => {
            let st = CI_SWATCH.stroke_width(2);
            put(b, ps, &PathElement::new(vec![(xm, y - 10), (xm, y + 10)], st))?;
            put(b, ps, &PathElement::new(vec![(xm - 5, y - 10), (xm + 5, y - 10)], st))?;
            put(b, ps, &PathElement::new(vec![(xm - 5, y + 10), (xm + 5, y + 10)], st))
        }
        Swatch::Band => put(b, ps, &Rectangle::new([(x, y - 8), (x1, y + 8)], CI_SWATCH.mix(0.25).filled())),
        Swatch::Missing => draw_hatch(b, (x, y - 9), (x1 - x, 18), 8),
        Swatch::Fell => draw_marker(b, ps, (xm, y), Marker::Cross, 6.0, CI_SWATCH),
    }
}

fn draw_hatch<DB: DrawingBackend>(b: &mut DB, (x0, y0): BackendCoord, size: (i32, i32), step: i32) -> Put<DB> {
    let (x1, y1) = (x0 + size.0, y0 + size.1);
    b.draw_rect((x0, y0), (x1, y1), &MISSING_FILL.filled(), true)?;
    let mut k = x0 + y0 + step / 2;
    while k < x1 + y1 {
        // The line x + y = k inside the rectangle.
        let (xa, xb) = (x0.max(k - y1), x1.min(k - y0));
        if xb > xa {
            b.draw_line((xa, k - xa), (xb, k - xb), &MISSING_HATCH.stroke_width(1))?;
        }
        k += step.max(2);
    }
    b.draw_rect((x0, y0), (x1, y1), &MISSING_HATCH.stroke_width(1), false)
}
