//! Hostile input and faults against the binary, table-driven: malformed and
//! wrong-typed TOML, unknown keys at every level, out-of-range and
//! non-finite numbers, bad ranges and zips, bad command-line values,
//! hostile names and paths, and every folder state (foreign, locked,
//! corrupt journal, missing parts, truncated Parquet), across every
//! command. Each refusal must exit with its code, say what is wrong (the
//! file, key or value, and what is valid), and write nothing: the scratch
//! folder is compared before and after, byte for byte.
//!
//! Then the faults that must not lose work: generated sbatch scripts run
//! with hostile paths and values (nothing but gaitsweep runs), many shards
//! starting at once into a new folder, damaged journals, and a full disk.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use tempfile::TempDir;

#[path = "hostile/commands.rs"]
mod commands;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_gaitsweep")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A small valid sweep: two jobs of 20 strides, traces kept.
const SPEC: &str = r#"
name = "s"
seed = 3
[set]
"protocol.strides" = 20
[grid]
"learner.learning_rate" = [1e-4, 2e-4]
[output]
traces = "all"
trace_every = 5
"#;

/// `SPEC` with `extra` appended (later tables win nothing: TOML refuses
/// duplicates, so `extra` adds keys or tables the spec does not have).
fn spec_with(extra: &str) -> String {
    format!("{SPEC}{extra}")
}

/// A finished sweep folder of `SPEC`, made once by [`make_finished`] and
/// copied into each case that needs one.
static FINISHED: OnceLock<PathBuf> = OnceLock::new();

fn finished() -> &'static Path {
    FINISHED.get().expect("made by the test first")
}

/// Runs `SPEC` into `dir/done` (the folder is the caller's, removed with it).
fn make_finished(dir: &Path) {
    std::fs::write(dir.join("s.toml"), SPEC).unwrap();
    let o = Command::new(bin()).args(["run", "s.toml", "--out", "done"]).current_dir(dir).output().unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    FINISHED.set(dir.join("done")).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// Every file and folder under `dir` with its bytes (folders: none).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Option<Vec<u8>>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            if p.is_dir() && !p.is_symlink() {
                out.insert(rel, None);
                walk(root, &p, out);
            } else {
                out.insert(rel, Some(std::fs::read(&p).unwrap_or_default()));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// What differs between two trees, as paths.
fn changes(before: &BTreeMap<PathBuf, Option<Vec<u8>>>, after: &BTreeMap<PathBuf, Option<Vec<u8>>>) -> Vec<String> {
    let mut out = Vec::new();
    for (p, b) in before {
        match after.get(p) {
            None => out.push(format!("removed {}", p.display())),
            Some(a) if a != b => out.push(format!("changed {}", p.display())),
            _ => {}
        }
    }
    out.extend(after.keys().filter(|p| !before.contains_key(*p)).map(|p| format!("created {}", p.display())));
    out
}

// Setups: the files a case finds in its scratch folder (besides `s.toml`).
fn none(_: &Path) {}
fn done(d: &Path) {
    copy_dir(finished(), &d.join("done"));
}
fn write(d: &Path, name: &str, body: &str) {
    let p = d.join(name);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, body).unwrap();
}
fn first_part(d: &Path, ext: &str) -> PathBuf {
    let parts = d.join("done/parts");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&parts)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    names.sort();
    names.into_iter().next().expect("a part")
}

const PROTOCOL: &str = "name = \"p\"\n[[phases]]\nlabel = \"a\"\nduration = 60.0\nbelt1 = -0.35\nbelt2 = -0.35\n";

/// One hostile input: the setup, the arguments (`{d}` is the scratch
/// folder; `{bad}` a non-UTF-8 name), the exit code, what the message must
/// say, and what it must not.
struct Case {
    name: &'static str,
    setup: fn(&Path),
    args: &'static [&'static str],
    code: i32,
    says: &'static [&'static str],
    not: &'static [&'static str],
    /// A file (relative) whose exclusive lock the test holds while the case runs.
    locked: Option<&'static str>,
}

const fn case(
    name: &'static str,
    setup: fn(&Path),
    args: &'static [&'static str],
    code: i32,
    says: &'static [&'static str],
) -> Case {
    Case { name, setup, args, code, says, not: &[], locked: None }
}

