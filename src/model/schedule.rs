//! Belt schedules (docs/model.md §1): knots with linearly interpolated speeds and
//! piecewise-constant accelerations, and the conversion of a protocol written
//! in phases (seconds) into knots (model time).

use serde::{Deserialize, Serialize};

/// Seconds per model time unit: `TAU = sqrt(0.95 / 9.81)` (docs/model.md §0).
pub const TAU: f64 = 0.311_191_194_003_429_87;

/// Errors in building a schedule; `Display` is what the user reads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    #[error("a schedule needs at least one knot")]
    Empty,
    #[error("knot lists have different lengths: t has {t}, belt1 has {belt1}, belt2 has {belt2}")]
    Lengths { t: usize, belt1: usize, belt2: usize },
    #[error("knot times must be strictly increasing, but t[{index}] = {next} follows {prev}")]
    NotIncreasing { index: usize, prev: f64, next: f64 },
    #[error("knot {index} is not finite (t = {t}, belt1 = {v1}, belt2 = {v2})")]
    NotFinite { index: usize, t: f64, v1: f64, v2: f64 },
    #[error("the first knot must be at t = 0, not {0}")]
    FirstNotZero(f64),
}

/// Which belt a leg stands on: leg k walks on belt k (docs/model.md §0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Belt {
    One,
    Two,
}

impl Belt {
    /// The other belt.
    pub fn other(self) -> Belt {
        match self {
            Belt::One => Belt::Two,
            Belt::Two => Belt::One,
        }
    }

    /// 0 for belt 1, 1 for belt 2.
    pub fn index(self) -> usize {
        match self {
            Belt::One => 0,
            Belt::Two => 1,
        }
    }
}

/// A belt schedule: knots `(t_j, v1_j, v2_j)`, `t` strictly increasing and
/// starting at 0 (docs/model.md §1).
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    t: Vec<f64>,
    v: [Vec<f64>; 2],
    /// [`Schedule::interp_slope`] of each knot's segment, per belt: made
    /// once, since [`Schedule::speed`] runs several times a step.
    slopes: [Vec<f64>; 2],
}

impl Schedule {
    /// Builds a schedule from knot lists, checking lengths, finiteness and
    /// strictly increasing times.
    pub fn new(t: Vec<f64>, belt1: Vec<f64>, belt2: Vec<f64>) -> Result<Self, ScheduleError> {
        if t.len() != belt1.len() || t.len() != belt2.len() {
            return Err(ScheduleError::Lengths { t: t.len(), belt1: belt1.len(), belt2: belt2.len() });
        }
        if t.is_empty() {
            return Err(ScheduleError::Empty);
        }
        for i in 0..t.len() {
            if !(t[i].is_finite() && belt1[i].is_finite() && belt2[i].is_finite()) {
                return Err(ScheduleError::NotFinite { index: i, t: t[i], v1: belt1[i], v2: belt2[i] });
            }
            if i > 0 && t[i] <= t[i - 1] {
                return Err(ScheduleError::NotIncreasing { index: i, prev: t[i - 1], next: t[i] });
            }
        }
        if t[0] != 0.0 {
            return Err(ScheduleError::FirstNotZero(t[0]));
        }
        Ok(Schedule::from_knots(t, [belt1, belt2]))
    }

    /// Constant speeds forever (one knot at 0).
    pub fn constant(v1: f64, v2: f64) -> Self {
        Schedule::from_knots(vec![0.0], [vec![v1], vec![v2]])
    }

    fn from_knots(t: Vec<f64>, v: [Vec<f64>; 2]) -> Self {
        let mut s = Schedule { t, v, slopes: [Vec::new(), Vec::new()] };
        s.slopes = [Belt::One, Belt::Two].map(|b| (0..s.t.len()).map(|j| s.interp_slope(b, j)).collect());
        s
    }

    /// Knot times (model units).
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// Knot speeds of one belt.
    pub fn speeds(&self, belt: Belt) -> &[f64] {
        &self.v[belt.index()]
    }

