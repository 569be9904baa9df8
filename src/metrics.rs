//! Gait metrics summarised per protocol phase (docs/model.md §8): energy
//! rate, step length and step time asymmetry early and late in each phase,
//! the gradient checks' cosine, the pulse's phase locking, and the split
//! phases' adaptation time course, accumulated stride by stride
//! ([`PhaseMetrics`], an observer of the job) so that no job keeps its
//! whole record for them.

use std::collections::VecDeque;

use serde::Serialize;

use crate::job::{Observer, Probe, StrideRecord};
use crate::math;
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
    fn of<'a>(window: impl Iterator<Item = &'a Gait> + Clone) -> Self {
        WindowMeans {
            energy_rate: nan_mean(window.clone().map(|g| g.energy_rate)),
            step_length_asymmetry: nan_mean(window.clone().map(|g| g.step_length_asymmetry)),
            step_time_asymmetry: nan_mean(window.map(|g| g.step_time_asymmetry)),
        }
    }
}

/// What the phase windows keep of a stride.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Gait {
    energy_rate: f64,
    step_length_asymmetry: f64,
    step_time_asymmetry: f64,
}

impl Gait {
    fn of(r: &StrideRecord) -> Self {
        Gait {
            energy_rate: r.energy_rate,
            step_length_asymmetry: r.step_length_asymmetry,
            step_time_asymmetry: r.step_time_asymmetry,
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

/// Everything summarised of one phase.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseStats {
    pub summary: PhaseSummary,
    /// Mean cosine of the gradient checks in the phase (NaN without checks).
    pub gradient_cosine: f64,
    /// Phase locking of the pulse over the phase's last `window` strides
    /// ([`Locking`]; NaN without the pulse).
    pub pulse_locking: f64,
    /// The fraction of the phase's strides at which the locking over the
    /// `window` strides up to them exceeds the threshold ([`Locking`]):
    /// intermittent locking shows as a fraction between 0 and 1 (NaN
    /// without the pulse or with fewer strides than the window).
    pub pulse_locked_fraction: f64,
    /// Step length asymmetry of every stride after the phase's ramp.
    pub settled_sla: Vec<f64>,
    /// Step time asymmetry of every stride after the phase's ramp.
    pub settled_sta: Vec<f64>,
}

/// One phase's running windows.
#[derive(Debug, Clone, Default)]
struct Accumulator {
    first_stride: u32,
    last_stride: u32,
    /// The first [`EARLY_STRIDES`] strides after the ramp.
    early: Vec<Gait>,
    /// The last [`LATE_STRIDES`] strides.
    late: VecDeque<Gait>,
    cosine_sum: f64,
    cosines: usize,
    settled_sla: Vec<f64>,
    settled_sta: Vec<f64>,
    pulse: SlidingLock,
}

/// The phase locking over a sliding window of strides, and how often it
/// was above the threshold.
#[derive(Debug, Clone, Default)]
struct SlidingLock {
    /// The pulse phases of the last `window` strides.
    phases: VecDeque<f64>,
    /// Strides with a full window and a defined locking, and of those the locked ones.
    tested: usize,
    locked: usize,
}

impl SlidingLock {
    /// Adds a stride's pulse phase (NaN where the pulse does not act).
    fn push(&mut self, phase: f64, lock: Locking) {
        if self.phases.len() == lock.window {
            self.phases.pop_front();
        }
        self.phases.push_back(phase);
        if self.phases.len() == lock.window && phase.is_finite() {
            let plv = self.locking();
            if plv.is_finite() {
                self.tested += 1;
                self.locked += usize::from(plv > lock.threshold);
            }
        }
    }

    /// The locking over the current window.
    fn locking(&self) -> f64 {
        phase_locking(self.phases.iter().copied())
    }

    /// The fraction of tested strides that were locked (NaN if none was tested).
    fn locked_fraction(&self) -> f64 {
        if self.tested == 0 { f64::NAN } else { self.locked as f64 / self.tested as f64 }
    }
}

/// What "locked to the pulse" means (docs/model.md §8.3): the phase-locking
/// value of the pulse phase over the last `window` strides exceeds
/// `threshold` (`analysis.lock_threshold`, `analysis.lock_window`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Locking {
    pub threshold: f64,
    pub window: usize,
}

impl Locking {
    /// The definition of the job's configuration.
    pub fn of(a: &crate::config::Analysis) -> Self {
        Locking { threshold: a.lock_threshold, window: a.lock_window }
    }
}

/// Accumulates the phase metrics of a job as it walks: a stride belongs to
/// the phases whose `[start, end)` holds its start time; "early" are the
/// first strides that start after the phase's ramp, "late" its last strides.
#[derive(Debug, Clone)]
pub struct PhaseMetrics {
    phases: Vec<PhaseSpan>,
    acc: Vec<Accumulator>,
    locking: Locking,
}

impl PhaseMetrics {
    pub fn new(phases: &[PhaseSpan], locking: Locking) -> Self {
        PhaseMetrics { phases: phases.to_vec(), acc: vec![Accumulator::default(); phases.len()], locking }
    }

