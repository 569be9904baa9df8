//! `gaitsweep status`: a sweep folder's progress, read while it is written
//! (without its lock) and after, writing nothing.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// 96 jobs of 20,000 strides (a tenth of a second or so each).
const LONG: &str = r#"
name = "long"
seed = 3
replicates = 12
[base]
preset = "reference"
protocol = "classic-split"
[set]
"protocol.strides" = 20000
[grid]
"learner.learning_rate" = [5e-5, 6e-5, 7e-5, 8e-5, 1e-4, 2e-4, 3e-4, 4e-4]
"#;

/// `status --json` of `dir` with the writers' beat at 50 ms (as the run's).
fn status_json(dir: &Path) -> serde_json::Value {
    let o = Command::new(bin())
        .args(["status", s(dir), "--json"])
        .env("GAITSWEEP_TEST_HOOK_HEARTBEAT_MS", "50")
        .output()
        .unwrap();
    ok(&o);
    serde_json::from_str(&stdout(&o)).unwrap_or_else(|e| panic!("{e}: {}", stdout(&o)))
}

/// Every path under `dir` with its bytes (`None` for a folder).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().filter_map(Result::ok) {
            let p = e.path();
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            if e.file_type().unwrap().is_dir() {
                out.insert(rel, None);
                todo.push(p);
            } else {
                out.insert(rel, Some(std::fs::read(&p).unwrap()));
            }
        }
    }
    out
}

#[test]
fn status_of_a_running_sweep_counts_without_its_lock() {
    let d = scratch("status-running");
    let spec = write(&d, "long.toml", LONG);
    let out = d.join("out");
    let mut run = KillOnDrop::spawn(
        Command::new(bin())
            .args(["run", s(&spec), "--out", s(&out), "--threads", "1"])
            .env("GAITSWEEP_TEST_HOOK_HEARTBEAT_MS", "50")
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    let started = Instant::now();
    let seen = loop {
        assert!(started.elapsed() < Duration::from_secs(60), "no job was done in a minute");
        assert!(run.child().try_wait().unwrap().is_none(), "the run ended before status saw it at work");
        if out.join("manifest.json").exists() {
            let j = status_json(&out);
            let beating = j["writers"]
                .as_array()
                .unwrap()
                .iter()
                .any(|w| w["state"] == "beating" && w["shard"] == "1/1" && w["beats"].as_u64().unwrap() > 0);
            if j["done"].as_u64().unwrap() > 0 && beating && j["rate"].is_number() {
                break j;
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    // It was read while the run held the folder's lock: the run is still going.
    assert!(run.child().try_wait().unwrap().is_none(), "the run ended: the lock was not held");
    assert_eq!(seen["total"], 96);
    assert!(seen["done"].as_u64().unwrap() <= 96);
    assert!(seen["eta_seconds"].as_f64().unwrap() > 0.0, "{seen}");
    assert!(seen["merged_rows"].is_null());
    // Its text says the same.
    let o =
        Command::new(bin()).args(["status", s(&out)]).env("GAITSWEEP_TEST_HOOK_HEARTBEAT_MS", "50").output().unwrap();
    ok(&o);
    let text = stdout(&o);
    assert!(text.contains(" of 96 jobs done ("), "{text}");
    assert!(text.contains("time left: about "), "{text}");
    // An unsharded run's writer has a line of its own.
    assert!(text.contains("\n  writer s1of1-") && text.contains(": beating on "), "{text}");
    assert!(text.contains("\nnot merged yet; when every shard has finished: gaitsweep merge "), "{text}");
}

#[test]
fn status_writes_nothing() {
    let d = scratch("status-nothing");
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out), "--shard", "1/2"]));
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out), "--shard", "2/2"]));
    for merged in [false, true] {
        if merged {
            ok(&gaitsweep(&["merge", s(&out)]));
        }
        let before = tree(&out);
        let text = stdout(&gaitsweep(&["status", s(&out)]));
        let j = status_json(&out);
        assert!(before == tree(&out), "status wrote into the folder");
        assert_eq!((j["done"].as_u64(), j["total"].as_u64()), (Some(24), Some(24)), "{j}");
        let shards: Vec<String> = j["shards"].as_array().unwrap().iter().map(|s| s.to_string()).collect();
        assert_eq!(shards, [r#"{"done":12,"shard":"1/2","total":12}"#, r#"{"done":12,"shard":"2/2","total":12}"#],);
        assert_eq!(j["merged_rows"].as_u64(), merged.then_some(24));
        assert!(text.starts_with("sweep `small` in "), "{text}");
        assert!(text.contains("\n24 of 24 jobs done (100 %); "), "{text}");
        assert!(text.contains("  shard 2/2: 12 of 12 done; no writer\n"), "{text}");
        let merge_line = if merged { "merged: summary.parquet holds 24 jobs" } else { "not merged yet; " };
        assert!(text.contains(merge_line), "{text}");
    }
}

#[test]
fn status_json_has_its_keys() {
    let d = scratch("status-keys");
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out), "--max-jobs", "5"]));
    let j = status_json(&out);
    let mut keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "done",
            "errors",
            "eta_seconds",
            "fell",
            "last_update_seconds_ago",
            "last_update_unix",
            "merged_rows",
            "name",
            "ok",
            "rate",
            "search",
            "shards",
            "skipped_lines",
            "torn_parts",
            "total",
            "writers"
        ]
    );
    assert_eq!((j["name"].as_str(), j["done"].as_u64(), j["total"].as_u64()), (Some("small"), Some(5), Some(24)));
    let (ok_, fell, errors) = (j["ok"].as_u64().unwrap(), j["fell"].as_u64().unwrap(), j["errors"].as_u64().unwrap());
    assert_eq!(ok_ + fell + errors, 5);
    // Unsharded: no shard lines; nobody writing: no writers, no rate.
    assert_eq!((j["shards"].as_array().map(Vec::len), j["writers"].as_array().map(Vec::len)), (Some(0), Some(0)));
    assert!(j["rate"].is_null() && j["eta_seconds"].is_null());
    assert!(j["last_update_seconds_ago"].as_f64().unwrap() >= 0.0);
}
