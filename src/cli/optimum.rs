//! `gaitsweep optimum`: the steady-state optimum at constant belt speeds,
//! compared with where learning ends, and its cost landscape.

use clap::Args;
use serde::Serialize;

use super::{CliError, ConfigArgs, api, seed_value, whole_number};
use crate::landscape::{LandscapeError, LandscapeRequest};
use crate::optimum::{Comparison, OptimumError, OptimumRequest};

#[derive(Args)]
pub(super) struct OptimumArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Belt 1 speed (non-dimensional, negative).
    #[arg(long, default_value_t = OptimumRequest::default().speeds[0], allow_hyphen_values = true)]
    belt1: f64,
    /// Belt 2 speed.
    #[arg(long, default_value_t = OptimumRequest::default().speeds[1], allow_hyphen_values = true)]
    belt2: f64,
    /// Strides of the comparison learning run at these speeds (0: none).
    #[arg(long, default_value_t = OptimumRequest::default().learn_strides, value_parser = whole_number)]
    learn_strides: usize,
    /// Seed of the comparison learning run (0 to 2^63 - 1).
    #[arg(long, default_value_t = OptimumRequest::default().seed, value_parser = seed_value)]
    seed: u64,
    /// Nelder-Mead iterations at most.
    #[arg(long, default_value_t = OptimumRequest::default().max_iters)]
    max_iters: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Also walk the cost landscape through the optimum (docs/model.md §10.1) and
    /// write DIR/landscape.parquet and its two charts (SVG + PNG).
    #[arg(long, value_name = "DIR")]
    landscape: Option<std::path::PathBuf>,
    /// Landscape points on each side of the optimum, per asymmetry.
    #[arg(long, default_value_t = LandscapeRequest::default().points)]
    landscape_points: usize,
    /// Spacing of the landscape's asymmetry targets.
    #[arg(long, default_value_t = LandscapeRequest::default().step)]
    landscape_step: f64,
}

impl From<OptimumError> for CliError {
    fn from(e: OptimumError) -> Self {
        match e {
            OptimumError::BeltSpeed { .. }
            | OptimumError::LearnStrides(_)
            | OptimumError::MaxIters(_)
            | OptimumError::Config(_) => CliError::input(e.to_string()),
            _ => CliError::failure(e.to_string()),
        }
    }
}

pub(super) fn optimum(a: OptimumArgs) -> Result<(), CliError> {
    let config = a.config.resolve()?;
    let req = OptimumRequest {
        speeds: [a.belt1, a.belt2],
        learn_strides: a.learn_strides,
        seed: a.seed,
        max_iters: a.max_iters,
    };
    let walk = LandscapeRequest { points: a.landscape_points, step: a.landscape_step, max_iters: a.max_iters };
    let (c, landscape) = api::optimum_answer(&config, &req, a.landscape.as_deref().map(|dir| (dir, &walk)))?;
    if a.json {
        say!("{}", api::optimum_value(&c, landscape.as_ref()));
    } else {
        print_optimum(&c);
        if let Some((files, l)) = &landscape {
            print_landscape(l, files);
        }
    }
    Ok(())
}

fn print_landscape(l: &crate::landscape::Landscape, files: &[std::path::PathBuf]) {
    let k = |c: Option<f64>| c.map_or("-".into(), |v| format!("{v:.4}"));
    say!("landscape: {} points; curvature d2J/da2 at the optimum:", l.points.len());
    say!("  along step length asymmetry {}, along step time asymmetry {}", k(l.curvature[0]), k(l.curvature[1]));
    for f in files {
        say!("wrote {}", f.display());
    }
}

impl From<LandscapeError> for CliError {
    fn from(e: LandscapeError) -> Self {
        match e {
            LandscapeError::Points(_) | LandscapeError::Step(_) | LandscapeError::NotAFolder(_) => {
                CliError::input(e.to_string())
            }
            LandscapeError::Optimum(o) => o.into(),
            _ => CliError::failure(e.to_string()),
        }
    }
}

