//! Planning: the deterministic expansion of a spec into jobs, their stable
//! ids and seeds, and shards.
//!
//! Order: the product of the factors (grid axes in the order written, then
//! zip groups), the last factor varying fastest, then the rows of a
//! `[design]` (super::design) within each grid cell, and within each cell the
//! replicates 0, 1, ... A job's id is a hash of its canonical swept values
//! (and design row) and its replicate (adding a value to an axis renumbers
//! nothing); its seed depends on the master seed and the replicate only, so
//! all cells of a replicate share their noise draws.

use sha2::{Digest, Sha256};

use super::design::{DESIGN_ROW, PlannedDesign, design_of};
use super::spec::{Factor, LoadedSpec, OutputSpec, SpecError, SweepSpec, TraceMode, factors};
use super::{Blame, Located, Model, ModelError};

/// Above this many jobs, `run` and `plan` want `--yes`.
pub const MAX_JOBS_WITHOUT_YES: usize = 1_000_000;
/// Most jobs of one sweep, even with `--yes` (a plan holds no per-job
/// memory, but a run keeps 8 bytes per finished job and a merge 8 bytes per
/// planned job).
pub const MAX_JOBS: usize = 20_000_000;

/// Why a spec cannot be planned (or a shard not read): one variant per cause.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("the sweep has more jobs than this machine can count")]
    Uncountable,
    #[error("the sweep would produce {jobs} jobs, more than {limit}; pass --yes if you mean it")]
    NeedsYes { jobs: usize, limit: usize },
    #[error("the sweep would produce {jobs} jobs, more than {MAX_JOBS}, the most one sweep may have; split it")]
    TooManyJobs { jobs: usize },
    /// The model refuses a job of the plan.
    #[error("job {job}: {source}")]
    JobRefused { job: String, source: ModelError },
    /// The model refuses a value of an axis.
    #[error("axis `{path}`: {source}")]
    Refused { path: String, source: ModelError },
    /// The model refuses the value of a `multiples_of` axis in one cell.
    #[error("axis `{path}` ({multiplier} x `{of}`): {source}")]
    RefusedMultiple { path: String, multiplier: f64, of: String, source: ModelError },
    #[error("axis `{path}`: unknown setting")]
    UnknownSetting { path: String },
    /// An axis of a name setting given names and numeric codes at once.
    #[error(
        "axis `{path}`: {first} and {other} are not the same kind of value (a name and a number); give every value \
         of the axis the same way, all names or all codes"
    )]
    MixedKinds { path: String, first: String, other: String },
    #[error("axis `{path}`: multiples_of `{of}` is not a setting")]
    MultiplesOfNotASetting { path: String, of: String },
    #[error("axis `{path}`: multiples_of `{of}` is not a numeric setting")]
    MultiplesOfNotNumeric { path: String, of: String },
    #[error(
        "two jobs have the same parameters ({job}): an axis lists the same value twice (perhaps written differently)"
    )]
    DuplicateJobs { job: String },
    #[error("--shard {text}: expected I/N with 1 <= I <= N, e.g. 2/8")]
    BadShard { text: String },
    /// The model refuses a design parameter's range (at one of its ends).
    #[error("design parameter `{path}`: {source}")]
    DesignParameter { path: String, source: ModelError },
    #[error(
        "design parameter `{path}`: not a numeric setting (a design varies numbers; a name or a boolean goes on a \
         grid axis)"
    )]
    DesignNotNumeric { path: String },
    #[error(
        "design parameter `{path}`: an integer setting, so its range [{lo:?}, {hi:?}] needs whole numbers at both ends"
    )]
    DesignIntegerBounds { path: String, lo: f64, hi: f64 },
    #[error(transparent)]
    Design(crate::design::DesignError),
}

impl Blame for PlanError {
    /// A plan fails only on what the user wrote.
    fn is_input(&self) -> bool {
        true
    }
}

/// One job of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct JobSpec {
    /// Position in the plan (0-based).
    pub index: usize,
    /// Stable id: 16 hex digits.
    pub id: String,
    pub replicate: u32,
    pub seed: u64,
    /// Every swept path and its (canonical, final) value.
    pub assignments: Vec<(String, toml::Value)>,
    /// For axes given as multiples of another path: (path, multiplier).
    pub multipliers: Vec<(String, f64)>,
    /// Whether this job keeps its per-stride trace.
    pub traced: bool,
    /// Its row in the sweep's `[design]`, if it has one.
    pub design_row: Option<usize>,
}