    /// The metrics of a job's phases, with its definition of locking.
    pub fn of(job: &crate::job::Job) -> Self {
        PhaseMetrics::new(&job.phases, Locking::of(&job.config.analysis))
    }

    /// The statistics of every phase, in protocol order.
    pub fn stats(&self) -> Vec<PhaseStats> {
        self.phases
            .iter()
            .zip(&self.acc)
            .map(|(p, a)| PhaseStats {
                summary: PhaseSummary {
                    label: p.label.clone(),
                    first_stride: a.first_stride,
                    last_stride: a.last_stride,
                    early: WindowMeans::of(a.early.iter()),
                    late: WindowMeans::of(a.late.iter()),
                },
                gradient_cosine: if a.cosines == 0 { f64::NAN } else { a.cosine_sum / a.cosines as f64 },
                pulse_locking: a.pulse.locking(),
                pulse_locked_fraction: a.pulse.locked_fraction(),
                settled_sla: a.settled_sla.clone(),
                settled_sta: a.settled_sta.clone(),
            })
            .collect()
    }

    /// The summaries of every phase.
    pub fn summaries(&self) -> Vec<PhaseSummary> {
        self.stats().into_iter().map(|s| s.summary).collect()
    }
}

impl Observer for PhaseMetrics {
    fn observe(&mut self, r: &mut StrideRecord, _: &Probe) {
        let g = Gait::of(r);
        for (p, a) in self.phases.iter().zip(self.acc.iter_mut()) {
            if !(r.t_start >= p.start && r.t_start < p.end) {
                continue;
            }
            if a.first_stride == 0 {
                a.first_stride = r.stride;
            }
            a.last_stride = r.stride;
            if r.t_start >= p.ramp_end {
                if a.early.len() < EARLY_STRIDES {
                    a.early.push(g);
                }
                a.settled_sla.push(r.step_length_asymmetry);
                a.settled_sta.push(r.step_time_asymmetry);
            }
            if a.late.len() == LATE_STRIDES {
                a.late.pop_front();
            }
            a.late.push_back(g);
            if r.gradient_cosine.is_finite() {
                a.cosine_sum += r.gradient_cosine;
                a.cosines += 1;
            }
            a.pulse.push(r.pulse_phase, self.locking);
        }
    }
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
///
/// Written by hand because it runs for every phase of every job (twice:
/// step length and step time asymmetry): `exp(-x / tau)` over the points is
/// one `exp` and then a product per point (x are stride numbers, so
/// `e(x + d) = e(x) r^d` with `r = exp(-1 / tau)`; relative error below
/// 1e-12 over 10^4 strides), and the golden section reuses one of its two
/// inner points per step.
pub fn fit_exponential(y: &[f64]) -> Option<ExponentialFit> {
    let pts: Vec<(f64, f64)> =
        y.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(i, v)| (i as f64, *v)).collect();
    let n = pts.len();
    if n < 10 {
        return None;
    }
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sst: f64 = pts.iter().map(|p| (p.1 - mean).powi(2)).sum();
    // The sum of the values is the same at every tau (same terms, same order).
    let mut sy = 0.0;
    for &(_, v) in &pts {
        sy += v;
    }
    let mut e = vec![0.0; n];
    let mut solve = |tau: f64| -> (f64, f64, f64) {
        // Normal equations of the 2-column basis [1, e]; well conditioned enough for 2 x 2.
        // The sums are taken as the decays are made (one pass; each sum's terms in order).
        let (se, see, sey) = decays_and_sums(&pts, tau, &mut e);
        let nn = n as f64;
        let det = nn * see - se * se;
        if det.abs() < 1e-300 {
            return (mean, 0.0, sst);
        }
        let b = (nn * sey - se * sy) / det;
        let a = (sy - b * se) / nn;
        let sse: f64 = e.iter().zip(&pts).map(|(ek, &(_, v))| (v - a - b * ek).powi(2)).sum();
        (a, b, sse)
    };
    let (lo, hi) = (math::ln(0.5), math::ln(20.0 * n as f64));
    let grid = 80;
    let at = |k: usize| lo + (hi - lo) * k as f64 / grid as f64;
    let sse: Vec<f64> = (0..=grid).map(|k| solve(math::exp(at(k))).2).collect();
    let best = (0..=grid).min_by(|&i, &j| sse[i].total_cmp(&sse[j])).expect("non-empty");
    let (mut a, mut b) = (at(best.saturating_sub(1)), at((best + 1).min(grid)));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (solve(math::exp(c)).2, solve(math::exp(d)).2);
    for _ in 0..60 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = solve(math::exp(c)).2;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = solve(math::exp(d)).2;
        }
    }
    let tau = math::exp(0.5 * (a + b));
    let (asymptote, amplitude, sse) = solve(tau);
    let r2 = if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN };
    Some(ExponentialFit { asymptote, amplitude, tau, r2 })
}

