//! The column dictionary of `docs/guide/src/output.md`: each
//! `<!-- columns:TABLE -->` region is a table `| column | type | meaning |`
//! whose names and types come from the code's column list of TABLE
//! ([`code_lists`]) and whose meanings are the ones written in the region.
//!
//! A row names one column or several (`` `a`, `b` ``), or a run of the
//! code's list (`` `p_final_1` ... `p_final_8` ``); its type cell is made
//! from the code (all the types its columns have); its meaning is kept. A
//! column of the code's list without a row is an error (its meaning must
//! be written); a row naming a column the code no longer writes is dropped
//! from what the code makes, so the check fails on it and the update
//! removes it.

use arrow_schema::DataType;
use gaitsweep::export::columns::ColumnDoc;

/// Every documented table, by region name: its columns as the code lists them.
pub fn code_lists() -> Vec<(&'static str, Vec<ColumnDoc>)> {
    use gaitsweep::{biped, fit, landscape, report, search, sweep};
    let [entrainment, periods] = report::entrainment::columns();
    let mut traces = vec![ColumnDoc::new(sweep::merge::TRACE_JOB_COLUMN, DataType::Utf8)];
    traces.extend(gaitsweep::biped::trace::trace_columns());
    vec![
        ("summary", sweep::run::summary_columns(biped::result_columns())),
        ("timings", sweep::merge::timings_columns()),
        ("traces", traces),
        ("thresholds", search::locate::threshold_columns()),
        ("aggregate", report::aggregate::columns()),
        ("breakdown", report::breakdown::columns()),
        ("convergence", report::convergence::columns()),
        ("entrainment", entrainment),
        ("entrainment_periods", periods),
        ("sensitivity", report::sensitivity::columns()),
        ("fit", fit::output::fit_columns()),
        ("landscape", landscape::landscape_columns()),
    ]
}

/// A type as pyarrow prints it (the chapter's "Types" section).
pub fn type_name(t: &DataType) -> &'static str {
    match t {
        DataType::Float64 => "double",
        DataType::Int64 => "int64",
        DataType::UInt32 => "uint32",
        DataType::Boolean => "bool",
        DataType::Utf8 => "string",
        other => panic!("a table column of type {other}: name it in tests/generated_docs/columns.rs"),
    }
}

