//! `--where COLUMN=VALUE`: which panels a report draws. A condition names a
//! swept column and one value or a list of values (any of them); a panel is
//! drawn when its fixed values pass every condition, and a condition on an
//! axis a figure plots along (the learning rate's rows, the noise levels)
//! restricts what that figure draws. The tables stay whole; relative
//! learning is still computed on every job. Values are matched as a spec's
//! `output.trace_where` matches them ([`same_value`]: numbers to 1e-12
//! relative, names equal, booleans as 1 and 0).

use super::data::{Data, REPLICATE, distinct, value_text};
use super::error::ReportError;
use crate::diagnostics::{did_you_mean, nearest};
use crate::sweep::spec::same_value;

/// The conditions, each a swept column and the values (as the summary's
/// keys) that pass.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Selection {
    conditions: Vec<(String, Vec<f64>)>,
}

impl Selection {
    /// The conditions `wheres` over the sweep in `data`, each checked.
    pub fn new(data: &Data, wheres: &[(String, toml::Value)]) -> Result<Selection, ReportError> {
        let mut conditions: Vec<(String, Vec<f64>)> = Vec::new();
        for (column, value) in wheres {
            if column == REPLICATE {
                return Err(ReportError::WhereReplicate);
            }
            if !data.swept.contains(column) {
                let hint = did_you_mean(nearest(column, data.swept.iter().map(String::as_str)));
                return Err(ReportError::WhereNotSwept { column: column.clone(), hint, swept: data.swept.clone() });
            }
            if conditions.iter().any(|(c, _)| c == column) {
                return Err(ReportError::WhereTwice(column.clone()));
            }
            let axis = distinct(data.col(column).into_iter().map(|x| vec![x]).collect());
            let wanted = match value {
                toml::Value::Array(a) => a.clone(),
                v => vec![v.clone()],
            };
            let mut keys = Vec::new();
            for w in &wanted {
                let hit = axis.iter().map(|k| k[0]).find(|&x| matches(data, column, x, w));
                let Some(x) = hit else {
                    let values = axis.iter().map(|k| value_text(&data.labels, column, k[0])).collect();
                    return Err(ReportError::WhereNoMatch { column: column.clone(), value: text(w), values });
                };
                keys.push(x);
            }
            conditions.push((column.clone(), keys));
        }
        Ok(Selection { conditions })
    }

    /// Whether there are no conditions.
    pub fn is_empty(&self) -> bool {
        self.conditions.is_empty()
    }

    /// Whether value `x` of `column` passes (any value of a column without a condition).
    pub fn passes(&self, column: &str, x: f64) -> bool {
        (self.conditions.iter())
            .filter(|(c, _)| c == column)
            .all(|(_, keys)| keys.iter().any(|k| k.total_cmp(&x).is_eq()))
    }

    /// Whether the values `xs` of `columns` all pass.
    pub fn passes_all(&self, columns: &[&str], xs: &[f64]) -> bool {
        columns.iter().zip(xs).all(|(c, x)| self.passes(c, *x))
    }

    /// The conditions in words, for `report.md`.
    pub fn words(&self, data_labels: &super::data::Labels) -> String {
        (self.conditions.iter())
            .map(|(c, keys)| {
                let vals: Vec<String> = keys.iter().map(|k| value_text(data_labels, c, *k)).collect();
                format!("{c} = {}", vals.join(" or "))
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A TOML value as the user wrote it (a string without its quotes).
fn text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Whether the summary's key `x` of `column` is the value `w`.
fn matches(data: &Data, column: &str, x: f64, w: &toml::Value) -> bool {
    match (data.labels.get(column), w) {
        (Some(_), toml::Value::String(s)) => value_text(&data.labels, column, x) == *s,
        (Some(_), _) => false,
        (None, toml::Value::Boolean(b)) => x == if *b { 1.0 } else { 0.0 },
        (None, w) => same_value(&toml::Value::Float(x), w),
    }
}
