//! The sweep spec (a TOML file in `sweeps/`): a base configuration, fixed
//! overrides, grid axes (lists and ranges), zipped axes, replicates, a master
//! seed and output options; and `--set` overrides of the spec itself.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Top-level keys of a sweep spec.
pub const SPEC_KEYS: &[&str] = &["name", "description", "base", "set", "grid", "zip", "replicates", "seed", "output"];

/// Most values one range may produce.
pub const MAX_RANGE_VALUES: i64 = 1_000_000;

/// An error in a sweep spec; `Display` is the one line the user reads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {message}")]
pub struct SpecError {
    pub origin: String,
    pub message: String,
}

/// The base of every job: a preset, a protocol and an optional config file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BaseSpec {
    /// Configuration preset (`reference`, `seed2021`).
    pub preset: Option<String>,
    /// Protocol: a built-in name or a file (relative to the spec).
    pub protocol: Option<String>,
    /// Configuration TOML on top of the preset (relative to the spec).
    pub config: Option<String>,
}

/// Which jobs keep per-stride traces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TraceMode {
    #[default]
    None,
    All,
    Subset,
}

/// Output options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// `none` (summary only), `all`, or `subset` (jobs matching `trace_where`
    /// and `trace_replicates`).
    pub traces: TraceMode,
    /// For `subset`: swept path -> value or list of values to keep.
    pub trace_where: toml::Table,
    /// For `subset`: replicates to keep (0-based; all if absent).
    pub trace_replicates: Option<Vec<u32>>,
    /// Keep every k-th stride (and the last).
    pub trace_every: usize,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec { traces: TraceMode::None, trace_where: toml::Table::new(), trace_replicates: None, trace_every: 1 }
    }
}

/// The spec as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(default)]
    pub base: BaseSpec,
    /// Fixed overrides by dotted path.
    #[serde(default)]
    pub set: toml::Table,
    /// Product axes: dotted path -> list, `{ linspace = [from, to, n] }`,
    /// `{ logspace = [from, to, n] }`, optionally with `multiples_of = "path"`.
    #[serde(default)]
    pub grid: toml::Table,
    /// Zipped groups: the paths of a group vary together.
    #[serde(default)]
    pub zip: Vec<toml::Table>,
    #[serde(default = "one")]
    pub replicates: u32,
    #[serde(default = "one_u64")]
    pub seed: u64,
    #[serde(default)]
    pub output: OutputSpec,
}

fn one() -> u32 {
    1
}
fn one_u64() -> u64 {
    1
}

/// One swept path and its values (multipliers when `multiples_of` is set).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub path: String,
    pub values: Vec<toml::Value>,
    /// The value is this many times the job's value of that path.
    pub multiples_of: Option<String>,
}

/// A factor of the product: one grid axis, or a zipped group.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    pub axes: Vec<Axis>,
}

