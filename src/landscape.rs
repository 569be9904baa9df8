//! The energy landscape of split-belt walking (docs/model.md §10.1, the seed
//! paper's Fig. 6): the steady-state cost along step length asymmetry and
//! along step time asymmetry through the optimum, where each point is the
//! best steady gait whose asymmetry is held at that value, with what its
//! cost is made of.
//!
//! Each constrained point is argmin's Nelder–Mead on `J_inf(p) + W (a(p) -
//! a_target)² + 1e-6 |p - p_prev|²` (a quadratic penalty, W = 1e4, so the
//! asymmetry reached is within about 1e-5 of the target; the table holds
//! the asymmetry reached, not the target). Points are found by continuation:
//! each chain starts at the optimum and steps outwards, each point from the
//! previous one's set-points and settled state, so the four chains (two
//! axes, two directions) are deterministic and run in parallel. A chain
//! stops at the first point whose best gait falls.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::config::Config;
use crate::export::{Column, Table, write_parquet};
use crate::model::steady::{CostComponents, Settling, SteadyGait, steady_gait};
use crate::model::{Belt, SetPoints, WalkerParams};
use crate::optimum::{Comparison, Held, Optimum, OptimumError, SteadyCost, fast_belt, nelder_mead};
use crate::report::figures::{Axes, FigureError, LineChart, RefLine, Series, line_chart};

/// Weight of the penalty that holds the asymmetry at its target.
const PENALTY: f64 = 1e4;

/// Half-width of the window around the optimum in which the curvature is
/// fitted (a quadratic by least squares), in asymmetry units.
const CURVATURE_WINDOW: f64 = 0.05;

/// The asymmetry a chain holds fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    StepLength,
    StepTime,
}

impl Axis {
    pub const ALL: [Axis; 2] = [Axis::StepLength, Axis::StepTime];

    /// The column name, as in the summary and the traces.
    pub fn name(self) -> &'static str {
        match self {
            Axis::StepLength => "step_length_asymmetry",
            Axis::StepTime => "step_time_asymmetry",
        }
    }

    fn of(self, g: &SteadyGait) -> f64 {
        (self.measure())(g)
    }

    /// The asymmetry of a gait this axis holds.
    fn measure(self) -> fn(&SteadyGait) -> f64 {
        match self {
            Axis::StepLength => |g| g.step_length_asymmetry,
            Axis::StepTime => |g| g.step_time_asymmetry,
        }
    }
}

/// How far and how finely to walk the landscape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandscapeRequest {
    /// Points on each side of the optimum, per axis.
    pub points: usize,
    /// Spacing of the targets, in asymmetry units.
    pub step: f64,
    /// Nelder–Mead iterations per point, at most.
    pub max_iters: u64,
}

impl Default for LandscapeRequest {
    fn default() -> Self {
        LandscapeRequest { points: 10, step: 0.02, max_iters: 4000 }
    }
}

impl LandscapeRequest {
    /// Checks the request and its output folder before anything is computed.
    pub fn validate_for(&self, dir: &Path) -> Result<(), LandscapeError> {
        if dir.exists() && !dir.is_dir() {
            return Err(LandscapeError::NotAFolder(dir.to_path_buf()));
        }
        self.validate()
    }

    /// Checks the request before anything is computed.
    pub fn validate(&self) -> Result<(), LandscapeError> {
        if !(1..=100).contains(&self.points) {
            return Err(LandscapeError::Points(self.points));
        }
        if !(self.step > 0.0 && self.step <= 0.2) {
            return Err(LandscapeError::Step(self.step));
        }
        Ok(())
    }
}

/// One constrained point.
#[derive(Debug, Clone, PartialEq)]
pub struct LandscapePoint {
    pub axis: Axis,
    /// The asymmetry asked for; the gait's own asymmetries are in `gait`.
    pub target: f64,
    pub p: SetPoints,
    pub gait: SteadyGait,
}

/// The landscape: the optimum, the points of both axes (sorted by axis, then
/// target), and the curvature `d²J/da²` at the optimum along each axis.
#[derive(Debug, Clone)]
pub struct Landscape {
    pub speeds: [f64; 2],
    pub energy_weight: f64,
    pub optimum: Optimum,
    pub points: Vec<LandscapePoint>,
    /// Along step length and step time asymmetry; `None` with fewer than 3 points in the window.
    pub curvature: [Option<f64>; 2],
}