/// A sweep expanded into jobs, computed on the fly: job `i` is replicate
/// `i % replicates` of cell `i / replicates`, and a cell's values are the
/// mixed-radix digits of its index over the factors. A plan holds the axes'
/// canonical values and nothing per job, so its memory does not depend on
/// the number of jobs.
#[derive(Clone)]
pub struct Plan<'m> {
    pub name: String,
    pub factors: Vec<Factor>,
    pub replicates: u32,
    pub master_seed: u64,
    /// Swept paths in column order, and the paths given as multiples.
    pub swept: Vec<String>,
    pub multiple_paths: Vec<(String, String)>,
    pub trace_every: usize,
    canon: CanonicalValues,
    dims: Vec<usize>,
    /// Cells: the grid's cells times the design's rows (1 without a design).
    cells: usize,
    grid_cells: usize,
    /// The `[design]` inside each grid cell, if any.
    pub design: Option<PlannedDesign>,
    output: OutputSpec,
    /// The model that checked the values (it computes the multiples of a cell).
    model: &'m dyn Model,
}

impl std::fmt::Debug for Plan<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plan")
            .field("name", &self.name)
            .field("swept", &self.swept)
            .field("cells", &self.cells)
            .field("replicates", &self.replicates)
            .finish_non_exhaustive()
    }
}

/// The seed of replicate `r`: SplitMix64 of the master seed and `r`, kept
/// below 2^63 so that every table reader takes it as a signed integer.
pub fn replicate_seed(master: u64, replicate: u32) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    mix(master ^ mix(replicate as u64 + 1)) >> 1
}

/// Canonical text of a value (shortest round-trip formatting).
pub fn canonical_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f:?}"),
        toml::Value::Integer(i) => format!("{i}"),
        toml::Value::Boolean(b) => format!("{b}"),
        other => other.to_string(),
    }
}

/// The stable id of a job: the first 16 hex digits of SHA-256 over its
/// sorted canonical assignments and replicate.
pub fn job_id(assignments: &[(String, toml::Value)], replicate: u32) -> String {
    #[cfg(test)]
    tests::IDS_MADE.with(|n| n.set(n.get() + 1));
    hex16(&format!("{}{replicate}", id_text_before_replicate(assignments)))
}

/// The text a job's id hashes, up to its replicate's number.
fn id_text_before_replicate(assignments: &[(String, toml::Value)]) -> String {
    let mut sorted: Vec<_> = assignments.iter().map(|(p, v)| format!("{p}={}", canonical_text(v))).collect();
    sorted.sort();
    format!("gaitsweep job v1\n{}\nreplicate=", sorted.join("\n"))
}

/// The ids of one cell's jobs as [`id_key`]s, from one hash state of the
/// cell's part of the id text: each replicate then costs the hash of its
/// own digits (what a resumed run counts, and a merge keeps, for millions
/// of jobs).
struct CellIds {
    before_replicate: Sha256,
}

impl CellIds {
    fn new(assignments: &[(String, toml::Value)]) -> CellIds {
        CellIds { before_replicate: Sha256::new_with_prefix(id_text_before_replicate(assignments).as_bytes()) }
    }

    /// `id_key(&job_id(assignments, r))`.
    fn key(&self, r: u32) -> u64 {
        let digest = self.before_replicate.clone().chain_update(r.to_string().as_bytes()).finalize();
        u64::from_be_bytes(digest[..8].try_into().expect("a SHA-256 digest has 32 bytes"))
    }
}

