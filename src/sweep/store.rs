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
use std::io::Write;
use std::path::{Path, PathBuf};

use arrow_array::{Array, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde::{Deserialize, Serialize};

use super::plan::id_key;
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
    #[error("{path}: unreadable part ({source}); delete it to run its jobs again")]
    UnreadablePart { path: String, source: parquet::errors::ParquetError },
    #[error(
        "{dir}/parts: missing or not a folder; it holds the finished jobs, so there is nothing to merge (the \
         results beside it are left as they are)"
    )]
    NoParts { dir: String },
    #[error(
        "{path} holds {lost} of this sweep's jobs that parts/ does not (e.g. job {example}); merging would lose \
         them, so it is left as it is. Restore parts/, or run the sweep again to redo them"
    )]
    WouldLose { path: String, lost: usize, example: String },
    #[error("{path}: column `{column}` does not fit this sweep's columns")]
    PartColumn { path: String, column: String },
    #[error("{path}: trace columns differ from the other jobs'")]
    TraceColumns { path: String },
    /// Results of two platforms' math would mix (issue 13).
    #[error(transparent)]
    Platform(Box<super::platforms::PlatformError>),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
}

impl super::Blame for StoreError {
    /// A folder in a state that a merge must not touch is a failure (exit
    /// 1), as is an I/O error; the rest is the user's to fix.
    fn is_input(&self) -> bool {
        !matches!(self, StoreError::Io { .. } | StoreError::NoParts { .. } | StoreError::WouldLose { .. })
    }
}

/// Why a journal line was skipped: it does not hold a finished job that
/// can be trusted, so the job counts as not done and runs again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkipReason {
    /// Not a JSON object (a line torn by a killed process, or damaged).
    Unreadable,
    /// No integrity check, or one that does not match the line's bytes.
    Checksum,
    /// The line's `id` is not its row's `job_id`.
    IdMismatch,
}

impl std::fmt::Display for SkipReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SkipReason::Unreadable => "not a complete line",
            SkipReason::Checksum => "checksum does not match",
            SkipReason::IdMismatch => "id does not match its row's job_id",
        })
    }
}

/// A journal line skipped, where, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkippedLine {
    pub path: String,
    pub line: usize,
    pub why: SkipReason,
}

impl std::fmt::Display for SkippedLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} line {}: {}", self.path, self.line, self.why)
    }
}

/// Every stored row (first occurrence of each id) and the journal lines skipped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StoredRows {
    pub rows: Vec<StoredRow>,
    pub skipped: Vec<SkippedLine>,
}

/// Names a run may leave in a folder before its manifest is there: the
/// locks, `parts/`, and a manifest being written (see `export::temporary_name`).
fn ours_before_the_manifest(name: &str) -> bool {
    name.starts_with(".lock") || name == "parts" || name.starts_with(".manifest.json.tmp-")
}

