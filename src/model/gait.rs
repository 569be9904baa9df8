//! The gait metrics of one stride (docs/model.md §8): step lengths, stance
//! times, and step length and step time asymmetry.

use super::schedule::Belt;
use super::step::StrideOutcome;

/// The §8 metrics of one stride, odd step first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrideGait {
    /// Step length `D = 2 sin(theta_end)` of each step (the landing leg's).
    pub step_length: [f64; 2],
    /// Stance time of each step: its push-off time minus the previous
    /// push-off time (NaN for the first step of a walk).
    pub stance_time: [f64; 2],
    /// `(D_fast - D_slow) / (D_fast + D_slow)`.
    pub step_length_asymmetry: f64,
    /// `(T_slow - T_fast) / (T_slow + T_fast)`.
    pub step_time_asymmetry: f64,
}

impl StrideGait {
    /// The metrics of `stride`, whose previous push-off was at
    /// `last_pushoff` (NaN before the first stride), with `fast` the fast belt.
    pub fn of(stride: &StrideOutcome, last_pushoff: f64, fast: Belt) -> Self {
        let stance_time = [stride.odd.t_pushoff - last_pushoff, stride.even.t_pushoff - stride.odd.t_pushoff];
        let step_length = [stride.odd.step_length, stride.even.step_length];
        let (step_length_asymmetry, step_time_asymmetry) = asymmetries(fast, step_length, stance_time);
        StrideGait { step_length, stance_time, step_length_asymmetry, step_time_asymmetry }
    }
}

/// Step length and step time asymmetry (docs/model.md §8), from the odd and
/// even step's lengths and stance times. With belt 1 fast the odd step lands
/// on the slow belt (`D_slow`) while its stance is on the fast belt
/// (`T_fast`); the even step gives `D_fast` and `T_slow`. With belt 2 fast
/// the roles swap.
pub fn asymmetries(fast: Belt, step_length: [f64; 2], stance_time: [f64; 2]) -> (f64, f64) {
    let (d_fast, d_slow, t_fast, t_slow) = match fast {
        Belt::One => (step_length[1], step_length[0], stance_time[0], stance_time[1]),
        Belt::Two => (step_length[0], step_length[1], stance_time[1], stance_time[0]),
    };
    ((d_fast - d_slow) / (d_fast + d_slow), (t_slow - t_fast) / (t_slow + t_fast))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asymmetry_signs() {
        // Belt 1 fast: a longer even step (landing on the fast belt) is positive.
        let (sla, sta) = asymmetries(Belt::One, [0.6, 0.7], [0.9, 1.1]);
        assert!((sla - 0.1 / 1.3).abs() < 1e-15);
        assert!((sta - 0.2 / 2.0).abs() < 1e-15);
        let (sla2, sta2) = asymmetries(Belt::Two, [0.7, 0.6], [1.1, 0.9]);
        assert!((sla2 - sla).abs() < 1e-15 && (sta2 - sta).abs() < 1e-15);
    }
}
