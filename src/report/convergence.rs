//! `report/convergence.parquet` (and `.csv`): how fast step length and step
//! time asymmetry (docs/model.md §8) approach their steady-state optimum
//! (§10) during the first split phase, per cell, from the traces.
//!
//! For each cell and asymmetry: the optimum at the split's belt speeds
//! (exactly `gaitsweep optimum`'s, [`crate::optimum::compare`] with no
//! learning run; computed once per distinct set of the inputs it depends on,
//! [`OptimumCache`]), the start (the steady gait of the learner's initial
//! set-points at those speeds, from the same call), the replicate means at
//! the split's start (`early`) and end (`end`, the summary's `_late`), and
//! `t50` / `t90`: the strides after the split's ramp until the replicate
//! mean of the trailing [`WINDOW`]-stride means first closes 50 % / 90 % of
//! the gap from the start to the optimum, with a 95 % range where the
//! confidence band's sides cross. The courses are kept per job as they are
//! read from the traces, batch by batch ([`super::stream`]), never the whole
//! trace table.
//!
//! Written when the sweep traced every stride (`output.trace_every = 1`)
//! of some of its jobs and its protocol has a split phase; cells without
//! traced jobs are left out (a note says how many).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Arc;

use super::data::{Data, cmp_keys, distinct, value_column, value_text};
use super::error::ReportError;
use super::figures::{LearningCurves, Panel, Series};
use super::names::Value;
use super::plots::{MAX_PANELS, Named, Panels, Plot, per, short};
use super::select::Selection;
use super::stats::{mean_ci, t975};
use super::stream::{Values, batches};
use crate::biped::BipedModel;
use crate::config::Config;
use crate::export::columns::{ColumnDoc, of_table};
use crate::export::{Column, Table};
use crate::optimum::{OptimumError, OptimumRequest};
use crate::protocol::PhaseSpan;
use crate::sweep::store::{Manifest, Store};

/// The trailing window of a course, in strides: the summary's `_late`
/// window, so that a course's last point is about the replicate's `end`.
pub const WINDOW: usize = crate::metrics::LATE_STRIDES;

/// The fractions of the gap whose closing is timed, and their columns.
pub const FRACTIONS: [(f64, &str); 2] = [(0.5, "t50"), (0.9, "t90")];

/// The two asymmetries: the table's name, the trace's column, the summary's
/// metric prefix.
pub const ASYMMETRIES: [(&str, &str, &str); 2] =
    [("step_length", "step_length_asymmetry", "sla"), ("step_time", "step_time_asymmetry", "sta")];

/// Nelder–Mead iterations of the optimum: `gaitsweep optimum`'s default.
pub const OPTIMUM_ITERATIONS: u64 = crate::optimum::DEFAULT_MAX_ITERS;

/// The trace columns read.
const TRACE_COLUMNS: [&str; 6] =
    ["job_id", "stride", "t_start", "step_length_asymmetry", "step_time_asymmetry", "trust_region_clipped"];

/// The replicate mean of a cell's courses: `mean[k]` and its 95 % half-width
/// `half[k]` (NaN with fewer than two replicates) at stride `n = WINDOW + k`.
#[derive(Debug, Clone, PartialEq)]
pub struct Course {
    pub mean: Vec<f64>,
    pub half: Vec<f64>,
}

/// The trailing [`WINDOW`]-stride means of one replicate's asymmetry over
/// the split's settled strides `a[0..]` (stride n = 1, 2, ...): the mean of
/// strides `n - WINDOW + 1 ..= n` for n = WINDOW ..= a.len().
pub fn trailing_means(a: &[f64]) -> Vec<f64> {
    if a.len() < WINDOW {
        return Vec::new();
    }
    (WINDOW..=a.len()).map(|n| a[n - WINDOW..n].iter().sum::<f64>() / WINDOW as f64).collect()
}

/// The replicate mean course of `replicates` (each cut to the fewest
/// strides among them).
pub fn course(replicates: &[Vec<f64>]) -> Course {
    let z: Vec<Vec<f64>> = replicates.iter().map(|a| trailing_means(a)).collect();
    let len = z.iter().map(Vec::len).min().unwrap_or(0);
    let r = z.len();
    let t = if r >= 2 { t975(r - 1) } else { f64::NAN };
    let (mut mean, mut half) = (Vec::with_capacity(len), Vec::with_capacity(len));
    for k in 0..len {
        let m = z.iter().map(|v| v[k]).sum::<f64>() / r as f64;
        let var = if r >= 2 { z.iter().map(|v| (v[k] - m).powi(2)).sum::<f64>() / (r - 1) as f64 } else { f64::NAN };
        mean.push(m);
        half.push(t * (var / r as f64).sqrt());
    }
    Course { mean, half }
}

