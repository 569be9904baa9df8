//! An axis in scale units, and its ticks.
//!
//! A chart's coordinates are *scale units* `u`: the value itself on a linear
//! axis, `log10` of it on a log axis. plotters draws in those units (a plain
//! `f64` range with our ticks bound as its key points, see [`Scale::coord`]),
//! and the mesh labels each tick with the text chosen here.
//!
//! Written by hand, because plotters cannot do it:
//! * **Zero on a log axis.** The noise-free level (0) has no place on a log
//!   scale. Values ≤ 0 on a log axis get a slot left of (below) the decades,
//!   labelled `0` (or `≤0`), with an axis break between the two.
//! * **Ticks that do not overlap.** plotters' key points are a count, blind to
//!   label widths. Tick sets are tried densest first until their labels do not
//!   overlap at the axis' length; on log axes the data's own values (e.g. the
//!   noise levels 0.125 … 8) are preferred, then 1-2-5 per decade, decades,
//!   every n-th decade. Linear tick sets are plotters' own key points.

use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;

use super::ticks;

/// The coordinate a chart is built on: linear in scale units, with a
/// [`Scale`]'s ticks as its key points (major grid and labels) and its minor
/// grid as light points.
#[derive(Clone)]
pub struct Coord {
    range: RangedCoordf64,
    ticks: Vec<f64>,
    minor: Vec<f64>,
}

impl Ranged for Coord {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.range.map(value, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() { self.minor.clone() } else { self.ticks.clone() }
    }

    fn range(&self) -> Range<f64> {
        self.range.range()
    }
}

/// One axis: its range in scale units, its zero slot, its ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    pub log: bool,
    pub u0: f64,
    pub u1: f64,
    /// Log axes with values ≤ 0: where those are drawn.
    pub zero_u: Option<f64>,
    /// Log axes with values ≤ 0: where the axis breaks.
    pub break_u: Option<f64>,
    zero_label: String,
    /// Major ticks: position and label.
    pub ticks: Vec<(f64, String)>,
    /// Minor grid lines.
    pub minor: Vec<f64>,
}

impl Scale {
    /// The range of an axis. `main`: data coordinates (on a log axis, values
    /// ≤ 0 among them make the zero slot); `extra`: values that only widen the
    /// range (CI bounds, reference lines; ignored on a log axis when ≤ 0);
    /// `pad`: fraction of the span added on each side. No ticks yet.
    pub fn from_values(main: &[f64], extra: &[f64], log: bool, pad: f64) -> Scale {
        let finite: Vec<f64> = main.iter().chain(extra).copied().filter(|v| v.is_finite()).collect();
        let mut s = Scale {
            log,
            u0: 0.0,
            u1: 1.0,
            zero_u: None,
            break_u: None,
            zero_label: "0".into(),
            ticks: Vec::new(),
            minor: Vec::new(),
        };
        if !log {
            let (mut lo, mut hi) = min_max(&finite).unwrap_or((0.0, 1.0));
            if hi - lo <= 1e-12 * lo.abs().max(hi.abs()) {
                let d = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
                (lo, hi) = (lo - d, hi + d);
            }
            let span = hi - lo;
            (s.u0, s.u1) = (lo - pad * span, hi + pad * span);
            return s;
        }
        let mut logs: Vec<f64> = finite.iter().filter(|&&v| v > 0.0).map(|v| v.log10()).collect();
        logs.sort_by(f64::total_cmp);
        logs.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let (mut lo, mut hi) = match (logs.first(), logs.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (0.0, 1.0),
        };
        if hi - lo < 1e-9 {
            (lo, hi) = (lo - 0.5, hi + 0.5);
        }
        let span = hi - lo;
        (s.u0, s.u1) = (lo - pad * span, hi + pad * span);
        let nonpos: Vec<f64> = main.iter().copied().filter(|&v| v.is_finite() && v <= 0.0).collect();
        if !nonpos.is_empty() {
            let min_gap = logs.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
            let gap = if min_gap.is_finite() { min_gap.clamp(0.10 * span, 0.20 * span) } else { 0.15 * span };
            let zero_u = s.u0 - gap;
            s.zero_u = Some(zero_u);
            s.break_u = Some((zero_u + lo) / 2.0);
            if nonpos.iter().any(|&v| v < 0.0) {
                s.zero_label = "\u{2264}0".into();
            }
            s.u0 = zero_u - pad.max(0.03) * span;
        }
        s
    }

