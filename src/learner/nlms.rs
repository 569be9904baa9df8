//! The normalised least-mean-squares filter (docs/model.md §5.9), the seed
//! paper's second alternative to the sliding window: one stochastic
//! gradient step on the stride's squared prediction error, normalised by
//! the regressor's size.
//!
//! On the raw regressors it could not learn the cost's dependence on `p`:
//! the set-points vary by about 2e-4, the states by about 1e-2, so the
//! normalisation by `|x|^2` leaves the set-point coefficients a step of
//! order `1e-4 mu` per stride. So the regressors are centred on the
//! exponentially weighted means of [`Moments`] (forgetting `lambda`) and the
//! step is preconditioned by the inverse of each column's weighted
//! variance `D = diag(1 / var_j)`:
//! `theta += mu D x e^T / (x^T D x)` with `x` and `e` centred. A column of
//! zero variance gets no step, and the fit calls it rank-deficient. The
//! coefficients are kept in the raw units, so a true linear system is a
//! fixed point whatever the variances are. With white regressors the error
//! shrinks by about `1 - mu (2 - mu) / 12` per stride: `mu = 0.4` has a
//! memory of about 30 strides, the window's `N`.

use super::lsq::{FitFailure, LinearModel, MAX_EXTRA, REGRESSORS};
use super::rls::{Coefficients, MAX_COLS, Moments, OUTPUTS, Residuals, linear_model, row};

/// The normalised LMS filter of step `mu` (docs/model.md §5.9).
#[derive(Debug, Clone)]
pub struct Nlms {
    step: f64,
    extra: usize,
    moments: Moments,
    residuals: Residuals,
    theta: Coefficients,
}

impl Nlms {
    /// Step `mu` in (0, 2), forgetting `lambda` of the means and variances
    /// in (0, 1], `extra` exogenous inputs (at most [`MAX_EXTRA`]).
    pub fn new(step: f64, forgetting: f64, extra: usize) -> Self {
        assert!(extra <= MAX_EXTRA);
        Nlms {
            step,
            extra,
            moments: Moments::new(forgetting, REGRESSORS + extra),
            residuals: Residuals::new(forgetting),
            theta: [[0.0; OUTPUTS]; MAX_COLS],
        }
    }

    /// Adds stride `i`: updates the means and variances, then takes one
    /// normalised step on its a-priori error (which the residuals record
    /// from the second stride on).
    pub fn push_with(&mut self, before: &[f64; 4], p: &[f64; 8], extra: &[f64], after: &[f64; 4], j_hat: f64) {
        let (x, y) = row(before, p, extra, self.extra, after, j_hat);
        self.moments.push(&x, &y);
        let m = &self.moments;
        let n = m.cols;
        let xc: [f64; MAX_COLS] = std::array::from_fn(|j| if j < n { x[j] - m.xm[j] } else { 0.0 });
        let predicted = m.predict(&self.theta, &x);
        let e: [f64; OUTPUTS] = std::array::from_fn(|c| y[c] - predicted[c]);
        if m.weight > 1.0 {
            self.residuals.add(&e);
        }
        let dx: [f64; MAX_COLS] = std::array::from_fn(|j| {
            let var = if j < n { m.sxx[j][j] / m.weight } else { 0.0 };
            if var > 0.0 { xc[j] / var } else { 0.0 }
        });
        let norm: f64 = (0..n).map(|j| dx[j] * xc[j]).sum();
        if norm > 0.0 && norm.is_finite() {
            for (row, &d) in self.theta.iter_mut().zip(&dx).take(n) {
                for (t, &ec) in row.iter_mut().zip(&e) {
                    *t += self.step * d * ec / norm;
                }
            }
        }
    }

    /// The current coefficients; a regressor that never varied is
    /// rank-deficient.
    pub fn fit(&self) -> Result<LinearModel, FitFailure> {
        if let Some(column) = (0..self.moments.cols).find(|&j| !(self.moments.sxx[j][j] > 0.0)) {
            return Err(FitFailure::RankDeficient { column });
        }
        Ok(linear_model(&self.theta, &self.residuals))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::rls::tests::{assert_recovers, drive};

    #[test]
    fn recovers_a_known_linear_system() {
        let mut nlms = Nlms::new(0.4, 1.0 - 1.0 / 30.0, 0);
        drive(200, 3, |s, p, after, j| nlms.push_with(s, p, &[], after, j));
        // Not yet converged after 200 strides...
        let early = nlms.fit().unwrap();
        assert!((early.h - crate::learner::rls::tests::known().h).abs().max() > 1e-6);
        drive(6000, 4, |s, p, after, j| nlms.push_with(s, p, &[], after, j));
        let m = nlms.fit().unwrap();
        assert_recovers(&m, 1e-6);
        assert!(m.cost_residual < 1e-8 && m.dynamics_residual < 1e-8, "{} {}", m.cost_residual, m.dynamics_residual);
    }

    #[test]
    fn a_constant_regressor_is_rank_deficient() {
        let mut nlms = Nlms::new(0.4, 0.97, 0);
        for i in 0..20 {
            let s = [0.3 + 0.01 * (i as f64).sin(), 0.01 * i as f64, (i as f64).cos(), 0.35];
            nlms.push_with(&s, &[0.33 + 1e-4 * (i as f64).cos(); 8], &[], &s, 0.05);
        }
        assert_eq!(nlms.fit().unwrap_err(), FitFailure::RankDeficient { column: 3 });
    }
}
