//! gaitsweep's designs and indices against SALib 1.6.0 itself, run in a
//! virtual environment with the pinned SALib (target/test-venv-salib, from
//! tests/python/salib-requirements.txt): the fixtures the unit tests of
//! tests/designs/ read are what tests/python/make_salib_fixtures.py writes
//! with that SALib, byte for byte.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_fixtures_are_what_the_pinned_salib_writes() {
    let d = scratch("salib-fixtures");
    let script = root().join("tests/python/make_salib_fixtures.py");
    let o = Command::new(salib_python()).arg(&script).arg(&*d).output().unwrap();
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let committed = root().join("tests/fixtures/salib");
    let mut names: Vec<String> = std::fs::read_dir(&committed)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    names.sort();
    let mut written: Vec<String> =
        std::fs::read_dir(&*d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    written.sort();
    assert_eq!(written, names, "the script writes exactly the committed fixtures");
    for n in &names {
        assert!(bytes(&d.join(n)) == bytes(&committed.join(n)), "{n}: the committed fixture is not what SALib writes");
    }
}
