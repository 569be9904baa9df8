//! `gaitsweep status`: what a sweep folder holds and who writes into it
//! ([`crate::sweep::state`] reads it, without a lock, writing nothing).

use std::path::Path;

use super::CliError;
use super::slurm::sh_path;
use crate::sweep::state::{self, SweepState, WriterState};

/// `12345` as `12,345`.
fn count(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// A duration as a reader reads it: `42 s`, `12 min`, `3 h 20 min`, `2 d 4 h`.
fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..120 => format!("{s} s"),
        120..7200 => format!("{} min", s / 60),
        7200..172_800 => format!("{} h {} min", s / 3600, s % 3600 / 60),
        _ => format!("{} d {} h", s / 86_400, s % 86_400 / 3600),
    }
}

/// A rate in jobs per second or per minute, whichever reads better.
fn rate(r: f64) -> String {
    if r >= 1.0 { format!("{r:.1} jobs/s") } else { format!("{:.1} jobs/min", r * 60.0) }
}

fn writer_words(w: &WriterState) -> String {
    let r = w.rate.map_or_else(|| "no beat yet".to_string(), rate);
    format!("{} on {} (process {}), {} jobs, {r}", w.state.as_str(), w.host, w.pid, count(w.jobs))
}

fn totals_line(s: &SweepState) -> String {
    let ended = format!("{} fell, {} errors", count(s.fell), count(s.errors));
    match s.total {
        Some(t) => {
            let pct = if t == 0 { 100.0 } else { 100.0 * s.done as f64 / t as f64 };
            format!("{} of {} jobs done ({pct:.0} %); {ended}", count(s.done), count(t))
        }
        None => format!("{} jobs done; {ended} (a search: its total is known as the search runs)", count(s.done)),
    }
}

fn print_human(dir: &Path, s: &SweepState) {
    say!("sweep `{}` in {}", s.name, dir.display());
    say!("{}", totals_line(s));
    for sh in &s.shards {
        let of = sh.total.map(|t| format!(" of {}", count(t))).unwrap_or_default();
        let ws: Vec<String> =
            s.writers.iter().filter(|w| w.shard.as_deref() == Some(&sh.shard)).map(writer_words).collect();
        let ws = if ws.is_empty() { "no writer".to_string() } else { ws.join("; ") };
        say!("  shard {}: {}{of} done; {ws}", sh.shard, count(sh.done));
    }
    for w in s.writers.iter().filter(|w| !s.shards.iter().any(|sh| w.shard.as_deref() == Some(&sh.shard))) {
        say!("  writer {}: {}", w.writer, writer_words(w));
    }
    match (s.rate, s.eta_seconds) {
        (Some(r), Some(eta)) => say!("rate: {}; time left: about {}", rate(r), duration(eta)),
        (Some(r), None) => say!("rate: {}", rate(r)),
        (None, _) if s.writers.iter().any(|w| w.state == state::Life::Beating) => {
            say!("rate: not known yet (the writers have not beaten yet)")
        }
        (None, _) => say!("no writer at work"),
    }
    if let Some(ago) = s.last_update_seconds_ago {
        say!("last update: {} ago", duration(ago));
    }
    match s.merged_rows {
        Some(n) => say!("merged: summary.parquet holds {} jobs", count(n)),
        None => say!("not merged yet; when every shard has finished: gaitsweep merge {}", sh_path(dir)),
    }
    if s.skipped_lines > 0 {
        say!(
            "skipped: {} journal lines not complete or failing their check (a writer appending, or torn)",
            count(s.skipped_lines)
        );
    }
    for t in &s.torn_parts {
        say!("torn: {t} (not read; the next run sets it aside and runs its jobs again)");
    }
}

/// `gaitsweep status DIR [--json]`: exit 0 whatever the sweep's state.
pub(super) fn status(dir: &Path, json: bool) -> Result<(), CliError> {
    let s = state::read(dir)?;
    if json {
        let text = serde_json::to_string_pretty(&s).map_err(|e| CliError::failure(e.to_string()))?;
        say!("{text}");
    } else {
        print_human(dir, &s);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_durations_read_as_words() {
        assert_eq!([0, 999, 1000, 23_760, 1_234_567].map(count), ["0", "999", "1,000", "23,760", "1,234,567"]);
        assert_eq!(
            [0.4, 119.0, 150.0, 7300.0, 200_000.0].map(duration),
            ["0 s", "119 s", "2 min", "2 h 1 min", "2 d 7 h"]
        );
        assert_eq!([2.54, 0.5].map(rate), ["2.5 jobs/s", "30.0 jobs/min"]);
    }
}
