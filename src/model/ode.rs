//! A Dormand–Prince 5(4) integrator for the stance pendulum when the torque
//! depends on time (the time-periodic exoskeleton of docs/model.md §7): no energy
//! integral exists then, so the closed form of [`super::stance`] does not
//! apply. Written for this 2-dimensional system (theta, theta_dot): adaptive
//! steps at tolerance 1e-12, and the event located by Newton on the step
//! size from the last accepted point (each iterate one Dormand–Prince step),
//! which is as accurate as a step.

use crate::math;

/// State `(theta, theta_dot)`.
pub type State = [f64; 2];

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// 5th-order weights (the last row of `A`: first same as last).
const B: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
/// 5th minus 4th order weights: the error estimate.
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

/// Relative and absolute tolerance of a step.
pub const TOLERANCE: f64 = 1e-12;

/// One Dormand–Prince step of size `h` for `theta'' = accel(t, theta)`:
/// the new state and the error estimate.
pub fn step(accel: &impl Fn(f64, f64) -> f64, t: f64, y: State, h: f64) -> (State, State) {
    let mut k = [[0.0; 2]; 7];
    for s in 0..7 {
        let mut yy = y;
        for (j, kj) in k.iter().enumerate().take(s) {
            yy[0] += h * A[s][j] * kj[0];
            yy[1] += h * A[s][j] * kj[1];
        }
        k[s] = [yy[1], accel(t + C[s] * h, yy[0])];
    }
    let mut out = y;
    let mut err = [0.0; 2];
    for s in 0..7 {
        out[0] += h * B[s] * k[s][0];
        out[1] += h * B[s] * k[s][1];
        err[0] += h * E[s] * k[s][0];
        err[1] += h * E[s] * k[s][1];
    }
    (out, err)
}

/// How an integration towards an event angle ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// `theta` reached the event angle at `t` with rate `w`.
    Event { t: f64, w: f64 },
    /// `t_end` reached first; the state there.
    End { theta: f64, w: f64 },
    /// `theta_dot` fell to <= 0 at about `t`.
    Stopped { t: f64, theta: f64 },
    /// `theta` left (-pi/2, pi/2).
    LeftRange { t: f64, theta: f64 },
    /// A number became non-finite.
    NonFinite { t: f64 },
}

/// Integrates from `(theta0, w0)` at `t0` until theta crosses
/// `theta_event` upwards or `t_end`, whichever comes first.
pub fn to_angle(
    accel: impl Fn(f64, f64) -> f64,
    t0: f64,
    theta0: f64,
    w0: f64,
    theta_event: f64,
    t_end: f64,
) -> Outcome {
    let mut t = t0;
    let mut y = [theta0, w0];
    let mut h = 1e-3f64.min(t_end - t0);
    let half_pi = std::f64::consts::FRAC_PI_2;
    while t < t_end {
        let last = t + h >= t_end;
        let hh = if last { t_end - t } else { h };
        let (ny, err) = step(&accel, t, y, hh);
        if !(ny[0].is_finite() && ny[1].is_finite()) {
            return Outcome::NonFinite { t };
        }
        let scale = |i: usize| TOLERANCE + TOLERANCE * y[i].abs().max(ny[i].abs());
        let e = (err[0] / scale(0)).abs().max((err[1] / scale(1)).abs());
        if e > 1.0 {
            h = hh * (0.9 * math::powf(e, -0.2)).max(0.2);
            continue;
        }
        if ny[0] >= theta_event && y[0] < theta_event {
            return locate(&accel, t, y, hh, theta_event);
        }
        if ny[1] <= 0.0 {
            return Outcome::Stopped { t: t + hh, theta: ny[0] };
        }
        if ny[0].abs() >= half_pi {
            return Outcome::LeftRange { t: t + hh, theta: ny[0] };
        }
        t = if last { t_end } else { t + hh };
        y = ny;
        h = hh * (0.9 * math::powf(e.max(1e-10), -0.2)).min(5.0);
    }
    Outcome::End { theta: y[0], w: y[1] }
}

/// Newton on the step size from `(t, y)` for `theta(t + s) = theta_event`,
/// knowing that `s = h` overshoots.
fn locate(accel: &impl Fn(f64, f64) -> f64, t: f64, y: State, h: f64, theta_event: f64) -> Outcome {
    let (mut lo, mut hi) = (0.0, h);
    let mut s = h * 0.5;
    let mut at = y;
    for _ in 0..60 {
        let (ny, _) = step(accel, t, y, s);
        at = ny;
        let f = ny[0] - theta_event;
        if f > 0.0 {
            hi = s;
        } else {
            lo = s;
        }
        let mut next = s - f / ny[1];
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - s).abs() <= 1e-15 * (1.0 + t.abs()) {
            s = next;
            at = step(accel, t, y, s).0;
            break;
        }
        s = next;
    }
    Outcome::Event { t: t + s, w: at[1] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_closed_form_pendulum() {
        // theta'' = sin(theta): energy w^2/2 + cos(theta) is conserved.
        match to_angle(|_, th: f64| th.sin(), 0.0, 0.0, 0.31, 0.33, 30.0) {
            Outcome::Event { t: _, w } => {
                let expect = (0.31f64.powi(2) + 2.0 * (1.0 - 0.33f64.cos())).sqrt();
                assert!((w - expect).abs() < 1e-11, "{w} vs {expect}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn stops_and_ends() {
        assert!(matches!(to_angle(|_, th: f64| th.sin(), 0.0, -0.3, 0.2, 0.0, 30.0), Outcome::Stopped { .. }));
        match to_angle(|_, th: f64| th.sin(), 0.0, 0.0, 0.31, 0.33, 0.5) {
            Outcome::End { theta, .. } => assert!(theta > 0.0 && theta < 0.33),
            other => panic!("{other:?}"),
        }
    }
}
