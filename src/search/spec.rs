//! The `[locate]` table of a sweep spec: which axis is searched within each
//! cell of the `[grid]` / `[[zip]]` axes, over what range, for which
//! measure and target, to what precision and with what budget
//! (docs/model.md §14, the half-learning level, found by search instead of
//! a dense grid).
//!
//! Read by hand from the TOML table (not by serde) so that every key's
//! message names the key, the value given and what is valid, as
//! `sweep::spec` does for the rest of the spec.

use crate::diagnostics::{did_you_mean, nearest};
use crate::sweep::SweepSpec;
use crate::sweep::spec::factors;

/// The keys of `[locate]`.
pub const LOCATE_KEYS: &[&str] = &[
    "axis",
    "multiples_of",
    "range",
    "scale",
    "measure",
    "relative",
    "target",
    "precision",
    "replicates",
    "max_jobs",
    "per_round",
];

/// The measure `report` uses: the change of step length asymmetry over the split phase.
pub const LEARNING: &str = "learning";
/// Most replicates per probed level.
pub const MAX_REPLICATES: i64 = 10_000;
/// Most probes per cell and round.
pub const MAX_PER_ROUND: i64 = 64;

/// What is wrong with a `[locate]` table: one variant per cause; `Display`
/// is the line the user reads after the spec's origin.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LocateSpecError {
    #[error(
        "the spec has no [locate] table: `gaitsweep locate` searches the axis it names (use `gaitsweep run` for a grid)"
    )]
    NoTable,
    #[error("locate: unknown key `{key}`{}; valid keys: {}", did_you_mean(*.nearest), LOCATE_KEYS.join(", "))]
    UnknownKey { key: String, nearest: Option<&'static str> },
    #[error("locate.axis is missing: name the searched path, e.g. axis = \"noise.motor_unresolved\"")]
    NoAxis,
    #[error("locate.range is missing: give the searched levels' bounds, e.g. range = [1e-5, 1e-2]")]
    NoRange,
    #[error("locate.{key} = {value}: must be {expected}")]
    WrongType { key: &'static str, value: toml::Value, expected: &'static str },
    #[error("locate.axis `{path}` is also swept in [grid] or [[zip]]; the cells are the other axes, remove it there")]
    AxisSwept { path: String },
    #[error("locate.axis `{path}` is also fixed in [set]; remove it there")]
    AxisFixed { path: String },
    #[error("locate.multiples_of cannot name the searched axis itself")]
    MultiplesOfItself,
    #[error("locate.range = [{low}, {high}]: the low bound must be below the high bound")]
    RangeOrder { low: f64, high: f64 },
    #[error("locate.range = [{low}, {high}]: on a log scale both bounds must be > 0 (or set scale = \"linear\")")]
    LogRange { low: f64, high: f64 },
    #[error("locate.scale = {value}: must be \"log\" or \"linear\"")]
    BadScale { value: String },
    #[error("locate.precision = {value}: must be > 0 and < 1 (the half-width of the level's range, 0.15 for +-15 %)")]
    BadPrecision { value: f64 },
    #[error(
        "locate.replicates = {value}: must be at least 2 and at most {MAX_REPLICATES} (the range comes from the replicates)"
    )]
    BadReplicates { value: i64 },
    #[error("locate.per_round = {value}: must be at least 1 and at most {MAX_PER_ROUND}")]
    BadPerRound { value: i64 },
    #[error(
        "locate.max_jobs = {value}: the first round alone takes {need} jobs per cell ({levels} levels x {replicates} \
         replicates); give at least that"
    )]
    MaxJobsTooSmall { value: i64, need: i64, levels: i64, replicates: i64 },
    #[error("locate.{key} = {value}: must be a finite number")]
    NotFinite { key: &'static str, value: f64 },
}

/// How levels are spaced between probes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Log,
    Linear,
}

