//! `gaitsweep report` of a sweep with a `[design]`: global sensitivity
//! indices of chosen summary measures (`crate::sensitivity`, SALib 1.6's
//! estimators), per cell of the grid the design sits in.
//!
//! The output of a design row is the mean of its replicates: jobs that fell
//! are left out of it and counted (`replicates_fallen`), as are jobs that
//! failed (`replicates_failed`) and jobs whose measure is undefined
//! (`replicates_undefined`); a row none of whose replicates gives a value
//! has no output, and the sample (Sobol': its block of rows) or trajectory
//! (Morris) it belongs to is left out of the indices and counted
//! (`samples_dropped`, `trajectories_dropped`). The measure `fell` is the
//! share of a row's replicates that fell (failed jobs left out): the
//! breakdown as a probability. The bootstrap of the confidence half-widths
//! is seeded from the sweep's master seed.
//!
//! The summary is read as a stream of record batches, only the columns the
//! analysis needs: what is held is one sum and one count per design row and
//! measure (and cell), never the table. Latin hypercube and random designs
//! get no indices here (SALib analyses them with other methods: delta
//! moments, RBD-FAST, PAWN, HDMR): their report says so, and their summary
//! is the input those methods take.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use super::error::ReportError;
use super::format::number;
use super::names::Value as NameValue;
use super::plots::{MAX_PANELS, Named, Panels, Plot};
use super::{Report, ReportOptions};
use crate::biped::{metric, phase_column};
use crate::design::spec::Built;
use crate::design::{DesignSpec, Kind};
use crate::export::columns::ColumnDoc;
use crate::export::{Column, Table};
use crate::sensitivity::{Bootstrap, MorrisOutputs, MorrisTable, SobolOutputs, SobolTable, Trajectories};
use crate::sweep::ColumnKind;
use crate::sweep::design::DESIGN_ROW;
use crate::sweep::spec::{Factor, SweepSpec};
use crate::sweep::store::Manifest;

/// The measure of learning: the change of step length asymmetry over the
/// first split phase (`<split>.sla_late - <split>.sla_early`), as the grid's
/// report and `locate` name it.
pub const SLA: &str = "sla";
/// The measure of falls: the share of a design row's replicates that fell.
pub const FELL: &str = "fell";

/// One measure: its name in the table, and what it reads.
#[derive(Debug, Clone, PartialEq)]
pub enum Measure {
    /// A numeric column of the summary.
    Column(String),
    /// `late - early` of two columns ([`SLA`]).
    Difference { name: String, late: String, early: String },
    /// Whether the job fell ([`FELL`]).
    Fell,
}

impl Measure {
    pub fn name(&self) -> &str {
        match self {
            Measure::Column(c) => c,
            Measure::Difference { name, .. } => name,
            Measure::Fell => FELL,
        }
    }

    /// What it is, in words (for the table's metadata and `report.md`).
    pub fn definition(&self) -> String {
        match self {
            Measure::Column(c) => format!("the summary column {c}"),
            Measure::Difference { late, early, .. } => format!("{late} - {early}"),
            Measure::Fell => "the share of a design row's replicates that fell".into(),
        }
    }

    fn columns(&self) -> Vec<&str> {
        match self {
            Measure::Column(c) => vec![c],
            Measure::Difference { late, early, .. } => vec![late, early],
            Measure::Fell => vec![],
        }
    }
}

/// The measures of `opts` (by default: the split's change of step length
/// asymmetry, the first after-effect and the split's energy reduction,
/// those the protocol has), each checked against the summary's columns.
pub fn measures(manifest: &Manifest, asked: &[String]) -> Result<Vec<Measure>, ReportError> {
    let results = super::data::Data::metrics(manifest);
    let numeric = |c: &str| {
        manifest.schema.iter().any(|s| s.name == c && s.kind != ColumnKind::Str && results.iter().any(|r| r == c))
    };
    let split = super::measures::split_phase(&manifest.schema);
    let sla = || {
        let split = split.clone()?;
        let (late, early) = (phase_column(&split, metric::SLA_LATE), phase_column(&split, metric::SLA_EARLY));
        Some(Measure::Difference { name: SLA.into(), late, early })
    };
    if asked.is_empty() {
        let aftereffect = results.iter().find(|c| c.ends_with(&format!(".{}", metric::SLA_AFTEREFFECT)));
        let reduction = split.as_ref().map(|s| phase_column(s, metric::ENERGY_REDUCTION)).filter(|c| numeric(c));
        let list: Vec<Measure> = sla()
            .into_iter()
            .chain(aftereffect.map(|c| Measure::Column(c.clone())))
            .chain(reduction.map(Measure::Column))
            .collect();
        if list.is_empty() {
            return Err(ReportError::NoDefaultMeasure);
        }
        return Ok(list);
    }
    let mut out: Vec<Measure> = Vec::new();
    for a in asked {
        let m = match a.as_str() {
            SLA => sla().ok_or_else(|| ReportError::NoSplitPhase)?,
            FELL => Measure::Fell,
            c if numeric(c) => Measure::Column(c.to_string()),
            c => {
                let nearest = crate::diagnostics::nearest(c, results.iter().map(String::as_str)).map(str::to_string);
                return Err(ReportError::UnknownMeasure { column: c.to_string(), nearest });
            }
        };
        if !out.contains(&m) {
            out.push(m);
        }
    }
    Ok(out)
}

