//! What a fit writes: `fit.json` (the answer, as `--json` prints it), the
//! fitted mean trace `fit.parquet` (every stride of the protocol: the mean
//! and sd over the R replicates of each measure, beside the data), and the
//! figure `fit.svg` / `fit.png` of data and fit (the chart layer of
//! `report::figures`; the strides of docs/model.md §8.2's phases shaded).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde_json::Value;
use statrs::distribution::{ContinuousCDF, Normal};

use super::FitResult;
use super::data::Measure;
use crate::export::{Column, Table, write_parquet};
use crate::job::{Job, StrideRecord, record_columns};
use crate::report::figures::{LearningCurves, Panel, Phase, Series, learning_curves};
use crate::sweep::plan::replicate_seed;

/// Why the output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Figure(#[from] crate::report::figures::FigureError),
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
}

/// `fit --json`'s object and `fit.json` (serde_json writes its keys in
/// order of name; every number that is not finite is null).
#[derive(serde::Serialize)]
struct FitJson<'a> {
    data: String,
    parameters: BTreeMap<&'a str, ParameterJson<'a>>,
    objective: f64,
    start_objective: f64,
    threshold: f64,
    residual_rms: BTreeMap<&'a str, f64>,
    values: usize,
    evaluations: usize,
    jobs: usize,
    replicates: u32,
    seed: u64,
    infinite_starts: usize,
    range: String,
}

/// One free parameter's answer, its range and whether the range reached a bound.
#[derive(serde::Serialize)]
struct ParameterJson<'a> {
    value: f64,
    low: f64,
    high: f64,
    low_at_bound: bool,
    high_at_bound: bool,
    refits: &'a [f64],
    bounds: [f64; 2],
    scale: &'static str,
}

/// The answer as one JSON object; `parameters` maps each free path to
/// `{value, low, high}` (and whether the range reached a bound).
pub fn fit_json(r: &FitResult) -> Value {
    let parameters = (r.parameters.iter())
        .map(|p| {
            let json = ParameterJson {
                value: p.value,
                low: p.low,
                high: p.high,
                low_at_bound: p.low_at_bound,
                high_at_bound: p.high_at_bound,
                refits: &p.refits,
                bounds: [p.free.low, p.free.high],
                scale: if p.free.log() { "log" } else { "linear" },
            };
            (p.free.path.as_str(), json)
        })
        .collect();
    let value = FitJson {
        data: r.data.file.display().to_string(),
        parameters,
        objective: r.objective,
        start_objective: r.start_objective,
        threshold: r.threshold,
        residual_rms: r.residual_rms.iter().map(|(m, v)| (m.as_str(), *v)).collect(),
        values: r.values,
        evaluations: r.evaluations,
        jobs: r.jobs,
        replicates: r.replicates,
        seed: r.seed,
        infinite_starts: r.infinite_starts,
        range: format!(
            "95 %: profile (objective rise chi2_1(0.95) * SSE / (n - k)) and Monte Carlo error (t(0.975, {s}) * sd of the optima under {s} other seed sets) added in quadrature",
            s = crate::fit::ci::SEED_REFITS
        ),
    };
    serde_json::to_value(value).expect("plain data serializes")
}

/// The fitted model over the whole protocol: each replicate's records.
fn fitted_runs(r: &FitResult) -> Result<(Job, Vec<Vec<StrideRecord>>), OutputError> {
    let job = Job::new(r.config.clone())?;
    let runs = (0..r.replicates).into_par_iter().map(|i| job.run_recorded(replicate_seed(r.seed, i)).1).collect();
    Ok((job, runs))
}

/// Mean and sd over the runs of `column` at every stride (NaN where no
/// run has a value; sd NaN with fewer than two).
fn mean_sd(runs: &[Vec<StrideRecord>], column: &str, strides: usize) -> (Vec<f64>, Vec<f64>) {
    let col = record_columns().iter().find(|c| c.name == column).expect("a checked trace column");
    (0..strides)
        .map(|i| {
            let xs: Vec<f64> = runs
                .iter()
                .filter_map(|run| run.get(i))
                .map(|r| col.get(r).as_f64())
                .filter(|x| x.is_finite())
                .collect();
            let n = xs.len() as f64;
            let mean = if xs.is_empty() { f64::NAN } else { xs.iter().sum::<f64>() / n };
            let sd = if xs.len() < 2 {
                f64::NAN
            } else {
                (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            };
            (mean, sd)
        })
        .unzip()
}

/// The data of one measure on every stride (NaN where none).
fn on_strides(m: &Measure, strides: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut v, mut sd) = (vec![f64::NAN; strides], vec![f64::NAN; strides]);
    for p in m.points.iter().filter(|p| p.stride < strides) {
        v[p.stride] = p.value;
        sd[p.stride] = if m.weighted { p.sd } else { f64::NAN };
    }
    (v, sd)
}

