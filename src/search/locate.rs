//! `gaitsweep locate`: per cell of the `[grid]` / `[[zip]]` axes, the level
//! of the `[locate]` axis where the measure crosses its target
//! (docs/model.md §14, the half-learning level of learning under the
//! unresolved noise of §6), found in rounds of probes on the sweep engine.
//!
//! What this uses of the engine, and nothing else: `Plan::new` once, for
//! the cells (their canonical values and multipliers); `job_id` and
//! `replicate_seed` for every probe job (so a probe is the job a grid with
//! that value would have); the folder claim, manifest and journal
//! (`PartWriter`) of the store; the engine's `merge` (sorted by job id,
//! with the platforms' metadata); and [`run::execute`], the executor,
//! handed each round's job list (the planned cells are never run). Every result is read back from
//! the store before a decision, so that a resumed search decides on the
//! same (journaled) values as an uninterrupted one.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use super::probe::{Batch, Estimate, Next, Outcome, Probe, assess, first_round};
use super::spec::{LEARNING, LocateSpec, LocateSpecError};
use crate::diagnostics::{did_you_mean, nearest};
use crate::export::columns::ColumnDoc;
use crate::export::write_parquet;
use crate::sweep::merge::{MergeReport, Wanted, merge};
use crate::sweep::plan::{job_id, replicate_seed};
use crate::sweep::platforms::{check_parts, merged_metadata};
use crate::sweep::run::{RunError, RunOptions, check_threads, claim_folder, execute, manifest, summary_schema};
use crate::sweep::spec::apply_overrides;
use crate::sweep::store::{Manifest, PartWriter, Store, StoreError, table_metadata};
use crate::sweep::{
    Blame, Cell, ColumnKind, ColumnSpec, JobSpec, LoadedSpec, Located, Model, ModelError, Plan, PlanError, Shard,
    cell_of, kind_of, rows_to_table,
};

/// Why a search cannot run or stopped: one variant per cause.
#[derive(Debug, thiserror::Error)]
pub enum LocateError {
    #[error(transparent)]
    Spec(#[from] Located<LocateSpecError>),
    #[error(transparent)]
    Plan(#[from] Located<PlanError>),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The model refuses a probed value of the searched axis.
    #[error("{origin}: locate.axis `{path}` = {value}: {source}")]
    Refused { origin: String, path: String, value: f64, source: ModelError },
    #[error("{origin}: locate.multiples_of `{of}` is not a numeric setting or swept axis")]
    MultiplesOf { origin: String, of: String },
    #[error(
        "{origin}: locate.measure = \"{measure}\": not a numeric summary column{}; use \"learning\" or a column such as \
         {example}", did_you_mean(.nearest.as_deref())
    )]
    UnknownMeasure { origin: String, measure: String, nearest: Option<String>, example: String },
    /// The model has no learning measure for these columns (its message says why).
    #[error("{origin}: locate.measure = \"learning\": {source}")]
    NoLearning { origin: String, source: ModelError },
    #[error("cannot write {path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// `merge` of a search's folder whose search has not finished: which
    /// probes it plans next depends on results it does not have yet.
    #[error(
        "{dir}: the search in this folder has not finished ({missing} probe jobs of its round {round} have no \
         results), so which jobs it plans is not known yet; finish it with `gaitsweep locate {spec} --out {dir}`, \
         which merges when done"
    )]
    Unfinished { dir: String, spec: String, round: usize, missing: usize },
}

impl Blame for LocateError {
    fn is_input(&self) -> bool {
        match self {
            LocateError::Plan(e) => e.is_input(),
            LocateError::Run(e) => e.is_input(),
            LocateError::Store(e) => e.is_input(),
            LocateError::Io { .. } | LocateError::Unfinished { .. } => false,
            LocateError::Spec(_)
            | LocateError::Refused { .. }
            | LocateError::MultiplesOf { .. }
            | LocateError::UnknownMeasure { .. }
            | LocateError::NoLearning { .. } => true,
        }
    }
}

