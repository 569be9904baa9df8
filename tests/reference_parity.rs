//! Parity with the reference implementation's golden data
//! (`tests/reference/`, see its README), at the sidecars' tolerances.

use std::path::{Path, PathBuf};

fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference")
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

/// The golden cases (`*.csv` and their `*.toml` sidecars) in a folder, by name.
fn golden_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv") || n.ends_with(".toml"))
        .collect();
    names.sort();
    names
}

/// The repository's copy against the project's shared golden data, where
/// that lies beside the checkout: every case there is here, byte for byte,
/// so that a new golden case is not silently missed. A clone on its own has
/// no such folder; the test then says it skips the cross-check.
#[test]
fn the_copy_agrees_with_the_shared_golden_data_when_present() {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference");
    if !shared.is_dir() {
        println!("skipping the cross-check: {} does not exist beside the checkout", shared.display());
        return;
    }
    let ours = reference_dir();
    let theirs = golden_files(&shared);
    assert!(!theirs.is_empty(), "{} holds no *.csv or *.toml", shared.display());
    let mut problems = Vec::new();
    for name in &theirs {
        let want = std::fs::read(shared.join(name)).unwrap();
        match std::fs::read(ours.join(name)) {
            Ok(have) if have == want => {}
            Ok(_) => problems.push(format!("tests/reference/{name} differs from {}", shared.join(name).display())),
            Err(_) => problems.push(format!("tests/reference/{name} is missing (copy it from {})", shared.display())),
        }
    }
    println!("cross-checked {} files against {}", theirs.len(), shared.display());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