fn simulate_cases() -> Vec<Case> {
    vec![
        Case {
            not: &["did you mean"],
            ..case(
                "unknown leaf, no plausible typo",
                none,
                &["simulate", "--set", "learner.x=1"],
                2,
                &["unknown setting `learner.x`"],
            )
        },
        Case {
            not: &["did you mean"],
            ..case(
                "a phase past the last",
                none,
                &["simulate", "--set", "protocol.phases.9.ramp=1"],
                2,
                &["unknown setting `protocol.phases.9.ramp`: `protocol.phases` has 4 entries, numbered 0 to 3"],
            )
        },
        Case {
            not: &["did you mean"],
            ..case(
                "a set-point past the last",
                none,
                &["simulate", "--set", "learner.initial_set_points.8=0"],
                2,
                &["`learner.initial_set_points` has 8 entries, numbered 0 to 7"],
            )
        },
        case(
            "typo of a setting",
            none,
            &["simulate", "--set", "learner.learning_rat=1"],
            2,
            &["unknown setting `learner.learning_rat` (did you mean `learner.learning_rate`?)"],
        ),
        case(
            "negative",
            none,
            &["simulate", "--set", "noise.state=-1"],
            2,
            &["`noise.state` = -1: must be a finite number >= 0"],
        ),
        case(
            "nan",
            none,
            &["simulate", "--set", "noise.state=nan"],
            2,
            &["`noise.state` = NaN: must be a finite number >= 0"],
        ),
        case(
            "inf",
            none,
            &["simulate", "--set", "learner.learning_rate=inf"],
            2,
            &["`learner.learning_rate` = inf", ">= 0"],
        ),
        case(
            "huge memory",
            none,
            &["simulate", "--set", "learner.memory_length=1e12"],
            2,
            &["`learner.memory_length` = 1000000000000: must be at most"],
        ),
        case(
            "fractional count",
            none,
            &["simulate", "--set", "learner.memory_length=12.5"],
            2,
            &["`learner.memory_length` = 12.5: must be an integer"],
        ),
        case(
            "number for a boolean",
            none,
            &["simulate", "--set", "learner.internal_model=1"],
            2,
            &["`learner.internal_model` = 1: must be true or false"],
        ),
        case(
            "1e12 strides",
            none,
            &["simulate", "--set", "protocol.strides=1e12"],
            2,
            &["`protocol.strides` = 1000000000000: must be at most 10000000"],
        ),
        case(
            "1e8 strides",
            none,
            &["simulate", "--set", "protocol.strides=1e8"],
            2,
            &["`protocol.strides` = 100000000: must be at most 10000000"],
        ),
        case(
            "a phase of 1e15 s",
            none,
            &["simulate", "--set", "protocol.phases.0.duration=1e15"],
            2,
            &["`protocol.phases`", "the run-length rule", "more than 10000000 per job", "set protocol.strides"],
        ),
        case(
            "--strides 1e12 as an integer",
            none,
            &["simulate", "--strides", "1000000000000"],
            2,
            &["--strides must be at least 1 and at most 10000000 (got 1000000000000)"],
        ),
        case(
            "--strides 0",
            none,
            &["simulate", "--strides", "0"],
            2,
            &["--strides must be at least 1 and at most 10000000 (got 0)"],
        ),
        case(
            "--strides 1e12",
            none,
            &["simulate", "--strides", "1e12"],
            2,
            &["--strides must be at least 1 and at most 10000000 (got 1000000000000)"],
        ),
        case(
            "--strides not a number",
            none,
            &["simulate", "--strides", "lots"],
            2,
            &["invalid value 'lots' for '--strides <STRIDES>': a whole number is needed, like 3950 or 4e3"],
        ),
        case(
            "--learn-strides 1e12",
            none,
            &["optimum", "--learn-strides", "1e12"],
            2,
            &["--learn-strides 1000000000000: at most 10000000 (0: no learning run)"],
        ),
        case(
            "unknown protocol",
            none,
            &["simulate", "--protocol", "nope"],
            2,
            &["unknown protocol `nope`", "classic-split"],
        ),
        case(
            "duplicate phase labels",
            |d| write(d, "dup.toml", &format!("{PROTOCOL}{}", PROTOCOL.replace("name = \"p\"\n", ""))),
            &["simulate", "--protocol", "{d}/dup.toml"],
            2,
            &["`protocol.phases.1.label` = \"a\": is also the label of phase 0", "must differ"],
        ),
        case(
            "malformed protocol",
            |d| write(d, "bad.toml", "[[phases]\n"),
            &["simulate", "--protocol", "{d}/bad.toml"],
            2,
            &["bad.toml: TOML parse error at line 1"],
        ),
        case(
            "unknown key in a phase",
            |d| write(d, "unk.toml", &format!("{PROTOCOL}durration = 3\n")),
            &["simulate", "--protocol", "{d}/unk.toml"],
            2,
            &["unk.toml", "unknown field `durration`", "expected one of"],
        ),
        case(
            "wrong type in a phase",
            |d| write(d, "wt.toml", &PROTOCOL.replace("60.0", "\"long\"")),
            &["simulate", "--protocol", "{d}/wt.toml"],
            2,
            &["wt.toml", "invalid type: string \"long\", expected f64"],
        ),
        case(
            "control character in a label",
            |d| write(d, "ctl.toml", &PROTOCOL.replace("label = \"a\"", "label = \"a\\u001b[31m\"")),
            &["simulate", "--protocol", "{d}/ctl.toml"],
            2,
            &["`protocol.phases.0.label` = \"a\\u{1b}[31m\"", "without control characters"],
        ),
        case(
            "unknown section in a config",
            |d| write(d, "c.toml", "[learnr]\nlearning_rate = 1e-4\n"),
            &["simulate", "--config", "{d}/c.toml"],
            2,
            &["c.toml", "unknown field `learnr`", "expected one of"],
        ),
        case(
            "missing config",
            none,
            &["simulate", "--config", "{d}/missing.toml"],
            2,
            &["missing.toml", "No such file"],
        ),
        case(
            "unknown preset",
            none,
            &["simulate", "--preset", "nope"],
            2,
            &["unknown preset `nope` (valid: reference, seed2021)"],
        ),
        case(
            "no value",
            none,
            &["simulate", "--set", "learner.learning_rate"],
            2,
            &["--set `learner.learning_rate`: expected PATH=VALUE"],
        ),
        case(
            "a word for a number",
            none,
            &["simulate", "--set", "learner.learning_rate=fast"],
            2,
            &["`learner.learning_rate` = fast", "not a number or boolean"],
        ),
        case(
            "trace not parquet",
            none,
            &["simulate", "--trace", "{d}/t.txt"],
            2,
            &["t.txt: the output file must end in .parquet"],
        ),
        case(
            "trace into a missing folder",
            none,
            &["simulate", "--trace", "{d}/nodir/t.parquet"],
            2,
            &["nodir/t.parquet: folder", "does not exist"],
        ),
        case(
            "trace name with a newline",
            none,
            &["simulate", "--trace", "{d}/a\nb.parquet"],
            2,
            &["--trace", "a\\nb.parquet", "UTF-8 without control characters"],
        ),
        case(
            "trace name not UTF-8",
            none,
            &["simulate", "--trace", "{d}/{bad}.parquet"],
            2,
            &["--trace", "UTF-8 without control characters"],
        ),
        case(
            "ramp of a phase past the last",
            none,
            &["simulate", "--set", "protocol.phases.9.ramp=1"],
            2,
            &["unknown setting `protocol.phases.9.ramp`"],
        ),
        case(
            "negative ramp",
            none,
            &["simulate", "--set", "protocol.phases.1.ramp=-1"],
            2,
            &["`protocol.phases.1.ramp` = -1: must be a finite number >= 0"],
        ),
        case(
            "huge settling",
            none,
            &["simulate", "--set", "analysis.settle_strides=1e9"],
            2,
            &["`analysis.settle_strides` = 1000000000: must be at most 100000"],
        ),
        case(
            "belt number",
            none,
            &["simulate", "--set", "protocol.fast_belt=3"],
            2,
            &["`protocol.fast_belt` = 3: must be 1 or 2"],
        ),
        case(
            "a trace too large to keep",
            none,
            &["simulate", "--strides", "2000000", "--trace", "{d}/t.parquet"],
            2,
            &["--trace of 2000000 strides", "at most 1000000 rows"],
        ),
        case(
            "inertia below 1",
            none,
            &["simulate", "--set", "protocol.phases.2.leg1_inertia=0.5"],
            2,
            &["`protocol.phases.2.leg1_inertia` = 0.5: must be a finite inertia ratio >= 1"],
        ),
    ]
}