/// Options of `gaitsweep locate`.
#[derive(Debug, Clone)]
pub struct LocateOptions {
    pub out: PathBuf,
    pub threads: usize,
    pub fresh: bool,
}

/// One cell's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Threshold {
    /// The cell's swept values and multipliers.
    pub assignments: Vec<(String, toml::Value)>,
    pub multipliers: Vec<(String, f64)>,
    pub estimate: Estimate,
    pub outcome: Outcome,
    /// Levels probed (level 0 included) and jobs used.
    pub probes: usize,
    pub jobs: usize,
}

/// What a search did.
#[derive(Debug, Clone)]
pub struct LocateReport {
    /// Per cell, in the plan's order (empty if interrupted).
    pub thresholds: Vec<Threshold>,
    pub rounds: usize,
    /// Jobs of the search, those found done already, and those run now.
    pub jobs: usize,
    pub already_done: usize,
    pub ran: usize,
    pub interrupted: bool,
    pub wall_seconds: f64,
}

/// What is read of each job's row: where its status and measure are.
enum Reading {
    /// The model's learning measure ([`Model::learning`]): the difference
    /// of two columns (minuend, subtrahend).
    Learning(usize, usize),
    Column(usize),
}

/// A cell of the search: its values, and its probe jobs (level, replicate, job id) in the order planned.
struct CellSearch {
    assignments: Vec<(String, toml::Value)>,
    multipliers: Vec<(String, f64)>,
    jobs: Vec<(f64, u32, String)>,
    next: Vec<Batch>,
    done: Option<(Estimate, Outcome)>,
}

/// What the rounds share: the spec, the model, the probes' plan and the store.
struct Search<'a> {
    origin: String,
    locate: LocateSpec,
    model: &'a dyn Model,
    plan: Plan<'a>,
    reading: Reading,
    status_at: usize,
    /// The column kind of the searched axis's values.
    axis_kind: Option<ColumnKind>,
}

