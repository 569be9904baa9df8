//! A sweep folder's state while it is written (or after): jobs done of
//! the total, per shard, falls and errors, who is writing and how fast,
//! and when anything last changed, for `gaitsweep status`.
//!
//! It is read without a lock and without writing anything: a Slurm
//! array's tasks hold the folder's locks while they run, and a reader
//! must neither wait for them nor leave a file behind. What it reads is
//! what the writers make durable on their own: the manifest, the
//! journals (a checked line per finished job; the last line may be
//! half-written, and is skipped and counted), the compacted parts (each
//! written under a temporary name and renamed) and the writers' markers
//! ([`super::writers`]).
//!
//! It is advisory: a part's identity is checked (another sweep's results
//! are refused by name, as everywhere) but not its content check, which
//! would mean reading every column of every part; `merge` checks that.
//! Of a part only `job_id` and `status` are read.
//!
//! Rates come from the markers' beats, not from clocks: a marker is
//! rewritten every [`heartbeat`] from its writer's first finished job, so
//! `beats × heartbeat` is its writer's elapsed time on its own clock,
//! and jobs over that is its rate, whatever the readers' and writers'
//! clocks say. Only whether a marker still beats, and the last update,
//! compare a file's modification time with this machine's clock.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use arrow_array::{Array, StringArray};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde::Serialize;

use super::layout::{self, Role};
use super::parts::{Line, check_identity, parse_line, read_footer};
use super::store::{Manifest, Store, StoreError, read_error};
use super::writers::{gone_here, heartbeat, read_marker};
use super::{Blame, Shard};

/// Why a folder's state cannot be told; one variant per cause.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("{dir}: no such folder; give the output folder of a sweep (results/<name> by default)")]
    Missing { dir: String },
    #[error(
        "{dir}: is a file, not a sweep folder; status reads the folder a sweep writes (`gaitsweep run SPEC` writes \
         results/<name>/ by default)"
    )]
    NotAFolder { dir: String },
    #[error("{dir}: no manifest.json: not a sweep folder")]
    NoManifest { dir: String },
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl Blame for StateError {
    fn is_input(&self) -> bool {
        match self {
            StateError::Missing { .. } | StateError::NotAFolder { .. } | StateError::NoManifest { .. } => true,
            StateError::Store(e) => e.is_input(),
        }
    }
}

/// Whether a writer is at work, as its marker says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Life {
    /// Its marker changed within the last [`BEATING_WITHIN`] beats.
    Beating,
    /// Its marker has not changed for longer: killed elsewhere, or stalled.
    Silent,
    /// A process of this host that no longer runs.
    Gone,
}

impl Life {
    pub fn as_str(self) -> &'static str {
        match self {
            Life::Beating => "beating",
            Life::Silent => "silent",
            Life::Gone => "gone",
        }
    }
}

/// A marker younger than this many beats is a writer at work.
pub const BEATING_WITHIN: u32 = 3;

/// One shard of the sweep: jobs done of its jobs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShardState {
    /// `I/N`.
    pub shard: String,
    pub done: usize,
    /// `None` where the sweep's total is not known (a search).
    pub total: Option<usize>,
}

/// One writer whose marker is in `parts/`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WriterState {
    /// `I/N`, or `None` for a writer of no shard (a search's).
    pub shard: Option<String>,
    /// The tag its files are named with.
    pub writer: String,
    pub host: String,
    pub pid: u32,
    pub beats: u64,
    /// `beats × heartbeat`: its time since its first finished job.
    pub elapsed_seconds: f64,
    /// Jobs in the files of its tag.
    pub jobs: usize,
    /// Jobs a second; `None` before its first beat.
    pub rate: Option<f64>,
    pub state: Life,
}

/// What a sweep folder holds and who writes into it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepState {
    pub name: String,
    /// The folder is a search's (`gaitsweep locate`): its jobs are planned round by round.
    pub search: bool,
    /// Distinct jobs done (parts, journals and the merged summary).
    pub done: usize,
    /// The sweep's jobs; `None` for a search.
    pub total: Option<usize>,
    pub ok: usize,
    pub fell: usize,
    pub errors: usize,
    pub shards: Vec<ShardState>,
    pub writers: Vec<WriterState>,
    /// Jobs a second of the writers at work; `None` if none has beaten yet.
    pub rate: Option<f64>,
    pub eta_seconds: Option<f64>,
    pub last_update_seconds_ago: Option<f64>,
    pub last_update_unix: Option<f64>,
    /// Rows of `summary.parquet`; `None` if not merged.
    pub merged_rows: Option<usize>,
    /// Journal lines not read (half-written, or failing their check).
    pub skipped_lines: usize,
    /// Parts a crash left empty or torn, not read.
    pub torn_parts: Vec<String>,
}

