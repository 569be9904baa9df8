//! `gaitsweep slurm`: an sbatch script for a job array of shards. Every
//! value that reaches the script is checked against what Slurm accepts
//! (partition names, the `--time` formats) or quoted for the shell, and
//! none may hold a control character: a newline would end a `#SBATCH` or
//! comment line and run the rest as a command.
//!
//! The checks are written by hand: they are a few character classes, and
//! no crate knows Slurm's formats.

use std::path::{Path, PathBuf};

use super::CliError;
use crate::sweep::Shard;
use crate::sweep::store::Store;

/// Most array tasks a script may ask for.
pub const MAX_SHARDS: usize = 1_000_000;
/// Most CPUs per task.
pub const MAX_CPUS: usize = crate::sweep::run::MAX_THREADS;

/// What is wrong with an option of `slurm`; one variant per cause.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    #[error("--shards must be at least 1")]
    ZeroShards,
    #[error(
        "--shards {shards}: at most {max} for this sweep of {jobs} jobs (each shard runs at least one job; never \
         more than {MAX_SHARDS})"
    )]
    TooManyShards { shards: usize, jobs: usize, max: usize },
    #[error("--cpus must be at least 1 and at most {MAX_CPUS} (got {0})")]
    Cpus(usize),
    #[error("--partition {0:?}: a partition name is letters, digits, `_`, `-` and `.` (several separated by commas)")]
    Partition(String),
    #[error(
        "--time {0:?}: Slurm reads minutes, minutes:seconds, hours:minutes:seconds, days-hours, \
         days-hours:minutes, days-hours:minutes:seconds (minutes and seconds below 60, hours below 24 after \
         days-) or UNLIMITED"
    )]
    Time(String),
    #[error("{what} {path:?}: a path written into the sbatch script must be UTF-8 without control characters")]
    ScriptPath { what: &'static str, path: String },
    #[error(
        "--out {0:?}: the folder is written into an #SBATCH line, which sbatch does not quote: use letters, \
         digits and `_ . / + @ , = : -` only"
    )]
    OutputFolder(String),
    #[error("--account {0:?}: an account name is letters, digits, `_`, `-` and `.`")]
    Account(String),
    #[error(
        "--mem {0:?}: sbatch reads a whole number of megabytes, or one with a unit K, M, G or T (e.g. 500M, 4G; 0 \
         asks for all of a node's memory)"
    )]
    Mem(String),
    #[error("--sbatch {0:?}: an sbatch option here is a long option (--name or --name=value)")]
    SbatchShort(String),
    #[error("--sbatch {0:?}: an option's name is lowercase letters, digits and `-`, starting with a letter")]
    SbatchName(String),
    #[error(
        "--sbatch {0:?}: a value is letters, digits and `_ . , : = @ % + / * & | ~ [ ] -` only: no space, quote, \
         `$`, backtick, `;`, `<`, `>`, `(`, `)`, `\\` or control character (the script's #SBATCH lines are read by \
         sbatch, and the script by bash)"
    )]
    SbatchValue(String),
    #[error("--sbatch {option:?}: at most {MAX_SBATCH_OPTION} bytes")]
    SbatchTooLong { option: String },
    #[error("--sbatch {option:?}: gaitsweep writes --{name} itself; {instead}")]
    SbatchOwn { option: String, name: &'static str, instead: &'static str },
}

/// Longest `--sbatch` option.
pub const MAX_SBATCH_OPTION: usize = 200;

/// The options the scripts write themselves (or must not have), and what to do instead.
const OWN_OPTIONS: [(&str, &str); 13] = [
    ("array", "use --shards"),
    ("cpus-per-task", "use --cpus"),
    ("ntasks", "each task runs one gaitsweep process"),
    ("output", "each task logs to DIR/slurm/"),
    ("error", "each task logs to DIR/slurm/"),
    ("job-name", "the jobs are named gaitsweep-<sweep name>"),
    ("partition", "use --partition"),
    ("time", "use --time"),
    ("account", "use --account"),
    ("mem", "use --mem"),
    ("dependency", "the merge job's dependency is written by --merge-job (or the printed submit line)"),
    ("wrap", "the script is the job"),
    ("chdir", "the scripts use absolute paths"),
];

