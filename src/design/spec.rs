//! The `[design]` table of a sweep spec: which design, its size, and the
//! parameters it varies with their ranges.
//!
//! ```toml
//! [design]
//! kind = "sobol"          # "sobol" | "morris" | "lhs" | "random"
//! samples = 1024          # sobol: N, a power of two; lhs, random: points
//! second_order = false    # sobol: N(D+2) points, or N(2D+2) with second order
//! scramble = true         # sobol: false = the plain Sobol' sequence
//! [design.parameters]
//! "learner.learning_rate"  = { range = [1e-5, 1e-3], scale = "log" }
//! "noise.motor_unresolved" = { range = [0.0, 2e-3] }
//! ```
//!
//! Morris takes `trajectories` (`r`) and `levels` (`p`), SALib's names. The
//! defaults are SALib 1.6's: `second_order = true`, `scramble = true`,
//! `levels = 4`; `samples` and `trajectories` have none. The parameters are
//! the design's columns in the order written (the layout depends on it).

use super::morris::Morris;
use super::saltelli::Saltelli;
use super::sample::{self, Sample};
use super::{Design, DesignError, Parameter, Problem, Scale};

const SOBOL_KEYS: &[&str] = &["kind", "samples", "second_order", "scramble", "parameters"];
const MORRIS_KEYS: &[&str] = &["kind", "trajectories", "levels", "parameters"];
const SAMPLE_KEYS: &[&str] = &["kind", "samples", "parameters"];

/// Which design, with its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Saltelli's scheme over the Sobol' sequence: `samples` = `N`.
    Sobol { samples: u64, second_order: bool, scramble: bool },
    /// Morris trajectories: `r` of them on a `p`-level grid.
    Morris { trajectories: u64, levels: u64 },
    /// A Latin hypercube of `samples` points.
    Lhs { samples: u64 },
    /// `samples` independent uniform points.
    Random { samples: u64 },
}

impl Kind {
    /// The names of the kinds, as `kind` takes them.
    pub const NAMES: [&'static str; 4] = ["sobol", "morris", "lhs", "random"];

    /// This kind's name.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Sobol { .. } => "sobol",
            Kind::Morris { .. } => "morris",
            Kind::Lhs { .. } => "lhs",
            Kind::Random { .. } => "random",
        }
    }
}

/// A checked `[design]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    pub kind: Kind,
    pub problem: Problem,
}

/// A built design, of any kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Built {
    Saltelli(Saltelli),
    Morris(Morris),
    Sample(Sample),
}

impl Built {
    fn design(&self) -> &dyn Design {
        match self {
            Built::Saltelli(d) => d,
            Built::Morris(d) => d,
            Built::Sample(d) => d,
        }
    }
}

impl Design for Built {
    fn parameters(&self) -> usize {
        self.design().parameters()
    }

    fn rows(&self) -> usize {
        self.design().rows()
    }

    fn unit_row(&self, row: usize, out: &mut [f64]) {
        self.design().unit_row(row, out)
    }
}

impl DesignSpec {
    /// Reads and checks the `[design]` table: every error names its key.
    pub fn from_table(table: &toml::Table) -> Result<DesignSpec, DesignError> {
        let kind_name = match table.get("kind") {
            None => {
                return Err(DesignError::MissingKey {
                    key: "kind",
                    what: "give kind = \"sobol\", \"morris\", \"lhs\" or \"random\"",
                });
            }
            Some(toml::Value::String(s)) => s.as_str(),
            Some(v) => return Err(wrong("kind", v, "a string: sobol, morris, lhs or random")),
        };
        let (name, keys) = match kind_name {
            "sobol" => ("sobol", SOBOL_KEYS),
            "morris" => ("morris", MORRIS_KEYS),
            "lhs" => ("lhs", SAMPLE_KEYS),
            "random" => ("random", SAMPLE_KEYS),
            other => return Err(DesignError::UnknownKind { kind: other.to_string() }),
        };
        if let Some(key) = table.keys().find(|k| !keys.contains(&k.as_str())) {
            return Err(DesignError::UnknownKey { key: key.clone(), kind: name, valid: keys });
        }
        let problem = parameters(table)?;
        let d = problem.len();
        let kind = match name {
            "sobol" => {
                let samples = count(table, "samples", "give the number of samples N, a power of two")?;
                Saltelli::check(d, samples)?;
                Kind::Sobol {
                    samples,
                    second_order: flag(table, "second_order", true)?,
                    scramble: flag(table, "scramble", true)?,
                }
            }
            "morris" => {
                let trajectories = count(table, "trajectories", "give the number of trajectories r")?;
                let levels = match table.get("levels") {
                    None => 4,
                    Some(_) => count(table, "levels", "")?,
                };
                Morris::check(d, trajectories, levels)?;
                Kind::Morris { trajectories, levels }
            }
            _ => {
                let samples = count(table, "samples", "give the number of points")?;
                sample::check(d, samples)?;
                if name == "lhs" { Kind::Lhs { samples } } else { Kind::Random { samples } }
            }
        };
        Ok(DesignSpec { kind, problem })
    }

