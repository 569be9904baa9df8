//! Recursive least squares with a forgetting factor (docs/model.md §5.9),
//! the seed paper's first alternative to the reference's sliding window:
//! every stride the model is the least-squares fit of all strides so far,
//! stride `i` back weighted by `lambda^i`.
//!
//! The textbook form updates the inverse Gram matrix `P` with a rank-one
//! correction on the raw regressors `(s, p, 1)`. Here the parameter columns
//! vary by about 1e-4 around means of up to 0.33, nearly collinear with the
//! intercept (docs/model.md §5.7), and that form loses most of its digits.
//! So the recursion is kept on the exponentially weighted means and centred
//! cross-products instead (a weighted Welford update), and each stride
//! solves the centred, unit-scaled normal equations by a Cholesky
//! factorisation written out here: its pivots are the squared distances of
//! each column from the span of the ones before it (the `R_kk²` of the
//! window's QR), which gives the same kind of rank test with its column
//! index. The estimate is the one RLS with forgetting converges to, without
//! the textbook form's initial prior `P_0`.

#![allow(clippy::needless_range_loop, reason = "the moments are matrices indexed by row and column together")]

use nalgebra::{Matrix4, SMatrix};

use super::lsq::{FitFailure, LinearModel, MAX_EXTRA, REGRESSORS};

pub(crate) const MAX_COLS: usize = REGRESSORS + MAX_EXTRA;
pub(crate) const OUTPUTS: usize = 5;

/// Smallest Cholesky pivot of the unit-scaled Gram matrix accepted: a
/// column closer than `1e-6` (the pivot's square root) to the span of the
/// ones before it is rank-deficient. The normal equations resolve about
/// the square root of the machine precision, so this is looser than the
/// window's `RANK_TOLERANCE` on `|R_kk|`.
pub const GRAM_TOLERANCE: f64 = 1e-12;

/// Smallest standard deviation of a column, relative to its mean, that
/// counts as varying (the set-points vary by the exploration, about 1e-3
/// of their value).
pub const COLUMN_TOLERANCE: f64 = 1e-9;

/// Coefficients, regressor by output: `beta[j][c]`.
pub(crate) type Coefficients = [[f64; OUTPUTS]; MAX_COLS];

/// A stride's regressors `(s_i[2..5], p_i, extra)` and outputs
/// `(s_{i+1}[2..5], J_hat_i)` (docs/model.md §5 item 8).
pub(crate) fn row(
    before: &[f64; 4],
    p: &[f64; 8],
    extra: &[f64],
    count: usize,
    after: &[f64; 4],
    j_hat: f64,
) -> ([f64; MAX_COLS], [f64; OUTPUTS]) {
    let mut x = [0.0; MAX_COLS];
    x[..4].copy_from_slice(before);
    x[4..REGRESSORS].copy_from_slice(p);
    for (slot, v) in x[REGRESSORS..REGRESSORS + count].iter_mut().zip(extra) {
        *slot = *v;
    }
    (x, [after[0], after[1], after[2], after[3], j_hat])
}

/// The exponentially weighted means and centred cross-products of the
/// regressors and outputs: weight `lambda^age` per stride.
#[derive(Debug, Clone)]
pub(crate) struct Moments {
    pub forgetting: f64,
    pub cols: usize,
    /// `sum lambda^age`.
    pub weight: f64,
    /// Strides taken in.
    pub strides: usize,
    pub xm: [f64; MAX_COLS],
    pub ym: [f64; OUTPUTS],
    pub sxx: [[f64; MAX_COLS]; MAX_COLS],
    pub sxy: Coefficients,
}

impl Moments {
    pub fn new(forgetting: f64, cols: usize) -> Self {
        let (xm, ym, sxx, sxy) =
            ([0.0; MAX_COLS], [0.0; OUTPUTS], [[0.0; MAX_COLS]; MAX_COLS], [[0.0; OUTPUTS]; MAX_COLS]);
        Moments { forgetting, cols, weight: 0.0, strides: 0, xm, ym, sxx, sxy }
    }

