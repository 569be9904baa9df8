//! A real single-node Slurm (tests/slurm/cluster.sh: slurmctld and slurmd on
//! loopback, installed from Debian's slurm-wlm if missing): a sweep submitted
//! as a job array with its dependent merge job equals a single-process run;
//! and so does one whose array is submitted twice at once (every shard run
//! twice, as a requeued or duplicated task runs) with lock calls that fail
//! (`GAITSWEEP_TEST_HOOK_LOCKS=fail`, as on a file system without flock),
//! which `gaitsweep status` watches while it runs; and a script written
//! with `--merge-job` and sbatch options, submitted as it is, whose first
//! task submits the merge.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::*;

/// The cluster in `dir`: started by [`Cluster::start`], stopped (daemons,
/// job steps and job processes; tests/slurm/cluster.sh `stop`) when dropped,
/// also when the test fails or panics, before the scratch folder holding
/// `dir` is removed.
struct Cluster {
    dir: PathBuf,
}

fn cluster_script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/cluster.sh")
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        // The guard exists before the daemons do: a failed start is cleaned up too.
        let cluster = Cluster { dir: dir.to_path_buf() };
        let o = Command::new("bash")
            .arg(cluster_script())
            .arg("start")
            .arg(dir)
            .env("SLURM_TEST_MIN_JOB_AGE", "2")
            // Six CPUs (the node's own count overridden): both arrays of a test run side by side.
            .env("SLURM_TEST_CPUS", "6")
            .output()
            .expect("bash runs");
        assert!(
            o.status.success(),
            "the single-node Slurm did not start (needs root and Debian's slurm-wlm):\n{}{}",
            stdout(&o),
            stderr(&o)
        );
        assert!(stdout(&o).contains("export SLURM_CONF="));
        cluster
    }

    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        match Command::new("bash").arg(cluster_script()).arg("stop").arg(&self.dir).output() {
            Ok(o) if o.status.success() => {}
            Ok(o) => eprintln!("cluster.sh stop {} failed:\n{}", self.dir.display(), stderr(&o)),
            Err(e) => eprintln!("cluster.sh stop {} could not run: {e}", self.dir.display()),
        }
    }
}

/// The last lines of every file under each of `dirs` (daemon and job logs),
/// for a failure message: the scratch folder is gone once the test unwinds.
fn tails(dirs: &[&Path]) -> String {
    let mut out = String::new();
    for dir in dirs {
        for path in files_under(dir) {
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            let lines: Vec<&str> = text.lines().collect();
            let tail = lines[lines.len().saturating_sub(40)..].join("\n");
            out.push_str(&format!("===== {} =====\n{tail}\n", path.display()));
        }
    }
    out
}

/// Writes the scripts of `spec` into `out` with `gaitsweep slurm` (from
/// another folder: the scripts must use absolute paths), and returns them.
fn scripts(d: &Path, spec: &Path, out: &Path, sets: &[&str]) -> (PathBuf, PathBuf) {
    let elsewhere = d.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let o = Command::new(bin())
        .args(["slurm", s(spec), "--shards", "3", "--out", s(out), "--cpus", "1", "--time", "00:10:00"])
        .args(sets.iter().flat_map(|v| ["--set", v]))
        .current_dir(&elsewhere)
        .output()
        .unwrap();
    ok(&o);
    let (array, merge) = (out.join("small.sbatch"), out.join("small.merge.sbatch"));
    assert!(
        stdout(&o).contains(&format!("sbatch --dependency=afterany:${{jid%%;*}} {}", merge.display())),
        "{}",
        stdout(&o)
    );
    let text = std::fs::read_to_string(&array).unwrap();
    assert!(text.contains("#SBATCH --array=1-3") && text.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\""), "{text}");
    assert!(text.contains(&format!("--out {}", out.display())));
    let text = std::fs::read_to_string(&merge).unwrap();
    assert!(text.ends_with(&format!("exec {} merge {}\n", bin(), out.display())), "{text}");
    (array, merge)
}

