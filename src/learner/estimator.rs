//! How the internal model is updated (docs/model.md §5.9): the reference's
//! sliding window, recursive least squares with forgetting, or the
//! normalised LMS filter, behind one interface for the learner.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::lsq::{FitFailure, LeastSquares, LinearModel, Window};
use super::nlms::Nlms;
use super::rls::Rls;

/// `learner.model_update` (docs/model.md §5.9): the window (the
/// reference), RLS or NLMS, by name (`"rls"`) in a configuration file, a
/// `--set` or a sweep axis, or by its numeric code (0, 1, 2), which the
/// configuration stores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModelUpdate {
    #[default]
    Window,
    Rls,
    Nlms,
}

const NAMES: [(ModelUpdate, &str); 3] =
    [(ModelUpdate::Window, "window"), (ModelUpdate::Rls, "rls"), (ModelUpdate::Nlms, "nlms")];

/// What `learner.model_update` accepts, for the error messages.
const VALID: &str = "0 or \"window\" (the sliding window), 1 or \"rls\", 2 or \"nlms\"";

impl ModelUpdate {
    /// The names, in the order of their codes.
    pub const NAMES: [&'static str; 3] = [NAMES[0].1, NAMES[1].1, NAMES[2].1];

    /// The setting's numeric code.
    pub fn code(self) -> u8 {
        NAMES.iter().position(|(m, _)| *m == self).expect("every variant is named") as u8
    }

    pub fn name(self) -> &'static str {
        NAMES[self.code() as usize].1
    }
}

impl Serialize for ModelUpdate {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(self.code())
    }
}

impl<'de> Deserialize<'de> for ModelUpdate {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NameOrCode { names: &NAMES, what: "model update", valid: VALID })
    }
}

/// `learner.nlms_preconditioner` (docs/model.md §5.9): how the NLMS step is
/// scaled, by the inverse of each column's weighted variance (`diagonal`,
/// the default) or by the inverse of the columns' whole weighted covariance
/// (`covariance`). Named or coded (0, 1) as [`ModelUpdate`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NlmsPreconditioner {
    #[default]
    Diagonal,
    Covariance,
}

const PRECONDITIONERS: [(NlmsPreconditioner, &str); 2] =
    [(NlmsPreconditioner::Diagonal, "diagonal"), (NlmsPreconditioner::Covariance, "covariance")];

/// What `learner.nlms_preconditioner` accepts, for the error messages.
const VALID_PRECONDITIONERS: &str = "0 or \"diagonal\" (the inverse variances), 1 or \"covariance\"";

impl NlmsPreconditioner {
    /// The names, in the order of their codes.
    pub const NAMES: [&'static str; 2] = [PRECONDITIONERS[0].1, PRECONDITIONERS[1].1];

    /// The setting's numeric code.
    pub fn code(self) -> u8 {
        PRECONDITIONERS.iter().position(|(m, _)| *m == self).expect("every variant is named") as u8
    }

    pub fn name(self) -> &'static str {
        PRECONDITIONERS[self.code() as usize].1
    }
}

impl Serialize for NlmsPreconditioner {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(self.code())
    }
}

impl<'de> Deserialize<'de> for NlmsPreconditioner {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let names = &PRECONDITIONERS;
        d.deserialize_any(NameOrCode { names, what: "NLMS preconditioner", valid: VALID_PRECONDITIONERS })
    }
}

/// Reads a setting whose value is one of `names`, by name or by its
/// position among them (its code).
struct NameOrCode<T: 'static> {
    names: &'static [(T, &'static str)],
    what: &'static str,
    valid: &'static str,
}

impl<T: Copy> serde::de::Visitor<'_> for NameOrCode<T> {
    type Value = T;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "a {}: {}", self.what, self.valid)
    }
    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<T, E> {
        let found = usize::try_from(v).ok().and_then(|i| self.names.get(i));
        found.map(|(m, _)| *m).ok_or_else(|| E::custom(format!("unknown {} {v}: expected {}", self.what, self.valid)))
    }
    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<T, E> {
        self.visit_i64(i64::try_from(v).unwrap_or(i64::MAX))
    }
    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<T, E> {
        let found = self.names.iter().find(|(_, n)| *n == v);
        found.map(|(m, _)| *m).ok_or_else(|| E::custom(format!("unknown {} `{v}`: expected {}", self.what, self.valid)))
    }
}

