//! Protocols: belt speeds over time, written as phases in seconds (MODEL.md
//! §1) or as raw knots in model time, with the built-in presets shipped in
//! `protocols/`.

use serde::{Deserialize, Serialize};

use crate::model::schedule::{Phase, knots_from_phases, run_length_strides};
use crate::model::{Belt, Schedule, TAU};

/// Built-in protocols: name and TOML text (the files in `protocols/`).
pub const PRESETS: &[(&str, &str)] = &[
    ("classic-split", include_str!("../protocols/classic-split.toml")),
    ("split-savings", include_str!("../protocols/split-savings.toml")),
    ("tied-speed-changes", include_str!("../protocols/tied-speed-changes.toml")),
    ("gradual-split", include_str!("../protocols/gradual-split.toml")),
    ("exoskeleton", include_str!("../protocols/exoskeleton.toml")),
    ("exoskeleton-long", include_str!("../protocols/exoskeleton-long.toml")),
    ("leg-mass", include_str!("../protocols/leg-mass.toml")),
    ("periodic-exo", include_str!("../protocols/periodic-exo.toml")),
];

/// One phase: a duration in seconds (its ramp included) and belt speeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolPhase {
    /// A name for tables and plots ("baseline", "split", ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Seconds, including the ramp from the previous phase.
    pub duration: f64,
    pub belt1: f64,
    pub belt2: f64,
    /// Ramp into this phase in seconds; default: the protocol's `transition`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp: Option<f64>,
    /// The exoskeletons (`[exo]`, `[periodic_exo]`) act in this phase. If no
    /// phase says so, they act throughout (from their start time).
    #[serde(default, skip_serializing_if = "is_false")]
    pub exo: bool,
    /// Added leg mass: inertia ratio of leg 1 / leg 2 in this phase (>= 1;
    /// MODEL.md §7).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub leg1_inertia: f64,
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub leg2_inertia: f64,
}

fn is_false(b: &bool) -> bool {
    !*b
}
fn one() -> f64 {
    1.0
}
fn is_one(x: &f64) -> bool {
    *x == 1.0
}

/// Raw knots in model time (the golden sidecars' `[schedule]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Knots {
    pub t: Vec<f64>,
    pub belt1: Vec<f64>,
    pub belt2: Vec<f64>,
}

/// A protocol: phases (or knots), the transition time, which belt is fast,
/// and how many strides to walk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "Protocol::empty")]
pub struct Protocol {
    pub name: String,
    /// Ramp between phases, seconds (MODEL.md §1).
    pub transition: f64,
    pub phases: Vec<ProtocolPhase>,
    /// Knots in model time, instead of phases.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub knots: Option<Knots>,
    /// The fast belt for the asymmetry metrics (MODEL.md §8); by default
    /// the faster belt of the first split phase, or 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fast_belt: Option<u8>,
    /// Strides to walk; by default the run-length rule of MODEL.md §1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strides: Option<usize>,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol::preset("classic-split").expect("built-in protocol parses")
    }
}

/// Where a phase lies in model time and strides.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSpan {
    pub label: String,
    /// Start of the phase (start of its ramp), end of the ramp, end.
    pub start: f64,
    pub ramp_end: f64,
    pub end: f64,
    pub belt1: f64,
    pub belt2: f64,
    /// Per-phase switches (see [`ProtocolPhase`]).
    pub exo: bool,
    pub inertia: [f64; 2],
}

impl PhaseSpan {
    pub fn is_split(&self) -> bool {
        self.belt1 != self.belt2
    }
}

impl Protocol {
    /// No phases, 10 s transitions: what a protocol file's absent keys default to.
    pub fn empty() -> Protocol {
        Protocol {
            name: String::new(),
            transition: 10.0,
            phases: Vec::new(),
            knots: None,
            fast_belt: None,
            strides: None,
        }
    }

    /// A built-in protocol by name.
    pub fn preset(name: &str) -> Option<Protocol> {
        PRESETS.iter().find(|(n, _)| *n == name).map(|(n, text)| {
            toml::from_str(text).unwrap_or_else(|e| panic!("built-in protocol {n} does not parse: {e}"))
        })
    }

