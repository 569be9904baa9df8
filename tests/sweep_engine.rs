//! The sweep engine: planning, determinism across threads, shards and
//! resumes, failures as rows, locks, and bad input.

mod common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use common::*;
use gaitsweep::biped::BipedModel;
use gaitsweep::config::{Config, Recipe};
use gaitsweep::protocol::Protocol;
use gaitsweep::sweep::design::{PlannedDesign, design_of};
use gaitsweep::sweep::plan::{canonical_text, job_id, replicate_seed};
use gaitsweep::sweep::spec::{LoadedSpec, SweepSpec, factors, parse};
use gaitsweep::sweep::{JobSpec, Model, Plan, Shard};

/// A spec and the model of its `[set]` values.
fn spec_and_model(text: &str) -> (SweepSpec, BipedModel) {
    let spec = parse(text, "test.toml").unwrap();
    let mut base = Config::default();
    for (p, v) in &spec.set {
        base.set(p, v.clone()).unwrap();
    }
    (spec, BipedModel::new(base).unwrap())
}

#[test]
fn planning_counts_order_ids_and_seeds() {
    let (spec, model) = spec_and_model(SMALL_SPEC);
    let plan = Plan::new(&spec, &model).unwrap();
    let jobs: Vec<JobSpec> = plan.jobs().collect();
    assert_eq!((plan.len(), jobs.len()), (2 * 2 * 2 * 3, 2 * 2 * 2 * 3));
    assert_eq!(plan.cells(), 8);
    // Order: last factor fastest, replicates innermost.
    let lr = |i: usize| jobs[i].assignments[0].1.as_float().unwrap();
    let im = |i: usize| jobs[i].assignments[1].1.as_bool().unwrap();
    let motor = |i: usize| jobs[i].assignments[2].1.as_float().unwrap();
    assert_eq!((lr(0), im(0), motor(0), jobs[0].replicate), (5e-5, true, 0.0, 0));
    assert_eq!(jobs[1].replicate, 1);
    assert_eq!((lr(3), im(3), motor(3)), (5e-5, true, 0.5 * 2e-4));
    assert_eq!((lr(6), im(6)), (5e-5, false));
    assert_eq!(lr(12), 1e-4);
    // multiples_of: the multiplier is kept too.
    assert_eq!(jobs[3].multipliers, vec![("noise.motor_unresolved".to_string(), 0.5)]);
    // Seeds: the same for every cell of a replicate, different across replicates.
    for j in &jobs {
        assert_eq!(j.seed, jobs[j.replicate as usize].seed);
    }
    assert_ne!(jobs[0].seed, jobs[1].seed);
    // Traces: internal model on, replicate 0.
    let traced: Vec<_> = jobs.iter().filter(|j| j.traced).collect();
    assert_eq!((traced.len(), plan.traced_jobs()), (4, 4));
    assert!(traced.iter().all(|j| j.replicate == 0 && j.assignments[1].1.as_bool() == Some(true)));
    assert_eq!(plan.first_traced().as_ref(), traced.first().copied());
    // Ids are unique.
    let mut ids: Vec<_> = jobs.iter().map(|j| j.id.clone()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), jobs.len());
    // Job i on its own is the i-th job of the list.
    assert!((0..jobs.len()).all(|i| plan.job(i) == jobs[i]));
}

#[test]
fn adding_an_axis_value_or_a_replicate_renumbers_nothing() {
    let (spec, model) = spec_and_model(SMALL_SPEC);
    let before: Vec<JobSpec> = Plan::new(&spec, &model).unwrap().jobs().collect();
    let more = SMALL_SPEC.replace("[5e-5, 1e-4]", "[5e-5, 1e-4, 2e-4]").replace("replicates = 3", "replicates = 4");
    let (more, model) = spec_and_model(&more);
    let after: Vec<JobSpec> = Plan::new(&more, &model).unwrap().jobs().collect();
    assert_eq!(after.len(), 3 * 2 * 2 * 4);
    for j in &before {
        let same = after.iter().find(|k| k.id == j.id).expect("id kept");
        assert_eq!((same.seed, &same.assignments), (j.seed, &j.assignments));
    }
    // And the same spec plans the same ids every time.
    let (spec, model) = spec_and_model(SMALL_SPEC);
    let again: Vec<JobSpec> = Plan::new(&spec, &model).unwrap().jobs().collect();
    assert_eq!(before, again);
}

