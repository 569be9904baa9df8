//! Every name gaitsweep writes into a sweep folder, in one place: what
//! `--fresh` may remove, what the readers read, and what makes a folder a
//! sweep folder. A folder holding anything else (a user's file, a
//! symbolic link, a FIFO, a socket or a device, a folder where a file
//! belongs) is refused by name, before anything is opened or written.
//!
//! ```text
//! DIR/manifest.json                  which sweep this is
//! DIR/.lock, .lock-claim, .lock-shard-I-of-N
//! DIR/parts/journal-<tag>.jsonl      finished jobs, a line each, as they finish
//! DIR/parts/rows-<tag>.parquet       journals compacted
//! DIR/parts/writing-<tag>            a writer at work (its heartbeat; see `writers`)
//! DIR/parts/traces/<job id>.parquet  a traced job's trace
//! DIR/parts/quarantine/<part>[.K]    parts found empty or torn, set aside
//! DIR/parts/.merge-<tag>/run-<K>.parquet   a merge's sorted runs (scratch)
//! DIR/summary.parquet, DIR/timings.parquet, DIR/traces/traces.parquet, DIR/thresholds.parquet
//! DIR/<name>.sbatch, DIR/<name>.merge.sbatch, DIR/slurm/<job>_<task>.out, DIR/slurm/merge-<job>.out
//! DIR/report/...                     the report (tables, report.md, figures/)
//! .<file>.tmp-<tag>                  any of these files while it is written
//! ```
//!
//! A `<tag>` is letters, digits, `_` and `-`. Names an NFS or FUSE client
//! makes for a file removed while open (`.nfs…`, `.fuse_hidden…`), and the
//! ones a desktop's folder view leaves (`.DS_Store`, `._…`, `Thumbs.db`,
//! `desktop.ini`), are neither gaitsweep's nor foreign: they are left alone.
//!
//! Symbolic links: the folder itself may be one (an `--out` on another
//! disk); nothing inside it may be, since gaitsweep never makes one and a
//! link would let a removal or a write reach outside the folder.

use std::path::{Path, PathBuf};

/// Where a name is: which folder of a sweep folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    Top,
    Parts,
    TraceParts,
    Quarantine,
    MergeScratch,
    Traces,
    Slurm,
    Report,
    ReportFigures,
}

/// What a name is. Folders are those whose [`Role::folder`] is `Some`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Manifest,
    Lock,
    Summary,
    Timings,
    Thresholds,
    Script,
    Parts,
    Journal,
    RowsPart,
    Writer,
    TraceParts,
    TracePart,
    Quarantine,
    SetAside,
    MergeScratch,
    MergeRun,
    Traces,
    MergedTraces,
    SlurmLogs,
    SlurmLog,
    Report,
    ReportFile,
    ReportFigures,
    ReportFigure,
    /// A report being written or replaced (`.report.tmp-<tag>`, `.report.old-<tag>`).
    ReportStaging,
    /// A file of one of the roles above while it is written.
    Temporary,
    /// A name of the file system's client (see the module documentation).
    Client,
}

impl Role {
    /// The folder a role is, if it is one.
    pub fn folder(self) -> Option<Place> {
        Some(match self {
            Role::Parts => Place::Parts,
            Role::TraceParts => Place::TraceParts,
            Role::Quarantine => Place::Quarantine,
            Role::MergeScratch => Place::MergeScratch,
            Role::Traces => Place::Traces,
            Role::SlurmLogs => Place::Slurm,
            Role::Report | Role::ReportStaging => Place::Report,
            Role::ReportFigures => Place::ReportFigures,
            _ => return None,
        })
    }

    /// Whether `--fresh` removes it: the results and what is made of them,
    /// not the locks (other processes may hold them), the Slurm scripts and
    /// their logs (how the sweep is run), or a client's names.
    pub fn is_result(self) -> bool {
        !matches!(self, Role::Lock | Role::Script | Role::SlurmLogs | Role::SlurmLog | Role::Client)
    }
}

