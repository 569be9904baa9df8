//! Learning curves: step length and step time asymmetry (docs/model.md §8) stride
//! by stride, from the traces, for chosen cells: `--curve` conditions, or by
//! default replicate 0 without and with the most noise (every traced cell of
//! replicate 0 without a noise axis); at most [`MAX_CURVES`].

use super::data::{Data, SweepAxes};
use super::error::ReportError;
use super::figures::{LearningCurves, Panel, Phase, Series};
use super::format::number;
use super::plots::short;
use crate::export::{Column, Table, read_parquet};
use crate::sweep::store::{Manifest, Store};

/// Learning curves drawn at most.
pub const MAX_CURVES: usize = 6;

/// The trace columns drawn.
const STRIDE: &str = "stride";
const T_START: &str = "t_start";
const SLA: &str = "step_length_asymmetry";
const STA: &str = "step_time_asymmetry";

/// The traces of a sweep, as the curves need them.
struct Traces {
    ids: Vec<String>,
    stride: Vec<f64>,
    t_start: Vec<f64>,
    sla: Vec<f64>,
    sta: Vec<f64>,
}

impl Traces {
    /// The traces of the sweep in `data.dir`, if it has any.
    fn read(data: &Data) -> Result<Option<Traces>, ReportError> {
        let path = Store::new(&data.dir).traces_path();
        if !path.exists() {
            return Ok(None);
        }
        let (t, _): (Table, _) =
            read_parquet(&path).map_err(|source| ReportError::Unreadable { path: path.clone(), source })?;
        let ids = match t.get(super::data::JOB_ID) {
            Some(Column::Str(v)) => v.clone(),
            _ => return Err(ReportError::MissingColumn { path, column: super::data::JOB_ID }),
        };
        let col = |name: &str| t.numbers(name).unwrap_or_default();
        Ok(Some(Traces { ids, stride: col(STRIDE), t_start: col(T_START), sla: col(SLA), sta: col(STA) }))
    }

    /// The rows of job `id`.
    fn rows_of(&self, id: &str) -> Vec<usize> {
        (0..self.ids.len()).filter(|&k| self.ids[k] == id).collect()
    }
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
    let chosen = choose(data, axes, conditions, job_ids, &traces);
    if chosen.is_empty() {
        notes.push("no traced job matches the learning-curve cells: no learning curves".into());
        return Ok(None);
    }
    let series_of = |vals: &[f64]| -> Vec<Series> {
        (chosen.iter())
            .map(|(id, label)| {
                let rows = traces.rows_of(id);
                Series {
                    label: label.clone(),
                    x: rows.iter().map(|&k| traces.stride[k]).collect(),
                    y: rows.iter().map(|&k| vals[k]).collect(),
                    y_low: None,
                    y_high: None,
                    ..Default::default()
                }
            })
            .collect()
    };
    Ok(Some(LearningCurves {
        title: "Step length and step time asymmetry, replicate 0".into(),
        x_label: "stride".into(),
        top: Panel { y_label: "step length asymmetry".into(), series: series_of(&traces.sla) },
        bottom: Panel { y_label: "step time asymmetry".into(), series: series_of(&traces.sta) },
        phases: phases(manifest, &traces, &chosen[0].0)?,
        ..Default::default()
    }))
}

/// The traced jobs to draw, with their legend labels (one job per label).
fn choose(
    data: &Data,
    axes: &SweepAxes,
    conditions: &[(String, f64)],
    job_ids: &[String],
    traces: &Traces,
) -> Vec<(String, String)> {
    let noise = axes.noise.as_deref();
    let nv = noise.map_or_else(|| vec![0.0; data.rows], |n| data.col(n));
    let rv = data.col(&axes.rate);
    let max_noise = nv.iter().copied().filter(|x| x.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    // Without a noise axis, label by every swept value that differs between the cells.
    let others: Vec<(String, Vec<f64>)> = (data.swept.iter())
        .filter(|c| **c != axes.rate && Some(c.as_str()) != noise)
        .map(|c| (short(c).to_string(), data.col(c)))
        .filter(|(_, v)| v.iter().any(|x| *x != v[0]))
        .collect();
    let conditions: Vec<(Vec<f64>, f64)> = conditions.iter().map(|(c, v)| (data.col(c), *v)).collect();
    let wanted = |i: usize| {
        if conditions.is_empty() {
            data.replicate[i] == 0.0 && (nv[i] == 0.0 || nv[i] == max_noise)
        } else {
            conditions.iter().all(|(col, v)| (col[i] - v).abs() <= 1e-12 * v.abs().max(1e-300))
        }
    };
    let mut chosen: Vec<(String, String)> = Vec::new();
    for i in 0..data.rows {
        let traced = traces.ids.iter().any(|id| *id == job_ids[i]);
        if !(traced && wanted(i) && chosen.len() < MAX_CURVES) {
            continue;
        }
        let mut label = if rv[i].is_finite() { format!("α = {}", number(rv[i])) } else { String::new() };
        if noise.is_some() {
            label += &format!(", noise = {}", number(nv[i]));
        } else {
            for (name, v) in &others {
                label += &format!("{}{name} = {}", if label.is_empty() { "" } else { ", " }, number(v[i]));
            }
        }
        if !chosen.iter().any(|(_, l)| *l == label) {
            chosen.push((job_ids[i].clone(), label));
        }
    }
    chosen
}

/// The protocol's phases in strides, from the times of job `first`'s trace.
fn phases(manifest: &Manifest, traces: &Traces, first: &str) -> Result<Vec<Phase>, ReportError> {
    let base =
        crate::biped::variants::base_of_description(&manifest.base_config).map_err(|e| ReportError::BaseConfig(e.0))?;
    let rows = traces.rows_of(first);
    let last = rows.last().map_or(f64::NAN, |&k| traces.stride[k]);
    let to_stride =
        |time: f64| rows.iter().find(|&&k| traces.t_start[k] >= time).map_or(f64::NAN, |&k| traces.stride[k]);
    Ok((base.protocol.spans().iter())
        .map(|p| Phase { start: to_stride(p.start), end: to_stride(p.end).min(last), label: p.label.clone() })
        .filter(|p| p.start.is_finite() && p.end.is_finite() && p.end > p.start)
        .collect())
}
