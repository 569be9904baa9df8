//! The sweep spec (a TOML file in `sweeps/`): a base configuration, fixed
//! overrides, grid axes (lists and ranges), zipped axes, replicates, a master
//! seed and output options; and `--set` overrides of the spec itself.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Blame, Located};
use crate::diagnostics::{did_you_mean, nearest, printable, toml_message};

/// Top-level keys of a sweep spec.
pub const SPEC_KEYS: &[&str] =
    &["name", "description", "base", "set", "grid", "zip", "design", "replicates", "seed", "output", "locate"];

/// Most values one range may produce.
pub const MAX_RANGE_VALUES: i64 = 1_000_000;

/// Longest sweep name (it names a folder, files and a Slurm job).
pub const MAX_NAME_LEN: usize = 100;

/// What is wrong with a sweep spec (or a `--set` of it): one variant per
/// cause. `Display` is the line the user reads after the spec's origin (see
/// [`Located`]): the key or value, then what is valid.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("cannot read the spec: {0}")]
    Unreadable(std::io::Error),
    /// TOML syntax, or a value of the wrong type (with its line and column).
    #[error("{}", toml_message(.0))]
    Toml(toml::de::Error),
    #[error("unknown top-level key `{key}`{}; valid keys: {}", did_you_mean(*.nearest), SPEC_KEYS.join(", "))]
    UnknownKey { key: String, nearest: Option<&'static str> },
    #[error(
        "`name` = {name:?}: must be 1 to {MAX_NAME_LEN} letters, digits, `-`, `_` or `.`, starting with a letter or \
         digit (it names the output folder, its files and the Slurm job)"
    )]
    BadName { name: String },
    #[error("`replicates` = 0: must be at least 1")]
    ZeroReplicates,
    #[error("`output.trace_every` = 0: must be at least 1")]
    ZeroTraceEvery,

    // One axis; `axis` says where it is written (`grid."a.b"`, `zip[0]."a.b"`).
    #[error("{axis} = {value}: an axis is a list of values or a range table like {{ linspace = [from, to, n] }}")]
    NotAnAxis { axis: String, value: toml::Value },
    #[error("{axis}: unknown key `{key}`{}; valid: {}", did_you_mean(*.nearest), AXIS_KEYS.join(", "))]
    UnknownAxisKey { axis: String, key: String, nearest: Option<&'static str> },
    #[error("{axis}.multiples_of = {value}: must be a dotted path string")]
    MultiplesOfNotText { axis: String, value: toml::Value },
    #[error("{axis}: `multiples_of` cannot name the axis itself")]
    MultiplesOfItself { axis: String },
    #[error("{axis}.values = {value}: must be a list")]
    ValuesNotList { axis: String, value: toml::Value },
    #[error("{axis}: give a list, `linspace = [from, to, n]` or `logspace = [from, to, n]`")]
    NoValues { axis: String },
    #[error("{axis}: both `{first}` and `{second}` are given; an axis has one of `values`, `linspace` or `logspace`")]
    TwoForms { axis: String, first: String, second: String },
    #[error(
        "axis `{axis}`: `multiples_of = \"{of}\"`, but `{of}` is itself given as multiples of `{of_of}`; chains and cycles \
         of multiples_of are not supported: give the values of `{of}` as plain values"
    )]
    MultiplesOfChain { axis: String, of: String, of_of: String },
    #[error("{axis} is empty: an axis needs at least one value")]
    EmptyAxis { axis: String },
    #[error("{axis}: value {value} is not a number, boolean or name")]
    NotNumberOrBoolean { axis: String, value: toml::Value },
    #[error("{axis}: value {value} is not a number (the values of a multiples_of axis are multipliers)")]
    NotNumber { axis: String, value: toml::Value },
    #[error("{axis}: value {value} is not finite")]
    NotFinite { axis: String, value: toml::Value },
    #[error("{axis}.{kind} = {value}: must be [from, to, n]")]
    RangeForm { axis: String, kind: RangeKind, value: toml::Value },
    #[error("{axis}.{kind} = {value}: from and to must be finite numbers")]
    RangeBounds { axis: String, kind: RangeKind, value: toml::Value },
    #[error("{axis}.{kind}: n = {n} must be an integer")]
    CountNotInteger { axis: String, kind: RangeKind, n: toml::Value },
    #[error("{axis}.{kind}: n = {n} must be at least 1 and at most {MAX_RANGE_VALUES}")]
    CountOutOfRange { axis: String, kind: RangeKind, n: i64 },
    #[error("{axis}.logspace: bounds must be > 0 (got {from} and {to}); bounds are values, not exponents")]
    LogspaceBounds { axis: String, from: f64, to: f64 },

    // The axes together.
    #[error("zip group {group} is empty: a group needs at least one axis")]
    EmptyZipGroup { group: usize },
    #[error(
        "zip group {group}: `{path}` has {len} values but `{first}` has {first_len}; zipped axes need equal lengths"
    )]
    ZipLengths { group: usize, path: String, len: usize, first: String, first_len: usize },
    #[error("`{path}` is swept twice (in [grid] and a [[zip]] group, or in two groups); sweep it in one place")]
    SweptTwice { path: String },
    #[error("`{path}` is both swept and fixed in [set]; remove one")]
    SweptAndFixed { path: String },
    #[error(
        "`output.trace_where` names `{path}`, which is not swept{}; it keeps traces by swept values only (swept: {})",
        did_you_mean(.nearest.as_deref()), if .swept.is_empty() { "none".to_string() } else { .swept.join(", ") }
    )]
    TraceWhereNotSwept { path: String, nearest: Option<String>, swept: Vec<String> },
    #[error(
        "`output.trace_where` `{path}` = {value}: matches no value of the axis, so no job would keep a trace \
         (its values: {})", .values.join(", ")
    )]
    TraceWhereNoMatch { path: String, value: String, values: Vec<String> },
    #[error(
        "`output.trace_replicates` = {value}: replicates are 0 to {last} (`replicates` = {replicates}), and at least \
         one must be listed", last = .replicates.saturating_sub(1)
    )]
    TraceReplicates { value: String, replicates: u32 },

    // `--set PATH=VALUE` of the spec.
    #[error("expected PATH=VALUE, e.g. replicates=2 or grid.learner.learning_rate=[1e-4,2e-4]")]
    OverrideForm,
    #[error("contains the control character {}: not allowed in a --set (values reach file names and scripts)", .0.escape_unicode())]
    ControlCharacter(char),
    #[error("`{text}` is not a TOML value (a number, true or false, a [list], or a \"quoted string\")")]
    OverrideValue { text: String },
    #[error("`{path}` = {value}: must be an integer")]
    NotInteger { path: String, value: toml::Value },
    #[error("`replicates` = {value}: must be at least 1 and at most {}", u32::MAX)]
    ReplicatesOutOfRange { value: i64 },
    #[error("`seed` = {value}: must be >= 0")]
    NegativeSeed { value: i64 },
    /// Above what a TOML integer holds (and `fit --seed` takes).
    #[error("`seed` = {value}: must be at most 9223372036854775807 (2^63 - 1)")]
    SeedTooLarge { value: String },
    #[error("`name` = {value}: must be a string")]
    NameNotText { value: toml::Value },
    #[error("`{path}`: use zip.<group>.<path>, e.g. zip.0.noise.state=[0,1e-5]")]
    ZipOverrideForm { path: String },
    #[error("`zip.{group}`: the group must be a number (0 for the first [[zip]])")]
    ZipGroupNotNumber { group: String },
    #[error("there is no zip group {group} (the spec has {groups})")]
    NoSuchZipGroup { group: usize, groups: usize },
    #[error("zip group {group} has no axis `{path}` (its axes: {})", .axes.join(", "))]
    NoSuchZipAxis { group: usize, path: String, axes: Vec<String> },
    #[error("`{path}`: {}", .error.message())]
    BadOutput { path: String, error: toml::de::Error },
    #[error("`{path}` is swept; override its values with {axis}=[...]")]
    SweptOverriddenAsFixed { path: String, axis: String },

    // `[design]` (its own errors name their `design.<key>`).
    #[error(transparent)]
    Design(#[from] crate::design::DesignError),
    #[error(
        "a spec has a [design] or a [locate], not both: `gaitsweep locate` searches one axis within each grid cell, \
         a design varies its parameters within each cell"
    )]
    DesignAndLocate,
    #[error("`{path}` is both a design parameter and fixed in [set]; remove one")]
    DesignParameterFixed { path: String },
    #[error(
        "axis `{axis}`: `multiples_of = \"{of}\"` names a design parameter, whose value changes from design row to \
         row; give the axis its own values"
    )]
    MultiplesOfDesignParameter { axis: String, of: String },
    #[error(
        "`{path}`: use design.<key>=VALUE (e.g. design.samples=512) or design.parameters.<path>={{ range = [lo, hi] }}"
    )]
    DesignOverrideForm { path: String },
    #[error("`{path}` is a design parameter; change its range with design.parameters.{path}={{ range = [lo, hi] }}")]
    DesignParameterOverriddenAsFixed { path: String },
}

