//! The parsers fuzzed with a fixed budget and a fixed seed (proptest):
//! sweep specs (`sweep::spec::parse`, `--set` overrides, planning),
//! configuration files (`Config::overlay_str`, dotted-path `set`) and
//! protocols; and the readers of the files a user hands gaitsweep, read
//! from disk as the commands read them: fit data files (`fit::data::load`),
//! protocol files (`Protocol::load`) and sweep spec files
//! (`LoadedSpec::load`, with their `[locate]` tables). Inputs are random
//! bytes (not only UTF-8) and strings, and near-valid files: the shipped
//! specs, configurations, protocols and a data file with random edits. Any
//! input must give `Ok` or an error with a message, never a panic; what is
//! accepted must hold what the reader promises (no silent acceptance);
//! inputs are bounded in size, and a plan is only expanded when small, so
//! that no case can hang.

use gaitsweep::biped::BipedModel;
use gaitsweep::config::Config;
use gaitsweep::fit::data::{At, load};
use gaitsweep::job::Job;
use gaitsweep::protocol::{MAX_STRIDES, Protocol, valid_belt_speed};
use gaitsweep::search::LocateSpec;
use gaitsweep::sweep::plan::{Plan, check_job_count};
use gaitsweep::sweep::spec::{LoadedSpec, apply_overrides, factors, parse};
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;
use proptest::test_runner::{Config as Budget, RngAlgorithm, TestRng, TestRunner};

/// Cases per target.
pub const CASES: u32 = 2000;
/// Longest generated input, in characters.
const MAX_LEN: usize = 600;
/// Largest plan expanded (more is only counted).
const MAX_PLANNED_JOBS: usize = 2000;

const SEED: [u8; 32] = *b"gaitsweep hostile input fuzz v1\0";

fn runner() -> TestRunner {
    let budget = Budget { cases: CASES, failure_persistence: None, max_shrink_iters: 200, ..Budget::default() };
    TestRunner::new_with_rng(budget, TestRng::from_seed(RngAlgorithm::ChaCha, &SEED))
}

const SPECS: &[&str] = &[
    include_str!("../sweeps/quick.toml"),
    include_str!("../sweeps/noise_breakdown.toml"),
    include_str!("../sweeps/savings.toml"),
    include_str!("../sweeps/periodic_exo.toml"),
    include_str!("../sweeps/exoskeleton.toml"),
];

const PROTOCOLS: &[&str] = &[
    include_str!("../protocols/classic-split.toml"),
    include_str!("../protocols/tied-speed-changes.toml"),
    include_str!("../protocols/leg-mass.toml"),
    include_str!("../protocols/periodic-exo.toml"),
];

const CONFIG: &str = "[learner]\nlearning_rate = 2e-4\nmemory_length = 30\n[noise]\nmotor_unresolved = 1e-4\n\
                      [protocol]\nstrides = 50\n[analysis]\ngradient_check_every = 0\n";

/// Fragments the edits insert: TOML syntax, hostile numbers and strings, and keys.
const FRAGMENTS: &[&str] = &[
    "=",
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    ",",
    "\"",
    "'",
    "\n",
    ".",
    "#",
    "\\",
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "18446744073709551616",
    "1e15",
    "0.5",
    "true",
    "\"x\"",
    "\"\\n\"",
    "[]",
    "{}",
    "[grid]",
    "[[zip]]",
    "[set]",
    "[output]",
    "[base]",
    "[[phases]]",
    "linspace",
    "logspace",
    "values",
    "multiples_of",
    "trace_where",
    "replicates",
    "seed",
    "name",
    "strides",
    "duration",
    "label",
    "ramp",
    "knots",
    "\"learner.learning_rate\"",
    "\"noise.state\"",
    "\"protocol.strides\"",
    "= [1, 2, 3]",
    "= { linspace = [0, 1, 3] }",
    "= { values = [1], multiples_of = \"noise.state\" }",
    "\u{0}",
    "\u{1b}",
    "\u{202e}",
    "é",
    "\r\n",
];

