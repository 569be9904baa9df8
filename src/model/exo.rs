//! The state-dependent exoskeleton torque of docs/model.md §7.

use serde::{Deserialize, Serialize};

use crate::math;
use crate::validate::{Checks, Invalid, Rule};

/// A triangular torque in the stance angle: with `phi = theta - start_angle`,
/// `tau = a phi / h` for `0 < phi < h`, `a (2 - phi / h)` for `h < phi < 2h`,
/// `a` at `phi = h`, else 0 (docs/model.md §7). It acts for `t > start_time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Exoskeleton {
    /// Peak torque `a` (+ assists, − resists); 0 turns the exoskeleton off.
    pub magnitude: f64,
    /// Half-width `h` of the triangle (radians).
    pub half_width: f64,
    /// Start angle `p0` (radians): the triangle peaks at `p0 + h`.
    pub start_angle: f64,
    /// Model time after which the torque acts.
    pub start_time: f64,
}

impl Default for Exoskeleton {
    /// The reference's shape (h = 0.1, p0 = 0.1) with the torque off.
    fn default() -> Self {
        Exoskeleton { magnitude: 0.0, half_width: 0.1, start_angle: 0.1, start_time: 0.0 }
    }
}

impl Exoskeleton {
    /// Checks the ranges; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.finite("magnitude", self.magnitude);
        c.positive("half_width", self.half_width);
        c.finite("start_angle", self.start_angle);
        c.finite("start_time", self.start_time);
        c.result()
    }

    /// Whether the torque is ever non-zero.
    pub fn is_on(&self) -> bool {
        self.magnitude != 0.0
    }

    /// `tau_exo(theta)` while acting (docs/model.md §7).
    pub fn torque(&self, theta: f64) -> f64 {
        let (a, h) = (self.magnitude, self.half_width);
        let phi = theta - self.start_angle;
        if phi > 0.0 && phi < h {
            a * phi / h
        } else if phi == h {
            a
        } else if phi > h && phi < 2.0 * h {
            a * (2.0 - phi / h)
        } else {
            0.0
        }
    }

    /// `∫_{-inf}^{theta} tau_exo`: the work the torque has done, so that
    /// `theta_dot^2 / 2 + cos theta + a_belt sin theta - work(theta)` is
    /// conserved while it acts (docs/model.md §11).
    pub fn work(&self, theta: f64) -> f64 {
        let (a, h) = (self.magnitude, self.half_width);
        let phi = theta - self.start_angle;
        if phi <= 0.0 {
            0.0
        } else if phi <= h {
            a * phi * phi / (2.0 * h)
        } else if phi < 2.0 * h {
            let q = 2.0 * h - phi;
            a * h - a * q * q / (2.0 * h)
        } else {
            a * h
        }
    }

    /// The angles where the torque has a kink: `p0`, `p0 + h`, `p0 + 2h`.
    pub fn kinks(&self) -> [f64; 3] {
        let (p0, h) = (self.start_angle, self.half_width);
        [p0, p0 + h, p0 + 2.0 * h]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_peaks_at_start_plus_half_width() {
        let e = Exoskeleton { magnitude: 0.2, ..Default::default() };
        assert_eq!(e.torque(0.05), 0.0);
        assert!((e.torque(0.15) - 0.1).abs() < 1e-15);
        assert_eq!(e.torque(0.2), 0.2);
        assert!((e.torque(0.25) - 0.1).abs() < 1e-15);
        assert_eq!(e.torque(0.35), 0.0);
    }

    #[test]
    fn work_is_the_integral_of_the_torque() {
        let e = Exoskeleton { magnitude: -0.2, half_width: 0.1, start_angle: 0.05, start_time: 0.0 };
        // Total area of the triangle: a h.
        assert!((e.work(1.0) - -0.02).abs() < 1e-15);
        // Midpoint rule on a fine grid.
        let n = 200_000;
        let (lo, hi) = (0.0, 0.3);
        let dx = (hi - lo) / n as f64;
        let mut sum = 0.0;
        for i in 0..n {
            sum += e.torque(lo + (i as f64 + 0.5) * dx) * dx;
        }
        assert!((e.work(hi) - e.work(lo) - sum).abs() < 1e-9);
        assert!((e.work(0.18) - e.work(0.0) - (e.work(0.18) - e.work(0.05))).abs() < 1e-15);
    }
}