/// Checks an `--account`: one name.
pub fn check_account(a: &str) -> Result<(), SlurmError> {
    let ok = !a.is_empty() && a.len() <= 128 && a.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
    if ok { Ok(()) } else { Err(SlurmError::Account(a.to_string())) }
}

/// Checks a `--mem` against sbatch's format: a whole number, optionally a unit.
pub fn check_mem(m: &str) -> Result<(), SlurmError> {
    let digits = m.strip_suffix(|c: char| "KMGTkmgt".contains(c)).unwrap_or(m);
    let ok = !digits.is_empty() && digits.len() <= 12 && digits.bytes().all(|b| b.is_ascii_digit());
    if ok { Ok(()) } else { Err(SlurmError::Mem(m.to_string())) }
}

/// Checks an `--sbatch` option: a long option whose name is not one the
/// scripts write, and whose value a `#SBATCH` line and bash read as it is.
/// Returns its name.
pub fn check_sbatch_option(o: &str) -> Result<&str, SlurmError> {
    let Some(rest) = o.strip_prefix("--") else { return Err(SlurmError::SbatchShort(o.to_string())) };
    if o.len() > MAX_SBATCH_OPTION {
        return Err(SlurmError::SbatchTooLong { option: o.to_string() });
    }
    let (name, value) = rest.split_once('=').unwrap_or((rest, ""));
    let name_ok = name.starts_with(|c: char| c.is_ascii_lowercase())
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
    if !name_ok {
        return Err(SlurmError::SbatchName(o.to_string()));
    }
    if !value.chars().all(|c| c.is_ascii_alphanumeric() || "_.,:=@%+/*&|~[]-".contains(c)) {
        return Err(SlurmError::SbatchValue(o.to_string()));
    }
    // sbatch takes a unique prefix of a long option as the option: `--arr` is `--array`.
    if let Some((own, instead)) = OWN_OPTIONS.iter().find(|(own, _)| own.starts_with(name)) {
        return Err(SlurmError::SbatchOwn { option: o.to_string(), name: own, instead });
    }
    Ok(name)
}

/// Whether the `--sbatch` options leave the submitter's environment
/// (and so its `PATH`) exported to the tasks: no `--export`, or one of `ALL`.
pub fn exports_environment(options: &[String]) -> bool {
    options.iter().all(|o| {
        let (name, value) = o.trim_start_matches('-').split_once('=').unwrap_or((o.trim_start_matches('-'), ""));
        let export = "export".starts_with(name) || name.starts_with("export");
        !export || value.starts_with("ALL")
    })
}

/// Checks a `--partition`: one or more names separated by commas.
pub fn check_partition(p: &str) -> Result<(), SlurmError> {
    let name =
        |n: &str| !n.is_empty() && n.len() <= 128 && n.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
    if p.split(',').all(name) { Ok(()) } else { Err(SlurmError::Partition(p.to_string())) }
}

/// Checks a `--time` against sbatch's formats.
pub fn check_time(t: &str) -> Result<(), SlurmError> {
    let bad = || SlurmError::Time(t.to_string());
    if t.eq_ignore_ascii_case("unlimited") || t.eq_ignore_ascii_case("infinite") {
        return Ok(());
    }
    let number = |s: &str| {
        (!s.is_empty() && s.len() <= 9 && s.bytes().all(|b| b.is_ascii_digit()))
            .then(|| s.parse::<u64>().ok())
            .flatten()
    };
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(number(d).ok_or_else(bad)?), r),
        None => (None, t),
    };
    let fields: Vec<u64> = rest.split(':').map(number).collect::<Option<_>>().ok_or_else(bad)?;
    let ok = match (days, fields.as_slice()) {
        // minutes | minutes:seconds | hours:minutes:seconds
        (None, [_]) => true,
        (None, [_, s]) => *s < 60,
        (None, [_, m, s]) => *m < 60 && *s < 60,
        // days-hours | days-hours:minutes | days-hours:minutes:seconds
        (Some(_), [h]) => *h < 24,
        (Some(_), [h, m]) => *h < 24 && *m < 60,
        (Some(_), [h, m, s]) => *h < 24 && *m < 60 && *s < 60,
        _ => false,
    };
    if ok { Ok(()) } else { Err(bad()) }
}

