//! The aggregate table: one row per cell (every swept value), with its jobs,
//! its ok jobs, and the mean and 95 % confidence half-width over replicates
//! of each learning measure, relative measure and model metric.

use std::collections::BTreeMap;

use super::data::{Data, FELL, distinct, value_column};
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

/// The cells of `data` (every swept value; sorted) and the rows of each, in
/// row order: one pass over the rows, each key looked up by its bits.
fn group_rows(data: &Data) -> (Vec<Vec<f64>>, Vec<Vec<usize>>) {
    let all = |_: &str| false;
    let bits = |k: &[f64]| -> Vec<u64> { k.iter().map(|x| x.to_bits()).collect() };
    let keys: Vec<Vec<f64>> = (0..data.rows).map(|i| data.key(i, &all)).collect();
    let cells = distinct(keys.clone());
    let index: BTreeMap<Vec<u64>, usize> = cells.iter().enumerate().map(|(c, k)| (bits(k), c)).collect();
    let mut rows = vec![Vec::new(); cells.len()];
    for (i, k) in keys.iter().enumerate() {
        rows[index[&bits(k)]].push(i);
    }
    (cells, rows)
}

/// The aggregate table of `data`.
pub fn table(data: &Data, manifest: &Manifest, measures: &[Named], relative: &[Named]) -> Table {
    let (cells, cell_rows) = group_rows(data);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::Column;

    /// A summary of 2 swept values (a name axis among them) in a scrambled row order, with -0.0 and 0.0 keys.
    fn scrambled(dir: &std::path::Path) -> Data {
        let n = 60;
        let a: Vec<f64> = (0..n).map(|i| [0.5, -0.0, 0.0, -2.0][(i * 7) % 4]).collect();
        let b: Vec<String> = (0..n).map(|i| ["p", "q", "r"][(i * 5) % 3].to_string()).collect();
        let x: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 * 0.1 + 1.0 / (i as f64 + 3.0)).collect();
        let cols = vec![
            ("job_id", Column::Str((0..n).map(|i| format!("j{i}")).collect())),
            ("replicate", Column::I64((0..n).map(|i| (i % 3) as i64).collect())),
            ("seed", Column::I64(vec![1; n])),
            ("a", Column::F64(a)),
            ("b", Column::Str(b)),
            ("status", Column::Str(vec!["ok".into(); n])),
            ("status_reason", Column::Str(vec![String::new(); n])),
            ("x", Column::F64(x)),
        ];
        super::super::data::testing::data(dir, cols)
    }

    #[test]
    fn grouping_by_key_gives_the_same_bits() {
        let dir = tempfile::tempdir().unwrap();
        let data = scrambled(dir.path());
        let (cells, rows) = group_rows(&data);
        // The nested scan this replaces: every cell, every row.
        let all = |_: &str| false;
        let old_cells = distinct((0..data.rows).map(|i| data.key(i, &all)).collect());
        let old_rows: Vec<Vec<usize>> = (old_cells.iter())
            .map(|k| (0..data.rows).filter(|&i| super::super::data::cmp_keys(&data.key(i, &all), k).is_eq()).collect())
            .collect();
        assert_eq!(cells.len(), 12, "-0.0 and 0.0 are distinct cells, as before");
        let bits =
            |c: &[Vec<f64>]| -> Vec<Vec<u64>> { c.iter().map(|k| k.iter().map(|x| x.to_bits()).collect()).collect() };
        assert_eq!(bits(&cells), bits(&old_cells));
        assert_eq!(rows, old_rows);
        let x = data.col("x");
        let mean = |r: &[Vec<usize>]| -> Vec<u64> {
            r.iter().map(|r| mean_ci(r.iter().map(|&i| x[i])).mean.to_bits()).collect()
        };
        assert_eq!(mean(&rows), mean(&old_rows));
    }
}