/// When a course first closes a fraction of its gap: the stride `at`, and
/// the 95 % range `low ..= high` where the band's side nearer the optimum
/// and its other side first close it (`None`: never within the split).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    pub at: Option<usize>,
    pub low: Option<usize>,
    pub high: Option<usize>,
}

/// The first strides at which `course` (and its band's sides) has closed
/// `fraction` of the gap from `start` to `optimum`: with
/// `f(n) = (m(n) - start) / (optimum - start)`, the smallest `n` with
/// `f(n) >= fraction`. No gap (or no optimum), no crossing.
pub fn crossing(course: &Course, start: f64, optimum: f64, fraction: f64) -> Crossing {
    let gap = optimum - start;
    let none = Crossing { at: None, low: None, high: None };
    if !(gap != 0.0 && gap.is_finite()) {
        return none;
    }
    let first = |shift: f64| {
        (course.mean.iter().zip(&course.half))
            .position(|(m, h)| (if shift == 0.0 { *m } else { m + shift * h } - start) / gap >= fraction)
            .map(|k| WINDOW + k)
    };
    let toward = gap.signum();
    let band = course.half.iter().all(|h| h.is_finite());
    Crossing {
        at: first(0.0),
        low: if band { first(toward) } else { None },
        high: if band { first(-toward) } else { None },
    }
}

/// The steady asymmetries (step length, step time) of the start and of the
/// optimum at a split's speeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub start: [f64; 2],
    pub optimum: [f64; 2],
}

/// The optimum's inputs, for the cache: what [`crate::optimum::compare`]
/// reads of a configuration (the walker, the settling, the initial
/// set-points) and the speeds; the learner's other settings, the noise and
/// the protocol's other phases do not change it.
fn optimum_key(config: &Config, speeds: [f64; 2]) -> String {
    let (p, how, start) = (config.walker_params(), config.analysis.settling(), config.learner.initial_set_points);
    format!("{p:?} {how:?} {start:?} {speeds:?}")
}

/// `gaitsweep optimum`'s answer at `speeds`: its `start` and `optimum`
/// asymmetries.
pub fn optimum_target(config: &Config, speeds: [f64; 2]) -> Result<Target, OptimumError> {
    let req = OptimumRequest { speeds, learn_strides: 0, seed: 1, max_iters: OPTIMUM_ITERATIONS };
    let c = crate::optimum::compare(config, &req)?;
    let o = &c.optimum.gait;
    let start = c.start.1.as_ref().map_or([f64::NAN; 2], |g| [g.step_length_asymmetry, g.step_time_asymmetry]);
    Ok(Target { start, optimum: [o.step_length_asymmetry, o.step_time_asymmetry] })
}

/// The optimum per distinct set of its inputs, computed by `find` once each.
pub struct OptimumCache<F> {
    find: F,
    found: BTreeMap<String, Result<Target, Arc<OptimumError>>>,
}

impl<F: FnMut(&Config, [f64; 2]) -> Result<Target, OptimumError>> OptimumCache<F> {
    pub fn new(find: F) -> Self {
        OptimumCache { find, found: BTreeMap::new() }
    }

    /// The target of `config` at `speeds` (or why there is none, shared by
    /// every cell of that configuration).
    pub fn get(&mut self, config: &Config, speeds: [f64; 2]) -> Result<Target, Arc<OptimumError>> {
        let key = optimum_key(config, speeds);
        if let Some(t) = self.found.get(&key) {
            return t.clone();
        }
        let t = (self.find)(config, speeds).map_err(Arc::new);
        self.found.insert(key, t.clone());
        t
    }

    /// How many distinct optima were computed.
    pub fn computed(&self) -> usize {
        self.found.len()
    }
}

/// One traced job's split, as its trace gives it.
#[derive(Debug, Clone, Default)]
struct JobSplit {
    /// `(stride, step length asymmetry, step time asymmetry, clipped)` of
    /// the settled strides of the split, as read.
    strides: Vec<(u32, f64, f64, bool)>,
}