/// The text of a path that goes into the script: UTF-8, no control characters.
fn script_path<'a>(what: &'static str, p: &'a Path) -> Result<&'a str, SlurmError> {
    let bad = || SlurmError::ScriptPath { what, path: p.display().to_string() };
    let text = p.to_str().ok_or_else(bad)?;
    if text.contains(char::is_control) {
        return Err(bad());
    }
    Ok(text)
}

/// Quotes a word for a POSIX shell (as-is if it needs no quoting).
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// A path quoted for a shell, as the hints print it.
pub fn sh_path(p: &Path) -> String {
    sh_quote(&p.display().to_string())
}

/// What the script runs and asks Slurm for.
pub struct Script<'a> {
    pub name: &'a str,
    pub jobs: usize,
    pub shards: usize,
    pub cpus: usize,
    pub partition: Option<&'a str>,
    pub time: Option<&'a str>,
    pub account: Option<&'a str>,
    pub mem: Option<&'a str>,
    /// More sbatch options, for both scripts, in order.
    pub sbatch: &'a [String],
    /// The array's first task submits the merge job.
    pub merge_job: bool,
    /// How the scripts call the binary (`gaitsweep`, or its quoted path).
    pub launcher: &'a str,
    pub exe: &'a Path,
    pub spec: &'a Path,
    pub out: &'a Path,
    pub set: &'a [String],
    pub yes: bool,
}

impl Script<'_> {
    /// Checks every value that reaches the script.
    pub fn check(&self) -> Result<(), SlurmError> {
        if self.shards == 0 {
            return Err(SlurmError::ZeroShards);
        }
        let max = self.jobs.min(MAX_SHARDS);
        if self.shards > max {
            return Err(SlurmError::TooManyShards { shards: self.shards, jobs: self.jobs, max });
        }
        if self.cpus == 0 || self.cpus > MAX_CPUS {
            return Err(SlurmError::Cpus(self.cpus));
        }
        self.partition.map(check_partition).transpose()?;
        self.time.map(check_time).transpose()?;
        self.account.map(check_account).transpose()?;
        self.mem.map(check_mem).transpose()?;
        for o in self.sbatch {
            check_sbatch_option(o)?;
        }
        script_path("the gaitsweep binary", self.exe)?;
        script_path("the spec", self.spec)?;
        let out = script_path("--out", self.out)?;
        if !out.chars().all(|c| c.is_ascii_alphanumeric() || "_./+@,=:-".contains(c)) {
            return Err(SlurmError::OutputFolder(out.to_string()));
        }
        Ok(())
    }

    /// The `#SBATCH` lines of gaitsweep's options that both scripts have: partition, time, account.
    fn shared_lines(&self) -> String {
        let mut lines = String::new();
        if let Some(p) = self.partition {
            lines += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(t) = self.time {
            lines += &format!("#SBATCH --time={t}\n");
        }
        if let Some(a) = self.account {
            lines += &format!("#SBATCH --account={a}\n");
        }
        lines
    }

    /// The user's `--sbatch` options, in the order given, after gaitsweep's.
    fn user_lines(&self) -> String {
        self.sbatch.iter().map(|o| format!("#SBATCH {o}\n")).collect()
    }

    /// The script's text (after [`Script::check`]).
    pub fn text(&self) -> String {
        let q = |p: &Path| sh_quote(p.to_str().expect("checked UTF-8"));
        let mut args = vec![self.launcher.to_string(), "run".into(), q(self.spec), "--out".into(), q(self.out)];
        args.push("--shard".into());
        args.push(format!("\"${{SLURM_ARRAY_TASK_ID}}/{}\"", self.shards));
        args.push("--threads".into());
        args.push(format!("\"${{SLURM_CPUS_PER_TASK:-{}}}\"", self.cpus));
        for s in self.set {
            args.push("--set".into());
            args.push(sh_quote(s));
        }
        if self.yes {
            args.push("--yes".into());
        }
        let mut script = String::from("#!/bin/bash\n");
        script += &format!("# gaitsweep sweep `{}`: {} jobs in {} shards.\n", self.name, self.jobs, self.shards);
        script += "# Each array task runs one shard into the same folder; any array scheduler works the same way.\n";
        script += &format!("#SBATCH --job-name=gaitsweep-{}\n", self.name);
        script += &format!("#SBATCH --array=1-{}\n", self.shards);
        script += &format!("#SBATCH --cpus-per-task={}\n", self.cpus);
        script += "#SBATCH --ntasks=1\n";
        script += &self.shared_lines();
        if let Some(m) = self.mem {
            script += &format!("#SBATCH --mem={m}\n");
        }
        script += &format!("#SBATCH --output={}/slurm/%A_%a.out\n", self.out.display());
        script += &self.user_lines();
        script += "set -euo pipefail\n";
        if self.merge_job {
            script += &self.merge_submission();
        }
        script += &format!("exec {}\n", args.join(" "));
        script
    }

    /// What the array's first task runs before its shard, with
    /// `--merge-job`: submits the merge job once (not again when the task is
    /// requeued), `afterok` on the array, and cancelled by Slurm
    /// (`--kill-on-invalid-dep`) if a task fails, rather than left pending.
    fn merge_submission(&self) -> String {
        let (merge, out) = (self.out.join(format!("{}.merge.sbatch", self.name)), sh_path(self.out));
        let mut s = String::from("# The first task submits the merge job, to run when every task has succeeded.\n");
        s += "if [ \"${SLURM_ARRAY_TASK_ID}\" = \"${SLURM_ARRAY_TASK_MIN}\" ] && [ \"${SLURM_RESTART_COUNT:-0}\" = 0 ]; then\n";
        s += &format!(
            "  sbatch --parsable --dependency=\"afterok:${{SLURM_ARRAY_JOB_ID}}\" --kill-on-invalid-dep=yes {} \\\n",
            sh_path(&merge)
        );
        s += &format!(
            "    || echo 'gaitsweep: the merge job could not be submitted; when the array has ended, run:' {} merge \
             {out} >&2\n",
            self.launcher
        );
        s += "fi\n";
        s
    }
}

