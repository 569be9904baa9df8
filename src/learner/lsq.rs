//! The learner's windowed least squares (MODEL.md §5 items 8–10): a linear
//! model of the body's stride-to-stride dynamics and of the measured cost,
//! over the last `N` strides, and the steady-state gradient derived from it.

use std::collections::VecDeque;

use nalgebra::{DMatrix, Matrix4, SMatrix, Vector4};

/// Number of regressors besides the intercept: `s[2..5]` (4) and `p` (8).
pub const REGRESSORS: usize = 12;
/// Columns of the full regression, intercept included (MODEL.md §5 item 9).
pub const COLUMNS: usize = REGRESSORS + 1;
/// Outputs: `s_{i+1}[2..5]` (4) and `J_hat` (1).
const OUTPUTS: usize = 5;

/// Relative size below which a column's distance from the span of the
/// others (its scaled `|R_kk|`) counts as rank deficiency.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// `A` (4 x 4), `B` (4 x 8), `F` (1 x 4), `H` (1 x 8) of MODEL.md §5 item 9:
/// `s_{i+1} ~ A s_i + B p_i + c`, `J_hat_i ~ F s_i + H p_i + d`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    pub a: Matrix4<f64>,
    pub b: SMatrix<f64, 4, 8>,
    pub f: SMatrix<f64, 1, 4>,
    pub h: SMatrix<f64, 1, 8>,
    /// Root-mean-square residual of the cost regression.
    pub cost_residual: f64,
    /// Root-mean-square residual of the dynamics regression (all 4 outputs).
    pub dynamics_residual: f64,
}

/// Why no model could be fitted from the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitFailure {
    /// The regressors are (numerically) linearly dependent: a column lies
    /// within [`RANK_TOLERANCE`] of the span of the others. Index of the
    /// first such regressor: 0..4 states `s[2..5]`, 4..12 parameters.
    RankDeficient { column: usize },
    /// `I - A` is singular: no steady state exists for the fitted dynamics.
    SingularDynamics,
}

impl std::fmt::Display for FitFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FitFailure::RankDeficient { column } => {
                let name = if *column < 4 {
                    format!("state s[{}]", column + 2)
                } else {
                    format!("p[{}]", column - 3)
                };
                write!(f, "rank-deficient regression ({name} is not resolved from the others)")
            }
            FitFailure::SingularDynamics => write!(f, "fitted dynamics have no steady state (I - A singular)"),
        }
    }
}

/// The last `N` strides: regressors `(s_i[2..5], p_i)` and outputs
/// `(s_{i+1}[2..5], J_hat_i)`.
#[derive(Debug, Clone)]
pub struct Window {
    capacity: usize,
    rows: VecDeque<([f64; REGRESSORS], [f64; OUTPUTS])>,
}

impl Window {
    /// A window of `capacity` strides (`N >= 13`).
    pub fn new(capacity: usize) -> Self {
        Window {
            capacity,
            rows: VecDeque::with_capacity(capacity + 1),
        }
    }

    /// Adds stride `i`, dropping the oldest beyond `N`.
    pub fn push(&mut self, before: &[f64; 4], p: &[f64; 8], after: &[f64; 4], j_hat: f64) {
        let mut x = [0.0; REGRESSORS];
        x[..4].copy_from_slice(before);
        x[4..].copy_from_slice(p);
        let y = [after[0], after[1], after[2], after[3], j_hat];
        self.rows.push_back((x, y));
        if self.rows.len() > self.capacity {
            self.rows.pop_front();
        }
    }

