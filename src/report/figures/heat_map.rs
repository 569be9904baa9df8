//! Heat map over a categorical grid: `z[row][col]` coloured by viridis
//! (plotters' `ViridisRGB`) with a colour bar, each cell annotated with its
//! value when the text fits, and hatched grey cells where there is no data
//! (explained by a legend entry below the plot).
//!
//! `x_values` label the columns and `y_values` the rows (row 0 at the bottom)
//! in [`crate::report::format`]'s tick notation (`1e−4`, `2.5e−4`, `0`,
//! `0.125`), every k-th when they would overlap. An all-equal `z` gets a
//! padded colour range.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::FigureError;
use super::canvas::{self, Canvas, Drawn, Figure, Hover, OrDraw, Rendered, text_width};
use super::legend::{self, Chart, Entry, Mark, Shape, Swatch};
use super::mesh::{self, Mesh};
use super::scale::Scale;
use super::style::*;
use super::text::{self, Fitted};
use crate::report::format;

/// A heat map: titles, the column and row values, and `z[row][col]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeatMap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Label of the colour bar.
    pub z_label: String,
    pub x_values: Vec<f64>,
    pub y_values: Vec<f64>,
    pub z: Vec<Vec<f64>>,
    /// A fixed colour range (e.g. 0..1 for a fraction); None: the range of the finite values.
    pub z_range: Option<(f64, f64)>,
    /// Per cell (`[row][col]`, like `z`): what a cell without a value shows
    /// instead of "n/a" (e.g. "fell 3/3"); "" keeps "n/a".
    pub cell_notes: Option<Vec<Vec<String>>>,
    /// Per cell (`[row][col]`, like `z`): the text a pointer over it shows in the SVG.
    pub hover: Option<Vec<Vec<String>>>,
    /// One line below the plot: what stands behind it ("" for none).
    pub footnote: String,
}

/// Writes `map` as `<stem>.svg` and `<stem>.png` (parent folders created).
pub fn heat_map(stem: &Path, map: &HeatMap) -> Result<Rendered, FigureError> {
    canvas::render(stem, map)
}

/// How a heat map is drawn into its area: alone, or as one panel of a
/// figure that shares one colour scale (see `tongue`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanelStyle {
    /// A fixed colour range; None: the range of the finite values.
    pub z_range: Option<(f64, f64)>,
    /// Its own colour bar on the right.
    pub colour_bar: bool,
    /// The note explaining hatched cells below the map.
    pub missing_note: bool,
}

impl PanelStyle {
    /// A heat map as a figure of its own.
    pub const ALONE: PanelStyle = PanelStyle { z_range: None, colour_bar: true, missing_note: true };
}

/// Above the plot, px.
pub const TOP: f64 = 14.0;
const BAR_W: f64 = 28.0;
/// Between the map and its colour bar, px.
const BAR_GAP: f64 = 36.0;
const MISSING_NOTE: &str =
    "hatched grey cells: no data (n/a: missing or non-finite value; fell k/n: k of its n jobs fell)";

/// Where things go.
struct Layout {
    x: Scale,
    y: Scale,
    z: Scale,
    x_desc: Fitted,
    y_desc: Fitted,
    z_desc: Fitted,
    left: f64,
    bottom: f64,
    note_h: f64,
    /// Width of the colour bar's block (bar, ticks, label); 0 without data.
    bar_block: f64,
    plot_w: f64,
    plot_h: f64,
    /// The colour range.
    z_lo: f64,
    z_hi: f64,
}

impl HeatMap {
    fn has_missing(&self) -> bool {
        self.z.iter().flatten().any(|v| !v.is_finite())
    }

    /// What the cell `[row][col]` without a value shows: its note, or "n/a".
    fn missing_text(&self, row: usize, col: usize) -> String {
        let note = self.cell_notes.as_ref().and_then(|n| n.get(row)).and_then(|r| r.get(col));
        note.filter(|n| !n.is_empty()).cloned().unwrap_or_else(|| "n/a".into())
    }

    fn finite(&self) -> Vec<f64> {
        self.z.iter().flatten().copied().filter(|v| v.is_finite()).collect()
    }

