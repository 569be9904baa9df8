//! The output folder of a sweep: its manifest, its locks, and what it
//! holds ([`super::layout`] names every file; [`super::parts`] reads and
//! writes the finished jobs; [`super::merge`] compacts them).
//!
//! ```text
//! DIR/manifest.json            what sweep this is (identity, spec, overrides, schema)
//! DIR/.lock, DIR/.lock-claim, DIR/.lock-shard-I-of-N
//! DIR/parts/journal-*.jsonl    one line per finished job, appended as it finishes
//! DIR/parts/rows-*.parquet     journals compacted (written to a temporary name, renamed)
//! DIR/parts/traces/<id>.parquet
//! DIR/summary.parquet          merge: one row per job, sorted by job id
//! DIR/timings.parquet          merge: wall time per job (machine-dependent)
//! DIR/traces/traces.parquet    merge: all traces, sorted by job id then stride
//! ```
//!
//! Correctness does not rest on the locks: where a file system does not
//! have them (`ENOLCK`, `ENOSYS`) or has them only within one machine, the
//! manifest is published by an exclusive link, every result file carries
//! the sweep's identity and a check, every writer writes only names of its
//! own, and a merge waits for the writers' heartbeats (docs/guide/src/clusters.md).

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use super::layout::{self, Found, Refusal, Role};
use super::{ColumnSpec, Shard};
use crate::export::{process_tag, sync_folder, write_atomic};

pub use super::parts::{PART_ROWS, PartWriter, SkipReason, SkippedLine, StoredRow, StoredRows};

/// Version of the folder layout. Parts and journal lines written by
/// gaitsweep 0.2.0 carry no sweep identity and are refused by name
/// ([`StoreError::Unidentified`]); the version stays 1, since a folder's
/// identity (which includes the gaitsweep version) already tells another
/// version's sweep apart, and `report` still reads 0.2.0's merged tables.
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
/// [`StoreError::Io`] and the states a merge must not touch are the
/// user's to fix; `Display` names the folder or file first.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{dir}: exists and is not a folder")]
    NotAFolder { dir: String },
    #[error(
        "{dir}: the folder is not empty and holds no gaitsweep manifest; choose another --out ({file} is not a file \
         gaitsweep writes)"
    )]
    Foreign { dir: String, file: String },
    #[error(
        "{path}: not a file gaitsweep writes; a sweep folder holds only gaitsweep's own files, so it is left as it \
         is: move it elsewhere (or use another --out)"
    )]
    NotOurs { path: String },
    #[error(
        "{path}: {what}, where a sweep folder holds only regular files and folders; it is left as it is: remove it \
         (or use another --out)"
    )]
    NotRegular { path: String, what: String },
    #[error("{path}: {}; it is left as it is: move it away (or use another --out)", if *.folder { "a folder where gaitsweep keeps a file" } else { "a file where gaitsweep keeps a folder" })]
    WrongKind { path: String, folder: bool },
    #[error("{dir}: another gaitsweep run is writing into this folder (lock held); wait for it or use another --out")]
    Locked { dir: String },
    #[error("{path}: not a gaitsweep manifest ({source})")]
    BadManifest { path: String, source: serde_json::Error },
    #[error("{path}: layout version {found} (this gaitsweep reads {FORMAT})")]
    OtherLayout { path: String, found: u32 },
    #[error("{path}: line {line} does not fit this sweep's columns")]
    JournalLine { path: String, line: usize },
    #[error("{path}: line {line} passes its check but is not a journal line of gaitsweep's")]
    NotAJournalLine { path: String, line: usize },
    #[error("{path}: unreadable part ({source}); delete it to run its jobs again")]
    UnreadablePart { path: String, source: parquet::errors::ParquetError },
    #[error(
        "{path}: its content does not match its check (damaged or edited); move it out of parts/ to run its jobs again"
    )]
    CheckMismatch { path: String },
    #[error(
        "{path}{}: results of another sweep (identity {found}; this folder's sweep is {identity}), never counted or \
         merged here: move the file out of this folder", .line.map(|l| format!(" line {l}")).unwrap_or_default()
    )]
    OtherSweep { path: String, line: Option<usize>, found: String, identity: String },
    #[error(
        "{path}{}: written by an earlier gaitsweep, which did not record which sweep a result belongs to; finish the \
         sweep with that gaitsweep, or run it anew with --fresh (or another --out)",
        .line.map(|l| format!(" line {l}")).unwrap_or_default()
    )]
    Unidentified { path: String, line: Option<usize> },
    #[error("{path}: holds the trace of job {found}, not of the job it is named after")]
    TraceOfAnotherJob { path: String, found: String },
    #[error(
        "job {id}: {first} and {second} hold different results; two runs of one job give the same bits (same spec, \
         seed and platform), so one of them is damaged or not of this sweep. The merge is left undone: move the wrong \
         one out of parts/"
    )]
    Disagree { id: String, first: String, second: String },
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
    #[error(
        "{dir}: {writer} is still writing into this folder ({marker} keeps beating); merge when every shard has \
         finished (under Slurm, the dependent merge job does)"
    )]
    StillWriting { dir: String, writer: String, marker: String },
    /// Results of two platforms' math would mix.
    #[error(transparent)]
    Platform(Box<super::platforms::PlatformError>),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
}

