//! Why NLMS with a finite gradient horizon learns the wrong way
//! (docs/model.md §5.9): its diagonally preconditioned step cannot identify
//! the fitted dynamics `A` along the nearly collinear states (the body's
//! speed and the swing foot's), `A` becomes unstable, and the horizon's
//! `F M_K B` amplifies it; the window, on the same strides, is fine. The
//! covariance preconditioner (`learner.nlms_preconditioner = "covariance"`)
//! identifies `A` and learns the right way.
//!
//! Each test replays the job's own strides through a filter of its own and
//! checks first that the replay is the job's learner (its gradients, bit
//! for bit up to rounding), so the measurements are the learner's.

use gaitsweep::config::Config;
use gaitsweep::job::{Job, StrideRecord};
use gaitsweep::learner::nlms::Nlms;
use gaitsweep::learner::{LinearModel, NlmsPreconditioner, Window, horizon_gradient};
use gaitsweep::metrics::PhaseMetrics;
use gaitsweep::protocol::Protocol;

/// The first split phase's strides in classic-split start at 548; the
/// measurements are taken from 700 on, after the split's onset.
const MEASURED: std::ops::Range<u32> = 700..1400;

fn rho(m: &LinearModel) -> f64 {
    m.a.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

fn cos(a: &[f64; 8], b: &[f64; 8]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let norm = |v: &[f64; 8]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    dot / (norm(a) * norm(b))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// classic-split with NLMS and a horizon of 5 strides, no momentum (the
/// reference's), the preconditioner given.
fn config(preconditioner: &str, strides: Option<usize>) -> Config {
    let mut c = Config::preset("reference").unwrap();
    c.protocol = Protocol::load("classic-split").unwrap();
    c.set("learner.model_update", toml::Value::String("nlms".into())).unwrap();
    c.set("learner.gradient_horizon", toml::Value::Integer(5)).unwrap();
    c.set("learner.nlms_preconditioner", toml::Value::String(preconditioner.into())).unwrap();
    c.protocol.strides = strides;
    c
}

/// The medians over [`MEASURED`] of the spectral radius of NLMS's and the
/// window's `A`, and of the cosines of their `g_5` with the window's
/// steady-state gradient (which stands in for the true gradient), from a
/// replay of the job's strides.
struct Replayed {
    rho_nlms: f64,
    rho_window: f64,
    cos_nlms: f64,
    cos_window: f64,
}

fn replay(records: &[StrideRecord], mut nlms: Nlms) -> Replayed {
    let mut window = Window::new(30);
    let (mut rho_n, mut rho_w, mut cos_n, mut cos_w) = (vec![], vec![], vec![], vec![]);
    for r in records {
        let before: [f64; 4] = r.state_before[1..5].try_into().unwrap();
        let after: [f64; 4] = r.state_after[1..5].try_into().unwrap();
        nlms.push_with(&before, &r.p_tried.0, &[], &after, r.objective_measured);
        window.push_with(&before, &r.p_tried.0, &[], &after, r.objective_measured);
        if r.stride < 31 {
            continue;
        }
        let (mn, mw) = (nlms.fit().unwrap(), window.fit().unwrap());
        let g5 = horizon_gradient(&mn, 5).unwrap();
        // The replay is the job's own learner.
        let scale = r.gradient.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let off = g5.iter().zip(&r.gradient).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(off <= 1e-9 * scale, "stride {}: the replay's gradient is off by {off} of {scale}", r.stride);
        if MEASURED.contains(&r.stride) {
            let steady = mw.gradient(true).unwrap();
            rho_n.push(rho(&mn));
            rho_w.push(rho(&mw));
            cos_n.push(cos(&g5, &steady));
            cos_w.push(cos(&horizon_gradient(&mw, 5).unwrap(), &steady));
        }
    }
    Replayed { rho_nlms: median(rho_n), rho_window: median(rho_w), cos_nlms: median(cos_n), cos_window: median(cos_w) }
}

fn recorded(c: Config, seed: u64) -> Vec<StrideRecord> {
    let (result, records) = Job::new(c).unwrap().run_recorded(seed);
    assert!(result.fall.is_none());
    records
}

const LAMBDA: f64 = 1.0 - 1.0 / 30.0;

#[test]
fn nlms_fits_an_unstable_a_on_the_split_and_the_horizon_amplifies_it() {
    let records = recorded(config("diagonal", Some(MEASURED.end as usize)), 4);
    let r = replay(&records, Nlms::new(0.4, LAMBDA, 0));
    // Measured with 0.2.0 (seed 4): 2.01, 0.90, -0.31, +0.99.
    assert!(r.rho_nlms > 1.5, "NLMS's A: {}", r.rho_nlms);
    assert!(r.rho_window < 0.95, "the window's A: {}", r.rho_window);
    assert!(r.cos_nlms < 0.0, "NLMS's g_5 against the steady gradient: {}", r.cos_nlms);
    assert!(r.cos_window > 0.9, "the window's g_5 against the steady gradient: {}", r.cos_window);
}

#[test]
fn the_covariance_preconditioner_identifies_a_and_the_horizon_gradient_is_right() {
    let records = recorded(config("covariance", Some(MEASURED.end as usize)), 4);
    let nlms = Nlms::with_preconditioner(0.4, LAMBDA, 0, NlmsPreconditioner::Covariance);
    let r = replay(&records, nlms);
    assert!(r.rho_nlms < 0.95, "NLMS's A: {}", r.rho_nlms);
    assert!(r.cos_nlms > 0.9, "NLMS's g_5 against the steady gradient: {}", r.cos_nlms);
}

/// The split's late step length asymmetry of seed 4's whole job.
fn split_late_sla(preconditioner: &str) -> f64 {
    let job = Job::new(config(preconditioner, None)).unwrap();
    let mut metrics = PhaseMetrics::of(&job);
    let result = job.run(4, &mut [&mut metrics]);
    assert!(result.fall.is_none());
    let summaries = metrics.summaries();
    let split = summaries.iter().find(|p| p.label == "split").expect("classic-split has a split phase");
    split.late.step_length_asymmetry
}

#[test]
fn with_the_covariance_preconditioner_step_length_learns_the_right_way() {
    // The default's wrong-way learning (seed 4: -0.281 with 0.2.0) and its
    // removal: the split's steady optimum has SLA +0.036, and the start is
    // about -0.16.
    let diagonal = split_late_sla("diagonal");
    let covariance = split_late_sla("covariance");
    assert!(diagonal < -0.1, "diagonal: {diagonal}");
    assert!(covariance > 0.0, "covariance: {covariance}");
}