    /// The colour range: `fixed`, else that of the finite values (padded when all equal).
    fn z_range(&self, fixed: Option<(f64, f64)>) -> (f64, f64) {
        if let Some(r) = fixed {
            return r;
        }
        let finite = self.finite();
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (mut z_lo, mut z_hi) = if finite.is_empty() { (0.0, 1.0) } else { (lo, hi) };
        if z_hi - z_lo <= 1e-12 * z_lo.abs().max(z_hi.abs()) {
            let d = if z_lo.abs() > 0.0 { 0.1 * z_lo.abs() } else { 0.5 };
            (z_lo, z_hi) = (z_lo - d, z_hi + d);
        }
        (z_lo, z_hi)
    }

    fn layout(&self, (w, h): (f64, f64), panel: PanelStyle) -> Layout {
        let ticks = |l: &str| text_width(l, TICK_SIZE);
        let finite = self.finite();
        let (z_lo, z_hi) = self.z_range(panel.z_range);
        let x_desc = Fitted::new(&self.x_label, LABEL_SIZE, MIN_TEXT_SIZE, (w - 2.0 * MARGIN - 300.0).max(0.7 * w));
        let bottom = mesh::bottom_area(Some(&x_desc));
        let note_h = if panel.missing_note && self.has_missing() { 40.0 } else { 0.0 };
        let plot_h = h - TOP - MARGIN - note_h - bottom;
        let (z, z_desc, block) = colour_scale(&self.z_label, (z_lo, z_hi), plot_h);
        let bar_block = if finite.is_empty() || !panel.colour_bar { 0.0 } else { block };
        let y_labels = format::tick_labels(&self.y_values, None);
        let ny = self.y_values.len().max(1) as f64;
        let y = Scale::categories(&y_labels, thin(&y_labels, plot_h / ny, &|_| TICK_SIZE, 0.5 * TICK_SIZE));
        let y_desc = Fitted::new(&self.y_label, LABEL_SIZE, MIN_TEXT_SIZE, plot_h);
        let left = mesh::side_area(y.max_label_width(&ticks), Some(&y_desc));
        let right = if bar_block > 0.0 { BAR_GAP + bar_block + MARGIN } else { MARGIN + 10.0 };
        let plot_w = w - MARGIN - left - right;
        let x_labels = format::tick_labels(&self.x_values, None);
        let nx = self.x_values.len().max(1) as f64;
        let x = Scale::categories(&x_labels, thin(&x_labels, plot_w / nx, &ticks, 12.0));
        Layout { x, y, z, x_desc, y_desc, z_desc, left, bottom, note_h, bar_block, plot_w, plot_h, z_lo, z_hi }
    }

