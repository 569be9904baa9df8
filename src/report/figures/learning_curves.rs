//! Learning curves: two stacked panels sharing the stride axis, the
//! protocol's phases as alternating grey bands behind the curves, their names
//! in a strip above the upper panel, one legend above them.
//!
//! Series with the same label get the same colour in both panels and one
//! legend entry. `y_low`/`y_high`, if given, are drawn as a translucent band.
//! Each panel has a line at y = 0 (its range always includes 0); the x axis
//! is linear and tight to the data and the phases. Dense (stride-by-stride)
//! series are drawn thin and slightly translucent so overlaps stay visible.
//! The phase names are placed by `phases`.

use std::path::Path;

use plotters::prelude::*;

use super::canvas::{self, Canvas, Drawn, Figure, OrDraw, Rendered, text_width};
use super::legend::{self, Chart, Entry, Swatch};
use super::mesh::{self, Mesh};
use super::phases::{self, PhaseLabel};
use super::scale::Scale;
use super::style::*;
use super::text::{self, Fitted};
use super::{FigureError, Series, drawable_values};

/// A protocol phase: its span on the x axis and its name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Phase {
    pub start: f64,
    pub end: f64,
    pub label: String,
}

/// One panel: its y label and its series.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Panel {
    pub y_label: String,
    pub series: Vec<Series>,
}

/// Two panels over one x axis, with the protocol's phases.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LearningCurves {
    pub title: String,
    pub x_label: String,
    pub top: Panel,
    pub bottom: Panel,
    pub phases: Vec<Phase>,
    /// How the curves are coloured, in legend order.
    pub palette: Palette,
    /// Spans `(first, last)` where a phase edge lies at different strides
    /// for different curves: drawn as a narrow darker band over the edge.
    pub boundary_spread: Vec<(f64, f64)>,
    /// One line below the plot: what stands behind it ("" for none).
    pub footnote: String,
}

/// How the curves of a figure are coloured, in legend order.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Palette {
    /// Okabe–Ito's colours (at most [`Palette::CATEGORICAL_MAX`] tell apart).
    #[default]
    Categorical,
    /// Viridis from 0 to 0.85 in legend order: for more curves than that,
    /// ordered by their values.
    Ordered,
}

impl Palette {
    /// Curves that the categorical palette tells apart.
    pub const CATEGORICAL_MAX: usize = 7;
}

/// Writes `curves` as `<stem>.svg` and `<stem>.png` (parent folders created).
pub fn learning_curves(stem: &Path, curves: &LearningCurves) -> Result<Rendered, FigureError> {
    canvas::render(stem, curves)
}

/// Between the two panels, px (the upper one's tick marks included).
const PANEL_GAP: f64 = 18.0;

/// Where things go.
struct Layout {
    x: Scale,
    y: [Scale; 2],
    x_desc: Fitted,
    y_desc: [Fitted; 2],
    left: f64,
    right: f64,
    bottom: f64,
    plot_w: f64,
    panel_h: f64,
    /// Above the upper plot: the legend's rows, the phase names.
    legend_h: f64,
    strip_h: f64,
    names: Vec<PhaseLabel>,
}

impl LearningCurves {
    fn panels(&self) -> [&Panel; 2] {
        [&self.top, &self.bottom]
    }

    /// Series labels in order of first appearance (upper panel first): their colours.
    fn labels(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for s in self.top.series.iter().chain(&self.bottom.series) {
            if !out.contains(&s.label.as_str()) {
                out.push(&s.label);
            }
        }
        out
    }

    /// The colour of the `i`-th of `n` labels.
    fn color(&self, i: usize, n: usize) -> RGBColor {
        match self.palette {
            Palette::Categorical => series_color(i),
            Palette::Ordered => ViridisRGB::get_color(0.85 * i as f64 / (n.max(2) - 1) as f64),
        }
    }

    fn color_of(&self, s: &Series) -> RGBColor {
        let labels = self.labels();
        self.color(labels.iter().position(|l| *l == s.label).unwrap_or(0), labels.len())
    }

