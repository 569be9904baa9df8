//! The measured time course a fit is made to: DATA.csv read, checked and
//! placed on the protocol's strides (strides as docs/model.md §8.2 assigns
//! them to phases: a stride belongs to the phase whose `[start, end)` holds
//! its start time).
//!
//! The file: a `stride` column (1-based stride of the protocol), or `phase`
//! (a phase label of the protocol) with `stride_in_phase` (1-based within
//! that phase); one or more measure columns named like the trace columns
//! (`step_length_asymmetry`, `energy_rate`, ...), each optionally with
//! `<column>_sd`, the measurement's standard deviation, whose inverse square
//! weighs the value. Empty cells, `NA`, `NaN` and `nan` are missing values
//! and are skipped (a value without its sd, or with an sd missing, is
//! skipped too). Rows are counted as an editor counts lines: the header is
//! row 1.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::export::ColumnKind;
use crate::job::{Job, record_columns};

/// Why a data file cannot be fitted; `Display` is what the user reads.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DataError {
    #[error("{}: cannot read: {message}", file.display())]
    Read { file: PathBuf, message: String, kind: std::io::ErrorKind },
    #[error("{}: row {row}: {message}", file.display())]
    Csv { file: PathBuf, row: u64, message: String },
    #[error("{}: the file has no rows of data", file.display())]
    Empty { file: PathBuf },
    #[error("{}: column `{column}` appears twice in the header", file.display())]
    DuplicateColumn { file: PathBuf, column: String },
    #[error("{}: no `stride` column, nor `phase` with `stride_in_phase`: one of them says which stride each row is", file.display())]
    NoStrideColumn { file: PathBuf },
    #[error("{}: both `stride` and `phase` columns: give one way of saying which stride each row is", file.display())]
    BothStrideAndPhase { file: PathBuf },
    #[error("{}: column `phase` needs a `stride_in_phase` column (1-based stride within the phase)", file.display())]
    PhaseWithoutStrideInPhase { file: PathBuf },
    #[error("{}: column `{column}` is not a trace column{hint}; measures are the float columns of a trace (e.g. step_length_asymmetry, step_time_asymmetry, energy_rate)", file.display())]
    UnknownColumn { file: PathBuf, column: String, hint: String },
    #[error("{}: column `{column}` is a weight of `{measure}`, which is not a column of the file", file.display())]
    SdWithoutMeasure { file: PathBuf, column: String, measure: String },
    #[error("{}: no measure column: name one like a trace column (e.g. step_length_asymmetry)", file.display())]
    NoMeasure { file: PathBuf },
    #[error("{}: row {row}, column `{column}`: `{value}` is not a number", file.display())]
    NotANumber { file: PathBuf, row: u64, column: String, value: String },
    #[error("{}: row {row}, column `{column}`: `{value}` is not a stride number (an integer from 1)", file.display())]
    BadStride { file: PathBuf, row: u64, column: String, value: String },
    #[error("{}: row {row}, column `{column}`: stride {stride} is beyond the protocol's {strides} strides", file.display())]
    StrideBeyond { file: PathBuf, row: u64, column: String, stride: u64, strides: usize },
    #[error("{}: row {row}, column `phase`: `{label}` is not a phase of the protocol; its phases: {valid}", file.display())]
    UnknownPhase { file: PathBuf, row: u64, label: String, valid: String },
    #[error("{}: row {row}, column `stride_in_phase`: phase `{label}` has {strides} strides, not {stride}", file.display())]
    BeyondPhase { file: PathBuf, row: u64, label: String, stride: u64, strides: usize },
    #[error("{}: row {row}, column `{column}`: the sd {value} must be positive", file.display())]
    BadSd { file: PathBuf, row: u64, column: String, value: f64 },
    #[error("{}: row {row}, column `{column}`: `{value}` is not a finite number", file.display())]
    NotFinite { file: PathBuf, row: u64, column: String, value: String },
    #[error("{}: rows {first} and {row} are both stride {stride}", file.display())]
    DuplicateStride { file: PathBuf, first: u64, row: u64, stride: usize },
    #[error("{}: column `{column}` has no values (every cell is missing)", file.display())]
    NoValues { file: PathBuf, column: String },
}

