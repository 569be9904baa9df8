//! A sweep's summary as the report reads it, and the axes the report is
//! about: the unresolved noise (docs/model.md §6), the columns tied to it, the
//! learning rate. Every option is checked here, before anything is written.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::ReportOptions;
use super::error::ReportError;
use crate::export::{Column, Table, read_parquet};
use crate::sweep::store::{Manifest, Store, StoreError};

/// Columns the sweep engine writes into every summary (src/sweep/run.rs):
/// the swept columns lie between `seed` and `status`, the model's results
/// after `status_reason`.
pub const JOB_ID: &str = "job_id";
pub const REPLICATE: &str = "replicate";
const SEED: &str = "seed";
const STATUS: &str = "status";
const STATUS_REASON: &str = "status_reason";
/// The `status` of a job that walked to the end.
const STATUS_OK: &str = "ok";
/// The `status` of a job that ended in an error.
const STATUS_ERROR: &str = "error";
/// The model's column of whether a job fell: counted over every job, not only the ok ones.
pub const FELL: &str = "fell";

/// The summary of a sweep.
pub struct Data {
    /// The sweep's folder.
    pub dir: PathBuf,
    pub table: Table,
    /// The swept columns, in the summary's order.
    pub swept: Vec<String>,
    /// Their values, row by row (a name as its position in [`Data::labels`]).
    swept_values: Vec<Vec<f64>>,
    /// The names of the swept columns that hold names (a protocol, a model
    /// update), sorted: a name stands for its position here.
    pub labels: Labels,
    pub rows: usize,
    /// Whether each job ended ok.
    pub ok: Vec<bool>,
    pub replicate: Vec<f64>,
}

impl Data {
    /// Reads the manifest and summary of the sweep in `dir`.
    pub fn load(dir: &Path) -> Result<(Data, Manifest), ReportError> {
        match std::fs::metadata(dir) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(ReportError::NoFolder(dir.into())),
            Ok(m) if !m.is_dir() => return Err(ReportError::NotAFolder(dir.into())),
            _ => {}
        }
        let store = Store::new(dir);
        let manifest =
            store.read_manifest().map_err(ReportError::Manifest)?.ok_or_else(|| ReportError::NoManifest(dir.into()))?;
        let path = store.summary_path();
        if !path.exists() {
            return Err(ReportError::NoSummary(dir.into()));
        }
        let (table, meta) =
            read_parquet(&path).map_err(|source| ReportError::Unreadable { path: path.clone(), source })?;
        // A summary of another sweep copied in would be reported under this sweep's spec.
        if let Some((_, found)) = meta.iter().find(|(k, _)| k == "gaitsweep.identity")
            && *found != manifest.identity
        {
            let (path, found, identity) = (path.display().to_string(), found.clone(), manifest.identity.clone());
            return Err(ReportError::Folder(StoreError::OtherSweep { path, line: None, found, identity }));
        }
        let names: Vec<&str> = manifest.schema.iter().map(|c| c.name.as_str()).collect();
        let (Some(a), Some(b)) = (names.iter().position(|n| *n == SEED), names.iter().position(|n| *n == STATUS))
        else {
            return Err(ReportError::NotASummary(path));
        };
        let swept: Vec<String> = names[a + 1..b].iter().map(|s| s.to_string()).collect();
        let rows = table.rows();
        let ok = match table.get(STATUS) {
            Some(Column::Str(v)) => v.iter().map(|s| s == STATUS_OK).collect(),
            _ => return Err(ReportError::MissingColumn { path, column: STATUS }),
        };
        let Some(replicate) = table.numbers(REPLICATE) else {
            return Err(ReportError::MissingColumn { path, column: REPLICATE });
        };
        let mut labels = Labels::new();
        let mut swept_values = Vec::new();
        for c in &swept {
            match table.get(c) {
                Some(Column::Str(names)) => {
                    let mut sorted = names.clone();
                    sorted.sort();
                    sorted.dedup();
                    swept_values.push(names.iter().map(|n| sorted.binary_search(n).unwrap_or(0) as f64).collect());
                    labels.insert(c.clone(), sorted);
                }
                _ => swept_values.push(table.numbers(c).unwrap_or_else(|| vec![f64::NAN; rows])),
            }
        }
        let data = Data { dir: dir.to_path_buf(), table, swept, swept_values, labels, rows, ok, replicate };
        Ok((data, manifest))
    }

    /// A column as numbers (NaN where absent; a swept column of names as
    /// their positions in [`Data::labels`]).
    pub fn col(&self, name: &str) -> Vec<f64> {
        if let Some(j) = self.swept.iter().position(|c| c == name) {
            return self.swept_values[j].clone();
        }
        self.table.numbers(name).unwrap_or_else(|| vec![f64::NAN; self.rows])
    }

    /// Whether each job ended in an error (status `error`).
    pub fn failed(&self) -> Vec<bool> {
        match self.table.get(STATUS) {
            Some(Column::Str(v)) => v.iter().map(|s| s == STATUS_ERROR).collect(),
            _ => vec![false; self.rows],
        }
    }

    /// A swept value as a figure's name says it ([`super::names`]): a name
    /// axis's name, a boolean column's `true`/`false`, or the number.
    pub fn name_value(&self, column: &str, x: f64) -> super::names::Value {
        use super::names::Value;
        match (self.labels.get(column), self.table.get(column)) {
            (Some(_), _) => Value::Name(value_text(&self.labels, column, x)),
            (None, Some(Column::Bool(_) | Column::OptBool(_))) if !x.is_nan() => Value::Bool(x != 0.0),
            _ => Value::Number(x),
        }
    }

    /// A column's values in ok jobs, NaN elsewhere.
    pub fn ok_only(&self, values: Vec<f64>) -> Vec<f64> {
        values.into_iter().zip(&self.ok).map(|(x, ok)| if *ok { x } else { f64::NAN }).collect()
    }

    /// The job ids, if the summary has them.
    pub fn job_ids(&self) -> Option<&[String]> {
        match self.table.get(JOB_ID) {
            Some(Column::Str(v)) => Some(v),
            _ => None,
        }
    }

    /// Row `i`'s swept values, leaving out the columns `skip` names.
    pub fn key(&self, i: usize, skip: &dyn Fn(&str) -> bool) -> Vec<f64> {
        self.swept.iter().zip(&self.swept_values).filter(|(c, _)| !skip(c)).map(|(_, v)| v[i]).collect()
    }

    /// The model's result columns: every manifest column after `status_reason`.
    pub fn metrics(manifest: &Manifest) -> Vec<String> {
        let start = manifest.schema.iter().position(|c| c.name == STATUS_REASON).map_or(0, |p| p + 1);
        manifest.schema[start..].iter().map(|c| c.name.clone()).collect()
    }
}