/// Why the landscape was not written.
#[derive(Debug, thiserror::Error)]
pub enum LandscapeError {
    #[error("--landscape-points {0}: at least 1 and at most 100 per side")]
    Points(usize),
    #[error("--landscape-step {0}: a positive asymmetry spacing of at most 0.2")]
    Step(f64),
    #[error("--landscape {}: exists and is not a folder (give a new or an existing folder)", .0.display())]
    NotAFolder(PathBuf),
    #[error(transparent)]
    Optimum(#[from] OptimumError),
    #[error("{path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// The best gait with `axis` held at `target`, from `prev` (settled in `from`).
/// The cost is `J_inf` with the asymmetry held near `target` by [`PENALTY`]
/// and pulled towards `prev` (see the module doc).
fn held_point(cost: SteadyCost<'_>, max_iters: u64) -> Result<(SetPoints, SteadyGait), OptimumError> {
    let (params, speeds, fast, from, how) = (cost.params, cost.speeds, cost.fast, cost.from, cost.how);
    let start = cost.anchor;
    let (p, _) = nelder_mead(cost, &start, max_iters)?;
    let gait = steady_gait(params, speeds, fast, &p, &from, 0.0, how).map_err(OptimumError::OptimumFalls)?;
    Ok((p, gait))
}

/// What every chain shares: the walker, the speeds, how gaits settle, the
/// optimum the chains start from, and the request.
struct Walk<'a> {
    params: &'a WalkerParams,
    speeds: [f64; 2],
    fast: Belt,
    how: Settling,
    optimum: &'a Optimum,
    req: &'a LandscapeRequest,
}

impl Walk<'_> {
    /// One chain: from the optimum outwards along `axis` in direction `sign`.
    fn chain(&self, axis: Axis, sign: f64) -> Vec<LandscapePoint> {
        let centre = axis.of(&self.optimum.gait);
        let (mut prev, mut from) = (self.optimum.p, self.optimum.gait.state);
        let mut out = Vec::new();
        for k in 1..=self.req.points {
            let target = centre + sign * k as f64 * self.req.step;
            let (params, speeds, fast, how) = (self.params, self.speeds, self.fast, self.how);
            let held = Some(Held { measure: axis.measure(), target, penalty: PENALTY });
            let cost = SteadyCost { params, speeds, fast, from, how, anchor: prev, held };
            let Ok((p, gait)) = held_point(cost, self.req.max_iters) else { break };
            if (axis.of(&gait) - target).abs() > 0.1 * self.req.step {
                break; // the penalty could not hold it there: the gait cannot reach this asymmetry
            }
            (prev, from) = (p, gait.state);
            out.push(LandscapePoint { axis, target, p, gait });
        }
        out
    }
}

/// The landscape through `optimum` at `speeds` (docs/model.md §10.1).
pub fn landscape(
    params: &WalkerParams,
    speeds: [f64; 2],
    fast: Belt,
    how: Settling,
    optimum: Optimum,
    req: &LandscapeRequest,
) -> Result<Landscape, LandscapeError> {
    req.validate()?;
    let chains: Vec<(Axis, f64)> = Axis::ALL.iter().flat_map(|&a| [(a, -1.0), (a, 1.0)]).collect();
    let walk = Walk { params, speeds, fast, how, optimum: &optimum, req };
    let found: Vec<Vec<LandscapePoint>> = chains.par_iter().map(|&(axis, sign)| walk.chain(axis, sign)).collect();
    let mut points = Vec::new();
    for axis in Axis::ALL {
        let centre = LandscapePoint { axis, target: axis.of(&optimum.gait), p: optimum.p, gait: optimum.gait };
        points.push(centre);
        for (chain, &(a, _)) in found.iter().zip(&chains) {
            if a == axis {
                points.extend(chain.iter().cloned());
            }
        }
    }
    points.sort_by(|a, b| (a.axis as u8).cmp(&(b.axis as u8)).then(a.target.total_cmp(&b.target)));
    let curvature = Axis::ALL.map(|axis| curvature(&points, axis, axis.of(&optimum.gait)));
    Ok(Landscape { speeds, energy_weight: params.objective.energy_weight, optimum, points, curvature })
}

/// The landscape through the optimum of `c`, for `config`'s walker at `c`'s speeds.
pub fn through(config: &Config, c: &Comparison, req: &LandscapeRequest) -> Result<Landscape, LandscapeError> {
    let params = config.walker_params();
    let fast = fast_belt(c.speeds);
    landscape(&params, c.speeds, fast, config.analysis.settling(), c.optimum.clone(), req)
}