/// How one job ended, as far as a status reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ended {
    Ok,
    Fell,
    Error,
    Unknown,
}

impl Ended {
    fn of(status: Option<&str>) -> Ended {
        match status {
            Some("ok") => Ended::Ok,
            Some("fell") => Ended::Fell,
            Some("error") => Ended::Error,
            _ => Ended::Unknown,
        }
    }
}

/// The jobs of one part or journal.
struct FileJobs {
    /// The writer tag of its name (without the part's sequence number).
    writer: String,
    jobs: Vec<(String, Ended)>,
}

/// What the columns a status reads are, in the sweep's schema.
struct Columns<'a> {
    identity: &'a str,
    /// Index of `status` in a journal line's row.
    status: Option<usize>,
}

/// Reads the state of the sweep folder `dir` (see the module documentation).
pub fn read(dir: &Path) -> Result<SweepState, StateError> {
    let store = Store::new(dir);
    let name = || dir.display().to_string();
    match std::fs::metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(StateError::Missing { dir: name() }),
        Ok(m) if !m.is_dir() => return Err(StateError::NotAFolder { dir: name() }),
        _ => {}
    }
    let listing = store.listing()?;
    let m = store.read_manifest()?.ok_or_else(|| StateError::NoManifest { dir: dir.display().to_string() })?;
    let cols = Columns { identity: &m.identity, status: m.schema.iter().position(|c| c.name == "status") };
    let mut skipped = 0;
    let mut torn = Vec::new();
    let files = store.over_listing(|paths| {
        let (mut s, mut t) = (0, Vec::new());
        let files = read_files(paths, &cols, &mut s, &mut t)?;
        (skipped, torn) = (s, t);
        Ok(files)
    })?;
    let merged = read_jobs(&store.summary_path(), &cols)?;
    let markers: Vec<PathBuf> = listing.of(Role::Writer).map(Path::to_path_buf).collect();
    let mut state = tally(&m, &files, merged.as_deref());
    state.skipped_lines = skipped;
    state.torn_parts = torn.iter().map(|p| p.display().to_string()).collect();
    state.writers = writers(&markers, &files);
    state.rate = rate(&state.writers);
    state.eta_seconds = match (state.total, state.rate) {
        (Some(total), Some(r)) if r > 0.0 => Some(total.saturating_sub(state.done) as f64 / r),
        _ => None,
    };
    let mut watched: Vec<PathBuf> = store.part_files()?;
    watched.extend(markers);
    if let Some(t) = newest(&watched) {
        state.last_update_unix = t.duration_since(SystemTime::UNIX_EPOCH).ok().map(|d| d.as_secs_f64());
        state.last_update_seconds_ago = Some(SystemTime::now().duration_since(t).unwrap_or_default().as_secs_f64());
    }
    Ok(state)
}

/// Whether a manifest is a search's: its spec (or an override) has a `[locate]` table.
fn is_search(m: &Manifest) -> bool {
    let in_spec = toml::from_str::<toml::Table>(&m.spec).is_ok_and(|t| t.contains_key("locate"));
    in_spec || m.overrides.iter().any(|o| o.trim_start().starts_with("locate."))
}

/// The shard a writer tag names (`s<I>of<N>-…`).
fn shard_of(writer: &str) -> Option<Shard> {
    let (s, _) = writer.strip_prefix('s')?.split_once('-')?;
    let (i, n) = s.split_once("of")?;
    let shard = Shard { index: i.parse().ok()?, count: n.parse().ok()? };
    (shard.index >= 1 && shard.index <= shard.count).then_some(shard)
}

/// The writer tag of a part's or journal's file name.
fn writer_of(p: &Path) -> String {
    let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = name.rsplit_once('.').map_or(name.as_str(), |(s, _)| s);
    let tag = stem.split_once('-').map_or("", |(_, t)| t);
    tag.rsplit_once('-').map_or(tag, |(w, _)| w).to_string()
}

