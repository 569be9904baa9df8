//! The one typed configuration of a job: body, controller, objective,
//! learner, noise, exoskeletons, physics switches, analysis and protocol,
//! with the reference's defaults (docs/model.md), presets, TOML loading,
//! dotted paths, and the one way a configuration is composed from a preset,
//! a file, a protocol and overrides.
//!
//! Each section is the type of the layer that uses it (`model::Body`,
//! `learner::LearnerParams`, `noise::NoiseLevels`, ...), which owns its
//! defaults and checks its own ranges.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::diagnostics::{did_you_mean, toml_message};
use crate::learner::{LearnerParams, ModelUpdate, NlmsPreconditioner};
pub use crate::model::{Body, Controller, Objective, Physics};
use crate::model::{Exoskeleton, MidstanceState, PeriodicExo, PhaseSwitches, SwitchWindow, WalkerParams};
pub use crate::noise::NoiseLevels;
use crate::paths::{LeafKind, OptionalLeaf};
use crate::protocol::{Protocol, ProtocolError};
use crate::validate::{Checks, Invalid, Rule};

/// Most strides a steady-state evaluation may settle, or average over.
pub const MAX_SETTLE_STRIDES: usize = 100_000;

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
    /// Locked to the periodic pulse: the phase-locking value of the pulse
    /// phase over the last `lock_window` strides above `lock_threshold`
    /// (the summary's `pulse_locking` and `pulse_locked_fraction`).
    pub lock_threshold: f64,
    pub lock_window: usize,
}

impl Default for Analysis {
    fn default() -> Self {
        let how = crate::model::steady::Settling::default();
        Analysis {
            gradient_check_every: 0,
            gradient_check_step: 1e-5,
            settle_strides: how.settle,
            average_strides: how.average,
            lock_threshold: 0.95,
            lock_window: 50,
        }
    }
}

impl Analysis {
    /// Checks the ranges; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.positive("gradient_check_step", self.gradient_check_step);
        let n = self.average_strides;
        c.require(n >= 1, "average_strides", n, Rule::AtLeast { min: 1 });
        let max = MAX_SETTLE_STRIDES as u64;
        c.require(n <= MAX_SETTLE_STRIDES, "average_strides", n, Rule::AtMost { max });
        let n = self.settle_strides;
        c.require(n <= MAX_SETTLE_STRIDES, "settle_strides", n, Rule::AtMost { max });
        let t = self.lock_threshold;
        c.require(t > 0.0 && t < 1.0, "lock_threshold", t, Rule::OpenUnitInterval);
        let w = self.lock_window;
        c.require(w >= 2, "lock_window", w, Rule::AtLeast { min: 2 });
        c.result()
    }

    /// How each steady-state cost of a gradient check is reached.
    pub fn settling(&self) -> crate::model::steady::Settling {
        crate::model::steady::Settling { settle: self.settle_strides, average: self.average_strides }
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

/// Settings whose value is a name, with their names: the configuration
/// stores a name's position among them (its code), and a setting takes
/// either, in a configuration file, a `--set` or a sweep axis.
pub const NAME_SETTINGS: &[(&str, &[&str])] =
    &[("learner.model_update", &ModelUpdate::NAMES), ("learner.nlms_preconditioner", &NlmsPreconditioner::NAMES)];

/// The names `path` takes, if its value is a name.
pub fn names_of(path: &str) -> Option<&'static [&'static str]> {
    NAME_SETTINGS.iter().find(|(p, _)| *p == path).map(|(_, names)| *names)
}

/// The paths that name a part of a configuration's [`Recipe`] rather than
/// a setting: the preset and the protocol. Given as `--set preset=NAME`,
/// in a sweep's `[set]` or as a sweep axis, they replace that part of the
/// recipe, and the configuration is composed from it as always.
pub const RECIPE_PARTS: [&str; 2] = ["preset", "protocol"];

/// Why a variant of a sweep's base (a value of its `preset` or `protocol`
/// axis) could not be composed: its configuration's error, as the message
/// the plan shows under the axis value. Kept as text: every job of the
/// variant is refused with it, and the error it comes from is not `Clone`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct VariantError(pub String);

