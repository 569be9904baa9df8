//! Entrainment to the time-periodic pulse (docs/model.md §7.2) as a band over
//! the pulse period, from the summary's pulse locking (docs/model.md §8.3).
//!
//! A job *locks* when its pulse phase's `pulse_locking` (the phase-locking
//! value of the pulse phase over the phase's last `analysis.lock_window`
//! strides) exceeds the lock threshold: `--lock-threshold`, else the sweep's
//! `analysis.lock_threshold` (swept, or the base configuration's). A job that
//! fell or failed does not lock. The pulse phase is the phase whose
//! `pulse_locking` column holds a value (the last such if several).
//!
//! Per magnitude and *learner mode* (each combination of the other swept
//! values) the jobs are counted period by period; the **band** is the set of
//! tested periods where at least [`BAND_SHARE`] of the replicates lock, its
//! edges the lowest and the highest such period. The band says whether its
//! periods are contiguous on the grid and which tested periods bracket it,
//! so the resolution of the grid is part of the answer.

use super::ReportOptions;
use super::data::{Data, cmp_keys, distinct};
use super::error::ReportError;
use super::figures::{HeatMap, Tongue};
use super::format::number;
use super::plots::per;
use super::plots::{Named, Plot};
use crate::biped::metric;
use crate::config::Config;
use crate::export::columns::{ColumnDoc, of_table};
use crate::export::{Column, Table};
use crate::sweep::ColumnKind;
use crate::sweep::store::Manifest;

/// The swept path of the pulse period.
pub const PERIOD: &str = "periodic_exo.period";
/// The swept path of the pulse magnitude.
pub const MAGNITUDE: &str = "periodic_exo.magnitude";
/// The lock threshold's configuration path.
pub const LOCK_THRESHOLD: &str = "analysis.lock_threshold";
/// The lock window's configuration path.
pub const LOCK_WINDOW: &str = "analysis.lock_window";
/// A period is in the band when at least this share of its replicates lock.
pub const BAND_SHARE: f64 = 0.5;

/// Where the lock threshold comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThresholdSource {
    /// `report --lock-threshold`.
    Option,
    /// The swept `analysis.lock_threshold` of each job.
    Swept,
    /// The base configuration's `analysis.lock_threshold`.
    Base,
}

impl ThresholdSource {
    /// How the metadata and `report.md` name it.
    pub fn describe(&self) -> &'static str {
        match self {
            ThresholdSource::Option => "report --lock-threshold",
            ThresholdSource::Swept => "the sweep's analysis.lock_threshold (swept)",
            ThresholdSource::Base => "the sweep's analysis.lock_threshold",
        }
    }
}

/// The jobs of one learner mode and magnitude at one tested period.
#[derive(Debug, Clone, PartialEq)]
pub struct AtPeriod {
    pub period: f64,
    /// Each job's `pulse_locking`; NaN where the job fell or failed.
    pub locking: Vec<f64>,
    /// Each job's `pulse_locked_fraction` (time spent locked); NaN where the job fell or failed.
    pub time_locked: Vec<f64>,
}

impl AtPeriod {
    pub fn jobs(&self) -> usize {
        self.locking.len()
    }

    /// The jobs that lock at `threshold` (NaN never does).
    pub fn locked(&self, threshold: f64) -> usize {
        self.locking.iter().filter(|&&v| v > threshold).count()
    }

    /// The share of the replicates that lock at `threshold`.
    pub fn share(&self, threshold: f64) -> f64 {
        if self.jobs() == 0 { 0.0 } else { self.locked(threshold) as f64 / self.jobs() as f64 }
    }
}

/// One row of the entrainment table: a magnitude in one learner mode, its
/// tested periods, and the band they give.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// The other swept paths and their values (the learner mode), in summary order.
    pub mode: Vec<(String, f64)>,
    pub magnitude: f64,
    pub threshold: f64,
    /// `analysis.lock_window` of these jobs (strides).
    pub window: f64,
    /// Sorted by period.
    pub periods: Vec<AtPeriod>,
}

impl Band {
    /// The same jobs judged at another threshold.
    pub fn at_threshold(&self, threshold: f64) -> Band {
        Band { threshold, ..self.clone() }
    }