    /// A categorical axis: `labels[i]` at the middle of `[i, i + 1]`, every
    /// `every`-th labelled (the others keep their tick mark).
    pub fn categories(labels: &[String], every: usize) -> Scale {
        let ticks = labels
            .iter()
            .enumerate()
            .map(|(i, l)| (i as f64 + 0.5, if i % every.max(1) == 0 { l.clone() } else { String::new() }))
            .collect();
        let u1 = labels.len().max(1) as f64;
        Scale { log: false, u0: 0.0, u1, zero_u: None, break_u: None, zero_label: "0".into(), ticks, minor: Vec::new() }
    }

    /// Data value → scale unit; `None` if it cannot be drawn.
    pub fn u(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            None
        } else if !self.log {
            Some(v)
        } else if v > 0.0 {
            Some(v.log10())
        } else {
            self.zero_u
        }
    }

    /// Like [`Scale::u`], but a CI bound ≤ 0 on a log axis is clamped to the axis start.
    pub fn u_bound(&self, v: f64) -> Option<f64> {
        if self.log && v.is_finite() && v <= 0.0 { Some(self.u0) } else { self.u(v) }
    }

    /// Whether `v` is drawn in the zero slot of a log axis.
    pub fn in_slot(&self, v: f64) -> bool {
        self.log && self.zero_u.is_some() && v.is_finite() && v <= 0.0
    }

    /// Scale units per pixel on an axis `len` px long.
    pub fn per_px(&self, len: f64) -> f64 {
        if len > 0.0 { (self.u1 - self.u0) / len } else { 0.0 }
    }

    /// plotters' coordinate for this axis.
    pub fn coord(&self) -> Coord {
        let ticks = self.ticks.iter().map(|t| t.0).collect();
        Coord { range: (self.u0..self.u1).into(), ticks, minor: self.minor.clone() }
    }

    /// The label of the tick at `u` (the mesh asks by position).
    pub fn label(&self, u: f64) -> String {
        let tol = 1e-9 * (self.u1 - self.u0).abs().max(1e-300);
        self.ticks.iter().find(|(t, _)| (t - u).abs() <= tol).map_or_else(String::new, |(_, l)| l.clone())
    }

    /// Widest tick label, px, by `width(label)`.
    pub fn max_label_width(&self, width: &dyn Fn(&str) -> f64) -> f64 {
        self.ticks.iter().map(|(_, l)| width(l)).fold(0.0, f64::max)
    }

    /// Chooses ticks whose labels do not overlap on an axis `len` px long.
    /// `extent(label)`: the label's size along the axis, px; `gap`: free space
    /// between labels; `max_n`: most ticks; `data`: values preferred as ticks
    /// on a log axis.
    pub fn choose_ticks(&mut self, len: f64, extent: &dyn Fn(&str) -> f64, gap: f64, max_n: usize, data: &[f64]) {
        let px = |u: f64| (u - self.u0) / (self.u1 - self.u0) * len;
        let fits = |ticks: &[(f64, String)]| {
            let mut v: Vec<(f64, f64)> = ticks.iter().map(|(u, l)| (px(*u), extent(l))).collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v.windows(2).all(|w| (w[1].0 - w[0].0).abs() >= (w[0].1 + w[1].1) / 2.0 + gap)
        };
        let candidates = if self.log { ticks::log(self, data) } else { ticks::linear(self.u0, self.u1, max_n) };
        let with_zero = |t: &[(f64, String)]| -> Vec<(f64, String)> {
            let zero = self.zero_u.map(|u| (u, self.zero_label.clone()));
            zero.into_iter().chain(t.iter().cloned()).collect()
        };
        let chosen = candidates
            .iter()
            .find(|(t, _, min)| t.len() >= *min && with_zero(t).len() <= max_n && fits(&with_zero(t)))
            // Nothing fits with enough ticks: the sparsest candidate that fits at all.
            .or_else(|| candidates.iter().rev().find(|(t, _, _)| !t.is_empty() && fits(&with_zero(t))));
        (self.ticks, self.minor) = match chosen {
            Some((t, minor, _)) => (with_zero(t), minor.clone()),
            None => (with_zero(&[]), Vec::new()),
        };
    }
}