    /// Ages every stride by one and adds this one with weight 1:
    /// `W' = lambda W + 1`, means move by `delta / W'`, and
    /// `S' = lambda S + (1 - 1/W') delta_x delta_y^T` with the deltas from
    /// the old means.
    pub fn push(&mut self, x: &[f64; MAX_COLS], y: &[f64; OUTPUTS]) {
        let (l, n) = (self.forgetting, self.cols);
        self.weight = l * self.weight + 1.0;
        self.strides += 1;
        let f = 1.0 - 1.0 / self.weight;
        let dx: [f64; MAX_COLS] = std::array::from_fn(|j| x[j] - self.xm[j]);
        let dy: [f64; OUTPUTS] = std::array::from_fn(|c| y[c] - self.ym[c]);
        for i in 0..n {
            for j in 0..n {
                self.sxx[i][j] = l * self.sxx[i][j] + f * dx[i] * dx[j];
            }
            for c in 0..OUTPUTS {
                self.sxy[i][c] = l * self.sxy[i][c] + f * dx[i] * dy[c];
            }
            self.xm[i] += dx[i] / self.weight;
        }
        for c in 0..OUTPUTS {
            self.ym[c] += dy[c] / self.weight;
        }
    }

    /// The outputs `beta` predicts for regressors `x`:
    /// `y_mean + beta^T (x - x_mean)`.
    pub fn predict(&self, beta: &Coefficients, x: &[f64; MAX_COLS]) -> [f64; OUTPUTS] {
        std::array::from_fn(|c| self.ym[c] + (0..self.cols).map(|j| beta[j][c] * (x[j] - self.xm[j])).sum::<f64>())
    }
}

/// The exponentially weighted root-mean-square of the a-priori prediction
/// errors, the cost's and the dynamics' (docs/model.md §5.9).
#[derive(Debug, Clone)]
pub(crate) struct Residuals {
    forgetting: f64,
    weight: f64,
    cost: f64,
    dynamics: f64,
}

impl Residuals {
    pub fn new(forgetting: f64) -> Self {
        Residuals { forgetting, weight: 0.0, cost: 0.0, dynamics: 0.0 }
    }

    pub fn add(&mut self, error: &[f64; OUTPUTS]) {
        let l = self.forgetting;
        self.weight = l * self.weight + 1.0;
        self.cost = l * self.cost + error[4] * error[4];
        self.dynamics = l * self.dynamics + error[..4].iter().map(|e| e * e).sum::<f64>();
    }

    /// `(cost, dynamics)`; 0 before the first prediction.
    pub fn rms(&self) -> (f64, f64) {
        if self.weight == 0.0 {
            return (0.0, 0.0);
        }
        ((self.cost / self.weight).sqrt(), (self.dynamics / (4.0 * self.weight)).sqrt())
    }
}

/// `A`, `B`, `F`, `H` from the coefficients (rows 0..4 the states, 4..12
/// the set-points; columns 0..4 the next states, 4 the cost).
pub(crate) fn linear_model(beta: &Coefficients, residuals: &Residuals) -> LinearModel {
    let (cost_residual, dynamics_residual) = residuals.rms();
    let a = Matrix4::from_fn(|i, j| beta[j][i]);
    let b = SMatrix::<f64, 4, 8>::from_fn(|i, k| beta[4 + k][i]);
    let f = SMatrix::<f64, 1, 4>::from_fn(|_, j| beta[j][4]);
    let h = SMatrix::<f64, 1, 8>::from_fn(|_, k| beta[4 + k][4]);
    LinearModel { a, b, f, h, cost_residual, dynamics_residual }
}

/// The Cholesky factor `L Lᵀ` of the centred Gram matrix `Sxx` on
/// unit-scaled columns (`D⁻¹ Sxx D⁻¹`, `D = diag(sqrt(Sxx_jj))`).
pub(crate) struct Factor {
    n: usize,
    scale: [f64; MAX_COLS],
    l: [[f64; MAX_COLS]; MAX_COLS],
}

