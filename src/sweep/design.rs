//! A sweep's `[design]` (`crate::design` makes its points): read and
//! checked with the rest of the spec, and laid out by the plan inside each
//! cell of the grid.
//!
//! The design is one more factor of the product, the fastest before the
//! replicates: jobs go grid cell by grid cell, design row by design row,
//! replicate by replicate. A design row's job sets each design parameter to
//! its value at the row's point of the unit cube; its summary row carries
//! `design.row` (the row's place in the design's layout: SALib's for a
//! Sobol' design, trajectory after trajectory for Morris) and the values.
//! The design is drawn from the sweep's master seed, so every grid cell and
//! replicate has the same points; a job's seed is its replicate's, so the
//! rows of one replicate share their noise draws (common random numbers:
//! the indices then compare the parameters, not the noise). A job's id
//! hashes its design row with its values, so two rows at one point (the
//! first Sobol' point, Morris trajectories that meet) are two jobs.
//!
//! A setting that holds integers takes whole numbers: on a linear scale
//! the row's coordinate `u` picks `floor(lo + u (hi - lo + 1))` (at most
//! `hi`), so each whole number of the range is equally likely; on a log
//! scale the value is `lo (hi/lo)^u` rounded to the nearest.

use std::sync::Arc;

use super::plan::{PlanError, canonical_text};
use super::spec::{SpecError, SweepSpec};
use super::{Model, kind_of};
use crate::design::spec::Built;
use crate::design::{Design, DesignSpec, Kind, Scale};

/// The summary column of a job's row in its design (0-based).
pub const DESIGN_ROW: &str = "design.row";

/// The `[design]` of a spec, read and checked, if it has one; its
/// parameters may be neither swept in the grid nor fixed in `[set]`.
pub fn design_of(spec: &SweepSpec) -> Result<Option<DesignSpec>, SpecError> {
    let Some(table) = &spec.design else { return Ok(None) };
    if spec.locate.is_some() {
        return Err(SpecError::DesignAndLocate);
    }
    let design = DesignSpec::from_table(table)?;
    let swept = super::spec::factors(spec)?;
    let axes: Vec<&super::spec::Axis> = swept.iter().flat_map(|f| &f.axes).collect();
    design.check_not_swept(axes.iter().map(|a| a.path.as_str()))?;
    let names = || design.problem.parameters.iter().map(|p| p.name.as_str());
    if let Some(path) = names().find(|p| spec.set.contains_key(*p)) {
        return Err(SpecError::DesignParameterFixed { path: path.to_string() });
    }
    if let Some(a) = axes.iter().find(|a| a.multiples_of.as_deref().is_some_and(|of| names().any(|p| p == of))) {
        let of = a.multiples_of.clone().unwrap_or_default();
        return Err(SpecError::MultiplesOfDesignParameter { axis: a.path.clone(), of });
    }
    Ok(Some(design))
}

/// A design as the plan lays it out: its points, and whether each
/// parameter's setting holds integers.
#[derive(Debug, Clone)]
pub struct PlannedDesign {
    pub spec: DesignSpec,
    built: Arc<Built>,
    integer: Vec<bool>,
}

impl PlannedDesign {
    /// The design of `spec` drawn from `seed`, each parameter checked
    /// against the model at both ends of its range.
    pub fn new(spec: &DesignSpec, seed: u64, model: &dyn Model) -> Result<PlannedDesign, PlanError> {
        let mut integer = Vec::new();
        for p in &spec.problem.parameters {
            let path = || p.name.clone();
            let at = |x: f64| {
                model
                    .canonical(&p.name, &toml::Value::Float(x))
                    .map_err(|source| PlanError::DesignParameter { path: path(), source })
            };
            let lo = match at(p.lo) {
                Ok(v) => v,
                // A fraction refused by an integer setting: say that its bounds must be whole.
                Err(e) if p.lo.fract() != 0.0 => match at(p.lo.round()) {
                    Ok(toml::Value::Integer(_)) => {
                        return Err(PlanError::DesignIntegerBounds { path: path(), lo: p.lo, hi: p.hi });
                    }
                    _ => return Err(e),
                },
                Err(e) => return Err(e),
            };
            let is_integer = match kind_of(&lo) {
                super::ColumnKind::I64 => true,
                super::ColumnKind::F64 => false,
                _ => return Err(PlanError::DesignNotNumeric { path: path() }),
            };
            if is_integer && (p.lo.fract() != 0.0 || p.hi.fract() != 0.0) {
                return Err(PlanError::DesignIntegerBounds { path: path(), lo: p.lo, hi: p.hi });
            }
            at(p.hi)?;
            integer.push(is_integer);
        }
        let built = spec.build(seed).map_err(PlanError::Design)?;
        Ok(PlannedDesign { spec: spec.clone(), built: Arc::new(built), integer })
    }