impl Scale {
    /// A level in search coordinates (its log on a log scale).
    pub fn to_u(self, level: f64) -> f64 {
        match self {
            Scale::Log => level.ln(),
            Scale::Linear => level,
        }
    }
    pub fn from_u(self, u: f64) -> f64 {
        match self {
            Scale::Log => u.exp(),
            Scale::Linear => u,
        }
    }
}

/// A checked `[locate]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct LocateSpec {
    pub axis: String,
    /// The level is this many times the cell's (or base's) value of the path.
    pub multiples_of: Option<String>,
    pub low: f64,
    pub high: f64,
    pub scale: Scale,
    /// `learning` or a summary column.
    pub measure: String,
    /// Relative to the same replicate's job at level 0 of the cell.
    pub relative: bool,
    pub target: f64,
    pub precision: f64,
    pub replicates: u32,
    pub max_jobs: usize,
    /// Levels probed per cell and round (besides level 0 in the first).
    pub per_round: usize,
}

impl LocateSpec {
    /// Levels of the first round: level 0 and the bracket over the range.
    pub fn first_round_levels(&self) -> usize {
        1 + self.per_round.max(2)
    }

    /// Reads and checks the `[locate]` table of `spec` (defaults: log scale,
    /// measure `learning`, relative, target 0.5, precision 0.15, 8
    /// replicates, 400 jobs per cell, 3 probes per round).
    pub fn of(spec: &SweepSpec) -> Result<LocateSpec, LocateSpecError> {
        let t = spec.locate.as_ref().ok_or(LocateSpecError::NoTable)?;
        if let Some(key) = t.keys().find(|k| !LOCATE_KEYS.contains(&k.as_str())) {
            return Err(LocateSpecError::UnknownKey {
                key: key.clone(),
                nearest: nearest(key, LOCATE_KEYS.iter().copied()),
            });
        }
        let axis = text(t, "axis")?.ok_or(LocateSpecError::NoAxis)?;
        let multiples_of = text(t, "multiples_of")?;
        if multiples_of.as_deref() == Some(axis.as_str()) {
            return Err(LocateSpecError::MultiplesOfItself);
        }
        check_not_swept(spec, &axis)?;
        let scale = match text(t, "scale")?.as_deref() {
            None | Some("log") => Scale::Log,
            Some("linear") => Scale::Linear,
            Some(other) => return Err(LocateSpecError::BadScale { value: format!("{other:?}") }),
        };
        let (low, high) = range(t, scale)?;
        let precision = number(t, "precision")?.unwrap_or(0.15);
        if !(precision > 0.0 && precision < 1.0) {
            return Err(LocateSpecError::BadPrecision { value: precision });
        }
        let replicates = integer(t, "replicates")?.unwrap_or(8);
        if !(2..=MAX_REPLICATES).contains(&replicates) {
            return Err(LocateSpecError::BadReplicates { value: replicates });
        }
        let per_round = integer(t, "per_round")?.unwrap_or(3);
        if !(1..=MAX_PER_ROUND).contains(&per_round) {
            return Err(LocateSpecError::BadPerRound { value: per_round });
        }
        let levels = 1 + per_round.max(2);
        let max_jobs = integer(t, "max_jobs")?.unwrap_or(400);
        if max_jobs < levels * replicates {
            let need = levels * replicates;
            return Err(LocateSpecError::MaxJobsTooSmall { value: max_jobs, need, levels, replicates });
        }
        Ok(LocateSpec {
            axis,
            multiples_of,
            low,
            high,
            scale,
            measure: text(t, "measure")?.unwrap_or_else(|| LEARNING.to_string()),
            relative: boolean(t, "relative")?.unwrap_or(true),
            target: number(t, "target")?.unwrap_or(0.5),
            precision,
            replicates: replicates as u32,
            max_jobs: max_jobs as usize,
            per_round: per_round as usize,
        })
    }
}