    /// Time of the last knot.
    pub fn t_last(&self) -> f64 {
        *self.t.last().expect("schedule is never empty")
    }

    /// Index `j` of the segment `[t_j, t_{j+1})` holding `t`: the last knot at
    /// or before `t` (0 before the first knot).
    fn segment(&self, t: f64) -> usize {
        self.t.partition_point(|&tj| tj <= t).saturating_sub(1)
    }

    /// Slope of segment `j`; 0 for the last knot (no segment after it).
    fn slope(&self, belt: Belt, j: usize) -> f64 {
        if j + 1 >= self.t.len() {
            return 0.0;
        }
        let v = &self.v[belt.index()];
        (v[j + 1] - v[j]) / (self.t[j + 1] - self.t[j])
    }

    /// Slope used for extrapolation/interpolation around segment `j`: the
    /// nearest segment's (docs/model.md §1: linear extrapolation of the nearest
    /// segment outside the knots).
    fn interp_slope(&self, belt: Belt, j: usize) -> f64 {
        let n = self.t.len();
        if n < 2 {
            return 0.0;
        }
        self.slope(belt, j.min(n - 2))
    }

    /// Belt speed `v_k(t)`: linear interpolation between knots, linear
    /// extrapolation of the nearest segment outside them (docs/model.md §1).
    pub fn speed(&self, belt: Belt, t: f64) -> f64 {
        self.line(belt.index(), self.line_segment(t), t)
    }

    /// The knot whose line gives the speed at `t`: its segment's, the
    /// nearest segment's outside the knots.
    fn line_segment(&self, t: f64) -> usize {
        self.segment(t).min(self.t.len().saturating_sub(2))
    }

    /// Belt `b`'s speed at `t` on the line through knot `j`.
    fn line(&self, b: usize, j: usize, t: f64) -> f64 {
        self.v[b][j] + self.slopes[b][j] * (t - self.t[j])
    }

    /// Both belts' speeds at `t`, `[v_1(t), v_2(t)]` ([`Schedule::speed`]
    /// of each, the knot search done once).
    pub fn speeds_at(&self, t: f64) -> [f64; 2] {
        let j = self.line_segment(t);
        [0, 1].map(|b| self.line(b, j, t))
    }

    /// Belt acceleration `a_k(t)`: the slope of the segment `[t_j, t_{j+1})`
    /// containing `t`, and 0 at and after the last knot (docs/model.md §1).
    pub fn acceleration(&self, belt: Belt, t: f64) -> f64 {
        self.piece_at(belt, t).0
    }

    /// The first knot time strictly after `t`, if any: where the
    /// acceleration may change.
    pub fn next_knot_after(&self, t: f64) -> Option<f64> {
        let i = self.t.partition_point(|&tj| tj <= t);
        self.t.get(i).copied()
    }

    /// `(acceleration(belt, t), next_knot_after(t))` from one knot search:
    /// the piece of the schedule a stance segment starting at `t` is on.
    pub fn piece_at(&self, belt: Belt, t: f64) -> (f64, Option<f64>) {
        // `i` is the index of the first knot after `t`: segment(t) + 1.
        let i = self.t.partition_point(|&tj| tj <= t);
        let a = if t < self.t[0] { self.interp_slope(belt, 0) } else { self.slope(belt, i.saturating_sub(1)) };
        (a, self.t.get(i).copied())
    }

    /// `∫_{t0}^{t1} v_k(t) dt`, exact for the piecewise-linear speed.
    ///
    /// One knot search for the whole interval: the trapezoid of each piece
    /// takes [`Schedule::speed`]'s line at both of its ends, the segments
    /// followed from the knot after `t0` on.
    pub fn displacement(&self, belt: Belt, t0: f64, t1: f64) -> f64 {
        let (b, last_line) = (belt.index(), self.t.len().saturating_sub(2));
        // `next` is the index of the first knot after `a`: segment(a) + 1.
        let mut next = self.t.partition_point(|&tj| tj <= t0);
        let mut total = 0.0;
        let mut a = t0;
        while a < t1 {
            let knot = self.t.get(next).copied();
            let end = match knot {
                Some(k) if k < t1 => k,
                _ => t1,
            };
            // The first knot after `end`: the same, unless `end` is that knot.
            let next_end = if knot.is_some_and(|k| end >= k) { next + 1 } else { next };
            let (ja, jb) = (next.saturating_sub(1).min(last_line), next_end.saturating_sub(1).min(last_line));
            total += 0.5 * (self.line(b, ja, a) + self.line(b, jb, end)) * (end - a);
            a = end;
            next = next_end;
        }
        total
    }
}

