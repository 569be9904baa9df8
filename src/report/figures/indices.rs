//! Sensitivity indices with their ranges: one row per parameter (the
//! design's first parameter on top), a marker per index at its value and a
//! horizontal bar over its 95 % range, the indices of a parameter offset
//! within its row; a dashed line at 0; the legend right of the plot.

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::FigureError;
use super::canvas::{self, Canvas, Drawn, Figure, Hover, OrDraw, Rendered, text_width};
use super::legend::{self, Entry, Mark, Shape, Swatch};
use super::mesh::{self, Mesh};
use super::scale::Scale;
use super::style::*;
use super::text::{self, Fitted};
use crate::report::format;

/// Indices of some parameters: per series (`S1`, `ST`, ...), one
/// `(value, half-width)` per parameter (a half-width that is not finite
/// draws no bar).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Indices {
    pub title: String,
    pub x_label: String,
    pub parameters: Vec<String>,
    pub series: Vec<(String, Vec<(f64, f64)>)>,
    /// A dashed line at 0.
    pub zero_line: bool,
    /// One line below the plot: what stands behind it ("" for none).
    pub footnote: String,
}

/// Writes `chart` as `<stem>.svg` and `<stem>.png` (parent folders created).
pub fn indices(stem: &Path, chart: &Indices) -> Result<Rendered, FigureError> {
    canvas::render(stem, chart)
}

/// Gap between the plot and the legend, px.
const LEGEND_GAP: f64 = 20.0;

impl Indices {
    /// The row of parameter `j` (the first on top) and the offset of series
    /// `s` within it, in scale units.
    fn y(&self, j: usize, s: usize) -> f64 {
        let n = self.series.len().max(1) as f64;
        let row = (self.parameters.len() - 1 - j) as f64 + 0.5;
        row + 0.5 * (0.5 - (s as f64 + 0.5) / n)
    }

    fn entries(&self) -> Vec<Entry> {
        let mut out: Vec<Entry> = (self.series.iter().enumerate())
            .map(|(i, (label, _))| Entry {
                label: label.clone(),
                swatch: Swatch::Series { color: series_color(i), marker: Some(series_marker(i)), band: false },
            })
            .collect();
        out.push(Entry { label: "95% range".into(), swatch: Swatch::ErrorBar });
        out
    }
}

impl Figure for Indices {
    fn footnote(&self) -> &str {
        &self.footnote
    }