fn check_not_swept(spec: &SweepSpec, axis: &str) -> Result<(), LocateSpecError> {
    if spec.set.contains_key(axis) {
        return Err(LocateSpecError::AxisFixed { path: axis.to_string() });
    }
    // Spec errors of the axes themselves are reported by the plan.
    let swept = factors(spec).map(|fs| fs.iter().flat_map(|f| f.axes.iter()).any(|a| a.path == axis));
    if swept.unwrap_or(false) {
        return Err(LocateSpecError::AxisSwept { path: axis.to_string() });
    }
    Ok(())
}

fn range(t: &toml::Table, scale: Scale) -> Result<(f64, f64), LocateSpecError> {
    let v = t.get("range").ok_or(LocateSpecError::NoRange)?;
    let wrong = || LocateSpecError::WrongType { key: "range", value: v.clone(), expected: "[low, high], two numbers" };
    let toml::Value::Array(a) = v else { return Err(wrong()) };
    let nums: Vec<f64> = a.iter().filter_map(as_f64).collect();
    let [low, high] = nums[..] else { return Err(wrong()) };
    if a.len() != 2 {
        return Err(wrong());
    }
    for x in [low, high] {
        if !x.is_finite() {
            return Err(LocateSpecError::NotFinite { key: "range", value: x });
        }
    }
    if low >= high {
        return Err(LocateSpecError::RangeOrder { low, high });
    }
    if scale == Scale::Log && low <= 0.0 {
        return Err(LocateSpecError::LogRange { low, high });
    }
    Ok((low, high))
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn text(t: &toml::Table, key: &'static str) -> Result<Option<String>, LocateSpecError> {
    match t.get(key) {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s.clone())),
        Some(v) => Err(LocateSpecError::WrongType { key, value: v.clone(), expected: "a string" }),
    }
}

fn number(t: &toml::Table, key: &'static str) -> Result<Option<f64>, LocateSpecError> {
    match t.get(key) {
        None => Ok(None),
        Some(v) => match as_f64(v) {
            Some(x) if x.is_finite() => Ok(Some(x)),
            Some(x) => Err(LocateSpecError::NotFinite { key, value: x }),
            None => Err(LocateSpecError::WrongType { key, value: v.clone(), expected: "a number" }),
        },
    }
}

fn integer(t: &toml::Table, key: &'static str) -> Result<Option<i64>, LocateSpecError> {
    match t.get(key) {
        None => Ok(None),
        Some(toml::Value::Integer(i)) => Ok(Some(*i)),
        Some(v) => Err(LocateSpecError::WrongType { key, value: v.clone(), expected: "an integer" }),
    }
}

