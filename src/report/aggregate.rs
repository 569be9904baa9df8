//! The aggregate table: one row per cell (every swept value), with its jobs,
//! its ok jobs, and the mean and 95 % confidence half-width over replicates
//! of each learning measure, relative measure and model metric.

use super::data::{Data, FELL, cmp_keys, distinct, value_column};
use super::measures::Named;
use super::stats::{MeanCi, mean_ci};
use crate::export::{Column, Table};
use crate::sweep::store::Manifest;

/// The aggregate table of `data`.
pub fn table(data: &Data, manifest: &Manifest, measures: &[Named], relative: &[Named]) -> Table {
    let all = |_: &str| false;
    let cells = distinct((0..data.rows).map(|i| data.key(i, &all)).collect());
    let cell_rows: Vec<Vec<usize>> =
        (cells.iter()).map(|k| (0..data.rows).filter(|&i| cmp_keys(&data.key(i, &all), k).is_eq()).collect()).collect();
    let mut agg = Table::default();
    for (j, c) in data.swept.iter().enumerate() {
        agg.push(c.clone(), value_column(&data.labels, c, cells.iter().map(|k| k[j])));
    }
    agg.push("n_jobs", Column::I64(cell_rows.iter().map(|r| r.len() as i64).collect()));
    agg.push("n_ok", Column::I64(cell_rows.iter().map(|r| r.iter().filter(|&&i| data.ok[i]).count() as i64).collect()));
    let mut add_stat = |name: &str, vals: &[f64]| {
        let s: Vec<MeanCi> = cell_rows.iter().map(|r| mean_ci(r.iter().map(|&i| vals[i]))).collect();
        agg.push(format!("{name}.mean"), Column::F64(s.iter().map(|m| m.mean).collect()));
        agg.push(format!("{name}.ci95"), Column::F64(s.iter().map(|m| m.half_width).collect()));
    };
    for (name, vals) in measures.iter().chain(relative) {
        add_stat(&format!("learning_{name}"), vals);
    }
    for m in Data::metrics(manifest) {
        // Whether a job fell counts over every job; the rest over ok jobs.
        let vals = if m == FELL { data.col(&m) } else { data.ok_only(data.col(&m)) };
        add_stat(&m, &vals);
    }
    agg
}
