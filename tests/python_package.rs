//! The Python package (pyproject.toml, python/), installed as a user
//! installs it: `pip install .` into a virtual environment of its own
//! (target/python-package-venv, with the pinned tools of
//! tests/python/package-requirements.txt). Then its pytest suite
//! (tests/python/package: the package against this binary), `mypy
//! --strict` on the package and on examples/python_api.py (which also
//! runs), the example notebook executed by nbclient, and the wheel's
//! `gaitsweep` command on the command line's own smoke tests against this
//! binary, the Python snippets of the package's readme (python/README.md)
//! and those of the documentation that tests/docs.rs leaves to this test
//! (its `package` directive). Every test that needs the environment has
//! `installed_package` in its name (`cargo test -- --skip
//! installed_package` leaves them out where PyPI cannot be reached).
//!
//! The build is pip's, with maturin from PyPI in pip's build environment
//! (pinned by the requirements as constraints), in cargo's `dev` profile
//! instead of `release`: fat LTO takes minutes on two cores and changes
//! no result, and the dev profile reuses what cargo compiled for the
//! other tests where the dependencies' features agree. Everything is
//! written under target/ and the tests' scratch folders.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

use common::docs::{Snippet, documentation_snippets, snippets};
use common::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The longest a step may take (a build from nothing on two cores is a few
/// minutes): past it the step is killed and the test fails saying which.
const STEP_LIMIT: Duration = Duration::from_secs(30 * 60);

/// Runs `cmd` to its end, or kills it after [`STEP_LIMIT`].
fn finish(what: &str, cmd: &mut Command) -> Output {
    let mut child = KillOnDrop::spawn(cmd.stdout(Stdio::piped()).stderr(Stdio::piped()));
    let started = Instant::now();
    // The pipes are drained by a thread each, so a chatty step cannot block.
    let out = child.child().stdout.take().expect("piped");
    let err = child.child().stderr.take().expect("piped");
    let drain = |mut r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let (out, err) = (drain(Box::new(out)), drain(Box::new(err)));
    let status = loop {
        if let Some(status) = child.child().try_wait().expect("the step can be waited for") {
            break status;
        }
        assert!(started.elapsed() < STEP_LIMIT, "{what}: still running after {STEP_LIMIT:?}; killed");
        std::thread::sleep(Duration::from_millis(200));
    };
    Output { status, stdout: out.join().expect("drained"), stderr: err.join().expect("drained") }
}

fn succeed(what: &str, cmd: &mut Command) -> Output {
    let o = finish(what, cmd);
    assert!(o.status.success(), "{what}: exit {:?}\nstdout:\n{}\nstderr:\n{}", o.status.code(), stdout(&o), stderr(&o));
    o
}

/// The virtual environment with the package installed from this checkout.
struct Venv {
    dir: PathBuf,
}

impl Venv {
    fn bin(&self, name: &str) -> PathBuf {
        self.dir.join("bin").join(name)
    }

    /// A command of the environment, with its `bin` first on PATH (the
    /// notebook's kernel is started as `python`), no bytecode written into
    /// the repository, and pip's cache under target/.
    fn command(&self, program: &str) -> Command {
        let mut cmd = Command::new(self.bin(program));
        let path = std::env::var_os("PATH").unwrap_or_default();
        let mut paths = vec![self.dir.join("bin")];
        paths.extend(std::env::split_paths(&path));
        cmd.env("PATH", std::env::join_paths(paths).expect("PATH entries join"))
            .env("VIRTUAL_ENV", &self.dir)
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .env("PIP_CACHE_DIR", root().join("target/pip-cache"))
            .env("PIP_DISABLE_PIP_VERSION_CHECK", "1");
        cmd
    }
}

fn venv() -> &'static Venv {
    static VENV: OnceLock<Venv> = OnceLock::new();
    VENV.get_or_init(make_venv)
}

