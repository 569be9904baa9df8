//! The aggregate table: one row per cell (every swept value), with its jobs,
//! its ok jobs, and the mean and 95 % confidence half-width over replicates
//! of each learning measure, relative measure and model metric.

use super::data::{Data, FELL, cmp_keys, distinct, value_column};
use super::measures::{MEASURES, Named, relative_name};
use super::stats::{MeanCi, mean_ci};
use crate::export::columns::ColumnDoc;
use crate::export::{Column, Table};
use crate::sweep::store::Manifest;
use arrow_schema::DataType;

/// The two statistics of each measure and metric: `<name>.mean`, `<name>.ci95`.
const STATS: [&str; 2] = ["mean", "ci95"];
/// The prefix of a learning measure's statistics (`learning_sla.mean`).
const LEARNING: &str = "learning_";
const N_JOBS: &str = "n_jobs";
const N_OK: &str = "n_ok";

/// The columns of `aggregate.csv` as the guide lists them, in the order
/// [`table`] writes them: the cell's swept columns, its job counts, the
/// learning measures (absolute, then relative), then every summary column
/// after `status_reason` (the model's metrics).
pub fn columns() -> Vec<ColumnDoc> {
    let f64 = DataType::Float64;
    let stats = |name: &str| STATS.map(|s| ColumnDoc::new(format!("{name}.{s}"), f64.clone()));
    let mut out = vec![
        ColumnDoc::family("<swept column>", &super::data::VALUE_TYPES),
        ColumnDoc::new(N_JOBS, DataType::Int64),
        ColumnDoc::new(N_OK, DataType::Int64),
    ];
    for (m, _) in MEASURES {
        out.extend(stats(&format!("{LEARNING}{m}")));
    }
    for (m, _) in MEASURES {
        out.extend(stats(&format!("{LEARNING}{}", relative_name(m))));
    }
    out.extend(stats("<summary column>"));
    out
}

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
    agg.push(N_JOBS, Column::I64(cell_rows.iter().map(|r| r.len() as i64).collect()));
    agg.push(N_OK, Column::I64(cell_rows.iter().map(|r| r.iter().filter(|&&i| data.ok[i]).count() as i64).collect()));
    let mut add_stat = |name: &str, vals: &[f64]| {
        let s: Vec<MeanCi> = cell_rows.iter().map(|r| mean_ci(r.iter().map(|&i| vals[i]))).collect();
        agg.push(format!("{name}.{}", STATS[0]), Column::F64(s.iter().map(|m| m.mean).collect()));
        agg.push(format!("{name}.{}", STATS[1]), Column::F64(s.iter().map(|m| m.half_width).collect()));
    };
    for (name, vals) in measures.iter().chain(relative) {
        add_stat(&format!("{LEARNING}{name}"), vals);
    }
    for m in Data::metrics(manifest) {
        // Whether a job fell counts over every job; the rest over ok jobs.
        let vals = if m == FELL { data.col(&m) } else { data.ok_only(data.col(&m)) };
        add_stat(&m, &vals);
    }
    agg
}
