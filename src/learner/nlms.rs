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
//!
//! The regressors are not white: the swing foot's speed follows the body's
//! almost exactly, and in the split the weakest direction of their
//! correlation, `theta_dot - v_swing`, has an eigenvalue near 1e-4. Along a
//! direction of eigenvalue `l_k` the diagonal step corrects the error by
//! about `mu l_k / 12` per stride, some 3e5 strides there, so the fitted
//! `A` drifts along it unchecked (docs/model.md §5.9).
//! `learner.nlms_preconditioner = "covariance"` scales the step by the
//! inverse of the whole weighted covariance instead,
//! `theta += mu C^-1 x e^T / (x^T C^-1 x)`, solved by the Cholesky factor
//! of RLS ([`factor`]): every direction then converges at the white rate.
//! It takes no step while that factor is rank-deficient (the first 12
//! strides), and the fit reports the factor's failure.

use super::NlmsPreconditioner;
use super::lsq::{FitFailure, LinearModel, MAX_EXTRA, REGRESSORS};
use super::rls::{Coefficients, MAX_COLS, Moments, OUTPUTS, Residuals, factor, linear_model, row};

/// The normalised LMS filter of step `mu` (docs/model.md §5.9).
#[derive(Debug, Clone)]
pub struct Nlms {
    step: f64,
    preconditioner: NlmsPreconditioner,
    /// With the covariance preconditioner, why the last stride's factor
    /// failed, if it did.
    unresolved: Option<FitFailure>,
    extra: usize,
    moments: Moments,
    residuals: Residuals,
    theta: Coefficients,
}

impl Nlms {
    /// Step `mu` in (0, 2), forgetting `lambda` of the means and variances
    /// in (0, 1], `extra` exogenous inputs (at most [`MAX_EXTRA`]).
    pub fn new(step: f64, forgetting: f64, extra: usize) -> Self {
        Nlms::with_preconditioner(step, forgetting, extra, NlmsPreconditioner::Diagonal)
    }

    /// The filter with the step scaled by `preconditioner`.
    pub fn with_preconditioner(step: f64, forgetting: f64, extra: usize, preconditioner: NlmsPreconditioner) -> Self {
        assert!(extra <= MAX_EXTRA);
        Nlms {
            step,
            preconditioner,
            unresolved: None,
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
        let dx = match self.preconditioner {
            NlmsPreconditioner::Diagonal => std::array::from_fn(|j| {
                let var = if j < n { m.sxx[j][j] / m.weight } else { 0.0 };
                if var > 0.0 { xc[j] / var } else { 0.0 }
            }),
            NlmsPreconditioner::Covariance => match factor(m) {
                Ok(f) => {
                    self.unresolved = None;
                    f.solve(&xc)
                }
                Err(failure) => {
                    self.unresolved = Some(failure);
                    [0.0; MAX_COLS]
                }
            },
        };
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
        if let Some(failure) = self.unresolved {
            return Err(failure);
        }
        Ok(linear_model(&self.theta, &self.residuals))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::rls::Rls;
    use crate::learner::rls::tests::{assert_recovers, drive, drive_with, known};

    /// [`drive`]'s known system with nearly collinear states, as the
    /// walker's body speed and swing-foot speed are: the fourth state is
    /// the first plus 1e-5 of noise.
    fn drive_collinear(strides: usize, push: impl FnMut(&[f64; 4], &[f64; 8], &[f64; 4], f64)) {
        drive_with(strides, 21, [0.1, 0.2, -0.1, 0.1], |s, n| s[3] = s[0] + 1e-5 * n(), push);
    }

    /// The error of the fitted state coefficients along `e1 - e4` and
    /// `e1 + e4` (the collinear pair's difference and sum), for every
    /// output: `A`'s rows and `F`.
    fn pair_errors(m: &LinearModel) -> (f64, f64) {
        let want = known();
        let (da, df) = (m.a - want.a, m.f - want.f);
        let rows = (0..4).map(|i| [da[(i, 0)], da[(i, 3)]]).chain([[df[0], df[3]]]);
        rows.fold((0.0f64, 0.0f64), |(diff, sum), [x1, x4]| (diff.max((x1 - x4).abs()), sum.max((x1 + x4).abs())))
    }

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

    #[test]
    fn the_diagonal_step_cannot_identify_a_collinear_pair_and_the_covariance_step_can() {
        // With the coefficients starting at 0 the initial errors along the
        // pair's difference and sum are the known system's own.
        let (diff0, sum0) = pair_errors(&linear_model(&[[0.0; OUTPUTS]; MAX_COLS], &Residuals::new(0.9)));
        let mut diagonal = Nlms::new(0.4, 1.0 - 1.0 / 30.0, 0);
        let mut covariance = Nlms::with_preconditioner(0.4, 1.0 - 1.0 / 30.0, 0, NlmsPreconditioner::Covariance);
        let mut rls = Rls::new(1.0 - 1.0 / 30.0, 0);
        drive_collinear(3000, |s, p, after, j| {
            diagonal.push_with(s, p, &[], after, j);
            covariance.push_with(s, p, &[], after, j);
            rls.push_with(s, p, &[], after, j);
        });
        // Per direction the diagonal step corrects about mu l_k / 12 per
        // stride: fast along the sum, hardly at all along the difference,
        // whose correlation eigenvalue is about 1e-4.
        let (diff, sum) = pair_errors(&diagonal.fit().unwrap());
        assert!(diff > 0.5 * diff0, "the difference's error fell from {diff0} to {diff}");
        assert!(sum < 0.01 * sum0, "the sum's error fell from {sum0} to only {sum}");
        // The covariance step converges along every direction, as RLS does.
        assert_recovers(&rls.fit().unwrap(), 1e-6);
        assert_recovers(&covariance.fit().unwrap(), 1e-6);
    }

    #[test]
    fn the_covariance_step_waits_for_a_full_rank_factor() {
        let mut nlms = Nlms::with_preconditioner(0.4, 1.0 - 1.0 / 30.0, 0, NlmsPreconditioner::Covariance);
        drive(12, 1, |s, p, after, j| nlms.push_with(s, p, &[], after, j));
        // Twelve centred strides span eleven directions: no step yet.
        assert_eq!(nlms.fit().unwrap_err(), FitFailure::RankDeficient { column: 11 });
        assert!(nlms.theta.iter().flatten().all(|t| *t == 0.0));
        drive(1, 2, |s, p, after, j| nlms.push_with(s, p, &[], after, j));
        assert!(nlms.fit().is_ok());
        assert!(nlms.theta.iter().flatten().any(|t| *t != 0.0));
    }

    #[test]
    fn the_covariance_step_recovers_a_known_linear_system() {
        let mut nlms = Nlms::with_preconditioner(0.4, 1.0 - 1.0 / 30.0, 0, NlmsPreconditioner::Covariance);
        drive(2000, 3, |s, p, after, j| nlms.push_with(s, p, &[], after, j));
        let m = nlms.fit().unwrap();
        assert_recovers(&m, 1e-6);
        assert!(m.cost_residual < 1e-8 && m.dynamics_residual < 1e-8, "{} {}", m.cost_residual, m.dynamics_residual);
    }
}