fn read_files(
    paths: &[PathBuf],
    cols: &Columns,
    skipped: &mut usize,
    torn: &mut Vec<PathBuf>,
) -> Result<Vec<FileJobs>, StoreError> {
    let mut out = Vec::new();
    for p in paths {
        let jobs = if p.extension().is_some_and(|e| e == "jsonl") {
            read_journal_jobs(p, cols, skipped)?
        } else {
            match read_jobs(p, cols) {
                Ok(Some(jobs)) => jobs,
                Ok(None) => {
                    torn.push(p.clone());
                    continue;
                }
                // Removed since it was listed (a `--fresh` run started): nothing of it to count.
                Err(StoreError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(e),
            }
        };
        out.push(FileJobs { writer: writer_of(p), jobs });
    }
    Ok(out)
}

/// The jobs of a journal: each checked line's id and status. A line that
/// is not (yet) complete, or fails its check, is skipped and counted.
fn read_journal_jobs(p: &Path, cols: &Columns, skipped: &mut usize) -> Result<Vec<(String, Ended)>, StoreError> {
    let bytes = layout::read_regular(p).map_err(read_error(p))?;
    let path = || p.display().to_string();
    let mut out = Vec::new();
    for (i, line) in bytes.split(|b| *b == b'\n').enumerate().filter(|(_, l)| !l.is_empty()) {
        let v = match parse_line(line) {
            Line::Unreadable | Line::Unchecked => {
                *skipped += 1;
                continue;
            }
            Line::NotAnObject => return Err(StoreError::NotAJournalLine { path: path(), line: i + 1 }),
            Line::Checked(v) => v,
        };
        match v.get("sweep").and_then(|s| s.as_str()) {
            None => return Err(StoreError::Unidentified { path: path(), line: Some(i + 1) }),
            Some(s) if s != cols.identity => {
                let (found, identity) = (s.to_string(), cols.identity.to_string());
                return Err(StoreError::OtherSweep { path: path(), line: Some(i + 1), found, identity });
            }
            Some(_) => {}
        }
        let Some(id) = v.get("id").and_then(|x| x.as_str()) else {
            return Err(StoreError::JournalLine { path: path(), line: i + 1 });
        };
        let row = v.get("row").and_then(|r| r.as_array());
        let status = cols.status.and_then(|k| row.and_then(|r| r.get(k))).and_then(|s| s.as_str());
        out.push((id.to_string(), Ended::of(status)));
    }
    Ok(out)
}

/// The jobs of a Parquet part or merged table at `p` (its `job_id` and
/// `status` only), after checking its identity; `None` if it is not
/// there (a merged table) or torn.
fn read_jobs(p: &Path, cols: &Columns) -> Result<Option<Vec<(String, Ended)>>, StoreError> {
    let meta = match read_footer(p) {
        Ok(Some(meta)) => meta,
        Ok(None) => return Ok(None),
        Err(StoreError::Io { source, .. })
            if source.kind() == std::io::ErrorKind::NotFound
                && p.file_name().is_some_and(|n| n == "summary.parquet") =>
        {
            return Ok(None);
        }
        Err(e) => return Err(e),
    };
    check_identity(p, &meta, cols.identity, None)?;
    let bad = |source| StoreError::UnreadablePart { path: p.display().to_string(), source };
    let column = |name: &str| StoreError::PartColumn { path: p.display().to_string(), column: name.to_string() };
    let f = layout::open_regular(p).map_err(read_error(p))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).map_err(bad)?;
    let schema = builder.schema().clone();
    let id_at = schema.index_of("job_id").map_err(|_| column("job_id"))?;
    let status_at = schema.index_of("status").ok();
    let roots: Vec<usize> = std::iter::once(id_at).chain(status_at).collect();
    let mask = ProjectionMask::roots(builder.parquet_schema(), roots);
    let mut out = Vec::new();
    for batch in builder.with_projection(mask).build().map_err(bad)? {
        let batch = batch.map_err(|e| bad(e.into()))?;
        let text = |name: &str| -> Result<Option<StringArray>, StoreError> {
            match batch.column_by_name(name) {
                None => Ok(None),
                Some(a) => a.as_any().downcast_ref::<StringArray>().cloned().map(Some).ok_or_else(|| column(name)),
            }
        };
        let ids = text("job_id")?.ok_or_else(|| column("job_id"))?;
        let statuses = text("status")?;
        for i in 0..ids.len() {
            let status = statuses.as_ref().filter(|s| !s.is_null(i)).map(|s| s.value(i));
            out.push((ids.value(i).to_string(), Ended::of(status)));
        }
    }
    Ok(Some(out))
}

