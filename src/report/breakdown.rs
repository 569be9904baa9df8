//! The breakdown of learning under unresolved noise (docs/model.md §6), by the
//! half-learning level of docs/model.md §14: per
//! measure and group (every swept value but the noise's), relative learning
//! along the noise levels and the level where it falls to one half, with the
//! 95 % range of that level from the confidence band. A group where there is
//! nothing to measure says so.

use std::collections::BTreeMap;

use super::data::{Data, FELL, Labels, SweepAxes, distinct, value_column};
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

/// How many jobs stand behind one point of a curve (a group at a noise
/// level), and what became of them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Jobs in the cell.
    pub jobs: usize,
    /// Jobs with a value (the mean is over these).
    pub values: usize,
    /// Jobs that fell.
    pub fell: usize,
    /// Jobs that ended in an error.
    pub failed: usize,
}

/// A group's key, its relative learning at each noise level, and the jobs behind each point.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupCurve {
    pub key: Vec<f64>,
    pub points: Vec<MeanCi>,
    pub counts: Vec<Counts>,
}

/// The curves behind the breakdown: per measure (sorted), each group's curve.
pub struct Curves {
    pub levels: Vec<f64>,
    /// The swept columns of a group key.
    pub group_names: Vec<String>,
    pub by_measure: BTreeMap<String, Vec<GroupCurve>>,
}

/// Each row's group and noise level, found once: the rows of each (group,
/// level) cell in row order (so every mean sums as a scan of the rows would).
struct Cells {
    groups: Vec<Vec<f64>>,
    /// `rows[g][l]`: the rows of group `g` at level `l`.
    rows: Vec<Vec<Vec<usize>>>,
    /// The jobs of each cell.
    counts: Vec<Vec<Counts>>,
}

impl Cells {
    fn new(data: &Data, axes: &SweepAxes, levels: &[f64]) -> Cells {
        let is_noise = |c: &str| axes.is_noise(c);
        let keys: Vec<Vec<f64>> = (0..data.rows).map(|i| data.key(i, &is_noise)).collect();
        let groups = distinct(keys.clone());
        let index: BTreeMap<Vec<u64>, usize> =
            groups.iter().enumerate().map(|(g, k)| (k.iter().map(|x| x.to_bits()).collect(), g)).collect();
        let nv = data.col(axes.noise.as_deref().unwrap_or_default());
        let (fell, failed) = (data.col(FELL), data.failed());
        let mut rows = vec![vec![Vec::new(); levels.len()]; groups.len()];
        let mut counts = vec![vec![Counts::default(); levels.len()]; groups.len()];
        for (i, key) in keys.iter().enumerate() {
            let g = index[&key.iter().map(|x| x.to_bits()).collect::<Vec<u64>>()];
            let Some(l) = levels.iter().position(|&l| l == nv[i]) else { continue };
            rows[g][l].push(i);
            let c = &mut counts[g][l];
            c.jobs += 1;
            c.fell += usize::from(fell[i] == 1.0);
            c.failed += usize::from(failed[i]);
        }
        Cells { groups, rows, counts }
    }
}