/// First 16 hex digits of SHA-256 of `text`.
pub fn hex16(text: &str) -> String {
    let d = Sha256::digest(text.as_bytes());
    d.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The number of jobs a spec expands to, without expanding it.
pub fn job_count(spec: &SweepSpec) -> Result<usize, PlanError> {
    let rows = design_of(spec)?.map_or(1, |d| d.rows());
    factors(spec)?
        .iter()
        .map(|f| f.len())
        .try_fold(spec.replicates as usize * rows, |acc, n| acc.checked_mul(n))
        .ok_or(PlanError::Uncountable)
}

/// Refuses sweeps over a million jobs unless `yes`.
pub fn check_job_count(spec: &SweepSpec, yes: bool) -> Result<usize, PlanError> {
    let jobs = job_count(spec)?;
    if jobs > MAX_JOBS {
        return Err(PlanError::TooManyJobs { jobs });
    }
    if jobs > MAX_JOBS_WITHOUT_YES && !yes {
        return Err(PlanError::NeedsYes { jobs, limit: MAX_JOBS_WITHOUT_YES });
    }
    Ok(jobs)
}

/// Every axis's values, checked and in the model's canonical form (the
/// multipliers of a `multiples_of` axis as written), by factor and axis.
pub(crate) type CanonicalValues = Vec<Vec<Vec<toml::Value>>>;

fn canonical_values(factors: &[Factor], model: &dyn Model) -> Result<CanonicalValues, PlanError> {
    let mut canon = Vec::new();
    for f in factors {
        let mut per_axis = Vec::new();
        for a in &f.axes {
            let path = || a.path.clone();
            if let Some(of) = &a.multiples_of {
                model
                    .base_value(of)
                    .ok_or_else(|| PlanError::MultiplesOfNotASetting { path: path(), of: of.clone() })?;
                // Probe the axis path itself.
                model.base_value(&a.path).ok_or_else(|| PlanError::UnknownSetting { path: path() })?;
                per_axis.push(a.values.clone());
                continue;
            }
            let vals = a
                .values
                .iter()
                .map(|v| model.canonical(&a.path, v).map_err(|source| PlanError::Refused { path: path(), source }));
            let vals = vals.collect::<Result<Vec<_>, _>>()?;
            // One column holds the axis: one kind of value.
            if let Some(other) = vals.iter().find(|v| super::kind_of(v) != super::kind_of(&vals[0])) {
                let (first, other) = (canonical_text(&vals[0]), canonical_text(other));
                return Err(PlanError::MixedKinds { path: path(), first, other });
            }
            per_axis.push(vals);
        }
        canon.push(per_axis);
    }
    Ok(canon)
}

/// The mixed-radix digits of `cell` over factors of sizes `dims`, the last factor fastest.
fn digits(cell: usize, dims: &[usize]) -> Vec<usize> {
    let mut rem = cell;
    let mut digit = vec![0; dims.len()];
    for (k, d) in dims.iter().enumerate().rev() {
        digit[k] = rem % d;
        rem /= d;
    }
    digit
}

/// The swept values of one cell, in the column order of `swept`, and the
/// multipliers of its `multiples_of` axes.
pub type CellValues = (Vec<(String, toml::Value)>, Vec<(String, f64)>);

fn expand_cell(
    factors: &[Factor],
    canon: &CanonicalValues,
    digit: &[usize],
    swept: &[String],
    model: &dyn Model,
) -> Result<CellValues, PlanError> {
    let mut assignments = Vec::new();
    let mut pending = Vec::new();
    for (k, f) in factors.iter().enumerate() {
        for (a_i, a) in f.axes.iter().enumerate() {
            let v = canon[k][a_i][digit[k]].clone();
            match &a.multiples_of {
                None => assignments.push((a.path.clone(), v)),
                Some(of) => pending.push((a.path.clone(), of.clone(), as_f64(&v).expect("checked numeric"))),
            }
        }
    }
    let mut multipliers = Vec::new();
    for (path, of, m) in pending {
        let value = multiple(&assignments, &path, &of, m, model)?;
        assignments.push((path.clone(), value));
        multipliers.push((path, m));
    }
    // Keep the column order of `swept`.
    assignments.sort_by_key(|(p, _)| swept.iter().position(|s| s == p));
    Ok((assignments, multipliers))
}

/// The value of `path` = `m` x the cell's (or the base's) value of `of`, canonical.
fn multiple(
    assignments: &[(String, toml::Value)],
    path: &str,
    of: &str,
    m: f64,
    model: &dyn Model,
) -> Result<toml::Value, PlanError> {
    let reference = assignments
        .iter()
        .find(|(p, _)| p == of)
        .map(|(_, v)| v.clone())
        .or_else(|| model.base_value(of))
        .and_then(|v| as_f64(&v))
        .ok_or_else(|| PlanError::MultiplesOfNotNumeric { path: path.to_string(), of: of.to_string() })?;
    model.canonical(path, &toml::Value::Float(m * reference)).map_err(|source| PlanError::RefusedMultiple {
        path: path.to_string(),
        multiplier: m,
        of: of.to_string(),
        source,
    })
}

/// Whether replicate `r` of a cell keeps its trace.
fn traced(output: &OutputSpec, r: u32, assignments: &[(String, toml::Value)]) -> bool {
    match output.traces {
        TraceMode::None => false,
        TraceMode::All => true,
        TraceMode::Subset => {
            output.trace_replicates.as_ref().is_none_or(|rs| rs.contains(&r))
                && matches_where(&output.trace_where, assignments)
        }
    }
}

/// The first cell (in plan order) whose swept values repeat an earlier
/// cell's, found per factor: two cells have the same values exactly when,
/// in some factor, two of its rows (the values of its axes at one index)
/// are the same. The first such cell is the second of the earliest pair of
/// equal rows of one factor, every other factor at its first row. For
/// sweeps without `multiples_of` axes only (a multiple's value depends on
/// the cell).
fn first_repeated_cell(canon: &CanonicalValues, dims: &[usize]) -> Option<usize> {
    let mut first: Option<usize> = None;
    let mut stride = 1usize;
    for k in (0..dims.len()).rev() {
        let mut seen = std::collections::HashSet::with_capacity(dims[k]);
        let row = |d: usize| canon[k].iter().map(|values| canonical_text(&values[d])).collect::<Vec<_>>();
        if let Some(d) = (0..dims[k]).find(|&d| !seen.insert(row(d))) {
            first = Some(first.map_or(d * stride, |c| c.min(d * stride)));
        }
        stride *= dims[k];
    }
    first
}

/// A job's swept values and replicate, as a message names it.
fn describe(job: &JobSpec) -> String {
    let mut parts: Vec<String> = job.assignments.iter().map(|(p, v)| format!("{p} = {}", canonical_text(v))).collect();
    parts.push(format!("replicate {}", job.replicate));
    parts.join(", ")
}

/// The id of a job as a number: its 16 hex digits (`None` for an id that
/// no plan makes). The sets of finished and planned jobs are kept as
/// these, 8 bytes a job.
pub fn id_key(id: &str) -> Option<u64> {
    if id.len() != 16 {
        return None;
    }
    u64::from_str_radix(id, 16).ok().filter(|_| id.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)))
}