/// One edit of a text: at a position (a fraction of its length), delete
/// some characters, insert a fragment, or duplicate a line.
#[derive(Debug, Clone)]
enum Edit {
    Delete { at: f64, len: usize },
    Insert { at: f64, fragment: usize },
    DuplicateLine { at: f64 },
}

fn edit(fragments: usize) -> impl Strategy<Value = Edit> {
    prop_oneof![
        (0.0..1.0f64, 1usize..20).prop_map(|(at, len)| Edit::Delete { at, len }),
        (0.0..1.0f64, 0..fragments).prop_map(|(at, fragment)| Edit::Insert { at, fragment }),
        (0.0..1.0f64).prop_map(|at| Edit::DuplicateLine { at }),
    ]
}

fn apply(text: &str, edits: &[Edit], fragments: &[&str]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for e in edits {
        let pos = |at: f64, n: usize| ((at * n as f64) as usize).min(n);
        match *e {
            Edit::Delete { at, len } => {
                let i = pos(at, chars.len());
                let j = (i + len).min(chars.len());
                chars.drain(i..j);
            }
            Edit::Insert { at, fragment } => {
                let i = pos(at, chars.len());
                chars.splice(i..i, fragments[fragment].chars());
            }
            Edit::DuplicateLine { at } => {
                let lines: Vec<String> = chars.iter().collect::<String>().lines().map(str::to_string).collect();
                if let Some(line) = lines.get(pos(at, lines.len().saturating_sub(1))) {
                    let mut out = lines.clone();
                    out.insert(pos(at, lines.len()), line.clone());
                    chars = out.join("\n").chars().collect();
                }
            }
        }
    }
    chars.into_iter().take(MAX_LEN * 8).collect()
}

/// Near-valid texts: one of `bases` with up to six edits.
fn near(bases: &'static [&'static str]) -> impl Strategy<Value = String> {
    near_with(bases, FRAGMENTS)
}

/// As [`near`], inserting `fragments`.
fn near_with(bases: &'static [&'static str], fragments: &'static [&'static str]) -> impl Strategy<Value = String> {
    (0..bases.len(), proptest::collection::vec(edit(fragments.len()), 0..6))
        .prop_map(move |(b, edits)| apply(bases[b], &edits, fragments))
}

/// Random strings and random bytes (read as UTF-8, lossily).
fn random() -> impl Strategy<Value = String> {
    prop_oneof![
        proptest::string::string_regex(&format!("(?s).{{0,{MAX_LEN}}}")).unwrap(),
        proptest::collection::vec(any::<u8>(), 0..MAX_LEN).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        proptest::collection::vec(0..FRAGMENTS.len(), 0..60).prop_map(|f| f.iter().map(|&i| FRAGMENTS[i]).collect()),
    ]
}

fn input(bases: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop_oneof![2 => near(bases), 1 => random()]
}

/// `--set` overrides of a spec: a path and a value from the fragments.
fn overrides() -> impl Strategy<Value = Vec<String>> {
    let paths = ["replicates", "seed", "name", "grid.learner.learning_rate", "zip.0.noise.state", "output.traces"];
    let one = (0..paths.len(), proptest::collection::vec(0..FRAGMENTS.len(), 0..4))
        .prop_map(move |(p, v)| format!("{}={}", paths[p], v.iter().map(|&i| FRAGMENTS[i]).collect::<String>()));
    proptest::collection::vec(one, 0..3)
}

/// Every error's message is text a user can read.
fn readable(e: &dyn std::fmt::Display) -> Result<(), TestCaseError> {
    let m = e.to_string();
    prop_assert!(!m.trim().is_empty(), "an empty message");
    Ok(())
}