    fn legend_entries(&self) -> Vec<Entry> {
        let all = || self.top.series.iter().chain(&self.bottom.series);
        let n = self.labels().len();
        let mut out: Vec<Entry> = (self.labels().into_iter().enumerate())
            .filter(|(_, l)| !l.is_empty())
            .map(|(i, l)| {
                let band = all().any(|s| s.label == l && s.has_ci());
                Entry { label: l.to_string(), swatch: Swatch::Series { color: self.color(i, n), marker: None, band } }
            })
            .collect();
        if all().any(Series::has_ci) {
            out.push(Entry { label: "95% confidence interval".into(), swatch: Swatch::Band });
        }
        out
    }

    fn layout(&self, (w, h): (f64, f64), entries: &[Entry]) -> Layout {
        let ticks = |l: &str| text_width(l, TICK_SIZE);
        let x_desc = Fitted::new(&self.x_label, LABEL_SIZE, MIN_TEXT_SIZE, w - 2.0 * MARGIN - 300.0);
        let bottom = mesh::bottom_area(Some(&x_desc));
        let values = self.panels().map(|p| drawable_values(&p.series));
        let xs: Vec<f64> = values.iter().flat_map(|v| v.0.iter().copied()).collect();
        let phase_x: Vec<f64> = self.phases.iter().flat_map(|p| [p.start, p.end]).collect();
        let x_base = Scale::from_values(&xs, &phase_x, false, 0.0);
        // The phase strip needs the plot's width; the panels' height needs the strip's.
        let legend_h = legend::rows_height(entries, w - 2.0 * MARGIN);
        let guess_w = w - 2.0 * MARGIN - 2.0 * LABEL_SIZE - 80.0;
        let rows = phases::place_names(&self.phases, &x_base, guess_w).iter().map(|p| p.row + 1).max().unwrap_or(0);
        let strip_h = if rows > 0 { rows as f64 * phases::ROW_H + 6.0 } else { 0.0 };
        let panel_h = ((h - legend_h - strip_h - 8.0 - PANEL_GAP - bottom - MARGIN) / 2.0).max(40.0);
        let y = values.map(|(_, v, mut extra)| {
            extra.push(0.0);
            let mut s = Scale::from_values(&v, &extra, false, 0.06);
            s.choose_ticks(panel_h, &|_| TICK_SIZE, 0.9 * TICK_SIZE, 7, &[]);
            s
        });
        let y_desc = self.panels().map(|p| Fitted::new(&p.y_label, LABEL_SIZE, MIN_TEXT_SIZE, panel_h));
        let left = (0..2).map(|i| mesh::side_area(y[i].max_label_width(&ticks), Some(&y_desc[i]))).fold(0.0, f64::max);
        let mut right_pad = 10.0;
        loop {
            let plot_w = w - MARGIN - left - MARGIN - right_pad;
            let mut x = x_base.clone();
            x.choose_ticks(plot_w, &ticks, 16.0, 11, &[]);
            let px = |u: f64| (u - x.u0) / (x.u1 - x.u0) * plot_w;
            let over = x.ticks.iter().map(|(u, l)| px(*u) + ticks(l) / 2.0 - plot_w).fold(0.0, f64::max);
            if over + 2.0 <= right_pad || right_pad > 200.0 {
                let names = phases::place_names(&self.phases, &x, plot_w);
                let right = MARGIN + right_pad;
                return Layout { x, y, x_desc, y_desc, left, right, bottom, plot_w, panel_h, legend_h, strip_h, names };
            }
            right_pad = over + 2.0;
        }
    }

    /// Phase bands, behind everything.
    fn draw_bands<DB: DrawingBackend>(&self, chart: &mut Chart<'_, DB>, x: &Scale, y: &Scale) -> Drawn {
        let bands = self.phases.iter().enumerate().filter(|(_, p)| p.end > p.start).map(|(k, p)| {
            let (a, b) = (p.start.max(x.u0), p.end.min(x.u1));
            Rectangle::new([(a, y.u0), (b, y.u1)], PHASE_FILLS[k % 2].filled())
        });
        chart.draw_series(bands).or_draw()?;
        let spread =
            self.boundary_spread.iter().filter(|(a, b)| b > a).map(|&(a, b)| {
                Rectangle::new([(a.max(x.u0), y.u0), (b.min(x.u1), y.u1)], PHASE_EDGE.mix(0.45).filled())
            });
        chart.draw_series(spread).or_draw().map(|_| ())
    }

