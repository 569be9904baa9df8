//! The readers of a sweep folder fuzzed with a fixed budget and a fixed
//! seed (proptest): journals, the manifest, parts and trace parts. Inputs
//! are random bytes and the valid files of a finished folder with random
//! edits (bytes flipped, set, inserted, deleted, the file cut or a stretch
//! repeated). Every input must give a clean error (one that names the file),
//! never a panic or a hang, and never a silent acceptance: what a reader
//! accepts is exactly what was written (every row read is a row of the
//! folder, bit for bit; a merge's tables are the folder's own), or the file
//! was set aside as torn, with its jobs counted as not done.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::*;
use gaitsweep::biped::BipedModel;
use gaitsweep::config::Config;
use gaitsweep::sweep::store::{Manifest, Store, StoredRow};
use gaitsweep::sweep::{Cell, ColumnKind, ColumnSpec, Model, ModelError};
use proptest::prelude::*;
use proptest::test_runner::{Config as Budget, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// Cases per reader read directly, and per file read through a merge
/// (each merge syncs the tables it writes: the slower cases).
const CASES: u32 = 500;
const MERGE_CASES: u32 = 250;
/// Cases of the summary read by a report (each draws its figures).
const REPORT_CASES: u32 = 60;
/// Longest random input, in bytes.
const MAX_LEN: usize = 2000;

const SEED: [u8; 32] = *b"gaitsweep hostile folder fuzz v1";

fn runner(cases: u32) -> TestRunner {
    let budget = Budget { cases, failure_persistence: None, max_shrink_iters: 100, ..Budget::default() };
    TestRunner::new_with_rng(budget, TestRng::from_seed(RngAlgorithm::ChaCha, &SEED))
}

/// Four jobs of 30 strides, the replicate-0 ones traced.
const SPEC: &str = r#"
name = "z"
seed = 7
replicates = 2
[set]
"protocol.strides" = 30
[grid]
"learner.learning_rate" = [1e-4, 3e-4]
[output]
traces = "subset"
trace_replicates = [0]
trace_every = 3
"#;

/// An edit of a file's bytes.
#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Set(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Cut(usize),
    Repeat(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1u8..=255).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..8)).prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Delete(i, n)),
        any::<usize>().prop_map(Edit::Cut),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Repeat(i, n)),
    ]
}

fn apply(bytes: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for e in edits {
        let at = |i: usize, b: &Vec<u8>| if b.is_empty() { 0 } else { i % b.len() };
        match e {
            Edit::Flip(i, x) if !b.is_empty() => {
                let k = at(*i, &b);
                b[k] ^= x;
            }
            Edit::Set(i, x) if !b.is_empty() => {
                let k = at(*i, &b);
                b[k] = *x;
            }
            Edit::Insert(i, x) => {
                let k = if b.is_empty() { 0 } else { i % (b.len() + 1) };
                b.splice(k..k, x.iter().copied());
            }
            Edit::Delete(i, n) if !b.is_empty() => {
                let k = at(*i, &b);
                let end = (k + n).min(b.len());
                b.drain(k..end);
            }
            Edit::Cut(i) => {
                let k = if b.is_empty() { 0 } else { i % (b.len() + 1) };
                b.truncate(k);
            }
            Edit::Repeat(i, n) if !b.is_empty() => {
                let k = at(*i, &b);
                let end = (k + n).min(b.len());
                let piece = b[k..end].to_vec();
                b.splice(end..end, piece);
            }
            _ => {}
        }
    }
    b
}

/// Random bytes, or `valid` with one to six edits.
fn inputs(valid: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        1 => proptest::collection::vec(any::<u8>(), 0..MAX_LEN),
        4 => proptest::collection::vec(edit(), 1..6).prop_map(move |edits| apply(&valid, &edits)),
    ]
}

/// `journal` (valid lines) with one line's body edited and its check made
/// again to fit: a line the check does not catch, that the parser must.
fn rechecked(journal: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    (any::<usize>(), proptest::collection::vec(edit(), 1..4)).prop_map(move |(k, edits)| {
        let text = String::from_utf8(journal.clone()).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let k = k % lines.len();
        let (body, _) = lines[k].rsplit_once(",\"check\":").unwrap();
        let edited = apply(format!("{body}}}").as_bytes(), &edits);
        let edited = String::from_utf8_lossy(&edited).into_owned();
        let open = edited.strip_suffix('}').unwrap_or(&edited);
        lines[k] = format!("{open},\"check\":\"{}\"}}", gaitsweep::sweep::plan::hex16(&edited));
        (lines.join("\n") + "\n").into_bytes()
    })
}