    pub fn is_full(&self) -> bool {
        self.rows.len() == self.capacity
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Least squares over the window with an intercept (MODEL.md §5 item 9).
    ///
    /// Solved by Householder QR (nalgebra) on the mean-centred regressors
    /// with unit-norm columns: the same solution as the reference's QR on
    /// the raw 13-column matrix, without the near-collinearity of the
    /// parameter columns with the intercept, and with a rank test on `R`.
    pub fn fit(&self) -> Result<LinearModel, FitFailure> {
        let n = self.rows.len();
        let mut xm = [0.0; REGRESSORS];
        let mut ym = [0.0; OUTPUTS];
        for (x, y) in &self.rows {
            for j in 0..REGRESSORS {
                xm[j] += x[j];
            }
            for k in 0..OUTPUTS {
                ym[k] += y[k];
            }
        }
        xm.iter_mut().for_each(|v| *v /= n as f64);
        ym.iter_mut().for_each(|v| *v /= n as f64);

        let mut x = DMatrix::<f64>::zeros(n, REGRESSORS);
        let mut y = DMatrix::<f64>::zeros(n, OUTPUTS);
        for (i, (xr, yr)) in self.rows.iter().enumerate() {
            for j in 0..REGRESSORS {
                x[(i, j)] = xr[j] - xm[j];
            }
            for k in 0..OUTPUTS {
                y[(i, k)] = yr[k] - ym[k];
            }
        }
        let mut scale = [0.0; REGRESSORS];
        for (j, s) in scale.iter_mut().enumerate() {
            let norm = x.column(j).norm();
            if !(norm > 0.0 && norm.is_finite()) {
                return Err(FitFailure::RankDeficient { column: j });
            }
            *s = norm;
            x.column_mut(j).scale_mut(1.0 / norm);
        }
        let qr = nalgebra::linalg::QR::new(x);
        let r = qr.r();
        for k in 0..REGRESSORS {
            if !(r[(k, k)].abs() >= RANK_TOLERANCE) {
                return Err(FitFailure::RankDeficient { column: k });
            }
        }
        qr.q_tr_mul(&mut y);
        // Back substitution R beta = (Q^T y)[..12].
        let mut beta = [[0.0; OUTPUTS]; REGRESSORS];
        for k in 0..OUTPUTS {
            for i in (0..REGRESSORS).rev() {
                let mut v = y[(i, k)];
                for j in i + 1..REGRESSORS {
                    v -= r[(i, j)] * beta[j][k];
                }
                beta[i][k] = v / r[(i, i)];
            }
        }
        for (j, row) in beta.iter_mut().enumerate() {
            row.iter_mut().for_each(|b| *b /= scale[j]);
        }
        let rms = |cols: std::ops::Range<usize>| {
            let mut ss = 0.0;
            let width = cols.len();
            for k in cols {
                for i in REGRESSORS..n {
                    ss += y[(i, k)] * y[(i, k)];
                }
            }
            (ss / (n * width) as f64).sqrt()
        };
        let a = Matrix4::from_fn(|i, j| beta[j][i]);
        let b = SMatrix::<f64, 4, 8>::from_fn(|i, k| beta[4 + k][i]);
        let f = SMatrix::<f64, 1, 4>::from_fn(|_, j| beta[j][4]);
        let h = SMatrix::<f64, 1, 8>::from_fn(|_, k| beta[4 + k][4]);
        Ok(LinearModel {
            a,
            b,
            f,
            h,
            cost_residual: rms(4..5),
            dynamics_residual: rms(0..4),
        })
    }
}

impl LinearModel {
    /// The steady-state cost gradient `g = (F (I - A)^-1 B + H)^T`
    /// (MODEL.md §5 item 10); without the internal model, `g = H^T`.
    pub fn gradient(&self, internal_model: bool) -> Result<[f64; 8], FitFailure> {
        let mut g = [0.0; 8];
        if internal_model {
            // z = (I - A)^-T F^T, so that F (I - A)^-1 B = z^T B.
            let m = (Matrix4::identity() - self.a).transpose();
            let z = m.lu().solve(&Vector4::new(self.f[0], self.f[1], self.f[2], self.f[3]));
            let z = z.ok_or(FitFailure::SingularDynamics)?;
            for (k, gk) in g.iter_mut().enumerate() {
                *gk = (0..4).map(|i| z[i] * self.b[(i, k)]).sum::<f64>() + self.h[k];
            }
        } else {
            g.copy_from_slice(self.h.as_slice());
        }
        if g.iter().all(|v| v.is_finite()) {
            Ok(g)
        } else {
            Err(FitFailure::SingularDynamics)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn recovers_a_known_linear_system() {
        // Known A, B, F, H, exact data (no noise): the fit must recover them.
        let a = Matrix4::from_fn(|i, j| if i == j { 0.5 } else { 0.05 * (i as f64 - j as f64) });
        let b = SMatrix::<f64, 4, 8>::from_fn(|i, k| 0.1 * ((i + 2 * k) % 5) as f64 - 0.2);
        let f = SMatrix::<f64, 1, 4>::from_row_slice(&[0.3, -0.1, 0.2, 0.05]);
        let h = SMatrix::<f64, 1, 8>::from_row_slice(&[1.0, -2.0, 0.5, 0.0, 0.25, -0.75, 3.0, 0.1]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut w = Window::new(30);
        let mut s = [0.1, 0.2, -0.1, 0.3];
        for _ in 0..40 {
            let p: [f64; 8] = std::array::from_fn(|k| 0.3 + 1e-3 * k as f64 + 2e-4 * n());
            let sv = nalgebra::Vector4::from_column_slice(&s);
            let pv = nalgebra::SVector::<f64, 8>::from_column_slice(&p);
            let next = a * sv + b * pv + Vector4::repeat(0.01);
            let j = (f * sv + h * pv)[0] + 0.05;
            let after = [
                next[0] + 1e-3 * n(),
                next[1] + 1e-3 * n(),
                next[2] + 1e-3 * n(),
                next[3] + 1e-3 * n(),
            ];
            // The exact outputs go into the window; the state moves on with noise so it is not collinear.
            w.push(&s, &p, &[next[0], next[1], next[2], next[3]], j);
            s = after;
        }
        let m = w.fit().unwrap();
        assert!((m.a - a).abs().max() < 1e-8, "{}", (m.a - a).abs().max());
        assert!((m.b - b).abs().max() < 1e-8);
        assert!((m.f - f).abs().max() < 1e-8);
        assert!((m.h - h).abs().max() < 1e-8);
        assert!(m.cost_residual < 1e-12 && m.dynamics_residual < 1e-12);
        // Gradient of the steady-state cost: (F (I - A)^-1 B + H)^T.
        let g = m.gradient(true).unwrap();
        let want = (f * (Matrix4::identity() - a).try_inverse().unwrap() * b + h).transpose();
        for k in 0..8 {
            assert!((g[k] - want[k]).abs() < 1e-7, "{k}: {} vs {}", g[k], want[k]);
        }
        let g0 = m.gradient(false).unwrap();
        assert_eq!(g0.as_slice(), m.h.as_slice());
    }

    #[test]
    fn constant_parameters_are_rank_deficient() {
        let mut w = Window::new(20);
        for i in 0..20 {
            let s = [
                0.3 + 0.01 * (i as f64).sin(),
                0.01 * i as f64,
                (i as f64).cos(),
                0.35 + 1e-3 * (i * i) as f64,
            ];
            w.push(&s, &[0.33; 8], &s, 0.05);
        }
        assert!(matches!(w.fit(), Err(FitFailure::RankDeficient { column: 4 })));
    }
}