/// `a`, `a or b`, `a, b or c`.
fn types_text(types: &[DataType]) -> String {
    let names: Vec<&str> = types.iter().map(type_name).collect();
    match names.split_last() {
        None => String::new(),
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// One row of a region as written.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    names: Vec<String>,
    /// Written `first` ... `last`: the code's columns from one to the other.
    ranged: bool,
    meaning: String,
}

const HEADER: &str = "| column | type | meaning |\n| --- | --- | --- |\n";

/// The names of a row's first cell: `` `a`, `b` `` or `` `a` ... `b` ``.
fn names_of(cell: &str) -> Option<(Vec<String>, bool)> {
    let ranged = cell.contains(" ... ");
    let parts: Vec<&str> = if ranged { cell.split(" ... ").collect() } else { cell.split(", ").collect() };
    let names: Option<Vec<String>> =
        parts.iter().map(|p| p.trim().strip_prefix('`')?.strip_suffix('`').map(str::to_string)).collect();
    let names = names.filter(|n| !n.is_empty() && n.iter().all(|x| !x.is_empty() && !x.contains('`')))?;
    (!ranged || names.len() == 2).then_some((names, ranged))
}

/// The rows of a region's text.
fn parse(table: &str, text: &str) -> Result<Vec<Row>, String> {
    let body =
        text.strip_prefix(HEADER).ok_or_else(|| format!("columns:{table}: the region must start with {HEADER:?}"))?;
    let mut rows = Vec::new();
    for line in body.lines().filter(|l| !l.trim().is_empty()) {
        // A cell holds no `|` of its own (markdown's tables cannot), the
        // meaning excepted, which takes the rest of the line.
        let inner = line.strip_prefix('|').and_then(|l| l.strip_suffix('|'));
        let cells: Option<Vec<&str>> = inner.map(|l| l.splitn(3, '|').map(str::trim).collect());
        let (names, ranged, meaning) = match cells.as_deref() {
            Some([names, _, meaning]) => match names_of(names) {
                Some((n, r)) => (n, r, meaning.to_string()),
                None => {
                    return Err(format!(
                        "columns:{table}: row {line:?}: its first cell must be `name`, `a`, `b` or `a` ... `b`"
                    ));
                }
            },
            _ => return Err(format!("columns:{table}: row {line:?} is not `| column | type | meaning |`")),
        };
        rows.push(Row { names, ranged, meaning });
    }
    Ok(rows)
}

/// The code's columns a row stands for (indices into `code`), and the
/// names it gives that the code has not.
fn covered(row: &Row, code: &[ColumnDoc]) -> (Vec<usize>, Vec<String>) {
    let at = |n: &String| code.iter().position(|c| &c.name == n);
    if row.ranged {
        match (at(&row.names[0]), at(&row.names[1])) {
            (Some(a), Some(b)) if a <= b => ((a..=b).collect(), Vec::new()),
            _ => (Vec::new(), row.names.clone()),
        }
    } else {
        let stale = row.names.iter().filter(|n| at(n).is_none()).cloned().collect();
        (row.names.iter().filter_map(at).collect(), stale)
    }
}

/// The region's text as the code makes it from the written `text`: every
/// column of `code` in a row, in the code's order (a row where its first
/// column is), with its types; rows of columns the code no longer writes
/// left out (and named in the second value). An error names the columns
/// that have no row.
pub fn make(table: &str, code: &[ColumnDoc], text: &str) -> Result<(String, Vec<String>), String> {
    let rows = parse(table, text)?;
    let mut owner: Vec<Option<usize>> = vec![None; code.len()];
    let mut stale = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        let (cols, gone) = covered(row, code);
        stale.extend(
            gone.into_iter().map(|n| format!("columns:{table}: the row of `{n}`, which the code does not write")),
        );
        for c in cols {
            if let Some(other) = owner[c] {
                return Err(format!(
                    "columns:{table}: `{}` is in two rows ({} and {})",
                    code[c].name,
                    other + 1,
                    r + 1
                ));
            }
            owner[c] = Some(r);
        }
    }
    let missing: Vec<String> = code
        .iter()
        .zip(&owner)
        .filter(|(_, o)| o.is_none())
        .map(|(c, _)| format!("`{}` ({})", c.name, types_text(&c.types)))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "columns:{table}: the code writes {} without a row in docs/guide/src/output.md: add a row `| `name` | | meaning |` for each (the type is filled in)",
            missing.join(", ")
        ));
    }
    let mut out = HEADER.to_string();
    let mut done = vec![false; rows.len()];
    for r in owner.iter().flatten().copied() {
        if std::mem::replace(&mut done[r], true) {
            continue;
        }
        let cols: Vec<usize> = (0..code.len()).filter(|&c| owner[c] == Some(r)).collect();
        let mut types: Vec<DataType> = Vec::new();
        for c in &cols {
            for t in &code[*c].types {
                if !types.contains(t) {
                    types.push(t.clone());
                }
            }
        }
        let name = |c: &usize| format!("`{}`", code[*c].name);
        let names = if rows[r].ranged {
            format!("{} ... {}", name(&cols[0]), name(cols.last().expect("a ranged row covers its two ends")))
        } else {
            cols.iter().map(name).collect::<Vec<_>>().join(", ")
        };
        out.push_str(&format!("| {names} | {} | {} |\n", types_text(&types), rows[r].meaning));
    }
    Ok((out, stale))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code() -> Vec<ColumnDoc> {
        vec![
            ColumnDoc::new("job_id", DataType::Utf8),
            ColumnDoc::family("<swept path>", &[DataType::Float64, DataType::Boolean]),
            ColumnDoc::new("p_1", DataType::Float64),
            ColumnDoc::new("p_2", DataType::Float64),
            ColumnDoc::new("p_3", DataType::Float64),
            ColumnDoc::new("t_start", DataType::Float64),
            ColumnDoc::new("t_end", DataType::Float64),
        ]
    }

    #[test]
    fn rows_get_the_codes_names_and_types_and_keep_their_meaning() {
        let text = format!(
            "{HEADER}| `t_start`, `t_end` | ? | times |\n| `job_id` | int64 | the id |\n| `<swept path>` | | a value |\n| `p_1` ... `p_3` | double | set-points |\n"
        );
        let (made, stale) = make("x", &code(), &text).unwrap();
        assert_eq!(
            made,
            format!(
                "{HEADER}| `job_id` | string | the id |\n| `<swept path>` | double or bool | a value |\n| `p_1` ... `p_3` | double | set-points |\n| `t_start`, `t_end` | double | times |\n"
            )
        );
        assert!(stale.is_empty());
    }

    #[test]
    fn a_column_without_a_row_fails_and_a_row_of_a_column_gone_is_dropped() {
        let text = format!("{HEADER}| `job_id` | string | the id |\n| `p_1` ... `p_3` | double | set-points |\n");
        let e = make("x", &code(), &text).unwrap_err();
        assert_eq!(
            e,
            "columns:x: the code writes `<swept path>` (double or bool), `t_start` (double), `t_end` (double) without a row in docs/guide/src/output.md: add a row `| `name` | | meaning |` for each (the type is filled in)"
        );
        let text = format!(
            "{HEADER}| `job_id`, `gone` | string | the id |\n| `<swept path>` | | v |\n| `p_1` ... `p_3` | | p |\n| `t_start`, `t_end` | | t |\n| `old` | double | was |\n"
        );
        let (made, stale) = make("x", &code(), &text).unwrap();
        assert!(!made.contains("old") && !made.contains("gone"), "{made}");
        assert_eq!(
            stale,
            [
                "columns:x: the row of `gone`, which the code does not write",
                "columns:x: the row of `old`, which the code does not write"
            ]
        );
        assert!(make("x", &code(), "| a | b |\n").unwrap_err().contains("must start with"));
        let bad = format!("{HEADER}| job_id | string | the id |\n");
        assert!(make("x", &code(), &bad).unwrap_err().contains("its first cell must be"));
    }
}