/// A steady gait as `optimum --json` writes it (serde_json writes keys in
/// order of name).
#[derive(Serialize)]
struct GaitJson<'a> {
    objective: f64,
    energy_rate: f64,
    step_length_asymmetry: f64,
    step_time_asymmetry: f64,
    theta_end: [f64; 2],
    set_points: &'a crate::model::SetPoints,
}

impl<'a> GaitJson<'a> {
    fn of(g: &crate::model::steady::SteadyGait, p: &'a crate::model::SetPoints) -> Self {
        GaitJson {
            objective: g.objective,
            energy_rate: g.energy_rate,
            step_length_asymmetry: g.step_length_asymmetry,
            step_time_asymmetry: g.step_time_asymmetry,
            theta_end: g.theta_end,
            set_points: p,
        }
    }
}

/// Where the comparison learning run ended (`steady`: its steady gait, if
/// it walked to the end and settled).
#[derive(Serialize)]
struct LearnedJson<'a> {
    strides: usize,
    fell: bool,
    steady: Option<GaitJson<'a>>,
}

/// `optimum --json`'s object (without `landscape`, which `api::optimum_value` adds).
#[derive(Serialize)]
struct OptimumJson<'a> {
    speeds: [f64; 2],
    start: Option<GaitJson<'a>>,
    optimum: GaitJson<'a>,
    iterations: u64,
    learned: Option<LearnedJson<'a>>,
}

pub(super) fn optimum_json(c: &Comparison) -> serde_json::Value {
    let learned = c.learned.as_ref().map(|l| LearnedJson {
        strides: l.strides,
        fell: l.fall.is_some(),
        steady: match (&l.gait, &l.p) {
            (Some(g), Some(p)) => Some(GaitJson::of(g, p)),
            _ => None,
        },
    });
    let value = OptimumJson {
        speeds: c.speeds,
        start: c.start.1.as_ref().map(|g| GaitJson::of(g, &c.start.0)),
        optimum: GaitJson::of(&c.optimum.gait, &c.optimum.p),
        iterations: c.optimum.iterations,
        learned,
    };
    serde_json::to_value(value).expect("plain data serializes")
}

fn print_optimum(c: &Comparison) {
    use crate::model::steady::SteadyGait;
    say!(
        "steady-state optimum at belt speeds {} / {} ({} Nelder-Mead iterations)",
        c.speeds[0],
        c.speeds[1],
        c.optimum.iterations
    );
    let learned_gait = c.learned.as_ref().and_then(|l| l.gait.as_ref());
    let row = |name: &str, f: &dyn Fn(&SteadyGait) -> f64| {
        let cell = |g: Option<&SteadyGait>| g.map_or("-".to_string(), |g| format!("{:>12.6}", f(g)));
        say!(
            "{name:<24} {:>12} {:>12} {:>12}",
            cell(c.start.1.as_ref()),
            cell(learned_gait),
            cell(Some(&c.optimum.gait))
        );
    };
    say!("{:<24} {:>12} {:>12} {:>12}", "", "start", "learned", "optimum");
    row("cost J", &|g| g.objective);
    row("energy rate", &|g| g.energy_rate);
    row("step length asymmetry", &|g| g.step_length_asymmetry);
    row("step time asymmetry", &|g| g.step_time_asymmetry);
    row("theta_end odd", &|g| g.theta_end[0]);
    row("theta_end even", &|g| g.theta_end[1]);
    let p_learned = c.learned.as_ref().and_then(|l| l.p);
    for k in 0..8 {
        say!(
            "{:<24} {:>12.6} {:>12} {:>12.6}",
            format!("p{}", k + 1),
            c.start.0[k],
            p_learned.map_or("-".to_string(), |p| format!("{:>12.6}", p[k])),
            c.optimum.p[k]
        );
    }
    if let Some(l) = &c.learned {
        say!("learned: the learner's set-points after {} strides at these speeds (seed {})", l.strides, l.seed);
        if let Some(f) = &l.fall {
            say!("  the learning run {f}");
        }
    }
    say!("(the set-points are redundant through the feedback: compare the gaits, not p)");
}
