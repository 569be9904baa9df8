//! Gait metrics summarised per protocol phase (docs/model.md §8): energy
//! rate, step length and step time asymmetry early and late in each phase,
//! the gradient checks' cosine, the pulse's phase locking, and the split
//! phases' adaptation time course, accumulated stride by stride
//! ([`PhaseMetrics`], an observer of the job) so that no job keeps its
//! whole record for them.

use std::collections::VecDeque;

use serde::Serialize;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::brent::BrentOpt;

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

/// Fewest finite points an exponential is fitted to.
const MIN_FIT_POINTS: usize = 10;
/// The search range of the time constant: from this many strides...
const TAU_LOW: f64 = 0.5;
/// ...to this many times the number of points...
const TAU_HIGH_PER_POINT: f64 = 20.0;
/// ...in this many steps of `ln tau` (the grid that brackets the minimum).
const TAU_GRID: usize = 80;
/// Brent's absolute tolerance on `ln tau` (its relative one is
/// `sqrt(f64::EPSILON)`), and its most iterations.
const BRENT_ABSOLUTE: f64 = 1e-12;
const BRENT_ITERATIONS: u64 = 200;

/// Fits `y_i = a + b exp(-i / tau)` by least squares: for each `tau` the
/// best `(a, b)` is linear, so the fit is a one-dimensional search over
/// `ln tau` (a grid from 0.5 to 20 n strides, then Brent's method in the
/// bracket of the grid's best, [`refine`]). Non-finite points are
/// skipped; `None` with fewer than 10.
///
/// The evaluations are written by hand because they run for every split
/// phase of every job (twice: step length and step time asymmetry), about
/// 100 times over the whole series each time. The values are centred once;
/// `exp(-x / tau)` over the points is one `exp` and then a product per
/// point (x are stride numbers, so `e(x + d) = e(x) r^d` with
/// `r = exp(-1 / tau)`; relative error below 1e-12 over 10^4 strides),
/// remade in each pass instead of stored. The grid only picks the bracket,
/// so it takes the residual sum of squares from three sums in one pass
/// (`S_yy - n S_ey^2 / (n S_ee - S_e^2)`, which loses digits to
/// cancellation as `R^2` nears 1); the refinement, where the minimum is
/// flat, sums the residuals one by one in a second pass ([`Centred::sse`]).
pub fn fit_exponential(y: &[f64]) -> Option<ExponentialFit> {
    let pts: Vec<(f64, f64)> =
        y.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(i, v)| (i as f64, *v)).collect();
    let n = pts.len();
    if n < MIN_FIT_POINTS {
        return None;
    }
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sst: f64 = pts.iter().map(|p| (p.1 - mean).powi(2)).sum();
    let series = Centred::new(&pts, mean);
    let (lo, hi) = (math::ln(TAU_LOW), math::ln(TAU_HIGH_PER_POINT * n as f64));
    let grid = TAU_GRID;
    let at = |k: usize| lo + (hi - lo) * k as f64 / grid as f64;
    let on_grid: Vec<f64> = (0..=grid).map(|k| series.sse_from_sums(math::exp(at(k)), sst)).collect();
    let best = (0..=grid).min_by(|&i, &j| on_grid[i].total_cmp(&on_grid[j])).expect("non-empty");
    let (a, b) = (at(best.saturating_sub(1)), at((best + 1).min(grid)));
    let mut ln_tau = refine(&series, sst, (a, b));
    if best == 0 || best == grid {
        // The least squares may lie at the search's bound (no decay over the
        // phase, or one within a stride): Brent stops short of an end.
        let sse = |ln_tau: f64| series.sse(math::exp(ln_tau), sst);
        if sse(at(best)) <= sse(ln_tau) {
            ln_tau = at(best);
        }
    }
    let tau = math::exp(ln_tau);
    let (asymptote, amplitude, sse) = solve_at(&pts, tau, mean, sst);
    let r2 = if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN };
    Some(ExponentialFit { asymptote, amplitude, tau, r2 })
}