/// The sweep's stored spec (with its stored `--set`s) and its design, if
/// it has one.
pub fn design_of(manifest: &Manifest) -> Result<Option<(SweepSpec, DesignSpec)>, ReportError> {
    let stored = |e: String| ReportError::StoredSpec(e);
    let mut spec = crate::sweep::spec::parse(&manifest.spec, &manifest.spec_path).map_err(|e| stored(e.to_string()))?;
    crate::sweep::spec::apply_overrides(&mut spec, &manifest.overrides).map_err(|e| stored(e.to_string()))?;
    let design = crate::sweep::design::design_of(&spec).map_err(|e| stored(e.to_string()))?;
    Ok(design.map(|d| (spec, d)))
}

/// A grid cell's key columns, and where each value stands in its axis.
struct Grid {
    /// The summary column of each axis (`path`, or `path/of` for multiples).
    columns: Vec<String>,
    factors: Vec<Factor>,
}

impl Grid {
    fn of(spec: &SweepSpec) -> Result<Grid, ReportError> {
        let factors = crate::sweep::spec::factors(spec).map_err(|e| ReportError::StoredSpec(e.to_string()))?;
        let columns = (factors.iter().flat_map(|f| &f.axes))
            .map(|a| a.multiples_of.as_ref().map_or_else(|| a.path.clone(), |of| format!("{}/{of}", a.path)))
            .collect();
        Ok(Grid { columns, factors })
    }

    /// The place of a cell's values in the axes (for the cells' order).
    fn order(&self, key: &[Value]) -> Vec<usize> {
        let axes = self.factors.iter().flat_map(|f| &f.axes);
        axes.zip(key).map(|(a, v)| a.values.iter().position(|w| v.is(w)).unwrap_or(usize::MAX)).collect()
    }
}

/// A value of a cell's key column.
#[derive(Debug, Clone, PartialEq, PartialOrd)]
enum Value {
    Number(f64),
    Text(String),
}

impl Value {
    fn is(&self, axis: &toml::Value) -> bool {
        match (self, axis) {
            (Value::Text(t), toml::Value::String(s)) => t == s,
            (Value::Number(x), v) => match v {
                toml::Value::Float(f) => {
                    crate::sweep::spec::same_value(&toml::Value::Float(*x), &toml::Value::Float(*f))
                }
                toml::Value::Integer(i) => *x == *i as f64,
                toml::Value::Boolean(b) => *x == f64::from(u8::from(*b)),
                _ => false,
            },
            _ => false,
        }
    }

    fn cell(&self) -> Column {
        match self {
            Value::Number(x) => Column::F64(vec![*x]),
            Value::Text(t) => Column::Str(vec![t.clone()]),
        }
    }
}

/// What one grid cell's jobs gave: per measure, a sum and a count per
/// design row, and the counts of what was left out.
struct Sums {
    sums: Vec<Vec<f64>>,
    counts: Vec<Vec<u32>>,
    undefined: Vec<u64>,
    fallen: u64,
    failed: u64,
}

impl Sums {
    fn new(measures: usize, rows: usize) -> Sums {
        Sums {
            sums: vec![vec![0.0; rows]; measures],
            counts: vec![vec![0; rows]; measures],
            undefined: vec![0; measures],
            fallen: 0,
            failed: 0,
        }
    }

