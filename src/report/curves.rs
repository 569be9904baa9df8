//! Learning curves: step length and step time asymmetry (docs/model.md §8) stride
//! by stride, from the traces, for chosen cells: `--curve` conditions, or by
//! default replicate 0 without and with the most noise (every traced cell of
//! replicate 0 without a noise axis).
//!
//! The curves come in the order of their values (learning rate, then noise,
//! then the other swept columns), which is the legend's order; above
//! [`MAX_CURVES`] an evenly spread choice is drawn, both ends kept, and the
//! figure's footnote and `report.md` name the ones left out.

use std::collections::BTreeMap;

use super::data::{Data, SweepAxes, cmp_keys, value_text};
use super::error::ReportError;
use super::figures::{LearningCurves, Palette, Panel, Phase, Series};
use super::plots::value_label;
use super::stream::{Values, batches};
use crate::sweep::store::{Manifest, Store};

/// Learning curves drawn at most.
pub const MAX_CURVES: usize = 12;

/// The trace columns read, in this order.
const COLUMNS: [&str; 5] = [super::data::JOB_ID, "stride", "t_start", "step_length_asymmetry", "step_time_asymmetry"];

/// The traces of a sweep, as the curves need them: only the columns drawn.
struct Traces {
    stride: Vec<f64>,
    t_start: Vec<f64>,
    sla: Vec<f64>,
    sta: Vec<f64>,
    /// The rows of each traced job, in the file's order.
    by_id: BTreeMap<String, Vec<usize>>,
}

impl Traces {
    /// The traces of the sweep in `data.dir`, if it has any.
    fn read(data: &Data) -> Result<Option<Traces>, ReportError> {
        let path = Store::new(&data.dir).traces_path();
        if !path.exists() {
            return Ok(None);
        }
        let mut t = Traces { stride: vec![], t_start: vec![], sla: vec![], sta: vec![], by_id: BTreeMap::new() };
        let columns: Vec<String> = COLUMNS.iter().map(|c| c.to_string()).collect();
        batches(&path, &columns, |b: &[Values]| {
            for i in 0..b[0].len() {
                let id = b[0].text(i).ok_or_else(|| std::io::Error::other("column `job_id` is not text"))?;
                t.by_id.entry(id).or_default().push(t.stride.len());
                t.stride.push(b[1].number(i));
                t.t_start.push(b[2].number(i));
                t.sla.push(b[3].number(i));
                t.sta.push(b[4].number(i));
            }
            Ok(())
        })
        .map_err(|source| ReportError::Unreadable { path: path.clone(), source })?;
        Ok(Some(t))
    }

    /// The rows of job `id`.
    fn rows_of(&self, id: &str) -> &[usize] {
        self.by_id.get(id).map_or(&[], |r| r)
    }
}

/// A traced job to draw: its summary row, its id and its legend label.
struct Chosen {
    row: usize,
    id: String,
    label: String,
}

/// The learning-curve figure of the sweep, or a note why there is none.
pub fn learning_curves(
    data: &Data,
    manifest: &Manifest,
    axes: &SweepAxes,
    conditions: &[(String, f64)],
    notes: &mut Vec<String>,
) -> Result<Option<LearningCurves>, ReportError> {
    let Some(traces) = Traces::read(data)? else {
        notes.push("no traces in this sweep (output.traces): no learning curves".into());
        return Ok(None);
    };
    let Some(job_ids) = data.job_ids() else {
        return Ok(None);
    };
    let (chosen, left_out) = spread(choose(data, axes, conditions, job_ids, &traces));
    if chosen.is_empty() {
        notes.push("no traced job matches the learning-curve cells: no learning curves".into());
        return Ok(None);
    }
    let mut footnote = Vec::new();
    if !left_out.is_empty() {
        let n = chosen.len() + left_out.len();
        let said = format!("{} of {n} curves; left out: {}; choose with --curve", chosen.len(), left_out.join("; "));
        notes.push(format!("learning curves: {said}"));
        footnote.push(said);
    }
    let series_of = |vals: &[f64]| -> Vec<Series> {
        (chosen.iter())
            .map(|c| {
                let rows = traces.rows_of(&c.id);
                Series {
                    label: c.label.clone(),
                    x: rows.iter().map(|&k| traces.stride[k]).collect(),
                    y: rows.iter().map(|&k| vals[k]).collect(),
                    ..Default::default()
                }
            })
            .collect()
    };
    let (phases, boundary_spread, widest) = phases(manifest, data, &traces, &chosen)?;
    if widest > 0.0 {
        footnote.push(format!("phase edges differ by up to {widest} strides between these curves"));
    }
    Ok(Some(LearningCurves {
        title: format!("Step length and step time asymmetry{}", shared(data, axes, &chosen)),
        x_label: "stride".into(),
        top: Panel { y_label: "step length asymmetry".into(), series: series_of(&traces.sla) },
        bottom: Panel { y_label: "step time asymmetry".into(), series: series_of(&traces.sta) },
        phases,
        palette: if chosen.len() > Palette::CATEGORICAL_MAX { Palette::Ordered } else { Palette::Categorical },
        boundary_spread,
        footnote: footnote.join("; "),
    }))
}