impl Factor {
    pub fn len(&self) -> usize {
        self.axes[0].values.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A spec read from disk: the spec, its text, where it is, and the overrides applied.
#[derive(Debug, Clone)]
pub struct LoadedSpec {
    pub spec: SweepSpec,
    pub path: PathBuf,
    pub text: String,
    pub overrides: Vec<String>,
}

impl LoadedSpec {
    /// Reads and checks a spec, then applies `--set` overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<LoadedSpec, SpecError> {
        let origin = path.display().to_string();
        let err = |message: String| SpecError { origin: origin.clone(), message };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let mut spec = parse(&text, &origin)?;
        for o in overrides {
            apply_override(&mut spec, o).map_err(|m| SpecError { origin: format!("--set {o}"), message: m })?;
        }
        Ok(LoadedSpec { spec, path: path.to_path_buf(), text, overrides: overrides.to_vec() })
    }

    /// A path in the spec, relative to the spec's folder.
    pub fn relative(&self, p: &str) -> PathBuf {
        let candidate = Path::new(p);
        if candidate.is_absolute() {
            return candidate.to_path_buf();
        }
        self.path.parent().unwrap_or(Path::new(".")).join(candidate)
    }
}

/// Parses spec text; unknown top-level keys get the nearest valid one.
pub fn parse(text: &str, origin: &str) -> Result<SweepSpec, SpecError> {
    let err = |message: String| SpecError { origin: origin.to_string(), message };
    let table: toml::Table = toml::from_str(text).map_err(|e| err(one_line(&e)))?;
    for key in table.keys() {
        if !SPEC_KEYS.contains(&key.as_str()) {
            let near = SPEC_KEYS
                .iter()
                .min_by_key(|k| strsim::levenshtein(k, key))
                .filter(|k| strsim::levenshtein(k, key) <= 3);
            let hint = near.map(|n| format!(" (did you mean `{n}`?)")).unwrap_or_default();
            return Err(err(format!("unknown top-level key `{key}`{hint}; valid keys: {}", SPEC_KEYS.join(", "))));
        }
    }
    let spec: SweepSpec = toml::from_str(text).map_err(|e| err(one_line(&e)))?;
    validate_shape(&spec).map_err(err)?;
    Ok(spec)
}

fn one_line(e: &toml::de::Error) -> String {
    e.to_string().trim_end().lines().map(str::trim).filter(|l| !l.is_empty() && *l != "|").collect::<Vec<_>>().join(" ")
}

fn validate_shape(spec: &SweepSpec) -> Result<(), String> {
    if spec.name.trim().is_empty() || spec.name.contains(['/', '\\']) || spec.name.starts_with('.') {
        return Err(format!(
            "`name` = {:?}: must be a non-empty name without slashes (it names the output folder)",
            spec.name
        ));
    }
    if spec.replicates == 0 {
        return Err("`replicates` = 0: must be at least 1".into());
    }
    if spec.output.trace_every == 0 {
        return Err("`output.trace_every` = 0: must be at least 1".into());
    }
    factors(spec).map(|_| ())
}

/// The factors of the product, in order: grid axes as written, then zip groups.
pub fn factors(spec: &SweepSpec) -> Result<Vec<Factor>, String> {
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut check_dup = |p: &str| {
        if spec.set.contains_key(p) {
            return Err(format!("`{p}` is both swept and fixed in [set]"));
        }
        if !seen.insert(p.to_string()) { Err(format!("`{p}` is swept twice")) } else { Ok(()) }
    };
    for (path, def) in &spec.grid {
        check_dup(path)?;
        out.push(Factor { axes: vec![axis(&format!("grid.\"{path}\""), path, def)?] });
    }
    for (i, group) in spec.zip.iter().enumerate() {
        if group.is_empty() {
            return Err(format!("zip group {i} is empty"));
        }
        let mut axes = Vec::new();
        for (path, def) in group {
            check_dup(path)?;
            axes.push(axis(&format!("zip[{i}].\"{path}\""), path, def)?);
        }
        let n = axes[0].values.len();
        if let Some(bad) = axes.iter().find(|a| a.values.len() != n) {
            return Err(format!(
                "zip group {i}: `{}` has {} values but `{}` has {n}; zipped axes need equal lengths",
                bad.path,
                bad.values.len(),
                axes[0].path
            ));
        }
        out.push(Factor { axes });
    }
    for f in &out {
        for a in &f.axes {
            if let Some(m) = &a.multiples_of
                && m == &a.path
            {
                return Err(format!("{}: `multiples_of` cannot name the axis itself", a.path));
            }
        }
    }
    Ok(out)
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Parses one axis definition.
fn axis(location: &str, path: &str, def: &toml::Value) -> Result<Axis, String> {
    let (values, multiples_of) = match def {
        toml::Value::Array(list) => (list.clone(), None),
        toml::Value::Table(t) => {
            let mut multiples_of = None;
            let mut values = None;
            for (k, v) in t {
                match k.as_str() {
                    "multiples_of" => {
                        multiples_of = Some(
                            v.as_str()
                                .ok_or(format!("{location}.multiples_of must be a dotted path string"))?
                                .to_string(),
                        )
                    }
                    "values" => values = Some(v.as_array().ok_or(format!("{location}.values must be a list"))?.clone()),
                    "linspace" | "logspace" => values = Some(range(location, k, v)?),
                    other => {
                        return Err(format!(
                            "{location}: unknown key `{other}` (valid: a list, linspace, logspace, values, multiples_of)"
                        ));
                    }
                }
            }
            (
                values.ok_or(format!(
                    "{location}: give a list, `linspace = [from, to, n]` or `logspace = [from, to, n]`"
                ))?,
                multiples_of,
            )
        }
        other => {
            return Err(format!(
                "{location} = {other}: an axis is a list of values or a range table like {{ linspace = [from, to, n] }}"
            ));
        }
    };
    if values.is_empty() {
        return Err(format!("{location} is empty: an axis needs at least one value"));
    }
    for v in &values {
        let ok = matches!(v, toml::Value::Float(_) | toml::Value::Integer(_) | toml::Value::Boolean(_));
        if !ok || (multiples_of.is_some() && number(v).is_none()) {
            return Err(format!(
                "{location}: value {v} is not a number{}",
                if multiples_of.is_some() { "" } else { " or boolean" }
            ));
        }
        if let Some(x) = number(v)
            && !x.is_finite()
        {
            return Err(format!("{location}: value {v} is not finite"));
        }
    }
    Ok(Axis { path: path.to_string(), values, multiples_of })
}

fn range(location: &str, kind: &str, v: &toml::Value) -> Result<Vec<toml::Value>, String> {
    let arr = v.as_array().filter(|a| a.len() == 3).ok_or(format!("{location}.{kind} must be [from, to, n]"))?;
    let (from, to) = match (number(&arr[0]), number(&arr[1])) {
        (Some(a), Some(b)) if a.is_finite() && b.is_finite() => (a, b),
        _ => return Err(format!("{location}.{kind}: from and to must be finite numbers")),
    };
    let n = match &arr[2] {
        toml::Value::Integer(n) => *n,
        toml::Value::Float(f) if f.fract() == 0.0 => *f as i64,
        other => return Err(format!("{location}.{kind}: n = {other} must be an integer")),
    };
    if n < 1 {
        return Err(format!("{location}.{kind}: n = {n} must be at least 1"));
    }
    if n > MAX_RANGE_VALUES {
        return Err(format!("{location}.{kind}: n = {n} is more than {MAX_RANGE_VALUES}"));
    }
    if kind == "logspace" && (from <= 0.0 || to <= 0.0) {
        return Err(format!(
            "{location}.logspace: bounds must be > 0 (got {from} and {to}); bounds are values, not exponents"
        ));
    }
    let n = n as usize;
    let at = |i: usize| -> f64 {
        if i == 0 || n == 1 {
            return from;
        }
        if i == n - 1 {
            return to;
        }
        let f = i as f64 / (n - 1) as f64;
        match kind {
            "linspace" => from + (to - from) * f,
            // Base 10, so that decades land on round numbers.
            _ => 10f64.powf(from.log10() + (to.log10() - from.log10()) * f),
        }
    };
    Ok((0..n).map(|i| toml::Value::Float(at(i))).collect())
}

/// Applies one `--set PATH=VALUE` to the spec itself:
/// `replicates`, `seed`, `name`, `grid.<path>`, `zip.<i>.<path>`,
/// `output.<key>`, `set.<path>`, or any other configuration path (a fixed override).
pub fn apply_override(spec: &mut SweepSpec, assignment: &str) -> Result<(), String> {
    let (path, text) = assignment
        .split_once('=')
        .map(|(p, v)| (p.trim(), v.trim()))
        .filter(|(p, v)| !p.is_empty() && !v.is_empty())
        .ok_or("expected PATH=VALUE, e.g. replicates=2 or grid.learner.learning_rate=[1e-4,2e-4]")?;
    let value = parse_value(text)?;
    let int = |v: &toml::Value| v.as_integer().ok_or(format!("`{path}` must be an integer"));
    match path {
        "replicates" => {
            let n = int(&value)?;
            if n < 1 || n > u32::MAX as i64 {
                return Err(format!("`replicates` = {n}: must be at least 1"));
            }
            spec.replicates = n as u32;
        }
        "seed" => {
            let n = int(&value)?;
            if n < 0 {
                return Err(format!("`seed` = {n}: must be >= 0"));
            }
            spec.seed = n as u64;
        }
        "name" => spec.name = value.as_str().ok_or("`name` must be a string")?.to_string(),
        _ => {
            if let Some(axis_path) = path.strip_prefix("grid.") {
                spec.grid.insert(axis_path.to_string(), value);
            } else if let Some(rest) = path.strip_prefix("zip.") {
                let (i, axis_path) = rest.split_once('.').ok_or("use zip.<group>.<path>")?;
                let i: usize = i.parse().map_err(|_| format!("`zip.{i}`: the group must be a number"))?;
                let groups = spec.zip.len();
                let g = spec.zip.get_mut(i).ok_or(format!("there is no zip group {i} (the spec has {groups})"))?;
                if !g.contains_key(axis_path) {
                    return Err(format!("zip group {i} has no axis `{axis_path}`"));
                }
                g.insert(axis_path.to_string(), value);
            } else if let Some(key) = path.strip_prefix("output.") {
                let mut t = toml::Table::try_from(&spec.output).map_err(|e| e.to_string())?;
                t.insert(key.to_string(), value);
                spec.output = t.try_into().map_err(|e: toml::de::Error| format!("`{path}`: {}", e.message()))?;
            } else {
                let p = path.strip_prefix("set.").unwrap_or(path);
                if spec.grid.contains_key(p) || spec.zip.iter().any(|g| g.contains_key(p)) {
                    return Err(format!("`{p}` is swept; override its values with grid.{p}=[...]"));
                }
                spec.set.insert(p.to_string(), value);
            }
        }
    }
    validate_shape(spec)
}

/// Parses a value written on the command line as TOML (numbers, booleans,
/// lists, inline tables, quoted strings; a bare word is a string).
fn parse_value(text: &str) -> Result<toml::Value, String> {
    #[derive(Deserialize)]
    struct V {
        v: toml::Value,
    }
    match toml::from_str::<V>(&format!("v = {text}")) {
        Ok(v) => Ok(v.v),
        Err(_) if text.chars().all(|c| c.is_ascii_alphanumeric() || "-_".contains(c)) => {
            Ok(toml::Value::String(text.into()))
        }
        Err(_) => Err(format!("`{text}` is not a TOML value")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = r#"
name = "t"
replicates = 2
seed = 7
[base]
preset = "reference"
[set]
"protocol.strides" = 100
[grid]
"learner.learning_rate" = { logspace = [1e-5, 1e-3, 3] }
"learner.exploration_std" = [1e-4, 2e-4]
[[zip]]
"noise.motor_unresolved" = { values = [0.0, 1.0], multiples_of = "learner.exploration_std" }
"noise.state" = [0.0, 1e-5]
"#;

    #[test]
    fn parses_axes_in_order() {
        let s = parse(SPEC, "t.toml").unwrap();
        let f = factors(&s).unwrap();
        assert_eq!(f.len(), 3);
        assert_eq!(f[0].axes[0].path, "learner.learning_rate");
        let lr: Vec<f64> = f[0].axes[0].values.iter().map(|v| v.as_float().unwrap()).collect();
        assert_eq!(lr[0], 1e-5);
        assert!((lr[1] - 1e-4).abs() < 1e-18);
        assert_eq!(lr[2], 1e-3);
        assert_eq!(f[2].axes.len(), 2);
        assert_eq!(f[2].axes[0].multiples_of.as_deref(), Some("learner.exploration_std"));
    }

    #[test]
    fn linspace_includes_both_ends() {
        let s = parse("name = \"x\"\n[grid]\n\"a.b\" = { linspace = [0, 1, 5] }\n", "x").unwrap();
        let v: Vec<f64> = factors(&s).unwrap()[0].axes[0].values.iter().map(|v| v.as_float().unwrap()).collect();
        assert_eq!(v, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        let s = parse("name = \"x\"\n[grid]\n\"a.b\" = { linspace = [3, 9, 1] }\n", "x").unwrap();
        assert_eq!(factors(&s).unwrap()[0].len(), 1);
    }

    fn message(text: &str) -> String {
        parse(text, "s.toml").unwrap_err().to_string()
    }

    #[test]
    fn bad_specs_name_the_problem() {
        assert!(
            message("name = \"x\"\nreplicate = 2\n")
                .contains("unknown top-level key `replicate` (did you mean `replicates`?)")
        );
        assert!(message("name = \"x\"\n[grid\n").starts_with("s.toml: TOML parse error at line 2, column"));
        assert!(message("name = \"x\"\n[grid]\n\"a.b\" = []\n").contains("is empty"));
        assert!(message("name = \"x\"\n[grid]\n\"a.b\" = [\"fast\"]\n").contains("is not a number or boolean"));
        assert!(
            message("name = \"x\"\n[grid]\n\"a.b\" = { linspace = [0, 1, 0] }\n").contains("n = 0 must be at least 1")
        );
        assert!(message("name = \"x\"\n[grid]\n\"a.b\" = { logspace = [0, 1, 3] }\n").contains("bounds must be > 0"));
        assert!(message("name = \"x\"\n[grid]\n\"a.b\" = 3\n").contains("is a list of values or a range"));
        assert!(
            message("name = \"x\"\n[[zip]]\n\"a.b\" = [1, 2]\n\"c.d\" = [1, 2, 3]\n")
                .contains("zip group 0: `c.d` has 3 values but `a.b` has 2")
        );
        assert!(message("name = \"x\"\n[set]\n\"a.b\" = 1\n[grid]\n\"a.b\" = [1]\n").contains("both swept and fixed"));
        assert!(message("name = \"x/y\"\n").contains("without slashes"));
        assert!(message("name = \"x\"\nreplicates = 0\n").contains("must be at least 1"));
    }

    #[test]
    fn overrides_change_replicates_axes_and_fixed_settings() {
        let mut s = parse(SPEC, "t.toml").unwrap();
        apply_override(&mut s, "replicates=5").unwrap();
        apply_override(&mut s, "grid.learner.learning_rate=[1e-4]").unwrap();
        apply_override(&mut s, "learner.memory_length=40").unwrap();
        apply_override(&mut s, "output.traces=all").unwrap();
        assert_eq!(s.replicates, 5);
        assert_eq!(factors(&s).unwrap()[0].len(), 1);
        assert_eq!(s.set["learner.memory_length"].as_integer(), Some(40));
        assert_eq!(s.output.traces, TraceMode::All);
        assert!(apply_override(&mut s, "replicates=0").is_err());
        assert!(apply_override(&mut s, "learner.exploration_std=1").unwrap_err().contains("is swept"));
        assert!(apply_override(&mut s, "grid.x.y=[]").unwrap_err().contains("is empty"));
    }
}