    /// Design row `row`'s output of measure `m`: the mean of its values.
    fn output(&self, m: usize, row: usize) -> f64 {
        match self.counts[m][row] {
            0 => f64::NAN,
            n => self.sums[m][row] / f64::from(n),
        }
    }
}

/// The grid cells (by their places in the axes): each one's values and sums.
type Cells = BTreeMap<Vec<usize>, (Vec<Value>, Sums)>;

/// The summary's rows, read as a stream, summed by grid cell and design row.
fn accumulate(path: &Path, measures: &[Measure], grid: &Grid, rows: usize) -> Result<Cells, ReportError> {
    let mut wanted: Vec<String> = vec![DESIGN_ROW.into(), "status".into()];
    wanted.extend(grid.columns.iter().cloned());
    for m in measures {
        wanted.extend(m.columns().iter().map(|c| c.to_string()));
    }
    let mut cells = Cells::new();
    let unreadable = |source: std::io::Error| ReportError::Unreadable { path: path.to_path_buf(), source };
    super::stream::batches(path, &wanted, |batch| {
        let (design_row, status) = (&batch[0], &batch[1]);
        let key_cols = &batch[2..2 + grid.columns.len()];
        let mut at = 2 + grid.columns.len();
        let measure_cols: Vec<&[super::stream::Values]> = measures
            .iter()
            .map(|m| {
                let n = m.columns().len();
                let cols = &batch[at..at + n];
                at += n;
                cols
            })
            .collect();
        for i in 0..design_row.len() {
            let row = design_row.number(i);
            if !(row >= 0.0 && (row as usize) < rows && row.fract() == 0.0) {
                return Err(std::io::Error::other(format!(
                    "a job's {DESIGN_ROW} is {}, outside the design's {rows} rows",
                    number(row)
                )));
            }
            let row = row as usize;
            let key: Vec<Value> =
                key_cols.iter().map(|c| c.text(i).map_or_else(|| Value::Number(c.number(i)), Value::Text)).collect();
            let order = grid.order(&key);
            let (_, sums) = cells.entry(order).or_insert_with(|| (key, Sums::new(measures.len(), rows)));
            let status = status.text(i).unwrap_or_default();
            match status.as_str() {
                "ok" | "fell" => {}
                _ => {
                    sums.failed += 1;
                    continue;
                }
            }
            let fell = status == "fell";
            sums.fallen += u64::from(fell);
            for (m, (measure, cols)) in measures.iter().zip(&measure_cols).enumerate() {
                let value = match measure {
                    Measure::Fell => f64::from(u8::from(fell)),
                    _ if fell => continue,
                    Measure::Column(_) => cols[0].number(i),
                    Measure::Difference { .. } => cols[0].number(i) - cols[1].number(i),
                };
                if value.is_finite() {
                    sums.sums[m][row] += value;
                    sums.counts[m][row] += 1;
                } else {
                    sums.undefined[m] += 1;
                }
            }
        }
        Ok(())
    })
    .map_err(unreadable)?;
    Ok(cells)
}

/// What the command line says of a sensitivity report.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    pub design: String,
    pub measures: Vec<ResultWords>,
}

/// One measure's indices in one cell: the table, or why there is none.
enum Indices {
    Sobol(SobolTable),
    Morris(MorrisTable),
    /// Why there are none, and the samples (trajectories) complete and left out.
    None(String, [usize; 2]),
}

