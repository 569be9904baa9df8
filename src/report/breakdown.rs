//! The breakdown of learning under unresolved noise (docs/model.md §6), by the
//! half-learning level of docs/model.md §14: per
//! measure and group (every swept value but the noise's), relative learning
//! along the noise levels and the level where it falls to one half, with the
//! 95 % range of that level from the confidence band. A group where there is
//! nothing to measure says so.

use std::collections::BTreeMap;

use super::data::{Data, Labels, SweepAxes, cmp_keys, distinct, value_column};
use super::measures::Named;
use super::stats::{MeanCi, crossing, mean_ci};
use crate::export::columns::ColumnDoc;
use crate::export::{Column, Table};

/// One group's breakdown: where relative learning falls to one half.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakdown {
    pub measure: String,
    /// The group: every swept value but the noise's.
    pub group: Vec<(String, f64)>,
    /// Absolute learning in the noise-free cell.
    pub noise_free: MeanCi,
    /// Noise level at half of the noise-free learning, and its 95 % range
    /// (from the confidence band); None beyond the tested levels.
    pub half: Option<f64>,
    pub half_low: Option<f64>,
    pub half_high: Option<f64>,
    pub status: Status,
}

/// What the breakdown of a group found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Learning falls to one half within the tested levels.
    Halves,
    /// Learning stays above one half at every tested level.
    BeyondTestedLevels,
    /// There is no learning to compare.
    NothingToMeasure(Unmeasurable),
}

/// Why there is nothing to measure in a group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Unmeasurable {
    #[error("every noise-free job fell or failed")]
    NoNoiseFreeLearning,
    #[error("only the noise-free level was tested")]
    OnlyNoiseFree,
    #[error("every job with noise fell or failed")]
    NoLearningWithNoise,
}

impl Status {
    /// The `status` column of the breakdown table.
    pub fn keyword(&self) -> &'static str {
        match self {
            Status::Halves => "halves",
            Status::BeyondTestedLevels => "beyond_tested_levels",
            Status::NothingToMeasure(_) => "nothing_to_measure",
        }
    }

    /// The `status_reason` column: why there is nothing to measure ("" otherwise).
    pub fn reason(&self) -> String {
        match self {
            Status::NothingToMeasure(why) => why.to_string(),
            _ => String::new(),
        }
    }
}

/// A group's key and its relative learning at each noise level.
pub type GroupCurve = (Vec<f64>, Vec<MeanCi>);

/// The curves behind the breakdown: per measure (sorted), each group's curve.
pub struct Curves {
    pub levels: Vec<f64>,
    /// The swept columns of a group key.
    pub group_names: Vec<String>,
    pub by_measure: BTreeMap<String, Vec<GroupCurve>>,
}

/// The breakdown of every measure with a relative form, group by group.
pub fn compute(data: &Data, axes: &SweepAxes, measures: &[Named], relative: &[Named]) -> (Vec<Breakdown>, Curves) {
    let nv = data.col(axes.noise.as_deref().unwrap_or_default());
    let is_noise = |c: &str| axes.is_noise(c);
    let group_names: Vec<String> = data.swept.iter().filter(|c| !axes.is_noise(c)).cloned().collect();
    let groups = distinct((0..data.rows).map(|i| data.key(i, &is_noise)).collect());
    let mut levels: Vec<f64> = nv.clone();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let mut rows = Vec::new();
    let mut by_measure: BTreeMap<String, Vec<GroupCurve>> = BTreeMap::new();
    for (name, rel) in relative {
        let measure = name.trim_end_matches("_rel").to_string();
        let abs = &measures.iter().find(|(n, _)| *n == measure).expect("a relative measure has its absolute").1;
        for g in &groups {
            let in_group = |i: usize| cmp_keys(&data.key(i, &is_noise), g).is_eq();
            let at = |level: f64, vals: &[f64]| {
                mean_ci((0..data.rows).filter(|&i| in_group(i) && nv[i] == level).map(|i| vals[i]))
            };
            let points: Vec<MeanCi> = levels.iter().map(|&l| at(l, rel)).collect();
            let group = group_names.iter().cloned().zip(g.iter().copied()).collect();
            rows.push(breakdown_of(measure.clone(), group, at(0.0, abs), &levels, &points));
            by_measure.entry(measure.clone()).or_default().push((g.clone(), points));
        }
    }
    (rows, Curves { levels, group_names, by_measure })
}