/// A finished folder of `SPEC` in `d/name`, with a journal holding copies
/// of two of its jobs (as a run killed before compacting leaves them).
fn finished(d: &Path, name: &str) -> PathBuf {
    ok(&gaitsweep_in(d, &["run", "z.toml", "--out", name]));
    let store = Store::new(d.join(name));
    let m = store.read_manifest().unwrap().unwrap();
    let mut w = gaitsweep::sweep::store::PartWriter::new(&store, "killed".into(), m.schema.clone());
    for r in store.read_rows(&m.schema).unwrap().into_iter().take(2) {
        w.push(r).unwrap();
    }
    drop(w);
    d.join(name)
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().filter_map(Result::ok) {
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// The first file of `dir/sub` whose name starts with `prefix`.
fn first(dir: &Path, sub: &str, prefix: &str) -> PathBuf {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir.join(sub))
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .collect();
    names.sort();
    names.remove(0)
}

/// A stored row as the folder stores it (a float column's null is NaN, a
/// string column's ""), floats as bits, for comparing.
fn key(r: &StoredRow, schema: &[ColumnSpec]) -> String {
    let cells: Vec<String> = r
        .row
        .iter()
        .zip(schema)
        .map(|(c, s)| match (c, s.kind) {
            (Cell::F64(x), _) if !x.is_nan() => format!("{:x}", x.to_bits()),
            (Cell::I64(i), _) => i.to_string(),
            (Cell::Bool(b), _) => b.to_string(),
            (Cell::Str(t), _) => format!("{t:?}"),
            (_, ColumnKind::Str) => "\"\"".into(),
            _ => "null".into(),
        })
        .collect();
    format!("{} {} {:x} {}", r.id, cells.join(","), r.wall_seconds.to_bits(), r.work)
}

/// The rows of a table, each as the text of its values (floats as bits).
fn table_rows(p: &Path) -> std::collections::BTreeSet<String> {
    use gaitsweep::export::{Column, read_parquet};
    let (t, _) = read_parquet(p).unwrap();
    (0..t.rows())
        .map(|i| {
            let cells: Vec<String> = t
                .columns
                .iter()
                .map(|(name, c)| {
                    let v = match c {
                        Column::F64(v) => format!("{:x}", v[i].to_bits()),
                        Column::I64(v) => v[i].to_string(),
                        Column::U32(v) => v[i].to_string(),
                        Column::Bool(v) => v[i].to_string(),
                        Column::Str(v) => v[i].clone(),
                        Column::OptI64(v) => format!("{:?}", v[i]),
                        Column::OptU32(v) => format!("{:?}", v[i]),
                        Column::OptBool(v) => format!("{:?}", v[i]),
                    };
                    format!("{name}={v}")
                })
                .collect();
            cells.join(" ")
        })
        .collect()
}

fn model_for(m: &Manifest) -> Result<Box<dyn Model>, ModelError> {
    let base = Config::overlay_str(&Config::default(), &m.base_config, "base_config")?;
    Ok(Box::new(BipedModel::new(base)?))
}

/// A clean error names a file of the folder (or the folder) and is one line.
fn clean(e: &dyn std::fmt::Display, dir: &Path) -> Result<(), TestCaseError> {
    let text = e.to_string();
    prop_assert!(text.contains(&dir.display().to_string()), "the error names no file of the folder: {text}");
    prop_assert!(!text.contains('\n'), "not one line: {text}");
    Ok(())
}

/// The folder of one case: a copy of `f` whose file `rel` holds `bytes`.
struct Case {
    dir: PathBuf,
}

impl Case {
    fn new(d: &Path, f: &Path, rel: &Path, bytes: &[u8]) -> Case {
        let dir = d.join("case");
        let _ = std::fs::remove_dir_all(&dir);
        copy_dir(f, &dir);
        std::fs::write(dir.join(rel), bytes).unwrap();
        Case { dir }
    }
}

/// Fuzzes the readers of the rows (a journal or a part at `rel` of `f`):
/// what is read is rows of the folder, bit for bit, or the part was torn.
fn fuzz_rows(d: &Path, f: &Path, rel: &Path, originals: &BTreeMap<String, ()>) {
    let valid = std::fs::read(f.join(rel)).unwrap();
    let strategy = if rel.extension().is_some_and(|e| e == "jsonl") {
        prop_oneof![
            1 => inputs(valid.clone()).prop_map(|b| (b, false)),
            1 => rechecked(valid).prop_map(|b| (b, true)),
        ]
        .boxed()
    } else {
        inputs(valid).prop_map(|b| (b, false)).boxed()
    };
    runner(CASES)
        .run(&strategy, |(bytes, rechecked)| {
            let case = Case::new(d, f, rel, &bytes);
            let store = Store::new(&case.dir);
            let m = store.read_manifest().unwrap().unwrap();
            // What a run or a merge reads first: every file's platform and identity.
            if let Err(e) = gaitsweep::sweep::parts::survey(&store.listing().unwrap(), &m.identity) {
                clean(&e, &case.dir)?;
            }
            match store.read_stored(&m.schema) {
                Ok(stored) => {
                    for r in &stored.rows {
                        if rechecked {
                            // A line edited and checked again is one the check
                            // cannot tell from a written one when the edit leaves
                            // valid values (a wall time of 9.12e-5 for 9.126e-5):
                            // what must hold is that it is a row of this sweep's
                            // jobs, never a job the folder does not have.
                            let id = format!("{} ", r.id);
                            prop_assert!(
                                originals.keys().any(|k| k.starts_with(&id)),
                                "a row of a job that was never run: {r:?}"
                            );
                        } else {
                            prop_assert!(
                                originals.contains_key(&key(r, &m.schema)),
                                "a row that was never written: {r:?}"
                            );
                        }
                    }
                    for p in &stored.torn {
                        prop_assert!(p.starts_with(&case.dir));
                    }
                }
                Err(e) => clean(&e, &case.dir)?,
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn the_readers_of_a_sweep_folder_accept_only_what_was_written_and_refuse_the_rest_cleanly() {
    let d = scratch("fuzz-folder");
    write(&d, "z.toml", SPEC);
    let f = finished(&d, "finished");
    let store = Store::new(&f);
    let m = store.read_manifest().unwrap().unwrap();
    let originals: BTreeMap<String, ()> =
        store.read_rows(&m.schema).unwrap().iter().map(|r| (key(r, &m.schema), ())).collect();
    let rel = |p: PathBuf| p.strip_prefix(&f).unwrap().to_path_buf();

    // Journals and parts: every row read was written.
    fuzz_rows(&d, &f, &rel(first(&f, "parts", "journal-")), &originals);
    fuzz_rows(&d, &f, &rel(first(&f, "parts", "rows-")), &originals);

    // The manifest and trace parts, through a merge: it refuses cleanly, or writes tables whose every row is
    // a row of the folder's own tables (a manifest edited to plan fewer or other jobs counts them missing).
    let summary = table_rows(&f.join("summary.parquet"));
    let traces = table_rows(&f.join("traces/traces.parquet"));
    for target in [PathBuf::from("manifest.json"), rel(first(&f, "parts/traces", ""))] {
        let valid = std::fs::read(f.join(&target)).unwrap();
        runner(MERGE_CASES)
            .run(&inputs(valid), |bytes| {
                let case = Case::new(&d, &f, &target, &bytes);
                match gaitsweep::sweep::run::merge_dir(&case.dir, &model_for) {
                    Ok((r, _)) => {
                        let torn = r.set_aside.iter().any(|(from, _)| from == &case.dir.join(&target));
                        prop_assert!(!torn || target != Path::new("manifest.json"));
                        let new = table_rows(&case.dir.join("summary.parquet"));
                        prop_assert!(new.is_subset(&summary), "{target:?}: rows that were never written");
                        let merged = case.dir.join("traces/traces.parquet");
                        if merged.exists() {
                            prop_assert!(table_rows(&merged).is_subset(&traces), "{target:?}: traces never written");
                        }
                    }
                    Err(e) => clean(&e, &case.dir)?,
                }
                Ok(())
            })
            .unwrap();
    }

    // The summary, through a report: it refuses cleanly or reports, never panics.
    let target = PathBuf::from("summary.parquet");
    let valid = std::fs::read(f.join(&target)).unwrap();
    runner(REPORT_CASES)
        .run(&inputs(valid), |bytes| {
            let case = Case::new(&d, &f, &target, &bytes);
            if let Err(e) = gaitsweep::report::report(&case.dir, &gaitsweep::report::ReportOptions::default()) {
                clean(&e, &case.dir)?;
            }
            Ok(())
        })
        .unwrap();
}
