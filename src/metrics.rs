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

/// A single-exponential fit `y = a + b exp(-x / tau)` (x in strides).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExponentialFit {
    pub asymptote: f64,
    pub amplitude: f64,
    /// Time constant in strides.
    pub tau: f64,
    /// Coefficient of determination.
    pub r2: f64,
}

/// Fits `y_i = a + b exp(-i / tau)` by least squares: for each `tau` the
/// best `(a, b)` is linear, so the fit is a one-dimensional search over
/// `ln tau` (a grid from 0.5 to 20 n strides, then golden-section
/// refinement). Non-finite points are skipped; `None` with fewer than 10.
pub fn fit_exponential(y: &[f64]) -> Option<ExponentialFit> {
    let pts: Vec<(f64, f64)> =
        y.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(i, v)| (i as f64, *v)).collect();
    let n = pts.len();
    if n < 10 {
        return None;
    }
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sst: f64 = pts.iter().map(|p| (p.1 - mean).powi(2)).sum();
    let solve = |tau: f64| -> (f64, f64, f64) {
        // Normal equations of the 2-column basis [1, e]; well conditioned enough for 2 x 2.
        let (mut se, mut see, mut sy, mut sey) = (0.0, 0.0, 0.0, 0.0);
        for &(x, v) in &pts {
            let e = (-x / tau).exp();
            se += e;
            see += e * e;
            sy += v;
            sey += e * v;
        }
        let nn = n as f64;
        let det = nn * see - se * se;
        if det.abs() < 1e-300 {
            return (mean, 0.0, sst);
        }
        let b = (nn * sey - se * sy) / det;
        let a = (sy - b * se) / nn;
        let sse: f64 = pts.iter().map(|&(x, v)| (v - a - b * (-x / tau).exp()).powi(2)).sum();
        (a, b, sse)
    };
    let (lo, hi) = ((0.5f64).ln(), (20.0 * n as f64).ln());
    let grid = 80;
    let at = |k: usize| lo + (hi - lo) * k as f64 / grid as f64;
    let best = (0..=grid).min_by(|&i, &j| solve(at(i).exp()).2.total_cmp(&solve(at(j).exp()).2)).expect("non-empty");
    let (mut a, mut b) = (at(best.saturating_sub(1)), at((best + 1).min(grid)));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..60 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if solve(c.exp()).2 < solve(d.exp()).2 {
            b = d;
        } else {
            a = c;
        }
    }
    let tau = (0.5 * (a + b)).exp();
    let (asymptote, amplitude, sse) = solve(tau);
    let r2 = if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN };
    Some(ExponentialFit { asymptote, amplitude, tau, r2 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_fit_recovers_a_known_time_constant() {
        let y: Vec<f64> = (0..500)
            .map(|i| 0.03 - 0.2 * (-(i as f64) / 80.0).exp() + 1e-4 * ((i * 7919) % 13) as f64 / 13.0)
            .collect();
        let f = fit_exponential(&y).unwrap();
        assert!((f.tau - 80.0).abs() < 1.0, "{f:?}");
        assert!((f.asymptote - 0.03).abs() < 1e-3 && (f.amplitude + 0.2).abs() < 1e-3);
        assert!(f.r2 > 0.999);
        assert!(fit_exponential(&[1.0; 5]).is_none());
    }

    #[test]
    fn nan_mean_skips_undefined_values() {
        assert_eq!(nan_mean([1.0, f64::NAN, 3.0].into_iter()), 2.0);
        assert!(nan_mean([f64::NAN].into_iter()).is_nan());
    }
}

/// Phase-locking value `|mean exp(2 pi i phi)|` of phases in [0, 1): 1 when
/// they all agree (entrained), near 0 when they drift uniformly. NaN
/// without finite phases.
pub fn phase_locking(phases: impl Iterator<Item = f64>) -> f64 {
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for p in phases.filter(|p| p.is_finite()) {
        let a = std::f64::consts::TAU * p;
        c += a.cos();
        s += a.sin();
        n += 1;
    }
    if n == 0 { f64::NAN } else { (c * c + s * s).sqrt() / n as f64 }
}

/// Per phase: the mean gradient cosine over the checks in it, and the
/// phase-locking of the pulse over its last [`LATE_STRIDES`] strides.
pub fn phase_extras(records: &[StrideRecord], phases: &[PhaseSpan]) -> Vec<(f64, f64)> {
    phases
        .iter()
        .map(|p| {
            let all = within(records, p.start, p.end);
            let late = &all[all.len().saturating_sub(LATE_STRIDES)..];
            (nan_mean(all.iter().map(|r| r.gradient_cosine)), phase_locking(late.iter().map(|r| r.pulse_phase)))
        })
        .collect()
}

#[cfg(test)]
mod locking_tests {
    use super::*;

    #[test]
    fn locking_is_one_when_locked_and_small_when_drifting() {
        assert!((phase_locking([0.3; 20].into_iter()) - 1.0).abs() < 1e-12);
        let drifting = (0..100).map(|i| (i as f64 * 0.137).fract());
        assert!(phase_locking(drifting) < 0.1);
        assert!(phase_locking([f64::NAN].into_iter()).is_nan());
    }
}