pub(super) fn io(path: &Path) -> impl Fn(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io { path: path.display().to_string(), source }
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

    /// What the folder holds, read without writing anything: its manifest,
    /// or none (a new or empty folder); refuses a path that is not a folder,
    /// a folder holding something other than a gaitsweep sweep, and a
    /// manifest that cannot be read.
    pub fn precheck(&self) -> Result<Option<Manifest>, StoreError> {
        if self.dir.exists() && !self.dir.is_dir() {
            return Err(StoreError::NotAFolder { dir: self.dir.display().to_string() });
        }
        if !self.dir.is_dir() {
            return Ok(None);
        }
        if let Some(m) = self.read_manifest()? {
            return Ok(Some(m));
        }
        let entries = std::fs::read_dir(&self.dir).map_err(io(&self.dir))?;
        let names: Vec<String> =
            entries.filter_map(Result::ok).map(|e| e.file_name().to_string_lossy().into()).collect();
        if names.iter().any(|n| n == "manifest.json") {
            // Renamed into place since it was read: another starter racing into this folder.
            if let Some(m) = self.read_manifest()? {
                return Ok(Some(m));
            }
        }
        if names.iter().any(|n| !ours_before_the_manifest(n)) {
            return Err(StoreError::Foreign { dir: self.dir.display().to_string() });
        }
        Ok(None)
    }

    /// Creates the folder (and `parts/`), refusing a folder that holds
    /// something other than a gaitsweep sweep (nothing is written then).
    pub fn create(&self) -> Result<(), StoreError> {
        self.precheck()?;
        self.create_parts()
    }

    /// Creates the folder and `parts/traces/`.
    pub fn create_parts(&self) -> Result<(), StoreError> {
        std::fs::create_dir_all(self.trace_parts()).map_err(io(&self.dir))
    }

    /// Waits for, and takes, the claim lock: held while a run checks and
    /// writes the manifest, so that starters racing into one new folder see
    /// each other's manifest (the folder must exist).
    pub fn claim_lock(&self) -> Result<Locks, StoreError> {
        std::fs::create_dir_all(&self.dir).map_err(io(&self.dir))?;
        let p = self.dir.join(".lock-claim");
        let f = OpenOptions::new().create(true).truncate(false).write(true).open(&p).map_err(io(&p))?;
        f.lock().map_err(io(&p))?;
        Ok(Locks { _files: vec![f] })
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
        let text = super::platforms::manifest_text(m);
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
        self.read_stored(schema).map(|r| r.rows)
    }

    /// Every stored row, first occurrence of each id, and the journal lines
    /// skipped (their jobs are not done).
    pub fn read_stored(&self, schema: &[ColumnSpec]) -> Result<StoredRows, StoreError> {
        self.over_listing(|files| {
            let mut seen = HashSet::new();
            let mut out = StoredRows::default();
            for p in files {
                for r in read_source(p, schema, &mut out.skipped)? {
                    if seen.insert(r.id.clone()) {
                        out.rows.push(r);
                    }
                }
            }
            Ok(out)
        })
    }

    /// The jobs finished in this folder, as sorted [`id_key`]s (8 bytes a
    /// job; ids no plan makes are left out), and the journal lines skipped.
    /// One part or journal is read at a time.
    pub fn read_done(&self, schema: &[ColumnSpec]) -> Result<(Vec<u64>, Vec<SkippedLine>), StoreError> {
        self.over_listing(|files| {
            let mut keys = Vec::new();
            let mut skipped = Vec::new();
            for p in files {
                keys.extend(read_source(p, schema, &mut skipped)?.iter().filter_map(|r| id_key(&r.id)));
            }
            keys.sort_unstable();
            keys.dedup();
            Ok((keys, skipped))
        })
    }

    /// `read` over the listing of `parts/`, listed again while a journal
    /// of it vanishes before it is read: another process running jobs in
    /// this folder compacted it, and its rows are in a part written before
    /// the journal was removed (`PartWriter::compact`), which the new
    /// listing holds.
    pub(super) fn over_listing<T>(
        &self,
        mut read: impl FnMut(&[PathBuf]) -> Result<T, StoreError>,
    ) -> Result<T, StoreError> {
        let mut attempts = 0;
        loop {
            match read(&self.part_files()?) {
                Err(StoreError::Io { path, source })
                    if source.kind() == std::io::ErrorKind::NotFound && path.ends_with(".jsonl") && attempts < 100 =>
                {
                    attempts += 1;
                }
                other => return other,
            }
        }
    }

    /// The parts and journals in `parts/`, in name order (none without `parts/`).
    pub(super) fn part_files(&self) -> Result<Vec<PathBuf>, StoreError> {
        let dir = self.parts();
        if !dir.is_dir() {
            return Ok(Vec::new());
        }
        let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(io(&dir))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.is_file() && !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
            .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("parquet" | "jsonl")))
            .collect();
        names.sort();
        Ok(names)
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
        writeln!(f, "{}", journal_line(&row)).and_then(|_| f.flush()).map_err(io(p))?;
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

pub(super) fn part_table(schema: &[ColumnSpec], rows: &[StoredRow]) -> Table {
    let cells: Vec<Vec<Cell>> = rows.iter().map(|r| r.row.clone()).collect();
    let mut t = rows_to_table(schema, &cells);
    t.push("_wall_seconds", Column::F64(rows.iter().map(|r| r.wall_seconds).collect()));
    t.push("_work", Column::I64(rows.iter().map(|r| r.work as i64).collect()));
    t
}

fn write_part(p: &Path, schema: &[ColumnSpec], rows: &[StoredRow]) -> Result<(), StoreError> {
    write_parquet(p, &part_table(schema, rows), &super::platforms::with_platform(&[])).map_err(io(p))
}

/// What ends a journal line before its check: `,"check":"` + 16 hex digits + `"}`.
const CHECK_KEY: &str = ",\"check\":\"";

