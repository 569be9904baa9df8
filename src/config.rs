//! The one typed configuration of a job: body, controller, objective,
//! learner, noise, exoskeleton, physics switches and protocol, with the
//! reference's defaults (MODEL.md), presets, TOML loading and dotted paths.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::learner::LearnerParams;
use crate::model::{Exoskeleton, Gains, MidstanceState, PeriodicExo, PhaseSwitches, SwitchWindow, WalkerParams};
use crate::protocol::Protocol;

/// Smallest memory length: the regression has 13 columns (MODEL.md §5).
pub const MIN_MEMORY_LENGTH: usize = 13;

/// The body: initial midstance state and the swing foot (MODEL.md §2, §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Body {
    /// `theta_dot` of the initial state `s_0`.
    pub initial_theta_dot: f64,
    /// `v_swing` of the initial state `s_0`.
    pub initial_v_swing: f64,
    /// Foot mass in the swing cost.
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

/// The fixed step-to-step controller (MODEL.md §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Controller {
    /// `V_NOM`, the nominal lab speed of the belt-speed feedback.
    pub v_nominal: f64,
    /// Upper clamp of the push-off angle.
    pub theta_end_max: f64,
    pub gains: Gains,
}

impl Default for Controller {
    fn default() -> Self {
        let w = WalkerParams::default();
        Controller { v_nominal: w.v_nominal, theta_end_max: w.theta_end_max, gains: w.gains }
    }
}

/// The stride objective and the metabolic constants (MODEL.md §3, §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Objective {
    /// `lambda`: weight of the energy rate; 1 = pure energy (seed).
    pub energy_weight: f64,
    /// Multiplier of the push-off-angle symmetry term.
    pub symmetry_multiplier: f64,
    pub positive_work_efficiency: f64,
    pub negative_work_efficiency: f64,
    pub swing_cost_scale: f64,
    pub swing_cost_epsilon: f64,
}

impl Default for Objective {
    fn default() -> Self {
        let w = WalkerParams::default();
        Objective {
            energy_weight: w.energy_weight,
            symmetry_multiplier: w.symmetry_multiplier,
            positive_work_efficiency: w.positive_efficiency,
            negative_work_efficiency: w.negative_efficiency,
            swing_cost_scale: w.swing_scale,
            swing_cost_epsilon: w.swing_epsilon,
        }
    }
}

/// Noise levels of MODEL.md §6 (exploration is `learner.exploration_std`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseLevels {
    /// Velocity feedback noise, per step.
    pub velocity: f64,
    /// Multiplicative noise on the measured cost.
    pub energy_multiplicative: f64,
    /// Additive noise on the measured cost.
    pub energy_additive: f64,
    /// Noise on the sensed belt speeds; unset = `energy_multiplicative`,
    /// as in the reference.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub context: Option<f64>,
    /// Sensory noise on the states the learner regresses on.
    pub state: f64,
    /// Unresolved motor noise: the body executes `p + eta`, the learner records `p`.
    pub motor_unresolved: f64,
}

impl Default for NoiseLevels {
    fn default() -> Self {
        NoiseLevels {
            velocity: 0.0,
            energy_multiplicative: 0.0001,
            energy_additive: 0.0,
            context: None,
            state: 0.0,
            motor_unresolved: 0.0,
        }
    }
}

impl NoiseLevels {
    pub fn context_level(&self) -> f64 {
        self.context.unwrap_or(self.energy_multiplicative)
    }
}

/// Switches of the physics (MODEL.md §3, §9.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// MODEL.md §9.1: the second half of a step on the landing foot's belt.
    /// Off reproduces the reference.
    pub consistent_belt_switch: bool,
    /// Longest stance phase (model time) before it counts as a fall.
    pub horizon: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Physics { consistent_belt_switch: false, horizon: 30.0 }
    }
}

/// Measurements that cost extra simulation, off by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Analysis {
    /// Every this many strides, the true gradient of the steady-state cost
    /// at the learner's set-points (central differences on a noise-free copy
    /// of the walker at the current belt speeds) and its cosine with the
    /// learner's estimate; 0 = never.
    pub gradient_check_every: usize,
    /// Step of the central differences.
    pub gradient_check_step: f64,
    /// Strides to settle and strides averaged for each steady-state cost.
    pub settle_strides: usize,
    pub average_strides: usize,
}

