//! The stance phase of one half step (docs/model.md §3), solved in closed form as
//! docs/model.md §11 describes, with the falls of docs/model.md §9.2.
//!
//! Between knots of the belt schedule the stance belt's acceleration `a` is
//! constant and `theta'' = sin(theta) - a cos(theta) + tau_exo(theta)` is a
//! conservative pendulum: with `R = sqrt(1 + a^2)`, `phi = atan(a)`,
//! `psi = theta - phi`,
//!
//! ```text
//! theta_dot^2 = w0^2 + 4 R sin((psi + psi0)/2) sin((psi - psi0)/2) + 2 (W(theta) - W(theta0))
//! ```
//!
//! where `W` is the exoskeleton's work. The state at an event angle is
//! therefore exact. Without torque the time to reach an angle is an
//! incomplete elliptic integral of the first kind, evaluated with Carlson's
//! `R_F` to rounding error; with torque it is a Gauss–Legendre quadrature of
//! `1 / theta_dot(theta)` between the torque's kinks, converged to 1e-15. A
//! half step that crosses a knot (or the exoskeleton's start time) is split
//! there: the angle at the knot time is found by inverting the time integral
//! (safeguarded Newton).
//!
//! Why not a general-purpose ODE integrator: the events are angles, so a
//! closed form needs no event location at all, is exact where a Runge–Kutta
//! method is accurate to its tolerance, and costs a few `R_F` evaluations per
//! half step (tens of nanoseconds) where an adaptive 8th-order method at
//! 1e-12 needs hundreds of right-hand-side evaluations.

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

use super::exo::{Exoskeleton, PeriodicExo};
use super::ode;
use super::schedule::{Belt, Schedule};
use super::switches::PhaseSwitches;
use crate::math;
use crate::numerics::{carlson_rf, integrate};

/// Why a stance phase fell (docs/model.md §9.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FallKind {
    /// No event within the horizon (30 time units) of the stance's start.
    NoEvent,
    /// theta left (-pi/2, pi/2): the body would be at or below the foot.
    BelowFoot,
    /// theta_dot became <= 0 before the event: the pendulum stopped or turned back.
    Stopped,
    /// A number became NaN or infinite.
    NonFinite,
}

impl FallKind {
    /// A short phrase for messages and tables.
    pub fn describe(self) -> &'static str {
        match self {
            FallKind::NoEvent => "no event within the horizon",
            FallKind::BelowFoot => "body at or below the foot",
            FallKind::Stopped => "pendulum stopped or turned back",
            FallKind::NonFinite => "non-finite numbers",
        }
    }
}

impl std::fmt::Display for FallKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.describe())
    }
}

/// A stance phase that fell: the reason, and where and when it was detected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceFall {
    pub kind: FallKind,
    /// Model time at which the fall is detected.
    pub t: f64,
    /// Stance angle then.
    pub theta: f64,
}

/// The state at the event that ends a stance phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceEnd {
    /// Event time.
    pub t: f64,
    /// Stance angle at the event (the event angle itself).
    pub theta: f64,
    /// Angular rate at the event.
    pub theta_dot: f64,
}

/// The torques on the stance leg besides gravity and the belt's
/// acceleration (docs/model.md §7), and when they act.
#[derive(Debug, Clone, Copy)]
pub struct Torques<'a> {
    /// The state-dependent exoskeleton (acts for t > its start time).
    pub exo: &'a Exoskeleton,
    /// The time-periodic exoskeleton.
    pub periodic: &'a PeriodicExo,
    /// Phases that switch the exoskeletons on (if any do).
    pub switches: &'a PhaseSwitches,
}

