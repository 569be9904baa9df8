//! `gaitsweep report` on a synthetic summary with known answers, and on a
//! real sweep with traces (figures produced).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;
use gaitsweep::export::{Column, read_parquet, write_parquet};
use gaitsweep::sweep::store::{Manifest, Store};
use gaitsweep::sweep::{Cell, ColumnKind, ColumnSpec, rows_to_table};

/// The noise levels of the synthetic sweep.
const LEVELS: [f64; 6] = [0.0, 0.25, 0.5, 1.0, 2.0, 4.0];

/// A summary where learning (split.sla_late - split.sla_early) is
/// `L0(alpha) / (1 + (k / c(alpha))^2)` with replicate offsets that cancel:
/// relative learning is exactly 1/2 at k = c(alpha). Every job has `status`.
fn synthetic(dir: &Path, levels: &[f64], status: &str) {
    synthetic_over(dir, levels, &|_, _, _| status, &[]);
}

/// [`synthetic`] with each job's status by (rate index, noise level, replicate).
fn synthetic_with<'a>(dir: &Path, levels: &[f64], status_of: &dyn Fn(usize, f64, i64) -> &'a str) {
    synthetic_over(dir, levels, status_of, &[]);
}

/// [`synthetic_with`], crossed with a swept `learner.memory_length` of `lengths`
/// (none if empty): every length has the same learning.
fn synthetic_over<'a>(dir: &Path, levels: &[f64], status_of: &dyn Fn(usize, f64, i64) -> &'a str, lengths: &[f64]) {
    let mut schema = vec![
        ColumnSpec::new("job_id", ColumnKind::Str),
        ColumnSpec::new("replicate", ColumnKind::I64),
        ColumnSpec::new("seed", ColumnKind::I64),
        ColumnSpec::new("learner.learning_rate", ColumnKind::F64),
        ColumnSpec::new("noise.motor_unresolved", ColumnKind::F64),
        ColumnSpec::new("noise.motor_unresolved/learner.exploration_std", ColumnKind::F64),
        ColumnSpec::new("status", ColumnKind::Str),
        ColumnSpec::new("status_stride", ColumnKind::I64),
        ColumnSpec::new("status_reason", ColumnKind::Str),
        ColumnSpec::new("fell", ColumnKind::Bool),
        ColumnSpec::new("split.sla_early", ColumnKind::F64),
        ColumnSpec::new("split.sla_late", ColumnKind::F64),
        ColumnSpec::new("split.energy_reduction", ColumnKind::F64),
        ColumnSpec::new("split.sla_tau", ColumnKind::F64),
    ];
    if !lengths.is_empty() {
        schema.insert(3, ColumnSpec::new("learner.memory_length", ColumnKind::F64));
    }
    let rates = [1e-5, 1e-4];
    let half_at: [f64; 2] = [2.0, 0.5]; // c(alpha)
    let mut rows = Vec::new();
    for &length in if lengths.is_empty() { &[f64::NAN][..] } else { lengths } {
        for (ri, &rate) in rates.iter().enumerate() {
            for &k in levels {
                for rep in 0..3 {
                    let l0 = 0.2 * (ri + 1) as f64;
                    let rel = 1.0 / (1.0 + (k / half_at[ri]).powi(2));
                    // Replicates scale the learning by 0.9, 1.0, 1.1: the paired ratio stays exact.
                    let learning = l0 * rel * (0.9 + 0.1 * rep as f64);
                    let id = format!("{length}{ri}{k}{rep}");
                    let status = status_of(ri, k, rep);
                    let mut row = vec![
                        Cell::Str(id),
                        Cell::I64(rep),
                        Cell::I64(7),
                        Cell::F64(rate),
                        Cell::F64(k * 2e-4),
                        Cell::F64(k),
                        Cell::Str(status.into()),
                        Cell::Null,
                        Cell::Str(String::new()),
                        Cell::Bool(status == "fell"),
                        Cell::F64(-0.15),
                        Cell::F64(-0.15 + learning),
                        Cell::F64(0.05 * rel),
                        Cell::F64(500.0),
                    ];
                    if !lengths.is_empty() {
                        row.insert(3, Cell::F64(length));
                    }
                    rows.push(row);
                }
            }
        }
    }
    let store = Store::new(dir);
    store.create().unwrap();
    let m = Manifest {
        format: gaitsweep::sweep::store::FORMAT,
        name: "synthetic".into(),
        identity: "x".into(),
        spec: "name = \"synthetic\"\n".into(),
        spec_path: "synthetic.toml".into(),
        overrides: vec![],
        base_config: gaitsweep::config::Config::default().to_toml(),
        jobs: rows.len(),
        schema: schema.clone(),
        version: "0".into(),
        git_revision: "x".into(),
    };
    store.write_manifest(&m).unwrap();
    write_parquet(&store.summary_path(), &rows_to_table(&schema, &rows), &[]).unwrap();
}