/// A configuration error; `Display` is what the user reads.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{origin}: {source}")]
    Read { origin: String, source: std::io::Error },
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("unknown setting `{path}`{}", did_you_mean(.nearest.as_deref()))]
    UnknownPath { path: String, nearest: Option<String> },
    /// A path into a list, with an index past its end.
    #[error("unknown setting `{path}`: `{list}` has {len} entries, numbered 0 to {last}", last = .len - 1)]
    IndexOutOfRange { path: String, list: String, len: usize },
    /// A value of the wrong type for its setting.
    #[error("`{path}` = {value}: {source}")]
    Type { path: String, value: String, source: Box<crate::paths::PathError> },
    #[error(transparent)]
    Invalid(#[from] Invalid),
    #[error("unknown preset `{0}` (valid: {valid})", valid = PRESET_NAMES.join(", "))]
    UnknownPreset(String),
    /// A name setting given a name it does not take.
    #[error(
        "`{path}` = \"{name}\": unknown name; valid: {} (or their codes 0 to {})",
        .valid.join(", "), .valid.len() - 1
    )]
    UnknownName { path: String, name: String, valid: &'static [&'static str] },
    /// `preset` or `protocol` given something else than a name.
    #[error(
        "`{part}` = {value}: must be a name: {}",
        if *.part == "preset" { format!("a preset ({})", PRESET_NAMES.join(", ")) }
        else { format!("a built-in protocol ({}) or a protocol file", Protocol::preset_names().join(", ")) }
    )]
    PartNotAName { part: &'static str, value: String },
    /// A variant of a sweep's base that could not be composed.
    #[error(transparent)]
    Variant(VariantError),
    /// A configuration file naming another preset than the one given.
    #[error("{file}: names preset `{named}`, but the preset given is `{given}`: give one of them")]
    TwoPresets { file: String, named: String, given: String },
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
}

/// The part of a [`Recipe`] an error came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecipePart {
    Preset,
    File,
    Protocol,
    Set,
}

/// An error in composing a configuration: which part, and why.
#[derive(Debug, thiserror::Error)]
#[error("{source}")]
pub struct ComposeError {
    pub part: RecipePart,
    #[source]
    pub source: ConfigError,
}

/// How a configuration is put together, in this order: a preset, a
/// configuration file laid over it, a protocol (a built-in name or a file
/// path) replacing its protocol, then dotted-path overrides.
///
/// The preset may also be named by the file (`preset = "seed2021"`), and
/// both parts by the overrides (`preset`, `protocol`: [`RECIPE_PARTS`]),
/// which take their place in that order: an override's name wins over the
/// recipe's, which must agree with the file's.
#[derive(Debug, Clone, Default)]
pub struct Recipe<'a> {
    pub preset: Option<&'a str>,
    pub file: Option<&'a Path>,
    pub protocol: Option<&'a str>,
    pub set: &'a [(String, toml::Value)],
}

impl Config {
    /// A preset: `reference` (the 2024 defaults of docs/model.md) or
    /// `seed2021` (the seed paper's learner: kappa = mu = 0, lambda = 1).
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