/// One group's breakdown from its noise-free learning and its relative learning at `levels`.
fn breakdown_of(
    measure: String,
    group: Vec<(String, f64)>,
    noise_free: MeanCi,
    levels: &[f64],
    points: &[MeanCi],
) -> Breakdown {
    let mean: Vec<f64> = points.iter().map(|p| p.mean).collect();
    // The low side of the band crosses first, the high side last.
    let side = |f: fn(&MeanCi) -> f64| -> Vec<f64> {
        points.iter().map(|p| if p.half_width.is_finite() { f(p) } else { p.mean }).collect()
    };
    let half = crossing(levels, &mean, 0.5);
    let unmeasurable = if noise_free.n == 0 {
        Some(Unmeasurable::NoNoiseFreeLearning)
    } else if levels.iter().all(|&l| l == 0.0) {
        Some(Unmeasurable::OnlyNoiseFree)
    } else if levels.iter().zip(points).all(|(&l, p)| l == 0.0 || p.n == 0) {
        Some(Unmeasurable::NoLearningWithNoise)
    } else {
        None
    };
    let status = match (unmeasurable, half) {
        (Some(why), _) => Status::NothingToMeasure(why),
        (None, Some(_)) => Status::Halves,
        (None, None) => Status::BeyondTestedLevels,
    };
    let measured = unmeasurable.is_none();
    Breakdown {
        measure,
        group,
        noise_free,
        half: half.filter(|_| measured),
        half_low: crossing(levels, &side(MeanCi::low), 0.5).filter(|_| measured),
        half_high: crossing(levels, &side(MeanCi::high), 0.5).filter(|_| measured),
        status,
    }
}

/// The columns of `breakdown.csv` (its writer on no rows and one group
/// column, `<group column>`).
pub fn columns() -> Vec<ColumnDoc> {
    let group = "<group column>";
    let mut out = crate::export::columns::of_table(&table(&[], &[group.to_string()], &Labels::default()));
    for c in out.iter_mut().filter(|c| c.name == group) {
        c.types = super::data::VALUE_TYPES.to_vec();
    }
    out
}

/// The breakdown table: measure, group, noise-free learning, half levels, status.
pub fn table(rows: &[Breakdown], group_names: &[String], labels: &Labels) -> Table {
    let mut bt = Table::default();
    let f64s = |f: &dyn Fn(&Breakdown) -> f64| Column::F64(rows.iter().map(f).collect());
    bt.push("measure", Column::Str(rows.iter().map(|b| b.measure.clone()).collect()));
    for (j, g) in group_names.iter().enumerate() {
        bt.push(g.clone(), value_column(labels, g, rows.iter().map(|b| b.group[j].1)));
    }
    bt.push("noise_free_learning.mean", f64s(&|b| b.noise_free.mean));
    bt.push("noise_free_learning.ci95", f64s(&|b| b.noise_free.half_width));
    bt.push("half_level", f64s(&|b| b.half.unwrap_or(f64::NAN)));
    bt.push("half_level_low", f64s(&|b| b.half_low.unwrap_or(f64::NAN)));
    bt.push("half_level_high", f64s(&|b| b.half_high.unwrap_or(f64::NAN)));
    let beyond = rows.iter().map(|b| b.status == Status::BeyondTestedLevels).collect();
    bt.push("beyond_tested_levels", Column::Bool(beyond));
    bt.push("status", Column::Str(rows.iter().map(|b| b.status.keyword().to_string()).collect()));
    bt.push("status_reason", Column::Str(rows.iter().map(|b| b.status.reason()).collect()));
    bt
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ci(n: usize, mean: f64) -> MeanCi {
        MeanCi { n, mean, half_width: 0.0 }
    }

    #[test]
    fn a_group_without_learning_has_nothing_to_measure() {
        let levels = [0.0, 1.0, 2.0];
        let b = |nf: MeanCi, pts: &[MeanCi]| breakdown_of("sla".into(), Vec::new(), nf, &levels, pts).status;
        let falling = [ci(3, 1.0), ci(3, 0.6), ci(3, 0.2)];
        assert_eq!(b(ci(3, 0.1), &falling), Status::Halves);
        assert_eq!(b(ci(3, 0.1), &[ci(3, 1.0), ci(3, 0.9), ci(3, 0.8)]), Status::BeyondTestedLevels);
        let none = MeanCi { n: 0, mean: f64::NAN, half_width: f64::NAN };
        assert_eq!(b(none, &[none, none, none]), Status::NothingToMeasure(Unmeasurable::NoNoiseFreeLearning));
        assert_eq!(
            b(ci(3, 0.1), &[ci(3, 1.0), none, none]),
            Status::NothingToMeasure(Unmeasurable::NoLearningWithNoise)
        );
        let only = breakdown_of("sla".into(), Vec::new(), ci(3, 0.1), &[0.0], &[ci(3, 1.0)]);
        assert_eq!((only.status, only.half), (Status::NothingToMeasure(Unmeasurable::OnlyNoiseFree), None));
        assert_eq!(only.status.keyword(), "nothing_to_measure");
        assert_eq!(only.status.reason(), "only the noise-free level was tested");
        assert_eq!(Status::Halves.reason(), "");
    }
}