impl Torques<'_> {
    /// The state-dependent torque acts on the segment starting at `t`.
    fn state_on(&self, t: f64) -> bool {
        self.exo.is_on() && t >= self.exo.start_time && self.switches.exo_allowed(t)
    }

    /// The periodic torque acts on the segment starting at `t`.
    fn periodic_on(&self, t: f64) -> bool {
        self.periodic.is_on() && t >= self.periodic.start_time && self.switches.exo_allowed(t)
    }

    /// The first time after `t` at which either torque may switch.
    fn next_change_after(&self, t: f64) -> Option<f64> {
        let mut next: Option<f64> = None;
        let mut consider = |b: f64| {
            if b > t {
                next = Some(next.map_or(b, |n| n.min(b)));
            }
        };
        if self.exo.is_on() {
            consider(self.exo.start_time);
        }
        if self.periodic.is_on() {
            consider(self.periodic.start_time);
            if t >= self.periodic.start_time && self.periodic.width < 1.0 {
                consider(self.periodic.next_edge_after(t));
            }
        }
        if (self.exo.is_on() || self.periodic.is_on())
            && let Some(b) = self.switches.next_exo_change_after(t)
        {
            consider(b);
        }
        next
    }
}

/// One stance phase to solve: the belt whose acceleration drives the
/// pendulum, the torques, and the horizon (docs/model.md §3).
#[derive(Debug, Clone, Copy)]
pub struct Stance<'a> {
    pub schedule: &'a Schedule,
    pub belt: Belt,
    pub torques: Torques<'a>,
    /// Longest stance before it counts as a fall (`NoEvent`).
    pub horizon: f64,
}

/// Tolerance of the quadrature of the time integral (absolute, model time).
const QUAD_TOL: f64 = 1e-15;

impl Stance<'_> {
    /// Integrates `theta'' = sin(theta) - a(t) cos(theta) + tau_exo(theta, t)`
    /// from `(theta0, theta_dot0)` at `t0` until theta crosses
    /// `theta_event` upwards, or reports the fall that happens first.
    pub fn solve(&self, t0: f64, theta0: f64, theta_dot0: f64, theta_event: f64) -> Result<StanceEnd, StanceFall> {
        let fall = |kind, t, theta| Err(StanceFall { kind, t, theta });
        if !(t0.is_finite() && theta0.is_finite() && theta_dot0.is_finite() && theta_event.is_finite()) {
            return fall(FallKind::NonFinite, t0, theta0);
        }
        if theta0.abs() >= FRAC_PI_2 {
            return fall(FallKind::BelowFoot, t0, theta0);
        }
        if theta_dot0 <= 0.0 {
            return fall(FallKind::Stopped, t0, theta0);
        }
        // An event angle at or behind the start is never crossed upwards by a
        // pendulum moving forward: it goes on until it reaches the ground
        // (pi/2) or stops, and that is how it falls.
        let behind = theta_event <= theta0;
        let target = if behind { FRAC_PI_2 } else { theta_event };
        let t_max = t0 + self.horizon;
        let (mut t, mut theta, mut w_sq) = (t0, theta0, theta_dot0 * theta_dot0);
        loop {
            let mut seg_end = t_max;
            let (a, next_knot) = self.schedule.piece_at(self.belt, t);
            if let Some(k) = next_knot {
                seg_end = seg_end.min(k);
            }
            if let Some(b) = self.torques.next_change_after(t) {
                seg_end = seg_end.min(b);
            }
            let torque = self.torques.state_on(t).then_some(self.torques.exo);
            if self.torques.periodic_on(t) {
                // Time-dependent torque: numerical integration of this segment.
                let ((r, phi), periodic) = (incline(a), self.torques.periodic);
                let accel = |time: f64, th: f64| {
                    r * math::sin(th - phi) + torque.map_or(0.0, |e| e.torque(th)) + periodic.torque(time)
                };
                match ode::to_angle(accel, t, theta, w_sq.sqrt(), target, seg_end) {
                    ode::Outcome::Event { t: te, w } if !behind => {
                        return Ok(StanceEnd { t: te, theta: target, theta_dot: w });
                    }
                    ode::Outcome::Event { t: te, .. } => return fall(FallKind::BelowFoot, te, target),
                    ode::Outcome::Stopped { t: ts, theta: th } => return fall(FallKind::Stopped, ts, th),
                    ode::Outcome::LeftRange { t: ts, theta: th } => return fall(FallKind::BelowFoot, ts, th),
                    ode::Outcome::NonFinite { t: ts } => return fall(FallKind::NonFinite, ts, theta),
                    ode::Outcome::End { theta: th, w } => {
                        if seg_end >= t_max {
                            return fall(FallKind::NoEvent, t_max, th);
                        }
                        theta = th;
                        w_sq = w * w;
                        t = seg_end;
                        continue;
                    }
                }
            }
            let seg = Pendulum::new(a, torque, theta, w_sq);
            let stop = seg.first_stop(theta, target);
            let limit = stop.unwrap_or(target);
            let (t_limit, w_limit) = seg.time_and_w_sq(limit, stop.is_some());
            if !t_limit.is_finite() {
                return fall(FallKind::NonFinite, t, theta);
            }
            let remaining = seg_end - t;
            if t_limit <= remaining {
                let t_event = t + t_limit;
                if stop.is_some() {
                    return fall(FallKind::Stopped, t_event, limit);
                }
                if behind {
                    return fall(FallKind::BelowFoot, t_event, limit);
                }
                // Here `limit` is `target`: its `theta_dot^2`, found on the way.
                let w_end = w_limit.unwrap_or_else(|| seg.w_sq(target));
                if !(w_end > 0.0) {
                    return fall(FallKind::Stopped, t_event, target);
                }
                return Ok(StanceEnd { t: t_event, theta: target, theta_dot: w_end.sqrt() });
            }
            if seg_end >= t_max {
                return fall(FallKind::NoEvent, t_max, theta);
            }
            let next = seg.angle_after(remaining, limit, t_limit);
            w_sq = seg.w_sq(next);
            theta = next;
            t = seg_end;
            if !(theta.is_finite() && w_sq.is_finite()) {
                return fall(FallKind::NonFinite, t, theta);
            }
            if w_sq <= 0.0 {
                return fall(FallKind::Stopped, t, theta);
            }
        }
    }
}