/// A cell of the table: its key, the summary rows of its jobs, its split.
struct Cell {
    key: Vec<f64>,
    rows: Vec<usize>,
    split: PhaseSpan,
    target: Result<Target, Arc<OptimumError>>,
}

/// The convergence table of a sweep and its figure.
pub struct Convergence {
    pub table: Table,
    pub figures: Vec<Named>,
    /// The panels beyond [`MAX_PANELS`], by their names and values.
    pub left_out: Vec<String>,
}

/// The convergence table of the sweep in `data.dir`, or `None` with a note
/// why there is none.
pub fn compute(
    data: &Data,
    manifest: &Manifest,
    selection: &Selection,
    notes: &mut Vec<String>,
) -> Result<Option<Convergence>, ReportError> {
    compute_with(data, manifest, (selection, notes), &mut OptimumCache::new(optimum_target))
}

/// [`compute`] with the optima from `cache`.
pub fn compute_with<F: FnMut(&Config, [f64; 2]) -> Result<Target, OptimumError>>(
    data: &Data,
    manifest: &Manifest,
    (selection, notes): (&Selection, &mut Vec<String>),
    cache: &mut OptimumCache<F>,
) -> Result<Option<Convergence>, ReportError> {
    let path = Store::new(&data.dir).traces_path();
    if !path.exists() {
        return Ok(None);
    }
    let stored = |e: String| ReportError::StoredSpec(e);
    let mut spec = crate::sweep::spec::parse(&manifest.spec, &manifest.spec_path).map_err(|e| stored(e.to_string()))?;
    crate::sweep::spec::apply_overrides(&mut spec, &manifest.overrides).map_err(|e| stored(e.to_string()))?;
    if spec.locate.is_some() {
        // A search's jobs are its probes, not its grid's plan.
        return Ok(None);
    }
    if spec.output.trace_every != 1 {
        let k = spec.output.trace_every;
        notes.push(format!(
            "the traces keep one stride in {k} (output.trace_every = {k}): no convergence table, which needs every stride"
        ));
        return Ok(None);
    }
    let model =
        BipedModel::from_description(&manifest.base_config).map_err(|e| ReportError::BaseConfig(e.to_string()))?;
    let plan = crate::sweep::Plan::new(&spec, &model).map_err(|e| stored(e.to_string()))?;
    let Some(ids) = data.job_ids() else { return Ok(None) };
    let row_of: HashMap<&str, usize> = ids.iter().enumerate().map(|(i, id)| (id.as_str(), i)).collect();
    // Each traced job's split window, and the cells of those jobs.
    let mut windows: HashMap<String, (usize, f64, f64)> = HashMap::new();
    let mut configs: Vec<(usize, Config)> = Vec::new();
    for job in plan.jobs().filter(|j| j.traced) {
        let Some(&row) = row_of.get(job.id.as_str()) else { continue };
        let config = model.config_for(&job).map_err(|e| stored(e.to_string()))?;
        let Some(split) = config.protocol.spans().into_iter().find(PhaseSpan::is_split) else { continue };
        windows.insert(job.id.clone(), (row, split.ramp_end, split.end));
        configs.push((row, config));
    }
    if configs.is_empty() {
        notes.push("no traced job walks a split phase: no convergence table".into());
        return Ok(None);
    }
    let splits = read_splits(&path, &windows)?;
    let keys = distinct(configs.iter().map(|(row, _)| data.key(*row, &|_| false)).collect());
    let mut cells = Vec::new();
    for key in keys {
        let members: Vec<&(usize, Config)> =
            configs.iter().filter(|(row, _)| cmp_keys(&data.key(*row, &|_| false), &key).is_eq()).collect();
        let config = &members[0].1;
        let split = config.protocol.spans().into_iter().find(PhaseSpan::is_split).expect("a split phase, as above");
        let target = cache.get(config, [split.belt1, split.belt2]);
        if let Err(why) = &target {
            notes.push(format!("convergence: no optimum at belts {} / {}: {why}", split.belt1, split.belt2));
        }
        cells.push(Cell { key, rows: members.iter().map(|(row, _)| *row).collect(), split, target });
    }
    let untraced = distinct((0..data.rows).map(|i| data.key(i, &|_| false)).collect()).len() - cells.len();
    if untraced > 0 {
        notes.push(format!("convergence: {untraced} cells without traced jobs are not in the table"));
    }
    let rows: Vec<(usize, usize)> =
        (0..cells.len()).flat_map(|c| (0..ASYMMETRIES.len()).map(move |a| (c, a))).collect();
    let keys: Vec<&[f64]> = rows.iter().map(|(c, _)| cells[*c].key.as_slice()).collect();
    let measured: Vec<Measured> = rows.iter().map(|(c, a)| measure(data, &cells[*c], *a, &splits)).collect();
    let asymmetries: Vec<usize> = rows.iter().map(|(_, a)| *a).collect();
    let table = build(&data.swept, &data.labels, &keys, &asymmetries, &measured);
    let (figures, panels) = figures(data, selection, &keys, &asymmetries, &measured);
    notes.extend(panels.note("convergence"));
    Ok(Some(Convergence { table, figures, left_out: panels.left_out }))
}

