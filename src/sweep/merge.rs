//! The merge: a sweep folder's parts and journals compacted into
//! `summary.parquet`, `timings.parquet` and `traces/traces.parquet`, sorted
//! by job id, by an external merge sort, so that memory does not grow with
//! the number of rows:
//!
//! 1. the parts are read one at a time, in name order; their rows of the
//!    plan are gathered into runs of at most [`RUN_ROWS`] rows, each sorted
//!    by job id (stably: the first stored copy of a job comes first) and
//!    written to a scratch folder in `parts/`;
//! 2. the runs are merged k-way (a heap of one cursor per run, each reading
//!    small batches), keeping the first copy of each job, and the rows are
//!    written as they come in chunks of [`STREAM_CHUNK_ROWS`] (the bytes are
//!    those of the whole table written at once: see [`ParquetStream`]);
//!    each job's trace part is appended as it comes (one row group a job).
//!
//! Memory: one run being gathered, one batch per run, and the one row
//! group that the Parquet writer holds (the format's row groups stay as
//! they always were, 1,048,576 rows). Written by hand: the parquet crate
//! has no sorted merge, and a general external-sort crate would not keep
//! these bytes.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use parquet::file::properties::WriterProperties;

use super::parts::{Expect, Notes, StoredRow, batch_rows, part_table, read_part_file, read_source, survey};
use super::plan::{Plan, id_key};
use super::store::{Manifest, SkippedLine, Store, StoreError, io, table_metadata};
use super::{ColumnSpec, rows_to_table};
use crate::export::{Column, ParquetStream, STREAM_CHUNK_ROWS, Staged, Table, table_properties};

/// Most rows of one sorted run (about 2.5 kB each in memory).
pub const RUN_ROWS: usize = 32_768;
/// Rows a run's cursor reads at a time.
const CURSOR_ROWS: usize = 256;

/// The jobs a merge keeps (those of the current plan) and how many there are.
pub struct Wanted<'a> {
    contains: Box<dyn Fn(&str) -> bool + 'a>,
    count: usize,
}

impl<'a> Wanted<'a> {
    /// The jobs of `plan`: their ids as sorted keys, 8 bytes a job.
    pub fn plan(plan: &Plan) -> Wanted<'static> {
        let keys = plan.id_keys();
        let count = keys.len();
        Wanted { contains: Box::new(move |id| id_key(id).is_some_and(|k| keys.binary_search(&k).is_ok())), count }
    }

    /// The jobs named in `ids` (all distinct).
    pub fn ids(ids: &'a [String]) -> Wanted<'a> {
        Wanted { contains: Box::new(move |id| ids.iter().any(|i| i == id)), count: ids.len() }
    }

    fn contains(&self, id: &str) -> bool {
        (self.contains)(id)
    }
}

/// What a merge produced.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    pub rows: usize,
    pub missing: usize,
    /// Traces in `traces/traces.parquet` (jobs whose trace has a row; none: no such file).
    pub traces: usize,
    /// Journal lines skipped as damaged (their jobs count as missing).
    pub skipped: Vec<SkippedLine>,
    /// Parts found empty or torn (a crash), set aside: where each was, and went.
    pub set_aside: Vec<(PathBuf, PathBuf)>,
    /// Finished jobs in `parts/` that the plan does not hold (a narrowed
    /// grid): left out of the merged tables, kept in `parts/`.
    pub outside: usize,
}

/// Compacts the parts into `summary.parquet`, `timings.parquet` and
/// `traces/traces.parquet`, keeping the jobs of `wanted` (the current plan),
/// sorted by job id: the bytes depend only on the finished jobs' results.
///
/// The three are written as one set: each under a temporary name, renamed
/// into place only once all are complete (and synced). A merge never
/// replaces a merged table with one that lacks a job of the plan it held
/// (parts/ deleted or damaged): it refuses, and leaves every file as it
/// was. Two stored copies of a job must agree bit for bit (a shard run
/// twice): one is kept; copies that differ are refused by name.
///
/// It waits while another process writes into the folder (and refuses if
/// one keeps writing: see [`super::writers`]). Before anything is read,
/// every result file is checked to be of this
/// sweep (refused by name otherwise), and parts found empty or torn are
/// set aside into `parts/quarantine/` (their jobs count as missing).
pub fn merge(store: &Store, manifest: &Manifest, wanted: &Wanted) -> Result<MergeReport, StoreError> {
    super::writers::wait_for_writers(store)?;
    merge_in_runs(store, manifest, wanted, RUN_ROWS)
}