/// The pendulum of one segment with constant belt acceleration, from a
/// given start angle and rate (docs/model.md §11).
struct Pendulum<'a> {
    r: f64,
    phi: f64,
    torque: Option<&'a Exoskeleton>,
    theta0: f64,
    w0_sq: f64,
    work0: f64,
    /// `theta_dot^2` at `psi = 0` (the top) without torque:
    /// `w0^2 - 4 R sin^2(psi0 / 2)`.
    alpha: f64,
}

impl<'a> Pendulum<'a> {
    fn new(a: f64, torque: Option<&'a Exoskeleton>, theta0: f64, w0_sq: f64) -> Self {
        let (r, phi) = incline(a);
        let s = math::sin((theta0 - phi) / 2.0);
        Pendulum {
            r,
            phi,
            torque,
            theta0,
            w0_sq,
            work0: torque.map_or(0.0, |e| e.work(theta0)),
            alpha: w0_sq - 4.0 * r * s * s,
        }
    }

    /// `theta_dot^2` at `theta`, from the first integral.
    fn w_sq(&self, theta: f64) -> f64 {
        let (psi, psi0) = (theta - self.phi, self.theta0 - self.phi);
        let mut w = self.w0_sq + 4.0 * self.r * math::sin((psi + psi0) / 2.0) * math::sin((psi - psi0) / 2.0);
        if let Some(e) = self.torque {
            w += 2.0 * (e.work(theta) - self.work0);
        }
        w
    }

    /// `theta''` at `theta`: the derivative of `theta_dot^2 / 2`.
    fn accel(&self, theta: f64) -> f64 {
        self.r * math::sin(theta - self.phi) + self.torque.map_or(0.0, |e| e.torque(theta))
    }

    /// The first angle in `(a, b]` where `theta_dot^2 <= 0`, if any.
    fn first_stop(&self, a: f64, b: f64) -> Option<f64> {
        match self.torque {
            None => self.first_stop_free(a, b),
            Some(e) => self.first_stop_torque(e, a, b),
        }
    }

    fn first_stop_free(&self, a: f64, b: f64) -> Option<f64> {
        let (psi_a, psi_b) = (a - self.phi, b - self.phi);
        if psi_a >= 0.0 {
            return None; // downhill from the top: theta_dot only grows
        }
        let min = if psi_b >= 0.0 { self.alpha } else { self.w_sq(b) };
        if min > 0.0 {
            return None;
        }
        let beta = 4.0 * self.r;
        let s = (-self.alpha / beta).clamp(0.0, 1.0).sqrt();
        Some((self.phi - 2.0 * math::asin(s)).clamp(a, b))
    }

