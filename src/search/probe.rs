//! One cell's search for the level where a measure crosses its target
//! (docs/model.md §14, the half-learning level; §6 for the noise searched):
//! which probes to run next, and when to stop, as a pure function of the
//! probes' results (so that the sequence is the same on any number of
//! threads and after any resume).
//!
//! Round 0 probes level 0 (the reference the measure is relative to, and
//! the side the measure starts on) and `max(2, per_round)` levels spread
//! over the range, each with replicates `0 .. replicates`. From its results
//! on, the crossing has a posterior ([`super::psi`]): a logistic through
//! the target, fitted to the means of the levels of the informative region
//! (from the last level at least [`BAND`] above the target before the
//! first crossing to the first at least [`BAND`] below it after), and the
//! level is its median, the 95 % range its 2.5 % and 97.5 % quantiles.
//! Each later round adds up to `per_round` probes where they shrink the
//! expected range most per job: at a new level inside the posterior or at
//! a probed one, with `replicates` or twice as many fresh replicates (each
//! with its level-0 pair: the same replicate at level 0, so a relative
//! measure pairs), until the range is within `precision` ("found") or no
//! probe fits in `max_jobs` ("found, wider than precision": the budget is
//! spent). Fresh replicates, never reused at a new level: replicates
//! shared across levels would share their luck, and the posterior would
//! take their agreement for precision.
//!
//! A search also stops when the measure never crosses ("beyond <high>",
//! "below <low>"), or when falls come before any crossing ("too many
//! falls"; with the falls at a level above the last usable one, the
//! bracket between them is probed as round-0.2.0 searches did, evenly in
//! half of it, until it is narrow: "max_jobs reached" if the budget ends
//! that first).

use std::ops::Range;

use super::psi::{N_CAND, Point, Posterior, pooled_sigma};
use super::spec::{LocateSpec, Scale};
use crate::report::format::number;
use crate::report::stats::{MeanCi, mean_ci};

/// Probed levels whose mean is at least this far from the target (on the
/// starting side before the first crossing, on the far side after it)
/// bound the region whose levels enter the posterior: a logistic need not
/// fit the measure far from its crossing.
pub const BAND: f64 = 0.25;

/// One probed level: its replicates and the measure of each (NaN where the
/// job fell, failed or the measure is undefined).
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub level: f64,
    pub replicates: Vec<u32>,
    pub values: Vec<f64>,
}

impl Probe {
    /// The mean and 95 % confidence half-width of the finite values.
    pub fn stats(&self) -> MeanCi {
        mean_ci(self.values.iter().copied())
    }

    /// At least half of the replicates, and at least two, give a value.
    pub fn usable(&self) -> bool {
        let n = self.values.iter().filter(|v| v.is_finite()).count();
        n >= 2 && 2 * n >= self.values.len()
    }

    fn finite(&self) -> Vec<f64> {
        self.values.iter().copied().filter(|v| v.is_finite()).collect()
    }
}

/// How a cell's search ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The range is within `precision` of the level.
    Found,
    /// The budget (`max_jobs`) is spent before the range is within `precision`.
    Wider,
    /// The measure stays on its starting side up to the range's high bound.
    Beyond(f64),
    /// The measure has crossed already at the range's low bound.
    Below(f64),
    TooManyFalls,
    /// The budget is spent while the bracket below the falls is probed (no crossing yet).
    MaxJobs,
}

impl Outcome {
    /// The `status` column of `thresholds.parquet`.
    pub fn status(&self) -> String {
        match self {
            Outcome::Found => "found".into(),
            Outcome::Wider => "found, wider than precision".into(),
            Outcome::Beyond(hi) => format!("beyond {}", number(*hi)),
            Outcome::Below(lo) => format!("below {}", number(*lo)),
            Outcome::TooManyFalls => "too many falls".into(),
            Outcome::MaxJobs => "max_jobs reached".into(),
        }
    }
}

/// The level where the measure crosses its target and its 95 % range (NaN where unknown).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub level: f64,
    pub low: f64,
    pub high: f64,
}

impl Estimate {
    pub const NONE: Estimate = Estimate { level: f64::NAN, low: f64::NAN, high: f64::NAN };
}

/// Jobs to run: the replicates `replicates` at `level`.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    pub level: f64,
    pub replicates: Range<u32>,
}

/// What a cell does next.
#[derive(Debug, Clone, PartialEq)]
pub enum Next {
    Probe(Vec<Batch>),
    Done(Outcome),
}