fn merge_in_runs(
    store: &Store,
    manifest: &Manifest,
    wanted: &Wanted,
    run_rows: usize,
) -> Result<MergeReport, StoreError> {
    if !store.parts().symlink_metadata().is_ok_and(|m| m.is_dir()) {
        return Err(StoreError::NoParts { dir: store.dir.display().to_string() });
    }
    let listing = store.listing()?;
    let found = survey(&listing, &manifest.identity)?;
    let platforms = super::platforms::platforms_of(store, &found)?;
    let mut set_aside = Vec::new();
    for p in &found.torn {
        set_aside.push((p.clone(), store.set_aside(p)?));
    }
    let scratch = Scratch::new(store)?;
    let expect = Expect { schema: &manifest.schema, identity: &manifest.identity };
    let (runs, read) = sorted_runs(store, expect, wanted, &scratch, run_rows)?;
    let mut meta = table_metadata(manifest);
    meta.extend(super::platforms::merged_metadata(&platforms));
    let mut out = Outputs::stage(store, expect, &meta)?;
    merge_runs(&runs, &manifest.schema, |row| out.push(row))?;
    let (rows, traces) = (out.rows, out.traces);
    let [summary, timings, staged_traces] = out.finish()?;
    drop(scratch);
    for (old, new) in
        [(store.summary_path(), &summary), (store.timings_path(), &timings), (store.traces_path(), &staged_traces)]
    {
        check_no_loss(&old, new.as_ref().map(Staged::temporary), wanted, &manifest.identity)?;
    }
    for staged in [summary, timings, staged_traces].into_iter().flatten() {
        let p = staged.path().to_path_buf();
        staged.commit().map_err(io(&p))?;
    }
    let old_traces = store.traces_path();
    if traces == 0 && old_traces.symlink_metadata().is_ok() {
        // Its jobs are not in the plan any more (checked above): it would disagree with the summary.
        std::fs::remove_file(&old_traces).map_err(io(&old_traces))?;
    }
    for dir in [store.dir.clone(), store.dir.join("traces")] {
        if dir.is_dir() {
            crate::export::sync_folder(&dir).map_err(io(&dir))?;
        }
    }
    let missing = wanted.count.saturating_sub(rows);
    Ok(MergeReport { rows, missing, traces, skipped: read.notes.skipped, set_aside, outside: read.outside })
}

