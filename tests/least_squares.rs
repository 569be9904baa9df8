//! The learner's two least-squares solvers (docs/model.md §5 item 9) on whole
//! jobs: the updating path (the default) follows the direct QR (the
//! reference path, `learner.direct_least_squares = true`) stride by stride.
//!
//! Not to the last bit: the two round differently (about 1e-13 relative in
//! a fit), and the learner's closed loop amplifies any difference about
//! tenfold every 100-200 strides, a difference of one unit in the last
//! place included. Over a few hundred strides they agree closely; over a
//! whole protocol they are two equally valid runs (see `learner::updating`).

use gaitsweep::config::Config;
use gaitsweep::job::{Job, JobResult, StrideRecord};

type Run = (JobResult, Vec<StrideRecord>);

fn run(config: &Config, direct: bool, seed: u64) -> Run {
    let mut c = config.clone();
    c.learner.direct_least_squares = direct;
    Job::new(c).unwrap().run_recorded(seed)
}

/// Worst differences over the records of two runs.
#[derive(Debug, Default)]
struct Worst {
    /// `p_bar` and `p` (absolute).
    set_points: f64,
    /// Gradient, relative to the direct run's largest component.
    gradient: f64,
    /// Fit residuals, relative.
    residuals: f64,
    /// Body: states after each stride, cost (absolute).
    body: f64,
}

fn compare((direct, direct_records): &Run, (updating, updating_records): &Run) -> Worst {
    assert_eq!(direct_records.len(), updating_records.len());
    assert_eq!(direct.fall, updating.fall);
    assert_eq!(direct.fit_failures, updating.fit_failures);
    assert_eq!(direct.first_fit_failure, updating.first_fit_failure);
    let mut w = Worst::default();
    let max_diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    for (d, u) in direct_records.iter().zip(updating_records) {
        assert_eq!(d.fit_failed, u.fit_failed, "stride {}", d.stride);
        w.set_points = w.set_points.max(max_diff(&d.p_good.0, &u.p_good.0)).max(max_diff(&d.p_tried.0, &u.p_tried.0));
        let scale = d.gradient.iter().map(|g| g.abs()).fold(0.0, f64::max);
        if scale > 0.0 {
            w.gradient = w.gradient.max(max_diff(&d.gradient, &u.gradient) / scale);
        }
        let rel = |a: f64, b: f64| if a.is_nan() && b.is_nan() { 0.0 } else { (a - b).abs() / a.abs() };
        w.residuals =
            w.residuals.max(rel(d.cost_residual, u.cost_residual)).max(rel(d.dynamics_residual, u.dynamics_residual));
        w.body = w.body.max(max_diff(&d.state_after, &u.state_after)).max((d.objective - u.objective).abs());
    }
    w
}

fn short(strides: usize, settings: &[(&str, &str)]) -> Config {
    let mut c = Config::default();
    c.protocol.strides = Some(strides);
    for (path, value) in settings {
        c.set_str(path, value).unwrap();
    }
    c
}

/// Largest differences allowed over 300 strides: about 10x those measured
/// (seeds 1-3; set-points absolute, gradient and residuals relative, body
/// absolute).
struct Tolerance {
    set_points: f64,
    gradient: f64,
    residuals: f64,
    body: f64,
}

const WELL_CONDITIONED: Tolerance = Tolerance { set_points: 1e-11, gradient: 3e-8, residuals: 3e-6, body: 1e-9 };
/// The pulse phase turns slowly from stride to stride (the period is
/// close to a stride's): its columns are nearly collinear with the drift
/// of `p`, the windows 10x worse conditioned, the fits 10x further apart.
const PHASE_INPUT: Tolerance = Tolerance { set_points: 3e-9, gradient: 1e-4, residuals: 1e-6, body: 2e-7 };

#[test]
fn the_updating_path_follows_the_direct_qr_on_short_jobs() {
    let cases = [
        ("reference", short(300, &[]), WELL_CONDITIONED),
        (
            "no internal model, N = 15",
            short(300, &[("learner.internal_model", "false"), ("learner.memory_length", "15")]),
            WELL_CONDITIONED,
        ),
        ("state noise", short(300, &[("noise.state", "1e-4")]), WELL_CONDITIONED),
        (
            "phase input",
            short(300, &[("learner.phase_input", "true"), ("periodic_exo.magnitude", "0.05")]),
            PHASE_INPUT,
        ),
    ];
    for (name, config, tol) in &cases {
        for seed in 1..=3 {
            let w = compare(&run(config, true, seed), &run(config, false, seed));
            assert!(w.set_points < tol.set_points, "{name}, seed {seed}: set-points differ by {:e}", w.set_points);
            assert!(w.gradient < tol.gradient, "{name}, seed {seed}: gradients differ by {:e}", w.gradient);
            assert!(w.residuals < tol.residuals, "{name}, seed {seed}: residuals differ by {:e}", w.residuals);
            assert!(w.body < tol.body, "{name}, seed {seed}: the body differs by {:e}", w.body);
        }
    }
}

#[test]
fn zero_exploration_fails_the_same_fits_in_both() {
    let config = short(200, &[("learner.exploration_std", "0")]);
    let (d, u) = (run(&config, true, 4), run(&config, false, 4));
    let w = compare(&d, &u);
    assert_eq!(u.0.fit_failures, 170);
    assert_eq!(u.0.first_fit_failure.map(|(stride, _)| stride), Some(31));
    assert_eq!(w.gradient, 0.0);
    assert_eq!(format!("{:?}", d.1), format!("{:?}", u.1));
}

#[test]
fn the_switch_is_a_setting_by_path_and_in_toml() {
    let mut c = Config::default();
    assert!(!c.learner.direct_least_squares, "the updating path is the default");
    c.set_str("learner.direct_least_squares", "true").unwrap();
    assert!(c.learner.direct_least_squares);
    let from_toml =
        Config::overlay_str(&Config::default(), "[learner]\ndirect_least_squares = true\n", "test").unwrap();
    assert!(from_toml.learner.direct_least_squares);
    let e = Config::default().set_str("learner.direct_least_squares", "1").unwrap_err();
    assert_eq!(e.to_string(), "`learner.direct_least_squares` = 1: must be true or false");
}