fn spec_cases() -> Vec<Case> {
    vec![
        case("missing spec", none, &["plan", "{d}/missing.toml"], 2, &["missing.toml: cannot read the spec"]),
        case(
            "unknown top-level key",
            |d| write(d, "k.toml", &SPEC.replace("seed = 3", "seed = 3\nreplicate = 2")),
            &["plan", "{d}/k.toml"],
            2,
            &["k.toml: unknown top-level key `replicate` (did you mean `replicates`?); valid keys:"],
        ),
        case(
            "unknown key under [output]",
            |d| write(d, "o.toml", &SPEC.replace("trace_every = 5", "trace_evry = 5")),
            &["plan", "{d}/o.toml"],
            2,
            &["o.toml", "unknown field `trace_evry`", "expected one of"],
        ),
        case(
            "unknown key under [base]",
            |d| write(d, "b.toml", &spec_with("[base]\npreset = \"reference\"\nprotocl = \"x\"\n")),
            &["plan", "{d}/b.toml"],
            2,
            &["b.toml", "unknown field `protocl`", "expected one of"],
        ),
        case(
            "two range forms",
            |d| {
                write(
                    d,
                    "r.toml",
                    &SPEC.replace("[1e-4, 2e-4]", "{ linspace = [1e-4, 2e-4, 2], logspace = [1e-4, 2e-4, 2] }"),
                )
            },
            &["plan", "{d}/r.toml"],
            2,
            &["r.toml: grid.\"learner.learning_rate\": both `linspace` and `logspace` are given"],
        ),
        case(
            "a cycle of multiples_of",
            |d| {
                let cycle = "\"noise.state\" = { values = [1.0], multiples_of = \"noise.velocity\" }\n\
                             \"noise.velocity\" = { values = [1.0], multiples_of = \"noise.state\" }\n";
                write(d, "m.toml", &SPEC.replace("[output]", &format!("{cycle}[output]")))
            },
            &["plan", "{d}/m.toml"],
            2,
            &["m.toml: axis `noise.state`", "chains and cycles of multiples_of are not supported"],
        ),
        case(
            "trace_where of an unswept path",
            |d| {
                write(
                    d,
                    "w.toml",
                    &SPEC.replace(
                        "traces = \"all\"",
                        "traces = \"subset\"\ntrace_where = { \"learner.exploration_std\" = 1e-4 }",
                    ),
                )
            },
            &["plan", "{d}/w.toml"],
            2,
            &[
                "w.toml: `output.trace_where` names `learner.exploration_std`, which is not swept",
                "(swept: learner.learning_rate)",
            ],
        ),
        case(
            "replicates past u32",
            |d| write(d, "rep.toml", &SPEC.replace("seed = 3", "seed = 3\nreplicates = 4294967296")),
            &["plan", "{d}/rep.toml"],
            2,
            &["rep.toml: `replicates` = 4294967296: must be at least 1 and at most 4294967295"],
        ),
        case(
            "zero replicates",
            |d| write(d, "z.toml", &SPEC.replace("seed = 3", "seed = 3\nreplicates = 0")),
            &["plan", "{d}/z.toml"],
            2,
            &["z.toml: `replicates` = 0: must be at least 1"],
        ),
        case(
            "negative seed",
            |d| write(d, "sd.toml", &SPEC.replace("seed = 3", "seed = -3")),
            &["plan", "{d}/sd.toml"],
            2,
            &["sd.toml: `seed` = -3: must be >= 0"],
        ),
        case(
            "a name with a newline and a command",
            |d| write(d, "n.toml", &SPEC.replace("name = \"s\"", "name = \"nl\\ntouch pwned #\"")),
            &["plan", "{d}/n.toml"],
            2,
            &["n.toml: `name` = \"nl\\ntouch pwned #\": must be 1 to 100 letters, digits, `-`, `_` or `.`"],
        ),
        case(
            "a name `..`",
            |d| write(d, "dd.toml", &SPEC.replace("name = \"s\"", "name = \"..\"")),
            &["plan", "{d}/dd.toml"],
            2,
            &["`name` = \"..\": must be 1 to 100"],
        ),
        case(
            "a name with a path",
            |d| write(d, "up.toml", &SPEC.replace("name = \"s\"", "name = \"../x\"")),
            &["plan", "{d}/up.toml"],
            2,
            &["`name` = \"../x\": must be 1 to 100"],
        ),
        case(
            "a name with shell syntax",
            |d| write(d, "sh.toml", &SPEC.replace("name = \"s\"", "name = \"$(id)\"")),
            &["plan", "{d}/sh.toml"],
            2,
            &["`name` = \"$(id)\""],
        ),
        case(
            "malformed spec",
            |d| write(d, "mal.toml", "name = \"x\"\n[grid\n"),
            &["plan", "{d}/mal.toml"],
            2,
            &["mal.toml: TOML parse error at line 2"],
        ),
        case(
            "wrong-typed replicates",
            |d| write(d, "two.toml", &SPEC.replace("seed = 3", "replicates = \"two\"")),
            &["plan", "{d}/two.toml"],
            2,
            &["two.toml", "invalid type: string \"two\", expected u32"],
        ),
        case(
            "typo of an axis key",
            |d| write(d, "ak.toml", &SPEC.replace("[1e-4, 2e-4]", "{ linspac = [1e-4, 2e-4, 2] }")),
            &["plan", "{d}/ak.toml"],
            2,
            &["unknown key `linspac` (did you mean `linspace`?); valid: linspace, logspace, values, multiples_of"],
        ),
        case(
            "zip of unequal lengths",
            |d| {
                write(
                    d,
                    "zl.toml",
                    &SPEC.replace(
                        "[output]",
                        "[[zip]]\n\"noise.state\" = [0.0, 1e-5]\n\"noise.velocity\" = [0.0]\n[output]",
                    ),
                )
            },
            &["plan", "{d}/zl.toml"],
            2,
            &["zip group 0: `noise.velocity` has 1 values but `noise.state` has 2; zipped axes need equal lengths"],
        ),
        case(
            "nan in an axis",
            |d| write(d, "na.toml", &SPEC.replace("[1e-4, 2e-4]", "[1e-4, nan]")),
            &["plan", "{d}/na.toml"],
            2,
            &["grid.\"learner.learning_rate\": value nan is not finite"],
        ),
        case(
            "logspace through 0",
            |d| write(d, "lz.toml", &SPEC.replace("[1e-4, 2e-4]", "{ logspace = [0, 1e-3, 3] }")),
            &["plan", "{d}/lz.toml"],
            2,
            &["logspace: bounds must be > 0 (got 0 and 0.001); bounds are values, not exponents"],
        ),
        case(
            "a range of no values",
            |d| write(d, "n0.toml", &SPEC.replace("[1e-4, 2e-4]", "{ linspace = [0, 1, 0] }")),
            &["plan", "{d}/n0.toml"],
            2,
            &["linspace: n = 0 must be at least 1 and at most 1000000"],
        ),
        case(
            "an axis value out of range",
            |d| write(d, "neg.toml", &SPEC.replace("[1e-4, 2e-4]", "[1e-4, -1]")),
            &["plan", "{d}/neg.toml"],
            2,
            &["neg.toml: axis `learner.learning_rate`: `learner.learning_rate` = -1: must be a finite number >= 0"],
        ),
        case(
            "an axis of no setting",
            |d| write(d, "us.toml", &SPEC.replace("\"learner.learning_rate\" = [", "\"learner.learning_rat\" = [")),
            &["plan", "{d}/us.toml"],
            2,
            &[
                "axis `learner.learning_rat`: unknown setting `learner.learning_rat` (did you mean `learner.learning_rate`?)",
            ],
        ),
        case("plan --threads 0", none, &["plan", "{d}/s.toml", "--threads", "0"], 2, &["--threads must be at least 1"]),
        case(
            "plan --threads 100000",
            none,
            &["plan", "{d}/s.toml", "--threads", "100000"],
            2,
            &["--threads 100000: at most", "per core"],
        ),
        case(
            "a --set with a newline",
            none,
            &["plan", "{d}/s.toml", "--set", "name=\"a\nb\""],
            2,
            &["--set name=\"a\\nb\": contains the control character \\u{a}"],
        ),
        case(
            "a swept value of 1e12 strides",
            |d| {
                write(
                    d,
                    "st.toml",
                    &SPEC
                        .replace("\"protocol.strides\" = 20\n", "")
                        .replace("[output]", "\"protocol.strides\" = [20, 1e12]\n[output]"),
                )
            },
            &["plan", "{d}/st.toml"],
            2,
            &["st.toml: axis `protocol.strides`: `protocol.strides` = 1000000000000: must be at most 10000000"],
        ),
        case(
            "a base protocol with duplicate labels",
            |d| {
                write(d, "dup.toml", &format!("{PROTOCOL}{}", PROTOCOL.replace("name = \"p\"\n", "")));
                write(d, "bp.toml", &SPEC.replace("[set]", "[base]\nprotocol = \"dup.toml\"\n[set]"));
            },
            &["plan", "{d}/bp.toml"],
            2,
            &["bp.toml: base.protocol: `protocol.phases.1.label` = \"a\": is also the label of phase 0"],
        ),
        case(
            "a trace too large to keep",
            |d| {
                write(
                    d,
                    "big.toml",
                    &SPEC
                        .replace("\"protocol.strides\" = 20", "\"protocol.strides\" = 3000000")
                        .replace("trace_every = 5", "trace_every = 1"),
                )
            },
            &["plan", "{d}/big.toml"],
            2,
            &[
                "big.toml: job learner.learning_rate = 0.0001, replicate 0: its trace would hold 3000000 rows",
                "raise output.trace_every",
            ],
        ),
        case(
            "more jobs than a sweep may have",
            |d| {
                write(
                    d,
                    "many.toml",
                    &SPEC
                        .replace("seed = 3", "replicates = 21")
                        .replace("[1e-4, 2e-4]", "{ linspace = [1e-5, 1e-3, 1000000] }"),
                )
            },
            &["plan", "{d}/many.toml", "--yes"],
            2,
            &["many.toml: the sweep would produce 21000000 jobs, more than 20000000"],
        ),
        case(
            "over a million jobs without --yes",
            |d| {
                write(
                    d,
                    "mil.toml",
                    &SPEC
                        .replace("seed = 3", "replicates = 2")
                        .replace("[1e-4, 2e-4]", "{ linspace = [1e-5, 1e-3, 1000000] }"),
                )
            },
            &["plan", "{d}/mil.toml"],
            2,
            &["the sweep would produce 2000000 jobs, more than 1000000; pass --yes if you mean it"],
        ),
        case(
            "a missing base config",
            |d| write(d, "bc.toml", &SPEC.replace("[set]", "[base]\nconfig = \"nope.toml\"\n[set]")),
            &["plan", "{d}/bc.toml"],
            2,
            &["nope.toml", "No such file"],
        ),
        case(
            "a [set] of no setting",
            |d| {
                write(
                    d,
                    "fs.toml",
                    &SPEC.replace(
                        "\"protocol.strides\" = 20",
                        "\"protocol.strides\" = 20\n\"learner.learnin_rate\" = 1",
                    ),
                )
            },
            &["plan", "{d}/fs.toml"],
            2,
            &["fs.toml: [set] unknown setting `learner.learnin_rate` (did you mean `learner.learning_rate`?)"],
        ),
        case(
            "multiples of no setting",
            |d| {
                write(
                    d,
                    "mo.toml",
                    &SPEC.replace(
                        "[output]",
                        "\"noise.state\" = { values = [1.0], multiples_of = \"noise.nope\" }\n[output]",
                    ),
                )
            },
            &["plan", "{d}/mo.toml"],
            2,
            &["axis `noise.state`: multiples_of `noise.nope` is not a setting"],
        ),
        case(
            "trace_where of a value the axis does not have",
            |d| {
                let subset = "traces = \"subset\"\ntrace_where = { \"learner.learning_rate\" = 3e-4 }";
                write(d, "tw.toml", &SPEC.replace("traces = \"all\"", subset))
            },
            &["run", "{d}/tw.toml", "--out", "{d}/out"],
            2,
            &["tw.toml: `output.trace_where` `learner.learning_rate` = 0.0003: matches no value", "0.0001, 0.0002"],
        ),
        case(
            "trace_where of the wrong type",
            |d| {
                let subset = "traces = \"subset\"\ntrace_where = { \"learner.learning_rate\" = \"1e-4\" }";
                write(d, "tt.toml", &SPEC.replace("traces = \"all\"", subset))
            },
            &["plan", "{d}/tt.toml"],
            2,
            &["`learner.learning_rate` = \"1e-4\": matches no value of the axis"],
        ),
        case(
            "trace_replicates past the last replicate",
            |d| {
                let subset = "traces = \"subset\"\ntrace_replicates = [1]";
                write(d, "tr.toml", &SPEC.replace("traces = \"all\"", subset))
            },
            &["run", "{d}/tr.toml", "--out", "{d}/out"],
            2,
            &["tr.toml: `output.trace_replicates` = [1]: replicates are 0 to 0 (`replicates` = 1)"],
        ),
        case(
            "replicates a fraction",
            |d| write(d, "rf.toml", &SPEC.replace("seed = 3", "seed = 3\nreplicates = 2.5")),
            &["plan", "{d}/rf.toml"],
            2,
            &["rf.toml: `replicates` = 2.5: must be an integer"],
        ),
        case(
            "strides beyond any integer setting",
            none,
            &["plan", "{d}/s.toml", "--set", "protocol.strides=1e300"],
            2,
            &["`protocol.strides` = 1e300: must be an integer of magnitude below 9e15"],
        ),
    ]
}