/// Strides between the figures' points.
const FIGURE_STEP: usize = 10;

/// The swept column whose values are a figure's series.
const RATE: &str = "learner.learning_rate";

/// The distance of each cell's replicate mean to its optimum over the
/// split's strides, one figure per combination of the swept values other
/// than the learning rate (every one up to [`MAX_PANELS`], in the table's
/// order, named by its values; the rest listed): step length above, step
/// time below, one series per learning rate.
fn figures(
    data: &Data,
    selection: &Selection,
    keys: &[&[f64]],
    asymmetries: &[usize],
    measured: &[Measured],
) -> (Vec<Named>, Panels) {
    let rate = data.swept.iter().position(|c| c == RATE);
    let others: Vec<usize> = (0..data.swept.len()).filter(|&j| Some(j) != rate).collect();
    let group = |k: &[f64]| others.iter().map(|&j| k[j]).collect::<Vec<f64>>();
    let groups = distinct(keys.iter().map(|k| group(k)).collect());
    let varying: Vec<usize> =
        (0..others.len()).filter(|&g| groups.iter().any(|k| k[g].total_cmp(&groups[0][g]).is_ne())).collect();
    let columns: Vec<&str> = others.iter().map(|&j| data.swept[j].as_str()).collect();
    let values: Vec<Vec<Value>> =
        groups.iter().map(|g| columns.iter().zip(g).map(|(c, x)| data.name_value(c, *x)).collect()).collect();
    let words: Vec<String> = (groups.iter())
        .map(|g| {
            let pairs =
                columns.iter().zip(g).map(|(c, x)| format!("{} = {}", short(c), value_text(&data.labels, c, *x)));
            pairs.collect::<Vec<_>>().join(", ")
        })
        .collect();
    let chosen = |k: usize| selection.passes_all(&columns, &groups[k]);
    let panels = Panels::choose(&["convergence".to_string()], &columns, &values, &words, (&chosen, MAX_PANELS));
    let mut out = Vec::new();
    for (g, stem) in panels.drawn.iter().map(|&k| &groups[k]).zip(&panels.stems) {
        let rows: Vec<usize> = (0..keys.len()).filter(|&i| cmp_keys(&group(keys[i]), g).is_eq()).collect();
        let series_label = |i: usize| match rate {
            Some(j) => format!("α = {}", value_text(&data.labels, RATE, keys[i][j])),
            None => "all jobs".to_string(),
        };
        let panel = |a: usize, y_label: &str| Panel {
            y_label: y_label.into(),
            series: (rows.iter().copied())
                .filter(|&i| asymmetries[i] == a)
                .filter(|&i| rate.is_none_or(|j| selection.passes(RATE, keys[i][j])))
                .map(|i| {
                    let m = &measured[i];
                    let points: Vec<usize> = (0..m.course.mean.len()).step_by(FIGURE_STEP).collect();
                    Series {
                        label: series_label(i),
                        x: points.iter().map(|&k| (WINDOW + k) as f64).collect(),
                        y: points.iter().map(|&k| (m.course.mean[k] - m.optimum).abs()).collect(),
                        y_low: None,
                        y_high: None,
                        ..Default::default()
                    }
                })
                .collect(),
        };
        let names: Vec<String> = (varying.iter())
            .map(|&v| {
                let c = &data.swept[others[v]];
                format!("{} = {}", short(c), value_text(&data.labels, c, g[v]))
            })
            .collect();
        let of = if names.is_empty() { String::new() } else { format!(", {}", names.join(", ")) };
        let curves = LearningCurves {
            title: format!("Distance to the steady-state optimum over the split ({WINDOW}-stride means{of})"),
            x_label: "strides after the split's ramp".into(),
            top: panel(0, "|step length asymmetry - optimum|"),
            bottom: panel(1, "|step time asymmetry - optimum|"),
            phases: Vec::new(),
            ..Default::default()
        };
        let counts = per(rows.iter().map(|&i| measured[i].replicates), "replicates", "curve (their mean)");
        out.push(Named::new(stem[0].clone(), "Convergence", Plot::Curves(curves), counts));
    }
    (out, panels)
}

