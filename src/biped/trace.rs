//! Per-stride traces as Parquet: one typed column per recorded quantity, in
//! the order of the stride record's one list of columns
//! (`job::record_columns`, docs/model.md §8), the configuration in the
//! metadata. The trace's encoding is the model's: the engine writes the
//! table a job hands it ([`crate::sweep::JobOutput::trace`]) and knows
//! nothing of its columns.

use crate::export::columns::{ColumnDoc, of_table};
use crate::export::{Column, Table};
use crate::job::{RecordKind, RecordValue, StrideRecord, record_columns};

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
        let column = match c.kind {
            RecordKind::Index => {
                Column::U32(records.iter().map(|r| if let RecordValue::Index(i) = c.get(r) { i } else { 0 }).collect())
            }
            RecordKind::Bool => Column::Bool(records.iter().map(|r| c.get(r).as_f64() != 0.0).collect()),
            RecordKind::F64 => Column::F64(records.iter().map(|r| c.get(r).as_f64()).collect()),
        };
        t.push(c.name.clone(), column);
    }
    t
}