/// The columns a curve is told apart by, in legend order: the learning
/// rate, then the noise (with a noise axis), else every other swept column
/// that varies.
fn label_columns<'a>(data: &'a Data, axes: &SweepAxes) -> Vec<&'a str> {
    let noise = axes.noise.as_deref();
    let mut out: Vec<&str> = data.swept.iter().filter(|c| **c == axes.rate).map(String::as_str).collect();
    match noise.and_then(|n| data.swept.iter().find(|c| *c == n)) {
        Some(n) => out.push(n),
        None => out.extend((data.swept.iter()).filter(|c| **c != axes.rate).map(String::as_str).filter(|c| {
            let v = data.col(c);
            v.iter().any(|x| x.total_cmp(&v[0]).is_ne())
        })),
    }
    out
}

/// The traced jobs to draw, one per label, ordered by their values.
fn choose(
    data: &Data,
    axes: &SweepAxes,
    conditions: &[(String, f64)],
    job_ids: &[String],
    traces: &Traces,
) -> Vec<Chosen> {
    let noise = axes.noise.as_deref();
    let nv = noise.map_or_else(|| vec![0.0; data.rows], |n| data.col(n));
    let max_noise = nv.iter().copied().filter(|x| x.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    let columns = label_columns(data, axes);
    let values: Vec<Vec<f64>> = columns.iter().map(|c| data.col(c)).collect();
    let conditions: Vec<(Vec<f64>, f64)> = conditions.iter().map(|(c, v)| (data.col(c), *v)).collect();
    let wanted = |i: usize| {
        if conditions.is_empty() {
            data.replicate[i] == 0.0 && (nv[i] == 0.0 || nv[i] == max_noise)
        } else {
            conditions.iter().all(|(col, v)| (col[i] - v).abs() <= 1e-12 * v.abs().max(1e-300))
        }
    };
    let mut chosen: Vec<(Vec<f64>, Chosen)> = Vec::new();
    for i in (0..data.rows).filter(|&i| wanted(i) && traces.by_id.contains_key(&job_ids[i])) {
        let parts: Vec<String> = (columns.iter().zip(&values))
            .filter(|(_, v)| v[i].is_finite())
            .map(|(c, v)| value_label(c, &value_text(&data.labels, c, v[i])))
            .collect();
        let label = parts.join(", ");
        let new = Chosen { row: i, id: job_ids[i].clone(), label };
        // One job per label: the lowest replicate.
        match chosen.iter_mut().find(|(_, c)| c.label == new.label) {
            Some((_, c)) if data.replicate[i] < data.replicate[c.row] => *c = new,
            Some(_) => {}
            None => chosen.push((values.iter().map(|v| v[i]).collect(), new)),
        }
    }
    chosen.sort_by(|(a, _), (b, _)| cmp_keys(a, b));
    chosen.into_iter().map(|(_, c)| c).collect()
}

/// At most [`MAX_CURVES`] of `all`, spread evenly over their order with
/// both ends kept, and the labels of the ones left out.
fn spread(all: Vec<Chosen>) -> (Vec<Chosen>, Vec<String>) {
    let n = all.len();
    if n <= MAX_CURVES {
        return (all, Vec::new());
    }
    let keep: Vec<usize> = (0..MAX_CURVES).map(|k| (k * (n - 1) + (MAX_CURVES - 1) / 2) / (MAX_CURVES - 1)).collect();
    let (mut kept, mut left) = (Vec::new(), Vec::new());
    for (i, c) in all.into_iter().enumerate() {
        if keep.contains(&i) { kept.push(c) } else { left.push(c.label) }
    }
    (kept, left)
}

/// What every chosen curve shares, for the title: ", replicate 0, α = 1e-4".
fn shared(data: &Data, axes: &SweepAxes, chosen: &[Chosen]) -> String {
    let same = |v: &[f64]| chosen.iter().all(|c| v[c.row].total_cmp(&v[chosen[0].row]).is_eq());
    let mut out = String::new();
    if same(&data.replicate) {
        out += &format!(", replicate {}", super::format::number(data.replicate[chosen[0].row]));
    }
    if chosen.len() > 1 {
        for c in label_columns(data, axes) {
            let v = data.col(c);
            if same(&v) && v[chosen[0].row].is_finite() {
                out += &format!(", {}", value_label(c, &value_text(&data.labels, c, v[chosen[0].row])));
            }
        }
    }
    out
}

/// The protocol's phases in strides of the longest ok curve (of the longest
/// curve if none is ok); the spans where a phase edge differs by more than a
/// stride between the curves; and the widest such difference in strides.
type PhaseEdges = (Vec<Phase>, Vec<(f64, f64)>, f64);
fn phases(manifest: &Manifest, data: &Data, traces: &Traces, chosen: &[Chosen]) -> Result<PhaseEdges, ReportError> {
    let base =
        crate::biped::variants::base_of_description(&manifest.base_config).map_err(|e| ReportError::BaseConfig(e.0))?;
    let spans = base.protocol.spans();
    // Each curve's edges in strides (NaN beyond its trace).
    let of = |c: &Chosen| -> Vec<Phase> {
        let rows = traces.rows_of(&c.id);
        let to_stride =
            |time: f64| rows.iter().find(|&&k| traces.t_start[k] >= time).map_or(f64::NAN, |&k| traces.stride[k]);
        (spans.iter())
            .map(|p| Phase { start: to_stride(p.start), end: to_stride(p.end), label: p.label.clone() })
            .collect()
    };
    let each: Vec<Vec<Phase>> = chosen.iter().map(of).collect();
    let len = |c: &Chosen| traces.rows_of(&c.id).len();
    let longest = (0..chosen.len()).max_by_key(|&k| (data.ok[chosen[k].row], len(&chosen[k]), std::cmp::Reverse(k)));
    let drawn: Vec<Phase> = longest.map_or_else(Vec::new, |k| {
        let last = traces.rows_of(&chosen[k].id).last().map_or(f64::NAN, |&r| traces.stride[r]);
        let clamp = |p: &Phase| Phase { end: if p.end.is_nan() { last } else { p.end.min(last) }, ..p.clone() };
        each[k].iter().map(clamp).collect()
    });
    let (mut bands, mut widest) = (Vec::new(), 0.0_f64);
    for j in 0..spans.len() {
        for edge in [|p: &Phase| p.start, |p: &Phase| p.end] {
            let at: Vec<f64> = each.iter().map(|e| edge(&e[j])).filter(|v| v.is_finite()).collect();
            let (lo, hi) = at.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            if hi - lo > 1.0 && !bands.contains(&(lo, hi)) {
                bands.push((lo, hi));
                widest = widest.max(hi - lo);
            }
        }
    }
    let drawn = drawn.into_iter().filter(|p| p.start.is_finite() && p.end.is_finite() && p.end > p.start).collect();
    Ok((drawn, bands, widest))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::Column;

    /// A summary of 5 rates × 4 energy-noise levels × 2 replicates, rows in a
    /// scrambled order, and traces of every job (`stride_s`: each job's
    /// stride duration).
    fn sweep(dir: &std::path::Path, stride_s: &dyn Fn(usize) -> f64) -> (Data, Manifest, Traces) {
        let rates = [1e-5, 3e-5, 1e-4, 3e-4, 1e-3];
        let levels = [0.0, 1e-3, 2e-3, 4e-3];
        let n = rates.len() * levels.len() * 2;
        let order: Vec<usize> = (0..n).map(|i| (i * 17) % n).collect();
        let (r, l, rep) = (|k: usize| rates[k % 5], |k: usize| levels[(k / 5) % 4], |k: usize| (k / 20) as i64);
        let cols = vec![
            ("job_id", Column::Str(order.iter().map(|k| format!("j{k}")).collect())),
            ("replicate", Column::I64(order.iter().map(|&k| rep(k)).collect())),
            ("seed", Column::I64(vec![1; n])),
            ("learner.learning_rate", Column::F64(order.iter().map(|&k| r(k)).collect())),
            ("noise.energy_additive", Column::F64(order.iter().map(|&k| l(k)).collect())),
            ("status", Column::Str(vec!["ok".into(); n])),
            ("status_reason", Column::Str(vec![String::new(); n])),
        ];
        let (data, manifest) = super::super::data::testing::load(dir, cols, crate::config::Config::default().to_toml());
        let mut t = Traces { stride: vec![], t_start: vec![], sla: vec![], sta: vec![], by_id: BTreeMap::new() };
        for k in 0..n {
            for s in 0..4000 {
                t.by_id.entry(format!("j{k}")).or_default().push(t.stride.len());
                t.stride.push(s as f64);
                t.t_start.push(s as f64 * stride_s(k));
                t.sla.push(0.0);
                t.sta.push(0.0);
            }
        }
        (data, manifest, t)
    }

    fn axes() -> SweepAxes {
        SweepAxes {
            noise: Some("noise.energy_additive".into()),
            tied: vec![],
            rate: "learner.learning_rate".into(),
            selection: Default::default(),
        }
    }

    #[test]
    fn curves_are_ordered_by_level_and_spread_when_too_many() {
        let dir = tempfile::tempdir().unwrap();
        let (data, _, traces) = sweep(dir.path(), &|_| 1.0);
        let ids = data.job_ids().unwrap().to_vec();
        let label = |r: &str, l: &str| format!("α = {r}, energy_additive = {l} (cost units)");
        // By default: replicate 0 without and with the most noise, in value order.
        let chosen = choose(&data, &axes(), &[], &ids, &traces);
        let labels: Vec<&str> = chosen.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(
            labels[..4],
            [label("1e-5", "0"), label("1e-5", "0.004"), label("3e-5", "0"), label("3e-5", "0.004")]
        );
        assert_eq!(chosen.len(), 10);
        assert!(chosen.iter().all(|c| data.replicate[c.row] == 0.0));
        // Every level of every rate: 20 curves, 12 drawn, both ends kept.
        let all = choose(&data, &axes(), &[("replicate".into(), 1.0)], &ids, &traces);
        assert_eq!(all.len(), 20);
        let order: Vec<String> = all.iter().map(|c| c.label.clone()).collect();
        let mut sorted = order.clone();
        sorted.sort_by_key(|l| {
            let v: Vec<f64> = l.split(['=', ',', ' ']).filter_map(|w| w.parse().ok()).collect();
            (v[0].to_bits(), v[1].to_bits())
        });
        assert_eq!(order, sorted, "rate first, then noise, numerically");
        let (kept, left) = spread(all);
        assert_eq!((kept.len(), left.len()), (12, 8));
        assert_eq!(kept[0].label, order[0]);
        assert_eq!(kept[11].label, order[19]);
        let kept_at: Vec<usize> = kept.iter().map(|c| order.iter().position(|l| *l == c.label).unwrap()).collect();
        assert_eq!(kept_at, [0, 2, 3, 5, 7, 9, 10, 12, 14, 16, 17, 19]);
        assert!(left.iter().all(|l| !kept.iter().any(|c| c.label == *l)));
        let few: Vec<Chosen> = (0..3).map(|k| Chosen { row: k, id: String::new(), label: k.to_string() }).collect();
        assert_eq!(spread(few).0.len(), 3);
    }

    #[test]
    fn phase_edges_that_differ_between_curves_become_a_band() {
        let dir = tempfile::tempdir().unwrap();
        let (data, manifest, traces) = sweep(dir.path(), &|_| 1.0);
        let ids = data.job_ids().unwrap().to_vec();
        let chosen = choose(&data, &axes(), &[], &ids, &traces);
        let (same, bands, widest) = phases(&manifest, &data, &traces, &chosen).unwrap();
        assert!(!same.is_empty());
        assert_eq!((bands, widest), (vec![], 0.0), "every curve's edges at the same strides");
        // Jobs of the highest rate take 10 % longer strides: their edges come earlier in strides.
        let (data, manifest, traces) = sweep(dir.path().join("b").as_path(), &|k| if k % 5 == 4 { 1.1 } else { 1.0 });
        let chosen = choose(&data, &axes(), &[], &ids, &traces);
        let (drawn, bands, widest) = phases(&manifest, &data, &traces, &chosen).unwrap();
        assert_eq!(drawn, same, "the bands follow the longest curve");
        assert!(!bands.is_empty() && widest > 1.0);
        for (lo, hi) in &bands {
            let edge = same.iter().flat_map(|p| [p.start, p.end]).find(|e| (e - hi).abs() < 1e-9);
            assert!(edge.is_some() && hi - lo > 1.0, "{lo}..{hi} ends at an edge of the drawn phases");
            assert!((hi - lo - (hi - hi / 1.1).ceil()).abs() <= 1.0, "{lo}..{hi}");
        }
    }
}
