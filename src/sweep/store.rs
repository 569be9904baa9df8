//! The output folder of a sweep: manifest, locks, the journal and parts that
//! hold finished jobs, trace parts, and the merge into `summary.parquet`.
//!
//! ```text
//! DIR/manifest.json            what sweep this is (identity, spec, overrides, schema)
//! DIR/.lock, DIR/.lock-shard-I-of-N
//! DIR/parts/journal-*.jsonl    one line per finished job, appended as it finishes
//! DIR/parts/rows-*.parquet     journals compacted (written to a temporary name, renamed)
//! DIR/parts/traces/<id>.parquet
//! DIR/summary.parquet          merge: one row per job, sorted by job id
//! DIR/timings.parquet          merge: wall time per job (machine-dependent)
//! DIR/traces/traces.parquet    merge: all traces, sorted by job id then stride
//! ```

use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{Array, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde::{Deserialize, Serialize};

use super::{Cell, ColumnKind, ColumnSpec, Shard, rows_to_table};
use crate::export::{Column, Table, write_atomic, write_parquet};

/// Version of the folder layout.
pub const FORMAT: u32 = 1;

/// What a sweep folder holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: u32,
    pub name: String,
    /// Hash of what makes results comparable: base configuration, swept
    /// paths, master seed and output options (not the axis values or the
    /// replicate count, so that a sweep can be extended).
    pub identity: String,
    pub spec: String,
    pub spec_path: String,
    pub overrides: Vec<String>,
    pub base_config: String,
    pub jobs: usize,
    pub schema: Vec<ColumnSpec>,
    pub version: String,
    pub git_revision: String,
}

/// What is wrong with an output folder, one variant per cause. All but
/// [`StoreError::Io`] are the user's to fix (another `--out`, or a folder
/// left by another gaitsweep); `Display` names the folder or file first.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{dir}: exists and is not a folder")]
    NotAFolder { dir: String },
    #[error("{dir}: the folder is not empty and holds no gaitsweep manifest; choose another --out")]
    Foreign { dir: String },
    #[error("{dir}: another gaitsweep run is writing into this folder (lock held); wait for it or use another --out")]
    Locked { dir: String },
    #[error("{path}: not a gaitsweep manifest ({source})")]
    BadManifest { path: String, source: serde_json::Error },
    #[error("{path}: layout version {found} (this gaitsweep reads {FORMAT})")]
    OtherLayout { path: String, found: u32 },
    #[error("{path}: line {line} does not fit this sweep's columns")]
    JournalLine { path: String, line: usize },
    #[error("{path}: unreadable part ({source})")]
    UnreadablePart { path: String, source: parquet::errors::ParquetError },
    #[error("{path}: column `{column}` does not fit this sweep's columns")]
    PartColumn { path: String, column: String },
    #[error("{path}: trace columns differ from the other jobs'")]
    TraceColumns { path: String },
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
}

impl super::Blame for StoreError {
    fn is_input(&self) -> bool {
        !matches!(self, StoreError::Io { .. })
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io { path: path.display().to_string(), source }
}

/// The [`StoreError`] carried through an I/O error (out of a closure that
/// can only return `std::io::Error`), or the I/O error at `path`.
fn unwrap_store_error(e: std::io::Error, path: &Path) -> StoreError {
    if e.get_ref().is_some_and(|inner| inner.is::<StoreError>()) {
        let inner = e.into_inner().expect("checked above");
        return *inner.downcast::<StoreError>().expect("checked above");
    }
    io(path)(e)
}

/// The git revision this binary was built from.
pub fn git_revision() -> &'static str {
    env!("GAITSWEEP_GIT_REVISION")
}

/// A sweep's output folder.
#[derive(Debug, Clone)]
pub struct Store {
    pub dir: PathBuf,
}

/// Held locks; released on drop.
#[derive(Debug)]
pub struct Locks {
    _files: Vec<File>,
}

/// A finished job as stored: its summary row and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRow {
    pub id: String,
    pub row: Vec<Cell>,
    pub wall_seconds: f64,
    pub work: u64,
}

