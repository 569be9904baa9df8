//! Observers of a job's strides: they watch each stride's record after the
//! executor made it, without the walker or the learner knowing.

use super::record::StrideRecord;
use crate::config::Analysis;
use crate::model::steady::{Settling, steady_gradient};
use crate::model::{Belt, MidstanceState, Schedule, WalkerParams};

/// What an observer may look at besides the record: the walker and its
/// state after the stride.
#[derive(Debug, Clone, Copy)]
pub struct Probe<'a> {
    pub walker: &'a WalkerParams,
    pub schedule: &'a Schedule,
    /// The true midstance state after the stride.
    pub state: &'a MidstanceState,
}

/// Watches a job stride by stride.
pub trait Observer {
    /// Called after each stride walked. An analysis observer may fill in
    /// the record's own measurement columns (the gradient check does);
    /// it runs before the others.
    fn observe(&mut self, record: &mut StrideRecord, probe: &Probe);

    /// Called once after the last stride (walked, or fallen).
    fn finish(&mut self) {}
}

/// Keeps the records of every `k`-th stride, and of the last one.
#[derive(Debug, Clone)]
pub struct Recorder {
    every: usize,
    records: Vec<StrideRecord>,
    /// The latest record not kept, to keep at the end if it is the last.
    pending: Option<StrideRecord>,
    seen: usize,
}

impl Recorder {
    /// Keeps strides 1, k + 1, 2k + 1, ... and the last (`k >= 1`).
    pub fn every(k: usize) -> Self {
        Recorder { every: k.max(1), records: Vec::new(), pending: None, seen: 0 }
    }

    /// The records kept, in stride order.
    pub fn into_records(mut self) -> Vec<StrideRecord> {
        self.finish();
        self.records
    }
}

impl Observer for Recorder {
    fn observe(&mut self, record: &mut StrideRecord, _: &Probe) {
        if self.seen.is_multiple_of(self.every) {
            self.records.push(record.clone());
            self.pending = None;
        } else {
            self.pending = Some(record.clone());
        }
        self.seen += 1;
    }

    fn finish(&mut self) {
        if let Some(r) = self.pending.take() {
            self.records.push(r);
        }
    }
}

/// The gradient check (`analysis.gradient_check_every = K`, docs/model.md
/// §10): every K strides, the true gradient of the steady-state cost at the
/// learner's good set-points, by central differences on a noise-free copy
/// of the walker with the belts held at their current speeds, starting from
/// the current state; its norm and its cosine with the learner's estimate
/// go into the record.
#[derive(Debug, Clone, Copy)]
pub struct GradientCheck {
    every: usize,
    step: f64,
    how: Settling,
}

impl GradientCheck {
    pub fn new(a: &Analysis) -> Self {
        GradientCheck { every: a.gradient_check_every, step: a.gradient_check_step, how: a.settling() }
    }
}

impl Observer for GradientCheck {
    fn observe(&mut self, r: &mut StrideRecord, probe: &Probe) {
        if self.every == 0 || !(r.stride as usize).is_multiple_of(self.every) {
            return;
        }
        let t = r.t_end;
        let speeds = [probe.schedule.speed(Belt::One, t), probe.schedule.speed(Belt::Two, t)];
        if let Ok(truth) = steady_gradient(probe.walker, speeds, &r.p_good, probe.state, t, self.step, self.how) {
            let norm = |v: &[f64; 8]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let (nt, ng) = (norm(&truth), norm(&r.gradient));
            let dot: f64 = truth.iter().zip(&r.gradient).map(|(a, b)| a * b).sum();
            r.true_gradient_norm = nt;
            r.gradient_cosine = if nt > 0.0 && ng > 0.0 { dot / (nt * ng) } else { f64::NAN };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::job::Job;

    #[test]
    fn the_recorder_keeps_every_kth_stride_and_the_last() {
        let mut c = Config::default();
        c.protocol.strides = Some(23);
        let job = Job::new(c).unwrap();
        let mut rec = Recorder::every(5);
        job.run(3, &mut [&mut rec]);
        let strides: Vec<u32> = rec.into_records().iter().map(|r| r.stride).collect();
        assert_eq!(strides, vec![1, 6, 11, 16, 21, 23]);
        let mut exact = Recorder::every(11);
        job.run(3, &mut [&mut exact]);
        let strides: Vec<u32> = exact.into_records().iter().map(|r| r.stride).collect();
        assert_eq!(strides, vec![1, 12, 23]);
    }
}