impl<'m> Plan<'m> {
    /// Plans a loaded spec, refusing more than [`MAX_JOBS_WITHOUT_YES`] jobs
    /// unless `yes`; errors are located at the spec file.
    pub fn of_loaded(loaded: &LoadedSpec, model: &'m dyn Model, yes: bool) -> Result<Plan<'m>, Located<PlanError>> {
        let at = |e| Located::new(loaded.path.display().to_string(), e);
        check_job_count(&loaded.spec, yes).map_err(at)?;
        let plan = Plan::new(&loaded.spec, model).map_err(at)?;
        if let Some(job) = plan.first_traced() {
            let refused = |source| at(PlanError::JobRefused { job: describe(&job), source });
            model.check(&job, Some(plan.trace_every)).map_err(refused)?;
        }
        Ok(plan)
    }

    /// Plans `spec`, checking every axis value (and every cell's multiples)
    /// against the model, and refusing two jobs with the same parameters.
    pub fn new(spec: &SweepSpec, model: &'m dyn Model) -> Result<Plan<'m>, PlanError> {
        let factors = factors(spec)?;
        let canon = canonical_values(&factors, model)?;
        let dims: Vec<usize> = factors.iter().map(|f| f.len()).collect();
        let grid_cells: usize =
            dims.iter().try_fold(1usize, |acc, n| acc.checked_mul(*n)).ok_or(PlanError::Uncountable)?;
        let design = match design_of(spec)? {
            Some(d) => Some(PlannedDesign::new(&d, spec.seed, model)?),
            None => None,
        };
        let cells = grid_cells.checked_mul(design.as_ref().map_or(1, |d| d.rows())).ok_or(PlanError::Uncountable)?;
        cells.checked_mul(spec.replicates as usize).ok_or(PlanError::Uncountable)?;
        let swept: Vec<String> = factors.iter().flat_map(|f| f.axes.iter().map(|a| a.path.clone())).collect();
        let multiple_paths: Vec<(String, String)> = factors
            .iter()
            .flat_map(|f| f.axes.iter().filter_map(|a| a.multiples_of.clone().map(|m| (a.path.clone(), m))))
            .collect();
        let plan = Plan {
            name: spec.name.clone(),
            factors,
            replicates: spec.replicates,
            master_seed: spec.seed,
            swept,
            multiple_paths,
            trace_every: spec.output.trace_every,
            canon,
            dims,
            cells,
            grid_cells,
            design,
            output: spec.output.clone(),
            model,
        };
        let repeated = if plan.multiple_paths.is_empty() {
            first_repeated_cell(&plan.canon, &plan.dims)
        } else {
            plan.check_multiples()?
        };
        match repeated {
            Some(cell) => {
                let first_job = cell * plan.design_rows() * plan.replicates as usize;
                Err(PlanError::DuplicateJobs { job: describe(&plan.job(first_job)) })
            }
            None => Ok(plan),
        }
    }

    /// With `multiples_of` axes: computes every cell's multiples (refusing
    /// the first the model refuses, in plan order) and returns the first
    /// cell whose values repeat an earlier cell's. This is the one check
    /// that keeps something per cell: 8 bytes of its id.
    fn check_multiples(&self) -> Result<Option<usize>, PlanError> {
        let mut seen = std::collections::HashSet::new();
        let mut repeated = None;
        for cell in 0..self.grid_cells {
            let (assignments, _) = self.try_grid_cell(cell)?;
            let key = id_key(&job_id(&assignments, 0)).expect("ids are 16 hex digits");
            if !seen.insert(key) && repeated.is_none() {
                repeated = Some(cell);
            }
        }
        Ok(repeated)
    }

    fn try_grid_cell(&self, cell: usize) -> Result<CellValues, PlanError> {
        expand_cell(&self.factors, &self.canon, &digits(cell, &self.dims), &self.swept, self.model)
    }

    /// Rows of the design in each grid cell (1 without a design).
    pub fn design_rows(&self) -> usize {
        self.design.as_ref().map_or(1, |d| d.rows())
    }

    /// The design row of cell `cell`, if the sweep has a design.
    pub fn design_row(&self, cell: usize) -> Option<usize> {
        self.design.as_ref().map(|d| cell % d.rows())
    }

    /// The swept values and multipliers of cell `cell` (checked when
    /// planned): its grid cell's, then its design row's parameters.
    pub fn cell(&self, cell: usize) -> CellValues {
        let rows = self.design_rows();
        let (mut assignments, multipliers) =
            self.try_grid_cell(cell / rows).expect("every cell was checked when planned");
        if let Some(d) = &self.design {
            assignments.extend(d.values(cell % rows));
        }
        (assignments, multipliers)
    }

    /// What a job's id hashes besides its replicate: the cell's values, and
    /// its design row.
    fn id_assignments<'a>(&self, cell: usize, values: &'a CellValues) -> std::borrow::Cow<'a, [(String, toml::Value)]> {
        match self.design_row(cell) {
            None => std::borrow::Cow::Borrowed(&values.0),
            Some(row) => {
                let mut with_row = values.0.clone();
                with_row.push((DESIGN_ROW.to_string(), toml::Value::Integer(row as i64)));
                std::borrow::Cow::Owned(with_row)
            }
        }
    }