#[test]
fn the_report_recovers_known_half_levels_and_confidence_intervals() {
    let d = scratch("report-synthetic");
    synthetic(&d, &LEVELS, "ok");
    let o = gaitsweep(&["report", s(&d)]);
    ok(&o);
    let out = stdout(&o);
    assert!(out.contains("unresolved noise axis: noise.motor_unresolved/learner.exploration_std"), "{out}");
    // The half levels are exactly the c(alpha) of the construction.
    assert!(out.contains("sla     learner.learning_rate=1e-5: learning halves at noise 2 "), "{out}");
    assert!(out.contains("sla     learner.learning_rate=1e-4: learning halves at noise 0.5 "), "{out}");
    assert!(out.contains("energy  learner.learning_rate=1e-4: learning halves at noise 0.5 "), "{out}");
    let (agg, _) = read_parquet(&d.join("report/aggregate.parquet")).unwrap();
    assert_eq!(agg.rows(), 12);
    let rate = agg.numbers("learner.learning_rate").unwrap();
    let k = agg.numbers("noise.motor_unresolved/learner.exploration_std").unwrap();
    let mean = agg.numbers("learning_sla.mean").unwrap();
    let ci = agg.numbers("learning_sla.ci95").unwrap();
    let rel = agg.numbers("learning_sla_rel.mean").unwrap();
    let rel_ci = agg.numbers("learning_sla_rel.ci95").unwrap();
    let i = (0..12).find(|&i| rate[i] == 1e-5 && k[i] == 0.0).unwrap();
    // 0.2 x (0.9, 1.0, 1.1): mean 0.2, sd 0.02, t(0.975, 2) = 4.3027.
    assert!((mean[i] - 0.2).abs() < 1e-12);
    assert!((ci[i] - 4.302_652_729_7 * 0.02 / 3f64.sqrt()).abs() < 1e-6, "{}", ci[i]);
    let j = (0..12).find(|&i| rate[i] == 1e-4 && k[i] == 1.0).unwrap();
    assert!((rel[j] - 0.2).abs() < 1e-12 && rel_ci[j].abs() < 1e-12, "{} {}", rel[j], rel_ci[j]);
    // Tables in both formats; the CSV has the same rows.
    let csv = std::fs::read_to_string(d.join("report/aggregate.csv")).unwrap();
    assert_eq!(csv.lines().count(), 13);
    let (b, _) = read_parquet(&d.join("report/breakdown.parquet")).unwrap();
    assert_eq!(b.rows(), 4);
    match b.get("measure") {
        Some(Column::Str(v)) => assert_eq!(v.iter().filter(|m| *m == "sla").count(), 2),
        _ => panic!("no measure column"),
    }
    let svg = |f: &str| std::fs::read_to_string(d.join(format!("report/figures/{f}.svg"))).unwrap();
    // Every point has its 3 replicates, and the colour scale of relative learning is 0..1.
    assert!(
        svg("breakdown_sla").contains("mean ± 95 % CI of 3 replicates per point; 0 of 36 jobs in this figure fell")
    );
    assert!(!svg("breakdown_sla").contains("every replicate fell"));
    // One combination of the other axes: the figures are named by kind and measure alone.
    for f in ["breakdown_sla", "heatmap_sla", "breakdown_energy", "heatmap_energy"] {
        for ext in ["svg", "png"] {
            let p = d.join(format!("report/figures/{f}.{ext}"));
            assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{}", p.display());
        }
    }
    assert!(std::fs::read_to_string(d.join("report/report.md")).unwrap().contains("half-learning noise level"));
    let csv = std::fs::read_to_string(d.join("report/breakdown.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",beyond_tested_levels,status,status_reason"), "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.ends_with(",false,halves,")), "{csv}");
}

