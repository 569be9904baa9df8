//! A sweep folder on a cluster's shared file system, simulated here: shards
//! and duplicated shards (a requeued or twice-submitted task) writing at
//! once, lock calls that fail (`ENOLCK`, as a file system mounted without
//! flock gives) or that exclude no one (locks local to each machine), a
//! merge started while a shard writes, and a shard killed. The lock
//! behaviour is set by the test hook `GAITSWEEP_TEST_HOOK_LOCKS`, the
//! writers' heartbeat by `GAITSWEEP_TEST_HOOK_HEARTBEAT_MS`
//! (docs/guide/src/clusters.md).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// Sixteen jobs of 20,000 strides (a tenth of a second or so each), traced.
const SPEC: &str = r#"
name = "c"
seed = 5
replicates = 2
[base]
preset = "reference"
protocol = "classic-split"
[set]
"protocol.strides" = 20000
[grid]
"learner.learning_rate" = [5e-5, 6e-5, 7e-5, 8e-5, 1e-4, 2e-4, 3e-4, 4e-4]
[output]
traces = "subset"
trace_replicates = [0]
trace_every = 50
"#;

fn command(args: &[&str], locks: &str) -> Command {
    let mut c = Command::new(bin());
    c.args(args).env("GAITSWEEP_TEST_HOOK_LOCKS", locks).env("GAITSWEEP_TEST_HOOK_HEARTBEAT_MS", "100");
    c
}

fn run_with(args: &[&str], locks: &str) -> Output {
    command(args, locks).output().unwrap()
}

fn outputs(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    (bytes(&dir.join("summary.parquet")), bytes(&dir.join("traces/traces.parquet")))
}

/// The names in `parts/` whose name starts with `prefix`.
fn parts_named(dir: &Path, prefix: &str) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir.join("parts")) else { return Vec::new() };
    entries
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(prefix))
        .collect()
}

#[test]
fn shards_and_duplicated_shards_without_working_locks_merge_to_the_bytes_of_one_run() {
    let d = scratch("cluster-shards");
    let spec = write(&d, "c.toml", SPEC);
    let single = d.join("single");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&single)]));
    for locks in ["fail", "local"] {
        let out = d.join(format!("shared-{locks}"));
        // Four shards into a new folder, shards 1 and 3 twice, all at once.
        let children: Vec<KillOnDrop> = [1, 2, 3, 4, 1, 3]
            .iter()
            .map(|i| {
                let shard = format!("{i}/4");
                KillOnDrop::spawn(
                    command(&["run", s(&spec), "--out", s(&out), "--shard", &shard, "--threads", "1"], locks)
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped()),
                )
            })
            .collect();
        for c in children {
            let o = c.wait_with_output();
            assert!(o.status.success(), "{locks}: {}", stderr(&o));
        }
        // Every shard's run wrote names of its own: the duplicated shards' parts are two.
        for (i, runs) in [(1, 2), (2, 1), (3, 2), (4, 1)] {
            let parts = parts_named(&out, &format!("rows-s{i}of4-"));
            assert_eq!(parts.len(), runs, "{locks}: shard {i}: {parts:?}");
        }
        assert!(parts_named(&out, "writing-").is_empty(), "{locks}: a marker is left:\n{}", listing(&out));
        let o = run_with(&["merge", s(&out)], locks);
        ok(&o);
        assert!(stdout(&o).contains("(16 rows, 8 traces)"), "{locks}: {}", stdout(&o));
        assert!(outputs(&out) == outputs(&single), "{locks}: the merge differs from a single run");
    }
}