impl Default for Analysis {
    fn default() -> Self {
        Analysis { gradient_check_every: 0, gradient_check_step: 1e-5, settle_strides: 200, average_strides: 10 }
    }
}

/// The whole configuration of a job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub body: Body,
    pub controller: Controller,
    pub objective: Objective,
    pub learner: LearnerParams,
    pub noise: NoiseLevels,
    pub exo: Exoskeleton,
    pub periodic_exo: PeriodicExo,
    pub physics: Physics,
    pub analysis: Analysis,
    pub protocol: Protocol,
}

/// Configuration presets.
pub const PRESET_NAMES: &[&str] = &["reference", "seed2021"];

/// A configuration error; `Display` is what the user reads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("unknown setting `{path}`{}", suggestion(.nearest))]
    UnknownPath { path: String, nearest: Option<String> },
    #[error("`{path}` = {value}: {message}")]
    Invalid { path: String, value: String, message: String },
    #[error("unknown preset `{0}` (valid: {valid})", valid = PRESET_NAMES.join(", "))]
    UnknownPreset(String),
    #[error("unknown protocol `{0}`: not a built-in ({valid}) nor a readable file", valid = Protocol::preset_names().join(", "))]
    UnknownProtocol(String),
}

fn suggestion(nearest: &Option<String>) -> String {
    match nearest {
        Some(n) => format!(" (did you mean `{n}`?)"),
        None => String::new(),
    }
}

impl Config {
    /// A preset: `reference` (the 2024 defaults of MODEL.md) or `seed2021`
    /// (the seed paper's learner: kappa = mu = 0, lambda = 1).
    pub fn preset(name: &str) -> Result<Config, ConfigError> {
        let mut c = Config::default();
        match name {
            "reference" => {}
            "seed2021" => {
                c.learner.toward_memory_rate = 0.0;
                c.learner.memory_formation_rate = 0.0;
                c.objective.energy_weight = 1.0;
            }
            _ => return Err(ConfigError::UnknownPreset(name.to_string())),
        }
        Ok(c)
    }