    /// Phase boundaries, the zero line, CI bands and the curves of one panel.
    fn draw_panel<DB: DrawingBackend>(
        &self,
        c: &Canvas<DB>,
        chart: &mut Chart<'_, DB>,
        series: &[Series],
        x: &Scale,
        y: &Scale,
        plot_w: f64,
    ) -> Drawn {
        let inside = |v: f64| v.is_finite() && v > x.u0 + x.per_px(plot_w) && v < x.u1 - x.per_px(plot_w);
        let edges = self.phases.iter().flat_map(|p| [p.start, p.end]).filter(|v| inside(*v));
        chart
            .draw_series(edges.map(|v| PathElement::new(vec![(v, y.u0), (v, y.u1)], PHASE_EDGE.stroke_width(1))))
            .or_draw()?;
        let zero = PathElement::new(vec![(x.u0, 0.0), (x.u1, 0.0)], ZERO_LINE.stroke_width(1));
        chart.draw_series(std::iter::once(zero)).or_draw()?;
        for s in series.iter().filter(|s| s.has_ci()) {
            let color = self.color_of(s).mix(0.22);
            let polygons = ci_runs(s)
                .into_iter()
                .map(|(up, low)| Polygon::new([up, low.into_iter().rev().collect()].concat(), color.filled()));
            chart.draw_series(polygons).or_draw()?;
        }
        let mut any = false;
        for s in series {
            let color = self.color_of(s);
            for run in runs(s) {
                any = true;
                if run.len() == 1 {
                    chart.draw_series(std::iter::once(Circle::new(run[0], 2, color.filled()))).or_draw()?;
                } else if run.len() as f64 > 0.5 * plot_w {
                    chart
                        .draw_series(std::iter::once(PathElement::new(run, color.mix(0.8).stroke_width(1))))
                        .or_draw()?;
                } else {
                    chart.draw_series(c.polyline(run, color.stroke_width(2))).or_draw()?;
                }
            }
        }
        if !any {
            mesh::no_data(c, chart, x, y)?;
        }
        Ok(())
    }
}

/// Runs of drawable points; a point that cannot be drawn breaks the line.
fn runs(s: &Series) -> Vec<Vec<(f64, f64)>> {
    let pts = s.x.iter().zip(&s.y).map(|(&x, &y)| (x.is_finite() && y.is_finite()).then_some((x, y)));
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in pts {
        match p {
            Some(p) => out.last_mut().expect("one run at least").push(p),
            None if out.last().is_some_and(|r| !r.is_empty()) => out.push(Vec::new()),
            None => {}
        }
    }
    out.into_iter().filter(|r| !r.is_empty()).collect()
}

/// Runs of points with both CI bounds finite: (upper edge, lower edge) of each band.
type Band = (Vec<(f64, f64)>, Vec<(f64, f64)>);
fn ci_runs(s: &Series) -> Vec<Band> {
    let bound = |b: &Option<Vec<f64>>, i: usize| b.as_ref().and_then(|v| v.get(i)).copied().filter(|v| v.is_finite());
    let mut out: Vec<Band> = vec![(Vec::new(), Vec::new())];
    for (i, &x) in s.x.iter().enumerate() {
        match (x.is_finite(), bound(&s.y_low, i), bound(&s.y_high, i)) {
            (true, Some(lo), Some(hi)) => {
                let last = out.last_mut().expect("one band at least");
                last.0.push((x, hi));
                last.1.push((x, lo));
            }
            _ if out.last().is_some_and(|b| !b.0.is_empty()) => out.push((Vec::new(), Vec::new())),
            _ => {}
        }
    }
    out.into_iter().filter(|b| b.0.len() >= 2).collect()
}

