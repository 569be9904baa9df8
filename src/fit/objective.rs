//! The objective of a fit: the weighted sum of squares between the data
//! and the mean of R replicates of the model (docs/model.md §5 walked with
//! the noise of §6, the gait metrics of §8 read from each stride's record).
//!
//! Common random numbers: replicate `r` always runs with the same seed
//! (`sweep::plan::replicate_seed` of the fit's seed and `r`, as a sweep's
//! replicate would), so the objective is a deterministic function of the
//! free parameters, and differences between two parameter sets are not
//! masked by fresh noise. The replicates of one evaluation, and the points
//! of a batch, run in parallel (rayon); the means are summed in replicate
//! order, so the value does not depend on the thread count.

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::data::{At, Data};
use crate::config::Config;
use crate::job::{Job, RecordColumn, StrideRecord, record_columns};
use crate::sweep::plan::replicate_seed;

/// Strides walked beyond the last one the data names: a row named by phase
/// may land a few strides later in a run whose gait is slower.
const STRIDE_MARGIN: usize = 50;

/// A free parameter: a configuration path searched between two bounds,
/// on a log scale when both bounds are positive.
#[derive(Debug, Clone, PartialEq)]
pub struct Free {
    pub path: String,
    pub low: f64,
    pub high: f64,
}

impl Free {
    /// Searched on a log scale (both bounds positive).
    pub fn log(&self) -> bool {
        self.low > 0.0
    }

    /// The value at `u` in [0, 1] of the search scale.
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log() {
            (self.low.ln() + u * (self.high.ln() - self.low.ln())).exp()
        } else {
            self.low + u * (self.high - self.low)
        }
    }
}

/// The model's values at the data's points in one run (NaN where the run
/// has none), and the stride (1-based) where the run fell, if it did.
struct RunValues {
    values: Vec<Vec<f64>>,
    fell_at: Option<usize>,
}

/// Why the objective is infinite at a point: the fit reports it when no
/// point it searched has a finite objective.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Infinite {
    /// The configuration at the point is refused.
    #[error("the configuration there is refused: {0}")]
    Invalid(String),
    /// Replicates fell: how many of how many, and the first one's stride.
    #[error(
        "{fell} of {of} replicates fell (the first at stride {stride}); a parameter set at which a replicate falls costs infinity"
    )]
    Fell { fell: usize, of: usize, stride: usize },
    /// No replicate has a value at a data point (its stride, 1-based).
    #[error("the model has no {measure} at stride {stride}, a stride of the data")]
    NoValue { measure: String, stride: usize },
    /// The weighted sum of squares overflows.
    #[error("the weighted sum of squares overflows (data and model differ by more than 1e154 sds)")]
    Overflow,
}

/// The model side of a fit: the base configuration, the free parameters,
/// the data and the replicates' seeds; it counts the evaluations.
pub struct Objective<'a> {
    pub base: Config,
    pub free: &'a [Free],
    pub data: &'a Data,
    pub seeds: Vec<u64>,
    /// The fit's seed (`reseeded` takes other replicates of it).
    seed: u64,
    /// Strides each run walks.
    pub strides: usize,
    columns: Vec<&'static RecordColumn>,
    evaluations: AtomicUsize,
    cache: Mutex<BTreeMap<Vec<u64>, Result<f64, Infinite>>>,
}

impl<'a> Objective<'a> {
    /// `replicates` runs per evaluation with the seeds of `seed`: its
    /// replicates 0 to R - 1, as a sweep's replicates would be.
    pub fn new(base: Config, free: &'a [Free], data: &'a Data, replicates: u32, seed: u64, strides: usize) -> Self {
        let columns = data
            .measures
            .iter()
            .map(|m| record_columns().iter().find(|c| c.name == m.column).expect("data.rs checked the column"))
            .collect();
        Objective {
            base,
            free,
            data,
            seeds: (0..replicates).map(|r| replicate_seed(seed, r)).collect(),
            seed,
            strides: strides.min(data.last_stride() + 1 + STRIDE_MARGIN),
            columns,
            evaluations: AtomicUsize::new(0),
            cache: Mutex::new(BTreeMap::new()),
        }
    }

