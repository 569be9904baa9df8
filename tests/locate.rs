//! `gaitsweep locate` on a synthetic model with a known crossing: the level
//! is found within precision (on a log or linear scale, and in multiples of
//! a swept path), a cell that never crosses says so (beyond the range, or
//! below it), a cell whose jobs fall before the crossing says so, an
//! interrupted search resumes to the same bytes on other thread counts,
//! every probe is the grid's job at its level, a merge of the folder keeps
//! every probe, and bad `[locate]` tables get their exact messages.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use gaitsweep::export::{Column, read_parquet};
use gaitsweep::search::probe::Outcome;
use gaitsweep::search::{LocateError, LocateOptions, LocateReport, locate};
use gaitsweep::sweep::plan::Plan;
use gaitsweep::sweep::spec::parse;
use gaitsweep::sweep::store::Manifest;
use gaitsweep::sweep::{
    Cell, ColumnKind, ColumnSpec, Difference, Estimate, JobOutput, JobSpec, LoadedSpec, Model, ModelError, Status,
};

/// Where learning halves in the cell `g = 1`: `x = CROSSING * g`.
const CROSSING: f64 = 3e-3;

/// Learning of `(1 + e) / (1 + (x / (CROSSING g))^2) + 0.01 e'`, with `e`
/// and `e'` of the job's seed (so replicates differ and pair with level 0);
/// a job falls at `x >= falls_from` (by default never). Sets `stop` once
/// it has run `stop_after` jobs.
struct Synthetic<'a> {
    runs: AtomicUsize,
    stop_after: usize,
    stop: Option<&'a AtomicBool>,
}

impl Synthetic<'_> {
    fn plain() -> Synthetic<'static> {
        Synthetic { runs: AtomicUsize::new(0), stop_after: usize::MAX, stop: None }
    }
}

fn number(job: &JobSpec, path: &str, default: f64) -> f64 {
    job.assignments.iter().find(|(p, _)| p == path).and_then(|(_, v)| v.as_float()).unwrap_or(default)
}

impl Model for Synthetic<'_> {
    fn canonical(&self, path: &str, value: &toml::Value) -> Result<toml::Value, ModelError> {
        let x = value.as_float().or_else(|| value.as_integer().map(|i| i as f64)).ok_or("must be a number")?;
        match path {
            "x" | "g" | "falls_from" if x < 0.0 => Err("must be >= 0".into()),
            "x" | "g" | "falls_from" => Ok(toml::Value::Float(x)),
            _ => Err(format!("unknown setting `{path}`").into()),
        }
    }
    fn base_value(&self, path: &str) -> Option<toml::Value> {
        let base = match path {
            "x" => 0.0,
            "g" => 1.0,
            "falls_from" => f64::MAX,
            _ => return None,
        };
        Some(toml::Value::Float(base))
    }
    fn columns(&self) -> Vec<ColumnSpec> {
        ["split.sla_early", "split.sla_late", "split.sla_tau", "split.energy_reduction"]
            .iter()
            .map(|n| ColumnSpec::new(*n, ColumnKind::F64))
            .collect()
    }
    fn run(&self, job: &JobSpec, _: Option<usize>) -> JobOutput {
        if self.runs.fetch_add(1, Ordering::SeqCst) + 1 >= self.stop_after {
            self.stop.expect("a stop flag").store(true, Ordering::SeqCst);
        }
        let (x, g) = (number(job, "x", 0.0), number(job, "g", 1.0));
        let e = ((job.seed % 1000) as f64 / 1000.0 - 0.5) * 0.2;
        let e2 = ((job.seed / 1000 % 1000) as f64 / 1000.0 - 0.5) * 2.0;
        let learning = (1.0 + e) / (1.0 + (x / (CROSSING * g)).powi(2)) + 0.01 * e2;
        let mut out = JobOutput::error("", 4);
        if x >= number(job, "falls_from", f64::MAX) {
            out.status = Status::Fell;
            out.reason = "synthetic fall".into();
            return out;
        }
        out.status = Status::Ok;
        out.values = vec![Cell::F64(0.0), Cell::F64(learning), Cell::F64(10.0), Cell::F64(2.0 * learning)];
        out
    }
    fn base_description(&self) -> String {
        "synthetic crossing".into()
    }
    /// The learning a search reads by default, as the biped's: the split's late minus early.
    fn learning(&self, _: &[ColumnSpec]) -> Result<Difference, ModelError> {
        Ok(Difference { minuend: "split.sla_late".into(), subtrahend: "split.sla_early".into() })
    }
    fn example_measure<'c>(&self, numeric: &[&'c str]) -> Option<&'c str> {
        numeric.iter().find(|n| n.ends_with("energy_reduction")).copied()
    }
    fn estimate(&self, _: &JobSpec) -> Estimate {
        Estimate { seconds: 0.0, trace_rows: 0, trace_row_bytes: 0 }
    }
}

