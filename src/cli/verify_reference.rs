//! `gaitsweep verify-reference`: a golden case replayed and compared.

use std::path::Path;

use super::CliError;

pub(super) fn verify_reference(csv: &Path) -> Result<(), CliError> {
    let report = crate::reference::verify(csv)
        .map_err(|e| if e.is_input() { CliError::input(e.to_string()) } else { CliError::failure(e.to_string()) })?;
    say!("{} case {}: {} rows", report.kind, csv.display(), report.rows);
    say!("{:<22} {:>12} {:>6}  {:<22} {:>9}", "column", "max |diff|", "row", "tolerance", "of tol");
    for c in &report.columns {
        say!(
            "{:<22} {:>12.3e} {:>6}  {:<22} {:>8.1}%  {}",
            c.column,
            c.max_abs,
            c.row,
            format!("{:.0e} + {:.0e}*|ref|", c.absolute, c.relative),
            100.0 * c.worst_fraction,
            if c.passed() { "ok" } else { "FAIL" }
        );
    }
    if report.kind == "stride_map" {
        say!(
            "falls: the reference fell in {} rows; rows where only one side fell: {}",
            report.reference_falls,
            if report.fall_mismatches.is_empty() {
                "none".to_string()
            } else {
                format!("{:?}", report.fall_mismatches)
            }
        );
    }
    for n in &report.notes {
        say!("note: {n}");
    }
    if report.passed() {
        say!("PASS");
        Ok(())
    } else {
        let failed = report.columns.iter().filter(|c| !c.passed()).count();
        Err(CliError::failure(format!(
            "{}: {failed} column(s) out of tolerance, {} fall mismatch(es)",
            csv.display(),
            report.fall_mismatches.len()
        )))
    }
}
