//! One step, midstance to midstance, and one stride (docs/model.md §3, §4).

use serde::{Deserialize, Serialize};

use super::params::WalkerParams;
use super::schedule::{Belt, Schedule};
use super::setpoints::{StepSetPoints, StrideSetPoints};
use super::stance::{FallKind, Stance, StanceFall, Torques};
use crate::math;

/// The midstance state `s` carried from step to step (docs/model.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MidstanceState {
    /// Stance leg angle (0 at midstance by construction).
    pub theta: f64,
    /// Stance leg angular rate (horizontal body speed relative to the foot).
    pub theta_dot: f64,
    /// Stance foot position in the lab frame.
    pub y_foot: f64,
    /// Running sum of midstance positions (the integral term).
    pub sum_y: f64,
    /// Last swing-foot speed estimate (used by the swing cost).
    pub v_swing: f64,
}

impl MidstanceState {
    /// The reference's initial state `s_0` (docs/model.md §2).
    pub const INITIAL: MidstanceState =
        MidstanceState { theta: 0.0, theta_dot: 0.310_751_796_902_254, y_foot: 0.0, sum_y: 0.0, v_swing: 0.35 };

    /// As the 5-vector `(theta, theta_dot, y_foot, sum_y, v_swing)`.
    pub fn to_array(self) -> [f64; 5] {
        [self.theta, self.theta_dot, self.y_foot, self.sum_y, self.v_swing]
    }
}

/// What one step did (docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// State at the final midstance, and its time.
    pub state: MidstanceState,
    pub t_end: f64,
    /// Push-off angle actually used (after clamping).
    pub theta_end: f64,
    /// Push-off impulse.
    pub pushoff: f64,
    /// Push-off (= heel-strike) time.
    pub t_pushoff: f64,
    /// `T1 = t1 - t0` and `T2 = t2 - t1`.
    pub t_first: f64,
    pub t_second: f64,
    /// Work of the push-off and of the heel strike (<= 0).
    pub de_push: f64,
    pub de_heel: f64,
    /// Swing costs `C1`, `C3`.
    pub swing_cost1: f64,
    pub swing_cost3: f64,
    /// `E_step`.
    pub energy: f64,
    /// Step length `D = 2 sin(theta_end)`.
    pub step_length: f64,
}

impl StepOutcome {
    /// Midstance-to-midstance duration.
    pub fn duration(&self) -> f64 {
        self.t_first + self.t_second
    }
}

/// What one stride did (docs/model.md §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrideOutcome {
    pub odd: StepOutcome,
    pub even: StepOutcome,
    /// `E_rate = (E_step1 + E_step2) / (stride duration)`.
    pub energy_rate: f64,
    /// The learner's cost `J`.
    pub objective: f64,
}

impl StrideOutcome {
    pub fn state(&self) -> MidstanceState {
        self.even.state
    }
    pub fn t_end(&self) -> f64 {
        self.even.t_end
    }
}

/// A step that fell: which half and why (docs/model.md §9.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepFall {
    pub kind: FallKind,
    /// 1 = first half (before push-off), 2 = second half.
    pub half: u8,
    pub t: f64,
    pub theta: f64,
}

impl StepFall {
    fn from_stance(f: StanceFall, half: u8) -> Self {
        StepFall { kind: f.kind, half, t: f.t, theta: f.theta }
    }
}

/// A stride that fell: which step (1 = odd, 2 = even) and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrideFall {
    pub step: u8,
    pub fall: StepFall,
}

impl std::fmt::Display for StrideFall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let step = if self.step == 1 { "odd" } else { "even" };
        let half = if self.fall.half == 1 { "before push-off" } else { "after heel strike" };
        write!(f, "{}, {step} step {half} (t = {:.4}, theta = {:.4})", self.fall.kind, self.fall.t, self.fall.theta)
    }
}

/// The biped on its treadmill: the physics of docs/model.md §3–§4, with no
/// knowledge of learning, files or sweeps.
#[derive(Debug, Clone)]
pub struct Walker<'a> {
    pub schedule: &'a Schedule,
    pub params: &'a WalkerParams,
}

/// The controller's commands for one step, computed once at midstance
/// (docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Command {
    /// Push-off angle, clamped and shortened by a loaded landing leg.
    theta_end: f64,
    /// Push-off impulse `P`.
    pushoff: f64,
}

/// The push-off and heel strike at the end of a step's first half
/// (docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transfer {
    /// Work of the push-off and of the heel strike (<= 0).
    de_push: f64,
    de_heel: f64,
    /// Speed along the new stance leg's circle after the heel strike.
    theta_dot: f64,
    /// The push-off belt's speed at the transfer.
    belt_speed: f64,
}