/// The sensitivity report of a design folder.
pub fn report(
    dir: &Path,
    manifest: &Manifest,
    spec: &SweepSpec,
    design: &DesignSpec,
    opts: &ReportOptions,
) -> Result<Report, ReportError> {
    if let Some(option) = opts.grid_option() {
        return Err(ReportError::GridOption { option, dir: dir.to_path_buf() });
    }
    let store = crate::sweep::store::Store::new(dir);
    let path = store.summary_path();
    if !path.exists() {
        return Err(ReportError::NoSummary(dir.into()));
    }
    let measures = measures(manifest, &opts.measures)?;
    let built = design.build(spec.seed).map_err(|e| ReportError::StoredSpec(e.to_string()))?;
    let rows = design.rows();
    let grid = Grid::of(spec)?;
    let mut notes = Vec::new();
    let cells = match built {
        Built::Sample(_) => {
            notes.push(format!(
                "a {} design: gaitsweep computes Sobol' indices of Sobol' designs and Morris measures of Morris \
                 designs; the summary of this one is the input of SALib's delta, RBD-FAST, PAWN or HDMR methods",
                design.kind.name()
            ));
            BTreeMap::new()
        }
        _ => accumulate(&path, &measures, &grid, rows)?,
    };
    if cells.is_empty() && !matches!(built, Built::Sample(_)) {
        return Err(ReportError::EmptySummary(dir.into()));
    }
    let bootstrap = Bootstrap::new(spec.seed);
    let trajectories = match &built {
        Built::Morris(m) => Some(Arc::new(Trajectories::of(m))),
        _ => None,
    };
    let mut results = Vec::new();
    for (key, sums) in cells.values() {
        for (m, measure) in measures.iter().enumerate() {
            let indices = analyse(&built, trajectories.as_ref(), sums, m, rows, &bootstrap);
            if let Indices::None(why, _) = &indices {
                notes.push(format!("{}{}: no indices: {why}", measure.name(), cell_words(&grid, key)));
            }
            results.push((key, sums, m, indices));
        }
    }
    let names: Vec<String> = design.problem.parameters.iter().map(|p| p.name.clone()).collect();
    let table = table(&grid, &names, &measures, &results);
    let words = results_words(&grid, &names, &measures, &results);
    let (figures, left_out) = figures(&built, &names, &measures, &grid, &results, &words, &mut notes);
    let out = super::output::Output::new(dir, manifest);
    let mut rep =
        Report { notes, figures: figures.iter().map(super::FigureEntry::of).collect(), left_out, ..Report::default() };
    if !matches!(built, Built::Sample(_)) {
        let meta = metadata(design, &measures, &bootstrap);
        rep.files.extend(out.table_with("sensitivity", &table, &meta)?);
    }
    for fig in &figures {
        rep.files.extend(out.figure(fig)?);
    }
    let text = super::notes::sensitivity_markdown(&describe(design), &measures, &words, &rep);
    out.notes(&text)?;
    rep.files = rep.files.iter().map(|p| out.published(p)).collect();
    rep.sensitivity = Some(Sensitivity { measures: words, design: describe(design) });
    out.publish()?;
    Ok(rep)
}

/// The indices of measure `m` from one cell's sums.
fn analyse(
    built: &Built,
    trajectories: Option<&Arc<Trajectories>>,
    sums: &Sums,
    m: usize,
    rows: usize,
    bootstrap: &Bootstrap,
) -> Indices {
    let result = match (built, trajectories) {
        (Built::Saltelli(s), _) => {
            let mut o = SobolOutputs::new(s);
            (0..rows)
                .try_for_each(|r| o.set(r, sums.output(m, r)))
                .and_then(|()| o.analyze(bootstrap))
                .map(Indices::Sobol)
        }
        (Built::Morris(_), Some(t)) => {
            let mut o = MorrisOutputs::new(t.clone());
            (0..rows)
                .try_for_each(|r| o.set(r, sums.output(m, r)))
                .and_then(|()| o.analyze(bootstrap))
                .map(Indices::Morris)
        }
        _ => return Indices::None("this design has no index method here".into(), [0, 0]),
    };
    result.unwrap_or_else(|e| {
        let units = match e {
            crate::sensitivity::AnalysisError::TooFewComplete { complete, total, .. } => [complete, total - complete],
            _ => [0, 0],
        };
        Indices::None(e.to_string(), units)
    })
}

/// ` (axis = value, ...)` of a cell, or nothing without a grid.
fn cell_words(grid: &Grid, key: &[Value]) -> String {
    if grid.columns.is_empty() {
        return String::new();
    }
    let words: Vec<String> = (grid.columns.iter().zip(key))
        .map(|(c, v)| match v {
            Value::Number(x) => format!("{c} = {}", number(*x)),
            Value::Text(t) => format!("{c} = {t}"),
        })
        .collect();
    format!(" ({})", words.join(", "))
}

type Result4<'a> = (&'a Vec<Value>, &'a Sums, usize, Indices);

