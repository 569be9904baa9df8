//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod docs;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_gaitsweep")
}

pub fn gaitsweep(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("binary runs")
}

pub fn gaitsweep_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin()).args(args).current_dir(dir).output().expect("binary runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}\nstdout: {}\nstderr: {}", o.status.code(), stdout(o), stderr(o));
}

/// A fresh scratch folder for one test: a `tempfile::TempDir` with a unique
/// name in the system temp directory, removed with everything in it when
/// the value is dropped, also when the test fails or panics. It derefs to
/// its `Path` (`d.join(..)`, `s(&d)`); hold it for the test's life.
pub struct Scratch(tempfile::TempDir);

impl std::ops::Deref for Scratch {
    type Target = Path;

    fn deref(&self) -> &Path {
        self.0.path()
    }
}

/// A new [`Scratch`] folder whose name starts with `gaitsweep-{name}-`.
pub fn scratch(name: &str) -> Scratch {
    let prefix = format!("gaitsweep-{name}-");
    Scratch(
        tempfile::Builder::new().prefix(&prefix).tempdir().unwrap_or_else(|e| panic!("scratch folder {prefix}*: {e}")),
    )
}

/// Every file under `dir`, sorted (none if it does not exist).
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for p in entries.filter_map(Result::ok).map(|e| e.path()) {
            if p.is_dir() { walk(&p, out) } else { out.push(p) }
        }
    }
    let mut out = Vec::new();
    walk(dir, &mut out);
    out.sort();
    out
}

/// Every file under `dir` with its size, one per line, for an assertion
/// message: the scratch folder itself is gone once the failing test unwinds.
pub fn listing(dir: &Path) -> String {
    let line = |p: &PathBuf| format!("{} ({} bytes)", p.display(), std::fs::metadata(p).map_or(0, |m| m.len()));
    files_under(dir).iter().map(line).collect::<Vec<_>>().join("\n")
}

/// A child process that is killed and reaped when dropped, so a test that
/// fails or panics while it runs leaves no process behind.
pub struct KillOnDrop(Option<std::process::Child>);

impl KillOnDrop {
    pub fn spawn(cmd: &mut Command) -> KillOnDrop {
        KillOnDrop(Some(cmd.spawn().expect("the child process starts")))
    }

    pub fn child(&mut self) -> &mut std::process::Child {
        self.0.as_mut().expect("the child is still held")
    }

    /// Waits for the child to exit on its own and collects its output.
    pub fn wait_with_output(mut self) -> Output {
        self.0.take().expect("the child is still held").wait_with_output().expect("the child can be waited for")
    }
}

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if let Some(child) = &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Writes a spec file and returns its path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small sweep: 200 strides per job, 2 x 2 grid with a boolean axis, a
/// zipped pair, 3 replicates (24 jobs), traces for a subset.
pub const SMALL_SPEC: &str = r#"
name = "small"
replicates = 3
seed = 11

[base]
preset = "reference"
protocol = "classic-split"

[set]
"protocol.strides" = 200
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 20.0

[grid]
"learner.learning_rate" = [5e-5, 1e-4]
"learner.internal_model" = [true, false]

[[zip]]
"noise.motor_unresolved" = { values = [0.0, 0.5], multiples_of = "learner.exploration_std" }
"noise.energy_additive" = [0.0, 1e-5]

[output]
traces = "subset"
trace_where = { "learner.internal_model" = true }
trace_replicates = [0]
trace_every = 4
"#;

/// Reads a file's bytes.
pub fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The jobs recorded as finished in the sweep folder `dir` (its parts and
/// journals, read through the store): job id -> the bits of its wall time,
/// which a job run again would not repeat.
pub fn finished_jobs(dir: &Path) -> std::collections::BTreeMap<String, u64> {
    let store = gaitsweep::sweep::store::Store::new(dir);
    let m = store.read_manifest().unwrap().expect("a manifest");
    store.read_rows(&m.schema).unwrap().into_iter().map(|r| (r.id, r.wall_seconds.to_bits())).collect()
}

/// `DIR/timings.parquet` as job id -> the bits of its wall time.
pub fn merged_timings(dir: &Path) -> std::collections::BTreeMap<String, u64> {
    use gaitsweep::export::{Column, read_parquet};
    let (t, _) = read_parquet(&dir.join("timings.parquet")).unwrap();
    let (Some(Column::Str(ids)), Some(Column::F64(walls))) = (t.get("job_id"), t.get("wall_seconds")) else {
        panic!("timings.parquet without job_id and wall_seconds");
    };
    ids.iter().cloned().zip(walls.iter().map(|w| w.to_bits())).collect()
}

/// A virtual environment with the pinned readers, created on first use (once
/// per test binary: the two tests would otherwise race to build it). pip's
/// cache is target/pip-cache, and venv/pip get a scratch TMPDIR that is
/// removed afterwards: nothing is written outside target/ and that folder.
pub fn venv_python() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| make_venv("test-venv", "requirements.txt")).clone()
}

/// As [`venv_python`], with the pinned SALib 1.6.0 and what it runs on
/// (tests/python/salib-requirements.txt), in target/test-venv-salib.
pub fn salib_python() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| make_venv("test-venv-salib", "salib-requirements.txt")).clone()
}

/// The virtual environment target/`name` with tests/python/`requirements`
/// installed (made again when that file changes).
fn make_venv(name: &str, requirements: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let venv = root.join("target").join(name);
    let python = venv.join("bin/python");
    let reqs = root.join("tests/python").join(requirements);
    let stamp = venv.join("requirements.installed");
    let wanted = std::fs::read_to_string(&reqs).unwrap();
    if std::fs::read_to_string(&stamp).ok().as_deref() == Some(wanted.as_str()) && python.exists() {
        return python;
    }
    let tmp = scratch("pip");
    let st = Command::new("python3").args(["-m", "venv", "--clear"]).arg(&venv).env("TMPDIR", &*tmp).status().expect(
        "python3 is needed for the Python tests (and is on every machine of this project); it could not be started",
    );
    assert!(st.success(), "python3 -m venv failed");
    let st = Command::new(&python)
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "-r"])
        .arg(&reqs)
        .env("TMPDIR", &*tmp)
        .env("PIP_CACHE_DIR", root.join("target/pip-cache"))
        .status()
        .unwrap();
    assert!(st.success(), "pip could not install {} (PyPI must be reachable)", reqs.display());
    std::fs::write(&stamp, wanted).unwrap();
    python
}
