//! `gaitsweep locate` on a synthetic model with a known crossing: the level
//! is found within precision, a cell that never crosses says so (beyond
//! the range, or below it), a cell whose jobs fall before the crossing says
//! so, an interrupted search resumes to the same bytes on another thread
//! count, and bad `[locate]` tables get their exact messages.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use gaitsweep::export::read_parquet;
use gaitsweep::search::probe::Outcome;
use gaitsweep::search::{LocateError, LocateOptions, LocateReport, locate};
use gaitsweep::sweep::spec::parse;
use gaitsweep::sweep::{
    Cell, ColumnKind, ColumnSpec, Estimate, JobOutput, JobSpec, LoadedSpec, Model, ModelError, Status,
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
    assert!(found.jobs <= 300 && found.jobs == found.probes * 6, "{found:?}");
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
    // it, then again within round 1 (a decision made on journaled results).
    let mut ran = 0;
    for stop_after in [40, 20] {
        let stop = AtomicBool::new(false);
        let stopping = Synthetic { runs: AtomicUsize::new(0), stop_after, stop: Some(&stop) };
        let part = search(&stopping, &parted, 2, &stop).unwrap();
        assert!(part.interrupted && part.thresholds.is_empty(), "{part:?}");
        assert!(part.already_done >= ran, "{part:?}");
        assert!(!parted.join("thresholds.parquet").exists());
        ran += part.ran;
    }
    assert!(ran > 48, "the second stop came after round 0");
    let rest = search(&Synthetic::plain(), &parted, 2, &AtomicBool::new(false)).unwrap();
    assert!(!rest.interrupted);
    assert_eq!(ran + rest.ran, full.jobs, "only the missing probes ran");
    for file in ["thresholds.parquet", "summary.parquet"] {
        let bytes = |d: &Path| std::fs::read(d.join(file)).unwrap();
        assert!(bytes(&whole) == bytes(&parted), "{file} differs");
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