/// A scratch folder in `parts/` for the sorted runs, removed when dropped
/// (its name starts with a dot: no run reads it as a part).
struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    fn new(store: &Store) -> Result<Scratch, StoreError> {
        let dir = store.parts().join(format!(".merge-{}", crate::export::process_tag()));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        Ok(Scratch { dir })
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// What step 1 read besides the rows: what reading met, and how many
/// finished jobs are not in the plan.
struct Read {
    notes: Notes,
    outside: usize,
}

/// Step 1: the parts' rows of the plan as sorted runs of at most `run_rows`
/// rows, in the order the parts are read (each row with the index of the
/// file it came from, in `files`); copies of a job in one run must agree.
fn sorted_runs(
    store: &Store,
    expect: Expect,
    wanted: &Wanted,
    scratch: &Scratch,
    run_rows: usize,
) -> Result<(Runs, Read), StoreError> {
    // A journal compacted by a shard still running is read from its part.
    store.over_listing(|files| {
        let mut runs = Vec::new();
        let mut notes = Notes::default();
        let mut outside = Vec::new();
        let mut gathered: Vec<(StoredRow, u32)> = Vec::new();
        let spill = |rows: &mut Vec<(StoredRow, u32)>, runs: &mut Vec<PathBuf>| -> Result<(), StoreError> {
            // Stable: of two copies of a job, the one read first stays first.
            rows.sort_by(|a, b| a.0.id.cmp(&b.0.id));
            for w in rows.windows(2) {
                agree(&w[0], &w[1], expect.schema, files)?;
            }
            rows.dedup_by(|later, first| later.0.id == first.0.id);
            let p = scratch.dir.join(format!("run-{:06}.parquet", runs.len()));
            write_run(&p, expect.schema, rows)?;
            runs.push(p);
            rows.clear();
            Ok(())
        };
        for (k, p) in files.iter().enumerate() {
            for row in read_source(p, expect, &mut notes)? {
                if wanted.contains(&row.id) {
                    gathered.push((row, k as u32));
                    if gathered.len() >= run_rows {
                        spill(&mut gathered, &mut runs)?;
                    }
                } else if let Some(key) = id_key(&row.id) {
                    outside.push(key);
                }
            }
        }
        if !gathered.is_empty() {
            spill(&mut gathered, &mut runs)?;
        }
        outside.sort_unstable();
        outside.dedup();
        Ok((Runs { paths: runs, files: files.to_vec() }, Read { notes, outside: outside.len() }))
    })
}

/// The sorted runs, and the files their rows' sources index.
struct Runs {
    paths: Vec<PathBuf>,
    files: Vec<PathBuf>,
}

/// Refuses two copies of one job (with the index of their files in
/// `files`) that do not hold the same result.
fn agree(
    a: &(StoredRow, u32),
    b: &(StoredRow, u32),
    schema: &[ColumnSpec],
    files: &[PathBuf],
) -> Result<(), StoreError> {
    if a.0.id != b.0.id || a.0.same_result(&b.0, schema) {
        return Ok(());
    }
    let name = |k: u32| files.get(k as usize).map_or_else(String::new, |p| p.display().to_string());
    Err(StoreError::Disagree { id: a.0.id.clone(), first: name(a.1), second: name(b.1) })
}

/// A run file: a part's columns and `_source` (the index of the file a row
/// came from), small plain pages (a cursor holds one page per column), one
/// row group.
fn write_run(p: &Path, schema: &[ColumnSpec], rows: &[(StoredRow, u32)]) -> Result<(), StoreError> {
    let stored: Vec<StoredRow> = rows.iter().map(|(r, _)| r.clone()).collect();
    let mut table = part_table(schema, &stored);
    table.push("_source", Column::I64(rows.iter().map(|(_, k)| *k as i64).collect()));
    let batch = table.to_batch().map_err(|e| io(p)(std::io::Error::other(e)))?;
    let props = WriterProperties::builder()
        .set_dictionary_enabled(false)
        .set_data_page_row_count_limit(CURSOR_ROWS)
        .set_write_batch_size(CURSOR_ROWS)
        .build();
    let write = || -> Result<(), parquet::errors::ParquetError> {
        let mut w = ArrowWriter::try_new(File::create(p)?, batch.schema(), Some(props))?;
        w.write(&batch)?;
        w.close().map(|_| ())
    };
    write().map_err(|e| io(p)(std::io::Error::other(e)))
}

/// One run, read a batch at a time.
struct Cursor {
    path: PathBuf,
    reader: ParquetRecordBatchReader,
    rows: VecDeque<(StoredRow, u32)>,
}

impl Cursor {
    fn open(path: &Path) -> Result<Cursor, StoreError> {
        let f = File::open(path).map_err(io(path))?;
        let bad = |source| StoreError::UnreadablePart { path: path.display().to_string(), source };
        let reader = ParquetRecordBatchReaderBuilder::try_new(f)
            .map_err(bad)?
            .with_batch_size(CURSOR_ROWS)
            .build()
            .map_err(bad)?;
        Ok(Cursor { path: path.to_path_buf(), reader, rows: VecDeque::new() })
    }

    /// The next row's id (reading the next batch if need be).
    fn peek(&mut self, schema: &[ColumnSpec]) -> Result<Option<&str>, StoreError> {
        // A loop: an empty batch is not the end of the run.
        while self.rows.is_empty() {
            let Some(batch) = self.reader.next() else { break };
            let bad = |e: arrow_schema::ArrowError| StoreError::UnreadablePart {
                path: self.path.display().to_string(),
                source: e.into(),
            };
            let batch = batch.map_err(bad)?;
            let sources = batch
                .column_by_name("_source")
                .and_then(|c| c.as_any().downcast_ref::<arrow_array::Int64Array>().cloned())
                .ok_or_else(|| StoreError::PartColumn {
                    path: self.path.display().to_string(),
                    column: "_source".into(),
                })?;
            let rows = batch_rows(&self.path, &batch, schema)?;
            self.rows.extend(rows.into_iter().enumerate().map(|(i, r)| (r, sources.value(i) as u32)));
        }
        Ok(self.rows.front().map(|r| r.0.id.as_str()))
    }
}

/// Step 2: the runs merged in job id order, the first copy of each job
/// given to `emit` (every later copy checked to agree with it).
fn merge_runs(
    runs: &Runs,
    schema: &[ColumnSpec],
    mut emit: impl FnMut(StoredRow) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    let mut cursors = runs.paths.iter().map(|p| Cursor::open(p)).collect::<Result<Vec<_>, _>>()?;
    let mut heap = BinaryHeap::new();
    for (k, c) in cursors.iter_mut().enumerate() {
        if let Some(id) = c.peek(schema)? {
            heap.push(Reverse((id.to_string(), k)));
        }
    }
    let mut last: Option<(StoredRow, u32)> = None;
    while let Some(Reverse((_, k))) = heap.pop() {
        let Some(row) = cursors[k].rows.pop_front() else { continue };
        if let Some(next) = cursors[k].peek(schema)? {
            heap.push(Reverse((next.to_string(), k)));
        }
        // Ties go to the lower run, read first: the first stored copy.
        match &last {
            Some(first) if first.0.id == row.0.id => agree(first, &row, schema, &runs.files)?,
            _ => {
                if let Some((done, _)) = last.take() {
                    emit(done)?;
                }
                last = Some(row);
            }
        }
    }
    if let Some((done, _)) = last {
        emit(done)?;
    }
    Ok(())
}

/// The three merged tables being written, and the rows not yet written.
struct Outputs<'a> {
    store: &'a Store,
    schema: &'a [ColumnSpec],
    identity: &'a str,
    summary: ParquetStream,
    timings: ParquetStream,
    trace_stream: TraceStream,
    pending: Vec<StoredRow>,
    rows: usize,
    traces: usize,
}