    /// The cells: colour and value, or hatch and "n/a"; then white separators.
    fn draw_cells<DB: DrawingBackend>(&self, c: &Canvas<DB>, chart: &mut Chart<'_, DB>, l: &Layout) -> Drawn {
        let (nx, ny) = (self.x_values.len(), self.y_values.len());
        let (cw, ch) = (l.plot_w / nx as f64, l.plot_h / ny as f64);
        let finite = self.finite();
        let labels: Vec<Vec<String>> = (self.z.iter().enumerate())
            .map(|(r, row)| {
                (row.iter().enumerate())
                    .map(|(k, &v)| if v.is_finite() { format::cell_label(v, &finite) } else { self.missing_text(r, k) })
                    .collect()
            })
            .collect();
        // Annotations: the largest size that fits every cell, none below 12 px.
        // (Measured at each size: the font's integer box at 1 px says little.)
        let widest = |size: f64| labels.iter().flatten().map(|s| text_width(s, size)).fold(0.0, f64::max);
        let size = (12..=20).rev().map(f64::from).find(|&s| s * 1.1 <= ch - 6.0 && widest(s) <= cw - 8.0);
        for (row, zrow) in self.z.iter().enumerate() {
            for (col, &v) in zrow.iter().enumerate() {
                let (x0, y0) = (col as f64, row as f64);
                if let Some(text) = self.hover.as_ref().and_then(|h| h.get(row)).and_then(|r| r.get(col)) {
                    let (a, b) = (chart.backend_coord(&(x0, y0 + 1.0)), chart.backend_coord(&(x0 + 1.0, y0)));
                    c.hover(Hover::Rect { x: a.0, y: a.1, w: b.0 - a.0, h: b.1 - a.1, text: text.clone() });
                }
                let text = if v.is_finite() {
                    let fill = viridis((v - l.z_lo) / (l.z_hi - l.z_lo));
                    chart
                        .draw_series(std::iter::once(Rectangle::new([(x0, y0), (x0 + 1.0, y0 + 1.0)], fill.filled())))
                        .or_draw()?;
                    if luminance(fill) > 0.45 { BLACK } else { WHITE }
                } else {
                    let (a, b) = (chart.backend_coord(&(x0, y0 + 1.0)), chart.backend_coord(&(x0 + 1.0, y0)));
                    let hatch =
                        Mark { at: (x0, y0 + 1.0), shape: Shape::Hatch { size: (b.0 - a.0, b.1 - a.1), step: 12 } };
                    chart.draw_series(std::iter::once(hatch)).or_draw()?;
                    MISSING_TEXT
                };
                if let Some(size) = size {
                    let style = c.text(size, text).pos(Pos::new(HPos::Center, VPos::Center));
                    let t = Text::new(labels[row][col].clone(), (x0 + 0.5, y0 + 0.5), style);
                    chart.draw_series(std::iter::once(t)).or_draw()?;
                }
            }
        }
        // Separators only between cells wide enough not to turn the map into stripes.
        let cols = (1..nx).filter(|_| cw >= 16.0).map(|i| vec![(i as f64, 0.0), (i as f64, ny as f64)]);
        let rows = (1..ny).filter(|_| ch >= 16.0).map(|j| vec![(0.0, j as f64), (nx as f64, j as f64)]);
        let lines = cols.chain(rows).map(|pts| PathElement::new(pts, WHITE.stroke_width(2)));
        chart.draw_series(lines).or_draw().map(|_| ())
    }

    /// Draws the map (and, as `panel` says, its colour bar and missing-data
    /// note) into `body`, an area of the canvas below any title.
    pub fn draw_in<DB: DrawingBackend>(&self, c: &Canvas<DB>, body: &Area<DB>, panel: PanelStyle) -> Drawn {
        let (w, h) = body.dim_in_pixel();
        let l = self.layout((f64::from(w), f64::from(h)), panel);
        let split = f64::from(w) - if l.bar_block > 0.0 { l.bar_block + MARGIN } else { 0.0 };
        let (main, bar) = body.split_horizontally(split.round() as i32);
        let mut chart = ChartBuilder::on(&main)
            .margin_top(TOP as i32)
            .margin_left(MARGIN as i32)
            .margin_bottom((MARGIN + l.note_h).round() as i32)
            .margin_right(if l.bar_block > 0.0 { BAR_GAP as i32 } else { (MARGIN + 10.0) as i32 })
            .x_label_area_size(l.bottom.round() as i32)
            .y_label_area_size(l.left.round() as i32)
            .build_cartesian_2d(l.x.coord(), l.y.coord())
            .or_draw()?;
        if self.x_values.is_empty() || self.y_values.is_empty() {
            mesh::no_data(c, &mut chart, &l.x, &l.y)?;
        } else {
            self.draw_cells(c, &mut chart, &l)?;
            let frame = Rectangle::new([(l.x.u0, l.y.u0), (l.x.u1, l.y.u1)], AXIS.stroke_width(1));
            chart.draw_series(std::iter::once(frame)).or_draw()?;
        }
        let m = Mesh {
            x: &l.x,
            y: &l.y,
            x_desc: Some(&l.x_desc),
            y_desc: Some(&l.y_desc),
            grid: false,
            x_labels: true,
            x_axis: true,
        };
        mesh::draw(c, &mut chart, &m)?;
        if l.note_h > 0.0 {
            let entries = [Entry { label: MISSING_NOTE.into(), swatch: Swatch::Missing }];
            let x = MARGIN + l.left + (l.plot_w - legend::width(&entries)) / 2.0;
            let below = body.margin((f64::from(h) - MARGIN - l.note_h).round() as i32, 0, 0, 0);
            legend::draw(c, &below, &entries, (x.round() as i32, 0))?;
        }
        if l.bar_block > 0.0 {
            draw_bar(c, &bar, (&l.z, &l.z_desc, l.bar_block), MARGIN + l.note_h + l.bottom)?;
        }
        Ok(())
    }
}