/// Reads the settled split strides of the jobs in `windows` (job id ->
/// summary row, ramp end, end), batch by batch.
fn read_splits(
    path: &Path,
    windows: &HashMap<String, (usize, f64, f64)>,
) -> Result<HashMap<usize, JobSplit>, ReportError> {
    let mut out: HashMap<usize, JobSplit> = HashMap::new();
    let columns: Vec<String> = TRACE_COLUMNS.iter().map(|c| c.to_string()).collect();
    let unreadable = |source| ReportError::Unreadable { path: path.to_path_buf(), source };
    batches(path, &columns, |b: &[Values]| {
        let Values::Str(ids) = &b[0] else {
            return Err(std::io::Error::other("column `job_id` is not text"));
        };
        for i in 0..b[0].len() {
            let Some(&(row, from, until)) = windows.get(ids.value(i)) else { continue };
            let t = b[2].number(i);
            if t >= from && t < until {
                let stride = b[1].number(i) as u32;
                out.entry(row).or_default().strides.push((
                    stride,
                    b[3].number(i),
                    b[4].number(i),
                    b[5].number(i) == 1.0,
                ));
            }
        }
        Ok(())
    })
    .map_err(unreadable)?;
    for s in out.values_mut() {
        s.strides.sort_by_key(|x| x.0);
    }
    Ok(out)
}

/// The table of `measured` rows, the swept values `keys` and asymmetries
/// (by their place in [`ASYMMETRIES`]) given.
fn build(
    swept: &[String],
    labels: &super::data::Labels,
    keys: &[&[f64]],
    asymmetries: &[usize],
    measured: &[Measured],
) -> Table {
    let mut t = Table::default();
    for (j, name) in swept.iter().enumerate() {
        t.push(name.clone(), value_column(labels, name, keys.iter().map(|k| k[j])));
    }
    t.push("asymmetry", Column::Str(asymmetries.iter().map(|a| ASYMMETRIES[*a].0.to_string()).collect()));
    let int = |f: fn(&Measured) -> usize| Column::I64(measured.iter().map(|m| f(m) as i64).collect());
    let float = |f: &dyn Fn(&Measured) -> f64| Column::F64(measured.iter().map(f).collect());
    let stride = |x: Option<usize>| x.map_or(f64::NAN, |n| n as f64);
    t.push("replicates", int(|m| m.replicates));
    t.push("left_out", int(|m| m.left_out));
    t.push("strides", int(|m| m.strides));
    t.push("optimum", float(&|m| m.optimum));
    t.push("start", float(&|m| m.start));
    for (name, get) in [("early", 0usize), ("end", 1)] {
        t.push(name, float(&|m| [m.early, m.end][get].mean));
        t.push(format!("{name}_low"), float(&|m| [m.early, m.end][get].low()));
        t.push(format!("{name}_high"), float(&|m| [m.early, m.end][get].high()));
    }
    let gap = |m: &Measured| m.optimum - m.start;
    t.push("closed_at_end", float(&|m| (m.end.mean - m.start) / gap(m)));
    t.push("distance_start", float(&|m| gap(m).abs()));
    t.push("distance_end", float(&|m| (m.end.mean - m.optimum).abs()));
    for (k, (_, name)) in FRACTIONS.iter().enumerate() {
        t.push(*name, float(&|m| stride(m.crossings[k].at)));
        t.push(format!("{name}_low"), float(&|m| stride(m.crossings[k].low)));
        t.push(format!("{name}_high"), float(&|m| stride(m.crossings[k].high)));
    }
    t.push("trust_region_clipped", float(&|m| m.clipped));
    t
}

