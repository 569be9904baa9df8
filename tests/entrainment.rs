//! `gaitsweep report` on a sweep over the periodic pulse's period
//! (docs/model.md §7.2): the entrainment band on a synthetic summary with
//! known edges, and on a small real sweep with learning off.

mod common;

use std::path::Path;

use common::*;
use gaitsweep::export::{Column, Table, read_parquet, write_parquet};
use gaitsweep::sweep::store::{Manifest, Store};
use gaitsweep::sweep::{Cell, ColumnKind, ColumnSpec, rows_to_table};

const PERIODS: [f64; 7] = [3.70, 3.705, 3.71, 3.715, 3.72, 3.725, 3.73];

/// `pulse.pulse_locking` of the 4 replicates at period index `k`, per
/// (learner.enabled, magnitude); None: the job fell.
///
/// * off, 0.05: a contiguous band 3.705 – 3.72 at threshold 0.95 (at
///   3.705 two of four lock at 0.97, so the band is 3.71 – 3.72 above
///   0.98); one job of four fell at 3.72 (3 of 4 still lock); at 3.725 one
///   locks and two fell: 1 of 4, not in the band (1 of 2 if falls were
///   left out).
/// * off, 0.1: locked at 3.70, 3.715 and 3.72 only: a band with a gap.
/// * on, 0.05: at most 1 of 4 locks anywhere: no band.
/// * on, 0.1: only 3.715: a band of one period.
fn locking(enabled: bool, magnitude: f64, k: usize) -> [Option<f64>; 4] {
    let (l, u) = (Some(0.99), Some(0.3));
    match (enabled, magnitude == 0.05, k) {
        (false, true, 1) => [Some(0.97), Some(0.97), u, u],
        (false, true, 2 | 3) => [l; 4],
        (false, true, 4) => [l, l, l, None],
        (false, true, 5) => [l, None, None, u],
        (false, false, 0 | 3 | 4) => [l; 4],
        (true, true, 2) => [l, u, u, u],
        (true, false, 3) => [l, l, u, u],
        _ => [u; 4],
    }
}

/// A summary + manifest of that sweep (without the period column if not `with_period`).
fn synthetic(dir: &Path, with_period: bool) {
    let mut schema = vec![
        ColumnSpec::new("job_id", ColumnKind::Str),
        ColumnSpec::new("replicate", ColumnKind::I64),
        ColumnSpec::new("seed", ColumnKind::I64),
        ColumnSpec::new("learner.enabled", ColumnKind::Bool),
        ColumnSpec::new("periodic_exo.magnitude", ColumnKind::F64),
        ColumnSpec::new("periodic_exo.period", ColumnKind::F64),
        ColumnSpec::new("status", ColumnKind::Str),
        ColumnSpec::new("status_stride", ColumnKind::I64),
        ColumnSpec::new("status_reason", ColumnKind::Str),
        ColumnSpec::new("fell", ColumnKind::Bool),
        ColumnSpec::new("baseline.pulse_locking", ColumnKind::F64),
        ColumnSpec::new("pulse.pulse_locking", ColumnKind::F64),
        ColumnSpec::new("pulse.pulse_locked_fraction", ColumnKind::F64),
    ];
    let mut rows = Vec::new();
    for enabled in [false, true] {
        for magnitude in [0.05, 0.1] {
            for (k, &period) in PERIODS.iter().enumerate() {
                for (rep, v) in locking(enabled, magnitude, k).into_iter().enumerate() {
                    let fell = v.is_none();
                    // Time locked: 0.8 of the phase's strides for a job that locks at the end, else 0.2.
                    let time = v.map(|v| if v > 0.95 { 0.8 } else { 0.2 });
                    rows.push(vec![
                        Cell::Str(format!("{enabled}-{magnitude}-{k}-{rep}")),
                        Cell::I64(rep as i64),
                        Cell::I64(7),
                        Cell::Bool(enabled),
                        Cell::F64(magnitude),
                        Cell::F64(period),
                        Cell::Str(if fell { "fell" } else { "ok" }.into()),
                        Cell::Null,
                        Cell::Str(String::new()),
                        Cell::Bool(fell),
                        Cell::Null,
                        v.map_or(Cell::Null, Cell::F64),
                        time.map_or(Cell::Null, Cell::F64),
                    ]);
                }
            }
        }
    }
    if !with_period {
        let at = schema.iter().position(|c| c.name == "periodic_exo.period").unwrap();
        schema.remove(at);
        rows.iter_mut().for_each(|r| drop(r.remove(at)));
    }
    let store = Store::new(dir);
    store.create().unwrap();
    let m = Manifest {
        format: gaitsweep::sweep::store::FORMAT,
        name: "entrainment".into(),
        identity: "x".into(),
        spec: "name = \"entrainment\"\n".into(),
        spec_path: "entrainment.toml".into(),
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

fn numbers(t: &Table, name: &str) -> Vec<f64> {
    t.numbers(name).unwrap_or_else(|| panic!("no column {name}"))
}

fn meta<'m>(m: &'m [(String, String)], key: &str) -> &'m str {
    m.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str()).unwrap_or_else(|| panic!("no metadata {key}: {m:?}"))
}