/// Jobs done overall and per shard, each job counted once (the first
/// time it is met: the merged table, then the parts in name order).
fn tally(m: &Manifest, files: &[FileJobs], merged: Option<&[(String, Ended)]>) -> SweepState {
    let search = is_search(m);
    let total = (!search).then_some(m.jobs);
    let mut state = SweepState {
        name: m.name.clone(),
        search,
        done: 0,
        total,
        ok: 0,
        fell: 0,
        errors: 0,
        shards: Vec::new(),
        writers: Vec::new(),
        rate: None,
        eta_seconds: None,
        last_update_seconds_ago: None,
        last_update_unix: None,
        merged_rows: merged.map(<[_]>::len),
        skipped_lines: 0,
        torn_parts: Vec::new(),
    };
    let mut seen: HashSet<&str> = HashSet::new();
    let merged_jobs = merged.unwrap_or_default().iter();
    for (id, ended) in merged_jobs.chain(files.iter().flat_map(|f| f.jobs.iter())) {
        if !seen.insert(id) {
            continue;
        }
        state.done += 1;
        match ended {
            Ended::Ok => state.ok += 1,
            Ended::Fell => state.fell += 1,
            Ended::Error => state.errors += 1,
            Ended::Unknown => {}
        }
    }
    state.shards = shards(files, total);
    state
}

/// Every shard of every shard count the files name, in order, with its
/// distinct jobs done; shard I of N holds every N-th job from the I-th.
fn shards(files: &[FileJobs], total: Option<usize>) -> Vec<ShardState> {
    let mut done: BTreeMap<(usize, usize), HashSet<&str>> = BTreeMap::new();
    for f in files {
        let Some(s) = shard_of(&f.writer).filter(|s| s.count > 1) else { continue };
        done.entry((s.count, s.index)).or_default().extend(f.jobs.iter().map(|(id, _)| id.as_str()));
    }
    let counts: Vec<usize> =
        done.keys().map(|(n, _)| *n).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    let mut out = Vec::new();
    for n in counts {
        for i in 1..=n {
            out.push(ShardState {
                shard: format!("{i}/{n}"),
                done: done.get(&(n, i)).map_or(0, HashSet::len),
                total: total.map(|t| t.saturating_sub(i - 1).div_ceil(n)),
            });
        }
    }
    out
}

/// The writers whose markers are in `parts/`, with their jobs and rates.
fn writers(markers: &[PathBuf], files: &[FileJobs]) -> Vec<WriterState> {
    let beat = heartbeat();
    let mut out = Vec::new();
    for p in markers {
        // Removed since it was listed: its writer has ended.
        let Some(seen) = read_marker(p) else { continue };
        let beats = seen.text.lines().nth(1).and_then(|l| l.trim().parse::<u64>().ok()).unwrap_or(0);
        let jobs: HashSet<&str> = files
            .iter()
            .filter(|f| f.writer == seen.writer)
            .flat_map(|f| f.jobs.iter().map(|(id, _)| id.as_str()))
            .collect();
        let elapsed = beat.as_secs_f64() * beats as f64;
        let age =
            std::fs::metadata(p).and_then(|m| m.modified()).ok().and_then(|t| SystemTime::now().duration_since(t).ok());
        let state = if gone_here(&seen) {
            Life::Gone
        } else if age.unwrap_or(Duration::ZERO) < beat * BEATING_WITHIN {
            Life::Beating
        } else {
            Life::Silent
        };
        out.push(WriterState {
            shard: shard_of(&seen.writer).map(|s| s.to_string()),
            writer: seen.writer.clone(),
            host: seen.host.clone(),
            pid: seen.pid,
            beats,
            elapsed_seconds: elapsed,
            jobs: jobs.len(),
            rate: (beats > 0).then(|| jobs.len() as f64 / elapsed),
            state,
        });
    }
    out
}

/// Jobs a second of the writers at work, if any of them has a rate.
fn rate(writers: &[WriterState]) -> Option<f64> {
    let rates: Vec<f64> = writers.iter().filter(|w| w.state == Life::Beating).filter_map(|w| w.rate).collect();
    (!rates.is_empty()).then(|| rates.iter().sum())
}

/// The newest modification time of `paths` (those still there).
fn newest(paths: &[PathBuf]) -> Option<SystemTime> {
    paths.iter().filter_map(|p| std::fs::symlink_metadata(p).and_then(|m| m.modified()).ok()).max()
}

#[cfg(test)]
mod tests {
    use super::super::store::tests::{manifest, scratch};
    use super::super::{Cell, ColumnKind, ColumnSpec};
    use super::*;
    use crate::sweep::store::{PartWriter, StoredRow};
    use std::io::Write;