/// A tag: 1 to 200 letters, digits, `_` and `-`.
pub fn is_tag(s: &str) -> bool {
    !s.is_empty() && s.len() <= 200 && s.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

fn digits(s: &str) -> bool {
    !s.is_empty() && s.len() <= 20 && s.bytes().all(|b| b.is_ascii_digit())
}

/// A job id: 16 lowercase hex digits.
pub fn is_job_id(s: &str) -> bool {
    s.len() == 16 && s.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// A sweep name as specs allow it: letters, digits, `-`, `_`, `.`, starting with a letter or digit.
fn is_sweep_name(s: &str) -> bool {
    super::spec::is_safe_name(s)
}

/// The report's tables.
const REPORT_TABLES: [&str; 6] =
    ["aggregate", "breakdown", "convergence", "entrainment", "entrainment_periods", "sensitivity"];

/// The measures a breakdown figure or heat map draws (`report::MEASURES`;
/// a test there keeps the two lists equal: the sweep layer imports nothing
/// of the report).
pub const BREAKDOWN_MEASURES: [&str; 2] = ["sla", "energy"];

/// Figure kinds drawn once per report (or per combination of values).
const SINGLE_KINDS: [&str; 3] = ["entrainment_tongue", "learning_curves", "convergence"];

/// A figure's stem as the report names it (`report::names`): the old
/// numbered forms (`breakdown_sla_3`, `convergence_0`), a one-figure kind
/// alone, or `<kind>_<rest>` where rest is 1 to 200 bytes of
/// `[A-Za-z0-9._=-]` that either names a panel's values (holds `=`) or is a
/// measure the kind draws. Kept strict: a user's `breakdown_draft.svg` is
/// not ours, and a report never removes it.
fn is_figure_stem(s: &str) -> bool {
    if SINGLE_KINDS.contains(&s) || s.strip_prefix("convergence_").is_some_and(digits) {
        return true;
    }
    let stem_chars = |r: &str| {
        !r.is_empty() && r.len() <= 200 && r.bytes().all(|b| b.is_ascii_alphanumeric() || b"._=-".contains(&b))
    };
    let measure_chars = |r: &str| stem_chars(r) && !r.contains('=');
    let old = ["breakdown_", "heatmap_", "sobol_", "morris_"];
    if let Some(rest) = old.iter().find_map(|p| s.strip_prefix(p))
        && rest.rsplit_once('_').is_some_and(|(measure, k)| is_tag(measure) && digits(k))
    {
        return true;
    }
    let Some((kind, rest)) = s.split_once('_').filter(|(_, r)| stem_chars(r)) else {
        return false;
    };
    let draws = match kind {
        "breakdown" | "heatmap" => BREAKDOWN_MEASURES.contains(&rest),
        "quicklook" | "sobol" | "morris" => measure_chars(rest),
        "convergence" => false,
        _ => return false,
    };
    rest.contains('=') || draws
}

/// Whether `name` is a name the file system's client or the desktop makes
/// (a removed file's `.nfs…` or `.fuse_hidden…`; the folder views' `.DS_Store`,
/// `._…`, `Thumbs.db` and `desktop.ini`): never read, never removed.
fn is_client(name: &str) -> bool {
    let hex = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_hexdigit());
    name.strip_prefix(".nfs").is_some_and(hex)
        || name.strip_prefix(".fuse_hidden").is_some_and(hex)
        || matches!(name, ".DS_Store" | "Thumbs.db" | "desktop.ini")
        || name.strip_prefix("._").is_some_and(|rest| !rest.is_empty())
}

/// The role of a file name in `place` (not a temporary one).
fn file_role(place: Place, name: &str) -> Option<Role> {
    let (stem, ext) = name.rsplit_once('.').unwrap_or((name, ""));
    Some(match place {
        Place::Top => match name {
            "manifest.json" => Role::Manifest,
            ".lock" | ".lock-claim" => Role::Lock,
            "summary.parquet" => Role::Summary,
            "timings.parquet" => Role::Timings,
            "thresholds.parquet" => Role::Thresholds,
            _ if name
                .strip_prefix(".lock-shard-")
                .and_then(|s| s.split_once("-of-"))
                .is_some_and(|(i, n)| digits(i) && digits(n)) =>
            {
                Role::Lock
            }
            _ if ext == "sbatch" && is_sweep_name(stem.strip_suffix(".merge").unwrap_or(stem)) => Role::Script,
            _ => return None,
        },
        Place::Parts => match (name.split_once('-'), ext) {
            (Some(("journal", _)), "jsonl") if is_tag(&stem["journal-".len()..]) => Role::Journal,
            (Some(("rows", _)), "parquet") if is_tag(&stem["rows-".len()..]) => Role::RowsPart,
            (Some(("writing", tag)), _) if is_tag(tag) => Role::Writer,
            _ => return None,
        },
        Place::TraceParts => match ext {
            "parquet" if is_job_id(stem) => Role::TracePart,
            _ => return None,
        },
        Place::Quarantine => {
            // A part's or a trace part's name, with `.K` if that name was taken.
            let base = match name.rsplit_once('.') {
                Some((b, k)) if digits(k) => b,
                _ => name,
            };
            match (file_role(Place::Parts, base), file_role(Place::TraceParts, base)) {
                (Some(Role::RowsPart), _) | (_, Some(Role::TracePart)) => Role::SetAside,
                _ => return None,
            }
        }
        Place::MergeScratch => match name.strip_prefix("run-").and_then(|r| r.strip_suffix(".parquet")) {
            Some(k) if digits(k) => Role::MergeRun,
            _ => return None,
        },
        Place::Traces => match name {
            "traces.parquet" => Role::MergedTraces,
            _ => return None,
        },
        Place::Slurm => match (stem.strip_prefix("merge-"), stem.split_once('_'), ext) {
            (Some(job), _, "out") if digits(job) => Role::SlurmLog,
            (None, Some((job, task)), "out") if digits(job) && digits(task) => Role::SlurmLog,
            _ => return None,
        },
        Place::Report => match (stem, ext) {
            (t, "parquet" | "csv") if REPORT_TABLES.contains(&t) => Role::ReportFile,
            ("report", "md" | "html") | ("boundary", "svg" | "png") => Role::ReportFile,
            _ => return None,
        },
        Place::ReportFigures => match ext {
            "svg" | "png" if is_figure_stem(stem) => Role::ReportFigure,
            _ => return None,
        },
    })
}

/// The role of a folder name in `place`.
fn folder_role(place: Place, name: &str) -> Option<Role> {
    Some(match (place, name) {
        (Place::Top, "parts") => Role::Parts,
        (Place::Top, "traces") => Role::Traces,
        (Place::Top, "slurm") => Role::SlurmLogs,
        (Place::Top, "report") => Role::Report,
        (Place::Top, _) if staged_report(name) => Role::ReportStaging,
        (Place::Parts, "traces") => Role::TraceParts,
        (Place::Parts, "quarantine") => Role::Quarantine,
        (Place::Parts, _) if name.strip_prefix(".merge-").is_some_and(is_tag) => Role::MergeScratch,
        (Place::Report, "figures") => Role::ReportFigures,
        _ => return None,
    })
}

fn staged_report(name: &str) -> bool {
    [".report.tmp-", ".report.old-"].iter().any(|p| name.strip_prefix(p).is_some_and(is_tag))
}

/// The role of `name` in `place`, for an entry that is a folder or not.
/// `None`: not a name gaitsweep writes there.
pub fn role(place: Place, name: &str, is_folder: bool) -> Option<Role> {
    if is_client(name) {
        return Some(Role::Client);
    }
    if is_folder {
        return folder_role(place, name);
    }
    if let Some(written) = name.strip_prefix('.').and_then(|n| n.rsplit_once(".tmp-")) {
        let (file, tag) = written;
        return (is_tag(tag) && file_role(place, file).is_some()).then_some(Role::Temporary);
    }
    file_role(place, name)
}

/// Whether `role` is a folder in `place`, whatever kind the entry has:
/// `Some(true)` if the name is a folder's, `Some(false)` a file's, `None`
/// if it is no name of gaitsweep's there.
pub fn expected_kind(place: Place, name: &str) -> Option<bool> {
    match (role(place, name, true), role(place, name, false)) {
        (Some(Role::Client), _) => None,
        (Some(_), _) => Some(true),
        (None, Some(_)) => Some(false),
        (None, None) => None,
    }
}

pub use crate::export::{EntryKind, open_regular, read_regular};

/// One entry of a sweep folder that is gaitsweep's: where, and what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    pub path: PathBuf,
    pub role: Role,
}