    /// Reads a configuration file on top of `base`: keys present in the file
    /// replace the base's; unknown keys are errors with line and column.
    pub fn overlay_file(base: &Config, path: &Path) -> Result<Config, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::Parse { origin: origin.clone(), message: e.to_string() })?;
        Config::overlay_str(base, &text, &origin)
    }

    /// As [`Config::overlay_file`], from text; `origin` names it in errors.
    ///
    /// `protocol = "NAME"` (a built-in name, or a protocol file relative to
    /// `origin`'s folder) stands for that protocol's table.
    pub fn overlay_str(base: &Config, text: &str, origin: &str) -> Result<Config, ConfigError> {
        let mut overlay: toml::Table = toml::from_str(text).map_err(|e| parse_error(origin, &e))?;
        let named = match overlay.get("protocol") {
            Some(toml::Value::String(name)) => Some(name.clone()),
            _ => None,
        };
        match &named {
            Some(name) => {
                let arg = if Protocol::preset(name).is_some() {
                    name.clone()
                } else {
                    Path::new(origin).parent().unwrap_or(Path::new(".")).join(name).display().to_string()
                };
                let p = Protocol::load(&arg)?;
                overlay.insert("protocol".into(), toml::Value::try_from(&p).expect("protocol serializes"));
                // Check the rest alone, for unknown keys with their location.
                let rest = text
                    .lines()
                    .map(|l| {
                        if l.trim_start().starts_with("protocol") && l.contains('=') && l.contains('"') {
                            ""
                        } else {
                            l
                        }
                    })
                    .collect::<Vec<_>>()
                    .join("\n");
                let _: Config = toml::from_str(&rest).map_err(|e| parse_error(origin, &e))?;
            }
            // Parse alone first: unknown keys and type errors get their location.
            None => {
                let _: Config = toml::from_str(text).map_err(|e| parse_error(origin, &e))?;
            }
        }
        let mut merged = toml::Table::try_from(base).expect("config serializes");
        merge(&mut merged, overlay);
        let c: Config = merged.try_into().map_err(|e: toml::de::Error| parse_error(origin, &e))?;
        c.validate()?;
        Ok(c)
    }

    /// Every settable dotted path (numbers and booleans), in order.
    pub fn paths(&self) -> Vec<String> {
        let v = toml::Table::try_from(self).expect("config serializes");
        let mut out = Vec::new();
        crate::paths::leaves(&toml::Value::Table(v), "", &mut out);
        for p in OPTIONAL_PATHS {
            if !out.iter().any(|o| o == p) {
                out.push(p.to_string());
            }
        }
        out
    }

    /// Sets one setting by dotted path (e.g. `learner.learning_rate`) and
    /// validates the result.
    pub fn set(&mut self, path: &str, value: toml::Value) -> Result<(), ConfigError> {
        let updated = crate::paths::set(self, path, value.clone(), OPTIONAL_PATHS).map_err(|e| match e {
            crate::paths::PathError::Unknown => {
                ConfigError::UnknownPath { path: path.to_string(), nearest: nearest(path, &self.paths()) }
            }
            e => ConfigError::Invalid { path: path.to_string(), value: value.to_string(), message: e.to_string() },
        })?;
        updated.validate()?;
        *self = updated;
        Ok(())
    }

    /// Sets several settings at once (one conversion, one validation): what
    /// a sweep job does with its swept values.
    pub fn set_many(&mut self, assignments: &[(String, toml::Value)]) -> Result<(), ConfigError> {
        let updated = crate::paths::set_many(self, assignments, OPTIONAL_PATHS).map_err(|(path, e)| match e {
            crate::paths::PathError::Unknown => {
                ConfigError::UnknownPath { path: path.clone(), nearest: nearest(&path, &self.paths()) }
            }
            e => ConfigError::Invalid {
                path: path.clone(),
                value: assignments.iter().find(|(p, _)| *p == path).map_or(String::new(), |(_, v)| v.to_string()),
                message: e.to_string(),
            },
        })?;
        updated.validate()?;
        *self = updated;
        Ok(())
    }

    /// `set` with the value given as text (`0.001`, `30`, `true`).
    pub fn set_str(&mut self, path: &str, text: &str) -> Result<(), ConfigError> {
        let value = crate::paths::parse_value(text).map_err(|e| ConfigError::Invalid {
            path: path.to_string(),
            value: text.to_string(),
            message: e.to_string(),
        })?;
        self.set(path, value)
    }

    /// The value at a dotted path, as TOML.
    pub fn get(&self, path: &str) -> Option<toml::Value> {
        crate::paths::get(self, path)
    }

    /// Checks every value's range; the error names the path and what is valid.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut v = Validator::default();
        let l = &self.learner;
        v.non_negative("learner.learning_rate", l.learning_rate);
        v.non_negative("learner.exploration_std", l.exploration_std);
        let columns = MIN_MEMORY_LENGTH + if l.phase_input { crate::learner::lsq::MAX_EXTRA } else { 0 };
        if l.memory_length < columns {
            v.fail(
                "learner.memory_length",
                l.memory_length,
                format!("must be at least {columns}: the regression has {columns} columns"),
            );
        }
        if l.memory_length > 100_000 {
            v.fail("learner.memory_length", l.memory_length, "must be at most 100000".into());
        }
        v.unit("learner.toward_memory_rate", l.toward_memory_rate);
        v.non_negative("learner.memory_formation_rate", l.memory_formation_rate);
        v.non_negative("learner.cosine_power", l.cosine_power);
        v.non_negative("learner.trust_region", l.trust_region);
        if !(l.momentum >= 0.0 && l.momentum < 1.0) {
            v.fail("learner.momentum", l.momentum, "must be in [0, 1)".into());
        }
        v.positive("learner.memory_step", l.memory_step);
        v.finite("learner.memory_energy", l.memory_energy);
        for (i, x) in l.memory_context.iter().enumerate() {
            v.finite(&format!("learner.memory_context.{i}"), *x);
        }
        for (i, x) in l.initial_set_points.iter().enumerate() {
            v.finite(&format!("learner.initial_set_points.{i}"), *x);
        }
        let n = &self.noise;
        v.non_negative("noise.velocity", n.velocity);
        v.non_negative("noise.energy_multiplicative", n.energy_multiplicative);
        v.non_negative("noise.energy_additive", n.energy_additive);
        if let Some(c) = n.context {
            v.non_negative("noise.context", c);
        }
        v.non_negative("noise.state", n.state);
        v.non_negative("noise.motor_unresolved", n.motor_unresolved);
        let o = &self.objective;
        v.unit("objective.energy_weight", o.energy_weight);
        v.non_negative("objective.symmetry_multiplier", o.symmetry_multiplier);
        v.positive("objective.positive_work_efficiency", o.positive_work_efficiency);
        v.positive("objective.negative_work_efficiency", o.negative_work_efficiency);
        v.non_negative("objective.swing_cost_scale", o.swing_cost_scale);
        v.non_negative("objective.swing_cost_epsilon", o.swing_cost_epsilon);
        v.positive("body.initial_theta_dot", self.body.initial_theta_dot);
        v.finite("body.initial_v_swing", self.body.initial_v_swing);
        v.non_negative("body.foot_mass", self.body.foot_mass);
        let c = &self.controller;
        v.finite("controller.v_nominal", c.v_nominal);
        if !(c.theta_end_max > 0.0 && c.theta_end_max < std::f64::consts::FRAC_PI_2) {
            v.fail("controller.theta_end_max", c.theta_end_max, "must be in (0, pi/2)".into());
        }
        let g = &c.gains;
        for (name, x) in [
            ("pushoff_ydot", g.pushoff_ydot),
            ("theta_ydot", g.theta_ydot),
            ("pushoff_y", g.pushoff_y),
            ("theta_y", g.theta_y),
            ("pushoff_sumy", g.pushoff_sumy),
            ("theta_sumy", g.theta_sumy),
            ("theta_v", g.theta_v),
            ("pushoff_v", g.pushoff_v),
        ] {
            v.finite(&format!("controller.gains.{name}"), x);
        }
        let e = &self.exo;
        v.finite("exo.magnitude", e.magnitude);
        v.positive("exo.half_width", e.half_width);
        v.finite("exo.start_angle", e.start_angle);
        v.finite("exo.start_time", e.start_time);
        let pe = &self.periodic_exo;
        v.finite("periodic_exo.magnitude", pe.magnitude);
        v.positive("periodic_exo.period", pe.period);
        if !(pe.width > 0.0 && pe.width <= 1.0) {
            v.fail("periodic_exo.width", pe.width, "must be in (0, 1] (a fraction of the period)".into());
        }
        if !(0.0..1.0).contains(&pe.center) {
            v.fail("periodic_exo.center", pe.center, "must be in [0, 1) (a phase of the period)".into());
        }
        v.finite("periodic_exo.start_time", pe.start_time);
        v.positive("physics.horizon", self.physics.horizon);
        let a = &self.analysis;
        v.positive("analysis.gradient_check_step", a.gradient_check_step);
        if a.average_strides == 0 {
            v.fail("analysis.average_strides", 0, "must be at least 1".into());
        }
        self.validate_protocol(&mut v);
        v.result()
    }

    fn validate_protocol(&self, v: &mut Validator) {
        let p = &self.protocol;
        if let Some(fb) = p.fast_belt
            && fb != 1
            && fb != 2
        {
            v.fail("protocol.fast_belt", fb, "must be 1 or 2".into());
        }
        if p.strides == Some(0) {
            v.fail("protocol.strides", 0, "must be at least 1".into());
        }
        if p.knots.is_none() {
            if p.phases.is_empty() {
                v.fail("protocol.phases", "[]", "a protocol needs at least one phase (or knots)".into());
            }
            v.non_negative("protocol.transition", p.transition);
            for (i, ph) in p.phases.iter().enumerate() {
                let path = format!("protocol.phases.{i}");
                v.positive(&format!("{path}.duration"), ph.duration);
                if i > 0 && ph.duration <= p.transition {
                    v.fail(
                        &format!("{path}.duration"),
                        ph.duration,
                        format!("must be longer than the transition ({} s) that starts it", p.transition),
                    );
                }
                v.finite(&format!("{path}.belt1"), ph.belt1);
                v.finite(&format!("{path}.belt2"), ph.belt2);
                for (k, r) in [ph.leg1_inertia, ph.leg2_inertia].into_iter().enumerate() {
                    if !(r >= 1.0 && r.is_finite()) {
                        v.fail(
                            &format!("{path}.leg{}_inertia", k + 1),
                            r,
                            "must be a finite inertia ratio >= 1".into(),
                        );
                    }
                }
            }
        }
        if v.first.is_none()
            && let Err(e) = p.schedule()
        {
            v.fail(if p.knots.is_some() { "protocol.knots" } else { "protocol.phases" }, "…", e.to_string());
        }
    }

    /// The walker's physics parameters from this configuration.
    pub fn walker_params(&self) -> WalkerParams {
        WalkerParams {
            gains: self.controller.gains,
            v_nominal: self.controller.v_nominal,
            theta_end_max: self.controller.theta_end_max,
            horizon: self.physics.horizon,
            positive_efficiency: self.objective.positive_work_efficiency,
            negative_efficiency: self.objective.negative_work_efficiency,
            foot_mass: self.body.foot_mass,
            swing_scale: self.objective.swing_cost_scale,
            swing_epsilon: self.objective.swing_cost_epsilon,
            energy_weight: self.objective.energy_weight,
            symmetry_multiplier: self.objective.symmetry_multiplier,
            exo: self.exo,
            periodic_exo: self.periodic_exo,
            consistent_belt_switch: self.physics.consistent_belt_switch,
            switches: self.switches(),
        }
    }

    /// The protocol's per-phase switches in model time.
    pub fn switches(&self) -> PhaseSwitches {
        PhaseSwitches {
            windows: self
                .protocol
                .spans()
                .iter()
                .map(|s| SwitchWindow { from: s.start, until: s.end, exo: s.exo, inertia: s.inertia })
                .collect(),
        }
    }

    /// The initial midstance state `s_0`.
    pub fn initial_state(&self) -> MidstanceState {
        MidstanceState {
            theta_dot: self.body.initial_theta_dot,
            v_swing: self.body.initial_v_swing,
            ..MidstanceState::INITIAL
        }
    }

    /// The configuration as TOML text (for metadata and `--print-config`).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("config serializes")
    }
}

