//! `gaitsweep fit`: synthetic data made by gaitsweep at known values, with
//! measurement noise, are recovered; bad data files get exact messages.
//!
//! The data are the mean of replicates with other seeds than the fit's
//! (a group average, not the fit's own noise), plus Gaussian measurement
//! noise of a known sd, written with `<column>_sd`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use gaitsweep::config::Config;
use gaitsweep::fit::{Budget, FitRequest, fit, parse_free};
use gaitsweep::job::{Job, record_columns};
use gaitsweep::protocol::Protocol;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, Normal};

mod common;

/// A short split: 20 s tied, 600 s split (10 s ramps), about 590 strides.
const SHORT_SPLIT: &str = r#"
name = "short-split"
transition = 10.0
[[phases]]
label = "baseline"
duration = 20.0
belt1 = -0.375
belt2 = -0.375
[[phases]]
label = "split"
duration = 600.0
belt1 = -0.5
belt2 = -0.25
"#;

/// The short split with `set` applied. The trust region stays on: without
/// it some replicates fall within 40 strides of the split at these rates,
/// and a fall makes the objective infinite. The rates fitted are below
/// ~1e-4, where the learning rate, not the trust region, sets the pace
/// (docs/model.md §5.6).
fn config(set: &[(&str, f64)]) -> Config {
    let mut c = Config { protocol: toml::from_str::<Protocol>(SHORT_SPLIT).unwrap(), ..Default::default() };
    for (p, v) in set {
        c.set(p, toml::Value::Float(*v)).unwrap();
    }
    c
}