impl Walker<'_> {
    fn stance(&self, belt: Belt) -> Stance<'_> {
        let p = self.params;
        let torques = Torques { exo: &p.exo, periodic: &p.periodic_exo, switches: &p.switches };
        Stance { schedule: self.schedule, belt, torques, horizon: p.physics.horizon }
    }

    /// Swing cost `C(T, v_from, v_to) = scale sqrt(F'^2 + eps^2)` with
    /// `F' = m_foot (v_to - v_from) / T^2` (docs/model.md §3).
    pub fn swing_cost(&self, duration: f64, v_from: f64, v_to: f64) -> f64 {
        let p = &self.params;
        let force_rate = p.body.foot_mass * (v_to - v_from) / (duration * duration);
        p.objective.swing_cost_scale * math::hypot(force_rate, p.objective.swing_cost_epsilon)
    }

    /// The controller at midstance (docs/model.md §3): push-off angle and
    /// impulse from the deviations of the sensed state from the set-points,
    /// with velocity noise `sigma_velocity z` added after the lab-frame
    /// deviation is taken (the reference's order), and a loaded landing
    /// leg's shortfall (docs/model.md §7).
    fn command(&self, s: &MidstanceState, t0: f64, sp: &StepSetPoints, stance_belt: Belt, noise: f64) -> Command {
        let c = &self.params.controller;
        let g = &c.gains;
        let u = self.schedule.speed(stance_belt, t0);
        let y_mid = math::sin(s.theta) + s.y_foot;
        let ydot_belt = s.theta_dot;
        let mut d_ydot = ydot_belt - sp.ydot_nom;
        let d_y = y_mid - sp.y_nom;
        let d_sum = s.sum_y - sp.sumy_nom;
        let d_ydot_lab = (ydot_belt + u) - (sp.ydot_nom + c.v_nominal);
        d_ydot += noise; // after d_ydot_lab: the reference's order
        let d_v = d_ydot_lab - d_ydot;
        let mut theta_end =
            sp.theta_end_nom + g.theta_ydot * d_ydot + g.theta_y * d_y + g.theta_sumy * d_sum + g.theta_v * d_v;
        theta_end = theta_end.min(c.theta_end_max);
        let pushoff =
            sp.pushoff_nom + g.pushoff_ydot * d_ydot + g.pushoff_y * d_y + g.pushoff_sumy * d_sum + g.pushoff_v * d_v;
        // The stance leg on `stance_belt` pushes off; the other leg swings and lands.
        let ratio = self.params.switches.inertia(stance_belt.other().index(), t0);
        if ratio != 1.0 {
            theta_end = math::asin((math::sin(theta_end) / ratio).clamp(-1.0, 1.0));
        }
        Command { theta_end, pushoff }
    }

    /// Push-off along the trailing leg, then the heel strike on the landing
    /// belt, which loses the velocity along the leading leg (docs/model.md §3).
    fn transfer(&self, cmd: Command, w1: f64, t1: f64, stance_belt: Belt) -> Transfer {
        let (sin_e, cos_e) = math::sin_cos(cmd.theta_end);
        let v_minus = [w1 * cos_e, -w1 * sin_e];
        let v_plus = [v_minus[0] + cmd.pushoff * sin_e, v_minus[1] + cmd.pushoff * cos_e];
        let de_push = 0.5 * (v_plus[0] * v_plus[0] + v_plus[1] * v_plus[1]) - 0.5 * w1 * w1;
        let speeds = self.schedule.speeds_at(t1);
        let belt_speed = speeds[stance_belt.index()];
        let lab = [v_plus[0] + belt_speed, v_plus[1]];
        let q = [lab[0] - speeds[stance_belt.other().index()], lab[1]];
        let e_l = [-sin_e, cos_e];
        let q_along = q[0] * e_l[0] + q[1] * e_l[1];
        let q_plus = [q[0] - q_along * e_l[0], q[1] - q_along * e_l[1]];
        let q_plus_sq = q_plus[0] * q_plus[0] + q_plus[1] * q_plus[1];
        let de_heel = 0.5 * q_plus_sq - 0.5 * (q[0] * q[0] + q[1] * q[1]);
        Transfer { de_push, de_heel, theta_dot: q_plus_sq.sqrt(), belt_speed }
    }

    /// One step from midstance to midstance on `stance_belt` (docs/model.md
    /// §3). `velocity_noise` is `sigma_velocity * z`, added to the sensed speed.
    pub fn step(
        &self,
        s: &MidstanceState,
        t0: f64,
        sp: &StepSetPoints,
        stance_belt: Belt,
        velocity_noise: f64,
    ) -> Result<StepOutcome, StepFall> {
        let p = &self.params;
        let sched = self.schedule;
        let cmd = self.command(s, t0, sp, stance_belt, velocity_noise);
        let theta_end = cmd.theta_end;

        // First half: stance on `stance_belt` until theta = theta_end.
        let first = self
            .stance(stance_belt)
            .solve(t0, s.theta, s.theta_dot, theta_end)
            .map_err(|f| StepFall::from_stance(f, 1))?;
        let t1 = first.t;
        let y_foot_t1 = s.y_foot + sched.displacement(stance_belt, t0, t1);
        let tr = self.transfer(cmd, first.theta_dot, t1, stance_belt);
        let step_length = 2.0 * math::sin(theta_end);
        let y1 = y_foot_t1 + step_length;

        // Second half: docs/model.md §9.1 — the reference keeps the push-off foot's belt.
        let second_belt = if p.physics.consistent_belt_switch { stance_belt.other() } else { stance_belt };
        let second = self
            .stance(second_belt)
            .solve(t1, -theta_end, tr.theta_dot, 0.0)
            .map_err(|f| StepFall::from_stance(f, 2))?;
        let t2 = second.t;
        let y2 = y1 + sched.displacement(second_belt, t1, t2);

        // Energy of the step.
        let (t_first, t_second) = (t1 - t0, t2 - t1);
        let v_a = (y1 - s.y_foot) / t_first;
        let v_b = (y2 - y_foot_t1) / t_second;
        let swing_cost1 = self.swing_cost(t_first, s.v_swing, v_a);
        let swing_cost3 = self.swing_cost(t_second, tr.belt_speed, v_b);
        let o = &p.objective;
        let energy = tr.de_push.abs() / o.positive_work_efficiency
            + tr.de_heel.abs() / o.negative_work_efficiency
            + swing_cost1
            + swing_cost3;
        let state = MidstanceState {
            theta: second.theta,
            theta_dot: second.theta_dot,
            y_foot: y2,
            sum_y: s.sum_y + (y2 - sp.y_nom),
            v_swing: v_b,
        };
        if !(energy.is_finite() && state.to_array().iter().all(|x| x.is_finite())) {
            return Err(StepFall { kind: FallKind::NonFinite, half: 2, t: t2, theta: second.theta });
        }
        Ok(StepOutcome {
            state,
            t_end: t2,
            theta_end,
            pushoff: cmd.pushoff,
            t_pushoff: t1,
            t_first,
            t_second,
            de_push: tr.de_push,
            de_heel: tr.de_heel,
            swing_cost1,
            swing_cost3,
            energy,
            step_length,
        })
    }

    /// One stride: the odd step on belt 1, then the even step on belt 2, and
    /// the stride's cost `J` (docs/model.md §4). `velocity_noise` holds
    /// `sigma_velocity * z` for each step.
    pub fn stride(
        &self,
        s: &MidstanceState,
        t0: f64,
        sp: &StrideSetPoints,
        velocity_noise: [f64; 2],
    ) -> Result<StrideOutcome, StrideFall> {
        let odd =
            self.step(s, t0, &sp.odd, Belt::One, velocity_noise[0]).map_err(|fall| StrideFall { step: 1, fall })?;
        let even = self
            .step(&odd.state, odd.t_end, &sp.even, Belt::Two, velocity_noise[1])
            .map_err(|fall| StrideFall { step: 2, fall })?;
        let energy_rate = (odd.energy + even.energy) / (odd.duration() + even.duration());
        let objective = self.params.objective.cost(energy_rate, [odd.theta_end, even.theta_end]);
        Ok(StrideOutcome { odd, even, energy_rate, objective })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::setpoints::INITIAL_SET_POINTS;

    #[test]
    fn heel_strike_loses_the_velocity_along_the_leading_leg() {
        // Tied belts, no push-off: the body arrives with speed w along the
        // circle; the heel strike keeps w cos(2 theta_end) and loses
        // w^2 sin^2(2 theta_end) / 2.
        let sched = Schedule::constant(-0.35, -0.35);
        let params = WalkerParams::default();
        let walker = Walker { schedule: &sched, params: &params };
        let s = MidstanceState { theta: 0.0, theta_dot: 0.4, y_foot: 0.0, sum_y: 0.0, v_swing: 0.35 };
        // Choose set-points so that theta_end = 0.3 and P = 0: zero every error.
        let sp = StepSetPoints { theta_end_nom: 0.3, ydot_nom: 0.4, pushoff_nom: 0.0, y_nom: 0.0, sumy_nom: 0.0 };
        let out = walker.step(&s, 0.0, &sp, Belt::One, 0.0).unwrap();
        assert!((out.theta_end - 0.3).abs() < 1e-15);
        assert_eq!(out.de_push, 0.0);
        let w1_sq = 0.16 + 2.0 * (1.0 - 0.3f64.cos());
        let expected = -0.5 * w1_sq * (0.6f64).sin().powi(2);
        assert!((out.de_heel - expected).abs() < 1e-14, "{} vs {expected}", out.de_heel);
        assert!((out.step_length - 2.0 * 0.3f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn symmetric_step_energy_adds_up() {
        let sched = Schedule::constant(-0.35, -0.35);
        let params = WalkerParams::default();
        let walker = Walker { schedule: &sched, params: &params };
        let s = MidstanceState::INITIAL;
        let sp = StepSetPoints {
            theta_end_nom: 0.328221262798818,
            ydot_nom: 0.310751796902254,
            pushoff_nom: 0.153556843539029,
            y_nom: 0.0,
            sumy_nom: 0.0,
        };
        let out = walker.step(&s, 0.0, &sp, Belt::One, 0.0).unwrap();
        let e = 4.0 * out.de_push.abs() + out.de_heel.abs() / 1.2 + out.swing_cost1 + out.swing_cost3;
        assert!((out.energy - e).abs() < 1e-15);
        // On the tied belt at the initial set-points the gait is a near-periodic
        // orbit: the speed at the next midstance is close to the start.
        assert!((out.state.theta_dot - s.theta_dot).abs() < 0.05, "{}", out.state.theta_dot);
        // Push-off work is positive, heel-strike work negative.
        assert!(out.de_push > 0.0 && out.de_heel < 0.0);
        // Swing cost: 0.9 sqrt(F'^2 + 0.01^2) >= 0.009.
        assert!(out.swing_cost1 >= 0.009 - 1e-15 && out.swing_cost3 >= 0.009 - 1e-15);
    }

    #[test]
    fn pushoff_is_perpendicular_to_the_velocity_so_its_work_is_p_squared_over_two() {
        // v_minus = w (cos, -sin) and e_t = (sin, cos) are orthogonal.
        let sched = Schedule::constant(-0.35, -0.35);
        let params = WalkerParams::default();
        let walker = Walker { schedule: &sched, params: &params };
        let out = walker
            .step(&MidstanceState::INITIAL, 0.0, &StrideSetPoints::from(&INITIAL_SET_POINTS).odd, Belt::One, 0.0)
            .unwrap();
        assert!((out.de_push - out.pushoff * out.pushoff / 2.0).abs() < 1e-15);
    }

    #[test]
    fn the_consistent_belt_switch_matters_only_on_split_belts() {
        let p = StrideSetPoints::from(&INITIAL_SET_POINTS);
        let reference = WalkerParams::default();
        let mut consistent = WalkerParams::default();
        consistent.physics.consistent_belt_switch = true;
        let tied = Schedule::constant(-0.35, -0.35);
        let split = Schedule::constant(-0.4, -0.3);
        let run = |s: &Schedule, w: &WalkerParams| {
            Walker { schedule: s, params: w }.stride(&MidstanceState::INITIAL, 0.0, &p, [0.0, 0.0]).unwrap()
        };
        assert_eq!(run(&tied, &reference), run(&tied, &consistent));
        let (a, b) = (run(&split, &reference), run(&split, &consistent));
        // After the odd step's heel strike the new stance foot moves with its
        // own belt (-0.3) instead of the push-off foot's (-0.4): it is carried
        // back about 0.1 T2 less.
        let moved = b.odd.state.y_foot - a.odd.state.y_foot;
        assert!(moved > 0.5 * 0.1 * a.odd.t_second && moved < 1.5 * 0.1 * a.odd.t_second, "{moved}");
    }

    #[test]
    fn swing_cost_formula() {
        let sched = Schedule::constant(-0.35, -0.35);
        let params = WalkerParams::default();
        let walker = Walker { schedule: &sched, params: &params };
        // F' = 0.05 * 0.4 / 4 = 0.005 -> C = 0.9 sqrt(0.005^2 + 0.01^2).
        let c = walker.swing_cost(2.0, -0.35, 0.05);
        assert!((c - 0.9 * (0.005f64.powi(2) + 1e-4).sqrt()).abs() < 1e-16);
    }
}