    /// Whether tested period `k` is in the band.
    pub fn in_band(&self, k: usize) -> bool {
        self.periods[k].share(self.threshold) >= BAND_SHARE
    }

    fn band_indices(&self) -> Vec<usize> {
        (0..self.periods.len()).filter(|&k| self.in_band(k)).collect()
    }

    /// The lowest period of the band (None: no period is in the band).
    pub fn low(&self) -> Option<f64> {
        self.band_indices().first().map(|&k| self.periods[k].period)
    }

    pub fn high(&self) -> Option<f64> {
        self.band_indices().last().map(|&k| self.periods[k].period)
    }

    /// `high - low` (0 for a band of one tested period), rounded to 12
    /// decimals so that 3.73 − 3.71 reads 0.02.
    pub fn width(&self) -> Option<f64> {
        Some(((self.high()? - self.low()?) * 1e12).round() / 1e12)
    }

    /// How many tested periods are in the band.
    pub fn count(&self) -> usize {
        self.band_indices().len()
    }

    /// Whether every tested period between the band's edges is in it (None without a band).
    pub fn contiguous(&self) -> Option<bool> {
        let idx = self.band_indices();
        Some(idx.last()? - idx.first()? + 1 == idx.len())
    }

    /// The tested period just below the band, where fewer lock: the lower
    /// edge lies between it and [`Band::low`]. None without a band, or when
    /// the band reaches the lowest tested period.
    pub fn unlocked_below(&self) -> Option<f64> {
        let first = *self.band_indices().first()?;
        first.checked_sub(1).map(|k| self.periods[k].period)
    }

    /// The tested period just above the band (see [`Band::unlocked_below`]).
    pub fn unlocked_above(&self) -> Option<f64> {
        let last = *self.band_indices().last()?;
        self.periods.get(last + 1).map(|p| p.period)
    }

    /// The largest share of replicates locked at any period, and the
    /// (lowest) period where it is reached.
    pub fn max_share(&self) -> (f64, f64) {
        let mut best = (0.0, f64::NAN);
        for p in &self.periods {
            let s = p.share(self.threshold);
            if best.1.is_nan() || s > best.0 {
                best = (s, p.period);
            }
        }
        best
    }

    /// The mean time spent locked (`pulse_locked_fraction`) of the jobs that
    /// ended ok, at the periods in (`inside`) or outside the band; NaN without any.
    pub fn time_locked(&self, inside: bool) -> f64 {
        let vals: Vec<f64> = (0..self.periods.len())
            .filter(|&k| self.in_band(k) == inside)
            .flat_map(|k| self.periods[k].time_locked.iter().copied())
            .filter(|v| v.is_finite())
            .collect();
        if vals.is_empty() { f64::NAN } else { vals.iter().sum::<f64>() / vals.len() as f64 }
    }
}

/// The entrainment of a sweep with a pulse-period axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Entrainment {
    /// The pulse phase's label.
    pub phase: String,
    pub source: ThresholdSource,
    /// The paths of a learner mode, in summary order.
    pub mode_paths: Vec<String>,
    /// Those of them that are boolean settings.
    pub booleans: Vec<String>,
    /// Sorted by mode, then magnitude.
    pub bands: Vec<Band>,
}

impl Entrainment {
    /// A mode's values in words, `path = value` joined by commas (the last
    /// part of each path if `short`); "" without other swept paths.
    pub fn mode_label(&self, band: &Band, short: bool) -> String {
        let text = |(path, v): &(String, f64)| {
            let name = if short { super::plots::short(path) } else { path };
            let value = if self.booleans.contains(path) { (*v != 0.0).to_string() } else { number(*v) };
            format!("{name} = {value}")
        };
        band.mode.iter().map(text).collect::<Vec<_>>().join(", ")
    }

