//! `gaitsweep simulate`: one job, its summary printed (or as one JSON
//! object) and its per-stride trace written.

use std::path::{Path, PathBuf};

use clap::Args;
use serde::Serialize;

use super::{CliError, ConfigArgs, api, check_path_text, seed_value, whole_number};
use crate::export::write_parquet;
use crate::job::{Job, JobResult};
use crate::metrics::{EARLY_STRIDES, LATE_STRIDES, PhaseSummary};

#[derive(Args)]
pub(super) struct SimulateArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Job seed of the noise streams (0 to 2^63 - 1, as a sweep's jobs' seeds).
    #[arg(long, default_value_t = 1, value_parser = seed_value)]
    seed: u64,
    /// Strides to walk (default: the protocol's run-length rule).
    #[arg(long, value_parser = whole_number)]
    strides: Option<usize>,
    /// Write the per-stride records as Parquet.
    #[arg(long, value_name = "OUT.parquet")]
    trace: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

pub(super) fn simulate(a: SimulateArgs) -> Result<(), CliError> {
    let config = api::simulate_config(&a.config, a.strides)?;
    if let Some(t) = &a.trace {
        check_path_text("--trace", t)?;
        check_output_path(t, "parquet")?;
    }
    let sim = api::simulate_job(config, a.seed, a.trace.is_some())?;
    if let (Some(path), Some((table, meta))) = (&a.trace, sim.trace()) {
        write_parquet(path, &table, &meta).map_err(|e| CliError::failure(format!("{}: {e}", path.display())))?;
    }
    if a.json {
        say!("{}", sim.json());
    } else {
        print_simulate(&sim.job, &sim.result, &sim.phases, sim.seed);
    }
    Ok(())
}

/// Refuses an output path whose folder does not exist or whose extension is wrong.
pub fn check_output_path(path: &Path, ext: &str) -> Result<(), CliError> {
    if path.extension().and_then(|e| e.to_str()) != Some(ext) {
        return Err(CliError::input(format!("{}: the output file must end in .{ext}", path.display())));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(CliError::input(format!("{}: folder {} does not exist", path.display(), dir.display())));
    }
    Ok(())
}

/// `simulate --json`'s object (serde_json writes its keys in order of name).
#[derive(Serialize)]
struct SimulateJson<'a> {
    protocol: &'a str,
    seed: u64,
    strides: usize,
    strides_requested: usize,
    fell: bool,
    fall: Option<FallJson>,
    fit_failures: usize,
    first_fit_failure: Option<FitFailureJson>,
    wall_seconds: f64,
    /// Null when not finite (no stride walked), as every non-finite number.
    us_per_stride: f64,
    phases: Vec<PhaseJson<'a>>,
}

/// Where and why the job fell.
#[derive(Serialize)]
struct FallJson {
    stride: u32,
    reason: crate::model::FallKind,
    detail: String,
}

/// The first stride whose internal-model fit failed.
#[derive(Serialize)]
struct FitFailureJson {
    stride: u32,
    reason: String,
}

/// One phase's early and late window means (null where not finite).
#[derive(Serialize)]
struct PhaseJson<'a> {
    label: &'a str,
    first_stride: u32,
    last_stride: u32,
    early: Means,
    late: Means,
}

#[derive(Serialize)]
struct Means {
    energy_rate: f64,
    step_length_asymmetry: f64,
    step_time_asymmetry: f64,
}

impl From<&crate::metrics::WindowMeans> for Means {
    fn from(m: &crate::metrics::WindowMeans) -> Self {
        Means {
            energy_rate: m.energy_rate,
            step_length_asymmetry: m.step_length_asymmetry,
            step_time_asymmetry: m.step_time_asymmetry,
        }
    }
}

pub(super) fn simulate_json(job: &Job, result: &JobResult, phases: &[PhaseSummary], seed: u64) -> serde_json::Value {
    let value = SimulateJson {
        protocol: &job.config.protocol.name,
        seed,
        strides: result.strides_walked,
        strides_requested: result.strides_requested,
        fell: result.fell(),
        fall: result.fall.as_ref().map(|f| FallJson {
            stride: f.stride,
            reason: f.fall.fall.kind,
            detail: f.to_string(),
        }),
        fit_failures: result.fit_failures,
        first_fit_failure: result
            .first_fit_failure
            .map(|(s, why)| FitFailureJson { stride: s, reason: why.to_string() }),
        wall_seconds: result.wall_seconds,
        us_per_stride: result.us_per_stride(),
        phases: phases
            .iter()
            .map(|p| PhaseJson {
                label: &p.label,
                first_stride: p.first_stride,
                last_stride: p.last_stride,
                early: (&p.early).into(),
                late: (&p.late).into(),
            })
            .collect(),
    };
    serde_json::to_value(value).expect("plain data serializes")
}

fn print_simulate(job: &Job, result: &JobResult, phases: &[PhaseSummary], seed: u64) {
    say!(
        "{} (seed {seed}): walked {} of {} strides{}",
        job.config.protocol.name,
        result.strides_walked,
        result.strides_requested,
        match &result.fall {
            None => ", did not fall".to_string(),
            Some(f) => format!("; {f}"),
        }
    );
    say!(
        "{:<10} {:>11}  {:>17}  {:>17}  {:>17}",
        "phase",
        "strides",
        "energy rate",
        "step length asym",
        "step time asym"
    );
    say!("{:<10} {:>11}  {:>17}  {:>17}  {:>17}", "", "", "early     late", "early     late", "early     late");
    for p in phases {
        let span = if p.first_stride == 0 { "-".to_string() } else { format!("{}-{}", p.first_stride, p.last_stride) };
        say!(
            "{:<10} {:>11}  {:>8.5} {:>8.5}  {:>+8.4} {:>+8.4}  {:>+8.4} {:>+8.4}",
            p.label,
            span,
            p.early.energy_rate,
            p.late.energy_rate,
            p.early.step_length_asymmetry,
            p.late.step_length_asymmetry,
            p.early.step_time_asymmetry,
            p.late.step_time_asymmetry
        );
    }
    say!("(early: first {EARLY_STRIDES} strides after the ramp; late: last {LATE_STRIDES} strides of the phase)");
    if result.fit_failures > 0 {
        let (s, why) = result.first_fit_failure.expect("counted");
        say!("warning: the learner's fit failed in {} strides, first at stride {s}: {why}", result.fit_failures);
    }
    say!("wall time {:.4} s, {:.2} µs per stride", result.wall_seconds, result.us_per_stride());
}