fn run_cases() -> Vec<Case> {
    vec![
        case(
            "run --threads 100000",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/o", "--threads", "100000"],
            2,
            &["--threads 100000: at most", "per core"],
        ),
        case(
            "run --threads 0",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/o", "--threads", "0"],
            2,
            &["--threads must be at least 1"],
        ),
        case(
            "run --max-jobs 0",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/o", "--max-jobs", "0"],
            2,
            &["--max-jobs 0: must be at least 1"],
        ),
        case(
            "shard past the count",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/o", "--shard", "3/2"],
            2,
            &["--shard 3/2: expected I/N with 1 <= I <= N"],
        ),
        case(
            "shard 0/0",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/o", "--shard", "0/0"],
            2,
            &["--shard 0/0: expected I/N"],
        ),
        case(
            "out is a file",
            |d| write(d, "f", ""),
            &["run", "{d}/s.toml", "--out", "{d}/f"],
            2,
            &["/f: exists and is not a folder"],
        ),
        case(
            "a foreign folder",
            |d| write(d, "mine/notes.txt", "mine"),
            &["run", "{d}/s.toml", "--out", "{d}/mine"],
            2,
            &["/mine: the folder is not empty and holds no gaitsweep manifest; choose another --out"],
        ),
        case(
            "a bad manifest",
            |d| write(d, "bm/manifest.json", "{"),
            &["run", "{d}/s.toml", "--out", "{d}/bm"],
            2,
            &["bm/manifest.json: not a gaitsweep manifest (EOF while parsing"],
        ),
        case(
            "another sweep's folder",
            done,
            &["run", "{d}/s.toml", "--out", "{d}/done", "--set", "seed=4"],
            2,
            &["/done: holds results of a different sweep", "Use another --out, or --fresh to discard them"],
        ),
        case(
            "another sweep's folder, sharded",
            done,
            &["run", "{d}/s.toml", "--out", "{d}/done", "--set", "seed=4", "--shard", "1/2"],
            2,
            &["/done: holds results of a different sweep"],
        ),
        case(
            "fresh with a shard",
            done,
            &["run", "{d}/s.toml", "--out", "{d}/done", "--fresh", "--shard", "1/2"],
            2,
            &["--fresh cannot be combined with --shard"],
        ),
        case(
            "out with a newline",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/a\nb"],
            2,
            &["--out", "a\\nb", "UTF-8 without control characters"],
        ),
        case(
            "out not UTF-8",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/{bad}"],
            2,
            &["--out", "UTF-8 without control characters"],
        ),
        Case {
            locked: Some("done/.lock"),
            ..case(
                "a locked folder",
                done,
                &["run", "{d}/s.toml", "--out", "{d}/done"],
                2,
                &["/done: another gaitsweep run is writing into this folder (lock held)"],
            )
        },
        case(
            "a truncated part",
            |d| {
                done(d);
                let p = first_part(d, "parquet");
                let bytes = std::fs::read(&p).unwrap();
                std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
            },
            &["run", "{d}/s.toml", "--out", "{d}/done"],
            2,
            &["unreadable part", "delete it to run its jobs again"],
        ),
        case(
            "a bad name by --set",
            none,
            &["run", "{d}/s.toml", "--set", "name=\"../x\""],
            2,
            &["--set name=\"../x\": `name` = \"../x\": must be 1 to 100"],
        ),
        case(
            "a journal of another sweep's columns",
            |d| {
                done(d);
                // Of this platform (a journal of another is refused before its columns are read).
                let manifest = std::fs::read_to_string(d.join("done/manifest.json")).unwrap();
                let platform = serde_json::from_str::<serde_json::Value>(&manifest).unwrap()["platform"].to_string();
                let line =
                    format!("{{\"id\":\"j\",\"row\":[\"j\"],\"wall_seconds\":1.0,\"work\":2,\"platform\":{platform}");
                let check = {
                    use sha2::Digest;
                    let body = format!("{line}}}");
                    let h = sha2::Sha256::digest(body.as_bytes());
                    h.iter().take(8).map(|b| format!("{b:02x}")).collect::<String>()
                };
                write(d, "done/parts/journal-x.jsonl", &format!("{line},\"check\":\"{check}\"}}\n"));
            },
            &["run", "{d}/s.toml", "--out", "{d}/done"],
            2,
            &["journal-x.jsonl: line 1 does not fit this sweep's columns"],
        ),
    ]
}

