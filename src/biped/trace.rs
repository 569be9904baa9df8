//! Per-stride traces as Parquet: one typed column per recorded quantity, in
//! the order of the stride record's one list of columns
//! (`job::record_columns`, docs/model.md §8), the configuration in the
//! metadata. The trace's encoding is the model's: the engine writes the
//! table a job hands it ([`crate::sweep::JobOutput::trace`]) and knows
//! nothing of its columns.

use crate::export::columns::{ColumnDoc, of_table};
use crate::export::{Cell, Column, ColumnKind, Table};
use crate::job::{StrideRecord, record_columns};

/// Key of the configuration (TOML) in a trace's key-value metadata.
pub const CONFIG_KEY: &str = "gaitsweep.config";

/// The columns of a trace (its writer on no strides).
pub fn trace_columns() -> Vec<ColumnDoc> {
    of_table(&trace_table(&[]))
}

/// The trace of one job as a table (column names are listed in docs/guide/src/output.md).
pub fn trace_table(records: &[StrideRecord]) -> Table {
    let mut t = Table::default();
    for c in record_columns() {
        let values = records.iter().map(|r| c.get(r));
        let column = match c.kind {
            ColumnKind::U32 => Column::U32(values.map(|v| if let Cell::U32(i) = v { i } else { 0 }).collect()),
            ColumnKind::I64 => Column::I64(values.map(|v| if let Cell::I64(i) = v { i } else { 0 }).collect()),
            ColumnKind::Bool => Column::Bool(values.map(|v| v.as_f64() != 0.0).collect()),
            ColumnKind::F64 => Column::F64(values.map(|v| v.as_f64()).collect()),
            ColumnKind::Str => {
                Column::Str(values.map(|v| if let Cell::Str(s) = v { s } else { String::new() }).collect())
            }
        };
        t.push(c.name.clone(), column);
    }
    t
}