impl<'a> Outputs<'a> {
    fn stage(store: &'a Store, expect: Expect<'a>, meta: &[(String, String)]) -> Result<Self, StoreError> {
        let (sp, tp) = (store.summary_path(), store.timings_path());
        Ok(Outputs {
            store,
            schema: expect.schema,
            identity: expect.identity,
            summary: ParquetStream::stage(&sp, meta).map_err(io(&sp))?,
            timings: ParquetStream::stage(&tp, meta).map_err(io(&tp))?,
            trace_stream: TraceStream { props: table_properties(meta), writer: None },
            pending: Vec::with_capacity(STREAM_CHUNK_ROWS),
            rows: 0,
            traces: 0,
        })
    }

    /// Takes the next row in job id order (and its trace part, if any:
    /// checked to be this sweep's and this job's, and counted if it has rows).
    fn push(&mut self, row: StoredRow) -> Result<(), StoreError> {
        let part = self.store.trace_part(&row.id);
        if part.symlink_metadata().is_ok()
            && let Some(trace) = read_part_file(&part, self.identity, Some(&row.id))?
            && self.trace_stream.push(self.store, &row.id, &part, &trace.batches)?
        {
            self.traces += 1;
        }
        self.rows += 1;
        self.pending.push(row);
        if self.pending.len() == STREAM_CHUNK_ROWS {
            self.write_pending()?;
        }
        Ok(())
    }

    fn write_pending(&mut self) -> Result<(), StoreError> {
        let cells: Vec<_> = self.pending.iter().map(|r| r.row.clone()).collect();
        let sp = self.store.summary_path();
        self.summary.write(&rows_to_table(self.schema, &cells)).map_err(io(&sp))?;
        let tp = self.store.timings_path();
        self.timings.write(&timings_table(&self.pending)).map_err(io(&tp))?;
        self.pending.clear();
        Ok(())
    }

    /// The three tables staged (no traces file without traces).
    fn finish(mut self) -> Result<[Option<Staged>; 3], StoreError> {
        if !self.pending.is_empty() {
            self.write_pending()?;
        }
        let sp = self.store.summary_path();
        let summary = self.summary.finish(&rows_to_table(self.schema, &[])).map_err(io(&sp))?;
        let tp = self.store.timings_path();
        let timings = self.timings.finish(&timings_table(&[])).map_err(io(&tp))?;
        let traces = self.trace_stream.finish(self.store)?;
        Ok([Some(summary), Some(timings), traces])
    }
}

/// The first column of the merged traces: the job each stride is of.
pub const TRACE_JOB_COLUMN: &str = "job_id";

/// The columns of `timings.parquet` (its writer on no rows).
pub fn timings_columns() -> Vec<crate::export::columns::ColumnDoc> {
    crate::export::columns::of_table(&timings_table(&[]))
}