#[test]
fn every_panel_is_drawn_and_named_by_its_values() {
    let d = scratch("report-panels");
    let lengths: Vec<f64> = (1..=10).map(|k| 10.0 * k as f64).collect();
    synthetic_over(&d, &LEVELS, &|_, _, _| "ok", &lengths);
    ok(&gaitsweep(&["report", s(&d)]));
    let md = std::fs::read_to_string(d.join("report/report.md")).unwrap();
    let mut drawn: Vec<String> = (std::fs::read_dir(d.join("report/figures")).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    drawn.sort();
    let mut want = Vec::new();
    for kind in ["breakdown", "heatmap"] {
        for measure in ["sla", "energy"] {
            for l in &lengths {
                let stem = format!("{kind}_{measure}_memory_length={l}");
                assert!(md.contains(&format!("- `figures/{stem}.svg` (`.png`): ")), "{stem} is in the index: {md}");
                want.extend([format!("{stem}.png"), format!("{stem}.svg")]);
            }
        }
    }
    want.sort();
    assert_eq!(drawn, want, "every panel, named by its value, and nothing else");
    let line = md.lines().find(|l| l.starts_with("- `figures/breakdown_sla_memory_length=30.svg`")).unwrap();
    assert!(line.ends_with("memory_length = 30; 3 replicates per point"), "{line}");
    assert!(md.contains("\n## Figures\n\nBreakdown:\n\n") && !md.contains("Not drawn"), "{md}");
}

/// The figures' file names in `dir/report/figures`, sorted.
fn figure_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = (std::fs::read_dir(dir.join("report/figures")).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn where_chooses_the_panels_and_bad_where_writes_nothing() {
    let d = scratch("report-where");
    let lengths: Vec<f64> = (1..=10).map(|k| 10.0 * k as f64).collect();
    synthetic_over(&d, &LEVELS, &|_, _, _| "ok", &lengths);
    ok(&gaitsweep(&["report", s(&d), "--where", "learner.memory_length=[20, 30]"]));
    let mut want = Vec::new();
    for kind in ["breakdown", "heatmap"] {
        for measure in ["energy", "sla"] {
            for l in [20, 30] {
                want.extend(["png", "svg"].map(|ext| format!("{kind}_{measure}_memory_length={l}.{ext}")));
            }
        }
    }
    want.sort();
    assert_eq!(figure_files(&d), want, "the chosen panels, named as among all");
    let md = std::fs::read_to_string(d.join("report/report.md")).unwrap();
    assert!(
        md.contains("Note: --where learner.memory_length = 20 or 30: the figures draw the chosen panels; the tables hold every cell"),
        "{md}"
    );
    let (agg, _) = read_parquet(&d.join("report/aggregate.parquet")).unwrap();
    assert_eq!(agg.rows(), 120, "the tables stay whole");
    // A condition on the learning rate, an axis the figures plot along: its series and rows only.
    ok(&gaitsweep(&["report", s(&d), "--where", "learner.memory_length=10", "--where", "learner.learning_rate=1e-4"]));
    let svg = std::fs::read_to_string(d.join("report/figures/breakdown_sla_memory_length=10.svg")).unwrap();
    assert!(svg.contains("α = 1e-4") && !svg.contains("α = 1e-5"), "only the chosen rate is drawn");
    assert_eq!(figure_files(&d).len(), 8);
    // A bad condition: exit 2, the message, and the report as it was.
    let before: Vec<(PathBuf, Vec<u8>)> = files_under(&d).into_iter().map(|p| (p.clone(), bytes(&p))).collect();
    for (arg, says) in [
        (
            "learner.memory_length=7",
            "--where learner.memory_length=7: no job has this value (its values: 10, 20, 30, 40, 50, 60, 70, 80, 90, 100)",
        ),
        (
            "learner.memory_lenght=10",
            "--where learner.memory_lenght=...: not a swept column (did you mean `learner.memory_length`?)",
        ),
        ("replicate=1", "--where replicate=...: every figure averages the replicates"),
    ] {
        let o = gaitsweep(&["report", s(&d), "--where", arg]);
        assert_eq!(o.status.code(), Some(2), "{arg}");
        assert!(stderr(&o).contains(says), "{arg}: {}", stderr(&o));
        let after: Vec<(PathBuf, Vec<u8>)> = files_under(&d).into_iter().map(|p| (p.clone(), bytes(&p))).collect();
        assert!(before == after, "{arg}: nothing written");
    }
}

#[test]
fn refusals_write_nothing() {
    let d = scratch("report-refusals");
    synthetic(&d, &LEVELS, "ok");
    for (args, message) in [
        (["--noise", "noise.nope"], "--noise noise.nope: not a swept column (swept: learner.learning_rate, "),
        (["--rate", "learner.rate"], "--rate learner.rate: not a swept column (swept: learner.learning_rate, "),
        (["--curve", "seed=7"], "--curve seed=...: not a swept column (swept: learner.learning_rate, "),
    ] {
        let o = gaitsweep(&["report", s(&d), args[0], args[1]]);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(message), "{}", stderr(&o));
        assert!(!d.join("report").exists(), "{args:?} left a report folder");
    }
}

#[test]
fn a_report_that_cannot_be_written_is_an_io_failure() {
    let d = scratch("report-unwritable");
    synthetic(&d, &LEVELS, "ok");
    // A file where the report folder goes: refused by name before anything is computed.
    std::fs::write(d.join("report"), b"x").unwrap();
    let o = gaitsweep(&["report", s(&d)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let want = format!("{}: a file where gaitsweep keeps a folder", d.join("report").display());
    assert!(stderr(&o).contains(&want), "{}", stderr(&o));
    // A disk that fills while the report is written (a small tmpfs): an I/O failure naming the file,
    // and no report folder, finished or not, left behind.
    let small = d.join("small");
    std::fs::create_dir_all(&small).unwrap();
    let mount = Command::new("mount").args(["-t", "tmpfs", "-o", "size=96k", "tmpfs"]).arg(&small).status();
    assert!(mount.is_ok_and(|s| s.success()), "this test mounts a small tmpfs (needs root)");
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(small.clone());
    synthetic(&small, &LEVELS, "ok");
    let before: Vec<_> = std::fs::read_dir(&small).unwrap().filter_map(Result::ok).map(|e| e.file_name()).collect();
    let o = gaitsweep(&["report", s(&small)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains(&format!("{}/", small.join("report").display())) && err.contains("No space left on device"),
        "{err}"
    );
    let after: Vec<_> = std::fs::read_dir(&small).unwrap().filter_map(Result::ok).map(|e| e.file_name()).collect();
    assert_eq!(before, after);
}

/// The breakdown table's `status` and `status_reason` columns.
fn statuses(d: &Path) -> Vec<(String, String)> {
    let (b, _) = read_parquet(&d.join("report/breakdown.parquet")).unwrap();
    match (b.get("status"), b.get("status_reason")) {
        (Some(Column::Str(s)), Some(Column::Str(r))) => s.iter().cloned().zip(r.iter().cloned()).collect(),
        _ => panic!("no status columns"),
    }
}

#[test]
fn nothing_to_measure_is_said_so() {
    for (name, levels, status, why) in [
        ("report-all-fell", &LEVELS[..], "fell", "every noise-free job fell or failed"),
        ("report-noise-free-only", &LEVELS[..1], "ok", "only the noise-free level was tested"),
    ] {
        let d = scratch(name);
        synthetic(&d, levels, status);
        let o = gaitsweep(&["report", s(&d)]);
        ok(&o);
        let out = stdout(&o);
        assert!(out.contains(&format!("sla     learner.learning_rate=1e-5: nothing to measure ({why})")), "{out}");
        assert!(!out.contains("halves at noise"), "{out}");
        let st = statuses(&d);
        assert_eq!(st.len(), 4, "{name}");
        assert!(st.iter().all(|(s, r)| s == "nothing_to_measure" && r == why), "{name}: {st:?}");
        let (b, _) = read_parquet(&d.join("report/breakdown.parquet")).unwrap();
        assert_eq!(b.get("beyond_tested_levels"), Some(&Column::OptBool(vec![Some(false); 4])), "{name}");
        let md = std::fs::read_to_string(d.join("report/report.md")).unwrap();
        assert!(md.contains(&format!("| nothing to measure: {why} |")), "{md}");
        assert!(
            md.contains(&format!("Note: sla: nothing to measure in any group ({why}): no breakdown figures")),
            "{md}"
        );
        let drawn = std::fs::read_dir(d.join("report/figures")).into_iter().flatten();
        let sla: Vec<String> = (drawn.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()))
            .filter(|f| f.starts_with("breakdown_sla"))
            .collect();
        assert!(sla.is_empty(), "{name}: {sla:?}");
    }
}

#[test]
fn the_report_of_a_real_sweep_draws_learning_curves_from_traces() {
    let d = scratch("report-real");
    let spec = write(
        &d,
        "r.toml",
        r#"
name = "r"
replicates = 2
[set]
"protocol.strides" = 700
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 20.0
[grid]
"learner.learning_rate" = [1e-4, 3e-4]
"noise.energy_additive" = [0.0, 1e-3]
[output]
traces = "all"
trace_every = 2
"#,
    );
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    let o = gaitsweep(&["report", s(&out)]);
    ok(&o);
    assert!(stdout(&o).contains("unresolved noise axis: noise.energy_additive"), "{}", stdout(&o));
    for ext in ["svg", "png"] {
        let p = out.join(format!("report/figures/learning_curves.{ext}"));
        assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{}", p.display());
    }
    // By default replicate 0 of every rate, without and with the most noise,
    // in the order of their values, the noise with its unit.
    let all = [
        "α = 1e-4, energy_additive = 0 (cost units)",
        "α = 1e-4, energy_additive = 0.001 (cost units)",
        "α = 3e-4, energy_additive = 0 (cost units)",
        "α = 3e-4, energy_additive = 0.001 (cost units)",
    ];
    assert_eq!(curve_labels(&out), all);
    let svg = std::fs::read_to_string(out.join("report/figures/learning_curves.svg")).unwrap();
    assert!(svg.contains(">\nStep length and step time asymmetry, replicate 0\n</text>"));
    // Chosen cells: the higher learning rate only, both noise levels (a
    // curve per cell: the replicates of a cell share its label).
    ok(&gaitsweep(&["report", s(&out), "--curve", "learner.learning_rate=3e-4"]));
    assert_eq!(curve_labels(&out), all[2..], "the chosen cells, and no other");
    let svg = std::fs::read_to_string(out.join("report/figures/learning_curves.svg")).unwrap();
    assert!(
        svg.contains(">\nStep length and step time asymmetry, replicate 0, α = 3e-4\n</text>"),
        "the shared values"
    );
    let o = gaitsweep(&["report", s(&out), "--curve", "learner.learnin_rate=3e-4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a swept column"));
    // Bad input: a folder without a summary, an unknown noise column.
    let o = gaitsweep(&["report", s(&d)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no manifest.json"));
    let o = gaitsweep(&["report", s(&out), "--noise", "noise.nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a swept column"), "{}", stderr(&o));
}

/// The legend labels of the learning-curve figure, in legend order.
fn curve_labels(out: &Path) -> Vec<String> {
    let svg = std::fs::read_to_string(out.join("report/figures/learning_curves.svg")).unwrap();
    let mut labels: Vec<String> = Vec::new();
    for (at, _) in svg.match_indices(">\nα = ") {
        let label = svg[at + 2..].split('<').next().unwrap().trim().to_string();
        if !labels.contains(&label) {
            labels.push(label);
        }
    }
    labels
}

#[test]
fn falls_are_drawn_and_counted() {
    let d = scratch("report-falls");
    // Every replicate of the higher rate falls at the highest noise level.
    synthetic_with(&d, &LEVELS, &|ri, k, _| if ri == 1 && k == 4.0 { "fell" } else { "ok" });
    ok(&gaitsweep(&["report", s(&d)]));
    let svg = |f: &str| std::fs::read_to_string(d.join(format!("report/figures/{f}.svg"))).unwrap();
    let text = |t: &str| format!(">\n{t}\n</text>");
    // The heat map's cell says why it has no value, and the scale is 0..1.
    let heat = svg("heatmap_sla");
    assert!(heat.contains(&text("fell 3/3")), "the fell cell is named");
    assert!(!heat.contains(&text("n/a")), "no cell is left unexplained");
    assert!(heat.contains(&text("0")) && heat.contains(&text("1")), "the colour bar runs from 0 to 1");
    // The line chart marks the point with an × and says so in its legend.
    let line = svg("breakdown_sla");
    assert!(line.contains(&text("× every replicate fell")));
    // A pointer over the × or the cell says so.
    let fell = "α = 1e-4, noise = 4 × exploration_std: no value (n = 0 of 3 jobs, 3 fell)</title>";
    assert!(line.contains(fell) && heat.contains(fell), "{fell}");
    assert!(line.contains("α = 1e-5, noise = 2 × exploration_std: 0.5 ± "), "the other points say their value");
    // Both footnotes count the jobs behind each point and the falls.
    let counts =
        "of 3 replicates per point (0–3 with a value where jobs fell or failed); 3 of 36 jobs in this figure fell";
    assert!(line.contains(&text(&format!("mean ± 95 % CI {counts}"))), "{}", &line[line.len() - 400..]);
    assert!(heat.contains(&text(&format!("mean {counts}"))));
    // A report without falls has neither.
    let clean = scratch("report-no-falls");
    synthetic(&clean, &LEVELS, "ok");
    ok(&gaitsweep(&["report", s(&clean)]));
    let line = std::fs::read_to_string(clean.join("report/figures/breakdown_sla.svg")).unwrap();
    assert!(!line.contains("every replicate fell") && line.contains("0 of 36 jobs in this figure fell"));
}
