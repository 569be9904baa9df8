//! Why a report could not be made: one variant per cause, each message naming
//! the folder, file or option and what is valid.

use std::path::PathBuf;

use super::figures::FigureError;
use crate::sweep::store::StoreError;

/// Errors of `gaitsweep report`.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The folder holds no sweep.
    #[error("{}: no manifest.json; not a gaitsweep sweep folder", .0.display())]
    NoManifest(PathBuf),
    /// Nothing is there.
    #[error("{}: no such folder; give the output folder of a sweep (results/<name> by default)", .0.display())]
    NoFolder(PathBuf),
    /// A file where the sweep's folder should be (a spec, most likely).
    #[error(
        "{}: is a file, not a sweep folder; a report reads the folder a sweep wrote (`gaitsweep run SPEC` writes \
         results/<name>/ by default)",
        .0.display()
    )]
    NotAFolder(PathBuf),
    /// The manifest is there but cannot be read.
    #[error("{0}")]
    Manifest(#[source] StoreError),
    /// The folder holds what a sweep folder must not (a file gaitsweep does
    /// not write, a FIFO, a link), or a summary of another sweep.
    #[error("{0}")]
    Folder(#[source] StoreError),
    /// The sweep has not been merged.
    #[error("{dir}: no summary.parquet yet; run `gaitsweep merge {dir}` first", dir = .0.display())]
    NoSummary(PathBuf),
    /// The manifest's schema lacks the engine's `seed` … `status` columns.
    #[error("{}: not a gaitsweep summary", .0.display())]
    NotASummary(PathBuf),
    /// A table lacks a column every gaitsweep table has.
    #[error("{}: no {column} column", path.display())]
    MissingColumn { path: PathBuf, column: &'static str },
    /// Nothing to report on.
    #[error("{}: the summary has no rows", .0.display())]
    EmptySummary(PathBuf),
    /// `--noise` names a column that is not swept.
    #[error("--noise {column}: not a swept column (swept: {})", swept.join(", "))]
    UnknownNoise { column: String, swept: Vec<String> },
    /// `--rate` names a column that is not swept.
    #[error("--rate {column}: not a swept column (swept: {})", swept.join(", "))]
    UnknownRate { column: String, swept: Vec<String> },
    /// `--curve` names a column that is neither swept nor `replicate`.
    #[error("--curve {column}=...: not a swept column (swept: {}, or replicate)", swept.join(", "))]
    UnknownCurve { column: String, swept: Vec<String> },
    /// `--where` names a column that is not swept.
    #[error("--where {column}=...: not a swept column{hint} (swept: {})", swept.join(", "))]
    WhereNotSwept { column: String, hint: String, swept: Vec<String> },
    /// `--where replicate=...`: every figure averages the replicates.
    #[error(
        "--where replicate=...: every figure averages the replicates, so none can be chosen; choose panels by a swept column"
    )]
    WhereReplicate,
    /// `--where` gives a value no job has.
    #[error("--where {column}={value}: no job has this value (its values: {})", values.join(", "))]
    WhereNoMatch { column: String, value: String, values: Vec<String> },
    /// `--where` names a column twice.
    #[error("--where {0}=... is given twice; give its values as one list: --where '{0}=[a, b]'")]
    WhereTwice(String),
    /// `--lock-threshold` is not a phase-locking value strictly between 0 and 1.
    #[error(
        "--lock-threshold {0}: must lie strictly between 0 and 1 (a phase-locking value; the default is the sweep's analysis.lock_threshold)"
    )]
    LockThreshold(f64),
    /// `--lock-threshold` on a sweep without a pulse-period axis.
    #[error("--lock-threshold {threshold}: the sweep has no periodic_exo.period axis, so there is no entrainment band to judge (swept: {})", swept.join(", "))]
    NoPeriodAxis { threshold: f64, swept: Vec<String> },
    /// The manifest's base configuration does not parse.
    #[error("manifest base_config: {0}")]
    BaseConfig(String),
    /// A table of the sweep cannot be read.
    #[error("{}: cannot read: {source}", path.display())]
    Unreadable { path: PathBuf, source: std::io::Error },
    /// A file of the report cannot be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    /// A figure cannot be drawn or written.
    #[error("{}: {source}", stem.display())]
    Figure { stem: PathBuf, source: FigureError },
    /// The manifest's stored spec (with its `--set`s) does not read.
    #[error("the sweep's stored spec: {0}")]
    StoredSpec(String),
    /// `--measure` names no numeric result column.
    #[error(
        "--measure {column}: not a numeric result column of the summary{}; a measure is such a column, `sla` (the \
         split's change of step length asymmetry) or `fell` (the share of a row's replicates that fell)",
        crate::diagnostics::did_you_mean(.nearest.as_deref())
    )]
    UnknownMeasure { column: String, nearest: Option<String> },
    /// `--measure sla` of a protocol without a split phase.
    #[error("--measure sla: the protocol has no split phase; give --measure COLUMN")]
    NoSplitPhase,
    /// No default measure exists.
    #[error(
        "the protocol has no split phase and no after-effect, so there is no default measure; give --measure COLUMN \
         (a numeric result column of the summary, or fell)"
    )]
    NoDefaultMeasure,
    /// A grid's option on a design's report.
    #[error(
        "{option}: {dir} holds a [design] sweep, whose report is its sensitivity indices; {option} is for a grid's \
         report (give --measure COLUMN to choose the indices' measures)",
        dir = .dir.display()
    )]
    GridOption { option: &'static str, dir: PathBuf },
    /// `--measure` on a grid's report.
    #[error(
        "--measure: {} holds a sweep without a [design]; --measure chooses the measures of a design's sensitivity \
         indices",
        .dir.display()
    )]
    MeasureOnGrid { dir: PathBuf },
}

