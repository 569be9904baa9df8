//! `gaitsweep report DIR` (docs/model.md §14): statistics and figures from a
//! sweep's summary and traces: per-cell means with 95 % confidence
//! intervals, learning relative to the noise-free cell, the unresolved-noise
//! level (docs/model.md §6) at which learning halves, and figures (SVG and PNG);
//! on a sweep over the periodic pulse's period, the entrainment band
//! (docs/model.md §7.2) and its Arnold tongue.
//!
//! By concern: [`data`] reads the summary and finds the axes (every option is
//! checked there), [`measures`] gives learning per job, [`aggregate`] the
//! per-cell table, [`breakdown`] the half-learning levels, [`entrainment`]
//! the bands of locking to the pulse, [`plots`] and
//! [`curves`] choose the figures, [`convergence`] times the approach to the
//! steady-state optimum in the split, [`notes`] words `report.md`, [`output`]
//! writes it all, [`format`] writes every number, [`figures`] draws.
//! Everything is computed before the first file is written.

pub mod aggregate;
pub mod breakdown;
pub mod convergence;
pub mod curves;
pub mod data;
pub mod entrainment;
pub mod error;
pub mod figures;
pub mod format;
pub mod measures;
pub mod names;
pub mod notes;
pub mod output;
pub mod plots;
pub mod select;
pub mod sensitivity;
pub mod stats;
pub mod stream;

use std::path::{Path, PathBuf};

pub use breakdown::{Breakdown, Status, Unmeasurable};
pub use error::ReportError;
pub use measures::MEASURES;

use data::{Data, SweepAxes};
use output::Output;
pub use plots::MAX_PANELS;
use plots::{Named, Plot};

/// Options of `gaitsweep report`.
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// The swept path (or `path/of` multiplier column) that is the
    /// unresolved noise; by default the first swept `noise.*` axis that
    /// includes 0.
    pub noise: Option<String>,
    /// The learning-rate axis (default `learner.learning_rate`).
    pub rate: Option<String>,
    /// Cells for the learning curves: swept column = value conditions (all
    /// must hold); by default replicate 0 without and with the most noise.
    pub curves: Vec<(String, f64)>,
    /// The pulse-locking value above which a job counts as locked to the
    /// periodic pulse; by default the sweep's `analysis.lock_threshold`.
    pub lock_threshold: Option<f64>,
    /// `--where`: swept column = value (or a list: any of its values); the
    /// panels drawn are those whose values pass every condition ([`select`]).
    pub wheres: Vec<(String, toml::Value)>,
    /// A design's report: the measures whose sensitivity indices it gives
    /// (summary columns, or `sla` / `fell`); by default
    /// [`sensitivity::measures`]' set.
    pub measures: Vec<String>,
}

impl ReportOptions {
    /// The first option given that only a grid's report takes.
    pub fn grid_option(&self) -> Option<&'static str> {
        [
            (self.noise.is_some(), "--noise"),
            (self.rate.is_some(), "--rate"),
            (!self.curves.is_empty(), "--curve"),
            (!self.wheres.is_empty(), "--where"),
            (self.lock_threshold.is_some(), "--lock-threshold"),
        ]
        .into_iter()
        .find_map(|(given, name)| given.then_some(name))
    }
}

/// What a report produced.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// The tables and figures written (not `report.md`).
    pub files: Vec<PathBuf>,
    pub breakdown: Vec<Breakdown>,
    pub noise_axis: Option<String>,
    /// The entrainment bands, on a sweep over the pulse period.
    pub entrainment: Option<entrainment::Entrainment>,
    pub notes: Vec<String>,
    /// The names of swept columns that hold names ([`data::Labels`]).
    pub labels: data::Labels,
    /// A design's indices, in words (the table is `report/sensitivity.*`).
    pub sensitivity: Option<sensitivity::Sensitivity>,
    /// The figures drawn, in the index's order.
    pub figures: Vec<FigureEntry>,
    /// The panels not drawn (beyond [`plots::MAX_PANELS`]), by their names and values.
    pub left_out: Vec<String>,
}

/// A figure in the report's index.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureEntry {
    /// The file name without extension (`figures/STEM.svg`, `.png`).
    pub stem: String,
    pub group: &'static str,
    pub caption: String,
    pub counts: String,
}

impl FigureEntry {
    fn of(fig: &Named) -> FigureEntry {
        FigureEntry {
            stem: fig.name.clone(),
            group: fig.group,
            caption: fig.caption.clone(),
            counts: fig.counts.clone(),
        }
    }
}

