//! `convergence` (reproducing.md): how fast step length and step time
//! asymmetry approach their steady-state optimum in the split, per cell of
//! `sweeps/convergence.toml`, from its `report/convergence.csv`.

use super::data::Row;
use super::format::{fixed_signed, table, value};
use super::{Error, Outputs};

const LAMBDA: &str = "objective.energy_weight";
const TRUST: &str = "learner.trust_region";
const RATE: &str = "learner.learning_rate";
const MEMORY: &str = "learner.toward_memory_rate";

/// A stride count, or "—" where the course never gets there.
fn strides(r: &Row, column: &str) -> Result<String, Error> {
    Ok(r.number(column)?.map_or("—".to_string(), |n| format!("{n:.0}")))
}

/// `t [low, high]`.
fn ranged(r: &Row, column: &str) -> Result<String, Error> {
    Ok(format!(
        "{} [{}, {}]",
        strides(r, column)?,
        strides(r, &format!("{column}_low"))?,
        strides(r, &format!("{column}_high"))?
    ))
}

pub fn make(out: &Outputs) -> Result<String, Error> {
    let t = out.report("convergence", "convergence")?;
    let mut keyed = Vec::new();
    for r in t.rows() {
        // λ descending (the seed's 1 first), then trust region, rate, memory, asymmetry.
        let key =
            (-r.value(LAMBDA)?, -r.value(TRUST)?, r.value(RATE)?, -r.value(MEMORY)?, r.text("asymmetry")?.to_string());
        keyed.push((key, r));
    }
    keyed.sort_by(|a, b| {
        let (x, y) = (&a.0, &b.0);
        (x.0.total_cmp(&y.0))
            .then(x.1.total_cmp(&y.1))
            .then(x.2.total_cmp(&y.2))
            .then(x.3.total_cmp(&y.3))
            .then(x.4.cmp(&y.4))
    });
    let mut rows = Vec::new();
    for (_, r) in keyed {
        let total = r.value("replicates")? + r.value("left_out")?;
        rows.push(vec![
            value(r.value(LAMBDA)?),
            if r.value(TRUST)? == 0.0 { "off".to_string() } else { value(r.value(TRUST)?) },
            value(r.value(RATE)?),
            if r.value(MEMORY)? == 0.0 { "none" } else { "reference" }.to_string(),
            r.text("asymmetry")?.replace("step_", ""),
            format!("{:.0}/{total:.0}", r.value("replicates")?),
            fixed_signed(r.value("optimum")?, 3),
            fixed_signed(r.value("start")?, 3),
            format!(
                "{} [{}, {}]",
                fixed_signed(r.value("end")?, 3),
                fixed_signed(r.number("end_low")?.unwrap_or(f64::NAN), 3),
                fixed_signed(r.number("end_high")?.unwrap_or(f64::NAN), 3)
            ),
            format!("{:.2}", r.value("closed_at_end")?),
            format!("{:.3}", r.value("distance_end")?),
            ranged(&r, "t50")?,
            ranged(&r, "t90")?,
        ]);
    }
    let header = [
        "λ",
        "trust region",
        "α",
        "memory",
        "asym.",
        "reps",
        "optimum",
        "start",
        "end [95 %]",
        "closed at end",
        "distance at end",
        "t50 [range]",
        "t90 [range]",
    ];
    Ok(table(&header, &rows))
}