fn folder_cases() -> Vec<Case> {
    vec![
        case(
            "merge a folder with no manifest",
            |d| write(d, "empty/x", ""),
            &["merge", "{d}/empty"],
            2,
            &["/empty: no manifest.json; not a gaitsweep sweep folder"],
        ),
        case("merge a missing folder", none, &["merge", "{d}/nothing"], 2, &["/nothing: no manifest.json"]),
        case(
            "merge without parts/",
            |d| {
                done(d);
                std::fs::remove_dir_all(d.join("done/parts")).unwrap();
            },
            &["merge", "{d}/done"],
            1,
            &["/done/parts: missing or not a folder", "the results beside it are left as they are"],
        ),
        case(
            "merge with parts/ a file",
            |d| {
                done(d);
                std::fs::remove_dir_all(d.join("done/parts")).unwrap();
                write(d, "done/parts", "");
            },
            &["merge", "{d}/done"],
            1,
            &["/done/parts: missing or not a folder"],
        ),
        case(
            "merge with parts/ emptied",
            |d| {
                done(d);
                std::fs::remove_dir_all(d.join("done/parts")).unwrap();
                std::fs::create_dir_all(d.join("done/parts/traces")).unwrap();
            },
            &["merge", "{d}/done"],
            1,
            &["/done/summary.parquet holds 2 of this sweep's jobs that parts/ does not", "merging would lose them"],
        ),
        case(
            "merge with the trace parts deleted",
            |d| {
                done(d);
                std::fs::remove_dir_all(d.join("done/parts/traces")).unwrap();
                std::fs::create_dir_all(d.join("done/parts/traces")).unwrap();
            },
            &["merge", "{d}/done"],
            1,
            &["/done/traces/traces.parquet holds 2 of this sweep's jobs that parts/ does not"],
        ),
        case(
            "merge a bad manifest",
            |d| {
                done(d);
                write(d, "done/manifest.json", "not json");
            },
            &["merge", "{d}/done"],
            2,
            &["done/manifest.json: not a gaitsweep manifest"],
        ),
        case(
            "merge another layout",
            |d| {
                done(d);
                let m = std::fs::read_to_string(d.join("done/manifest.json")).unwrap();
                write(d, "done/manifest.json", &m.replace("\"format\": 1", "\"format\": 9"));
            },
            &["merge", "{d}/done"],
            2,
            &["done/manifest.json: layout version 9 (this gaitsweep reads 1)"],
        ),
        case(
            "merge a truncated part",
            |d| {
                done(d);
                std::fs::write(first_part(d, "parquet"), "PAR1").unwrap();
            },
            &["merge", "{d}/done"],
            2,
            &["unreadable part", "delete it to run its jobs again"],
        ),
        Case {
            locked: Some("done/.lock"),
            ..case(
                "merge a locked folder",
                done,
                &["merge", "{d}/done"],
                2,
                &["/done: another gaitsweep run is writing into this folder (lock held)"],
            )
        },
        case(
            "merge a manifest whose spec was edited",
            |d| {
                done(d);
                let m = std::fs::read_to_string(d.join("done/manifest.json")).unwrap();
                write(d, "done/manifest.json", &m.replace("[1e-4, 2e-4]", "[1e-4, -2e-4]"));
            },
            &["merge", "{d}/done"],
            2,
            &["axis `learner.learning_rate`: `learner.learning_rate` = -0.0002: must be a finite number >= 0"],
        ),
        case("report a missing folder", none, &["report", "{d}/nothing"], 2, &["nothing"]),
        case(
            "report --curve without =",
            done,
            &["report", "{d}/done", "--curve", "x"],
            2,
            &["--curve `x`: expected COLUMN=VALUE"],
        ),
        case(
            "report --curve of a word",
            done,
            &["report", "{d}/done", "--curve", "a=fast"],
            2,
            &["--curve a=fast: `fast` is not a number or boolean"],
        ),
        case(
            "report --where of a column not swept",
            done,
            &["report", "{d}/done", "--where", "learner.learnin_rate=1e-4"],
            2,
            &["--where learner.learnin_rate=...: not a swept column (did you mean `learner.learning_rate`?) (swept: "],
        ),
        case(
            "report --where of a value no job has",
            done,
            &["report", "{d}/done", "--where", "learner.learning_rate=7"],
            2,
            &["--where learner.learning_rate=7: no job has this value (its values: 1e-4, 2e-4)"],
        ),
        case(
            "report --where replicate",
            done,
            &["report", "{d}/done", "--where", "replicate=0"],
            2,
            &["--where replicate=...: every figure averages the replicates"],
        ),
        case(
            "report --where twice",
            done,
            &["report", "{d}/done", "--where", "learner.learning_rate=1e-4", "--where", "learner.learning_rate=2e-4"],
            2,
            &["--where learner.learning_rate=... is given twice; give its values as one list"],
        ),
        case(
            "report --where of no value",
            done,
            &["report", "{d}/done", "--where", "learner.learning_rate=1e-4 2"],
            2,
            &["--where learner.learning_rate=1e-4 2: `1e-4 2` is not a number or boolean"],
        ),
        case(
            "report --where on a search's folder",
            |d| write(d, "loc/thresholds.parquet", "not read: refused before"),
            &["report", "{d}/loc", "--where", "learner.learning_rate=1e-4"],
            2,
            &["--where: ", "/loc holds a search (thresholds.parquet)"],
        ),
        case(
            "report --where without =",
            done,
            &["report", "{d}/done", "--where", "learner.learning_rate"],
            2,
            &["--where `learner.learning_rate`: expected COLUMN=VALUE"],
        ),
        case("verify a missing case", none, &["verify-reference", "{d}/missing.csv"], 2, &["missing"]),
        case(
            "verify a case without sidecar",
            |d| write(d, "case.csv", "stride,t_end\n1,2\n"),
            &["verify-reference", "{d}/case.csv"],
            2,
            &["case.toml"],
        ),
        case(
            "verify a malformed sidecar",
            |d| {
                write(d, "case.csv", "stride,t_end\n1,2\n");
                write(d, "case.toml", "[[x\n");
            },
            &["verify-reference", "{d}/case.csv"],
            2,
            &["case.toml", "TOML parse error"],
        ),
        case(
            "optimum 1e12 learning strides",
            none,
            &["optimum", "--learn-strides", "1000000000000"],
            2,
            &["--learn-strides 1000000000000: at most 10000000"],
        ),
        case(
            "optimum no iterations",
            none,
            &["optimum", "--max-iters", "0", "--learn-strides", "0"],
            2,
            &["--max-iters 0: must be at least 1 and at most 1000000"],
        ),
        case(
            "optimum a forward belt",
            none,
            &["optimum", "--belt1", "0.3"],
            2,
            &["belt 1 speed 0.3: belt speeds are negative numbers"],
        ),
        case("optimum a nan belt", none, &["optimum", "--belt2", "nan"], 2, &["belt 2 speed NaN"]),
        case(
            "optimum a landscape without points",
            none,
            &["optimum", "--learn-strides", "0", "--landscape", "{d}/ls", "--landscape-points", "0"],
            2,
            &["--landscape-points 0: at least 1 and at most 100 per side"],
        ),
        case(
            "optimum a landscape step of nan",
            none,
            &["optimum", "--learn-strides", "0", "--landscape", "{d}/ls", "--landscape-step", "nan"],
            2,
            &["--landscape-step NaN: a positive asymmetry spacing of at most 0.2"],
        ),
        case(
            "optimum a landscape into a file",
            |d| write(d, "taken", "x"),
            &["optimum", "--learn-strides", "0", "--landscape", "{d}/taken"],
            2,
            &["/taken: exists and is not a folder"],
        ),
        case(
            "optimum a bad setting",
            none,
            &["optimum", "--set", "noise.state=-1"],
            2,
            &["`noise.state` = -1: must be a finite number >= 0"],
        ),
    ]
}

