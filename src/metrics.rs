//! Gait metrics summarised per protocol phase (MODEL.md §8): energy rate,
//! step length and step time asymmetry early and late in each phase.

use serde::Serialize;

use crate::job::StrideRecord;
use crate::protocol::PhaseSpan;

/// Strides averaged for "early in a phase" (the first strides after its ramp).
pub const EARLY_STRIDES: usize = 5;
/// Strides averaged for "late in a phase" (its last strides).
pub const LATE_STRIDES: usize = 50;

/// Means over a window of strides (NaN where nothing to average).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowMeans {
    pub energy_rate: f64,
    pub step_length_asymmetry: f64,
    pub step_time_asymmetry: f64,
}

impl WindowMeans {
    fn of(records: &[StrideRecord]) -> Self {
        WindowMeans {
            energy_rate: nan_mean(records.iter().map(|r| r.energy_rate)),
            step_length_asymmetry: nan_mean(records.iter().map(|r| r.step_length_asymmetry)),
            step_time_asymmetry: nan_mean(records.iter().map(|r| r.step_time_asymmetry)),
        }
    }
}

/// One phase's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseSummary {
    pub label: String,
    /// First and last stride (1-based) that started in the phase; 0 if none.
    pub first_stride: u32,
    pub last_stride: u32,
    pub early: WindowMeans,
    pub late: WindowMeans,
}

/// Mean of the finite values (NaN if there are none).
pub fn nan_mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in xs.filter(|x| x.is_finite()) {
        s += x;
        n += 1;
    }
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// The records of strides that started in `[from, to)`.
fn within(records: &[StrideRecord], from: f64, to: f64) -> &[StrideRecord] {
    let a = records.partition_point(|r| r.t_start < from);
    let b = records.partition_point(|r| r.t_start < to);
    &records[a..b.max(a)]
}

/// Summaries of every phase, from a job's records.
pub fn phase_summaries(records: &[StrideRecord], phases: &[PhaseSpan]) -> Vec<PhaseSummary> {
    phases
        .iter()
        .map(|p| {
            let all = within(records, p.start, p.end);
            let settled = within(all, p.ramp_end, p.end);
            let early = &settled[..settled.len().min(EARLY_STRIDES)];
            let late = &all[all.len().saturating_sub(LATE_STRIDES)..];
            PhaseSummary {
                label: p.label.clone(),
                first_stride: all.first().map_or(0, |r| r.stride),
                last_stride: all.last().map_or(0, |r| r.stride),
                early: WindowMeans::of(early),
                late: WindowMeans::of(late),
            }
        })
        .collect()
}