/// Mean over `replicates` runs (seeds 1000 + r) of `columns` at every stride
/// of the split phase, plus Gaussian noise of sd `noise`, as a CSV keyed by
/// `phase` + `stride_in_phase`.
fn synthetic(c: &Config, columns: &[(&str, f64)], replicates: u64) -> String {
    let job = Job::new(c.clone()).unwrap();
    let runs: Vec<_> = (0..replicates).map(|r| job.run_recorded(1000 + r).1).collect();
    let split = job.phases.iter().find(|s| s.label == "split").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut out = String::from("phase,stride_in_phase");
    for (name, _) in columns {
        write!(out, ",{name},{name}_sd").unwrap();
    }
    out.push('\n');
    let first = runs[0].iter().position(|r| r.t_start >= split.start).unwrap();
    // The first 500 strides of the split: how many strides a phase holds
    // depends on the gait (about 560 to 580 here), and data past the model's
    // phase are refused.
    let n = (runs.iter().map(|run| run.len()).min().unwrap() - first).min(500);
    for k in 0..n {
        write!(out, "split,{}", k + 1).unwrap();
        for (name, sd) in columns {
            let col = record_columns().iter().find(|c| c.name == *name).unwrap();
            let mean = runs.iter().map(|run| col.get(&run[first + k]).as_f64()).sum::<f64>() / replicates as f64;
            let y = mean + Normal::new(0.0, *sd).unwrap().sample(&mut rng);
            write!(out, ",{y},{sd}").unwrap();
        }
        out.push('\n');
    }
    out
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn request(c: Config, data: PathBuf, free: &[&str]) -> FitRequest {
    FitRequest {
        config: c,
        data,
        free: free.iter().map(|f| parse_free(f).unwrap()).collect(),
        replicates: 4,
        seed: 1,
        budget: Budget { start_points: 8, local_searches: 1, iterations: 30 },
    }
}

fn assert_within(what: &str, got: f64, truth: f64, tolerance: f64) {
    let rel = (got / truth - 1.0).abs();
    assert!(rel <= tolerance, "{what}: fitted {got}, true {truth} ({:.1} % off)", 100.0 * rel);
}

#[test]
fn the_learning_rate_alone_is_recovered_within_ten_percent() {
    let dir = common::scratch("fit_rate");
    let truth = 6e-5;
    let c = config(&[]);
    let data = synthetic(&config(&[("learner.learning_rate", truth)]), &[("step_length_asymmetry", 0.005)], 16);
    let file = write(&dir, "data.csv", &data);
    let r = fit(&request(c, file, &["learner.learning_rate=1e-5..1e-3"])).unwrap();
    eprintln!("{:#}", gaitsweep::fit::output::fit_json(&r));
    let p = &r.parameters[0];
    assert_within("learning rate", p.value, truth, 0.10);
    assert!(p.low < p.value && p.value < p.high, "{p:?}");
    assert!(p.low <= truth && truth <= p.high, "the 95 % range {} .. {} misses {truth}", p.low, p.high);
    assert!(r.evaluations > 8 && r.jobs == 4 * r.evaluations);
}

/// Exploration 1.5e-4: where it limits how fast the learner learns, so
/// the mean time course depends on it. Above about 2e-4 on this protocol it
/// does not (docs/guide/src/fitting.md: what the time course
/// identifies), and no fit of a mean course can recover it there.
#[test]
fn learning_rate_and_exploration_together_are_recovered_within_ten_percent() {
    let dir = common::scratch("fit_both");
    let (rate, exploration) = (6e-5, 1.5e-4);
    let truth = config(&[("learner.learning_rate", rate), ("learner.exploration_std", exploration)]);
    let data = synthetic(&truth, &[("step_length_asymmetry", 0.005), ("energy_rate", 0.0005)], 16);
    let file = write(&dir, "data.csv", &data);
    let free = ["learner.learning_rate=1e-5..1e-3", "learner.exploration_std=1e-4..1.6e-3"];
    let mut req = request(config(&[]), file, &free);
    // The default budget. With 10 start points and one local search the fit
    // of this surface can end in the far valley of fast learning and little
    // exploration; 24 points and 3 searches find the optimum.
    req.budget = Budget::default();
    let r = fit(&req).unwrap();
    let files = gaitsweep::fit::output::write(&dir.join("out"), &r).unwrap();
    eprintln!("{:#}", gaitsweep::fit::output::fit_json(&r));
    // GAITSWEEP_FIT_EXAMPLE=1 keeps this fit's figure as the guide's example (docs/fit_example.png).
    if std::env::var_os("GAITSWEEP_FIT_EXAMPLE").is_some() {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
        std::fs::copy(&files[3], docs.join("fit_example.png")).unwrap();
    }
    assert_within("learning rate", r.parameters[0].value, rate, 0.10);
    assert_within("exploration", r.parameters[1].value, exploration, 0.10);
    for (p, truth) in r.parameters.iter().zip([rate, exploration]) {
        assert!(p.low <= truth && truth <= p.high, "the 95 % range {} .. {} misses {truth}", p.low, p.high);
        assert!(!p.low_at_bound && !p.high_at_bound, "{p:?}");
        assert_eq!(p.refits.len(), gaitsweep::fit::ci::SEED_REFITS as usize);
    }
}

/// The message of fitting `text` as DATA.csv on the short split.
fn data_error(dir: &Path, text: &str) -> String {
    let file = write(dir, "bad.csv", text);
    let e = fit(&request(config(&[]), file.clone(), &["learner.learning_rate=1e-5..1e-3"])).unwrap_err();
    e.to_string().replace(&file.display().to_string(), "bad.csv")
}

#[test]
fn bad_data_files_say_what_is_wrong_and_where() {
    let dir = common::scratch("fit_bad");
    let cases = [
        ("", "bad.csv: the file has no rows of data"),
        (
            "step_length_asymmetry\n0.1\n",
            "bad.csv: no `stride` column, nor `phase` with `stride_in_phase`: one of them says which stride each row is",
        ),
        (
            "stride,phase,step_length_asymmetry\n1,split,0.1\n",
            "bad.csv: both `stride` and `phase` columns: give one way of saying which stride each row is",
        ),
        (
            "phase,step_length_asymmetry\nsplit,0.1\n",
            "bad.csv: column `phase` needs a `stride_in_phase` column (1-based stride within the phase)",
        ),
        (
            "stride,step_lenght_asymmetry\n1,0.1\n",
            "bad.csv: column `step_lenght_asymmetry` is not a trace column (did you mean `step_length_asymmetry`?); measures are the float columns of a trace (e.g. step_length_asymmetry, step_time_asymmetry, energy_rate)",
        ),
        (
            "stride,energy_rate_sd\n1,0.1\n",
            "bad.csv: column `energy_rate_sd` is a weight of `energy_rate`, which is not a column of the file",
        ),
        ("stride\n1\n", "bad.csv: no measure column: name one like a trace column (e.g. step_length_asymmetry)"),
        ("stride,energy_rate,energy_rate\n1,0.1,0.1\n", "bad.csv: column `energy_rate` appears twice in the header"),
        ("stride,energy_rate\n1,0.1\n2,abc\n", "bad.csv: row 3, column `energy_rate`: `abc` is not a number"),
        ("stride,energy_rate\n1,inf\n", "bad.csv: row 2, column `energy_rate`: `inf` is not a finite number"),
        (
            "stride,energy_rate\n0,0.1\n",
            "bad.csv: row 2, column `stride`: `0` is not a stride number (an integer from 1)",
        ),
        (
            "stride,energy_rate\n1.5,0.1\n",
            "bad.csv: row 2, column `stride`: `1.5` is not a stride number (an integer from 1)",
        ),
        (
            "stride,energy_rate\n99999,0.1\n",
            "bad.csv: row 2, column `stride`: stride 99999 is beyond the protocol's 600 strides",
        ),
        (
            "phase,stride_in_phase,energy_rate\nsplitt,1,0.1\n",
            "bad.csv: row 2, column `phase`: `splitt` is not a phase of the protocol; its phases: baseline, split",
        ),
        (
            "phase,stride_in_phase,energy_rate\nbaseline,500,0.1\n",
            "bad.csv: row 2, column `stride_in_phase`: phase `baseline` has 19 strides, not 500",
        ),
        (
            "stride,energy_rate,energy_rate_sd\n1,0.1,0\n",
            "bad.csv: row 2, column `energy_rate_sd`: the sd 0 must be positive",
        ),
        ("stride,energy_rate\n1,0.1\n2,0.1\n1,0.2\n", "bad.csv: rows 2 and 4 are both stride 1"),
        ("stride,energy_rate\n1,\n2,NA\n", "bad.csv: column `energy_rate` has no values (every cell is missing)"),
        ("stride,energy_rate\n1,0.1,3\n", "bad.csv: row 2: 3 fields, but the header has 2"),
        (
            "stride,energy_rate\n1,0.1\n",
            "bad.csv: 1 values for 1 free parameters: a fit needs more values than parameters",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(data_error(&dir, text), expected, "for {text:?}");
    }
    let missing = fit(&request(config(&[]), dir.join("none.csv"), &["learner.learning_rate=1e-5..1e-3"])).unwrap_err();
    assert!(
        missing.to_string().starts_with(&format!("{}: cannot read: ", dir.join("none.csv").display())),
        "{missing}"
    );
}

#[test]
fn the_cli_prints_json_and_writes_the_fit_files() {
    let dir = common::scratch("fit_cli");
    let proto = write(&dir, "short.toml", SHORT_SPLIT);
    // The data's model is the fit's: no trust region, so that at 3e-4 the
    // learning rate, not the trust region, sets the pace.
    let truth = 3e-4;
    let data = synthetic(
        &config(&[("learner.learning_rate", truth), ("learner.trust_region", 0.0)]),
        &[("step_length_asymmetry", 0.005)],
        4,
    );
    let file = write(&dir, "data.csv", &data);
    let out = dir.join("out");
    let args = [
        "fit",
        file.to_str().unwrap(),
        "--protocol",
        proto.to_str().unwrap(),
        "--set",
        "learner.trust_region=0",
        "--free",
        "learner.learning_rate=1e-5..1e-3",
        "--replicates",
        "2",
        "--start-points",
        "5",
        "--max-iters",
        "10",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    let o = common::gaitsweep(&args);
    common::ok(&o);
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    let p = &v["parameters"]["learner.learning_rate"];
    let (value, low, high) = (p["value"].as_f64().unwrap(), p["low"].as_f64().unwrap(), p["high"].as_f64().unwrap());
    assert!(value > low, "{v}");
    assert!(high > value, "{v}");
    // The seeds are fixed, so the fit is too (1.3 % off the truth as
    // computed). The bar: the 10 % of the recovery tests above, and the
    // truth inside the fit's own 95 % range (about +-20 % here: two
    // replicates make its Monte Carlo part wide).
    assert_within("learning rate", value, truth, 0.10);
    assert!(low <= truth && truth <= high, "the 95 % range {low} .. {high} misses {truth}");
    // Without the trust region the fastest start points fall: the fit says how many.
    assert_eq!(v["infinite_starts"], 2, "{v}");
    let err = common::stderr(&o);
    assert!(
        err.contains("warning: 2 of 5 start points have no finite objective (at the first, learner.learning_rate = "),
        "{err}"
    );
    assert!(err.contains("replicates fell (the first at stride "), "{err}");
    for f in ["fit.json", "fit.parquet", "fit.svg", "fit.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let bad = common::gaitsweep(&["fit", file.to_str().unwrap(), "--free", "learner.learning_rate=1..x"]);
    assert_eq!(bad.status.code(), Some(2));
    assert_eq!(common::stderr(&bad).trim(), "error: --free learner.learning_rate: `x` is not a number");
}