/// Builds the report of the sweep in `dir` into `dir/report/`.
pub fn report(dir: &Path, opts: &ReportOptions) -> Result<Report, ReportError> {
    if dir.join("manifest.json").symlink_metadata().is_ok() {
        // A sweep folder holds only gaitsweep's files, none of them a FIFO or a link: refused before anything is read.
        crate::sweep::store::Store::new(dir).listing().map_err(ReportError::Folder)?;
    }
    if let Some(manifest) = crate::sweep::store::Store::new(dir).read_manifest().ok().flatten()
        && let Some((spec, design)) = sensitivity::design_of(&manifest)?
    {
        return sensitivity::report(dir, &manifest, &spec, &design, opts);
    }
    if !opts.measures.is_empty() {
        return Err(ReportError::MeasureOnGrid { dir: dir.to_path_buf() });
    }
    let (data, manifest) = Data::load(dir)?;
    let axes = SweepAxes::discover(&data, opts)?;
    let mut notes = Vec::new();
    let entrainment = entrainment::compute(&data, &manifest, opts, &mut notes)?;

    let absolute = match measures::split_phase(&manifest.schema) {
        Some(split) => measures::absolute(&data, &split),
        None => {
            notes.push("the protocol has no split phase: no learning measures, no breakdown".into());
            Vec::new()
        }
    };
    let (relative, zero_cells) = measures::relative(&data, &axes, &absolute);
    match &axes.noise {
        Some(n) if zero_cells == 0 && !absolute.is_empty() => {
            notes.push(format!("no cell has {n} = 0: learning cannot be normalised"));
        }
        Some(_) => {}
        None => notes.push("no unresolved-noise axis (a swept noise.* path including 0): no breakdown".into()),
    }
    let aggregate = aggregate::table(&data, &manifest, &absolute, &relative);
    if !axes.selection.is_empty() {
        notes.push(format!(
            "--where {}: the figures draw the chosen panels; the tables hold every cell",
            axes.selection.words(&data.labels)
        ));
    }
    let mut figures: Vec<Named> = Vec::new();
    let mut left_out = Vec::new();
    let mut breakdown = None;
    if axes.noise.is_some() {
        let (rows, curves) = breakdown::compute(&data, &axes, &absolute, &relative);
        figures.extend(plots::breakdown_figures(&curves, &axes, &rows, &data, &mut notes, &mut left_out));
        breakdown = Some((breakdown::table(&rows, &curves.group_names, &data.labels), rows));
    }
    if let Some(e) = &entrainment {
        figures.push(entrainment::tongue_figure(e));
    }
    if let Some(curves) = curves::learning_curves(&data, &manifest, &axes, &opts.curves, &mut notes)? {
        let counts = "one job (one replicate's trace) per curve".into();
        figures.push(Named::new("learning_curves".into(), "Learning curves", Plot::Curves(curves), counts));
    }
    let mut convergence = convergence::compute(&data, &manifest, &axes.selection, &mut notes)?;
    if let Some(c) = &mut convergence {
        figures.append(&mut c.figures);
        left_out.append(&mut c.left_out);
    }

    // Everything is known: write.
    let out = Output::new(dir, &manifest);
    let mut rep = Report {
        noise_axis: axes.noise.clone(),
        notes,
        labels: data.labels.clone(),
        figures: figures.iter().map(FigureEntry::of).collect(),
        left_out,
        ..Report::default()
    };
    rep.files.extend(out.table("aggregate", &aggregate)?);
    if let Some(e) = entrainment {
        let meta = e.metadata();
        rep.files.extend(out.table_with("entrainment", &entrainment::table(&e), &meta)?);
        rep.files.extend(out.table_with("entrainment_periods", &entrainment::periods_table(&e), &meta)?);
        rep.entrainment = Some(e);
    }
    if let Some((table, rows)) = breakdown {
        rep.files.extend(out.table("breakdown", &table)?);
        rep.breakdown = rows;
    }
    if let Some(c) = &convergence {
        rep.files.extend(out.table("convergence", &c.table)?);
    }
    for fig in &figures {
        rep.files.extend(out.figure(fig)?);
    }
    out.notes(&notes::markdown(&rep))?;
    rep.files = rep.files.iter().map(|p| out.published(p)).collect();
    out.publish()?;
    Ok(rep)
}
