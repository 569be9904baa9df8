//! The outputs a table is made from, as the tables read them: a report's
//! CSV (every value as written) and `locate`'s `thresholds.parquet`.

use std::path::{Path, PathBuf};

use super::Error;

/// A CSV table: its header and rows, as text.
#[derive(Debug, Clone)]
pub struct Csv {
    pub path: PathBuf,
    pub headers: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// One row of a [`Csv`].
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    csv: &'a Csv,
    i: usize,
}

impl Csv {
    pub fn read(path: &Path) -> Result<Csv, Error> {
        let csv_err = |source| Error::Csv { path: path.to_path_buf(), source };
        let mut r = csv::Reader::from_path(path).map_err(csv_err)?;
        let headers = r.headers().map_err(csv_err)?.iter().map(str::to_string).collect();
        let rows = r
            .records()
            .map(|rec| rec.map(|rec| rec.iter().map(str::to_string).collect()))
            .collect::<Result<_, _>>()
            .map_err(csv_err)?;
        Ok(Csv { path: path.to_path_buf(), headers, rows })
    }

    fn index(&self, column: &str) -> Result<usize, Error> {
        self.headers
            .iter()
            .position(|h| h == column)
            .ok_or_else(|| Error::Column { path: self.path.clone(), column: column.to_string() })
    }

    pub fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        (0..self.rows.len()).map(|i| Row { csv: self, i })
    }

    /// The rows whose numeric columns have the values given.
    pub fn matching(&self, conditions: &[(&str, f64)]) -> Result<Vec<Row<'_>>, Error> {
        let mut out = Vec::new();
        for r in self.rows() {
            let mut all = true;
            for (c, v) in conditions {
                all &= r.number(c)? == Some(*v);
            }
            if all {
                out.push(r);
            }
        }
        Ok(out)
    }

    /// The one row that has the values given (and `text` columns).
    pub fn one(&self, conditions: &[(&str, f64)], text: &[(&str, &str)]) -> Result<Row<'_>, Error> {
        let mut found = Vec::new();
        for r in self.matching(conditions)? {
            let mut all = true;
            for (c, v) in text {
                all &= r.text(c)? == *v;
            }
            if all {
                found.push(r);
            }
        }
        match found.as_slice() {
            [r] => Ok(*r),
            _ => {
                let what: Vec<String> = conditions
                    .iter()
                    .map(|(c, v)| format!("{c} = {v}"))
                    .chain(text.iter().map(|(c, v)| format!("{c} = {v}")))
                    .collect();
                Err(Error::Rows { path: self.path.clone(), what: what.join(", "), found: found.len() })
            }
        }
    }

    /// The distinct values of a numeric column, ascending (nulls left out).
    pub fn levels(&self, column: &str) -> Result<Vec<f64>, Error> {
        let mut v = Vec::new();
        for r in self.rows() {
            if let Some(x) = r.number(column)? {
                v.push(x);
            }
        }
        v.sort_by(f64::total_cmp);
        v.dedup();
        Ok(v)
    }
}

impl Row<'_> {
    pub fn text(&self, column: &str) -> Result<&str, Error> {
        Ok(self.csv.rows[self.i].get(self.csv.index(column)?).map_or("", String::as_str))
    }

    /// A number; `None` where the cell is empty (null).
    pub fn number(&self, column: &str) -> Result<Option<f64>, Error> {
        let t = self.text(column)?;
        match t {
            "" => Ok(None),
            "true" => Ok(Some(1.0)),
            "false" => Ok(Some(0.0)),
            _ => t.parse().map(Some).map_err(|_| Error::Number {
                path: self.csv.path.clone(),
                column: column.to_string(),
                value: t.to_string(),
            }),
        }
    }

    /// A number that must be there.
    pub fn value(&self, column: &str) -> Result<f64, Error> {
        self.number(column)?.ok_or_else(|| Error::Null { path: self.csv.path.clone(), column: column.to_string() })
    }
}

/// `locate`'s answer per cell (`thresholds.parquet`), as a CSV-like table.
pub fn thresholds(dir: &Path) -> Result<Csv, Error> {
    use gaitsweep::export::Column;
    let path = dir.join("thresholds.parquet");
    let (table, _) =
        gaitsweep::export::read_parquet(&path).map_err(|source| Error::Io { path: path.clone(), source })?;
    let headers: Vec<String> = table.columns.iter().map(|(n, _)| n.clone()).collect();
    let text = |c: &Column, i: usize| -> String {
        match c {
            Column::Str(v) => v[i].clone(),
            Column::Bool(v) => v[i].to_string(),
            Column::OptBool(v) => v[i].map_or(String::new(), |b| b.to_string()),
            _ => table_number(c, i).map_or(String::new(), |x| x.to_string()),
        }
    };
    let rows = (0..table.rows()).map(|i| table.columns.iter().map(|(_, c)| text(c, i)).collect()).collect();
    Ok(Csv { path, headers, rows })
}

fn table_number(c: &gaitsweep::export::Column, i: usize) -> Option<f64> {
    use gaitsweep::export::Column;
    match c {
        Column::F64(v) => Some(v[i]).filter(|x| !x.is_nan()),
        Column::I64(v) => Some(v[i] as f64),
        Column::U32(v) => Some(f64::from(v[i])),
        Column::OptI64(v) => v[i].map(|x| x as f64),
        _ => None,
    }
}
