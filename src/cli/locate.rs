//! `gaitsweep locate`: the search for a crossing level, per cell, on the command line (parsing
//! and printing only; the search is `search::locate`).

use std::path::PathBuf;

use super::CliError;
use super::sweeps::{load, out_dir, stop_on_ctrl_c};
use crate::report::format::number;
use crate::search::{LocateOptions, locate};

/// `gaitsweep locate`: the parsed arguments resolved into the search's options.
pub(super) fn run(c: super::LocateArgs) -> Result<(), CliError> {
    if let Some(out) = &c.out {
        super::check_path_text("--out", out)?;
    }
    let (loaded, model) = load(&c.spec, &c.set)?;
    let opts = LocateOptions {
        out: out_dir(&loaded, c.out),
        threads: c.threads.unwrap_or_else(crate::sweep::run::cores),
        fresh: c.fresh,
    };
    let stop = stop_on_ctrl_c();
    let mut on_round = |round: usize, jobs: usize, active: usize| {
        tell!("round {round}: {jobs} probe jobs; {active} cells still searching");
    };
    let r = locate(&loaded, &model, &opts, &mut on_round, &stop)?;
    if r.interrupted {
        return Err(CliError {
            code: 130,
            message: format!(
                "interrupted after {} new jobs; run the same command again to resume (done jobs are kept)",
                r.ran
            ),
        });
    }
    for t in &r.thresholds {
        let cell: Vec<String> = t.assignments.iter().map(|(p, v)| format!("{p}={v}")).collect();
        let e = &t.estimate;
        say!(
            "{}: {} level {} (95 % range {} .. {}), {} probes, {} jobs",
            cell.join(" "),
            t.outcome.status(),
            number(e.level),
            number(e.low),
            number(e.high),
            t.probes,
            t.jobs
        );
    }
    say!(
        "{}: {} cells, {} jobs ({} already done, {} ran) in {} rounds, {:.1} s; wrote thresholds.parquet and \
         summary.parquet",
        opts.out.display(),
        r.thresholds.len(),
        r.jobs,
        r.already_done,
        r.ran,
        r.rounds,
        r.wall_seconds
    );
    Ok(())
}

/// `gaitsweep report DIR` of a search's folder: the boundary figure.
pub(super) fn report(dir: &std::path::Path) -> Result<(), CliError> {
    let stem: PathBuf = crate::search::figure::boundary(dir)?;
    say!("wrote {}.svg and {}.png", stem.display(), stem.display());
    Ok(())
}
