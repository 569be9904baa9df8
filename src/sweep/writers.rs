//! Who is writing into a sweep folder, told without a lock and without
//! comparing clocks: every writer of results keeps a marker of its own in
//! `parts/` (`writing-<tag>`, naming its host, process and shard) and
//! rewrites a counter in it every [`heartbeat`], syncing it, so that a
//! reader on any machine sees it change (NFS opens read what was synced).
//! The marker is removed when the writer ends, also on Ctrl-C or SIGTERM.
//!
//! A merge waits while another process's marker is there: a marker whose
//! counter changes is a live writer, and the merge refuses (merge when the
//! shards are done); one whose counter stays the same for [`SILENT_BEATS`]
//! beats (or whose process, on this host, is gone) is a writer that was
//! killed, and the merge removes it and goes on. Where locks work, the
//! folder's lock refuses a merge during a run before this is needed.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

use super::layout::Role;
use super::store::{Store, StoreError, io};
use crate::export::process_tag;

/// Beats without a change after which a writer counts as gone.
pub const SILENT_BEATS: u32 = 6;

/// How often a writer's marker beats: 10 s. `GAITSWEEP_TEST_HOOK_HEARTBEAT_MS`
/// is a test hook (the tests of merges during a run set it, to wait less;
/// nothing else should): the beat in milliseconds.
pub fn heartbeat() -> Duration {
    let ms = std::env::var("GAITSWEEP_TEST_HOOK_HEARTBEAT_MS").ok().and_then(|v| v.parse::<u64>().ok());
    Duration::from_millis(ms.filter(|m| (10..=60_000).contains(m)).unwrap_or(10_000))
}

/// The host's name, as far as it can be told (`unknown` otherwise).
pub fn host() -> String {
    let from_file = std::fs::read_to_string("/proc/sys/kernel/hostname").ok().map(|s| s.trim().to_string());
    from_file
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "unknown".into())
}

/// A marker's text: who writes, and its beat (fixed width, so that every
/// rewrite is the same length).
fn marker_text(tag: &str, beat: u64) -> String {
    let who = serde_json::json!({ "host": host(), "pid": std::process::id(), "process": process_tag(), "writer": tag });
    format!("{who}\n{beat:020}\n")
}

/// This writer's marker: beating until dropped, then removed.
pub struct Marker {
    path: PathBuf,
    stop: Option<Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Marker {
    /// Creates `parts/writing-<tag>` (a name of this writer's own) and starts its beat.
    pub fn start(parts: &Path, tag: &str) -> Result<Marker, StoreError> {
        let path = parts.join(format!("writing-{tag}"));
        let mut f = OpenOptions::new().create_new(true).write(true).open(&path).map_err(io(&path))?;
        f.write_all(marker_text(tag, 0).as_bytes()).and_then(|_| f.sync_data()).map_err(io(&path))?;
        let (tx, rx) = channel();
        let (tag, beat) = (tag.to_string(), heartbeat());
        let thread = std::thread::Builder::new()
            .name("gaitsweep-heartbeat".into())
            .spawn(move || beat_until_stopped(f, &tag, beat, rx))
            .map_err(io(&path))?;
        Ok(Marker { path, stop: Some(tx), thread: Some(thread) })
    }
}

fn beat_until_stopped(mut f: File, tag: &str, beat: Duration, stop: Receiver<()>) {
    let mut n = 0u64;
    while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = stop.recv_timeout(beat) {
        n += 1;
        // A beat that cannot be written makes the writer look gone, as it would be: the merge then goes on.
        let _ = f
            .seek(SeekFrom::Start(0))
            .and_then(|_| f.write_all(marker_text(tag, n).as_bytes()))
            .and_then(|_| f.sync_data());
    }
}

impl Drop for Marker {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

/// What a marker says: its text (compared between reads) and who wrote it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Seen {
    pub text: String,
    pub host: String,
    pub pid: u32,
    pub process: String,
    pub writer: String,
}

/// What the marker at `p` says; `None` if it cannot be read (removed since it was listed).
pub(super) fn read_marker(p: &Path) -> Option<Seen> {
    let mut text = String::new();
    super::layout::open_regular(p).ok()?.read_to_string(&mut text).ok()?;
    let who: serde_json::Value = text.lines().next().and_then(|l| serde_json::from_str(l).ok()).unwrap_or_default();
    let get = |k: &str| who.get(k).and_then(|v| v.as_str()).unwrap_or("").to_string();
    let pid = who.get("pid").and_then(|v| v.as_u64()).unwrap_or(0) as u32;
    Some(Seen { host: get("host"), pid, process: get("process"), writer: get("writer"), text })
}

/// Whether the writer of `seen` is a process of this host that is gone
/// (told from `/proc`, where there is one).
pub(super) fn gone_here(seen: &Seen) -> bool {
    seen.host == host()
        && seen.pid != 0
        && Path::new("/proc/self").exists()
        && !Path::new(&format!("/proc/{}", seen.pid)).exists()
}

/// The markers of other processes in the folder.
fn others(store: &Store) -> Result<Vec<PathBuf>, StoreError> {
    let listing = store.listing()?;
    let mine = process_tag();
    let mut out = Vec::new();
    for p in listing.of(Role::Writer) {
        if read_marker(p).is_some_and(|s| s.process != mine) {
            out.push(p.to_path_buf());
        }
    }
    Ok(out)
}

/// Waits until no other process writes into the folder (see the module
/// documentation): refuses if one does; removes the markers of writers
/// found gone.
pub fn wait_for_writers(store: &Store) -> Result<(), StoreError> {
    let beat = heartbeat();
    let mut watched: Vec<(PathBuf, Seen, Instant)> = Vec::new();
    loop {
        let now = Instant::now();
        let mut next = Vec::new();
        for p in others(store)? {
            let Some(seen) = read_marker(&p) else { continue };
            let before = watched.iter().find(|(q, _, _)| *q == p);
            match before {
                Some((_, old, _)) if old.text != seen.text => {
                    return Err(StoreError::StillWriting {
                        dir: store.dir.display().to_string(),
                        writer: describe(&seen),
                        marker: p.display().to_string(),
                    });
                }
                Some((_, _, since)) => next.push((p, seen, *since)),
                None => next.push((p, seen, now)),
            }
        }
        // Gone: a process of this host that no longer runs, or silent for long enough.
        let (gone, waiting): (Vec<_>, Vec<_>) =
            next.into_iter().partition(|(_, seen, since)| gone_here(seen) || since.elapsed() >= beat * SILENT_BEATS);
        for (p, _, _) in gone {
            let _ = std::fs::remove_file(&p);
        }
        if waiting.is_empty() {
            return Ok(());
        }
        watched = waiting;
        std::thread::sleep((beat / 4).max(Duration::from_millis(5)));
    }
}

fn describe(seen: &Seen) -> String {
    let shard = seen
        .writer
        .strip_prefix('s')
        .and_then(|w| w.split_once('-'))
        .and_then(|(s, _)| s.split_once("of"))
        .map(|(i, n)| format!("shard {i}/{n}"));
    format!("{} (host {}, process {})", shard.unwrap_or_else(|| "a gaitsweep run".into()), seen.host, seen.pid)
}
