//! Which figures a report draws of its breakdown: per measure and per
//! combination of the axes other than the learning rate (every one up to
//! [`MAX_PANELS`], the rest listed by their values: never dropped without a
//! word), the breakdown curves (one series per learning rate) and, with a
//! learning-rate axis, the heat map of relative learning. Each figure's file
//! name says its panel's values ([`super::names`]).

use super::breakdown::{Breakdown, Curves, GroupCurve, Status};
use super::data::{Data, SweepAxes, cmp_keys, distinct, value_text};
use super::figures::{Axes, HeatMap, LearningCurves, LineChart, RefLine, Series, Tongue};
use super::format::number;
use super::measures::description;
use super::names::{Value, stems};
use super::stats::MeanCi;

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
        let others = distinct(list.iter().map(|(g, _)| drop_at(g, rate_pos)).collect());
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
                .filter(|(g, _)| cmp_keys(&drop_at(g, rate_pos), other).is_eq())
                .filter(|(g, _)| rate_pos.is_none_or(|p| sel.passes(&axes.rate, g[p])))
                .map(|(g, points)| (g.clone(), keep_levels.iter().map(|&j| points[j]).collect()))
                .collect();
            let cells: Vec<&GroupCurve> = cells.iter().collect();
            let set = FigureSet { measure, noise, levels: &levels, rate_pos, suffix, cells: &cells };
            let counts = per(cells.iter().flat_map(|(_, p)| p.iter().map(|m: &MeanCi| m.n)), "replicates", "point");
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

#[cfg(test)]
mod tests {
    use super::*;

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
