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

pub use crate::export::{Cell, ColumnKind, ColumnSpec};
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
    /// The learning measure of rows of `columns` (the model's), which a
    /// search reads by default (`locate.measure = "learning"`,
    /// docs/guide/src/searching.md): the difference of two of its result
    /// columns, or why these columns have none. A model without one says so.
    fn learning(&self, _columns: &[ColumnSpec]) -> Result<Difference, ModelError> {
        Err("the model has no learning measure; name a summary column instead".into())
    }
    /// The result column a message names as an example of a measure, among
    /// the `numeric` ones; none by default.
    fn example_measure<'c>(&self, _numeric: &[&'c str]) -> Option<&'c str> {
        None
    }
}

/// A measure read from a row as `minuend - subtrahend`, two result columns
/// named by the model ([`Model::learning`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Difference {
    pub minuend: String,
    pub subtrahend: String,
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
            ColumnKind::U32 => {
                Column::OptU32(rows.iter().map(|r| if let Cell::U32(x) = r[j] { Some(x) } else { None }).collect())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_become_columns_of_their_kinds_with_their_nulls() {
        let schema = [ColumnSpec::new("i", ColumnKind::U32), ColumnSpec::new("x", ColumnKind::F64)];
        let t = rows_to_table(&schema, &[vec![Cell::U32(4), Cell::F64(0.5)], vec![Cell::Null, Cell::Null]]);
        assert_eq!(t.columns[0].1, Column::OptU32(vec![Some(4), None]));
        assert!(matches!(&t.columns[1].1, Column::F64(v) if v[0] == 0.5 && v[1].is_nan()));
    }
}
