//! The generated parts of the user guide are what the code makes now.
//!
//! * `docs/guide/src/cli.md`: each `<!-- cli:COMMAND -->` region is
//!   `gaitsweep COMMAND --help` (`cli:gaitsweep` the top level's), rendered
//!   from the clap definitions at a fixed width of [`HELP_WIDTH`] columns
//!   so that it does not depend on the terminal; every command has a region
//!   and every region names a command.
//! * `docs/guide/src/output.md`: each `<!-- columns:TABLE -->` region is
//!   the dictionary of a table's columns, their names and types from the
//!   column lists the writers use and their meanings as written in the
//!   region (`columns` below); and a real small sweep, search, report, fit
//!   and landscape write exactly the columns and types listed.
//! * the results tables (`<!-- table:NAME -->`, made by `cargo run
//!   --release --example reproduce`) whose sweeps take seconds: made again
//!   and compared.
//!
//! On a difference the test fails with a line diff naming the region.
//! `GAITSWEEP_UPDATE_DOCS=1 cargo test --test generated_docs` rewrites the
//! regions instead (as expect-test's `UPDATE_EXPECT`), and then fails only
//! on what it cannot write: a column without a meaning.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod common;

#[path = "generated_docs/columns.rs"]
mod columns;
#[path = "generated_docs/written.rs"]
mod written;

/// The results tables' tool (`examples/reproduce`), whose marked regions
/// every part here shares.
#[allow(dead_code)]
#[path = "../examples/reproduce/tables/mod.rs"]
mod tables;

use tables::regions;

/// The terminal width the command-line reference is rendered at.
const HELP_WIDTH: usize = 100;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn guide(chapter: &str) -> PathBuf {
    root().join("docs/guide/src").join(chapter)
}

/// Checks (or, with the update variable, rewrites) `file`'s regions of
/// `kind` against `made`, and fails with every difference.
fn check_regions(file: &Path, kind: &str, made: &BTreeMap<String, String>) {
    let update = regions::update_requested();
    let differences = regions::check_or_update(file, kind, made, update).unwrap_or_else(|e| panic!("{e}"));
    if update {
        for d in &differences {
            eprintln!("rewritten: {}", d.lines().next().unwrap_or(""));
        }
    } else {
        assert!(
            differences.is_empty(),
            "{}\n\n{} region(s) differ; `{}=1 cargo test --test generated_docs` rewrites them",
            differences.join("\n"),
            differences.len(),
            regions::UPDATE_VARIABLE
        );
    }
}

/// The names that `found` (the file's regions) and `expected` (what the
/// code has) do not share, as a message, or `None`.
fn unmatched(file: &Path, kind: &str, found: &[String], expected: &[String], what: &str) -> Option<String> {
    let missing: Vec<&String> = expected.iter().filter(|n| !found.contains(n)).collect();
    let extra: Vec<&String> = found.iter().filter(|n| !expected.contains(n)).collect();
    let mut out = Vec::new();
    if !missing.is_empty() {
        out.push(format!("{}: no region `<!-- {kind}:NAME begin -->` for the {what} {missing:?}", file.display()));
    }
    if !extra.is_empty() {
        out.push(format!("{}: the regions {extra:?} name no {what}", file.display()));
    }
    (!out.is_empty()).then(|| out.join("\n"))
}

/// Each command's `--help`, by region name: `gaitsweep` for the top level.
fn cli_help() -> BTreeMap<String, String> {
    let mut cmd = gaitsweep::cli::command().term_width(HELP_WIDTH);
    cmd.build();
    let fence = |help: String| format!("```text\n{}\n```\n", help.trim_end());
    // `render_help`: what `--help` prints when no argument has a long
    // help of its own (the second test holds it to the binary's).
    let mut out = BTreeMap::from([("gaitsweep".to_string(), fence(cmd.clone().render_help().to_string()))]);
    for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
        let help = sub.clone().term_width(HELP_WIDTH).render_help().to_string();
        out.insert(sub.get_name().to_string(), fence(help));
    }
    out
}

#[test]
fn the_command_line_reference_is_each_commands_help() {
    let file = guide("cli.md");
    let made = cli_help();
    let found = regions::names(&file, "cli").unwrap();
    let expected: Vec<String> = made.keys().cloned().collect();
    if let Some(m) = unmatched(&file, "cli", &found, &expected, "command") {
        panic!("{m}");
    }
    check_regions(&file, "cli", &made);
}