impl super::Blame for StoreError {
    /// A folder in a state that a merge must not touch is a failure (exit
    /// 1), as is an I/O error; the rest is the user's to fix.
    fn is_input(&self) -> bool {
        !matches!(
            self,
            StoreError::Io { .. }
                | StoreError::NoParts { .. }
                | StoreError::WouldLose { .. }
                | StoreError::Disagree { .. }
                | StoreError::StillWriting { .. }
        )
    }
}

pub(super) fn io(path: &Path) -> impl Fn(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io { path: path.display().to_string(), source }
}

/// An error opening or reading a file of a sweep folder: a FIFO, a link or
/// a folder in its place is refused by name, anything else is I/O.
pub(super) fn read_error(path: &Path) -> impl Fn(std::io::Error) -> StoreError + '_ {
    move |source| {
        if source.kind() == std::io::ErrorKind::InvalidInput {
            let what = source.to_string();
            if what == "a folder" {
                return StoreError::WrongKind { path: path.display().to_string(), folder: true };
            }
            return StoreError::NotRegular { path: path.display().to_string(), what };
        }
        io(path)(source)
    }
}

/// The git revision this binary was built from.
pub fn git_revision() -> &'static str {
    env!("GAITSWEEP_GIT_REVISION")
}

/// A sweep's output folder.
#[derive(Debug, Clone)]
pub struct Store {
    pub dir: PathBuf,
    /// The identity of the sweep whose manifest this handle last read or
    /// wrote: the sweep that the results it reads and writes belong to.
    sweep: Arc<Mutex<Option<String>>>,
}

/// Held locks; released on drop.
#[derive(Debug)]
pub struct Locks {
    _files: Vec<File>,
}

/// The entries of a sweep folder, all of them gaitsweep's (see [`layout`]).
#[derive(Debug, Clone, Default)]
pub struct Listing {
    pub found: Vec<Found>,
}

impl Listing {
    /// The entries of `role`, in listing order.
    pub fn of(&self, role: Role) -> impl Iterator<Item = &Path> + '_ {
        self.found.iter().filter(move |f| f.role == role).map(|f| f.path.as_path())
    }

    pub fn has(&self, role: Role) -> bool {
        self.of(role).next().is_some()
    }
}

/// How lock calls behave. `GAITSWEEP_TEST_HOOK_LOCKS` is a test hook (the
/// tests of the lock-free guarantees set it; nothing else should): `fail`
/// makes every lock call fail as on a file system mounted without flock
/// (`ENOLCK`), `local` makes every lock call succeed without excluding
/// anyone, as locks local to each machine do between machines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LockHook {
    Real,
    Fail,
    Local,
}

fn lock_hook() -> LockHook {
    match std::env::var("GAITSWEEP_TEST_HOOK_LOCKS").as_deref() {
        Ok("fail") => LockHook::Fail,
        Ok("local") => LockHook::Local,
        _ => LockHook::Real,
    }
}

/// Takes a lock on `f` without waiting (`shared` or exclusive): `false`
/// if another process holds it. A file system without locks (any error
/// but "held") counts as taken: nothing that matters rests on the locks.
fn try_lock(f: &File, shared: bool) -> bool {
    let result = match lock_hook() {
        LockHook::Local => return true,
        LockHook::Fail => Err(std::fs::TryLockError::Error(std::io::Error::from_raw_os_error(libc_enolck()))),
        LockHook::Real if shared => f.try_lock_shared(),
        LockHook::Real => f.try_lock(),
    };
    !matches!(result, Err(std::fs::TryLockError::WouldBlock))
}

/// `ENOLCK`, as a file system without locks answers a lock call.
fn libc_enolck() -> i32 {
    #[cfg(unix)]
    return libc::ENOLCK;
    #[cfg(not(unix))]
    return 37;
}