    fn first_stop_torque(&self, e: &Exoskeleton, a: f64, b: f64) -> Option<f64> {
        const SAMPLES: usize = 8;
        let mut prev = a;
        for (l, r) in pieces(e, a, b) {
            // theta_dot^2 is monotone between consecutive zeros of theta''.
            let mut candidates = Vec::with_capacity(4);
            let mut x0 = l;
            let mut f0 = self.accel(l);
            for i in 1..=SAMPLES {
                let x1 = if i == SAMPLES { r } else { l + (r - l) * i as f64 / SAMPLES as f64 };
                let f1 = self.accel(x1);
                if f0 * f1 < 0.0 {
                    candidates.push(bisect(|x| self.accel(x), x0, x1, f0 < 0.0));
                }
                x0 = x1;
                f0 = f1;
            }
            candidates.push(r);
            for c in candidates {
                if self.w_sq(c) <= 0.0 {
                    // The zero of theta_dot^2 lies in (prev, c], where it is monotone decreasing.
                    return Some(bisect(|x| self.w_sq(x), prev, c, false));
                }
                prev = c;
            }
        }
        None
    }

    /// Time from `theta0` to `theta`; `stop` says `theta_dot = 0` there.
    fn time_to(&self, theta: f64, stop: bool) -> f64 {
        self.time_and_w_sq(theta, stop).0
    }

    /// [`Pendulum::time_to`], and `theta_dot^2` at `theta` where the time
    /// needed it ([`Pendulum::w_sq`], the same bits; not where `stop`).
    fn time_and_w_sq(&self, theta: f64, stop: bool) -> (f64, Option<f64>) {
        match self.torque {
            None => self.time_free(theta, stop),
            Some(e) => (self.time_torque(e, theta, stop), None),
        }
    }

    /// `∫ dpsi / sqrt(alpha + beta sin^2(psi/2))` by Carlson's `R_F`, and
    /// `theta_dot^2` at `theta` unless `stop`.
    fn time_free(&self, theta: f64, stop: bool) -> (f64, Option<f64>) {
        let beta = 4.0 * self.r;
        let ua = (self.theta0 - self.phi) / 2.0;
        let ub = (theta - self.phi) / 2.0;
        let wa = self.w0_sq;
        let w_theta = (!stop).then(|| self.w_sq(theta));
        let wb = w_theta.map_or(0.0, |w| w.max(0.0));
        let alpha = self.alpha;
        let through_top = ua < 0.0 && ub > 0.0;
        if through_top || (alpha > 0.0 && (ua == 0.0 || ub == 0.0)) {
            // Through the top: G(u) = sin u R_F(alpha cos^2 u, w^2(u), alpha).
            if alpha <= 0.0 {
                return (f64::NAN, w_theta);
            }
            let g = |u: f64, w: f64| {
                if u == 0.0 {
                    Some(0.0)
                } else {
                    let (sin_u, c) = math::sin_cos(u);
                    carlson_rf(alpha * c * c, w, alpha).map(|rf| sin_u * rf)
                }
            };
            let t = match (g(ub, wb), g(ua, wa)) {
                (Some(b), Some(a)) => 2.0 * (b - a),
                _ => f64::NAN,
            };
            (t, w_theta)
        } else {
            // One side of the top: K(u) = cos u R_F(gamma sin^2 u, w^2(u), gamma).
            let gamma = alpha + beta;
            let k = |u: f64, w: f64| {
                let (s, cos_u) = math::sin_cos(u);
                carlson_rf(gamma * s * s, w, gamma).map(|rf| cos_u * rf)
            };
            let t = match (k(ua, wa), k(ub, wb)) {
                (Some(a), Some(b)) if ua >= 0.0 => 2.0 * (a - b),
                (Some(a), Some(b)) => 2.0 * (b - a),
                _ => f64::NAN,
            };
            (t, w_theta)
        }
    }