    /// The configuration a recipe describes (preset `reference` if none).
    pub fn compose(r: &Recipe) -> Result<Config, ComposeError> {
        let at = |part| move |source| ComposeError { part, source };
        let named = |part: &'static str| match r.set.iter().rev().find(|(p, _)| p == part) {
            None => Ok(None),
            Some((_, toml::Value::String(name))) => Ok(Some(name.as_str())),
            Some((_, v)) => Err(at(RecipePart::Set)(ConfigError::PartNotAName { part, value: value_text(v) })),
        };
        let (set_preset, set_protocol) = (named("preset")?, named("protocol")?);
        let file = match r.file {
            Some(path) => Some((path, read_file(path).map_err(at(RecipePart::File))?)),
            None => None,
        };
        let file_preset = file.as_ref().and_then(|(_, text)| named_preset(text));
        let preset = match (set_preset, r.preset, file_preset.as_deref(), &file) {
            (Some(p), ..) => p,
            (None, Some(given), Some(named), Some((path, _))) if given != named => {
                let (file, named, given) = (path.display().to_string(), named.to_string(), given.to_string());
                return Err(at(RecipePart::File)(ConfigError::TwoPresets { file, named, given }));
            }
            (None, Some(p), ..) => p,
            (None, None, Some(named), _) => named,
            (None, None, None, _) => "reference",
        };
        let mut c = Config::preset(preset).map_err(at(RecipePart::Preset))?;
        if let Some((path, text)) = &file {
            c = Config::overlay_str(&c, text, &path.display().to_string()).map_err(at(RecipePart::File))?;
        }
        if let Some(p) = set_protocol.or(r.protocol) {
            c.protocol = Protocol::load(p).map_err(|e| at(RecipePart::Protocol)(e.into()))?;
            c.validate().map_err(at(RecipePart::Protocol))?;
        }
        let settings: Vec<(String, toml::Value)> =
            r.set.iter().filter(|(p, _)| !RECIPE_PARTS.contains(&p.as_str())).cloned().collect();
        c.set_many(&settings).map_err(at(RecipePart::Set))?;
        Ok(c)
    }

    /// Reads a configuration file on top of `base`: keys present in the file
    /// replace the base's; unknown keys are errors with line and column.
    pub fn overlay_file(base: &Config, path: &Path) -> Result<Config, ConfigError> {
        Config::overlay_str(base, &read_file(path)?, &path.display().to_string())
    }

    /// As [`Config::overlay_file`], from text; `origin` names it in errors.
    ///
    /// `protocol = "NAME"` (a built-in name, or a protocol file relative to
    /// `origin`'s folder) stands for that protocol's table; `preset = "NAME"`
    /// is the preset the file is laid over, which [`Config::compose`] reads
    /// ([`named_preset`]): here it is left out.
    pub fn overlay_str(base: &Config, text: &str, origin: &str) -> Result<Config, ConfigError> {
        let parse = |e: toml::de::Error| ConfigError::Parse { origin: origin.to_string(), message: toml_message(&e) };
        let mut overlay: toml::Table = toml::from_str(text).map_err(parse)?;
        let names_preset = matches!(overlay.get("preset"), Some(toml::Value::String(_)));
        if names_preset {
            overlay.remove("preset");
        }
        let names_protocol = matches!(overlay.get("protocol"), Some(toml::Value::String(_)));
        if let Some(toml::Value::String(name)) = overlay.get("protocol") {
            let p = Protocol::load_as(name, &Path::new(origin).parent().unwrap_or(Path::new(".")).join(name))?;
            overlay.insert("protocol".into(), toml::Value::try_from(&p).expect("protocol serializes"));
        }
        // Parse alone first (without the names): unknown keys and type errors get their location.
        let _: Config = toml::from_str(&without_name_lines(text, names_preset, names_protocol)).map_err(parse)?;
        let mut merged = toml::Table::try_from(base).expect("config serializes");
        merge(&mut merged, overlay);
        let c: Config = merged.try_into().map_err(parse)?;
        c.validate()?;
        Ok(c)
    }

    /// Every settable dotted path (numbers and booleans), in order.
    pub fn paths(&self) -> Vec<String> {
        let v = toml::Table::try_from(self).expect("config serializes");
        let mut out = Vec::new();
        crate::paths::leaves(&toml::Value::Table(v), "", &mut out);
        for leaf in self.optional_leaves() {
            if !out.contains(&leaf.path) {
                out.push(leaf.path);
            }
        }
        out
    }

    /// Settings that may be absent (unset) and can still be set by path:
    /// the unset options, and each phase's `ramp`, `exo`, `leg1_inertia`
    /// and `leg2_inertia` (written only where they differ from the default).
    pub fn optional_leaves(&self) -> Vec<OptionalLeaf> {
        let mut out: Vec<OptionalLeaf> = OPTIONAL_PATHS.iter().map(|(p, k)| OptionalLeaf::new(*p, *k)).collect();
        for i in 0..self.protocol.phases.len() {
            for (key, kind) in PHASE_OPTIONAL_KEYS {
                out.push(OptionalLeaf::new(format!("protocol.phases.{i}.{key}"), *kind));
            }
        }
        out
    }

    fn unknown(&self, path: &str) -> ConfigError {
        let known = self.paths();
        if let Some((list, len)) = list_past_its_end(path, &known) {
            return ConfigError::IndexOutOfRange { path: path.to_string(), list, len };
        }
        let nearest = crate::diagnostics::nearest(path, known.iter().map(String::as_str)).map(str::to_string);
        ConfigError::UnknownPath { path: path.to_string(), nearest }
    }

    /// Sets one setting by dotted path (e.g. `learner.learning_rate`) and
    /// validates the result.
    pub fn set(&mut self, path: &str, value: toml::Value) -> Result<(), ConfigError> {
        self.set_many(&[(path.to_string(), value)])
    }

    /// Sets several settings at once (one conversion, one validation): what
    /// a sweep job does with its swept values.
    pub fn set_many(&mut self, assignments: &[(String, toml::Value)]) -> Result<(), ConfigError> {
        if assignments.is_empty() {
            return Ok(());
        }
        let coded = assignments
            .iter()
            .map(|(p, v)| Ok((p.clone(), name_as_code(p, v)?)))
            .collect::<Result<Vec<_>, ConfigError>>()?;
        let updated = crate::paths::set_many(self, &coded, &self.optional_leaves()).map_err(|(path, e)| match e {
            crate::paths::PathError::Unknown => self.unknown(&path),
            // A word given to a number or boolean: shown as the word, as it was
            // typed on a command line (it reads as a name only because names are
            // values too).
            crate::paths::PathError::NotAValue(word) => ConfigError::Type {
                path,
                value: word.clone(),
                source: Box::new(crate::paths::PathError::NotAValue(word)),
            },
            source => ConfigError::Type {
                value: assignments.iter().find(|(p, _)| *p == path).map_or(String::new(), |(_, v)| value_text(v)),
                path,
                source: Box::new(source),
            },
        })?;
        updated.validate()?;
        *self = updated;
        Ok(())
    }

    /// `set` with the value given as text (`0.001`, `30`, `true`).
    pub fn set_str(&mut self, path: &str, text: &str) -> Result<(), ConfigError> {
        let value = crate::paths::parse_value(text).map_err(|source| ConfigError::Type {
            path: path.to_string(),
            value: text.to_string(),
            source: Box::new(source),
        })?;
        self.set(path, value)
    }

    /// The value at a dotted path, as TOML.
    pub fn get(&self, path: &str) -> Option<toml::Value> {
        crate::paths::get(self, path)
    }

    /// Checks every value's range; the error names the path and what is valid.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new("");
        c.merge(self.learner.validate("learner"));
        c.merge(self.noise.validate("noise"));
        c.merge(self.objective.validate("objective"));
        c.merge(self.body.validate("body"));
        c.merge(self.controller.validate("controller"));
        c.merge(self.exo.validate("exo"));
        c.merge(self.periodic_exo.validate("periodic_exo"));
        c.merge(self.physics.validate("physics"));
        c.merge(self.analysis.validate("analysis"));
        c.result()?;
        self.protocol.validate()?;
        Ok(())
    }

    /// The walker's physics parameters from this configuration.
    pub fn walker_params(&self) -> WalkerParams {
        WalkerParams {
            body: self.body.clone(),
            controller: self.controller.clone(),
            objective: self.objective.clone(),
            physics: self.physics.clone(),
            exo: self.exo,
            periodic_exo: self.periodic_exo,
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
        self.body.initial_state()
    }

    /// The configuration as TOML text (for metadata and `--print-config`).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("config serializes")
    }
}