    /// The column of mode path `j` over `bands`: booleans as booleans.
    fn mode_column<'b>(&self, j: usize, bands: impl Iterator<Item = &'b Band>) -> Column {
        let v = bands.map(|b| b.mode[j].1);
        if self.booleans.contains(&self.mode_paths[j]) {
            Column::Bool(v.map(|x| x != 0.0).collect())
        } else {
            Column::F64(v.collect())
        }
    }

    /// The distinct values among the bands of `f`, in words, comma separated.
    fn values(&self, f: fn(&Band) -> f64) -> String {
        let mut v: Vec<f64> = self.bands.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.iter().map(|x| number(*x)).collect::<Vec<_>>().join(", ")
    }

    /// The table's key-value metadata: what "locked" and "band" mean here.
    pub fn metadata(&self) -> Vec<(String, String)> {
        let m = |k: &str, v: String| (format!("gaitsweep.{k}"), v);
        vec![
            m("lock_phase", self.phase.clone()),
            m("lock_threshold", self.values(|b| b.threshold)),
            m("lock_threshold_source", self.source.describe().into()),
            m("lock_window", self.values(|b| b.window)),
            m(
                "locked",
                format!(
                    "{} and are left out of the pulse_locked_fraction means; pulse_locked_fraction (the share of the \
                     phase's strides locked) is the summary's, at the sweep's own analysis.lock_threshold",
                    locks_when(&self.phase, "lock_threshold", "lock_window")
                ),
            ),
            m(
                "band",
                format!(
                    "the tested periods where at least {} of the replicates lock; band_low/band_high are the lowest \
                     and highest of them, null when none",
                    number(BAND_SHARE)
                ),
            ),
        ]
    }
}

/// What "locked" means (docs/model.md §8.3), worded once for `report.md`
/// and the table's metadata: `threshold` and `window` are numbers, or the
/// names of the settings when they differ between rows.
pub fn locks_when(phase: &str, threshold: &str, window: &str) -> String {
    format!(
        "a job locks when {phase}.pulse_locking (the phase-locking value of the pulse phase over the phase's last \
         {window} strides) exceeds {threshold}; jobs that fell or failed count as not locked"
    )
}

/// The drift a lock cannot tell from a lock, in pulse cycles per stride: a
/// phase drifting steadily by D cycles over the window has a phase-locking
/// value of sin(πD) / (πD), which exceeds `threshold` for D below the value
/// returned times `window` (bisection; for 0.95 over 50 strides, 0.0035).
pub fn drift_resolution(threshold: f64, window: f64) -> f64 {
    let plv = |d: f64| if d == 0.0 { 1.0 } else { (std::f64::consts::PI * d).sin() / (std::f64::consts::PI * d) };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if plv(mid) > threshold { lo = mid } else { hi = mid }
    }
    lo / window
}

/// No bands, and one learner-mode column of each kind a mode column has
/// (a number, `<mode column>`, and a boolean, `<mode switch>`): what the
/// tables' writers are run on to list their columns.
fn placeholder() -> Entrainment {
    Entrainment {
        phase: String::new(),
        source: ThresholdSource::Base,
        mode_paths: vec!["<mode column>".to_string(), "<mode switch>".to_string()],
        booleans: vec!["<mode switch>".to_string()],
        bands: Vec::new(),
    }
}

/// The columns of `entrainment.csv` and of `entrainment_periods.csv`
/// (their writers on no bands).
pub fn columns() -> [Vec<ColumnDoc>; 2] {
    let e = placeholder();
    [of_table(&table(&e)), of_table(&periods_table(&e))]
}

/// The entrainment table: one row per learner mode and magnitude.
pub fn table(e: &Entrainment) -> Table {
    let mut t = Table::default();
    let f64s = |f: &dyn Fn(&Band) -> f64| Column::F64(e.bands.iter().map(f).collect());
    let ints = |f: &dyn Fn(&Band) -> usize| Column::I64(e.bands.iter().map(|b| f(b) as i64).collect());
    let opt = |x: Option<f64>| x.unwrap_or(f64::NAN);
    for (j, path) in e.mode_paths.iter().enumerate() {
        t.push(path.clone(), e.mode_column(j, e.bands.iter()));
    }
    t.push(MAGNITUDE, f64s(&|b| b.magnitude));
    t.push("lock_threshold", f64s(&|b| b.threshold));
    t.push("lock_window", f64s(&|b| b.window));
    t.push("n_periods", ints(&|b| b.periods.len()));
    t.push("n_jobs", ints(&|b| b.periods.iter().map(AtPeriod::jobs).sum()));
    t.push("band_low", f64s(&|b| opt(b.low())));
    t.push("band_high", f64s(&|b| opt(b.high())));
    t.push("band_width", f64s(&|b| opt(b.width())));
    t.push("band_periods", ints(&Band::count));
    t.push("band_contiguous", Column::OptBool(e.bands.iter().map(Band::contiguous).collect()));
    t.push("unlocked_below", f64s(&|b| opt(b.unlocked_below())));
    t.push("unlocked_above", f64s(&|b| opt(b.unlocked_above())));
    t.push("locked_fraction_max", f64s(&|b| b.max_share().0));
    t.push("locked_fraction_max_period", f64s(&|b| b.max_share().1));
    t.push("pulse_locked_fraction_in_band", f64s(&|b| b.time_locked(true)));
    t.push("pulse_locked_fraction_outside_band", f64s(&|b| b.time_locked(false)));
    t
}