/// The minimum of the residual sum of squares over `ln tau` within the
/// grid's bracket, by Brent's method (argmin's `BrentOpt`) at its default
/// relative tolerance, `sqrt(f64::EPSILON)`: the minimum's depth is
/// quadratic in the distance from it, so the objective's rounding hides
/// distances below about that; `ln tau` is within 3 tolerances of it.
fn refine(series: &Centred, sst: f64, (a, b): (f64, f64)) -> f64 {
    struct Objective<'a> {
        series: &'a Centred,
        sst: f64,
    }
    impl CostFunction for Objective<'_> {
        type Param = f64;
        type Output = f64;
        fn cost(&self, ln_tau: &f64) -> Result<f64, argmin::core::Error> {
            Ok(self.series.sse(math::exp(*ln_tau), self.sst))
        }
    }
    let solver = BrentOpt::new(a, b).set_tolerance(f64::EPSILON.sqrt(), BRENT_ABSOLUTE);
    let run = Executor::new(Objective { series, sst }, solver)
        .configure(|s| s.max_iters(BRENT_ITERATIONS))
        .timer(false)
        .run();
    // The objective cannot fail, nor the solver on a finite bracket; were
    // it to, the bracket's middle (the grid's best, inside the grid).
    run.ok().and_then(|r| r.state().get_best_param().copied()).unwrap_or(0.5 * (a + b))
}

/// Decays below this are 0 (no subnormals), and so are all after them.
const DECAY_FLOOR: f64 = 1e-250;

/// A 2 x 2 normal-equation determinant below this in magnitude is singular
/// (the decay is constant over the points): the fit is the mean.
const SINGULAR: f64 = 1e-300;

/// The values of a series centred on their mean, with the stride gaps
/// between them (all 1 without skipped points).
struct Centred {
    first_x: f64,
    values: Vec<f64>,
    /// `None` when the strides are consecutive; otherwise the gap before each point.
    gaps: Option<Vec<u32>>,
}

/// The decays `e_k` at one `tau` over skipped strides, made point by point.
struct Decays<'a> {
    r: f64,
    v: f64,
    gaps: std::slice::Iter<'a, u32>,
}

impl Iterator for Decays<'_> {
    type Item = f64;

    #[inline(always)]
    fn next(&mut self) -> Option<f64> {
        // Gaps are a few skipped strides: repeated products, no powi (its bits are not specified).
        (0..*self.gaps.next()?).for_each(|_| self.v *= self.r);
        if self.v < DECAY_FLOOR {
            self.v = 0.0;
        }
        Some(self.v)
    }
}

/// Consecutive strides are taken this many at a time, each lane its own
/// chain of products by `r^LANES` (one chain of products would bound the
/// pass by the latency of a multiplication per point).
const LANES: usize = 4;

impl Centred {
    fn new(pts: &[(f64, f64)], mean: f64) -> Self {
        let values = pts.iter().map(|p| p.1 - mean).collect();
        let consecutive = pts.windows(2).all(|w| w[1].0 - w[0].0 == 1.0);
        let gaps = (!consecutive).then(|| {
            let mut last = pts[0].0;
            pts.iter()
                .map(|&(x, _)| {
                    let gap = (x - last) as u32;
                    last = x;
                    gap
                })
                .collect()
        });
        Centred { first_x: pts[0].0, values, gaps }
    }

    /// Every value with its decay at `tau`: `lanes` for blocks of [`LANES`]
    /// consecutive strides whose decays are all above the floor, `one` for
    /// the others (decays below the floor are 0). With `to_the_end` false it
    /// stops at the first decay below the floor.
    #[inline(always)]
    fn each_decay<S>(
        &self,
        tau: f64,
        to_the_end: bool,
        state: &mut S,
        lanes: impl Fn(&mut S, &[f64; LANES], &[f64]),
        one: impl Fn(&mut S, f64, f64),
    ) {
        let r = math::exp(-1.0 / tau);
        let first = math::exp(-self.first_x / tau);
        let (done, mut v) = match &self.gaps {
            Some(gaps) => {
                let decays = Decays { r, v: first, gaps: gaps.iter() };
                for (&y, e) in self.values.iter().zip(decays) {
                    if e == 0.0 && !to_the_end {
                        return;
                    }
                    one(state, y, e);
                }
                return;
            }
            None => {
                let mut lane = [first; LANES];
                for l in 1..LANES {
                    lane[l] = lane[l - 1] * r;
                }
                let step = (1..LANES).fold(r, |p, _| p * r);
                let mut done = 0;
                for block in self.values.chunks_exact(LANES) {
                    if lane[LANES - 1] < DECAY_FLOOR {
                        break;
                    }
                    lanes(state, &lane, block);
                    lane.iter_mut().for_each(|v| *v *= step);
                    done += LANES;
                }
                (done, lane[0])
            }
        };
        for &y in &self.values[done..] {
            if v < DECAY_FLOOR {
                if !to_the_end {
                    return;
                }
                v = 0.0;
            }
            one(state, y, v);
            v *= r;
        }
    }

