//! Parity with the reference implementation's golden data
//! (`../shared/reference/`), at the sidecars' tolerances.

use std::path::PathBuf;

fn reference_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference");
    assert!(dir.is_dir(), "golden data not found at {} (CI puts ../shared beside the checkout)", dir.display());
    dir
}

fn check(name: &str) -> gaitsweep::reference::Report {
    let report = gaitsweep::reference::verify(&reference_dir().join(name)).unwrap();
    for c in &report.columns {
        println!(
            "{:<20} max {:.3e} at row {:>4}  {:.3} of tolerance {}",
            c.column,
            c.max_abs,
            c.row,
            c.worst_fraction,
            if c.passed() { "ok" } else { "FAIL" }
        );
    }
    println!(
        "falls: reference {}, mismatched rows {:?}; notes {:?}",
        report.reference_falls, report.fall_mismatches, report.notes
    );
    report
}

#[test]
fn stride_map_matches_the_reference() {
    let r = check("stride_map.csv");
    assert_eq!(r.rows, 240);
    assert_eq!(r.reference_falls, 36);
    assert!(r.passed());
}

#[test]
fn learning_run_matches_the_reference() {
    let r = check("learn_split_default.csv");
    assert_eq!(r.rows, 230);
    assert!(r.passed());
}
