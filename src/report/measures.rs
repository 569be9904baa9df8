//! The learning measures of docs/model.md §14: how well learning worked in
//! each job (from the docs/model.md §8 metrics of the protocol's first split
//! phase), and that learning relative to the same group and replicate
//! without unresolved noise (docs/model.md §6; the seeds are shared, so the
//! pairing is by replicate).

use std::collections::BTreeMap;

use super::data::{Data, SweepAxes};
pub use crate::biped::split_phase;
use crate::biped::{metric, phase_column};

/// The two measures of learning in a job, and what they are.
pub const MEASURES: [(&str, &str); 2] = [
    ("sla", "change of step length asymmetry over the adaptation phase"),
    ("energy", "energy-rate reduction over the adaptation phase"),
];

/// A measure's name and its value per job.
pub type Named = (String, Vec<f64>);

/// What a measure is, for titles ("" if unknown).
pub fn description(measure: &str) -> &'static str {
    MEASURES.iter().find(|(m, _)| *m == measure).map_or("", |(_, d)| d)
}

/// The measures per job in the phase `split` (NaN unless the job ended ok):
/// the change of step length asymmetry (late − early) and the energy-rate reduction.
pub fn absolute(data: &Data, split: &str) -> Vec<Named> {
    let col = |m: &str| data.col(&phase_column(split, m));
    let (late, early) = (col(metric::SLA_LATE), col(metric::SLA_EARLY));
    let sla = late.iter().zip(&early).map(|(l, e)| l - e).collect();
    vec![(MEASURES[0].0.into(), data.ok_only(sla)), (MEASURES[1].0.into(), data.ok_only(col(metric::ENERGY_REDUCTION)))]
}

/// The name of a measure relative to the noise-free job (`sla_rel`).
pub fn relative_name(measure: &str) -> String {
    format!("{measure}_rel")
}

/// Each measure relative to the noise-free job of the same group and
/// replicate (`<name>_rel`; NaN without one), and how many noise-free
/// (group, replicate) pairs there are.
pub fn relative(data: &Data, axes: &SweepAxes, absolute: &[Named]) -> (Vec<Named>, usize) {
    let Some(noise) = axes.noise.as_deref() else {
        return (Vec::new(), 0);
    };
    let nv = data.col(noise);
    let pair = |i: usize| -> (Vec<u64>, u64) {
        let group = data.key(i, &|c| axes.is_noise(c)).iter().map(|x| x.to_bits()).collect();
        (group, data.replicate[i].to_bits())
    };
    let mut zero_cells = 0;
    let mut out = Vec::new();
    for (name, vals) in absolute {
        let mut base: BTreeMap<(Vec<u64>, u64), f64> = BTreeMap::new();
        for i in (0..data.rows).filter(|&i| nv[i] == 0.0) {
            base.insert(pair(i), vals[i]);
        }
        zero_cells = base.len();
        let rel = (0..data.rows).map(|i| base.get(&pair(i)).map_or(f64::NAN, |b| vals[i] / b)).collect();
        out.push((relative_name(name), rel));
    }
    (out, zero_cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measure_is_described_if_known() {
        assert_eq!(description("energy"), "energy-rate reduction over the adaptation phase");
        assert_eq!(description("other"), "");
    }

    #[test]
    fn the_layout_knows_the_breakdown_measures() {
        let names: Vec<&str> = MEASURES.iter().map(|(m, _)| *m).collect();
        assert_eq!(names, crate::sweep::layout::BREAKDOWN_MEASURES);
    }
}