fn timings_table(rows: &[StoredRow]) -> Table {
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
    timings
}

/// The merged traces being written: each job's trace part, its job id
/// prepended, one row group a job; started at the first trace.
struct TraceStream {
    props: WriterProperties,
    writer: Option<(Staged, ArrowWriter<File>, Arc<Schema>)>,
}

impl TraceStream {
    /// Appends the trace of job `id` (the batches of its part at `p`);
    /// whether it had a row.
    fn push(&mut self, store: &Store, id: &str, p: &Path, batches: &[RecordBatch]) -> Result<bool, StoreError> {
        let out = store.traces_path();
        let fail = |e: parquet::errors::ParquetError| io(&out)(std::io::Error::other(e));
        let mut rows = false;
        for batch in batches.iter().filter(|b| b.num_rows() > 0) {
            rows = true;
            let mut fields = vec![Arc::new(Field::new(TRACE_JOB_COLUMN, DataType::Utf8, false))];
            fields.extend(batch.schema().fields().iter().cloned());
            let schema = Arc::new(Schema::new(fields));
            let mut cols: Vec<Arc<dyn Array>> = vec![Arc::new(StringArray::from(vec![id; batch.num_rows()]))];
            cols.extend(batch.columns().iter().cloned());
            let b = RecordBatch::try_new(schema.clone(), cols).map_err(|e| fail(e.into()))?;
            if self.writer.is_none() {
                let folder = store.dir.join("traces");
                std::fs::create_dir_all(&folder).map_err(io(&out))?;
                let staged = crate::export::stage(&out, |_| Ok(())).map_err(io(&out))?;
                let file = std::fs::OpenOptions::new().write(true).open(staged.temporary()).map_err(io(&out))?;
                let w = ArrowWriter::try_new(file, schema.clone(), Some(self.props.clone())).map_err(fail)?;
                self.writer = Some((staged, w, schema.clone()));
            }
            let (_, w, first) = self.writer.as_mut().expect("created");
            if first.fields() != schema.fields() {
                return Err(StoreError::TraceColumns { path: p.display().to_string() });
            }
            w.write(&b).map_err(fail)?;
            w.flush().map_err(fail)?;
        }
        Ok(rows)
    }

    fn finish(self, store: &Store) -> Result<Option<Staged>, StoreError> {
        let Some((staged, w, _)) = self.writer else {
            return Ok(None);
        };
        let out = store.traces_path();
        w.close().map_err(|e| io(&out)(std::io::Error::other(e)))?;
        Ok(Some(staged))
    }
}

/// The job ids of the merged table at `path`, in file order, if it is
/// there and readable; `None` for a table that cannot be read through (it
/// holds nothing a merge could lose, and is rewritten).
fn ids_of(path: &Path) -> Option<impl Iterator<Item = Option<String>>> {
    let f = crate::export::open_regular(path).ok()?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).ok()?;
    let at = builder.schema().index_of("job_id").ok()?;
    let mask = parquet::arrow::ProjectionMask::roots(builder.parquet_schema(), [at]);
    let reader = builder.with_projection(mask).build().ok()?;
    Some(reader.flat_map(|batch| {
        let ids: Vec<Option<String>> = match batch.ok().and_then(|b| {
            let col = b.column(0).as_any().downcast_ref::<StringArray>()?.clone();
            Some(col.iter().map(|s| s.map(str::to_string)).collect::<Vec<_>>())
        }) {
            Some(ids) => ids,
            // A batch that cannot be read: the table is unreadable.
            None => vec![None],
        };
        ids
    }))
}

/// Refuses to replace the merged table at `old` if it holds a job of
/// `wanted` that the new one (staged at `new`; none: no such table) lacks.
fn check_no_loss(old: &Path, new: Option<&Path>, wanted: &Wanted, identity: &str) -> Result<(), StoreError> {
    check_merged_identity(old, identity)?;
    match lost(old, new, wanted) {
        None => Ok(()),
        Some((lost, example)) => Err(StoreError::WouldLose { path: old.display().to_string(), lost, example }),
    }
}

/// Refuses to replace a merged table (readable, and so gaitsweep's) that
/// holds the results of another sweep, or of none: someone's file, which a
/// merge must not destroy.
fn check_merged_identity(old: &Path, identity: &str) -> Result<(), StoreError> {
    let Ok(Some(meta)) = super::parts::read_footer(old) else {
        // Missing, torn or unreadable: nothing a merge could lose.
        return Ok(());
    };
    super::parts::check_identity(old, &meta, identity, None)
}