/// Runs (or resumes) the search of `loaded` into `opts.out`: writes
/// `thresholds.parquet`, `summary.parquet` (every probe job) and the
/// sweep's metadata once every cell is done. `stop` stops it cleanly.
pub fn locate(
    loaded: &LoadedSpec,
    model: &dyn Model,
    opts: &LocateOptions,
    on_round: &mut dyn FnMut(usize, usize, usize),
    stop: &AtomicBool,
) -> Result<LocateReport, LocateError> {
    let started = Instant::now();
    check_threads(opts.threads)?;
    let (search, mut cells) = Search::new(loaded, model)?;
    let store = Store::new(&opts.out);
    let m = search.manifest(loaded);
    let (_locks, stored) =
        claim_folder(&store, &m, opts.fresh, Shard::ALL, || store.read_stored(&m.schema)).map_err(LocateError::Run)?;
    let mut rows: HashMap<String, Vec<Cell>> = stored.rows.into_iter().map(|r| (r.id, r.row)).collect();
    let stem = format!("locate-p{}-{}", std::process::id(), nanos());
    let mut writer = PartWriter::new(&store, stem, m.schema.clone());
    let run_opts = RunOptions {
        out: opts.out.clone(),
        threads: opts.threads,
        shard: Shard::ALL,
        fresh: false,
        yes: true,
        max_jobs: None,
    };
    let mut report = LocateReport {
        thresholds: Vec::new(),
        rounds: 0,
        jobs: 0,
        already_done: 0,
        ran: 0,
        interrupted: false,
        wall_seconds: 0.0,
    };
    while cells.iter().any(|c| c.done.is_none()) {
        let jobs = search.round_jobs(&mut cells)?;
        let pending: Vec<&JobSpec> = jobs.iter().filter(|j| !rows.contains_key(&j.id)).collect();
        report.already_done += jobs.len() - pending.len();
        let ran = execute(&search.plan, model, &store, &run_opts, &pending, &mut writer, stop)?;
        report.ran += ran.ran;
        if ran.interrupted {
            report.interrupted = true;
            break;
        }
        if !pending.is_empty() {
            rows = store.read_stored(&m.schema)?.rows.into_iter().map(|r| (r.id, r.row)).collect();
        }
        report.rounds += 1;
        for c in cells.iter_mut().filter(|c| c.done.is_none()) {
            search.assess(c, &rows);
        }
        on_round(report.rounds, jobs.len(), cells.iter().filter(|c| c.done.is_none()).count());
    }
    writer.compact()?;
    if !report.interrupted {
        let ids: Vec<String> = cells.iter().flat_map(CellSearch::ids).collect();
        let m = Manifest { jobs: ids.len(), ..m };
        store.write_manifest(&m)?;
        merge(&store, &m, &Wanted::ids(&ids))?;
        report.jobs = ids.len();
        report.thresholds = cells.into_iter().map(CellSearch::threshold).collect();
        write_thresholds(&store, &m, &search, &report.thresholds)?;
    }
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// `gaitsweep merge DIR` of a search's folder: the summary of exactly the
/// probe jobs its search planned, and its thresholds, as the search wrote
/// them. The probes are found by replaying the search on the folder's
/// stored results (each round's levels are a function of the results
/// before it, [`assess`]), so a merge neither drops a probe (the cells of
/// the `[grid]` alone are not the jobs of a search) nor adopts a job the
/// search did not plan. Refuses a search that has not finished.
pub fn merge_search(store: &Store, m: &Manifest, model: &dyn Model) -> Result<MergeReport, LocateError> {
    let mut spec = crate::sweep::spec::parse(&m.spec, &m.spec_path).map_err(RunError::Spec)?;
    apply_overrides(&mut spec, &m.overrides).map_err(RunError::Spec)?;
    let loaded =
        LoadedSpec { spec, path: m.spec_path.clone().into(), text: m.spec.clone(), overrides: m.overrides.clone() };
    let (search, mut cells) = Search::new(&loaded, model)?;
    let rows: HashMap<String, Vec<Cell>> =
        store.read_stored(&m.schema)?.rows.into_iter().map(|r| (r.id, r.row)).collect();
    let mut round = 0;
    while cells.iter().any(|c| c.done.is_none()) {
        let jobs = search.round_jobs(&mut cells)?;
        let missing = jobs.iter().filter(|j| !rows.contains_key(&j.id)).count();
        if missing > 0 {
            let (dir, spec) = (store.dir.display().to_string(), m.spec_path.clone());
            return Err(LocateError::Unfinished { dir, spec, round, missing });
        }
        round += 1;
        for c in cells.iter_mut().filter(|c| c.done.is_none()) {
            search.assess(c, &rows);
        }
    }
    let ids: Vec<String> = cells.iter().flat_map(CellSearch::ids).collect();
    let merged = merge(store, m, &Wanted::ids(&ids))?;
    let thresholds: Vec<Threshold> = cells.into_iter().map(CellSearch::threshold).collect();
    write_thresholds(store, m, &search, &thresholds)?;
    Ok(merged)
}

fn nanos() -> u128 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos())
}

impl<'a> Search<'a> {
    /// The folder's manifest: the sweep's, with the searched axis among the
    /// swept paths (typed by its values) and no planned job count until the
    /// search is done.
    fn manifest(&self, loaded: &LoadedSpec) -> Manifest {
        let mut m = manifest(loaded, &self.plan, self.model);
        m.jobs = 0;
        if let (Some(kind), Some(c)) = (self.axis_kind, m.schema.iter_mut().find(|c| c.name == self.locate.axis)) {
            c.kind = kind;
        }
        m
    }

