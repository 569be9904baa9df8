//! `half_levels` (reproducing.md): where unresolved noise halves learning,
//! per noise channel and learning rate, from the `breakdown.csv` of the
//! three 3-replicate grids (measure `sla`, trust region on).

use super::data::{Csv, Row};
use super::format::{sig, table, value};
use super::{Error, Outputs};

/// The learning rates of the columns.
const RATES: [f64; 4] = [1e-5, 3e-5, 1e-4, 5e-4];
/// The trust region of every row (the reference's).
const TRUST_REGION: f64 = 0.25;

/// A row: its label, the sweep, its noise column (the report's noise
/// axis) and the exploration noise of its cells.
const ROWS: [(&str, &str, &str, f64); 4] = [
    ("cost, multiplicative (fraction of J), exploration 2e-4", "breakdown_energy", "noise.energy_multiplicative", 2e-4),
    (
        "cost, additive (cost units; J is 0.10 – 0.19 in the split), exploration 2e-4",
        "breakdown_energy_additive",
        "noise.energy_additive",
        2e-4,
    ),
    (
        "motor, in units of the exploration σ, σ = 1e-4",
        "breakdown_motor",
        "noise.motor_unresolved/learner.exploration_std",
        1e-4,
    ),
    ("motor, σ = 2e-4", "breakdown_motor", "noise.motor_unresolved/learner.exploration_std", 2e-4),
];

/// A half level as the tables write it: `level (low – high)`, a side that
/// never crosses one half as beyond the tested levels (`>0.2`, `<1e-4`).
pub fn half_level(r: &Row, levels: &[f64], digits: usize) -> Result<String, Error> {
    let tested: Vec<f64> = levels.iter().copied().filter(|l| *l > 0.0).collect();
    let (lowest, highest) = (tested.first().copied().unwrap_or(0.0), tested.last().copied().unwrap_or(0.0));
    let bound = |x: Option<f64>, open: String| x.map_or(open, |x| sig(x, digits));
    Ok(match r.text("status")? {
        "halves" => format!(
            "{} ({} – {})",
            sig(r.value("half_level")?, digits),
            bound(r.number("half_level_low")?, format!("<{}", value(lowest))),
            bound(r.number("half_level_high")?, format!(">{}", value(highest)))
        ),
        "beyond_tested_levels" => format!(">{}", value(highest)),
        _ => "not measurable".to_string(),
    })
}

/// The tested noise levels of a sweep (its aggregate's noise column).
pub fn levels(out: &Outputs, sweep: &str, noise: &str) -> Result<Vec<f64>, Error> {
    out.report(sweep, "aggregate")?.levels(noise)
}

/// The README's headline: where unresolved motor noise halves learning,
/// per exploration and learning rate (`sweeps/breakdown_motor.toml`).
pub fn headline(out: &Outputs) -> Result<String, Error> {
    let (_, sweep, noise, _) = ROWS[2];
    let breakdown = out.report(sweep, "breakdown")?;
    let levels = levels(out, sweep, noise)?;
    let highest = levels.last().copied().unwrap_or(0.0);
    let mut rows = Vec::new();
    for exploration in [1e-4, 2e-4] {
        let mut cells = vec![format!("σ = {}", value(exploration))];
        for rate in RATES {
            let cell = [
                ("learner.learning_rate", rate),
                ("learner.exploration_std", exploration),
                ("learner.trust_region", TRUST_REGION),
            ];
            let r = breakdown.one(&cell, &[("measure", "sla")])?;
            cells.push(match r.number("half_level")? {
                Some(h) if r.text("status")? == "halves" => sig(h, 2),
                _ => format!(">{}", value(highest)),
            });
        }
        rows.push(cells);
    }
    let mut header = vec!["motor noise, in units of the exploration σ".to_string(), format!("α = {}", value(RATES[0]))];
    header.extend(RATES[1..].iter().map(|r| value(*r)));
    Ok(table(&header.iter().map(String::as_str).collect::<Vec<_>>(), &rows))
}

pub fn make(out: &Outputs) -> Result<String, Error> {
    let mut rows = Vec::new();
    for (label, sweep, noise, exploration) in ROWS {
        let breakdown: Csv = out.report(sweep, "breakdown")?;
        let levels = levels(out, sweep, noise)?;
        let mut cells = vec![label.to_string()];
        for rate in RATES {
            let r = breakdown.one(
                &[
                    ("learner.learning_rate", rate),
                    ("learner.exploration_std", exploration),
                    ("learner.trust_region", TRUST_REGION),
                ],
                &[("measure", "sla")],
            )?;
            cells.push(half_level(&r, &levels, 2)?);
        }
        rows.push(cells);
    }
    let header: Vec<String> = std::iter::once("unresolved noise".to_string())
        .chain(RATES.iter().enumerate().map(|(i, r)| if i == 0 { format!("α = {}", value(*r)) } else { value(*r) }))
        .collect();
    Ok(table(&header.iter().map(String::as_str).collect::<Vec<_>>(), &rows))
}