/// The table: one row per cell, measure and parameter (and pair).
fn table(grid: &Grid, names: &[String], measures: &[Measure], results: &[Result4]) -> Table {
    let mut rows: Vec<Row> = Vec::new();
    for (key, sums, m, ix) in results {
        let base = Row::new(key, measures[*m].name(), sums, *m);
        match ix {
            Indices::Sobol(t) => {
                for f in &t.first {
                    rows.push(Row {
                        parameter: names[f.parameter].clone(),
                        values: [f.s1, f.s1_conf, f.st, f.st_conf, f64::NAN, f64::NAN],
                        units: [t.samples, t.dropped],
                        ..base.clone()
                    });
                }
                for p in &t.second {
                    rows.push(Row {
                        parameter: names[p.i].clone(),
                        parameter_2: names[p.j].clone(),
                        values: [f64::NAN, f64::NAN, f64::NAN, f64::NAN, p.s2, p.s2_conf],
                        units: [t.samples, t.dropped],
                        ..base.clone()
                    });
                }
            }
            Indices::Morris(t) => {
                for r in &t.rows {
                    rows.push(Row {
                        parameter: names[r.parameter].clone(),
                        values: [r.mu, r.mu_star, r.sigma, r.mu_star_conf, f64::NAN, f64::NAN],
                        units: [t.trajectories, t.dropped],
                        ..base.clone()
                    });
                }
            }
            Indices::None(_, units) => {
                for p in names {
                    rows.push(Row { parameter: p.clone(), units: *units, ..base.clone() });
                }
            }
        }
    }
    let morris = results.iter().any(|(_, _, _, ix)| matches!(ix, Indices::Morris(_)));
    Row::columns(grid, &rows, morris)
}

/// The columns of `sensitivity.csv` of a Sobol' design's report, or of a
/// Morris design's (the table's writer on no rows and one grid column,
/// `<grid column>`).
pub fn columns_of(morris: bool) -> Vec<ColumnDoc> {
    let grid = Grid { columns: vec!["<grid column>".to_string()], factors: Vec::new() };
    let mut out = crate::export::columns::of_table(&Row::columns(&grid, &[], morris));
    for c in out.iter_mut().filter(|c| c.is_pattern()) {
        c.types = super::data::VALUE_TYPES.to_vec();
    }
    out
}

/// The columns of `sensitivity.csv` as the guide lists them: a Sobol'
/// design's, with a Morris design's own (which it has instead) before the
/// columns both have that follow them.
pub fn columns() -> Vec<ColumnDoc> {
    let mut out = columns_of(false);
    let morris = columns_of(true);
    for (i, m) in morris.iter().enumerate().filter(|(_, m)| !out.contains(m)).collect::<Vec<_>>() {
        let at = morris[i + 1..].iter().find_map(|n| out.iter().position(|o| o == n)).unwrap_or(out.len());
        out.insert(at, m.clone());
    }
    out
}

/// One row of the table.
#[derive(Debug, Clone)]
struct Row {
    key: Vec<Value>,
    measure: String,
    parameter: String,
    parameter_2: String,
    /// S1, S1_conf, ST, ST_conf, S2, S2_conf; or mu, mu_star, sigma, mu_star_conf.
    values: [f64; 6],
    /// Samples (trajectories) used and left out.
    units: [usize; 2],
    /// Replicates fallen, failed, undefined.
    left_out: [u64; 3],
}

impl Row {
    fn new(key: &[Value], measure: &str, sums: &Sums, m: usize) -> Row {
        Row {
            key: key.to_vec(),
            measure: measure.to_string(),
            parameter: String::new(),
            parameter_2: String::new(),
            values: [f64::NAN; 6],
            units: [0, 0],
            left_out: [sums.fallen, sums.failed, sums.undefined[m]],
        }
    }

    fn columns(grid: &Grid, rows: &[Row], morris: bool) -> Table {
        let mut t = Table::default();
        for (j, c) in grid.columns.iter().enumerate() {
            let mut col = rows.first().map_or(Column::F64(Vec::new()), |r| r.key[j].cell());
            for r in rows.iter().skip(1) {
                match (&mut col, &r.key[j]) {
                    (Column::F64(v), Value::Number(x)) => v.push(*x),
                    (Column::Str(v), Value::Text(s)) => v.push(s.clone()),
                    (Column::F64(v), _) => v.push(f64::NAN),
                    (Column::Str(v), _) => v.push(String::new()),
                    _ => {}
                }
            }
            t.push(c.clone(), col);
        }
        let text = |f: fn(&Row) -> &String| Column::Str(rows.iter().map(|r| f(r).clone()).collect());
        t.push("measure", text(|r| &r.measure));
        t.push("parameter", text(|r| &r.parameter));
        let names: &[&str] = if morris {
            &["mu", "mu_star", "sigma", "mu_star_conf"]
        } else {
            t.push("parameter_2", text(|r| &r.parameter_2));
            &["S1", "S1_conf", "ST", "ST_conf", "S2", "S2_conf"]
        };
        for (k, n) in names.iter().enumerate() {
            t.push(*n, Column::F64(rows.iter().map(|r| r.values[k]).collect()));
        }
        let units = if morris { ["trajectories", "trajectories_dropped"] } else { ["samples", "samples_dropped"] };
        for (k, n) in units.iter().enumerate() {
            t.push(*n, Column::I64(rows.iter().map(|r| r.units[k] as i64).collect()));
        }
        for (k, n) in ["replicates_fallen", "replicates_failed", "replicates_undefined"].iter().enumerate() {
            t.push(*n, Column::I64(rows.iter().map(|r| r.left_out[k] as i64).collect()));
        }
        t
    }
}

