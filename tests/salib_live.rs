//! gaitsweep's designs and indices against SALib 1.6.0 itself, run in a
//! virtual environment with the pinned SALib (target/test-venv-salib, from
//! tests/python/salib-requirements.txt): the fixtures the unit tests of
//! tests/designs/ read are what tests/python/make_salib_fixtures.py writes
//! with that SALib, byte for byte; and on the outputs of real design
//! sweeps (a Sobol' one, unscrambled, and a Morris one, both with a
//! parameter whose upper end makes the walker fall at once, so that
//! samples and trajectories are left out), SALib's layout and its
//! `analyze.sobol.analyze` / `analyze.morris.analyze` on the remaining
//! outputs give what `gaitsweep report` wrote, to 1e-9
//! (tests/python/check_sensitivity.py).

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_fixtures_are_what_the_pinned_salib_writes() {
    let d = scratch("salib-fixtures");
    let script = root().join("tests/python/make_salib_fixtures.py");
    let o = Command::new(salib_python()).arg(&script).arg(&*d).output().unwrap();
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let committed = root().join("tests/fixtures/salib");
    let mut names: Vec<String> = std::fs::read_dir(&committed)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    names.sort();
    let mut written: Vec<String> =
        std::fs::read_dir(&*d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    written.sort();
    assert_eq!(written, names, "the script writes exactly the committed fixtures");
    for n in &names {
        assert!(bytes(&d.join(n)) == bytes(&committed.join(n)), "{n}: the committed fixture is not what SALib writes");
    }
}

/// A short classic split (the split's sla and energy measures are defined).
const SHORT: &str = r#"
replicates = 2
seed = 17
[base]
preset = "reference"
protocol = "classic-split"
[set]
"protocol.strides" = 400
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 20.0
"#;

/// Runs and reports the design sweep `design` (a `[design]` table) in `d`.
fn run_and_report(d: &std::path::Path, name: &str, design: &str) -> PathBuf {
    let spec = write(d, &format!("{name}.toml"), &format!("name = \"{name}\"\n{SHORT}{design}"));
    let out = d.join(name);
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    ok(&gaitsweep(&[
        "report",
        s(&out),
        "--measure",
        "sla",
        "--measure",
        "split.energy_reduction",
        "--measure",
        "fell",
    ]));
    out
}

/// Checks a reported design sweep with tests/python/check_sensitivity.py.
fn check_with_salib(d: &std::path::Path, out: &std::path::Path, expect: serde_json::Value) -> String {
    let path = d.join(format!("{}.json", out.file_name().unwrap().to_string_lossy()));
    std::fs::write(&path, expect.to_string()).unwrap();
    let script = root().join("tests/python/check_sensitivity.py");
    let o = Command::new(salib_python()).arg(&script).arg(out).arg(&path).output().unwrap();
    println!("{}", stdout(&o));
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    stdout(&o)
}

fn measures() -> serde_json::Value {
    serde_json::json!([
        { "name": "sla", "kind": "difference", "late": "split.sla_late", "early": "split.sla_early" },
        { "name": "split.energy_reduction", "kind": "column", "late": "split.energy_reduction" },
        { "name": "fell", "kind": "fell" },
    ])
}

#[test]
fn salibs_layout_and_indices_on_a_sobol_sweeps_own_outputs_are_gaitsweeps() {
    let d = scratch("salib-sobol");
    let design = r#"
[design]
kind = "sobol"
samples = 16
second_order = true
scramble = false
[design.parameters]
"learner.learning_rate" = { range = [2e-5, 1e-3], scale = "log" }
"learner.exploration_std" = { range = [5e-5, 4e-4] }
"noise.motor_unresolved" = { range = [0.0, 2e-3] }
"body.initial_theta_dot" = { range = [0.3, 0.9] }
"#;
    let out = run_and_report(&d, "sobol", design);
    let expect = serde_json::json!({
        "kind": "sobol", "samples": 16, "second_order": true, "rows": 16 * 10,
        "parameters": [
            { "path": "learner.learning_rate", "range": [2e-5, 1e-3], "scale": "log" },
            { "path": "learner.exploration_std", "range": [5e-5, 4e-4], "scale": "linear" },
            { "path": "noise.motor_unresolved", "range": [0.0, 2e-3], "scale": "linear" },
            { "path": "body.initial_theta_dot", "range": [0.3, 0.9], "scale": "linear" },
        ],
        "measures": measures(),
    });
    let said = check_with_salib(&d, &out, expect);
    assert_eq!(said.lines().filter(|l| l.starts_with("ok: ")).count(), 4, "{said}");
    // A fast start falls at once: its rows have no sla and their samples are left out, for SALib too.
    let sla = said.lines().find(|l| l.starts_with("ok: sla:")).unwrap();
    assert!(!sla.ends_with(" 0 left out)"), "{said}");
}

#[test]
fn salibs_morris_measures_on_a_morris_sweeps_own_outputs_are_gaitsweeps() {
    let d = scratch("salib-morris");
    let design = r#"
[design]
kind = "morris"
trajectories = 12
levels = 6
[design.parameters]
"learner.learning_rate" = { range = [2e-5, 1e-3], scale = "log" }
"learner.exploration_std" = { range = [5e-5, 4e-4] }
"noise.energy_multiplicative" = { range = [0.0, 0.05] }
"body.initial_theta_dot" = { range = [0.3, 0.9] }
"#;
    let out = run_and_report(&d, "morris", design);
    let expect = serde_json::json!({
        "kind": "morris", "levels": 6, "rows": 12 * 5,
        "parameters": [
            { "path": "learner.learning_rate", "range": [2e-5, 1e-3], "scale": "log" },
            { "path": "learner.exploration_std", "range": [5e-5, 4e-4], "scale": "linear" },
            { "path": "noise.energy_multiplicative", "range": [0.0, 0.05], "scale": "linear" },
            { "path": "body.initial_theta_dot", "range": [0.3, 0.9], "scale": "linear" },
        ],
        "measures": measures(),
    });
    let said = check_with_salib(&d, &out, expect);
    assert_eq!(said.lines().filter(|l| l.starts_with("ok: ")).count(), 3, "{said}");
    let sla = said.lines().find(|l| l.starts_with("ok: sla:")).unwrap();
    assert!(!sla.ends_with("(12 trajectories)"), "some trajectories fall and are left out: {said}");
}
