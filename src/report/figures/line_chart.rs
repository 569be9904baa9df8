//! Breakdown curves: one line with markers per series, 95 % CI error bars,
//! dashed reference lines, optional log axes, the legend right of the plot.
//!
//! Series differ in Okabe–Ito colour *and* marker shape. With several series
//! their points are offset sideways by a few pixels (at most ±8 px, purely
//! visual) so that overlapping error bars stay readable. On a log axis values
//! ≤ 0 sit in the axis' zero slot (see `scale`), marked by a break; points
//! there get markers and error bars but no line to the decades, and a lower CI
//! bound ≤ 0 is clamped to the axis end.

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::canvas::{self, Canvas, DrawError, Drawn, Figure, Hover, OrDraw, Rendered, text_width};
use super::legend::{self, Chart, Entry, Mark, Shape, Swatch};
use super::mesh::{self, Mesh};
use super::scale::Scale;
use super::style::*;
use super::text::{self, Fitted};
use super::{Axes, FigureError, Series, drawable_values};

/// A dashed reference line at a fixed value, explained in the legend.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RefLine {
    pub at: f64,
    pub label: String,
}

/// A line chart: axes, series, horizontal (`y = at`) and vertical (`x = at`) reference lines.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineChart {
    pub axes: Axes,
    pub series: Vec<Series>,
    pub h_lines: Vec<RefLine>,
    pub v_lines: Vec<RefLine>,
    /// One line below the plot: what stands behind it ("" for none).
    pub footnote: String,
}

/// Writes `chart` as `<stem>.svg` and `<stem>.png` (parent folders created).
pub fn line_chart(stem: &Path, chart: &LineChart) -> Result<Rendered, FigureError> {
    canvas::render(stem, chart)
}

/// The legend entry of the × drawn where every replicate of a point fell.
pub const FELL_LABEL: &str = "× every replicate fell";

/// Gap between the plot and the legend, px.
const LEGEND_GAP: f64 = 20.0;

/// Where things go: the scales, the label areas, the plot's size.
struct Layout {
    x: Scale,
    y: Scale,
    x_desc: Fitted,
    y_desc: Fitted,
    left: f64,
    bottom: f64,
    right: f64,
    plot_w: f64,
    plot_h: f64,
}

impl Layout {
    fn new(chart: &LineChart, (w, h): (f64, f64), legend_w: f64) -> Layout {
        let ticks = |l: &str| text_width(l, TICK_SIZE);
        let x_desc = Fitted::new(&chart.axes.x_label, LABEL_SIZE, MIN_TEXT_SIZE, w - 2.0 * MARGIN - 300.0);
        let bottom = mesh::bottom_area(Some(&x_desc));
        let plot_h = h - TOP - MARGIN - bottom;
        let (data_x, data_y, mut y_extra) = drawable_values(&chart.series);
        y_extra.extend(chart.h_lines.iter().map(|l| l.at));
        let mut y = Scale::from_values(&data_y, &y_extra, chart.axes.log_y, 0.05);
        y.choose_ticks(plot_h, &|_| TICK_SIZE, 0.9 * TICK_SIZE, 9, &[]);
        let y_desc = Fitted::new(&chart.axes.y_label, LABEL_SIZE, MIN_TEXT_SIZE, plot_h);
        let left = mesh::side_area(y.max_label_width(&ticks), Some(&y_desc));
        let x_extra: Vec<f64> = chart.v_lines.iter().map(|l| l.at).collect();
        let x_base = Scale::from_values(&data_x, &x_extra, chart.axes.log_x, 0.04);
        // The right edge leaves room for the legend and for the last tick label.
        let legend_room = if legend_w > 0.0 { legend_w + LEGEND_GAP } else { 0.0 };
        let mut right_pad = 24.0;
        loop {
            let plot_w = w - MARGIN - left - MARGIN - legend_room - right_pad;
            let mut x = x_base.clone();
            x.choose_ticks(plot_w, &ticks, 14.0, 11, &data_x);
            let px = |u: f64| (u - x.u0) / (x.u1 - x.u0) * plot_w;
            let over = x.ticks.iter().map(|(u, l)| px(*u) + ticks(l) / 2.0 - plot_w).fold(0.0, f64::max);
            if over + 4.0 <= right_pad || right_pad > 200.0 {
                let right = MARGIN + legend_room + right_pad;
                return Layout { x, y, x_desc, y_desc, left, bottom, right, plot_w, plot_h };
            }
            right_pad = over + 4.0;
        }
    }
}

/// Space above the plot, px.
const TOP: f64 = 14.0;

