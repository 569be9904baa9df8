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

/// The golden data's SHA-256, as the authors' implementation produced it:
/// `tests/reference/` is the golden data (its README says how it was
/// made), so a case edited, added or lost fails here, not silently.
const GOLDEN: [(&str, &str); 4] = [
    ("learn_split_default.csv", "023af917c660f51dcda2335d17fed6d47d3d1b8bfad7866ae26b29a675074fbb"),
    ("learn_split_default.toml", "d34f1c95f87ce7e48a12bf33dd186568c166ea6e368f3da0fbd24683e57865f8"),
    ("stride_map.csv", "6ace1b19809810e2f55c6c42230947de7b53373099cd0a9227e5bd4969b3cbf4"),
    ("stride_map.toml", "74142a802bd612381c266ded18d609be1e94e679b91933c8e85de9b519a723e8"),
];

#[test]
fn the_golden_data_is_the_reference_implementations_bytes() {
    use sha2::{Digest, Sha256};
    let dir = reference_dir();
    let names = golden_files(&dir);
    assert_eq!(names, GOLDEN.map(|(n, _)| n.to_string()), "the golden cases in {}", dir.display());
    for (name, want) in GOLDEN {
        let have = Sha256::digest(std::fs::read(dir.join(name)).unwrap());
        let have: String = have.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(have, want, "tests/reference/{name} is not the golden data's bytes");
    }
}
