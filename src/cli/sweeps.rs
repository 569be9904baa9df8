//! `plan`, `run`, `merge` and `slurm`: the sweep engine on the command line.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use indicatif::{DecimalBytes, HumanDuration};

use super::CliError;
use super::api::{RunRequest, RunSetup, SpecSource};
use super::progress::Terminal;
use super::slurm::sh_path;
use crate::biped::{BipedModel, Variant};
use crate::config::{Config, Recipe, RecipePart, VariantError};
use crate::protocol::Protocol;
use crate::sweep::plan::MAX_JOBS_WITHOUT_YES;
use crate::sweep::run::summary_schema;
use crate::sweep::store::Store;
use crate::sweep::{Blame, LoadedSpec, Model, ModelError, Plan, Shard};

/// The one place where an error of the sweep engine becomes an exit code:
/// 2 for the user's input, 1 for a failure.
impl<E: Blame + std::fmt::Display> From<E> for CliError {
    fn from(e: E) -> Self {
        if e.is_input() { CliError::input(e.to_string()) } else { CliError::failure(e.to_string()) }
    }
}

/// The base configuration of a spec: preset, config file, protocol, `[set]`
/// (files relative to the spec). A `preset` or `protocol` in `[set]` (or a
/// `--set`) replaces `base.preset` / `base.protocol`.
pub fn base_config(loaded: &LoadedSpec) -> Result<Config, CliError> {
    compose(loaded, None, None)
}

/// The spec's base composed with `preset` and `protocol` (when given) in
/// place of its own: a variant of a preset or protocol axis.
fn compose(loaded: &LoadedSpec, preset: Option<&str>, protocol: Option<&str>) -> Result<Config, CliError> {
    let b = &loaded.spec.base;
    let origin = loaded.path.display();
    let named = |part: &'static str| -> Result<Option<String>, CliError> {
        match loaded.spec.set.get(part) {
            None => Ok(None),
            Some(toml::Value::String(name)) => Ok(Some(name.clone())),
            Some(v) => {
                let e = crate::config::ConfigError::PartNotAName { part, value: v.to_string() };
                Err(CliError::input(format!("{origin}: [set] {e}")))
            }
        }
    };
    let preset = preset.map(str::to_string).or(named("preset")?).or_else(|| b.preset.clone());
    let protocol = protocol.map(str::to_string).or(named("protocol")?).or_else(|| b.protocol.clone());
    let file = b.config.as_ref().map(|cf| loaded.relative(cf));
    let protocol = match &protocol {
        Some(p) => {
            let relative = loaded.relative(p);
            if Protocol::preset(p).is_none() && !relative.is_file() {
                // Both the name as written and the file looked for.
                let e = crate::protocol::ProtocolError::unknown(p, Some(&relative));
                return Err(CliError::input(format!("{origin}: base.protocol: {e}")));
            }
            Some(if Protocol::preset(p).is_some() { p.clone() } else { relative.display().to_string() })
        }
        None => None,
    };
    let set: Vec<(String, toml::Value)> = (loaded.spec.set.iter())
        .filter(|(k, _)| !crate::config::RECIPE_PARTS.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let recipe = Recipe { preset: preset.as_deref(), file: file.as_deref(), protocol: protocol.as_deref(), set: &set };
    Config::compose(&recipe).map_err(|e| {
        CliError::input(match e.part {
            RecipePart::Preset => format!("{origin}: base.preset: {e}"),
            RecipePart::File => e.to_string(),
            RecipePart::Protocol => format!("{origin}: base.protocol: {e}"),
            RecipePart::Set => format!("{origin}: [set] {e}"),
        })
    })
}

