//! The boundary a search found (docs/model.md §14): the level where the
//! measure crosses its target against the learning rate, one line per
//! combination of the other swept values (exploration, trust region), with
//! the 95 % range of each level as error bars; drawn with the chart layer
//! of `report::figures`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::export::{Column, read_parquet};
use crate::report::figures::{Axes, FigureError, LineChart, Series, line_chart};
use crate::report::format::number;

/// The learning-rate column, the x axis.
pub const RATE: &str = "learner.learning_rate";
/// The columns of `thresholds.parquet` after the cells' own.
const RESULT_COLUMNS: [&str; 6] = ["level", "level_low", "level_high", "status", "probes", "jobs"];

/// Why the boundary cannot be drawn: one variant per cause.
#[derive(Debug, thiserror::Error)]
pub enum BoundaryError {
    #[error("cannot read {}: {source}", path.display())]
    Unreadable { path: PathBuf, source: std::io::Error },
    #[error("{}: no `{RATE}` column: the cells do not vary the learning rate, so there is no boundary to draw", path.display())]
    NoRate { path: PathBuf },
    #[error("{}: no `{column}` column; not a thresholds table of gaitsweep locate", path.display())]
    NotThresholds { path: PathBuf, column: &'static str },
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// Draws `dir/thresholds.parquet` as `dir/report/boundary.svg` and `.png`;
/// returns the stem written.
pub fn boundary(dir: &Path) -> Result<PathBuf, BoundaryError> {
    let path = dir.join("thresholds.parquet");
    let (table, _) = read_parquet(&path).map_err(|source| BoundaryError::Unreadable { path: path.clone(), source })?;
    let Some(rate) = table.numbers(RATE) else {
        return Err(BoundaryError::NoRate { path });
    };
    let mut cols = Vec::new();
    for column in ["level", "level_low", "level_high"] {
        cols.push(table.numbers(column).ok_or(BoundaryError::NotThresholds { path: path.clone(), column })?);
    }
    // The lines: every other column of the cells (not the multipliers).
    let others: Vec<&(String, Column)> = table
        .columns
        .iter()
        .filter(|(n, _)| n != RATE && !n.contains('/') && !RESULT_COLUMNS.contains(&n.as_str()))
        .collect();
    let key = |i: usize| -> Vec<String> {
        others.iter().map(|(n, c)| format!("{} = {}", short(n), value_text(c, i))).collect()
    };
    let mut lines: BTreeMap<Vec<String>, Vec<usize>> = BTreeMap::new();
    for i in 0..table.rows() {
        lines.entry(key(i)).or_default().push(i);
    }
    let series = lines
        .into_iter()
        .map(|(k, mut rows)| {
            rows.sort_by(|a, b| rate[*a].total_cmp(&rate[*b]));
            let pick = |v: &[f64]| rows.iter().map(|&i| v[i]).collect::<Vec<f64>>();
            Series {
                label: if k.is_empty() { "all cells".into() } else { k.join(", ") },
                x: pick(&rate),
                y: pick(&cols[0]),
                y_low: Some(pick(&cols[1])),
                y_high: Some(pick(&cols[2])),
                ..Default::default()
            }
        })
        .collect();
    let chart = LineChart {
        axes: Axes {
            title: "Where learning breaks down: the located level against the learning rate".into(),
            x_label: "learning rate".into(),
            y_label: format!("{} (95 % range)", searched_axis(dir)),
            log_x: true,
            log_y: true,
        },
        series,
        h_lines: Vec::new(),
        v_lines: Vec::new(),
        ..Default::default()
    };
    let stem = dir.join("report").join("boundary");
    line_chart(&stem, &chart)?;
    Ok(stem)
}

/// The searched axis as the folder's spec names it (the last part of
/// `[locate]` `axis`, and of `multiples_of`), or "level of the searched
/// axis" without a readable manifest.
fn searched_axis(dir: &Path) -> String {
    let named = || -> Option<String> {
        let manifest = crate::sweep::store::Store::new(dir).read_manifest().ok()??;
        let spec: toml::Value = toml::from_str(&manifest.spec).ok()?;
        let locate = spec.get("locate")?;
        let axis = locate.get("axis")?.as_str()?;
        Some(match locate.get("multiples_of").and_then(|m| m.as_str()) {
            Some(of) => format!("{} (× {})", short(axis), short(of)),
            None => short(axis).to_string(),
        })
    };
    named().unwrap_or_else(|| "level of the searched axis".into())
}

/// The last part of a dotted path, for legends.
fn short(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

fn value_text(c: &Column, i: usize) -> String {
    match c {
        Column::F64(v) => number(v[i]),
        Column::I64(v) => v[i].to_string(),
        Column::U32(v) => v[i].to_string(),
        Column::Bool(v) => v[i].to_string(),
        Column::Str(v) => v[i].clone(),
        Column::OptI64(v) => v[i].map_or("-".into(), |x| x.to_string()),
        Column::OptU32(v) => v[i].map_or("-".into(), |x| x.to_string()),
        Column::OptBool(v) => v[i].map_or("-".into(), |x| x.to_string()),
    }
}

impl crate::sweep::Blame for BoundaryError {
    fn is_input(&self) -> bool {
        match self {
            BoundaryError::NoRate { .. } | BoundaryError::NotThresholds { .. } => true,
            BoundaryError::Unreadable { .. } | BoundaryError::Figure(_) => false,
        }
    }
}