    /// How many rows the design has (without drawing it).
    pub fn rows(&self) -> usize {
        let d = self.problem.len();
        match self.kind {
            Kind::Sobol { samples, second_order, .. } => samples as usize * super::block_len(d, second_order),
            Kind::Morris { trajectories, .. } => trajectories as usize * (d + 1),
            Kind::Lhs { samples } | Kind::Random { samples } => samples as usize,
        }
    }

    /// The design, its random draws (scramble, trajectories, points) from
    /// `seed`.
    pub fn build(&self, seed: u64) -> Result<Built, DesignError> {
        let d = self.problem.len();
        Ok(match self.kind {
            Kind::Sobol { samples, second_order, scramble } => {
                Built::Saltelli(Saltelli::new(d, samples, second_order, scramble.then_some(seed))?)
            }
            Kind::Morris { trajectories, levels } => Built::Morris(Morris::new(d, trajectories, levels, seed)?),
            Kind::Lhs { samples } => Built::Sample(Sample::latin(d, samples, seed)?),
            Kind::Random { samples } => Built::Sample(Sample::random(d, samples, seed)?),
        })
    }

    /// An error if a design parameter is also among `swept` (the grid's and
    /// zip groups' paths).
    pub fn check_not_swept<'a>(&self, swept: impl IntoIterator<Item = &'a str>) -> Result<(), DesignError> {
        let swept: Vec<&str> = swept.into_iter().collect();
        match self.problem.parameters.iter().find(|p| swept.contains(&p.name.as_str())) {
            Some(p) => Err(DesignError::AlsoSwept { parameter: p.name.clone() }),
            None => Ok(()),
        }
    }
}

fn wrong(key: &str, value: &toml::Value, expected: &'static str) -> DesignError {
    DesignError::WrongType { key: key.to_string(), value: value.to_string(), expected }
}

/// A required positive integer (`what` says what to give when missing).
fn count(table: &toml::Table, key: &'static str, what: &'static str) -> Result<u64, DesignError> {
    match table.get(key) {
        None => Err(DesignError::MissingKey { key, what }),
        Some(toml::Value::Integer(i)) if *i >= 0 => Ok(*i as u64),
        Some(v) => Err(wrong(key, v, "a non-negative integer")),
    }
}

/// An optional boolean.
fn flag(table: &toml::Table, key: &'static str, default: bool) -> Result<bool, DesignError> {
    match table.get(key) {
        None => Ok(default),
        Some(toml::Value::Boolean(b)) => Ok(*b),
        Some(v) => Err(wrong(key, v, "true or false")),
    }
}

/// The `[design.parameters]` table, in the order written.
fn parameters(table: &toml::Table) -> Result<Problem, DesignError> {
    let entries = match table.get("parameters") {
        None => return Err(DesignError::NoParameters),
        Some(toml::Value::Table(t)) => t,
        Some(v) => return Err(wrong("parameters", v, "a table of \"path\" = { range = [lo, hi] }")),
    };
    let list = entries.iter().map(|(name, value)| parameter(name, value)).collect::<Result<Vec<_>, _>>()?;
    Problem::new(list)
}