/// The variants of a spec's preset and protocol axes: every combination
/// of their names (a spec without them has none). One that does not
/// compose keeps its error, which the plan gives for that axis value.
pub fn variants(loaded: &LoadedSpec) -> Result<Vec<Variant>, CliError> {
    let factors = crate::sweep::spec::factors(&loaded.spec)?;
    let names = |part: &str| -> Vec<Option<String>> {
        let axis = factors.iter().flat_map(|f| &f.axes).find(|a| a.path == part);
        match axis {
            // Values that are not names are refused by the plan, with the axis named.
            Some(a) => a.values.iter().filter_map(|v| v.as_str().map(|s| Some(s.to_string()))).collect(),
            None => vec![None],
        }
    };
    let (presets, protocols) = (names("preset"), names("protocol"));
    if presets == [None] && protocols == [None] {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for preset in &presets {
        for protocol in &protocols {
            let config = compose(loaded, preset.as_deref(), protocol.as_deref()).map_err(|e| {
                // The axis value's own error, without the spec's name and part (the plan names the axis).
                let origin = format!("{}: ", loaded.path.display());
                let message = e.message.strip_prefix(&origin).unwrap_or(&e.message);
                let part = ["base.protocol: ", "base.preset: "].iter().find_map(|p| message.strip_prefix(p));
                VariantError(part.unwrap_or(message).to_string())
            });
            out.push(Variant { preset: preset.clone(), protocol: protocol.clone(), config });
        }
    }
    Ok(out)
}

pub(super) fn load(spec: &Path, set: &[String]) -> Result<(LoadedSpec, BipedModel), CliError> {
    SpecSource::File(spec.to_path_buf()).load(set)
}

fn default_threads() -> usize {
    crate::sweep::run::cores()
}

/// The flag that Ctrl-C sets: the jobs in flight finish and are recorded,
/// none starts after it; a second Ctrl-C while stopping exits at once (130).
pub(super) fn stop_on_ctrl_c() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        tell!("\nstopping: finishing the jobs in flight (Ctrl-C again to quit now)");
    });
    stop
}

pub(super) fn out_dir(loaded: &LoadedSpec, out: Option<PathBuf>) -> PathBuf {
    out.unwrap_or_else(|| PathBuf::from("results").join(&loaded.spec.name))
}

/// `seconds` in words: indicatif's `HumanDuration` ("25 seconds", "3
/// minutes"), which rounds to whole units, so below one second (the
/// quick sweep's whole run) a tenth is shown ("0.4 seconds") rather than
/// "0 seconds".
fn human_duration(seconds: f64) -> String {
    if (0.0..0.95).contains(&seconds) {
        format!("{seconds:.1} seconds")
    } else {
        HumanDuration(duration(seconds)).to_string()
    }
}

/// `seconds` as a `Duration`: an estimate too large for one shows as the
/// largest, a negative or undefined one as none.
fn duration(seconds: f64) -> Duration {
    Duration::try_from_secs_f64(seconds.max(0.0)).unwrap_or(if seconds.is_nan() {
        Duration::ZERO
    } else {
        Duration::MAX
    })
}

/// What `plan` shows, computed once for its text and its JSON.
pub(super) struct Planned<'m> {
    plan: Plan<'m>,
    threads: usize,
    per_job: f64,
    seconds: f64,
    bytes: f64,
    /// Of `bytes`, the parts' (they stay beside the merged tables).
    parts_bytes: f64,
    columns: usize,
}

/// The plan of `loaded` and its estimates on `threads` (default: all
/// cores), from a calibration run of sampled jobs.
pub(super) fn planned<'m>(
    loaded: &LoadedSpec,
    model: &'m BipedModel,
    yes: bool,
    threads: Option<usize>,
) -> Result<Planned<'m>, CliError> {
    let plan = Plan::of_loaded(loaded, model, yes)?;
    let threads = threads.unwrap_or_else(default_threads);
    crate::sweep::run::check_threads(threads)?;
    let calibration = crate::sweep::run::calibrate(&plan, model, threads)?;
    let per_job = calibration.per_job();
    let columns = summary_schema(&plan, model).len();
    let footprint = crate::sweep::run::Footprint::of(&plan, columns, &calibration);
    let (bytes, parts_bytes) = (footprint.total(), footprint.parts);
    let seconds = calibration.seconds(&plan, threads);
    Ok(Planned { plan, threads, per_job, seconds, bytes, parts_bytes, columns })
}