    fn time_torque(&self, e: &Exoskeleton, theta: f64, stop: bool) -> f64 {
        let inv_w = |x: f64| 1.0 / self.w_sq(x).sqrt();
        let ps = pieces(e, self.theta0, theta);
        let n = ps.len();
        let mut total = 0.0;
        for (i, (l, r)) in ps.into_iter().enumerate() {
            if stop && i + 1 == n {
                // theta = r - s^2 removes the square-root singularity at the stop.
                // Near the stop theta_dot^2 ~ c s^2 with c = -2 theta''(r) > 0.
                let smax = (r - l).max(0.0).sqrt();
                let c = (-2.0 * self.accel(r)).max(f64::MIN_POSITIVE);
                let f = |s: f64| {
                    let w = self.w_sq(r - s * s);
                    if w > c * s * s * 1e-3 { 2.0 * s / w.sqrt() } else { 2.0 / c.sqrt() }
                };
                total += integrate(f, 0.0, smax, QUAD_TOL);
            } else {
                total += integrate(inv_w, l, r, QUAD_TOL);
            }
        }
        total
    }

    /// The angle reached `dt` after the start, knowing that `limit` is reached
    /// at `t_limit > dt`: safeguarded Newton on the time integral.
    fn angle_after(&self, dt: f64, limit: f64, t_limit: f64) -> f64 {
        let (mut lo, mut hi) = (self.theta0, limit);
        let mut x = self.theta0 + (limit - self.theta0) * (dt / t_limit);
        for _ in 0..100 {
            let f = self.time_to(x, false) - dt;
            if f > 0.0 {
                hi = x;
            } else {
                lo = x;
            }
            let w = self.w_sq(x).max(0.0).sqrt();
            let mut next = x - f * w;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - x).abs() <= 1e-16 * (1.0 + x.abs()) || hi - lo <= 1e-16 * (1.0 + x.abs()) {
                return next;
            }
            x = next;
        }
        x
    }
}

/// `(R, phi) = (sqrt(1 + a^2), atan(a))` of a belt acceleration `a`; on a
/// belt at constant speed (`a = ±0`, most segments) without calling
/// `hypot` and `atan`, whose results there are exactly `1` and `a`.
#[inline]
fn incline(a: f64) -> (f64, f64) {
    if a == 0.0 { (1.0, a) } else { (math::hypot(a, 1.0), math::atan(a)) }
}

/// `[a, b]` split at the exoskeleton's kinks.
fn pieces(e: &Exoskeleton, a: f64, b: f64) -> Vec<(f64, f64)> {
    let mut pts = vec![a];
    for k in e.kinks() {
        if k > a && k < b {
            pts.push(k);
        }
    }
    pts.push(b);
    pts.windows(2).map(|w| (w[0], w[1])).collect()
}