    /// The same objective under set `set` of other common random numbers:
    /// replicates `set·R` to `set·R + R - 1` of the fit's seed (set 0 is
    /// this one's), with its own cache and count.
    pub fn reseeded(&self, set: u32) -> Objective<'a> {
        let r = self.seeds.len() as u32;
        Objective {
            base: self.base.clone(),
            free: self.free,
            data: self.data,
            seeds: (set * r..set * r + r).map(|i| replicate_seed(self.seed, i)).collect(),
            seed: self.seed,
            strides: self.strides,
            columns: self.columns.clone(),
            evaluations: AtomicUsize::new(0),
            cache: Mutex::new(BTreeMap::new()),
        }
    }

    /// Objective evaluations computed so far (cached repeats not counted).
    pub fn evaluations(&self) -> usize {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// The configuration at the free values `x`, walking `strides` strides.
    pub fn config_at(&self, x: &[f64], strides: usize) -> Result<Config, crate::config::ConfigError> {
        let mut c = self.base.clone();
        let set: Vec<(String, toml::Value)> =
            self.free.iter().zip(x).map(|(f, &v)| (f.path.clone(), toml::Value::Float(v))).collect();
        c.set_many(&set)?;
        c.protocol.strides = Some(strides);
        Ok(c)
    }

    /// Every stride's record of each replicate at `x` (None if the
    /// configuration there is invalid).
    pub fn runs(&self, x: &[f64], strides: usize) -> Option<Vec<Vec<StrideRecord>>> {
        let job = Job::new(self.config_at(x, strides).ok()?).ok()?;
        Some(self.seeds.par_iter().map(|&s| job.run_recorded(s).1).collect())
    }

    /// One run's values at the data's points.
    fn values(&self, job: &Job, seed: u64) -> RunValues {
        let (result, records) = job.run_recorded(seed);
        let starts: Vec<usize> = phase_starts(job, &records);
        let values = self
            .data
            .measures
            .iter()
            .zip(&self.columns)
            .map(|(m, col)| {
                m.points
                    .iter()
                    .map(|p| {
                        let i = match p.at {
                            At::Stride(i) => Some(i),
                            At::Phase { span, k } => starts.get(span).map(|a| a + k),
                        };
                        i.and_then(|i| records.get(i)).map_or(f64::NAN, |r| col.get(r).as_f64())
                    })
                    .collect()
            })
            .collect();
        RunValues { values, fell_at: result.fall.as_ref().map(|f| f.stride as usize) }
    }

    /// The model's mean at every data point of each measure (NaN where no
    /// replicate has a value); None where the configuration is invalid or
    /// a replicate fell.
    pub fn model_means(&self, x: &[f64]) -> Option<Vec<Vec<f64>>> {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        self.means(x).ok()
    }

    /// As [`Objective::model_means`], with why there are none.
    fn means(&self, x: &[f64]) -> Result<Vec<Vec<f64>>, Infinite> {
        let invalid = |e: &dyn std::fmt::Display| Infinite::Invalid(e.to_string());
        let config = self.config_at(x, self.strides).map_err(|e| invalid(&e))?;
        let job = Job::new(config).map_err(|e| invalid(&e))?;
        let runs: Vec<RunValues> = self.seeds.par_iter().map(|&s| self.values(&job, s)).collect();
        let falls: Vec<usize> = runs.iter().filter_map(|r| r.fell_at).collect();
        if let Some(&stride) = falls.first() {
            return Err(Infinite::Fell { fell: falls.len(), of: runs.len(), stride });
        }
        Ok(mean_over(&runs))
    }

    /// The weighted sum of squares at `x`: infinite where the model
    /// falls, is invalid, or has no value at a data point.
    pub fn sse(&self, x: &[f64]) -> f64 {
        self.evaluate(x).unwrap_or(f64::INFINITY)
    }

    /// The weighted sum of squares at `x`, or why it is infinite; computed
    /// once per point (a cache keyed by the bits of `x`). A point counts
    /// as one evaluation when its value enters the cache: two walks of the
    /// range search that reach the same point at once may both compute it,
    /// but the count does not depend on how the threads met.
    pub fn evaluate(&self, x: &[f64]) -> Result<f64, Infinite> {
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        if let Some(v) = self.cache.lock().expect("cache lock").get(&key) {
            return v.clone();
        }
        let v = self.means(x).and_then(|m| self.weighted_sse(&m));
        if self.cache.lock().expect("cache lock").insert(key, v.clone()).is_none() {
            self.evaluations.fetch_add(1, Ordering::Relaxed);
        }
        v
    }

    /// The weighted sum of squares of the model means `m` (infinite where
    /// a mean is missing).
    pub fn sse_of(&self, m: &[Vec<f64>]) -> f64 {
        self.weighted_sse(m).unwrap_or(f64::INFINITY)
    }

    fn weighted_sse(&self, m: &[Vec<f64>]) -> Result<f64, Infinite> {
        let mut s = 0.0;
        for (measure, model) in self.data.measures.iter().zip(m) {
            for (p, &y) in measure.points.iter().zip(model) {
                if !y.is_finite() {
                    return Err(Infinite::NoValue { measure: measure.column.clone(), stride: p.stride + 1 });
                }
                let r = (p.value - y) / p.sd;
                s += r * r;
            }
        }
        if s.is_finite() { Ok(s) } else { Err(Infinite::Overflow) }
    }

    /// The objective at each of `xs`, all their replicates in parallel.
    pub fn sse_many(&self, xs: &[Vec<f64>]) -> Vec<f64> {
        xs.par_iter().map(|x| self.sse(x)).collect()
    }
}