/// The phases of the first run, in strides.
fn phases(job: &Job, run: &[StrideRecord]) -> Vec<Phase> {
    job.phases
        .iter()
        .filter_map(|s| {
            let inside: Vec<usize> =
                (0..run.len()).filter(|&i| run[i].t_start >= s.start && run[i].t_start < s.end).collect();
            Some(Phase {
                start: *inside.first()? as f64 + 0.5,
                end: *inside.last()? as f64 + 1.5,
                label: s.label.clone(),
            })
        })
        .collect()
}

/// A panel of data and fit for one measure; `residual` draws data - fit.
fn panel(m: &Measure, mean: &[f64], residual: bool) -> Panel {
    let (data, sd) = on_strides(m, mean.len());
    let xs = |v: &[f64]| -> Vec<f64> { (1..=v.len()).map(|s| s as f64).collect::<Vec<f64>>() };
    let pts: Vec<usize> = (0..data.len()).filter(|&i| data[i].is_finite()).collect();
    let x: Vec<f64> = pts.iter().map(|&i| (i + 1) as f64).collect();
    if residual {
        let y = pts.iter().map(|&i| data[i] - mean[i]).collect();
        let s = Series { label: "data − fit".into(), x, y, ..Default::default() };
        return Panel { y_label: format!("{} residual", m.column), series: vec![s] };
    }
    let y: Vec<f64> = pts.iter().map(|&i| data[i]).collect();
    // The legend calls the band a 95 % interval: the value ± z sd, z the standard normal's 0.975 quantile.
    let z = Normal::standard().inverse_cdf(0.975);
    let band = m.weighted.then(|| {
        (pts.iter().map(|&i| data[i] - z * sd[i]).collect(), pts.iter().map(|&i| data[i] + z * sd[i]).collect())
    });
    let (y_low, y_high) = band.map_or((None, None), |(l, h)| (Some(l), Some(h)));
    let d = Series { label: "data".into(), x, y, y_low, y_high, ..Default::default() };
    let f = Series { label: "fit (mean of replicates)".into(), x: xs(mean), y: mean.to_vec(), ..Default::default() };
    Panel { y_label: m.column.clone(), series: vec![d, f] }
}

/// `fit.parquet`: the stride, then per measure the model's mean and sd
/// over the replicates and the data's value and sd at each stride.
fn fit_table(strides: usize, measures: Vec<(String, [Vec<f64>; 4])>) -> Table {
    let mut table = Table::default();
    table.push("stride", Column::U32((1..=strides as u32).collect()));
    for (name, [mean, sd, data, data_sd]) in measures {
        table.push(name.clone(), Column::F64(mean));
        table.push(format!("{name}_sd"), Column::F64(sd));
        table.push(format!("data_{name}"), Column::F64(data));
        table.push(format!("data_{name}_sd"), Column::F64(data_sd));
    }
    table
}

/// The columns of `fit.parquet` (its writer on a measure `<measure>` of no strides).
pub fn fit_columns() -> Vec<crate::export::columns::ColumnDoc> {
    crate::export::columns::of_table(&fit_table(0, vec![("<measure>".to_string(), Default::default())]))
}

/// Writes fit.json, fit.parquet and fit.svg / fit.png into `dir`; the
/// files written.
pub fn write(dir: &Path, r: &FitResult) -> Result<Vec<PathBuf>, OutputError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutputError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let (job, runs) = fitted_runs(r)?;
    let strides = runs.iter().map(Vec::len).max().unwrap_or(0);
    let mut measures = Vec::new();
    let mut means = Vec::new();
    for m in &r.data.measures {
        let (mean, sd) = mean_sd(&runs, &m.column, strides);
        let (data, data_sd) = on_strides(m, strides);
        means.push(mean.clone());
        measures.push((m.column.clone(), [mean, sd, data, data_sd]));
    }
    let table = fit_table(strides, measures);
    let json_path = dir.join("fit.json");
    let text = serde_json::to_string_pretty(&fit_json(r)).expect("JSON values serialize") + "\n";
    std::fs::write(&json_path, text).map_err(io(&json_path))?;
    let parquet = dir.join("fit.parquet");
    let meta = vec![
        (crate::biped::trace::CONFIG_KEY.to_string(), r.config.to_toml()),
        ("gaitsweep.fit".to_string(), fit_json(r).to_string()),
        ("gaitsweep.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
    ];
    write_parquet(&parquet, &table, &meta).map_err(io(&parquet))?;
    let ms = &r.data.measures;
    let bottom = if ms.len() > 1 { panel(&ms[1], &means[1], false) } else { panel(&ms[0], &means[0], true) };
    let fitted: Vec<String> = r.parameters.iter().map(|p| format!("{} = {:.3e}", p.free.path, p.value)).collect();
    let curves = LearningCurves {
        title: format!(
            "Fit to {}: {}",
            r.data.file.file_name().map_or(String::new(), |n| n.to_string_lossy().into()),
            fitted.join(", ")
        ),
        x_label: "stride".into(),
        top: panel(&ms[0], &means[0], false),
        bottom,
        phases: runs.first().map_or(Vec::new(), |run| phases(&job, run)),
        ..Default::default()
    };
    let stem = dir.join("fit");
    learning_curves(&stem, &curves)?;
    let [svg, png] = crate::report::figures::files(&stem);
    Ok(vec![json_path, parquet, svg, png])
}