/// The old merged table's jobs of the plan that the new one lacks: their
/// count and the first. The two id streams are compared in step (a merge
/// writes its tables sorted by job id); an old table out of order is
/// sorted in memory first. Nothing is lost from an unreadable table.
fn lost(old: &Path, new: Option<&Path>, wanted: &Wanted) -> Option<(usize, String)> {
    match lost_in_order(ids_of(old)?, new, wanted)? {
        Ok(found) => found,
        Err(OutOfOrder) => {
            let mut ids = ids_of(old)?.collect::<Option<Vec<String>>>()?;
            ids.sort();
            lost_in_order(ids.into_iter().map(Some), new, wanted)?.ok()?
        }
    }
}

/// An old merged table whose ids are not sorted.
struct OutOfOrder;

/// As [`lost`], for an old table read in order: `None` if it cannot be
/// read through, `Err` if it is out of order.
fn lost_in_order(
    old: impl Iterator<Item = Option<String>>,
    new: Option<&Path>,
    wanted: &Wanted,
) -> Option<Result<Option<(usize, String)>, OutOfOrder>> {
    let mut new_ids = new.and_then(ids_of).into_iter().flatten().flatten().peekable();
    let (mut count, mut first, mut prev) = (0, None, None::<String>);
    for id in old {
        let id = id?;
        match prev.as_deref().map(|p| p.cmp(id.as_str())) {
            Some(std::cmp::Ordering::Greater) => return Some(Err(OutOfOrder)),
            Some(std::cmp::Ordering::Equal) => continue,
            _ => {}
        }
        if wanted.contains(&id) {
            while new_ids.peek().is_some_and(|n| n < &id) {
                new_ids.next();
            }
            if new_ids.peek() != Some(&id) {
                count += 1;
                first.get_or_insert_with(|| id.clone());
            }
        }
        prev = Some(id);
    }
    Some(Ok(first.map(|f| (count, f))))
}

#[cfg(test)]
mod tests {
    use super::super::ColumnKind;
    use super::super::store::PartWriter;
    use super::*;
    use crate::export::write_parquet;

    fn schema() -> Vec<ColumnSpec> {
        vec![
            ColumnSpec::new("job_id", ColumnKind::Str),
            ColumnSpec::new("x", ColumnKind::F64),
            ColumnSpec::new("n", ColumnKind::I64),
            ColumnSpec::new("status", ColumnKind::Str),
        ]
    }

    fn manifest() -> Manifest {
        super::super::store::tests::manifest(schema())
    }