/// Bisection for the sign change of `f` on `[a, b]`; `rising` says `f(a) < 0`.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, rising: bool) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let negative = f(m) < 0.0;
        if negative == rising {
            a = m;
        } else {
            b = m;
        }
    }
    // For theta_dot^2 (falling to zero) return the last point before the zero.
    if rising { 0.5 * (a + b) } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NO_PULSE: PeriodicExo = PeriodicExo { magnitude: 0.0, period: 3.5, width: 0.2, center: 0.5, start_time: 0.0 };
    static NO_SWITCHES: PhaseSwitches = PhaseSwitches { windows: Vec::new() };

    fn stance<'a>(s: &'a Schedule, e: &'a Exoskeleton) -> Stance<'a> {
        let torques = Torques { exo: e, periodic: &NO_PULSE, switches: &NO_SWITCHES };
        Stance { schedule: s, belt: Belt::One, torques, horizon: 30.0 }
    }

    /// Classic RK4 on `theta'' = sin(theta) - a(t) cos(theta) + tau(theta)`
    /// from `t0` to `t1` in `n` equal steps; `accel(t)` is piecewise constant
    /// and `t1 - t0` must not straddle one of its jumps. An independent check:
    /// integrated to the event time the closed form predicts, the angle must
    /// land on the event angle.
    fn rk4(a: f64, e: &Exoskeleton, th0: f64, w0: f64, t0: f64, t1: f64, n: usize) -> (f64, f64) {
        rk4_with(|_, th: f64| th.sin() - a * th.cos() + e.torque(th), th0, w0, t0, t1, n)
    }

    /// Classic RK4 on `theta'' = f(t, theta)` from `t0` to `t1` in `n` steps.
    fn rk4_with(f: impl Fn(f64, f64) -> f64, th0: f64, w0: f64, t0: f64, t1: f64, n: usize) -> (f64, f64) {
        let h = (t1 - t0) / n as f64;
        let (mut th, mut w, mut t) = (th0, w0, t0);
        for _ in 0..n {
            let (k1t, k1w) = (w, f(t, th));
            let (k2t, k2w) = (w + 0.5 * h * k1w, f(t + 0.5 * h, th + 0.5 * h * k1t));
            let (k3t, k3w) = (w + 0.5 * h * k2w, f(t + 0.5 * h, th + 0.5 * h * k2t));
            let (k4t, k4w) = (w + h * k3w, f(t + h, th + h * k3t));
            th += h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
            w += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
            t += h;
        }
        (th, w)
    }

    /// The event time and state are right to 1e-11: the angle error at the
    /// predicted time divided by the rate is the time error.
    fn assert_event(end: &StanceEnd, th: f64, w: f64) {
        let dt = (th - end.theta).abs() / end.theta_dot;
        assert!(dt < 1e-11, "event time off by {dt:e}");
        assert!((w - end.theta_dot).abs() < 1e-11, "rate off by {:e}", (w - end.theta_dot).abs());
    }

    const STEPS: usize = 40_000;

    #[test]
    fn incline_at_zero_is_hypot_and_atan_bit_for_bit() {
        for a in [0.0, -0.0] {
            let (r, phi) = incline(a);
            assert_eq!((r.to_bits(), phi.to_bits()), (math::hypot(a, 1.0).to_bits(), math::atan(a).to_bits()));
        }
        assert_eq!(incline(0.5), (math::hypot(0.5, 1.0), math::atan(0.5)));
    }

    #[test]
    fn flat_belt_first_half_is_exact() {
        let s = Schedule::constant(-0.35, -0.35);
        let e = Exoskeleton::default();
        let end = stance(&s, &e).solve(0.0, 0.0, 0.31, 0.33).unwrap();
        let (th, w) = rk4(0.0, &e, 0.0, 0.31, 0.0, end.t, STEPS);
        assert_event(&end, th, w);
        // Energy: theta_dot^2/2 + cos(theta) is conserved.
        let e0 = 0.31f64.powi(2) / 2.0 + 1.0;
        assert!((end.theta_dot.powi(2) / 2.0 + 0.33f64.cos() - e0).abs() < 1e-15);
    }

    #[test]
    fn uphill_second_half_on_an_accelerating_belt_is_exact() {
        let e = Exoskeleton::default();
        // Constant acceleration 0.01 for the whole stance (one segment).
        let s = Schedule::new(vec![0.0, 100.0], vec![-0.35, 0.65], vec![-0.35, -0.35]).unwrap();
        let end = stance(&s, &e).solve(10.0, -0.3, 0.4, 0.0).unwrap();
        let (th, w) = rk4(0.01, &e, -0.3, 0.4, 10.0, end.t, STEPS);
        assert_event(&end, th, w);
    }

    #[test]
    fn exoskeleton_torque_is_exact() {
        let s = Schedule::constant(-0.35, -0.35);
        for mag in [0.2, -0.2] {
            let e = Exoskeleton { magnitude: mag, ..Default::default() };
            let end = stance(&s, &e).solve(0.0, 0.0, 0.33, 0.34).unwrap();
            let (th, w) = rk4(0.0, &e, 0.0, 0.33, 0.0, end.t, 4 * STEPS);
            assert_event(&end, th, w);
        }
    }

    #[test]
    fn crossing_a_knot_splits_the_stance_exactly() {
        // Belt 1 starts to accelerate at t = 0.5, inside the stance.
        let s = Schedule::new(vec![0.0, 0.5, 100.0], vec![-0.35, -0.35, -10.0], vec![-0.35; 3]).unwrap();
        let e = Exoskeleton::default();
        let end = stance(&s, &e).solve(0.0, 0.0, 0.31, 0.33).unwrap();
        let a = (-10.0 + 0.35) / 99.5;
        let (th, w) = rk4(0.0, &e, 0.0, 0.31, 0.0, 0.5, STEPS);
        let (th, w) = rk4(a, &e, th, w, 0.5, end.t, STEPS);
        assert_event(&end, th, w);
        // The same with the exoskeleton on: quadrature and a knot.
        let e = Exoskeleton { magnitude: 0.2, ..Default::default() };
        let end = stance(&s, &e).solve(0.0, 0.0, 0.31, 0.33).unwrap();
        let (th, w) = rk4(0.0, &e, 0.0, 0.31, 0.0, 0.5, 4 * STEPS);
        let (th, w) = rk4(a, &e, th, w, 0.5, end.t, 4 * STEPS);
        assert_event(&end, th, w);
    }

    #[test]
    fn a_periodic_pulse_is_integrated_numerically_and_exactly() {
        // Check the numerical path two ways: with a pulse of zero width it
        // must agree with the closed form; with a real pulse, with RK4.
        let s = Schedule::new(vec![0.0, 0.5, 100.0], vec![-0.35, -0.35, -10.0], vec![-0.35; 3]).unwrap();
        let e = Exoskeleton::default();
        let closed = stance(&s, &e).solve(0.0, 0.0, 0.31, 0.33).unwrap();
        let off = PeriodicExo { magnitude: 1e-300, width: 1e-9, ..NO_PULSE };
        let st = Stance { torques: Torques { exo: &e, periodic: &off, switches: &NO_SWITCHES }, ..stance(&s, &e) };
        let numeric = st.solve(0.0, 0.0, 0.31, 0.33).unwrap();
        assert!((numeric.t - closed.t).abs() < 1e-11, "{} vs {}", numeric.t, closed.t);
        assert!((numeric.theta_dot - closed.theta_dot).abs() < 1e-11);
        // A pulse on a flat belt, against RK4 with the time-dependent torque.
        let flat = Schedule::constant(-0.35, -0.35);
        let pulse = PeriodicExo { magnitude: 0.05, period: 1.0, width: 0.5, center: 0.5, start_time: 0.0 };
        let st = Stance { torques: Torques { exo: &e, periodic: &pulse, switches: &NO_SWITCHES }, ..stance(&flat, &e) };
        let end = st.solve(0.0, 0.0, 0.31, 0.33).unwrap();
        let (th, w) = rk4_with(|t, th: f64| th.sin() + pulse.torque(t), 0.0, 0.31, 0.0, end.t, 200_000);
        assert_event(&end, th, w);
        assert!((end.t - closed.t).abs() > 1e-3, "the pulse changed the stance");
    }

    #[test]
    fn falls_are_detected() {
        let s = Schedule::constant(-0.35, -0.35);
        let e = Exoskeleton::default();
        let st = stance(&s, &e);
        // Too slow to get over the top: stops and turns back.
        let f = st.solve(0.0, -0.3, 0.2, 0.0).unwrap_err();
        assert_eq!(f.kind, FallKind::Stopped);
        assert!(f.theta < 0.0 && f.theta > -0.3);
        // Event behind the body: it goes on to the ground.
        assert_eq!(st.solve(0.0, 0.0, 0.3, -0.1).unwrap_err().kind, FallKind::BelowFoot);
        // Barely moving at the top: takes longer than the horizon
        // (asinh(0.3 / 1e-14) ~ 31.7 time units).
        assert_eq!(st.solve(0.0, 0.0, 1e-14, 0.3).unwrap_err().kind, FallKind::NoEvent);
        assert!(st.solve(0.0, 0.0, 1e-12, 0.3).is_ok());
        assert_eq!(st.solve(0.0, 0.0, f64::NAN, 0.3).unwrap_err().kind, FallKind::NonFinite);
        assert_eq!(st.solve(0.0, 0.0, 0.0, 0.3).unwrap_err().kind, FallKind::Stopped);
        assert_eq!(st.solve(0.0, 1.6, 0.3, 1.7).unwrap_err().kind, FallKind::BelowFoot);
    }

    #[test]
    fn resisting_torque_can_stop_the_pendulum() {
        let s = Schedule::constant(-0.35, -0.35);
        let e = Exoskeleton { magnitude: -0.5, ..Default::default() };
        let f = stance(&s, &e).solve(0.0, 0.0, 0.1, 0.33).unwrap_err();
        assert_eq!(f.kind, FallKind::Stopped);
        assert!(f.theta > 0.1 && f.theta < 0.33, "{}", f.theta);
    }
}
