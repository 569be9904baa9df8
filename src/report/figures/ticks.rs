//! Candidate tick sets of an axis, densest first; [`Scale::choose_ticks`]
//! takes the first whose labels do not overlap.

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;

use super::scale::Scale;
use crate::report::format;

/// A tick set to try: ticks (position, label), minor grid, the fewest ticks it must keep.
pub type Candidate = (Vec<(f64, String)>, Vec<f64>, usize);

/// Tick sets of the log axis `s`, densest first: the data's own values
/// (3 to 12 of them), linear ticks on a narrow range, 1-2-5 per decade,
/// decades, every n-th decade.
pub fn log(s: &Scale, data: &[f64]) -> Vec<Candidate> {
    let lo_pos = s.break_u.unwrap_or(s.u0);
    let (lo, hi) = (s.u0, s.u1);
    let in_range = |u: f64| u > lo_pos + 1e-9 && u >= lo - 1e-9 && u <= hi + 1e-9;
    let mk = |vals: Vec<f64>| -> Vec<(f64, String)> {
        let labels = format::tick_labels(&vals, None);
        vals.iter().map(|v| v.log10()).zip(labels).collect()
    };
    let mut out: Vec<Candidate> = Vec::new();
    // (a) the data's own values
    let mut dv: Vec<f64> = data.iter().copied().filter(|&v| v.is_finite() && v > 0.0 && in_range(v.log10())).collect();
    dv.sort_by(f64::total_cmp);
    dv.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(b.abs()));
    if (3..=12).contains(&dv.len()) {
        out.push((mk(dv), Vec::new(), 3));
    }
    let (k0, k1) = (lo_pos.floor() as i64 - 1, hi.ceil() as i64 + 1);
    let span = hi - lo_pos;
    // (b) narrow ranges: linear ticks in value space
    if span < 1.0 {
        for (vals, _) in linear_values(10f64.powf(lo_pos), 10f64.powf(hi), 11) {
            let vals: Vec<f64> = vals.into_iter().filter(|&v| v > 0.0 && in_range(v.log10())).collect();
            out.push((mk(vals), Vec::new(), 2));
        }
    }
    let decades = |mult: &[f64], every: i64| -> Vec<f64> {
        (k0..=k1)
            .filter(|k| k.rem_euclid(every) == 0)
            .flat_map(|k| mult.iter().map(move |m| m * 10f64.powi(k as i32)))
            .filter(|v| in_range(v.log10()))
            .collect()
    };
    let minor_of = |every: i64| -> Vec<f64> {
        let per_decade = |k: i64| -> Vec<f64> {
            if every == 1 {
                (2..=9).map(|m| (f64::from(m) * 10f64.powi(k as i32)).log10()).collect()
            } else if k.rem_euclid(every) != 0 {
                vec![k as f64]
            } else {
                Vec::new()
            }
        };
        (k0..=k1).flat_map(per_decade).filter(|u| in_range(*u)).collect()
    };
    // (c) 1-2-5 per decade, (d) decades, (e) every n-th decade
    if span <= 4.0 {
        out.push((mk(decades(&[1.0, 2.0, 5.0], 1)), Vec::new(), 2));
    }
    out.push((mk(decades(&[1.0], 1)), if span <= 8.0 { minor_of(1) } else { Vec::new() }, 2));
    for every in [2, 3, 5, 10, 20, 50, 100] {
        out.push((mk(decades(&[1.0], every)), minor_of(every), 2));
    }
    out
}

/// plotters' key points of `[lo, hi]` for at most `max_n` … 2 points, densest
/// first, each with the decimals its step needs.
fn linear_values(lo: f64, hi: f64, max_n: usize) -> Vec<(Vec<f64>, usize)> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Vec::new();
    }
    let coord = RangedCoordf64::from(lo..hi);
    let mut out: Vec<(Vec<f64>, usize)> = Vec::new();
    for n in (2..=max_n.max(2)).rev() {
        let vals: Vec<f64> =
            coord.key_points(n).into_iter().map(|v| if v.abs() < 1e-12 * (hi - lo) { 0.0 } else { v }).collect();
        if vals.len() >= 2 && out.last().is_none_or(|(v, _)| *v != vals) {
            let decimals = format::decimals_for(vals[1] - vals[0]);
            out.push((vals, decimals));
        }
    }
    out
}

/// Linear tick sets of `[lo, hi]`, densest first.
pub fn linear(lo: f64, hi: f64, max_n: usize) -> Vec<Candidate> {
    linear_values(lo, hi, max_n)
        .into_iter()
        .map(|(vals, d)| {
            let labels = format::tick_labels(&vals, Some(d));
            (vals.into_iter().zip(labels).collect(), Vec::new(), 2)
        })
        .collect()
}
