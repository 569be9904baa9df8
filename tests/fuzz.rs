//! The parsers fuzzed with a fixed budget and a fixed seed (proptest):
//! sweep specs (`sweep::spec::parse`, `--set` overrides, planning),
//! configuration files (`Config::overlay_str`, dotted-path `set`) and
//! protocols. Inputs are random bytes and strings, and near-valid TOML:
//! the shipped specs, configurations and protocols with random edits. Any
//! input must give `Ok` or an error with a message, never a panic; inputs
//! are bounded in size, and a plan is only expanded when small, so that no
//! case can hang.

use gaitsweep::config::Config;
use gaitsweep::job::Job;
use gaitsweep::protocol::Protocol;
use gaitsweep::summary::BipedModel;
use gaitsweep::sweep::plan::{Plan, check_job_count};
use gaitsweep::sweep::spec::{apply_overrides, factors, parse};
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

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (0.0..1.0f64, 1usize..20).prop_map(|(at, len)| Edit::Delete { at, len }),
        (0.0..1.0f64, 0..FRAGMENTS.len()).prop_map(|(at, fragment)| Edit::Insert { at, fragment }),
        (0.0..1.0f64).prop_map(|at| Edit::DuplicateLine { at }),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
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
                chars.splice(i..i, FRAGMENTS[fragment].chars());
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
    (0..bases.len(), proptest::collection::vec(edit(), 0..6)).prop_map(move |(b, edits)| apply(bases[b], &edits))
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