#[test]
fn the_help_is_rendered_as_the_binary_prints_it() {
    // The reference is the binary's own `--help`, of every command: the
    // same text at the width the binary uses where it cannot ask the
    // terminal (its output here is a pipe).
    let made = cli_help();
    for name in made.keys() {
        let args = if name == "gaitsweep" { vec!["--help"] } else { vec![name.as_str(), "--help"] };
        let o = common::gaitsweep(&args);
        common::ok(&o);
        let printed = format!("```text\n{}\n```\n", common::stdout(&o).trim_end());
        assert_eq!(made[name], printed, "gaitsweep {}", args.join(" "));
    }
}

#[test]
fn the_column_dictionary_is_the_code_column_lists() {
    let file = guide("output.md");
    let lists = columns::code_lists();
    let text = std::fs::read_to_string(&file).unwrap();
    let found = regions::regions(&file, &text, "columns").unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<String> = found.iter().map(|r| r.name.clone()).collect();
    let expected: Vec<String> = lists.iter().map(|(n, _)| n.to_string()).collect();
    if let Some(m) = unmatched(&file, "columns", &names, &expected, "table with a column list in the code") {
        panic!("{m}");
    }
    let mut made = BTreeMap::new();
    let mut errors = Vec::new();
    for r in &found {
        let (_, code) = lists.iter().find(|(n, _)| *n == r.name).expect("matched above");
        match columns::make(&r.name, code, &r.text) {
            Ok((text, stale)) => {
                for s in stale {
                    eprintln!("{}: {s}", file.display());
                }
                made.insert(r.name.clone(), text);
            }
            Err(e) => errors.push(format!("{}:{}: {e}", file.display(), r.line)),
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    check_regions(&file, "columns", &made);
}

#[test]
fn a_sweep_with_traces_and_its_report_write_the_listed_columns() {
    written::a_sweep_and_its_report(&columns::code_lists());
}

#[test]
fn a_convergence_table_writes_the_listed_columns() {
    written::a_convergence_table(&columns::code_lists());
}

#[test]
fn an_entrainment_report_writes_the_listed_columns() {
    written::an_entrainment_report(&columns::code_lists());
}

#[test]
fn design_sweeps_and_their_reports_write_the_listed_columns() {
    written::design_reports(&columns::code_lists());
}

#[test]
fn a_search_writes_the_listed_columns() {
    written::a_search(&columns::code_lists());
}

#[test]
fn a_fit_a_landscape_and_a_trace_write_the_listed_columns() {
    written::a_fit_a_landscape_and_a_trace(&columns::code_lists());
}

#[test]
fn every_results_table_has_its_region_and_every_region_a_table() {
    let found = tables::regions_in_guide().unwrap();
    let names: Vec<String> = found.iter().map(|(_, n)| n.clone()).collect();
    let expected: Vec<String> = tables::all().iter().map(|t| t.name.to_string()).collect();
    if let Some(m) = unmatched(
        Path::new("README.md, docs/guide/src"),
        "table",
        &names,
        &expected,
        "results table of examples/reproduce",
    ) {
        panic!("{m}");
    }
    for t in tables::all() {
        let (file, _) = found.iter().find(|(_, n)| n == t.name).unwrap();
        assert_eq!(file, &tables::file(t.file), "table `{}` is made for {}", t.name, t.file);
    }
}

/// The tables whose sweeps take seconds, made again from fresh runs.
#[test]
fn the_quick_results_tables_are_what_their_sweeps_give() {
    let results = common::scratch("reproduce");
    let all = tables::all();
    let quick: Vec<&tables::Table> = all.iter().filter(|t| t.quick).collect();
    let started = std::time::Instant::now();
    let out = tables::Outputs { results: results.to_path_buf(), threads: None };
    let made = tables::make(&quick, &out).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("the quick tables: {:.1} s", started.elapsed().as_secs_f64());
    for (file, regions) in &made {
        check_regions(file, "table", regions);
    }
}

#[test]
fn a_command_without_a_region_and_a_region_without_a_command_are_named() {
    let (found, expected) = (vec!["run".to_string(), "gone".to_string()], vec!["run".to_string(), "new".to_string()]);
    assert_eq!(
        unmatched(Path::new("cli.md"), "cli", &found, &expected, "command").unwrap(),
        "cli.md: no region `<!-- cli:NAME begin -->` for the command [\"new\"]\ncli.md: the regions [\"gone\"] name no command"
    );
    assert!(unmatched(Path::new("cli.md"), "cli", &expected, &expected, "command").is_none());
}