    fn schema() -> Vec<ColumnSpec> {
        vec![ColumnSpec::new("job_id", ColumnKind::Str), ColumnSpec::new("status", ColumnKind::Str)]
    }

    fn row(id: &str, status: &str) -> StoredRow {
        StoredRow {
            id: id.into(),
            row: vec![Cell::Str(id.into()), Cell::Str(status.into())],
            wall_seconds: 0.1,
            work: 1,
        }
    }

    /// A sweep folder of `jobs` jobs in `d`.
    fn folder(d: &Path, jobs: usize) -> (Store, Manifest) {
        let store = Store::new(d);
        store.create().unwrap();
        let m = Manifest { jobs, ..manifest(schema()) };
        store.write_manifest(&m).unwrap();
        (store, m)
    }

    /// Writes `rows` as writer `tag`: compacted into a part, or left in its journal.
    fn write_rows(store: &Store, tag: &str, rows: &[(&str, &str)], compact: bool) {
        let mut w = PartWriter::new(store, tag.into(), schema());
        for (id, status) in rows {
            w.push(row(id, status)).unwrap();
        }
        if compact {
            w.compact().unwrap();
        }
    }

    /// A marker of writer `tag` on `host` (process `pid`) at beat `beats`.
    fn marker(store: &Store, tag: &str, host: &str, pid: u32, beats: u64) -> PathBuf {
        let p = store.parts().join(format!("writing-{tag}"));
        let who = serde_json::json!({ "host": host, "pid": pid, "process": "p1-00", "writer": tag });
        std::fs::write(&p, format!("{who}\n{beats:020}\n")).unwrap();
        p
    }

    #[test]
    fn duplicated_shards_and_torn_lines_count_each_job_once() {
        let tmp = scratch("state-dup");
        let (store, _) = folder(tmp.path(), 7);
        let first = [("a", "ok"), ("b", "fell"), ("c", "error"), ("d", "ok")];
        // Shard 1/2 run twice (a requeued task): the same jobs in two writers' parts.
        write_rows(&store, "s1of2-p1-0", &first, true);
        write_rows(&store, "s1of2-p2-0", &first, true);
        // Shard 2/2 still in its journal, whose last line is being appended.
        write_rows(&store, "s2of2-p3-0", &[("e", "fell"), ("f", "ok")], false);
        let journal = store.parts().join("journal-s2of2-p3-0-00000.jsonl");
        std::fs::OpenOptions::new().append(true).open(&journal).unwrap().write_all(b"{\"id\":\"g\",\"ro").unwrap();
        // A part a crash left empty.
        std::fs::write(store.parts().join("rows-s2of2-p4-0-00000.parquet"), b"").unwrap();
        let s = read(tmp.path()).unwrap();
        assert_eq!((s.done, s.total, s.ok, s.fell, s.errors), (6, Some(7), 3, 2, 1));
        assert_eq!(s.skipped_lines, 1);
        assert_eq!(s.torn_parts.len(), 1, "{:?}", s.torn_parts);
        assert!(s.torn_parts[0].ends_with("rows-s2of2-p4-0-00000.parquet"));
        let shards: Vec<(&str, usize, Option<usize>)> =
            s.shards.iter().map(|x| (x.shard.as_str(), x.done, x.total)).collect();
        assert_eq!(shards, [("1/2", 4, Some(4)), ("2/2", 2, Some(3))]);
        assert_eq!((s.merged_rows, s.writers.len(), s.rate, s.search), (None, 0, None, false));
        assert!(s.last_update_seconds_ago.is_some_and(|a| a < 60.0));
    }