/// `d²J/da²` of a quadratic fitted by least squares to the points of `axis`
/// within `CURVATURE_WINDOW` of `centre`.
fn curvature(points: &[LandscapePoint], axis: Axis, centre: f64) -> Option<f64> {
    let near: Vec<(f64, f64)> = points
        .iter()
        .filter(|q| q.axis == axis)
        .map(|q| (axis.of(&q.gait) - centre, q.gait.objective))
        .filter(|(x, _)| x.abs() <= CURVATURE_WINDOW + 1e-9)
        .collect();
    if near.len() < 3 {
        return None;
    }
    // Normal equations of [1, x, x²]; x is small and centred, 3 x 3 is well conditioned.
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for &(x, y) in &near {
        let v = nalgebra::Vector3::new(1.0, x, x * x);
        m += v * v.transpose();
        r += v * y;
    }
    m.lu().solve(&r).map(|c| 2.0 * c[2])
}

/// The columns of `landscape.parquet` (its writer on no points).
pub fn landscape_columns() -> Vec<crate::export::columns::ColumnDoc> {
    crate::export::columns::of_table(&points_table(&[]))
}

/// `landscape.parquet`: one row per point.
fn points_table(points: &[LandscapePoint]) -> Table {
    let col = |f: &dyn Fn(&LandscapePoint) -> f64| Column::F64(points.iter().map(f).collect());
    let comp = |f: fn(&CostComponents) -> f64| col(&move |q: &LandscapePoint| f(&q.gait.components));
    let mut t = Table::default();
    t.push("axis", Column::Str(points.iter().map(|q| q.axis.name().to_string()).collect()));
    t.push("target", col(&|q| q.target));
    t.push("step_length_asymmetry", col(&|q| q.gait.step_length_asymmetry));
    t.push("step_time_asymmetry", col(&|q| q.gait.step_time_asymmetry));
    t.push("cost", col(&|q| q.gait.objective));
    t.push("energy_rate", col(&|q| q.gait.energy_rate));
    t.push("positive_work_fast", comp(|c| c.positive_fast));
    t.push("positive_work_slow", comp(|c| c.positive_slow));
    t.push("negative_work", comp(|c| c.negative));
    t.push("swing", comp(|c| c.swing));
    t.push("symmetry", comp(|c| c.symmetry));
    for k in 0..8 {
        t.push(format!("p{}", k + 1), col(&move |q: &LandscapePoint| q.p[k]));
    }
    t
}

impl Landscape {
    /// The table: one row per point.
    pub fn table(&self) -> Table {
        points_table(&self.points)
    }

    /// Key-value metadata of the table: speeds, weights, curvatures, and how to read it.
    pub fn metadata(&self) -> Vec<(String, String)> {
        let c = |i: usize| self.curvature[i].map_or("null".into(), |v| format!("{v}"));
        vec![
            ("gaitsweep.version".into(), env!("CARGO_PKG_VERSION").into()),
            ("gaitsweep.landscape.belt_speeds".into(), format!("[{}, {}]", self.speeds[0], self.speeds[1])),
            ("gaitsweep.landscape.energy_weight".into(), format!("{}", self.energy_weight)),
            ("gaitsweep.landscape.curvature_step_length".into(), c(0)),
            ("gaitsweep.landscape.curvature_step_time".into(), c(1)),
            (
                "gaitsweep.landscape.components".into(),
                "cost = energy_weight * (positive_work_fast + positive_work_slow + negative_work + swing) + symmetry; \
                 each a rate (energy per unit time); docs/model.md §10.1"
                    .into(),
            ),
        ]
    }

    /// The chart of one axis: cost and its components over that asymmetry.
    pub fn chart(&self, axis: Axis) -> LineChart {
        let pts: Vec<&LandscapePoint> = self.points.iter().filter(|q| q.axis == axis).collect();
        let x: Vec<f64> = pts.iter().map(|q| axis.of(&q.gait)).collect();
        let w = self.energy_weight;
        let line = |label: &str, f: &dyn Fn(&SteadyGait) -> f64| Series {
            label: label.into(),
            x: x.clone(),
            y: pts.iter().map(|q| f(&q.gait)).collect(),
            ..Series::default()
        };
        let mut series = vec![
            line("cost J", &|g| g.objective),
            line("λ · positive work, fast leg", &|g| w * g.components.positive_fast),
            line("λ · positive work, slow leg", &|g| w * g.components.positive_slow),
            line("λ · negative work", &|g| w * g.components.negative),
            line("λ · swing", &|g| w * g.components.swing),
        ];
        if w < 1.0 {
            series.push(line("symmetry term", &|g| g.components.symmetry));
        }
        let label = axis.name().replace('_', " ");
        let k = self.curvature[axis as usize].map_or("-".into(), |v| format!("{v:.3}"));
        LineChart {
            axes: Axes {
                title: format!(
                    "Steady-state cost along {label} (belts {} / {}; curvature {k})",
                    self.speeds[0], self.speeds[1]
                ),
                x_label: label.clone(),
                y_label: "cost (per unit time)".into(),
                ..Axes::default()
            },
            series,
            v_lines: vec![RefLine { at: axis.of(&self.optimum.gait), label: "optimum".into() }],
            ..LineChart::default()
        }
    }