#[test]
fn any_spec_text_and_overrides_parse_plan_or_fail_cleanly() {
    let model = BipedModel::new(Config::default()).unwrap();
    // Inputs that got as far as a plan: the generators must reach the deep end of the parsers.
    let planned = AtomicUsize::new(0);
    runner()
        .run(&(input(SPECS), overrides()), |(text, sets)| {
            let mut spec = match parse(&text, "fuzz.toml") {
                Ok(s) => s,
                Err(e) => return readable(&e),
            };
            if let Err(e) = apply_overrides(&mut spec, &sets) {
                return readable(&e);
            }
            if let Err(e) = factors(&spec) {
                return readable(&e);
            }
            match check_job_count(&spec, true) {
                Ok(n) if n <= MAX_PLANNED_JOBS => match Plan::new(&spec, &model) {
                    Ok(plan) => {
                        planned.fetch_add(1, Ordering::Relaxed);
                        prop_assert_eq!(plan.len(), n)
                    }
                    Err(e) => readable(&e)?,
                },
                Ok(_) => {}
                Err(e) => readable(&e)?,
            }
            Ok(())
        })
        .unwrap();
    let planned = planned.into_inner();
    assert!(planned > CASES as usize / 20, "only {planned} of {CASES} inputs were planned");
}

#[test]
fn any_configuration_text_overlays_or_fails_cleanly() {
    const BASES: &[&str] = &[CONFIG];
    runner()
        .run(&input(BASES), |text| {
            match Config::overlay_str(&Config::default(), &text, "fuzz.toml") {
                Ok(c) => {
                    if let Err(e) = Job::new(c) {
                        readable(&e)?;
                    }
                }
                Err(e) => readable(&e)?,
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn any_protocol_text_validates_or_fails_cleanly() {
    let valid = AtomicUsize::new(0);
    runner()
        .run(&input(PROTOCOLS), |text| {
            let p: Protocol = match toml::from_str(&text) {
                Ok(p) => p,
                Err(e) => return readable(&e),
            };
            match p.validate() {
                Ok(()) => {
                    valid.fetch_add(1, Ordering::Relaxed);
                    prop_assert!(p.schedule().is_ok());
                    if let Err(e) = Job::new(Config { protocol: p, ..Config::default() }) {
                        readable(&e)?;
                    }
                }
                Err(e) => readable(&e)?,
            }
            Ok(())
        })
        .unwrap();
    let valid = valid.into_inner();
    assert!(valid > CASES as usize / 20, "only {valid} of {CASES} protocols were valid");
}

#[test]
fn any_dotted_path_and_value_sets_or_fails_cleanly() {
    let paths = Config::default().paths();
    let path = prop_oneof![
        (0..paths.len()).prop_map(move |i| paths[i].clone()),
        proptest::string::string_regex("[a-z_.0-9]{0,40}").unwrap(),
    ];
    let value = prop_oneof![
        (0..FRAGMENTS.len()).prop_map(|i| FRAGMENTS[i].to_string()),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        any::<i64>().prop_map(|x| x.to_string()),
    ];
    runner()
        .run(&(path, value), |(path, value)| {
            let mut c = Config::default();
            if let Err(e) = c.set_str(&path, &value) {
                readable(&e)?;
                prop_assert_eq!(c, Config::default(), "a refused value changed the configuration");
            }
            Ok(())
        })
        .unwrap();
}

/// A file's bytes: near-valid text (`bases` edited with `fragments`), the
/// same with a byte that is not UTF-8 put in, random bytes, or random text.
fn file_bytes(bases: &'static [&'static str], fragments: &'static [&'static str]) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        4 => near_with(bases, fragments).prop_map(String::into_bytes),
        1 => (near_with(bases, fragments), 0.0..1.0f64).prop_map(|(t, at)| {
            let mut b = t.into_bytes();
            let i = ((at * b.len() as f64) as usize).min(b.len());
            b.insert(i, 0xff);
            b
        }),
        1 => proptest::collection::vec(any::<u8>(), 0..MAX_LEN),
        1 => random().prop_map(String::into_bytes),
    ]
}

/// The file a case writes its bytes to (one per test: cases run in turn).
fn scratch_file(name: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    (dir, path)
}

