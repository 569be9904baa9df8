//! The finished jobs of a sweep folder: journals (a checked line per job,
//! appended as it finishes), the Parquet parts they are compacted into, and
//! trace parts. Every line and every part carries the sweep's identity, and
//! every part a check of its content (SHA-256 over its columns' values),
//! so that nothing of another sweep is ever counted as done, and nothing
//! damaged is ever read as a result.
//!
//! Every reader parses before it trusts: whatever the bytes, a reader
//! returns rows that were written as they are, skips what a killed process
//! tore (a journal's last line; a part the crash left empty or zero-filled,
//! which is set aside and its jobs run again), or refuses the file by name.

use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{Array, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use sha2::{Digest, Sha256};

use super::layout::{self, Role};
use super::plan::id_key;
use super::store::{Listing, Store, StoreError, io, read_error};
use super::{Cell, ColumnKind, ColumnSpec, rows_to_table};
use crate::export::{Column, Table, write_parquet};
use crate::platform::{METADATA_KEY, Platform};

/// Metadata key of a part's (and a trace part's) sweep identity.
pub const IDENTITY_KEY: &str = "gaitsweep.identity";
/// Metadata key of a part's content check.
pub const CHECK_KEY_META: &str = "gaitsweep.check";
/// Metadata key of a trace part's job id.
pub const JOB_KEY: &str = "gaitsweep.job_id";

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

/// Every stored row (first occurrence of each id), the journal lines
/// skipped, and the parts found torn (left out; see [`survey`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StoredRows {
    pub rows: Vec<StoredRow>,
    pub skipped: Vec<SkippedLine>,
    pub torn: Vec<PathBuf>,
}

/// A finished job as stored: its summary row and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRow {
    pub id: String,
    pub row: Vec<Cell>,
    pub wall_seconds: f64,
    pub work: u64,
}

impl StoredRow {
    /// Whether `other` holds the same result, bit for bit, as the folder
    /// stores it (a float column's null is NaN, a string column's is ""),
    /// and the same work; the wall time is the machine's, not compared.
    pub fn same_result(&self, other: &StoredRow, schema: &[ColumnSpec]) -> bool {
        self.id == other.id
            && self.work == other.work
            && self.row.len() == other.row.len()
            && self.row.iter().zip(&other.row).zip(schema).all(|((a, b), c)| stored(a, c.kind) == stored(b, c.kind))
    }
}

/// A cell as the folder stores it: what comparing two stored results compares.
#[derive(PartialEq)]
enum Stored<'a> {
    Bits(u64),
    Int(i64),
    Bool(bool),
    Str(&'a str),
    Null,
}

fn stored(c: &Cell, kind: ColumnKind) -> Stored<'_> {
    match (kind, c) {
        (ColumnKind::F64, Cell::F64(x)) if !x.is_nan() => Stored::Bits(x.to_bits()),
        (ColumnKind::I64, Cell::I64(i)) => Stored::Int(*i),
        (ColumnKind::U32, Cell::U32(i)) => Stored::Int(i64::from(*i)),
        (ColumnKind::Bool, Cell::Bool(b)) => Stored::Bool(*b),
        (ColumnKind::Str, Cell::Str(s)) => Stored::Str(s),
        (ColumnKind::Str, _) => Stored::Str(""),
        _ => Stored::Null,
    }
}

/// What a reader expects of the files it reads: the sweep's columns and identity.
#[derive(Debug, Clone, Copy)]
pub struct Expect<'a> {
    pub schema: &'a [ColumnSpec],
    pub identity: &'a str,
}

/// What reading a folder met besides rows: journal lines skipped, parts torn.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Notes {
    pub skipped: Vec<SkippedLine>,
    pub torn: Vec<PathBuf>,
}

/// Appends finished jobs to a journal and compacts it into parts; while it
/// writes, a marker in `parts/` beats (see [`super::writers`]).
pub struct PartWriter {
    parts: PathBuf,
    stem: String,
    schema: Vec<ColumnSpec>,
    /// The sweep the rows belong to (the store's, when made).
    identity: Option<String>,
    seq: usize,
    journal: Option<(PathBuf, File)>,
    pending: Vec<StoredRow>,
    marker: Option<super::writers::Marker>,
}

/// Jobs per compacted part.
pub const PART_ROWS: usize = 1000;

impl PartWriter {
    /// `stem` makes this writer's file names its own (shard and process);
    /// the rows belong to the sweep whose manifest `store` read or wrote.
    pub fn new(store: &Store, stem: String, schema: Vec<ColumnSpec>) -> Self {
        let identity = store.sweep_identity();
        PartWriter {
            parts: store.parts(),
            stem,
            schema,
            identity,
            seq: 0,
            journal: None,
            pending: Vec::new(),
            marker: None,
        }
    }

    fn identity(&self) -> Result<&str, StoreError> {
        self.identity.as_deref().ok_or_else(|| StoreError::Io {
            path: self.parts.display().to_string(),
            source: std::io::Error::other("no manifest read or written: the sweep the rows belong to is unknown"),
        })
    }