impl Store {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Store { dir: dir.into() }
    }

    pub fn parts(&self) -> PathBuf {
        self.dir.join("parts")
    }
    pub fn trace_parts(&self) -> PathBuf {
        self.parts().join("traces")
    }
    pub fn manifest_path(&self) -> PathBuf {
        self.dir.join("manifest.json")
    }
    pub fn summary_path(&self) -> PathBuf {
        self.dir.join("summary.parquet")
    }
    pub fn timings_path(&self) -> PathBuf {
        self.dir.join("timings.parquet")
    }
    pub fn traces_path(&self) -> PathBuf {
        self.dir.join("traces").join("traces.parquet")
    }

    /// Creates the folder (and `parts/`), refusing a folder that holds
    /// something other than a gaitsweep sweep.
    pub fn create(&self) -> Result<(), StoreError> {
        if self.dir.exists() && !self.dir.is_dir() {
            return Err(StoreError::NotAFolder { dir: self.dir.display().to_string() });
        }
        if self.dir.is_dir() && !self.manifest_path().exists() {
            let foreign = std::fs::read_dir(&self.dir).map_err(io(&self.dir))?.filter_map(Result::ok).any(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                !(n.starts_with(".lock") || n == "parts")
            });
            if foreign {
                return Err(StoreError::Foreign { dir: self.dir.display().to_string() });
            }
        }
        std::fs::create_dir_all(self.trace_parts()).map_err(io(&self.dir))
    }

    /// Takes the locks of a run: the sweep lock (exclusive for an unsharded
    /// run, shared for a shard) and the shard's own lock (exclusive).
    pub fn lock(&self, shard: Shard) -> Result<Locks, StoreError> {
        let open = |name: &str| {
            let p = self.dir.join(name);
            OpenOptions::new().create(true).truncate(false).write(true).open(&p).map_err(io(&p))
        };
        let busy = || StoreError::Locked { dir: self.dir.display().to_string() };
        let sweep = open(".lock")?;
        let exclusive = shard.count == 1;
        let got = if exclusive { sweep.try_lock() } else { sweep.try_lock_shared() };
        got.map_err(|_| busy())?;
        let mut files = vec![sweep];
        if !exclusive {
            let f = open(&format!(".lock-shard-{}-of-{}", shard.index, shard.count))?;
            f.try_lock().map_err(|_| busy())?;
            files.push(f);
        }
        Ok(Locks { _files: files })
    }

    /// Takes the sweep lock exclusively (for `merge` and `--fresh`).
    pub fn lock_exclusive(&self) -> Result<Locks, StoreError> {
        self.lock(Shard::ALL)
    }

    pub fn read_manifest(&self) -> Result<Option<Manifest>, StoreError> {
        let p = self.manifest_path();
        if !p.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&p).map_err(io(&p))?;
        let path = || p.display().to_string();
        let m: Manifest =
            serde_json::from_str(&text).map_err(|source| StoreError::BadManifest { path: path(), source })?;
        if m.format != FORMAT {
            return Err(StoreError::OtherLayout { path: path(), found: m.format });
        }
        Ok(Some(m))
    }

    pub fn write_manifest(&self, m: &Manifest) -> Result<(), StoreError> {
        let p = self.manifest_path();
        let text = serde_json::to_string_pretty(m).expect("manifest serializes");
        write_atomic(&p, |f| f.write_all(text.as_bytes())).map_err(io(&p))
    }

    /// Removes every result (for `--fresh`); the caller holds the exclusive lock.
    pub fn clear(&self) -> Result<(), StoreError> {
        for p in [self.parts(), self.dir.join("traces")] {
            if p.exists() {
                std::fs::remove_dir_all(&p).map_err(io(&p))?;
            }
        }
        for p in [self.summary_path(), self.timings_path(), self.manifest_path()] {
            if p.exists() {
                std::fs::remove_file(&p).map_err(io(&p))?;
            }
        }
        std::fs::create_dir_all(self.trace_parts()).map_err(io(&self.dir))
    }

    /// Every stored row (parts and journals), first occurrence of each id.
    pub fn read_rows(&self, schema: &[ColumnSpec]) -> Result<Vec<StoredRow>, StoreError> {
        let mut seen = HashSet::new();
        let mut out = Vec::new();
        let dir = self.parts();
        if !dir.is_dir() {
            return Ok(out);
        }
        let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(io(&dir))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.is_file() && !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
            .collect();
        names.sort();
        for p in names {
            let rows = match p.extension().and_then(|e| e.to_str()) {
                Some("parquet") => read_part(&p, schema)?,
                Some("jsonl") => read_journal(&p, schema)?,
                _ => continue,
            };
            for r in rows {
                if seen.insert(r.id.clone()) {
                    out.push(r);
                }
            }
        }
        Ok(out)
    }

    /// Where a job's trace part goes.
    pub fn trace_part(&self, id: &str) -> PathBuf {
        self.trace_parts().join(format!("{id}.parquet"))
    }
}