/// A drawing area of the canvas.
pub type Area<DB> = DrawingArea<DB, plotters::coord::Shift>;

/// The colour bar's axis over `range` for a bar `plot_h` px tall: its
/// scale, its fitted label, and the width of the bar's block (bar, ticks,
/// label).
pub fn colour_scale(label: &str, range: (f64, f64), plot_h: f64) -> (Scale, Fitted, f64) {
    let ticks = |l: &str| text_width(l, TICK_SIZE);
    let mut z = Scale::from_values(&[range.0, range.1], &[], false, 0.0);
    z.choose_ticks(plot_h, &|_| TICK_SIZE, 0.9 * TICK_SIZE, 9, &[]);
    let z_desc = Fitted::new(label, LABEL_SIZE, MIN_TEXT_SIZE, plot_h);
    let block = BAR_W + mesh::side_area(z.max_label_width(&ticks), Some(&z_desc));
    (z, z_desc, block)
}

/// The colour bar `(scale, label, block width)` of [`colour_scale`] in
/// `area`: 256 strips of the colour range, framed, with its own axis, its
/// bottom `margin_bottom` px above the area's.
pub fn draw_bar<DB: DrawingBackend>(
    c: &Canvas<DB>,
    area: &Area<DB>,
    (z, z_desc, block): (&Scale, &Fitted, f64),
    margin_bottom: f64,
) -> Drawn {
    let side = block - BAR_W;
    let bar_x = Scale::categories(&[String::new()], 1);
    let mut chart = ChartBuilder::on(area)
        .margin_top(TOP as i32)
        .margin_bottom(margin_bottom.round() as i32)
        .margin_right(MARGIN as i32)
        .right_y_label_area_size(side.round() as i32)
        .build_cartesian_2d(bar_x.coord(), z.coord())
        .or_draw()?;
    let strips = (0..256).map(|i| {
        let t = |k: f64| z.u0 + k / 256.0 * (z.u1 - z.u0);
        let (a, b) = (t(f64::from(i)), t(f64::from(i + 1)));
        Rectangle::new([(0.0, a), (1.0, b)], viridis((f64::from(i) + 0.5) / 256.0).filled())
    });
    chart.draw_series(strips).or_draw()?;
    let frame = Rectangle::new([(0.0, z.u0), (1.0, z.u1)], AXIS.stroke_width(1));
    chart.draw_series(std::iter::once(frame)).or_draw()?;
    let m = Mesh { x: &bar_x, y: z, x_desc: None, y_desc: Some(z_desc), grid: false, x_labels: false, x_axis: false };
    mesh::draw(c, &mut chart, &m)
}

/// Viridis at `t` in [0, 1] (non-finite: the low end).
fn viridis(t: f64) -> RGBColor {
    ViridisRGB::get_color(if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 })
}

/// Shows every k-th category label, with k the smallest that avoids overlaps.
fn thin(labels: &[String], spacing: f64, extent: &dyn Fn(&str) -> f64, gap: f64) -> usize {
    let widest = labels.iter().map(|l| extent(l)).fold(0.0, f64::max);
    (1..labels.len().max(1)).find(|&k| k as f64 * spacing >= widest + gap).unwrap_or(labels.len().max(1))
}

impl Figure for HeatMap {
    fn footnote(&self) -> &str {
        &self.footnote
    }