    /// `(sum e, sum e^2, sum e y, det = n sum e^2 - (sum e)^2)` at `tau`.
    fn sums(&self, tau: f64) -> (f64, f64, f64, f64) {
        let mut sums = [[0.0; LANES]; 3];
        self.each_decay(
            tau,
            false,
            &mut sums,
            |[se, see, sey], v, y| {
                for l in 0..LANES {
                    se[l] += v[l];
                    see[l] += v[l] * v[l];
                    sey[l] += v[l] * y[l];
                }
            },
            |[se, see, sey], y, v| {
                se[0] += v;
                see[0] += v * v;
                sey[0] += v * y;
            },
        );
        let [se, see, sey] = sums;
        let total = |s: [f64; LANES]| s.iter().sum::<f64>();
        let (se, see, sey) = (total(se), total(see), total(sey));
        let nn = self.values.len() as f64;
        (se, see, sey, nn * see - se * se)
    }

    /// The residual sum of squares of the best `(a, b)` at `tau` from the
    /// three sums alone (`sst` is the sum of squares of the centred values).
    fn sse_from_sums(&self, tau: f64, sst: f64) -> f64 {
        let (_, _, sey, det) = self.sums(tau);
        if det.abs() < SINGULAR {
            return sst;
        }
        sst - self.values.len() as f64 * sey * sey / det
    }

    /// The residual sum of squares of the best `(a, b)` at `tau`, the
    /// residuals summed one by one.
    fn sse(&self, tau: f64, sst: f64) -> f64 {
        let (se, _, sey, det) = self.sums(tau);
        if det.abs() < SINGULAR {
            return sst;
        }
        let nn = self.values.len() as f64;
        let b = nn * sey / det;
        let a = -b * se / nn;
        let mut sum = [0.0; LANES];
        self.each_decay(
            tau,
            true,
            &mut sum,
            |sum, v, y| {
                for l in 0..LANES {
                    sum[l] += (y[l] - a - b * v[l]).powi(2);
                }
            },
            |sum, y, v| sum[0] += (y - a - b * v).powi(2),
        );
        sum.iter().sum()
    }
}

/// The best `(a, b)` at `tau` and its residual sum of squares, summed point by point.
fn solve_at(pts: &[(f64, f64)], tau: f64, mean: f64, sst: f64) -> (f64, f64, f64) {
    // Normal equations of the 2-column basis [1, e]; well conditioned enough for 2 x 2.
    let mut e = vec![0.0; pts.len()];
    let (se, see, sey) = decays_and_sums(pts, tau, &mut e);
    let sy: f64 = pts.iter().map(|p| p.1).sum();
    let nn = pts.len() as f64;
    let det = nn * see - se * se;
    if det.abs() < SINGULAR {
        return (mean, 0.0, sst);
    }
    let b = (nn * sey - se * sy) / det;
    let a = (sy - b * se) / nn;
    let sse: f64 = e.iter().zip(pts).map(|(ek, &(_, v))| (v - a - b * ek).powi(2)).sum();
    (a, b, sse)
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
        if v < DECAY_FLOOR {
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
    fn the_searchs_residual_sums_are_the_direct_ones() {
        // Consecutive strides (the lanes, a tail of 3) and skipped strides;
        // small tau, where the decays reach the floor, to large.
        let y: Vec<f64> = (0..1003).map(|i| 0.1 - 0.3 * (-(i as f64) / 150.0).exp() + 1e-3 * (i % 7) as f64).collect();
        let mut gapped = y.clone();
        [3, 4, 5, 400, 1002].iter().for_each(|&i| gapped[i] = f64::NAN);
        for series in [&y, &gapped] {
            let pts: Vec<(f64, f64)> =
                series.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(i, v)| (i as f64, *v)).collect();
            let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
            let sst: f64 = pts.iter().map(|p| (p.1 - mean).powi(2)).sum();
            let centred = Centred::new(&pts, mean);
            assert_eq!(centred.gaps.is_some(), series.iter().any(|v| v.is_nan()));
            for tau in [0.5, 1.0, 3.0, 150.0, 149.0, 2e4] {
                let direct = solve_at(&pts, tau, mean, sst).2;
                let (one_by_one, from_sums) = (centred.sse(tau, sst), centred.sse_from_sums(tau, sst));
                assert!((one_by_one - direct).abs() <= 1e-12 * direct, "tau {tau}: {one_by_one} vs {direct}");
                assert!((from_sums - direct).abs() <= 1e-9 * direct, "tau {tau}: {from_sums} vs {direct}");
            }
        }
        let f = fit_exponential(&gapped).unwrap();
        assert!((f.tau - 150.0).abs() < 1.0, "{f:?}");
        // A straight line: the longest tau searched fits it best, and is reported as that bound.
        let line: Vec<f64> = (0..500).map(|i| 1e-3 * i as f64).collect();
        assert_eq!(fit_exponential(&line).unwrap().tau, math::exp(math::ln(20.0 * 500.0)));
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