/// Appends finished jobs to a journal and compacts it into parts.
pub struct PartWriter {
    parts: PathBuf,
    stem: String,
    schema: Vec<ColumnSpec>,
    seq: usize,
    journal: Option<(PathBuf, File)>,
    pending: Vec<StoredRow>,
}

/// Jobs per compacted part.
pub const PART_ROWS: usize = 1000;

impl PartWriter {
    /// `stem` makes this run's file names unique (shard and process).
    pub fn new(store: &Store, stem: String, schema: Vec<ColumnSpec>) -> Self {
        PartWriter { parts: store.parts(), stem, schema, seq: 0, journal: None, pending: Vec::new() }
    }

    /// Records one finished job: a line in the journal, flushed at once
    /// (so a killed process loses at most the jobs in flight).
    pub fn push(&mut self, row: StoredRow) -> Result<(), StoreError> {
        if self.journal.is_none() {
            let p = self.parts.join(format!("journal-{}-{:05}.jsonl", self.stem, self.seq));
            let f = OpenOptions::new().create(true).append(true).open(&p).map_err(io(&p))?;
            self.journal = Some((p, f));
        }
        let (p, f) = self.journal.as_mut().expect("opened");
        let line = serde_json::json!({
            "id": row.id,
            "row": row.row.iter().map(Cell::to_json).collect::<Vec<_>>(),
            "wall_seconds": row.wall_seconds,
            "work": row.work,
        });
        writeln!(f, "{line}").and_then(|_| f.flush()).map_err(io(p))?;
        self.pending.push(row);
        if self.pending.len() >= PART_ROWS {
            self.compact()?;
        }
        Ok(())
    }

    /// Writes the pending rows as a Parquet part and drops their journal.
    pub fn compact(&mut self) -> Result<(), StoreError> {
        let Some((journal, file)) = self.journal.take() else {
            return Ok(());
        };
        drop(file);
        if !self.pending.is_empty() {
            let p = self.parts.join(format!("rows-{}-{:05}.parquet", self.stem, self.seq));
            write_part(&p, &self.schema, &self.pending)?;
        }
        std::fs::remove_file(&journal).map_err(io(&journal))?;
        self.pending.clear();
        self.seq += 1;
        Ok(())
    }
}

fn part_table(schema: &[ColumnSpec], rows: &[StoredRow]) -> Table {
    let cells: Vec<Vec<Cell>> = rows.iter().map(|r| r.row.clone()).collect();
    let mut t = rows_to_table(schema, &cells);
    t.push("_wall_seconds", Column::F64(rows.iter().map(|r| r.wall_seconds).collect()));
    t.push("_work", Column::I64(rows.iter().map(|r| r.work as i64).collect()));
    t
}

fn write_part(p: &Path, schema: &[ColumnSpec], rows: &[StoredRow]) -> Result<(), StoreError> {
    write_parquet(p, &part_table(schema, rows), &[]).map_err(io(p))
}

