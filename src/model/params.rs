//! The walker's fixed parameters, each with the reference's value as its
//! default (docs/model.md §2–§4, §9.1): the body, the step-to-step
//! controller, the stride objective with its metabolic constants, and the
//! physics switches. The configuration (`crate::config`) holds these same
//! types, so every default is written once, here.

use serde::{Deserialize, Serialize};

use super::exo::{Exoskeleton, PeriodicExo};
use super::step::MidstanceState;
use super::switches::PhaseSwitches;
use crate::validate::{Checks, Invalid, Rule};

/// The body: its initial midstance state and the swing foot (docs/model.md §2, §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Body {
    /// `theta_dot` of the initial state `s_0`.
    pub initial_theta_dot: f64,
    /// `v_swing` of the initial state `s_0`.
    pub initial_v_swing: f64,
    /// Foot mass `m_foot` in the swing cost.
    pub foot_mass: f64,
}

impl Default for Body {
    fn default() -> Self {
        Body {
            initial_theta_dot: MidstanceState::INITIAL.theta_dot,
            initial_v_swing: MidstanceState::INITIAL.v_swing,
            foot_mass: 0.05,
        }
    }
}

impl Body {
    /// Checks the ranges; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.positive("initial_theta_dot", self.initial_theta_dot);
        c.finite("initial_v_swing", self.initial_v_swing);
        c.non_negative("foot_mass", self.foot_mass);
        c.result()
    }

    /// The initial midstance state `s_0` (docs/model.md §2).
    pub fn initial_state(&self) -> MidstanceState {
        MidstanceState { theta_dot: self.initial_theta_dot, v_swing: self.initial_v_swing, ..MidstanceState::INITIAL }
    }
}

/// The fixed step-to-step feedback gains `K` (docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    pub pushoff_ydot: f64,
    pub theta_ydot: f64,
    pub pushoff_y: f64,
    pub theta_y: f64,
    pub pushoff_sumy: f64,
    pub theta_sumy: f64,
    pub theta_v: f64,
    pub pushoff_v: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            pushoff_ydot: -0.521_088_310_893_437,
            theta_ydot: 0.279_308_152_405_233,
            pushoff_y: -0.085_939_152_240_409,
            theta_y: -0.028_999_999_999_996,
            pushoff_sumy: -0.007_302_228_127_922,
            theta_sumy: 0.002_019_507_100_848,
            theta_v: -0.075_044_622_818_653,
            pushoff_v: -1.055_930_819_923_483,
        }
    }
}

/// The fixed step-to-step controller (docs/model.md §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Controller {
    /// `V_NOM`, the nominal lab speed of the belt-speed feedback.
    pub v_nominal: f64,
    /// Upper clamp of the push-off angle (`0.95 pi / 4`).
    pub theta_end_max: f64,
    pub gains: Gains,
}

impl Controller {
    /// Checks the ranges; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.finite("v_nominal", self.v_nominal);
        let t = self.theta_end_max;
        c.require(t > 0.0 && t < std::f64::consts::FRAC_PI_2, "theta_end_max", t, Rule::Angle);
        let g = &self.gains;
        for (name, x) in [
            ("gains.pushoff_ydot", g.pushoff_ydot),
            ("gains.theta_ydot", g.theta_ydot),
            ("gains.pushoff_y", g.pushoff_y),
            ("gains.theta_y", g.theta_y),
            ("gains.pushoff_sumy", g.pushoff_sumy),
            ("gains.theta_sumy", g.theta_sumy),
            ("gains.theta_v", g.theta_v),
            ("gains.pushoff_v", g.pushoff_v),
        ] {
            c.finite(name, x);
        }
        c.result()
    }
}

impl Default for Controller {
    fn default() -> Self {
        Controller { v_nominal: -0.35, theta_end_max: 0.95 * std::f64::consts::FRAC_PI_4, gains: Gains::default() }
    }
}

/// The stride objective `J` and the metabolic constants (docs/model.md §3, §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Objective {
    /// `lambda`: weight of the energy rate; 1 = pure energy (the seed paper).
    pub energy_weight: f64,
    /// Multiplier of the push-off-angle symmetry term (10).
    pub symmetry_multiplier: f64,
    /// Muscle efficiency of positive work (0.25).
    pub positive_work_efficiency: f64,
    /// Muscle efficiency of negative work (1.2).
    pub negative_work_efficiency: f64,
    /// Swing cost `C = scale sqrt(F'^2 + eps^2)`: `scale` and `eps`.
    pub swing_cost_scale: f64,
    pub swing_cost_epsilon: f64,
}

impl Default for Objective {
    fn default() -> Self {
        Objective {
            energy_weight: 0.75,
            symmetry_multiplier: 10.0,
            positive_work_efficiency: 0.25,
            negative_work_efficiency: 1.2,
            swing_cost_scale: 0.9,
            swing_cost_epsilon: 0.01,
        }
    }
}

impl Objective {
    /// Checks the ranges; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.unit_interval("energy_weight", self.energy_weight);
        c.non_negative("symmetry_multiplier", self.symmetry_multiplier);
        c.positive("positive_work_efficiency", self.positive_work_efficiency);
        c.positive("negative_work_efficiency", self.negative_work_efficiency);
        c.non_negative("swing_cost_scale", self.swing_cost_scale);
        c.non_negative("swing_cost_epsilon", self.swing_cost_epsilon);
        c.result()
    }

    /// `J = lambda E_rate + (1 - lambda) m (theta_end_odd - theta_end_even)^2`
    /// (docs/model.md §4), from the push-off angles actually reached.
    pub fn cost(&self, energy_rate: f64, theta_end: [f64; 2]) -> f64 {
        let asym = theta_end[0] - theta_end[1];
        self.energy_weight * energy_rate + (1.0 - self.energy_weight) * self.symmetry_multiplier * asym * asym
    }
}

/// Switches of the physics (docs/model.md §3, §9.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// docs/model.md §9.1: the second half of a step on the landing foot's
    /// belt (physically consistent). Off reproduces the reference.
    pub consistent_belt_switch: bool,
    /// Longest stance phase (model time) before it counts as a fall.
    pub horizon: f64,
}

impl Physics {
    /// Checks the ranges; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.positive("horizon", self.horizon);
        c.result()
    }
}

impl Default for Physics {
    fn default() -> Self {
        Physics { consistent_belt_switch: false, horizon: 30.0 }
    }
}

/// Everything the walker needs besides its state and set-points: the fixed
/// physics, controller and energy constants, and the torques and loads of
/// the protocol's phases (docs/model.md §3, §4, §7, §9.1).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WalkerParams {
    pub body: Body,
    pub controller: Controller,
    pub objective: Objective,
    pub physics: Physics,
    /// The state-dependent exoskeleton (docs/model.md §7).
    pub exo: Exoskeleton,
    /// The time-periodic exoskeleton (docs/model.md §7, the seed's).
    pub periodic_exo: PeriodicExo,
    /// Per-phase switches: when the exoskeletons act, and added leg mass
    /// (docs/model.md §7: a loaded leg's realised `sin(theta_end)` is the
    /// commanded one divided by its inertia ratio).
    pub switches: PhaseSwitches,
}