/// The tested periods of every row: jobs, jobs locked, the share locked,
/// whether the period is in the band, and the mean pulse locking and time
/// locked of the jobs that ended ok (what the tongue figure draws).
pub fn periods_table(e: &Entrainment) -> Table {
    let rows: Vec<(&Band, usize)> = e.bands.iter().flat_map(|b| (0..b.periods.len()).map(move |k| (b, k))).collect();
    let f64s =
        |f: &dyn Fn(&Band, &AtPeriod) -> f64| Column::F64(rows.iter().map(|(b, k)| f(b, &b.periods[*k])).collect());
    let mean = |v: &[f64]| super::stats::mean_ci(v.iter().copied()).mean;
    let mut t = Table::default();
    for (j, path) in e.mode_paths.iter().enumerate() {
        t.push(path.clone(), e.mode_column(j, rows.iter().map(|(b, _)| *b)));
    }
    t.push(MAGNITUDE, f64s(&|b, _| b.magnitude));
    t.push(PERIOD, f64s(&|_, p| p.period));
    t.push("lock_threshold", f64s(&|b, _| b.threshold));
    t.push("n_jobs", Column::I64(rows.iter().map(|(b, k)| b.periods[*k].jobs() as i64).collect()));
    t.push("n_locked", Column::I64(rows.iter().map(|(b, k)| b.periods[*k].locked(b.threshold) as i64).collect()));
    t.push("locked_fraction", f64s(&|b, p| p.share(b.threshold)));
    t.push("in_band", Column::Bool(rows.iter().map(|(b, k)| b.in_band(*k)).collect()));
    t.push("pulse_locking.mean", f64s(&|_, p| mean(&p.locking)));
    t.push("pulse_locked_fraction.mean", f64s(&|_, p| mean(&p.time_locked)));
    t
}

/// The Arnold tongue: per learner mode, the share of replicates locked
/// over period (columns) and magnitude (rows), on one colour scale 0..1;
/// a period or magnitude a mode did not test is a hatched cell.
pub fn tongue_figure(e: &Entrainment) -> Named {
    let mut panels = Vec::new();
    for mode in distinct(e.bands.iter().map(|b| b.mode.iter().map(|m| m.1).collect()).collect()) {
        let rows: Vec<&Band> =
            e.bands.iter().filter(|b| b.mode.iter().map(|m| m.1).collect::<Vec<_>>() == mode).collect();
        let mut periods: Vec<f64> = rows.iter().flat_map(|b| b.periods.iter().map(|p| p.period)).collect();
        periods.sort_by(f64::total_cmp);
        periods.dedup();
        let share = |b: &Band, p: f64| {
            b.periods.iter().find(|a| a.period.total_cmp(&p).is_eq()).map_or(f64::NAN, |a| a.share(b.threshold))
        };
        let hover = |b: &Band, p: f64| {
            let at = format!("period = {}, magnitude = {}", number(p), number(b.magnitude));
            match b.periods.iter().find(|a| a.period.total_cmp(&p).is_eq()) {
                Some(a) => format!("{at}: {} of {} replicates locked", a.locked(b.threshold), a.jobs()),
                None => format!("{at}: not tested"),
            }
        };
        let label = e.mode_label(rows[0], true);
        panels.push(HeatMap {
            hover: Some(rows.iter().map(|b| periods.iter().map(|&p| hover(b, p)).collect()).collect()),
            title: if label.is_empty() { "learner as configured".into() } else { label },
            x_label: "pulse period (model time)".into(),
            y_label: "pulse magnitude".into(),
            z_label: String::new(),
            z: rows.iter().map(|b| periods.iter().map(|&p| share(b, p)).collect()).collect(),
            x_values: periods,
            y_values: rows.iter().map(|b| b.magnitude).collect(),
            ..Default::default()
        });
    }
    let b0 = &e.bands[0];
    let title = if e.bands.iter().all(|b| b.threshold == b0.threshold && b.window == b0.window) {
        format!(
            "Entrainment: share of replicates locked ({}.pulse_locking > {} over the last {} strides)",
            e.phase,
            number(b0.threshold),
            number(b0.window)
        )
    } else {
        format!("Entrainment: share of replicates locked ({}.pulse_locking > each panel's lock_threshold)", e.phase)
    };
    let jobs: Vec<usize> = e.bands.iter().flat_map(|b| b.periods.iter().map(|p| p.jobs())).collect();
    let (lo, hi) = (jobs.iter().min().copied().unwrap_or(0), jobs.iter().max().copied().unwrap_or(0));
    let per_cell = if lo == hi { lo.to_string() } else { format!("{lo}–{hi}") };
    let footnote =
        format!("share of the {per_cell} replicates of each cell locked; {} jobs in all", jobs.iter().sum::<usize>());
    let tongue = Tongue { title, z_label: "share of replicates locked".into(), z_range: (0.0, 1.0), panels, footnote };
    Named::new("entrainment_tongue".into(), "Entrainment", Plot::Tongue(tongue), per(jobs, "jobs", "cell"))
}