fn read_journal(p: &Path, schema: &[ColumnSpec]) -> Result<Vec<StoredRow>, StoreError> {
    let f = File::open(p).map_err(io(p))?;
    let mut out = Vec::new();
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.map_err(io(p))?;
        // A process killed while writing leaves at most a torn last line: skip it.
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&line) else {
            continue;
        };
        let parsed = (|| {
            let id = v["id"].as_str()?.to_string();
            let cells = v["row"].as_array()?;
            if cells.len() != schema.len() {
                return None;
            }
            let row = cells.iter().zip(schema).map(|(c, s)| Cell::from_json(c, s.kind)).collect::<Option<Vec<_>>>()?;
            Some(StoredRow { id, row, wall_seconds: v["wall_seconds"].as_f64()?, work: v["work"].as_u64()? })
        })();
        match parsed {
            Some(r) => out.push(r),
            None => return Err(StoreError::JournalLine { path: p.display().to_string(), line: i + 1 }),
        }
    }
    Ok(out)
}

fn read_batches(p: &Path) -> Result<Vec<RecordBatch>, StoreError> {
    let f = File::open(p).map_err(io(p))?;
    let bad = |source| StoreError::UnreadablePart { path: p.display().to_string(), source };
    let reader = ParquetRecordBatchReaderBuilder::try_new(f).map_err(bad)?.build().map_err(bad)?;
    reader.collect::<Result<Vec<_>, _>>().map_err(|e| bad(e.into()))
}

fn read_part(p: &Path, schema: &[ColumnSpec]) -> Result<Vec<StoredRow>, StoreError> {
    let mismatch = |column: &str| StoreError::PartColumn { path: p.display().to_string(), column: column.to_string() };
    let mut out = Vec::new();
    for batch in read_batches(p)? {
        let col = |name: &str| batch.column_by_name(name).ok_or_else(|| mismatch(name));
        let mut columns = Vec::new();
        for s in schema {
            columns.push(col(&s.name)?.clone());
        }
        let wall = col("_wall_seconds")?
            .as_any()
            .downcast_ref::<Float64Array>()
            .ok_or_else(|| mismatch("_wall_seconds"))?
            .clone();
        let work = col("_work")?.as_any().downcast_ref::<Int64Array>().ok_or_else(|| mismatch("_work"))?.clone();
        for i in 0..batch.num_rows() {
            let mut row = Vec::with_capacity(schema.len());
            for (s, a) in schema.iter().zip(&columns) {
                row.push(cell_at(a.as_ref(), i, s.kind).ok_or_else(|| mismatch(&s.name))?);
            }
            let id = match &row[0] {
                Cell::Str(s) => s.clone(),
                _ => return Err(mismatch(&schema[0].name)),
            };
            out.push(StoredRow { id, row, wall_seconds: wall.value(i), work: work.value(i) as u64 });
        }
    }
    Ok(out)
}

fn cell_at(a: &dyn Array, i: usize, kind: ColumnKind) -> Option<Cell> {
    if a.is_null(i) {
        return Some(if kind == ColumnKind::F64 { Cell::F64(f64::NAN) } else { Cell::Null });
    }
    Some(match kind {
        ColumnKind::F64 => Cell::F64(a.as_any().downcast_ref::<Float64Array>()?.value(i)),
        ColumnKind::I64 => Cell::I64(a.as_any().downcast_ref::<Int64Array>()?.value(i)),
        ColumnKind::Bool => Cell::Bool(a.as_any().downcast_ref::<BooleanArray>()?.value(i)),
        ColumnKind::Str => Cell::Str(a.as_any().downcast_ref::<StringArray>()?.value(i).to_string()),
    })
}

/// The metadata every merged table carries.
pub fn table_metadata(m: &Manifest) -> Vec<(String, String)> {
    vec![
        ("gaitsweep.sweep".into(), m.name.clone()),
        ("gaitsweep.sweep_spec".into(), m.spec.clone()),
        ("gaitsweep.overrides".into(), serde_json::to_string(&m.overrides).expect("strings")),
        ("gaitsweep.base_config".into(), m.base_config.clone()),
        ("gaitsweep.identity".into(), m.identity.clone()),
        ("gaitsweep.version".into(), m.version.clone()),
        ("gaitsweep.git_revision".into(), m.git_revision.clone()),
    ]
}

/// What a merge produced.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    pub rows: usize,
    pub missing: usize,
    pub traces: usize,
}

