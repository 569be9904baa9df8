//! The results tables of the user guide: for each, the shipped sweeps it
//! is made from and how it is made from their outputs (the report's CSV
//! tables, `locate`'s thresholds), written into its `<!-- table:NAME -->`
//! region, the first line saying the gaitsweep version and platform
//! fingerprint that made it.
//!
//! The sweeps run through the command line itself
//! ([`gaitsweep::cli::run_from`], as `gaitsweep run SPEC --out DIR` typed
//! in a shell), into `RESULTS/<sweep name>`: a sweep already complete there
//! is not run again (the command resumes it, with nothing left to do).

pub mod convergence;
pub mod data;
pub mod entrainment;
pub mod fit_recipe;
pub mod format;
pub mod half_levels;
pub mod locate;
pub mod nlms;
pub mod recovery;
pub mod regions;
pub mod sensitivity;
pub mod variants;

use std::collections::BTreeMap;
use std::path::PathBuf;

use data::Csv;

/// Why a table cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: {source}", path.display())]
    Csv { path: PathBuf, source: csv::Error },
    #[error("{}: no column `{column}`", path.display())]
    Column { path: PathBuf, column: String },
    #[error("{}: {found} rows with {what}, one expected", path.display())]
    Rows { path: PathBuf, what: String, found: usize },
    #[error("{}: column `{column}`: `{value}` is not a number", path.display())]
    Number { path: PathBuf, column: String, value: String },
    #[error("{}: column `{column}` is empty where a value is needed", path.display())]
    Null { path: PathBuf, column: String },
    #[error("`gaitsweep {command}` failed (exit code {code})")]
    Command { command: String, code: u8 },
    #[error("the fit of `{what}`: {source}")]
    Fit { what: &'static str, source: gaitsweep::fit::FitError },
    #[error(transparent)]
    Region(#[from] regions::RegionError),
}

/// What a table needs run first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// `gaitsweep run sweeps/NAME.toml --out RESULTS/NAME`.
    Run(&'static str),
    /// `gaitsweep locate sweeps/NAME.toml --out RESULTS/NAME`.
    Locate(&'static str),
    /// `gaitsweep report RESULTS/NAME`.
    Report(&'static str),
}

/// One results table of the guide.
pub struct Table {
    pub name: &'static str,
    /// The file it is in, from the repository's root.
    pub file: &'static str,
    /// Its sweeps take under a minute (release build, two cores): the test
    /// command makes it again and compares.
    pub quick: bool,
    pub steps: &'static [Step],
    make: fn(&Outputs) -> Result<String, Error>,
}

/// Every results table, in the order they are made.
pub fn all() -> Vec<Table> {
    use Step::{Locate, Report, Run};
    let breakdowns: &[Step] = &[
        Run("breakdown_energy"),
        Report("breakdown_energy"),
        Run("breakdown_energy_additive"),
        Report("breakdown_energy_additive"),
        Run("breakdown_motor"),
        Report("breakdown_motor"),
    ];
    let motor: &[Step] =
        &[Locate("locate_motor"), Run("breakdown_motor_overnight"), Report("breakdown_motor_overnight")];
    let cost: &[Step] =
        &[Locate("locate_cost"), Run("breakdown_energy_overnight"), Report("breakdown_energy_overnight")];
    let motor_ref: &[Step] = &[
        Locate("locate_motor"),
        Run("breakdown_motor_overnight"),
        Report("breakdown_motor_overnight"),
        Run("locate_motor_reference"),
        Report("locate_motor_reference"),
    ];
    let cost_ref: &[Step] = &[
        Locate("locate_cost"),
        Run("breakdown_energy_overnight"),
        Report("breakdown_energy_overnight"),
        Run("locate_cost_reference"),
        Report("locate_cost_reference"),
    ];
    let entrainment: &[Step] = &[Run("entrainment"), Report("entrainment")];
    vec![
        Table {
            name: "headline",
            file: "README.md",
            quick: true,
            steps: &breakdowns[4..],
            make: half_levels::headline,
        },
        Table {
            name: "half_levels",
            file: "docs/guide/src/reproducing.md",
            quick: true,
            steps: breakdowns,
            make: half_levels::make,
        },
        Table {
            name: "variants",
            file: "docs/guide/src/reproducing.md",
            quick: true,
            steps: &[Run("variants"), Report("variants")],
            make: variants::make,
        },
        Table {
            name: "nlms_preconditioner",
            file: "docs/guide/src/reproducing.md",
            quick: true,
            steps: &[Run("nlms_preconditioner"), Report("nlms_preconditioner")],
            make: nlms::make,
        },
        Table {
            name: "convergence",
            file: "docs/guide/src/reproducing.md",
            quick: false,
            steps: &[Run("convergence"), Report("convergence")],
            make: convergence::make,
        },
        Table {
            name: "fit_recovery",
            file: "docs/guide/src/fitting.md",
            quick: true,
            steps: &[],
            make: recovery::make,
        },
        Table {
            name: "sensitivity_sla",
            file: "docs/guide/src/designs.md",
            quick: false,
            steps: &[Run("sensitivity"), Report("sensitivity")],
            make: sensitivity::sla,
        },
        Table {
            name: "entrainment_bands",
            file: "docs/guide/src/reproducing.md",
            quick: false,
            steps: entrainment,
            make: entrainment::bands,
        },
        Table {
            name: "entrainment_modes",
            file: "docs/guide/src/reproducing.md",
            quick: false,
            steps: entrainment,
            make: entrainment::modes,
        },
        Table {
            name: "locate_motor_grid",
            file: "docs/guide/src/searching.md",
            quick: false,
            steps: motor,
            make: locate::motor_grid,
        },
        Table {
            name: "locate_cost_grid",
            file: "docs/guide/src/searching.md",
            quick: false,
            steps: cost,
            make: locate::cost_grid,
        },
        Table {
            name: "locate_motor_reference",
            file: "docs/guide/src/searching.md",
            quick: false,
            steps: motor_ref,
            make: locate::motor_reference,
        },
        Table {
            name: "locate_cost_reference",
            file: "docs/guide/src/searching.md",
            quick: false,
            steps: cost_ref,
            make: locate::cost_reference,
        },
    ]
}

/// The repository's root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A file of the repository.
pub fn file(name: &str) -> PathBuf {
    root().join(name)
}

/// Where the sweeps' outputs are.
pub struct Outputs {
    pub results: PathBuf,
    /// Worker threads of the runs (`--threads`; all cores by default).
    pub threads: Option<usize>,
}

impl Outputs {
    /// The sweep's folder.
    pub fn folder(&self, sweep: &str) -> PathBuf {
        self.results.join(sweep)
    }

    /// `report/<table>.csv` of a sweep.
    pub fn report(&self, sweep: &str, table: &str) -> Result<Csv, Error> {
        Csv::read(&self.folder(sweep).join("report").join(format!("{table}.csv")))
    }

    /// `thresholds.parquet` of a search.
    pub fn thresholds(&self, sweep: &str) -> Result<Csv, Error> {
        data::thresholds(&self.folder(sweep))
    }
}

/// The line above every table: the version and platform that made it.
pub fn stamp() -> String {
    let p = gaitsweep::platform::Platform::current();
    format!(
        "*Computed by gaitsweep {} ({} math, platform fingerprint `{}`).*\n\n",
        env!("CARGO_PKG_VERSION"),
        p.math,
        p.short()
    )
}

/// Runs one step through the command line.
fn run_step(step: Step, out: &Outputs, threads: Option<usize>) -> Result<(), Error> {
    let spec = |name: &str| root().join("sweeps").join(format!("{name}.toml")).display().to_string();
    let folder = |name: &str| out.folder(name).display().to_string();
    let mut args: Vec<String> = match step {
        Step::Run(n) => vec!["run".into(), spec(n), "--out".into(), folder(n)],
        Step::Locate(n) => vec!["locate".into(), spec(n), "--out".into(), folder(n)],
        Step::Report(n) => vec!["report".into(), folder(n)],
    };
    if let (Some(t), Step::Run(_) | Step::Locate(_)) = (threads, step) {
        args.extend(["--threads".to_string(), t.to_string()]);
    }
    eprintln!("reproduce: gaitsweep {}", args.join(" "));
    let code = gaitsweep::cli::run_from(std::iter::once("gaitsweep".to_string()).chain(args.clone()).map(Into::into));
    if code == 0 { Ok(()) } else { Err(Error::Command { command: args.join(" "), code }) }
}

/// Runs what `tables` need (each step once, in order) and makes them: the
/// text of each table's region, by chapter file and region name.
pub fn make(tables: &[&Table], out: &Outputs) -> Result<BTreeMap<PathBuf, BTreeMap<String, String>>, Error> {
    let mut done: Vec<Step> = Vec::new();
    for step in tables.iter().flat_map(|t| t.steps.iter().copied()) {
        if !done.contains(&step) {
            run_step(step, out, out.threads)?;
            done.push(step);
        }
    }
    let mut made: BTreeMap<PathBuf, BTreeMap<String, String>> = BTreeMap::new();
    for t in tables {
        let text = format!("{}{}", stamp(), (t.make)(out)?);
        made.entry(file(t.file)).or_default().insert(t.name.to_string(), text);
    }
    Ok(made)
}

/// Checks (or, with `update`, rewrites) the regions of `made`; the
/// differences found.
pub fn check_or_update(made: &BTreeMap<PathBuf, BTreeMap<String, String>>, update: bool) -> Result<Vec<String>, Error> {
    let mut out = Vec::new();
    for (file, tables) in made {
        out.extend(regions::check_or_update(file, "table", tables, update)?);
    }
    Ok(out)
}

/// The `table` regions of the README and the guide's chapters, by file.
pub fn regions_in_guide() -> Result<Vec<(PathBuf, String)>, Error> {
    let mut out = Vec::new();
    let dir = root().join("docs/guide/src");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|source| Error::Io { path: dir.clone(), source })?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    files.sort();
    files.insert(0, root().join("README.md"));
    for f in files {
        for n in regions::names(&f, "table")? {
            out.push((f.clone(), n));
        }
    }
    Ok(out)
}