impl Figure for LearningCurves {
    fn footnote(&self) -> &str {
        &self.footnote
    }

    fn validate(&self) -> Result<(), FigureError> {
        self.top.series.iter().chain(&self.bottom.series).try_for_each(Series::validate)
    }

    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> Drawn {
        let body = text::title(c, &self.title)?;
        let entries = self.legend_entries();
        let (w, h) = body.dim_in_pixel();
        let l = self.layout((f64::from(w), f64::from(h)), &entries);
        let head = l.legend_h + l.strip_h + 8.0;
        let top_h = head + l.panel_h + PANEL_GAP;
        let (upper, lower) = body.split_vertically(top_h.round() as i32);
        let tick_area = 2.0 * TICK_LEN;
        for (i, area) in [&upper, &lower].into_iter().enumerate() {
            let (top, bottom) = if i == 0 { (head, tick_area) } else { (0.0, l.bottom) };
            let mut chart = ChartBuilder::on(area)
                .margin_top(top.round() as i32)
                .margin_bottom(if i == 0 { (PANEL_GAP - tick_area) as i32 } else { MARGIN as i32 })
                .margin_left(MARGIN as i32)
                .margin_right(l.right.round() as i32)
                .x_label_area_size(bottom.round() as i32)
                .y_label_area_size(l.left.round() as i32)
                .build_cartesian_2d(l.x.coord(), l.y[i].coord())
                .or_draw()?;
            self.draw_bands(&mut chart, &l.x, &l.y[i])?;
            let x_desc = (i == 1).then_some(&l.x_desc);
            let m = Mesh {
                x: &l.x,
                y: &l.y[i],
                x_desc,
                y_desc: Some(&l.y_desc[i]),
                grid: true,
                x_labels: i == 1,
                x_axis: true,
            };
            mesh::draw(c, &mut chart, &m)?;
            self.draw_panel(c, &mut chart, &self.panels()[i].series, &l.x, &l.y[i], l.plot_w)?;
        }
        legend::draw_rows(c, &upper, &entries)?;
        phases::draw_names(c, &upper, &l.names, (MARGIN + l.left, head))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::report::figures::canvas::testing::{colour, svg};

    fn stroke(c: RGBColor) -> String {
        colour("stroke", c)
    }

    #[test]
    fn many_curves_are_coloured_in_order_and_edge_spreads_are_drawn() {
        let series = |n: usize| -> Vec<Series> {
            (0..n)
                .map(|k| Series {
                    label: format!("α = {k}"),
                    x: (0..50).map(f64::from).collect(),
                    y: (0..50).map(|s| f64::from(s) * k as f64).collect(),
                    ..Default::default()
                })
                .collect()
        };
        let phases = vec![
            Phase { start: 0.0, end: 20.0, label: "a".into() },
            Phase { start: 20.0, end: 49.0, label: "b".into() },
        ];
        let few = LearningCurves {
            top: Panel { series: series(3), ..Default::default() },
            phases: phases.clone(),
            ..Default::default()
        };
        let s = svg(&few);
        assert!((0..3).all(|i| s.contains(&stroke(series_color(i)))));
        let many = LearningCurves {
            top: Panel { series: series(9), ..Default::default() },
            palette: Palette::Ordered,
            ..few.clone()
        };
        let s = svg(&many);
        assert!(s.contains(&stroke(ViridisRGB::get_color(0.0))) && s.contains(&stroke(ViridisRGB::get_color(0.85))));
        assert!(!s.contains(&stroke(series_color(1))), "no categorical colour among ordered curves");
        let edge = format!("opacity=\"0.45\" fill=\"#{:02X}{:02X}{:02X}\"", PHASE_EDGE.0, PHASE_EDGE.1, PHASE_EDGE.2);
        assert!(!svg(&few).contains(&edge));
        let spread = svg(&LearningCurves { boundary_spread: vec![(17.0, 21.0)], ..few });
        assert_eq!(spread.matches(&edge).count(), 2, "one band in each panel");
    }
}