/// One journal line: the job as a JSON object whose last member, `check`,
/// is the first 16 hex digits of SHA-256 over the object's bytes without it.
fn journal_line(row: &StoredRow) -> String {
    let body = serde_json::json!({
        "id": row.id,
        "row": row.row.iter().map(Cell::to_json).collect::<Vec<_>>(),
        "wall_seconds": row.wall_seconds,
        "work": row.work,
        "platform": crate::platform::Platform::current(),
    })
    .to_string();
    let check = super::plan::hex16(&body);
    format!("{}{CHECK_KEY}{check}\"}}", &body[..body.len() - 1])
}

/// The object of a journal line whose check matches its bytes.
pub(super) fn checked_body(line: &str) -> Option<String> {
    let at = line.rfind(CHECK_KEY)?;
    let check = line[at + CHECK_KEY.len()..].strip_suffix("\"}")?;
    let body = format!("{}}}", &line[..at]);
    (super::plan::hex16(&body) == check).then_some(body)
}

fn read_journal(p: &Path, schema: &[ColumnSpec], skipped: &mut Vec<SkippedLine>) -> Result<Vec<StoredRow>, StoreError> {
    let bytes = std::fs::read(p).map_err(io(p))?;
    let mut out = Vec::new();
    // Lines are split on bytes: a damaged line need not be UTF-8.
    for (i, line) in bytes.split(|b| *b == b'\n').enumerate().filter(|(_, l)| !l.is_empty()) {
        let mut skip = |why| skipped.push(SkippedLine { path: p.display().to_string(), line: i + 1, why });
        let text = String::from_utf8_lossy(line);
        if serde_json::from_str::<serde_json::Value>(&text).is_err() {
            skip(SkipReason::Unreadable);
            continue;
        }
        let Some(body) = checked_body(&text) else {
            skip(SkipReason::Checksum);
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&body).expect("checked JSON");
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
            Some(r) if schema.first().is_some_and(|c| c.name == "job_id") && r.row[0] != Cell::Str(r.id.clone()) => {
                skip(SkipReason::IdMismatch)
            }
            Some(r) => out.push(r),
            None => return Err(StoreError::JournalLine { path: p.display().to_string(), line: i + 1 }),
        }
    }
    Ok(out)
}

pub(super) fn read_batches(p: &Path) -> Result<Vec<RecordBatch>, StoreError> {
    let f = File::open(p).map_err(io(p))?;
    let bad = |source| StoreError::UnreadablePart { path: p.display().to_string(), source };
    let reader = ParquetRecordBatchReaderBuilder::try_new(f).map_err(bad)?.build().map_err(bad)?;
    reader.collect::<Result<Vec<_>, _>>().map_err(|e| bad(e.into()))
}

/// The rows of one part or journal (`p`'s extension says which).
pub(super) fn read_source(
    p: &Path,
    schema: &[ColumnSpec],
    skipped: &mut Vec<SkippedLine>,
) -> Result<Vec<StoredRow>, StoreError> {
    match p.extension().and_then(|e| e.to_str()) {
        Some("jsonl") => read_journal(p, schema, skipped),
        _ => read_part(p, schema),
    }
}

fn read_part(p: &Path, schema: &[ColumnSpec]) -> Result<Vec<StoredRow>, StoreError> {
    let mut out = Vec::new();
    for batch in read_batches(p)? {
        out.extend(batch_rows(p, &batch, schema)?);
    }
    Ok(out)
}