fn min_max(v: &[f64]) -> Option<(f64, f64)> {
    let mut it = v.iter().copied().filter(|x| x.is_finite());
    let first = it.next()?;
    Some(it.fold((first, first), |(a, b), x| (a.min(x), b.max(x))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::figures::canvas::text_width;
    use crate::report::figures::style::TICK_SIZE;

    #[test]
    fn log_axis_has_a_zero_slot_and_data_ticks() {
        let xs = [0.0, 0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0];
        let mut s = Scale::from_values(&xs, &[], true, 0.04);
        s.choose_ticks(900.0, &|l| text_width(l, TICK_SIZE), 14.0, 11, &xs);
        let labels: Vec<&str> = s.ticks.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0", "0.125", "0.25", "0.5", "1", "2", "4", "8"]);
        let (z, first) = (s.u(0.0).unwrap(), s.u(0.125).unwrap());
        assert!(s.u0 <= z && z < s.break_u.unwrap() && s.break_u.unwrap() < first);
        assert_eq!(s.label(first), "0.125");
        assert!(s.in_slot(0.0) && !s.in_slot(0.125));
        assert_eq!(s.u_bound(-1.0), Some(s.u0));
    }

    #[test]
    fn linear_ticks_are_thinned_until_labels_fit() {
        let mut s = Scale::from_values(&[0.0, 1.0], &[], false, 0.0);
        s.choose_ticks(1000.0, &|l| text_width(l, TICK_SIZE), 14.0, 11, &[]);
        let labels: Vec<&str> = s.ticks.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8", "0.9", "1.0"]);
        s.choose_ticks(120.0, &|l| text_width(l, TICK_SIZE), 14.0, 11, &[]);
        let labels: Vec<&str> = s.ticks.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.0", "0.5", "1.0"]);
    }

    #[test]
    fn degenerate_ranges_still_span() {
        for s in [
            Scale::from_values(&[3.0, 3.0], &[], false, 0.05),
            Scale::from_values(&[], &[], true, 0.05),
            Scale::from_values(&[f64::NAN], &[], false, 0.05),
        ] {
            assert!(s.u1 > s.u0, "{s:?}");
        }
        // CI bounds <= 0 do not create a zero slot on a log axis.
        assert!(Scale::from_values(&[1.0, 10.0], &[-1.0, 0.0], true, 0.05).zero_u.is_none());
        assert_eq!(Scale::from_values(&[0.0, 1.0, 10.0], &[-1.0], true, 0.05).zero_label, "0");
        assert_eq!(Scale::from_values(&[-1.0, 1.0, 10.0], &[], true, 0.05).zero_label, "\u{2264}0");
    }

    #[test]
    fn categories_label_every_kth() {
        let labels: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let s = Scale::categories(&labels, 2);
        assert_eq!(s.ticks, vec![(0.5, "a".to_string()), (1.5, String::new()), (2.5, "c".to_string())]);
        assert_eq!((s.u0, s.u1), (0.0, 3.0));
    }
}