/// One phase of a protocol: a duration in seconds and the two belt speeds
/// (docs/model.md §1), plus per-phase switches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    /// Duration in seconds (includes the ramp into this phase).
    pub duration: f64,
    /// Belt 1 speed (non-dimensional, negative: the belt moves backwards).
    pub belt1: f64,
    /// Belt 2 speed.
    pub belt2: f64,
    /// Ramp into this phase in seconds, if not the protocol's transition time.
    pub ramp: Option<f64>,
}

/// Converts phases and a transition time (both in seconds) into knots, as
/// docs/model.md §1 states: `(0, s_1), (c_1, s_1), (c_1 + tr, s_2), (c_2, s_2), …`,
/// all times divided by `TAU`. A phase's own `ramp` replaces `tr` for the
/// ramp into it (a gradual protocol).
pub fn knots_from_phases(phases: &[Phase], transition_s: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut t, mut v1, mut v2) = (Vec::new(), Vec::new(), Vec::new());
    let mut c = 0.0;
    for (i, ph) in phases.iter().enumerate() {
        let start = if i == 0 { 0.0 } else { c + ph.ramp.unwrap_or(transition_s) };
        t.push(start / TAU);
        v1.push(ph.belt1);
        v2.push(ph.belt2);
        c += ph.duration;
        t.push(c / TAU);
        v1.push(ph.belt1);
        v2.push(ph.belt2);
    }
    (t, v1, v2)
}