/// How a row names its stride, as read.
#[derive(Debug, Clone, PartialEq)]
enum StrideKey {
    Stride(u64),
    InPhase { label: String, stride: u64 },
}

/// Which stride of a run a value belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum At {
    /// The 0-based stride of the protocol.
    Stride(usize),
    /// The `k`-th (0-based) stride that starts in the protocol's phase
    /// `span` (an index of `Job::phases`): found in each run, since stride
    /// times depend on the gait.
    Phase { span: usize, k: usize },
}

/// One measured value: where, the value and its sd (1 without an sd
/// column); `stride` is the 0-based stride it falls on in the configured
/// run (for tables and figures).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub at: At,
    pub stride: usize,
    pub value: f64,
    pub sd: f64,
}

/// One measure column with its points, in stride order.
#[derive(Debug, Clone, PartialEq)]
pub struct Measure {
    /// The trace column's name.
    pub column: String,
    /// Whether the file gave `<column>_sd`.
    pub weighted: bool,
    pub points: Vec<Point>,
}

/// The data of a fit, placed on the protocol's strides.
#[derive(Debug, Clone, PartialEq)]
pub struct Data {
    pub file: PathBuf,
    pub measures: Vec<Measure>,
}

impl Data {
    /// The last stride (0-based index) any measure needs.
    pub fn last_stride(&self) -> usize {
        self.measures.iter().flat_map(|m| m.points.iter().map(|p| p.stride)).max().unwrap_or(0)
    }

    /// All values fitted.
    pub fn len(&self) -> usize {
        self.measures.iter().map(|m| m.points.len()).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One measure's cells as read: per row `(value, sd)` (NaN where missing).
type Cells = Vec<(f64, f64)>;

/// The file as read: per row its number, stride key and the measure cells.
struct Raw {
    keys: Vec<(u64, StrideKey)>,
    /// Per measure: name, whether it has an sd column, its cells.
    measures: Vec<(String, bool, Cells)>,
}

/// A missing value: an empty cell, `NA`, `NaN`, `nan`.
fn is_missing(s: &str) -> bool {
    matches!(s.trim(), "" | "NA" | "NaN" | "nan" | "NAN" | "na")
}

/// The header's columns: where each role is.
struct Header {
    stride: Option<usize>,
    phase: Option<usize>,
    in_phase: Option<usize>,
    /// Measure name, its column, its sd column.
    measures: Vec<(String, usize, Option<usize>)>,
}

fn header(file: &Path, names: &[String]) -> Result<Header, DataError> {
    let file = file.to_path_buf();
    let mut seen = BTreeMap::new();
    for (i, n) in names.iter().enumerate() {
        if seen.insert(n.as_str(), i).is_some() {
            return Err(DataError::DuplicateColumn { file, column: n.clone() });
        }
    }
    let find = |n: &str| seen.get(n).copied();
    let valid: Vec<&str> = record_columns()
        .iter()
        .filter(|c| c.kind == ColumnKind::F64 && c.name != "stride")
        .map(|c| c.name.as_str())
        .collect();
    let mut measures = Vec::new();
    for (i, n) in names.iter().enumerate() {
        if ["stride", "phase", "stride_in_phase"].contains(&n.as_str()) {
            continue;
        }
        if let Some(m) = n.strip_suffix("_sd")
            && !valid.contains(&n.as_str())
        {
            if find(m).is_none() {
                return Err(DataError::SdWithoutMeasure { file, column: n.clone(), measure: m.to_string() });
            }
            continue;
        }
        if !valid.contains(&n.as_str()) {
            let hint = crate::diagnostics::nearest(n, valid.iter().copied())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            return Err(DataError::UnknownColumn { file, column: n.clone(), hint });
        }
        measures.push((n.clone(), i, find(&format!("{n}_sd"))));
    }
    let h = Header { stride: find("stride"), phase: find("phase"), in_phase: find("stride_in_phase"), measures };
    match (h.stride, h.phase, h.in_phase) {
        (Some(_), Some(_), _) => Err(DataError::BothStrideAndPhase { file }),
        (None, Some(_), None) => Err(DataError::PhaseWithoutStrideInPhase { file }),
        (None, None, _) => Err(DataError::NoStrideColumn { file }),
        _ if h.measures.is_empty() => Err(DataError::NoMeasure { file }),
        _ => Ok(h),
    }
}

/// A stride number cell.
fn stride_cell(file: &Path, row: u64, column: &str, s: &str) -> Result<u64, DataError> {
    match s.trim().parse::<u64>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(DataError::BadStride { file: file.into(), row, column: column.into(), value: s.into() }),
    }
}

/// A number cell: NaN where missing.
fn number_cell(file: &Path, row: u64, column: &str, s: &str) -> Result<f64, DataError> {
    if is_missing(s) {
        return Ok(f64::NAN);
    }
    let err = |finite: bool| {
        let (file, column, value) = (file.into(), column.into(), s.into());
        if finite {
            DataError::NotANumber { file, row, column, value }
        } else {
            DataError::NotFinite { file, row, column, value }
        }
    };
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(err(false)),
        Err(_) => Err(err(true)),
    }
}