const SPEC: &str = "name = \"synthetic\"\nseed = 7\n[grid]\ng = [1.0, 1000.0]\n[locate]\naxis = \"x\"\n\
                    range = [1e-5, 1e-1]\nreplicates = 6\nmax_jobs = 300\n";

fn loaded(text: &str) -> LoadedSpec {
    LoadedSpec { spec: parse(text, "t.toml").unwrap(), path: "t.toml".into(), text: text.into(), overrides: vec![] }
}

fn search(model: &Synthetic, out: &Path, threads: usize, stop: &AtomicBool) -> Result<LocateReport, LocateError> {
    let opts = LocateOptions { out: out.into(), threads, fresh: false };
    locate(&loaded(SPEC), model, &opts, &mut |_, _, _| {}, stop)
}

#[test]
fn a_known_crossing_is_found_within_precision_and_a_cell_that_never_crosses_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let r = search(&Synthetic::plain(), tmp.path(), 2, &AtomicBool::new(false)).unwrap();
    assert!(!r.interrupted);
    assert_eq!(r.thresholds.len(), 2);
    let found = &r.thresholds[0];
    assert_eq!(found.outcome, Outcome::Found, "{found:?}");
    let e = found.estimate;
    assert!((e.level / CROSSING - 1.0).abs() < 0.15, "{e:?}");
    assert!(e.low <= CROSSING && CROSSING <= e.high, "{e:?}");
    // Round 0's 4 levels x 6 replicates, then pairs (a level and level 0) of 6 or 12 fresh replicates.
    assert!(found.jobs <= 300 && (found.jobs - 24).is_multiple_of(12), "{found:?}");
    let beyond = &r.thresholds[1];
    assert_eq!((beyond.outcome, beyond.outcome.status()), (Outcome::Beyond(0.1), "beyond 0.1".to_string()));
    assert!(beyond.estimate.level.is_nan());
    // The tables: one row per cell, one per probe job.
    let (t, meta) = read_parquet(&tmp.path().join("thresholds.parquet")).unwrap();
    let names: Vec<&str> = t.columns.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["g", "level", "level_low", "level_high", "status", "probes", "jobs"]);
    assert!(meta.iter().any(|(k, v)| k == "gaitsweep.sweep_spec" && v == SPEC));
    let (summary, summary_meta) = read_parquet(&tmp.path().join("summary.parquet")).unwrap();
    // Both tables say which platform computed them, as a sweep's do.
    for key in ["gaitsweep.platforms", "gaitsweep.fingerprint"] {
        let value = |m: &[(String, String)]| m.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        assert!(value(&meta).is_some() && value(&meta) == value(&summary_meta), "{key}");
    }
    assert_eq!(summary.rows(), r.jobs);
    assert_eq!(r.jobs, found.jobs + beyond.jobs);
}

#[test]
fn a_cell_crossed_below_the_range_and_a_cell_that_falls_first_say_so() {
    let tmp = tempfile::tempdir().unwrap();
    // g = 1e-3 crosses at 3e-6, below the range; g = 1 falls from 1e-4 on, before its crossing at 3e-3.
    let text = SPEC.replace("[grid]\ng = [1.0, 1000.0]", "[[zip]]\ng = [1e-3, 1.0]\nfalls_from = [1.0, 1e-4]");
    let opts = LocateOptions { out: tmp.path().into(), threads: 2, fresh: false };
    let r = locate(&loaded(&text), &Synthetic::plain(), &opts, &mut |_, _, _| {}, &AtomicBool::new(false)).unwrap();
    let statuses: Vec<String> = r.thresholds.iter().map(|t| t.outcome.status()).collect();
    assert_eq!(statuses, ["below 1e-5", "too many falls"]);
    assert!(r.thresholds.iter().all(|t| t.estimate.level.is_nan()), "{:?}", r.thresholds);
    // The falling cell narrowed its bracket onto the falls (more than round 0) and stayed in its budget.
    let falls = &r.thresholds[1];
    assert!(falls.probes > 4 && falls.jobs <= 300, "{falls:?}");
    let (t, _) = read_parquet(&tmp.path().join("thresholds.parquet")).unwrap();
    assert_eq!(t.rows(), 2);
}