/// Opens (creating) a lock file without blocking on a FIFO in its place.
fn open_lock_file(p: &Path) -> Result<File, StoreError> {
    let mut o = OpenOptions::new();
    o.create(true).truncate(false).write(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW);
    }
    let f = o.open(p).map_err(io(p))?;
    match layout::EntryKind::of(f.metadata().map_err(io(p))?.file_type()) {
        layout::EntryKind::File => Ok(f),
        layout::EntryKind::Folder => Err(StoreError::WrongKind { path: p.display().to_string(), folder: true }),
        layout::EntryKind::Other(what) => {
            Err(StoreError::NotRegular { path: p.display().to_string(), what: what.into() })
        }
    }
}

impl Store {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Store { dir: dir.into(), sweep: Arc::new(Mutex::new(None)) }
    }

    pub fn parts(&self) -> PathBuf {
        self.dir.join("parts")
    }
    pub fn trace_parts(&self) -> PathBuf {
        self.parts().join("traces")
    }
    pub fn quarantine(&self) -> PathBuf {
        self.parts().join("quarantine")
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

    /// The identity of the sweep whose manifest this handle last read or wrote.
    pub fn sweep_identity(&self) -> Option<String> {
        self.sweep.lock().map_or(None, |s| s.clone())
    }

    /// Binds this handle to the sweep of `m`: the results it reads and writes are that sweep's.
    pub(super) fn bind(&self, m: &Manifest) {
        if let Ok(mut s) = self.sweep.lock() {
            *s = Some(m.identity.clone());
        }
    }

    /// Every entry of the folder (none if it does not exist), refusing a
    /// path that is not a folder and anything in it that gaitsweep does
    /// not write, by name, without opening or writing anything.
    pub fn listing(&self) -> Result<Listing, StoreError> {
        match std::fs::metadata(&self.dir) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Listing::default()),
            Err(e) => return Err(io(&self.dir)(e)),
            Ok(m) if !m.is_dir() => return Err(StoreError::NotAFolder { dir: self.dir.display().to_string() }),
            Ok(_) => {}
        }
        let (found, refused) = layout::walk(&self.dir).map_err(io(&self.dir))?;
        let Some(first) = refused.into_iter().next() else {
            return Ok(Listing { found });
        };
        let has_manifest = found.iter().any(|f| f.role == Role::Manifest);
        let name = |p: &Path| p.display().to_string();
        Err(match first {
            Refusal::Foreign(p) if !has_manifest => {
                StoreError::Foreign { dir: self.dir.display().to_string(), file: name(&p) }
            }
            Refusal::Foreign(p) => StoreError::NotOurs { path: name(&p) },
            Refusal::NotRegular(p, what) => StoreError::NotRegular { path: name(&p), what: what.into() },
            Refusal::WrongKind(p, folder) => StoreError::WrongKind { path: name(&p), folder },
        })
    }

    /// What the folder holds, read without writing anything: its manifest,
    /// or none (a new or empty folder); refuses what [`Store::listing`]
    /// refuses, and a manifest that cannot be read.
    pub fn precheck(&self) -> Result<Option<Manifest>, StoreError> {
        self.listing()?;
        // Read whether or not the listing saw it: another starter racing
        // into this folder may have renamed it into place since.
        self.read_manifest()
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
    /// each other's manifest (the folder must exist). Without working
    /// locks, the exclusive publication of the manifest does this.
    pub fn claim_lock(&self) -> Result<Locks, StoreError> {
        std::fs::create_dir_all(&self.dir).map_err(io(&self.dir))?;
        let f = open_lock_file(&self.dir.join(".lock-claim"))?;
        if lock_hook() == LockHook::Real {
            // An error is a file system without locks: see `try_lock`.
            let _ = f.lock();
        }
        Ok(Locks { _files: vec![f] })
    }

    /// Takes the locks of a run: the sweep lock (exclusive for an unsharded
    /// run, shared for a shard) and the shard's own lock (exclusive).
    pub fn lock(&self, shard: Shard) -> Result<Locks, StoreError> {
        let busy = || StoreError::Locked { dir: self.dir.display().to_string() };
        let sweep = open_lock_file(&self.dir.join(".lock"))?;
        let exclusive = shard.count == 1;
        if !try_lock(&sweep, !exclusive) {
            return Err(busy());
        }
        let mut files = vec![sweep];
        if !exclusive {
            let f = open_lock_file(&self.dir.join(format!(".lock-shard-{}-of-{}", shard.index, shard.count)))?;
            if !try_lock(&f, false) {
                return Err(busy());
            }
            files.push(f);
        }
        Ok(Locks { _files: files })
    }

    /// Takes the sweep lock exclusively (for `merge` and `--fresh`).
    pub fn lock_exclusive(&self) -> Result<Locks, StoreError> {
        self.lock(Shard::ALL)
    }

    /// The folder's manifest, if it has one (read without blocking on a
    /// FIFO or following a link in its place).
    pub fn read_manifest(&self) -> Result<Option<Manifest>, StoreError> {
        let p = self.manifest_path();
        let bytes = match layout::read_regular(&p) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(read_error(&p)(e)),
        };
        let m = parse_manifest(&p, &bytes)?;
        self.bind(&m);
        Ok(Some(m))
    }

    /// Writes the manifest (replacing one there), durably.
    pub fn write_manifest(&self, m: &Manifest) -> Result<(), StoreError> {
        let p = self.manifest_path();
        let text = super::platforms::manifest_text(m);
        write_atomic(&p, |f| f.write_all(text.as_bytes())).map_err(io(&p))?;
        sync_folder(&self.dir).map_err(io(&self.dir))?;
        self.bind(m);
        Ok(())
    }

    /// Writes the manifest only if the folder has none, atomically and
    /// exclusively without a lock: the complete file is linked to its name,
    /// which fails if the name exists. Returns the manifest that was there
    /// instead, if one was. (Where the file system has no hard links, the
    /// file is renamed into place if none is there, and read back: of two
    /// starters of different sweeps at the same instant both may then
    /// start, and every result they write carries its sweep's identity, so
    /// that the second sweep's results are refused by name.)
    pub fn publish_manifest(&self, m: &Manifest) -> Result<Option<Manifest>, StoreError> {
        let p = self.manifest_path();
        let text = super::platforms::manifest_text(m);
        let staged = crate::export::stage(&p, |f| f.write_all(text.as_bytes())).map_err(io(&p))?;
        match std::fs::hard_link(staged.temporary(), &p) {
            Ok(()) => {
                drop(staged);
                sync_folder(&self.dir).map_err(io(&self.dir))?;
                self.bind(m);
                Ok(None)
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                drop(staged);
                self.read_manifest()
            }
            Err(_) if !p.exists() => {
                staged.commit().map_err(io(&p))?;
                sync_folder(&self.dir).map_err(io(&self.dir))?;
                self.read_manifest().map(|read| read.filter(|r| r.identity != m.identity))
            }
            Err(_) => {
                drop(staged);
                self.read_manifest()
            }
        }
    }

    /// Removes every result (for `--fresh`): only files and folders whose
    /// names gaitsweep writes (refusing, before removing anything, a folder
    /// that holds anything else), and of those not the locks, the Slurm
    /// scripts and their logs. The caller holds the exclusive lock.
    pub fn clear(&self) -> Result<(), StoreError> {
        let listing = self.listing()?;
        let results: Vec<&Found> = listing.found.iter().filter(|f| f.role.is_result()).collect();
        for f in results.iter().filter(|f| f.role.folder().is_none()) {
            match std::fs::remove_file(&f.path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(&f.path)(e)),
                _ => {}
            }
        }
        // Folders after what they hold (the listing has them first).
        for f in results.iter().rev().filter(|f| f.role.folder().is_some()) {
            match std::fs::remove_dir(&f.path) {
                // Still holding a client's name for a removed file: left, as that name is.
                Err(e) if e.kind() == std::io::ErrorKind::DirectoryNotEmpty => {}
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(&f.path)(e)),
                _ => {}
            }
        }
        self.create_parts()
    }

    /// The parts and journals in `parts/`, in name order.
    pub(super) fn part_files(&self) -> Result<Vec<PathBuf>, StoreError> {
        let listing = self.listing()?;
        let mut names: Vec<PathBuf> = listing
            .found
            .into_iter()
            .filter(|f| matches!(f.role, Role::Journal | Role::RowsPart))
            .map(|f| f.path)
            .collect();
        names.sort();
        Ok(names)
    }

    /// Where a job's trace part goes.
    pub fn trace_part(&self, id: &str) -> PathBuf {
        self.trace_parts().join(format!("{id}.parquet"))
    }

    /// Sets aside a part found empty or torn: moves it into
    /// `parts/quarantine/` under its own name (`.K` appended if that is
    /// taken); returns where it went.
    pub fn set_aside(&self, p: &Path) -> Result<PathBuf, StoreError> {
        let q = self.quarantine();
        std::fs::create_dir_all(&q).map_err(io(&q))?;
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let mut to = q.join(&name);
        let mut k = 2;
        while to.symlink_metadata().is_ok() {
            to = q.join(format!("{name}.{k}"));
            k += 1;
        }
        std::fs::rename(p, &to).map_err(io(p))?;
        Ok(to)
    }

    /// The tag that makes the names a writer writes its own: its shard,
    /// this process's tag, and which of this process's writers it is.
    pub fn writer_tag(shard: Shard) -> String {
        static WRITERS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = WRITERS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        format!("s{}of{}-{}-{k}", shard.index, shard.count, process_tag())
    }
}