/// The first stride index of each of `job`'s phases in one run: the first
/// stride whose start time lies in the phase (docs/model.md §8.2).
fn phase_starts(job: &Job, records: &[StrideRecord]) -> Vec<usize> {
    job.phases
        .iter()
        .map(|s| records.iter().position(|r| r.t_start >= s.start && r.t_start < s.end).unwrap_or(usize::MAX / 2))
        .collect()
}

/// The mean over the runs of each measure at each point, over the runs
/// with a finite value there (summed in run order).
fn mean_over(runs: &[RunValues]) -> Vec<Vec<f64>> {
    let first = &runs[0].values;
    first
        .iter()
        .enumerate()
        .map(|(m, points)| {
            (0..points.len()).map(|p| crate::metrics::nan_mean(runs.iter().map(|r| r.values[m][p]))).collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::data::{Measure, Point, load};
    use super::super::search::UnitCost;
    use super::*;

    /// The reference configuration walking `strides` strides of classic-split.
    fn config(strides: usize, set: &[(&str, f64)]) -> Config {
        let mut c = Config::default();
        c.protocol.strides = Some(strides);
        for (p, v) in set {
            c.set(p, toml::Value::Float(*v)).unwrap();
        }
        c
    }

    /// Step length asymmetry measured at the 0-based `strides`, value 0 and sd 1.
    fn data(strides: &[usize]) -> Data {
        let points = strides.iter().map(|&i| Point { at: At::Stride(i), stride: i, value: 0.0, sd: 1.0 }).collect();
        let m = Measure { column: "step_length_asymmetry".into(), weighted: false, points };
        Data { file: "d.csv".into(), measures: vec![m] }
    }

    fn rate() -> Vec<Free> {
        vec![Free { path: "learner.learning_rate".into(), low: 1e-5, high: 1e-3 }]
    }

    #[test]
    fn runs_walk_to_the_last_stride_the_data_need_plus_fifty() {
        let (free, d) = (rate(), data(&[3, 9, 5]));
        let o = Objective::new(config(3950, &[]), &free, &d, 2, 1, 3950);
        assert_eq!(o.strides, 9 + 1 + STRIDE_MARGIN);
        let runs = o.runs(&[1e-4], o.strides).unwrap();
        assert!(runs.iter().all(|r| r.len() == 60), "{:?}", runs.iter().map(Vec::len).collect::<Vec<_>>());
        // Never beyond the protocol's own strides.
        assert_eq!(Objective::new(config(30, &[]), &free, &d, 2, 1, 30).strides, 30);
    }

    #[test]
    fn a_falling_replicate_makes_the_objective_infinite_and_says_so() {
        let (free, d) = (rate(), data(&[0, 1, 2]));
        // Unresolved motor noise of 0.1 topples the walker within its first stride.
        let falls = Objective::new(config(20, &[("noise.motor_unresolved", 0.1)]), &free, &d, 3, 1, 20);
        assert_eq!(falls.sse(&[1e-4]), f64::INFINITY);
        match falls.evaluate(&[1e-4]) {
            Err(Infinite::Fell { fell, of: 3, stride }) => assert!(fell >= 1 && stride >= 1, "{fell} {stride}"),
            other => panic!("{other:?}"),
        }
        assert!(falls.model_means(&[1e-4]).is_none());
        let walks = Objective::new(config(20, &[]), &free, &d, 3, 1, 20);
        assert!(walks.sse(&[1e-4]).is_finite());
        // An invalid configuration is infinite too, and names the setting.
        let negative = [Free { path: "noise.state".into(), low: -1.0, high: 1.0 }];
        let invalid = Objective::new(config(20, &[]), &negative, &d, 1, 1, 20);
        match invalid.evaluate(&[-0.5]) {
            Err(Infinite::Invalid(m)) => assert!(m.contains("noise.state"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_missing_model_value_is_infinite_and_names_the_point() {
        let (free, d) = (rate(), data(&[0, 4]));
        let o = Objective::new(config(20, &[]), &free, &d, 1, 1, 20);
        assert_eq!(o.sse_of(&[vec![0.5, f64::NAN]]), f64::INFINITY);
        assert_eq!(
            o.weighted_sse(&[vec![0.5, f64::NAN]]),
            Err(Infinite::NoValue { measure: "step_length_asymmetry".into(), stride: 5 })
        );
        assert_eq!(o.sse_of(&[vec![0.5, -2.0]]), 0.25 + 4.0);
    }

    #[test]
    fn leaving_the_bounds_costs_the_objective_at_the_bound_plus_a_growing_penalty() {
        let (free, d) = (rate(), data(&[0, 1, 2]));
        let o = Objective::new(config(20, &[]), &free, &d, 2, 1, 20);
        let cost = UnitCost { objective: &o, fixed: None };
        let at_bound = o.sse(&[1e-3]);
        assert!(at_bound.is_finite() && at_bound > 0.0);
        assert_eq!(cost.at(&[1.0]), at_bound);
        for outside in [1.1, 1.5] {
            let d2: f64 = (outside - 1.0) * (outside - 1.0);
            assert_eq!(cost.at(&[outside]), at_bound + 1e3 * d2 * (1.0 + at_bound), "{outside}");
        }
        assert!(cost.at(&[1.5]) > cost.at(&[1.1]));
        let below = o.sse(&[1e-5]);
        assert_eq!(cost.at(&[-0.2]), below + 1e3 * 0.2f64.powi(2) * (1.0 + below));
        assert_eq!(cost.at(&[0.5]), o.sse(&[free[0].value(0.5)]));
    }

    #[test]
    fn a_point_reached_by_two_threads_at_once_counts_once() {
        let (free, d) = (rate(), data(&[100, 200]));
        let o = Objective::new(config(3950, &[]), &free, &d, 2, 1, 3950);
        let both = std::sync::Barrier::new(2);
        let values: Vec<f64> = std::thread::scope(|s| {
            let reach = || {
                both.wait();
                o.sse(&[1e-4])
            };
            let (a, b) = (s.spawn(reach), s.spawn(reach));
            vec![a.join().unwrap(), b.join().unwrap()]
        });
        assert_eq!(values[0].to_bits(), values[1].to_bits());
        assert_eq!(o.evaluations(), 1, "a count that depends on the threads' timing");
        o.sse(&[1e-4]);
        assert_eq!(o.evaluations(), 1, "a cached point is no new evaluation");
        o.sse(&[2e-4]);
        assert_eq!(o.evaluations(), 2);
    }

    #[test]
    fn missing_cells_are_skipped_and_only_the_values_given_are_fitted() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("d.csv");
        let text = "stride,step_length_asymmetry,step_length_asymmetry_sd\n1,0.1,0.5\n2,NA,0.5\n3,0.2,\n4,,1\n\
                    5,-0.1,2\n6,nan,NA\n";
        std::fs::write(&file, text).unwrap();
        let job = Job::new(config(20, &[])).unwrap();
        let d = load(&file, &job).unwrap();
        let kept: Vec<(usize, f64, f64)> = d.measures[0].points.iter().map(|p| (p.stride, p.value, p.sd)).collect();
        assert_eq!(kept, [(0, 0.1, 0.5), (4, -0.1, 2.0)]);
        let free = rate();
        let o = Objective::new(config(3950, &[]), &free, &d, 2, 1, 3950);
        assert_eq!(o.strides, 4 + 1 + STRIDE_MARGIN, "the last kept value's stride, not the last row's");
        let m = o.model_means(&[1e-4]).unwrap();
        assert_eq!(m[0].len(), 2);
        let by_hand = ((0.1 - m[0][0]) / 0.5).powi(2) + ((-0.1 - m[0][1]) / 2.0).powi(2);
        assert_eq!(o.sse(&[1e-4]), by_hand);
    }
}