/// `plan --json`'s object (serde_json writes its keys in order of name).
#[derive(serde::Serialize)]
struct PlanJson<'a> {
    name: &'a str,
    axes: Vec<AxisJson<'a>>,
    design: Option<serde_json::Value>,
    cells: usize,
    replicates: u32,
    jobs: usize,
    traced_jobs: usize,
    columns: usize,
    threads: usize,
    seconds_per_job: f64,
    estimated_seconds: f64,
    estimated_bytes: f64,
    estimated_parts_bytes: f64,
    needs_yes: bool,
}

/// One axis of a plan: its factor, its number of values and its first and last.
#[derive(serde::Serialize)]
struct AxisJson<'a> {
    path: &'a str,
    factor: usize,
    values: usize,
    first: Option<String>,
    last: Option<String>,
    multiples_of: Option<&'a str>,
}

impl Planned<'_> {
    /// `plan --json`'s object.
    pub(super) fn json(&self) -> serde_json::Value {
        let plan = &self.plan;
        let n = plan.len();
        let axes = (plan.factors.iter().enumerate())
            .flat_map(|(k, f)| {
                f.axes.iter().map(move |a| AxisJson {
                    path: &a.path,
                    factor: k,
                    values: a.values.len(),
                    first: a.values.first().map(|v| v.to_string()),
                    last: a.values.last().map(|v| v.to_string()),
                    multiples_of: a.multiples_of.as_deref(),
                })
            })
            .collect();
        let value = PlanJson {
            name: &plan.name,
            axes,
            design: plan.design.as_ref().map(|d| d.describe_json()),
            cells: plan.cells(),
            replicates: plan.replicates,
            jobs: n,
            traced_jobs: plan.traced_jobs(),
            columns: self.columns,
            threads: self.threads,
            seconds_per_job: self.per_job,
            estimated_seconds: self.seconds,
            estimated_bytes: self.bytes,
            estimated_parts_bytes: self.parts_bytes,
            needs_yes: n > MAX_JOBS_WITHOUT_YES,
        };
        serde_json::to_value(value).expect("plain data serializes")
    }
}

pub fn plan(spec: &Path, set: &[String], yes: bool, threads: Option<usize>, json: bool) -> Result<(), CliError> {
    let (loaded, model) = load(spec, set)?;
    let p = planned(&loaded, &model, yes, threads)?;
    if json {
        say!("{}", p.json());
    } else {
        print_plan(&loaded, &p);
    }
    Ok(())
}

/// A design in words: its kind and size, and each parameter's range.
fn describe_design(d: &crate::sweep::design::PlannedDesign) -> String {
    use crate::design::{Kind, Scale};
    let kind = match d.spec.kind {
        Kind::Sobol { samples, second_order, scramble } => format!(
            "sobol, {samples} samples ({}, {}): {} rows",
            if second_order { "second order" } else { "first and total order" },
            if scramble { "scrambled" } else { "unscrambled" },
            d.rows()
        ),
        Kind::Morris { trajectories, levels } => {
            format!("morris, {trajectories} trajectories on {levels} levels: {} rows", d.rows())
        }
        Kind::Lhs { samples } => format!("lhs, {samples} points"),
        Kind::Random { samples } => format!("random, {samples} points"),
    };
    let params: Vec<String> = (d.spec.problem.parameters.iter().enumerate())
        .map(|(j, p)| {
            let scale = if p.scale == Scale::Log { ", log" } else { "" };
            let integer = if d.is_integer(j) { ", whole numbers" } else { "" };
            format!("{} in [{}, {}]{scale}{integer}", p.name, p.lo, p.hi)
        })
        .collect();
    format!("{kind}; parameters: {}", params.join("; "))
}