    /// Replicate `r` of cell `cell`, whose values are `values`: its id,
    /// seed and trace flag from the cell's values and `r` alone, so that
    /// making one job costs nothing in the cell's number of replicates.
    fn cell_job(&self, cell: usize, r: u32, values: &CellValues) -> JobSpec {
        let (assignments, multipliers) = values;
        JobSpec {
            index: cell * self.replicates as usize + r as usize,
            id: job_id(&self.id_assignments(cell, values), r),
            replicate: r,
            seed: replicate_seed(self.master_seed, r),
            traced: traced(&self.output, r, assignments),
            assignments: assignments.clone(),
            multipliers: multipliers.clone(),
            design_row: self.design_row(cell),
        }
    }

    /// Job `index` of the plan (0-based, below [`Plan::len`]).
    pub fn job(&self, index: usize) -> JobSpec {
        assert!(index < self.len(), "job {index} of a plan of {} jobs", self.len());
        let per = self.replicates as usize;
        self.cell_job(index / per, (index % per) as u32, &self.cell(index / per))
    }

    /// Every job, in plan order, computed as it is taken.
    pub fn jobs(&self) -> impl Iterator<Item = JobSpec> + '_ {
        (0..self.cells).flat_map(move |c| {
            let values = self.cell(c);
            (0..self.replicates).map(move |r| self.cell_job(c, r, &values))
        })
    }

    /// The number of jobs.
    pub fn len(&self) -> usize {
        self.cells * self.replicates as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of parameter cells (jobs / replicates).
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// The ids of every job as numbers ([`id_key`]), sorted: 8 bytes a job.
    pub fn id_keys(&self) -> Vec<u64> {
        let mut keys = Vec::with_capacity(self.len());
        for c in 0..self.cells {
            let values = self.cell(c);
            let ids = CellIds::new(&self.id_assignments(c, &values));
            keys.extend((0..self.replicates).map(|r| ids.key(r)));
        }
        keys.sort_unstable();
        keys
    }

    /// The ids of the jobs of `shard` as numbers ([`id_key`]), in plan
    /// order, without making the jobs.
    pub fn shard_keys(&self, shard: Shard) -> impl Iterator<Item = u64> + '_ {
        let per = self.replicates as usize;
        let mut cell: Option<(usize, CellIds)> = None;
        (shard.index - 1..self.len()).step_by(shard.count).map(move |i| {
            let c = i / per;
            if cell.as_ref().is_none_or(|(at, _)| *at != c) {
                let values = self.cell(c);
                cell = Some((c, CellIds::new(&self.id_assignments(c, &values))));
            }
            cell.as_ref().expect("made above").1.key((i % per) as u32)
        })
    }

    /// How many jobs keep their trace (without making the jobs).
    pub fn traced_jobs(&self) -> usize {
        match self.output.traces {
            TraceMode::None => 0,
            TraceMode::All => self.len(),
            TraceMode::Subset => {
                let replicates = (0..self.replicates)
                    .filter(|r| self.output.trace_replicates.as_ref().is_none_or(|rs| rs.contains(r)))
                    .count();
                // `trace_where` names grid paths only: every design row of a grid cell matches alike.
                let matching = (0..self.grid_cells).filter(|&c| {
                    matches_where(&self.output.trace_where, &self.try_grid_cell(c).expect("checked when planned").0)
                });
                matching.count() * self.design_rows() * replicates
            }
        }
    }

    /// The first job that keeps its trace, if any.
    pub fn first_traced(&self) -> Option<JobSpec> {
        // Which replicates keep a trace does not depend on the cell: the
        // first traced job is the first such replicate of the first
        // matching cell (found without making, or hashing, any other job).
        let r = match self.output.traces {
            TraceMode::None => return None,
            TraceMode::All => 0,
            TraceMode::Subset => {
                (0..self.replicates).find(|r| self.output.trace_replicates.as_ref().is_none_or(|rs| rs.contains(r)))?
            }
        };
        let rows = self.design_rows();
        let grid_cell = (0..self.grid_cells)
            .find(|&c| traced(&self.output, r, &self.try_grid_cell(c).expect("checked when planned").0))?;
        let cell = grid_cell * rows;
        Some(self.cell_job(cell, r, &self.cell(cell)))
    }

    /// The jobs of shard `i` of `n` (1-based): every n-th job, a balanced
    /// and deterministic split.
    pub fn shard(&self, shard: Shard) -> impl Iterator<Item = JobSpec> + '_ {
        (shard.index - 1..self.len()).step_by(shard.count).map(move |i| self.job(i))
    }

    /// How many jobs shard `shard` holds.
    pub fn shard_len(&self, shard: Shard) -> usize {
        self.len().saturating_sub(shard.index - 1).div_ceil(shard.count)
    }
}