    fn validate(&self) -> Result<(), FigureError> {
        match self.series.iter().find(|(_, v)| v.len() != self.parameters.len()) {
            Some((label, v)) => Err(FigureError::InvalidInput(format!(
                "series {label:?}: {} values for {} parameters",
                v.len(),
                self.parameters.len()
            ))),
            None if self.parameters.is_empty() => Err(FigureError::InvalidInput("no parameters".into())),
            None => Ok(()),
        }
    }

    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> Drawn {
        let body = text::title(c, &self.title)?;
        let entries = self.entries();
        let w = f64::from(body.dim_in_pixel().0);
        let legend_w = legend::width(&entries);
        let values: Vec<f64> = self.series.iter().flat_map(|(_, v)| v.iter().map(|p| p.0)).collect();
        let bounds: Vec<f64> = (self.series.iter())
            .flat_map(|(_, v)| v.iter().flat_map(|(x, c)| [x - c, x + c]))
            .chain(self.zero_line.then_some(0.0))
            .collect();
        let ticks = |l: &str| text_width(l, TICK_SIZE);
        let mut y = Scale::categories(&self.parameters.iter().rev().cloned().collect::<Vec<_>>(), 1);
        y.ticks.iter_mut().for_each(|t| t.1 = text::ellipsize(&t.1, TICK_SIZE, 0.38 * w));
        let left = mesh::side_area(y.max_label_width(&ticks), None);
        let x_desc = Fitted::new(&self.x_label, LABEL_SIZE, MIN_TEXT_SIZE, w - left - legend_w - 3.0 * MARGIN);
        let bottom = mesh::bottom_area(Some(&x_desc));
        let right = MARGIN + legend_w + LEGEND_GAP + 16.0;
        let plot_w = w - MARGIN - left - right;
        let mut x = Scale::from_values(&values, &bounds, false, 0.05);
        x.choose_ticks(plot_w, &ticks, 14.0, 9, &[]);
        let mut chart = ChartBuilder::on(&body)
            .margin_top(14)
            .margin_left(MARGIN as i32)
            .margin_bottom(MARGIN as i32)
            .margin_right(right.round() as i32)
            .x_label_area_size(bottom.round() as i32)
            .y_label_area_size(left.round() as i32)
            .build_cartesian_2d(x.coord(), y.coord())
            .or_draw()?;
        let m = Mesh { x: &x, y: &y, x_desc: Some(&x_desc), y_desc: None, grid: true, x_labels: true, x_axis: true };
        mesh::draw(c, &mut chart, &m)?;
        if self.zero_line && x.u0 < 0.0 && x.u1 > 0.0 {
            let line = DashedPathElement::new(vec![(0.0, y.u0), (0.0, y.u1)], 6, 5, ZERO_LINE.stroke_width(1));
            chart.draw_series(std::iter::once(line)).or_draw()?;
        }
        for (s, (_, v)) in self.series.iter().enumerate() {
            let style = series_color(s).mix(0.85).stroke_width(2);
            let bars = (v.iter().enumerate())
                .filter(|(_, (x, c))| x.is_finite() && c.is_finite() && *c > 0.0)
                .map(|(j, (x, c))| ErrorBar::new_horizontal(self.y(j, s), x - c, *x, x + c, style, 10));
            chart.draw_series(bars).or_draw()?;
            let shape = Shape::Marker { marker: series_marker(s), r: 7.0, color: series_color(s) };
            let marks = (v.iter().enumerate())
                .filter(|(_, (x, _))| x.is_finite())
                .map(|(j, (x, _))| Mark { at: (*x, self.y(j, s)), shape });
            chart.draw_series(marks).or_draw()?;
            for (j, (x, h)) in v.iter().enumerate().filter(|(_, (x, _))| x.is_finite()) {
                let (cx, cy) = chart.backend_coord(&(*x, self.y(j, s)));
                let range = if h.is_finite() { format!(" ± {}", format::number(*h)) } else { String::new() };
                let text = format!("{}: {} = {}{range}", self.parameters[j], self.series[s].0, format::number(*x));
                c.hover(Hover::Circle { cx, cy, r: 9, text });
            }
        }
        if values.iter().all(|v| !v.is_finite()) {
            mesh::no_data(c, &mut chart, &x, &y)?;
        }
        let beside = body.margin(0, 0, (w - MARGIN - legend_w - LEGEND_GAP).round() as i32, 0);
        legend::draw(c, &beside, &entries, (LEGEND_GAP as i32, 14))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> Indices {
        Indices {
            title: "Sobol' indices of sla".into(),
            x_label: "index".into(),
            parameters: vec!["learner.learning_rate".into(), "noise.motor_unresolved".into()],
            series: vec![
                ("S1".into(), vec![(0.6, 0.05), (0.1, 0.04)]),
                ("ST".into(), vec![(0.8, 0.06), (-0.01, f64::NAN)]),
            ],
            zero_line: true,
            ..Default::default()
        }
    }

    #[test]
    fn draws_the_same_bytes_twice_and_refuses_mismatched_series() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        let r = indices(&a, &chart()).unwrap();
        indices(&b, &chart()).unwrap();
        // A hover target on every marker, naming parameter, series, value and range (if it has one).
        assert_eq!((r.hovers, r.svg.matches("<title>").count()), (4, 4));
        assert!(r.svg.contains("<title>learner.learning_rate: S1 = 0.6 ± 0.05</title>"));
        assert!(r.svg.contains("<title>noise.motor_unresolved: ST = -0.01</title>"), "no range where it is not finite");
        for (x, y) in canvas::files(&a).iter().zip(canvas::files(&b).iter()) {
            assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
        }
        let svg = std::fs::read_to_string(&canvas::files(&a)[0]).unwrap();
        assert!(svg.contains("learner.learning_rate") && svg.contains("95% range"), "labels and legend drawn");
        let mut bad = chart();
        bad.series[1].1.pop();
        assert_eq!(
            indices(&dir.path().join("c"), &bad).unwrap_err().to_string(),
            "invalid figure input: series \"ST\": 1 values for 2 parameters"
        );
        assert!(!canvas::files(&dir.path().join("c"))[0].exists(), "nothing written for bad input");
    }
}