fn print_plan(loaded: &LoadedSpec, p: &Planned) {
    let plan = &p.plan;
    let (n, traced, threads) = (plan.len(), plan.traced_jobs(), p.threads);
    say!("sweep `{}` ({})", plan.name, loaded.path.display());
    for (k, f) in plan.factors.iter().enumerate() {
        let zipped = f.axes.len() > 1;
        for a in &f.axes {
            let vals: Vec<String> = a.values.iter().map(|v| v.to_string()).collect();
            let shown = if vals.len() <= 6 {
                vals.join(", ")
            } else {
                format!("{}, {}, ..., {}", vals[0], vals[1], vals[vals.len() - 1])
            };
            let of = a.multiples_of.as_ref().map(|m| format!(" x {m}")).unwrap_or_default();
            say!(
                "  axis {}{}: {} ({} values{of}): {shown}",
                k + 1,
                if zipped { " (zipped)" } else { "" },
                a.path,
                a.values.len()
            );
        }
    }
    if let Some(d) = &plan.design {
        say!("  design: {}", describe_design(d));
        let grid = plan.cells() / d.rows();
        let grid = if grid == 1 { "1 grid cell".to_string() } else { format!("{grid} grid cells") };
        say!(
            "  {} cells ({grid} x {} design rows) x {} replicates = {n} jobs ({traced} with traces)",
            plan.cells(),
            d.rows(),
            plan.replicates
        );
    } else {
        say!("  {} cells x {} replicates = {n} jobs ({traced} with traces)", plan.cells(), plan.replicates);
    }
    say!(
        "  estimated run time: {} on {threads} thread(s) ({:.1} ms per job, from a calibration run)",
        human_duration(p.seconds),
        p.per_job * 1e3
    );
    say!(
        "  estimated output: {} ({} summary columns; {} of it the parts, which stay beside the merged tables)",
        DecimalBytes(p.bytes as u64),
        p.columns,
        DecimalBytes(p.parts_bytes as u64)
    );
    if n > MAX_JOBS_WITHOUT_YES {
        say!("  more than {MAX_JOBS_WITHOUT_YES} jobs: `run` needs --yes");
    }
}

/// `gaitsweep run`: the parsed arguments resolved into the engine's options.
pub(super) fn run(c: super::RunArgs) -> Result<(), CliError> {
    let request = RunRequest {
        spec: SpecSource::File(c.spec.spec),
        set: c.spec.set,
        yes: c.spec.yes,
        out: c.out,
        threads: c.threads,
        shard: c.shard,
        fresh: c.fresh,
        max_jobs: c.max_jobs,
    };
    let RunSetup { loaded, model, opts } = request.setup()?;
    let (shard, max_jobs) = (opts.shard, opts.max_jobs);
    let stop = stop_on_ctrl_c();
    let mut progress = Terminal::new();
    let r = crate::sweep::run::run(&loaded, &model, &opts, &mut progress, &stop)?;
    say!(
        "{}: {} jobs in {}{}; ran {} ({} ok, {} fell, {} error) in {}, {:.1} jobs/s",
        opts.out.display(),
        r.jobs_in_shard,
        if shard == Shard::ALL { "the sweep".to_string() } else { format!("shard {shard}") },
        if r.already_done > 0 { format!(", {} already done", r.already_done) } else { String::new() },
        r.ran,
        r.ok,
        r.fell,
        r.errors,
        human_duration(r.wall_seconds),
        r.ran as f64 / r.wall_seconds.max(1e-9)
    );
    if let Some(m) = &r.merged {
        say!(
            "wrote {} ({} rows){}",
            Store::new(&opts.out).summary_path().display(),
            m.rows,
            if m.traces > 0 {
                format!(" and {} ({} traces)", Store::new(&opts.out).traces_path().display(), m.traces)
            } else {
                String::new()
            }
        );
    } else if !r.interrupted {
        say!("shard done; when every shard is, run: gaitsweep merge {}", sh_path(&opts.out));
    }
    warn_skipped(&r.skipped);
    warn_set_aside(&r.set_aside);
    if r.interrupted && max_jobs.is_some_and(|m| r.ran >= m) {
        say!("stopped after {} jobs as asked (--max-jobs); run the same command again to continue", r.ran);
        return Ok(());
    }
    if r.interrupted {
        return Err(CliError {
            code: 130,
            message: format!(
                "interrupted; run the same command again to resume ({} jobs left)",
                r.jobs_in_shard - r.already_done - r.ran
            ),
        });
    }
    Ok(())
}

