//! `gaitsweep slurm`'s scripts as written, without a cluster: which binary
//! they call, the paths they hold, and the next steps printed.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::*;

/// `gaitsweep slurm` run as `exe` in `cwd` with `PATH` = `path`.
fn slurm(exe: &Path, cwd: &Path, path: &str, args: &[&str]) -> Output {
    let o = Command::new(exe).arg("slurm").args(args).current_dir(cwd).env("PATH", path).output().unwrap();
    ok(&o);
    o
}

/// The line of `text` that runs something with `exec`.
fn exec_line(text: &str) -> String {
    text.lines().find(|l| l.starts_with("exec ")).unwrap_or_else(|| panic!("no exec line:\n{text}")).to_string()
}

#[test]
fn the_script_calls_gaitsweep_from_path_only_when_it_is_this_binary() {
    let d = scratch("slurm-launcher");
    let d = d.canonicalize().unwrap();
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let exe = PathBuf::from(bin()).canonicalize().unwrap();
    let (linked, other) = (d.join("bin"), d.join("other"));
    std::fs::create_dir_all(&linked).unwrap();
    std::fs::create_dir_all(&other).unwrap();
    std::os::unix::fs::symlink(&exe, linked.join("gaitsweep")).unwrap();
    std::fs::write(other.join("gaitsweep"), "#!/bin/sh\n").unwrap();
    let system = std::env::var("PATH").unwrap_or_default();
    let cases = [
        // This binary is the first gaitsweep on PATH (through a link): the scripts call `gaitsweep`.
        (format!("{}:{}:{system}", linked.display(), other.display()), vec![], "exec gaitsweep run ".to_string()),
        // Another gaitsweep first, or none at all: this binary's absolute path.
        (format!("{}:{}:{system}", other.display(), linked.display()), vec![], format!("exec {} run ", exe.display())),
        (system.clone(), vec![], format!("exec {} run ", exe.display())),
        // The tasks do not get the submitter's PATH: the absolute path.
        (
            format!("{}:{system}", linked.display()),
            vec!["--sbatch", "--export=NONE"],
            format!("exec {} run ", exe.display()),
        ),
    ];
    for (k, (path, extra, want)) in cases.iter().enumerate() {
        let out = d.join(format!("o{k}"));
        let mut args = vec![s(&spec), "--shards", "2", "--out", s(&out)];
        args.extend(extra.iter().copied());
        let o = slurm(&linked.join("gaitsweep"), &d, path, &args);
        let array = std::fs::read_to_string(out.join("small.sbatch")).unwrap();
        assert!(exec_line(&array).starts_with(want.as_str()), "case {k}: {array}");
        let merge = std::fs::read_to_string(out.join("small.merge.sbatch")).unwrap();
        let word = want.trim_start_matches("exec ").trim_end_matches(" run ");
        assert_eq!(exec_line(&merge), format!("exec {word} merge {}", out.display()), "case {k}");
        assert!(
            stdout(&o).contains(&format!("watch:    {word} status {}\n", out.display())),
            "case {k}: {}",
            stdout(&o)
        );
        // The test binary is a build folder's: said, on standard error.
        assert!(stderr(&o).contains("note: the scripts run the build folder's binary "), "case {k}: {}", stderr(&o));
    }
}

#[test]
fn relative_paths_reach_the_script_normalised() {
    let d = scratch("slurm-paths");
    let d = d.canonicalize().unwrap();
    write(&d, "s.toml", SMALL_SPEC);
    let elsewhere = d.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let path = std::env::var("PATH").unwrap_or_default();
    slurm(Path::new(bin()), &elsewhere, &path, &["../s.toml", "--shards", "2", "--out", "../o/./x/.."]);
    let out = d.join("o");
    for script in ["small.sbatch", "small.merge.sbatch"] {
        let text = std::fs::read_to_string(out.join(script)).unwrap();
        assert!(!text.contains("..") && !text.contains("/./"), "{script}: {text}");
        assert!(text.contains(&format!("--output={}/slurm/", out.display())), "{script}: {text}");
    }
    let array = std::fs::read_to_string(out.join("small.sbatch")).unwrap();
    assert!(exec_line(&array).contains(&format!(" run {} --out {} ", d.join("s.toml").display(), out.display())));
}

#[test]
fn the_next_steps_say_how_to_submit_and_watch() {
    let d = scratch("slurm-steps");
    let d = d.canonicalize().unwrap();
    let spec = write(&d, "small.toml", SMALL_SPEC);
    let path = std::env::var("PATH").unwrap_or_default();
    let exe = PathBuf::from(bin()).canonicalize().unwrap();
    let (out, o2) = (d.join("o"), d.join("o2"));
    let o = slurm(&exe, &d, &path, &[s(&spec), "--shards", "2", "--out", s(&out)]);
    let (array, merge) = (out.join("small.sbatch"), out.join("small.merge.sbatch"));
    let want = format!(
        "wrote {a} and {m}\nsubmit:   jid=$(sbatch --parsable {a}) && sbatch --dependency=afterany:${{jid%%;*}} {m}\n          \
         (the merge job runs when every task of the array has ended)\nor:       sbatch --wait {a} (blocks until every \
         task has ended)\nthen:     {e} merge {o}\nwatch:    {e} status {o}\n",
        a = array.display(),
        m = merge.display(),
        e = exe.display(),
        o = out.display()
    );
    assert_eq!(stdout(&o), want);
    let o = slurm(&exe, &d, &path, &[s(&spec), "--shards", "2", "--out", s(&o2), "--merge-job"]);
    let want = format!(
        "wrote {a} and {m}\nsubmit:   sbatch {a} (its first task submits the merge job, afterok on the array)\n\
         watch:    {e} status {o}\n",
        a = o2.join("small.sbatch").display(),
        m = o2.join("small.merge.sbatch").display(),
        e = exe.display(),
        o = o2.display()
    );
    assert_eq!(stdout(&o), want);
}
