//! The sweep engine: plan a spec into seeded jobs, run them in parallel
//! (rayon), resume, shard, and write one tidy Parquet table.
//!
//! It knows nothing about bipeds: a [`Model`] turns a job's assignments and
//! seed into a status, typed result values and an optional trace.

pub mod plan;
pub mod run;
pub mod spec;
pub mod store;

use serde::{Deserialize, Serialize};

use crate::export::{Column, Table};
pub use plan::{JobSpec, Plan, Shard};
pub use spec::{LoadedSpec, SpecError, SweepSpec};

/// Type of a result column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnKind {
    F64,
    I64,
    Bool,
    Str,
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
    fn canonical(&self, path: &str, value: &toml::Value) -> Result<toml::Value, String>;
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

/// The value as a cell.
pub fn cell_of(v: &toml::Value) -> Cell {
    match v {
        toml::Value::Integer(i) => Cell::I64(*i),
        toml::Value::Boolean(b) => Cell::Bool(*b),
        toml::Value::Float(f) => Cell::F64(*f),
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
