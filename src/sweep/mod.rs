//! The sweep engine: plan a spec into seeded jobs, run them in parallel
//! (rayon), resume, shard, and write one tidy Parquet table.
//!
//! It knows nothing about bipeds: a [`Model`] turns a job's assignments and
//! seed into a status, typed result values and an optional trace.
//!
//! Errors are one enum per concern ([`SpecError`], [`PlanError`],
//! [`store::StoreError`], [`run::RunError`]), one variant per cause; each
//! says through [`Blame`] whether it is the user's input to fix or a failure.

pub mod claim;
pub mod design;
pub mod layout;
pub mod merge;
pub mod parts;
pub mod plan;
pub mod platforms;
pub mod run;
pub mod spec;
pub mod state;
pub mod store;
pub mod writers;

use serde::{Deserialize, Serialize};

use crate::export::{Column, Table};
pub use plan::{JobSpec, Plan, PlanError, Shard};
pub use spec::{LoadedSpec, SpecError, SweepSpec};

/// Whose an error is: the user's input (a spec, an option, an output folder
/// to fix; the command line exits with code 2) or a failure of the run
/// (exit code 1).
pub trait Blame {
    fn is_input(&self) -> bool;
}

/// An error and where it was found: the spec file, or the `--set` given.
/// `Display` is `origin: error`. (The error is boxed: errors that name
/// values are large, and a `Result` should stay small on its good path.)
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {error}")]
pub struct Located<E> {
    pub origin: String,
    pub error: Box<E>,
}

impl<E> Located<E> {
    pub fn new(origin: impl Into<String>, error: E) -> Self {
        Located { origin: origin.into(), error: Box::new(error) }
    }
}

impl<E: Blame> Blame for Located<E> {
    fn is_input(&self) -> bool {
        self.error.is_input()
    }
}

/// Why a model refuses a value (or cannot be made): the model's own error
/// type, boxed, so that the engine needs to know nothing about it and the
/// message stays the model's (it names the setting and what is valid).
pub type ModelError = Box<dyn std::error::Error + Send + Sync>;

/// Type of a result column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnKind {
    F64,
    I64,
    Bool,
    Str,
}

impl ColumnKind {
    /// Every kind, as a swept setting's column may have any.
    pub const ALL: [ColumnKind; 4] = [ColumnKind::F64, ColumnKind::I64, ColumnKind::Bool, ColumnKind::Str];

    /// The Arrow type a column of this kind is written with ([`rows_to_table`]).
    pub fn data_type(self) -> arrow_schema::DataType {
        use arrow_schema::DataType;
        match self {
            ColumnKind::F64 => DataType::Float64,
            ColumnKind::I64 => DataType::Int64,
            ColumnKind::Bool => DataType::Boolean,
            ColumnKind::Str => DataType::Utf8,
        }
    }
}

/// A named, typed column of the summary table.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ColumnSpec {
    pub name: String,
    pub kind: ColumnKind,
}

impl ColumnSpec {
    pub fn new(name: impl Into<String>, kind: ColumnKind) -> Self {
        ColumnSpec { name: name.into(), kind }
    }
}

/// One value of a row; `Null` where undefined.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    F64(f64),
    I64(i64),
    Bool(bool),
    Str(String),
    Null,
}

impl Cell {
    /// As JSON (NaN and null as null) for the journal.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Cell::F64(x) if x.is_finite() => serde_json::json!(x),
            Cell::F64(_) | Cell::Null => serde_json::Value::Null,
            Cell::I64(i) => serde_json::json!(i),
            Cell::Bool(b) => serde_json::json!(b),
            Cell::Str(s) => serde_json::json!(s),
        }
    }

    /// From JSON, typed by the column.
    pub fn from_json(v: &serde_json::Value, kind: ColumnKind) -> Option<Cell> {
        if v.is_null() {
            return Some(Cell::Null);
        }
        Some(match kind {
            ColumnKind::F64 => Cell::F64(v.as_f64()?),
            ColumnKind::I64 => Cell::I64(v.as_i64()?),
            ColumnKind::Bool => Cell::Bool(v.as_bool()?),
            ColumnKind::Str => Cell::Str(v.as_str()?.to_string()),
        })
    }
}

/// How a job ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Ok,
    Fell,
    Error,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Fell => "fell",
            Status::Error => "error",
        }
    }
}

/// What a model reports for one job.
#[derive(Debug, Clone)]
pub struct JobOutput {
    pub status: Status,
    /// Where it fell or failed (stride), if it did.
    pub status_stride: Option<i64>,
    pub reason: String,
    /// One value per [`Model::columns`] entry.
    pub values: Vec<Cell>,
    pub trace: Option<Table>,
    /// Metadata for the trace file.
    pub trace_metadata: Vec<(String, String)>,
    pub wall_seconds: f64,
    /// Units of work done (strides), for throughput figures.
    pub work: u64,
}

impl JobOutput {
    /// An error row with every result value null.
    pub fn error(reason: impl Into<String>, columns: usize) -> Self {
        JobOutput {
            status: Status::Error,
            status_stride: None,
            reason: reason.into(),
            values: vec![Cell::Null; columns],
            trace: None,
            trace_metadata: Vec::new(),
            wall_seconds: 0.0,
            work: 0,
        }
    }
}

