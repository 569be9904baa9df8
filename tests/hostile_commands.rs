//! The commands against what the "writes nothing" table cannot set up: the
//! thread count of the environment, output into closed pipes and a full
//! disk, and `gaitsweep locate` run for real through the binary (its probes
//! are the grid's jobs at their levels, and a merge of its folder keeps
//! them).

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use common::*;
use gaitsweep::export::{Column, Table, read_parquet};

/// A short split: 30 s tied, 200 s split (10 s ramps).
const SHORT: &str = "name = \"short\"\n[[phases]]\nlabel = \"baseline\"\nduration = 30.0\nbelt1 = -0.375\n\
                     belt2 = -0.375\n[[phases]]\nlabel = \"split\"\nduration = 200.0\nbelt1 = -0.5\nbelt2 = -0.25\n";

/// A search of the level of unresolved motor noise (in multiples of the
/// exploration noise) where learning halves, in one cell.
const SEARCH: &str = r#"
name = "ls"
seed = 11
[base]
protocol = "short.toml"
[grid]
"learner.learning_rate" = [5e-4]
[locate]
axis = "noise.motor_unresolved"
multiples_of = "learner.exploration_std"
range = [0.5, 16.0]
replicates = 2
per_round = 2
max_jobs = 24
"#;

/// A measured course of three strides.
const DATA: &str = "stride,step_length_asymmetry\n1,0.1\n2,0.2\n3,0.1\n";

fn command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(bin());
    c.args(args).current_dir(dir);
    c
}

fn run(mut c: Command) -> Output {
    c.output().expect("the binary runs")
}

fn listing(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    files_under(dir).into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
}

