//! `gaitsweep locate`: the search for a crossing level, per cell, on the command line (parsing
//! and printing only; the search is `search::locate`).

use super::CliError;
use super::api::{LocateRequest, LocateSetup, SpecSource};
use super::sweeps::stop_on_ctrl_c;
use crate::report::format::number;
use crate::search::locate;

/// `gaitsweep locate`: the parsed arguments resolved into the search's options.
pub(super) fn run(c: super::LocateArgs) -> Result<(), CliError> {
    let request =
        LocateRequest { spec: SpecSource::File(c.spec), set: c.set, out: c.out, threads: c.threads, fresh: c.fresh };
    let LocateSetup { loaded, model, opts } = request.setup()?;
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