/// `sbatch ARGS`, with `env` set for the jobs (sbatch exports the
/// submitter's environment); its stdout.
fn sbatch(cluster: &Cluster, args: &[&str], env: &[(&str, &str)], logs: &dyn Fn() -> String) -> String {
    let mut c = Command::new("sbatch");
    c.args(args).env("SLURM_CONF", cluster.conf()).current_dir("/");
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "sbatch {args:?} failed:\n{}{}\n{}", stdout(&o), stderr(&o), logs());
    stdout(&o).trim().split(';').next().unwrap().to_string()
}

/// `gaitsweep status DIR --json`.
fn status(dir: &Path) -> serde_json::Value {
    let o = gaitsweep(&["status", s(dir), "--json"]);
    ok(&o);
    serde_json::from_str(&stdout(&o)).unwrap()
}

/// Polls `status` of the array writing into `out` until a writer is seen at work: every shard listed,
/// a marker beating, jobs left. The status seen.
fn status_while_running(out: &Path, logs: &dyn Fn() -> String) -> serde_json::Value {
    let started = Instant::now();
    loop {
        let j = status(out);
        let beating = j["writers"].as_array().unwrap().iter().any(|w| w["state"] == "beating");
        if j["shards"].as_array().unwrap().len() == 3 && beating && j["done"].as_u64() < j["total"].as_u64() {
            return j;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "no writer seen at work: {j}\n{}", logs());
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Whether the cluster has no job left (`squeue` lists none).
fn queue_empty(cluster: &Cluster) -> bool {
    let o = Command::new("squeue").arg("-h").env("SLURM_CONF", cluster.conf()).output().unwrap();
    o.status.success() && stdout(&o).trim().is_empty()
}

/// A script written with `--merge-job`, memory, an account and an sbatch option, submitted as it is
/// (`sbatch DIR/small.sbatch`, nothing else): its first task submits the merge, which leaves the bytes
/// of a single run. Returns the folder.
fn submitted_as_is(cluster: &Cluster, d: &Path, spec: &Path, sets: &[&str]) -> PathBuf {
    let out = d.join("as-is");
    let extra = ["--merge-job", "--mem", "64M", "--account", "lab", "--sbatch", "--comment=gaitsweep-test"];
    let mut args = vec!["slurm", s(spec), "--shards", "3", "--out", s(&out), "--time", "00:10:00"];
    args.extend(extra);
    args.extend(sets.iter().flat_map(|v| ["--set", v]));
    let o = Command::new(bin()).args(&args).current_dir(d).output().unwrap();
    ok(&o);
    let array = out.join("small.sbatch");
    assert!(stdout(&o).contains(&format!("submit:   sbatch {} (its first task", array.display())), "{}", stdout(&o));
    let text = std::fs::read_to_string(&array).unwrap();
    for line in ["#SBATCH --mem=64M\n", "#SBATCH --account=lab\n", "#SBATCH --comment=gaitsweep-test\n"] {
        assert!(text.contains(line), "{line}: {text}");
    }
    let logs = || tails(&[&cluster.dir.join("log"), &out.join("slurm")]);
    sbatch(cluster, &[s(&array)], &[], &logs);
    let started = Instant::now();
    let merged_log = || {
        std::fs::read_dir(out.join("slurm"))
            .map(|rd| rd.filter_map(Result::ok).any(|e| e.file_name().to_string_lossy().starts_with("merge-")))
            .unwrap_or(false)
    };
    while !(merged_log() && queue_empty(cluster)) {
        assert!(started.elapsed() < Duration::from_secs(120), "the array and its merge did not end:\n{}", logs());
        std::thread::sleep(Duration::from_millis(250));
    }
    assert!(out.join("summary.parquet").exists(), "the merge job wrote no summary:\n{}", logs());
    let j = status(&out);
    assert_eq!((j["done"].as_u64(), j["merged_rows"].as_u64()), (j["total"].as_u64(), j["total"].as_u64()), "{j}");
    out
}

#[test]
fn a_sweep_as_a_slurm_job_array_equals_a_single_process_run() {
    let d = scratch("slurm");
    let cluster = Cluster::start(&d.join("cluster"));
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let single = |sets: &[&str]| {
        let out = d.join(format!("single-{}", sets.len()));
        let mut args = vec!["run", s(&spec), "--out", s(&out)];
        args.extend(sets.iter().flat_map(|v| ["--set", v]));
        ok(&gaitsweep(&args));
        out
    };
    let same = |out: &Path, single: &Path, what: &str| {
        for f in ["summary.parquet", "traces/traces.parquet"] {
            assert!(bytes(&out.join(f)) == bytes(&single.join(f)), "{what}: {f} differs from a single process's");
        }
    };
    let sets = ["replicates=2"];

    // The array, then its merge job (afterany: when every task has ended), waited for.
    let out = d.join("array");
    let (array, merge) = scripts(&d, &spec, &out, &sets);
    let logs = || tails(&[&cluster.dir.join("log"), &out.join("slurm")]);
    let jid = sbatch(&cluster, &["--parsable", s(&array)], &[], &logs);
    sbatch(&cluster, &["--wait", &format!("--dependency=afterany:{jid}"), s(&merge)], &[], &logs);
    // Every task logged its shard, and the merge job its merge.
    let task_logs = std::fs::read_dir(out.join("slurm")).map_or(0, |rd| rd.filter_map(Result::ok).count());
    assert_eq!(task_logs, 4, "one log per array task and one of the merge:\n{}", logs());
    same(&out, &single(&sets), "the array");

    // The array submitted twice, held, and released at once: every shard runs twice side by side
    // (jobs long enough that both start before either ends), with lock calls that fail.
    let sets = ["replicates=2", "protocol.strides=100000"];
    let out = d.join("twice");
    let (array, merge) = scripts(&d, &spec, &out, &sets);
    let logs = || tails(&[&cluster.dir.join("log"), &out.join("slurm")]);
    let hook = [("GAITSWEEP_TEST_HOOK_LOCKS", "fail")];
    let first = sbatch(&cluster, &["--parsable", "--hold", s(&array)], &hook, &logs);
    let second = sbatch(&cluster, &["--parsable", "--hold", s(&array)], &hook, &logs);
    let released = Command::new("scontrol")
        .args(["release", &format!("{first},{second}")])
        .env("SLURM_CONF", cluster.conf())
        .output()
        .unwrap();
    assert!(released.status.success(), "scontrol release: {}", stderr(&released));
    // Watched while it runs, without its locks: the three shards, a writer at work, jobs left.
    let seen = status_while_running(&out, &logs);
    assert_eq!(seen["total"], 16, "{seen}");
    sbatch(&cluster, &["--wait", &format!("--dependency=afterany:{first}:{second}"), s(&merge)], &hook, &logs);
    let j = status(&out);
    assert_eq!((j["done"].as_u64(), j["merged_rows"].as_u64()), (Some(16), Some(16)), "{j}");
    let merged = std::fs::read_dir(out.join("slurm")).unwrap().filter_map(Result::ok).count();
    assert_eq!(merged, 7, "six task logs and the merge's:\n{}", logs());
    // Each shard's jobs are in the parts of both of its runs, and merged once.
    for i in 1..=3 {
        let runs = std::fs::read_dir(out.join("parts"))
            .unwrap()
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().starts_with(&format!("rows-s{i}of3-")))
            .count();
        assert_eq!(runs, 2, "shard {i} ran twice:\n{}", listing(&out.join("parts")));
    }
    same(&out, &single(&sets), "the array run twice");

    // Submitted as it is: the array's first task submits the merge job.
    let sets = ["replicates=2"];
    let out = submitted_as_is(&cluster, &d, &spec, &sets);
    same(&out, &single(&sets), "the script submitted as it is");
}