/// The names of swept columns that hold names, by column (sorted; a name
/// stands for its position).
pub type Labels = BTreeMap<String, Vec<String>>;

/// A swept value as text: the name it stands for, or the number.
pub fn value_text(labels: &Labels, column: &str, x: f64) -> String {
    match labels.get(column) {
        Some(names) if x >= 0.0 && (x as usize) < names.len() => names[x as usize].clone(),
        _ => super::format::number(x),
    }
}

/// The types [`value_column`] writes a swept value's column with: a
/// number, or a name axis's names as text.
pub const VALUE_TYPES: [arrow_schema::DataType; 2] = [arrow_schema::DataType::Float64, arrow_schema::DataType::Utf8];

/// A column of swept values: their names, or the numbers.
pub fn value_column(labels: &Labels, column: &str, xs: impl Iterator<Item = f64>) -> Column {
    match labels.get(column) {
        Some(_) => Column::Str(xs.map(|x| value_text(labels, column, x)).collect()),
        None => Column::F64(xs.collect()),
    }
}

/// Sort order of keys of numbers, NaN last.
pub fn cmp_keys(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal)
}

/// The distinct keys among `keys`, sorted.
pub fn distinct(mut keys: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    keys.sort_by(|a, b| cmp_keys(a, b));
    keys.dedup_by(|a, b| cmp_keys(a, b).is_eq());
    keys
}

/// The axes of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepAxes {
    /// The unresolved-noise column, if any.
    pub noise: Option<String>,
    /// Swept columns that vary with the noise (the path behind a multiplier,
    /// columns zipped with it): not part of a group.
    pub tied: Vec<String>,
    /// The learning-rate column.
    pub rate: String,
    /// `--where`: the panels to draw.
    pub selection: super::select::Selection,
}

/// The learning-rate axis unless `--rate` says otherwise.
const DEFAULT_RATE: &str = "learner.learning_rate";
/// Swept paths of noise channels start so.
const NOISE_PREFIX: &str = "noise.";