#[test]
fn starters_of_two_sweeps_racing_for_a_new_folder_without_locks_never_mix() {
    let d = scratch("cluster-race");
    let spec = write(&d, "c.toml", SPEC);
    for round in 0..3 {
        let out = d.join(format!("race{round}"));
        let children: Vec<KillOnDrop> = (0..6)
            .map(|k| {
                let (shard, seed) = (format!("{}/3", k / 2 + 1), format!("seed={}", 1 + k % 2));
                KillOnDrop::spawn(
                    command(&["run", s(&spec), "--out", s(&out), "--shard", &shard, "--set", &seed], "fail")
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped()),
                )
            })
            .collect();
        let outcomes: Vec<Output> = children.into_iter().map(KillOnDrop::wait_with_output).collect();
        let manifest: serde_json::Value = serde_json::from_slice(&bytes(&out.join("manifest.json"))).unwrap();
        let winner = manifest["overrides"][0].as_str().unwrap().to_string();
        for (k, o) in outcomes.iter().enumerate() {
            let mine = format!("seed={}", 1 + k % 2);
            if mine == winner {
                assert!(o.status.success(), "round {round}, {mine}: {}", stderr(o));
            } else {
                assert_eq!(o.status.code(), Some(2), "round {round}, {mine}: {}", stderr(o));
                assert!(stderr(o).contains("holds results of a different sweep"), "{}", stderr(o));
                assert!(stderr(o).contains("they differ in seed"), "{}", stderr(o));
            }
        }
        let o = run_with(&["merge", s(&out)], "fail");
        ok(&o);
        assert!(stdout(&o).contains("(16 rows, 8 traces)"), "round {round}: {}", stdout(&o));
    }
}

/// The marker a writer keeps in `dir/parts`, once it is there.
fn marker(dir: &Path, child: &mut std::process::Child) -> PathBuf {
    let started = Instant::now();
    loop {
        if let Some(m) = parts_named(dir, "writing-").first() {
            return dir.join("parts").join(m);
        }
        assert!(child.try_wait().unwrap().is_none(), "the shard ended before a merge could be tried");
        assert!(started.elapsed() < Duration::from_secs(60), "no marker:\n{}", listing(dir));
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_merge_while_a_shard_writes_refuses_and_goes_on_once_the_shard_is_gone() {
    let d = scratch("cluster-merge");
    // Long jobs: the shard is at work for many heartbeats.
    let spec = write(&d, "c.toml", &SPEC.replace("\"protocol.strides\" = 20000", "\"protocol.strides\" = 300000"));
    let out = d.join("out");
    for locks in ["fail", "local"] {
        let mut shard = KillOnDrop::spawn(
            command(&["run", s(&spec), "--out", s(&out), "--shard", "1/2", "--threads", "1"], locks)
                .stdout(Stdio::null())
                .stderr(Stdio::null()),
        );
        let beating = marker(&out, shard.child());
        let summary = std::fs::read(out.join("summary.parquet")).ok();
        // Live: its marker beats, and the merge refuses (exit 1) naming it, having written nothing.
        let o = run_with(&["merge", s(&out)], locks);
        assert_eq!(o.status.code(), Some(1), "{locks}: {}", stderr(&o));
        let said = format!(
            "{}: shard 1/2 (host {}, process {}) is still writing into this folder ({} keeps beating); merge when \
             every shard has finished",
            out.display(),
            gaitsweep::sweep::writers::host(),
            shard.child().id(),
            beating.display()
        );
        assert!(stderr(&o).contains(&said), "{locks}: {}", stderr(&o));
        assert_eq!(std::fs::read(out.join("summary.parquet")).ok(), summary, "{locks}: the refused merge wrote");
        // Killed: its marker stays, but its process is gone, so the merge goes on (and removes the marker).
        shard.child().kill().unwrap();
        shard.child().wait().unwrap();
        assert!(beating.exists());
        let o = run_with(&["merge", s(&out)], locks);
        ok(&o);
        assert!(stderr(&o).contains("jobs of the plan have no results yet"), "{}", stderr(&o));
        assert!(!beating.exists(), "{locks}: the dead shard's marker is left");
        drop(shard);
    }
    // A writer of another host killed (its process cannot be looked up): gone once it has been silent for six
    // beats, and the merge goes on.
    let fake = out.join("parts/writing-s2of2-elsewhere");
    std::fs::write(
        &fake,
        "{\"host\":\"elsewhere\",\"pid\":1,\"process\":\"p1-0\",\"writer\":\"s2of2-p1-0-0\"}\n00000000000000000003\n",
    )
    .unwrap();
    let started = Instant::now();
    ok(&run_with(&["merge", s(&out)], "fail"));
    assert!(started.elapsed() >= Duration::from_millis(600), "the merge did not wait for the silent writer");
    assert!(!fake.exists());
}