/// What the sweep engine needs from a model.
pub trait Model: Sync {
    /// Checks `value` for `path` against the base configuration and returns
    /// it in canonical form (typed as the setting), or says what is valid.
    fn canonical(&self, path: &str, value: &toml::Value) -> Result<toml::Value, ModelError>;
    /// The base configuration's value at `path`.
    fn base_value(&self, path: &str) -> Option<toml::Value>;
    /// The result columns every row carries, in order.
    fn columns(&self) -> Vec<ColumnSpec>;
    /// Runs one job; `trace_every` asks for a trace keeping every k-th step.
    fn run(&self, job: &JobSpec, trace_every: Option<usize>) -> JobOutput;
    /// The resolved base configuration, as text, for the table's metadata.
    fn base_description(&self) -> String;
    /// A quick estimate of one job's cost (from a short calibration run).
    fn estimate(&self, job: &JobSpec) -> Estimate;
    /// Refuses a job the model could run but should not (e.g. a trace too
    /// large to keep); checked at plan time on the first traced job, so that
    /// a fixed setting is refused before anything runs.
    fn check(&self, _job: &JobSpec, _trace_every: Option<usize>) -> Result<(), ModelError> {
        Ok(())
    }
}

/// What one job is expected to cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub seconds: f64,
    /// Rows of its full trace, and bytes per trace row.
    pub trace_rows: u64,
    pub trace_row_bytes: u64,
}

/// The column kind of a canonical value.
pub fn kind_of(v: &toml::Value) -> ColumnKind {
    match v {
        toml::Value::Integer(_) => ColumnKind::I64,
        toml::Value::Boolean(_) => ColumnKind::Bool,
        toml::Value::Float(_) => ColumnKind::F64,
        _ => ColumnKind::Str,
    }
}

/// The value as a cell (a name as its text).
pub fn cell_of(v: &toml::Value) -> Cell {
    match v {
        toml::Value::Integer(i) => Cell::I64(*i),
        toml::Value::Boolean(b) => Cell::Bool(*b),
        toml::Value::Float(f) => Cell::F64(*f),
        toml::Value::String(s) => Cell::Str(s.clone()),
        other => Cell::Str(other.to_string()),
    }
}

/// Rows (all of `schema`) as a table of typed columns. Nulls become NaN in
/// float columns (written as null), 0/false/"" elsewhere are not allowed:
/// integer, boolean and string nulls are written with a validity mask.
pub fn rows_to_table(schema: &[ColumnSpec], rows: &[Vec<Cell>]) -> Table {
    let mut t = Table::default();
    for (j, c) in schema.iter().enumerate() {
        let col = match c.kind {
            ColumnKind::F64 => {
                Column::F64(rows.iter().map(|r| if let Cell::F64(x) = r[j] { x } else { f64::NAN }).collect())
            }
            ColumnKind::I64 => {
                Column::OptI64(rows.iter().map(|r| if let Cell::I64(x) = r[j] { Some(x) } else { None }).collect())
            }
            ColumnKind::Bool => {
                Column::OptBool(rows.iter().map(|r| if let Cell::Bool(x) = r[j] { Some(x) } else { None }).collect())
            }
            ColumnKind::Str => Column::Str(
                rows.iter().map(|r| if let Cell::Str(s) = &r[j] { s.clone() } else { String::new() }).collect(),
            ),
        };
        t.push(c.name.clone(), col);
    }
    t
}

/// A model of three settings for the engine's unit tests: `a` (a number,
/// at least 0), `n` (an integer) and `flag` (a boolean); a job's one
/// result `x` is its index in the plan.
#[cfg(test)]
pub(crate) struct Toy;

#[cfg(test)]
impl Model for Toy {
    fn canonical(&self, path: &str, value: &toml::Value) -> Result<toml::Value, ModelError> {
        let number = match value {
            toml::Value::Float(f) => Some(*f),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        match (path, number) {
            ("a", Some(x)) if x < 0.0 => Err("must be >= 0".into()),
            ("a", Some(x)) => Ok(toml::Value::Float(x)),
            ("n", Some(x)) => Ok(toml::Value::Integer(x as i64)),
            ("flag", None) => Ok(value.clone()),
            ("a" | "n" | "flag", _) => Err("wrong type".into()),
            _ => Err(format!("unknown setting `{path}`").into()),
        }
    }
    fn base_value(&self, path: &str) -> Option<toml::Value> {
        match path {
            "a" => Some(toml::Value::Float(1.0)),
            "n" => Some(toml::Value::Integer(2)),
            "flag" => Some(toml::Value::Boolean(false)),
            _ => None,
        }
    }
    fn columns(&self) -> Vec<ColumnSpec> {
        vec![ColumnSpec::new("x", ColumnKind::F64)]
    }
    fn run(&self, job: &JobSpec, _: Option<usize>) -> JobOutput {
        let mut out = JobOutput::error("", 1);
        out.status = Status::Ok;
        out.values = vec![Cell::F64(job.index as f64)];
        out
    }
    fn base_description(&self) -> String {
        "toy".into()
    }
    fn estimate(&self, _: &JobSpec) -> Estimate {
        Estimate { seconds: 0.0, trace_rows: 0, trace_row_bytes: 0 }
    }
}