/// Valid data files: by stride with sds, and by phase.
const DATA: &[&str] = &[
    "stride,step_length_asymmetry,step_length_asymmetry_sd,energy_rate\n1,0.1,0.01,0.2\n2,NA,0.01,0.21\n\
     3,0.12,0.02,\n4,0.11,0.01,0.19\n",
    "phase,stride_in_phase,step_time_asymmetry\nbaseline,1,0.01\nbaseline,2,0.02\nsplit,1,0.1\nsplit,3,0.08\n",
];

/// What the edits of a data file insert: CSV syntax, hostile numbers, column and phase names.
const DATA_FRAGMENTS: &[&str] = &[
    ",",
    "\n",
    "\r\n",
    "\"",
    "\"\"",
    " ",
    "NA",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1",
    "0",
    "0.5",
    "1.5",
    "99999",
    "18446744073709551616",
    "stride",
    "phase",
    "stride_in_phase",
    "split",
    "baseline",
    "washout",
    "step_length_asymmetry",
    "step_length_asymmetry_sd",
    "energy_rate_sd",
    "_sd",
    "x",
    "\u{0}",
    "é",
    "\t",
];

/// A protocol of 20 s tied and 60 s split: 100 strides.
fn data_job() -> Job {
    let text = "name = \"f\"\n[[phases]]\nlabel = \"baseline\"\nduration = 20.0\nbelt1 = -0.375\nbelt2 = -0.375\n\
                [[phases]]\nlabel = \"split\"\nduration = 60.0\nbelt1 = -0.5\nbelt2 = -0.25\n";
    Job::new(Config { protocol: toml::from_str(text).unwrap(), ..Config::default() }).unwrap()
}

#[test]
fn any_fit_data_file_loads_or_fails_cleanly() {
    let job = data_job();
    let (_dir, file) = scratch_file("data.csv");
    let loaded = AtomicUsize::new(0);
    runner()
        .run(&file_bytes(DATA, DATA_FRAGMENTS), |bytes| {
            std::fs::write(&file, &bytes).unwrap();
            let data = match load(&file, &job) {
                Ok(d) => d,
                Err(e) => {
                    readable(&e)?;
                    prop_assert!(e.to_string().starts_with(&file.display().to_string()), "{e}: not named by its file");
                    return Ok(());
                }
            };
            loaded.fetch_add(1, Ordering::Relaxed);
            // What a loaded file promises: values and sds finite, sds positive,
            // strides within the protocol and each at most once per measure.
            prop_assert!(!data.measures.is_empty());
            for m in &data.measures {
                prop_assert!(!m.points.is_empty(), "{}: no values", m.column);
                for p in &m.points {
                    prop_assert!(p.value.is_finite() && p.sd.is_finite() && p.sd > 0.0, "{p:?}");
                    prop_assert!(p.stride < job.strides, "{p:?}");
                    if let At::Stride(i) = p.at {
                        prop_assert_eq!(i, p.stride);
                    }
                }
                prop_assert!(m.points.windows(2).all(|w| w[0].stride < w[1].stride), "{:?}", m.points);
            }
            Ok(())
        })
        .unwrap();
    let loaded = loaded.into_inner();
    assert!(loaded > CASES as usize / 20, "only {loaded} of {CASES} data files loaded");
}