impl Script<'_> {
    /// The text of the merge job's script (after [`Script::check`]): run
    /// once every task of the array has ended (`--dependency=afterany`),
    /// it merges the shards' parts; a merge never loses or shrinks
    /// results, and names the jobs a failed task left undone.
    pub fn merge_text(&self) -> String {
        let q = |p: &Path| sh_quote(p.to_str().expect("checked UTF-8"));
        let mut script = String::from("#!/bin/bash\n");
        script += &format!("# gaitsweep sweep `{}`: merges the {} shards of its array.\n", self.name, self.shards);
        script += if self.merge_job {
            "# The array's first task submits it with --dependency=afterok:<the array's job id>.\n"
        } else {
            "# Submit it with --dependency=afterany:<the array's job id> (the submit line gaitsweep printed).\n"
        };
        script += &format!("#SBATCH --job-name=gaitsweep-{}-merge\n", self.name);
        script += "#SBATCH --cpus-per-task=1\n";
        script += "#SBATCH --ntasks=1\n";
        script += &self.shared_lines();
        script += &format!("#SBATCH --output={}/slurm/merge-%j.out\n", self.out.display());
        script += &self.user_lines();
        script += "set -euo pipefail\n";
        script += &format!("exec {} merge {}\n", self.launcher, q(self.out));
        script
    }
}

/// `p` absolute and normalised ([`super::slurm_paths::normalise`]).
fn absolute(p: &Path) -> Result<PathBuf, CliError> {
    super::slurm_paths::normalise(p).map_err(|e| CliError::input(format!("{}: {e}", p.display())))
}

impl From<SlurmError> for CliError {
    fn from(e: SlurmError) -> Self {
        CliError::input(e.to_string())
    }
}

/// How to submit the scripts and watch the array, as printed.
fn next_steps(script: &Script, path: &Path, merge: &Path) {
    let (word, out) = (script.launcher, sh_path(script.out));
    if script.merge_job {
        say!("submit:   sbatch {} (its first task submits the merge job, afterok on the array)", sh_path(path));
    } else {
        say!(
            "submit:   jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:${{jid%%;*}} {}",
            sh_path(path),
            sh_path(merge)
        );
        say!("          (the merge job runs when every task of the array has ended)");
        say!("or:       sbatch --wait {} (blocks until every task has ended)", sh_path(path));
        say!("then:     {word} merge {out}");
    }
    say!("watch:    {word} status {out}");
}