/// Options that may be unset and can still be set by path, with their type.
pub const OPTIONAL_PATHS: &[(&str, LeafKind)] = &[
    ("noise.context", LeafKind::Float),
    ("protocol.fast_belt", LeafKind::Integer),
    ("protocol.strides", LeafKind::Integer),
    // The learner variants, written only where they differ from the
    // reference (docs/model.md §5.8-5.10).
    ("learner.gradient_horizon", LeafKind::Integer),
    ("learner.model_update", LeafKind::Integer),
    ("learner.forgetting", LeafKind::Float),
    ("learner.nlms_step", LeafKind::Float),
    ("learner.nlms_preconditioner", LeafKind::Integer),
    ("learner.adaptive_rate", LeafKind::Boolean),
    ("learner.adaptive_scale", LeafKind::Float),
];

/// The keys of a protocol phase that a protocol file may leave out.
pub const PHASE_OPTIONAL_KEYS: &[(&str, LeafKind)] = &[
    ("ramp", LeafKind::Float),
    ("exo", LeafKind::Boolean),
    ("leg1_inertia", LeafKind::Float),
    ("leg2_inertia", LeafKind::Float),
];

/// The text without its `preset = "NAME"` and `protocol = "NAME"` lines
/// (checked on their own).
fn without_name_lines(text: &str, preset: bool, protocol: bool) -> String {
    let names = |l: &str, key: &str| l.trim_start().starts_with(key) && l.contains('=') && l.contains('"');
    text.lines()
        .map(|l| if (preset && names(l, "preset")) || (protocol && names(l, "protocol")) { "" } else { l })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A configuration file's text.
fn read_file(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Read { origin: path.display().to_string(), source })
}