/// The pulse phase: the last phase whose `pulse_locking` column has a value.
fn pulse_phase(data: &Data, manifest: &Manifest) -> Option<String> {
    let suffix = format!(".{}", metric::PULSE_LOCKING);
    (manifest.schema.iter().rev())
        .filter_map(|c| c.name.strip_suffix(&suffix))
        .find(|phase| data.col(&format!("{phase}{suffix}")).iter().any(|v| v.is_finite()))
        .map(str::to_string)
}

/// Each job's value of `path`: swept, or the base configuration's.
fn per_job(data: &Data, base: &Config, path: &str) -> Vec<f64> {
    if data.swept.iter().any(|c| c == path) {
        return data.col(path);
    }
    let v = base.get(path).and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
    vec![v.unwrap_or(f64::NAN); data.rows]
}

/// The entrainment bands of the sweep, or None (with a note where useful)
/// without a pulse-period axis or a phase where the pulse acts.
pub fn compute(
    data: &Data,
    manifest: &Manifest,
    opts: &ReportOptions,
    notes: &mut Vec<String>,
) -> Result<Option<Entrainment>, ReportError> {
    if let Some(t) = opts.lock_threshold
        && !(t > 0.0 && t < 1.0)
    {
        return Err(ReportError::LockThreshold(t));
    }
    if !data.swept.iter().any(|c| c == PERIOD) {
        if let Some(t) = opts.lock_threshold {
            return Err(ReportError::NoPeriodAxis { threshold: t, swept: data.swept.clone() });
        }
        return Ok(None);
    }
    let Some(phase) = pulse_phase(data, manifest) else {
        notes.push(format!(
            "{PERIOD} is swept but no phase has a pulse_locking value (the pulse acts nowhere): no entrainment band"
        ));
        return Ok(None);
    };
    let base: Config =
        crate::biped::variants::base_of_description(&manifest.base_config).map_err(|e| ReportError::BaseConfig(e.0))?;
    let source = match opts.lock_threshold {
        Some(_) => ThresholdSource::Option,
        None if data.swept.iter().any(|c| c == LOCK_THRESHOLD) => ThresholdSource::Swept,
        None => ThresholdSource::Base,
    };
    let threshold = opts.lock_threshold.map_or_else(|| per_job(data, &base, LOCK_THRESHOLD), |t| vec![t; data.rows]);
    let window = per_job(data, &base, LOCK_WINDOW);
    let magnitude = per_job(data, &base, MAGNITUDE);
    let locking = data.ok_only(data.col(&format!("{phase}.{}", metric::PULSE_LOCKING)));
    let time_locked = data.ok_only(data.col(&format!("{phase}.{}", metric::PULSE_LOCKED_FRACTION)));
    let period = data.col(PERIOD);

    let is_axis = |c: &str| c == PERIOD || c == MAGNITUDE;
    let mode_paths: Vec<String> = data.swept.iter().filter(|c| !is_axis(c)).cloned().collect();
    let key = |i: usize| {
        let mut k = data.key(i, &is_axis);
        k.push(magnitude[i]);
        k
    };
    let mut bands = Vec::new();
    for g in distinct((0..data.rows).map(key).collect()) {
        let rows: Vec<usize> = (0..data.rows).filter(|&i| cmp_keys(&key(i), &g).is_eq()).collect();
        let mut periods: Vec<f64> = rows.iter().map(|&i| period[i]).collect();
        periods.sort_by(f64::total_cmp);
        periods.dedup();
        let at = |p: f64| {
            let of = rows.iter().filter(|&&i| period[i].total_cmp(&p).is_eq());
            AtPeriod {
                period: p,
                locking: of.clone().map(|&i| locking[i]).collect(),
                time_locked: of.map(|&i| time_locked[i]).collect(),
            }
        };
        bands.push(Band {
            mode: mode_paths.iter().cloned().zip(g.iter().copied()).collect(),
            magnitude: g[g.len() - 1],
            threshold: threshold[rows[0]],
            window: window[rows[0]],
            periods: periods.into_iter().map(at).collect(),
        });
    }
    let booleans = (mode_paths.iter())
        .filter(|p| manifest.schema.iter().any(|c| c.name == **p && c.kind == ColumnKind::Bool))
        .cloned()
        .collect();
    Ok(Some(Entrainment { phase, source, mode_paths, booleans, bands }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band(shares: &[(f64, &[f64])]) -> Band {
        Band {
            mode: Vec::new(),
            magnitude: 0.05,
            threshold: 0.95,
            window: 50.0,
            periods: (shares.iter())
                .map(|(p, l)| AtPeriod { period: *p, locking: l.to_vec(), time_locked: l.to_vec() })
                .collect(),
        }
    }

    #[test]
    fn the_band_holds_the_periods_where_half_of_the_replicates_lock() {
        let b = band(&[
            (3.70, &[0.2, 0.3]),
            (3.71, &[0.99, 0.2]),
            (3.72, &[0.99, 0.98]),
            (3.73, &[0.96, f64::NAN]),
            (3.74, &[0.5, 0.94]),
        ]);
        assert_eq!((b.low(), b.high(), b.count(), b.contiguous()), (Some(3.71), Some(3.73), 3, Some(true)));
        assert!((b.width().unwrap() - 0.02).abs() < 1e-12);
        assert_eq!((b.unlocked_below(), b.unlocked_above()), (Some(3.70), Some(3.74)));
        assert_eq!(b.max_share(), (1.0, 3.72));
        // Time locked: 0.99, 0.2, 0.99, 0.98, 0.96 inside (the NaN left out).
        assert!((b.time_locked(true) - 4.12 / 5.0).abs() < 1e-12);
        assert!((b.time_locked(false) - 1.94 / 4.0).abs() < 1e-12);
        // Above 0.97, 3.73 (0.96) drops out; 3.71 keeps its one lock of two, half.
        let s = b.at_threshold(0.97);
        assert_eq!((s.low(), s.high(), s.count()), (Some(3.71), Some(3.72), 2));
    }

    #[test]
    fn holes_edges_and_no_band() {
        let b = band(&[(1.0, &[0.99]), (2.0, &[0.1]), (3.0, &[0.99])]);
        assert_eq!((b.low(), b.high(), b.count(), b.contiguous()), (Some(1.0), Some(3.0), 2, Some(false)));
        assert_eq!((b.unlocked_below(), b.unlocked_above()), (None, None));
        let none = band(&[(1.0, &[0.1, 0.99, 0.2]), (2.0, &[0.1, 0.2, 0.3])]);
        assert_eq!((none.low(), none.width(), none.count(), none.contiguous()), (None, None, 0, None));
        assert_eq!((none.unlocked_below(), none.unlocked_above()), (None, None));
        assert_eq!(none.max_share(), (1.0 / 3.0, 1.0));
        assert!(none.time_locked(true).is_nan());
        let zero = band(&[(1.0, &[0.1]), (2.0, &[0.2])]);
        assert_eq!(zero.max_share(), (0.0, 1.0));
    }
}