    /// Records one finished job: a line in the journal, flushed at once
    /// (so a killed process loses at most the jobs in flight).
    pub fn push(&mut self, row: StoredRow) -> Result<(), StoreError> {
        let line = journal_line(&row, self.identity()?);
        if self.marker.is_none() {
            self.marker = Some(super::writers::Marker::start(&self.parts, &self.stem)?);
        }
        if self.journal.is_none() {
            let p = self.parts.join(format!("journal-{}-{:05}.jsonl", self.stem, self.seq));
            let f = OpenOptions::new().create_new(true).append(true).open(&p).map_err(io(&p))?;
            self.journal = Some((p, f));
        }
        let (p, f) = self.journal.as_mut().expect("opened");
        writeln!(f, "{line}").and_then(|_| f.flush()).map_err(io(p))?;
        self.pending.push(row);
        if self.pending.len() >= PART_ROWS {
            self.compact()?;
        }
        Ok(())
    }

    /// Writes the pending rows as a Parquet part (durably: the part and its
    /// folder are synced) and only then drops their journal.
    pub fn compact(&mut self) -> Result<(), StoreError> {
        let Some((journal, file)) = self.journal.take() else {
            return Ok(());
        };
        drop(file);
        if !self.pending.is_empty() {
            let p = self.parts.join(format!("rows-{}-{:05}.parquet", self.stem, self.seq));
            write_part(&p, &self.schema, &self.pending, self.identity()?)?;
            crate::export::sync_folder(&self.parts).map_err(io(&self.parts))?;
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

/// The metadata of a part or a trace part: `extra`, the sweep's identity,
/// the check of `table`'s content and this process's platform.
fn part_metadata(table: &Table, identity: &str, extra: &[(String, String)]) -> std::io::Result<Vec<(String, String)>> {
    let batch = table.to_batch().map_err(std::io::Error::other)?;
    let check = content_check(batch.schema().as_ref(), std::slice::from_ref(&batch))
        .ok_or_else(|| std::io::Error::other("a column of a type parts do not hold"))?;
    let mut meta = extra.to_vec();
    meta.push((IDENTITY_KEY.to_string(), identity.to_string()));
    meta.push((CHECK_KEY_META.to_string(), check));
    Ok(super::platforms::with_platform(&meta))
}

fn write_part(p: &Path, schema: &[ColumnSpec], rows: &[StoredRow], identity: &str) -> Result<(), StoreError> {
    let table = part_table(schema, rows);
    let meta = part_metadata(&table, identity, &[]).map_err(io(p))?;
    write_parquet(p, &table, &meta).map_err(io(p))
}

/// Writes job `id`'s trace part (its trace `table` and the model's
/// `metadata`), marked with the sweep's identity, the job and a check.
pub fn write_trace_part(
    store: &Store,
    identity: &str,
    id: &str,
    table: &Table,
    metadata: &[(String, String)],
) -> Result<(), StoreError> {
    let p = store.trace_part(id);
    let mut extra = metadata.to_vec();
    extra.push((JOB_KEY.to_string(), id.to_string()));
    let meta = part_metadata(table, identity, &extra).map_err(io(&p))?;
    write_parquet(&p, table, &meta).map_err(io(&p))
}

/// The check of a table's content: SHA-256 (hex) over every column's name,
/// type and values (validity and bits), column by column across `batches`.
/// `None` for a column of a type parts do not hold, or batches of other
/// columns than `schema`'s.
pub fn content_check(schema: &Schema, batches: &[RecordBatch]) -> Option<String> {
    let mut h = Sha256::new();
    h.update(b"gaitsweep part content v1\n");
    for (k, field) in schema.fields().iter().enumerate() {
        h.update((field.name().len() as u64).to_le_bytes());
        h.update(field.name().as_bytes());
        h.update(field.data_type().to_string().as_bytes());
        h.update([0]);
        for b in batches {
            if b.schema().fields().len() != schema.fields().len()
                || b.schema().field(k).data_type() != field.data_type()
            {
                return None;
            }
            digest_column(&mut h, b.column(k).as_ref())?;
        }
    }
    Some(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

fn digest_column(h: &mut Sha256, a: &dyn Array) -> Option<()> {
    let any = a.as_any();
    for i in 0..a.len() {
        if a.is_null(i) {
            h.update([0]);
            continue;
        }
        h.update([1]);
        match a.data_type() {
            DataType::Float64 => h.update(any.downcast_ref::<Float64Array>()?.value(i).to_bits().to_le_bytes()),
            DataType::Int64 => h.update(any.downcast_ref::<Int64Array>()?.value(i).to_le_bytes()),
            DataType::UInt32 => h.update(any.downcast_ref::<UInt32Array>()?.value(i).to_le_bytes()),
            DataType::Boolean => h.update([any.downcast_ref::<BooleanArray>()?.value(i) as u8]),
            DataType::Utf8 => {
                let s = any.downcast_ref::<StringArray>()?.value(i);
                h.update((s.len() as u64).to_le_bytes());
                h.update(s.as_bytes());
            }
            _ => return None,
        }
    }
    Some(())
}

/// What ends a journal line before its check: `,"check":"` + 16 hex digits + `"}`.
const CHECK_KEY: &str = ",\"check\":\"";

/// One journal line: the job as a JSON object whose last member, `check`,
/// is the first 16 hex digits of SHA-256 over the object's bytes without
/// it; `sweep` is the sweep's identity.
pub(super) fn journal_line(row: &StoredRow, identity: &str) -> String {
    let body = serde_json::json!({
        "id": row.id,
        "row": row.row.iter().map(Cell::to_json).collect::<Vec<_>>(),
        "wall_seconds": row.wall_seconds,
        "work": row.work,
        "platform": crate::platform::Platform::current(),
        "sweep": identity,
    })
    .to_string();
    let check = super::plan::hex16(&body);
    format!("{}{CHECK_KEY}{check}\"}}", &body[..body.len() - 1])
}

/// A journal line, parsed before it is trusted.
pub(super) enum Line {
    /// Not a JSON value: torn by a killed process, or damaged.
    Unreadable,
    /// No check, or one that does not match the line's bytes.
    Unchecked,
    /// The check matches, but what it covers is not a JSON object.
    NotAnObject,
    /// The check matches: the object without it.
    Checked(serde_json::Map<String, serde_json::Value>),
}

/// Parses a journal line's bytes (which need not be UTF-8).
pub(super) fn parse_line(bytes: &[u8]) -> Line {
    let text = String::from_utf8_lossy(bytes);
    if serde_json::from_str::<serde_json::Value>(&text).is_err() {
        return Line::Unreadable;
    }
    let Some(at) = text.rfind(CHECK_KEY) else { return Line::Unchecked };
    let Some(check) = text[at + CHECK_KEY.len()..].strip_suffix("\"}") else { return Line::Unchecked };
    let body = format!("{}}}", &text[..at]);
    if super::plan::hex16(&body) != check {
        return Line::Unchecked;
    }
    match serde_json::from_str::<serde_json::Value>(&body) {
        Ok(serde_json::Value::Object(m)) => Line::Checked(m),
        _ => Line::NotAnObject,
    }
}

/// A checked line's job, if its members fit `schema`.
fn line_row(v: &serde_json::Map<String, serde_json::Value>, schema: &[ColumnSpec]) -> Option<StoredRow> {
    let id = v.get("id")?.as_str()?.to_string();
    let cells = v.get("row")?.as_array()?;
    if cells.len() != schema.len() {
        return None;
    }
    let row = cells.iter().zip(schema).map(|(c, s)| Cell::from_json(c, s.kind)).collect::<Option<Vec<_>>>()?;
    let wall_seconds = v.get("wall_seconds")?.as_f64()?;
    Some(StoredRow { id, row, wall_seconds, work: v.get("work")?.as_u64()? })
}

fn read_journal(p: &Path, expect: Expect, skipped: &mut Vec<SkippedLine>) -> Result<Vec<StoredRow>, StoreError> {
    let bytes = layout::read_regular(p).map_err(read_error(p))?;
    let mut out = Vec::new();
    let path = || p.display().to_string();
    // Lines are split on bytes: a damaged line need not be UTF-8.
    for (i, line) in bytes.split(|b| *b == b'\n').enumerate().filter(|(_, l)| !l.is_empty()) {
        let mut skip = |why| skipped.push(SkippedLine { path: path(), line: i + 1, why });
        let v = match parse_line(line) {
            Line::Unreadable => {
                skip(SkipReason::Unreadable);
                continue;
            }
            Line::Unchecked => {
                skip(SkipReason::Checksum);
                continue;
            }
            Line::NotAnObject => return Err(StoreError::NotAJournalLine { path: path(), line: i + 1 }),
            Line::Checked(v) => v,
        };
        let Some(r) = line_row(&v, expect.schema) else {
            return Err(StoreError::JournalLine { path: path(), line: i + 1 });
        };
        match v.get("sweep").and_then(|s| s.as_str()) {
            None => return Err(StoreError::Unidentified { path: path(), line: Some(i + 1) }),
            Some(s) if s != expect.identity => {
                let (found, identity) = (s.to_string(), expect.identity.to_string());
                return Err(StoreError::OtherSweep { path: path(), line: Some(i + 1), found, identity });
            }
            Some(_) => {}
        }
        if expect.schema.first().is_some_and(|c| c.name == "job_id") && r.row[0] != Cell::Str(r.id.clone()) {
            skip(SkipReason::IdMismatch);
            continue;
        }
        out.push(r);
    }
    Ok(out)
}

/// A Parquet file's key-value metadata.
pub type Metadata = Vec<(String, Option<String>)>;

/// A Parquet part as read: its columns, batches and metadata.
pub(super) struct PartFile {
    pub schema: Arc<Schema>,
    pub batches: Vec<RecordBatch>,
    pub meta: Metadata,
}

impl PartFile {
    pub fn get(&self, key: &str) -> Option<&str> {
        self.meta.iter().find(|(k, _)| k == key).and_then(|(_, v)| v.as_deref())
    }
}

/// Whether the file open at `f` is what a crash leaves of a file whose
/// data never reached the disk: empty, or ending in zero bytes where every
/// Parquet file ends in `PAR1`.
fn is_torn(f: &mut File) -> std::io::Result<bool> {
    let len = f.metadata()?.len();
    if len == 0 {
        return Ok(true);
    }
    if len < 4 {
        return Ok(false);
    }
    let mut tail = [0u8; 4];
    f.seek(SeekFrom::End(-4))?;
    f.read_exact(&mut tail)?;
    f.seek(SeekFrom::Start(0))?;
    Ok(tail == [0; 4])
}

/// Opens a part: `None` if it is torn (see [`is_torn`]).
fn open_part(p: &Path) -> Result<Option<File>, StoreError> {
    let mut f = layout::open_regular(p).map_err(read_error(p))?;
    Ok((!is_torn(&mut f).map_err(io(p))?).then_some(f))
}

/// The key-value metadata of the part at `p` (its footer only); `None` if torn.
pub(super) fn read_footer(p: &Path) -> Result<Option<Metadata>, StoreError> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let Some(f) = open_part(p)? else { return Ok(None) };
    let bad = |source| StoreError::UnreadablePart { path: p.display().to_string(), source };
    let reader = SerializedFileReader::new(f).map_err(bad)?;
    let kv = reader.metadata().file_metadata().key_value_metadata();
    Ok(Some(kv.map(|kv| kv.iter().map(|e| (e.key.clone(), e.value.clone())).collect()).unwrap_or_default()))
}

/// Reads the part at `p` whole, checked: its identity must be
/// `identity`, its job (for a trace part) `job`, and its content its check.
/// `None` if it is torn.
pub(super) fn read_part_file(p: &Path, identity: &str, job: Option<&str>) -> Result<Option<PartFile>, StoreError> {
    let Some(f) = open_part(p)? else { return Ok(None) };
    let bad = |source| StoreError::UnreadablePart { path: p.display().to_string(), source };
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).map_err(bad)?;
    let meta = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| kv.iter().map(|e| (e.key.clone(), e.value.clone())).collect())
        .unwrap_or_default();
    let schema = builder.schema().clone();
    let mut part = PartFile { schema, batches: Vec::new(), meta };
    check_identity(p, &part.meta, identity, job)?;
    let reader = builder.build().map_err(bad)?;
    part.batches = reader.collect::<Result<Vec<_>, _>>().map_err(|e| bad(e.into()))?;
    if part.get(CHECK_KEY_META).is_none_or(|c| content_check(&part.schema, &part.batches).as_deref() != Some(c)) {
        return Err(StoreError::CheckMismatch { path: p.display().to_string() });
    }
    Ok(Some(part))
}

/// Refuses a part whose metadata says another sweep (or none), or another job.
pub(super) fn check_identity(
    p: &Path,
    meta: &[(String, Option<String>)],
    identity: &str,
    job: Option<&str>,
) -> Result<(), StoreError> {
    let get = |key: &str| meta.iter().find(|(k, _)| k == key).and_then(|(_, v)| v.as_deref());
    let path = || p.display().to_string();
    match get(IDENTITY_KEY) {
        None => return Err(StoreError::Unidentified { path: path(), line: None }),
        Some(found) if found != identity => {
            let (found, identity) = (found.to_string(), identity.to_string());
            return Err(StoreError::OtherSweep { path: path(), line: None, found, identity });
        }
        Some(_) => {}
    }
    match (job, get(JOB_KEY)) {
        (Some(want), found) if found != Some(want) => {
            Err(StoreError::TraceOfAnotherJob { path: path(), found: found.unwrap_or("(none)").to_string() })
        }
        _ => Ok(()),
    }
}

/// The rows of one part or journal (`p`'s extension says which), checked
/// against `expect`; a torn part gives none and is noted.
pub(super) fn read_source(p: &Path, expect: Expect, notes: &mut Notes) -> Result<Vec<StoredRow>, StoreError> {
    if p.extension().is_some_and(|e| e == "jsonl") {
        return read_journal(p, expect, &mut notes.skipped);
    }
    let Some(part) = read_part_file(p, expect.identity, None)? else {
        notes.torn.push(p.to_path_buf());
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for batch in &part.batches {
        out.extend(batch_rows(p, batch, expect.schema)?);
    }
    Ok(out)
}

/// The rows of one record batch of a part at `p`, checked against `schema`.
pub(super) fn batch_rows(p: &Path, batch: &RecordBatch, schema: &[ColumnSpec]) -> Result<Vec<StoredRow>, StoreError> {
    let mismatch = |column: &str| StoreError::PartColumn { path: p.display().to_string(), column: column.to_string() };
    let first = schema.first().ok_or_else(|| mismatch("job_id"))?;
    let col = |name: &str| batch.column_by_name(name).ok_or_else(|| mismatch(name));
    let mut columns = Vec::new();
    for s in schema {
        columns.push(col(&s.name)?.clone());
    }
    let wall =
        col("_wall_seconds")?.as_any().downcast_ref::<Float64Array>().ok_or_else(|| mismatch("_wall_seconds"))?.clone();
    let work = col("_work")?.as_any().downcast_ref::<Int64Array>().ok_or_else(|| mismatch("_work"))?.clone();
    let mut out = Vec::with_capacity(batch.num_rows());
    for i in 0..batch.num_rows() {
        let mut row = Vec::with_capacity(schema.len());
        for (s, a) in schema.iter().zip(&columns) {
            row.push(cell_at(a.as_ref(), i, s.kind).ok_or_else(|| mismatch(&s.name))?);
        }
        let id = match &row[0] {
            Cell::Str(s) => s.clone(),
            _ => return Err(mismatch(&first.name)),
        };
        if work.is_null(i) || work.value(i) < 0 {
            return Err(mismatch("_work"));
        }
        let wall_seconds = if wall.is_null(i) { f64::NAN } else { wall.value(i) };
        out.push(StoredRow { id, row, wall_seconds, work: work.value(i) as u64 });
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
        ColumnKind::U32 => Cell::U32(a.as_any().downcast_ref::<UInt32Array>()?.value(i)),
        ColumnKind::Bool => Cell::Bool(a.as_any().downcast_ref::<BooleanArray>()?.value(i)),
        ColumnKind::Str => Cell::Str(a.as_any().downcast_ref::<StringArray>()?.value(i).to_string()),
    })
}

/// What the result files of a folder say before their rows are read: the
/// platform of each (`None`: not recorded), and the parts torn.
#[derive(Debug, Clone, Default)]
pub struct Survey {
    pub platforms: Vec<(PathBuf, Option<Platform>)>,
    pub torn: Vec<PathBuf>,
}

/// Reads the footer of every part and trace part of `listing` and the
/// first checked line of every journal, refusing (by name, before anything
/// is written) a part of another sweep or of none, and a trace part of
/// another job; a part found torn is noted, not refused.
pub fn survey(listing: &Listing, identity: &str) -> Result<Survey, StoreError> {
    let mut out = Survey::default();
    let mut files: Vec<(&Path, Role)> = listing
        .found
        .iter()
        .filter(|f| matches!(f.role, Role::Journal | Role::RowsPart | Role::TracePart))
        .map(|f| (f.path.as_path(), f.role))
        .collect();
    // Parts and journals first, then trace parts, each in name order.
    files.sort_by(|a, b| (a.1 == Role::TracePart, a.0).cmp(&(b.1 == Role::TracePart, b.0)));
    for (p, role) in files {
        if role == Role::Journal {
            if let Some(platform) = journal_platform(p)? {
                out.platforms.push((p.to_path_buf(), platform));
            }
            continue;
        }
        let Some(meta) = read_footer_or_vanished(p)? else {
            continue;
        };
        let Some(meta) = meta else {
            out.torn.push(p.to_path_buf());
            continue;
        };
        let job = (role == Role::TracePart).then(|| p.file_stem().map(|s| s.to_string_lossy().into_owned()));
        check_identity(p, &meta, identity, job.flatten().as_deref())?;
        let platform = meta.iter().find(|(k, _)| k == METADATA_KEY).and_then(|(_, v)| v.as_deref());
        out.platforms.push((p.to_path_buf(), platform.and_then(|v| serde_json::from_str(v).ok())));
    }
    Ok(out)
}

/// [`read_footer`], `None` for a part removed since it was listed.
fn read_footer_or_vanished(p: &Path) -> Result<Option<Option<Metadata>>, StoreError> {
    match read_footer(p) {
        Err(StoreError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => Ok(None),
        other => other.map(Some),
    }
}

/// The platform of a journal's first record that passes its check (`None`
/// inside: not recorded); `None`: no such line (it holds no result), or
/// the journal was compacted and removed since it was listed.
fn journal_platform(p: &Path) -> Result<Option<Option<Platform>>, StoreError> {
    let bytes = match layout::read_regular(p) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(read_error(p)(e)),
    };
    for line in bytes.split(|b| *b == b'\n') {
        // A checked record of a job (what is no record is refused when the journal is read).
        if let Line::Checked(v) = parse_line(line)
            && v.contains_key("row")
        {
            return Ok(Some(v.get("platform").and_then(|x| serde_json::from_value(x.clone()).ok())));
        }
    }
    Ok(None)
}

impl Store {
    /// Every stored row (parts and journals), first occurrence of each id,
    /// of the sweep whose manifest this handle last read or wrote.
    pub fn read_rows(&self, schema: &[ColumnSpec]) -> Result<Vec<StoredRow>, StoreError> {
        self.read_stored(schema).map(|r| r.rows)
    }

    /// Every stored row, first occurrence of each id, the journal lines
    /// skipped (their jobs are not done) and the parts found torn.
    pub fn read_stored(&self, schema: &[ColumnSpec]) -> Result<StoredRows, StoreError> {
        let identity = self.bound_identity()?;
        let expect = Expect { schema, identity: &identity };
        self.over_listing(|files| {
            let mut seen = HashSet::new();
            let mut notes = Notes::default();
            let mut rows = Vec::new();
            for p in files {
                for r in read_source(p, expect, &mut notes)? {
                    if seen.insert(r.id.clone()) {
                        rows.push(r);
                    }
                }
            }
            Ok(StoredRows { rows, skipped: notes.skipped, torn: notes.torn })
        })
    }

    /// The jobs finished in this folder, as sorted [`id_key`]s (8 bytes a
    /// job; ids no plan makes are left out), and what reading met. One
    /// part or journal is read at a time.
    pub fn read_done(&self, expect: Expect) -> Result<(Vec<u64>, Notes), StoreError> {
        self.over_listing(|files| {
            let mut keys = Vec::new();
            let mut notes = Notes::default();
            for p in files {
                keys.extend(read_source(p, expect, &mut notes)?.iter().filter_map(|r| id_key(&r.id)));
            }
            keys.sort_unstable();
            keys.dedup();
            Ok((keys, notes))
        })
    }

    /// The identity of the sweep this handle's manifest says.
    fn bound_identity(&self) -> Result<String, StoreError> {
        self.sweep_identity().ok_or_else(|| StoreError::Io {
            path: self.manifest_path().display().to_string(),
            source: std::io::Error::other("not read yet: the sweep the results belong to is unknown"),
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
}

#[cfg(test)]
mod tests {
    use super::super::Blame;
    use super::super::merge::{MergeReport, Wanted};
    use super::super::store::Manifest;
    use super::super::store::tests::{entries, manifest, scratch};
    use super::*;

    const ID: &str = "0123456789abcdef";

    /// Merges the jobs of `ids`.
    fn merge(store: &Store, m: &Manifest, ids: &[String]) -> Result<MergeReport, StoreError> {
        super::super::merge::merge(store, m, &Wanted::ids(ids))
    }

    fn schema() -> Vec<ColumnSpec> {
        vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("x", ColumnKind::F64)]
    }

    fn row(id: &str, x: f64) -> StoredRow {
        StoredRow { id: id.into(), row: vec![Cell::Str(id.into()), Cell::F64(x)], wall_seconds: 0.5, work: 3 }
    }

    /// A new sweep folder in `d` whose manifest is `manifest(schema())`.
    fn folder(d: &Path) -> (Store, Manifest) {
        let store = Store::new(d);
        store.create().unwrap();
        let m = manifest(schema());
        store.write_manifest(&m).unwrap();
        (store, m)
    }

    fn expect(m: &Manifest) -> Expect<'_> {
        Expect { schema: &m.schema, identity: &m.identity }
    }

    /// The error's message with the folder written as `DIR`, and whether it is the user's input.
    fn said(e: StoreError, dir: &Path) -> (String, bool) {
        let input = e.is_input();
        (e.to_string().replace(&dir.display().to_string(), "DIR"), input)
    }

    fn trace(values: &[f64]) -> Table {
        let mut t = Table::default();
        t.push("x", Column::F64(values.to_vec()));
        t
    }

    #[test]
    fn a_journal_compacted_between_listing_and_reading_is_read_from_its_part() {
        let tmp = scratch("vanish");
        let (store, m) = folder(tmp.path());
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
                let mut notes = Notes::default();
                let mut ids = Vec::new();
                for f in files {
                    ids.extend(read_source(f, expect(&m), &mut notes)?.into_iter().map(|r| r.id));
                }
                Ok(ids)
            })
            .unwrap();
        assert!(compacted);
        assert_eq!(done, ["j1", "j2"]);
    }

    #[test]
    fn parts_that_do_not_fit_are_refused_by_file_line_and_column() {
        let tmp = scratch("parts");
        let d = tmp.path();
        let (store, m) = folder(d);
        let journal = store.parts().join("journal-a.jsonl");
        let short = StoredRow { row: vec![Cell::Str("j".into())], ..row("j", 1.0) };
        let line = |r: &StoredRow| journal_line(r, &m.identity);
        std::fs::write(&journal, format!("{}\n{}\n", line(&row("j", 1.0)), line(&short))).unwrap();
        let e = store.read_rows(&schema()).unwrap_err();
        assert_eq!(said(e, d), ("DIR/parts/journal-a.jsonl: line 2 does not fit this sweep's columns".into(), true));
        std::fs::remove_file(&journal).unwrap();

        let part = store.parts().join("rows-a.parquet");
        let other = vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("y", ColumnKind::F64)];
        write_part(&part, &other, &[row("j", 1.0)], &m.identity).unwrap();
        let e = store.read_rows(&schema()).unwrap_err();
        assert_eq!(said(e, d), ("DIR/parts/rows-a.parquet: column `x` does not fit this sweep's columns".into(), true));
        let as_int = vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("x", ColumnKind::I64)];
        let e = store.read_rows(&as_int).unwrap_err();
        assert!(matches!(&e, StoreError::PartColumn { column, .. } if column == "x"), "{e}");
        let e = store.read_rows(&[]).unwrap_err();
        assert!(matches!(&e, StoreError::PartColumn { column, .. } if column == "job_id"), "{e}");

