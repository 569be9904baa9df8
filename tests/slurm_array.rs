//! A real single-node Slurm (tests/slurm/cluster.sh: slurmctld and slurmd on
//! loopback, installed from Debian's slurm-wlm if missing): a sweep submitted
//! as a job array with `sbatch --wait`, merged, equals a single-process run.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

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

#[test]
fn a_sweep_as_a_slurm_job_array_equals_a_single_process_run() {
    let d = scratch("slurm");
    let cluster = Cluster::start(&d.join("cluster"));
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let single = d.join("single");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&single), "--set", "replicates=2"]));

    // Write the script from another folder: it must use absolute paths.
    let elsewhere = d.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let out = d.join("array");
    let o = Command::new(bin())
        .args([
            "slurm",
            s(&spec),
            "--shards",
            "3",
            "--out",
            s(&out),
            "--cpus",
            "1",
            "--time",
            "00:10:00",
            "--set",
            "replicates=2",
        ])
        .current_dir(&elsewhere)
        .output()
        .unwrap();
    ok(&o);
    let script = out.join("small.sbatch");
    assert!(stdout(&o).contains("sbatch") && stdout(&o).contains("merge"), "{}", stdout(&o));
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=1-3") && text.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\""), "{text}");
    assert!(text.contains(&format!("--out {}", out.display())));

    let sub = Command::new("sbatch")
        .arg("--wait")
        .arg(&script)
        .env("SLURM_CONF", cluster.conf())
        .current_dir("/")
        .output()
        .unwrap();
    let logs = || tails(&[&cluster.dir.join("log"), &out.join("slurm")]);
    assert!(sub.status.success(), "sbatch --wait failed:\n{}{}\n{}", stdout(&sub), stderr(&sub), logs());
    // Every task logged its shard.
    let task_logs = std::fs::read_dir(out.join("slurm")).map_or(0, |rd| rd.filter_map(Result::ok).count());
    assert_eq!(task_logs, 3, "one log per array task:\n{}", logs());
    ok(&gaitsweep(&["merge", s(&out)]));
    assert!(
        bytes(&out.join("summary.parquet")) == bytes(&single.join("summary.parquet")),
        "array and single-process summaries differ"
    );
    assert!(bytes(&out.join("traces/traces.parquet")) == bytes(&single.join("traces/traces.parquet")));
}