impl LineChart {
    fn references(&self) -> impl Iterator<Item = (usize, &RefLine, bool)> {
        let h = self.h_lines.iter().map(|l| (l, false));
        h.chain(self.v_lines.iter().map(|l| (l, true))).enumerate().map(|(k, (l, v))| (k, l, v))
    }

    /// Series, reference lines, then the CI note.
    fn legend_entries(&self) -> Vec<Entry> {
        let mut out: Vec<Entry> = (self.series.iter().enumerate())
            .filter(|(_, s)| !s.label.is_empty())
            .map(|(i, s)| Entry {
                label: s.label.clone(),
                swatch: Swatch::Series { color: series_color(i), marker: Some(series_marker(i)), band: false },
            })
            .collect();
        for (k, l, vertical) in self.references().filter(|(_, l, _)| !l.label.is_empty()) {
            let (color, dash) = REF_STYLES[k % REF_STYLES.len()];
            out.push(Entry { label: l.label.clone(), swatch: Swatch::Reference { color, dash, vertical } });
        }
        if self.series.iter().any(Series::has_ci) {
            out.push(Entry { label: "95% confidence interval".into(), swatch: Swatch::ErrorBar });
        }
        if self.series.iter().any(|s| s.fell_points().next().is_some()) {
            out.push(Entry { label: FELL_LABEL.into(), swatch: Swatch::Fell });
        }
        out
    }

    /// Horizontal offset of series `i` in px, so that error bars do not overlap.
    fn dodge(&self, l: &Layout) -> impl Fn(usize) -> f64 {
        let n = self.series.len();
        let px = |u: f64| (u - l.x.u0) / (l.x.u1 - l.x.u0) * l.plot_w;
        let mut xs: Vec<f64> = self.series.iter().flat_map(|s| s.x.iter().filter_map(|&v| l.x.u(v).map(px))).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup_by(|a, b| (*a - *b).abs() < 0.5);
        let min_sp = xs.windows(2).map(|p| p[1] - p[0]).fold(f64::INFINITY, f64::min);
        let step = if n > 1 && min_sp.is_finite() {
            (0.35 * min_sp / n as f64).min(16.0 / (n as f64 - 1.0)).min(5.0)
        } else {
            0.0
        };
        move |i| (i as f64 - (n as f64 - 1.0) / 2.0) * step
    }

    fn draw_references<DB: DrawingBackend>(&self, chart: &mut Chart<'_, DB>, l: &Layout) -> Drawn {
        let dashed = |pts: Vec<(f64, f64)>, c: RGBColor, w: u32, (d, g): (u32, u32)| {
            std::iter::once(DashedPathElement::new(pts, d as i32, g as i32, c.stroke_width(w)))
        };
        if let Some(b) = l.x.break_u {
            chart.draw_series(dashed(vec![(b, l.y.u0), (b, l.y.u1)], BREAK_LINE, 1, (4, 4))).or_draw()?;
        }
        if let Some(b) = l.y.break_u {
            chart.draw_series(dashed(vec![(l.x.u0, b), (l.x.u1, b)], BREAK_LINE, 1, (4, 4))).or_draw()?;
        }
        for (k, line, vertical) in self.references() {
            let (color, dash) = REF_STYLES[k % REF_STYLES.len()];
            let pts = match (vertical, l.x.u(line.at), l.y.u(line.at)) {
                (true, Some(u), _) => vec![(u, l.y.u0), (u, l.y.u1)],
                (false, _, Some(u)) => vec![(l.x.u0, u), (l.x.u1, u)],
                _ => continue,
            };
            chart.draw_series(dashed(pts, color, 2, dash)).or_draw()?;
        }
        Ok(())
    }