/// The time-periodic exoskeleton of the seed paper (docs/model.md §7, which
/// gives no reference code; this shape is gaitsweep's): a smooth torque
/// pulse repeating with a fixed period. With the pulse clock
/// `phi(t) = frac((t - start_time) / period)` and `d` the circular distance
/// from `phi` to `center`,
///
/// ```text
/// tau(t) = magnitude * (1 + cos(2 pi d / width)) / 2   for |d| < width / 2, else 0
/// ```
///
/// a raised-cosine pulse lasting `width` of each period (C1-smooth), peaking
/// at `center`. It depends on time, not on the stance angle, so stance
/// phases under it are integrated numerically ([`super::ode`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PeriodicExo {
    /// Peak torque (+ pushes the body forward); 0 turns it off.
    pub magnitude: f64,
    /// Period in model time (a stride at speed 0.35 lasts about 3.53).
    pub period: f64,
    /// Duration of the pulse as a fraction of the period, in (0, 1].
    pub width: f64,
    /// Clock phase of the pulse's peak, in [0, 1).
    pub center: f64,
    /// Model time at which the pulse clock starts (and the torque acts).
    pub start_time: f64,
}

impl Default for PeriodicExo {
    fn default() -> Self {
        PeriodicExo { magnitude: 0.0, period: 3.5, width: 0.2, center: 0.5, start_time: 0.0 }
    }
}

impl PeriodicExo {
    /// Checks the ranges; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.finite("magnitude", self.magnitude);
        c.positive("period", self.period);
        let (w, m) = (self.width, self.center);
        c.require(w > 0.0 && w <= 1.0, "width", w, Rule::FractionOfPeriod);
        c.require((0.0..1.0).contains(&m), "center", m, Rule::PhaseOfPeriod);
        c.finite("start_time", self.start_time);
        c.result()
    }

    pub fn is_on(&self) -> bool {
        self.magnitude != 0.0
    }

    /// The pulse clock phase in [0, 1) at time `t`.
    pub fn phase(&self, t: f64) -> f64 {
        ((t - self.start_time) / self.period).rem_euclid(1.0)
    }

    /// The first time after `t` at which the pulse starts or ends (where the
    /// torque is not smooth): integration steps stop there.
    pub fn next_edge_after(&self, t: f64) -> f64 {
        let k = ((t - self.start_time) / self.period).floor();
        let mut best = f64::INFINITY;
        for cycle in [k - 1.0, k, k + 1.0] {
            for edge in [self.center - self.width / 2.0, self.center + self.width / 2.0] {
                let at = self.start_time + (cycle + edge) * self.period;
                if at > t && at < best {
                    best = at;
                }
            }
        }
        best
    }

    /// The torque at time `t` (while acting).
    pub fn torque(&self, t: f64) -> f64 {
        let mut d = (self.phase(t) - self.center).abs();
        d = d.min(1.0 - d);
        if d < self.width / 2.0 {
            self.magnitude * 0.5 * (1.0 + math::cos(std::f64::consts::TAU * d / self.width))
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod periodic_tests {
    use super::*;

    #[test]
    fn raised_cosine_pulse() {
        let p = PeriodicExo { magnitude: 0.1, period: 4.0, width: 0.25, center: 0.5, start_time: 1.0 };
        assert_eq!(p.torque(1.0 + 2.0), 0.1); // phase 0.5: the peak
        assert!((p.torque(1.0 + 2.0 + 0.25) - 0.05).abs() < 1e-15); // a quarter of the width away: half
        assert_eq!(p.torque(1.0 + 2.0 + 0.5), 0.0); // the edge
        assert_eq!(p.torque(1.0), 0.0);
        assert_eq!(p.torque(1.0 + 4.0 + 2.0), 0.1); // one period later
        assert!((p.phase(1.0 + 4.0 * 7.0 + 1.0) - 0.25).abs() < 1e-12);
    }
}
