//! Speed of the core model: one stride, the whole `classic-split` job
//! (3950 strides with learning) with each least-squares solver, and one
//! window slide and fit alone with each. Figures go in docs/guide/src/speed.md
//! as medians; compare the solvers within one run.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gaitsweep::config::Config;
use gaitsweep::job::Job;
use gaitsweep::learner::{LeastSquares, Window};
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

/// `classic-split` with the least squares solved by `solver`.
fn classic_split(solver: LeastSquares) -> Job {
    let mut c = Config::default();
    c.learner.direct_least_squares = solver == LeastSquares::Direct;
    let job = Job::new(c).unwrap();
    assert_eq!(job.strides, 3950);
    job
}

fn classic_job(c: &mut Criterion) {
    let mut g = c.benchmark_group("job");
    g.sample_size(30);
    for (name, solver) in [("direct", LeastSquares::Direct), ("updating", LeastSquares::Updating)] {
        let job = classic_split(solver);
        g.bench_function(format!("classic-split/{name}"), |b| b.iter(|| black_box(job.run(black_box(1), &mut []))));
    }
    g.finish();
}

/// One stride of the learner's least squares: push a stride into a full
/// window of 30 and fit, over the strides of a `classic-split` run.
fn least_squares(c: &mut Criterion) {
    let (_, records) = classic_split(LeastSquares::Direct).run_recorded(1);
    let rows: Vec<_> = records
        .iter()
        .map(|r| {
            let s = |x: &[f64; 5]| [x[1], x[2], x[3], x[4]];
            (s(&r.state_before), r.p_tried.0, s(&r.state_after), r.objective_measured)
        })
        .collect();
    let mut g = c.benchmark_group("lsq");
    for (name, solver) in [("direct", LeastSquares::Direct), ("updating", LeastSquares::Updating)] {
        let mut w = Window::with_solver(30, 0, solver);
        let mut next = rows.iter().cycle();
        g.bench_function(name, |b| {
            b.iter(|| {
                let (before, p, after, j_hat) = next.next().unwrap();
                w.push(before, p, after, *j_hat);
                black_box(w.fit())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, one_stride, classic_job, least_squares);
criterion_main!(benches);