/// Round 0: level 0, then `max(2, per_round)` levels evenly spread (in the
/// scale's coordinate) from the low to the high bound, each with the
/// replicates `0 .. replicates`.
pub fn first_round(spec: &LocateSpec) -> Vec<Batch> {
    let k = spec.per_round.max(2);
    let (a, b) = (spec.scale.to_u(spec.low), spec.scale.to_u(spec.high));
    let mut levels = vec![0.0];
    for j in 0..k {
        let level = match j {
            0 => spec.low,
            j if j == k - 1 => spec.high,
            j => spec.scale.from_u(a + (b - a) * j as f64 / (k - 1) as f64),
        };
        if level != 0.0 {
            levels.push(level);
        }
    }
    levels.into_iter().map(|level| Batch { level, replicates: 0..spec.replicates }).collect()
}

/// The measure of each probe relative to level 0 when `relative` (the
/// same replicate's ratio: the seeds are shared; NaN without a level-0
/// value), as given otherwise.
pub fn measured(spec: &LocateSpec, reference: &Probe, probe: &Probe) -> Probe {
    if !spec.relative {
        return probe.clone();
    }
    let at = |r: &u32| reference.replicates.iter().position(|q| q == r).map_or(f64::NAN, |i| reference.values[i]);
    let values = probe
        .replicates
        .iter()
        .zip(&probe.values)
        .map(|(r, v)| {
            let r = at(r);
            if r != 0.0 && r.is_finite() { v / r } else { f64::NAN }
        })
        .collect();
    Probe { level: probe.level, replicates: probe.replicates.clone(), values }
}

/// The search state of one cell after a round: its estimate, and what next.
/// `reference` is level 0 (raw values, every replicate the cell used),
/// `probes` the other levels (raw, any order, one per level), `jobs` the
/// jobs the cell has used.
pub fn assess(spec: &LocateSpec, reference: &Probe, probes: &[Probe], jobs: usize) -> (Estimate, Next) {
    let start = if spec.relative { 1.0 } else { reference.stats().mean };
    if !reference.usable() || !start.is_finite() {
        return (Estimate::NONE, Next::Done(Outcome::TooManyFalls));
    }
    // Signed so that the measure starts above 0 and crosses downwards.
    let sign = if start > spec.target { 1.0 } else { -1.0 };
    let mut pts: Vec<Probe> = probes
        .iter()
        .filter(|p| p.level >= spec.low && p.level <= spec.high)
        .map(|p| measured(spec, reference, p))
        .collect();
    if spec.low <= 0.0 {
        // A linear range from 0: level 0 is the range's first point.
        pts.push(measured(spec, reference, reference));
    }
    pts.sort_by(|a, b| a.level.total_cmp(&b.level));
    let y = |p: &Probe| sign * (p.stats().mean - spec.target);
    let Some(e) = pts.iter().position(|p| !p.usable() || y(p) <= 0.0) else {
        return (Estimate::NONE, Next::Done(Outcome::Beyond(spec.high)));
    };
    if e == 0 {
        let outcome = if pts[0].usable() { Outcome::Below(spec.low) } else { Outcome::TooManyFalls };
        return (Estimate::NONE, Next::Done(outcome));
    }
    let fresh = reference.replicates.iter().max().map_or(0, |r| r + 1);
    if !pts[e].usable() {
        return (Estimate::NONE, toward_falls(spec, &pts[e - 1], &pts[e], jobs, fresh));
    }
    // The informative region: usable levels from the last one well above
    // the target before the crossing to the first one well below it after.
    let lo = (0..e).rev().find(|&i| y(&pts[i]) >= BAND).unwrap_or(0);
    let usable_to = pts[e..].iter().position(|p| !p.usable()).map_or(pts.len(), |k| e + k);
    let hi = (e..usable_to).find(|&i| y(&pts[i]) <= -BAND).unwrap_or(usable_to - 1);
    let kept = &pts[lo..=hi];
    let (sigma, df) = pooled_sigma(
        kept.iter().filter(|p| p.level != 0.0).map(Probe::finite).collect::<Vec<_>>().iter().map(Vec::as_slice),
    );
    let (ua, ub) = (spec.scale.to_u(spec.low), spec.scale.to_u(spec.high));
    let s_unit = match spec.scale {
        Scale::Log => 1.0,
        Scale::Linear => spec.high,
    };
    let posterior = Posterior::new([ua, ub], s_unit, spec.target, start, sigma, df);
    // Level 0 (a linear range's first point) bounds the region but is not
    // a point of the fit: the logistic reaches the start only at -infinity,
    // and the reference's relative values are exactly 1.
    let points: Vec<Point> = kept
        .iter()
        .filter(|p| p.level != 0.0)
        .map(|p| Point { u: spec.scale.to_u(p.level), mean: p.stats().mean, n: p.finite().len() })
        .collect();
    let lp = posterior.log_posterior(&points);
    let w = Posterior::weights(&lp);
    let [a, m, b, ca, cb] = posterior.quantiles(&w, [0.025, 0.5, 0.975, 0.005, 0.995]);
    let estimate = Estimate { level: spec.scale.from_u(m), low: spec.scale.from_u(a), high: spec.scale.from_u(b) };
    if precise(spec, &estimate) {
        return (estimate, Next::Done(Outcome::Found));
    }
    // Candidates: evenly over the 99 % interval, and the probed levels in it.
    let mut candidates: Vec<(f64, f64)> = (0..N_CAND)
        .map(|i| ca + (cb - ca) * i as f64 / (N_CAND - 1) as f64)
        .map(|u| (u, spec.scale.from_u(u)))
        .chain(pts.iter().map(|p| (spec.scale.to_u(p.level), p.level)).filter(|(u, _)| *u >= ca && *u <= cb))
        .filter(|(_, level)| *level > 0.0)
        .collect();
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
    candidates.dedup_by(|x, y| x.0 == y.0);
    let r = spec.replicates as usize;
    let chosen = posterior.choose(&lp, &candidates, &[r, 2 * r], spec.per_round, spec.max_jobs.saturating_sub(jobs));
    if chosen.is_empty() {
        return (estimate, Next::Done(Outcome::Wider));
    }
    (estimate, Next::Probe(paired(chosen, fresh)))
}