#[test]
fn shards_partition_the_plan_evenly() {
    let (spec, model) = spec_and_model(SMALL_SPEC);
    let plan = Plan::new(&spec, &model).unwrap();
    let mut seen = Vec::new();
    let mut sizes = Vec::new();
    for i in 1..=5 {
        let shard = Shard { index: i, count: 5 };
        let part: Vec<_> = plan.shard(shard).map(|j| j.index).collect();
        assert_eq!(part.len(), plan.shard_len(shard));
        sizes.push(part.len());
        seen.extend(part);
    }
    seen.sort();
    assert_eq!(seen, (0..plan.len()).collect::<Vec<_>>());
    assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1);
}

/// One job as the engine listed it before plans streamed: id, replicate,
/// seed, swept values (canonical text) and multipliers.
type Listed = (String, u32, u64, Vec<(String, String)>, Vec<(String, f64)>);

/// The first `limit` jobs of `spec` enumerated the way the engine did it
/// when it held every job in a vector: an odometer over the factors (the
/// last fastest), each value made canonical by the model, multiples taken
/// of the cell's (or the base's) value, then every replicate.
fn listed_the_old_way(spec: &SweepSpec, model: &dyn Model, limit: usize) -> Vec<Listed> {
    let factors = factors(spec).unwrap();
    // A [design] runs inside each grid cell: its rows' values after the grid's, `design.row` in the id.
    let design = design_of(spec).unwrap().map(|d| PlannedDesign::new(&d, spec.seed, model).unwrap());
    let rows = design.as_ref().map_or(1, |d| d.rows());
    let swept: Vec<String> = factors.iter().flat_map(|f| f.axes.iter().map(|a| a.path.clone())).collect();
    let number = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap();
    let mut digit = vec![0usize; factors.len()];
    let mut out = Vec::new();
    'cells: loop {
        let mut values = Vec::new();
        let mut multiples = Vec::new();
        for (k, f) in factors.iter().enumerate() {
            for a in &f.axes {
                let v = &a.values[digit[k]];
                match &a.multiples_of {
                    None => values.push((a.path.clone(), model.canonical(&a.path, v).unwrap())),
                    Some(of) => multiples.push((a.path.clone(), of.clone(), number(v))),
                }
            }
        }
        let mut multipliers = Vec::new();
        for (path, of, m) in multiples {
            let base = values.iter().find(|(p, _)| p == &of).map(|(_, v)| v.clone()).or_else(|| model.base_value(&of));
            let v = model.canonical(&path, &toml::Value::Float(m * number(&base.unwrap()))).unwrap();
            values.push((path.clone(), v));
            multipliers.push((path, m));
        }
        values.sort_by_key(|(p, _)| swept.iter().position(|s| s == p));
        for row in 0..rows {
            let mut values = values.clone();
            let mut id_values = values.clone();
            if let Some(d) = &design {
                values.extend(d.values(row));
                id_values = values.clone();
                id_values.push(("design.row".to_string(), toml::Value::Integer(row as i64)));
            }
            for r in 0..spec.replicates {
                if out.len() == limit {
                    break 'cells;
                }
                let text = values.iter().map(|(p, v)| (p.clone(), canonical_text(v))).collect();
                out.push((job_id(&id_values, r), r, replicate_seed(spec.seed, r), text, multipliers.clone()));
            }
        }
        // The odometer: the last factor fastest.
        let mut k = factors.len();
        loop {
            if k == 0 {
                break 'cells;
            }
            k -= 1;
            digit[k] += 1;
            if digit[k] < factors[k].len() {
                break;
            }
            digit[k] = 0;
        }
    }
    out
}

fn listed(job: &JobSpec) -> Listed {
    let text = job.assignments.iter().map(|(p, v)| (p.clone(), canonical_text(v))).collect();
    (job.id.clone(), job.replicate, job.seed, text, job.multipliers.clone())
}

