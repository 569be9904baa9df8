//! The `simulate` and `verify-reference` commands, end to end.

mod common;

use std::path::{Path, PathBuf};

use common::{gaitsweep, scratch, stderr};

fn reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference").join(name)
}

#[test]
fn simulate_json_has_the_promised_keys() {
    let o = gaitsweep(&["simulate", "--strides", "120", "--json", "--seed", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["strides"], 120);
    assert_eq!(v["fell"], false);
    assert!(v["wall_seconds"].as_f64().unwrap() > 0.0);
    assert!(v["us_per_stride"].as_f64().unwrap() > 0.0);
    assert_eq!(v["phases"].as_array().unwrap().len(), 4);
    // Same seed, same answer (apart from the clock).
    let o2 = gaitsweep(&["simulate", "--strides", "120", "--json", "--seed", "3"]);
    let v2: serde_json::Value = serde_json::from_slice(&o2.stdout).unwrap();
    assert_eq!(v["phases"], v2["phases"]);
}

#[test]
fn simulate_human_summary_and_a_fall() {
    let o = gaitsweep(&["simulate", "--strides", "50"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("walked 50 of 50 strides, did not fall") && out.contains("µs per stride"), "{out}");
    // A push-off angle behind the body: the first step never pushes off and
    // the body reaches the ground.
    let o = gaitsweep(&["simulate", "--strides", "50", "--json", "--set", "learner.initial_set_points.0=-0.1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fell"], true);
    assert_eq!(v["fall"]["stride"], 1);
    assert_eq!(v["fall"]["reason"], "below_foot");
    assert_eq!(v["strides"], 0);
}

#[test]
fn simulate_writes_a_typed_trace_with_the_config() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let d = scratch("trace");
    let path = d.join("t.parquet");
    let o = gaitsweep(&[
        "simulate",
        "--strides",
        "40",
        "--set",
        "learner.learning_rate=3e-4",
        "--trace",
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    let md = r.metadata().file_metadata();
    assert_eq!(md.num_rows(), 40);
    let kv = md.key_value_metadata().unwrap();
    let toml_text = kv.iter().find(|e| e.key == "gaitsweep.config").unwrap().value.clone().unwrap();
    let c: gaitsweep::config::Config = toml::from_str(&toml_text).unwrap();
    assert_eq!(c.learner.learning_rate, 3e-4);
    let schema = md.schema_descr();
    let names: Vec<_> = schema.columns().iter().map(|c| c.name().to_string()).collect();
    for want in [
        "stride",
        "p_tried_1",
        "objective_measured",
        "step_length_asymmetry",
        "gradient_norm",
        "memory_weight",
        "fit_failed",
    ] {
        assert!(names.iter().any(|n| n == want), "missing {want}");
    }
}

#[test]
fn bad_input_is_a_clear_error_with_exit_code_2_and_no_output() {
    let d = scratch("bad");
    let trace = d.join("t.parquet");
    let t = trace.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--set", "learner.learning_rat=1"], "did you mean `learner.learning_rate`"),
        (vec!["--set", "noise.energy_additive=-1"], "`noise.energy_additive` = -1: must be a finite number >= 0"),
        (vec!["--set", "learner.memory_length=5"], "must be at least 13"),
        (vec!["--set", "learner.learning_rate"], "expected PATH=VALUE"),
        (vec!["--set", "learner.learning_rate=fast"], "is not a number or boolean"),
        (vec!["--preset", "nope"], "unknown preset `nope` (valid: reference, seed2021)"),
        (vec!["--protocol", "nope"], "unknown protocol `nope`"),
        (vec!["--strides", "0"], "--strides must be at least 1"),
    ];
    for (args, want) in cases {
        let mut all = vec!["simulate", "--trace", t];
        all.extend(args.iter());
        let o = gaitsweep(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!trace.exists());
    }
    // A config file with an unknown key: named with its line.
    let cfg = d.join("c.toml");
    std::fs::write(&cfg, "[learner]\nlearning_rate = 1e-4\nexploration = 0.1\n").unwrap();
    let o = gaitsweep(&["simulate", "--config", cfg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("c.toml") && e.contains("line 3") && e.contains("exploration"), "{e}");
    // Malformed TOML.
    std::fs::write(&cfg, "[learner\n").unwrap();
    let o = gaitsweep(&["simulate", "--config", cfg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("line 1"), "{}", stderr(&o));
    // A trace in a folder that does not exist.
    let o = gaitsweep(&["simulate", "--trace", d.join("no/such/t.parquet").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("does not exist"));
}

#[test]
fn verify_reference_passes_on_the_golden_cases() {
    for name in ["stride_map.csv", "learn_split_default.csv"] {
        let o = gaitsweep(&["verify-reference", reference(name).to_str().unwrap()]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{name}: {out}{}", stderr(&o));
        assert!(out.trim_end().ends_with("PASS"));
        assert!(out.contains("p_tried1") || out.contains("theta_end1"));
    }
}

/// Copies a golden case into `dir` with edits to its csv and sidecar.
fn edited_case(
    dir: &Path,
    name: &str,
    csv_edit: impl Fn(&str) -> String,
    toml_edit: impl Fn(&str) -> String,
) -> PathBuf {
    let csv = std::fs::read_to_string(reference(name)).unwrap();
    let side = std::fs::read_to_string(reference(name).with_extension("toml")).unwrap();
    let out = dir.join(name);
    std::fs::write(&out, csv_edit(&csv)).unwrap();
    std::fs::write(out.with_extension("toml"), toml_edit(&side)).unwrap();
    out
}

#[test]
fn verify_reference_works_on_other_files_in_the_format_and_can_fail() {
    let d = scratch("verify");
    // A shorter learning run with tighter tolerances on one column still passes.
    let keep_rows = |s: &str| s.lines().take(101).collect::<Vec<_>>().join("\n") + "\n";
    let short = edited_case(&d, "learn_split_default.csv", keep_rows, |t| {
        t.replace("strides = 230", "strides = 100")
            .replace("\"emet*\" = { absolute = 1e-6 }", "\"emet*\" = { absolute = 1e-7 }")
    });
    let o = gaitsweep(&["verify-reference", short.to_str().unwrap()]);
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("100 rows"));

    // A stride map whose recorded outputs were perturbed fails, naming the column.
    let d2 = scratch("verify2");
    let perturb = |s: &str| {
        let mut lines: Vec<String> = s.lines().map(str::to_string).collect();
        let header: Vec<&str> = lines[0].split(',').collect();
        let j = header.iter().position(|h| *h == "t_end").unwrap();
        let mut cells: Vec<String> = lines[2].split(',').map(str::to_string).collect();
        let v: f64 = cells[j].parse().unwrap();
        cells[j] = format!("{}", v + 1e-6);
        lines[2] = cells.join(",");
        lines.join("\n") + "\n"
    };
    let bad = edited_case(&d2, "stride_map.csv", perturb, |t| t.to_string());
    let o = gaitsweep(&["verify-reference", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.lines().any(|l| l.starts_with("t_end") && l.ends_with("FAIL")), "{out}");

    // A fall the reference did not have: mark a walking row as fallen.
    let d3 = scratch("verify3");
    let mark_fell = |s: &str| {
        let mut lines: Vec<String> = s.lines().map(str::to_string).collect();
        let l = lines[2].clone();
        lines[2] = format!("{},1", l.rsplit_once(',').unwrap().0);
        lines.join("\n") + "\n"
    };
    let bad = edited_case(&d3, "stride_map.csv", mark_fell, |t| t.to_string());
    let o = gaitsweep(&["verify-reference", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("rows where only one side fell: [2]"));

    // A sidecar with an unknown setting is bad input.
    let d4 = scratch("verify4");
    let bad = edited_case(&d4, "stride_map.csv", |s| s.to_string(), |t| t.replace("[noise]", "[noise]\nvelocty = 0.0"));
    let o = gaitsweep(&["verify-reference", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("noise.velocty") && stderr(&o).contains("noise.velocity"), "{}", stderr(&o));
}