/// Creates the environment (once per requirements file: a stamp records
/// what it holds) and installs the package into it (every time: the
/// source may have changed; cargo rebuilds only what did).
fn make_venv() -> Venv {
    let dir = root().join("target/python-package-venv");
    let venv = Venv { dir: dir.clone() };
    let reqs = root().join("tests/python/package-requirements.txt");
    let stamp = dir.join("requirements.installed");
    let wanted = std::fs::read_to_string(&reqs).unwrap();
    let tmp = scratch("python-package-build");
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) || !venv.bin("python").exists() {
        let mut make = Command::new("python3");
        make.args(["-m", "venv", "--clear"]).arg(&dir).env("TMPDIR", &*tmp);
        succeed("python3 -m venv (python3 is needed for the Python package's tests)", &mut make);
        let mut install = venv.command("python");
        install.args(["-m", "pip", "install", "--quiet", "-r"]).arg(&reqs).env("TMPDIR", &*tmp);
        succeed("pip install -r tests/python/package-requirements.txt (PyPI must be reachable)", &mut install);
        std::fs::write(&stamp, wanted).unwrap();
    }
    let mut package = venv.command("python");
    package
        .args(["-m", "pip", "install", "--quiet", "--no-deps", "--force-reinstall"])
        .args(["--config-settings", "maturin.build-args=--profile dev"])
        .arg(root())
        .env("PIP_CONSTRAINT", &reqs)
        .env("TMPDIR", &*tmp);
    succeed("pip install . (the package, built by maturin)", &mut package);
    venv
}

/// The package's tests and the commands' run one at a time: the suite
/// times a run and interrupts one, which a sweep beside it would slow.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[test]
fn the_installed_package_passes_its_pytest_suite() {
    let v = venv();
    let _one = serial();
    let tmp = scratch("pytest");
    let mut pytest = v.command("python");
    pytest
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "--basetemp"])
        .arg(tmp.join("basetemp"))
        .arg(root().join("tests/python/package"))
        .current_dir(root())
        .env("GAITSWEEP_BIN", bin())
        .env("GAITSWEEP_REPO", root())
        .env("GAITSWEEP_VERSION", env!("CARGO_PKG_VERSION"))
        .env("TMPDIR", &*tmp);
    let o = succeed("pytest tests/python/package", &mut pytest);
    println!("{}", stdout(&o));
}

#[test]
fn mypy_strict_accepts_the_installed_package_and_the_example_which_runs() {
    let v = venv();
    let _one = serial();
    let tmp = scratch("mypy");
    for (what, target) in
        [("the package", root().join("python/gaitsweep")), ("the example", root().join("examples/python_api.py"))]
    {
        let mut mypy = v.command("python");
        mypy.args(["-m", "mypy", "--strict", "--cache-dir"]).arg(tmp.join("cache")).arg(&target).current_dir(&*tmp);
        let o = succeed(&format!("mypy --strict on {what}"), &mut mypy);
        assert!(stdout(&o).starts_with("Success: no issues found"), "{what}: {}", stdout(&o));
    }
    let mut example = v.command("python");
    example.arg(root().join("examples/python_api.py")).current_dir(&*tmp).env("TMPDIR", &*tmp);
    let o = succeed("examples/python_api.py", &mut example);
    assert!(stdout(&o).contains(&format!("gaitsweep {}", env!("CARGO_PKG_VERSION"))), "{}", stdout(&o));
    assert!(tmp.join("results/python-api/quick/summary.parquet").is_file(), "{}", listing(&tmp));
}