#[test]
fn an_interrupted_search_resumes_to_the_same_bytes_on_any_number_of_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, parted) = (tmp.path().join("whole"), tmp.path().join("parted"));
    let full = search(&Synthetic::plain(), &whole, 1, &AtomicBool::new(false)).unwrap();
    // Round 0 is 2 cells x 4 levels x 6 replicates = 48 jobs: stopped within
    // it, then again within round 1 (a decision made on journaled results),
    // each time on another number of threads.
    let mut ran = 0;
    for (stop_after, threads) in [(40, 2), (20, 3)] {
        let stop = AtomicBool::new(false);
        let stopping = Synthetic { runs: AtomicUsize::new(0), stop_after, stop: Some(&stop) };
        let part = search(&stopping, &parted, threads, &stop).unwrap();
        assert!(part.interrupted && part.thresholds.is_empty(), "{part:?}");
        assert!(part.already_done >= ran, "{part:?}");
        assert!(!parted.join("thresholds.parquet").exists());
        ran += part.ran;
    }
    assert!(ran > 48, "the second stop came after round 0");
    let rest = search(&Synthetic::plain(), &parted, 7, &AtomicBool::new(false)).unwrap();
    assert!(!rest.interrupted);
    assert_eq!(ran + rest.ran, full.jobs, "only the missing probes ran");
    let bytes = |d: &Path, file: &str| std::fs::read(d.join(file)).unwrap();
    for file in ["thresholds.parquet", "summary.parquet"] {
        assert!(bytes(&whole, file) == bytes(&parted, file), "{file} differs");
    }
    // And uninterrupted on 2 and 7 threads.
    for threads in [2, 7] {
        let out = tmp.path().join(format!("t{threads}"));
        search(&Synthetic::plain(), &out, threads, &AtomicBool::new(false)).unwrap();
        for file in ["thresholds.parquet", "summary.parquet"] {
            assert!(bytes(&whole, file) == bytes(&out, file), "{file} differs on {threads} threads");
        }
    }
}

#[test]
fn bad_locate_tables_and_measures_get_exact_messages() {
    let tmp = tempfile::tempdir().unwrap();
    let message = |locate_table: &str| {
        let text = format!("name = \"t\"\n[locate]\n{locate_table}\n");
        let opts = LocateOptions { out: tmp.path().join("out"), threads: 1, fresh: false };
        let e = locate(&loaded(&text), &Synthetic::plain(), &opts, &mut |_, _, _| {}, &AtomicBool::new(false));
        e.unwrap_err().to_string()
    };
    let r = "range = [1e-5, 1e-1]";
    let cases = [
        (format!("axis = \"x\"\n{r}\nmesure = \"learning\""), "t.toml: locate: unknown key `mesure` (did you mean `measure`?); valid keys: axis, multiples_of, range, scale, measure, relative, target, precision, replicates, max_jobs, per_round".to_string()),
        (format!("axis = \"x\"\n{r}\nmeasure = \"split.energy_reduce\""), "t.toml: locate.measure = \"split.energy_reduce\": not a numeric summary column (did you mean `split.energy_reduction`?); use \"learning\" or a column such as split.energy_reduction".into()),
        (format!("axis = \"y\"\n{r}"), "t.toml: locate.axis `y` = 0: unknown setting `y`".into()),
        (format!("axis = \"x\"\nmultiples_of = \"z\"\n{r}"), "t.toml: locate.multiples_of `z` is not a numeric setting or swept axis".into()),
        ("axis = \"x\"\nrange = [1]".into(), "t.toml: locate.range = [1]: must be [low, high], two numbers".into()),
    ];
    let wrong: Vec<_> = cases.iter().map(|(t, want)| (message(t), want)).filter(|(m, w)| m != *w).collect();
    assert!(wrong.is_empty(), "{wrong:#?}");
    assert!(!tmp.path().join("out").exists(), "nothing is written for a refused search");
}

/// A search of `text` (a spec with a `[locate]` table) into `out`.
fn search_text(text: &str, out: &Path) -> LocateReport {
    let opts = LocateOptions { out: out.into(), threads: 2, fresh: false };
    locate(&loaded(text), &Synthetic::plain(), &opts, &mut |_, _, _| {}, &AtomicBool::new(false)).unwrap()
}