    /// The search of `loaded`: its `[locate]` table checked, its cells
    /// planned, the measure found among the model's columns, and the plan
    /// of its probes (the cells' swept paths, then the searched one).
    fn new(loaded: &LoadedSpec, model: &'a dyn Model) -> Result<(Search<'a>, Vec<CellSearch>), LocateError> {
        let origin = loaded.path.display().to_string();
        let locate = LocateSpec::of(&loaded.spec).map_err(|e| Located::new(&origin, e))?;
        let mut one = loaded.spec.clone();
        one.replicates = 1;
        let mut plan = Plan::new(&one, model).map_err(|e| Located::new(&origin, e))?;
        let cells: Vec<CellSearch> = (0..plan.cells())
            .map(|c| {
                let (assignments, multipliers) = plan.cell(c);
                CellSearch { assignments, multipliers, jobs: Vec::new(), next: first_round(&locate), done: None }
            })
            .collect();
        plan.swept.push(locate.axis.clone());
        if let Some(of) = &locate.multiples_of {
            plan.multiple_paths.push((locate.axis.clone(), of.clone()));
        }
        plan.replicates = locate.replicates;
        plan.trace_every = 1;
        let columns = model.columns();
        let offset = summary_schema(&plan, model).len() - columns.len();
        let reading = reading(&origin, &locate.measure, model, &columns, offset)?;
        let mut search = Search { origin, locate, model, plan, reading, status_at: offset - 3, axis_kind: None };
        // Every cell's values at level 0 and both bounds are checked before anything is written.
        for c in &cells {
            for level in [0.0, search.locate.low, search.locate.high] {
                search.job(c, level, 0)?;
            }
        }
        // The first cell's job at level 0 types the searched axis's column
        // (the plan's cells do not hold it).
        let template = search.job(&cells[0], 0.0, 0)?;
        search.axis_kind = template.assignments.iter().find(|(p, _)| *p == search.locate.axis).map(|(_, v)| kind_of(v));
        Ok((search, cells))
    }

    /// The probe job of `cell` at `level`, replicate `r`.
    fn job(&self, cell: &CellSearch, level: f64, r: u32) -> Result<JobSpec, LocateError> {
        let path = &self.locate.axis;
        let mut assignments = cell.assignments.clone();
        let mut multipliers = cell.multipliers.clone();
        let value = match &self.locate.multiples_of {
            None => level,
            Some(of) => {
                let reference = assignments
                    .iter()
                    .find(|(p, _)| p == of)
                    .map(|(_, v)| v.clone())
                    .or_else(|| self.model.base_value(of))
                    .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
                let reference = reference
                    .ok_or_else(|| LocateError::MultiplesOf { origin: self.origin.clone(), of: of.clone() })?;
                multipliers.push((path.clone(), level));
                level * reference
            }
        };
        let refused = |source| LocateError::Refused { origin: self.origin.clone(), path: path.clone(), value, source };
        let canonical = self.model.canonical(path, &toml::Value::Float(value)).map_err(refused)?;
        assignments.push((path.clone(), canonical));
        Ok(JobSpec {
            index: 0,
            id: job_id(&assignments, r),
            replicate: r,
            seed: replicate_seed(self.plan.master_seed, r),
            assignments,
            multipliers,
            traced: false,
            design_row: None,
        })
    }

    /// The jobs of this round: every unfinished cell's next batches, each
    /// level with its replicates (recorded as the cell's probe jobs).
    fn round_jobs(&self, cells: &mut [CellSearch]) -> Result<Vec<JobSpec>, LocateError> {
        let mut jobs = Vec::new();
        for c in cells.iter_mut().filter(|c| c.done.is_none()) {
            for batch in std::mem::take(&mut c.next) {
                for r in batch.replicates {
                    let job = self.job(c, batch.level, r)?;
                    c.jobs.push((batch.level, r, job.id.clone()));
                    jobs.push(job);
                }
            }
        }
        for (i, j) in jobs.iter_mut().enumerate() {
            j.index = i;
        }
        Ok(jobs)
    }