/// Executes the notebook with nbclient in a kernel of the environment; the
/// notebook writes into its working folder, a scratch one.
#[test]
fn the_example_notebook_executes_with_the_installed_package() {
    let v = venv();
    let _one = serial();
    let tmp = scratch("notebook");
    let run = "import sys, nbformat\n\
               from nbclient import NotebookClient\n\
               nb = nbformat.read(sys.argv[1], as_version=4)\n\
               NotebookClient(nb, timeout=900, kernel_name='python3', resources={'metadata': {'path': sys.argv[2]}}).execute()\n\
               errors = [o for c in nb.cells if c.cell_type == 'code' for o in c.outputs if o.output_type == 'error']\n\
               assert not errors, errors\n\
               print('executed', sum(c.cell_type == 'code' for c in nb.cells), 'code cells')\n";
    let mut nb = v.command("python");
    nb.args(["-c", run])
        .arg(root().join("examples/python_notebook.ipynb"))
        .arg(&*tmp)
        .current_dir(&*tmp)
        .env("TMPDIR", &*tmp)
        .env("JUPYTER_PLATFORM_DIRS", "1")
        .env("JUPYTER_DATA_DIR", tmp.join("jupyter/data"))
        .env("JUPYTER_RUNTIME_DIR", tmp.join("jupyter/runtime"))
        .env("JUPYTER_CONFIG_DIR", tmp.join("jupyter/config"))
        .env("IPYTHONDIR", tmp.join("ipython"))
        .env("MPLCONFIGDIR", tmp.join("matplotlib"));
    let o = succeed("the example notebook", &mut nb);
    assert!(stdout(&o).starts_with("executed "), "{}", stdout(&o));
}

/// The package's readme (python/README.md, its page on an index) runs: its
/// Python snippets in order, as a reader in a clone would run them (in a
/// scratch folder holding a copy of sweeps/), with the package installed.
#[test]
fn the_installed_packages_readme_runs() {
    let v = venv();
    let _one = serial();
    let tmp = scratch("readme");
    copy_folders(&tmp, &["sweeps"]);
    let readme = std::fs::read_to_string(root().join("python/README.md")).unwrap();
    let script: String = snippets(&readme).into_iter().filter(|s| s.lang == "python").map(|s| s.body).collect();
    assert!(script.contains("gaitsweep.run("), "python/README.md's snippets no longer run a sweep");
    let mut python = v.command("python");
    python
        .args(["-c", &script])
        .current_dir(&*tmp)
        .env("TMPDIR", &*tmp)
        .env("MPLBACKEND", "Agg")
        .env("MPLCONFIGDIR", tmp.join("matplotlib"));
    succeed("python/README.md's Python snippets", &mut python);
    assert!(tmp.join("results/quick/summary.parquet").is_file(), "{}", listing(&tmp));
}

/// Copies of the repository's `folders` in `dir`, as a reader's clone has them.
fn copy_folders(dir: &Path, folders: &[&str]) {
    for folder in folders {
        std::fs::create_dir_all(dir.join(folder)).unwrap();
        for e in std::fs::read_dir(root().join(folder)).unwrap().filter_map(Result::ok) {
            std::fs::copy(e.path(), dir.join(folder).join(e.file_name())).unwrap();
        }
    }
}

/// The documentation's Python snippets that import the package (directive
/// `package`, which tests/docs.rs leaves here): each in its own
/// interpreter of the package's environment, in the order the
/// documentation is read, in one folder holding copies of `sweeps/` and
/// `protocols/`, as a reader in a clone would run them.
#[test]
fn the_documentations_snippets_run_with_the_installed_package() {
    let marked: Vec<(String, Snippet)> =
        documentation_snippets(&root()).into_iter().filter(|(_, s)| s.needs_the_package()).collect();
    for file in ["README.md", "docs/guide/src/python.md"] {
        assert!(marked.iter().any(|(f, _)| f == file), "{file} has no Python snippet of the package");
    }
    let all: String = marked.iter().map(|(_, s)| s.body.as_str()).collect();
    for call in ["gaitsweep.run(", "gaitsweep.plan(", "gaitsweep.fit(", "gaitsweep.simulate(", "plt.subplots("] {
        assert!(all.contains(call), "the documentation's snippets of the package no longer call {call}");
    }
    let v = venv();
    let _one = serial();
    let tmp = scratch("docs-package");
    copy_folders(&tmp, &["sweeps", "protocols"]);
    for (file, s) in &marked {
        let mut python = v.command("python");
        python
            .args(["-c", &s.body])
            .current_dir(&*tmp)
            .env("TMPDIR", &*tmp)
            .env("MPLBACKEND", "Agg")
            .env("MPLCONFIGDIR", tmp.join("matplotlib"));
        succeed(&format!("{file}:{}: the ```python snippet", s.line), &mut python);
        println!("{file}:{}: ```python ran with the installed package", s.line);
    }
    for sweep in ["quick", "notebook_breakdown"] {
        assert!(tmp.join("results").join(sweep).join("summary.parquet").is_file(), "{sweep}: {}", listing(&tmp));
    }
    assert!(tmp.join("breakdown.png").is_file(), "the worked example's figure: {}", listing(&tmp));
}