    fn validate(&self) -> Result<(), FigureError> {
        if self.z.len() != self.y_values.len() {
            return Err(FigureError::InvalidInput(format!(
                "heat map has {} rows of z but {} y values",
                self.z.len(),
                self.y_values.len()
            )));
        }
        if let Some((i, row)) = self.z.iter().enumerate().find(|(_, row)| row.len() != self.x_values.len()) {
            return Err(FigureError::InvalidInput(format!(
                "heat map row {i} has {} values but there are {} x values",
                row.len(),
                self.x_values.len()
            )));
        }
        let fits = |n: &Vec<Vec<String>>| n.len() == self.z.len() && n.iter().all(|r| r.len() == self.x_values.len());
        match (&self.cell_notes, &self.hover) {
            (Some(n), _) if !fits(n) => {
                Err(FigureError::InvalidInput("heat map cell notes do not have the shape of z".into()))
            }
            (_, Some(h)) if !fits(h) => {
                Err(FigureError::InvalidInput("heat map hover texts do not have the shape of z".into()))
            }
            _ => Ok(()),
        }
    }

    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> Drawn {
        let body = text::title(c, &self.title)?;
        self.draw_in(c, &body, PanelStyle { z_range: self.z_range, ..PanelStyle::ALONE })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::report::figures::canvas::testing::{colour, svg};

    fn hex(c: RGBColor) -> String {
        colour("fill", c)
    }

    #[test]
    fn hover_targets_name_each_cell_and_fell_cells_say_so() {
        let dir = tempfile::tempdir().unwrap();
        let texts =
            vec![vec!["a: 0.5".to_string(), "b: 0.75".into()], vec!["c <1>".into(), "d: no value, 3 fell".into()]];
        let map = HeatMap {
            x_values: vec![0.0, 1.0],
            y_values: vec![1e-4, 1e-3],
            z: vec![vec![0.5, 0.75], vec![0.2, f64::NAN]],
            hover: Some(texts),
            ..Default::default()
        };
        let r = canvas::render(&dir.path().join("m"), &map).unwrap();
        assert_eq!(r.hovers, 4);
        assert_eq!(r.svg, std::fs::read_to_string(dir.path().join("m.svg")).unwrap(), "the file holds the same bytes");
        let g = &r.svg[r.svg.find("<g class=\"gs-hover\"").expect("one hover group")..];
        assert!(g.ends_with("</g>\n</svg>\n") || g.ends_with("</g>\n</svg>"), "the group is drawn last");
        let rects: Vec<&str> = g.lines().filter(|l| l.starts_with("<rect")).collect();
        assert_eq!(rects.len(), 4);
        assert!(rects[2].contains("<title>c &lt;1&gt;</title>"), "{}", rects[2]);
        assert!(rects[3].contains("<title>d: no value, 3 fell</title>"));
        // Cells tile the map: the two of a row share their edge.
        let num = |l: &str, a: &str| -> i32 {
            l.split(&format!(" {a}=\"")).nth(1).unwrap().split('"').next().unwrap().parse().unwrap()
        };
        assert_eq!(num(rects[0], "x") + num(rects[0], "width"), num(rects[1], "x"));
        assert!(num(rects[0], "width") > 100 && num(rects[0], "height") > 100);
        let plain = canvas::render(&dir.path().join("p"), &HeatMap { hover: None, ..map.clone() }).unwrap();
        assert_eq!((plain.hovers, plain.svg.contains("gs-hover")), (0, false));
        let bad = HeatMap { hover: Some(vec![vec![]]), ..map };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn a_cell_without_a_value_says_why_and_a_fixed_range_colours_fractions() {
        let map = HeatMap {
            x_values: vec![0.0, 1.0, 2.0],
            y_values: vec![1e-4],
            z: vec![vec![0.5, 0.75, f64::NAN]],
            ..Default::default()
        };
        let plain = svg(&map);
        assert!(plain.contains(">\nn/a\n</text>") && !plain.contains("fell 3/3"));
        // The data's range: 0.5 is the low end, 0.75 the high end.
        assert!(plain.contains(&hex(viridis(0.0))) && plain.contains(&hex(viridis(1.0))));
        let notes = Some(vec![vec![String::new(), String::new(), "fell 3/3".into()]]);
        let noted = svg(&HeatMap { z_range: Some((0.0, 1.0)), cell_notes: notes, ..map.clone() });
        assert!(noted.contains(">\nfell 3/3\n</text>") && !noted.contains(">\nn/a\n</text>"));
        assert!(noted.contains(MISSING_NOTE));
        assert!(noted.contains(&hex(viridis(0.5))) && noted.contains(&hex(viridis(0.75))));
        assert!(!noted.contains(&hex(viridis(1.0))), "nothing reaches the top of 0..1");
        let bad = HeatMap { cell_notes: Some(vec![vec![]]), ..map };
        assert!(matches!(bad.validate(), Err(FigureError::InvalidInput(_))));
    }
}