    /// Error bars, then lines, then markers; whether any point was drawn.
    fn draw_series<DB: DrawingBackend>(
        &self,
        c: &Canvas<DB>,
        chart: &mut Chart<'_, DB>,
        l: &Layout,
    ) -> Result<bool, DrawError> {
        let dodge = self.dodge(l);
        let du = |i: usize| dodge(i) * l.x.per_px(l.plot_w);
        let points: Vec<Vec<Point>> = self.series.iter().enumerate().map(|(i, s)| points(s, l, du(i))).collect();
        for (i, pts) in points.iter().enumerate() {
            let style = series_color(i).mix(0.85).stroke_width(2);
            let bars =
                pts.iter().filter_map(|p| p.ci.map(|(lo, hi)| ErrorBar::new_vertical(p.x, lo, p.y, hi, style, 10)));
            chart.draw_series(bars).or_draw()?;
        }
        for (i, pts) in points.iter().enumerate() {
            for run in pts.chunk_by(|a, b| a.run == b.run).filter(|r| r.len() > 1) {
                let line = run.iter().map(|p| (p.x, p.y)).collect();
                chart.draw_series(c.polyline(line, series_color(i).stroke_width(2))).or_draw()?;
            }
        }
        for (i, pts) in points.iter().enumerate() {
            let (m, color) = (series_marker(i), series_color(i));
            let shape = Shape::Marker { marker: m, r: 7.0, color };
            chart.draw_series(pts.iter().map(|p| Mark { at: (p.x, p.y), shape })).or_draw()?;
            for p in pts {
                hover_at(c, chart, (p.x, p.y), self.series[i].hover_text(p.i));
            }
        }
        // Points where every replicate fell: an × at the bottom of the plot.
        let bottom = l.y.u0 + 12.0 * l.y.per_px(l.plot_h);
        let mut fell = false;
        for (i, s) in self.series.iter().enumerate() {
            let shape = Shape::Marker { marker: Marker::Cross, r: 6.0, color: series_color(i) };
            let at: Vec<(f64, usize)> =
                s.fell_indices().filter_map(|k| l.x.u(s.x[k]).map(|u| (u + du(i), k))).collect();
            fell |= !at.is_empty();
            chart.draw_series(at.iter().map(|&(u, _)| Mark { at: (u, bottom), shape })).or_draw()?;
            for (u, k) in at {
                hover_at(c, chart, (u, bottom), s.hover_text(k));
            }
        }
        Ok(fell || points.iter().any(|p| !p.is_empty()))
    }

    /// "//" marks where a log axis breaks, on the axis lines.
    fn draw_breaks<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, l: &Layout) -> Drawn {
        let mark = |at: (f64, f64), vertical: bool| {
            let slant = |d: i32| if vertical { vec![(-7, d + 4), (7, d - 4)] } else { vec![(d - 4, 7), (d + 4, -7)] };
            let blank = if vertical { [(-3, -4), (3, 4)] } else { [(-4, -3), (4, 3)] };
            EmptyElement::at(at)
                + Rectangle::new(blank, WHITE.filled())
                + PathElement::new(slant(-4), AXIS.stroke_width(1))
                + PathElement::new(slant(4), AXIS.stroke_width(1))
        };
        let marks = [l.x.break_u.map(|b| mark((b, l.y.u0), false)), l.y.break_u.map(|b| mark((l.x.u0, b), true))];
        marks.iter().flatten().try_for_each(|m| chart.plotting_area().draw(m).or_draw())
    }
}

/// A hover target over the marker at `at` (scale units), in root pixels.
fn hover_at<DB: DrawingBackend>(c: &Canvas<DB>, chart: &Chart<'_, DB>, at: (f64, f64), text: String) {
    let (cx, cy) = chart.backend_coord(&at);
    c.hover(Hover::Circle { cx, cy, r: 9, text });
}

/// A drawable point in scale units, its CI, and its run: consecutive points of
/// one run are joined by a line.
struct Point {
    x: f64,
    y: f64,
    ci: Option<(f64, f64)>,
    run: usize,
    /// Its index in the series.
    i: usize,
}

/// The drawable points of `s`, shifted by `du` scale units. A gap (a point
/// that cannot be drawn) breaks the line; a point in a zero slot is a run of
/// its own, not joined to the decades.
fn points(s: &Series, l: &Layout, du: f64) -> Vec<Point> {
    let (mut out, mut run) = (Vec::new(), 0);
    for i in 0..s.x.len() {
        let (Some(x), Some(y)) = (l.x.u(s.x[i]), l.y.u(s.y[i])) else {
            run += 1;
            continue;
        };
        let bound = |b: &Option<Vec<f64>>| b.as_ref().and_then(|v| v.get(i)).and_then(|&v| l.y.u_bound(v));
        let ci = match (bound(&s.y_low), bound(&s.y_high)) {
            (None, None) => None,
            (lo, hi) => Some((lo.unwrap_or(y), hi.unwrap_or(y))),
        };
        let slot = l.x.in_slot(s.x[i]) || l.y.in_slot(s.y[i]);
        run += usize::from(slot);
        out.push(Point { x: x + du, y, ci, run, i });
        run += usize::from(slot);
    }
    out
}

impl Figure for LineChart {
    fn footnote(&self) -> &str {
        &self.footnote
    }

