//! Which figures a report draws of its breakdown: per measure and per
//! combination of the axes other than the learning rate (every one up to
//! [`MAX_PANELS`], the rest listed by their values: never dropped without a
//! word), the breakdown curves (one series per learning rate) and, with a
//! learning-rate axis, the heat map of relative learning. Each figure's file
//! name says its panel's values ([`super::names`]).

use super::breakdown::{Breakdown, Counts, Curves, GroupCurve, Status};
use super::data::{Data, SweepAxes, cmp_keys, distinct, value_text};
use super::figures::{Axes, HeatMap, LearningCurves, LineChart, RefLine, Series, Tongue};
use super::format::number;
use super::measures::description;
use super::names::{Value, stems};

/// Panels per measure and kind at most (one per combination of the other
/// axes); the rest are listed in `report.md`.
pub const MAX_PANELS: usize = 100;

/// A figure to draw.
pub enum Plot {
    Line(LineChart),
    Heat(HeatMap),
    Curves(LearningCurves),
    Tongue(Tongue),
    Indices(super::figures::Indices),
}

impl Plot {
    /// The figure's title.
    pub fn title(&self) -> &str {
        match self {
            Plot::Line(c) => &c.axes.title,
            Plot::Heat(h) => &h.title,
            Plot::Curves(c) => &c.title,
            Plot::Tongue(t) => &t.title,
            Plot::Indices(i) => &i.title,
        }
    }
}

/// A figure, its file name (without extension) and what the index says of it.
pub struct Named {
    pub name: String,
    pub plot: Plot,
    /// The index's group ("Breakdown", "Learning curves", "Convergence", …).
    pub group: &'static str,
    /// What is plotted, in one line (the title's lines joined).
    pub caption: String,
    /// How many jobs stand behind a point or a curve.
    pub counts: String,
}

impl Named {
    /// A figure whose caption is its title.
    pub fn new(name: String, group: &'static str, plot: Plot, counts: String) -> Named {
        let caption = plot.title().lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ");
        Named { name, plot, group, caption, counts }
    }
}

/// "3 replicates per point", or "2–3 replicates per point" where points differ.
pub fn per(counts: impl IntoIterator<Item = usize>, what: &str, each: &str) -> String {
    let (lo, hi) = counts.into_iter().fold((usize::MAX, 0), |(lo, hi), n| (lo.min(n), hi.max(n)));
    match (lo, hi) {
        (usize::MAX, _) => format!("no {what}"),
        (lo, hi) if lo == hi => format!("{lo} {what} per {each}"),
        (lo, hi) => format!("{lo}–{hi} {what} per {each}"),
    }
}

/// The panels of one figure kind or several drawn together: their stems
/// under each head, the first [`MAX_PANELS`] drawn, the rest in words.
pub struct Panels {
    /// The drawn panels' places in the values given.
    pub drawn: Vec<usize>,
    /// Per drawn panel, its stem under each head.
    pub stems: Vec<Vec<String>>,
    /// The left-out panels: their stems and values.
    pub left_out: Vec<String>,
}

impl Panels {
    /// The panels whose fixed `columns` hold `values[k]` (in order; `words[k]`
    /// says them), named under every one of `heads` (names from every panel,
    /// so that a chosen panel keeps its name), those that `keep` (`--where`),
    /// at most `limit` drawn.
    pub fn choose(
        heads: &[String],
        columns: &[&str],
        values: &[Vec<Value>],
        words: &[String],
        (keep, limit): (&dyn Fn(usize) -> bool, usize),
    ) -> Panels {
        let named: Vec<Vec<String>> = heads.iter().map(|h| stems(h, columns, values)).collect();
        let of = |k: usize| named.iter().map(|n| n[k].clone()).collect::<Vec<String>>();
        let kept: Vec<usize> = (0..values.len()).filter(|&k| keep(k)).collect();
        let drawn: Vec<usize> = kept.iter().copied().take(limit).collect();
        Panels {
            stems: drawn.iter().map(|&k| of(k)).collect(),
            left_out: kept[drawn.len()..].iter().map(|&k| format!("{} ({})", of(k).join(", "), words[k])).collect(),
            drawn,
        }
    }

    /// The note on the left-out panels, if any.
    pub fn note(&self, what: &str) -> Option<String> {
        (!self.left_out.is_empty()).then(|| {
            format!(
                "{what}: {} panels; the first {} drawn, the other {} listed under \"Not drawn\"",
                self.stems.len() + self.left_out.len(),
                self.stems.len(),
                self.left_out.len()
            )
        })
    }
}

