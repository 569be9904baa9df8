//! Which figures a report draws of its breakdown: per measure and per
//! combination of the axes other than the learning rate (at most
//! [`MAX_FIGURE_GROUPS`]), the breakdown curves (one series per learning
//! rate) and, with a learning-rate axis, the heat map of relative learning.

use super::breakdown::{Breakdown, Curves, GroupCurve, Status};
use super::data::{Labels, SweepAxes, cmp_keys, distinct, value_text};
use super::figures::{Axes, HeatMap, LearningCurves, LineChart, RefLine, Series, Tongue};
use super::format::number;
use super::measures::description;

/// Figures per measure at most (one per combination of the other axes).
pub const MAX_FIGURE_GROUPS: usize = 8;

/// A figure to draw.
pub enum Plot {
    Line(LineChart),
    Heat(HeatMap),
    Curves(LearningCurves),
    Tongue(Tongue),
    Indices(super::figures::Indices),
}

/// A figure and its file name (without extension).
pub struct Named {
    pub name: String,
    pub plot: Plot,
}

/// The last part of a dotted path, for labels.
pub fn short(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

/// The label of the noise axis, with its unit.
fn noise_label(noise: &str) -> String {
    match noise.split_once('/') {
        Some((path, of)) => format!("{path} / {of} (ratio)"),
        None => match noise {
            "noise.energy_multiplicative" => format!("{noise} (fraction of the cost)"),
            "noise.energy_additive" => format!("{noise} (cost units)"),
            _ => format!("{noise} (model units)"),
        },
    }
}

fn drop_at(g: &[f64], pos: Option<usize>) -> Vec<f64> {
    g.iter().enumerate().filter(|(j, _)| Some(*j) != pos).map(|(_, v)| *v).collect()
}

/// The breakdown figures; a measure with nothing to measure in any group gets none (and a note).
pub fn breakdown_figures(
    curves: &Curves,
    axes: &SweepAxes,
    rows: &[Breakdown],
    labels: &Labels,
    notes: &mut Vec<String>,
) -> Vec<Named> {
    let noise = axes.noise.as_deref().unwrap_or_default();
    let rate_pos = curves.group_names.iter().position(|g| *g == axes.rate);
    let other_names: Vec<&String> =
        curves.group_names.iter().enumerate().filter(|(j, _)| Some(*j) != rate_pos).map(|(_, n)| n).collect();
    let mut out = Vec::new();
    for (measure, list) in &curves.by_measure {
        let of_measure: Vec<&Breakdown> = rows.iter().filter(|b| b.measure == *measure).collect();
        if let Some(Status::NothingToMeasure(why)) = of_measure.first().map(|b| b.status)
            && of_measure.iter().all(|b| matches!(b.status, Status::NothingToMeasure(_)))
        {
            notes.push(format!("{measure}: nothing to measure in any group ({why}): no breakdown figures"));
            continue;
        }
        let others = distinct(list.iter().map(|(g, _)| drop_at(g, rate_pos)).collect());
        if others.len() > MAX_FIGURE_GROUPS {
            notes.push(format!(
                "{measure}: {} combinations of the other axes; figures for the first {MAX_FIGURE_GROUPS}",
                others.len()
            ));
        }
        for (fi, other) in others.iter().take(MAX_FIGURE_GROUPS).enumerate() {
            let suffix: Vec<String> = other_names
                .iter()
                .zip(other)
                .map(|(n, v)| format!("{} = {}", short(n), value_text(labels, n, *v)))
                .collect();
            let cells: Vec<&GroupCurve> =
                list.iter().filter(|(g, _)| cmp_keys(&drop_at(g, rate_pos), other).is_eq()).collect();
            let set = FigureSet {
                measure,
                noise,
                levels: &curves.levels,
                rate_pos,
                suffix: &suffix.join(", "),
                cells: &cells,
            };
            out.push(Named { name: format!("breakdown_{measure}_{fi}"), plot: Plot::Line(set.line_chart()) });
            if rate_pos.is_some() {
                out.push(Named { name: format!("heatmap_{measure}_{fi}"), plot: Plot::Heat(set.heat_map()) });
            }
        }
    }
    out
}

/// The figures of one measure at one combination of the other axes.
struct FigureSet<'a> {
    measure: &'a str,
    noise: &'a str,
    levels: &'a [f64],
    /// Where the learning rate is in a group key.
    rate_pos: Option<usize>,
    /// The other axes' values, for titles.
    suffix: &'a str,
    /// Each learning rate's group key and points.
    cells: &'a [&'a GroupCurve],
}

impl FigureSet<'_> {
    fn rate(&self, g: &[f64]) -> f64 {
        self.rate_pos.map_or(f64::NAN, |p| g[p])
    }

    fn line_chart(&self) -> LineChart {
        let series = (self.cells.iter())
            .map(|(g, points)| Series {
                label: if self.rate_pos.is_some() {
                    format!("α = {}", number(self.rate(g)))
                } else {
                    "learning".into()
                },
                x: self.levels.to_vec(),
                y: points.iter().map(|p| p.mean).collect(),
                y_low: Some(points.iter().map(|p| p.low()).collect()),
                y_high: Some(points.iter().map(|p| p.high()).collect()),
            })
            .collect();
        let suffix = if self.suffix.is_empty() { String::new() } else { format!("\n{}", self.suffix) };
        let axes = Axes {
            title: format!("Learning vs unresolved noise ({}){suffix}", description(self.measure)),
            x_label: noise_label(self.noise),
            y_label: "learning / noise-free learning".into(),
            log_x: true,
            log_y: false,
        };
        let h_lines = vec![RefLine { at: 0.5, label: "half of noise-free learning".into() }];
        let v_lines = if self.noise.contains('/') {
            vec![RefLine { at: 1.0, label: "noise = exploration".into() }]
        } else {
            Vec::new()
        };
        LineChart { axes, series, h_lines, v_lines }
    }

    fn heat_map(&self) -> HeatMap {
        let suffix = if self.suffix.is_empty() { String::new() } else { format!(", {}", self.suffix) };
        HeatMap {
            title: format!("Relative learning ({}){suffix}", self.measure),
            x_label: noise_label(self.noise),
            y_label: "learning rate α".into(),
            z_label: "learning / noise-free learning".into(),
            x_values: self.levels.to_vec(),
            y_values: self.cells.iter().map(|(g, _)| self.rate(g)).collect(),
            z: self.cells.iter().map(|(_, points)| points.iter().map(|p| p.mean).collect()).collect(),
        }
    }
}