/// Compacts the parts into `summary.parquet`, `timings.parquet` and
/// `traces/traces.parquet`, keeping the jobs of `ids` (the current plan),
/// sorted by job id: the bytes depend only on the finished jobs' results.
pub fn merge(store: &Store, manifest: &Manifest, ids: &[String]) -> Result<MergeReport, StoreError> {
    let wanted: HashSet<&str> = ids.iter().map(String::as_str).collect();
    let mut rows: Vec<StoredRow> =
        store.read_rows(&manifest.schema)?.into_iter().filter(|r| wanted.contains(r.id.as_str())).collect();
    rows.sort_by(|a, b| a.id.cmp(&b.id));
    let meta = table_metadata(manifest);
    let cells: Vec<Vec<Cell>> = rows.iter().map(|r| r.row.clone()).collect();
    let summary = rows_to_table(&manifest.schema, &cells);
    let sp = store.summary_path();
    write_parquet(&sp, &summary, &meta).map_err(io(&sp))?;
    let mut timings = Table::default();
    timings.push("job_id", Column::Str(rows.iter().map(|r| r.id.clone()).collect()));
    timings.push("wall_seconds", Column::F64(rows.iter().map(|r| r.wall_seconds).collect()));
    timings.push("strides", Column::I64(rows.iter().map(|r| r.work as i64).collect()));
    timings.push(
        "us_per_stride",
        Column::F64(
            rows.iter().map(|r| if r.work > 0 { r.wall_seconds * 1e6 / r.work as f64 } else { f64::NAN }).collect(),
        ),
    );
    let tp = store.timings_path();
    write_parquet(&tp, &timings, &meta).map_err(io(&tp))?;
    let traces = merge_traces(store, &rows, &meta)?;
    Ok(MergeReport { rows: rows.len(), missing: ids.len().saturating_sub(rows.len()), traces })
}

fn merge_traces(store: &Store, rows: &[StoredRow], meta: &[(String, String)]) -> Result<usize, StoreError> {
    let parts: Vec<(&str, PathBuf)> =
        rows.iter().map(|r| (r.id.as_str(), store.trace_part(&r.id))).filter(|(_, p)| p.exists()).collect();
    let out = store.traces_path();
    if parts.is_empty() {
        return Ok(0);
    }
    std::fs::create_dir_all(out.parent().expect("has parent")).map_err(io(&out))?;
    let props = parquet::file::properties::WriterProperties::builder()
        .set_compression(parquet::basic::Compression::UNCOMPRESSED)
        .set_key_value_metadata(Some(
            meta.iter().map(|(k, v)| parquet::file::metadata::KeyValue::new(k.clone(), v.clone())).collect(),
        ))
        .set_created_by(format!("gaitsweep {}", env!("CARGO_PKG_VERSION")))
        .build();
    write_atomic(&out, |file| {
        let mut writer: Option<ArrowWriter<File>> = None;
        let mut first: Option<Arc<Schema>> = None;
        for (id, p) in &parts {
            for batch in read_batches(p).map_err(std::io::Error::other)? {
                // Prepend the job id; one row group per job.
                let mut fields = vec![Arc::new(Field::new("job_id", DataType::Utf8, false))];
                fields.extend(batch.schema().fields().iter().cloned());
                let schema = Arc::new(Schema::new(fields));
                let mut cols: Vec<Arc<dyn Array>> = vec![Arc::new(StringArray::from(vec![*id; batch.num_rows()]))];
                cols.extend(batch.columns().iter().cloned());
                let b = RecordBatch::try_new(schema.clone(), cols).map_err(std::io::Error::other)?;
                if first.as_ref().is_some_and(|f| f.fields() != schema.fields()) {
                    return Err(std::io::Error::other(StoreError::TraceColumns { path: p.display().to_string() }));
                }
                if writer.is_none() {
                    writer = Some(
                        ArrowWriter::try_new(file.try_clone()?, schema.clone(), Some(props.clone()))
                            .map_err(std::io::Error::other)?,
                    );
                    first = Some(schema);
                }
                let w = writer.as_mut().expect("created");
                w.write(&b).map_err(std::io::Error::other)?;
                w.flush().map_err(std::io::Error::other)?;
            }
        }
        if let Some(w) = writer.take() {
            w.close().map_err(std::io::Error::other)?;
        }
        Ok(())
    })
    .map_err(|e| unwrap_store_error(e, &out))?;
    Ok(parts.len())
}

