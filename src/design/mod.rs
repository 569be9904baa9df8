//! Study designs beside the grid: points in the unit cube of the swept
//! parameters, laid out as SALib 1.6 lays them out, and mapped to each
//! parameter's range.
//!
//! - [`Saltelli`]: Saltelli's scheme over the Sobol' sequence ([`Sobol`]),
//!   for Sobol' indices: SALib's `sample.sobol.sample`.
//! - [`Morris`]: Morris trajectories for elementary effects: SALib's
//!   `sample.morris.sample` without optimal trajectory selection.
//! - [`Sample::latin`] and [`Sample::random`]: a Latin hypercube (SALib's
//!   `sample.latin.sample`) and independent uniform points.
//!
//! Every design is a [`Design`]: a number of rows, each a point in the unit
//! cube `[0, 1]^D` of the [`Problem`]'s `D` parameters, computed on demand by
//! row ([`Design::unit_row`]); [`Problem::scale_row`] maps a point to the
//! parameters' values. The seeded designs draw from ChaCha20 ([`draw`]).

pub mod draw;
mod morris;
mod saltelli;
mod sample;
pub mod sobol;
mod sobol_directions;
pub mod spec;

pub use morris::{MAX_LEVELS, MAX_TRAJECTORIES, Morris, Move, grid_jump};
pub use saltelli::{Role, Saltelli, block_len};
pub use sample::{MAX_SAMPLES, Sample};
pub use sobol::Sobol;
pub use spec::{DesignSpec, Kind};

/// What is wrong with a design or its `[design]` table: one variant per
/// cause. `Display` names the key (`design.samples`, ...) or value and what
/// would be valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("the Sobol' sequence has 1 to {} dimensions here, not {dims}", sobol::MAX_DIMS)]
    SobolDimensions { dims: usize },
    #[error("Sobol' point {index} is past the sequence's 2^30 points")]
    SobolIndex { index: u64 },
    #[error(
        "`design.parameters`: a Sobol' design of {parameters} parameters needs {} dimensions of the Sobol' \
         sequence, which has {} here: at most {} parameters", 2 * .parameters, sobol::MAX_DIMS, sobol::MAX_DIMS / 2
    )]
    TooManyParameters { parameters: usize },
    #[error(
        "`design.parameters` is empty: a design needs at least one parameter, e.g. \
         \"learner.learning_rate\" = {{ range = [1e-5, 1e-3], scale = \"log\" }}"
    )]
    NoParameters,
    #[error(
        "`design.samples` = {samples}: a Sobol' design needs a power of two (the sequence is balanced at powers of \
         two), e.g. {} or {}", prev_power_of_two(*.samples), .samples.next_power_of_two()
    )]
    SamplesNotPowerOfTwo { samples: u64 },
    #[error("`design.samples` = {samples}: must be at least {min} and at most {max}")]
    SamplesOutOfRange { samples: u64, min: u64, max: u64 },
    #[error(
        "`design.trajectories` = {trajectories}: must be at least 2 (sigma is a standard deviation over \
         trajectories) and at most {}",
        morris::MAX_TRAJECTORIES
    )]
    TrajectoriesOutOfRange { trajectories: u64 },
    #[error(
        "`design.levels` = {levels}: must be an even number from 2 to {} (the grid jump levels/(2(levels-1)) \
         pairs each level of the lower half with one of the upper half)",
        morris::MAX_LEVELS
    )]
    BadLevels { levels: u64 },
    #[error("`design.parameters.\"{parameter}\".range` = [{lo:?}, {hi:?}]: the bounds must be finite numbers")]
    RangeNotFinite { parameter: String, lo: f64, hi: f64 },
    #[error(
        "`design.parameters.\"{parameter}\".range` = [{lo:?}, {hi:?}] is empty: the upper bound must be above the lower"
    )]
    RangeEmpty { parameter: String, lo: f64, hi: f64 },
    #[error(
        "`design.parameters.\"{parameter}\".range` = [{lo:?}, {hi:?}] is reversed: give it as [{hi:?}, {lo:?}] \
         (lower bound first)"
    )]
    RangeReversed { parameter: String, lo: f64, hi: f64 },
    #[error(
        "`design.parameters.\"{parameter}\".range` = [{lo:?}, {hi:?}] with scale = \"log\": both bounds must be > 0 \
         (the range maps as lo*(hi/lo)^u)"
    )]
    LogRangeNotPositive { parameter: String, lo: f64, hi: f64 },
    #[error("`design.parameters.\"{parameter}\".scale` = {scale:?}: valid scales: linear, log")]
    UnknownScale { parameter: String, scale: String },
    #[error("`design.kind` = {kind:?}: unknown design; valid kinds: {}", Kind::NAMES.join(", "))]
    UnknownKind { kind: String },
    #[error("`design.{key}` is missing: {what}")]
    MissingKey { key: &'static str, what: &'static str },
    #[error("`design.{key}` = {value}: must be {expected}")]
    WrongType { key: String, value: String, expected: &'static str },
    #[error("`design.{key}`: not a key of a {kind} design; its keys: {}", .valid.join(", "))]
    UnknownKey { key: String, kind: &'static str, valid: &'static [&'static str] },
    #[error(
        "`design.parameters.\"{parameter}\"`: unknown key `{key}`; a parameter has `range = [lo, hi]` and \
         optionally `scale = \"linear\"` or `\"log\"`"
    )]
    UnknownParameterKey { parameter: String, key: String },
    #[error(
        "`design.parameters.\"{parameter}\"` is both a design parameter and swept in the grid; a design varies \
         it inside each grid cell: sweep it in one place"
    )]
    AlsoSwept { parameter: String },
}

