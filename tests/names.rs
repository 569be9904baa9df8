//! Settings whose value is a name (`learner.model_update`, the protocol,
//! the preset) take the name in a configuration file, in `--set` (bare or
//! quoted) and as a sweep axis, whose summary column is then a string
//! column; numeric codes keep their numeric column; a protocol axis builds
//! each job from its protocol, with the union of the protocols' columns.

mod common;

use common::*;
use gaitsweep::export::{Column, read_parquet};

/// A sweep's summary.
fn summary(dir: &std::path::Path) -> gaitsweep::export::Table {
    read_parquet(&dir.join("summary.parquet")).unwrap().0
}

fn strings(t: &gaitsweep::export::Table, c: &str) -> Vec<String> {
    match t.get(c) {
        Some(Column::Str(v)) => v.clone(),
        other => panic!("{c}: not a string column: {other:?}"),
    }
}

/// A short classic split: 300 strides.
const SHORT: &str = r#"
seed = 3
[base]
preset = "reference"
protocol = "classic-split"
[set]
"protocol.strides" = 300
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 20.0
"#;

#[test]
fn a_model_update_is_named_in_set_in_a_config_file_and_refused_with_the_valid_names() {
    let d = scratch("names-simulate");
    for set in ["learner.model_update=rls", "learner.model_update=\"nlms\"", "learner.model_update=2"] {
        ok(&gaitsweep(&["simulate", "--set", set, "--strides", "40", "--json"]));
    }
    let config = write(&d, "c.toml", "[learner]\nmodel_update = \"rls\"\n");
    ok(&gaitsweep(&["simulate", "--config", s(&config), "--strides", "40"]));
    let o = gaitsweep(&["simulate", "--set", "learner.model_update=lms", "--strides", "40"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim(),
        "error: `learner.model_update` = \"lms\": unknown name; valid: window, rls, nlms (or their codes 0 to 2)"
    );
    let o = gaitsweep(&["simulate", "--set", "learner.learning_rate=fast", "--strides", "40"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`learner.learning_rate` = fast: `fast` is not a number or boolean"), "{}", stderr(&o));
}

#[test]
fn a_name_axis_has_a_string_column_and_a_code_axis_keeps_its_integer_column() {
    let d = scratch("names-axis");
    let spec =
        write(&d, "n.toml", &format!("name = \"n\"{SHORT}[grid]\n\"learner.model_update\" = [\"window\", \"rls\"]\n"));
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&d.join("n"))]));
    let t = summary(&d.join("n"));
    let mut names = strings(&t, "learner.model_update");
    names.sort();
    assert_eq!(names, ["rls", "window"]);
    let codes = write(&d, "c.toml", &format!("name = \"c\"{SHORT}[grid]\n\"learner.model_update\" = [0, 1]\n"));
    ok(&gaitsweep(&["run", s(&codes), "--out", s(&d.join("c"))]));
    let t = summary(&d.join("c"));
    assert!(matches!(t.get("learner.model_update"), Some(Column::OptI64(_))), "a code axis stays an integer column");
    // The same jobs either way: names and codes configure the same learner.
    let value = |t: &gaitsweep::export::Table, c: &str| {
        t.numbers(c).unwrap().iter().map(|x| x.to_bits()).collect::<std::collections::BTreeSet<_>>()
    };
    assert_eq!(value(&summary(&d.join("n")), "split.sla_late"), value(&t, "split.sla_late"));
    // `--set` of a sweep takes the name, bare or quoted.
    let fixed = write(&d, "f.toml", &format!("name = \"f\"{SHORT}"));
    for set in ["learner.model_update=rls", "learner.model_update=\"rls\""] {
        let o = gaitsweep(&["plan", s(&fixed), "--set", set]);
        ok(&o);
    }
    let mixed =
        write(&d, "m.toml", &format!("name = \"m\"{SHORT}[grid]\n\"learner.model_update\" = [\"window\", 1]\n"));
    let o = gaitsweep(&["run", s(&mixed), "--out", s(&d.join("m"))]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim(),
        format!(
            "error: {}: axis `learner.model_update`: \"window\" and 1 are not the same kind of value (a name and a \
             number); give every value of the axis the same way, all names or all codes",
            mixed.display()
        )
    );
    assert!(!d.join("m").exists(), "nothing written");
    let bad =
        write(&d, "b.toml", &format!("name = \"b\"{SHORT}[grid]\n\"learner.model_update\" = [\"window\", \"lms\"]\n"));
    let o = gaitsweep(&["plan", s(&bad)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(
            "axis `learner.model_update`: `learner.model_update` = \"lms\": unknown name; valid: window, rls, nlms"
        ),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_protocol_axis_builds_each_job_from_its_protocol_with_the_union_of_their_columns() {
    let d = scratch("names-protocol");
    let text =
        format!("name = \"p\"\nreplicates = 2{SHORT}[grid]\n\"protocol\" = [\"classic-split\", \"split-savings\"]\n");
    let spec = write(&d, "p.toml", &text);
    let out = d.join("p");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    let t = summary(&out);
    let protocols = strings(&t, "protocol");
    assert_eq!(protocols.iter().filter(|p| *p == "split-savings").count(), 2);
    // [set] applies to every protocol: 300 strides each.
    assert!(t.numbers("strides_requested").unwrap().iter().all(|s| *s == 300.0));
    let split = t.numbers("split.energy_early").unwrap();
    let split1 = t.numbers("split1.energy_early").unwrap();
    for (i, p) in protocols.iter().enumerate() {
        let (own, other) = if p == "classic-split" { (split[i], split1[i]) } else { (split1[i], split[i]) };
        assert!(own.is_finite() && other.is_nan(), "{p}: its own split phase has values, the other's is null");
    }
    let names: Vec<String> = t.columns.iter().map(|(n, _)| n.clone()).collect();
    let at = |n: &str| names.iter().position(|c| c == n).unwrap();
    assert!(at("tied.sta_late") < at("split1.energy_early") && at("washout.sta_late") < at("split2.energy_early"));
    // The same bytes from shards and a merge: the manifest holds both protocols' configurations.
    let sharded = d.join("sharded");
    for shard in ["1/3", "2/3", "3/3"] {
        ok(&gaitsweep(&["run", s(&spec), "--out", s(&sharded), "--shard", shard]));
    }
    ok(&gaitsweep(&["merge", s(&sharded)]));
    assert!(bytes(&sharded.join("summary.parquet")) == bytes(&out.join("summary.parquet")));
    // A grid report keeps the names: one row per protocol.
    ok(&gaitsweep(&["report", s(&out)]));
    let agg = std::fs::read_to_string(out.join("report/aggregate.csv")).unwrap();
    assert!(
        agg.lines().nth(1).unwrap().starts_with("classic-split,")
            && agg.lines().nth(2).unwrap().starts_with("split-savings,"),
        "{agg}"
    );
    let bad = write(&d, "b.toml", &text.replace("\"split-savings\"", "\"savings\""));
    let o = gaitsweep(&["run", s(&bad), "--out", s(&d.join("b"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(&format!(
            "{}: axis `protocol`: unknown protocol `savings`: not a built-in (classic-split, split-savings,",
            bad.display()
        )),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("b").exists(), "nothing written");
}

#[test]
fn a_preset_axis_and_a_set_preset_compose_the_base_from_that_preset() {
    let d = scratch("names-preset");
    let spec = write(&d, "p.toml", &format!("name = \"p\"{SHORT}[grid]\n\"preset\" = [\"reference\", \"seed2021\"]\n"));
    let out = d.join("p");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    let t = summary(&out);
    let presets = strings(&t, "preset");
    let late = t.numbers("split.sla_late").unwrap();
    let i = presets.iter().position(|p| p == "seed2021").unwrap();
    assert_ne!(late[i].to_bits(), late[1 - i].to_bits(), "the presets' learners differ");
    let plain = write(&d, "q.toml", &format!("name = \"q\"{SHORT}"));
    let q = d.join("q");
    ok(&gaitsweep(&["run", s(&plain), "--out", s(&q), "--set", "preset=seed2021"]));
    let manifest = std::fs::read_to_string(q.join("manifest.json")).unwrap();
    assert!(manifest.contains("toward_memory_rate = 0.0"), "the base is seed2021's");
    let t = summary(&q);
    assert_eq!(t.numbers("split.sla_late").unwrap()[0].to_bits(), late[i].to_bits(), "the axis's seed2021 job");
    let o = gaitsweep(&["run", s(&plain), "--out", s(&d.join("x")), "--set", "preset=seed2020"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim(),
        format!("error: {}: base.preset: unknown preset `seed2020` (valid: reference, seed2021)", plain.display())
    );
}