/// What is wrong with an entry of a sweep folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// Not a name gaitsweep writes there.
    Foreign(PathBuf),
    /// Not a regular file or folder (what it is).
    NotRegular(PathBuf, &'static str),
    /// A folder where gaitsweep keeps a file (`true`), or a file where it keeps a folder.
    WrongKind(PathBuf, bool),
}

/// Every entry under `dir` (a sweep folder; it may itself be a link),
/// in name order within each folder, with what is wrong with any entry.
/// A folder of gaitsweep's is listed before what it holds. Entries that
/// vanish while they are listed (a file renamed into place) are left out.
pub fn walk(dir: &Path) -> std::io::Result<(Vec<Found>, Vec<Refusal>)> {
    let mut found = Vec::new();
    let mut refused = Vec::new();
    walk_in(dir, Place::Top, &mut found, &mut refused)?;
    Ok((found, refused))
}

fn walk_in(dir: &Path, place: Place, found: &mut Vec<Found>, refused: &mut Vec<Refusal>) -> std::io::Result<()> {
    let mut entries: Vec<(String, PathBuf, std::io::Result<std::fs::FileType>)> = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        entries.push((name, e.path(), e.file_type()));
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, path, kind) in entries {
        let kind = match kind {
            Ok(t) => EntryKind::of(t),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(e),
        };
        let is_folder = kind == EntryKind::Folder;
        match (role(place, &name, is_folder), kind) {
            (Some(Role::Client), _) => found.push(Found { path, role: Role::Client }),
            (_, EntryKind::Other(what)) => refused.push(Refusal::NotRegular(path, what)),
            (Some(role), _) => {
                found.push(Found { path: path.clone(), role });
                if let Some(inner) = role.folder() {
                    match walk_in(&path, inner, found, refused) {
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                        other => other?,
                    }
                }
            }
            (None, _) => match expected_kind(place, &name) {
                Some(want_folder) => refused.push(Refusal::WrongKind(path, !want_folder)),
                None => refused.push(Refusal::Foreign(path)),
            },
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_gaitsweep_writes_has_its_role_and_nothing_else_has_one() {
        let ours = [
            (Place::Top, "manifest.json", false, Role::Manifest),
            (Place::Top, ".lock", false, Role::Lock),
            (Place::Top, ".lock-claim", false, Role::Lock),
            (Place::Top, ".lock-shard-3-of-12", false, Role::Lock),
            (Place::Top, "summary.parquet", false, Role::Summary),
            (Place::Top, "timings.parquet", false, Role::Timings),
            (Place::Top, "thresholds.parquet", false, Role::Thresholds),
            (Place::Top, "quick.sbatch", false, Role::Script),
            (Place::Top, "quick.merge.sbatch", false, Role::Script),
            (Place::Top, ".manifest.json.tmp-123-4af0", false, Role::Temporary),
            (Place::Top, ".summary.parquet.tmp-9", false, Role::Temporary),
            (Place::Top, "parts", true, Role::Parts),
            (Place::Top, "traces", true, Role::Traces),
            (Place::Top, "slurm", true, Role::SlurmLogs),
            (Place::Top, "report", true, Role::Report),
            (Place::Top, ".report.tmp-77-ab", true, Role::ReportStaging),
            (Place::Top, ".nfs000000000012ab34", false, Role::Client),
            (Place::Top, ".DS_Store", false, Role::Client),
            (Place::Parts, "._rows-a.parquet", false, Role::Client),
            (Place::Parts, "journal-s1of2-p77-1a2b-00000.jsonl", false, Role::Journal),
            (Place::Parts, "rows-s1of2-p77-1a2b-00003.parquet", false, Role::RowsPart),
            (Place::Parts, ".rows-a-00000.parquet.tmp-77-1", false, Role::Temporary),
            (Place::Parts, "writing-s1of2-p77-1a2b", false, Role::Writer),
            (Place::Parts, "traces", true, Role::TraceParts),
            (Place::Parts, "quarantine", true, Role::Quarantine),
            (Place::Parts, ".merge-77-1a2b", true, Role::MergeScratch),
            (Place::TraceParts, "0123456789abcdef.parquet", false, Role::TracePart),
            (Place::TraceParts, ".0123456789abcdef.parquet.tmp-5", false, Role::Temporary),
            (Place::Quarantine, "rows-a-00000.parquet", false, Role::SetAside),
            (Place::Quarantine, "rows-a-00000.parquet.2", false, Role::SetAside),
            (Place::Quarantine, "0123456789abcdef.parquet", false, Role::SetAside),
            (Place::MergeScratch, "run-000012.parquet", false, Role::MergeRun),
            (Place::Traces, "traces.parquet", false, Role::MergedTraces),
            (Place::Slurm, "1234_7.out", false, Role::SlurmLog),
            (Place::Slurm, "merge-1235.out", false, Role::SlurmLog),
            (Place::Report, "aggregate.parquet", false, Role::ReportFile),
            (Place::Report, "breakdown.csv", false, Role::ReportFile),
            (Place::Report, "report.md", false, Role::ReportFile),
            (Place::Report, "boundary.png", false, Role::ReportFile),
            (Place::Report, "figures", true, Role::ReportFigures),
            (Place::ReportFigures, "breakdown_sla_0.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "heatmap_stl_2.png", false, Role::ReportFigure),
            (Place::ReportFigures, "learning_curves.svg", false, Role::ReportFigure),
            (Place::Report, "convergence.csv", false, Role::ReportFile),
            (Place::ReportFigures, "convergence_3.png", false, Role::ReportFigure),
            (Place::Report, "sensitivity.parquet", false, Role::ReportFile),
            (Place::ReportFigures, "sobol_split_energy_reduction_1.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "morris_sla_0.png", false, Role::ReportFigure),
            (Place::Report, "report.html", false, Role::ReportFile),
            (Place::ReportFigures, "convergence.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "breakdown_sla.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "heatmap_energy.png", false, Role::ReportFigure),
            (
                Place::ReportFigures,
                "breakdown_sla_exploration_std=2e-4_memory_length=30_trust_region=0.25.svg",
                false,
                Role::ReportFigure,
            ),
            (Place::ReportFigures, "heatmap_sla_protocol=classic-split.png", false, Role::ReportFigure),
            (Place::ReportFigures, "convergence_energy_weight=0.75_trust_region=0.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "sobol_sla_trust_region=0.25.png", false, Role::ReportFigure),
            (Place::ReportFigures, "sobol_split.energy_reduction.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "morris_fell_x=1_2.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "quicklook_split.sla_learning.svg", false, Role::ReportFigure),
            (Place::ReportFigures, "quicklook_fell.png", false, Role::ReportFigure),
        ];
        for (place, name, folder, want) in ours {
            assert_eq!(role(place, name, folder), Some(want), "{place:?} {name}");
        }
        let foreign = [
            (Place::Top, "notes.txt", false),
            (Place::Top, "manifest.json", true),
            (Place::Top, "parts", false),
            (Place::Top, ".manifest.json.tmp-", false),
            (Place::Top, ".notes.txt.tmp-1", false),
            (Place::Top, "-x.sbatch", false),
            (Place::Top, ".lock-shard-a-of-2", false),
            (Place::Parts, "data.parquet", false),
            (Place::Parts, "notes.txt", false),
            (Place::Parts, "journal-.jsonl", false),
            (Place::Parts, "rows-a b.parquet", false),
            (Place::Parts, "journal-x.jsonl", true),
            (Place::TraceParts, "0123456789ABCDEF.parquet", false),
            (Place::TraceParts, "x.parquet", false),
            (Place::Quarantine, "notes.txt", false),
            (Place::Traces, "mine.parquet", false),
            (Place::Slurm, "x.out", false),
            (Place::Report, "breakdown.json", false),
            (Place::Report, "mine.csv", false),
            (Place::ReportFigures, "mine.svg", false),
            (Place::ReportFigures, "convergence_x.svg", false),
            (Place::ReportFigures, "breakdown_draft.svg", false),
            (Place::ReportFigures, "heatmap_draft.png", false),
            (Place::ReportFigures, "breakdown_sla_a b.svg", false),
            (Place::ReportFigures, "quicklook_x/y.svg", false),
            (Place::ReportFigures, "heatmap_.svg", false),
            (Place::ReportFigures, "quicklook_.svg", false),
            (Place::ReportFigures, "quicklook.svg", false),
            (Place::ReportFigures, "breakdown.svg", false),
            (Place::ReportFigures, "report.html", false),
            (Place::ReportFigures, "breakdown_sla=1.pdf", false),
            (Place::Report, "report.htm", false),
        ];
        for (place, name, folder) in foreign {
            assert_eq!(role(place, name, folder), None, "{place:?} {name}");
        }
        assert_eq!(expected_kind(Place::Top, "parts"), Some(true));
        assert_eq!(expected_kind(Place::Top, "summary.parquet"), Some(false));
        assert_eq!(expected_kind(Place::Top, "notes.txt"), None);
        assert!(!Role::Lock.is_result() && !Role::Script.is_result() && Role::RowsPart.is_result());
    }

    #[test]
    fn a_walk_names_what_is_not_ours_and_never_opens_a_fifo() {
        let tmp = tempfile::Builder::new().prefix("gaitsweep-layout-").tempdir().unwrap();
        let d = tmp.path();
        std::fs::create_dir_all(d.join("parts/traces")).unwrap();
        std::fs::write(d.join("manifest.json"), "{}").unwrap();
        std::fs::write(d.join("parts/notes.txt"), "mine").unwrap();
        std::fs::create_dir(d.join("summary.parquet")).unwrap();
        std::os::unix::fs::symlink("/etc/passwd", d.join("timings.parquet")).unwrap();
        let fifo = d.join("parts/traces/0123456789abcdef.parquet");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let (found, refused) = walk(d).unwrap();
        let roles: Vec<Role> = found.iter().map(|f| f.role).collect();
        assert_eq!(roles, [Role::Manifest, Role::Parts, Role::TraceParts]);
        assert_eq!(
            refused,
            [
                Refusal::Foreign(d.join("parts/notes.txt")),
                Refusal::NotRegular(fifo.clone(), "a FIFO (named pipe)"),
                Refusal::WrongKind(d.join("summary.parquet"), true),
                Refusal::NotRegular(d.join("timings.parquet"), "a symbolic link"),
            ]
        );
        let e = open_regular(&fifo).unwrap_err();
        assert_eq!((e.kind(), e.to_string()), (std::io::ErrorKind::InvalidInput, "a FIFO (named pipe)".into()));
        let e = open_regular(&d.join("timings.parquet")).unwrap_err();
        assert_eq!(e.to_string(), "a symbolic link");
        assert_eq!(open_regular(&d.join("summary.parquet")).unwrap_err().to_string(), "a folder");
        assert_eq!(read_regular(&d.join("manifest.json")).unwrap(), b"{}");
    }
}
