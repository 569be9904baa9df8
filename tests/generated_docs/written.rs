//! The column lists are the writers': small real runs of every command that
//! writes a table (a sweep with traces and its report, a sweep over the
//! pulse period and its report, a search, a fit, a landscape, a trace of
//! `simulate`), each file read back with the parquet crate, must hold
//! exactly the columns its list names (each pattern standing for the
//! columns the run's own axes, phases or measures give it), with a type
//! its list gives; a report's CSV has the Parquet file's columns.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use arrow_schema::DataType;
use gaitsweep::export::columns::ColumnDoc;

use crate::common::{gaitsweep, ok, scratch};

/// The names and types of a Parquet file's columns.
fn parquet_columns(path: &Path) -> Vec<(String, DataType)> {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let builder = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    builder.schema().fields().iter().map(|f| (f.name().clone(), f.data_type().clone())).collect()
}

/// The columns `docs` stand for where each placeholder of `bindings`
/// takes its values (a pattern without a binding is the test's mistake);
/// a name bound to no value is a column this run does not have
/// (`design.row` without a design).
fn expand(docs: &[ColumnDoc], bindings: &[(&str, Vec<String>)]) -> Vec<(String, Vec<DataType>)> {
    let mut out = Vec::new();
    for d in docs {
        if !d.is_pattern() {
            if !bindings.iter().any(|(k, v)| *k == d.name && v.is_empty()) {
                out.push((d.name.clone(), d.types.clone()));
            }
            continue;
        }
        let (key, values) = bindings
            .iter()
            .find(|(k, _)| d.name.contains(k))
            .unwrap_or_else(|| panic!("the pattern `{}` has no values in this run", d.name));
        out.extend(values.iter().map(|v| (d.name.replace(key, v), d.types.clone())));
    }
    out
}