fn read_raw(file: &Path) -> Result<Raw, DataError> {
    // An I/O error is the file's, not a row's (a folder, or a device that fails).
    let read = |e: csv::Error, row: u64| match crate::diagnostics::csv_io_kind(&e) {
        Some(kind) => DataError::Read { file: file.into(), message: e.to_string(), kind },
        None => DataError::Csv { file: file.into(), row, message: e.to_string() },
    };
    let mut reader = csv::ReaderBuilder::new().flexible(false).from_path(file).map_err(|e| read(e, 0))?;
    let names: Vec<String> = reader.headers().map_err(|e| read(e, 1))?.iter().map(|s| s.trim().to_string()).collect();
    if names.iter().all(String::is_empty) {
        return Err(DataError::Empty { file: file.into() });
    }
    let h = header(file, &names)?;
    let mut raw = Raw {
        keys: Vec::new(),
        measures: h.measures.iter().map(|m| (m.0.clone(), m.2.is_some(), Vec::new())).collect(),
    };
    for (k, record) in reader.records().enumerate() {
        let row = k as u64 + 2;
        let record = record.map_err(|e| match e.kind() {
            csv::ErrorKind::UnequalLengths { len, expected_len, .. } => DataError::Csv {
                file: file.into(),
                row,
                message: format!("{len} fields, but the header has {expected_len}"),
            },
            _ => read(e, row),
        })?;
        let key = match (h.stride, h.phase, h.in_phase) {
            (Some(c), _, _) => StrideKey::Stride(stride_cell(file, row, "stride", &record[c])?),
            (_, Some(p), Some(c)) => StrideKey::InPhase {
                label: record[p].trim().to_string(),
                stride: stride_cell(file, row, "stride_in_phase", &record[c])?,
            },
            _ => unreachable!("header() checked the stride columns"),
        };
        raw.keys.push((row, key));
        for (m, (name, col, sd)) in h.measures.iter().enumerate() {
            let value = number_cell(file, row, name, &record[*col])?;
            let sd = match sd {
                Some(c) => {
                    let sd_name = format!("{name}_sd");
                    let s = number_cell(file, row, &sd_name, &record[*c])?;
                    if s <= 0.0 {
                        return Err(DataError::BadSd { file: file.into(), row, column: sd_name, value: s });
                    }
                    s
                }
                None => 1.0,
            };
            raw.measures[m].2.push((value, sd));
        }
    }
    if raw.keys.is_empty() {
        return Err(DataError::Empty { file: file.into() });
    }
    Ok(raw)
}