/// The last part of a dotted path, for labels.
pub fn short(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

/// The unit of a `noise.*` path (None for any other column).
fn noise_unit(path: &str) -> Option<&'static str> {
    match path {
        "noise.energy_multiplicative" => Some("fraction of the cost"),
        "noise.energy_additive" => Some("cost units"),
        _ if path.starts_with("noise.") => Some("model units"),
        _ => None,
    }
}

/// The label of the noise axis, with its unit.
fn noise_label(noise: &str) -> String {
    match noise.split_once('/') {
        Some((path, of)) => format!("{path} / {of} (ratio)"),
        None => format!("{noise} ({})", noise_unit(noise).unwrap_or("model units")),
    }
}

/// A swept value in a legend, with its unit: `α = 1e-4`, `noise = 8 ×
/// exploration_std` (a multiplier column), `energy_additive = 1e-3 (cost
/// units)`, `protocol = classic` (`value` is already written as text).
pub fn value_label(column: &str, value: &str) -> String {
    if column == "learner.learning_rate" {
        return format!("α = {value}");
    }
    match column.split_once('/') {
        Some((_, of)) => format!("noise = {value} × {}", short(of)),
        None => match noise_unit(column) {
            Some(unit) => format!("{} = {value} ({unit})", short(column)),
            None => format!("{} = {value}", short(column)),
        },
    }
}

fn drop_at(g: &[f64], pos: Option<usize>) -> Vec<f64> {
    g.iter().enumerate().filter(|(j, _)| Some(*j) != pos).map(|(_, v)| *v).collect()
}