/// One row's numbers.
struct Measured {
    replicates: usize,
    left_out: usize,
    strides: usize,
    optimum: f64,
    start: f64,
    early: super::stats::MeanCi,
    end: super::stats::MeanCi,
    crossings: [Crossing; 2],
    clipped: f64,
    course: Course,
}

/// The numbers of asymmetry `a` in `cell`: its ok jobs with a traced split.
fn measure(data: &Data, cell: &Cell, a: usize, splits: &HashMap<usize, JobSplit>) -> Measured {
    let used: Vec<usize> = cell
        .rows
        .iter()
        .copied()
        .filter(|r| data.ok[*r] && splits.get(r).is_some_and(|s| !s.strides.is_empty()))
        .collect();
    let pick = |x: &(u32, f64, f64, bool)| if a == 0 { x.1 } else { x.2 };
    let courses: Vec<Vec<f64>> = used.iter().map(|r| splits[r].strides.iter().map(pick).collect()).collect();
    let c = course(&courses);
    let (start, optimum) = match &cell.target {
        Ok(t) => (t.start[a], t.optimum[a]),
        Err(_) => (f64::NAN, f64::NAN),
    };
    let summary = |metric: &str| {
        let col = data.col(&format!("{}.{}_{metric}", cell.split.label, ASYMMETRIES[a].2));
        mean_ci(used.iter().map(|&r| col[r]))
    };
    let clipped = used.iter().map(|r| {
        let s = &splits[r].strides;
        s.iter().filter(|x| x.3).count() as f64 / s.len() as f64
    });
    Measured {
        replicates: used.len(),
        left_out: cell.rows.len() - used.len(),
        strides: courses.iter().map(Vec::len).min().unwrap_or(0),
        optimum,
        start,
        early: summary("early"),
        end: summary("late"),
        crossings: FRACTIONS.map(|(q, _)| crossing(&c, start, optimum, q)),
        clipped: if used.is_empty() { f64::NAN } else { clipped.sum::<f64>() / used.len() as f64 },
        course: c,
    }
}

