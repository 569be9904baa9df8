//! `report.md`: what was found, in words; and the entrainment bands in
//! words for the command line too.

use super::Report;
use super::breakdown::Status;
use super::data::value_text;
use super::entrainment::{BAND_SHARE, Band, Entrainment, ThresholdSource, drift_resolution, locks_when};
use super::format::number;
use super::plots::{MAX_PANELS, short};

/// Thresholds at which `report.md` shows the bands, besides the one used.
pub const SENSITIVITY_THRESHOLDS: [f64; 4] = [0.8, 0.9, 0.95, 0.99];

/// What "locked" means in this report, in one sentence.
pub fn lock_definition(e: &Entrainment) -> String {
    let first = &e.bands[0];
    let one = e.bands.iter().all(|b| b.threshold == first.threshold && b.window == first.window);
    let what = if one {
        locks_when(&e.phase, &number(first.threshold), &number(first.window))
    } else {
        locks_when(&e.phase, "each row's lock_threshold", "lock_window")
    };
    let time = match e.source {
        ThresholdSource::Option => "; time locked is the summary's pulse_locked_fraction, at the sweep's own threshold",
        _ => "",
    };
    format!(
        "{what}; the threshold from {}; the band holds the tested periods where at least {} % of the replicates lock{time}",
        e.source.describe(),
        number(100.0 * BAND_SHARE)
    )
}

/// The band's periods in words: `3.71 – 3.735` (one period: `3.72`), or `none`.
fn edges(b: &Band) -> String {
    match (b.low(), b.high()) {
        (Some(l), Some(h)) if l == h => number(l),
        (Some(l), Some(h)) => format!("{} – {}", number(l), number(h)),
        _ => "none".into(),
    }
}

/// One row of the entrainment table in words.
pub fn band_words(e: &Entrainment, b: &Band) -> String {
    let mode = e.mode_label(b, false);
    let label = if mode.is_empty() {
        format!("magnitude {}", number(b.magnitude))
    } else {
        format!("magnitude {}, {mode}", number(b.magnitude))
    };
    let (share, at) = b.max_share();
    let time = |inside: bool| {
        let t = b.time_locked(inside);
        if t.is_finite() { number(t) } else { "-".into() }
    };
    let Some(width) = b.width() else {
        return format!(
            "{label}: no band: no period where at least {} % of the replicates lock (at most {} % at {}); \
             time locked {} outside",
            number(100.0 * BAND_SHARE),
            number((100.0 * share).round()),
            number(at),
            time(false),
        );
    };
    let n = b.periods.len();
    let gaps = if b.contiguous() == Some(true) { "contiguous" } else { "with gaps" };
    let lower = b.unlocked_below().map_or("at or below the lowest tested period".to_string(), |p| {
        format!("between {} and {}", number(p), number(b.low().unwrap_or(f64::NAN)))
    });
    let upper = b.unlocked_above().map_or("at or above the highest tested period".to_string(), |p| {
        format!("between {} and {}", number(b.high().unwrap_or(f64::NAN)), number(p))
    });
    format!(
        "{label}: band {} (width {}; {} of {n} tested periods, {gaps}; lower edge {lower}, upper edge {upper}); \
         up to {} % of the replicates lock; time locked {} in the band, {} outside",
        edges(b),
        number(width),
        b.count(),
        number((100.0 * share).round()),
        time(true),
        time(false),
    )
}