/// The breakdown figures; a measure with nothing to measure in any group
/// gets none (and a note); panels beyond [`MAX_PANELS`] go to `left_out`.
pub fn breakdown_figures(
    curves: &Curves,
    axes: &SweepAxes,
    rows: &[Breakdown],
    data: &Data,
    notes: &mut Vec<String>,
    left_out: &mut Vec<String>,
) -> Vec<Named> {
    let noise = axes.noise.as_deref().unwrap_or_default();
    let rate_pos = curves.group_names.iter().position(|g| *g == axes.rate);
    let other_names: Vec<&str> = (curves.group_names.iter().enumerate())
        .filter(|(j, _)| Some(*j) != rate_pos)
        .map(|(_, n)| n.as_str())
        .collect();
    let sel = &axes.selection;
    let keep_levels: Vec<usize> =
        (0..curves.levels.len()).filter(|&j| level_chosen(data, axes, curves.levels[j])).collect();
    let levels: Vec<f64> = keep_levels.iter().map(|&j| curves.levels[j]).collect();
    let mut out = Vec::new();
    for (measure, list) in &curves.by_measure {
        let of_measure: Vec<&Breakdown> = rows.iter().filter(|b| b.measure == *measure).collect();
        if let Some(Status::NothingToMeasure(why)) = of_measure.first().map(|b| b.status)
            && of_measure.iter().all(|b| matches!(b.status, Status::NothingToMeasure(_)))
        {
            notes.push(format!("{measure}: nothing to measure in any group ({why}): no breakdown figures"));
            continue;
        }
        let others = distinct(list.iter().map(|c| drop_at(&c.key, rate_pos)).collect());
        let words: Vec<String> = (others.iter())
            .map(|other| {
                let pairs = other_names.iter().zip(other);
                pairs
                    .map(|(n, v)| format!("{} = {}", short(n), value_text(&data.labels, n, *v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect();
        let values: Vec<Vec<Value>> = (others.iter())
            .map(|other| other_names.iter().zip(other).map(|(n, v)| data.name_value(n, *v)).collect())
            .collect();
        let mut heads = vec![format!("breakdown_{measure}")];
        if rate_pos.is_some() {
            heads.push(format!("heatmap_{measure}"));
        }
        let chosen = |k: usize| sel.passes_all(&other_names, &others[k]);
        let panels = Panels::choose(&heads, &other_names, &values, &words, (&chosen, MAX_PANELS));
        notes.extend(panels.note(&format!("{measure} breakdown")));
        if panels.drawn.is_empty() {
            notes.push(format!("{measure}: --where leaves no panel of the breakdown"));
        }
        left_out.extend(panels.left_out.iter().cloned());
        for (&k, stems) in panels.drawn.iter().zip(&panels.stems) {
            let (other, suffix) = (&others[k], &words[k]);
            let cells: Vec<GroupCurve> = (list.iter())
                .filter(|c| cmp_keys(&drop_at(&c.key, rate_pos), other).is_eq())
                .filter(|c| rate_pos.is_none_or(|p| sel.passes(&axes.rate, c.key[p])))
                .map(|c| GroupCurve {
                    key: c.key.clone(),
                    points: keep_levels.iter().map(|&j| c.points[j]).collect(),
                    counts: keep_levels.iter().map(|&j| c.counts[j]).collect(),
                })
                .collect();
            let cells: Vec<&GroupCurve> = cells.iter().collect();
            let set = FigureSet { measure, noise, levels: &levels, rate_pos, suffix, cells: &cells };
            let counts = per(cells.iter().flat_map(|c| c.counts.iter().map(|k| k.jobs)), "replicates", "point");
            out.push(Named::new(stems[0].clone(), "Breakdown", Plot::Line(set.line_chart()), counts.clone()));
            if rate_pos.is_some() {
                out.push(Named::new(stems[1].clone(), "Breakdown", Plot::Heat(set.heat_map()), counts));
            }
        }
    }
    out
}

/// Whether `--where` keeps the noise level `level`: some job at it has
/// noise and tied values that pass.
fn level_chosen(data: &Data, axes: &SweepAxes, level: f64) -> bool {
    let Some(noise) = axes.noise.as_deref() else { return true };
    if axes.selection.is_empty() {
        return true;
    }
    let columns: Vec<&str> = std::iter::once(noise).chain(axes.tied.iter().map(String::as_str)).collect();
    let cols: Vec<Vec<f64>> = columns.iter().map(|c| data.col(c)).collect();
    (0..data.rows).any(|i| {
        cols[0][i].total_cmp(&level).is_eq() && columns.iter().zip(&cols).all(|(c, v)| axes.selection.passes(c, v[i]))
    })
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

    /// What a pointer over the point of `c` at level `l` shows: where it
    /// is, its value (± its 95 % half-width, with `ci`), and its jobs.
    fn hover(&self, c: &GroupCurve, l: usize, ci: bool) -> String {
        let mut at: Vec<String> = Vec::new();
        if self.rate_pos.is_some() {
            at.push(value_label("learner.learning_rate", &number(self.rate(&c.key))));
        }
        if !self.suffix.is_empty() {
            at.push(self.suffix.to_string());
        }
        at.push(value_label(self.noise, &number(self.levels[l])));
        let (p, n) = (&c.points[l], &c.counts[l]);
        let value = match (p.mean.is_finite(), ci && p.half_width.is_finite()) {
            (false, _) => "no value".to_string(),
            (true, true) => format!("{} ± {}", number(p.mean), number(p.half_width)),
            (true, false) => number(p.mean),
        };
        let failed = if n.failed > 0 { format!(", {} failed", n.failed) } else { String::new() };
        format!("{}: {value} (n = {} of {} jobs, {} fell{failed})", at.join(", "), n.values, n.jobs, n.fell)
    }

    fn counts(&self) -> impl Iterator<Item = &Counts> {
        self.cells.iter().flat_map(|c| &c.counts)
    }

    fn line_chart(&self) -> LineChart {
        let series = (self.cells.iter())
            .map(|c| Series {
                label: if self.rate_pos.is_some() {
                    format!("α = {}", number(self.rate(&c.key)))
                } else {
                    "learning".into()
                },
                x: self.levels.to_vec(),
                y: c.points.iter().map(|p| p.mean).collect(),
                y_low: Some(c.points.iter().map(|p| p.low()).collect()),
                y_high: Some(c.points.iter().map(|p| p.high()).collect()),
                all_fell: Some(c.counts.iter().map(|n| n.jobs > 0 && n.fell == n.jobs).collect()),
                hover: Some((0..self.levels.len()).map(|l| self.hover(c, l, true)).collect()),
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
        LineChart { axes, series, h_lines, v_lines, footnote: counts_note(self.counts(), "mean ± 95 % CI") }
    }

    fn heat_map(&self) -> HeatMap {
        let suffix = if self.suffix.is_empty() { String::new() } else { format!(", {}", self.suffix) };
        let z: Vec<Vec<f64>> = self.cells.iter().map(|c| c.points.iter().map(|p| p.mean).collect()).collect();
        let cell_notes = self.cells.iter().map(|c| c.counts.iter().map(cell_note).collect()).collect();
        HeatMap {
            title: format!("Relative learning ({}){suffix}", self.measure),
            x_label: noise_label(self.noise),
            y_label: "learning rate α".into(),
            z_label: "learning / noise-free learning".into(),
            x_values: self.levels.to_vec(),
            y_values: self.cells.iter().map(|c| self.rate(&c.key)).collect(),
            z_range: Some(fraction_range(z.iter().flatten().copied())),
            z,
            cell_notes: Some(cell_notes),
            hover: Some(
                self.cells.iter().map(|c| (0..self.levels.len()).map(|l| self.hover(c, l, false)).collect()).collect(),
            ),
            footnote: counts_note(self.counts(), "mean"),
        }
    }
}

/// The colour range of a fraction: 0 to 1, widened to any value outside.
pub fn fraction_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| v.is_finite()).fold((0.0, 1.0), |(lo, hi), v| (v.min(lo), v.max(hi)))
}

/// What a cell without a value shows: how many of its jobs fell or failed ("" if none did).
pub fn cell_note(c: &Counts) -> String {
    match (c.values, c.fell, c.failed) {
        (0, f, _) if f > 0 => format!("fell {f}/{}", c.jobs),
        (0, _, e) if e > 0 => format!("failed {e}/{}", c.jobs),
        _ => String::new(),
    }
}

/// The footnote of a figure whose points are each a `what` ("mean ± 95 %
/// CI") over the replicates of one cell: how many replicates stand behind a
/// point, and how many of the figure's jobs fell or failed.
pub fn counts_note<'a>(counts: impl Iterator<Item = &'a Counts>, what: &str) -> String {
    let counts: Vec<&Counts> = counts.filter(|c| c.jobs > 0).collect();
    let (jobs, fell, failed) = counts.iter().fold((0, 0, 0), |(j, f, e), c| (j + c.jobs, f + c.fell, e + c.failed));
    let span = |f: fn(&Counts) -> usize| {
        let (lo, hi) = (counts.iter().map(|c| f(c)).min().unwrap_or(0), counts.iter().map(|c| f(c)).max().unwrap_or(0));
        if lo == hi { lo.to_string() } else { format!("{lo}–{hi}") }
    };
    let per = span(|c| c.jobs);
    let mut out = format!("{what} of {per} replicates per point");
    if counts.iter().any(|c| c.values < c.jobs) {
        out += &format!(" ({} with a value where jobs fell or failed)", span(|c| c.values));
    }
    out += &format!("; {fell} of {jobs} jobs in this figure fell");
    if failed > 0 {
        out += &format!(", {failed} failed");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::stats::MeanCi;

    fn curve(rate: f64, means: &[f64], counts: &[Counts]) -> GroupCurve {
        let points = means.iter().map(|&mean| MeanCi { n: 3, mean, half_width: 0.05 }).collect();
        GroupCurve { key: vec![rate], points, counts: counts.to_vec() }
    }

    const ALL: Counts = Counts { jobs: 3, values: 3, fell: 0, failed: 0 };
    const FELL: Counts = Counts { jobs: 3, values: 0, fell: 3, failed: 0 };

    fn set<'a>(cells: &'a [&'a GroupCurve]) -> FigureSet<'a> {
        FigureSet { measure: "sla", noise: "noise.x", levels: &[0.0, 1.0], rate_pos: Some(0), suffix: "", cells }
    }

    #[test]
    fn legend_values_carry_their_units() {
        assert_eq!(value_label("learner.learning_rate", "1e-4"), "α = 1e-4");
        assert_eq!(value_label("noise.motor_unresolved/learner.exploration_std", "8"), "noise = 8 × exploration_std");
        assert_eq!(value_label("noise.energy_additive", "1e-3"), "energy_additive = 1e-3 (cost units)");
        assert_eq!(
            value_label("noise.energy_multiplicative", "0.1"),
            "energy_multiplicative = 0.1 (fraction of the cost)"
        );
        assert_eq!(value_label("noise.motor", "0.5"), "motor = 0.5 (model units)");
        assert_eq!(value_label("protocol.name", "classic"), "name = classic");
        assert_eq!(noise_label("noise.energy_additive"), "noise.energy_additive (cost units)");
    }

    #[test]
    fn fractions_are_coloured_from_0_to_1() {
        let (a, b) = (curve(1e-4, &[1.0, 0.33], &[ALL, ALL]), curve(1e-3, &[1.0, 0.5], &[ALL, ALL]));
        let map = set(&[&a, &b]).heat_map();
        assert_eq!(map.z_range, Some((0.0, 1.0)), "not the data's 0.33..1");
        let c = curve(1e-3, &[1.3, -0.2], &[ALL, ALL]);
        assert_eq!(set(&[&a, &c]).heat_map().z_range, Some((-0.2, 1.3)), "widened to what lies outside");
        assert_eq!(fraction_range([f64::NAN].into_iter()), (0.0, 1.0));
    }

    #[test]
    fn points_where_every_replicate_fell_are_marked_and_counted() {
        let partly = Counts { jobs: 3, values: 1, fell: 1, failed: 1 };
        let (a, b) = (curve(1e-4, &[1.0, 0.6], &[ALL, partly]), curve(1e-3, &[1.0, f64::NAN], &[ALL, FELL]));
        let cells = [&a, &b];
        let s = set(&cells);
        let chart = s.line_chart();
        assert_eq!(chart.series[0].all_fell, Some(vec![false, false]));
        assert_eq!(chart.series[1].all_fell, Some(vec![false, true]));
        assert_eq!(
            chart.footnote,
            "mean ± 95 % CI of 3 replicates per point (0–3 with a value where jobs fell or failed); \
             4 of 12 jobs in this figure fell, 1 failed"
        );
        let hover = |s: &Series, i: usize| s.hover.as_ref().unwrap()[i].clone();
        assert_eq!(hover(&chart.series[0], 0), "α = 1e-4, x = 0 (model units): 1 ± 0.05 (n = 3 of 3 jobs, 0 fell)");
        assert_eq!(
            hover(&chart.series[0], 1),
            "α = 1e-4, x = 1 (model units): 0.6 ± 0.05 (n = 1 of 3 jobs, 1 fell, 1 failed)"
        );
        assert_eq!(hover(&chart.series[1], 1), "α = 0.001, x = 1 (model units): no value (n = 0 of 3 jobs, 3 fell)");
        let map = s.heat_map();
        assert_eq!(
            map.hover.as_ref().unwrap()[0][1],
            "α = 1e-4, x = 1 (model units): 0.6 (n = 1 of 3 jobs, 1 fell, 1 failed)"
        );
        assert_eq!(
            map.cell_notes,
            Some(vec![vec![String::new(), String::new()], vec![String::new(), "fell 3/3".into()]])
        );
        assert_eq!(map.footnote, chart.footnote.replacen("mean ± 95 % CI", "mean", 1));
        let clean = curve(1e-4, &[1.0, 0.6], &[ALL, ALL]);
        assert_eq!(
            set(&[&clean]).line_chart().footnote,
            "mean ± 95 % CI of 3 replicates per point; 0 of 6 jobs in this figure fell"
        );
        let failed = Counts { jobs: 2, values: 0, fell: 0, failed: 2 };
        assert_eq!(
            (cell_note(&failed), cell_note(&partly), cell_note(&ALL)),
            ("failed 2/2".into(), String::new(), String::new())
        );
    }

    #[test]
    fn panels_beyond_the_limit_are_listed_not_dropped() {
        let values: Vec<Vec<Value>> = (0..5).map(|k| vec![Value::Number(k as f64), Value::Number(1.0)]).collect();
        let words: Vec<String> = (0..5).map(|k| format!("x = {k}, y = 1")).collect();
        let heads = ["breakdown_sla".to_string(), "heatmap_sla".to_string()];
        let p = Panels::choose(&heads, &["a.x", "a.y"], &values, &words, (&|_| true, 3));
        assert_eq!(p.stems[0], ["breakdown_sla_x=0", "heatmap_sla_x=0"]);
        assert_eq!(p.stems.len(), 3);
        assert_eq!(
            p.left_out,
            ["breakdown_sla_x=3, heatmap_sla_x=3 (x = 3, y = 1)", "breakdown_sla_x=4, heatmap_sla_x=4 (x = 4, y = 1)"]
        );
        assert_eq!(
            p.note("sla breakdown").unwrap(),
            "sla breakdown: 5 panels; the first 3 drawn, the other 2 listed under \"Not drawn\""
        );
        let all = Panels::choose(&heads, &["a.x", "a.y"], &values, &words, (&|_| true, MAX_PANELS));
        assert_eq!((all.stems.len(), all.left_out.len(), all.note("x")), (5, 0, None));
        // Chosen panels keep the names they have among all.
        let odd = Panels::choose(&heads, &["a.x", "a.y"], &values, &words, (&|k| k % 2 == 1, MAX_PANELS));
        assert_eq!(odd.drawn, [1, 3]);
        assert_eq!(odd.stems[1], ["breakdown_sla_x=3", "heatmap_sla_x=3"]);
    }

    #[test]
    fn counts_say_one_number_or_their_range() {
        assert_eq!(per([3, 3, 3], "replicates", "point"), "3 replicates per point");
        assert_eq!(per([2, 3], "replicates", "point"), "2–3 replicates per point");
        assert_eq!(per([], "jobs", "curve"), "no jobs");
    }
}