    /// Job `i`: a 16-hex id scattered over the key space, and values of every kind (some null).
    fn row(i: u64) -> StoredRow {
        use super::super::Cell;
        let id = format!("{:016x}", i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let x = if i.is_multiple_of(7) { Cell::F64(f64::NAN) } else { Cell::F64(i as f64 / 3.0) };
        let n = if i.is_multiple_of(5) { Cell::Null } else { Cell::I64(i as i64) };
        let row = vec![Cell::Str(id.clone()), x, n, Cell::Str(["ok", "fell"][(i % 2) as usize].into())];
        StoredRow { id, row, wall_seconds: i as f64 * 1e-3, work: i }
    }

    /// A folder whose parts hold jobs `0..n` (some twice, some traced) in a scrambled order.
    fn folder(n: u64) -> (tempfile::TempDir, Store) {
        let tmp = tempfile::Builder::new().prefix("gaitsweep-merge-").tempdir().unwrap();
        let store = Store::new(tmp.path());
        store.create().unwrap();
        store.write_manifest(&manifest()).unwrap();
        let mut w = PartWriter::new(&store, "a".into(), schema());
        for k in 0..n {
            w.push(row((k * 7919) % n)).unwrap();
        }
        w.compact().unwrap();
        // A second run that did some jobs again, left as a journal (another wall time): the journal's
        // name sorts before the part's, so its copies are the first stored and are kept.
        let mut again = PartWriter::new(&store, "b".into(), schema());
        for i in (0..n).step_by(11) {
            again.push(StoredRow { wall_seconds: 99.0, ..row(i) }).unwrap();
        }
        for i in (0..n).step_by(97) {
            let mut t = Table::default();
            t.push("stride", Column::I64((0..3).map(|s| s + i as i64).collect()));
            super::super::parts::write_trace_part(&store, &manifest().identity, &row(i).id, &t, &[]).unwrap();
        }
        (tmp, store)
    }

    fn outputs(store: &Store) -> Vec<Vec<u8>> {
        [store.summary_path(), store.timings_path(), store.traces_path()]
            .iter()
            .map(|p| std::fs::read(p).unwrap())
            .collect()
    }

    #[test]
    fn a_merge_in_many_runs_writes_the_bytes_of_one_run_and_of_the_whole_table() {
        let n = 5000;
        let ids: Vec<String> = (0..n).map(|i| row(i).id).collect();
        let (_tmp, store) = folder(n);
        let m = manifest();
        let one = merge_in_runs(&store, &m, &Wanted::ids(&ids), usize::MAX).unwrap();
        assert_eq!((one.rows, one.missing, one.traces), (n as usize, 0, 52));
        let reference = outputs(&store);
        for run_rows in [1, 7, 1024, 3000] {
            let r = merge_in_runs(&store, &m, &Wanted::ids(&ids), run_rows).unwrap();
            assert_eq!(r, one, "{run_rows} rows a run");
            assert!(outputs(&store) == reference, "{run_rows} rows a run: other bytes");
        }
        // The whole table written at once, as merges did before they streamed.
        let first = |i| if i % 11 == 0 { StoredRow { wall_seconds: 99.0, ..row(i) } } else { row(i) };
        let mut rows: Vec<StoredRow> = (0..n).map(first).collect();
        rows.sort_by(|a, b| a.id.cmp(&b.id));
        let cells: Vec<_> = rows.iter().map(|r| r.row.clone()).collect();
        let mut meta = table_metadata(&m);
        meta.extend(super::super::platforms::merged_metadata(&super::super::platforms::check_parts(&store).unwrap()));
        let whole = store.dir.join("whole.parquet");
        write_parquet(&whole, &rows_to_table(&m.schema, &cells), &meta).unwrap();
        assert!(std::fs::read(&whole).unwrap() == reference[0], "the summary differs from the whole table");
        let timings = store.dir.join("timings-whole.parquet");
        write_parquet(&timings, &timings_table(&rows), &meta).unwrap();
        assert!(std::fs::read(&timings).unwrap() == reference[1], "the timings differ from the whole table");
        // No scratch left behind.
        let left: Vec<_> =
            std::fs::read_dir(store.parts()).unwrap().filter_map(Result::ok).map(|e| e.file_name()).collect();
        assert!(left.iter().all(|n| !n.to_string_lossy().starts_with(".merge")), "{left:?}");
    }

    #[test]
    fn jobs_outside_the_plan_are_left_out_and_missing_ones_counted() {
        let (_tmp, store) = folder(300);
        let wanted: Vec<String> = (0..400).step_by(2).map(|i| row(i).id).collect();
        let r = merge_in_runs(&store, &manifest(), &Wanted::ids(&wanted), 16).unwrap();
        assert_eq!((r.rows, r.missing), (150, 50));
        let (summary, _) = crate::export::read_parquet(&store.summary_path()).unwrap();
        let Some(Column::Str(got)) = summary.get("job_id") else { panic!("job_id") };
        let mut want: Vec<String> = (0..300).step_by(2).map(|i| row(i).id).collect();
        want.sort();
        assert_eq!(got, &want);
    }

    #[test]
    fn a_stale_table_out_of_order_is_still_checked_for_losses() {
        let (_tmp, store) = folder(40);
        let ids: Vec<String> = (0..40).map(|i| row(i).id).collect();
        let m = manifest();
        // A summary whose ids are not sorted, holding one job the parts do not.
        let mut stale: Vec<StoredRow> = (0..40).rev().map(row).collect();
        stale.push(row(41));
        let cells: Vec<_> = stale.iter().map(|r| r.row.clone()).collect();
        write_parquet(&store.summary_path(), &rows_to_table(&m.schema, &cells), &table_metadata(&m)).unwrap();
        let mut wanted = ids.clone();
        wanted.push(row(41).id);
        let e = merge(&store, &m, &Wanted::ids(&wanted)).unwrap_err();
        assert!(matches!(&e, StoreError::WouldLose { lost: 1, example, .. } if *example == row(41).id), "{e}");
        // Not in the plan any more: nothing lost.
        assert_eq!(merge(&store, &m, &Wanted::ids(&ids)).unwrap().rows, 40);
    }
}