/// One `"path" = { range = [lo, hi], scale = "..." }`.
fn parameter(name: &str, value: &toml::Value) -> Result<Parameter, DesignError> {
    let key = format!("parameters.\"{name}\"");
    let toml::Value::Table(t) = value else {
        return Err(wrong(&key, value, "a table like { range = [lo, hi] } or { range = [lo, hi], scale = \"log\" }"));
    };
    if let Some(k) = t.keys().find(|k| !matches!(k.as_str(), "range" | "scale")) {
        return Err(DesignError::UnknownParameterKey { parameter: name.to_string(), key: k.clone() });
    }
    let range_key = format!("{key}.range");
    let number = |v: &toml::Value| match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let (lo, hi) = match t.get("range") {
        None => return Err(DesignError::MissingKey { key: "parameters.<path>.range", what: "give range = [lo, hi]" }),
        Some(toml::Value::Array(a)) if a.len() == 2 => match (number(&a[0]), number(&a[1])) {
            (Some(lo), Some(hi)) => (lo, hi),
            _ => return Err(wrong(&range_key, &t["range"], "[lo, hi], two numbers")),
        },
        Some(v) => return Err(wrong(&range_key, v, "[lo, hi], two numbers")),
    };
    let scale = match t.get("scale") {
        None => Scale::Linear,
        Some(toml::Value::String(s)) => Scale::parse(name, s)?,
        Some(v) => return Err(wrong(&format!("{key}.scale"), v, "\"linear\" or \"log\"")),
    };
    Parameter::new(name, lo, hi, scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<DesignSpec, DesignError> {
        let doc: toml::Table = text.parse().expect("TOML");
        DesignSpec::from_table(doc["design"].as_table().expect("[design]"))
    }

    const PARAMS: &str = "[design.parameters]\n\"learner.learning_rate\" = { range = [1e-5, 1e-3], scale = \"log\" }\n\
                          \"noise.motor_unresolved\" = { range = [0, 2e-3] }\n";

    #[test]
    fn a_sobol_table_is_read_with_salibs_defaults() {
        let s = spec(&format!("[design]\nkind = \"sobol\"\nsamples = 64\n{PARAMS}")).unwrap();
        assert_eq!(s.kind, Kind::Sobol { samples: 64, second_order: true, scramble: true });
        let names: Vec<&str> = s.problem.parameters.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["learner.learning_rate", "noise.motor_unresolved"], "in the order written");
        assert_eq!(s.problem.parameters[0].scale, Scale::Log);
        assert_eq!((s.problem.parameters[1].lo, s.problem.parameters[1].hi), (0.0, 2e-3));
        let built = s.build(3).unwrap();
        assert_eq!((built.rows(), s.rows()), (64 * 6, 64 * 6));
        let plain =
            spec(&format!("[design]\nkind = \"sobol\"\nsamples = 8\nscramble = false\nsecond_order = false\n{PARAMS}"))
                .unwrap();
        assert_eq!(plain.build(1).unwrap(), plain.build(2).unwrap(), "unscrambled: the seed plays no part");
        assert_eq!(plain.build(1).unwrap().rows(), 8 * 4);
    }

    #[test]
    fn parameters_are_the_columns_in_the_order_written() {
        let text = "[design]\nkind = \"lhs\"\nsamples = 4\n[design.parameters]\n\"z.last\" = { range = [0, 1] }\n\
                    \"a.first\" = { range = [0, 1] }\n\"m.middle\" = { range = [0, 1] }\n";
        let names: Vec<String> = spec(text).unwrap().problem.parameters.into_iter().map(|p| p.name).collect();
        assert_eq!(names, ["z.last", "a.first", "m.middle"]);
    }

    #[test]
    fn morris_lhs_and_random_tables_are_read() {
        let m = spec(&format!("[design]\nkind = \"morris\"\ntrajectories = 10\n{PARAMS}")).unwrap();
        assert_eq!(m.kind, Kind::Morris { trajectories: 10, levels: 4 });
        assert_eq!((m.build(0).unwrap().rows(), m.rows()), (30, 30));
        let l = spec(&format!("[design]\nkind = \"lhs\"\nsamples = 7\n{PARAMS}")).unwrap();
        assert_eq!(l.build(0).unwrap().rows(), 7);
        let r = spec(&format!("[design]\nkind = \"random\"\nsamples = 5\n{PARAMS}")).unwrap();
        assert_eq!((r.kind.name(), r.build(0).unwrap().rows()), ("random", 5));
    }

    #[test]
    fn bad_tables_get_errors_naming_the_key() {
        let e = |t: &str| spec(&format!("[design]\n{t}\n{PARAMS}")).unwrap_err().to_string();
        assert_eq!(
            e("kind = \"halton\""),
            "`design.kind` = \"halton\": unknown design; valid kinds: sobol, morris, lhs, random"
        );
        assert_eq!(
            e("samples = 8"),
            "`design.kind` is missing: give kind = \"sobol\", \"morris\", \"lhs\" or \"random\""
        );
        assert_eq!(
            e("kind = \"sobol\"\nsamples = 1000"),
            "`design.samples` = 1000: a Sobol' design needs a power of two (the sequence is balanced at powers of \
             two), e.g. 512 or 1024"
        );
        assert_eq!(e("kind = \"sobol\""), "`design.samples` is missing: give the number of samples N, a power of two");
        assert_eq!(e("kind = \"sobol\"\nsamples = 8.0"), "`design.samples` = 8.0: must be a non-negative integer");
        assert_eq!(
            e("kind = \"sobol\"\nsamples = 8\ntrajectories = 4"),
            "`design.trajectories`: not a key of a sobol design; its keys: kind, samples, second_order, scramble, \
             parameters"
        );
        assert_eq!(e("kind = \"sobol\"\nsamples = 8\nscramble = 1"), "`design.scramble` = 1: must be true or false");
        assert_eq!(
            e("kind = \"morris\"\ntrajectories = 4\nlevels = 3"),
            "`design.levels` = 3: must be an even number from 2 to 1048576 (the grid jump levels/(2(levels-1)) \
             pairs each level of the lower half with one of the upper half)"
        );
    }

    #[test]
    fn bad_parameters_get_errors_naming_the_parameter() {
        let e = |p: &str| {
            spec(&format!("[design]\nkind = \"lhs\"\nsamples = 4\n[design.parameters]\n{p}")).unwrap_err().to_string()
        };
        assert_eq!(
            e("\"a.b\" = { range = [2, 1] }"),
            "`design.parameters.\"a.b\".range` = [2.0, 1.0] is reversed: give it as [1.0, 2.0] (lower bound first)"
        );
        assert_eq!(
            e("\"a.b\" = { range = [1, 1] }"),
            "`design.parameters.\"a.b\".range` = [1.0, 1.0] is empty: the upper bound must be above the lower"
        );
        assert_eq!(
            e("\"a.b\" = { range = [0, 1], scale = \"log\" }"),
            "`design.parameters.\"a.b\".range` = [0.0, 1.0] with scale = \"log\": both bounds must be > 0 (the range \
             maps as lo*(hi/lo)^u)"
        );
        assert_eq!(
            e("\"a.b\" = { range = [0, 1], scale = \"exp\" }"),
            "`design.parameters.\"a.b\".scale` = \"exp\": valid scales: linear, log"
        );
        assert_eq!(
            e("\"a.b\" = { range = [0, \"x\"] }"),
            "`design.parameters.\"a.b\".range` = [0, \"x\"]: must be [lo, hi], two numbers"
        );
        assert_eq!(
            e("\"a.b\" = { range = [0, 1], step = 2 }"),
            "`design.parameters.\"a.b\"`: unknown key `step`; a parameter has `range = [lo, hi]` and optionally \
             `scale = \"linear\"` or `\"log\"`"
        );
        assert_eq!(
            e("\"a.b\" = [0, 1]"),
            "`design.parameters.\"a.b\"` = [0, 1]: must be a table like { range = [lo, hi] } or { range = [lo, hi], scale = \"log\" }"
        );
        let none = spec("[design]\nkind = \"lhs\"\nsamples = 4\n").unwrap_err();
        assert_eq!(none, DesignError::NoParameters);
    }

    #[test]
    fn a_parameter_also_in_the_grid_is_an_error() {
        let s = spec(&format!("[design]\nkind = \"lhs\"\nsamples = 4\n{PARAMS}")).unwrap();
        assert!(s.check_not_swept(["learner.exploration_std"]).is_ok());
        assert_eq!(
            s.check_not_swept(["learner.exploration_std", "noise.motor_unresolved"]).unwrap_err().to_string(),
            "`design.parameters.\"noise.motor_unresolved\"` is both a design parameter and swept in the grid; a \
             design varies it inside each grid cell: sweep it in one place"
        );
    }
}
