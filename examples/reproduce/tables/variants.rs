//! `variants` (reproducing.md): the split-belt signatures and the noise
//! breakdown per learner variant, from `sweeps/variants.toml`'s
//! `report/aggregate.csv` (the means over each cell's replicates).

use super::data::Row;
use super::format::{fixed_signed, table};
use super::{Error, Outputs};

const MOTOR: &str = "noise.motor_unresolved/learner.exploration_std";
const COST: &str = "noise.energy_multiplicative";
/// The internal-model updates, in the order of their codes (0, 1, 2).
const UPDATES: [&str; 3] = ["window", "rls", "nlms"];

/// The variant's update, as a name (the column holds its code or its name).
fn update(r: &Row) -> Result<(usize, String), Error> {
    let text = r.text("learner.model_update")?;
    Ok(match text.parse::<f64>() {
        Ok(code) => (code as usize, UPDATES.get(code as usize).map_or(text.to_string(), |u| u.to_string())),
        Err(_) => (UPDATES.iter().position(|u| *u == text).unwrap_or(UPDATES.len()), text.to_string()),
    })
}

/// The variant's columns: update, horizon, momentum, adaptive rate.
fn variant(r: &Row) -> Result<(usize, i64, i64, bool, String), Error> {
    let (code, name) = update(r)?;
    let k = r.value("learner.gradient_horizon")? as i64;
    let beta = (r.value("learner.momentum")? * 10.0).round() as i64;
    Ok((code, k, beta, r.value("learner.adaptive_rate")? != 0.0, name))
}

/// A mean over a job count, as a count where it is whole ("0", "1.3").
fn count(x: f64) -> String {
    if x.fract() == 0.0 { format!("{x:.0}") } else { format!("{x:.1}") }
}

pub fn make(out: &Outputs) -> Result<String, Error> {
    let agg = out.report("variants", "aggregate")?;
    let mut keys = Vec::new();
    for r in agg.rows() {
        let v = variant(&r)?;
        if !keys.contains(&v) {
            keys.push(v);
        }
    }
    keys.sort();
    let mut rows = Vec::new();
    for (code, k, beta, adaptive, name) in keys {
        let cells: Vec<Row> =
            agg.rows().filter(|r| variant(r).is_ok_and(|v| v == (code, k, beta, adaptive, name.clone()))).collect();
        let find = |motor: f64, cost: f64| -> Result<Row, Error> {
            let mut hit = None;
            for r in &cells {
                if r.number(MOTOR)? == Some(motor) && r.number(COST)? == Some(cost) {
                    hit = Some(*r);
                }
            }
            hit.ok_or_else(|| Error::Rows {
                path: agg.path.clone(),
                what: format!("{MOTOR} = {motor}, {COST} = {cost} in a variant"),
                found: 0,
            })
        };
        let (free, motor8, cost01) = (find(0.0, 1e-4)?, find(8.0, 1e-4)?, find(0.0, 0.1)?);
        let m = |c: &str| free.value(&format!("{c}.mean"));
        let learning = free.value("learning_sla.mean")?;
        let relative = |r: &Row| r.value("learning_sla.mean").map(|l| format!("{:.2}", l / learning));
        rows.push(vec![
            name,
            k.to_string(),
            format!("{:.1}", beta as f64 / 10.0),
            if adaptive { "on" } else { "off" }.to_string(),
            format!("{} → {}", fixed_signed(m("split.sla_early")?, 3), fixed_signed(m("split.sla_late")?, 3)),
            format!("{} → {}", fixed_signed(m("split.sta_early")?, 3), fixed_signed(m("split.sta_late")?, 3)),
            format!(
                "{} / {}",
                fixed_signed(m("washout.sla_aftereffect")?, 3),
                fixed_signed(m("washout.sta_aftereffect")?, 3)
            ),
            fixed_signed(m("split.energy_reduction")?, 4),
            format!("{} / {}", relative(&motor8)?, relative(&cost01)?),
            count(m("fit_failures")?),
            count((m("fell")? * free.value("n_jobs")?).round()),
        ]);
    }
    let header = [
        "update",
        "K",
        "β",
        "adaptive",
        "SLA early → late",
        "STA early → late",
        "after-effects SLA / STA",
        "energy reduction",
        "learning at 8σ motor / 0.1 cost",
        "fit failures",
        "fell",
    ];
    Ok(table(&header, &rows))
}