/// `gaitsweep slurm`: checks every value, claims the folder for the sweep
/// (writes its manifest, so that the array's tasks find it claimed and
/// never race to create it), writes `DIR/<name>.sbatch` (the array) and
/// `DIR/<name>.merge.sbatch` (the merge, to run after the array), and
/// prints how to submit both and watch them.
pub(super) fn slurm(o: super::SlurmArgs) -> Result<(), CliError> {
    let (loaded, model) = super::sweeps::load(&o.spec.spec, &o.spec.set)?;
    let plan = crate::sweep::Plan::of_loaded(&loaded, &model, o.spec.yes)?;
    let out = absolute(&super::sweeps::out_dir(&loaded, o.out))?;
    let spec = absolute(&o.spec.spec)?;
    let found = |e: std::io::Error| CliError::failure(format!("cannot find the gaitsweep binary: {e}"));
    let exe = std::env::current_exe().map_err(found)?;
    let path_var = std::env::var_os("PATH");
    let launcher =
        super::slurm_paths::launcher(&exe, path_var.as_deref(), exports_environment(&o.sbatch)).map_err(found)?;
    let word = launcher.word();
    let script = Script {
        name: &plan.name,
        jobs: plan.len(),
        shards: o.shards,
        cpus: o.cpus,
        partition: o.partition.as_deref(),
        time: o.time.as_deref(),
        account: o.account.as_deref(),
        mem: o.mem.as_deref(),
        sbatch: &o.sbatch,
        merge_job: o.merge_job,
        launcher: &word,
        exe: &launcher.exe,
        spec: &spec,
        out: &out,
        set: &o.spec.set,
        yes: o.spec.yes,
    };
    script.check()?;
    // Prepare the folder so that the shards find it claimed by this sweep.
    let store = Store::new(&out);
    let manifest = crate::sweep::run::manifest(&loaded, &plan, &model);
    drop(crate::sweep::run::claim_folder(&store, &manifest, false, Shard::ALL, || Ok(()))?);
    std::fs::create_dir_all(out.join("slurm")).map_err(|e| CliError::failure(format!("{}: {e}", out.display())))?;
    let path = out.join(format!("{}.sbatch", plan.name));
    let merge = out.join(format!("{}.merge.sbatch", plan.name));
    for (p, text) in [(&path, script.text()), (&merge, script.merge_text())] {
        crate::export::write_atomic(p, |f| std::io::Write::write_all(f, text.as_bytes()))
            .map_err(|e| CliError::failure(format!("{}: {e}", p.display())))?;
    }
    say!("wrote {} and {}", path.display(), merge.display());
    next_steps(&script, &path, &merge);
    if launcher.in_build_folder() {
        tell!(
            "note: the scripts run the build folder's binary {}, which a rebuild replaces under a running array; \
             `cargo install --path .` puts one on PATH that it does not",
            launcher.exe.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_are_slurms_formats_and_nothing_else() {
        for good in ["90", "0", "30:00", "02:00:00", "48:00:00", "1-12", "2-00:30", "7-23:59:59", "UNLIMITED"] {
            assert!(check_time(good).is_ok(), "{good}");
        }
        for bad in ["", "x", "1:2:3:4", "00:60", "1-24", "1-", "-1", "1h", "01:00:00\ntouch pwned", "1 2", "1e3"] {
            assert_eq!(check_time(bad).unwrap_err().to_string(), SlurmError::Time(bad.into()).to_string(), "{bad}");
        }
        assert_eq!(
            check_time("x\ny").unwrap_err().to_string(),
            "--time \"x\\ny\": Slurm reads minutes, minutes:seconds, hours:minutes:seconds, days-hours, \
             days-hours:minutes, days-hours:minutes:seconds (minutes and seconds below 60, hours below 24 after \
             days-) or UNLIMITED"
        );
    }

    #[test]
    fn partitions_are_names_separated_by_commas() {
        for good in ["debug", "gpu_a100", "short,long", "p-1.x"] {
            assert!(check_partition(good).is_ok(), "{good}");
        }
        for bad in ["", "x\ntouch pwned", "a b", "a,,b", "$(id)", "a;b", "`id`"] {
            assert!(check_partition(bad).is_err(), "{bad}");
        }
        assert_eq!(
            check_partition("x\ntouch pwned").unwrap_err().to_string(),
            "--partition \"x\\ntouch pwned\": a partition name is letters, digits, `_`, `-` and `.` (several \
             separated by commas)"
        );
    }

    #[test]
    fn words_are_quoted_for_the_shell() {
        assert_eq!(sh_quote("/a/b-c_d.toml"), "/a/b-c_d.toml");
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's $(x)"), r"'it'\''s $(x)'");
        assert_eq!(sh_quote(""), "''");
    }

    /// A script of 10 jobs in 2 shards with these options.
    fn script<'a>(sbatch: &'a [String], merge_job: bool, launcher: &'a str) -> Script<'a> {
        Script {
            name: "s",
            jobs: 10,
            shards: 2,
            cpus: 1,
            partition: Some("debug"),
            time: Some("10"),
            account: Some("lab"),
            mem: Some("4G"),
            sbatch,
            merge_job,
            launcher,
            exe: Path::new("/opt/bin/gaitsweep"),
            spec: Path::new("/d/s.toml"),
            out: Path::new("/d/o"),
            set: &[],
            yes: false,
        }
    }

    #[test]
    fn accounts_and_memory_are_slurms_formats() {
        for good in ["lab", "lab_1", "proj-x.y"] {
            assert!(check_account(good).is_ok(), "{good}");
        }
        for bad in ["", "a;b", "a,b", "a b", "$(id)", "x\ntouch pwned"] {
            assert_eq!(
                check_account(bad).unwrap_err().to_string(),
                format!("--account {bad:?}: an account name is letters, digits, `_`, `-` and `.`")
            );
        }
        for good in ["0", "500", "500M", "4G", "4g", "1T", "64k", "999999999999"] {
            assert!(check_mem(good).is_ok(), "{good}");
        }
        for bad in ["", "M", "10Q", "1.5G", "4GB", "-1", "1 G", "1000000000000", "4G\nid"] {
            assert_eq!(
                check_mem(bad).unwrap_err().to_string(),
                format!(
                    "--mem {bad:?}: sbatch reads a whole number of megabytes, or one with a unit K, M, G or T (e.g. \
                     500M, 4G; 0 asks for all of a node's memory)"
                )
            );
        }
    }

    #[test]
    fn sbatch_options_are_long_options_without_shell_characters() {
        let good = [
            "--qos=normal",
            "--exclusive",
            "--constraint=a|b",
            "--gres=gpu:1",
            "--mail-user=a@b.org",
            "--exclude=n[01-05]",
        ];
        for o in good.into_iter().chain(["--mail-type=END,FAIL", "--signal=B:USR1@60", "--mem-per-cpu=2G", "--tmp=1G"])
        {
            assert!(check_sbatch_option(o).is_ok(), "{o}");
        }
        let value = |o: &str| {
            format!(
                "--sbatch {o:?}: a value is letters, digits and `_ . , : = @ % + / * & | ~ [ ] -` only: no space, \
                 quote, `$`, backtick, `;`, `<`, `>`, `(`, `)`, `\\` or control character (the script's #SBATCH \
                 lines are read by sbatch, and the script by bash)"
            )
        };
        let name = |o: &str| {
            format!("--sbatch {o:?}: an option's name is lowercase letters, digits and `-`, starting with a letter")
        };
        let own = |o: &str, n: &str, instead: &str| format!("--sbatch {o:?}: gaitsweep writes --{n} itself; {instead}");
        let long = "--comment=".to_string() + &"x".repeat(191);
        let cases = [
            ("-p x", format!("--sbatch {:?}: an sbatch option here is a long option (--name or --name=value)", "-p x")),
            ("--", name("--")),
            ("--Qos=x", name("--Qos=x")),
            ("--qos=a b", value("--qos=a b")),
            ("--x=$(id)", value("--x=$(id)")),
            ("--x=`id`", value("--x=`id`")),
            ("--x=a;b", value("--x=a;b")),
            ("--qos=x\ntouch pwned", value("--qos=x\ntouch pwned")),
            ("--comment='a'", value("--comment='a'")),
            ("--comment=\"a\"", value("--comment=\"a\"")),
            ("--x=a\\b", value("--x=a\\b")),
            ("--array=1-2", own("--array=1-2", "array", "use --shards")),
            ("--arr=1-9", own("--arr=1-9", "array", "use --shards")),
            ("--time=5", own("--time=5", "time", "use --time")),
            ("--mem=1G", own("--mem=1G", "mem", "use --mem")),
            (
                "--dependency=afterok:1",
                own(
                    "--dependency=afterok:1",
                    "dependency",
                    "the merge job's dependency is written by --merge-job (or the printed submit line)",
                ),
            ),
            ("--wrap=ls", own("--wrap=ls", "wrap", "the script is the job")),
            ("--chdir=/tmp", own("--chdir=/tmp", "chdir", "the scripts use absolute paths")),
            (long.as_str(), format!("--sbatch {long:?}: at most 200 bytes")),
        ];
        for (o, want) in cases {
            assert_eq!(check_sbatch_option(o).unwrap_err().to_string(), want, "{o}");
        }
        assert!(check_sbatch_option(&long[..200]).is_ok());
        // The environment (and so PATH) reaches the tasks unless an --export says otherwise.
        let opts = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(exports_environment(&opts(&["--qos=x", "--export=ALL,X=1"])));
        for not in [&["--export=NONE"][..], &["--export=X=1"], &["--expo=NONE"], &["--export-file=/f"]] {
            assert!(!exports_environment(&opts(not)), "{not:?}");
        }
    }

    #[test]
    fn options_reach_both_scripts_in_order() {
        let user = ["--qos=long".to_string(), "--comment=b".into()];
        let s = script(&user, false, "gaitsweep");
        let array = s.text();
        let sbatch: Vec<&str> = array.lines().filter(|l| l.starts_with("#SBATCH")).collect();
        assert_eq!(
            sbatch,
            [
                "#SBATCH --job-name=gaitsweep-s",
                "#SBATCH --array=1-2",
                "#SBATCH --cpus-per-task=1",
                "#SBATCH --ntasks=1",
                "#SBATCH --partition=debug",
                "#SBATCH --time=10",
                "#SBATCH --account=lab",
                "#SBATCH --mem=4G",
                "#SBATCH --output=/d/o/slurm/%A_%a.out",
                "#SBATCH --qos=long",
                "#SBATCH --comment=b",
            ]
        );
        assert!(array.ends_with("\nexec gaitsweep run /d/s.toml --out /d/o --shard \"${SLURM_ARRAY_TASK_ID}/2\" --threads \"${SLURM_CPUS_PER_TASK:-1}\"\n"), "{array}");
        let merge = s.merge_text();
        let sbatch: Vec<&str> = merge.lines().filter(|l| l.starts_with("#SBATCH")).collect();
        assert_eq!(
            sbatch,
            [
                "#SBATCH --job-name=gaitsweep-s-merge",
                "#SBATCH --cpus-per-task=1",
                "#SBATCH --ntasks=1",
                "#SBATCH --partition=debug",
                "#SBATCH --time=10",
                "#SBATCH --account=lab",
                "#SBATCH --output=/d/o/slurm/merge-%j.out",
                "#SBATCH --qos=long",
                "#SBATCH --comment=b",
            ]
        );
        assert!(merge.ends_with("\nexec gaitsweep merge /d/o\n"), "{merge}");
    }

    #[test]
    fn the_merge_job_is_submitted_once_by_the_first_task() {
        let with = script(&[], true, "'/opt/my bin/gaitsweep'").text();
        let block = "if [ \"${SLURM_ARRAY_TASK_ID}\" = \"${SLURM_ARRAY_TASK_MIN}\" ] && [ \"${SLURM_RESTART_COUNT:-0}\" = 0 ]; then\n  \
             sbatch --parsable --dependency=\"afterok:${SLURM_ARRAY_JOB_ID}\" --kill-on-invalid-dep=yes /d/o/s.merge.sbatch \\\n    \
             || echo 'gaitsweep: the merge job could not be submitted; when the array has ended, run:' '/opt/my bin/gaitsweep' merge /d/o >&2\n\
             fi\nexec '/opt/my bin/gaitsweep' run ";
        assert!(with.contains(block), "{with}");
        // Before the shard runs (`exec` replaces the shell), after the shell's options.
        assert!(with.find("set -euo pipefail").unwrap() < with.find("if [ ").unwrap());
        let without = script(&[], false, "gaitsweep").text();
        assert!(!without.contains("sbatch ") && !without.contains("SLURM_ARRAY_JOB_ID"), "{without}");
        assert!(
            script(&[], true, "gaitsweep").merge_text().contains("first task submits it with --dependency=afterok")
        );
    }
}