    fn validate(&self) -> Result<(), FigureError> {
        self.series.iter().try_for_each(Series::validate)
    }

    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> Drawn {
        let body = text::title(c, &self.axes.title)?;
        let entries = self.legend_entries();
        let (w, h) = body.dim_in_pixel();
        let legend_w = legend::width(&entries);
        let l = Layout::new(self, (f64::from(w), f64::from(h)), legend_w);
        let mut chart = ChartBuilder::on(&body)
            .margin_top(TOP as i32)
            .margin_left(MARGIN as i32)
            .margin_bottom(MARGIN as i32)
            .margin_right(l.right.round() as i32)
            .x_label_area_size(l.bottom.round() as i32)
            .y_label_area_size(l.left.round() as i32)
            .build_cartesian_2d(l.x.coord(), l.y.coord())
            .or_draw()?;
        let m = Mesh {
            x: &l.x,
            y: &l.y,
            x_desc: Some(&l.x_desc),
            y_desc: Some(&l.y_desc),
            grid: true,
            x_labels: true,
            x_axis: true,
        };
        mesh::draw(c, &mut chart, &m)?;
        self.draw_references(&mut chart, &l)?;
        if !self.draw_series(c, &mut chart, &l)? {
            mesh::no_data(c, &mut chart, &l.x, &l.y)?;
        }
        Self::draw_breaks(&mut chart, &l)?;
        let beside = body.margin(0, 0, (f64::from(w) - MARGIN - legend_w - LEGEND_GAP).round() as i32, 0);
        legend::draw(c, &beside, &entries, (LEGEND_GAP as i32, TOP as i32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_targets_sit_on_the_markers() {
        let dir = tempfile::tempdir().unwrap();
        let s = |label: &str, y: Vec<f64>| Series {
            label: label.into(),
            x: vec![0.0, 1.0, 2.0],
            hover: Some(y.iter().map(|v| format!("{label} & \"{v}\"")).collect()),
            y,
            all_fell: Some(vec![false, false, true]),
            ..Default::default()
        };
        let chart = LineChart {
            series: vec![s("a", vec![1.0, 0.5, f64::NAN]), Series { all_fell: None, ..s("b", vec![0.9, 0.4, 0.1]) }],
            ..Default::default()
        };
        let r = canvas::render(&dir.path().join("h"), &chart).unwrap();
        // a: two markers and one x; b: three markers (its last point has a value).
        assert_eq!(r.hovers, 6);
        let g = &r.svg[r.svg.find("<g class=\"gs-hover\"").unwrap()..];
        let circles: Vec<&str> = g.lines().filter(|l| l.starts_with("<circle")).collect();
        assert_eq!(circles.len(), 6);
        assert!(circles[0].contains("<title>a &amp; &quot;1&quot;</title>"), "{}", circles[0]);
        // Each target is centred on a marker the chart drew (its circle or polygon's centre).
        let num = |l: &str, a: &str| -> i32 {
            l.split(&format!(" {a}=\"")).nth(1).unwrap().split('"').next().unwrap().parse().unwrap()
        };
        let body = &r.svg[..r.svg.find("<g class=\"gs-hover\"").unwrap()];
        let (cx, cy) = (num(circles[0], "cx"), num(circles[0], "cy"));
        assert!(body.contains(&format!("<circle cx=\"{cx}\" cy=\"{cy}\" r=\"7\"")), "a's first marker at {cx},{cy}");
        assert!(circles.iter().all(|c| num(c, "r") == 9));
        let again = canvas::render(&dir.path().join("h2"), &chart).unwrap();
        assert_eq!(again.svg, r.svg, "drawn twice: the same bytes");
    }

    #[test]
    fn points_where_every_replicate_fell_get_an_x_and_a_legend_entry() {
        let dir = tempfile::tempdir().unwrap();
        let nan = f64::NAN;
        let s =
            Series { label: "α = 1e-4".into(), x: vec![0.0, 1.0, 2.0], y: vec![1.0, 0.7, nan], ..Default::default() };
        let draw = |s: Series, name: &str| {
            let chart = LineChart { series: vec![s], ..Default::default() };
            canvas::render(&dir.path().join(name), &chart).unwrap();
            std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap()
        };
        let cross = "stroke=\"#0072B2\" stroke-width=\"3\"";
        let plain = draw(s.clone(), "plain");
        assert!(!plain.contains(FELL_LABEL) && !plain.contains(cross));
        let fell = draw(Series { all_fell: Some(vec![false, false, true]), ..s.clone() }, "fell");
        assert!(fell.contains(FELL_LABEL));
        assert_eq!(fell.matches(cross).count(), 2, "one × of two strokes in the series' colour");
        let bad = Series { all_fell: Some(vec![true]), ..s };
        assert!(LineChart { series: vec![bad], ..Default::default() }.validate().is_err());
    }
}