/// The model a shipped spec's `[base]` and `[set]` make.
fn shipped_model(loaded: &LoadedSpec) -> BipedModel {
    let b = &loaded.spec.base;
    let set: Vec<(String, toml::Value)> = loaded.spec.set.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    let file = b.config.as_ref().map(|c| loaded.relative(c));
    let protocol = b
        .protocol
        .as_ref()
        .map(|p| if Protocol::preset(p).is_some() { p.clone() } else { loaded.relative(p).display().to_string() });
    let recipe =
        Recipe { preset: b.preset.as_deref(), file: file.as_deref(), protocol: protocol.as_deref(), set: &set };
    BipedModel::new(Config::compose(&recipe).unwrap()).unwrap()
}

#[test]
fn the_streamed_plan_lists_the_jobs_the_old_enumeration_did_on_every_shipped_spec() {
    // Up to this many jobs of each spec are compared one by one (all of the small ones).
    const COMPARED: usize = 20_000;
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut specs: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    specs.retain(|p| p.extension().is_some_and(|x| x == "toml"));
    specs.sort();
    assert!(specs.len() >= 9, "{specs:?}");
    for p in specs {
        let loaded = LoadedSpec::load(&p, &[]).unwrap();
        let model = shipped_model(&loaded);
        let plan = Plan::new(&loaded.spec, &model).unwrap();
        let old = listed_the_old_way(&loaded.spec, &model, COMPARED);
        let new: Vec<Listed> = plan.jobs().take(COMPARED).map(|j| listed(&j)).collect();
        assert!(old == new, "{}: the streamed plan differs", p.display());
        let cells: usize = factors(&loaded.spec).unwrap().iter().map(|f| f.len()).product();
        let rows = design_of(&loaded.spec).unwrap().map_or(1, |d| d.rows());
        assert_eq!(plan.len(), cells * rows * loaded.spec.replicates as usize, "{}", p.display());
        // A job made on its own is the job of the list, to the last one.
        for i in [0, plan.len() / 3, plan.len() - 1] {
            assert_eq!(plan.job(i).index, i);
            if i < COMPARED {
                assert!(listed(&plan.job(i)) == old[i], "{} job {i}", p.display());
            }
        }
    }
}

fn run_sweep(spec: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["run", s(spec), "--out", s(out)];
    args.extend(extra);
    gaitsweep(&args)
}

fn outputs(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    (bytes(&dir.join("summary.parquet")), bytes(&dir.join("traces/traces.parquet")))
}

#[test]
fn threads_shards_and_resume_give_identical_bytes() {
    let d = scratch("determinism");
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let one = d.join("one");
    ok(&run_sweep(&spec, &one, &["--threads", "1"]));
    let reference = outputs(&one);

    for threads in ["2", "3", "7"] {
        let other = d.join(format!("t{threads}"));
        ok(&run_sweep(&spec, &other, &["--threads", threads]));
        assert!(outputs(&other) == reference, "1 vs {threads} threads differ");
    }

    let sharded = d.join("sharded");
    for i in 1..=3 {
        let o = run_sweep(&spec, &sharded, &["--shard", &format!("{i}/3"), "--threads", "1"]);
        ok(&o);
        assert!(stdout(&o).contains("when every shard is, run: gaitsweep merge"));
    }
    assert!(!sharded.join("summary.parquet").exists());
    ok(&gaitsweep(&["merge", s(&sharded)]));
    assert!(outputs(&sharded) == reference, "3 shards merged differ");

    let resumed = d.join("resumed");
    let o = run_sweep(&spec, &resumed, &["--max-jobs", "5", "--threads", "2"]);
    ok(&o);
    assert!(stdout(&o).contains("stopped after"), "{}", stdout(&o));
    assert!(!resumed.join("summary.parquet").exists());
    let o = run_sweep(&spec, &resumed, &["--threads", "1"]);
    ok(&o);
    assert!(stderr(&o).contains("resuming:"), "{}", stderr(&o));
    assert!(outputs(&resumed) == reference, "interrupted + resumed differ");

    // Running a finished sweep again does nothing and changes nothing.
    let o = run_sweep(&spec, &one, &[]);
    ok(&o);
    assert!(stdout(&o).contains("ran 0"));
    assert!(outputs(&one) == reference);

    // --fresh starts over and gets the same bytes again.
    ok(&run_sweep(&spec, &one, &["--fresh"]));
    assert!(outputs(&one) == reference);
}

