//! `report.md`: what was found, in words.

use super::Report;
use super::breakdown::Status;
use super::format::number;
use super::plots::short;

/// The text of `report.md` for `rep`.
pub fn markdown(rep: &Report) -> String {
    let mut s = String::from("# gaitsweep report\n\n");
    if let Some(n) = &rep.noise_axis {
        s += &format!(
            "Unresolved noise axis: `{n}`. Learning is relative to the noise-free cell of the same group and replicate.\n\n"
        );
        s += "| measure | group | noise-free learning | half-learning noise level (95 % range) |\n| --- | --- | --- | --- |\n";
        for b in &rep.breakdown {
            let group: Vec<String> = b.group.iter().map(|(k, v)| format!("{} = {}", short(k), number(*v))).collect();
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
}
