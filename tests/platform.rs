//! Determinism across machines (docs/guide/src/determinism.md): results of two platforms never
//! mix unnoticed, and one job's summary bits are pinned, so that a platform
//! that computes other bits fails here.

mod common;

use std::path::Path;

use common::*;
use gaitsweep::export::{Column, read_parquet};
use gaitsweep::platform::Platform;
use sha2::{Digest, Sha256};

/// Replaces the fingerprint in `DIR/manifest.json`, as a run on another platform would have left it.
fn change_manifest_fingerprint(dir: &Path) -> Platform {
    let path = dir.join("manifest.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut other: Platform = serde_json::from_value(v["platform"].clone()).unwrap();
    assert_eq!(other, *Platform::current());
    other.fingerprint = "0123456789abcdef".repeat(4);
    v["platform"] = serde_json::to_value(&other).unwrap();
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    other
}

const SPEC: &str = r#"
name = "platforms"
replicates = 2
seed = 5

[base]
preset = "reference"
protocol = "classic-split"

[set]
"protocol.strides" = 60
"protocol.phases.0.duration" = 20.0
"protocol.phases.1.duration" = 15.0

[grid]
"learner.learning_rate" = [5e-5, 1e-4]
"#;

#[test]
fn a_changed_fingerprint_in_the_manifest_is_refused_by_run_and_merge_with_exit_2() {
    let d = scratch("platform-refused");
    let spec = write(&d, "p.toml", SPEC);
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out), "--shard", "1/2"]));
    let other = change_manifest_fingerprint(&out);
    let here = Platform::current();

    let o = gaitsweep(&["run", s(&spec), "--out", s(&out), "--shard", "2/2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let want = format!(
        "error: {}: results of two platforms ({}: {other}; {}",
        out.display(),
        out.join("manifest.json").display(),
        out.join("parts").display()
    );
    assert!(stderr(&o).starts_with(&want), "{}\nwanted {want}", stderr(&o));
    assert!(stderr(&o).contains(&format!(": {here}); a merge would mix")), "{}", stderr(&o));
    assert!(!out.join("summary.parquet").exists());

    let o = gaitsweep(&["merge", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).starts_with(&want), "{}", stderr(&o));
    assert!(stderr(&o).contains("or run it anew with --fresh"), "{}", stderr(&o));
    assert!(!out.join("summary.parquet").exists());

    // --fresh discards the other platform's results and starts over here.
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out), "--fresh"]));
    let (_, meta) = read_parquet(&out.join("summary.parquet")).unwrap();
    let platforms = meta.iter().find(|(k, _)| k == "gaitsweep.platforms").map(|(_, v)| v.clone()).unwrap();
    assert_eq!(platforms, serde_json::to_string(&[here]).unwrap());
}

#[test]
fn parts_of_two_fingerprints_are_never_merged() {
    let d = scratch("platform-parts");
    let spec = write(&d, "p.toml", SPEC);
    let (a, b) = (d.join("a"), d.join("b"));
    // Shard 1 here; shard 2 "elsewhere": in another folder whose parts then
    // say another fingerprint, copied in as a cluster's scratch folders are.
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&a), "--shard", "1/2"]));
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&b), "--shard", "2/2"]));
    let other = Platform { fingerprint: "f".repeat(64), ..Platform::current().clone() };
    for e in std::fs::read_dir(b.join("parts")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "parquet") {
            let (table, mut meta) = read_parquet(&p).unwrap();
            for kv in meta.iter_mut().filter(|(k, _)| k == "gaitsweep.platform") {
                kv.1 = other.to_json();
            }
            let copy = a.join("parts").join(p.file_name().unwrap());
            gaitsweep::export::write_parquet(&copy, &table, &meta).unwrap();
        }
    }
    let o = gaitsweep(&["merge", s(&a)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!(": {other}); a merge would mix")), "{}", stderr(&o));
    assert!(!a.join("summary.parquet").exists());
    // Each folder alone merges, and says which platform computed it.
    ok(&gaitsweep(&["merge", s(&b)]));
    let (_, meta) = read_parquet(&b.join("summary.parquet")).unwrap();
    let fingerprint = meta.iter().find(|(k, _)| k == "gaitsweep.fingerprint").map(|(_, v)| v.as_str());
    assert_eq!(fingerprint, Some(Platform::current().fingerprint.as_str()));
}