    #[test]
    fn a_part_of_another_sweep_is_refused_by_name() {
        let tmp = scratch("state-other");
        let other = scratch("state-other-src");
        let (store, _) = folder(tmp.path(), 3);
        let (there, _) = folder(other.path(), 3);
        // The same sweep's name and columns, another identity.
        let m = Manifest { identity: "fedcba9876543210".into(), ..manifest(schema()) };
        there.write_manifest(&m).unwrap();
        write_rows(&there, "s1of1-p1-0", &[("a", "ok")], true);
        write_rows(&there, "s1of1-p2-0", &[("b", "ok")], false);
        for name in ["rows-s1of1-p1-0-00000.parquet", "journal-s1of1-p2-0-00000.jsonl"] {
            std::fs::rename(there.parts().join(name), store.parts().join(name)).unwrap();
            let e = read(tmp.path()).unwrap_err();
            let at = store.parts().join(name).display().to_string();
            let line = if name.ends_with(".jsonl") { " line 1" } else { "" };
            assert_eq!(
                e.to_string(),
                format!(
                    "{at}{line}: results of another sweep (identity fedcba9876543210; this folder's sweep is \
                     0123456789abcdef), never counted or merged here: move the file out of this folder"
                )
            );
            assert!(e.is_input());
            std::fs::remove_file(store.parts().join(name)).unwrap();
        }
        // A folder without a manifest, and none at all.
        let bare = scratch("state-bare");
        let e = read(bare.path()).unwrap_err();
        assert_eq!(e.to_string(), format!("{}: no manifest.json: not a sweep folder", bare.path().display()));
        let gone = bare.path().join("nothing");
        let e = read(&gone).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "{}: no such folder; give the output folder of a sweep (results/<name> by default)",
                gone.display()
            )
        );
        std::fs::write(&gone, "x").unwrap();
        let e = read(&gone).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "{}: is a file, not a sweep folder; status reads the folder a sweep writes (`gaitsweep run SPEC` \
                 writes results/<name>/ by default)",
                gone.display()
            )
        );
    }

    #[test]
    fn rates_come_from_beats_not_clocks() {
        let tmp = scratch("state-rates");
        let (store, _) = folder(tmp.path(), 200);
        let ids: Vec<String> = (0..100).map(|i| format!("{i:016x}")).collect();
        let rows: Vec<(&str, &str)> = ids.iter().map(|i| (i.as_str(), "ok")).collect();
        write_rows(&store, "s1of2-p1-0", &rows, true);
        let beat = heartbeat().as_secs_f64();
        // Another host's writer at its 5th beat: 100 jobs in 5 beats, whatever its clock.
        let m = marker(&store, "s1of2-p1-0", "another-host", 1, 5);
        // A writer of shard 2 that has not beaten yet, and one of this host that is gone.
        marker(&store, "s2of2-p2-0", "another-host", 2, 0);
        let dead = std::process::Command::new("true").spawn().unwrap();
        let pid = dead.id();
        let _ = { dead }.wait();
        marker(&store, "s2of2-p3-0", &super::super::writers::host(), pid, 9);
        let s = read(tmp.path()).unwrap();
        type Said<'a> = (Option<&'a str>, u64, usize, Option<f64>, Life);
        let w: Vec<Said> = s.writers.iter().map(|w| (w.shard.as_deref(), w.beats, w.jobs, w.rate, w.state)).collect();
        let r = 100.0 / (5.0 * beat);
        assert_eq!(
            w,
            [
                (Some("1/2"), 5, 100, Some(r), Life::Beating),
                (Some("2/2"), 0, 0, None, Life::Beating),
                (Some("2/2"), 9, 0, Some(0.0), Life::Gone)
            ]
        );
        assert_eq!(s.writers[0].elapsed_seconds, 5.0 * beat);
        assert_eq!((s.rate, s.eta_seconds), (Some(r), Some(100.0 / r)));
        // A marker unchanged for longer than three beats is silent, and no rate counts.
        let old = SystemTime::now() - heartbeat() * (BEATING_WITHIN + 1);
        std::fs::File::options().write(true).open(&m).unwrap().set_modified(old).unwrap();
        let s = read(tmp.path()).unwrap();
        assert_eq!(s.writers[0].state, Life::Silent);
        assert_eq!((s.rate, s.eta_seconds), (None, None));
    }

    #[test]
    fn a_search_says_its_jobs_done_without_a_total() {
        let tmp = scratch("state-search");
        let store = Store::new(tmp.path());
        store.create().unwrap();
        let spec = "name = \"t\"\n[locate]\naxis = \"noise.motor_unresolved\"\n".to_string();
        let m = Manifest { jobs: 0, spec, ..manifest(schema()) };
        store.write_manifest(&m).unwrap();
        write_rows(&store, "locate-p1-9", &[("a", "ok"), ("b", "fell")], false);
        let s = read(tmp.path()).unwrap();
        assert_eq!((s.search, s.done, s.total, s.fell, s.eta_seconds), (true, 2, None, 1, None));
        assert!(s.shards.is_empty());
        // An override adding a [locate] table makes a search too.
        let m = Manifest { overrides: vec!["locate.target=0.3".into()], ..manifest(schema()) };
        assert!(is_search(&m) && !is_search(&manifest(schema())));
    }
}
