//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_gaitsweep")
}

pub fn gaitsweep(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("binary runs")
}

pub fn gaitsweep_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin()).args(args).current_dir(dir).output().expect("binary runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}\nstdout: {}\nstderr: {}", o.status.code(), stdout(o), stderr(o));
}

/// A fresh scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gaitsweep-it-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes a spec file and returns its path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small sweep: 200 strides per job, 2 x 2 grid with a boolean axis, a
/// zipped pair, 3 replicates (24 jobs), traces for a subset.
pub const SMALL_SPEC: &str = r#"
name = "small"
replicates = 3
seed = 11

[base]
preset = "reference"
protocol = "classic-split"

[set]
"protocol.strides" = 200
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 20.0

[grid]
"learner.learning_rate" = [5e-5, 1e-4]
"learner.internal_model" = [true, false]

[[zip]]
"noise.motor_unresolved" = { values = [0.0, 0.5], multiples_of = "learner.exploration_std" }
"noise.energy_additive" = [0.0, 1e-5]

[output]
traces = "subset"
trace_where = { "learner.internal_model" = true }
trace_replicates = [0]
trace_every = 4
"#;

/// Reads a file's bytes.
pub fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}