#[test]
fn any_protocol_file_loads_or_fails_cleanly() {
    let (_dir, file) = scratch_file("p.toml");
    let valid = AtomicUsize::new(0);
    let path = file.to_str().unwrap().to_string();
    runner()
        .run(&file_bytes(PROTOCOLS, FRAGMENTS), |bytes| {
            std::fs::write(&file, &bytes).unwrap();
            let p = match Protocol::load(&path) {
                Ok(p) => p,
                Err(e) => return readable(&e),
            };
            if let Err(e) = p.validate() {
                return readable(&e);
            }
            valid.fetch_add(1, Ordering::Relaxed);
            // A valid protocol is walkable: speeds in the model's range, at least one stride.
            let schedule = p.schedule().unwrap();
            let strides = p.strides(&schedule);
            prop_assert!((1..=MAX_STRIDES).contains(&strides), "{strides} strides");
            prop_assert!(p.spans().iter().all(|s| valid_belt_speed(s.belt1) && valid_belt_speed(s.belt2)), "{p:?}");
            if let Err(e) = Job::new(Config { protocol: p, ..Config::default() }) {
                readable(&e)?;
            }
            Ok(())
        })
        .unwrap();
    let valid = valid.into_inner();
    assert!(valid > CASES as usize / 20, "only {valid} of {CASES} protocol files were valid");
}

/// Specs with a `[locate]` table, and what edits of them insert.
const SEARCHES: &[&str] = &[
    include_str!("../sweeps/locate_motor.toml"),
    include_str!("../sweeps/locate_cost.toml"),
    include_str!("../sweeps/quick.toml"),
];

const LOCATE_FRAGMENTS: &[&str] = &[
    "[locate]",
    "axis",
    "range",
    "scale",
    "\"linear\"",
    "\"log\"",
    "measure",
    "\"learning\"",
    "target",
    "precision",
    "replicates",
    "max_jobs",
    "per_round",
    "relative",
    "multiples_of",
    "= [0, 1]",
    "= [1e-5, 1e-2]",
    "= 0",
    "= -1",
    "= 1e308",
    "= nan",
    "= inf",
    "= 65",
    "= 10001",
    "= true",
    "\n",
    "=",
    "[",
    "]",
    "\"",
];

#[test]
fn any_sweep_spec_file_and_its_locate_table_load_or_fail_cleanly() {
    let model = BipedModel::new(Config::default()).unwrap();
    let (_dir, file) = scratch_file("s.toml");
    let (specs, searches) = (AtomicUsize::new(0), AtomicUsize::new(0));
    runner()
        .run(&file_bytes(SEARCHES, LOCATE_FRAGMENTS), |bytes| {
            std::fs::write(&file, &bytes).unwrap();
            let loaded = match LoadedSpec::load(&file, &[]) {
                Ok(l) => l,
                Err(e) => return readable(&e),
            };
            specs.fetch_add(1, Ordering::Relaxed);
            prop_assert_eq!(loaded.text.as_bytes(), &bytes[..], "the spec is read as written");
            if loaded.spec.locate.is_some() {
                match LocateSpec::of(&loaded.spec) {
                    Ok(l) => {
                        searches.fetch_add(1, Ordering::Relaxed);
                        // What a checked table promises.
                        prop_assert!(l.low.is_finite() && l.high.is_finite() && l.low < l.high, "{l:?}");
                        prop_assert!(l.low > 0.0 || l.scale == gaitsweep::search::spec::Scale::Linear, "{l:?}");
                        prop_assert!(l.precision > 0.0 && l.precision < 1.0 && l.target.is_finite(), "{l:?}");
                        prop_assert!(l.replicates >= 2 && l.per_round >= 1, "{l:?}");
                        let first = (l.first_round_levels() * l.replicates as usize) as u64;
                        prop_assert!(l.max_jobs as u64 >= first, "{l:?}");
                    }
                    Err(e) => readable(&e)?,
                }
            }
            match check_job_count(&loaded.spec, true) {
                Ok(n) if n <= MAX_PLANNED_JOBS => match Plan::new(&loaded.spec, &model) {
                    Ok(plan) => prop_assert_eq!(plan.len(), n),
                    Err(e) => readable(&e)?,
                },
                Ok(_) => {}
                Err(e) => readable(&e)?,
            }
            Ok(())
        })
        .unwrap();
    let (specs, searches) = (specs.into_inner(), searches.into_inner());
    assert!(specs > CASES as usize / 20, "only {specs} of {CASES} spec files loaded");
    assert!(searches > CASES as usize / 40, "only {searches} of {CASES} [locate] tables were valid");
}