#[test]
fn the_environments_thread_count_is_bounded_for_every_command() {
    let d = scratch("rayon-env");
    std::fs::write(d.join("d.csv"), DATA).unwrap();
    let fit = ["fit", "d.csv", "--set", "protocol.strides=20", "--free", "learner.learning_rate=1e-5..1e-3"];
    let fit_args = [&fit[..], &["--replicates", "2", "--start-points", "3", "--max-iters", "3", "--json"]].concat();
    let before = listing(&d);
    for (args, value) in
        [(&fit_args[..], "100000"), (&["simulate", "--strides", "5"], "100000"), (&fit_args[..], "many")]
    {
        let o = run({
            let mut c = command(&d, args);
            c.env("RAYON_NUM_THREADS", value);
            c
        });
        assert_eq!(o.status.code(), Some(2), "{args:?} {value}: {}", stderr(&o));
        let want = if value == "many" {
            "error: RAYON_NUM_THREADS=\"many\": must be a whole number of threads (0 or unset: one per core)\n"
                .to_string()
        } else {
            format!("error: RAYON_NUM_THREADS=100000: at most {} (64 per core", (64 * cores()).min(4096))
        };
        assert!(stderr(&o).starts_with(&want), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(listing(&d), before, "a refusal writes nothing");
    // Within the bound the variable is the pool's size, and the fit's answer does not depend on it.
    let answers: Vec<String> = ["1", "3", "7", "0"]
        .iter()
        .map(|n| {
            let mut c = command(&d, &fit_args);
            c.env("RAYON_NUM_THREADS", n);
            let o = run(c);
            ok(&o);
            stdout(&o)
        })
        .collect();
    assert!(answers.iter().all(|a| *a == answers[0]), "{answers:#?}");
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A closed pipe on stdout, on stderr or on both ends gaitsweep with 141
/// and no panic, whichever stream it writes first; a full disk behind
/// stdout is a failure (exit 1) that says so, not a success. A run that
/// could not print has journaled its jobs: the same command finishes the
/// sweep without running them again.
#[test]
fn closed_pipes_end_quietly_and_a_full_stdout_is_a_failure() {
    let d = scratch("pipes");
    std::fs::write(
        d.join("s.toml"),
        "name = \"s\"\n[set]\n\"protocol.strides\" = 20\n[grid]\n\"learner.learning_rate\" = [1e-4, 2e-4]\n",
    )
    .unwrap();
    let closed = || {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        writer
    };
    for (stdout_closed, stderr_closed) in [(true, false), (false, true), (true, true)] {
        let mut c = command(&d, &["run", "s.toml", "--out", "out"]);
        c.stdout(if stdout_closed { Stdio::from(closed()) } else { Stdio::piped() });
        c.stderr(if stderr_closed { Stdio::from(closed()) } else { Stdio::piped() });
        let o = run(c);
        assert_eq!(
            o.status.code(),
            Some(141),
            "stdout closed {stdout_closed}, stderr closed {stderr_closed}: {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    let o = run(command(&d, &["run", "s.toml", "--out", "out"]));
    ok(&o);
    assert!(stdout(&o).contains("2 already done; ran 0"), "{}", stdout(&o));
    if Path::new("/dev/full").exists() {
        let mut c = command(&d, &["plan", "s.toml"]);
        c.stdout(std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap());
        let o = run(c);
        assert_eq!(o.status.code(), Some(1));
        assert!(
            stderr(&o).starts_with("error: cannot write to standard output: No space left on device"),
            "{}",
            stderr(&o)
        );
    }
}

fn column<'t>(t: &'t Table, name: &str) -> &'t Column {
    t.get(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// The rows `at` of a column, in that order.
fn pick(c: &Column, at: &[usize]) -> Column {
    fn of<T: Clone>(v: &[T], at: &[usize]) -> Vec<T> {
        at.iter().map(|i| v[*i].clone()).collect()
    }
    match c {
        Column::F64(v) => Column::F64(of(v, at)),
        Column::I64(v) => Column::I64(of(v, at)),
        Column::U32(v) => Column::U32(of(v, at)),
        Column::Bool(v) => Column::Bool(of(v, at)),
        Column::Str(v) => Column::Str(of(v, at)),
        Column::OptI64(v) => Column::OptI64(of(v, at)),
        Column::OptU32(v) => Column::OptU32(of(v, at)),
        Column::OptBool(v) => Column::OptBool(of(v, at)),
    }
}

fn texts(t: &Table, name: &str) -> Vec<String> {
    match column(t, name) {
        Column::Str(v) => v.clone(),
        c => panic!("{name}: {c:?}"),
    }
}

fn numbers(t: &Table, name: &str) -> Vec<f64> {
    t.numbers(name).unwrap_or_else(|| panic!("{name}: not numeric"))
}

/// `gaitsweep locate` through the binary on the real model: it answers per
/// cell, writes both tables, its probes are the jobs a grid at their levels
/// runs (same ids, seeds and results), and `gaitsweep merge` of its folder
/// keeps every probe and rewrites the same bytes.
#[test]
fn locate_runs_through_the_binary_and_its_folder_merges_to_the_same_tables() {
    let d = scratch("locate-cli");
    std::fs::write(d.join("short.toml"), SHORT).unwrap();
    std::fs::write(d.join("ls.toml"), SEARCH).unwrap();
    let o = run(command(&d, &["locate", "ls.toml", "--out", "out", "--threads", "2"]));
    ok(&o);
    let out = d.join("out");
    let text = stdout(&o);
    assert!(text.starts_with("learner.learning_rate=0.0005: "), "{text}");
    assert!(text.contains(" probes, ") && text.contains("wrote thresholds.parquet and summary.parquet"), "{text}");
    assert!(stderr(&o).contains("round 1: 6 probe jobs; "), "{}", stderr(&o));
    let (summary, _) = read_parquet(&out.join("summary.parquet")).unwrap();
    let (thresholds, _) = read_parquet(&out.join("thresholds.parquet")).unwrap();
    assert_eq!(thresholds.rows(), 1);
    let jobs = numbers(&thresholds, "jobs")[0] as usize;
    assert!((6..=24).contains(&jobs), "{jobs}");
    assert_eq!(summary.rows(), jobs);

    // Each probed level as a grid with as many replicates as the search
    // used (later probes take fresh replicates): every probe is its job.
    let replicates = numbers(&summary, "replicate").iter().fold(0.0f64, |a, b| a.max(*b)) as usize + 1;
    let levels = numbers(&summary, "noise.motor_unresolved/learner.exploration_std");
    let mut distinct = levels.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let values = format!("[{}]", distinct.iter().map(|l| format!("{l:?}")).collect::<Vec<_>>().join(", "));
    let grid = format!(
        "name = \"ls\"\nseed = 11\nreplicates = {replicates}\n[base]\nprotocol = \"short.toml\"\n[grid]\n\
         \"learner.learning_rate\" = [5e-4]\n\
         \"noise.motor_unresolved\" = {{ values = {values}, multiples_of = \"learner.exploration_std\" }}\n"
    );
    std::fs::write(d.join("grid.toml"), &grid).unwrap();
    ok(&run(command(&d, &["run", "grid.toml", "--out", "grid"])));
    let (dense, _) = read_parquet(&d.join("grid/summary.parquet")).unwrap();
    assert_eq!(dense.rows(), distinct.len() * replicates, "{grid}");
    let dense_ids = texts(&dense, "job_id");
    let at: Vec<usize> = texts(&summary, "job_id")
        .iter()
        .map(|id| dense_ids.iter().position(|d| d == id).unwrap_or_else(|| panic!("probe {id} is no job of {grid}")))
        .collect();
    for name in ["job_id", "replicate", "seed", "noise.motor_unresolved", "status", "split.sla_late"] {
        assert_eq!(format!("{:?}", column(&summary, name)), format!("{:?}", pick(column(&dense, name), &at)), "{name}");
    }

    // A merge keeps every probe and writes the search's bytes again.
    let tables = ["summary.parquet", "thresholds.parquet"];
    let bytes = |f: &str| std::fs::read(out.join(f)).unwrap();
    let before: Vec<Vec<u8>> = tables.iter().map(|f| bytes(f)).collect();
    std::fs::remove_file(out.join("thresholds.parquet")).unwrap();
    let o = run(command(&d, &["merge", "out"]));
    ok(&o);
    assert!(stdout(&o).contains(&format!("out/summary.parquet ({jobs} rows, 0 traces)")), "{}", stdout(&o));
    assert!(stdout(&o).contains("wrote out/thresholds.parquet"), "{}", stdout(&o));
    let after: Vec<Vec<u8>> = tables.iter().map(|f| bytes(f)).collect();
    assert!(after == before, "the merge changed the search's tables");
    assert_eq!(texts(&summary, "job_id").len(), jobs);
}

/// A search stopped before it finished cannot be merged (its next probes
/// are not known): exit 1, and the folder is left as it was.
#[test]
fn a_merge_of_an_unfinished_search_is_refused_and_writes_nothing() {
    let d = scratch("locate-unfinished");
    std::fs::write(d.join("short.toml"), SHORT).unwrap();
    std::fs::write(d.join("ls.toml"), SEARCH).unwrap();
    ok(&run(command(&d, &["locate", "ls.toml", "--out", "out"])));
    // Without its parts, the folder holds no probe's result.
    let out = d.join("out");
    for f in ["summary.parquet", "thresholds.parquet", "timings.parquet"] {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    std::fs::remove_dir_all(out.join("parts")).unwrap();
    std::fs::create_dir(out.join("parts")).unwrap();
    let before = listing(&d);
    let o = run(command(&d, &["merge", "out"]));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "error: out: the search in this folder has not finished (6 probe jobs of its round 0 have no results), so \
         which jobs it plans is not known yet; finish it with `gaitsweep locate ls.toml --out out`, which merges \
         when done\n"
    );
    assert_eq!(listing(&d), before);
}

/// The exit-code rule for the files `fit` and `verify-reference` read: a
/// path that does not exist is bad input (2); a file that exists but fails
/// to read is an I/O failure (1). `/proc/self/mem` read from its start fails
/// with EIO in every process, root's too. Neither writes anything.
#[test]
fn a_file_that_fails_to_read_is_an_io_failure_and_a_missing_one_bad_input() {
    let d = scratch("io-blame");
    let mem = Path::new("/proc/self/mem");
    if !mem.exists() {
        panic!("this test needs Linux's /proc/self/mem");
    }
    std::os::unix::fs::symlink(mem, d.join("mem.csv")).unwrap();
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/stride_map.toml"), d.join("mem.toml"))
        .unwrap();
    let free = ["--free", "learner.learning_rate=1e-5..1e-3", "--out", "out"];
    let cases: [(Vec<&str>, i32, &str); 4] = [
        (
            [&["fit", "mem.csv"][..], &free].concat(),
            1,
            "error: mem.csv: cannot read: Input/output error (os error 5)\n",
        ),
        (
            [&["fit", "none.csv"][..], &free].concat(),
            2,
            "error: none.csv: cannot read: No such file or directory (os error 2)\n",
        ),
        (vec!["verify-reference", "mem.csv"], 1, "error: mem.csv: Input/output error (os error 5)\n"),
        (vec!["verify-reference", "none.csv"], 2, "error: none.toml: No such file or directory (os error 2)\n"),
    ];
    // The paths only: reading the link itself fails.
    let before = files_under(&d);
    for (args, code, message) in cases {
        let o = run(command(&d, &args));
        assert_eq!((o.status.code(), stderr(&o).as_str()), (Some(code), message), "{args:?}");
    }
    assert_eq!(files_under(&d), before, "a refused or failed read writes nothing");
}