/// The largest power of two at most `n` (`n >= 1`), for a suggestion.
fn prev_power_of_two(n: u64) -> u64 {
    if n <= 1 { 1 } else { 1 << (63 - n.leading_zeros()) }
}

/// How a parameter's range is covered: the unit-cube coordinate `u` maps
/// to the value `lo + u (hi - lo)` or `lo (hi/lo)^u`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// `u (hi - lo) + lo`, in SALib's arithmetic (`scale_samples`).
    #[default]
    Linear,
    /// `lo (hi/lo)^u`: uniform in the logarithm (SALib's `logunif`, up to
    /// the last bits of `pow`; see [`Problem::scale_row`]).
    Log,
}

impl Scale {
    /// The scale named `text` (`"linear"` or `"log"`).
    pub fn parse(parameter: &str, text: &str) -> Result<Scale, DesignError> {
        match text {
            "linear" => Ok(Scale::Linear),
            "log" => Ok(Scale::Log),
            _ => Err(DesignError::UnknownScale { parameter: parameter.to_string(), scale: text.to_string() }),
        }
    }
}

/// One parameter of a design: its name (the setting's dotted path), its
/// range and scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    pub scale: Scale,
}

impl Parameter {
    /// Checks the range: finite, `lo < hi`, and both `> 0` on a log scale.
    pub fn new(name: &str, lo: f64, hi: f64, scale: Scale) -> Result<Parameter, DesignError> {
        let parameter = name.to_string();
        if !lo.is_finite() || !hi.is_finite() {
            return Err(DesignError::RangeNotFinite { parameter, lo, hi });
        }
        if lo == hi {
            return Err(DesignError::RangeEmpty { parameter, lo, hi });
        }
        if lo > hi {
            return Err(DesignError::RangeReversed { parameter, lo, hi });
        }
        if scale == Scale::Log && !(lo > 0.0) {
            return Err(DesignError::LogRangeNotPositive { parameter, lo, hi });
        }
        Ok(Parameter { name: parameter, lo, hi, scale })
    }

    /// The value at unit-cube coordinate `u`.
    ///
    /// Linear: `u * (hi - lo) + lo`, the two roundings of SALib's
    /// `scale_samples`, so values equal SALib's to the bit. Log:
    /// `lo * (hi / lo)^u` with [`crate::math::powf`] (the portable `pow`,
    /// as every transcendental function of a job): SALib's `logunif` computes
    /// `exp(ln lo + u (ln hi - ln lo))` with the platform's functions, which
    /// agrees to a few ulps. Either way `u = 1` (a Morris level) may land an
    /// ulp off `hi`, as in SALib.
    pub fn value(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => u * (self.hi - self.lo) + self.lo,
            Scale::Log => self.lo * crate::math::powf(self.hi / self.lo, u),
        }
    }
}