    /// The measure of one stored job: NaN unless it ended ok with a finite value.
    fn value(&self, row: Option<&Vec<Cell>>) -> f64 {
        let Some(row) = row else { return f64::NAN };
        if !matches!(&row[self.status_at], Cell::Str(s) if s == "ok") {
            return f64::NAN;
        }
        let number = |i: usize| match row[i] {
            Cell::F64(x) => x,
            Cell::I64(x) => x as f64,
            _ => f64::NAN,
        };
        match self.reading {
            Reading::Learning(late, early) => number(late) - number(early),
            Reading::Column(i) => number(i),
        }
    }

    /// Reads the cell's probes from `rows` (one per level, level 0 the
    /// reference) and decides its next round.
    fn assess(&self, cell: &mut CellSearch, rows: &HashMap<String, Vec<Cell>>) {
        let mut reference = Probe { level: 0.0, replicates: Vec::new(), values: Vec::new() };
        let mut probes: Vec<Probe> = Vec::new();
        for (level, r, id) in &cell.jobs {
            let p = if *level == 0.0 {
                &mut reference
            } else if let Some(i) = probes.iter().position(|p| p.level == *level) {
                &mut probes[i]
            } else {
                probes.push(Probe { level: *level, replicates: Vec::new(), values: Vec::new() });
                probes.last_mut().expect("pushed")
            };
            p.replicates.push(*r);
            p.values.push(self.value(rows.get(id)));
        }
        match assess(&self.locate, &reference, &probes, cell.jobs.len()) {
            (_, Next::Probe(batches)) => cell.next = batches,
            (estimate, Next::Done(outcome)) => cell.done = Some((estimate, outcome)),
        }
    }
}

impl CellSearch {
    fn threshold(self) -> Threshold {
        let (estimate, outcome) = self.done.expect("every cell is done");
        let mut levels: Vec<u64> = self.jobs.iter().map(|(l, _, _)| l.to_bits()).collect();
        levels.sort_unstable();
        levels.dedup();
        Threshold {
            assignments: self.assignments,
            multipliers: self.multipliers,
            estimate,
            outcome,
            probes: levels.len(),
            jobs: self.jobs.len(),
        }
    }

    /// The ids of the cell's probe jobs, in the order planned.
    fn ids(&self) -> impl Iterator<Item = String> + '_ {
        self.jobs.iter().map(|(_, _, id)| id.clone())
    }
}

/// Where the measure is in a summary row (`offset`: the model's first
/// column, `columns` the model's).
fn reading(
    origin: &str,
    measure: &str,
    model: &dyn Model,
    columns: &[ColumnSpec],
    offset: usize,
) -> Result<Reading, LocateError> {
    let at = |name: &str| columns.iter().position(|c| c.name == name).map(|i| i + offset);
    if measure == LEARNING {
        let no = |source| LocateError::NoLearning { origin: origin.to_string(), source };
        let d = model.learning(columns).map_err(no)?;
        return match (at(&d.minuend), at(&d.subtrahend)) {
            (Some(minuend), Some(subtrahend)) => Ok(Reading::Learning(minuend, subtrahend)),
            _ => Err(no(format!(
                "the model's learning measure reads {} and {}, not among its columns",
                d.minuend, d.subtrahend
            )
            .into())),
        };
    }
    let numeric: Vec<&str> = columns
        .iter()
        .filter(|c| matches!(c.kind, ColumnKind::F64 | ColumnKind::I64))
        .map(|c| c.name.as_str())
        .collect();
    match numeric.iter().position(|n| *n == measure) {
        Some(_) => Ok(Reading::Column(at(measure).expect("listed"))),
        None => Err(LocateError::UnknownMeasure {
            origin: origin.to_string(),
            measure: measure.to_string(),
            nearest: nearest(measure, numeric.iter().copied()).map(str::to_string),
            example: model.example_measure(&numeric).unwrap_or("y").to_string(),
        }),
    }
}

