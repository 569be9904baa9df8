//! Instruction counts (under callgrind) of the same jobs run directly and
//! through the sweep engine. `cargo bench --bench engine_phases -- ab` runs
//! them interleaved and prints medians; under callgrind, the `direct` and
//! `engine` modes count the instructions of each alone.
use std::sync::atomic::AtomicBool;

use gaitsweep::config::Config;
use gaitsweep::summary::BipedModel;
use gaitsweep::sweep::run::{RunOptions, Silent, run};
use gaitsweep::sweep::spec::{LoadedSpec, parse};
use gaitsweep::sweep::{Model, Plan, Shard};

const SPEC: &str = "name = \"bench\"\nreplicates = 4\nseed = 3\n[grid]\n\"learner.learning_rate\" = [5e-5, 1e-4]\n\"learner.exploration_std\" = [1e-4, 2e-4, 4e-4, 8e-4]\n";

fn main() {
    // `cargo bench` passes `--bench`; the mode is the first other argument.
    // Under `cargo test` (no `--bench`) one engine run checks that it works.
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
    if mode == "scale" {
        // Whole classic-split jobs on 1 thread, then on 2 std threads at once.
        let job = gaitsweep::job::Job::new(Config::default()).unwrap();
        let t = std::time::Instant::now();
        for s in 0..8 {
            std::hint::black_box(job.run(s));
        }
        let one = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        std::thread::scope(|sc| {
            for k in 0..2 {
                let job = &job;
                sc.spawn(move || {
                    for s in 0..8 {
                        std::hint::black_box(job.run(s + 8 * k));
                    }
                });
            }
        });
        let two = t.elapsed().as_secs_f64();
        println!(
            "8 jobs on 1 thread {:.1} ms, 16 jobs on 2 threads {:.1} ms, efficiency {:.2}",
            one * 1e3,
            two * 1e3,
            2.0 * one / two
        );
        return;
    }
    if mode == "ab" {
        // Alternate direct and engine runs; medians control for drift of a noisy machine.
        let dir = std::env::temp_dir().join(format!("gaitsweep-phases-{}", std::process::id()));
        let (mut d, mut e, mut p1) = (Vec::new(), Vec::new(), Vec::new());
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        for _ in 0..15 {
            let t = std::time::Instant::now();
            pool.install(|| {
                use rayon::prelude::*;
                plan.jobs.par_iter().for_each(|j| {
                    std::hint::black_box(model.run(j, None));
                })
            });
            p1.push(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            plan.jobs.iter().for_each(|j| {
                std::hint::black_box(model.run(j, None));
            });
            d.push(t.elapsed().as_secs_f64());
            let _ = std::fs::remove_dir_all(&dir);
            let t = std::time::Instant::now();
            let opts = RunOptions {
                out: dir.clone(),
                threads: 1,
                shard: Shard::ALL,
                fresh: false,
                yes: false,
                max_jobs: None,
            };
            run(&loaded, &model, &opts, &mut Silent, &AtomicBool::new(false)).unwrap();
            e.push(t.elapsed().as_secs_f64());
        }
        let med = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (md, me, mp) = (med(&mut d), med(&mut e), med(&mut p1));
        println!(
            "median direct {:.1} ms, direct in a 1-thread pool {:.1} ms, engine {:.1} ms, engine/direct {:.3}",
            md * 1e3,
            mp * 1e3,
            me * 1e3,
            me / md
        );
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    match mode.as_str() {
        "direct" => plan.jobs.iter().for_each(|j| {
            std::hint::black_box(model.run(j, None));
        }),
        _ => {
            let dir = std::env::temp_dir().join(format!("gaitsweep-phases-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            let opts = RunOptions {
                out: dir.clone(),
                threads: 1,
                shard: Shard::ALL,
                fresh: false,
                yes: false,
                max_jobs: None,
            };
            run(&loaded, &model, &opts, &mut Silent, &AtomicBool::new(false)).unwrap();
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}