fn floats(t: &gaitsweep::export::Table, name: &str) -> Vec<f64> {
    match t.get(name) {
        Some(Column::F64(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

fn integers(t: &gaitsweep::export::Table, name: &str) -> Vec<i64> {
    match t.get(name) {
        Some(Column::I64(v)) => v.clone(),
        Some(Column::OptI64(v)) => v.iter().map(|x| x.expect("no null")).collect(),
        other => panic!("{name}: {other:?}"),
    }
}

fn strings(t: &gaitsweep::export::Table, name: &str) -> Vec<String> {
    match t.get(name) {
        Some(Column::Str(v)) => v.clone(),
        other => panic!("{name}: {other:?}"),
    }
}

/// Every probe is the job a grid with that value would have: a grid over
/// the cell's values and the probed level, with the search's replicates
/// and seed, plans jobs of the same ids and seeds.
#[test]
fn every_probe_is_the_grid_job_at_its_level() {
    let tmp = tempfile::tempdir().unwrap();
    let r = search_text(SPEC, tmp.path());
    let (t, _) = read_parquet(&tmp.path().join("summary.parquet")).unwrap();
    assert_eq!(t.rows(), r.jobs);
    let (ids, replicates, seeds) = (strings(&t, "job_id"), integers(&t, "replicate"), integers(&t, "seed"));
    let (gs, xs) = (floats(&t, "g"), floats(&t, "x"));
    let model = Synthetic::plain();
    for i in 0..t.rows() {
        // A grid of one cell with enough replicates to hold the probe's.
        let grid = format!(
            "name = \"synthetic\"\nseed = 7\nreplicates = {}\n[grid]\ng = [{:?}]\nx = [{:?}]\n",
            replicates[i] + 1,
            gs[i],
            xs[i]
        );
        let plan = Plan::new(&parse(&grid, "grid.toml").unwrap(), &model).unwrap();
        let job = plan.job(replicates[i] as usize);
        assert_eq!(
            (job.id.as_str(), job.seed as i64),
            (ids[i].as_str(), seeds[i]),
            "probe at g = {}, x = {}",
            gs[i],
            xs[i]
        );
    }
}

/// `scale = "linear"` over a range from 0 (level 0 is then the range's
/// first point), and levels given as multiples of a swept path: both find
/// the known crossing.
#[test]
fn a_linear_scale_and_levels_in_multiples_of_a_swept_path_find_the_crossing() {
    let tmp = tempfile::tempdir().unwrap();
    let linear = SPEC.replace("range = [1e-5, 1e-1]", "range = [0.0, 0.02]\nscale = \"linear\"");
    let r = search_text(&linear, &tmp.path().join("linear"));
    let found = &r.thresholds[0];
    assert_eq!(found.outcome, Outcome::Found, "{found:?}");
    assert!((found.estimate.level / CROSSING - 1.0).abs() < 0.15, "{found:?}");
    // Linear probes: the first round's levels are evenly spaced, not by factors.
    let (t, _) = read_parquet(&tmp.path().join("linear/summary.parquet")).unwrap();
    let levels = floats(&t, "x");
    assert!(levels.contains(&0.01) && levels.contains(&0.02), "the bracket's middle and end: {levels:?}");
    // x = level x g: the crossing at x = CROSSING g is at level CROSSING in every cell.
    let multiples = SPEC
        .replace("axis = \"x\"\n", "axis = \"x\"\nmultiples_of = \"g\"\n")
        .replace("range = [1e-5, 1e-1]", "range = [1e-4, 1.0]");
    let r = search_text(&multiples, &tmp.path().join("multiples"));
    for t in &r.thresholds {
        assert_eq!(t.outcome, Outcome::Found, "{t:?}");
        assert!((t.estimate.level / CROSSING - 1.0).abs() < 0.15, "{t:?}");
        assert_eq!(t.multipliers.len(), 0, "the cells' own multipliers (none here)");
    }
    let (t, _) = read_parquet(&tmp.path().join("multiples/summary.parquet")).unwrap();
    let (gs, xs, ms) = (floats(&t, "g"), floats(&t, "x"), floats(&t, "x/g"));
    assert!((0..t.rows()).all(|i| xs[i] == ms[i] * gs[i]), "x is the multiple of its cell's g");
    assert!(gs.contains(&1000.0) && xs.iter().any(|x| *x > 1.0), "the cell g = 1000 probes x beyond 1");
}

/// `gaitsweep merge` of a search's folder keeps every probe (the grid's
/// cells are not a search's jobs) and writes the bytes the search wrote;
/// a search that has not finished is refused, and nothing is written.
#[test]
fn a_merge_of_a_search_folder_keeps_its_probes_and_refuses_an_unfinished_one() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let r = search_text(SPEC, &out);
    let files = ["summary.parquet", "thresholds.parquet", "timings.parquet"];
    let bytes = |d: &Path| files.map(|f| std::fs::read(d.join(f)).unwrap());
    let before = bytes(&out);
    std::fs::remove_file(out.join("thresholds.parquet")).unwrap();
    let model_for = |_: &Manifest| -> Result<Box<dyn Model>, ModelError> { Ok(Box::new(Synthetic::plain())) };
    let merged = gaitsweep::search::merge::merge_folder(&out, &model_for).unwrap();
    assert!(merged.search);
    assert_eq!((merged.report.rows, merged.report.missing), (r.jobs, 0));
    assert!(bytes(&out) == before, "the merge wrote other bytes than the search");
    // A search stopped within its first round: its next probes are not known.
    let stop = AtomicBool::new(false);
    let stopping = Synthetic { runs: AtomicUsize::new(0), stop_after: 10, stop: Some(&stop) };
    let parted = tmp.path().join("parted");
    assert!(search(&stopping, &parted, 1, &stop).unwrap().interrupted);
    let listing = |d: &Path| {
        let mut v: Vec<_> = walk(d);
        v.sort();
        v
    };
    let was = listing(&parted);
    let e = gaitsweep::search::merge::merge_folder(&parted, &model_for).unwrap_err();
    let message = e.to_string().replace(&parted.display().to_string(), "DIR");
    assert!(
        message.starts_with("DIR: the search in this folder has not finished (")
            && message.contains("round 0 have no results"),
        "{message}"
    );
    assert!(
        message.ends_with("finish it with `gaitsweep locate t.toml --out DIR`, which merges when done"),
        "{message}"
    );
    assert!(!gaitsweep::sweep::Blame::is_input(&e), "a folder state, exit 1");
    assert_eq!(listing(&parted), was, "a refused merge writes nothing");
}

/// Every file under `d` with its bytes.
fn walk(d: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap().filter_map(Result::ok) {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push((p.clone(), std::fs::read(&p).unwrap()));
        }
    }
    out
}

/// The case round-0.2.0 searches stopped at: the cell of
/// `sweeps/locate_motor.toml` at learning rate 1e-4, exploration 2e-4,
/// trust region on (4 replicates, precision 0.15, max_jobs 100) ended as
/// "found, wider than precision" at 5.97 [5.24, 7.31] after 40 jobs, its
/// bracket narrow and its budget unspent. Spending the budget on the range,
/// it now ends `found`, within +-15 %, in at most 100 jobs.
#[test]
fn the_motor_noise_cell_that_stopped_wide_is_now_found_within_precision() {
    let tmp = tempfile::tempdir().unwrap();
    let shipped = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/locate_motor.toml")).unwrap();
    let spec = shipped
        .replace("[1e-5, 3e-5, 1e-4, 5e-4]", "[1e-4]")
        .replace("[1e-4, 2e-4, 4e-4]", "[2e-4]")
        .replace("[0.25, 0.0]", "[0.25]");
    assert!(spec.contains("replicates = 4") && spec.contains("max_jobs = 100") && spec.contains("precision = 0.15"));
    std::fs::write(tmp.path().join("cell.toml"), spec).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_gaitsweep"))
        .current_dir(tmp.path())
        .args(["locate", "cell.toml", "--out", "out"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (t, _) = read_parquet(&tmp.path().join("out/thresholds.parquet")).unwrap();
    let (level, low, high) = (floats(&t, "level")[0], floats(&t, "level_low")[0], floats(&t, "level_high")[0]);
    assert_eq!(strings(&t, "status"), ["found"], "{level} [{low}, {high}]");
    assert!(high <= level * 1.15 && low >= level / 1.15, "{level} [{low}, {high}]");
    assert!(integers(&t, "jobs")[0] <= 100);
    // The dense reference (sweeps/locate_motor_reference.toml, 40 replicates a level) puts it at 6.14 [5.93, 6.37].
    assert!(low <= 6.14 && 6.14 <= high, "{level} [{low}, {high}]");
}