/// The table's columns, as written: the swept columns, then the table
/// built on no rows.
pub fn columns() -> Vec<ColumnDoc> {
    let mut docs = vec![ColumnDoc::family("<swept path>", &super::data::VALUE_TYPES)];
    docs.extend(of_table(&build(&[], &super::data::Labels::new(), &[], &[], &[])));
    docs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `R = 3` replicates of `a(n) = s + (o - s)(1 - exp(-n / tau)) + c_r`,
    /// `c_r = (-eps, 0, +eps)`, over `len` strides.
    fn exponential(s: f64, o: f64, tau: f64, eps: f64, len: usize) -> Vec<Vec<f64>> {
        [-eps, 0.0, eps]
            .iter()
            .map(|c| (1..=len).map(|n| s + (o - s) * (1.0 - (-(n as f64) / tau).exp()) + c).collect())
            .collect()
    }

    /// The closed form of the trailing mean's crossing: the smallest n with
    /// `1 - e^{-n/tau} (e^{W/tau} - 1) / (W (e^{1/tau} - 1)) >= q`.
    fn closed_form(tau: f64, q: f64) -> usize {
        let w = WINDOW as f64;
        let k = ((w / tau).exp() - 1.0) / (w * ((1.0 / tau).exp() - 1.0));
        (WINDOW..).find(|&n| 1.0 - (-(n as f64) / tau).exp() * k >= q).unwrap()
    }

    #[test]
    fn an_exponential_course_closes_its_gap_when_the_closed_form_says() {
        assert_eq!((closed_form(100.0, 0.5), closed_form(100.0, 0.9)), (95, 256));
        for (s, o) in [(-0.16, 0.27), (0.36, 0.34)] {
            let c = course(&exponential(s, o, 100.0, 0.0, 1000));
            for (q, want) in [(0.5, 95), (0.9, 256)] {
                let x = crossing(&c, s, o, q);
                assert_eq!(x.at, Some(want), "{s} -> {o}, q = {q}");
                // No spread between replicates: the band is the mean.
                assert_eq!((x.low, x.high), (Some(want), Some(want)));
            }
        }
    }

    #[test]
    fn the_band_brackets_the_crossing_and_collapses_onto_it() {
        let (s, o) = (-0.16, 0.27);
        let mut widths = Vec::new();
        for eps in [0.05, 0.01, 1e-4] {
            let c = course(&exponential(s, o, 100.0, eps, 1000));
            let x = crossing(&c, s, o, 0.5);
            assert_eq!(x.at, Some(95), "the replicates' offsets cancel in the mean");
            let (low, high) = (x.low.unwrap(), x.high.unwrap());
            assert!(low <= 95 && 95 <= high, "{low} {high}");
            widths.push(high - low);
        }
        assert!(widths[0] > widths[1] && widths[1] > widths[2] && widths[2] <= 1, "{widths:?}");
        // With the optimum below the start the band's upper side is the nearer one.
        let c = course(&exponential(0.36, 0.2, 100.0, 0.01, 1000));
        let x = crossing(&c, 0.36, 0.2, 0.5);
        assert!(x.low.unwrap() <= 95 && x.high.unwrap() >= 95 && x.low < x.high, "{x:?}");
    }

    #[test]
    fn a_course_that_stops_short_or_moves_away_never_crosses() {
        // Closes 80 % at most: t50 but no t90.
        let short: Vec<Vec<f64>> = exponential(0.0, 0.8, 50.0, 0.0, 800);
        let c = course(&short);
        assert!(crossing(&c, 0.0, 1.0, 0.5).at.is_some());
        assert_eq!(crossing(&c, 0.0, 1.0, 0.9), Crossing { at: None, low: None, high: None });
        // Away from the optimum: no crossing.
        let away = course(&exponential(0.0, -0.3, 100.0, 0.01, 800));
        assert_eq!(crossing(&away, 0.0, 0.3, 0.5).at, None);
        // No gap: nothing to close.
        assert_eq!(crossing(&away, 0.3, 0.3, 0.5).at, None);
        // One replicate: a crossing but no band.
        let one = course(&exponential(0.0, 1.0, 100.0, 0.0, 800)[..1]);
        assert_eq!(crossing(&one, 0.0, 1.0, 0.5), Crossing { at: Some(95), low: None, high: None });
    }

    #[test]
    fn courses_are_cut_to_the_fewest_strides_and_start_at_the_window() {
        assert!(trailing_means(&[1.0; WINDOW - 1]).is_empty());
        let a: Vec<f64> = (1..=60).map(f64::from).collect();
        let z = trailing_means(&a);
        assert_eq!((z.len(), z[0], z[10]), (11, 25.5, 35.5));
        let c = course(&[a.clone(), a[..55].to_vec()]);
        assert_eq!(c.mean.len(), 6);
        assert_eq!(c.half, vec![0.0; 6]);
    }

    #[test]
    fn the_cache_computes_one_optimum_per_distinct_input() {
        let mut calls = 0;
        let mut cache = OptimumCache::new(|_: &Config, speeds: [f64; 2]| {
            calls += 1;
            Ok(Target { start: [speeds[0], 0.0], optimum: [speeds[1], 0.0] })
        });
        let base = Config::default();
        let mut other_rate = base.clone();
        other_rate.learner.learning_rate = 3e-4;
        other_rate.learner.trust_region = 0.0;
        other_rate.noise.motor_unresolved = 1e-3;
        let mut other_objective = base.clone();
        other_objective.objective.energy_weight = 1.0;
        for c in [&base, &other_rate, &base, &other_objective, &other_rate] {
            cache.get(c, [-0.5, -0.25]).unwrap();
        }
        cache.get(&base, [-0.5, -0.3]).unwrap();
        assert_eq!(cache.computed(), 3);
        drop(cache);
        assert_eq!(
            calls, 3,
            "the learner's and the noise's settings share an optimum; the objective and speeds do not"
        );
    }

    #[test]
    fn the_target_is_the_optimum_commands_answer() {
        let c = Config::default();
        let req = OptimumRequest { speeds: [-0.5, -0.25], learn_strides: 0, seed: 1, max_iters: OPTIMUM_ITERATIONS };
        let want = crate::optimum::compare(&c, &req).unwrap();
        let t = optimum_target(&c, [-0.5, -0.25]).unwrap();
        assert_eq!(t.optimum[0].to_bits(), want.optimum.gait.step_length_asymmetry.to_bits());
        assert_eq!(t.optimum[1].to_bits(), want.optimum.gait.step_time_asymmetry.to_bits());
        let start = want.start.1.unwrap();
        assert_eq!(t.start, [start.step_length_asymmetry, start.step_time_asymmetry]);
    }
}
