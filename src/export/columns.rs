//! The columns of a table as the guide's column dictionary lists them
//! (docs/guide/src/output.md, whose `columns:TABLE` regions
//! tests/generated_docs.rs makes from these lists): each writer says which
//! columns it writes from the same list or code it writes them with.
//!
//! A documented column is a name, or a pattern standing for a family of
//! columns whose names depend on the sweep: `<swept path>`, `<phase>.sla_late`,
//! `<measure>_sd`; each `<...>` stands for any text.

use arrow_schema::DataType;

/// A column, or a family of columns, of a written table, and the Arrow
/// types it is written with (more than one where the family's columns
/// differ in type, as swept paths do).
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnDoc {
    pub name: String,
    pub types: Vec<DataType>,
}

impl ColumnDoc {
    pub fn new(name: impl Into<String>, data_type: DataType) -> Self {
        ColumnDoc { name: name.into(), types: vec![data_type] }
    }

    /// A family of columns of any of `types`.
    pub fn family(name: impl Into<String>, types: &[DataType]) -> Self {
        ColumnDoc { name: name.into(), types: types.to_vec() }
    }

    /// Whether the name is a pattern (holds a `<...>`).
    pub fn is_pattern(&self) -> bool {
        self.name.contains('<')
    }

    /// Whether a written column named `column` is one of this entry's: its
    /// name, or the pattern with each `<...>` standing for any text that
    /// is not empty.
    pub fn matches(&self, column: &str) -> bool {
        glob(&self.name, column)
    }
}

/// `pattern` (text with `<...>` placeholders) matches `text`.
fn glob(pattern: &str, text: &str) -> bool {
    match pattern.find('<') {
        None => pattern == text,
        Some(at) => {
            let Some(rest) = text.strip_prefix(&pattern[..at]) else { return false };
            let after = pattern[at..].find('>').map_or("", |e| &pattern[at + e + 1..]);
            // The placeholder takes at least one character, then the rest must match.
            (1..=rest.len()).filter(|&k| rest.is_char_boundary(k)).any(|k| glob(after, &rest[k..]))
        }
    }
}

/// The columns of a table as built: each name with its type (a writer's
/// builder run on no rows gives its columns).
pub fn of_table(table: &super::Table) -> Vec<ColumnDoc> {
    table.columns.iter().map(|(n, c)| ColumnDoc::new(n.clone(), c.data_type())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_stand_for_any_text_and_names_for_themselves() {
        let d = |n: &str| ColumnDoc::new(n, DataType::Float64);
        assert!(d("<phase>.sla_late").matches("split.sla_late"));
        assert!(d("<phase>.sla_late").matches("a.b.sla_late"));
        assert!(!d("<phase>.sla_late").matches(".sla_late"));
        assert!(!d("<phase>.sla_late").matches("split.sla_early"));
        assert!(d("<path>/<of>").matches("noise.motor_unresolved/learner.exploration_std"));
        assert!(!d("<path>/<of>").matches("noise.motor_unresolved"));
        assert!(d("data_<measure>_sd").matches("data_energy_rate_sd"));
        assert!(d("job_id").matches("job_id") && !d("job_id").matches("job_ids"));
        assert!(d("<measure>_sd").is_pattern() && !d("job_id").is_pattern());
    }
}