fn boolean(t: &toml::Table, key: &'static str) -> Result<Option<bool>, LocateSpecError> {
    match t.get(key) {
        None => Ok(None),
        Some(toml::Value::Boolean(b)) => Ok(Some(*b)),
        Some(v) => Err(LocateSpecError::WrongType { key, value: v.clone(), expected: "true or false" }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(locate: &str) -> String {
        let text = format!("name = \"t\"\n[grid]\na = [1]\n[locate]\n{locate}\n");
        let spec = crate::sweep::spec::parse(&text, "t.toml").unwrap();
        LocateSpec::of(&spec).unwrap_err().to_string()
    }

    #[test]
    fn defaults_fill_what_is_left_out() {
        let text = "name = \"t\"\n[locate]\naxis = \"n\"\nrange = [1e-3, 1]\n";
        let l = LocateSpec::of(&crate::sweep::spec::parse(text, "t.toml").unwrap()).unwrap();
        assert_eq!((l.scale, l.measure.as_str(), l.relative, l.target), (Scale::Log, "learning", true, 0.5));
        assert_eq!((l.precision, l.replicates, l.max_jobs, l.per_round), (0.15, 8, 400, 3));
        assert_eq!(l.first_round_levels(), 4);
    }

    #[test]
    fn every_bad_locate_table_gets_its_message() {
        let r = "range = [1e-5, 1e-2]";
        let cases = [
            (format!("axs = \"n\"\n{r}"), "locate: unknown key `axs` (did you mean `axis`?); valid keys: axis, multiples_of, range, scale, measure, relative, target, precision, replicates, max_jobs, per_round".to_string()),
            (r.to_string(), "locate.axis is missing: name the searched path, e.g. axis = \"noise.motor_unresolved\"".into()),
            ("axis = \"n\"".into(), "locate.range is missing: give the searched levels' bounds, e.g. range = [1e-5, 1e-2]".into()),
            ("axis = 3\n".to_string() + r, "locate.axis = 3: must be a string".into()),
            ("axis = \"a\"\n".to_string() + r, "locate.axis `a` is also swept in [grid] or [[zip]]; the cells are the other axes, remove it there".into()),
            ("axis = \"n\"\nmultiples_of = \"n\"\n".to_string() + r, "locate.multiples_of cannot name the searched axis itself".into()),
            ("axis = \"n\"\nrange = [1, \"x\"]".into(), "locate.range = [1, \"x\"]: must be [low, high], two numbers".into()),
            ("axis = \"n\"\nrange = [1, 2, 3]".into(), "locate.range = [1, 2, 3]: must be [low, high], two numbers".into()),
            ("axis = \"n\"\nrange = [2, 1]".into(), "locate.range = [2, 1]: the low bound must be below the high bound".into()),
            ("axis = \"n\"\nrange = [0, 1]".into(), "locate.range = [0, 1]: on a log scale both bounds must be > 0 (or set scale = \"linear\")".into()),
            ("axis = \"n\"\nrange = [0, inf]".into(), "locate.range = inf: must be a finite number".into()),
            ("axis = \"n\"\nscale = \"ln\"\n".to_string() + r, "locate.scale = \"ln\": must be \"log\" or \"linear\"".into()),
            ("axis = \"n\"\nprecision = 1.5\n".to_string() + r, "locate.precision = 1.5: must be > 0 and < 1 (the half-width of the level's range, 0.15 for +-15 %)".into()),
            ("axis = \"n\"\nreplicates = 1\n".to_string() + r, "locate.replicates = 1: must be at least 2 and at most 10000 (the range comes from the replicates)".into()),
            ("axis = \"n\"\nreplicates = 2.5\n".to_string() + r, "locate.replicates = 2.5: must be an integer".into()),
            ("axis = \"n\"\nper_round = 0\n".to_string() + r, "locate.per_round = 0: must be at least 1 and at most 64".into()),
            ("axis = \"n\"\nreplicates = 8\nmax_jobs = 20\n".to_string() + r, "locate.max_jobs = 20: the first round alone takes 32 jobs per cell (4 levels x 8 replicates); give at least that".into()),
            ("axis = \"n\"\nrelative = 1\n".to_string() + r, "locate.relative = 1: must be true or false".into()),
            ("axis = \"n\"\ntarget = nan\n".to_string() + r, "locate.target = NaN: must be a finite number".into()),
        ];
        let wrong: Vec<_> = cases.iter().map(|(t, want)| (error(t), want)).filter(|(m, w)| m != *w).collect();
        assert!(wrong.is_empty(), "{wrong:#?}");
        let spec =
            crate::sweep::spec::parse("name = \"t\"\n[set]\nn = 1\n[locate]\naxis = \"n\"\nrange = [1, 2]\n", "t.toml")
                .unwrap();
        assert_eq!(
            LocateSpec::of(&spec).unwrap_err().to_string(),
            "locate.axis `n` is also fixed in [set]; remove it there"
        );
        let spec = crate::sweep::spec::parse("name = \"t\"\n", "t.toml").unwrap();
        assert_eq!(LocateSpec::of(&spec).unwrap_err(), LocateSpecError::NoTable);
    }
}
