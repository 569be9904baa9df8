//! Replaying the reference implementation's golden cases (the format of
//! `tests/reference/`, described in its README): a sidecar TOML says what
//! was run and how to compare; the CSV holds the inputs, the recorded draws
//! and the outputs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::config::{Config, ConfigError};
use crate::job::{Job, Recorder, record_columns};
use crate::model::{Exoskeleton, MidstanceState, Schedule, StrideOutcome, StrideSetPoints, Walker};
use crate::noise::{Replay, StrideDraws};
use crate::protocol::Knots;

/// Errors in reading or replaying a golden case; `Display` is what the user reads.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("{path}: {message}")]
    Read { path: String, message: String, kind: std::io::ErrorKind },
    #[error("{path}: {message}")]
    Format { path: String, message: String },
    #[error("{path}: {source}")]
    Config { path: String, source: ConfigError },
}

impl ReferenceError {
    /// Whether the user's input is at fault (exit 2): a malformed case, or
    /// a path that does not exist; a file that exists but cannot be read
    /// is an I/O failure (exit 1).
    pub fn is_input(&self) -> bool {
        match self {
            ReferenceError::Read { kind, .. } => crate::diagnostics::io_error_is_input(*kind),
            ReferenceError::Format { .. } | ReferenceError::Config { .. } => true,
        }
    }