/// The same number, or both null (NaN).
fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() < 1e-12
}

#[test]
fn the_band_has_the_known_edges_gaps_and_absences() {
    let d = scratch("entrainment-synthetic");
    synthetic(&d, true);
    let o = gaitsweep(&["report", s(&d)]);
    ok(&o);
    let (t, m) = read_parquet(&d.join("report/entrainment.parquet")).unwrap();
    assert_eq!(t.rows(), 4);
    // Rows: learner off then on, magnitude 0.05 then 0.1.
    match t.get("learner.enabled") {
        // A boolean column (read back as nullable booleans).
        Some(Column::OptBool(v)) => assert_eq!(v, &[Some(false), Some(false), Some(true), Some(true)]),
        other => panic!("learner.enabled: {other:?}"),
    }
    assert_eq!(numbers(&t, "periodic_exo.magnitude"), [0.05, 0.1, 0.05, 0.1]);
    let nan = f64::NAN;
    let expect: [(&str, [f64; 4]); 8] = [
        ("band_low", [3.705, 3.70, nan, 3.715]),
        ("band_high", [3.72, 3.72, nan, 3.715]),
        ("band_width", [0.015, 0.02, nan, 0.0]),
        ("band_periods", [4.0, 3.0, 0.0, 1.0]),
        ("unlocked_below", [3.70, nan, nan, 3.71]),
        ("unlocked_above", [3.725, 3.725, nan, 3.72]),
        ("locked_fraction_max", [1.0, 1.0, 0.25, 0.5]),
        ("locked_fraction_max_period", [3.71, 3.70, 3.71, 3.715]),
    ];
    for (col, want) in expect {
        let got = numbers(&t, col);
        assert!(got.iter().zip(want).all(|(&g, w)| same(g, w)), "{col}: {got:?} != {want:?}");
    }
    match t.get("band_contiguous") {
        Some(Column::OptBool(v)) => assert_eq!(v, &[Some(true), Some(false), None, Some(true)]),
        other => panic!("band_contiguous: {other:?}"),
    }
    // Time locked in the band (off, 0.05): 2 + 4 + 4 + 3 jobs locked at 0.8, 2 unlocked at 0.2, the fell one left out.
    let inside = numbers(&t, "pulse_locked_fraction_in_band");
    assert!(same(inside[0], (13.0 * 0.8 + 2.0 * 0.2) / 15.0), "{inside:?}");
    assert!(inside[2].is_nan());
    assert_eq!(meta(&m, "gaitsweep.lock_threshold"), "0.95");
    assert_eq!(meta(&m, "gaitsweep.lock_window"), "50");
    assert_eq!(meta(&m, "gaitsweep.lock_phase"), "pulse");
    assert_eq!(meta(&m, "gaitsweep.lock_threshold_source"), "the sweep's analysis.lock_threshold");
    assert!(meta(&m, "gaitsweep.locked").contains("jobs that fell or failed count as not locked"));
    // One definition of "locked": the metadata's with the settings' names, report.md's with their values.
    let definition =
        |threshold: &str, window: &str| gaitsweep::report::entrainment::locks_when("pulse", threshold, window);
    assert!(meta(&m, "gaitsweep.locked").starts_with(&definition("lock_threshold", "lock_window")));
    let md_text = std::fs::read_to_string(d.join("report/report.md")).unwrap();
    assert!(md_text.contains(&format!("Locked: {}; the threshold from", definition("0.95", "50"))), "{md_text}");
    let csv = std::fs::read_to_string(d.join("report/entrainment.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    let (p, _) = read_parquet(&d.join("report/entrainment_periods.parquet")).unwrap();
    assert_eq!(p.rows(), 4 * PERIODS.len());
    // In words, on the command line and in report.md.
    let out = stdout(&o);
    let md = std::fs::read_to_string(d.join("report/report.md")).unwrap();
    for words in [
        "magnitude 0.05, learner.enabled = false: band 3.705 – 3.72 (width 0.015; 4 of 7 tested periods, contiguous; \
         lower edge between 3.7 and 3.705, upper edge between 3.72 and 3.725)",
        "magnitude 0.1, learner.enabled = false: band 3.7 – 3.72 (width 0.02; 3 of 7 tested periods, with gaps; \
         lower edge at or below the lowest tested period",
        "magnitude 0.05, learner.enabled = true: no band: no period where at least 50 % of the replicates lock \
         (at most 25 % at 3.71)",
    ] {
        assert!(out.contains(words), "{words}\nnot in\n{out}");
        assert!(md.contains(words), "{words}\nnot in\n{md}");
    }
    for ext in ["svg", "png"] {
        let f = d.join(format!("report/figures/entrainment_tongue.{ext}"));
        assert!(std::fs::metadata(&f).map(|m| m.len() > 1000).unwrap_or(false), "{}", f.display());
    }
}

#[test]
fn a_threshold_override_moves_the_band_and_is_recorded() {
    let d = scratch("entrainment-threshold");
    synthetic(&d, true);
    ok(&gaitsweep(&["report", s(&d), "--lock-threshold", "0.98"]));
    let (t, m) = read_parquet(&d.join("report/entrainment.parquet")).unwrap();
    assert_eq!(numbers(&t, "band_low")[0], 3.71);
    assert_eq!(numbers(&t, "lock_threshold"), [0.98; 4]);
    assert_eq!(meta(&m, "gaitsweep.lock_threshold"), "0.98");
    assert_eq!(meta(&m, "gaitsweep.lock_threshold_source"), "report --lock-threshold");
}

#[test]
fn the_tongue_figure_is_the_same_bytes_twice() {
    let d = scratch("entrainment-tongue");
    synthetic(&d, true);
    let figure = |ext: &str| std::fs::read(d.join(format!("report/figures/entrainment_tongue.{ext}"))).unwrap();
    ok(&gaitsweep(&["report", s(&d)]));
    let first = (figure("svg"), figure("png"));
    // Every cell of every panel has a hover target naming its counts, and the footnote the replicates.
    let svg = String::from_utf8(first.0.clone()).unwrap();
    let targets =
        svg.matches("<rect ").count() - svg[..svg.find("<g class=\"gs-hover\"").unwrap()].matches("<rect ").count();
    assert_eq!(targets, 2 * 2 * PERIODS.len(), "{svg}");
    assert!(svg.contains("<title>period = 3.7, magnitude = 0.05: "), "a cell names where it is");
    assert!(svg.contains(" replicates locked</title>") && svg.contains("share of the "));
    ok(&gaitsweep(&["report", s(&d)]));
    assert!(first == (figure("svg"), figure("png")), "the tongue figure differs between two reports");
}

#[test]
fn bad_thresholds_are_refused_with_the_exact_message() {
    let d = scratch("entrainment-refusals");
    synthetic(&d, true);
    let o = gaitsweep(&["report", s(&d), "--lock-threshold", "1.5"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim_end(),
        "error: --lock-threshold 1.5: must lie strictly between 0 and 1 (a phase-locking value; the default is the \
         sweep's analysis.lock_threshold)"
    );
    assert!(!d.join("report").exists(), "{}", listing(&d));
    let d = scratch("entrainment-no-period");
    synthetic(&d, false);
    let o = gaitsweep(&["report", s(&d), "--lock-threshold", "0.9"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim_end(),
        "error: --lock-threshold 0.9: the sweep has no periodic_exo.period axis, so there is no entrainment band \
         to judge (swept: learner.enabled, periodic_exo.magnitude)"
    );
    // Without the option, a sweep without a period axis simply has no entrainment outputs.
    ok(&gaitsweep(&["report", s(&d)]));
    assert!(!d.join("report/entrainment.parquet").exists());
}

#[test]
fn a_small_real_sweep_with_learning_off_finds_a_band() {
    // The periodic-exo protocol shortened to a 20-unit baseline and a
    // 300-unit pulse phase (~80 strides), locking judged over its last 30:
    // with learning off, magnitude 0.05, the gait (natural stride ~3.684)
    // locks around 3.71 – 3.735 and drifts at 3.69 and 3.76.
    let d = scratch("entrainment-real");
    let spec = write(
        &d,
        "e.toml",
        r#"
name = "e"
replicates = 2
seed = 7
[base]
preset = "reference"
protocol = "periodic-exo"
[set]
"periodic_exo.width" = 0.3
"periodic_exo.center" = 0.5
"periodic_exo.magnitude" = 0.05
"learner.enabled" = false
"protocol.phases.0.duration" = 20.0
"protocol.phases.1.duration" = 300.0
"analysis.lock_window" = 30
[grid]
"periodic_exo.period" = [3.69, 3.71, 3.72, 3.73, 3.76]
"#,
    );
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    let o = gaitsweep(&["report", s(&out)]);
    ok(&o);
    let (t, m) = read_parquet(&out.join("report/entrainment.parquet")).unwrap();
    assert_eq!(t.rows(), 1);
    let (low, high) = (numbers(&t, "band_low")[0], numbers(&t, "band_high")[0]);
    assert!((3.70..=3.74).contains(&low) && (low..=3.74).contains(&high), "band {low} – {high}\n{}", stdout(&o));
    assert_eq!(numbers(&t, "locked_fraction_max")[0], 1.0);
    // Outside the band, at 3.69 and 3.76, the gait drifts.
    assert_eq!((numbers(&t, "unlocked_below")[0], numbers(&t, "unlocked_above")[0]), (3.69, 3.76));
    assert_eq!(meta(&m, "gaitsweep.lock_window"), "30");
    assert!(stdout(&o).contains("magnitude 0.05: band 3.71 – "), "{}", stdout(&o));
}