/// Each `(level, m)` with `m` fresh replicates from `fresh` on, and the same replicates at level 0.
fn paired(items: Vec<(f64, usize)>, mut fresh: u32) -> Vec<Batch> {
    let mut out = Vec::new();
    for (level, m) in items {
        let replicates = fresh..fresh + m as u32;
        fresh += m as u32;
        out.push(Batch { level: 0.0, replicates: replicates.clone() });
        out.push(Batch { level, replicates });
    }
    out
}

/// Falls at `b` before any crossing, `a` the usable level below it: probes
/// in the bracket (evenly in half of it, centred), each with `replicates`
/// fresh replicates and their level-0 pairs, until it is narrow ("too many
/// falls") or the budget is spent ("max_jobs reached").
fn toward_falls(spec: &LocateSpec, a: &Probe, b: &Probe, jobs: usize, fresh: u32) -> Next {
    let (ua, ub) = (spec.scale.to_u(a.level), spec.scale.to_u(b.level));
    let narrow = match spec.scale {
        Scale::Log => ub - ua <= (1.0 + spec.precision).ln(),
        Scale::Linear => ub - ua <= spec.precision * b.level,
    };
    let levels: Vec<f64> = window(spec.per_round, ua, ub, 0.5 * (ua + ub))
        .into_iter()
        .map(|u| spec.scale.from_u(u))
        .filter(|l| *l > a.level && *l < b.level)
        .collect();
    if narrow || levels.is_empty() {
        return Next::Done(Outcome::TooManyFalls);
    }
    let r = spec.replicates as usize;
    if jobs + 2 * levels.len() * r > spec.max_jobs {
        return Next::Done(Outcome::MaxJobs);
    }
    Next::Probe(paired(levels.into_iter().map(|l| (l, r)).collect(), fresh))
}

/// `k` coordinates evenly inside a window of half of `[ua, ub]`, centred on `u` and kept inside.
fn window(k: usize, ua: f64, ub: f64, u: f64) -> Vec<f64> {
    let w = 0.5 * (ub - ua);
    let lo = (u - 0.5 * w).clamp(ua, ub - w);
    (0..k).map(|j| lo + w * (j + 1) as f64 / (k + 1) as f64).collect()
}