fn slurm_cases() -> Vec<Case> {
    vec![
        case(
            "a partition with a command",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--partition", "x\ntouch pwned"],
            2,
            &["--partition \"x\\ntouch pwned\": a partition name is letters, digits"],
        ),
        case(
            "a time with a command",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--time", "01:00:00\ntouch pwned"],
            2,
            &["--time \"01:00:00\\ntouch pwned\": Slurm reads minutes, minutes:seconds, hours:minutes:seconds"],
        ),
        case(
            "a time of 61 seconds",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--time", "10:61"],
            2,
            &["--time \"10:61\""],
        ),
        case(
            "--shards 0",
            none,
            &["slurm", "{d}/s.toml", "--shards", "0", "--out", "{d}/o"],
            2,
            &["--shards must be at least 1"],
        ),
        case(
            "more shards than jobs",
            none,
            &["slurm", "{d}/s.toml", "--shards", "1000000000", "--out", "{d}/o"],
            2,
            &["--shards 1000000000: at most 2 for this sweep of 2 jobs"],
        ),
        case(
            "--cpus 0",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--cpus", "0"],
            2,
            &["--cpus must be at least 1 and at most 4096 (got 0)"],
        ),
        case(
            "--cpus 100000",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--cpus", "100000"],
            2,
            &["--cpus must be at least 1 and at most 4096 (got 100000)"],
        ),
        case(
            "an out folder with a space",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/a b"],
            2,
            &["--out", "an #SBATCH line", "letters, digits"],
        ),
        case(
            "an out folder with a newline",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/a\nb"],
            2,
            &["--out", "a\\nb", "without control characters"],
        ),
        case(
            "a spec name with a command",
            |d| write(d, "n.toml", &SPEC.replace("name = \"s\"", "name = \"nl\\ntouch pwned #\"")),
            &["slurm", "{d}/n.toml", "--shards", "2"],
            2,
            &["`name` = \"nl\\ntouch pwned #\": must be 1 to 100 letters"],
        ),
        case(
            "a --set with a command",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--set", "seed=1\ntouch pwned"],
            2,
            &["contains the control character \\u{a}"],
        ),
        case(
            "a foreign folder",
            |d| write(d, "mine/notes.txt", "mine"),
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/mine"],
            2,
            &["/mine: the folder is not empty and holds no gaitsweep manifest"],
        ),
        case(
            "an account with a command",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--account", "a;b"],
            2,
            &["--account \"a;b\": an account name is letters, digits, `_`, `-` and `.`"],
        ),
        case(
            "memory in no unit of sbatch's",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--mem", "10Q"],
            2,
            &["--mem \"10Q\": sbatch reads a whole number of megabytes, or one with a unit K, M, G or T"],
        ),
        case(
            "a short sbatch option",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--sbatch", "-p x"],
            2,
            &["--sbatch \"-p x\": an sbatch option here is a long option (--name or --name=value)"],
        ),
        case(
            "an sbatch option with a command on a new line",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--sbatch", "--qos=x\ntouch pwned"],
            2,
            &["--sbatch \"--qos=x\\ntouch pwned\": a value is letters, digits and"],
        ),
        case(
            "an sbatch option with a space",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--sbatch", "--comment=a b"],
            2,
            &["--sbatch \"--comment=a b\": a value is letters, digits and", "no space, quote"],
        ),
        case(
            "an sbatch option gaitsweep writes",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--sbatch", "--array=1-9"],
            2,
            &["--sbatch \"--array=1-9\": gaitsweep writes --array itself; use --shards"],
        ),
        case(
            "an sbatch dependency",
            none,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/o", "--sbatch=--dependency=afterok:1"],
            2,
            &["--sbatch \"--dependency=afterok:1\": gaitsweep writes --dependency itself; the merge job's dependency"],
        ),
        case(
            "another sweep's folder",
            done,
            &["slurm", "{d}/s.toml", "--shards", "2", "--out", "{d}/done", "--set", "seed=9"],
            2,
            &["/done: holds results of a different sweep"],
        ),
    ]
}

/// The case's arguments with `{d}` and `{bad}` filled in.
fn arguments(c: &Case, d: &Path) -> Vec<OsString> {
    use std::os::unix::ffi::OsStringExt;
    c.args
        .iter()
        .map(|a| {
            let filled = a.replace("{d}", d.to_str().unwrap());
            match filled.split_once("{bad}") {
                None => OsString::from(filled),
                Some((head, tail)) => {
                    let mut bytes = head.as_bytes().to_vec();
                    bytes.extend([b'x', 0xff, 0xfe]);
                    bytes.extend(tail.as_bytes());
                    OsString::from_vec(bytes)
                }
            }
        })
        .collect()
}

/// Runs one case; what is wrong with its outcome, if anything.
fn check(c: &Case) -> Option<String> {
    let t = TempDir::new().unwrap();
    let d = t.path();
    std::fs::write(d.join("s.toml"), SPEC).unwrap();
    (c.setup)(d);
    let before = tree(d);
    let held = c.locked.map(|p| {
        let f = std::fs::OpenOptions::new().write(true).open(d.join(p)).unwrap();
        f.try_lock().unwrap();
        f
    });
    let o: Output = Command::new(bin()).args(arguments(c, d)).current_dir(d).output().unwrap();
    drop(held);
    let err = text(&o.stderr).replace(d.to_str().unwrap(), "");
    let mut wrong = Vec::new();
    if o.status.code() != Some(c.code) {
        wrong.push(format!("exit {:?}, not {}", o.status.code(), c.code));
    }
    wrong.extend(c.says.iter().filter(|s| !err.contains(*s)).map(|s| format!("does not say {s:?}")));
    wrong.extend(c.not.iter().filter(|s| err.contains(*s)).map(|s| format!("says {s:?}")));
    // (clap's own usage errors come with a hint line.)
    if err.lines().count() != 1 && !err.contains("For more information, try '--help'") {
        wrong.push("the message is not one line".into());
    }
    wrong.extend(changes(&before, &tree(d)));
    (!wrong.is_empty()).then(|| format!("{}: {}\n    stderr: {err}", c.name, wrong.join("; ")))
}