/// The table's key-value metadata: the design, the measures, the bootstrap.
fn metadata(design: &DesignSpec, measures: &[Measure], b: &Bootstrap) -> Vec<(String, String)> {
    let kind = match design.kind {
        Kind::Sobol { samples, second_order, scramble } => {
            format!("sobol samples={samples} second_order={second_order} scramble={scramble}")
        }
        Kind::Morris { trajectories, levels } => format!("morris trajectories={trajectories} levels={levels}"),
        Kind::Lhs { samples } => format!("lhs samples={samples}"),
        Kind::Random { samples } => format!("random samples={samples}"),
    };
    let defs: Vec<String> = measures.iter().map(|m| format!("{} = {}", m.name(), m.definition())).collect();
    vec![
        ("gaitsweep.design".into(), kind),
        ("gaitsweep.measures".into(), defs.join("; ")),
        (
            "gaitsweep.bootstrap".into(),
            format!("{} resamples, conf_level {}, seed {}", b.num_resamples, b.conf_level, b.seed),
        ),
        (
            "gaitsweep.estimators".into(),
            "SALib 1.6: analyze.sobol.analyze (outputs normalised; Saltelli 2010 S1, Jansen ST, Saltelli 2002 S2), \
             analyze.morris.analyze (unscaled elementary effects over the unit-cube jump)"
                .into(),
        ),
    ]
}

/// One measure's indices in one cell, in words for `report.md`.
#[derive(Debug, Clone)]
pub struct ResultWords {
    pub measure: String,
    /// ` (axis = value, ...)`, or empty without a grid.
    pub cell: String,
    /// The table's header line and rows (Markdown), empty without indices.
    pub header: &'static str,
    pub indices: Vec<String>,
    /// The samples or trajectories used and left out, the replicates left out.
    pub counts: String,
    /// Why there are no indices.
    pub none: Option<String>,
}

fn results_words(grid: &Grid, names: &[String], measures: &[Measure], results: &[Result4]) -> Vec<ResultWords> {
    let pm = |x: f64, c: f64| format!("{} ± {}", number(x), number(c));
    (results.iter())
        .map(|(key, sums, m, ix)| {
            let left = format!(
                "replicates left out: {} fell, {} failed, {} undefined",
                sums.fallen, sums.failed, sums.undefined[*m]
            );
            let (header, indices, counts, none) = match ix {
                Indices::Sobol(t) => {
                    let mut lines: Vec<String> = (t.first.iter())
                        .map(|f| {
                            format!("| {} | {} | {} |", names[f.parameter], pm(f.s1, f.s1_conf), pm(f.st, f.st_conf))
                        })
                        .collect();
                    lines.extend(
                        t.second
                            .iter()
                            .map(|p| format!("| {} × {} | S2 = {} | |", names[p.i], names[p.j], pm(p.s2, p.s2_conf))),
                    );
                    let counts = format!("{} samples used, {} left out; {left}", t.samples, t.dropped);
                    ("| parameter | S1 (95 %) | ST (95 %) |\n| --- | --- | --- |", lines, counts, None)
                }
                Indices::Morris(t) => {
                    let lines = (t.rows.iter())
                        .map(|r| {
                            let (mu, ms, sigma) = (number(r.mu), pm(r.mu_star, r.mu_star_conf), number(r.sigma));
                            format!("| {} | {mu} | {ms} | {sigma} |", names[r.parameter])
                        })
                        .collect();
                    let counts = format!("{} trajectories used, {} left out; {left}", t.trajectories, t.dropped);
                    ("| parameter | mu | mu* (95 %) | sigma |\n| --- | --- | --- | --- |", lines, counts, None)
                }
                Indices::None(why, _) => ("", Vec::new(), left, Some(why.clone())),
            };
            let (measure, cell) = (measures[*m].name().to_string(), cell_words(grid, key));
            ResultWords { measure, cell, header, indices, counts, none }
        })
        .collect()
}