/// Factors the moments' Gram matrix, with the rank test of
/// [`GRAM_TOLERANCE`] and [`COLUMN_TOLERANCE`].
pub(crate) fn factor(m: &Moments) -> Result<Factor, FitFailure> {
    let n = m.cols;
    // Centred, k strides span at most k - 1 directions: the k-th column on cannot be resolved.
    if m.strides <= n {
        return Err(FitFailure::RankDeficient { column: m.strides.saturating_sub(1) });
    }
    let mut scale = [0.0; MAX_COLS];
    for (j, s) in scale.iter_mut().enumerate().take(n) {
        let v = m.sxx[j][j];
        // A column that does not vary, up to the rounding of its running
        // mean (std below 1e-9 of its magnitude), cannot be resolved.
        let spread = (v / m.weight).sqrt();
        if !(v > 0.0 && v.is_finite()) || spread <= COLUMN_TOLERANCE * m.xm[j].abs() {
            return Err(FitFailure::RankDeficient { column: j });
        }
        *s = v.sqrt();
    }
    let g = |i: usize, j: usize| m.sxx[i][j] / (scale[i] * scale[j]);
    let mut l = [[0.0; MAX_COLS]; MAX_COLS];
    for j in 0..n {
        let pivot = g(j, j) - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        if !(pivot >= GRAM_TOLERANCE) {
            return Err(FitFailure::RankDeficient { column: j });
        }
        l[j][j] = pivot.sqrt();
        for i in j + 1..n {
            l[i][j] = (g(i, j) - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
        }
    }
    Ok(Factor { n, scale, l })
}

impl Factor {
    /// `Sxx⁻¹ b`: `L z = D⁻¹ b`, then `Lᵀ w = z`, then `D⁻¹ w`.
    pub fn solve(&self, b: &[f64; MAX_COLS]) -> [f64; MAX_COLS] {
        let (n, l, scale) = (self.n, &self.l, &self.scale);
        let mut z = [0.0; MAX_COLS];
        for i in 0..n {
            z[i] = (b[i] / scale[i] - (0..i).map(|k| l[i][k] * z[k]).sum::<f64>()) / l[i][i];
        }
        for i in (0..n).rev() {
            z[i] = (z[i] - (i + 1..n).map(|k| l[k][i] * z[k]).sum::<f64>()) / l[i][i];
        }
        for i in 0..n {
            z[i] /= scale[i];
        }
        z
    }
}

/// Solves the centred normal equations `Sxx beta = Sxy` on unit-scaled
/// columns by Cholesky, with the rank test of [`GRAM_TOLERANCE`].
pub(crate) fn solve(m: &Moments) -> Result<Coefficients, FitFailure> {
    let f = factor(m)?;
    let mut beta = [[0.0; OUTPUTS]; MAX_COLS];
    for c in 0..OUTPUTS {
        let column = f.solve(&std::array::from_fn(|i| m.sxy[i][c]));
        for i in 0..m.cols {
            beta[i][c] = column[i];
        }
    }
    Ok(beta)
}

/// Recursive least squares with forgetting `lambda` (docs/model.md §5.9).
#[derive(Debug, Clone)]
pub struct Rls {
    extra: usize,
    moments: Moments,
    residuals: Residuals,
    /// The last successful solution, for the a-priori errors.
    beta: Option<Coefficients>,
    /// This stride's solution, or why there is none.
    current: Result<Coefficients, FitFailure>,
}

impl Rls {
    /// Forgetting `lambda` in (0, 1]; `extra` exogenous inputs (at most
    /// [`MAX_EXTRA`]).
    pub fn new(forgetting: f64, extra: usize) -> Self {
        assert!(extra <= MAX_EXTRA);
        Rls {
            extra,
            moments: Moments::new(forgetting, REGRESSORS + extra),
            residuals: Residuals::new(forgetting),
            beta: None,
            current: Err(FitFailure::RankDeficient { column: 0 }),
        }
    }

    /// Adds stride `i`: its a-priori error under the last solution, then the
    /// moments, then this stride's solution.
    pub fn push_with(&mut self, before: &[f64; 4], p: &[f64; 8], extra: &[f64], after: &[f64; 4], j_hat: f64) {
        let (x, y) = row(before, p, extra, self.extra, after, j_hat);
        if let Some(beta) = &self.beta {
            let predicted = self.moments.predict(beta, &x);
            self.residuals.add(&std::array::from_fn(|c| y[c] - predicted[c]));
        }
        self.moments.push(&x, &y);
        self.current = solve(&self.moments);
        if let Ok(beta) = self.current {
            self.beta = Some(beta);
        }
    }

    /// The model of all strides so far, weighted by `lambda^age`.
    pub fn fit(&self) -> Result<LinearModel, FitFailure> {
        self.current.map(|beta| linear_model(&beta, &self.residuals))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use nalgebra::{SVector, Vector4};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    use super::*;
    use crate::learner::Window;

    /// A known linear system: `A, B, F, H`.
    pub fn known() -> LinearModel {
        let a = Matrix4::from_fn(|i, j| if i == j { 0.5 } else { 0.05 * (i as f64 - j as f64) });
        let b = SMatrix::<f64, 4, 8>::from_fn(|i, k| 0.1 * ((i + 2 * k) % 5) as f64 - 0.2);
        let f = SMatrix::<f64, 1, 4>::from_row_slice(&[0.3, -0.1, 0.2, 0.05]);
        let h = SMatrix::<f64, 1, 8>::from_row_slice(&[1.0, -2.0, 0.5, 0.0, 0.25, -0.75, 3.0, 0.1]);
        LinearModel { a, b, f, h, cost_residual: 0.0, dynamics_residual: 0.0 }
    }

    /// `strides` strides of the known system, exact outputs, with states
    /// that move on with noise and set-points explored around a drifting
    /// mean (as the learner's do), passed to `push`.
    pub fn drive(strides: usize, seed: u64, push: impl FnMut(&[f64; 4], &[f64; 8], &[f64; 4], f64)) {
        drive_with(strides, seed, [0.1, 0.2, -0.1, 0.3], |_, _| {}, push);
    }

    /// As [`drive`], from the state `start`, with `hook` given each next
    /// state (and the draws) to change before it is used.
    pub fn drive_with(
        strides: usize,
        seed: u64,
        start: [f64; 4],
        mut hook: impl FnMut(&mut [f64; 4], &mut dyn FnMut() -> f64),
        mut push: impl FnMut(&[f64; 4], &[f64; 8], &[f64; 4], f64),
    ) {
        let m = known();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut s = start;
        for i in 0..strides {
            let p: [f64; 8] = std::array::from_fn(|k| 0.3 + 1e-3 * k as f64 + 1e-6 * i as f64 + 2e-4 * n());
            let (sv, pv) = (Vector4::from_column_slice(&s), SVector::<f64, 8>::from_column_slice(&p));
            let next = m.a * sv + m.b * pv + Vector4::repeat(0.01);
            let j = (m.f * sv + m.h * pv)[0] + 0.05;
            push(&s, &p, &[next[0], next[1], next[2], next[3]], j);
            s = std::array::from_fn(|k| next[k] + 1e-3 * n());
            hook(&mut s, &mut n);
        }
    }

    pub fn assert_recovers(m: &LinearModel, tol: f64) {
        let want = known();
        assert!((m.a - want.a).abs().max() < tol, "A off by {}", (m.a - want.a).abs().max());
        assert!((m.b - want.b).abs().max() < tol, "B off by {}", (m.b - want.b).abs().max());
        assert!((m.f - want.f).abs().max() < tol, "F off by {}", (m.f - want.f).abs().max());
        assert!((m.h - want.h).abs().max() < tol, "H off by {}", (m.h - want.h).abs().max());
    }

    #[test]
    fn recovers_a_known_linear_system() {
        let mut rls = Rls::new(1.0 - 1.0 / 30.0, 0);
        drive(300, 3, |s, p, after, j| rls.push_with(s, p, &[], after, j));
        let m = rls.fit().unwrap();
        assert_recovers(&m, 1e-7);
        // Exact data: the a-priori errors vanish once the model is right.
        assert!(m.cost_residual < 1e-9 && m.dynamics_residual < 1e-9, "{} {}", m.cost_residual, m.dynamics_residual);
    }

    #[test]
    fn without_forgetting_it_is_the_window_over_all_strides() {
        // Noisy outputs: no exact model, so the two agree only if they
        // solve the same least squares.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut noise = move || -> f64 {
            let z: f64 = StandardNormal.sample(&mut rng);
            1e-3 * z
        };
        let (mut rls, mut window) = (Rls::new(1.0, 0), Window::new(40));
        drive(40, 5, |s, p, after, j| {
            let after = [after[0] + noise(), after[1] + noise(), after[2] + noise(), after[3] + noise()];
            let j = j + 1e-2 * noise();
            rls.push_with(s, p, &[], &after, j);
            window.push(s, p, &after, j);
        });
        let (r, w) = (rls.fit().unwrap(), window.fit().unwrap());
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6 * (1.0 + b.abs());
        assert!(r.a.iter().zip(w.a.iter()).all(|(a, b)| close(*a, *b)), "{} vs {}", r.a, w.a);
        assert!(r.b.iter().zip(w.b.iter()).all(|(a, b)| close(*a, *b)));
        assert!(r.f.iter().zip(w.f.iter()).all(|(a, b)| close(*a, *b)));
        assert!(r.h.iter().zip(w.h.iter()).all(|(a, b)| close(*a, *b)), "{} vs {}", r.h, w.h);
    }

    #[test]
    fn constant_parameters_are_rank_deficient() {
        let mut rls = Rls::new(0.97, 0);
        for i in 0..20 {
            let s = [0.3 + 0.01 * (i as f64).sin(), 0.01 * i as f64, (i as f64).cos(), 0.35 + 1e-3 * (i * i) as f64];
            rls.push_with(&s, &[0.33; 8], &[], &s, 0.05);
        }
        assert_eq!(rls.fit().unwrap_err(), FitFailure::RankDeficient { column: 4 });
        // Too few strides for 12 columns: the 13th regressor cannot be resolved.
        let mut rls = Rls::new(0.97, 0);
        drive(12, 1, |s, p, after, j| rls.push_with(s, p, &[], after, j));
        assert_eq!(rls.fit().unwrap_err(), FitFailure::RankDeficient { column: 11 });
    }
}
