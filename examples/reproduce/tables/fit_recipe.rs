//! The fit recovery's recipe: synthetic data made by gaitsweep itself at
//! known values, with Gaussian measurement noise, and the fits that
//! recover them. The guide's `fit_recovery` table (`recovery.rs`) and the
//! recovery tests of `tests/fit.rs` (which includes this file) make the
//! same data and the same fits.
//!
//! The data are the mean of replicates with other seeds than the fit's
//! (a group average, not the fit's own noise), plus Gaussian measurement
//! noise of a known sd, written with `<column>_sd`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use gaitsweep::config::Config;
use gaitsweep::fit::{Budget, FitRequest, parse_free};
use gaitsweep::job::{Job, record_columns};
use gaitsweep::protocol::Protocol;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A short split: 20 s tied, 600 s split (10 s ramps), about 590 strides.
pub const SHORT_SPLIT: &str = r#"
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
pub fn config(set: &[(&str, f64)]) -> Config {
    let mut c = Config { protocol: toml::from_str::<Protocol>(SHORT_SPLIT).unwrap(), ..Default::default() };
    for (p, v) in set {
        c.set(p, toml::Value::Float(*v)).unwrap();
    }
    c
}

/// Mean over `replicates` runs (seeds 1000 + r) of `columns` at every stride
/// of the split phase, plus Gaussian noise of sd `noise`, as a CSV keyed by
/// `phase` + `stride_in_phase`.
pub fn synthetic(c: &Config, columns: &[(&str, f64)], replicates: u64) -> String {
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

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A fit of `data` on the short split: 4 replicates, seed 1, a small budget.
pub fn request(c: Config, data: PathBuf, free: &[&str]) -> FitRequest {
    FitRequest {
        config: c,
        data,
        free: free.iter().map(|f| parse_free(f).unwrap()).collect(),
        replicates: 4,
        seed: 1,
        budget: Budget { start_points: 8, local_searches: 1, iterations: 30 },
    }
}

/// The true learning rate of both recoveries.
pub const RATE: f64 = 6e-5;
/// The true exploration of the two-parameter recovery: where it limits how
/// fast the learner learns, so the mean time course depends on it. Above
/// about 2e-4 on this protocol it does not (docs/guide/src/fitting.md:
/// what the time course identifies), and no fit of a mean course can
/// recover it there.
pub const EXPLORATION: f64 = 1.5e-4;

/// The learning rate alone, from step length asymmetry: the data (written
/// into `dir`) and the fit.
pub fn rate_alone(dir: &Path) -> FitRequest {
    let data = synthetic(&config(&[("learner.learning_rate", RATE)]), &[("step_length_asymmetry", 0.005)], 16);
    let file = write(dir, "data.csv", &data);
    request(config(&[]), file, &["learner.learning_rate=1e-5..1e-3"])
}

/// Learning rate and exploration together, from step length asymmetry
/// and energy rate.
pub fn rate_and_exploration(dir: &Path) -> FitRequest {
    let truth = config(&[("learner.learning_rate", RATE), ("learner.exploration_std", EXPLORATION)]);
    let data = synthetic(&truth, &[("step_length_asymmetry", 0.005), ("energy_rate", 0.0005)], 16);
    let file = write(dir, "data.csv", &data);
    let free = ["learner.learning_rate=1e-5..1e-3", "learner.exploration_std=1e-4..1.6e-3"];
    let mut req = request(config(&[]), file, &free);
    // The default budget. With 10 start points and one local search the fit
    // of this surface can end in the far valley of fast learning and little
    // exploration; 24 points and 3 searches find the optimum.
    req.budget = Budget::default();
    req
}
