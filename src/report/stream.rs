//! A Parquet table read as a stream of record batches, only the columns a
//! caller asks for: what a report of a large design holds is one batch of
//! those columns at a time, never the table.

use std::path::Path;

use arrow_array::{Array, BooleanArray, Float64Array, Int64Array, StringArray, UInt32Array};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

/// One column of a batch.
pub enum Values {
    F64(Float64Array),
    I64(Int64Array),
    U32(UInt32Array),
    Bool(BooleanArray),
    Str(StringArray),
}

impl Values {
    pub fn len(&self) -> usize {
        match self {
            Values::F64(a) => a.len(),
            Values::I64(a) => a.len(),
            Values::U32(a) => a.len(),
            Values::Bool(a) => a.len(),
            Values::Str(a) => a.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i` as a number: integers converted, a boolean 1 or 0; NaN
    /// where null or text.
    pub fn number(&self, i: usize) -> f64 {
        match self {
            Values::F64(a) if !a.is_null(i) => a.value(i),
            Values::I64(a) if !a.is_null(i) => a.value(i) as f64,
            Values::U32(a) if !a.is_null(i) => f64::from(a.value(i)),
            Values::Bool(a) if !a.is_null(i) => f64::from(u8::from(a.value(i))),
            _ => f64::NAN,
        }
    }

    /// Value `i` as text, if the column holds text.
    pub fn text(&self, i: usize) -> Option<String> {
        match self {
            Values::Str(a) => Some(a.value(i).to_string()),
            _ => None,
        }
    }
}

/// Reads `path` batch by batch, handing `each` the columns `columns` (in
/// that order) of each batch. A column the table lacks, or of a type no
/// gaitsweep table has, is an error naming it.
pub fn batches(
    path: &Path,
    columns: &[String],
    mut each: impl FnMut(&[Values]) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let file = crate::export::open_regular(path)?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(std::io::Error::other)?;
    let fields = builder.schema().fields().clone();
    let mut roots = Vec::new();
    for c in columns {
        let Some(at) = fields.iter().position(|f| f.name() == c) else {
            return Err(std::io::Error::other(format!("no column `{c}`")));
        };
        roots.push(at);
    }
    let mask = ProjectionMask::roots(builder.parquet_schema(), roots);
    for batch in builder.with_projection(mask).build().map_err(std::io::Error::other)? {
        let batch = batch.map_err(std::io::Error::other)?;
        let mut out = Vec::with_capacity(columns.len());
        for c in columns {
            let arr = batch.column_by_name(c).ok_or_else(|| std::io::Error::other(format!("no column `{c}`")))?;
            let a = arr.as_any();
            let typed = if let Some(x) = a.downcast_ref::<Float64Array>() {
                Values::F64(x.clone())
            } else if let Some(x) = a.downcast_ref::<Int64Array>() {
                Values::I64(x.clone())
            } else if let Some(x) = a.downcast_ref::<UInt32Array>() {
                Values::U32(x.clone())
            } else if let Some(x) = a.downcast_ref::<BooleanArray>() {
                Values::Bool(x.clone())
            } else if let Some(x) = a.downcast_ref::<StringArray>() {
                Values::Str(x.clone())
            } else {
                return Err(std::io::Error::other(format!("column `{c}`: unsupported type {}", arr.data_type())));
            };
            out.push(typed);
        }
        each(&out)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::{Column, Table, write_parquet};

    #[test]
    fn the_columns_asked_for_come_in_that_order_batch_by_batch() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.parquet");
        let n = 5000;
        let mut t = Table::default();
        t.push("a", Column::F64((0..n).map(|i| i as f64).collect()));
        t.push("s", Column::Str((0..n).map(|i| format!("x{}", i % 3)).collect()));
        t.push("k", Column::OptI64((0..n).map(|i| (i % 2 == 0).then_some(i as i64)).collect()));
        t.push("b", Column::OptBool((0..n).map(|i| Some(i % 5 == 0)).collect()));
        write_parquet(&p, &t, &[]).unwrap();
        let (mut seen, mut count, mut sum_k, mut text) = (0, 0, 0.0, String::new());
        let cols = ["k", "s", "b"].map(String::from);
        batches_of(&p, &cols, &mut |b: &[Values]| {
            count += 1;
            for i in 0..b[0].len() {
                let k = b[0].number(i);
                if k.is_finite() {
                    sum_k += k;
                }
                if seen == 4 {
                    text = b[1].text(i).unwrap();
                    assert_eq!((b[2].number(i), b[0].number(i)), (0.0, 4.0));
                }
                seen += 1;
            }
            Ok(())
        });
        assert_eq!(seen, n);
        assert!(count > 1, "read in batches");
        assert_eq!((sum_k, text.as_str()), ((0..n).step_by(2).sum::<usize>() as f64, "x1"));
        let e = batches(&p, &["a".to_string(), "zz".to_string()], |_| Ok(())).unwrap_err();
        assert_eq!(e.to_string(), "no column `zz`");
    }

    fn batches_of(p: &Path, cols: &[String], each: &mut dyn FnMut(&[Values]) -> std::io::Result<()>) {
        batches(p, cols, each).unwrap();
    }
}
