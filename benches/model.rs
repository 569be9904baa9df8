//! Speed of the core model: one stride, and the whole `classic-split` job
//! (3950 strides with learning). Figures go in the README as medians.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gaitsweep::config::Config;
use gaitsweep::job::Job;
use gaitsweep::model::{INITIAL_SET_POINTS, MidstanceState, Schedule, StrideSetPoints, Walker, WalkerParams};

fn one_stride(c: &mut Criterion) {
    let params = WalkerParams::default();
    let sp = StrideSetPoints::from(&INITIAL_SET_POINTS);
    let tied = Schedule::constant(-0.35, -0.35);
    let walker = Walker { schedule: &tied, params: &params };
    c.bench_function("stride/tied", |b| {
        b.iter(|| walker.stride(black_box(&MidstanceState::INITIAL), black_box(0.0), &sp, [0.0, 0.0]).unwrap())
    });
    // A stride that crosses a knot of a ramp (belt accelerations switch inside it).
    let ramp = Schedule::new(vec![0.0, 1.0, 33.0], vec![-0.375, -0.375, -0.5], vec![-0.375, -0.375, -0.25]).unwrap();
    let walker = Walker { schedule: &ramp, params: &params };
    c.bench_function("stride/across-knot", |b| {
        b.iter(|| walker.stride(black_box(&MidstanceState::INITIAL), black_box(0.0), &sp, [0.0, 0.0]).unwrap())
    });
    let exo = WalkerParams {
        exo: gaitsweep::model::Exoskeleton { magnitude: 0.2, ..Default::default() },
        ..WalkerParams::default()
    };
    let walker = Walker { schedule: &tied, params: &exo };
    c.bench_function("stride/exoskeleton", |b| {
        b.iter(|| walker.stride(black_box(&MidstanceState::INITIAL), black_box(0.0), &sp, [0.0, 0.0]).unwrap())
    });
}

fn classic_job(c: &mut Criterion) {
    let job = Job::new(Config::default()).unwrap();
    assert_eq!(job.strides, 3950);
    let mut g = c.benchmark_group("job");
    g.sample_size(30);
    g.bench_function("classic-split", |b| b.iter(|| black_box(job.run(black_box(1), &mut []))));
    g.finish();
}

criterion_group!(benches, one_stride, classic_job);
criterion_main!(benches);
