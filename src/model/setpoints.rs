//! The controller's set-points (docs/model.md §2): the five of each step,
//! the ten of a stride, and the eight the learner tunes.

use serde::{Deserialize, Serialize};

/// The eight learnable set-points `p` of docs/model.md §2, in the paper's
/// order: odd `theta_end_nom`, `ydot_nom`, `pushoff_nom`; even
/// `theta_end_nom`, `ydot_nom`, `pushoff_nom`, `y_nom`, `sumy_nom` (the odd
/// step's `y_nom` and `sumy_nom` are fixed at 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SetPoints(pub [f64; 8]);

impl std::ops::Deref for SetPoints {
    type Target = [f64; 8];
    fn deref(&self) -> &[f64; 8] {
        &self.0
    }
}

impl std::ops::DerefMut for SetPoints {
    fn deref_mut(&mut self) -> &mut [f64; 8] {
        &mut self.0
    }
}

impl SetPoints {
    /// Element-wise `f(k)` for each of the eight set-points.
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        SetPoints(std::array::from_fn(f))
    }
}

/// The reference's initial set-points: tied walking at speed 0.35
/// (docs/model.md §2).
pub const INITIAL_SET_POINTS: SetPoints = SetPoints([
    0.328_221_262_798_818,
    0.310_751_796_902_254,
    0.153_556_843_539_029,
    0.328_221_491_356_562,
    0.310_751_694_570_805,
    0.153_557_221_281_688,
    -0.000_000_038_953_735,
    -0.000_000_038_953_735,
]);

/// The five set-points of one step (docs/model.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepSetPoints {
    pub theta_end_nom: f64,
    pub ydot_nom: f64,
    pub pushoff_nom: f64,
    pub y_nom: f64,
    pub sumy_nom: f64,
}

/// The ten set-points of a stride: odd step, then even step (docs/model.md §2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrideSetPoints {
    pub odd: StepSetPoints,
    pub even: StepSetPoints,
}

impl From<&SetPoints> for StrideSetPoints {
    /// The stride from the learner's eight (the odd step's `y_nom` and
    /// `sumy_nom` are 0).
    fn from(p: &SetPoints) -> Self {
        StrideSetPoints {
            odd: StepSetPoints { theta_end_nom: p[0], ydot_nom: p[1], pushoff_nom: p[2], y_nom: 0.0, sumy_nom: 0.0 },
            even: StepSetPoints { theta_end_nom: p[3], ydot_nom: p[4], pushoff_nom: p[5], y_nom: p[6], sumy_nom: p[7] },
        }
    }
}

impl StrideSetPoints {
    /// From all ten numbers, odd step first (the golden stride map's `p1..p10`).
    pub fn from_ten(p: &[f64; 10]) -> Self {
        StrideSetPoints {
            odd: StepSetPoints { theta_end_nom: p[0], ydot_nom: p[1], pushoff_nom: p[2], y_nom: p[3], sumy_nom: p[4] },
            even: StepSetPoints { theta_end_nom: p[5], ydot_nom: p[6], pushoff_nom: p[7], y_nom: p[8], sumy_nom: p[9] },
        }
    }
}