        std::fs::write(&part, "not parquet").unwrap();
        let e = store.read_rows(&schema()).unwrap_err();
        assert!(matches!(e, StoreError::UnreadablePart { .. }), "{e:?}");
        let (message, input) = said(e, d);
        assert!(message.starts_with("DIR/parts/rows-a.parquet: unreadable part (Parquet error: "), "{message}");
        assert!(message.ends_with("); delete it to run its jobs again"), "{message}");
        assert!(input);
    }

    #[test]
    fn results_of_another_sweep_or_of_none_are_refused_by_name_and_never_counted() {
        let tmp = scratch("identity");
        let d = tmp.path();
        let (store, m) = folder(d);
        let other = "fedcba9876543210";
        let journal = store.parts().join("journal-a.jsonl");
        let good = journal_line(&row("a", 1.0), &m.identity);
        let foreign = journal_line(&row("b", 2.0), other);
        std::fs::write(&journal, format!("{good}\n{foreign}\n")).unwrap();
        let want = "DIR/parts/journal-a.jsonl line 2: results of another sweep (identity fedcba9876543210; this \
                    folder's sweep is 0123456789abcdef), never counted or merged here: move the file out of this folder";
        assert_eq!(said(store.read_rows(&schema()).unwrap_err(), d), (want.into(), true));
        assert_eq!(said(store.read_done(expect(&m)).unwrap_err(), d), (want.into(), true));
        // A line as gaitsweep 0.2.0 wrote it: no identity.
        let body = r#"{"id":"c","row":["c",3.0],"wall_seconds":0.5,"work":3}"#;
        let old = format!("{},\"check\":\"{}\"}}", &body[..body.len() - 1], super::super::plan::hex16(body));
        std::fs::write(&journal, format!("{good}\n{old}\n")).unwrap();
        let (message, _) = said(store.read_rows(&schema()).unwrap_err(), d);
        assert_eq!(
            message,
            "DIR/parts/journal-a.jsonl line 2: written by an earlier gaitsweep, which did not record which sweep a \
             result belongs to; finish the sweep with that gaitsweep, or run it anew with --fresh (or another --out)"
        );
        std::fs::remove_file(&journal).unwrap();

        // A part and a trace part copied from another sweep: refused by the survey and by every reader.
        let part = store.parts().join("rows-x.parquet");
        write_part(&part, &schema(), &[row("a", 1.0)], other).unwrap();
        let listing = store.listing().unwrap();
        let (message, _) = said(survey(&listing, &m.identity).unwrap_err(), d);
        assert!(
            message.starts_with("DIR/parts/rows-x.parquet: results of another sweep (identity fedcba"),
            "{message}"
        );
        assert!(store.read_rows(&schema()).is_err());
        let ids = vec!["a".to_string()];
        assert!(matches!(merge(&store, &m, &ids).unwrap_err(), StoreError::OtherSweep { line: None, .. }));
        std::fs::remove_file(&part).unwrap();
        write_trace_part(&store, other, ID, &trace(&[1.0]), &[]).unwrap();
        let (message, _) = said(survey(&store.listing().unwrap(), &m.identity).unwrap_err(), d);
        assert!(message.starts_with(&format!("DIR/parts/traces/{ID}.parquet: results of another sweep")), "{message}");
        // The trace of another job, under this one's name.
        write_trace_part(&store, &m.identity, "fedcba9876543210", &trace(&[1.0]), &[]).unwrap();
        std::fs::rename(store.trace_part("fedcba9876543210"), store.trace_part(ID)).unwrap();
        let (message, _) = said(survey(&store.listing().unwrap(), &m.identity).unwrap_err(), d);
        assert_eq!(
            message,
            format!(
                "DIR/parts/traces/{ID}.parquet: holds the trace of job fedcba9876543210, not of the job it is named after"
            )
        );
    }

    #[test]
    fn a_part_whose_content_changed_is_refused_and_one_the_crash_left_empty_is_set_aside() {
        let tmp = scratch("check");
        let d = tmp.path();
        let (store, m) = folder(d);
        let mut w = PartWriter::new(&store, "a".into(), schema());
        w.push(row("a", 0.25)).unwrap();
        w.compact().unwrap();
        let part = store.part_files().unwrap().remove(0);
        let bytes = std::fs::read(&part).unwrap();
        // 0.25 edited into 0.5 in place (plain encoding): still a valid Parquet file.
        let at = bytes.windows(8).position(|w| w == 0.25f64.to_le_bytes()).unwrap();
        let mut edited = bytes.clone();
        edited[at..at + 8].copy_from_slice(&0.5f64.to_le_bytes());
        std::fs::write(&part, &edited).unwrap();
        let (message, input) = said(store.read_rows(&schema()).unwrap_err(), d);
        assert!(
            message.ends_with(
                "its content does not match its check (damaged or edited); move it out of parts/ to run its jobs again"
            ),
            "{message}"
        );
        assert!(input);
        // Empty, or its last blocks zeros: what a crash leaves of data that never reached the disk.
        for torn in [Vec::new(), {
            let mut z = bytes.clone();
            let n = z.len();
            z[n - 100..].fill(0);
            z
        }] {
            std::fs::write(&part, &torn).unwrap();
            let stored = store.read_stored(&schema()).unwrap();
            assert_eq!((stored.rows.len(), stored.torn.clone()), (0, vec![part.clone()]));
            let r = merge(&store, &m, &["a".to_string()]).unwrap();
            assert_eq!((r.rows, r.missing), (0, 1));
            assert_eq!(r.set_aside, [(part.clone(), store.quarantine().join(part.file_name().unwrap()))]);
            assert!(!part.exists());
            std::fs::remove_file(store.quarantine().join(part.file_name().unwrap())).unwrap();
        }
        // Cut in the middle (not what a crash leaves): refused, not set aside.
        std::fs::write(&part, &bytes[..bytes.len() / 2]).unwrap();
        assert!(matches!(store.read_rows(&schema()).unwrap_err(), StoreError::UnreadablePart { .. }));
    }

    #[test]
    fn traces_with_other_columns_are_refused_by_file() {
        let tmp = scratch("traces");
        let d = tmp.path();
        let (store, m) = folder(d);
        for (id, column) in [("aaaaaaaaaaaaaaaa", "x"), ("bbbbbbbbbbbbbbbb", "y")] {
            let mut t = Table::default();
            t.push(column, Column::F64(vec![1.0]));
            write_trace_part(&store, &m.identity, id, &t, &[]).unwrap();
        }
        let mut w = PartWriter::new(&store, "t".into(), schema());
        w.push(row("aaaaaaaaaaaaaaaa", 1.0)).unwrap();
        w.push(row("bbbbbbbbbbbbbbbb", 2.0)).unwrap();
        let e = merge(&store, &m, &["aaaaaaaaaaaaaaaa".into(), "bbbbbbbbbbbbbbbb".into()]).unwrap_err();
        assert_eq!(
            said(e, d),
            ("DIR/parts/traces/bbbbbbbbbbbbbbbb.parquet: trace columns differ from the other jobs'".into(), true)
        );
    }

    #[test]
    fn journal_lines_round_trip_floats_exactly() {
        let tmp = scratch("journal");
        let (store, m) = folder(tmp.path());
        let mut w = PartWriter::new(&store, "t".into(), schema());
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
        let rows = store.read_rows(&m.schema).unwrap();
        for (r, x) in rows.iter().zip(xs) {
            assert_eq!(r.row[1], Cell::F64(x));
        }
        // A torn last line (a killed process) is skipped.
        let journal = store.part_files().unwrap().remove(0);
        let mut f = OpenOptions::new().append(true).open(&journal).unwrap();
        write!(f, "{{\"id\":\"9\",\"row\":[\"9\",0.12").unwrap();
        let stored = store.read_stored(&m.schema).unwrap();
        assert_eq!(stored.rows.len(), xs.len());
        let torn = SkippedLine { path: journal.display().to_string(), line: xs.len() + 1, why: SkipReason::Unreadable };
        assert_eq!(stored.skipped, [torn]);
    }

    #[test]
    fn journal_lines_that_fail_their_check_are_skipped_counted_and_not_done() {
        let tmp = scratch("integrity");
        let d = tmp.path();
        let (store, m) = folder(d);
        let journal = store.parts().join("journal-a.jsonl");
        let line = |r: &StoredRow| journal_line(r, &m.identity);
        let good = line(&row("a", 1.0));
        let edited = line(&row("b", 2.0)).replace("2.0", "3.0");
        // A fake job: the line's id is not its row's job_id (and its check is right).
        let fake = line(&StoredRow { id: "c".into(), ..row("d", 4.0) });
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
        let ids: Vec<String> = ["a", "b", "c", "d", "e"].map(String::from).to_vec();
        let r = merge(&store, &m, &ids).unwrap();
        assert_eq!((r.rows, r.missing, r.skipped.len()), (1, 4, 4));
    }

    #[test]
    fn a_line_whose_check_matches_bytes_that_are_no_json_is_skipped_not_a_panic() {
        let tmp = scratch("not-json");
        let d = tmp.path();
        let (store, m) = folder(d);
        // The check is right for `garbage}`: what the check covers is not JSON.
        let line = format!("garbage{CHECK_KEY}{}\"}}", super::super::plan::hex16("garbage}"));
        assert!(matches!(parse_line(line.as_bytes()), Line::Unreadable));
        let journal = store.parts().join("journal-a.jsonl");
        std::fs::write(&journal, format!("{line}\n{}\n", journal_line(&row("a", 1.0), &m.identity))).unwrap();
        let found = survey(&store.listing().unwrap(), &m.identity).unwrap();
        assert_eq!(found.platforms, [(journal.clone(), Some(Platform::current().clone()))]);
        let stored = store.read_stored(&schema()).unwrap();
        assert_eq!(stored.rows, [row("a", 1.0)]);
        assert_eq!(stored.skipped[0].why, SkipReason::Unreadable);
        // A checked object that is no record of a job: refused by name and line.
        let covered = "{\"a\":1}";
        let line = format!("{{\"a\":1{CHECK_KEY}{}\"}}", super::super::plan::hex16(covered));
        assert!(matches!(parse_line(line.as_bytes()), Line::Checked(_)));
        std::fs::write(&journal, format!("{line}\n")).unwrap();
        let (message, _) = said(store.read_rows(&schema()).unwrap_err(), d);
        assert_eq!(message, "DIR/parts/journal-a.jsonl: line 1 does not fit this sweep's columns");
    }

    #[test]
    fn copies_of_a_job_are_merged_once_if_they_agree_bit_for_bit_and_refused_if_not() {
        let tmp = scratch("copies");
        let d = tmp.path();
        let (store, m) = folder(d);
        let ids: Vec<String> = ["aaaaaaaaaaaaaaaa", "bbbbbbbbbbbbbbbb"].map(String::from).to_vec();
        for stem in ["s1of1-first", "s1of1-second"] {
            let mut w = PartWriter::new(&store, stem.into(), schema());
            // Another wall time each: machines differ; results must not.
            w.push(StoredRow { wall_seconds: stem.len() as f64, ..row(&ids[0], f64::NAN) }).unwrap();
            w.push(row(&ids[1], 0.1 + 0.2)).unwrap();
            w.compact().unwrap();
        }
        let r = merge(&store, &m, &ids).unwrap();
        assert_eq!((r.rows, r.missing), (2, 0));
        // A third copy one bit off.
        let mut w = PartWriter::new(&store, "s1of1-third".into(), schema());
        w.push(row(&ids[1], f64::from_bits((0.1f64 + 0.2).to_bits() + 1))).unwrap();
        let e = merge(&store, &m, &ids).unwrap_err();
        let (message, input) = said(e, d);
        assert!(!input);
        assert!(
            message.starts_with(&format!(
                "job {}: DIR/parts/journal-s1of1-third-00000.jsonl and DIR/parts/rows-s1of1-first-00000.parquet hold \
                 different results",
                ids[1]
            )),
            "{message}"
        );
    }

    #[test]
    fn the_names_a_writer_writes_are_its_own() {
        let tmp = scratch("own");
        let (store, _) = folder(tmp.path());
        let mut w = PartWriter::new(&store, "s2of3-p9-ab".into(), schema());
        w.push(row("a", 1.0)).unwrap();
        assert_eq!(
            entries(tmp.path()),
            [
                "manifest.json",
                "parts/",
                "parts/journal-s2of3-p9-ab-00000.jsonl",
                "parts/traces/",
                "parts/writing-s2of3-p9-ab"
            ]
        );
        w.compact().unwrap();
        drop(w);
        assert_eq!(
            entries(tmp.path()),
            ["manifest.json", "parts/", "parts/rows-s2of3-p9-ab-00000.parquet", "parts/traces/"]
        );
    }
}
