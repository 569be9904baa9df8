//! The merged summary as Polars and pandas (pyarrow) read it: dtypes, row
//! count and values agree with the Rust side. The test makes its own Python
//! virtual environment (target/test-venv) from tests/python/requirements.txt.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;

fn kind_name(k: gaitsweep::sweep::ColumnKind) -> &'static str {
    use gaitsweep::sweep::ColumnKind::*;
    match k {
        F64 => "float",
        I64 => "int",
        Str => "str",
        Bool => "bool",
        // The stride index of traces: no summary column has it.
        U32 => panic!("a summary column of kind {k:?}"),
    }
}

fn expected_from_rust(dir: &Path) -> serde_json::Value {
    use gaitsweep::sweep::store::Store;
    let store = Store::new(dir);
    let m = store.read_manifest().unwrap().unwrap();
    let rows = store.read_rows(&m.schema).unwrap();
    let columns: serde_json::Map<String, serde_json::Value> =
        m.schema.iter().map(|c| (c.name.clone(), kind_name(c.kind).into())).collect();
    // A few rows, every column, as the Rust side holds them.
    let mut values = Vec::new();
    for r in rows.iter().take(4) {
        let mut obj = serde_json::Map::new();
        for (c, cell) in m.schema.iter().zip(&r.row) {
            obj.insert(c.name.clone(), cell.to_json());
        }
        values.push(serde_json::Value::Object(obj));
    }
    serde_json::json!({
        "rows": m.jobs,
        "columns": columns,
        "values": values,
        "metadata_keys": ["gaitsweep.sweep_spec", "gaitsweep.base_config", "gaitsweep.version", "gaitsweep.git_revision", "gaitsweep.overrides"],
    })
}

#[test]
fn polars_and_pandas_read_the_summary_with_the_right_types_and_values() {
    let d = scratch("python");
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let out = d.join("out");
    ok(&gaitsweep(&["run", s(&spec), "--out", s(&out)]));
    let expected = expected_from_rust(&out);
    // The summary has every kind of column.
    let kinds: std::collections::HashSet<_> =
        expected["columns"].as_object().unwrap().values().map(|v| v.as_str().unwrap().to_string()).collect();
    for k in ["float", "int", "str", "bool"] {
        assert!(kinds.contains(k), "no {k} column");
    }
    let exp_path = d.join("expected.json");
    std::fs::write(&exp_path, serde_json::to_string_pretty(&expected).unwrap()).unwrap();
    let python = venv_python();
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_summary.py");
    let o = Command::new(&python).arg(&script).arg(out.join("summary.parquet")).arg(&exp_path).output().unwrap();
    println!("{}", stdout(&o));
    assert!(o.status.success(), "python check failed:\n{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).starts_with("ok: 24 rows"));
}

#[test]
fn the_shipped_sweeps_run_end_to_end_and_load_in_polars() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let d = scratch("shipped");
    for (name, jobs) in [("quick", 36), ("noise_breakdown", 1296)] {
        let spec = root.join(format!("sweeps/{name}.toml"));
        let out = d.join(name);
        let o = gaitsweep(&["run", s(&spec), "--out", s(&out)]);
        ok(&o);
        let code = format!(
            "import polars as pl\n\
             df = pl.read_parquet('{}')\n\
             assert df.height == {jobs}, df.height\n\
             assert df['status'].dtype == pl.String and df['learner.learning_rate'].dtype == pl.Float64\n\
             assert df['fell'].dtype == pl.Boolean and df['strides'].dtype == pl.Int64\n\
             ok = df.filter(pl.col('status') == 'ok')\n\
             assert ok.height > 0\n\
             g = ok.group_by('learner.learning_rate').agg(pl.col('split.sla_late').mean(), pl.len())\n\
             print(g.sort('learner.learning_rate'))\n",
            out.join("summary.parquet").display()
        );
        let py = Command::new(venv_python()).args(["-c", &code]).output().unwrap();
        println!("{name}: {}", stdout(&py));
        assert!(py.status.success(), "{name}: {}{}", stdout(&py), stderr(&py));
    }
}
