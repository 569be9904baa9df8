//! `entrainment_bands` and `entrainment_modes` (reproducing.md): the
//! entrainment band of the gait with learning off per pulse magnitude, and
//! the share of replicates locked inside and outside that band per learner
//! mode, from `sweeps/entrainment.toml`'s `report/entrainment.csv` and
//! `report/entrainment_periods.csv`.

use std::collections::BTreeSet;

use statrs::distribution::{ContinuousCDF, Normal};

use super::data::Row;
use super::format::{share, table, value};
use super::{Error, Outputs};

const SWEEP: &str = "entrainment";
const MAGNITUDE: &str = "periodic_exo.magnitude";
const PERIOD: &str = "periodic_exo.period";

/// A period or width as the grid writes it (3.735, 0.025), without the
/// rounding error of a difference.
fn grid_value(x: f64) -> String {
    value((x * 1e6).round() / 1e6)
}

/// Whether a row is of the learner switched off.
fn off(r: &Row) -> Result<bool, Error> {
    Ok(r.value("learner.enabled")? == 0.0)
}

pub fn bands(out: &Outputs) -> Result<String, Error> {
    let e = out.report(SWEEP, "entrainment")?;
    let mut rows = Vec::new();
    for r in e.rows() {
        if !off(&r)? {
            continue;
        }
        let band = match (r.number("band_low")?, r.number("band_high")?) {
            (Some(lo), Some(hi)) => (format!("{} – {}", grid_value(lo), grid_value(hi)), grid_value(hi - lo)),
            _ => ("none".to_string(), "–".to_string()),
        };
        rows.push((r.value(MAGNITUDE)?, vec![grid_value(r.value(MAGNITUDE)?), band.0, band.1]));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let rows: Vec<Vec<String>> = rows.into_iter().map(|(_, r)| r).collect();
    Ok(table(&["magnitude", "band (learning off)", "width"], &rows))
}

/// A learner mode: its label and where it sorts (off, the blind rates from
/// the fastest, the adaptive rate, the phase input).
fn mode(r: &Row) -> Result<((u8, i64), String), Error> {
    let rate = r.value("learner.learning_rate")?;
    let rank = -(rate * 1e9).round() as i64;
    Ok(if off(r)? {
        ((0, 0), "off".to_string())
    } else if r.value("learner.phase_input")? != 0.0 {
        ((3, rank), format!("phase input, α = {}", value(rate)))
    } else if r.value("learner.adaptive_rate")? != 0.0 {
        ((2, rank), format!("blind, adaptive rate from α = {}", value(rate)))
    } else {
        ((1, rank), format!("blind, α = {}", value(rate)))
    })
}

/// Wilson's 95 % range of `k` successes in `n` trials.
pub fn wilson(k: f64, n: f64) -> (f64, f64) {
    let z = Normal::standard().inverse_cdf(0.975);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / d;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    (centre - half, centre + half)
}

pub fn modes(out: &Outputs) -> Result<String, Error> {
    let periods = out.report(SWEEP, "entrainment_periods")?;
    let key =
        |r: &Row| -> Result<(u64, u64), Error> { Ok((r.value(MAGNITUDE)?.to_bits(), r.value(PERIOD)?.to_bits())) };
    let mut band = BTreeSet::new();
    for r in periods.rows() {
        if off(&r)? && r.value("in_band")? != 0.0 {
            band.insert(key(&r)?);
        }
    }
    // Per mode: locked and jobs, inside and outside the learning-off band.
    let mut modes: Vec<((u8, i64), String, [f64; 4])> = Vec::new();
    for r in periods.rows() {
        let (rank, label) = mode(&r)?;
        let at = match modes.iter().position(|m| m.0 == rank) {
            Some(i) => i,
            None => {
                modes.push((rank, label, [0.0; 4]));
                modes.len() - 1
            }
        };
        let inside = if band.contains(&key(&r)?) { 0 } else { 2 };
        modes[at].2[inside] += r.value("n_locked")?;
        modes[at].2[inside + 1] += r.value("n_jobs")?;
    }
    modes.sort_by_key(|m| m.0);
    let rows: Vec<Vec<String>> = modes
        .into_iter()
        .map(|(_, label, [k_in, n_in, k_out, n_out])| {
            let (lo, hi) = wilson(k_in, n_in);
            vec![
                label,
                format!("{} ({} – {}), {} of {}", share(k_in / n_in), share(lo), share(hi), k_in, n_in),
                format!("{:.3}, {} of {}", k_out / n_out, k_out, n_out),
            ]
        })
        .collect();
    Ok(table(&["learner mode", "locked inside the band", "locked outside it"], &rows))
}