    /// Writes `dir/landscape.parquet` and the two charts (`landscape_step_length`,
    /// `landscape_step_time`, SVG + PNG); returns the files written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, LandscapeError> {
        fn io(path: &Path) -> impl FnOnce(std::io::Error) -> LandscapeError + '_ {
            move |source| LandscapeError::Write { path: path.to_path_buf(), source }
        }
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let table = dir.join("landscape.parquet");
        write_parquet(&table, &self.table(), &self.metadata()).map_err(io(&table))?;
        let mut files = vec![table];
        for (axis, stem) in [(Axis::StepLength, "landscape_step_length"), (Axis::StepTime, "landscape_step_time")] {
            let stem = dir.join(stem);
            line_chart(&stem, &self.chart(axis))?;
            files.extend(crate::report::figures::files(&stem));
        }
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::INITIAL_SET_POINTS;
    use crate::optimum::optimum;

    fn split() -> Landscape {
        let params = WalkerParams::default();
        let (speeds, how) = ([-0.5, -0.25], Settling::default());
        let o = optimum(&params, speeds, Belt::One, &INITIAL_SET_POINTS, how, 4000).unwrap();
        let req = LandscapeRequest { points: 3, step: 0.02, max_iters: 4000 };
        landscape(&params, speeds, Belt::One, how, o, &req).unwrap()
    }

    #[test]
    fn the_optimum_is_the_lowest_point_of_both_axes_and_each_point_holds_its_asymmetry() {
        let l = split();
        let best = l.optimum.gait.objective;
        for axis in Axis::ALL {
            let pts: Vec<_> = l.points.iter().filter(|q| q.axis == axis).collect();
            assert_eq!(pts.len(), 7, "{axis:?}: {} points", pts.len());
            for q in &pts {
                assert!(q.gait.objective >= best - 1e-9, "{axis:?} at {}: {} < {best}", q.target, q.gait.objective);
                assert!((axis.of(&q.gait) - q.target).abs() < 1e-3, "{axis:?}: {} vs {}", axis.of(&q.gait), q.target);
            }
            // Costs rise away from the optimum on both sides.
            assert!(pts[0].gait.objective > pts[2].gait.objective && pts[6].gait.objective > pts[4].gait.objective);
        }
        assert!(l.curvature.iter().all(|c| c.is_some_and(|v| v > 0.0)), "{:?}", l.curvature);
    }

    #[test]
    fn the_table_has_a_row_per_point_and_the_components_add_up() {
        let l = split();
        let t = l.table();
        assert_eq!(t.rows(), l.points.len());
        let cost = t.numbers("cost").unwrap();
        let parts: Vec<Vec<f64>> = ["positive_work_fast", "positive_work_slow", "negative_work", "swing", "symmetry"]
            .iter()
            .map(|c| t.numbers(c).unwrap())
            .collect();
        for i in 0..t.rows() {
            let energy = parts[0][i] + parts[1][i] + parts[2][i] + parts[3][i];
            assert!((0.75 * energy + parts[4][i] - cost[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_requests_say_what_is_valid() {
        let params = WalkerParams::default();
        let o = optimum(&params, [-0.35, -0.35], Belt::One, &INITIAL_SET_POINTS, Settling::default(), 50).unwrap();
        let bad = |req: LandscapeRequest| {
            landscape(&params, [-0.35, -0.35], Belt::One, Settling::default(), o.clone(), &req).unwrap_err().to_string()
        };
        assert_eq!(
            bad(LandscapeRequest { points: 0, ..Default::default() }),
            "--landscape-points 0: at least 1 and at most 100 per side"
        );
        assert_eq!(
            bad(LandscapeRequest { step: f64::NAN, ..Default::default() }),
            "--landscape-step NaN: a positive asymmetry spacing of at most 0.2"
        );
    }
}