/// The breakdown of every measure with a relative form, group by group.
pub fn compute(data: &Data, axes: &SweepAxes, measures: &[Named], relative: &[Named]) -> (Vec<Breakdown>, Curves) {
    let nv = data.col(axes.noise.as_deref().unwrap_or_default());
    let group_names: Vec<String> = data.swept.iter().filter(|c| !axes.is_noise(c)).cloned().collect();
    let mut levels: Vec<f64> = nv.clone();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let cells = Cells::new(data, axes, &levels);
    let zero = levels.iter().position(|&l| l == 0.0);
    let mut rows = Vec::new();
    let mut by_measure: BTreeMap<String, Vec<GroupCurve>> = BTreeMap::new();
    for (name, rel) in relative {
        let measure = name.trim_end_matches("_rel").to_string();
        let abs = &measures.iter().find(|(n, _)| *n == measure).expect("a relative measure has its absolute").1;
        for (g, key) in cells.groups.iter().enumerate() {
            let at = |l: Option<usize>, vals: &[f64]| {
                mean_ci(l.map_or(&[][..], |l| &cells.rows[g][l][..]).iter().map(|&i| vals[i]))
            };
            let points: Vec<MeanCi> = (0..levels.len()).map(|l| at(Some(l), rel)).collect();
            let group = group_names.iter().cloned().zip(key.iter().copied()).collect();
            rows.push(breakdown_of(measure.clone(), group, at(zero, abs), &levels, &points));
            let counts = (cells.counts[g].iter().zip(&points)).map(|(c, p)| Counts { values: p.n, ..*c }).collect();
            by_measure.entry(measure.clone()).or_default().push(GroupCurve { key: key.clone(), points, counts });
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
    fn counts_follow_falls_and_failures() {
        use crate::export::Column;
        let dir = tempfile::tempdir().unwrap();
        // 2 rates × 2 noise levels × 3 replicates; at noise 1 every job of
        // rate 1e-3 falls and replicate 2 of rate 1e-4 ends in an error.
        let mut rows = Vec::new();
        for rate in [1e-4, 1e-3] {
            for noise in [0.0, 1.0] {
                for rep in 0..3 {
                    let status = match (rate, noise, rep) {
                        (1e-3, 1.0, _) => "fell",
                        (1e-4, 1.0, 2) => "error",
                        _ => "ok",
                    };
                    rows.push((rate, noise, rep, status));
                }
            }
        }
        type Job<'a> = (f64, f64, i64, &'a str);
        let col = |f: &dyn Fn(&Job) -> f64| Column::F64(rows.iter().map(f).collect());
        let cols = vec![
            ("job_id", Column::Str((0..rows.len()).map(|i| format!("j{i}")).collect())),
            ("replicate", Column::I64(rows.iter().map(|r| r.2).collect())),
            ("seed", Column::I64(vec![1; rows.len()])),
            ("learner.learning_rate", col(&|r| r.0)),
            ("noise.x", col(&|r| r.1)),
            ("status", Column::Str(rows.iter().map(|r| r.3.to_string()).collect())),
            ("status_reason", Column::Str(vec![String::new(); rows.len()])),
            ("fell", Column::Bool(rows.iter().map(|r| r.3 == "fell").collect())),
        ];
        let data = super::super::data::testing::data(dir.path(), cols);
        let axes = SweepAxes {
            noise: Some("noise.x".into()),
            tied: Vec::new(),
            rate: "learner.learning_rate".into(),
            selection: Default::default(),
        };
        let learning: Vec<f64> = rows.iter().map(|r| if r.3 == "ok" { 0.1 + r.2 as f64 } else { f64::NAN }).collect();
        let rel: Vec<f64> = rows.iter().map(|r| if r.3 == "ok" { 1.0 - 0.1 * r.1 } else { f64::NAN }).collect();
        let (_, curves) = compute(&data, &axes, &[("sla".into(), learning)], &[("sla_rel".into(), rel)]);
        assert_eq!(curves.levels, [0.0, 1.0]);
        let c = &curves.by_measure["sla"];
        assert_eq!(c.iter().map(|g| g.key.clone()).collect::<Vec<_>>(), [vec![1e-4], vec![1e-3]]);
        let n = |jobs, values, fell, failed| Counts { jobs, values, fell, failed };
        assert_eq!(c[0].counts, [n(3, 3, 0, 0), n(3, 2, 0, 1)]);
        assert_eq!(c[1].counts, [n(3, 3, 0, 0), n(3, 0, 3, 0)]);
        assert_eq!((c[0].points[1].n, c[1].points[1].n), (2, 0));
        assert!(c[1].points[1].mean.is_nan());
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