/// Parses a manifest's bytes (refusing another layout).
fn parse_manifest(p: &Path, bytes: &[u8]) -> Result<Manifest, StoreError> {
    let path = || p.display().to_string();
    let m: Manifest =
        serde_json::from_slice(bytes).map_err(|source| StoreError::BadManifest { path: path(), source })?;
    if m.format != FORMAT {
        return Err(StoreError::OtherLayout { path: path(), found: m.format });
    }
    Ok(m)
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
    use super::*;

    /// A fresh folder, removed with its contents when dropped (also on panic).
    pub(in crate::sweep) fn scratch(name: &str) -> tempfile::TempDir {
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
        vec![
            ColumnSpec::new("job_id", super::super::ColumnKind::Str),
            ColumnSpec::new("x", super::super::ColumnKind::F64),
        ]
    }

    /// The error's message with the folder written as `DIR`, and whether it is the user's input.
    fn said(e: StoreError, dir: &Path) -> (String, bool) {
        let input = e.is_input();
        (e.to_string().replace(&dir.display().to_string(), "DIR"), input)
    }

    /// Every entry under `d`, relative, with `/` after folders.
    pub(in crate::sweep) fn entries(d: &Path) -> Vec<String> {
        let mut out = Vec::new();
        let (found, refused) = layout::walk(d).unwrap();
        assert!(refused.is_empty(), "{refused:?}");
        for f in found {
            let rel = f.path.strip_prefix(d).unwrap().display().to_string();
            out.push(if f.role.folder().is_some() { format!("{rel}/") } else { rel });
        }
        out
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
        let want = "DIR/foreign: the folder is not empty and holds no gaitsweep manifest; choose another --out \
                    (DIR/foreign/notes.txt is not a file gaitsweep writes)";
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
    fn what_a_sweep_folder_may_not_hold_is_refused_by_name_with_or_without_a_manifest() {
        let tmp = scratch("not-ours");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        store.write_manifest(&manifest(schema())).unwrap();
        type Case = (&'static str, fn(&Path), &'static str);
        let cases: [Case; 5] = [
            (
                "parts/notes.txt",
                |p| std::fs::write(p, "mine").unwrap(),
                "DIR/parts/notes.txt: not a file gaitsweep writes; a sweep folder holds only gaitsweep's own files, so it is left as it is: move it elsewhere (or use another --out)",
            ),
            (
                "traces/mine.parquet",
                |p| {
                    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
                    std::fs::write(p, "").unwrap()
                },
                "DIR/traces/mine.parquet: not a file gaitsweep writes",
            ),
            (
                "summary.parquet",
                |p| std::fs::create_dir(p).unwrap(),
                "DIR/summary.parquet: a folder where gaitsweep keeps a file; it is left as it is: move it away (or use another --out)",
            ),
            (
                "timings.parquet",
                |p| std::os::unix::fs::symlink("/etc/passwd", p).unwrap(),
                "DIR/timings.parquet: a symbolic link, where a sweep folder holds only regular files and folders; it is left as it is: remove it (or use another --out)",
            ),
            (
                "parts/traces/0123456789abcdef.parquet",
                |p| assert!(std::process::Command::new("mkfifo").arg(p).status().unwrap().success()),
                "DIR/parts/traces/0123456789abcdef.parquet: a FIFO (named pipe), where a sweep folder",
            ),
        ];
        for (name, make, want) in cases {
            let p = d.join(name);
            make(&p);
            let (message, input) = said(store.precheck().unwrap_err(), d);
            assert!(message.starts_with(want) && input, "{name}: {message}");
            if p.is_dir() && !p.is_symlink() {
                std::fs::remove_dir(&p).unwrap()
            } else {
                std::fs::remove_file(&p).unwrap()
            }
        }
        std::fs::remove_dir(d.join("traces")).unwrap();
        assert!(store.precheck().unwrap().is_some());
    }

    #[test]
    fn fresh_removes_only_the_results_and_what_is_made_of_them() {
        let tmp = scratch("clear");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        store.write_manifest(&manifest(schema())).unwrap();
        for name in [
            ".lock",
            ".lock-shard-1-of-2",
            "summary.parquet",
            "timings.parquet",
            "thresholds.parquet",
            "t.sbatch",
            "t.merge.sbatch",
            ".summary.parquet.tmp-p1-ab",
            "parts/journal-a.jsonl",
            "parts/rows-a.parquet",
            "parts/traces/0123456789abcdef.parquet",
            "parts/quarantine/rows-b.parquet",
            "traces/traces.parquet",
            "slurm/12_1.out",
            "report/aggregate.csv",
            "report/figures/learning_curves.svg",
        ] {
            let p = d.join(name);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, "x").unwrap();
        }
        std::fs::create_dir_all(d.join("parts/.merge-p1-ab")).unwrap();
        store.clear().unwrap();
        assert_eq!(
            entries(d),
            [
                ".lock",
                ".lock-shard-1-of-2",
                "parts/",
                "parts/traces/",
                "slurm/",
                "slurm/12_1.out",
                "t.merge.sbatch",
                "t.sbatch"
            ]
        );
        // A file of the user's anywhere: refused before anything is removed.
        std::fs::write(d.join("summary.parquet"), "x").unwrap();
        std::fs::write(d.join("report.pdf"), "mine").unwrap();
        let (message, _) = said(store.clear().unwrap_err(), d);
        assert!(message.ends_with("(DIR/report.pdf is not a file gaitsweep writes)"), "{message}");
        assert!(d.join("summary.parquet").exists());
    }

    #[test]
    fn a_manifest_is_published_once_and_never_over_another() {
        let tmp = scratch("publish");
        let store = Store::new(tmp.path());
        let m = manifest(schema());
        assert_eq!(store.publish_manifest(&m).unwrap(), None);
        let other = Manifest { identity: "fedcba9876543210".into(), ..m.clone() };
        assert_eq!(store.publish_manifest(&other).unwrap(), Some(m.clone()));
        assert_eq!(store.read_manifest().unwrap(), Some(m));
        assert_eq!(entries(tmp.path()), ["manifest.json"]);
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
        std::fs::remove_file(store.manifest_path()).unwrap();
        assert!(std::process::Command::new("mkfifo").arg(store.manifest_path()).status().unwrap().success());
        let (message, _) = said(store.read_manifest().unwrap_err(), d);
        assert!(message.starts_with("DIR/manifest.json: a FIFO (named pipe), where"), "{message}");
    }

    #[test]
    fn io_errors_name_the_path_and_are_failures() {
        let e = io(Path::new("/x/summary.parquet"))(std::io::Error::other("disk full"));
        assert_eq!((e.to_string(), e.is_input()), ("/x/summary.parquet: disk full".into(), false));
    }

    #[test]
    fn a_folder_is_checked_without_writing_anything() {
        let tmp = scratch("precheck");
        let d = tmp.path();
        let store = Store::new(d.join("new"));
        assert_eq!(store.precheck().unwrap(), None);
        assert!(!store.dir.exists());
        std::fs::create_dir_all(store.parts()).unwrap();
        // What another starter leaves before its manifest is there is not foreign.
        for name in [".lock", ".lock-claim", ".lock-shard-1-of-2", ".manifest.json.tmp-77"] {
            std::fs::write(store.dir.join(name), "").unwrap();
        }
        assert_eq!(store.precheck().unwrap(), None);
        std::fs::write(store.manifest_path(), "{").unwrap();
        let before = entries(&store.dir);
        assert!(matches!(store.precheck(), Err(StoreError::BadManifest { .. })));
        assert!(matches!(store.create(), Err(StoreError::BadManifest { .. })));
        assert_eq!(entries(&store.dir), before);
        // `parts` a file: refused, as every entry of the wrong kind is.
        std::fs::remove_file(store.manifest_path()).unwrap();
        std::fs::remove_dir(store.parts()).unwrap();
        std::fs::write(store.parts(), "").unwrap();
        let (message, _) = said(store.precheck().unwrap_err(), d);
        assert_eq!(
            message,
            "DIR/new/parts: a file where gaitsweep keeps a folder; it is left as it is: move it away (or use another --out)"
        );
    }
}