    /// How many rows.
    pub fn rows(&self) -> usize {
        self.built.rows()
    }

    /// The points, to analyse their outputs.
    pub fn built(&self) -> &Built {
        &self.built
    }

    /// The parameters' paths, in the design's column order.
    pub fn parameters(&self) -> Vec<String> {
        self.spec.problem.parameters.iter().map(|p| p.name.clone()).collect()
    }

    /// Whether parameter `j` is an integer setting.
    pub fn is_integer(&self, j: usize) -> bool {
        self.integer[j]
    }

    /// The parameters' values at design row `row` (below [`PlannedDesign::rows`]).
    pub fn values(&self, row: usize) -> Vec<(String, toml::Value)> {
        let d = self.spec.problem.len();
        let (mut u, mut x) = (vec![0.0; d], vec![0.0; d]);
        self.built.unit_row(row, &mut u);
        self.spec.problem.scale_row(&u, &mut x);
        let params = &self.spec.problem.parameters;
        (0..d)
            .map(|j| {
                let p = &params[j];
                let value = match (self.integer[j], p.scale) {
                    (false, _) => toml::Value::Float(x[j]),
                    (true, Scale::Linear) => {
                        toml::Value::Integer((p.lo + u[j] * (p.hi - p.lo + 1.0)).floor().min(p.hi) as i64)
                    }
                    (true, Scale::Log) => toml::Value::Integer(x[j].round() as i64),
                };
                (p.name.clone(), value)
            })
            .collect()
    }

    /// What makes two sweeps' design rows the same jobs (for the sweep's
    /// identity): the kind and its options, the parameters with their
    /// ranges and scales, but not the size where a bigger design keeps the
    /// smaller one's rows (the samples of a Sobol' or random design, the
    /// trajectories of a Morris one), so that it can be extended in its
    /// folder like a grid axis.
    pub fn identity_text(&self) -> String {
        let kind = match self.spec.kind {
            Kind::Sobol { second_order, scramble, .. } => {
                format!("sobol second_order={second_order} scramble={scramble}")
            }
            Kind::Morris { levels, .. } => format!("morris levels={levels}"),
            Kind::Lhs { samples } => format!("lhs samples={samples}"),
            Kind::Random { .. } => "random".to_string(),
        };
        let params: Vec<String> = (self.spec.problem.parameters.iter())
            .map(|p| {
                let range = [p.lo, p.hi].map(|x| canonical_text(&toml::Value::Float(x)));
                format!("{}=[{}, {}] {:?}", p.name, range[0], range[1], p.scale)
            })
            .collect();
        format!("design {kind}\n{}", params.join("\n"))
    }

    /// The design for `plan`'s text and JSON: its kind, size and parameters.
    pub fn describe_json(&self) -> serde_json::Value {
        let params: Vec<serde_json::Value> = (self.spec.problem.parameters.iter().enumerate())
            .map(|(j, p)| {
                let scale = if p.scale == Scale::Log { "log" } else { "linear" };
                serde_json::json!({ "path": p.name, "range": [p.lo, p.hi], "scale": scale, "integer": self.integer[j] })
            })
            .collect();
        let mut v = serde_json::json!({ "kind": self.spec.kind.name(), "rows": self.rows(), "parameters": params });
        let options = match self.spec.kind {
            Kind::Sobol { samples, second_order, scramble } => {
                serde_json::json!({ "samples": samples, "second_order": second_order, "scramble": scramble })
            }
            Kind::Morris { trajectories, levels } => {
                serde_json::json!({ "trajectories": trajectories, "levels": levels })
            }
            Kind::Lhs { samples } | Kind::Random { samples } => serde_json::json!({ "samples": samples }),
        };
        if let (Some(v), serde_json::Value::Object(o)) = (v.as_object_mut(), options) {
            v.extend(o);
        }
        v
    }
}
