//! `[design]` sweeps through the binary: the design inside each grid cell
//! with its rows and values in the summary, the same bytes after a resume,
//! from shards and on any thread count, an extended design running only its
//! new rows, `plan` showing the design, bad designs refused by name with
//! nothing written, and `report`'s sensitivity table and figures.

mod common;

use common::*;
use gaitsweep::design::{Design, Parameter, Problem, Saltelli, Scale};
use gaitsweep::export::{Column, read_parquet};

/// A short classic split, two replicates, a learning-rate grid axis.
const BASE: &str = r#"
replicates = 2
seed = 23
[base]
preset = "reference"
protocol = "classic-split"
[set]
"protocol.strides" = 300
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 20.0
[grid]
"learner.trust_region" = [0.0, 0.25]
"#;

const SOBOL: &str = r#"
[design]
kind = "sobol"
samples = 4
second_order = false
scramble = false
[design.parameters]
"learner.exploration_std" = { range = [1e-4, 4e-4] }
"noise.motor_unresolved" = { range = [0.0, 1e-3] }
"#;

fn spec(d: &std::path::Path, name: &str, design: &str) -> std::path::PathBuf {
    write(d, &format!("{name}.toml"), &format!("name = \"{name}\"\n{BASE}{design}"))
}

fn numbers(t: &gaitsweep::export::Table, c: &str) -> Vec<f64> {
    t.numbers(c).unwrap_or_else(|| panic!("no numeric column {c}"))
}

#[test]
fn every_grid_cell_runs_the_design_with_its_rows_and_values_in_the_summary() {
    let d = scratch("design-rows");
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec(&d, "rows", SOBOL)), "--out", s(&out)]));
    let (t, _) = read_parquet(&out.join("summary.parquet")).unwrap();
    // 2 grid cells x 4 samples x (2 + 2) rows x 2 replicates.
    assert_eq!(t.rows(), 2 * 16 * 2);
    let names: Vec<&str> = t.columns.iter().map(|(n, _)| n.as_str()).collect();
    let at = |n: &str| names.iter().position(|c| *c == n).unwrap();
    assert!(at("learner.trust_region") < at("design.row") && at("design.row") < at("learner.exploration_std"));
    assert!(at("noise.motor_unresolved") < at("status"), "the design's columns are among the swept ones");
    assert!(matches!(t.get("design.row"), Some(Column::OptI64(_))));
    // Each row's values are the unscrambled Saltelli point's, in every grid cell and replicate.
    let problem = Problem::new(vec![
        Parameter::new("learner.exploration_std", 1e-4, 4e-4, Scale::Linear).unwrap(),
        Parameter::new("noise.motor_unresolved", 0.0, 1e-3, Scale::Linear).unwrap(),
    ])
    .unwrap();
    let layout = Saltelli::new(2, 4, false, None).unwrap();
    let (rows, e, m) =
        (numbers(&t, "design.row"), numbers(&t, "learner.exploration_std"), numbers(&t, "noise.motor_unresolved"));
    let (mut u, mut x) = ([0.0; 2], [0.0; 2]);
    let mut per_row = [0usize; 16];
    for i in 0..t.rows() {
        let r = rows[i] as usize;
        layout.unit_row(r, &mut u);
        problem.scale_row(&u, &mut x);
        assert_eq!((e[i].to_bits(), m[i].to_bits()), (x[0].to_bits(), x[1].to_bits()), "design row {r}");
        per_row[r] += 1;
    }
    assert!(per_row.iter().all(|n| *n == 4), "2 cells x 2 replicates of each row: {per_row:?}");
    // A replicate's seed is the same in every design row (common random numbers).
    let (rep, seed) = (numbers(&t, "replicate"), numbers(&t, "seed"));
    for r in [0.0, 1.0] {
        let seeds: std::collections::BTreeSet<u64> =
            (0..t.rows()).filter(|&i| rep[i] == r).map(|i| seed[i] as u64).collect();
        assert_eq!(seeds.len(), 1);
    }
}

