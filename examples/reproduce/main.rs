//! Writes the user guide's results tables from runs of the shipped sweeps.
//!
//! ```text
//! cargo run --release --example reproduce -- [--only NAME]... [--quick] [--check] [--results DIR] [--threads N] [--list]
//! ```
//!
//! Every `<!-- table:NAME begin -->` ... `<!-- table:NAME end -->` region
//! of `README.md` and `docs/guide/src/reproducing.md`, `searching.md`,
//! `fitting.md` and `designs.md` is
//! made here: the sweeps it needs run (`gaitsweep run`, `locate`, `report`,
//! through the command line itself, into `DIR/<sweep name>`, by default
//! `results/`; a sweep already complete there is not run again), and the
//! table is written from their outputs (the report's CSV tables and
//! `thresholds.parquet`), its first line saying the gaitsweep version and
//! platform fingerprint that made it. `--check` writes nothing and exits
//! with 1 if a region differs from what the runs give, printing a line
//! diff; `--quick` takes only the tables whose sweeps take under a minute,
//! which `tests/generated_docs.rs` makes again in every test run. `--list`
//! says what each table runs. Exit codes: 0 done (or up to date), 1 a
//! region differs (`--check`) or a run failed, 2 bad arguments.
//!
//! All of them take about 35 minutes on two cores, most of it
//! `sweeps/entrainment.toml` (9000 jobs), the two 20-replicate grids and
//! `sweeps/sensitivity.toml` (24,576 jobs).

mod tables;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

#[derive(Parser)]
#[command(name = "reproduce", about = "Writes the user guide's results tables from runs of the shipped sweeps")]
struct Args {
    /// Only this table (repeatable; `--list` names them).
    #[arg(long, value_name = "NAME")]
    only: Vec<String>,
    /// Only the tables whose sweeps take under a minute.
    #[arg(long)]
    quick: bool,
    /// Write nothing: exit with 1 if a table differs from what the runs give.
    #[arg(long)]
    check: bool,
    /// Where the sweeps' folders are (and go).
    #[arg(long, value_name = "DIR", default_value = "results")]
    results: PathBuf,
    /// Worker threads of the runs (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// List the tables and what each runs.
    #[arg(long)]
    list: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let all = tables::all();
    if args.list {
        for t in &all {
            let quick = if t.quick { ", quick" } else { "" };
            println!("{} ({}{quick}): {:?}", t.name, t.file, t.steps);
        }
        return ExitCode::SUCCESS;
    }
    if let Some(bad) = args.only.iter().find(|n| !all.iter().any(|t| t.name == n.as_str())) {
        let names: Vec<&str> = all.iter().map(|t| t.name).collect();
        eprintln!("reproduce: --only {bad}: no such table; the tables: {}", names.join(", "));
        return ExitCode::from(2);
    }
    let chosen: Vec<&tables::Table> = all
        .iter()
        .filter(|t| args.only.is_empty() || args.only.iter().any(|n| n == t.name))
        .filter(|t| !args.quick || t.quick)
        .collect();
    // A table without its region would be made for nothing.
    match tables::regions_in_guide() {
        Ok(found) => {
            if let Some(t) = chosen.iter().find(|t| !found.iter().any(|(_, n)| n == t.name)) {
                eprintln!("reproduce: no region `<!-- table:{} begin -->` in {}", t.name, t.file);
                return ExitCode::from(1);
            }
        }
        Err(e) => {
            eprintln!("reproduce: {e}");
            return ExitCode::from(1);
        }
    }
    let out = tables::Outputs { results: args.results.clone(), threads: args.threads };
    let result = tables::make(&chosen, &out).and_then(|made| tables::check_or_update(&made, !args.check));
    match result {
        Ok(differences) if differences.is_empty() => {
            eprintln!("reproduce: {} table(s) up to date", chosen.len());
            ExitCode::SUCCESS
        }
        Ok(differences) if args.check => {
            eprintln!(
                "{}\nreproduce: {} table(s) differ from what the runs give",
                differences.join("\n"),
                differences.len()
            );
            ExitCode::from(1)
        }
        Ok(differences) => {
            for d in &differences {
                eprintln!("reproduce: rewritten: {}", d.lines().next().unwrap_or(""));
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("reproduce: {e}");
            ExitCode::from(1)
        }
    }
}