/// The entrainment section of `report.md`.
fn entrainment_section(e: &Entrainment) -> String {
    let mut s = format!("## Entrainment to the periodic pulse\n\nLocked: {}.\n\n", lock_definition(e));
    for b in &e.bands {
        s += &format!("- {}\n", band_words(e, b));
    }
    let b0 = &e.bands[0];
    let d = drift_resolution(b0.threshold, b0.window);
    s += &format!(
        "\nA phase drifting by less than {} pulse cycles per stride (a pulse period within {:.2} % of the stride's) \
         still reads as locked at this threshold and window, so a band that narrow around the gait's own period \
         cannot be told from a slow drift.\n",
        number(d),
        100.0 * d
    );
    let mut thresholds: Vec<f64> = SENSITIVITY_THRESHOLDS.to_vec();
    thresholds.extend(e.bands.iter().map(|b| b.threshold));
    thresholds.sort_by(f64::total_cmp);
    thresholds.dedup();
    s += "\nThe band at other thresholds (same jobs, same window):\n\n| magnitude | mode |";
    s += &thresholds.iter().map(|t| format!(" > {} |", number(*t))).collect::<String>();
    s += &format!("\n| --- | --- |{}\n", " --- |".repeat(thresholds.len()));
    for b in &e.bands {
        let cells: String = thresholds.iter().map(|&t| format!(" {} |", edges(&b.at_threshold(t)))).collect();
        s += &format!("| {} | {} |{cells}\n", number(b.magnitude), e.mode_label(b, false));
    }
    s + "\nFigure: `figures/entrainment_tongue.svg` (the share of replicates locked over period and magnitude, one panel per mode).\n"
}

/// `report.md` of a design's sensitivity report: the design, the measures,
/// and per measure (and grid cell) its indices with their 95 % ranges.
pub fn sensitivity_markdown(
    design: &str,
    measures: &[super::sensitivity::Measure],
    results: &[super::sensitivity::ResultWords],
    rep: &Report,
) -> String {
    let notes = &rep.notes;
    let mut s = String::from("# gaitsweep report: sensitivity indices\n\n");
    s += &format!(
        "Design: {design}. Indices by SALib 1.6's estimators (`sensitivity.parquet` / `.csv`); ranges are 95 % \
         bootstrap half-widths (100 resamples, seeded from the sweep's seed). A design row's output is the mean of \
         its replicates, those that fell or failed left out.\n\nMeasures:\n\n"
    );
    for m in measures {
        s += &format!("- `{}`: {}\n", m.name(), m.definition());
    }
    for r in results {
        s += &format!("\n## {}{}\n\n", r.measure, r.cell);
        match &r.none {
            Some(why) => s += &format!("No indices: {why}.\n"),
            None => {
                s += r.header;
                s += "\n";
                for line in &r.indices {
                    s += line;
                    s += "\n";
                }
            }
        }
        s += &format!("\n{}.\n", r.counts);
    }
    s += &figure_index(rep);
    if !notes.is_empty() {
        s += "\n## Notes\n\n";
        for n in notes {
            s += &format!("- {n}\n");
        }
    }
    s
}

/// The `## Figures` section: each figure drawn, in order (its files, what it
/// shows, how many jobs stand behind it), then the panels not drawn.
pub fn figure_index(rep: &Report) -> String {
    if rep.figures.is_empty() && rep.left_out.is_empty() {
        return String::new();
    }
    let mut s = String::from("\n## Figures\n\n");
    let mut group = "";
    for f in &rep.figures {
        if f.group != group {
            if !group.is_empty() {
                s += "\n";
            }
            group = f.group;
            s += &format!("{group}:\n\n");
        }
        s += &format!("- `figures/{0}.svg` (`.png`): {1}; {2}\n", f.stem, f.caption, f.counts);
    }
    if !rep.figures.is_empty() {
        s += "\n";
    }
    if !rep.left_out.is_empty() {
        s += &format!("Not drawn ({} panels beyond {} per measure and kind):\n\n", rep.left_out.len(), MAX_PANELS);
        for l in &rep.left_out {
            s += &format!("- {l}\n");
        }
        s += "\n";
    }
    s
}