/// The columns of `thresholds.parquet` after the cell's: the answer, in
/// the order each row writes it.
const ANSWER_COLUMNS: [(&str, ColumnKind); 6] = [
    ("level", ColumnKind::F64),
    ("level_low", ColumnKind::F64),
    ("level_high", ColumnKind::F64),
    ("status", ColumnKind::Str),
    ("probes", ColumnKind::I64),
    ("jobs", ColumnKind::I64),
];

/// The columns of `thresholds.parquet` as the guide lists them: the cell's
/// swept paths (of any setting's type) and multipliers, then the answer.
pub fn threshold_columns() -> Vec<ColumnDoc> {
    let mut out = vec![
        ColumnDoc::family("<swept path>", &ColumnKind::SETTINGS.map(ColumnKind::data_type)),
        ColumnDoc::new("<path>/<of>", ColumnKind::F64.data_type()),
    ];
    out.extend(ANSWER_COLUMNS.map(|(n, k)| ColumnDoc::new(n, k.data_type())));
    out
}

/// The columns of `thresholds.parquet`: the cells' swept paths and
/// multipliers, then the answer.
fn threshold_schema(search: &Search, first: &Threshold) -> Vec<ColumnSpec> {
    let mut s: Vec<ColumnSpec> =
        first.assignments.iter().map(|(p, v)| ColumnSpec::new(p.clone(), kind_of(v))).collect();
    s.extend(first.multipliers.iter().map(|(p, _)| {
        let of = search.plan.multiple_paths.iter().find(|(q, _)| q == p).map_or("", |(_, o)| o.as_str());
        ColumnSpec::new(format!("{p}/{of}"), ColumnKind::F64)
    }));
    s.extend(ANSWER_COLUMNS.map(|(n, k)| ColumnSpec::new(n, k)));
    s
}

/// Writes `thresholds.parquet` with the sweep's metadata (the spec, with
/// its `[locate]` table, and the platforms that computed the probes, as
/// the merged summary has them).
fn write_thresholds(store: &Store, m: &Manifest, search: &Search, rows: &[Threshold]) -> Result<(), LocateError> {
    let Some(first) = rows.first() else { return Ok(()) };
    let schema = threshold_schema(search, first);
    let cells: Vec<Vec<Cell>> = rows
        .iter()
        .map(|t| {
            let mut row: Vec<Cell> = t.assignments.iter().map(|(_, v)| cell_of(v)).collect();
            row.extend(t.multipliers.iter().map(|(_, x)| Cell::F64(*x)));
            row.extend([t.estimate.level, t.estimate.low, t.estimate.high].map(Cell::F64));
            row.push(Cell::Str(t.outcome.status()));
            row.push(Cell::I64(t.probes as i64));
            row.push(Cell::I64(t.jobs as i64));
            row
        })
        .collect();
    let mut meta = table_metadata(m);
    meta.extend(merged_metadata(&check_parts(store)?));
    let path = thresholds_path(store);
    write_parquet(&path, &rows_to_table(&schema, &cells), &meta)
        .map_err(|source| LocateError::Io { path: path.display().to_string(), source })
}

/// `DIR/thresholds.parquet`.
pub fn thresholds_path(store: &Store) -> PathBuf {
    store.dir.join("thresholds.parquet")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::Toy;

    #[test]
    fn the_learning_measure_is_the_models_and_a_model_without_one_says_so() {
        let columns = Toy.columns();
        let e = reading("t.toml", LEARNING, &Toy, &columns, 5).err().unwrap();
        assert_eq!(
            e.to_string(),
            "t.toml: locate.measure = \"learning\": the model has no learning measure; name a summary column instead"
        );
        assert!(e.is_input());
        assert!(matches!(reading("t.toml", "x", &Toy, &columns, 5), Ok(Reading::Column(5))));
        let e = reading("t.toml", "energy", &Toy, &columns, 5).err().unwrap();
        assert!(e.to_string().ends_with("; use \"learning\" or a column such as y"), "{e}");
    }
}