impl Blame for SpecError {
    /// Every spec error is the user's to fix, even an unreadable file.
    fn is_input(&self) -> bool {
        true
    }
}

/// The keys of an axis table (besides a plain list).
pub const AXIS_KEYS: &[&str] = &["linspace", "logspace", "values", "multiples_of"];

/// The two kinds of range axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RangeKind {
    /// Evenly spaced values.
    Linspace,
    /// Evenly spaced in log10.
    Logspace,
}

impl std::fmt::Display for RangeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RangeKind::Linspace => "linspace",
            RangeKind::Logspace => "logspace",
        })
    }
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
    /// The searched axis of `gaitsweep locate` (read by `search::spec`; `run` ignores it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub locate: Option<toml::Table>,
    /// A study design inside each grid cell (read by [`super::design::design_of`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<toml::Table>,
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
    pub fn load(path: &Path, overrides: &[String]) -> Result<LoadedSpec, Located<SpecError>> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Located::new(&origin, SpecError::Unreadable(e)))?;
        LoadedSpec::from_text(text, path, overrides)
    }

    /// As [`LoadedSpec::load`], for spec text that is not read from a file
    /// (the Python package's spec given as a dict): `path` names it in
    /// errors and the manifest, and its relative paths are relative to
    /// `path`'s folder (a bare name: the working directory).
    pub fn from_text(text: String, path: &Path, overrides: &[String]) -> Result<LoadedSpec, Located<SpecError>> {
        let mut spec = parse(&text, &path.display().to_string())?;
        apply_overrides(&mut spec, overrides)?;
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
/// Errors are located at `origin` (the spec's file name).
pub fn parse(text: &str, origin: &str) -> Result<SweepSpec, Located<SpecError>> {
    parse_text(text).map_err(|e| Located::new(origin, e))
}

fn parse_text(text: &str) -> Result<SweepSpec, SpecError> {
    let table: toml::Table = toml::from_str(text).map_err(SpecError::Toml)?;
    if let Some(key) = table.keys().find(|k| !SPEC_KEYS.contains(&k.as_str())) {
        let nearest = nearest(key, SPEC_KEYS.iter().copied());
        return Err(SpecError::UnknownKey { key: key.clone(), nearest });
    }
    // The counts, with the messages of their `--set` (serde's "expected u32" says less).
    match table.get("replicates") {
        Some(toml::Value::Integer(n)) => {
            replicates(*n)?;
        }
        Some(v @ toml::Value::Float(_)) => {
            return Err(SpecError::NotInteger { path: "replicates".into(), value: v.clone() });
        }
        _ => {}
    }
    match table.get("seed") {
        Some(toml::Value::Integer(n)) => {
            u64::try_from(*n).map_err(|_| SpecError::NegativeSeed { value: *n })?;
        }
        Some(v @ toml::Value::Float(_)) => return Err(SpecError::NotInteger { path: "seed".into(), value: v.clone() }),
        _ => {}
    }
    let spec: SweepSpec = toml::from_str(text).map_err(SpecError::Toml)?;
    validate_shape(&spec)?;
    Ok(spec)
}

/// Applies `--set` overrides in order; an error is located at the `--set` that caused it.
pub fn apply_overrides(spec: &mut SweepSpec, overrides: &[String]) -> Result<(), Located<SpecError>> {
    for o in overrides {
        apply_override(spec, o).map_err(|e| Located::new(format!("--set {}", printable(o)), e))?;
    }
    Ok(())
}

/// Whether `name` is a safe sweep name: 1 to [`MAX_NAME_LEN`] ASCII letters,
/// digits, `-`, `_` or `.`, starting with a letter or digit (no path
/// separators, no `..` escape, no control characters, nothing a shell or
/// `#SBATCH` line would read specially).
pub fn is_safe_name(name: &str) -> bool {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_.".contains(c);
    name.len() <= MAX_NAME_LEN
        && name.chars().next().is_some_and(|c| c.is_ascii_alphanumeric())
        && name.chars().all(safe)
}

fn validate_shape(spec: &SweepSpec) -> Result<(), SpecError> {
    if !is_safe_name(&spec.name) {
        return Err(SpecError::BadName { name: spec.name.clone() });
    }
    if spec.replicates == 0 {
        return Err(SpecError::ZeroReplicates);
    }
    if spec.output.trace_every == 0 {
        return Err(SpecError::ZeroTraceEvery);
    }
    let factors = factors(spec)?;
    super::design::design_of(spec)?;
    let swept: Vec<&str> = factors.iter().flat_map(|f| f.axes.iter().map(|a| a.path.as_str())).collect();
    if let Some(path) = spec.output.trace_where.keys().find(|p| !swept.contains(&p.as_str())) {
        let nearest = nearest(path, swept.iter().copied()).map(str::to_string);
        let swept = swept.iter().map(|s| s.to_string()).collect();
        return Err(SpecError::TraceWhereNotSwept { path: path.clone(), nearest, swept });
    }
    check_trace_subset(spec, &factors)
}

/// Two swept values are the same value: equal numbers (integer or float,
/// to 1e-12 relative) or equal otherwise.
pub(crate) fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    let num = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match (num(a), num(b)) {
        (Some(x), Some(y)) => x == y || (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
        _ => a == b,
    }
}

/// The trace filters of `output = "subset"`: replicates that exist, and
/// `trace_where` values that the axis has (a filter that keeps nothing is a
/// mistake, not a way to keep no trace).
/// A `multiples_of` axis is filtered by the product, known only at plan
/// time, so its values are not checked here.
fn check_trace_subset(spec: &SweepSpec, factors: &[Factor]) -> Result<(), SpecError> {
    let o = &spec.output;
    if o.traces != TraceMode::Subset {
        // `none` and `all` say what is kept; `--set output.traces=none` on a spec with filters is how traces are
        // turned off for one run.
        return Ok(());
    }
    if let Some(rs) = &o.trace_replicates
        && (rs.is_empty() || rs.iter().any(|r| *r >= spec.replicates))
    {
        let value = format!("[{}]", rs.iter().map(u32::to_string).collect::<Vec<_>>().join(", "));
        return Err(SpecError::TraceReplicates { value, replicates: spec.replicates });
    }
    for (path, want) in &o.trace_where {
        let Some(axis) = factors.iter().flat_map(|f| &f.axes).find(|a| &a.path == path) else { continue };
        if axis.multiples_of.is_some() {
            continue;
        }
        let wanted = match want {
            toml::Value::Array(options) => options.as_slice(),
            w => std::slice::from_ref(w),
        };
        let unmatched = wanted.iter().find(|w| !axis.values.iter().any(|v| same_value(w, v)));
        if wanted.is_empty() || unmatched.is_some() {
            let values = axis.values.iter().map(super::plan::canonical_text).collect();
            let value = super::plan::canonical_text(unmatched.unwrap_or(want));
            return Err(SpecError::TraceWhereNoMatch { path: path.clone(), value, values });
        }
    }
    Ok(())
}

/// The factors of the product, in order: grid axes as written, then zip groups.
pub fn factors(spec: &SweepSpec) -> Result<Vec<Factor>, SpecError> {
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut check_dup = |p: &str| {
        if spec.set.contains_key(p) {
            return Err(SpecError::SweptAndFixed { path: p.to_string() });
        }
        if !seen.insert(p.to_string()) { Err(SpecError::SweptTwice { path: p.to_string() }) } else { Ok(()) }
    };
    for (path, def) in &spec.grid {
        check_dup(path)?;
        out.push(Factor { axes: vec![axis(&format!("grid.\"{path}\""), path, def)?] });
    }
    for (group, table) in spec.zip.iter().enumerate() {
        if table.is_empty() {
            return Err(SpecError::EmptyZipGroup { group });
        }
        let mut axes = Vec::new();
        for (path, def) in table {
            check_dup(path)?;
            axes.push(axis(&format!("zip[{group}].\"{path}\""), path, def)?);
        }
        let first_len = axes[0].values.len();
        if let Some(bad) = axes.iter().find(|a| a.values.len() != first_len) {
            return Err(SpecError::ZipLengths {
                group,
                path: bad.path.clone(),
                len: bad.values.len(),
                first: axes[0].path.clone(),
                first_len,
            });
        }
        out.push(Factor { axes });
    }
    check_multiples(&out)?;
    Ok(out)
}

/// Refuses a `multiples_of` that names an axis which is itself given as
/// multiples (a chain, or a cycle): the multiplier recorded would not be
/// the factor between the values used.
fn check_multiples(factors: &[Factor]) -> Result<(), SpecError> {
    let axes: Vec<&Axis> = factors.iter().flat_map(|f| &f.axes).collect();
    for a in &axes {
        let Some(of) = &a.multiples_of else { continue };
        if let Some(of_of) = axes.iter().find(|b| &b.path == of).and_then(|b| b.multiples_of.as_ref()) {
            return Err(SpecError::MultiplesOfChain { axis: a.path.clone(), of: of.clone(), of_of: of_of.clone() });
        }
    }
    Ok(())
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Parses one axis definition written at `location`.
fn axis(location: &str, path: &str, def: &toml::Value) -> Result<Axis, SpecError> {
    let at = || location.to_string();
    let (values, multiples_of) = match def {
        toml::Value::Array(list) => (list.clone(), None),
        toml::Value::Table(t) => axis_table(location, t)?,
        other => return Err(SpecError::NotAnAxis { axis: at(), value: other.clone() }),
    };
    if multiples_of.as_deref() == Some(path) {
        return Err(SpecError::MultiplesOfItself { axis: at() });
    }
    if values.is_empty() {
        return Err(SpecError::EmptyAxis { axis: at() });
    }
    for v in &values {
        let value = || v.clone();
        match (number(v), v, &multiples_of) {
            // A name (of a model update, a protocol, a preset): the model checks it.
            (None, toml::Value::Boolean(_) | toml::Value::String(_), None) => {}
            (None, _, None) => return Err(SpecError::NotNumberOrBoolean { axis: at(), value: value() }),
            (None, _, Some(_)) => return Err(SpecError::NotNumber { axis: at(), value: value() }),
            (Some(x), _, _) if !x.is_finite() => return Err(SpecError::NotFinite { axis: at(), value: value() }),
            (Some(_), _, _) => {}
        }
    }
    Ok(Axis { path: path.to_string(), values, multiples_of })
}

/// The values and `multiples_of` of an axis written as a table.
fn axis_table(location: &str, t: &toml::Table) -> Result<(Vec<toml::Value>, Option<String>), SpecError> {
    let at = || location.to_string();
    let mut multiples_of = None;
    let mut values = None;
    for (k, v) in t {
        match k.as_str() {
            "linspace" | "logspace" | "values" if values.is_some() => {
                let first = t.keys().find(|f| ["values", "linspace", "logspace"].contains(&f.as_str()));
                let first = first.expect("a form was read").clone();
                return Err(SpecError::TwoForms { axis: at(), first, second: k.clone() });
            }
            "multiples_of" => {
                let of = v.as_str().ok_or_else(|| SpecError::MultiplesOfNotText { axis: at(), value: v.clone() })?;
                multiples_of = Some(of.to_string());
            }
            "values" => {
                let list = v.as_array().ok_or_else(|| SpecError::ValuesNotList { axis: at(), value: v.clone() })?;
                values = Some(list.clone());
            }
            "linspace" => values = Some(range(location, RangeKind::Linspace, v)?),
            "logspace" => values = Some(range(location, RangeKind::Logspace, v)?),
            other => {
                let nearest = nearest(other, AXIS_KEYS.iter().copied());
                return Err(SpecError::UnknownAxisKey { axis: at(), key: other.to_string(), nearest });
            }
        }
    }
    Ok((values.ok_or_else(|| SpecError::NoValues { axis: at() })?, multiples_of))
}

fn range(location: &str, kind: RangeKind, v: &toml::Value) -> Result<Vec<toml::Value>, SpecError> {
    let axis = || location.to_string();
    let arr = v.as_array().filter(|a| a.len() == 3).ok_or_else(|| SpecError::RangeForm {
        axis: axis(),
        kind,
        value: v.clone(),
    })?;
    let (from, to) = match (number(&arr[0]), number(&arr[1])) {
        (Some(a), Some(b)) if a.is_finite() && b.is_finite() => (a, b),
        _ => return Err(SpecError::RangeBounds { axis: axis(), kind, value: v.clone() }),
    };
    let n = match &arr[2] {
        toml::Value::Integer(n) => *n,
        toml::Value::Float(f) if f.fract() == 0.0 => *f as i64,
        other => return Err(SpecError::CountNotInteger { axis: axis(), kind, n: other.clone() }),
    };
    if !(1..=MAX_RANGE_VALUES).contains(&n) {
        return Err(SpecError::CountOutOfRange { axis: axis(), kind, n });
    }
    if kind == RangeKind::Logspace && (from <= 0.0 || to <= 0.0) {
        return Err(SpecError::LogspaceBounds { axis: axis(), from, to });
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
            RangeKind::Linspace => from + (to - from) * f,
            // Base 10, so that decades land on round numbers.
            RangeKind::Logspace => {
                let (a, b) = (crate::math::log10(from), crate::math::log10(to));
                crate::math::powf(10.0, a + (b - a) * f)
            }
        }
    };
    Ok((0..n).map(|i| toml::Value::Float(at(i))).collect())
}

/// Applies one `--set PATH=VALUE` to the spec itself:
/// `replicates`, `seed`, `name`, `grid.<path>`, `zip.<i>.<path>`,
/// `output.<key>`, `set.<path>`, or any other configuration path (a fixed override).
pub fn apply_override(spec: &mut SweepSpec, assignment: &str) -> Result<(), SpecError> {
    if let Some(c) = assignment.chars().find(|c| c.is_control()) {
        return Err(SpecError::ControlCharacter(c));
    }
    let (path, text) = assignment
        .split_once('=')
        .map(|(p, v)| (p.trim(), v.trim()))
        .filter(|(p, v)| !p.is_empty() && !v.is_empty())
        .ok_or(SpecError::OverrideForm)?;
    if path == "seed" && text.parse::<u64>().is_ok_and(|n| n > i64::MAX as u64) {
        return Err(SpecError::SeedTooLarge { value: text.to_string() });
    }
    let value = parse_value(text)?;
    let int =
        |v: &toml::Value| v.as_integer().ok_or_else(|| SpecError::NotInteger { path: path.into(), value: v.clone() });
    match path {
        "replicates" => spec.replicates = replicates(int(&value)?)?,
        "seed" => {
            let n = int(&value)?;
            spec.seed = u64::try_from(n).map_err(|_| SpecError::NegativeSeed { value: n })?;
        }
        "name" => {
            spec.name = value.as_str().ok_or_else(|| SpecError::NameNotText { value: value.clone() })?.to_string()
        }
        _ => {
            if let Some(axis_path) = path.strip_prefix("grid.") {
                spec.grid.insert(axis_path.to_string(), value);
            } else if let Some(rest) = path.strip_prefix("zip.") {
                override_zip(spec, path, rest, value)?;
            } else if let Some(key) = path.strip_prefix("design.") {
                override_design(spec, path, key, value)?;
            } else if let Some(key) = path.strip_prefix("locate.") {
                // Checked by `gaitsweep locate` (search::spec), which reads the table.
                spec.locate.get_or_insert_with(toml::Table::new).insert(key.to_string(), value);
            } else if let Some(key) = path.strip_prefix("output.") {
                let mut t = toml::Table::try_from(&spec.output).expect("output spec serializes");
                t.insert(key.to_string(), value);
                spec.output = t.try_into().map_err(|error| SpecError::BadOutput { path: path.to_string(), error })?;
            } else {
                let p = path.strip_prefix("set.").unwrap_or(path);
                let in_design =
                    |d: &toml::Table| d.get("parameters").and_then(|t| t.as_table()).is_some_and(|t| t.contains_key(p));
                if spec.design.as_ref().is_some_and(in_design) {
                    return Err(SpecError::DesignParameterOverriddenAsFixed { path: p.to_string() });
                }
                if let Some(axis) = swept_as(spec, p) {
                    return Err(SpecError::SweptOverriddenAsFixed { path: p.to_string(), axis });
                }
                spec.set.insert(p.to_string(), value);
            }
        }
    }
    validate_shape(spec)
}

/// A replicate count: at least 1, at most `u32::MAX`.
fn replicates(n: i64) -> Result<u32, SpecError> {
    match u32::try_from(n) {
        Ok(0) => Err(SpecError::ZeroReplicates),
        Ok(r) => Ok(r),
        Err(_) => Err(SpecError::ReplicatesOutOfRange { value: n }),
    }
}

/// `zip.<group>.<axis path>` (`rest` is what follows `zip.`): replaces the
/// values of an axis of that group.
fn override_zip(spec: &mut SweepSpec, path: &str, rest: &str, value: toml::Value) -> Result<(), SpecError> {
    let (group, axis_path) = rest.split_once('.').ok_or_else(|| SpecError::ZipOverrideForm { path: path.into() })?;
    let group: usize = group.parse().map_err(|_| SpecError::ZipGroupNotNumber { group: group.to_string() })?;
    let groups = spec.zip.len();
    let g = spec.zip.get_mut(group).ok_or(SpecError::NoSuchZipGroup { group, groups })?;
    if !g.contains_key(axis_path) {
        let axes = g.keys().cloned().collect();
        return Err(SpecError::NoSuchZipAxis { group, path: axis_path.to_string(), axes });
    }
    g.insert(axis_path.to_string(), value);
    Ok(())
}

/// `design.<key>` or `design.parameters.<path>` (`key` is what follows
/// `design.`): sets that key of the `[design]` table (making it if needed).
fn override_design(spec: &mut SweepSpec, path: &str, key: &str, value: toml::Value) -> Result<(), SpecError> {
    let design = spec.design.get_or_insert_with(toml::Table::new);
    match key.strip_prefix("parameters.") {
        Some(parameter) if !parameter.is_empty() => {
            let entry = design.entry("parameters").or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let toml::Value::Table(parameters) = entry else {
                return Err(SpecError::DesignOverrideForm { path: path.to_string() });
            };
            parameters.insert(parameter.to_string(), value);
        }
        _ if key.is_empty() || key.contains('.') || key == "parameters" => {
            return Err(SpecError::DesignOverrideForm { path: path.to_string() });
        }
        _ => {
            design.insert(key.to_string(), value);
        }
    }
    Ok(())
}

/// How to override the values of `path` if it is swept: `grid.<path>` or `zip.<i>.<path>`.
fn swept_as(spec: &SweepSpec, path: &str) -> Option<String> {
    if spec.grid.contains_key(path) {
        return Some(format!("grid.{path}"));
    }

    spec.zip.iter().position(|g| g.contains_key(path)).map(|i| format!("zip.{i}.{path}"))
}

/// Parses a value written on the command line as TOML (numbers, booleans,
/// lists, inline tables, quoted strings; a bare word is a string).
fn parse_value(text: &str) -> Result<toml::Value, SpecError> {
    #[derive(Deserialize)]
    struct V {
        v: toml::Value,
    }
    match toml::from_str::<V>(&format!("v = {text}")) {
        Ok(v) => Ok(v.v),
        Err(_) if text.chars().all(|c| c.is_ascii_alphanumeric() || "-_".contains(c)) => {
            Ok(toml::Value::String(text.into()))
        }
        Err(_) => Err(SpecError::OverrideValue { text: text.to_string() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn spec_text_loads_as_its_file_would_and_names_the_path_it_is_given() {
        let dir = tempfile::Builder::new().prefix("gaitsweep-spec-text-").tempdir().unwrap();
        let file = dir.path().join("t.toml");
        std::fs::write(&file, SPEC).unwrap();
        let set = ["replicates=3".to_string()];
        let read = LoadedSpec::load(&file, &set).unwrap();
        let given = LoadedSpec::from_text(SPEC.to_string(), &file, &set).unwrap();
        assert_eq!(
            (&given.spec, &given.path, &given.text, &given.overrides),
            (&read.spec, &read.path, &read.text, &read.overrides)
        );
        assert_eq!(given.spec.replicates, 3);
        // A bare name: the spec's relative paths are the working directory's.
        let bare = LoadedSpec::from_text(SPEC.to_string(), Path::new("<spec dict>"), &[]).unwrap();
        assert_eq!(bare.relative("p.toml"), PathBuf::from("p.toml"));
        let e = LoadedSpec::from_text("name = 1\n".to_string(), Path::new("<spec dict>"), &[]).unwrap_err();
        assert!(e.to_string().starts_with("<spec dict>: "), "{e}");
        let e =
            LoadedSpec::from_text(SPEC.to_string(), Path::new("<spec dict>"), &["replicates=0".into()]).unwrap_err();
        assert_eq!(e.to_string(), "--set replicates=0: `replicates` = 0: must be at least 1");
    }

    fn message(text: &str) -> String {
        parse(text, "s.toml").unwrap_err().to_string()
    }

    /// `name = "x"` and then `rest`.
    fn named(rest: &str) -> String {
        format!("name = \"x\"\n{rest}")
    }

    #[test]
    fn every_spec_error_names_the_file_the_key_and_what_is_valid() {
        let cases = [
            (
                named("replicate = 2\n"),
                "s.toml: unknown top-level key `replicate` (did you mean `replicates`?); valid keys: name, description, \
                 base, set, grid, zip, design, replicates, seed, output, locate",
            ),
            (
                named("qqqqqq = 2\n"),
                "s.toml: unknown top-level key `qqqqqq`; valid keys: name, description, base, set, grid, zip, \
                 design, replicates, seed, output, locate",
            ),
            (named("[grid\n"), "s.toml: TOML parse error at line 2, column 6 unclosed table, expected `]`"),
            (
                named("replicates = \"two\"\n"),
                "s.toml: TOML parse error at line 2, column 14 invalid type: string \"two\", expected u32",
            ),
            (
                "name = \"x/y\"\n".into(),
                "s.toml: `name` = \"x/y\": must be 1 to 100 letters, digits, `-`, `_` or `.`, starting with a letter or digit (it names the output folder, its files and the Slurm job)",
            ),
            (
                "name = \".x\"\n".into(),
                "s.toml: `name` = \".x\": must be 1 to 100 letters, digits, `-`, `_` or `.`, starting with a letter or digit (it names the output folder, its files and the Slurm job)",
            ),
            (named("replicates = 0\n"), "s.toml: `replicates` = 0: must be at least 1"),
            (named("replicates = 1.5\n"), "s.toml: `replicates` = 1.5: must be an integer"),
            (named("seed = 1e3\n"), "s.toml: `seed` = 1000.0: must be an integer"),
            (
                named("replicates = 4294967296\n"),
                "s.toml: `replicates` = 4294967296: must be at least 1 and at most 4294967295",
            ),
            (named("seed = -1\n"), "s.toml: `seed` = -1: must be >= 0"),
            ("name = \"nl\\ntouch pwned #\"\n".into(), "s.toml: `name` = \"nl\\ntouch pwned #\": NAME"),
            ("name = \"..\"\n".into(), "s.toml: `name` = \"..\": NAME"),
            ("name = \"-x\"\n".into(), "s.toml: `name` = \"-x\": NAME"),
            ("name = \"a b\"\n".into(), "s.toml: `name` = \"a b\": NAME"),
            ("name = \"$(id)\"\n".into(), "s.toml: `name` = \"$(id)\": NAME"),
            (format!("name = \"{}\"\n", "a".repeat(101)), "LONG"),
            (named("[output]\ntrace_every = 0\n"), "s.toml: `output.trace_every` = 0: must be at least 1"),
        ];
        assert_messages(&cases);
    }

    fn assert_messages(cases: &[(String, &str)]) {
        let name_rule = "must be 1 to 100 letters, digits, `-`, `_` or `.`, starting with a letter or digit (it names the output folder, its files and the Slurm job)";
        let expected = |want: &str| {
            let long = format!("s.toml: `name` = \"{}\": NAME", "a".repeat(101));
            (if want == "LONG" { long } else { want.to_string() }).replace("NAME", name_rule)
        };
        let wrong: Vec<_> =
            cases.iter().map(|(t, want)| (message(t), expected(want))).filter(|(m, want)| m != want).collect();
        assert!(wrong.is_empty(), "{wrong:#?}");
    }

    #[test]
    fn every_axis_error_names_the_axis_and_what_is_valid() {
        let cases = [
            (
                named("[grid]\n\"a.b\" = 3\n"),
                "s.toml: grid.\"a.b\" = 3: an axis is a list of values or a range table like { linspace = [from, to, n] }",
            ),
            (
                named("[grid]\n\"a.b\" = { linspac = [0, 1, 2] }\n"),
                "s.toml: grid.\"a.b\": unknown key `linspac` (did you mean `linspace`?); valid: linspace, logspace, \
                 values, multiples_of",
            ),
            (
                named("[grid]\n\"a.b\" = { values = [1], multiples_of = 2 }\n"),
                "s.toml: grid.\"a.b\".multiples_of = 2: must be a dotted path string",
            ),
            (
                named("[grid]\n\"a.b\" = { values = [1], multiples_of = \"a.b\" }\n"),
                "s.toml: grid.\"a.b\": `multiples_of` cannot name the axis itself",
            ),
            (named("[grid]\n\"a.b\" = { values = 1 }\n"), "s.toml: grid.\"a.b\".values = 1: must be a list"),
            (
                named("[grid]\n\"a.b\" = { multiples_of = \"c\" }\n"),
                "s.toml: grid.\"a.b\": give a list, `linspace = [from, to, n]` or `logspace = [from, to, n]`",
            ),
            (named("[grid]\n\"a.b\" = []\n"), "s.toml: grid.\"a.b\" is empty: an axis needs at least one value"),
            (
                named("[grid]\n\"a.b\" = [{ x = 1 }]\n"),
                "s.toml: grid.\"a.b\": value { x = 1 } is not a number, boolean or name",
            ),
            (
                named("[grid]\n\"a.b\" = { values = [\"fast\"], multiples_of = \"c\" }\n"),
                "s.toml: grid.\"a.b\": value \"fast\" is not a number (the values of a multiples_of axis are multipliers)",
            ),
            (
                named("[grid]\n\"a.b\" = { values = [true], multiples_of = \"c\" }\n"),
                "s.toml: grid.\"a.b\": value true is not a number (the values of a multiples_of axis are multipliers)",
            ),
            (named("[grid]\n\"a.b\" = [1.0, nan]\n"), "s.toml: grid.\"a.b\": value nan is not finite"),
            (
                named("[grid]\n\"a.b\" = { linspace = [0, 1] }\n"),
                "s.toml: grid.\"a.b\".linspace = [0, 1]: must be [from, to, n]",
            ),
            (
                named("[grid]\n\"a.b\" = { logspace = [0, inf, 3] }\n"),
                "s.toml: grid.\"a.b\".logspace = [0, inf, 3]: from and to must be finite numbers",
            ),
            (
                named("[grid]\n\"a.b\" = { linspace = [0, 1, 2.5] }\n"),
                "s.toml: grid.\"a.b\".linspace: n = 2.5 must be an integer",
            ),
            (
                named("[grid]\n\"a.b\" = { linspace = [0, 1, 0] }\n"),
                "s.toml: grid.\"a.b\".linspace: n = 0 must be at least 1 and at most 1000000",
            ),
            (
                named("[grid]\n\"a.b\" = { linspace = [0, 1, 1000001] }\n"),
                "s.toml: grid.\"a.b\".linspace: n = 1000001 must be at least 1 and at most 1000000",
            ),
            (
                named("[grid]\n\"a.b\" = { logspace = [0, 1, 3] }\n"),
                "s.toml: grid.\"a.b\".logspace: bounds must be > 0 (got 0 and 1); bounds are values, not exponents",
            ),
        ];
        assert_messages(&cases);
    }

    #[test]
    fn every_error_of_axes_together_names_them_and_what_is_valid() {
        let cases = [
            (named("[[zip]]\n"), "s.toml: zip group 0 is empty: a group needs at least one axis"),
            (
                named("[[zip]]\n\"a.b\" = [1, 2]\n\"c.d\" = [1, 2, 3]\n"),
                "s.toml: zip group 0: `c.d` has 3 values but `a.b` has 2; zipped axes need equal lengths",
            ),
            (
                named("[[zip]]\n\"a.b\" = [1, 2]\n[[zip]]\n\"a.b\" = [3]\n"),
                "s.toml: `a.b` is swept twice (in [grid] and a [[zip]] group, or in two groups); sweep it in one place",
            ),
            (
                named("[set]\n\"a.b\" = 1\n[grid]\n\"a.b\" = [1]\n"),
                "s.toml: `a.b` is both swept and fixed in [set]; remove one",
            ),
            (
                named("[[zip]]\n\"a.b\" = [0]\n\"c.d\" = [[1]]\n"),
                "s.toml: zip[0].\"c.d\": value [1] is not a number, boolean or name",
            ),
            (
                named("[grid]\n\"a.b\" = { linspace = [0, 1, 3], logspace = [1, 2, 3] }\n"),
                "s.toml: grid.\"a.b\": both `linspace` and `logspace` are given; an axis has one of `values`, \
                 `linspace` or `logspace`",
            ),
            (
                named("[grid]\n\"a.b\" = { values = [1], linspace = [1, 2, 3] }\n"),
                "s.toml: grid.\"a.b\": both `values` and `linspace` are given; an axis has one of `values`, \
                 `linspace` or `logspace`",
            ),
            (
                named(
                    "[grid]\na = { values = [1], multiples_of = \"b\" }\nb = { values = [2], multiples_of = \"a\" }\n",
                ),
                "s.toml: axis `a`: `multiples_of = \"b\"`, but `b` is itself given as multiples of `a`; chains and \
                 cycles of multiples_of are not supported: give the values of `b` as plain values",
            ),
            (
                named(
                    "[grid]\na = { values = [1], multiples_of = \"b\" }\nb = { values = [2], multiples_of = \"c\" }\n",
                ),
                "s.toml: axis `a`: `multiples_of = \"b\"`, but `b` is itself given as multiples of `c`; chains and \
                 cycles of multiples_of are not supported: give the values of `b` as plain values",
            ),
            (
                named("[grid]\n\"a.b\" = [1]\n[output]\ntraces = \"subset\"\ntrace_where = { \"a.c\" = 1 }\n"),
                "s.toml: `output.trace_where` names `a.c`, which is not swept (did you mean `a.b`?); it keeps traces \
                 by swept values only (swept: a.b)",
            ),
            (
                named("[output]\ntraces = \"subset\"\ntrace_where = { \"learner.learning_rate\" = 1 }\n"),
                "s.toml: `output.trace_where` names `learner.learning_rate`, which is not swept; it keeps traces by \
                 swept values only (swept: none)",
            ),
        ];
        assert_messages(&cases);
    }

    #[test]
    fn trace_filters_that_keep_nothing_are_refused() {
        let out = |o: &str| named(&format!("replicates = 2\n[grid]\n\"a.b\" = [1, 2.5]\n[output]\n{o}\n"));
        let cases = [
            (
                out("traces = \"subset\"\ntrace_where = { \"a.b\" = 3 }"),
                "s.toml: `output.trace_where` `a.b` = 3: matches no value of the axis, so no job would keep a trace \
                 (its values: 1, 2.5)",
            ),
            (
                out("traces = \"subset\"\ntrace_where = { \"a.b\" = [1, \"x\"] }"),
                "s.toml: `output.trace_where` `a.b` = \"x\": matches no value of the axis, so no job would keep a \
                 trace (its values: 1, 2.5)",
            ),
            (
                out("traces = \"subset\"\ntrace_where = { \"a.b\" = [] }"),
                "s.toml: `output.trace_where` `a.b` = []: matches no value of the axis, so no job would keep a trace \
                 (its values: 1, 2.5)",
            ),
            (
                out("traces = \"subset\"\ntrace_replicates = [0, 2]"),
                "s.toml: `output.trace_replicates` = [0, 2]: replicates are 0 to 1 (`replicates` = 2), and at least \
                 one must be listed",
            ),
            (
                out("traces = \"subset\"\ntrace_replicates = []"),
                "s.toml: `output.trace_replicates` = []: replicates are 0 to 1 (`replicates` = 2), and at least one \
                 must be listed",
            ),
        ];
        assert_messages(&cases);
        // What the axis has, written either way, is kept (1 = 1.0; a list of them).
        let ok = out("traces = \"subset\"\ntrace_where = { \"a.b\" = [1.0, 2.5] }\ntrace_replicates = [1]");
        assert!(parse(&ok, "s.toml").is_ok());
        // Filters beside `none` or `all` are left as they are (`--set output.traces=none` turns traces off).
        for mode in ["none", "all"] {
            let text = out(&format!("traces = \"{mode}\"\ntrace_where = {{ \"a.b\" = 3 }}\ntrace_replicates = [7]"));
            assert!(parse(&text, "s.toml").is_ok(), "{mode}");
        }
    }

    #[test]
    fn an_unreadable_spec_is_named() {
        let e = LoadedSpec::load(Path::new("/nonexistent/s.toml"), &[]).unwrap_err();
        assert_eq!(e.to_string(), "/nonexistent/s.toml: cannot read the spec: No such file or directory (os error 2)");
        assert!(e.is_input());
    }

    fn override_error(assignment: &str) -> String {
        let mut s = parse(SPEC, "t.toml").unwrap();
        let e = apply_overrides(&mut s, &[assignment.to_string()]).unwrap_err();
        assert!(e.is_input());
        e.to_string()
    }

    #[test]
    fn every_override_error_names_the_set_and_what_is_valid() {
        let cases = [
            (
                "replicates",
                "--set replicates: expected PATH=VALUE, e.g. replicates=2 or grid.learner.learning_rate=[1e-4,2e-4]",
            ),
            ("=2", "--set =2: expected PATH=VALUE, e.g. replicates=2 or grid.learner.learning_rate=[1e-4,2e-4]"),
            (
                "grid.a.b=[1,",
                "--set grid.a.b=[1,: `[1,` is not a TOML value (a number, true or false, a [list], or a \"quoted string\")",
            ),
            ("replicates=2.5", "--set replicates=2.5: `replicates` = 2.5: must be an integer"),
            ("seed=x", "--set seed=x: `seed` = \"x\": must be an integer"),
            ("replicates=0", "--set replicates=0: `replicates` = 0: must be at least 1"),
            ("replicates=-1", "--set replicates=-1: `replicates` = -1: must be at least 1 and at most 4294967295"),
            ("seed=-3", "--set seed=-3: `seed` = -3: must be >= 0"),
            (
                "seed=18446744073709551615",
                "--set seed=18446744073709551615: `seed` = 18446744073709551615: must be at most 9223372036854775807 \
                 (2^63 - 1)",
            ),
            ("name=3", "--set name=3: `name` = 3: must be a string"),
            (
                "name=\"a/b\"",
                "--set name=\"a/b\": `name` = \"a/b\": must be 1 to 100 letters, digits, `-`, `_` or `.`, starting with a letter or digit (it names the output folder, its files and the Slurm job)",
            ),
            ("zip.0=[1]", "--set zip.0=[1]: `zip.0`: use zip.<group>.<path>, e.g. zip.0.noise.state=[0,1e-5]"),
            (
                "zip.a.noise.state=[1]",
                "--set zip.a.noise.state=[1]: `zip.a`: the group must be a number (0 for the first [[zip]])",
            ),
            ("zip.1.noise.state=[1]", "--set zip.1.noise.state=[1]: there is no zip group 1 (the spec has 1)"),
            (
                "zip.0.noise.stat=[1]",
                "--set zip.0.noise.stat=[1]: zip group 0 has no axis `noise.stat` (its axes: noise.motor_unresolved, \
                 noise.state)",
            ),
            (
                "zip.0.noise.state=[1]",
                "--set zip.0.noise.state=[1]: zip group 0: `noise.state` has 1 values but `noise.motor_unresolved` has 2; zipped axes need equal lengths",
            ),
            (
                "output.traces=some",
                "--set output.traces=some: `output.traces`: unknown variant `some`, expected one of `none`, `all`, `subset`",
            ),
            (
                "output.trace_evry=2",
                "--set output.trace_evry=2: `output.trace_evry`: unknown field `trace_evry`, expected one of `traces`, `trace_where`, `trace_replicates`, `trace_every`",
            ),
            (
                "learner.exploration_std=1",
                "--set learner.exploration_std=1: `learner.exploration_std` is swept; override its values with \
                 grid.learner.exploration_std=[...]",
            ),
            (
                "set.noise.state=1",
                "--set set.noise.state=1: `noise.state` is swept; override its values with zip.0.noise.state=[...]",
            ),
            ("grid.x.y=[]", "--set grid.x.y=[]: grid.\"x.y\" is empty: an axis needs at least one value"),
            (
                "name=\"x\ny\"",
                "--set name=\"x\\ny\": contains the control character \\u{a}: not allowed in a --set (values reach \
                 file names and scripts)",
            ),
            (
                "replicates=4294967296",
                "--set replicates=4294967296: `replicates` = 4294967296: must be at least 1 and at most 4294967295",
            ),
        ];
        let wrong: Vec<_> =
            cases.iter().map(|(a, want)| (override_error(a), want)).filter(|(m, want)| m != *want).collect();
        assert!(wrong.is_empty(), "{wrong:#?}");
    }

    #[test]
    fn overrides_change_replicates_axes_and_fixed_settings() {
        let mut s = parse(SPEC, "t.toml").unwrap();
        apply_override(&mut s, "replicates=5").unwrap();
        apply_override(&mut s, "seed=9").unwrap();
        apply_override(&mut s, "grid.learner.learning_rate=[1e-4]").unwrap();
        apply_override(&mut s, "zip.0.noise.state=[1e-6, 2e-6]").unwrap();
        apply_override(&mut s, "learner.memory_length=40").unwrap();
        apply_override(&mut s, "set.noise.velocity=1e-5").unwrap();
        apply_override(&mut s, "output.traces=all").unwrap();
        apply_override(&mut s, "name=other").unwrap();
        assert_eq!((s.replicates, s.seed, s.name.as_str()), (5, 9, "other"));
        assert_eq!(factors(&s).unwrap()[0].len(), 1);
        assert_eq!(s.zip[0]["noise.state"], toml::Value::Array(vec![1e-6.into(), 2e-6.into()]));
        assert_eq!(s.set["learner.memory_length"].as_integer(), Some(40));
        assert_eq!(s.set["noise.velocity"].as_float(), Some(1e-5));
        assert_eq!(s.output.traces, TraceMode::All);
    }

    #[test]
    fn range_kinds_read_as_written() {
        assert_eq!(RangeKind::Linspace.to_string(), "linspace");
        assert_eq!(RangeKind::Logspace.to_string(), "logspace");
    }

    // Last in the module: the line that ends it starts at column 0.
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
}