/// The preset a configuration file names (`preset = "NAME"` at its top),
/// if it does.
pub fn named_preset(text: &str) -> Option<String> {
    match toml::from_str::<toml::Table>(text).ok()?.get("preset")? {
        toml::Value::String(name) => Some(name.clone()),
        _ => None,
    }
}

/// A name setting's name as its code (other values as they are).
fn name_as_code(path: &str, value: &toml::Value) -> Result<toml::Value, ConfigError> {
    match (names_of(path), value) {
        (Some(valid), toml::Value::String(name)) => match valid.iter().position(|n| n == name) {
            Some(code) => Ok(toml::Value::Integer(code as i64)),
            None => Err(ConfigError::UnknownName { path: path.to_string(), name: name.clone(), valid }),
        },
        _ => Ok(value.clone()),
    }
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

/// A value as a message echoes it: a huge float in exponent form (`1e300`,
/// not its 301 digits).
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) if f.is_finite() && f.abs() >= 1e16 => format!("{f:e}"),
        v => v.to_string(),
    }
}

/// If `path` indexes a list of settings past its end (`protocol.phases.9.ramp`
/// of four phases), the list's path and length: a suggestion of another
/// index would name an unrelated entry.
fn list_past_its_end(path: &str, known: &[String]) -> Option<(String, usize)> {
    let parts: Vec<&str> = path.split('.').collect();
    parts.iter().enumerate().skip(1).find_map(|(i, part)| {
        let index: usize = part.parse().ok()?;
        let list = parts[..i].join(".");
        let head = format!("{list}.");
        let entry = |k: &String| -> Option<usize> {
            let rest = k.strip_prefix(&head)?;
            rest.split('.').next()?.parse().ok()
        };
        let len = known.iter().filter_map(entry).max()? + 1;
        (index >= len).then_some((list, len))
    })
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
    fn every_phase_key_the_readme_lists_can_be_set_even_where_the_protocol_leaves_it_out() {
        let mut c = Config::default();
        c.set_str("protocol.phases.2.ramp", "20").unwrap();
        c.set_str("protocol.phases.2.leg1_inertia", "1.1").unwrap();
        c.set_str("protocol.phases.3.leg2_inertia", "2").unwrap();
        c.set_str("protocol.phases.1.exo", "true").unwrap();
        assert_eq!(c.protocol.phases[2].ramp, Some(20.0));
        assert_eq!(c.protocol.phases[2].leg1_inertia, 1.1);
        assert_eq!(c.protocol.phases[3].leg2_inertia, 2.0);
        assert!(c.protocol.phases[1].exo);
        assert_eq!(c.get("protocol.phases.2.ramp"), Some(toml::Value::Float(20.0)));
        for p in ["protocol.phases.0.ramp", "protocol.phases.3.exo", "protocol.phases.0.leg2_inertia"] {
            assert!(c.paths().iter().any(|q| q == p), "{p}");
        }
        let e = c.set_str("protocol.phases.1.exo", "1").unwrap_err();
        assert_eq!(e.to_string(), "`protocol.phases.1.exo` = 1: must be true or false");
        let e = c.set_str("protocol.phases.2.leg1_inertia", "0.5").unwrap_err();
        assert_eq!(e.to_string(), "`protocol.phases.2.leg1_inertia` = 0.5: must be a finite inertia ratio >= 1");
        let e = c.set_str("protocol.phases.4.ramp", "1").unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown setting `protocol.phases.4.ramp`: `protocol.phases` has 4 entries, numbered 0 to 3"
        );
        let e = c.set_str("learner.initial_set_points.8", "0").unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown setting `learner.initial_set_points.8`: `learner.initial_set_points` has 8 entries, numbered 0 to 7"
        );
        let e = c.set_str("protocol.phases.2.rmp", "1").unwrap_err();
        assert_eq!(e.to_string(), "unknown setting `protocol.phases.2.rmp` (did you mean `protocol.phases.2.ramp`?)");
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
        let e = c.set_many(&[("protocol.strides".into(), toml::Value::Float(1e300))]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "`protocol.strides` = 1e300: must be an integer of magnitude below 9e15 (no setting needs more)"
        );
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
    fn a_name_setting_takes_its_name_or_its_code() {
        let mut c = Config::default();
        c.set_str("learner.model_update", "rls").unwrap();
        assert_eq!(c.learner.model_update, ModelUpdate::Rls);
        c.set_str("learner.model_update", "\"nlms\"").unwrap();
        assert_eq!(c.learner.model_update, ModelUpdate::Nlms);
        c.set_str("learner.model_update", "0").unwrap();
        assert_eq!(c.learner.model_update, ModelUpdate::Window);
        let e = c.set_str("learner.model_update", "lms").unwrap_err();
        assert_eq!(
            e.to_string(),
            "`learner.model_update` = \"lms\": unknown name; valid: window, rls, nlms (or their codes 0 to 2)"
        );
        let e = c.set_str("learner.learning_rate", "fast").unwrap_err();
        assert_eq!(e.to_string(), "`learner.learning_rate` = fast: `fast` is not a number or boolean");
        assert_eq!(names_of("learner.model_update"), Some(&["window", "rls", "nlms"][..]));
        assert_eq!(names_of("learner.learning_rate"), None);
    }

    #[test]
    fn overrides_and_a_config_file_name_the_preset_and_the_protocol() {
        let set = |pairs: &[(&str, &str)]| -> Vec<(String, toml::Value)> {
            pairs.iter().map(|(p, v)| (p.to_string(), toml::Value::String(v.to_string()))).collect()
        };
        let s = set(&[("protocol", "split-savings"), ("preset", "seed2021"), ("learner.model_update", "rls")]);
        let c = Config::compose(&Recipe { protocol: Some("leg-mass"), set: &s, ..Recipe::default() }).unwrap();
        assert_eq!((c.protocol.name.as_str(), c.objective.energy_weight), ("split-savings", 1.0));
        assert_eq!(c.learner.model_update, ModelUpdate::Rls);
        let bad = vec![("protocol".to_string(), toml::Value::Integer(3))];
        let e = Config::compose(&Recipe { set: &bad, ..Recipe::default() }).unwrap_err();
        assert_eq!(e.part, RecipePart::Set);
        assert!(
            e.to_string().starts_with("`protocol` = 3: must be a name: a built-in protocol (classic-split, "),
            "{e}"
        );
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("c.toml");
        std::fs::write(&file, "preset = \"seed2021\"\n[learner]\nlearning_rate = 2e-4\n").unwrap();
        let c = Config::compose(&Recipe { file: Some(&file), ..Recipe::default() }).unwrap();
        assert_eq!((c.objective.energy_weight, c.learner.learning_rate), (1.0, 2e-4));
        let same = Config::compose(&Recipe { preset: Some("seed2021"), file: Some(&file), ..Recipe::default() });
        assert_eq!(same.unwrap(), c);
        let e = Config::compose(&Recipe { preset: Some("reference"), file: Some(&file), ..Recipe::default() });
        assert_eq!(
            e.unwrap_err().to_string(),
            format!(
                "{}: names preset `seed2021`, but the preset given is `reference`: give one of them",
                file.display()
            )
        );
        std::fs::write(&file, "preset = \"seed2020\"\n").unwrap();
        let e = Config::compose(&Recipe { file: Some(&file), ..Recipe::default() }).unwrap_err();
        assert_eq!(e.to_string(), "unknown preset `seed2020` (valid: reference, seed2021)");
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