/// `path` holds exactly the columns of `docs` under `bindings`, each of a
/// type listed for it; with `csv`, the CSV beside it has the same columns.
fn check(table: &str, path: &Path, docs: &[ColumnDoc], bindings: &[(&str, Vec<String>)], csv: bool) {
    let written = parquet_columns(path);
    let listed = expand(docs, bindings);
    let names = |v: Vec<&String>| v.into_iter().cloned().collect::<BTreeSet<String>>();
    let (w, l) = (names(written.iter().map(|(n, _)| n).collect()), names(listed.iter().map(|(n, _)| n).collect()));
    assert_eq!(
        w,
        l,
        "{table}: {} writes {:?} that its list does not name, and lacks {:?} that it does",
        path.display(),
        w.difference(&l).collect::<Vec<_>>(),
        l.difference(&w).collect::<Vec<_>>()
    );
    for (name, t) in &written {
        let (_, types) = listed.iter().find(|(n, _)| n == name).expect("compared above");
        assert!(types.contains(t), "{table}: {} writes `{name}` as {t}, its list says {types:?}", path.display());
    }
    if csv {
        let csv_path = path.with_extension("csv");
        let header = std::fs::read_to_string(&csv_path).unwrap();
        let header: Vec<&str> = header.lines().next().unwrap_or("").split(',').collect();
        let parquet: Vec<&str> = written.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(header, parquet, "{table}: {} and its Parquet twin", csv_path.display());
    }
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The classic split-belt protocol, short: 60 + 30 s tied, 200 s split,
/// 100 s washout (the four phases, a split, a tied phase after it).
const SHORT_CLASSIC: &str = r#"
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 30.0
"protocol.phases.2.duration" = 200.0
"protocol.phases.3.duration" = 100.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The model's summary columns of a run (every column after `status_reason`).
fn results_of(summary: &Path) -> Vec<String> {
    let names: Vec<String> = parquet_columns(summary).into_iter().map(|(n, _)| n).collect();
    let at = names.iter().position(|n| n == "status_reason").expect("a summary");
    names[at + 1..].to_vec()
}

/// A sweep over unresolved motor noise (a `multiples_of` axis with 0) and
/// the learning rate, with traces: the summary, timings and traces, and
/// its report's aggregate and breakdown.
pub fn a_sweep_and_its_report(lists: &[(&str, Vec<ColumnDoc>)]) {
    let list = |n: &str| &lists.iter().find(|(t, _)| *t == n).unwrap().1;
    let d = scratch("dictionary");
    let spec = write(
        &d,
        "sweep.toml",
        &format!(
            "name = \"dictionary\"\nreplicates = 2\nseed = 3\n[base]\npreset = \"reference\"\nprotocol = \"classic-split\"\n[set]{SHORT_CLASSIC}\
             [grid]\n\"noise.motor_unresolved\" = {{ values = [0.0, 2.0], multiples_of = \"learner.exploration_std\" }}\n\
             \"learner.learning_rate\" = [1e-4, 2e-4]\n[output]\ntraces = \"subset\"\ntrace_where = {{ \"learner.learning_rate\" = 1e-4 }}\n\
             trace_replicates = [0]\ntrace_every = 10\n"
        ),
    );
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    ok(&gaitsweep(&["report", s(&out)]));
    let multiplier = "noise.motor_unresolved/learner.exploration_std";
    let swept = strings(&["noise.motor_unresolved", "learner.learning_rate"]);
    let phases = vec![
        ("<phase>", strings(&["baseline", "tied", "split", "washout"])),
        ("<split phase>", strings(&["split"])),
        ("<tied phase after a split>", strings(&["washout"])),
    ];
    let design_row = gaitsweep::sweep::design::DESIGN_ROW;
    let mut summary =
        vec![("<swept path>", swept.clone()), ("<path>/<of>", strings(&[multiplier])), (design_row, Vec::new())];
    summary.extend(phases);
    check("summary", &out.join("summary.parquet"), list("summary"), &summary, false);
    check("timings", &out.join("timings.parquet"), list("timings"), &[], false);
    check("traces", &out.join("traces/traces.parquet"), list("traces"), &[], false);
    let mut columns = swept;
    columns.push(multiplier.to_string());
    let aggregate = [("<swept column>", columns), ("<summary column>", results_of(&out.join("summary.parquet")))];
    check("aggregate", &out.join("report/aggregate.parquet"), list("aggregate"), &aggregate, true);
    let breakdown = [("<group column>", strings(&["learner.learning_rate"]))];
    check("breakdown", &out.join("report/breakdown.parquet"), list("breakdown"), &breakdown, true);
}

/// A short split with every stride traced, over a name axis and a number
/// axis: its report's convergence table.
pub fn a_convergence_table(lists: &[(&str, Vec<ColumnDoc>)]) {
    let list = |n: &str| &lists.iter().find(|(t, _)| *t == n).unwrap().1;
    let d = scratch("dictionary_convergence");
    let spec = write(
        &d,
        "sweep.toml",
        &format!(
            "name = \"convergence\"\nreplicates = 2\nseed = 3\n[base]\npreset = \"reference\"\nprotocol = \"classic-split\"\n\
             [set]{SHORT_CLASSIC}[grid]\n\"learner.model_update\" = [\"window\", \"rls\"]\n\"learner.learning_rate\" = [1e-4]\n\
             [output]\ntraces = \"all\"\n"
        ),
    );
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    ok(&gaitsweep(&["report", s(&out)]));
    let swept = [("<swept path>", strings(&["learner.model_update", "learner.learning_rate"]))];
    check("convergence", &out.join("report/convergence.parquet"), list("convergence"), &swept, true);
}

/// A sweep over the pulse's period and magnitude in two learner modes (a
/// switch and a rate), and its report's entrainment tables.
pub fn an_entrainment_report(lists: &[(&str, Vec<ColumnDoc>)]) {
    let list = |n: &str| &lists.iter().find(|(t, _)| *t == n).unwrap().1;
    let d = scratch("dictionary_entrainment");
    let spec = write(
        &d,
        "sweep.toml",
        "name = \"e\"\nreplicates = 1\nseed = 7\n[base]\npreset = \"reference\"\nprotocol = \"periodic-exo\"\n[set]\n\
         \"periodic_exo.width\" = 0.3\n\"periodic_exo.center\" = 0.5\n\"protocol.phases.0.duration\" = 20.0\n\
         \"protocol.phases.1.duration\" = 120.0\n\"analysis.lock_window\" = 30\n[grid]\n\"periodic_exo.period\" = [3.69, 3.72]\n\
         \"periodic_exo.magnitude\" = [0.05, 0.1]\n[[zip]]\n\"learner.enabled\" = [false, true]\n\"learner.learning_rate\" = [1.2e-4, 3e-5]\n",
    );
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    ok(&gaitsweep(&["report", s(&out)]));
    let modes =
        [("<mode column>", strings(&["learner.learning_rate"])), ("<mode switch>", strings(&["learner.enabled"]))];
    check("entrainment", &out.join("report/entrainment.parquet"), list("entrainment"), &modes, true);
    let periods = out.join("report/entrainment_periods.parquet");
    check("entrainment_periods", &periods, list("entrainment_periods"), &modes, true);
}

/// A search over multiplicative cost noise in cells of a rate and a
/// `multiples_of` motor-noise axis: `thresholds.parquet`.
pub fn a_search(lists: &[(&str, Vec<ColumnDoc>)]) {
    let list = |n: &str| &lists.iter().find(|(t, _)| *t == n).unwrap().1;
    let d = scratch("dictionary_locate");
    let spec = write(
        &d,
        "search.toml",
        &format!(
            "name = \"l\"\nseed = 5\n[base]\npreset = \"reference\"\nprotocol = \"classic-split\"\n[set]{SHORT_CLASSIC}\
             [grid]\n\"learner.learning_rate\" = [1e-4]\n\
             \"noise.motor_unresolved\" = {{ values = [0.0, 1.0], multiples_of = \"learner.exploration_std\" }}\n\
             [locate]\naxis = \"noise.energy_multiplicative\"\nrange = [1e-3, 0.1]\nmeasure = \"learning\"\ntarget = 0.5\n\
             precision = 0.5\nreplicates = 2\nper_round = 2\nmax_jobs = 10\n"
        ),
    );
    let out = d.join("out");
    ok(&gaitsweep(&["locate", s(&spec), "--out", s(&out)]));
    let cells = [
        ("<swept path>", strings(&["learner.learning_rate", "noise.motor_unresolved"])),
        ("<path>/<of>", strings(&["noise.motor_unresolved/learner.exploration_std"])),
    ];
    check("thresholds", &out.join("thresholds.parquet"), list("thresholds"), &cells, false);
}

/// A fit of two measures (`fit.parquet`), a landscape (`landscape.parquet`)
/// and a trace of `simulate` (the trace's columns without `job_id`).
pub fn a_fit_a_landscape_and_a_trace(lists: &[(&str, Vec<ColumnDoc>)]) {
    let list = |n: &str| &lists.iter().find(|(t, _)| *t == n).unwrap().1;
    let d = scratch("dictionary_fit");
    let mut data = String::from("stride,step_length_asymmetry,step_length_asymmetry_sd,energy_rate\n");
    for k in 1..=40 {
        data.push_str(&format!("{k},{},0.01,0.19\n", -0.1 + 0.001 * k as f64));
    }
    let file = write(&d, "data.csv", &data);
    let fit_out = d.join("fit");
    let set = ["--set", "protocol.phases.0.duration=60", "--set", "protocol.phases.2.duration=60"];
    let mut args = vec!["fit", s(&file), "--free", "learner.learning_rate=1e-5..1e-3", "--replicates", "1"];
    args.extend(["--start-points", "2", "--max-iters", "2", "--out", s(&fit_out)]);
    args.extend(set);
    ok(&gaitsweep(&args));
    let measures = [("<measure>", strings(&["step_length_asymmetry", "energy_rate"]))];
    check("fit", &fit_out.join("fit.parquet"), list("fit"), &measures, false);
    let land = d.join("landscape");
    ok(&gaitsweep(&["optimum", "--learn-strides", "0", "--landscape", s(&land), "--landscape-points", "1"]));
    check("landscape", &land.join("landscape.parquet"), list("landscape"), &[], false);
    let trace = d.join("trace.parquet");
    ok(&gaitsweep(&["simulate", "--strides", "5", "--trace", s(&trace)]));
    let own: Vec<ColumnDoc> =
        list("traces").iter().filter(|c| c.name != gaitsweep::sweep::merge::TRACE_JOB_COLUMN).cloned().collect();
    check("traces (simulate --trace)", &trace, &own, &[], false);
}

/// A Sobol' and a Morris design inside a grid of one axis: their
/// summaries (with `design.row`) and their reports' `sensitivity.csv`, each
/// with its own method's columns.
pub fn design_reports(lists: &[(&str, Vec<ColumnDoc>)]) {
    let list = |n: &str| &lists.iter().find(|(t, _)| *t == n).unwrap().1;
    let d = scratch("dictionary_design");
    let parameters = "[design.parameters]\n\"learner.exploration_std\" = { range = [1e-4, 4e-4] }\n\
                      \"noise.motor_unresolved\" = { range = [0.0, 1e-3] }\n";
    let designs = [
        ("sobol", false, "kind = \"sobol\"\nsamples = 4\nsecond_order = true\nscramble = false\n"),
        ("morris", true, "kind = \"morris\"\ntrajectories = 3\n"),
    ];
    for (name, morris, design) in designs {
        let spec = write(
            &d,
            &format!("{name}.toml"),
            &format!(
                "name = \"{name}\"\nreplicates = 1\nseed = 9\n[base]\npreset = \"reference\"\nprotocol = \"classic-split\"\n\
                 [set]{SHORT_CLASSIC}[grid]\n\"learner.trust_region\" = [0.0, 0.25]\n[design]\n{design}{parameters}"
            ),
        );
        let out = d.join(name);
        ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
        ok(&gaitsweep(&["report", s(&out)]));
        let swept = strings(&["learner.trust_region", "learner.exploration_std", "noise.motor_unresolved"]);
        let mut summary = vec![("<swept path>", swept), ("<path>/<of>", Vec::new())];
        summary.extend([
            ("<phase>", strings(&["baseline", "tied", "split", "washout"])),
            ("<split phase>", strings(&["split"])),
            ("<tied phase after a split>", strings(&["washout"])),
        ]);
        check("summary of a design", &out.join("summary.parquet"), list("summary"), &summary, false);
        let own = gaitsweep::report::sensitivity::columns_of(morris);
        assert!(own.iter().all(|c| list("sensitivity").contains(c)), "the dictionary lists every column of {name}'s");
        let grid = [("<grid column>", strings(&["learner.trust_region"]))];
        check("sensitivity", &out.join("report/sensitivity.parquet"), &own, &grid, true);
    }
}