/// The run-length rule of docs/model.md §1: `steps = round(t_last / 1.7 / 100) * 100`
/// (half away from zero, as MATLAB's `round`), `strides = floor(steps / 2)`.
pub fn run_length_strides(t_last: f64) -> usize {
    let steps = (t_last / 1.7 / 100.0).round() * 100.0;
    (steps / 2.0).floor().max(0.0) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    fn three_knots() -> Schedule {
        Schedule::new(vec![0.0, 10.0, 20.0], vec![-0.35, -0.35, -0.55], vec![-0.35, -0.25, -0.25]).unwrap()
    }

    #[test]
    fn speed_at_and_between_knots() {
        let s = three_knots();
        assert_eq!(s.speed(Belt::One, 0.0), -0.35);
        assert_eq!(s.speed(Belt::One, 10.0), -0.35);
        assert!((s.speed(Belt::One, 15.0) - -0.45).abs() < 1e-15);
        assert!((s.speed(Belt::One, 20.0) - -0.55).abs() < 1e-15);
        assert!((s.speed(Belt::Two, 5.0) - -0.30).abs() < 1e-15);
        // Beyond the last knot: linear extrapolation of the last segment.
        assert!((s.speed(Belt::One, 30.0) - -0.75).abs() < 1e-15);
    }

    #[test]
    fn acceleration_is_the_slope_of_the_segment_starting_at_a_knot() {
        let s = three_knots();
        assert_eq!(s.acceleration(Belt::One, 5.0), 0.0);
        assert!((s.acceleration(Belt::One, 10.0) - -0.02).abs() < 1e-15);
        assert!((s.acceleration(Belt::Two, 9.999) - 0.01).abs() < 1e-15);
        assert_eq!(s.acceleration(Belt::Two, 10.0), 0.0);
        // At and after the last knot: 0.
        assert_eq!(s.acceleration(Belt::One, 20.0), 0.0);
        assert_eq!(s.acceleration(Belt::One, 25.0), 0.0);
        assert_eq!(s.next_knot_after(10.0), Some(20.0));
        assert_eq!(s.next_knot_after(9.0), Some(10.0));
        assert_eq!(s.next_knot_after(20.0), None);
    }

    #[test]
    fn piece_at_is_the_segments_slope_and_the_next_knot() {
        let s = three_knots();
        for i in -4..=120 {
            let t = i as f64 * 0.25;
            for belt in [Belt::One, Belt::Two] {
                // The rule of docs/model.md §1.1, spelled out with `segment`.
                let slope = if t < 0.0 { s.interp_slope(belt, 0) } else { s.slope(belt, s.segment(t)) };
                let (a, k) = s.piece_at(belt, t);
                assert_eq!((a.to_bits(), k), (slope.to_bits(), s.next_knot_after(t)), "{t}");
            }
        }
    }

    #[test]
    fn displacement_integrates_the_piecewise_linear_speed() {
        let s = three_knots();
        // belt 1: flat -0.35 for 5 units, then the ramp from -0.35 to -0.45 over 5.
        let d = s.displacement(Belt::One, 5.0, 15.0);
        assert!((d - (-0.35 * 5.0 - 0.40 * 5.0)).abs() < 1e-14, "{d}");
    }

    /// The trapezoids of [`Schedule::speed`], a knot search at each end:
    /// what `displacement` must equal bit for bit.
    fn displacement_by_speeds(s: &Schedule, belt: Belt, t0: f64, t1: f64) -> f64 {
        let mut total = 0.0;
        let mut a = t0;
        while a < t1 {
            let b = match s.next_knot_after(a) {
                Some(k) if k < t1 => k,
                _ => t1,
            };
            total += 0.5 * (s.speed(belt, a) + s.speed(belt, b)) * (b - a);
            a = b;
        }
        total
    }

    #[test]
    fn displacement_is_the_trapezoids_of_speed_bit_for_bit() {
        let ramps =
            Schedule::new(vec![0.0, 1.0, 3.3, 7.0], vec![-0.3, -0.3, -0.5, -0.45], vec![-0.3, -0.2, -0.2, -0.7])
                .unwrap();
        for s in [three_knots(), ramps, Schedule::constant(-0.35, -0.5)] {
            // Ends on knots, between them, before the first and past the last.
            let mut ends: Vec<f64> = s.times().to_vec();
            ends.extend((0..=60).map(|i| i as f64 * 0.537));
            for &t0 in &ends {
                for &t1 in &ends {
                    for belt in [Belt::One, Belt::Two] {
                        let (fast, slow) = (s.displacement(belt, t0, t1), displacement_by_speeds(&s, belt, t0, t1));
                        assert_eq!(fast.to_bits(), slow.to_bits(), "{belt:?} {t0} {t1}");
                    }
                }
            }
        }
    }

    #[test]
    fn bad_knots_are_rejected() {
        assert!(matches!(
            Schedule::new(vec![0.0, 1.0, 1.0], vec![0.0; 3], vec![0.0; 3]),
            Err(ScheduleError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(Schedule::new(vec![0.0], vec![0.0, 1.0], vec![0.0]), Err(ScheduleError::Lengths { .. })));
        assert!(matches!(Schedule::new(vec![1.0], vec![0.0], vec![0.0]), Err(ScheduleError::FirstNotZero(_))));
    }

    #[test]
    fn classic_split_runs_3950_strides() {
        let m = 60.0;
        let phases = [
            Phase { duration: 9.0 * m, belt1: -0.375, belt2: -0.375, ramp: None },
            Phase { duration: 1.0 * m, belt1: -0.375, belt2: -0.375, ramp: None },
            Phase { duration: 30.0 * m, belt1: -0.5, belt2: -0.25, ramp: None },
            Phase { duration: 30.0 * m, belt1: -0.375, belt2: -0.375, ramp: None },
        ];
        let (t, _, _) = knots_from_phases(&phases, 10.0);
        assert_eq!(t.len(), 8);
        assert!((t[4] - (600.0 + 10.0) / TAU).abs() < 1e-12);
        assert_eq!(run_length_strides(*t.last().unwrap()), 3950);
    }
}
