//! `report/convergence.parquet` on a real traced sweep: one row per cell
//! and asymmetry, its optimum and start exactly `gaitsweep optimum`'s at
//! the split's belts with the cell's settings, its end the summary's, its
//! times inside the split; a sweep whose traces skip strides has none.

mod common;

use common::*;
use gaitsweep::export::{Column, Table, read_parquet};

/// A short classic split: 60 + 20 s tied, then the split for the rest of
/// 1000 strides.
const SETTINGS: [&str; 3] =
    ["protocol.strides=1000", "protocol.phases.0.duration=60.0", "protocol.phases.1.duration=20.0"];

fn spec(trace_every: usize) -> String {
    let set: String = SETTINGS
        .iter()
        .map(|kv| {
            let (k, v) = kv.split_once('=').unwrap();
            format!("\"{k}\" = {v}\n")
        })
        .collect();
    format!(
        "name = \"c\"\nreplicates = 3\nseed = 5\n[base]\npreset = \"reference\"\nprotocol = \"classic-split\"\n[set]\n{set}\
         [grid]\n\"learner.learning_rate\" = [1e-4, 3e-4]\n[output]\ntraces = \"all\"\ntrace_every = {trace_every}\n"
    )
}

fn floats(t: &Table, c: &str) -> Vec<f64> {
    t.numbers(c).unwrap_or_else(|| panic!("no numeric column {c}"))
}

fn texts(t: &Table, c: &str) -> Vec<String> {
    match t.get(c) {
        Some(Column::Str(v)) => v.clone(),
        other => panic!("{c}: {other:?}"),
    }
}

#[test]
fn the_convergence_table_of_a_traced_sweep() {
    let d = scratch("convergence");
    let spec = write(&d, "c.toml", &spec(1));
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    ok(&gaitsweep(&["report", s(&out)]));
    let (t, _) = read_parquet(&out.join("report/convergence.parquet")).unwrap();
    assert_eq!(t.rows(), 4, "two cells, two asymmetries");
    assert_eq!(texts(&t, "asymmetry"), ["step_length", "step_time", "step_length", "step_time"]);
    assert_eq!(floats(&t, "learner.learning_rate"), [1e-4, 1e-4, 3e-4, 3e-4]);
    assert_eq!(floats(&t, "replicates"), [3.0; 4]);
    assert_eq!(floats(&t, "left_out"), [0.0; 4]);
    // One figure, named by its kind alone (no other axis varies): the learning rate is its series.
    let svg = std::fs::read_to_string(out.join("report/figures/convergence.svg")).unwrap();
    assert!(svg.contains("α = 1e-4") && svg.contains("α = 3e-4"), "the series are the learning rates");
    let figures: Vec<String> = (std::fs::read_dir(out.join("report/figures")).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.starts_with("convergence"))
        .collect();
    assert_eq!(figures.len(), 2, "no other convergence figure: {figures:?}");
    for ext in ["svg", "png"] {
        let p = out.join(format!("report/figures/convergence.{ext}"));
        assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{}", p.display());
    }

    // The optimum and the start are `gaitsweep optimum`'s at the split's belts, with the cell's settings.
    let (optimum, start) = (floats(&t, "optimum"), floats(&t, "start"));
    for (row, rate) in [(0, "1e-4"), (2, "3e-4")] {
        let mut args = vec!["optimum", "--protocol", "classic-split", "--belt1", "-0.5", "--belt2", "-0.25"];
        args.extend(["--learn-strides", "0", "--json"]);
        let rate = format!("learner.learning_rate={rate}");
        for kv in SETTINGS.iter().copied().chain([rate.as_str()]) {
            args.extend(["--set", kv]);
        }
        let o = gaitsweep(&args);
        ok(&o);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for (a, key) in ["step_length_asymmetry", "step_time_asymmetry"].iter().enumerate() {
            assert_eq!(optimum[row + a], v["optimum"][key].as_f64().unwrap(), "row {}", row + a);
            assert_eq!(start[row + a], v["start"][key].as_f64().unwrap(), "row {}", row + a);
        }
    }

    // The end is the replicate mean of the summary's late window.
    let (summary, _) = read_parquet(&out.join("summary.parquet")).unwrap();
    let rates = floats(&summary, "learner.learning_rate");
    let end = floats(&t, "end");
    for (row, rate) in [(0, 1e-4), (2, 3e-4)] {
        for (a, metric) in ["split.sla_late", "split.sta_late"].iter().enumerate() {
            let v: Vec<f64> =
                floats(&summary, metric).into_iter().zip(&rates).filter(|(_, r)| **r == rate).map(|(x, _)| x).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            assert!((end[row + a] - mean).abs() < 1e-12, "row {}: {} vs {mean}", row + a, end[row + a]);
        }
    }

    // The times lie inside the split's strides, each range around its time.
    // The split's strides after its ramp, in the cell's shortest trace.
    let mut config = gaitsweep::config::Config::preset("reference").unwrap();
    config.protocol = gaitsweep::protocol::Protocol::load("classic-split").unwrap();
    for kv in SETTINGS {
        let (k, v) = kv.split_once('=').unwrap();
        config.set_str(k, v).unwrap();
    }
    let ramp_end = config.protocol.spans()[2].ramp_end;
    let strides = floats(&t, "strides");
    let (traces, _) = read_parquet(&out.join("traces/traces.parquet")).unwrap();
    let (ids, t_start) = (texts(&traces, "job_id"), floats(&traces, "t_start"));
    let (job_ids, job_rates) = (texts(&summary, "job_id"), floats(&summary, "learner.learning_rate"));
    for (row, rate) in [(0, 1e-4), (2, 3e-4)] {
        let fewest = (job_ids.iter().zip(&job_rates).filter(|(_, r)| **r == rate))
            .map(|(id, _)| ids.iter().zip(&t_start).filter(|(i, t)| *i == id && **t >= ramp_end).count())
            .min()
            .unwrap();
        assert_eq!((strides[row], strides[row + 1]), (fewest as f64, fewest as f64), "row {row}");
    }
    for q in ["t50", "t90"] {
        let (at, low, high) = (floats(&t, q), floats(&t, &format!("{q}_low")), floats(&t, &format!("{q}_high")));
        for i in 0..4 {
            if at[i].is_finite() {
                assert!(at[i] >= 50.0 && at[i] <= strides[i], "{q} row {i}: {}", at[i]);
                assert!(!(low[i] > at[i]) && !(high[i] < at[i]), "{q} row {i}: {} [{}, {}]", at[i], low[i], high[i]);
            }
        }
    }
    let (t50, t90) = (floats(&t, "t50"), floats(&t, "t90"));
    assert!((0..4).all(|i| !(t90[i] < t50[i])), "{t50:?} {t90:?}");
}

#[test]
fn traces_that_skip_strides_give_no_convergence_table_and_say_so() {
    let d = scratch("convergence-every");
    let spec = write(&d, "c.toml", &spec(2));
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    ok(&gaitsweep(&["report", s(&out)]));
    assert!(!out.join("report/convergence.parquet").exists());
    let notes = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    assert!(
        notes.contains(
            "the traces keep one stride in 2 (output.trace_every = 2): no convergence table, which needs every stride"
        ),
        "{notes}"
    );
}
