//! `nlms_preconditioner` (reproducing.md): NLMS's split-belt learning per
//! preconditioner and gradient horizon, from
//! `sweeps/nlms_preconditioner.toml`'s `report/aggregate.csv` (the means
//! over each cell's 8 replicates, and their 95 % intervals).

use super::format::{fixed_signed, table};
use super::{Error, Outputs};

/// The preconditioners, in the order of their codes (0, 1).
const PRECONDITIONERS: [&str; 2] = ["diagonal", "covariance"];

pub fn make(out: &Outputs) -> Result<String, Error> {
    let agg = out.report("nlms_preconditioner", "aggregate")?;
    let mut rows = Vec::new();
    let mut keyed = Vec::new();
    for r in agg.rows() {
        let name = r.text("learner.nlms_preconditioner")?.to_string();
        let order = PRECONDITIONERS.iter().position(|p| *p == name).unwrap_or(PRECONDITIONERS.len());
        keyed.push(((order, r.value("learner.gradient_horizon")? as i64), name, r));
    }
    keyed.sort_by_key(|(key, ..)| *key);
    for ((_, k), name, r) in keyed {
        let m = |c: &str| r.value(&format!("{c}.mean"));
        let ci = |c: &str| r.value(&format!("{c}.ci95"));
        let late = m("split.sla_late")?;
        let half = ci("split.sla_late")?;
        rows.push(vec![
            name,
            k.to_string(),
            format!(
                "{} → {} [{}, {}]",
                fixed_signed(m("split.sla_early")?, 3),
                fixed_signed(late, 3),
                fixed_signed(late - half, 3),
                fixed_signed(late + half, 3)
            ),
            format!("{} → {}", fixed_signed(m("split.sta_early")?, 3), fixed_signed(m("split.sta_late")?, 3)),
            format!(
                "{} / {}",
                fixed_signed(m("washout.sla_aftereffect")?, 3),
                fixed_signed(m("washout.sta_aftereffect")?, 3)
            ),
            fixed_signed(m("split.energy_reduction")?, 4),
            format!("{:.0}", (m("fell")? * r.value("n_jobs")?).round()),
        ]);
    }
    let header = [
        "preconditioner",
        "K",
        "SLA early → late [95 %]",
        "STA early → late",
        "after-effects SLA / STA",
        "energy reduction",
        "fell",
    ];
    Ok(table(&header, &rows))
}