fn matches_where(filter: &toml::Table, assignments: &[(String, toml::Value)]) -> bool {
    filter.iter().all(|(path, want)| {
        let Some((_, have)) = assignments.iter().find(|(p, _)| p == path) else {
            return false;
        };
        let eq = |w: &toml::Value| super::spec::same_value(w, have);
        match want {
            toml::Value::Array(options) => options.iter().any(eq),
            w => eq(w),
        }
    })
}

/// `--shard I/N`: the I-th of N shards, 1 <= I <= N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 1, count: 1 };
}

impl std::str::FromStr for Shard {
    type Err = PlanError;
    fn from_str(s: &str) -> Result<Self, PlanError> {
        let bad = || PlanError::BadShard { text: s.to_string() };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if n == 0 || i == 0 || i > n {
            return Err(bad());
        }
        Ok(Shard { index: i, count: n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::super::Toy;
    use super::*;

    thread_local! {
        /// Job ids this thread has computed ([`job_id`] counts them).
        pub(super) static IDS_MADE: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    }

    /// The job ids `f` computes on this thread.
    fn ids_made_by(f: impl FnOnce()) -> usize {
        let before = IDS_MADE.with(|n| n.get());
        f();
        IDS_MADE.with(|n| n.get()) - before
    }

    #[test]
    fn making_a_job_costs_one_id_whatever_the_cells_replicates() {
        let p = Plan::new(&spec("replicates = 10000\n[grid]\na = [0.5, 2.5]\n"), &Toy).unwrap();
        assert_eq!(ids_made_by(|| assert_eq!(p.job(19_999).replicate, 9_999)), 1);
        assert_eq!(ids_made_by(|| assert_eq!(p.job(10_000).replicate, 0)), 1);
        // A shard's jobs: one id each, not one per replicate of their cells.
        let shard = Shard { index: 3, count: 1000 };
        assert_eq!(ids_made_by(|| assert_eq!(p.shard(shard).count(), 20)), 20);
        assert_eq!(ids_made_by(|| assert_eq!(p.jobs().count(), 20_000)), 20_000);
        // The first traced job is found without making the others.
        let traced = spec(
            "replicates = 10000\n[grid]\na = [0.5, 2.5]\n[output]\ntraces = \"subset\"\n\
                           trace_where = { a = 2.5 }\ntrace_replicates = [9999]\n",
        );
        let p = Plan::new(&traced, &Toy).unwrap();
        let first = ids_made_by(|| assert_eq!(p.first_traced().map(|j| j.index), Some(19_999)));
        assert_eq!(first, 1);
    }

    /// Ids and seeds are those of 0.2.0, pinned to the values an
    /// independent implementation of the documented rules gives (SHA-256
    /// of "gaitsweep job v1", the sorted `path=value` lines and
    /// `replicate=r`; SplitMix64 of the master seed and r + 1, shifted).
    #[test]
    fn ids_and_seeds_are_pinned_to_their_values() {
        let p = Plan::new(&spec("replicates = 3\nseed = 42\n[grid]\na = [0.5, 2.5]\nn = [3, 7]\n"), &Toy).unwrap();
        let ids: Vec<String> = p.jobs().map(|j| j.id).collect();
        let want = [
            ["6f2afce81dfaba3b", "bc1f46ec7674b9ae", "15d11f1cbcbf9149"],
            ["5a82f6be2384f9ac", "fded53d104d95a3f", "3496d5d8ef49c1e0"],
            ["f747f0d961df108f", "8480c5f25deefcda", "08d27780bcc65307"],
            ["8004029b1736b9d3", "659a384d3e5e289a", "604dc4cf9f075d6d"],
        ];
        assert_eq!(ids, want.concat());
        assert!((0..p.len()).all(|i| p.job(i).id == ids[i]), "job(i) is the i-th of jobs()");
        let seeds: Vec<u64> = p.jobs().take(3).map(|j| j.seed).collect();
        assert_eq!(seeds, [4564919160371379732, 1069905762582419289, 2437928618119813585]);
        assert_eq!(p.job(4).seed, seeds[1], "every cell of a replicate shares its seed");
        assert_eq!(replicate_seed(0, 0), 3395948882924712079);
        assert_eq!(replicate_seed(u64::MAX, 7), 8541018633226803144);
        assert_eq!(replicate_seed(1, u32::MAX), 623032889785714871);
        let real = [
            ("learner.learning_rate".to_string(), toml::Value::Float(1e-4)),
            ("noise.motor_unresolved".to_string(), toml::Value::Float(0.0)),
            ("learner.memory_length".to_string(), toml::Value::Integer(30)),
        ];
        assert_eq!(job_id(&real, 5), "e306db572bd7954b");
    }

    #[test]
    fn id_keys_without_the_jobs_are_the_jobs_ids() {
        for text in [
            "replicates = 3\n[grid]\na = [0.5, 2.5]\nn = [3, 7, 11]\n",
            "replicates = 12\n[grid]\nn = [4, 5]\na = { values = [0.5, 2.0], multiples_of = \"n\" }\n",
        ] {
            let p = Plan::new(&spec(text), &Toy).unwrap();
            let keys: Vec<u64> = p.jobs().map(|j| id_key(&j.id).unwrap()).collect();
            let mut sorted = keys.clone();
            sorted.sort_unstable();
            assert_eq!(p.id_keys(), sorted, "{text}");
            for shard in [Shard::ALL, Shard { index: 2, count: 5 }, Shard { index: 7, count: 7 }] {
                let want: Vec<u64> = p.shard(shard).map(|j| id_key(&j.id).unwrap()).collect();
                assert_eq!(p.shard_keys(shard).collect::<Vec<_>>(), want, "{text} {shard}");
            }
        }
    }

    #[test]
    fn seeds_depend_on_master_and_replicate_only() {
        assert_eq!(replicate_seed(1, 0), replicate_seed(1, 0));
        assert_ne!(replicate_seed(1, 0), replicate_seed(1, 1));
        assert_ne!(replicate_seed(1, 0), replicate_seed(2, 0));
        assert!(replicate_seed(u64::MAX, 7) < 1 << 63);
    }

    #[test]
    fn ids_ignore_assignment_order_but_not_values() {
        let a = vec![("x".to_string(), toml::Value::Float(1e-4)), ("y".to_string(), toml::Value::Integer(3))];
        let b = vec![a[1].clone(), a[0].clone()];
        assert_eq!(job_id(&a, 0), job_id(&b, 0));
        assert_ne!(job_id(&a, 0), job_id(&a, 1));
        let c = vec![("x".to_string(), toml::Value::Float(2e-4)), a[1].clone()];
        assert_ne!(job_id(&a, 0), job_id(&c, 0));
        assert_eq!(job_id(&a, 0).len(), 16);
    }

    #[test]
    fn shard_specs() {
        assert_eq!("2/3".parse::<Shard>().unwrap(), Shard { index: 2, count: 3 });
        assert_eq!(" 1 / 1 ".parse::<Shard>().unwrap(), Shard::ALL);
        for bad in ["3/2", "0/0", "0/2", "1", "a/b", "1/0"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert_eq!(e.to_string(), format!("--shard {bad}: expected I/N with 1 <= I <= N, e.g. 2/8"));
            assert!(e.is_input());
        }
    }

    fn spec(rest: &str) -> SweepSpec {
        super::super::spec::parse(&format!("name = \"t\"\n{rest}"), "t.toml").unwrap()
    }

    fn plan_error(rest: &str) -> String {
        Plan::new(&spec(rest), &Toy).unwrap_err().to_string()
    }

    #[test]
    fn every_plan_error_names_the_axis_and_what_is_valid() {
        let cases = [
            ("[grid]\na = [1, -2]\n", "axis `a`: must be >= 0"),
            ("[grid]\nb = [1]\n", "axis `b`: unknown setting `b`"),
            ("[grid]\na = [-1, 2]\n[[zip]]\nn = [1, 2]\n", "axis `a`: must be >= 0"),
            ("[grid]\nn = [3]\nzz = { values = [1], multiples_of = \"n\" }\n", "axis `zz`: unknown setting"),
            ("[grid]\nn = { values = [1], multiples_of = \"zz\" }\n", "axis `n`: multiples_of `zz` is not a setting"),
            (
                "[grid]\nn = { values = [1], multiples_of = \"flag\" }\n",
                "axis `n`: multiples_of `flag` is not a numeric setting",
            ),
            (
                "replicates = 2\n[grid]\nflag = [true]\nn = [1, 1.0]\n",
                "two jobs have the same parameters (flag = true, n = 1, replicate 0): an axis lists the same value twice \
                 (perhaps written differently)",
            ),
        ];
        let wrong: Vec<_> = cases.iter().map(|(t, want)| (plan_error(t), want)).filter(|(m, w)| m != *w).collect();
        assert!(wrong.is_empty(), "{wrong:#?}");
    }

    #[test]
    fn a_refused_multiple_names_the_multiplier_and_the_model_error() {
        // a = 2 x n, where n = -1 in the cell: the model refuses a = -2.
        let e = Plan::new(&spec("[grid]\nn = [-1]\na = { values = [2.0], multiples_of = \"n\" }\n"), &Toy).unwrap_err();
        assert!(matches!(e, PlanError::RefusedMultiple { .. }), "{e:?}");
        assert_eq!(e.to_string(), "axis `a` (2 x `n`): must be >= 0");
        let source = std::error::Error::source(&e).expect("the model's error");
        assert_eq!(source.to_string(), "must be >= 0");
    }

    #[test]
    fn sweeps_too_large_to_run_or_to_count_are_refused() {
        let big = spec("replicates = 2\n[grid]\na = { linspace = [0, 1, 1000] }\nn = { linspace = [0, 999, 1000] }\n");
        assert_eq!(check_job_count(&big, true).unwrap(), 2_000_000);
        let e = check_job_count(&big, false).unwrap_err();
        assert_eq!(e.to_string(), "the sweep would produce 2000000 jobs, more than 1000000; pass --yes if you mean it");
        let huge = spec(&format!(
            "replicates = {}\n[grid]\na = {{ linspace = [0, 1, 100000] }}\nn = {{ linspace = [0, 1, 100000] }}\n",
            u32::MAX
        ));
        let e = job_count(&huge).unwrap_err();
        assert!(matches!(e, PlanError::Uncountable));
        assert_eq!(e.to_string(), "the sweep has more jobs than this machine can count");
        assert_eq!(Plan::new(&huge, &Toy).unwrap_err().to_string(), e.to_string());
        let many = spec("replicates = 21\n[grid]\na = { linspace = [0, 1, 1000000] }\n");
        assert_eq!(
            check_job_count(&many, true).unwrap_err().to_string(),
            "the sweep would produce 21000000 jobs, more than 20000000, the most one sweep may have; split it"
        );
    }

    #[test]
    fn spec_errors_pass_through_and_loaded_specs_name_their_file() {
        let mut s = spec("");
        s.grid.insert("a".into(), toml::Value::Array(Vec::new()));
        let e = job_count(&s).unwrap_err();
        assert!(matches!(e, PlanError::Spec(SpecError::EmptyAxis { .. })), "{e:?}");
        assert_eq!(e.to_string(), "grid.\"a\" is empty: an axis needs at least one value");
        let loaded = LoadedSpec {
            spec: spec("[grid]\na = [-1]\n"),
            path: "p.toml".into(),
            text: String::new(),
            overrides: vec![],
        };
        let e = Plan::of_loaded(&loaded, &Toy, false).unwrap_err();
        assert_eq!(e.to_string(), "p.toml: axis `a`: must be >= 0");
        assert!(e.is_input());
    }

    #[test]
    fn multiples_take_the_cell_value_or_the_base_value() {
        let p = Plan::new(&spec("[grid]\nn = [4]\na = { values = [0.5], multiples_of = \"n\" }\n"), &Toy).unwrap();
        assert_eq!(
            p.job(0).assignments,
            [("n".to_string(), toml::Value::Integer(4)), ("a".to_string(), toml::Value::Float(2.0))]
        );
        let p = Plan::new(&spec("[grid]\na = { values = [0.5], multiples_of = \"n\" }\n"), &Toy).unwrap();
        assert_eq!(p.job(0).assignments, [("a".to_string(), toml::Value::Float(1.0))]);
        assert_eq!(p.job(0).multipliers, [("a".to_string(), 0.5)]);
    }
}