impl SweepAxes {
    /// The axes of `data` by `opts`, every option checked: the noise is
    /// `--noise`, or the first swept `noise.*` multiplier column, or the first
    /// swept `noise.*` path that includes 0.
    pub fn discover(data: &Data, opts: &ReportOptions) -> Result<SweepAxes, ReportError> {
        if data.rows == 0 {
            return Err(ReportError::EmptySummary(data.dir.clone()));
        }
        let swept = || data.swept.clone();
        let noise = match &opts.noise {
            Some(n) if !data.swept.contains(n) => {
                return Err(ReportError::UnknownNoise { column: n.clone(), swept: swept() });
            }
            Some(n) => Some(n.clone()),
            None => (data.swept.iter())
                .find(|c| c.starts_with(NOISE_PREFIX) && c.contains('/'))
                .or_else(|| data.swept.iter().find(|c| c.starts_with(NOISE_PREFIX) && data.col(c).contains(&0.0)))
                .cloned(),
        };
        let rate = opts.rate.clone().unwrap_or_else(|| DEFAULT_RATE.into());
        if opts.rate.is_some() && !data.swept.contains(&rate) {
            return Err(ReportError::UnknownRate { column: rate, swept: swept() });
        }
        if let Some((c, _)) = opts.curves.iter().find(|(c, _)| !data.swept.contains(c) && c != REPLICATE) {
            return Err(ReportError::UnknownCurve { column: c.clone(), swept: swept() });
        }
        let selection = super::select::Selection::new(data, &opts.wheres)?;
        let tied = noise.as_deref().map_or_else(Vec::new, |n| tied_to(data, n));
        Ok(SweepAxes { noise, tied, rate, selection })
    }

    /// Whether `c` is the noise or tied to it.
    pub fn is_noise(&self, c: &str) -> bool {
        self.noise.as_deref() == Some(c) || self.tied.iter().any(|t| t == c)
    }
}

/// The swept columns tied to the noise `n`: the path behind a multiplier
/// column, and `noise.*` columns that vary and are a function of the noise.
fn tied_to(data: &Data, n: &str) -> Vec<String> {
    let nv = data.col(n);
    let behind = n.split_once('/').map(|(path, _)| path);
    let follows = |c: &String| {
        let cv = data.col(c);
        let varies = cv.iter().any(|x| *x != cv[0]);
        let mut by_noise: Vec<(f64, f64)> = Vec::new();
        for (a, b) in nv.iter().zip(&cv) {
            match by_noise.iter().find(|(k, _)| k == a) {
                Some((_, v)) if v != b => return false,
                Some(_) => {}
                None => by_noise.push((*a, *b)),
            }
        }
        varies && c.starts_with(NOISE_PREFIX)
    };
    data.swept.iter().filter(|c| *c != n).filter(|c| behind == Some(c.as_str()) || follows(c)).cloned().collect()
}

/// Summaries written for unit tests.
#[cfg(test)]
pub mod testing {
    use super::*;
    use crate::export::write_parquet;
    use crate::sweep::{ColumnKind, ColumnSpec};

    /// The [`Data`] of a summary in `dir` with the columns `cols` in order:
    /// `job_id`, `replicate`, `seed`, the swept ones, `status`,
    /// `status_reason`, then results. Its manifest lists them as its schema.
    pub fn data(dir: &Path, cols: Vec<(&str, Column)>) -> Data {
        load(dir, cols, String::new()).0
    }

    /// [`data`] with the manifest, whose base configuration is `base_config`.
    pub fn load(dir: &Path, cols: Vec<(&str, Column)>, base_config: String) -> (Data, Manifest) {
        let kind = |c: &Column| match c {
            Column::Str(_) => ColumnKind::Str,
            Column::I64(_) => ColumnKind::I64,
            Column::Bool(_) => ColumnKind::Bool,
            _ => ColumnKind::F64,
        };
        let schema: Vec<ColumnSpec> = cols.iter().map(|(n, c)| ColumnSpec::new(*n, kind(c))).collect();
        let mut t = Table::default();
        let jobs = cols.first().map_or(0, |(_, c)| c.len());
        for (n, c) in cols {
            t.push(n, c);
        }
        let store = Store::new(dir);
        store.create().unwrap();
        let m = Manifest {
            format: crate::sweep::store::FORMAT,
            name: "s".into(),
            identity: "x".into(),
            spec: String::new(),
            spec_path: "s.toml".into(),
            overrides: vec![],
            base_config,
            jobs,
            schema,
            version: "0".into(),
            git_revision: "x".into(),
        };
        store.write_manifest(&m).unwrap();
        write_parquet(&store.summary_path(), &t, &[]).unwrap();
        Data::load(dir).unwrap()
    }
}