/// Whether the range is within `precision` of the level on both sides.
fn precise(spec: &LocateSpec, e: &Estimate) -> bool {
    if !(e.low.is_finite() && e.high.is_finite() && e.level > 0.0) {
        return false;
    }
    match spec.scale {
        Scale::Log => e.high <= e.level * (1.0 + spec.precision) && e.low >= e.level / (1.0 + spec.precision),
        Scale::Linear => e.high - e.level <= spec.precision * e.level && e.level - e.low <= spec.precision * e.level,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> LocateSpec {
        LocateSpec {
            axis: "x".into(),
            multiples_of: None,
            low: 0.125,
            high: 8.0,
            scale: Scale::Log,
            measure: "y".into(),
            relative: true,
            target: 0.5,
            precision: 0.15,
            replicates: 8,
            max_jobs: 100,
            per_round: 3,
        }
    }

    /// A standard normal draw keyed by `(level, r)` (splitmix64, Box-Muller; the
    /// level to 1e-6, so that the last bits of a level's arithmetic do not matter).
    fn normal(level: f64, r: u32) -> f64 {
        let mix = |mut z: u64| {
            z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        let k = mix((level * 1e6).round() as u64 ^ mix(u64::from(r)));
        let (a, b) =
            (((mix(k) >> 11) as f64 + 0.5) / (1u64 << 53) as f64, (mix(k ^ 1) >> 11) as f64 / (1u64 << 53) as f64);
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    /// The logistic of the posterior's model through 0.5 at `crossing` (scale 0.45 in ln level).
    fn logistic(level: f64, crossing: f64) -> f64 {
        0.5 + 0.5 * (2.0 / (1.0 + ((level.ln() - crossing.ln()) / 0.45).exp()) - 1.0)
    }

    /// What a search did: its estimate, outcome, jobs and every batch after round 0.
    struct Searched {
        estimate: Estimate,
        outcome: Outcome,
        jobs: usize,
        later: Vec<Batch>,
    }

    /// A search of `s` until it stops, on a measure `value(level, r)` (level 0 at 1).
    fn search_to_the_end(s: &LocateSpec, value: impl Fn(f64, u32) -> f64) -> Searched {
        let mut reference = Probe { level: 0.0, replicates: vec![], values: vec![] };
        let mut probes: Vec<Probe> = Vec::new();
        let (mut jobs, mut later) = (0, Vec::new());
        let mut batches = first_round(s);
        for round in 0..200 {
            for b in &batches {
                let p = if b.level == 0.0 {
                    &mut reference
                } else {
                    if !probes.iter().any(|p| p.level == b.level) {
                        probes.push(Probe { level: b.level, replicates: vec![], values: vec![] });
                    }
                    probes.iter_mut().find(|p| p.level == b.level).unwrap()
                };
                for r in b.replicates.clone() {
                    p.replicates.push(r);
                    p.values.push(if b.level == 0.0 { 1.0 } else { value(b.level, r) });
                    jobs += 1;
                }
            }
            if round > 0 {
                later.extend(batches.iter().cloned());
            }
            match assess(s, &reference, &probes, jobs) {
                (_, Next::Probe(next)) => batches = next,
                (estimate, Next::Done(outcome)) => return Searched { estimate, outcome, jobs, later },
            }
        }
        panic!("did not stop in 200 rounds");
    }

    #[test]
    fn the_first_round_is_level_zero_and_a_bracket() {
        let s = LocateSpec { low: 1e-3, high: 1.0, ..spec() };
        let l = first_round(&s);
        assert_eq!(l.len(), 4);
        assert_eq!((l[0].level, l[1].level, l[3].level), (0.0, 1e-3, 1.0));
        assert!((l[2].level / 10f64.powf(-1.5) - 1.0).abs() < 1e-12, "{l:?}");
        assert!(l.iter().all(|b| b.replicates == (0..8)), "{l:?}");
    }

    /// A known logistic crossing at 6 with replicate sd 0.07 (as measured of
    /// learning under motor noise): within +-15 % in at most 100 jobs, and
    /// within +-5 % in at most 400, each range holding 6.
    #[test]
    fn a_known_crossing_is_found_within_precision_and_budget() {
        let value = |level: f64, r| logistic(level, 6.0) + 0.07 * normal(level, r);
        for (precision, max_jobs) in [(0.15, 100), (0.05, 400)] {
            let s = LocateSpec { precision, max_jobs, ..spec() };
            let done = search_to_the_end(&s, value);
            let e = done.estimate;
            assert_eq!(done.outcome, Outcome::Found, "{precision}: {e:?} in {} jobs", done.jobs);
            assert!(done.jobs <= max_jobs, "{precision}: {} jobs", done.jobs);
            assert!(e.low <= 6.0 && 6.0 <= e.high, "{precision}: {e:?}");
            assert!(e.high <= e.level * (1.0 + precision) && e.low >= e.level / (1.0 + precision), "{e:?}");
        }
    }

    /// The measure sits at the target from 3 to 6 and its replicates spread
    /// twice as widely as measured (sd 0.15): no search of 100 jobs narrows
    /// the crossing to +-15 %, and the search says so once its budget is
    /// spent, with its level and range on the plateau. (With little spread
    /// a plateau passes for a logistic crossing: the posterior assumes that
    /// shape, and only probes at the plateau's ends could contradict it.)
    #[test]
    fn a_plateau_at_the_target_spends_the_budget_and_says_so() {
        let value = |level: f64, r| {
            let m = if level < 3.0 {
                logistic(level / 3.0 * 6.0, 6.0)
            } else if level <= 6.0 {
                0.5
            } else {
                logistic(level, 6.0)
            };
            m + 0.15 * normal(level, r)
        };
        let done = search_to_the_end(&spec(), value);
        let e = done.estimate;
        assert_eq!(
            (done.outcome, done.outcome.status().as_str()),
            (Outcome::Wider, "found, wider than precision"),
            "{e:?} in {} jobs",
            done.jobs
        );
        assert!(done.jobs <= 100 && done.jobs > 100 - 32, "{} jobs", done.jobs);
        assert!((3.0..=6.0).contains(&e.level) && e.low >= 3.0 / 1.15 && e.high <= 6.0 * 1.15, "{e:?}");
    }

    /// Every batch after round 0 has replicates no earlier probe used, and
    /// the same replicates at level 0 (the pairs of a relative measure).
    #[test]
    fn later_probes_take_fresh_replicates_with_their_level_zero_pairs() {
        let value = |level: f64, r| logistic(level, 6.0) + 0.07 * normal(level, r);
        let done = search_to_the_end(&LocateSpec { precision: 0.05, max_jobs: 400, ..spec() }, value);
        assert!(done.later.len() >= 4, "{:?}", done.later);
        let mut used: Vec<u32> = (0..8).collect();
        for pair in done.later.chunks(2) {
            let (zero, at) = (&pair[0], &pair[1]);
            assert!(zero.level == 0.0 && at.level > 0.0 && zero.replicates == at.replicates, "{pair:?}");
            assert!(at.replicates.clone().all(|r| !used.contains(&r)), "{pair:?} reuses a replicate");
            assert!(at.replicates.len() == 8 || at.replicates.len() == 16, "{pair:?}");
            used.extend(at.replicates.clone());
        }
        // Every job is one of round 0's 32 or one of a later pair.
        assert_eq!(done.jobs, 32 + 2 * (used.len() - 8));
    }

    #[test]
    fn a_relative_measure_pairs_by_replicate() {
        let reference = Probe { level: 0.0, replicates: vec![0, 1, 8], values: vec![2.0, 4.0, 0.5] };
        let p = Probe { level: 1.0, replicates: vec![8, 0, 3], values: vec![1.0, 1.0, 1.0] };
        let m = measured(&spec(), &reference, &p);
        assert_eq!(m.values[..2], [2.0, 0.5]);
        assert!(m.values[2].is_nan());
    }

    #[test]
    fn cells_that_never_cross_or_fall_say_so() {
        let s = LocateSpec { low: 1e-3, high: 1.0, ..spec() };
        let reference = Probe { level: 0.0, replicates: (0..4).collect(), values: vec![1.0; 4] };
        let at = |l: f64, v: f64| Probe { level: l, replicates: (0..4).collect(), values: vec![v; 4] };
        let probes: Vec<Probe> = first_round(&s)[1..].iter().map(|b| at(b.level, 0.9)).collect();
        assert_eq!(assess(&s, &reference, &probes, 16).1, Next::Done(Outcome::Beyond(1.0)));
        assert_eq!(Outcome::Beyond(1e-2).status(), "beyond 0.01");
        let probes: Vec<Probe> = first_round(&s)[1..].iter().map(|b| at(b.level, 0.1)).collect();
        assert_eq!(assess(&s, &reference, &probes, 16).1, Next::Done(Outcome::Below(1e-3)));
        assert_eq!(Outcome::Below(1e-5).status(), "below 1e-5");
        let fell = Probe { values: vec![f64::NAN, f64::NAN, f64::NAN, 1.0], ..reference.clone() };
        assert_eq!(assess(&s, &fell, &probes, 16).1, Next::Done(Outcome::TooManyFalls));
        // Falls above a usable level: the bracket below them is probed, with fresh paired replicates.
        let mut falls: Vec<Probe> = first_round(&s)[1..].iter().map(|b| at(b.level, 0.9)).collect();
        falls[2].values = vec![f64::NAN; 4];
        let Next::Probe(next) = assess(&s, &reference, &falls, 16).1 else { panic!("no probes") };
        assert_eq!(next.len(), 6);
        assert!(next.iter().all(|b| b.replicates.start >= 4), "{next:?}");
        assert_eq!(assess(&LocateSpec { max_jobs: 40, ..s }, &reference, &falls, 16).1, Next::Done(Outcome::MaxJobs));
        assert_eq!(Outcome::MaxJobs.status(), "max_jobs reached");
    }
}