/// The 0-based stride of each row, on `job`'s protocol.
fn place(file: &Path, keys: &[(u64, StrideKey)], job: &Job) -> Result<Vec<(At, usize)>, DataError> {
    // Strides per phase, from the strides' start times (docs/model.md §8.2).
    let spans = &job.phases;
    let mut first: BTreeMap<&str, (usize, usize, usize)> = BTreeMap::new();
    let needs_phases = keys.iter().any(|(_, k)| matches!(k, StrideKey::InPhase { .. }));
    if needs_phases {
        let starts = stride_starts(job);
        for (j, s) in spans.iter().enumerate() {
            let inside: Vec<usize> = (0..starts.len()).filter(|&i| starts[i] >= s.start && starts[i] < s.end).collect();
            let (a, n) = match (inside.first(), inside.last()) {
                (Some(&a), Some(&b)) => (a, b + 1 - a),
                _ => (0, 0),
            };
            first.entry(s.label.as_str()).or_insert((j, a, n));
        }
    }
    let mut out = Vec::with_capacity(keys.len());
    let mut seen: BTreeMap<usize, u64> = BTreeMap::new();
    for (row, key) in keys {
        let (at, stride) = match key {
            StrideKey::Stride(n) if *n as usize <= job.strides => (At::Stride(*n as usize - 1), *n as usize - 1),
            StrideKey::Stride(n) => {
                let (row, stride, strides) = (*row, *n, job.strides);
                return Err(DataError::StrideBeyond {
                    file: file.into(),
                    row,
                    column: "stride".into(),
                    stride,
                    strides,
                });
            }
            StrideKey::InPhase { label, stride } => {
                let Some(&(span, a, n)) = first.get(label.as_str()) else {
                    let valid = spans.iter().map(|s| s.label.as_str()).collect::<Vec<_>>().join(", ");
                    return Err(DataError::UnknownPhase { file: file.into(), row: *row, label: label.clone(), valid });
                };
                if *stride as usize > n {
                    let (label, stride) = (label.clone(), *stride);
                    return Err(DataError::BeyondPhase { file: file.into(), row: *row, label, stride, strides: n });
                }
                let k = *stride as usize - 1;
                (At::Phase { span, k }, a + k)
            }
        };
        if let Some(&first) = seen.get(&stride) {
            return Err(DataError::DuplicateStride { file: file.into(), first, row: *row, stride: stride + 1 });
        }
        seen.insert(stride, *row);
        out.push((at, stride));
    }
    Ok(out)
}

/// The start time of every stride of `job` as configured (seed 0): where a
/// row named by phase is checked and drawn; the fit finds its stride again
/// in every run.
fn stride_starts(job: &Job) -> Vec<f64> {
    let (_, records) = job.run_recorded(0);
    records.iter().map(|r| r.t_start).collect()
}

/// Reads `file` and places its rows on `job`'s strides.
pub fn load(file: &Path, job: &Job) -> Result<Data, DataError> {
    let raw = read_raw(file)?;
    let strides = place(file, &raw.keys, job)?;
    let mut measures = Vec::new();
    for (column, weighted, cells) in raw.measures {
        let mut points: Vec<Point> = strides
            .iter()
            .zip(&cells)
            .filter(|(_, (v, sd))| v.is_finite() && sd.is_finite())
            .map(|(&(at, stride), &(value, sd))| Point { at, stride, value, sd })
            .collect();
        if points.is_empty() {
            return Err(DataError::NoValues { file: file.into(), column });
        }
        points.sort_by_key(|p| p.stride);
        measures.push(Measure { column, weighted, points });
    }
    Ok(Data { file: file.into(), measures })
}
