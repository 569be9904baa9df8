//! Runs every job of a sweep spec twice, under two variants of its base
//! configuration, and compares the summary rows column by column: by
//! default the direct QR (`learner.direct_least_squares = true`) against
//! the updating least squares (docs/model.md §5 item 9).
//!
//! ```text
//! cargo run --release --example compare_least_squares -- SPEC [options]
//!   --a PATH=VALUE   a setting of variant A (default learner.direct_least_squares=true)
//!   --b PATH=VALUE   a setting of variant B (default learner.direct_least_squares=false)
//!   --nudge          B is A with learner.initial_set_points.0 one unit in the last place higher
//!   --set PATH=VALUE an override of the spec (as `gaitsweep run --set`)
//! ```
//!
//! For each column: the largest relative difference, in how many jobs it
//! exceeds 1e-9, and the paired mean difference `B - A` in standard errors
//! (the same seeds run in both, so the pairs are not independent draws).

use std::path::PathBuf;

use gaitsweep::biped::BipedModel;
use gaitsweep::config::Config;
use gaitsweep::protocol::Protocol;
use gaitsweep::sweep::{Cell, JobOutput, LoadedSpec, Model, Plan};
use rayon::prelude::*;

struct Options {
    spec: PathBuf,
    a: Vec<String>,
    b: Vec<String>,
    nudge: bool,
    overrides: Vec<String>,
}

fn options() -> Result<Options, String> {
    let mut args = std::env::args().skip(1);
    let spec = PathBuf::from(args.next().ok_or("usage: compare_least_squares SPEC [options]")?);
    let mut o = Options { spec, a: Vec::new(), b: Vec::new(), nudge: false, overrides: Vec::new() };
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs PATH=VALUE"));
        match flag.as_str() {
            "--a" => o.a.push(value()?),
            "--b" => o.b.push(value()?),
            "--set" => o.overrides.push(value()?),
            "--nudge" => o.nudge = true,
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    if o.a.is_empty() {
        o.a.push("learner.direct_least_squares=true".into());
    }
    if o.b.is_empty() && !o.nudge {
        o.b.push("learner.direct_least_squares=false".into());
    }
    Ok(o)
}

/// The spec's base configuration (as `gaitsweep run` builds it) with `extra`.
fn base(loaded: &LoadedSpec, extra: &[String]) -> Result<Config, String> {
    let b = &loaded.spec.base;
    let mut c = Config::preset(b.preset.as_deref().unwrap_or("reference")).map_err(|e| e.to_string())?;
    if let Some(file) = &b.config {
        c = Config::overlay_file(&c, &loaded.relative(file)).map_err(|e| e.to_string())?;
    }
    if let Some(p) = &b.protocol {
        let arg = if Protocol::preset(p).is_some() { p.clone() } else { loaded.relative(p).display().to_string() };
        c.protocol = Protocol::load(&arg).map_err(|e| e.to_string())?;
    }
    for (path, v) in &loaded.spec.set {
        c.set(path, v.clone()).map_err(|e| e.to_string())?;
    }
    for a in extra {
        let (path, v) = a.split_once('=').ok_or(format!("`{a}` is not PATH=VALUE"))?;
        c.set_str(path, v).map_err(|e| e.to_string())?;
    }
    Ok(c)
}

/// Per column: worst relative difference and its job, jobs over 1e-9,
/// paired differences of the finite values.
#[derive(Default)]
struct Column {
    worst: (f64, usize),
    over: usize,
    differences: Vec<f64>,
    mismatched: usize,
}

fn compare(outputs: &[(JobOutput, JobOutput)], width: usize) -> Vec<Column> {
    let mut columns: Vec<Column> = (0..width).map(|_| Column::default()).collect();
    for (job, (a, b)) in outputs.iter().enumerate() {
        for (c, (u, v)) in columns.iter_mut().zip(a.values.iter().zip(&b.values)) {
            match (u, v) {
                (Cell::F64(u), Cell::F64(v)) if u.is_finite() && v.is_finite() => {
                    let d = if u == v { 0.0 } else { (u - v).abs() / u.abs().max(v.abs()) };
                    if d > c.worst.0 {
                        c.worst = (d, job);
                    }
                    c.over += (d > 1e-9) as usize;
                    c.differences.push(v - u);
                }
                (Cell::F64(u), Cell::F64(v)) if u.is_nan() && v.is_nan() => {}
                (u, v) => c.mismatched += (u != v) as usize,
            }
        }
    }
    columns
}

/// Mean of `d` over its standard error.
fn paired_z(d: &[f64]) -> f64 {
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    if var > 0.0 { mean / (var / n).sqrt() } else { 0.0 }
}

fn main() -> Result<(), String> {
    let o = options()?;
    let loaded = LoadedSpec::load(&o.spec, &o.overrides).map_err(|e| e.to_string())?;
    let config_a = base(&loaded, &o.a)?;
    let mut config_b = base(&loaded, &o.b)?;
    if o.nudge {
        config_b = config_a.clone();
        let p = &mut config_b.learner.initial_set_points[0];
        *p = f64::from_bits(p.to_bits() + 1);
    }
    let (a, b) =
        (BipedModel::new(config_a).map_err(|e| e.to_string())?, BipedModel::new(config_b).map_err(|e| e.to_string())?);
    let plan = Plan::new(&loaded.spec, &a).map_err(|e| e.to_string())?;
    let outputs: Vec<(JobOutput, JobOutput)> = (0..plan.len())
        .into_par_iter()
        .map(|i| {
            let j = plan.job(i);
            (a.run(&j, None), b.run(&j, None))
        })
        .collect();
    let seconds = |pick: fn(&(JobOutput, JobOutput)) -> f64| outputs.iter().map(pick).sum::<f64>();
    println!(
        "{}: {} jobs; job time A {:.2} s, B {:.2} s",
        loaded.spec.name,
        outputs.len(),
        seconds(|p| p.0.wall_seconds),
        seconds(|p| p.1.wall_seconds)
    );
    for (job, (x, y)) in outputs.iter().enumerate() {
        if x.status != y.status || x.status_stride != y.status_stride {
            println!(
                "job {job}: {:?} at {:?} in A, {:?} at {:?} in B",
                x.status, x.status_stride, y.status, y.status_stride
            );
        }
    }
    println!("{:<34} {:>10} {:>5} {:>6} {:>8}", "column", "max rel", "job", ">1e-9", "z(B-A)");
    for (spec, c) in a.columns().iter().zip(compare(&outputs, a.columns().len())) {
        if c.worst.0 > 0.0 || c.mismatched > 0 {
            let z = paired_z(&c.differences);
            println!("{:<34} {:>10.2e} {:>5} {:>6} {:>8.2}", spec.name, c.worst.0, c.worst.1, c.over, z);
        }
        if c.mismatched > 0 {
            println!("{:<34} {} jobs differ in kind (null, non-finite, integer)", "", c.mismatched);
        }
    }
    Ok(())
}