#[test]
fn every_hostile_input_is_refused_clearly_and_writes_nothing() {
    let cases: Vec<Case> = [
        simulate_cases(),
        spec_cases(),
        run_cases(),
        folder_cases(),
        slurm_cases(),
        commands::fit_cases(),
        commands::locate_cases(),
        commands::other_cases(),
    ]
    .into_iter()
    .flatten()
    .collect();
    assert!(cases.len() >= 80, "{} cases", cases.len());
    let commands: std::collections::BTreeSet<&str> = cases.iter().map(|c| c.args[0]).collect();
    let all = [
        "fit",
        "locate",
        "merge",
        "optimum",
        "plan",
        "report",
        "run",
        "simulate",
        "slurm",
        "status",
        "verify-reference",
    ];
    assert_eq!(commands.into_iter().collect::<Vec<_>>(), all);
    let template = TempDir::new().unwrap();
    make_finished(template.path());
    // Two at a time: the machine has two cores.
    let half = cases.len() / 2;
    let (a, b) = cases.split_at(half);
    let failures: Vec<String> = std::thread::scope(|s| {
        let left = s.spawn(|| a.iter().filter_map(check).collect::<Vec<_>>());
        let right: Vec<String> = b.iter().filter_map(check).collect();
        let mut all = left.join().unwrap();
        all.extend(right);
        all
    });
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// Runs `gaitsweep` with `args` in `dir`.
fn gaitsweep_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin()).args(args).current_dir(dir).output().unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}\n{}{}", o.status.code(), text(&o.stdout), text(&o.stderr));
}

fn files_named(dir: &Path, name: &str) -> Vec<PathBuf> {
    tree(dir).into_keys().filter(|p| p.file_name().is_some_and(|n| n == name)).collect()
}