#[test]
fn a_resumed_sharded_or_threaded_design_sweep_writes_the_bytes_of_one_run() {
    let d = scratch("design-bytes");
    let spec = spec(&d, "bytes", SOBOL);
    let one = d.join("one");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&one), "--threads", "1"]));
    let want = bytes(&one.join("summary.parquet"));
    let resumed = d.join("resumed");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&resumed), "--max-jobs", "13"]));
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&resumed), "--threads", "2"]));
    assert!(bytes(&resumed.join("summary.parquet")) == want, "resumed");
    let sharded = d.join("sharded");
    for shard in ["1/4", "2/4", "3/4", "4/4"] {
        ok(&gaitsweep(&["run", s(&spec), "--out", s(&sharded), "--shard", shard]));
    }
    ok(&gaitsweep(&["merge", s(&sharded)]));
    assert!(bytes(&sharded.join("summary.parquet")) == want, "sharded");
    let threads = d.join("threads");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&threads), "--threads", "3"]));
    assert!(bytes(&threads.join("summary.parquet")) == want, "three threads");
}

#[test]
fn a_sobol_design_with_more_samples_runs_only_its_new_rows_in_the_same_folder() {
    let d = scratch("design-extend");
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec(&d, "ext", SOBOL)), "--out", s(&out)]));
    let o = gaitsweep(&["run", s(&spec(&d, "ext", &SOBOL.replace("samples = 4", "samples = 8"))), "--out", s(&out)]);
    ok(&o);
    assert!(stdout(&o).contains("128 jobs in the sweep, 64 already done; ran 64"), "{}", stdout(&o));
    // Another design is another sweep.
    let o = gaitsweep(&[
        "run",
        s(&spec(&d, "ext", &SOBOL.replace("second_order = false", "second_order = true"))),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`design.second_order` (false there, true here)"), "{}", stderr(&o));
}

#[test]
fn plan_shows_the_design_and_its_json_holds_it() {
    let d = scratch("design-plan");
    let spec = spec(&d, "plan", SOBOL);
    let o = gaitsweep(&["plan", s(&spec)]);
    ok(&o);
    let text = stdout(&o);
    assert!(
        text.contains(
            "  design: sobol, 4 samples (first and total order, unscrambled): 16 rows; parameters: \
             learner.exploration_std in [0.0001, 0.0004]; noise.motor_unresolved in [0, 0.001]\n"
        ),
        "{text}"
    );
    assert!(
        text.contains("  32 cells (2 grid cells x 16 design rows) x 2 replicates = 64 jobs (0 with traces)"),
        "{text}"
    );
    let o = gaitsweep(&["plan", s(&spec), "--json", "--set", "design.samples=8"]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["jobs"], 128);
    let design = &v["design"];
    assert_eq!(
        (design["kind"].as_str(), design["rows"].as_u64(), design["samples"].as_u64()),
        (Some("sobol"), Some(32), Some(8))
    );
    assert_eq!(design["parameters"][1]["path"], "noise.motor_unresolved");
    assert_eq!(design["parameters"][1]["range"], serde_json::json!([0.0, 0.001]));
    let o = gaitsweep(&["plan", s(&write(&d, "g.toml", &format!("name = \"g\"\n{BASE}"))), "--json"]);
    ok(&o);
    assert!(stdout(&o).contains("\"design\":null"), "a grid's plan has no design");
    let no_grid = BASE.replace("[grid]\n\"learner.trust_region\" = [0.0, 0.25]\n", "");
    let o = gaitsweep(&["plan", s(&write(&d, "one.toml", &format!("name = \"one\"\n{no_grid}{SOBOL}")))]);
    ok(&o);
    assert!(
        stdout(&o).contains("  16 cells (1 grid cell x 16 design rows) x 2 replicates = 32 jobs (0 with traces)"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn bad_designs_are_refused_naming_the_key_and_write_nothing() {
    let d = scratch("design-errors");
    let two = "[design.parameters]\n\"learner.exploration_std\" = { range = [1e-4, 4e-4] }\n";
    let cases: Vec<(String, String)> = vec![
        (
            format!("[design]\nkind = \"sobol\"\nsamples = 100\n{two}"),
            "`design.samples` = 100: a Sobol' design needs a power of two (the sequence is balanced at powers of two), e.g. 64 or 128".into(),
        ),
        (
            "[design]\nkind = \"sobol\"\nsamples = 8\n[design.parameters]\n\"noise.state\" = { range = [2e-3, 0] }\n".into(),
            "`design.parameters.\"noise.state\".range` = [0.002, 0.0] is reversed: give it as [0.0, 0.002] (lower bound first)".into(),
        ),
        (
            "[design]\nkind = \"sobol\"\nsamples = 8\n[design.parameters]\n\"noise.state\" = { range = [1e-3, 1e-3] }\n".into(),
            "`design.parameters.\"noise.state\".range` = [0.001, 0.001] is empty: the upper bound must be above the lower".into(),
        ),
        (
            "[design]\nkind = \"morris\"\ntrajectories = 4\n[design.parameters]\n\"noise.state\" = { range = [0, 1e-3], scale = \"log\" }\n".into(),
            "`design.parameters.\"noise.state\".range` = [0.0, 0.001] with scale = \"log\": both bounds must be > 0 (the range maps as lo*(hi/lo)^u)".into(),
        ),
        (
            format!("[design]\nkind = \"halton\"\nsamples = 8\n{two}"),
            "`design.kind` = \"halton\": unknown design; valid kinds: sobol, morris, lhs, random".into(),
        ),
        (
            "[design]\nkind = \"lhs\"\nsamples = 8\n[design.parameters]\n\"learner.trust_region\" = { range = [0, 1] }\n".into(),
            "`design.parameters.\"learner.trust_region\"` is both a design parameter and swept in the grid; a design varies it inside each grid cell: sweep it in one place".into(),
        ),
        (
            format!("[design]\nkind = \"lhs\"\nsamples = 8\n{two}[locate]\naxis = \"noise.state\"\n"),
            "a spec has a [design] or a [locate], not both: `gaitsweep locate` searches one axis within each grid cell, a design varies its parameters within each cell".into(),
        ),
        (
            "[design]\nkind = \"lhs\"\nsamples = 8\n[design.parameters]\n\"protocol.strides\" = { range = [100, 200] }\n".into(),
            "`protocol.strides` is both a design parameter and fixed in [set]; remove one".into(),
        ),
        (
            "[design]\nkind = \"random\"\nsamples = 8\n[design.parameters]\n\"learner.memory_length\" = { range = [20.5, 40] }\n".into(),
            "design parameter `learner.memory_length`: an integer setting, so its range [20.5, 40.0] needs whole numbers at both ends".into(),
        ),
        (
            "[design]\nkind = \"random\"\nsamples = 8\n[design.parameters]\n\"learner.internal_model\" = { range = [0, 1] }\n".into(),
            "design parameter `learner.internal_model`: `learner.internal_model` = 0.0: must be true or false".into(),
        ),
        (
            "[design]\nkind = \"random\"\nsamples = 8\n[design.parameters]\n\"learner.learning_rat\" = { range = [1e-5, 1e-3] }\n".into(),
            "design parameter `learner.learning_rat`: unknown setting `learner.learning_rat` (did you mean `learner.learning_rate`?)".into(),
        ),
        (
            "[design]\nkind = \"random\"\nsamples = 8\n[design.parameters]\n\"noise.state\" = { range = [-1, 1] }\n".into(),
            "design parameter `noise.state`: `noise.state` = -1: must be a finite number >= 0".into(),
        ),
    ];
    for (k, (design, want)) in cases.iter().enumerate() {
        let spec = spec(&d, &format!("e{k}"), design);
        for command in ["plan", "run"] {
            let out = d.join(format!("out{k}"));
            let o = gaitsweep(&[command, s(&spec), "--out", s(&out)][..if command == "plan" { 2 } else { 4 }]);
            assert_eq!(o.status.code(), Some(2), "{command} {design}: {}", stderr(&o));
            assert_eq!(stderr(&o).trim(), format!("error: {}: {want}", spec.display()), "{command} {design}");
            assert!(!out.exists(), "{command}: nothing written");
        }
    }
    let o = gaitsweep(&["plan", s(&spec(&d, "set", SOBOL)), "--set", "noise.motor_unresolved=1e-4"]);
    assert_eq!(
        stderr(&o).trim(),
        "error: --set noise.motor_unresolved=1e-4: `noise.motor_unresolved` is a design parameter; change its range \
         with design.parameters.noise.motor_unresolved={ range = [lo, hi] }"
    );
    let o = gaitsweep(&[
        "plan",
        s(&spec(&d, "set", SOBOL)),
        "--set",
        "design.parameters.noise.motor_unresolved={ range = [0, 2e-3] }",
    ]);
    ok(&o);
    assert!(stdout(&o).contains("noise.motor_unresolved in [0, 0.002]"), "{}", stdout(&o));
}

#[test]
fn report_writes_the_indices_of_each_measure_per_grid_cell_and_their_figures() {
    let d = scratch("design-report");
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec(&d, "rep", &SOBOL.replace("samples = 4", "samples = 16"))), "--out", s(&out)]));
    let o = gaitsweep(&["report", s(&out)]);
    ok(&o);
    let (t, meta) = read_parquet(&out.join("report/sensitivity.parquet")).unwrap();
    let names: Vec<&str> = t.columns.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "learner.trust_region",
            "measure",
            "parameter",
            "parameter_2",
            "S1",
            "S1_conf",
            "ST",
            "ST_conf",
            "S2",
            "S2_conf",
            "samples",
            "samples_dropped",
            "replicates_fallen",
            "replicates_failed",
            "replicates_undefined"
        ]
    );
    let Some(Column::Str(measures)) = t.get("measure") else { panic!() };
    let distinct: std::collections::BTreeSet<&str> = measures.iter().map(String::as_str).collect();
    assert_eq!(distinct, ["sla", "split.energy_reduction", "washout.sla_aftereffect"].into());
    // 2 cells x 3 measures x 2 parameters.
    assert_eq!(t.rows(), 12);
    let st = numbers(&t, "ST");
    let samples = numbers(&t, "samples");
    let rows_of = |m: &str| (0..t.rows()).filter(|&i| measures[i] == m).collect::<Vec<_>>();
    let dropped = numbers(&t, "samples_dropped");
    // Without the trust region some jobs fall (their samples are left out).
    let indexed = |i: usize| st[i].is_finite() && samples[i] >= 12.0 && samples[i] + dropped[i] == 16.0;
    assert!(rows_of("sla").iter().all(|&i| indexed(i)), "the split is walked: indices");
    assert!(
        rows_of("washout.sla_aftereffect").iter().all(|&i| st[i].is_nan() && samples[i] == 0.0 && dropped[i] == 16.0),
        "no washout in 300 strides"
    );
    assert!(
        meta.iter().any(|(k, v)| k == "gaitsweep.measures" && v.contains("sla = split.sla_late - split.sla_early"))
    );
    assert!(meta.iter().any(|(k, v)| k == "gaitsweep.bootstrap" && v == "100 resamples, conf_level 0.95, seed 23"));
    let figures: Vec<String> = files_under(&out.join("report/figures"))
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(figures.len(), 8, "sla and energy, two cells, svg and png: {figures:?}");
    for f in [
        "sobol_sla_trust_region=0.png",
        "sobol_sla_trust_region=0.25.svg",
        "sobol_split.energy_reduction_trust_region=0.25.png",
    ] {
        assert!(figures.iter().any(|g| g == f), "{f}: {figures:?}");
    }
    let md = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    assert!(
        md.contains("## sla (learner.trust_region = 0.25)") && md.contains("| parameter | S1 (95 %) | ST (95 %) |"),
        "{md}"
    );
    assert!(
        md.contains("\n## Figures\n\nSensitivity:\n\n- `figures/sobol_sla_trust_region=0.svg` (`.png`): Sobol' indices of sla (learner.trust_region = 0)"),
        "{md}"
    );
    assert!(
        stdout(&o).starts_with("sobol design of 64 rows over learner.exploration_std, noise.motor_unresolved\n"),
        "{}",
        stdout(&o)
    );
    // Asked measures, and the errors of the options.
    ok(&gaitsweep(&["report", s(&out), "--measure", "fell", "--measure", "split.sla_late"]));
    let (t, _) = read_parquet(&out.join("report/sensitivity.parquet")).unwrap();
    assert_eq!(t.rows(), 8);
    let o = gaitsweep(&["report", s(&out), "--measure", "split.sla_lat"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim(),
        "error: --measure split.sla_lat: not a numeric result column of the summary (did you mean `split.sla_late`?); \
         a measure is such a column, `sla` (the split's change of step length asymmetry) or `fell` (the share of a \
         row's replicates that fell)"
    );
    let o = gaitsweep(&["report", s(&out), "--noise", "noise.motor_unresolved"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--noise: ") && stderr(&o).contains("holds a [design] sweep"), "{}", stderr(&o));
    let o = gaitsweep(&["report", s(&out), "--where", "learner.trust_region=0.25"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--where: ") && stderr(&o).contains("holds a [design] sweep"), "{}", stderr(&o));
    let grid = d.join("grid");
    ok(&gaitsweep(&["run", s(&write(&d, "g.toml", &format!("name = \"g\"\n{BASE}"))), "--out", s(&grid)]));
    let o = gaitsweep(&["report", s(&grid), "--measure", "sla"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("holds a sweep without a [design]"), "{}", stderr(&o));
}

#[test]
fn a_morris_report_has_its_measures_and_an_lhs_report_says_why_it_has_none() {
    let d = scratch("design-morris");
    let morris = "[design]\nkind = \"morris\"\ntrajectories = 6\nlevels = 4\n[design.parameters]\n\
                  \"learner.exploration_std\" = { range = [1e-4, 4e-4] }\n\"learner.memory_length\" = { range = [20, 40] }\n";
    let out = d.join("m");
    ok(&gaitsweep(&["run", s(&spec(&d, "m", morris)), "--out", s(&out)]));
    let (t, _) = read_parquet(&out.join("summary.parquet")).unwrap();
    let memory = numbers(&t, "learner.memory_length");
    assert!(memory.iter().all(|m| m.fract() == 0.0 && (20.0..=40.0).contains(m)), "whole numbers in the range");
    assert!(memory.contains(&20.0) && memory.contains(&40.0), "both ends are levels");
    ok(&gaitsweep(&["report", s(&out), "--measure", "sla"]));
    let (t, _) = read_parquet(&out.join("report/sensitivity.parquet")).unwrap();
    let names: Vec<&str> = t.columns.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(&names[3..7], ["mu", "mu_star", "sigma", "mu_star_conf"]);
    assert_eq!(numbers(&t, "trajectories"), [6.0; 4]);
    let lhs = d.join("l");
    ok(&gaitsweep(&[
        "run",
        s(&spec(
            &d,
            "l",
            "[design]\nkind = \"lhs\"\nsamples = 5\n[design.parameters]\n\"learner.exploration_std\" = { range = [1e-4, 4e-4] }\n",
        )),
        "--out",
        s(&lhs),
    ]));
    let o = gaitsweep(&["report", s(&lhs)]);
    ok(&o);
    assert!(
        stdout(&o).contains("note: a lhs design: gaitsweep computes Sobol' indices of Sobol' designs"),
        "{}",
        stdout(&o)
    );
    assert!(!lhs.join("report/sensitivity.parquet").exists());
    assert!(lhs.join("report/report.md").exists());
}