/// The figures of the indices, cell by cell and measure by measure, each
/// named `sobol_<measure>` or `morris_<measure>` and its cell's values
/// ([`super::names`]); per measure every cell up to [`MAX_PANELS`], the rest
/// returned in words (and noted).
fn figures(
    built: &Built,
    names: &[String],
    measures: &[Measure],
    grid: &Grid,
    results: &[Result4],
    words: &[ResultWords],
    notes: &mut Vec<String>,
) -> (Vec<Named>, Vec<String>) {
    let kind = match built {
        Built::Saltelli(_) => "sobol",
        Built::Morris(_) => "morris",
        Built::Sample(_) => return (Vec::new(), Vec::new()),
    };
    let keys: Vec<&Vec<Value>> = results.iter().step_by(measures.len().max(1)).map(|r| r.0).collect();
    let columns: Vec<&str> = grid.columns.iter().map(String::as_str).collect();
    let values: Vec<Vec<NameValue>> = (keys.iter())
        .map(|k| {
            (k.iter())
                .map(|v| match v {
                    Value::Number(x) => NameValue::Number(*x),
                    Value::Text(t) => NameValue::Name(t.clone()),
                })
                .collect()
        })
        .collect();
    let cells: Vec<String> = keys.iter().map(|k| cell_words(grid, k).trim().to_string()).collect();
    let mut stems = Vec::new();
    let mut left_out = Vec::new();
    for measure in measures {
        let head = format!("{kind}_{}", measure.name());
        let panels = Panels::choose(&[head], &columns, &values, &cells, (&|_| true, MAX_PANELS));
        notes.extend(panels.note(&format!("{} indices", measure.name())));
        left_out.extend(panels.left_out);
        stems.push(panels.stems);
    }
    let figures = (results.iter().zip(words).enumerate())
        .filter_map(|(k, ((key, _, m, ix), w))| {
            let stem = stems[*m].get(k / measures.len())?;
            let cell = if keys.len() > 1 { cell_words(grid, key) } else { String::new() };
            figure(names, &measures[*m], &cell, ix, &stem[0], &w.counts)
        })
        .collect();
    (figures, left_out)
}

/// The figure of one measure's indices in a grid cell (none without indices).
fn figure(names: &[String], measure: &Measure, cell: &str, ix: &Indices, stem: &str, counts: &str) -> Option<Named> {
    let chart = match ix {
        Indices::Sobol(t) => {
            let s1 = t.first.iter().map(|f| (f.s1, f.s1_conf)).collect();
            let st = t.first.iter().map(|f| (f.st, f.st_conf)).collect();
            let title =
                format!("Sobol' indices of {}{cell} ({} samples; 95 % bootstrap ranges)", measure.name(), t.samples);
            super::figures::Indices {
                title,
                x_label: "index (share of the output's variance)".into(),
                parameters: names.to_vec(),
                series: vec![("S1 (first order)".into(), s1), ("ST (total)".into(), st)],
                zero_line: true,
                ..Default::default()
            }
        }
        Indices::Morris(t) => {
            let ms = t.rows.iter().map(|r| (r.mu_star, r.mu_star_conf)).collect();
            let sigma = t.rows.iter().map(|r| (r.sigma, f64::NAN)).collect();
            let title = format!(
                "Morris measures of {}{cell} ({} trajectories; 95 % bootstrap ranges of mu*)",
                measure.name(),
                t.trajectories
            );
            super::figures::Indices {
                title,
                x_label: "elementary effect (output per unit-cube jump)".into(),
                parameters: names.to_vec(),
                series: vec![("mu* (mean |effect|)".into(), ms), ("sigma (spread of effects)".into(), sigma)],
                zero_line: true,
                ..Default::default()
            }
        }
        Indices::None(..) => return None,
    };
    Some(Named::new(stem.to_string(), "Sensitivity", Plot::Indices(chart), counts.to_string()))
}

/// The report's design, for the command line.
pub fn describe(design: &DesignSpec) -> String {
    format!(
        "{} design of {} rows over {}",
        design.kind.name(),
        design.rows(),
        (design.problem.parameters.iter()).map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
    )
}