#[cfg(test)]
mod tests {
    use super::super::Blame;
    use super::*;

    /// A fresh folder, removed with its contents when dropped (also on panic).
    fn scratch(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new().prefix(&format!("gaitsweep-store-{name}-")).tempdir().unwrap()
    }

    fn manifest(schema: Vec<ColumnSpec>) -> Manifest {
        Manifest {
            format: FORMAT,
            name: "t".into(),
            identity: "0123456789abcdef".into(),
            spec: "name = \"t\"\n".into(),
            spec_path: "t.toml".into(),
            overrides: vec![],
            base_config: String::new(),
            jobs: 1,
            schema,
            version: "0".into(),
            git_revision: "unknown".into(),
        }
    }

    fn schema() -> Vec<ColumnSpec> {
        vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("x", ColumnKind::F64)]
    }

    fn row(id: &str, x: f64) -> StoredRow {
        StoredRow { id: id.into(), row: vec![Cell::Str(id.into()), Cell::F64(x)], wall_seconds: 0.5, work: 3 }
    }

    /// The error's message with the folder written as `DIR`, and whether it is the user's input.
    fn said(e: StoreError, dir: &Path) -> (String, bool) {
        let input = e.is_input();
        (e.to_string().replace(&dir.display().to_string(), "DIR"), input)
    }

    #[test]
    fn folders_that_are_not_this_sweeps_are_refused_by_name() {
        let tmp = scratch("folders");
        let d = tmp.path();
        let file = d.join("file");
        std::fs::write(&file, "").unwrap();
        let e = Store::new(&file).create().unwrap_err();
        assert_eq!(said(e, d), ("DIR/file: exists and is not a folder".into(), true));
        let foreign = d.join("foreign");
        std::fs::create_dir_all(&foreign).unwrap();
        std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
        let e = Store::new(&foreign).create().unwrap_err();
        let want = "DIR/foreign: the folder is not empty and holds no gaitsweep manifest; choose another --out";
        assert_eq!(said(e, d), (want.into(), true));
        let store = Store::new(d.join("sweep"));
        store.create().unwrap();
        let held = store.lock(Shard { index: 1, count: 2 }).unwrap();
        let e = store.lock_exclusive().unwrap_err();
        let want = "DIR/sweep: another gaitsweep run is writing into this folder (lock held); wait for it or use \
                    another --out";
        assert_eq!(said(e, d), (want.into(), true));
        let e = store.lock(Shard { index: 1, count: 2 }).unwrap_err();
        assert!(matches!(e, StoreError::Locked { .. }));
        store.lock(Shard { index: 2, count: 2 }).unwrap();
        drop(held);
    }

    #[test]
    fn manifests_of_other_tools_or_layouts_are_refused_by_name() {
        let tmp = scratch("manifests");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        std::fs::write(store.manifest_path(), "{").unwrap();
        let e = store.read_manifest().unwrap_err();
        let want = "DIR/manifest.json: not a gaitsweep manifest (EOF while parsing an object at line 1 column 1)";
        assert_eq!(said(e, d), (want.into(), true));
        let mut m = manifest(schema());
        m.format = FORMAT + 1;
        store.write_manifest(&m).unwrap();
        let e = store.read_manifest().unwrap_err();
        assert_eq!(
            said(e, d),
            (format!("DIR/manifest.json: layout version {} (this gaitsweep reads 1)", FORMAT + 1), true)
        );
    }

    #[test]
    fn parts_that_do_not_fit_are_refused_by_file_line_and_column() {
        let tmp = scratch("parts");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        let journal = store.parts().join("journal-a.jsonl");
        let line = |cells: &str| format!("{{\"id\":\"j\",\"row\":[{cells}],\"wall_seconds\":1.0,\"work\":2}}\n");
        std::fs::write(&journal, line("\"j\",1.0") + &line("\"j\"")).unwrap();
        let e = store.read_rows(&schema()).unwrap_err();
        assert_eq!(said(e, d), ("DIR/parts/journal-a.jsonl: line 2 does not fit this sweep's columns".into(), true));
        std::fs::remove_file(&journal).unwrap();

        let part = store.parts().join("rows-a.parquet");
        let other = vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("y", ColumnKind::F64)];
        write_part(&part, &other, &[row("j", 1.0)]).unwrap();
        let e = store.read_rows(&schema()).unwrap_err();
        assert_eq!(said(e, d), ("DIR/parts/rows-a.parquet: column `x` does not fit this sweep's columns".into(), true));
        let as_int = vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("x", ColumnKind::I64)];
        let e = store.read_rows(&as_int).unwrap_err();
        assert!(matches!(&e, StoreError::PartColumn { column, .. } if column == "x"), "{e}");

        std::fs::write(&part, "not parquet").unwrap();
        let e = store.read_rows(&schema()).unwrap_err();
        assert!(matches!(e, StoreError::UnreadablePart { .. }), "{e:?}");
        let (message, input) = said(e, d);
        assert!(message.starts_with("DIR/parts/rows-a.parquet: unreadable part (Parquet error: "), "{message}");
        assert!(input);
    }

    #[test]
    fn traces_with_other_columns_are_refused_by_file() {
        let tmp = scratch("traces");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        for (id, column) in [("a", "x"), ("b", "y")] {
            let mut t = Table::default();
            t.push(column, Column::F64(vec![1.0]));
            write_parquet(&store.trace_part(id), &t, &[]).unwrap();
        }
        let m = manifest(schema());
        let mut w = PartWriter::new(&store, "t".into(), schema());
        w.push(row("a", 1.0)).unwrap();
        w.push(row("b", 2.0)).unwrap();
        let e = merge(&store, &m, &["a".into(), "b".into()]).unwrap_err();
        assert_eq!(said(e, d), ("DIR/parts/traces/b.parquet: trace columns differ from the other jobs'".into(), true));
    }

    #[test]
    fn io_errors_name_the_path_and_are_failures() {
        let e = io(Path::new("/x/summary.parquet"))(std::io::Error::other("disk full"));
        assert_eq!((e.to_string(), e.is_input()), ("/x/summary.parquet: disk full".into(), false));
        // An I/O error that carries a store error is that error.
        let inner = std::io::Error::other(StoreError::TraceColumns { path: "p".into() });
        let e = unwrap_store_error(inner, Path::new("/x"));
        assert_eq!(e.to_string(), "p: trace columns differ from the other jobs'");
        let e = unwrap_store_error(std::io::Error::other("disk full"), Path::new("/x"));
        assert_eq!(e.to_string(), "/x: disk full");
    }

    #[test]
    fn journal_lines_round_trip_floats_exactly() {
        let tmp = scratch("journal");
        let store = Store::new(tmp.path());
        store.create().unwrap();
        let schema = vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("x", ColumnKind::F64)];
        let mut w = PartWriter::new(&store, "t".into(), schema.clone());
        // Values whose shortest decimal form needs 17 digits.
        let xs = [0.0019203938167908173, 0.1 + 0.2, 1e-310, -2.2250738585072014e-308, 0.41739589827630397];
        for (i, x) in xs.iter().enumerate() {
            w.push(StoredRow {
                id: format!("{i}"),
                row: vec![Cell::Str(format!("{i}")), Cell::F64(*x)],
                wall_seconds: 0.5,
                work: 3,
            })
            .unwrap();
        }
        let rows = store.read_rows(&schema).unwrap();
        for (r, x) in rows.iter().zip(xs) {
            assert_eq!(r.row[1], Cell::F64(x));
        }
        // A torn last line (a killed process) is skipped.
        let journal = std::fs::read_dir(store.parts())
            .unwrap()
            .filter_map(Result::ok)
            .find(|e| e.path().extension().is_some_and(|x| x == "jsonl"))
            .unwrap()
            .path();
        let mut f = OpenOptions::new().append(true).open(&journal).unwrap();
        write!(f, "{{\"id\":\"9\",\"row\":[\"9\",0.12").unwrap();
        assert_eq!(store.read_rows(&schema).unwrap().len(), xs.len());
    }
}