pub fn merge(dir: &Path) -> Result<(), CliError> {
    let model_for = |m: &crate::sweep::store::Manifest| -> Result<Box<dyn Model>, ModelError> {
        Ok(Box::new(BipedModel::from_description(&m.base_config)?))
    };
    let merged = crate::search::merge::merge_folder(dir, &model_for)?;
    let (r, store) = (&merged.report, Store::new(dir));
    say!("wrote {} ({} rows, {} traces)", store.summary_path().display(), r.rows, r.traces);
    if merged.search {
        say!("wrote {}", crate::search::locate::thresholds_path(&store).display());
    }
    warn_skipped(&r.skipped);
    warn_set_aside(&r.set_aside);
    if r.outside > 0 {
        tell!(
            "warning: {} finished jobs in parts/ are not in the sweep's plan (its grid was narrowed): they are left \
             out of summary.parquet and kept in parts/",
            r.outside
        );
    }
    if r.missing > 0 {
        tell!(
            "warning: {} jobs of the plan have no results yet (run the sweep or its shards again to finish them)",
            r.missing
        );
    }
    Ok(())
}

/// Says which parts were found empty or torn and set aside.
fn warn_set_aside(set_aside: &[(PathBuf, PathBuf)]) {
    for (from, to) in set_aside {
        tell!(
            "warning: {} was empty or torn (a crash before it reached the disk); set aside as {}, and its jobs \
             count as not done",
            from.display(),
            to.display()
        );
    }
}

/// Says how many journal lines were skipped as damaged, and the first few.
fn warn_skipped(skipped: &[crate::sweep::store::SkippedLine]) {
    if let Some(w) = skipped_warning(skipped) {
        tell!("warning: {w}");
    }
}

/// What the user is told of the journal lines skipped as damaged, if any.
pub fn skipped_warning(skipped: &[crate::sweep::store::SkippedLine]) -> Option<String> {
    if skipped.is_empty() {
        return None;
    }
    let shown: Vec<String> = skipped.iter().take(3).map(|s| s.to_string()).collect();
    let more = if skipped.len() > 3 { format!("; and {} more", skipped.len() - 3) } else { String::new() };
    Some(format!(
        "skipped {} damaged journal line(s) ({}{more}); their jobs count as not done and run again",
        skipped.len(),
        shown.join("; ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_read_as_whole_units_and_never_panic() {
        let shown = human_duration;
        assert_eq!(shown(24.6), "25 seconds");
        assert_eq!(shown(0.2), "0.2 seconds");
        assert_eq!(shown(0.94), "0.9 seconds");
        assert_eq!(shown(0.96), "1 second");
        assert_eq!(shown(600.0), "10 minutes");
        assert_eq!(shown(9000.0), "3 hours");
        assert_eq!(
            (duration(-1.0), duration(f64::NAN), duration(1e300)),
            (Duration::ZERO, Duration::ZERO, Duration::MAX)
        );
        assert_eq!(DecimalBytes(64_700_000.0 as u64).to_string(), "64.70 MB");
    }
}
