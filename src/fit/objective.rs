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
/// has none), and whether the run walked every stride it needed.
struct RunValues {
    values: Vec<Vec<f64>>,
    walked: bool,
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
    cache: Mutex<BTreeMap<Vec<u64>, f64>>,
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
        RunValues { values, walked: !result.fell() }
    }

    /// The model's mean at every data point of each measure (NaN where no
    /// replicate has a value); None where the configuration is invalid or
    /// a replicate fell.
    pub fn model_means(&self, x: &[f64]) -> Option<Vec<Vec<f64>>> {
        let job = Job::new(self.config_at(x, self.strides).ok()?).ok()?;
        let runs: Vec<RunValues> = self.seeds.par_iter().map(|&s| self.values(&job, s)).collect();
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        if runs.iter().any(|r| !r.walked) {
            return None;
        }
        Some(mean_over(&runs))
    }

    /// The weighted sum of squares at `x`: infinite where the model
    /// falls, is invalid, or has no value at a data point.
    pub fn sse(&self, x: &[f64]) -> f64 {
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        if let Some(&v) = self.cache.lock().expect("cache lock").get(&key) {
            return v;
        }
        let v = self.model_means(x).map_or(f64::INFINITY, |m| self.sse_of(&m));
        self.cache.lock().expect("cache lock").insert(key, v);
        v
    }

    /// The weighted sum of squares of the model means `m`.
    pub fn sse_of(&self, m: &[Vec<f64>]) -> f64 {
        let mut s = 0.0;
        for (measure, model) in self.data.measures.iter().zip(m) {
            for (p, &y) in measure.points.iter().zip(model) {
                let r = (p.value - y) / p.sd;
                s += r * r;
            }
        }
        if s.is_nan() { f64::INFINITY } else { s }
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