/// SHA-256 over every value of a table, column by column, bits for floats.
fn table_hash(path: &Path) -> String {
    let (t, _) = read_parquet(path).unwrap();
    let mut h = Sha256::new();
    for (name, c) in &t.columns {
        h.update(name.as_bytes());
        match c {
            Column::F64(v) => v.iter().for_each(|x| h.update(x.to_bits().to_le_bytes())),
            Column::OptI64(v) => v.iter().for_each(|x| h.update(format!("{x:?}").as_bytes())),
            Column::OptBool(v) => v.iter().for_each(|x| h.update(format!("{x:?}").as_bytes())),
            Column::Str(v) => v.iter().for_each(|x| h.update(format!("{x:?}").as_bytes())),
            other => panic!("{name}: unexpected column {other:?}"),
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Short jobs through every transcendental path of the model: learning on
/// classic-split with every noise channel on and a logspace axis; the
/// state-dependent exoskeleton (quadrature); the time-periodic pulse (the
/// Dormand–Prince integrator) with the learner's phase inputs.
const PINNED: [(&str, &str); 3] = [
    (
        r#"
name = "pin-split"
seed = 13
[base]
preset = "reference"
protocol = "classic-split"
[set]
"protocol.strides" = 300
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 30.0
"noise.velocity" = 0.001
"noise.energy_additive" = 1e-5
"noise.state" = 1e-4
"noise.motor_unresolved" = 1e-4
[grid]
"learner.learning_rate" = { logspace = [3e-5, 2e-4, 2] }
"#,
        "52e1acd43d988eb2436b538d953977dba062adb59dc13cbcea4d90c7835f8c7f",
    ),
    (
        r#"
name = "pin-exo"
seed = 17
[base]
preset = "reference"
protocol = "exoskeleton"
[set]
"protocol.strides" = 150
"exo.magnitude" = 0.2
"#,
        "0fb3f3ddb485ad0ede4d4e02e2b6e609c95b0341729a19866179d6843c395bb9",
    ),
    (
        r#"
name = "pin-pulse"
seed = 19
[base]
preset = "reference"
protocol = "periodic-exo"
[set]
"protocol.strides" = 150
"protocol.phases.0.duration" = 30.0
"periodic_exo.magnitude" = 0.1
"learner.phase_input" = true
"#,
        "db70e4b8e46e47ce44e16597d8cfc1131f884dcb1f4a77c86813085defb4392d",
    ),
];

#[test]
fn the_summary_bits_of_short_jobs_are_pinned() {
    let d = scratch("platform-pinned");
    let mut got = Vec::new();
    for (i, (spec, want)) in PINNED.iter().enumerate() {
        let path = write(&d, &format!("pin{i}.toml"), spec);
        let out = d.join(format!("pin{i}"));
        ok(&gaitsweep(&["run", s(&path), "--out", s(&out)]));
        let hash = table_hash(&out.join("summary.parquet"));
        got.push((hash.clone(), *want));
    }
    let differ: Vec<String> = got
        .iter()
        .enumerate()
        .filter(|(_, (g, w))| g != w)
        .map(|(i, (g, w))| format!("job {i}: {g} (pinned {w})"))
        .collect();
    assert!(
        differ.is_empty(),
        "this platform ({}) computes other summary bits than the pinned ones:\n{}\n\
         If the model changed on purpose, pin the new hashes; if not, results from here must not be mixed with \
         results from the platform that pinned them (docs/guide/src/determinism.md).",
        Platform::current(),
        differ.join("\n")
    );
}