/// What the binary and the wheel's command print, with the figures that
/// differ from run to run (wall time, rates, estimates) and the paths of
/// their own folders taken out.
fn steady(text: &str, own: &[&Path]) -> String {
    let mut text = text.to_string();
    for (k, p) in own.iter().enumerate() {
        text = text.replace(&p.display().to_string(), &format!("<folder {k}>"));
    }
    text.lines()
        .filter(|l| !l.starts_with("wall time ") && !l.contains("estimated run time") && !l.contains(" jobs/s"))
        .map(|l| match serde_json::from_str::<serde_json::Value>(l) {
            Ok(serde_json::Value::Object(mut v)) => {
                v.remove("wall_seconds");
                v.remove("us_per_stride");
                serde_json::Value::Object(v).to_string()
            }
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The command line's own smoke tests (tests/cli_simulate.rs and the
/// sweep engine's), run through the wheel's command and the binary.
#[test]
fn the_installed_packages_command_is_the_binary() {
    let v = venv();
    let _one = serial();
    let d = scratch("console");
    let quick = root().join("sweeps/quick.toml");
    let reference = root().join("tests/reference/stride_map.csv");
    let (ours, theirs) = (d.join("wheel"), d.join("binary"));
    let cases: Vec<Vec<String>> = [
        vec!["--version"],
        vec!["--help"],
        vec!["simulate", "--help"],
        vec!["simulate", "--strides", "50"],
        vec!["simulate", "--strides", "50", "--json", "--set", "learner.initial_set_points.0=-0.1"],
        vec!["simulate", "--set", "learner.learning_rat=1"],
        vec!["simulate", "--strides", "0"],
        vec!["simulate", "--bogus"],
        vec!["plan", s(&quick)],
        vec!["plan", "no-such-spec.toml"],
        vec!["verify-reference", s(&reference)],
        vec!["run", s(&quick), "--out", "OUT", "--set", "replicates=1"],
        vec!["run", s(&quick), "--out", "OUT", "--set", "replicates=1"],
        vec!["merge", "OUT"],
        vec!["report", "OUT"],
        vec!["merge", "no-such-folder"],
    ]
    .iter()
    .map(|a| a.iter().map(|x| x.to_string()).collect())
    .collect();
    for args in &cases {
        let with = |out: &Path| -> Vec<String> { args.iter().map(|a| a.replace("OUT", s(out))).collect() };
        let wheel = finish("the wheel's gaitsweep", v.command("gaitsweep").args(with(&ours)).current_dir(&*d));
        let binary = finish("the binary", Command::new(bin()).args(with(&theirs)).current_dir(&*d));
        assert_eq!(wheel.status.code(), binary.status.code(), "{args:?}: exit codes\n{}", stderr(&wheel));
        let own = [ours.as_path(), theirs.as_path()];
        for (stream, a, b) in [("stdout", stdout(&wheel), stdout(&binary)), ("stderr", stderr(&wheel), stderr(&binary))]
        {
            let (a, b) =
                (steady(&a, &own).replace("<folder 0>", "<out>"), steady(&b, &own).replace("<folder 1>", "<out>"));
            assert_eq!(a, b, "{args:?}: {stream} differs");
        }
    }
    for f in ["summary.parquet", "traces/traces.parquet"] {
        assert!(bytes(&ours.join(f)) == bytes(&theirs.join(f)), "{f}: the wheel's command wrote other bytes");
    }
}

#[test]
fn the_bindings_have_the_crates_version() {
    let manifest: toml::Table =
        toml::from_str(&std::fs::read_to_string(root().join("python/Cargo.toml")).unwrap()).unwrap();
    let version = manifest["package"]["version"].as_str().unwrap();
    assert_eq!(version, env!("CARGO_PKG_VERSION"), "python/Cargo.toml's version is the wheel's: keep it the crate's");
}

#[test]
fn run_from_returns_the_exit_code_without_ending_the_process() {
    let run = |args: &[&str]| gaitsweep::cli::run_from(args.iter().map(std::ffi::OsString::from));
    assert_eq!(run(&["gaitsweep", "--version"]), 0);
    // A usage error and a bad value: clap's exit code and the command's.
    assert_eq!(run(&["gaitsweep", "--no-such-flag"]), 2);
    assert_eq!(run(&["gaitsweep", "simulate", "--strides", "0"]), 2);
    assert_eq!(run(&["gaitsweep", "simulate", "--strides", "5", "--json"]), 0);
}

/// The packages of a build as `cargo tree` resolves them, each with the
/// features it is compiled with (a package seen both as a host and a
/// target dependency: the union).
fn resolved_features(args: &[&str]) -> std::collections::BTreeMap<String, std::collections::BTreeSet<String>> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut tree = Command::new(cargo);
    tree.args(["tree", "--offline", "--locked", "--prefix", "none", "--format", "{p} [{f}]"]).args(args);
    let o = succeed("cargo tree", tree.current_dir(root()));
    let mut out: std::collections::BTreeMap<String, std::collections::BTreeSet<String>> = Default::default();
    for line in stdout(&o).lines() {
        let (Some(open), Some(close)) = (line.find(" ["), line.rfind(']')) else { continue };
        let package = line.split(' ').take(2).collect::<Vec<_>>().join(" ");
        let features = line[open + 2..close].split(',').filter(|f| !f.is_empty()).map(str::to_string);
        out.entry(package).or_default().extend(features);
    }
    out
}

/// `pip install .` builds the compiled module in cargo's dev profile, and
/// reuses the engine and the dependencies `cargo test` compiled only where
/// every package the two builds share has the same features in both
/// (python/Cargo.toml's and the root's build-dependencies see to that).
/// A dependency that gains a feature on one side only fails here, by name,
/// instead of making the package's build compile the engine a second time.
#[test]
fn the_package_build_gives_shared_dependencies_the_test_builds_features() {
    let tests = resolved_features(&["-p", "gaitsweep", "--edges", "normal,build,dev"]);
    let package = resolved_features(&["-p", "gaitsweep-python", "--edges", "normal,build"]);
    let engine = format!("gaitsweep v{}", env!("CARGO_PKG_VERSION"));
    let shared = package.keys().filter(|p| tests.contains_key(*p)).count();
    assert!(tests.contains_key(&engine) && package.contains_key(&engine) && shared > 50, "{shared} shared packages");
    let differ: Vec<String> = package
        .iter()
        .filter_map(|(p, f)| {
            let t = tests.get(p)?;
            (t != f).then(|| {
                let only = |a: &std::collections::BTreeSet<String>, b: &std::collections::BTreeSet<String>| {
                    a.difference(b).cloned().collect::<Vec<_>>().join(",")
                };
                format!("{p}: only in the tests' build [{}], only in the package's [{}]", only(t, f), only(f, t))
            })
        })
        .collect();
    assert!(
        differ.is_empty(),
        "the package's build would compile these (and all above them) again; give the features to the other side \
         (python/Cargo.toml for a target dependency, the root's build-dependencies for a proc-macro's):\n{}",
        differ.join("\n")
    );
}