impl ReportError {
    /// Whether the user's input is at fault (else the file system is).
    pub fn is_input(&self) -> bool {
        !matches!(self, ReportError::Write { .. } | ReportError::Figure { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn swept() -> Vec<String> {
        vec!["learner.learning_rate".into(), "noise.energy_additive".into()]
    }

    #[test]
    fn every_message_names_its_cause() {
        let io = || std::io::Error::other("denied");
        let cases = [
            (ReportError::NoManifest("out/x".into()), "out/x: no manifest.json; not a gaitsweep sweep folder"),
            (
                ReportError::NoFolder("out/x".into()),
                "out/x: no such folder; give the output folder of a sweep (results/<name> by default)",
            ),
            (
                ReportError::NotAFolder("s.toml".into()),
                "s.toml: is a file, not a sweep folder; a report reads the folder a sweep wrote (`gaitsweep run \
                 SPEC` writes results/<name>/ by default)",
            ),
            (
                ReportError::NoSummary("out/x".into()),
                "out/x: no summary.parquet yet; run `gaitsweep merge out/x` first",
            ),
            (
                ReportError::NotASummary("out/x/summary.parquet".into()),
                "out/x/summary.parquet: not a gaitsweep summary",
            ),
            (
                ReportError::MissingColumn { path: "out/x/traces.parquet".into(), column: "job_id" },
                "out/x/traces.parquet: no job_id column",
            ),
            (ReportError::EmptySummary("out/x".into()), "out/x: the summary has no rows"),
            (
                ReportError::UnknownNoise { column: "noise.nope".into(), swept: swept() },
                "--noise noise.nope: not a swept column (swept: learner.learning_rate, noise.energy_additive)",
            ),
            (
                ReportError::UnknownRate { column: "learner.rate".into(), swept: swept() },
                "--rate learner.rate: not a swept column (swept: learner.learning_rate, noise.energy_additive)",
            ),
            (
                ReportError::WhereNotSwept {
                    column: "learner.learnin_rate".into(),
                    hint: " (did you mean `learner.learning_rate`?)".into(),
                    swept: swept(),
                },
                "--where learner.learnin_rate=...: not a swept column (did you mean `learner.learning_rate`?) (swept: \
                 learner.learning_rate, noise.energy_additive)",
            ),
            (
                ReportError::WhereReplicate,
                "--where replicate=...: every figure averages the replicates, so none can be chosen; choose panels by \
                 a swept column",
            ),
            (
                ReportError::WhereNoMatch {
                    column: "learner.learning_rate".into(),
                    value: "7".into(),
                    values: vec!["1e-5".into(), "1e-4".into()],
                },
                "--where learner.learning_rate=7: no job has this value (its values: 1e-5, 1e-4)",
            ),
            (
                ReportError::WhereTwice("learner.learning_rate".into()),
                "--where learner.learning_rate=... is given twice; give its values as one list: --where \
                 'learner.learning_rate=[a, b]'",
            ),
            (
                ReportError::UnknownCurve { column: "seed".into(), swept: swept() },
                "--curve seed=...: not a swept column (swept: learner.learning_rate, noise.energy_additive, or replicate)",
            ),
            (
                ReportError::LockThreshold(1.5),
                "--lock-threshold 1.5: must lie strictly between 0 and 1 (a phase-locking value; the default is the sweep's analysis.lock_threshold)",
            ),
            (
                ReportError::NoPeriodAxis { threshold: 0.9, swept: swept() },
                "--lock-threshold 0.9: the sweep has no periodic_exo.period axis, so there is no entrainment band to judge (swept: learner.learning_rate, noise.energy_additive)",
            ),
            (ReportError::BaseConfig("expected `=`".into()), "manifest base_config: expected `=`"),
            (
                ReportError::Unreadable { path: "out/x/traces.parquet".into(), source: io() },
                "out/x/traces.parquet: cannot read: denied",
            ),
            (
                ReportError::Write { path: "out/x/report/report.md".into(), source: io() },
                "out/x/report/report.md: cannot write: denied",
            ),
            (
                ReportError::Figure {
                    stem: "out/x/report/figures/learning_curves".into(),
                    source: FigureError::Draw(crate::report::figures::DrawError("no font".into())),
                },
                "out/x/report/figures/learning_curves: drawing failed: no font",
            ),
        ];
        for (e, message) in cases {
            assert_eq!(e.to_string(), message);
        }
        assert!(ReportError::EmptySummary("x".into()).is_input());
        assert!(!ReportError::Write { path: "x".into(), source: io() }.is_input());
    }

    #[test]
    fn an_unreadable_manifest_is_reported_as_the_store_says() {
        let dir = std::env::temp_dir().join(format!("gaitsweep-report-error-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("manifest.json"), "{").unwrap();
        let store = crate::sweep::store::Store::new(&dir);
        let e = ReportError::Manifest(store.read_manifest().unwrap_err());
        let path = store.manifest_path();
        assert!(e.to_string().starts_with(&format!("{}: not a gaitsweep manifest (", path.display())), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