/// The learner's internal model as one of the three updates.
#[derive(Debug, Clone)]
pub enum InternalModel {
    Window(Window),
    Rls(Box<Rls>),
    Nlms(Box<Nlms>),
}

impl InternalModel {
    /// The model `update` with the window's `N`, RLS's forgetting `lambda`,
    /// the NLMS step `mu` and its preconditioner, `extra` exogenous inputs,
    /// and the window's solver.
    pub fn new(
        update: ModelUpdate,
        memory_length: usize,
        forgetting: f64,
        (nlms_step, preconditioner): (f64, NlmsPreconditioner),
        extra: usize,
        solver: LeastSquares,
    ) -> Self {
        match update {
            ModelUpdate::Window => InternalModel::Window(Window::with_solver(memory_length, extra, solver)),
            ModelUpdate::Rls => InternalModel::Rls(Box::new(Rls::new(forgetting, extra))),
            ModelUpdate::Nlms => {
                InternalModel::Nlms(Box::new(Nlms::with_preconditioner(nlms_step, forgetting, extra, preconditioner)))
            }
        }
    }

    /// Item 8: keep the stride (docs/model.md §5 item 8).
    pub fn push_with(&mut self, before: &[f64; 4], p: &[f64; 8], extra: &[f64], after: &[f64; 4], j_hat: f64) {
        match self {
            InternalModel::Window(w) => w.push_with(before, p, extra, after, j_hat),
            InternalModel::Rls(r) => r.push_with(before, p, extra, after, j_hat),
            InternalModel::Nlms(n) => n.push_with(before, p, extra, after, j_hat),
        }
    }

    /// Item 9: the current model (docs/model.md §5 item 9, §5.9).
    pub fn fit(&mut self) -> Result<LinearModel, FitFailure> {
        match self {
            InternalModel::Window(w) => w.fit(),
            InternalModel::Rls(r) => r.fit(),
            InternalModel::Nlms(n) => n.fit(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::rls::tests::{assert_recovers, drive};

    #[derive(Debug, Serialize, Deserialize)]
    struct S {
        m: ModelUpdate,
    }

    #[test]
    fn the_setting_is_a_code_and_reads_names_too() {
        assert_eq!(toml::to_string(&S { m: ModelUpdate::Nlms }).unwrap(), "m = 2\n");
        for (text, want) in [("0", ModelUpdate::Window), ("1", ModelUpdate::Rls), ("\"nlms\"", ModelUpdate::Nlms)] {
            assert_eq!(toml::from_str::<S>(&format!("m = {text}")).unwrap().m, want);
        }
        assert_eq!(ModelUpdate::Rls.name(), "rls");
        let e = toml::from_str::<S>("m = 3").unwrap_err();
        let valid = "0 or \"window\" (the sliding window), 1 or \"rls\", 2 or \"nlms\"";
        assert_eq!(e.message(), format!("unknown model update 3: expected {valid}"));
        let e = toml::from_str::<S>("m = \"kalman\"").unwrap_err();
        assert_eq!(e.message(), format!("unknown model update `kalman`: expected {valid}"));
        let e = toml::from_str::<S>("m = 1.5").unwrap_err();
        assert_eq!(e.message(), format!("invalid type: floating point `1.5`, expected a model update: {valid}"));
    }

    #[test]
    fn each_update_recovers_a_known_linear_system() {
        for (update, strides, tol) in
            [(ModelUpdate::Window, 40, 1e-8), (ModelUpdate::Rls, 300, 1e-7), (ModelUpdate::Nlms, 6000, 1e-6)]
        {
            let nlms = (0.4, NlmsPreconditioner::Diagonal);
            let mut m = InternalModel::new(update, 30, 1.0 - 1.0 / 30.0, nlms, 0, LeastSquares::Updating);
            drive(strides, 8, |s, p, after, j| m.push_with(s, p, &[], after, j));
            assert_recovers(&m.fit().unwrap(), tol);
        }
    }
}