    fn of_csv(path: &str, e: csv::Error) -> ReferenceError {
        let (path, message) = (path.to_string(), e.to_string());
        match crate::diagnostics::csv_io_kind(&e) {
            Some(kind) => ReferenceError::Read { path, message, kind },
            None => ReferenceError::Format { path, message },
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SidecarSchedule {
    id: Option<u32>,
    t: Vec<f64>,
    belt1: Vec<f64>,
    belt2: Vec<f64>,
    fast_belt: Option<u8>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct Tolerance {
    absolute: Option<f64>,
    relative: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Compare {
    columns: Vec<String>,
    #[serde(default)]
    absolute: f64,
    #[serde(default)]
    relative: f64,
    #[serde(default)]
    by_column: BTreeMap<String, Tolerance>,
}

#[derive(Debug, Deserialize)]
struct Sidecar {
    kind: String,
    strides: Option<usize>,
    schedule: Option<SidecarSchedule>,
    #[serde(default)]
    schedules: Vec<SidecarSchedule>,
    compare: Compare,
    /// Every other table is a configuration section (`[objective]`, `[learner]`, ...).
    #[serde(flatten)]
    settings: toml::Table,
}

/// One compared column's outcome.
#[derive(Debug, Clone)]
pub struct ColumnReport {
    pub column: String,
    /// Largest |ours - reference| over the compared rows (NaN mismatches count as infinite).
    pub max_abs: f64,
    /// 1-based data row of `max_abs`.
    pub row: usize,
    pub absolute: f64,
    pub relative: f64,
    /// Largest deviation as a fraction of that row's tolerance.
    pub worst_fraction: f64,
    /// Rows outside tolerance.
    pub failures: usize,
}

impl ColumnReport {
    pub fn passed(&self) -> bool {
        self.failures == 0
    }
}

/// The outcome of replaying one golden case.
#[derive(Debug, Clone)]
pub struct Report {
    pub kind: String,
    pub rows: usize,
    pub columns: Vec<ColumnReport>,
    /// Rows where the reference fell (stride maps).
    pub reference_falls: usize,
    /// Rows where one side fell and the other did not.
    pub fall_mismatches: Vec<usize>,
    /// Notes about the replay (e.g. a learning run that fell).
    pub notes: Vec<String>,
}

impl Report {
    pub fn passed(&self) -> bool {
        self.fall_mismatches.is_empty() && self.columns.iter().all(|c| c.passed()) && self.notes.is_empty()
    }
}

struct Table {
    headers: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    fn read(path: &Path) -> Result<Table, ReferenceError> {
        let p = path.display().to_string();
        let mut rdr = csv::Reader::from_path(path).map_err(|e| ReferenceError::of_csv(&p, e))?;
        let headers: Vec<String> =
            rdr.headers().map_err(|e| ReferenceError::of_csv(&p, e))?.iter().map(str::to_string).collect();
        let mut rows = Vec::new();
        for (i, rec) in rdr.records().enumerate() {
            let rec = rec.map_err(|e| ReferenceError::of_csv(&p, e))?;
            let row = rec
                .iter()
                .enumerate()
                .map(|(j, s)| {
                    s.trim().parse::<f64>().map_err(|_| ReferenceError::Format {
                        path: p.clone(),
                        message: format!("row {}, column `{}`: `{s}` is not a number", i + 1, headers[j]),
                    })
                })
                .collect::<Result<Vec<f64>, _>>()?;
            rows.push(row);
        }
        Ok(Table { headers, rows })
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    /// Columns named by a pattern (`name` or `prefix*`).
    fn matching(&self, pattern: &str) -> Vec<String> {
        match pattern.strip_suffix('*') {
            Some(prefix) => self
                .headers
                .iter()
                .filter(|h| {
                    h.starts_with(prefix)
                        && h[prefix.len()..].chars().all(|c| c.is_ascii_digit())
                        && h.len() > prefix.len()
                })
                .cloned()
                .collect(),
            None => self.headers.iter().filter(|h| *h == pattern).cloned().collect(),
        }
    }
}

fn format_err(path: &Path, message: impl Into<String>) -> ReferenceError {
    ReferenceError::Format { path: path.display().to_string(), message: message.into() }
}

/// The sidecar of a CSV: the same stem with `.toml`.
pub fn sidecar_path(csv: &Path) -> PathBuf {
    csv.with_extension("toml")
}

/// Replays the case in `csv` (with its sidecar) and compares.
pub fn verify(csv: &Path) -> Result<Report, ReferenceError> {
    let side_path = sidecar_path(csv);
    let text = std::fs::read_to_string(&side_path).map_err(|e| ReferenceError::Read {
        path: side_path.display().to_string(),
        message: e.to_string(),
        kind: e.kind(),
    })?;
    let sidecar: Sidecar =
        toml::from_str(&text).map_err(|e| format_err(&side_path, crate::diagnostics::toml_message(&e)))?;
    let mut config = Config::default();
    apply_settings(&mut config, &sidecar.settings, "")
        .map_err(|source| ReferenceError::Config { path: side_path.display().to_string(), source })?;
    let table = Table::read(csv)?;
    if table.rows.is_empty() {
        return Err(format_err(csv, "no data rows"));
    }
    let (ours, ours_fell, notes) = match sidecar.kind.as_str() {
        "stride_map" => replay_stride_map(&sidecar, &config, &table, csv, &side_path)?,
        "learning" => replay_learning(&sidecar, config, &table, csv, &side_path)?,
        other => {
            return Err(format_err(&side_path, format!("unknown kind `{other}` (valid: stride_map, learning)")));
        }
    };
    compare(&sidecar, &table, &ours, &ours_fell, notes, &side_path)
}

/// Applies every key of the sidecar's settings tables as a dotted path.
fn apply_settings(config: &mut Config, table: &toml::Table, prefix: &str) -> Result<(), ConfigError> {
    for (k, v) in table {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => apply_settings(config, t, &path)?,
            other => config.set(&path, other.clone())?,
        }
    }
    Ok(())
}

fn schedule_of(s: &SidecarSchedule, path: &Path) -> Result<Schedule, ReferenceError> {
    Schedule::new(s.t.clone(), s.belt1.clone(), s.belt2.clone()).map_err(|e| format_err(path, format!("schedule: {e}")))
}

type Replayed = (BTreeMap<String, Vec<f64>>, Vec<bool>, Vec<String>);

fn column<'a>(table: &'a Table, name: &str, csv: &Path) -> Result<impl Fn(&[f64]) -> f64 + use<'a>, ReferenceError> {
    let i = table.index(name).ok_or_else(|| format_err(csv, format!("missing input column `{name}`")))?;
    Ok(move |row: &[f64]| row[i])
}

/// The outputs of one stride in the golden stride map, each with how it is
/// read from the stride (docs/model.md §3, §4).
type Output = (&'static str, fn(&StrideOutcome) -> f64);

const STRIDE_MAP_OUTPUTS: [Output; 18] = [
    ("objective", |o| o.objective),
    ("energy_rate", |o| o.energy_rate),
    ("t_end", |o| o.t_end()),
    ("theta_dot1", |o| o.state().theta_dot),
    ("y_foot1", |o| o.state().y_foot),
    ("sum_y1", |o| o.state().sum_y),
    ("v_swing1", |o| o.state().v_swing),
    ("theta_mid1", |o| o.state().theta),
    ("emet_step1", |o| o.odd.energy),
    ("emet_step2", |o| o.even.energy),
    ("t_step1", |o| o.odd.duration()),
    ("t_step2", |o| o.even.duration()),
    ("theta_end1", |o| o.odd.theta_end),
    ("theta_end2", |o| o.even.theta_end),
    ("t_stance1", |o| o.odd.t_first),
    ("t_stance2", |o| o.even.t_pushoff - o.odd.t_pushoff),
    ("t_heelstrike1", |o| o.odd.t_pushoff),
    ("t_heelstrike2", |o| o.even.t_pushoff),
];

/// The inputs of one stride-map row: schedule id, exoskeleton, start time,
/// state and the ten set-points.
struct StrideMapRow {
    schedule: u32,
    exo: Option<Exoskeleton>,
    t_start: f64,
    state: MidstanceState,
    set_points: StrideSetPoints,
}

fn stride_map_rows(table: &Table, csv: &Path) -> Result<Vec<StrideMapRow>, ReferenceError> {
    let get = |n: &str| column(table, n, csv);
    let (sched_id, exo_on, exo_mag, exo_half, exo_start) =
        (get("schedule")?, get("exo")?, get("exo_mag")?, get("exo_half")?, get("exo_start")?);
    let (t_start, td0, yf0, sy0, vs0) =
        (get("t_start")?, get("theta_dot0")?, get("y_foot0")?, get("sum_y0")?, get("v_swing0")?);
    let p: Vec<_> = (1..=10).map(|k| get(&format!("p{k}"))).collect::<Result<_, _>>()?;
    Ok(table
        .rows
        .iter()
        .map(|row| StrideMapRow {
            schedule: sched_id(row) as u32,
            exo: (exo_on(row) != 0.0).then(|| Exoskeleton {
                magnitude: exo_mag(row),
                half_width: exo_half(row),
                start_angle: exo_start(row),
                start_time: 0.0,
            }),
            t_start: t_start(row),
            state: MidstanceState {
                theta: 0.0,
                theta_dot: td0(row),
                y_foot: yf0(row),
                sum_y: sy0(row),
                v_swing: vs0(row),
            },
            set_points: StrideSetPoints::from_ten(&std::array::from_fn(|k| p[k](row))),
        })
        .collect())
}

fn replay_stride_map(
    sidecar: &Sidecar,
    config: &Config,
    table: &Table,
    csv: &Path,
    side_path: &Path,
) -> Result<Replayed, ReferenceError> {
    if config.noise.velocity != 0.0 {
        return Err(format_err(side_path, "a stride map records no velocity draws: noise.velocity must be 0"));
    }
    let mut schedules = BTreeMap::new();
    for (i, s) in sidecar.schedules.iter().enumerate() {
        schedules.insert(s.id.unwrap_or(i as u32 + 1), schedule_of(s, side_path)?);
    }
    if let Some(s) = &sidecar.schedule {
        schedules.insert(s.id.unwrap_or(1), schedule_of(s, side_path)?);
    }
    let mut out: BTreeMap<String, Vec<f64>> =
        STRIDE_MAP_OUTPUTS.iter().map(|(n, _)| (n.to_string(), Vec::new())).collect();
    let mut fell = Vec::new();
    for (r, row) in stride_map_rows(table, csv)?.into_iter().enumerate() {
        let id = row.schedule;
        let schedule = schedules
            .get(&id)
            .ok_or_else(|| format_err(csv, format!("row {}: schedule {id} is not in the sidecar", r + 1)))?;
        let mut params = config.walker_params();
        params.exo = row.exo.unwrap_or(Exoskeleton { magnitude: 0.0, ..params.exo });
        let walker = Walker { schedule, params: &params };
        let outcome = walker.stride(&row.state, row.t_start, &row.set_points, [0.0, 0.0]).ok();
        fell.push(outcome.is_none());
        for (name, read) in &STRIDE_MAP_OUTPUTS {
            out.get_mut(*name).expect("named above").push(outcome.as_ref().map_or(f64::NAN, read));
        }
    }
    Ok((out, fell, Vec::new()))
}

fn replay_learning(
    sidecar: &Sidecar,
    mut config: Config,
    table: &Table,
    csv: &Path,
    side_path: &Path,
) -> Result<Replayed, ReferenceError> {
    let s = sidecar.schedule.as_ref().ok_or_else(|| format_err(side_path, "a learning case needs a [schedule]"))?;
    let strides = sidecar.strides.unwrap_or(table.rows.len());
    if strides > table.rows.len() {
        return Err(format_err(
            csv,
            format!("the sidecar asks for {strides} strides but the csv has {} rows", table.rows.len()),
        ));
    }
    for (level, what) in
        [(config.noise.state, "noise.state"), (config.noise.motor_unresolved, "noise.motor_unresolved")]
    {
        if level != 0.0 {
            return Err(format_err(side_path, format!("{what} is set but the golden format records no such draws")));
        }
    }
    config.protocol.knots = Some(Knots { t: s.t.clone(), belt1: s.belt1.clone(), belt2: s.belt2.clone() });
    config.protocol.phases.clear();
    config.protocol.name = "reference".into();
    config.protocol.fast_belt = s.fast_belt;
    config.protocol.strides = Some(strides);
    let job =
        Job::new(config).map_err(|source| ReferenceError::Config { path: side_path.display().to_string(), source })?;
    let get = |n: &str| column(table, n, csv);
    let explore: Vec<_> = (1..=8).map(|k| get(&format!("noise_explore{k}"))).collect::<Result<_, _>>()?;
    let velocity: Vec<_> = (1..=2).map(|k| get(&format!("noise_velocity{k}"))).collect::<Result<_, _>>()?;
    let context: Vec<_> = (1..=2).map(|k| get(&format!("noise_context{k}"))).collect::<Result<_, _>>()?;
    let (em, ea) = (get("noise_energy_mult")?, get("noise_energy_add")?);
    let draws = table.rows[..strides]
        .iter()
        .map(|row| StrideDraws {
            exploration: std::array::from_fn(|k| explore[k](row)),
            velocity: [velocity[0](row), velocity[1](row)],
            energy_multiplicative: em(row),
            energy_additive: ea(row),
            context: [context[0](row), context[1](row)],
            ..Default::default()
        })
        .collect();
    let mut recorder = Recorder::every(1);
    let result = job.run_with(&mut Replay::new(draws), &mut [&mut recorder]);
    let records = recorder.into_records();
    let mut notes = Vec::new();
    if let Some(f) = &result.fall {
        notes.push(format!("our replay {f}; the reference walked all {strides} strides"));
    }
    let mut out: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for c in record_columns() {
        if let Some(g) = &c.golden {
            let v = (0..strides).map(|i| records.get(i).map_or(f64::NAN, |r| c.get(r).as_f64())).collect();
            out.insert(g.clone(), v);
        }
    }
    Ok((out, vec![false; strides], notes))
}

fn compare(
    sidecar: &Sidecar,
    table: &Table,
    ours: &BTreeMap<String, Vec<f64>>,
    ours_fell: &[bool],
    notes: Vec<String>,
    side_path: &Path,
) -> Result<Report, ReferenceError> {
    let n = ours_fell.len();
    let ref_fell: Vec<bool> = match table.index("fell") {
        Some(i) => table.rows[..n].iter().map(|r| r[i] != 0.0).collect(),
        None => vec![false; n],
    };
    let fall_mismatches: Vec<usize> = (0..n).filter(|&r| ref_fell[r] != ours_fell[r]).map(|r| r + 1).collect();
    let c = &sidecar.compare;
    let mut columns = Vec::new();
    for pattern in &c.columns {
        let names = table.matching(pattern);
        if names.is_empty() {
            return Err(format_err(side_path, format!("compared column `{pattern}` matches no column of the csv")));
        }
        let tol = c.by_column.get(pattern).copied().unwrap_or_default();
        let (absolute, relative) = (tol.absolute.unwrap_or(c.absolute), tol.relative.unwrap_or(c.relative));
        for name in names {
            let ours_col = ours.get(&name).ok_or_else(|| {
                format_err(side_path, format!("column `{name}` is not an output this replay produces"))
            })?;
            let j = table.index(&name).expect("matched");
            let mut rep = ColumnReport {
                column: name.clone(),
                max_abs: 0.0,
                row: 0,
                absolute,
                relative,
                worst_fraction: 0.0,
                failures: 0,
            };
            for r in 0..n {
                if ref_fell[r] {
                    continue; // compared on `fell` only
                }
                let (a, b) = (ours_col[r], table.rows[r][j]);
                let dev = if a.is_nan() && b.is_nan() {
                    0.0
                } else if a.is_nan() || b.is_nan() {
                    f64::INFINITY
                } else {
                    (a - b).abs()
                };
                let allowed = absolute + relative * if b.is_finite() { b.abs() } else { 0.0 };
                if dev > rep.max_abs || rep.row == 0 {
                    rep.max_abs = rep.max_abs.max(dev);
                    if dev >= rep.max_abs {
                        rep.row = r + 1;
                    }
                }
                let frac = if allowed > 0.0 {
                    dev / allowed
                } else if dev == 0.0 {
                    0.0
                } else {
                    f64::INFINITY
                };
                rep.worst_fraction = rep.worst_fraction.max(frac);
                if !(dev <= allowed) {
                    rep.failures += 1;
                }
            }
            columns.push(rep);
        }
    }
    Ok(Report {
        kind: sidecar.kind.clone(),
        rows: n,
        columns,
        reference_falls: ref_fell.iter().filter(|f| **f).count(),
        fall_mismatches,
        notes,
    })
}