/// The text of `report.md` for `rep`.
pub fn markdown(rep: &Report) -> String {
    let mut s = String::from("# gaitsweep report\n\n");
    if let Some(n) = &rep.noise_axis {
        s += &format!(
            "Unresolved noise axis: `{n}`. Learning is relative to the noise-free cell of the same group and replicate.\n\n"
        );
        s += "| measure | group | noise-free learning | half-learning noise level (95 % range) |\n| --- | --- | --- | --- |\n";
        for b in &rep.breakdown {
            let group: Vec<String> =
                b.group.iter().map(|(k, v)| format!("{} = {}", short(k), value_text(&rep.labels, k, *v))).collect();
            let f = |x: Option<f64>| x.map_or("beyond".to_string(), number);
            let half = match b.status {
                Status::NothingToMeasure(why) => format!("nothing to measure: {why}"),
                _ => format!("{} ({} – {})", f(b.half), f(b.half_low), f(b.half_high)),
            };
            s += &format!(
                "| {} | {} | {} ± {} | {half} |\n",
                b.measure,
                group.join(", "),
                number(b.noise_free.mean),
                number(b.noise_free.half_width),
            );
        }
    }
    if let Some(e) = &rep.entrainment {
        s += &entrainment_section(e);
    }
    s += &figure_index(rep);
    for n in &rep.notes {
        s += &format!("\nNote: {n}\n");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::breakdown::{Breakdown, Unmeasurable};
    use crate::report::stats::MeanCi;

    #[test]
    fn the_table_says_where_there_is_nothing_to_measure() {
        let row = |status, half| Breakdown {
            measure: "sla".into(),
            group: vec![("learner.learning_rate".into(), 1e-4)],
            noise_free: MeanCi { n: 3, mean: 0.0351, half_width: 0.0042 },
            half,
            half_low: half,
            half_high: None,
            status,
        };
        let rep = Report {
            noise_axis: Some("noise.energy_additive".into()),
            breakdown: vec![
                row(Status::Halves, Some(0.0026)),
                row(Status::NothingToMeasure(Unmeasurable::OnlyNoiseFree), None),
            ],
            notes: vec!["a note".into()],
            files: Vec::new(),
            entrainment: None,
            labels: Default::default(),
            sensitivity: None,
            ..Default::default()
        };
        let text = markdown(&rep);
        assert!(
            text.contains("| sla | learning_rate = 1e-4 | 0.0351 ± 0.0042 | 0.0026 (0.0026 – beyond) |\n"),
            "{text}"
        );
        assert!(
            text.contains("| 0.0351 ± 0.0042 | nothing to measure: only the noise-free level was tested |\n"),
            "{text}"
        );
        assert!(text.ends_with("\nNote: a note\n"));
    }

    #[test]
    fn the_index_lists_every_figure_by_group_then_what_was_not_drawn() {
        let entry = |stem: &str, group| crate::report::FigureEntry {
            stem: stem.into(),
            group,
            caption: format!("{stem} shown"),
            counts: "3 replicates per point".into(),
        };
        let rep = Report {
            figures: vec![
                entry("breakdown_sla_x=1", "Breakdown"),
                entry("heatmap_sla_x=1", "Breakdown"),
                entry("convergence", "Convergence"),
            ],
            left_out: vec!["breakdown_sla_x=2, heatmap_sla_x=2 (x = 2)".into()],
            ..Default::default()
        };
        assert_eq!(
            markdown(&rep),
            "# gaitsweep report\n\n\n## Figures\n\nBreakdown:\n\n\
             - `figures/breakdown_sla_x=1.svg` (`.png`): breakdown_sla_x=1 shown; 3 replicates per point\n\
             - `figures/heatmap_sla_x=1.svg` (`.png`): heatmap_sla_x=1 shown; 3 replicates per point\n\n\
             Convergence:\n\n\
             - `figures/convergence.svg` (`.png`): convergence shown; 3 replicates per point\n\n\
             Not drawn (1 panels beyond 100 per measure and kind):\n\n\
             - breakdown_sla_x=2, heatmap_sla_x=2 (x = 2)\n\n"
        );
        assert_eq!(figure_index(&Report::default()), "");
    }
}
