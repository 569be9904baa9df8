//! The one type system of gaitsweep's tables beside Arrow's: a column's
//! [`ColumnKind`], a named [`ColumnSpec`], and one value of a row, a
//! [`Cell`]. The summary rows of the engine, the stride record of a job
//! (`job::record_columns`) and the tables written ([`super::Column`], whose
//! [`super::Column::kind`] is one of these) all speak it; each kind is
//! written with one Arrow type ([`ColumnKind::data_type`]).

use serde::{Deserialize, Serialize};

/// Type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnKind {
    F64,
    I64,
    /// An index (a trace's stride), never negative.
    U32,
    Bool,
    Str,
}

impl ColumnKind {
    /// The kinds a setting's value has (a swept setting's column may have
    /// any of them).
    pub const SETTINGS: [ColumnKind; 4] = [ColumnKind::F64, ColumnKind::I64, ColumnKind::Bool, ColumnKind::Str];

    /// The Arrow type a column of this kind is written with.
    pub fn data_type(self) -> arrow_schema::DataType {
        use arrow_schema::DataType;
        match self {
            ColumnKind::F64 => DataType::Float64,
            ColumnKind::I64 => DataType::Int64,
            ColumnKind::U32 => DataType::UInt32,
            ColumnKind::Bool => DataType::Boolean,
            ColumnKind::Str => DataType::Utf8,
        }
    }
}

/// A named, typed column.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ColumnSpec {
    pub name: String,
    pub kind: ColumnKind,
}

impl ColumnSpec {
    pub fn new(name: impl Into<String>, kind: ColumnKind) -> Self {
        ColumnSpec { name: name.into(), kind }
    }
}

/// One value of a row; `Null` where undefined.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    F64(f64),
    I64(i64),
    U32(u32),
    Bool(bool),
    Str(String),
    Null,
}

impl Cell {
    /// Its kind (`None` for `Null`, which any column may hold).
    pub fn kind(&self) -> Option<ColumnKind> {
        Some(match self {
            Cell::F64(_) => ColumnKind::F64,
            Cell::I64(_) => ColumnKind::I64,
            Cell::U32(_) => ColumnKind::U32,
            Cell::Bool(_) => ColumnKind::Bool,
            Cell::Str(_) => ColumnKind::Str,
            Cell::Null => return None,
        })
    }

    /// As a float: numbers as they are, booleans 0 or 1, text and `Null`
    /// NaN.
    pub fn as_f64(&self) -> f64 {
        match self {
            Cell::F64(x) => *x,
            Cell::I64(i) => *i as f64,
            Cell::U32(i) => f64::from(*i),
            Cell::Bool(b) => f64::from(u8::from(*b)),
            Cell::Str(_) | Cell::Null => f64::NAN,
        }
    }

    /// As JSON (NaN and null as null) for the journal.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Cell::F64(x) if x.is_finite() => serde_json::json!(x),
            Cell::F64(_) | Cell::Null => serde_json::Value::Null,
            Cell::I64(i) => serde_json::json!(i),
            Cell::U32(i) => serde_json::json!(i),
            Cell::Bool(b) => serde_json::json!(b),
            Cell::Str(s) => serde_json::json!(s),
        }
    }

    /// From JSON, typed by the column.
    pub fn from_json(v: &serde_json::Value, kind: ColumnKind) -> Option<Cell> {
        if v.is_null() {
            return Some(Cell::Null);
        }
        Some(match kind {
            ColumnKind::F64 => Cell::F64(v.as_f64()?),
            ColumnKind::I64 => Cell::I64(v.as_i64()?),
            ColumnKind::U32 => Cell::U32(u32::try_from(v.as_u64()?).ok()?),
            ColumnKind::Bool => Cell::Bool(v.as_bool()?),
            ColumnKind::Str => Cell::Str(v.as_str()?.to_string()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_reads_back_from_its_json_as_its_kind() {
        let cells = [Cell::F64(0.25), Cell::I64(-3), Cell::U32(7), Cell::Bool(true), Cell::Str("ok".into())];
        for c in cells {
            let kind = c.kind().unwrap();
            assert_eq!(Cell::from_json(&c.to_json(), kind), Some(c.clone()));
        }
        assert_eq!(Cell::from_json(&serde_json::json!(-1), ColumnKind::U32), None);
        assert_eq!(Cell::from_json(&serde_json::Value::Null, ColumnKind::U32), Some(Cell::Null));
        assert_eq!(Cell::F64(f64::NAN).to_json(), serde_json::Value::Null);
        let floats: Vec<f64> = [Cell::U32(3), Cell::Bool(true), Cell::I64(-2)].iter().map(Cell::as_f64).collect();
        assert_eq!(floats, [3.0, 1.0, -2.0]);
        assert!(Cell::Null.as_f64().is_nan() && Cell::Str("x".into()).as_f64().is_nan());
        // The names a manifest stores the kinds by.
        assert_eq!(serde_json::to_string(&ColumnKind::SETTINGS).unwrap(), r#"["f64","i64","bool","str"]"#);
        assert_eq!(serde_json::to_string(&ColumnKind::U32).unwrap(), r#""u32""#);
    }
}