/// `e_k = exp(-x_k / tau)` for increasing integer `x_k`, by products of
/// `r = exp(-1 / tau)`; values below 1e-250 are set to 0 (no subnormals).
/// Returns `(sum e_k, sum e_k^2, sum e_k y_k)`, each summed in `k` order.
fn decays_and_sums(pts: &[(f64, f64)], tau: f64, e: &mut [f64]) -> (f64, f64, f64) {
    let r = math::exp(-1.0 / tau);
    let mut last_x = pts[0].0;
    let mut v = math::exp(-last_x / tau);
    let (mut se, mut see, mut sey) = (0.0, 0.0, 0.0);
    for (ek, &(x, y)) in e.iter_mut().zip(pts) {
        let gap = x - last_x;
        // Gaps are a few skipped strides: repeated products, no powi (its bits are not specified).
        for _ in 0..gap as usize {
            v *= r;
        }
        if v < 1e-250 {
            v = 0.0;
        }
        *ek = v;
        se += v;
        see += v * v;
        sey += v * y;
        last_x = x;
    }
    (se, see, sey)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decays_by_products_match_exp_over_ten_thousand_strides_with_gaps() {
        // Integer strides with gaps (skipped non-finite strides) of 1 to 4.
        let pts: Vec<(f64, f64)> =
            (0..10_000).filter(|i| i % 7 != 3 && i % 11 != 5).map(|i| (i as f64, (i % 5) as f64 - 1.5)).collect();
        let mut e = vec![0.0; pts.len()];
        for tau in [0.5, 3.0, 80.0, 2000.0, 2e5] {
            let (se, see, sey) = decays_and_sums(&pts, tau, &mut e);
            // The sums are of the decays made, term by term in order.
            let (mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0);
            for (&ek, &(_, y)) in e.iter().zip(&pts) {
                s1 += ek;
                s2 += ek * ek;
                s3 += ek * y;
            }
            assert_eq!((se.to_bits(), see.to_bits(), sey.to_bits()), (s1.to_bits(), s2.to_bits(), s3.to_bits()));
            for (&ek, &(x, _)) in e.iter().zip(&pts) {
                let exact = (-x / tau).exp();
                if exact < 1e-250 {
                    assert_eq!(ek, 0.0);
                } else {
                    assert!((ek - exact).abs() <= 1e-12 * exact, "tau {tau}, x {x}: {ek} vs {exact}");
                }
            }
        }
    }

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
        let (sin, cos) = math::sin_cos(a);
        c += cos;
        s += sin;
        n += 1;
    }
    if n == 0 { f64::NAN } else { (c * c + s * s).sqrt() / n as f64 }
}

#[cfg(test)]
mod locking_tests {
    use super::*;

    #[test]
    fn the_locked_fraction_counts_strides_whose_window_is_locked() {
        let lock = Locking { threshold: 0.95, window: 4 };
        let mut w = SlidingLock::default();
        // Three strides: no full window yet.
        for _ in 0..3 {
            w.push(0.25, lock);
        }
        assert!(w.locked_fraction().is_nan());
        // Locked for 3 strides, then drifting by a quarter period each stride.
        for _ in 0..3 {
            w.push(0.25, lock);
        }
        for k in 0..6 {
            w.push((0.25 * k as f64).fract(), lock);
        }
        assert_eq!((w.tested, w.locked), (9, 3));
        assert!((w.locked_fraction() - 1.0 / 3.0).abs() < 1e-15);
        // Strides where the pulse does not act are not tested.
        w.push(f64::NAN, lock);
        assert_eq!(w.tested, 9);
    }

    #[test]
    fn locking_is_one_when_locked_and_small_when_drifting() {
        assert!((phase_locking([0.3; 20].into_iter()) - 1.0).abs() < 1e-12);
        let drifting = (0..100).map(|i| (i as f64 * 0.137).fract());
        assert!(phase_locking(drifting) < 0.1);
        assert!(phase_locking([f64::NAN].into_iter()).is_nan());
    }
}
