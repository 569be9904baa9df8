//! Sweep throughput: jobs per second through the engine with 1 and 2
//! threads on a short protocol, and the same jobs run directly (no engine),
//! for parallel efficiency and engine overhead. Figures go in docs/guide/src/speed.md.

use std::hint::black_box;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group, criterion_main};
use gaitsweep::biped::BipedModel;
use gaitsweep::config::Config;
use gaitsweep::sweep::run::{RunOptions, Silent, run};
use gaitsweep::sweep::spec::{LoadedSpec, parse};
use gaitsweep::sweep::{Model, Plan, Shard};

const SPEC: &str = r#"
name = "bench"
replicates = 8
seed = 3
[grid]
"learner.learning_rate" = [5e-5, 1e-4]
"learner.exploration_std" = [1e-4, 2e-4, 4e-4, 8e-4]
"#;

/// Strides per job: a short protocol, a quarter of classic-split.
const STRIDES: i64 = 1000;

fn sweep_throughput(c: &mut Criterion) {
    let mut base = Config::default();
    base.set("protocol.strides", toml::Value::Integer(STRIDES)).unwrap();
    let model = BipedModel::new(base).unwrap();
    let spec = parse(SPEC, "bench.toml").unwrap();
    let loaded = LoadedSpec { spec: spec.clone(), path: "bench.toml".into(), text: SPEC.into(), overrides: vec![] };
    let plan = Plan::new(&spec, &model).unwrap();
    // The jobs made once, so that the direct runs time the jobs only.
    let all: Vec<_> = plan.jobs().collect();
    let jobs = all.len();
    // The engine's output folder, inside a TempDir removed when this returns.
    let scratch = tempfile::Builder::new().prefix("gaitsweep-bench-").tempdir().unwrap();
    let dir = scratch.path().join("out");
    let mut g = c.benchmark_group(format!("sweep/{jobs}-jobs-of-{STRIDES}-strides"));
    g.sample_size(20);
    g.bench_function("direct-1-thread", |b| {
        b.iter(|| {
            for j in &all {
                black_box(model.run(j, None));
            }
        })
    });
    // The machine's own scaling: the same jobs on 2 rayon threads, no engine.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    g.bench_function("direct-2-threads", |b| {
        b.iter(|| {
            use rayon::prelude::*;
            pool.install(|| {
                all.par_iter().for_each(|j| {
                    black_box(model.run(j, None));
                })
            })
        })
    });
    for threads in [1, 2] {
        g.bench_function(format!("engine-{threads}-threads"), |b| {
            b.iter(|| {
                let _ = std::fs::remove_dir_all(&dir);
                let opts = RunOptions {
                    out: dir.clone(),
                    threads,
                    shard: Shard::ALL,
                    fresh: false,
                    yes: false,
                    max_jobs: None,
                };
                let r = run(&loaded, &model, &opts, &mut Silent, &AtomicBool::new(false)).unwrap();
                assert_eq!(r.ran, jobs);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, sweep_throughput);
criterion_main!(benches);