/// The parameters of a design, in the order of the design's columns
/// (SALib's `problem`: `names` and `bounds`).
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub parameters: Vec<Parameter>,
}

impl Problem {
    /// A problem of at least one parameter.
    pub fn new(parameters: Vec<Parameter>) -> Result<Problem, DesignError> {
        if parameters.is_empty() {
            return Err(DesignError::NoParameters);
        }
        Ok(Problem { parameters })
    }

    /// How many parameters (`D`).
    pub fn len(&self) -> usize {
        self.parameters.len()
    }

    /// Never: a problem has at least one parameter.
    pub fn is_empty(&self) -> bool {
        self.parameters.is_empty()
    }

    /// The parameters' values at the unit-cube point `unit` into `out`.
    pub fn scale_row(&self, unit: &[f64], out: &mut [f64]) {
        for ((o, u), p) in out.iter_mut().zip(unit).zip(&self.parameters) {
            *o = p.value(*u);
        }
    }
}

/// A design: rows, each a point of the unit cube of its parameters.
pub trait Design {
    /// How many parameters (columns).
    fn parameters(&self) -> usize;
    /// How many rows (design points).
    fn rows(&self) -> usize;
    /// Row `row` (below [`Design::rows`]) into `out` (one coordinate per
    /// parameter).
    fn unit_row(&self, row: usize, out: &mut [f64]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_checked_with_messages_naming_the_key() {
        let e = |lo, hi, s| Parameter::new("learner.learning_rate", lo, hi, s).unwrap_err().to_string();
        assert_eq!(
            e(1e-3, 1e-5, Scale::Linear),
            "`design.parameters.\"learner.learning_rate\".range` = [0.001, 1e-5] is reversed: give it as \
             [1e-5, 0.001] (lower bound first)"
        );
        assert_eq!(
            e(0.5, 0.5, Scale::Linear),
            "`design.parameters.\"learner.learning_rate\".range` = [0.5, 0.5] is empty: the upper bound must be \
             above the lower"
        );
        assert_eq!(
            e(0.0, 1e-3, Scale::Log),
            "`design.parameters.\"learner.learning_rate\".range` = [0.0, 0.001] with scale = \"log\": both bounds \
             must be > 0 (the range maps as lo*(hi/lo)^u)"
        );
        assert_eq!(
            e(-1.0, 1e-3, Scale::Log),
            "`design.parameters.\"learner.learning_rate\".range` = [-1.0, 0.001] with scale = \"log\": both \
             bounds must be > 0 (the range maps as lo*(hi/lo)^u)"
        );
        assert_eq!(
            e(f64::NAN, 1.0, Scale::Linear),
            "`design.parameters.\"learner.learning_rate\".range` = [NaN, 1.0]: the bounds must be finite numbers"
        );
        assert!(Parameter::new("x", -1.0, 1.0, Scale::Linear).is_ok());
        assert_eq!(
            Scale::parse("x", "ln").unwrap_err().to_string(),
            "`design.parameters.\"x\".scale` = \"ln\": valid scales: linear, log"
        );
    }

    #[test]
    fn values_map_the_unit_interval_onto_the_range() {
        let lin = Parameter::new("a", -2.0, 6.0, Scale::Linear).unwrap();
        assert_eq!((lin.value(0.0), lin.value(0.5), lin.value(1.0)), (-2.0, 2.0, 6.0));
        let log = Parameter::new("b", 1e-5, 1e-3, Scale::Log).unwrap();
        assert_eq!(log.value(0.0), 1e-5);
        assert!((log.value(0.5) / 1e-4 - 1.0).abs() < 1e-15);
        assert!((log.value(1.0) / 1e-3 - 1.0).abs() < 1e-15);
        assert!(log.value(0.25) < log.value(0.75));
    }

    #[test]
    fn a_problem_needs_a_parameter() {
        assert_eq!(Problem::new(vec![]).unwrap_err(), DesignError::NoParameters);
    }

    #[test]
    fn suggested_powers_of_two_bracket_the_samples() {
        let e = DesignError::SamplesNotPowerOfTwo { samples: 1000 };
        assert_eq!(
            e.to_string(),
            "`design.samples` = 1000: a Sobol' design needs a power of two (the sequence is balanced at powers of \
             two), e.g. 512 or 1024"
        );
    }
}