/// Settings that may be absent (unset) and can still be set by path.
pub const OPTIONAL_PATHS: &[&str] = &["noise.context", "protocol.fast_belt", "protocol.strides"];

fn parse_error(origin: &str, e: &toml::de::Error) -> ConfigError {
    ConfigError::Parse { origin: origin.to_string(), message: e.to_string().trim_end().replace('\n', " ") }
}

fn merge(base: &mut toml::Table, overlay: toml::Table) {
    for (k, v) in overlay {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// The closest known path, if it is close enough to be a plausible typo.
pub fn nearest(path: &str, known: &[String]) -> Option<String> {
    let last = |p: &str| p.rsplit('.').next().unwrap_or(p).to_string();
    known
        .iter()
        .map(|k| {
            let whole = strsim::levenshtein(path, k);
            let leaf = strsim::levenshtein(&last(path), &last(k));
            (whole.min(leaf + 1), k)
        })
        .min_by_key(|(d, _)| *d)
        .filter(|(d, _)| *d <= 1 + path.len() / 3)
        .map(|(_, k)| k.clone())
}

#[derive(Default)]
struct Validator {
    first: Option<ConfigError>,
}

impl Validator {
    fn fail(&mut self, path: &str, value: impl std::fmt::Display, message: String) {
        if self.first.is_none() {
            self.first = Some(ConfigError::Invalid { path: path.to_string(), value: value.to_string(), message });
        }
    }
    fn finite(&mut self, path: &str, x: f64) {
        if !x.is_finite() {
            self.fail(path, x, "must be a finite number".into());
        }
    }
    fn non_negative(&mut self, path: &str, x: f64) {
        if !(x >= 0.0 && x.is_finite()) {
            self.fail(path, x, "must be a finite number >= 0".into());
        }
    }
    fn positive(&mut self, path: &str, x: f64) {
        if !(x > 0.0 && x.is_finite()) {
            self.fail(path, x, "must be a finite number > 0".into());
        }
    }
    fn unit(&mut self, path: &str, x: f64) {
        if !(0.0..=1.0).contains(&x) {
            self.fail(path, x, "must be in [0, 1]".into());
        }
    }
    fn result(self) -> Result<(), ConfigError> {
        match self.first {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let c = Config::default();
        c.validate().unwrap();
        let back: Config = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
        assert_eq!(c.protocol.name, "classic-split");
    }

    #[test]
    fn presets() {
        let s = Config::preset("seed2021").unwrap();
        assert_eq!(
            (s.learner.toward_memory_rate, s.learner.memory_formation_rate, s.objective.energy_weight),
            (0.0, 0.0, 1.0)
        );
        assert_eq!(Config::preset("reference").unwrap(), Config::default());
        assert_eq!(
            Config::preset("nope").unwrap_err().to_string(),
            "unknown preset `nope` (valid: reference, seed2021)"
        );
    }

    #[test]
    fn dotted_paths_set_numbers_and_booleans() {
        let mut c = Config::default();
        c.set_str("learner.learning_rate", "5e-4").unwrap();
        c.set_str("learner.memory_length", "40").unwrap();
        c.set_str("learner.memory_length", "45.0").unwrap();
        c.set_str("learner.internal_model", "false").unwrap();
        c.set_str("noise.motor_unresolved", "0.001").unwrap();
        c.set_str("noise.context", "0").unwrap();
        c.set_str("learner.cosine_power", "4").unwrap();
        c.set_str("protocol.phases.2.belt1", "-0.6").unwrap();
        c.set_str("controller.gains.theta_y", "-0.03").unwrap();
        assert_eq!(c.learner.learning_rate, 5e-4);
        assert_eq!(c.learner.memory_length, 45);
        assert!(!c.learner.internal_model);
        assert_eq!(c.noise.motor_unresolved, 0.001);
        assert_eq!(c.noise.context, Some(0.0));
        assert_eq!(c.learner.cosine_power, 4.0);
        assert_eq!(c.protocol.phases[2].belt1, -0.6);
        assert_eq!(c.controller.gains.theta_y, -0.03);
        assert!(c.paths().contains(&"learner.exploration_std".to_string()));
    }

    #[test]
    fn bad_paths_and_values_name_the_path_and_what_is_valid() {
        let mut c = Config::default();
        let e = c.set_str("learner.learning_rat", "1").unwrap_err();
        assert_eq!(e.to_string(), "unknown setting `learner.learning_rat` (did you mean `learner.learning_rate`?)");
        let e = c.set_str("noise.energy_additive", "-0.1").unwrap_err();
        assert_eq!(e.to_string(), "`noise.energy_additive` = -0.1: must be a finite number >= 0");
        let e = c.set_str("learner.memory_length", "12").unwrap_err();
        assert_eq!(e.to_string(), "`learner.memory_length` = 12: must be at least 13: the regression has 13 columns");
        let e = c.set_str("learner.memory_length", "30.5").unwrap_err();
        assert!(e.to_string().contains("must be an integer"), "{e}");
        let e = c.set_str("learner.internal_model", "1").unwrap_err();
        assert!(e.to_string().contains("must be true or false"), "{e}");
        let e = c.set_str("protocol.phases.1.duration", "5").unwrap_err();
        assert!(e.to_string().contains("longer than the transition"), "{e}");
        let e = c.set_str("protocol.name", "x").unwrap_err();
        assert!(e.to_string().contains("not a number or boolean"), "{e}");
        // Nothing changed.
        assert_eq!(c, Config::default());
    }

    #[test]
    fn a_config_file_can_name_its_protocol() {
        let c = Config::overlay_str(
            &Config::default(),
            "protocol = \"leg-mass\"\n[learner]\nlearning_rate = 2e-4\n",
            "c.toml",
        )
        .unwrap();
        assert_eq!(c.protocol.name, "leg-mass");
        assert_eq!(c.learner.learning_rate, 2e-4);
        let e = Config::overlay_str(&Config::default(), "protocol = \"nope\"\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("unknown protocol"), "{e}");
        let e = Config::overlay_str(
            &Config::default(),
            "protocol = \"leg-mass\"\n[learner]\nlearnig_rate = 2e-4\n",
            "c.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("line 3") && e.to_string().contains("learnig_rate"), "{e}");
    }

    #[test]
    fn non_increasing_knots_are_rejected() {
        let text = "[protocol]\nknots = { t = [0.0, 10.0, 5.0], belt1 = [-0.35, -0.35, -0.35], belt2 = [-0.35, -0.35, -0.35] }\n";
        let e = Config::overlay_str(&Config::default(), text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("protocol.knots") && e.to_string().contains("strictly increasing"), "{e}");
    }

    #[test]
    fn overlay_keeps_the_base_and_reports_unknown_keys_with_their_line() {
        let base = Config::preset("seed2021").unwrap();
        let c = Config::overlay_str(&base, "[learner]\nlearning_rate = 0.001\n", "x.toml").unwrap();
        assert_eq!(c.learner.learning_rate, 0.001);
        assert_eq!(c.objective.energy_weight, 1.0);
        let e = Config::overlay_str(&base, "[learner]\nlearning_rat = 0.001\n", "x.toml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("x.toml: ") && msg.contains("line 2") && msg.contains("learning_rat"), "{msg}");
    }
}