/// The generated script, with hostile paths and values, runs gaitsweep and
/// nothing else: a stand-in binary records the arguments it got, which must
/// be exactly the shard's command, and no `pwned` file appears; then the
/// real binary runs the shard from it.
#[test]
fn output_into_a_closed_pipe_ends_quietly_not_in_a_panic() {
    let t = TempDir::new().unwrap();
    std::fs::write(t.path().join("s.toml"), SPEC).unwrap();
    for args in [&["plan", "s.toml"][..], &["simulate", "--strides", "20"], &["run", "s.toml", "--out", "out"]] {
        // The reader is gone before gaitsweep writes its first line (`... | head -0`).
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(bin()).args(args).current_dir(t.path()).stdout(writer).output().unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(141), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // A run that could not print its report has recorded its jobs: the same command finishes the sweep.
    ok(&gaitsweep_in(t.path(), &["run", "s.toml", "--out", "out"]));
    assert!(t.path().join("out/summary.parquet").is_file());
}

#[test]
fn the_sbatch_script_runs_gaitsweep_and_nothing_else() {
    let t = tempfile::Builder::new().prefix("sbatch").tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let d = t.path();
    // Hostile folder names for the binary and the spec (allowed: they are only ever quoted).
    let bin_dir = d.join("bin $(touch pwned) `touch pwned` 'q\" ;touch pwned");
    let spec_dir = d.join("spec $(touch pwned);touch pwned 'x'");
    std::fs::create_dir_all(&bin_dir).unwrap();
    std::fs::create_dir_all(&spec_dir).unwrap();
    let exe = bin_dir.join("gaitsweep");
    if std::fs::hard_link(bin(), &exe).is_err() {
        std::fs::copy(bin(), &exe).unwrap();
    }
    let spec = spec_dir.join("s.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let out = d.join("out");
    // Glob characters in --set values (`[...]`, and `*` in a TOML comment,
    // which the value allows) reach the script quoted, and the shard gets
    // them verbatim: an unquoted `*` would expand to the files of the
    // shard's folder, a `#` would end the command.
    let sets = ["grid.learner.learning_rate = [1e-4, 3e-4]", "learner.exploration_std=2e-4 #*"];
    let o = Command::new(&exe)
        .args(["slurm", spec.to_str().unwrap(), "--shards", "2", "--out", out.to_str().unwrap()])
        .args(["--partition", "debug,long", "--time", "1-00:30:00", "--set", sets[0], "--set", sets[1]])
        .args(["--set", "protocol.strides=20"])
        .current_dir(d)
        .output()
        .unwrap();
    ok(&o);
    let script = out.join("s.sbatch");
    let body = std::fs::read_to_string(&script).unwrap();
    let commands: Vec<&str> = body.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()).collect();
    assert_eq!(commands.len(), 2, "{body}");
    assert_eq!(commands[0], "set -euo pipefail");
    assert!(body.contains("#SBATCH --partition=debug,long\n#SBATCH --time=1-00:30:00\n"), "{body}");
    assert!(body.contains(" --set 'learner.exploration_std=2e-4 #*' "), "{body}");
    // The hint quotes the paths as the script does.
    assert!(text(&o.stdout).contains(&format!("'{}' merge ", exe.display().to_string().replace('\'', r"'\''"))));

    // A stand-in for the binary: it writes its arguments, one per line.
    std::fs::remove_file(&exe).unwrap();
    std::fs::write(&exe, "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\"; done > \"$ARGS_OUT\"\n").unwrap();
    std::fs::set_permissions(&exe, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let run = |dir: &Path| {
        Command::new("bash")
            .arg(&script)
            .env("SLURM_ARRAY_TASK_ID", "2")
            .env_remove("SLURM_CPUS_PER_TASK")
            .env("ARGS_OUT", d.join("args.txt"))
            .current_dir(dir)
            .output()
            .unwrap()
    };
    let cwd = d.join("cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    // What an unquoted glob would expand to.
    std::fs::write(cwd.join("learner.exploration_std=2e-4 #glob"), "").unwrap();
    ok(&run(&cwd));
    let got = std::fs::read_to_string(d.join("args.txt")).unwrap();
    let want = [
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "2/2",
        "--threads",
        "1",
        "--set",
        sets[0],
        "--set",
        sets[1],
        "--set",
        "protocol.strides=20",
    ];
    assert_eq!(got.lines().collect::<Vec<_>>(), want);
    assert!(files_named(d, "pwned").is_empty(), "{:?}", files_named(d, "pwned"));

    // The real binary, from the script, runs shard 2 of 2.
    std::fs::remove_file(&exe).unwrap();
    if std::fs::hard_link(bin(), &exe).is_err() {
        std::fs::copy(bin(), &exe).unwrap();
    }
    ok(&run(&cwd));
    assert!(files_named(d, "pwned").is_empty());
    let merged = gaitsweep_in(d, &["merge", out.to_str().unwrap()]);
    ok(&merged);
    assert!(text(&merged.stdout).contains("(1 rows, 1 traces)"), "{}", text(&merged.stdout));
    assert!(text(&merged.stderr).contains("1 jobs of the plan have no results yet"), "{}", text(&merged.stderr));
}

/// Many shards started at once into one new folder all start; a different
/// sweep started at the same time into another new folder is refused
/// cleanly, never half-written; and the merge equals a single run.
#[test]
fn concurrent_starters_agree_on_a_new_folder() {
    let t = TempDir::new().unwrap();
    let d = t.path();
    let spec = SPEC.replace("[1e-4, 2e-4]", "{ linspace = [1e-4, 4e-4, 8] }");
    std::fs::write(d.join("s.toml"), &spec).unwrap();
    ok(&gaitsweep_in(d, &["run", "s.toml", "--out", "single"]));
    const SHARDS: usize = 8;
    for round in 0..3 {
        let out = format!("new{round}");
        let children: Vec<_> = (1..=SHARDS)
            .map(|i| {
                Command::new(bin())
                    .args(["run", "s.toml", "--out", &out, "--shard", &format!("{i}/{SHARDS}"), "--threads", "1"])
                    .current_dir(d)
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(o.status.success(), "round {round}: {}", text(&o.stderr));
        }
        ok(&gaitsweep_in(d, &["merge", &out]));
        assert!(
            std::fs::read(d.join(&out).join("summary.parquet")).unwrap()
                == std::fs::read(d.join("single/summary.parquet")).unwrap(),
            "round {round}: the shards' merge differs from a single run"
        );
    }
    // Two sweeps race for one new folder: one of them holds it, the other is refused.
    for round in 0..3 {
        let out = format!("race{round}");
        let children: Vec<_> = (0..6)
            .map(|k| {
                let seed = format!("seed={}", 1 + k % 2);
                Command::new(bin())
                    .args(["run", "s.toml", "--out", &out, "--shard", &format!("{}/6", k + 1), "--set", &seed])
                    .current_dir(d)
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let outcomes: Vec<(bool, String)> = children
            .into_iter()
            .map(|c| c.wait_with_output().unwrap())
            .map(|o| (o.status.success(), text(&o.stderr)))
            .collect();
        let refused: Vec<&String> = outcomes.iter().filter(|(ok, _)| !ok).map(|(_, e)| e).collect();
        assert!(refused.len() < 6, "round {round}: every starter was refused: {refused:?}");
        for e in &refused {
            assert!(e.contains("holds results of a different sweep"), "round {round}: {e}");
        }
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join(&out).join("manifest.json")).unwrap()).unwrap();
        let winner = manifest["overrides"][0].as_str().unwrap().to_string();
        assert_eq!(refused.len(), 3, "round {round}: the three starters of {winner} start, the other three do not");
    }
}

/// A damaged journal: an edited value, a fake id and a torn line are
/// skipped and reported; their jobs run again, and the results are those
/// of a clean run.
#[test]
fn damaged_journal_lines_are_reported_and_their_jobs_rerun() {
    use gaitsweep::sweep::store::{PartWriter, Store};
    let t = TempDir::new().unwrap();
    let d = t.path();
    std::fs::write(d.join("s.toml"), SPEC.replace("[1e-4, 2e-4]", "[1e-4, 2e-4, 3e-4]")).unwrap();
    ok(&gaitsweep_in(d, &["run", "s.toml", "--out", "clean"]));
    // The clean run's jobs as a journal, as a run killed before compacting leaves them.
    let clean = Store::new(d.join("clean"));
    let hurt = Store::new(d.join("hurt"));
    let m = clean.read_manifest().unwrap().unwrap();
    hurt.create().unwrap();
    hurt.write_manifest(&m).unwrap();
    copy_dir(&clean.trace_parts(), &hurt.trace_parts());
    let mut writer = PartWriter::new(&hurt, "killed".into(), m.schema.clone());
    let rows = clean.read_rows(&m.schema).unwrap();
    for r in &rows {
        writer.push(r.clone()).unwrap();
    }
    drop(writer);
    let journal = hurt.parts().join("journal-killed-00000.jsonl");
    let lines: Vec<String> = std::fs::read_to_string(&journal).unwrap().lines().map(str::to_string).collect();
    assert_eq!(lines.len(), 3);
    // 1: a value edited; 2: the id of another job, with a check that fits the edited line; 3: torn.
    let edited = lines[0].replacen("\"ok\"", "\"fell\"", 1);
    assert_ne!(edited, lines[0]);
    let (body, _) = lines[1].rsplit_once(",\"check\":").unwrap();
    let faked = format!("{}}}", body.replacen(&rows[1].id, &rows[0].id, 1));
    let faked = format!("{},\"check\":\"{}\"}}", &faked[..faked.len() - 1], gaitsweep::sweep::plan::hex16(&faked));
    let torn = &lines[2][..lines[2].len() / 2];
    std::fs::write(&journal, format!("{edited}\n{faked}\n{torn}")).unwrap();

    let o = gaitsweep_in(d, &["run", "s.toml", "--out", "hurt"]);
    ok(&o);
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    assert!(out.contains("ran 3 (3 ok"), "{out}");
    let path = "hurt/parts/journal-killed-00000.jsonl";
    for said in [
        "warning: skipped 3 damaged journal line(s) (".to_string(),
        format!("{path} line 1: checksum does not match"),
        format!("{path} line 2: id does not match its row's job_id"),
        format!("{path} line 3: not a complete line"),
        "their jobs count as not done and run again".into(),
    ] {
        assert!(err.contains(&said), "{said}\n{err}");
    }
    for f in ["summary.parquet", "traces/traces.parquet"] {
        assert!(std::fs::read(hurt.dir.join(f)).unwrap() == std::fs::read(clean.dir.join(f)).unwrap(), "{f}");
    }
}

/// Unmounts `path`: a few tries (a just-exited process may still hold the
/// mount for a moment: "Device or resource busy"), then a lazy unmount, which
/// detaches it at once, so that no mount outlives the test's temporary folder.
fn unmount(path: &Path) {
    for _ in 0..5 {
        if Command::new("umount").arg(path).status().is_ok_and(|s| s.success()) || !is_mount_point(path) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let _ = Command::new("umount").arg("--lazy").arg(path).status();
}

/// Whether `path` (canonical) is a mount point, from /proc/self/mountinfo
/// (its fifth field, with spaces and the like written as octal escapes).
fn is_mount_point(path: &Path) -> bool {
    let info = std::fs::read_to_string("/proc/self/mountinfo").unwrap();
    let want = path
        .to_str()
        .unwrap()
        .replace('\\', "\\134")
        .replace(' ', "\\040")
        .replace('\t', "\\011")
        .replace('\n', "\\012");
    info.lines().any(|l| l.split(' ').nth(4) == Some(want.as_str()))
}

/// A full disk (a 64 kB tmpfs): the run fails with a message naming the file
/// and the cause, exit 1; moved to a roomy disk, the same command resumes to
/// the bytes of a clean run.
#[test]
fn a_full_disk_fails_cleanly_and_resumes_to_the_same_bytes() {
    let t = TempDir::new().unwrap();
    let d = t.path();
    let spec = SPEC.replace("trace_every = 5", "trace_every = 1").replace("[1e-4, 2e-4]", "[1e-4, 2e-4, 3e-4, 4e-4]");
    std::fs::write(d.join("s.toml"), spec).unwrap();
    ok(&gaitsweep_in(d, &["run", "s.toml", "--out", "clean"]));
    let small = d.join("small");
    std::fs::create_dir_all(&small).unwrap();
    let mount = Command::new("mount").args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"]).arg(&small).status();
    assert!(mount.is_ok_and(|s| s.success()), "this test mounts a small tmpfs (needs root)");
    let small = small.canonicalize().unwrap();
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            unmount(&self.0);
        }
    }
    let guard = Unmount(small.clone());
    assert!(is_mount_point(&small), "{} is mounted", small.display());
    let o = gaitsweep_in(d, &["run", "s.toml", "--out", "small/out", "--threads", "1"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.contains("small/out/") && err.contains("No space left on device"), "{err}");
    copy_dir(&small.join("out"), &d.join("moved"));
    drop(guard);
    assert!(!is_mount_point(&small), "{} is still a mount point after the unmount", small.display());
    ok(&gaitsweep_in(d, &["run", "s.toml", "--out", "moved"]));
    for f in ["summary.parquet", "traces/traces.parquet"] {
        assert!(
            std::fs::read(d.join("moved").join(f)).unwrap() == std::fs::read(d.join("clean").join(f)).unwrap(),
            "{f}"
        );
    }
}