    /// Names of the built-in protocols.
    pub fn preset_names() -> Vec<&'static str> {
        PRESETS.iter().map(|(n, _)| *n).collect()
    }

    fn physical_phases(&self) -> Vec<Phase> {
        self.phases
            .iter()
            .map(|p| Phase { duration: p.duration, belt1: p.belt1, belt2: p.belt2, ramp: p.ramp })
            .collect()
    }

    /// The belt schedule (MODEL.md §1).
    pub fn schedule(&self) -> Result<Schedule, crate::model::ScheduleError> {
        match &self.knots {
            Some(k) => Schedule::new(k.t.clone(), k.belt1.clone(), k.belt2.clone()),
            None => {
                let (t, v1, v2) = knots_from_phases(&self.physical_phases(), self.transition);
                Schedule::new(t, v1, v2)
            }
        }
    }

    /// Strides to walk: the override, or the run-length rule.
    pub fn strides(&self, schedule: &Schedule) -> usize {
        self.strides.unwrap_or_else(|| run_length_strides(schedule.t_last()))
    }

    /// The fast belt (MODEL.md §8).
    pub fn fast_belt(&self) -> Belt {
        match self.fast_belt {
            Some(2) => Belt::Two,
            Some(_) => Belt::One,
            None => {
                let split = self.spans().into_iter().find(|s| s.is_split());
                match split {
                    // Speeds are negative: the fast belt has the larger magnitude.
                    Some(s) if s.belt2.abs() > s.belt1.abs() => Belt::Two,
                    _ => Belt::One,
                }
            }
        }
    }

    /// The phases in model time. With knots, each constant-speed stretch is
    /// a phase and the ramp before it belongs to it.
    pub fn spans(&self) -> Vec<PhaseSpan> {
        let label_for = |i: usize, v1: f64, v2: f64, given: Option<&String>| {
            given.cloned().unwrap_or_else(|| format!("{}{}", if v1 == v2 { "tied" } else { "split" }, i + 1))
        };
        match &self.knots {
            None => {
                let mut spans = Vec::new();
                let mut c = 0.0;
                for (i, p) in self.phases.iter().enumerate() {
                    let start = c / TAU;
                    let ramp = if i == 0 { 0.0 } else { p.ramp.unwrap_or(self.transition) };
                    c += p.duration;
                    spans.push(PhaseSpan {
                        label: label_for(i, p.belt1, p.belt2, p.label.as_ref()),
                        start,
                        ramp_end: start + ramp / TAU,
                        end: c / TAU,
                        belt1: p.belt1,
                        belt2: p.belt2,
                        exo: p.exo,
                        inertia: [p.leg1_inertia, p.leg2_inertia],
                    });
                }
                spans
            }
            Some(k) => {
                let mut spans = Vec::new();
                let mut start = 0.0;
                for j in 0..k.t.len().saturating_sub(1) {
                    let flat = k.belt1[j] == k.belt1[j + 1] && k.belt2[j] == k.belt2[j + 1];
                    if flat {
                        let i = spans.len();
                        spans.push(PhaseSpan {
                            label: label_for(i, k.belt1[j], k.belt2[j], None),
                            start,
                            ramp_end: k.t[j],
                            end: k.t[j + 1],
                            belt1: k.belt1[j],
                            belt2: k.belt2[j],
                            exo: false,
                            inertia: [1.0, 1.0],
                        });
                        start = k.t[j + 1];
                    }
                }
                spans
            }
        }
    }
}

impl Protocol {
    /// A built-in protocol by name, or a protocol TOML file.
    pub fn load(name_or_file: &str) -> Result<Protocol, crate::config::ConfigError> {
        use crate::config::ConfigError;
        if let Some(p) = Protocol::preset(name_or_file) {
            return Ok(p);
        }
        let path = std::path::Path::new(name_or_file);
        if !path.is_file() {
            return Err(ConfigError::UnknownProtocol(name_or_file.to_string()));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::Parse { origin: name_or_file.to_string(), message: e.to_string() })?;
        let mut p: Protocol = toml::from_str(&text).map_err(|e| ConfigError::Parse {
            origin: name_or_file.to_string(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        if p.name.is_empty() {
            p.name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        }
        Ok(p)
    }
}