/// The rows of one record batch of a part at `p`, checked against `schema`.
pub(super) fn batch_rows(p: &Path, batch: &RecordBatch, schema: &[ColumnSpec]) -> Result<Vec<StoredRow>, StoreError> {
    let mismatch = |column: &str| StoreError::PartColumn { path: p.display().to_string(), column: column.to_string() };
    let mut out = Vec::with_capacity(batch.num_rows());
    {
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

#[cfg(test)]
pub(super) mod tests {
    use super::super::Blame;
    use super::super::merge::{MergeReport, Wanted};
    use super::*;

    /// Merges the jobs of `ids`.
    fn merge(store: &Store, m: &Manifest, ids: &[String]) -> Result<MergeReport, StoreError> {
        super::super::merge::merge(store, m, &Wanted::ids(ids))
    }

    /// A fresh folder, removed with its contents when dropped (also on panic).
    fn scratch(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new().prefix(&format!("gaitsweep-store-{name}-")).tempdir().unwrap()
    }

    /// A manifest of `schema` for tests (the merge's too).
    pub(in crate::sweep) fn manifest(schema: Vec<ColumnSpec>) -> Manifest {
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
    fn a_journal_compacted_between_listing_and_reading_is_read_from_its_part() {
        let tmp = scratch("vanish");
        let store = Store::new(tmp.path());
        store.create().unwrap();
        let mut w = PartWriter::new(&store, "a".into(), schema());
        w.push(row("j1", 1.0)).unwrap();
        w.push(row("j2", 2.0)).unwrap();
        // Another process's writer: listed while journaled, compacted before it is read.
        let mut compacted = false;
        let done = store
            .over_listing(|files| {
                if !compacted {
                    assert!(files.iter().all(|f| f.extension().unwrap() == "jsonl"), "{files:?}");
                    w.compact().unwrap();
                    compacted = true;
                }
                let mut skipped = Vec::new();
                let mut ids = Vec::new();
                for f in files {
                    ids.extend(read_source(f, &schema(), &mut skipped)?.into_iter().map(|r| r.id));
                }
                Ok(ids)
            })
            .unwrap();
        assert!(compacted);
        assert_eq!(done, ["j1", "j2"]);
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
        let short = StoredRow { row: vec![Cell::Str("j".into())], ..row("j", 1.0) };
        std::fs::write(&journal, format!("{}\n{}\n", journal_line(&row("j", 1.0)), journal_line(&short))).unwrap();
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
        assert!(message.ends_with("); delete it to run its jobs again"), "{message}");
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
            write_parquet(&store.trace_part(id), &t, &super::super::platforms::with_platform(&[])).unwrap();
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
        let stored = store.read_stored(&schema).unwrap();
        assert_eq!(stored.rows.len(), xs.len());
        let torn = SkippedLine { path: journal.display().to_string(), line: xs.len() + 1, why: SkipReason::Unreadable };
        assert_eq!(stored.skipped, [torn]);
    }

    #[test]
    fn journal_lines_that_fail_their_check_are_skipped_counted_and_not_done() {
        let tmp = scratch("integrity");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        let journal = store.parts().join("journal-a.jsonl");
        let good = journal_line(&row("a", 1.0));
        let edited = journal_line(&row("b", 2.0)).replace("2.0", "3.0");
        // A fake job: the line's id is not its row's job_id (and its check is right).
        let fake = journal_line(&StoredRow { id: "c".into(), ..row("d", 4.0) });
        let unchecked = "{\"id\":\"e\",\"row\":[\"e\",5.0],\"wall_seconds\":0.5,\"work\":3}";
        let binary = "\u{0}\u{1}garbage";
        std::fs::write(&journal, [good.as_str(), &edited, &fake, unchecked, binary].join("\n") + "\n").unwrap();
        let stored = store.read_stored(&schema()).unwrap();
        assert_eq!(stored.rows, [row("a", 1.0)]);
        let said: Vec<String> =
            stored.skipped.iter().map(|s| s.to_string().replace(&d.display().to_string(), "DIR")).collect();
        assert_eq!(
            said,
            [
                "DIR/parts/journal-a.jsonl line 2: checksum does not match",
                "DIR/parts/journal-a.jsonl line 3: id does not match its row's job_id",
                "DIR/parts/journal-a.jsonl line 4: checksum does not match",
                "DIR/parts/journal-a.jsonl line 5: not a complete line",
            ]
        );
        // The merge reports them and counts their jobs as missing.
        let m = manifest(schema());
        let ids: Vec<String> = ["a", "b", "c", "d", "e"].map(String::from).to_vec();
        let r = merge(&store, &m, &ids).unwrap();
        assert_eq!((r.rows, r.missing, r.skipped.len()), (1, 4, 4));
    }

    #[test]
    fn a_merge_never_replaces_results_with_fewer_jobs_and_writes_nothing_then() {
        let tmp = scratch("no-loss");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        let m = manifest(schema());
        let ids: Vec<String> = ["a", "b"].map(String::from).to_vec();
        let mut t = Table::default();
        t.push("x", Column::F64(vec![1.0]));
        write_parquet(&store.trace_part("a"), &t, &super::super::platforms::with_platform(&[])).unwrap();
        let mut w = PartWriter::new(&store, "t".into(), schema());
        w.push(row("a", 1.0)).unwrap();
        w.push(row("b", 2.0)).unwrap();
        w.compact().unwrap();
        assert_eq!(merge(&store, &m, &ids).unwrap().rows, 2);
        let files = [store.summary_path(), store.timings_path(), store.traces_path()];
        let before: Vec<Vec<u8>> = files.iter().map(|p| std::fs::read(p).unwrap()).collect();
        let unchanged = || files.iter().zip(&before).all(|(p, b)| std::fs::read(p).ok().as_ref() == Some(b));
        let said = |e: StoreError| (e.is_input(), e.to_string().replace(&d.display().to_string(), "DIR"));

        // The trace parts deleted: the merged traces would lose job a.
        std::fs::rename(store.trace_parts(), d.join("kept-traces")).unwrap();
        std::fs::create_dir(store.trace_parts()).unwrap();
        let e = merge(&store, &m, &ids).unwrap_err();
        let want = "DIR/traces/traces.parquet holds 1 of this sweep's jobs that parts/ does not (e.g. job a); merging \
                    would lose them, so it is left as it is. Restore parts/, or run the sweep again to redo them";
        assert_eq!(said(e), (false, want.to_string()));
        assert!(unchanged());
        std::fs::remove_dir(store.trace_parts()).unwrap();
        std::fs::rename(d.join("kept-traces"), store.trace_parts()).unwrap();

        // parts/ emptied, deleted, or a file.
        std::fs::rename(store.parts(), d.join("kept")).unwrap();
        std::fs::create_dir(store.parts()).unwrap();
        let e = merge(&store, &m, &ids).unwrap_err();
        let want = "DIR/summary.parquet holds 2 of this sweep's jobs that parts/ does not (e.g. job a); merging would \
                    lose them, so it is left as it is. Restore parts/, or run the sweep again to redo them";
        assert_eq!(said(e), (false, want.to_string()));
        std::fs::remove_dir(store.parts()).unwrap();
        let no_parts = "DIR/parts: missing or not a folder; it holds the finished jobs, so there is nothing to merge \
                        (the results beside it are left as they are)";
        assert_eq!(said(merge(&store, &m, &ids).unwrap_err()), (false, no_parts.to_string()));
        std::fs::write(store.parts(), "").unwrap();
        assert_eq!(said(merge(&store, &m, &ids).unwrap_err()), (false, no_parts.to_string()));
        assert!(unchanged());
        std::fs::remove_file(store.parts()).unwrap();

        // The summary deleted (to be remade) and parts/ emptied: the timings still hold the jobs.
        std::fs::rename(store.summary_path(), d.join("kept-summary")).unwrap();
        std::fs::create_dir(store.parts()).unwrap();
        let e = merge(&store, &m, &ids).unwrap_err();
        let want = "DIR/timings.parquet holds 2 of this sweep's jobs that parts/ does not (e.g. job a); merging would \
                    lose them, so it is left as it is. Restore parts/, or run the sweep again to redo them";
        assert_eq!(said(e), (false, want.to_string()));
        assert!(!store.summary_path().exists());
        std::fs::remove_dir(store.parts()).unwrap();
        std::fs::rename(d.join("kept-summary"), store.summary_path()).unwrap();
        assert!(unchanged());
        std::fs::rename(d.join("kept"), store.parts()).unwrap();

        // A plan that no longer holds b may drop it; the traces then hold a only.
        assert_eq!(merge(&store, &m, &ids[..1]).unwrap().rows, 1);
        // A damaged summary is rewritten from the parts.
        std::fs::write(store.summary_path(), "PAR1 truncated").unwrap();
        assert_eq!(merge(&store, &m, &ids).unwrap().rows, 2);
        assert_eq!(std::fs::read(store.summary_path()).unwrap(), before[0]);
        let leftovers: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }

    #[test]
    fn a_folder_is_checked_without_writing_anything() {
        let tmp = scratch("precheck");
        let d = tmp.path();
        let store = Store::new(d.join("new"));
        assert_eq!(store.precheck().unwrap(), None);
        assert!(!store.dir.exists());
        std::fs::create_dir_all(&store.dir).unwrap();
        // What another starter leaves before its manifest is there is not foreign.
        for name in [".lock", ".lock-claim", ".lock-shard-1-of-2", "parts", ".manifest.json.tmp-77"] {
            std::fs::write(store.dir.join(name), "").unwrap();
        }
        assert_eq!(store.precheck().unwrap(), None);
        std::fs::write(store.manifest_path(), "{").unwrap();
        let before: Vec<_> =
            std::fs::read_dir(&store.dir).unwrap().filter_map(Result::ok).map(|e| e.file_name()).collect();
        assert!(matches!(store.precheck(), Err(StoreError::BadManifest { .. })));
        assert!(matches!(store.create(), Err(StoreError::BadManifest { .. })));
        let after: Vec<_> =
            std::fs::read_dir(&store.dir).unwrap().filter_map(Result::ok).map(|e| e.file_name()).collect();
        assert_eq!(before.len(), after.len());
    }
}
