//! The same jobs run directly and through the sweep engine, for the
//! engine's overhead. `cargo bench --bench engine_phases` runs them
//! interleaved (`ab`, medians are steadier on a noisy machine); `scale`
//! times whole classic-split jobs on one and two threads; under callgrind
//! the `direct` and `engine` modes count the instructions of each alone.
//! Under `cargo test` (no `--bench`) one engine run checks that it works.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use gaitsweep::biped::BipedModel;
use gaitsweep::config::Config;
use gaitsweep::job::Job;
use gaitsweep::sweep::run::{RunOptions, Silent, run};
use gaitsweep::sweep::spec::{LoadedSpec, parse};
use gaitsweep::sweep::{Model, Plan, Shard};

const SPEC: &str = "name = \"bench\"\nreplicates = 4\nseed = 3\n[grid]\n\"learner.learning_rate\" = [5e-5, 1e-4]\n\"learner.exploration_std\" = [1e-4, 2e-4, 4e-4, 8e-4]\n";

fn direct(plan: &Plan, model: &BipedModel) {
    for j in plan.jobs() {
        std::hint::black_box(model.run(&j, None));
    }
}

fn engine(loaded: &LoadedSpec, model: &BipedModel, dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    let opts =
        RunOptions { out: dir.to_path_buf(), threads: 1, shard: Shard::ALL, fresh: false, yes: false, max_jobs: None };
    run(loaded, model, &opts, &mut Silent, &AtomicBool::new(false)).unwrap();
}

fn seconds(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let benching = std::env::args().any(|a| a == "--bench");
    let mode = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with("--"))
        .unwrap_or_else(|| if benching { "ab".into() } else { "engine".into() });
    let mut base = Config::default();
    base.set("protocol.strides", toml::Value::Integer(500)).unwrap();
    let model = BipedModel::new(base).unwrap();
    let spec = parse(SPEC, "b").unwrap();
    let loaded = LoadedSpec { spec: spec.clone(), path: "b".into(), text: SPEC.into(), overrides: vec![] };
    let plan = Plan::new(&spec, &model).unwrap();
    // The engine's output folder, inside a TempDir removed at the end of main.
    let scratch = tempfile::Builder::new().prefix("gaitsweep-phases-").tempdir().unwrap();
    let dir = scratch.path().join("out");
    match mode.as_str() {
        "direct" => direct(&plan, &model),
        "ab" => {
            let (mut d, mut e) = (Vec::new(), Vec::new());
            for _ in 0..15 {
                d.push(seconds(|| direct(&plan, &model)));
                e.push(seconds(|| engine(&loaded, &model, &dir)));
            }
            let (md, me) = (median(d), median(e));
            println!("median direct {:.1} ms, engine {:.1} ms, engine/direct {:.3}", md * 1e3, me * 1e3, me / md);
        }
        "scale" => {
            let job = Job::new(Config::default()).unwrap();
            let one = seconds(|| {
                (0..8).for_each(|s| {
                    std::hint::black_box(job.run(s, &mut []));
                })
            });
            let two = seconds(|| {
                std::thread::scope(|sc| {
                    for k in 0..2u64 {
                        let job = &job;
                        sc.spawn(move || {
                            (0..8).for_each(|s| {
                                std::hint::black_box(job.run(s + 8 * k, &mut []));
                            })
                        });
                    }
                })
            });
            println!(
                "8 jobs on 1 thread {:.1} ms, 16 jobs on 2 threads {:.1} ms, efficiency {:.2}",
                one * 1e3,
                two * 1e3,
                one / two
            );
        }
        _ => engine(&loaded, &model, &dir),
    }
}
