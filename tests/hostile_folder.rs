//! Hostile sweep folders, by class: every file a sweep folder can hold,
//! each replaced in turn by a FIFO, a folder, an empty file, the same file
//! of another sweep, and a file whose check is valid but whose body is not,
//! and run, merged, reported on and read by `status`. Each case must end as its class says
//! (refused by name with the folder left byte for byte as it was, or the
//! results rebuilt to the same bytes, or a torn part set aside and its jobs
//! run again), and none may hang (each process is killed after a minute).
//!
//! Then the smaller promises of a sweep folder: a folder holding anything
//! gaitsweep does not write is refused and `--fresh` removes nothing of the
//! user's; a refusal leaves a new folder as it found it; a report folder
//! holds only what the last report wrote; a narrowed grid is said before it
//! drops jobs from the summary, and widening it again brings them back; the
//! traces file is named only when written.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// Eight jobs of 40 strides, every replicate-0 job traced.
const SPEC: &str = r#"
name = "f"
seed = 3
replicates = 2
[set]
"protocol.strides" = 40
[grid]
"learner.learning_rate" = [1e-4, 2e-4, 3e-4, 4e-4]
[output]
traces = "subset"
trace_replicates = [0]
trace_every = 5
"#;

/// Every file and folder under `dir` with its bytes (`None`: a folder or
/// anything not a regular file, which is never opened).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Option<Vec<u8>>>) {
        for e in std::fs::read_dir(dir).unwrap().filter_map(Result::ok) {
            let p = e.path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                out.insert(rel, None);
                walk(root, &p, out);
            } else if t.is_file() {
                out.insert(rel, Some(std::fs::read(&p).unwrap()));
            } else {
                out.insert(rel, None);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn changes(before: &BTreeMap<PathBuf, Option<Vec<u8>>>, after: &BTreeMap<PathBuf, Option<Vec<u8>>>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (p, b) in before {
        match after.get(p) {
            None => out.push(format!("removed {}", p.display())),
            Some(a) if a != b => out.push(format!("changed {}", p.display())),
            _ => {}
        }
    }
    out.extend(after.keys().filter(|p| !before.contains_key(*p)).map(|p| format!("created {}", p.display())));
    out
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

/// Runs gaitsweep with `args` in `dir`, killed (and the case failed) after a minute.
fn gaitsweep_timed(dir: &Path, args: &[&str]) -> Result<Output, String> {
    let mut child = KillOnDrop::spawn(
        Command::new(bin()).args(args).current_dir(dir).stdout(Stdio::piped()).stderr(Stdio::piped()),
    );
    let started = Instant::now();
    while child.child().try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(60) {
            return Err(format!("{args:?} hung (killed after a minute)"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(child.wait_with_output())
}

/// The first file in `dir/sub` whose name starts with `prefix`, relative to `dir`.
fn first(dir: &Path, sub: &str, prefix: &str) -> String {
    let mut names: Vec<String> = std::fs::read_dir(dir.join(sub))
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(prefix))
        .collect();
    names.sort();
    format!("{sub}/{}", names.first().unwrap_or_else(|| panic!("no {sub}/{prefix}*")))
}

/// A finished folder of `SPEC` (with the `--set`s `set`) in `d/name`,
/// with a journal (two jobs' copies, as a run killed before compacting
/// leaves them), its Slurm scripts and a report.
fn finished(d: &Path, name: &str, set: &[&str]) -> PathBuf {
    let with = |args: &[&str]| -> Vec<String> {
        args.iter()
            .map(|a| a.to_string())
            .chain(set.iter().flat_map(|v| ["--set".to_string(), v.to_string()]))
            .collect()
    };
    let run = with(&["run", "f.toml", "--out", name]);
    ok(&gaitsweep_in(d, &run.iter().map(String::as_str).collect::<Vec<_>>()));
    let slurm = with(&["slurm", "f.toml", "--out", name, "--shards", "2"]);
    ok(&gaitsweep_in(d, &slurm.iter().map(String::as_str).collect::<Vec<_>>()));
    ok(&gaitsweep_in(d, &["report", name]));
    let store = gaitsweep::sweep::store::Store::new(d.join(name));
    let m = store.read_manifest().unwrap().unwrap();
    let mut w = gaitsweep::sweep::store::PartWriter::new(&store, "killed".into(), m.schema.clone());
    for r in store.read_rows(&m.schema).unwrap().into_iter().take(2) {
        w.push(r).unwrap();
    }
    drop(w);
    d.join(name)
}

/// How a case must end.
#[derive(Clone, Copy, Debug)]
enum Want {
    /// Exit code and what the message says; the folder as it was, byte for byte.
    Refused(i32, &'static str),
    /// As `Refused`, after the file was set aside into `parts/quarantine/` (it was found torn; what refuses
    /// is another file, not named by the case).
    AsideRefused(i32, &'static str),
    /// Exit 0; the summary and traces are the finished folder's.
    Rebuilt,
    /// Exit 0, a warning that the file was set aside into `parts/quarantine/`, and the summary and traces
    /// are the finished folder's (its jobs ran again).
    SetAside,
}

/// What replaces a file.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Class {
    Fifo,
    Folder,
    Empty,
    OtherSweep,
    BrokenBody,
}

/// The file `rel` of `dir` replaced as `class` says (`other`: the same folder of another sweep).
fn replace(dir: &Path, other: &Path, rel: &str, class: Class) {
    let p = dir.join(rel);
    let body = std::fs::read(&p).unwrap();
    std::fs::remove_file(&p).unwrap();
    match class {
        Class::Fifo => assert!(Command::new("mkfifo").arg(&p).status().unwrap().success()),
        Class::Folder => std::fs::create_dir(&p).unwrap(),
        Class::Empty => std::fs::write(&p, "").unwrap(),
        Class::OtherSweep => {
            // The other sweep's file of that kind (its parts have other names: the first of their kind).
            let kind = rel.rsplit_once('/').map_or(rel, |(dir, name)| {
                if dir.starts_with("parts") { name.split('-').next().unwrap() } else { name }
            });
            let theirs = match rel.rsplit_once('/') {
                Some((sub, _)) if sub.starts_with("parts") && !rel.starts_with("parts/traces/") => {
                    first(other, sub, kind)
                }
                _ => rel.to_string(),
            };
            std::fs::copy(other.join(theirs), &p).unwrap();
        }
        Class::BrokenBody => {
            let b = broken(rel, &body, &p);
            std::fs::write(&p, b).unwrap();
        }
    }
}

/// A file whose check (or syntax) is valid and whose body is not.
fn broken(rel: &str, body: &[u8], p: &Path) -> Vec<u8> {
    if rel.ends_with(".jsonl") {
        // A checked line that is no record of a job.
        let covered = "{\"a\":1}";
        let check = gaitsweep::sweep::plan::hex16(covered);
        return format!("{{\"a\":1,\"check\":\"{check}\"}}\n").into_bytes();
    }
    if rel == "manifest.json" {
        // Valid JSON, a valid manifest even, whose column list was cut.
        let mut m: serde_json::Value = serde_json::from_slice(body).unwrap();
        m["schema"].as_array_mut().unwrap().truncate(5);
        return serde_json::to_vec_pretty(&m).unwrap();
    }
    // A Parquet file with the metadata (and so the check) it had, and one value of its data changed.
    use gaitsweep::export::{Column, read_parquet, write_parquet};
    std::fs::write(p, body).unwrap();
    let (mut t, meta) = read_parquet(p).unwrap();
    let changed = t.columns.iter_mut().find_map(|(_, c)| match c {
        Column::F64(v) => v.iter_mut().find(|x| !x.is_nan()).map(|x| *x += 1.0),
        _ => None,
    });
    assert!(changed.is_some(), "{rel}: no float to change");
    write_parquet(p, &t, &meta).unwrap();
    std::fs::read(p).unwrap()
}

struct Case {
    rel: String,
    class: Class,
    command: &'static str,
    want: Want,
}

/// Every case: the files of a sweep folder and the classes that apply to each (a lock file is empty
/// already and is never read, so it has no other sweep's or broken body; the Slurm scripts and the report's
/// files are written, never read, by these commands).
fn cases(f: &Path) -> Vec<Case> {
    let rows = first(f, "parts", "rows-");
    let journal = first(f, "parts", "journal-");
    let trace = first(f, "parts/traces", "");
    use Class::*;
    use Want::*;
    const FIFO: &str = "a FIFO (named pipe), where a sweep folder holds only regular files and folders";
    const FOLDER: &str = "a folder where gaitsweep keeps a file";
    let mut out = Vec::new();
    let mut add = |rel: &str, class: Class, command: &'static str, want: Want| {
        out.push(Case { rel: rel.to_string(), class, command, want });
    };
    let every = [
        "manifest.json".to_string(),
        "summary.parquet".into(),
        "timings.parquet".into(),
        "traces/traces.parquet".into(),
        rows.clone(),
        journal.clone(),
        trace.clone(),
        ".lock".into(),
        ".lock-claim".into(),
        "f.sbatch".into(),
        "report/aggregate.csv".into(),
    ];
    for rel in &every {
        for command in ["run", "merge", "report", "status"] {
            add(rel, Fifo, command, Refused(2, FIFO));
            add(rel, Folder, command, Refused(2, FOLDER));
        }
    }
    // Empty.
    add("manifest.json", Empty, "run", Refused(2, "manifest.json: not a gaitsweep manifest (EOF while parsing"));
    add("manifest.json", Empty, "merge", Refused(2, "manifest.json: not a gaitsweep manifest (EOF while parsing"));
    for rel in ["summary.parquet", "timings.parquet", "traces/traces.parquet", journal.as_str(), ".lock", "f.sbatch"] {
        add(rel, Empty, "run", Rebuilt);
        add(rel, Empty, "merge", Rebuilt);
    }
    add(&rows, Empty, "run", SetAside);
    add(&rows, Empty, "merge", AsideRefused(1, "summary.parquet holds 6 of this sweep's jobs that parts/ does not"));
    add(&trace, Empty, "run", SetAside);
    add(
        &trace,
        Empty,
        "merge",
        AsideRefused(1, "traces/traces.parquet holds 1 of this sweep's jobs that parts/ does not"),
    );
    add("summary.parquet", Empty, "report", Refused(2, "summary.parquet: cannot read"));
    // Of another sweep (the same spec with another seed).
    add("manifest.json", OtherSweep, "run", Refused(2, "holds results of a different sweep"));
    add("manifest.json", OtherSweep, "merge", Refused(2, "results of another sweep"));
    for rel in
        ["summary.parquet", "timings.parquet", "traces/traces.parquet", rows.as_str(), journal.as_str(), trace.as_str()]
    {
        add(rel, OtherSweep, "run", Refused(2, "results of another sweep"));
        add(rel, OtherSweep, "merge", Refused(2, "results of another sweep"));
    }
    add("summary.parquet", OtherSweep, "report", Refused(2, "summary.parquet: results of another sweep"));
    for rel in ["summary.parquet", rows.as_str(), journal.as_str()] {
        add(rel, OtherSweep, "status", Refused(2, "results of another sweep"));
    }
    // A valid check (or syntax), a broken body.
    add(
        "manifest.json",
        BrokenBody,
        "merge",
        Refused(2, "manifest.json: its columns are not those its stored spec gives (5 stored"),
    );
    add("manifest.json", BrokenBody, "run", Rebuilt);
    add(&journal, BrokenBody, "run", Refused(2, "line 1 does not fit this sweep's columns"));
    add(&journal, BrokenBody, "merge", Refused(2, "line 1 does not fit this sweep's columns"));
    add(&rows, BrokenBody, "run", Refused(2, "its content does not match its check"));
    add(&rows, BrokenBody, "merge", Refused(2, "its content does not match its check"));
    add(&trace, BrokenBody, "run", Refused(2, "its content does not match its check"));
    add(&trace, BrokenBody, "merge", Refused(2, "its content does not match its check"));
    add("summary.parquet", BrokenBody, "merge", Rebuilt);
    out
}

/// Runs one case in a copy of `f`; what is wrong with its outcome, if anything.
fn check(d: &Path, f: &Path, other: &Path, c: &Case, k: usize) -> Option<String> {
    let dir = d.join(format!("case{k}"));
    copy_dir(f, &dir);
    replace(&dir, other, &c.rel, c.class);
    let before = tree(&dir);
    let args: Vec<&str> = match c.command {
        "run" => vec!["run", "f.toml", "--out", dir.to_str().unwrap()],
        command => vec![command, dir.to_str().unwrap()],
    };
    let name = format!("{:?} {} / {}", c.class, c.rel, c.command);
    let o = match gaitsweep_timed(d, &args) {
        Ok(o) => o,
        Err(e) => return Some(format!("{name}: {e}")),
    };
    let err = stderr(&o);
    let mut wrong = Vec::new();
    let aside = dir.join("parts/quarantine").join(c.rel.rsplit('/').next().unwrap());
    match c.want {
        Want::Refused(code, says) | Want::AsideRefused(code, says) => {
            if o.status.code() != Some(code) {
                wrong.push(format!("exit {:?}, not {code}", o.status.code()));
            }
            if !err.contains(says) {
                wrong.push(format!("does not say {says:?}"));
            }
            let mut after = tree(&dir);
            if matches!(c.want, Want::AsideRefused(..)) {
                // Set aside, and nothing else changed.
                let moved = after.remove(aside.strip_prefix(&dir).unwrap()).flatten();
                after.remove(Path::new("parts/quarantine"));
                if moved.as_deref() != before.get(Path::new(&c.rel)).cloned().flatten().as_deref() {
                    wrong.push(format!("not set aside as {}", aside.display()));
                }
                after.insert(PathBuf::from(&c.rel), moved);
            } else if !err.contains(&dir.join(&c.rel).display().to_string()) && c.rel != "manifest.json" {
                wrong.push("does not name the file".into());
            }
            wrong.extend(changes(&before, &after));
        }
        Want::Rebuilt | Want::SetAside => {
            if !o.status.success() {
                wrong.push(format!("exit {:?}", o.status.code()));
            }
            for out in ["summary.parquet", "traces/traces.parquet"] {
                if std::fs::read(dir.join(out)).ok() != std::fs::read(f.join(out)).ok() {
                    wrong.push(format!("{out} is not the finished folder's"));
                }
            }
            if matches!(c.want, Want::SetAside) && (!aside.is_file() || !err.contains("was empty or torn")) {
                wrong.push(format!("not set aside as {}", aside.display()));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    (!wrong.is_empty()).then(|| format!("{name}: {}\n    stderr: {err}", wrong.join("; ")))
}

#[test]
fn every_file_of_a_sweep_folder_replaced_by_each_hostile_class_ends_as_its_class_says() {
    let d = scratch("folder-classes");
    write(&d, "f.toml", SPEC);
    let f = finished(&d, "finished", &[]);
    let other = finished(&d, "other", &["seed=4"]);
    let cases = cases(&f);
    assert!(cases.len() >= 100, "{} cases", cases.len());
    // Two at a time: the machine has two cores.
    let (a, b) = cases.split_at(cases.len() / 2);
    let failures: Vec<String> = std::thread::scope(|s| {
        let left =
            s.spawn(|| a.iter().enumerate().filter_map(|(k, c)| check(&d, &f, &other, c, k)).collect::<Vec<_>>());
        let right: Vec<String> =
            b.iter().enumerate().filter_map(|(k, c)| check(&d, &f, &other, c, k + a.len())).collect();
        let mut all = left.join().unwrap();
        all.extend(right);
        all
    });
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// `gaitsweep run` of `spec` into `out`, in `d`.
fn run(d: &Path, spec: &str, out: &str, extra: &[&str]) -> Output {
    let mut args = vec!["run", spec, "--out", out];
    args.extend(extra);
    gaitsweep_in(d, &args)
}

#[test]
fn fresh_and_every_other_removal_delete_nothing_gaitsweep_did_not_write() {
    let d = scratch("folder-fresh");
    write(&d, "f.toml", SPEC);
    ok(&run(&d, "f.toml", "out", &[]));
    for mine in ["parts/notes.txt", "traces/mine.parquet", "parts/traces/notes.txt", "report.pdf"] {
        std::fs::create_dir_all(d.join("out").join(mine).parent().unwrap()).unwrap();
        write(&d.join("out"), mine, "mine");
        let before = tree(&d.join("out"));
        let o = run(&d, "f.toml", "out", &["--fresh"]);
        assert_eq!(o.status.code(), Some(2), "{mine}: {}", stderr(&o));
        let said = format!("out/{mine}: not a file gaitsweep writes");
        assert!(stderr(&o).contains(&said), "{mine}: {}", stderr(&o));
        assert_eq!(changes(&before, &tree(&d.join("out"))), Vec::<String>::new(), "{mine}");
        std::fs::remove_file(d.join("out").join(mine)).unwrap();
    }
    // A folder whose only entry is parts/ (holding a user's file) is no sweep folder to start over in.
    std::fs::create_dir_all(d.join("lone/parts")).unwrap();
    write(&d, "lone/parts/notes.txt", "mine");
    let o = run(&d, "f.toml", "lone", &["--fresh"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("lone/parts/notes.txt is not a file gaitsweep writes"), "{}", stderr(&o));
    assert!(d.join("lone/parts/notes.txt").exists());
    // --fresh with only gaitsweep's files: they go (but the Slurm scripts and the locks stay).
    ok(&gaitsweep_in(&d, &["slurm", "f.toml", "--out", "out", "--shards", "2"]));
    ok(&run(&d, "f.toml", "out", &["--fresh", "--max-jobs", "1"]));
    let left: Vec<String> = tree(&d.join("out")).keys().map(|p| p.display().to_string()).collect();
    assert!(left.contains(&"f.sbatch".to_string()) && !left.contains(&"summary.parquet".to_string()), "{left:?}");
}

#[test]
fn a_refusal_leaves_a_new_folder_as_it_found_it() {
    let d = scratch("folder-refusal");
    write(&d, "f.toml", SPEC);
    for (what, setup, says) in [
        ("a file named parts", "a/parts", "a/parts: a file where gaitsweep keeps a folder"),
        ("a user's parts/data.parquet", "b/parts/data.parquet", "b/parts/data.parquet is not a file gaitsweep writes"),
        ("a user's parts/rows-x.parquet", "c/parts/rows-x.parquet", "c/parts/rows-x.parquet: unreadable part"),
    ] {
        std::fs::create_dir_all(d.join(setup).parent().unwrap()).unwrap();
        write(&d, setup, "not parquet");
        let out = setup.split('/').next().unwrap();
        let before = tree(&d.join(out));
        let o = run(&d, "f.toml", out, &[]);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{what}: {}", stderr(&o));
        assert_eq!(
            changes(&before, &tree(&d.join(out))),
            Vec::<String>::new(),
            "{what}: no manifest, .lock or .lock-claim"
        );
        let o = gaitsweep_in(&d, &["slurm", "f.toml", "--out", out, "--shards", "2"]);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
        assert_eq!(changes(&before, &tree(&d.join(out))), Vec::<String>::new(), "{what}: slurm");
    }
}

#[test]
fn a_report_folder_holds_only_what_the_last_report_wrote() {
    let d = scratch("folder-report");
    write(&d, "f.toml", SPEC);
    ok(&run(&d, "f.toml", "out", &[]));
    ok(&gaitsweep_in(&d, &["report", "out"]));
    let first: Vec<PathBuf> = tree(&d.join("out/report")).into_keys().collect();
    assert!(
        first.contains(&PathBuf::from("aggregate.csv")) && first.contains(&PathBuf::from("report.md")),
        "{first:?}"
    );
    // Names an earlier report wrote that this one does not (this sweep has no noise axis: no breakdown).
    write(&d, "out/report/breakdown.csv", "stale");
    std::fs::create_dir_all(d.join("out/report/figures")).unwrap();
    write(&d, "out/report/figures/breakdown_sla_0.svg", "stale");
    ok(&gaitsweep_in(&d, &["report", "out"]));
    assert_eq!(tree(&d.join("out/report")).into_keys().collect::<Vec<_>>(), first);
    // A file of the user's in report/: refused by name, and left.
    write(&d, "out/report/notes.txt", "mine");
    let before = tree(&d.join("out"));
    let o = gaitsweep_in(&d, &["report", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("out/report/notes.txt: not a file gaitsweep writes"), "{}", stderr(&o));
    assert_eq!(changes(&before, &tree(&d.join("out"))), Vec::<String>::new());
}

#[test]
fn a_narrowed_grid_is_said_before_it_drops_jobs_and_widening_it_brings_them_back() {
    let d = scratch("folder-narrow");
    write(&d, "f.toml", SPEC);
    write(&d, "narrow.toml", &SPEC.replace("[1e-4, 2e-4, 3e-4, 4e-4]", "[1e-4, 3e-4]"));
    ok(&run(&d, "f.toml", "whole", &[]));
    ok(&run(&d, "f.toml", "out", &[]));
    let o = run(&d, "narrow.toml", "out", &[]);
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("warning: 4 finished jobs in this folder are not in the sweep's plan any more (its grid was narrowed): they leave summary.parquet, and their parts stay in parts/"),
        "{err}"
    );
    // Said before the jobs run (and the summary is written).
    assert!(err.find("warning: 4 finished").unwrap() < err.find("resuming:").unwrap(), "{err}");
    assert!(stdout(&o).contains("(4 rows)"), "{}", stdout(&o));
    let o = gaitsweep_in(&d, &["merge", "out"]);
    ok(&o);
    assert!(stderr(&o).contains("4 finished jobs in parts/ are not in the sweep's plan"), "{}", stderr(&o));
    // Widened again: the old jobs come back, none runs again, and the tables are a single run's.
    let o = run(&d, "f.toml", "out", &[]);
    ok(&o);
    assert!(stdout(&o).contains("ran 0 ("), "{}", stdout(&o));
    for f in ["summary.parquet", "traces/traces.parquet"] {
        assert!(bytes(&d.join("out").join(f)) == bytes(&d.join("whole").join(f)), "{f}");
    }
}

#[test]
fn the_traces_file_is_named_only_when_it_is_written() {
    let d = scratch("folder-traces");
    // Every job falls at stride 1: traced, but no trace has a row.
    let spec = "name = \"fall\"\n[set]\n\"protocol.strides\" = 50\n[grid]\n\"learner.initial_set_points.0\" = [-0.1, -0.2]\n\
                [output]\ntraces = \"all\"\n";
    write(&d, "fall.toml", spec);
    let o = run(&d, "fall.toml", "out", &[]);
    ok(&o);
    assert!(stdout(&o).contains("0 ok, 2 fell"), "{}", stdout(&o));
    assert!(stdout(&o).contains("summary.parquet (2 rows)\n"), "{}", stdout(&o));
    assert!(!stdout(&o).contains("traces.parquet"), "{}", stdout(&o));
    assert!(!d.join("out/traces/traces.parquet").exists());
    let o = gaitsweep_in(&d, &["merge", "out"]);
    ok(&o);
    assert!(stdout(&o).contains("(2 rows, 0 traces)"), "{}", stdout(&o));
}

#[test]
fn the_disk_estimate_counts_the_parts_beside_the_merged_tables() {
    let d = scratch("folder-estimate");
    write(&d, "small.toml", SMALL_SPEC);
    let sets = ["--set", "replicates=10", "--set", "protocol.strides=2000"];
    let o = gaitsweep_in(&d, &[&["plan", "small.toml", "--json"][..], &sets].concat());
    ok(&o);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let (total, parts) = (v["estimated_bytes"].as_f64().unwrap(), v["estimated_parts_bytes"].as_f64().unwrap());
    ok(&gaitsweep_in(&d, &[&["run", "small.toml", "--out", "out"][..], &sets].concat()));
    let size =
        |dir: &Path| -> f64 { files_under(dir).iter().map(|p| std::fs::metadata(p).unwrap().len() as f64).sum() };
    let (held, in_parts) = (size(&d.join("out")), size(&d.join("out/parts")));
    assert!((0.8..1.25).contains(&(total / held)), "estimated {total} bytes, the folder holds {held}");
    assert!((0.8..1.25).contains(&(parts / in_parts)), "estimated {parts} bytes of parts, parts/ holds {in_parts}");
}