/// Waits until the folder's journals hold at least `n` finished jobs.
fn wait_for_jobs(dir: &Path, n: usize, child: &mut std::process::Child) {
    let start = Instant::now();
    loop {
        let lines: usize = std::fs::read_dir(dir.join("parts"))
            .map(|rd| {
                rd.filter_map(Result::ok)
                    .filter(|e| e.file_name().to_string_lossy().ends_with(".jsonl"))
                    .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default().lines().count())
                    .sum()
            })
            .unwrap_or(0);
        if lines >= n {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be interrupted:\n{}", listing(dir));
        assert!(start.elapsed() < Duration::from_secs(120), "no progress:\n{}", listing(dir));
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(pid: u32, sig: &str) {
    let st = Command::new("kill").args([sig, &pid.to_string()]).status().unwrap();
    assert!(st.success());
}

#[test]
fn ctrl_c_and_kill_9_lose_nothing_that_finished() {
    let d = scratch("signals");
    // 96 jobs of 600 strides: long enough to interrupt in the middle.
    let text = SMALL_SPEC
        .replace("replicates = 3", "replicates = 12")
        .replace("\"protocol.strides\" = 200", "\"protocol.strides\" = 600");
    let spec = write(&d, "sig.toml", &text);
    let reference = d.join("reference");
    ok(&run_sweep(&spec, &reference, &["--threads", "2"]));
    let want = outputs(&reference);

    // Ctrl-C and SIGTERM stop cleanly (the jobs in flight finish and are recorded); kill -9 at once.
    for (sig, expect_code) in [("-INT", Some(130)), ("-TERM", Some(130)), ("-KILL", None)] {
        let out = d.join(format!("run{sig}"));
        // Killed and reaped if the test fails before the signal is sent.
        let mut child = KillOnDrop::spawn(
            Command::new(bin())
                .args(["run", s(&spec), "--out", s(&out), "--threads", "1"])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped()),
        );
        wait_for_jobs(&out, 10, child.child());
        signal(child.child().id(), sig);
        let o = child.wait_with_output();
        assert_eq!(o.status.code(), expect_code, "{sig}: {}", stderr(&o));
        if sig != "-KILL" {
            assert!(stderr(&o).contains("run the same command again to resume"), "{}", stderr(&o));
        }
        assert!(!out.join("summary.parquet").exists(), "{sig}:\n{}", listing(&out));
        // The jobs that finished before the signal: kept, and not run again.
        let before = finished_jobs(&out);
        assert!(before.len() >= 10 && before.len() < 96, "{sig}: {} jobs finished", before.len());
        let o = run_sweep(&spec, &out, &["--threads", "2"]);
        ok(&o);
        assert!(stderr(&o).contains(&format!("resuming: {} of 96 jobs already done", before.len())), "{}", stderr(&o));
        assert!(stdout(&o).contains(&format!("ran {} (", 96 - before.len())), "{}", stdout(&o));
        let timings = merged_timings(&out);
        for (id, wall) in &before {
            assert_eq!(timings.get(id), Some(wall), "{sig}: job {id} was run again");
        }
        assert!(outputs(&out) == want, "{sig}: resumed output differs:\n{}", listing(&out));
    }
}

#[test]
fn a_job_that_falls_is_a_row_not_a_crash() {
    let d = scratch("fall");
    let spec = write(
        &d,
        "fall.toml",
        r#"
name = "fall"
[set]
"protocol.strides" = 50
[grid]
"learner.initial_set_points.0" = [0.328221262798818, -0.1]
"#,
    );
    let out = d.join("out");
    let o = run_sweep(&spec, &out, &[]);
    ok(&o);
    assert!(stdout(&o).contains("1 ok, 1 fell, 0 error"), "{}", stdout(&o));
    let rows = read_summary(&out);
    let fell = rows.iter().find(|r| r["status"] == "fell").unwrap();
    assert_eq!(fell["status_stride"], 1);
    assert!(fell["status_reason"].as_str().unwrap().contains("body at or below the foot"));
    assert_eq!(fell["strides"], 0);
    assert_eq!(fell["fell"], true);

    // A combination that is valid axis by axis but not together (a ramp
    // longer than the phase it starts) is an error row, not a crash.
    let spec = write(
        &d,
        "error.toml",
        r#"
name = "error"
[set]
"protocol.strides" = 30
[grid]
"protocol.transition" = [5.0, 20.0]
"protocol.phases.1.duration" = [15.0, 60.0]
"#,
    );
    let out = d.join("error-out");
    let o = run_sweep(&spec, &out, &[]);
    ok(&o);
    assert!(stdout(&o).contains("3 ok, 0 fell, 1 error"), "{}", stdout(&o));
    let rows = read_summary(&out);
    let bad = rows.iter().find(|r| r["status"] == "error").unwrap();
    assert!(bad["status_reason"].as_str().unwrap().contains("longer than the transition"), "{bad:?}");
    assert!(bad["strides"].is_null() && bad["split.sla_late"].is_null());

    // So is a combination that asks for more strides than a job may walk
    // (each duration alone is within the bound, both together are not):
    // the rest of the sweep runs.
    let spec = write(
        &d,
        "long.toml",
        r#"
name = "long"
[[zip]]
"protocol.phases.2.duration" = [20.0, 6e6]
"protocol.phases.3.duration" = [20.0, 6e6]
"#,
    );
    let out = d.join("long-out");
    let o = run_sweep(&spec, &out, &[]);
    ok(&o);
    assert!(stdout(&o).contains("1 ok, 0 fell, 1 error"), "{}", stdout(&o));
    let rows = read_summary(&out);
    let bad = rows.iter().find(|r| r["status"] == "error").unwrap();
    assert!(bad["status_reason"].as_str().unwrap().contains("more than 10000000 per job"), "{bad:?}");
}

/// The summary as JSON rows, read back through the parquet crate.
fn read_summary(dir: &Path) -> Vec<serde_json::Map<String, serde_json::Value>> {
    use arrow_array::Array;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let f = std::fs::File::open(dir.join("summary.parquet")).unwrap();
    let mut rows = Vec::new();
    for batch in ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap() {
        let batch = batch.unwrap();
        for i in 0..batch.num_rows() {
            let mut m = serde_json::Map::new();
            for (field, col) in batch.schema().fields().iter().zip(batch.columns()) {
                let v = if col.is_null(i) {
                    serde_json::Value::Null
                } else if let Some(a) = col.as_any().downcast_ref::<arrow_array::StringArray>() {
                    a.value(i).into()
                } else if let Some(a) = col.as_any().downcast_ref::<arrow_array::Int64Array>() {
                    a.value(i).into()
                } else if let Some(a) = col.as_any().downcast_ref::<arrow_array::Float64Array>() {
                    a.value(i).into()
                } else if let Some(a) = col.as_any().downcast_ref::<arrow_array::BooleanArray>() {
                    a.value(i).into()
                } else {
                    panic!("unexpected type of {}", field.name())
                };
                m.insert(field.name().clone(), v);
            }
            rows.push(m);
        }
    }
    rows
}

#[test]
fn a_locked_folder_is_refused() {
    let d = scratch("lock");
    let spec = write(&d, "small.toml", &SMALL_SPEC.replace("replicates = 3", "replicates = 1"));
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let lock = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(out.join(".lock")).unwrap();
    lock.lock().unwrap();
    let o = run_sweep(&spec, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("another gaitsweep run is writing into this folder"), "{}", stderr(&o));
    // A shard run is refused too while an unsharded one holds the folder.
    let o = run_sweep(&spec, &out, &["--shard", "1/2"]);
    assert_eq!(o.status.code(), Some(2));
    drop(lock);
    ok(&run_sweep(&spec, &out, &[]));
}

#[test]
fn bad_input_is_one_clear_line_exit_2_and_nothing_written() {
    let d = scratch("bad");
    let out = d.join("out");
    let base = "name = \"b\"\n[set]\n\"protocol.strides\" = 20\n";
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        ("name = \"b\"\n[grid\n".into(), vec![], "line 2"),
        (format!("replicats = 2\n{base}"), vec![], "unknown top-level key `replicats` (did you mean `replicates`?)"),
        (format!("{base}[grid]\n\"learner.learning_rat\" = [1e-4]\n"), vec![], "did you mean `learner.learning_rate`"),
        (format!("{base}[grid]\n\"learner.learning_rate\" = []\n"), vec![], "is empty"),
        (format!("{base}[grid]\n\"learner.learning_rate\" = [\"fast\"]\n"), vec![], "is not a number"),
        (
            format!("{base}[grid]\n\"learner.learning_rate\" = {{ linspace = [0, 1, 0] }}\n"),
            vec![],
            "must be at least 1",
        ),
        (
            format!("{base}[grid]\n\"learner.learning_rate\" = {{ logspace = [0, 1e-3, 3] }}\n"),
            vec![],
            "bounds must be > 0",
        ),
        (
            format!("{base}[grid]\n\"noise.energy_additive\" = [0.1, -0.1]\n"),
            vec![],
            "`noise.energy_additive` = -0.1: must be a finite number >= 0",
        ),
        (format!("{base}[grid]\n\"learner.memory_length\" = [10]\n"), vec![], "must be at least 13"),
        (
            format!("{base}[[zip]]\n\"noise.state\" = [0, 1e-4]\n\"noise.velocity\" = [0, 1e-4, 2e-4]\n"),
            vec![],
            "zipped axes need equal lengths",
        ),
        (format!("{base}[set]\n\"learner.foo\" = 1\n"), vec![], "duplicate key"),
        ("name = \"b\"\n[set]\n\"learner.fo\" = 1\n".to_string(), vec![], "unknown setting `learner.fo`"),
        (base.into(), vec!["--shard", "3/2"], "expected I/N with 1 <= I <= N"),
        (base.into(), vec!["--shard", "0/0"], "expected I/N with 1 <= I <= N"),
        (
            format!(
                "{base}[grid]\n\"learner.learning_rate\" = {{ linspace = [1e-5, 1e-4, 1001] }}\n\"learner.exploration_std\" = {{ linspace = [1e-4, 3e-4, 1000] }}\n"
            ),
            vec![],
            "more than 1000000; pass --yes",
        ),
        (base.into(), vec!["--set", "replicates=0"], "must be at least 1"),
        (base.into(), vec!["--set", "grid.learner.learning_rate=[]"], "is empty"),
    ];
    for (text, extra, want) in cases {
        let spec = write(&d, "bad.toml", &text);
        for cmd in ["run", "plan"] {
            if cmd == "plan" && extra.contains(&"--shard") {
                continue;
            }
            let mut args = vec![cmd, s(&spec)];
            if cmd == "run" {
                args.extend(["--out", s(&out)]);
            }
            args.extend(extra.iter());
            let o = gaitsweep(&args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{cmd} {text:?} {extra:?}: {e}");
            assert!(e.contains(want), "{cmd} {text:?}: wanted {want:?} in {e:?}");
            assert_eq!(e.trim_end().lines().count(), 1, "one line: {e:?}");
            assert!(e.contains("bad.toml") || e.contains("--set") || e.contains("shard"), "names the file: {e}");
            assert!(!out.exists(), "{cmd} {text:?} wrote {}", out.display());
        }
    }

    // A folder holding a different sweep's results: refused, nothing changed.
    let spec = write(&d, "a.toml", base);
    ok(&run_sweep(&spec, &out, &[]));
    let before = bytes(&out.join("summary.parquet"));
    let other = write(&d, "b.toml", &base.replace("= 20", "= 30"));
    let o = run_sweep(&other, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("holds results of a different sweep"), "{}", stderr(&o));
    assert_eq!(before, bytes(&out.join("summary.parquet")));
    // A folder that is not a sweep folder at all.
    let foreign = d.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let o = run_sweep(&spec, &foreign, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("holds no gaitsweep manifest"));
}

#[test]
fn plan_prints_axes_jobs_time_and_size_as_text_and_json() {
    let d = scratch("plan");
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let o = gaitsweep(&["plan", s(&spec)]);
    ok(&o);
    let out = stdout(&o);
    assert!(out.contains("learner.learning_rate (2 values)") && out.contains("24 jobs (4 with traces)"), "{out}");
    assert!(out.contains("estimated run time") && out.contains("estimated output"));
    let o = gaitsweep(&[
        "plan",
        s(&spec),
        "--json",
        "--set",
        "replicates=5",
        "--set",
        "grid.learner.learning_rate=[1e-5,2e-5,3e-5]",
    ]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["jobs"], 3 * 2 * 2 * 5);
    assert!(v["estimated_seconds"].as_f64().unwrap() > 0.0);
    assert!(v["estimated_bytes"].as_f64().unwrap() > 0.0);
    // plan writes nothing.
    assert!(!d.join("results").exists());
}

#[test]
fn overrides_are_recorded_with_the_results() {
    let d = scratch("overrides");
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let out = d.join("out");
    ok(&run_sweep(&spec, &out, &["--set", "replicates=1", "--set", "grid.learner.learning_rate=[1e-4]"]));
    let rows = read_summary(&out);
    assert_eq!(rows.len(), 4);
    let f = std::fs::File::open(out.join("summary.parquet")).unwrap();
    let r = parquet::file::reader::SerializedFileReader::new(f).unwrap();
    use parquet::file::reader::FileReader;
    let kv = r.metadata().file_metadata().key_value_metadata().unwrap().clone();
    let get = |k: &str| kv.iter().find(|e| e.key == k).and_then(|e| e.value.clone()).unwrap();
    assert_eq!(get("gaitsweep.overrides"), r#"["replicates=1","grid.learner.learning_rate=[1e-4]"]"#);
    assert!(get("gaitsweep.sweep_spec").contains("name = \"small\""));
    let base: Config = toml::from_str(&get("gaitsweep.base_config")).unwrap();
    assert_eq!(base.protocol.strides, Some(200));
    assert_eq!(get("gaitsweep.version"), env!("CARGO_PKG_VERSION"));
    assert!(!get("gaitsweep.git_revision").is_empty());
}

#[test]
fn every_shipped_sweep_spec_plans() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let o = gaitsweep(&["plan", s(&p), "--json"]);
            ok(&o);
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert!(v["jobs"].as_u64().unwrap() > 0, "{}", p.display());
            n += 1;
        }
    }
    assert!(n >= 9, "{n} specs");
}

#[test]
fn progress_is_a_bar_on_a_terminal_and_log_lines_otherwise() {
    let d = scratch("progress");
    let spec = write(&d, "small.toml", SMALL_SPEC);
    // Not a terminal: plain lines with done/total, jobs per second, ETA and failures.
    let o = run_sweep(&spec, &d.join("plain"), &[]);
    ok(&o);
    let e = stderr(&o);
    assert!(
        e.lines().any(|l| l.starts_with("24/24 jobs")
            && l.contains("jobs/s")
            && l.contains("ETA")
            && l.contains("fell or failed")),
        "{e}"
    );
    // A terminal (util-linux `script` gives the run a pseudo-terminal): the indicatif bar.
    let cmd = format!("{} run {} --out {}", bin(), s(&spec), s(&d.join("tty")));
    let o = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .output()
        .expect("util-linux `script` (Debian's bsdutils, always installed) runs");
    ok(&o);
    let screen = String::from_utf8_lossy(&o.stdout);
    assert!(
        screen.contains("/24 jobs")
            && screen.contains("/s")
            && screen.contains("ETA")
            && screen.contains("fell or failed"),
        "{screen}"
    );
    assert!(screen.contains('\r') || screen.contains("\u{1b}["), "redrawn in place");
}
