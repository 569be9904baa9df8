//! The learner's windowed least squares (docs/model.md §5 items 8–10): a linear
//! model of the body's stride-to-stride dynamics and of the measured cost,
//! over the last `N` strides, and the steady-state gradient derived from it.
//!
//! Two solvers give the same model: the direct QR of the whole window every
//! stride (the reference path) and a factor updated as the window slides
//! ([`super::updating`], the default); [`LeastSquares`] chooses, set by
//! `learner.direct_least_squares` (a boolean, not a string enum, because
//! `--set` and sweep axes take only numbers and booleans).
//!
//! # Chosen, and measured
//!
//! The updating path slides a QR factor (Givens rotations in, LINPACK
//! `dchdd` downdates out, a successor of updates only taking over every `N`
//! slides) and defers to the direct QR wherever the window is near rank
//! deficiency, so rank deficiency is detected and counted exactly as
//! before (why this over a Gram matrix: [`super::updating`]).
//!
//! Speed, criterion medians of one run (`cargo bench --bench model --
//! 'job/classic-split|lsq/'`) on the shared 2-core VM at a load of about
//! 21, so absolute times are 7-8x those of a quiet machine and only the
//! ratios carry over: one push and fit of a window of 30, direct 23.1 us,
//! updating 3.58 us (6.4x); the whole `classic-split` job (3950 strides),
//! direct 144.7 ms, updating 49.8 ms (2.9x). A quieter min-of-many timing
//! of push and fit gave direct 4.6-4.9 us, updating 0.92-0.95 us (5x).
//! On an idle machine (one run of `cargo bench --bench model`), the whole
//! job: direct 22.2 ms, updating 9.39 ms (2.4x; the walker, the noise and
//! the rest of the learner now take most of the time:
//! docs/guide/src/speed.md). With the release profile's LTO and the later bit-identical
//! changes, six runs in slower spells: updating 9.1 - 9.5 ms, direct
//! 26.6 - 29.7 ms (2.9 - 3.3x, where the build before gave 2.7 - 3.7x in
//! the same runs: the ratio follows the machine's spells as much as the
//! code).
//!
//! Accuracy: per fit, about 1e-13 relative to the direct QR (1e-10 at
//! worst, see [`super::updating`]); the golden case replays with the same
//! worst fractions of tolerance on either path (10.9 % at most, every
//! column within 0.1 % of the direct path's figure). A whole job's summary
//! is not the direct path's to 1e-9: the learner's closed loop amplifies
//! the rounding difference, as it amplifies one unit in the last place of
//! the initial `p`. Over `sweeps/quick.toml` (36 jobs) and 20 seeds of
//! `classic-split`, no fall, status or rank decision differs, and every
//! summary column differs between the paths by as much as between the
//! direct path and itself with `p0[0]` one ulp higher (for example
//! `washout.sla_late` 1.95e-1 against 2.15e-1, `split.sla_late` 1.8e-2
//! against 2.3e-2, `split.energy_reduction_rel` 7.3e-3 against 8.6e-3, the
//! largest relative differences in `quick`), with paired mean differences
//! at most 2.2 standard errors from zero (2.6 for the one-ulp nudge;
//! `examples/compare_least_squares.rs`).

use std::collections::VecDeque;

use nalgebra::{Matrix4, SMatrix, Vector4};

use super::updating::UpdatingFactor;

/// Number of regressors besides the intercept: `s[2..5]` (4) and `p` (8).
pub const REGRESSORS: usize = 12;
/// Optional extra inputs of the internal model (the pulse phase features of
/// the time-periodic exoskeleton), at most this many.
pub const MAX_EXTRA: usize = 2;
pub(crate) const MAX_COLS: usize = REGRESSORS + MAX_EXTRA;
/// Outputs: `s_{i+1}[2..5]` (4) and `J_hat` (1).
pub(crate) const OUTPUTS: usize = 5;

/// One stride in the window: regressors `(s_i[2..5], p_i, extra)` and
/// outputs `(s_{i+1}[2..5], J_hat_i)`.
pub(crate) type Row = ([f64; MAX_COLS], [f64; OUTPUTS]);

/// How the window's least squares is solved (docs/model.md §5 item 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeastSquares {
    /// A Householder QR of the whole window every fit: the reference path.
    Direct,
    /// A factor updated and downdated as the window slides, rebuilt now and
    /// then, with the direct QR wherever the window is near rank deficiency.
    Updating,
}

/// Relative size below which a column's distance from the span of the
/// others (its scaled `|R_kk|`) counts as rank deficiency.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// `A` (4 x 4), `B` (4 x 8), `F` (1 x 4), `H` (1 x 8) of docs/model.md §5 item 9:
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
    /// The finite-horizon gradient overflows: the fitted dynamics diverge
    /// over that many strides (docs/model.md §5.8).
    DivergingHorizon { horizon: usize },
}

impl std::fmt::Display for FitFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FitFailure::RankDeficient { column } => {
                let name = if *column < 4 { format!("state s[{}]", column + 2) } else { format!("p[{}]", column - 3) };
                write!(f, "rank-deficient regression ({name} is not resolved from the others)")
            }
            FitFailure::SingularDynamics => write!(f, "fitted dynamics have no steady state (I - A singular)"),
            FitFailure::DivergingHorizon { horizon } => {
                write!(f, "fitted dynamics diverge over the gradient horizon of {horizon} strides")
            }
        }
    }
}

/// The last `N` strides: regressors `(s_i[2..5], p_i)` and the extra
/// inputs, outputs `(s_{i+1}[2..5], J_hat_i)`, and the work space of their
/// fit.
#[derive(Debug, Clone)]
pub struct Window {
    capacity: usize,
    /// Regressors besides `(s, p)`: 0, or [`MAX_EXTRA`] with the phase input.
    extra: usize,
    rows: VecDeque<Row>,
    /// The direct QR's column-major `N x (12 + extra)` regressors and
    /// `N x 5` outputs, reused every fit.
    x: Vec<f64>,
    y: Vec<f64>,
    /// The sliding factor, with [`LeastSquares::Updating`].
    updating: Option<UpdatingFactor>,
    /// Which solver gave the last fit.
    solved_by: Option<LeastSquares>,
}

impl Window {
    /// A window of `capacity` strides (`N >= 13`).
    pub fn new(capacity: usize) -> Self {
        Window::with_extra(capacity, 0)
    }

    /// A window whose model also takes `extra` exogenous inputs (at most
    /// [`MAX_EXTRA`]; `N` must exceed `13 + extra`).
    pub fn with_extra(capacity: usize, extra: usize) -> Self {
        Window::with_solver(capacity, extra, LeastSquares::Updating)
    }

    /// [`Window::with_extra`] solved by `solver`.
    pub fn with_solver(capacity: usize, extra: usize, solver: LeastSquares) -> Self {
        assert!(extra <= MAX_EXTRA);
        Window {
            capacity,
            extra,
            rows: VecDeque::with_capacity(capacity + 1),
            x: vec![0.0; capacity * MAX_COLS],
            y: vec![0.0; capacity * OUTPUTS],
            updating: match solver {
                LeastSquares::Direct => None,
                LeastSquares::Updating => Some(UpdatingFactor::new(extra)),
            },
            solved_by: None,
        }
    }

    /// Adds stride `i`, dropping the oldest beyond `N` (a window without
    /// extra inputs).
    pub fn push(&mut self, before: &[f64; 4], p: &[f64; 8], after: &[f64; 4], j_hat: f64) {
        self.push_with(before, p, &[], after, j_hat);
    }

    /// [`Window::push`] with the extra inputs of this stride: `extra` holds
    /// the window's extra inputs (ignored beyond its count).
    pub fn push_with(&mut self, before: &[f64; 4], p: &[f64; 8], extra: &[f64], after: &[f64; 4], j_hat: f64) {
        let mut x = [0.0; MAX_COLS];
        x[..4].copy_from_slice(before);
        x[4..REGRESSORS].copy_from_slice(p);
        for (slot, v) in x[REGRESSORS..REGRESSORS + self.extra].iter_mut().zip(extra) {
            *slot = *v;
        }
        let y = [after[0], after[1], after[2], after[3], j_hat];
        self.rows.push_back((x, y));
        let leaving = if self.rows.len() > self.capacity { self.rows.pop_front() } else { None };
        if let Some(f) = self.updating.as_mut() {
            f.slide(&(x, y), leaving.as_ref(), self.rows.len());
        }
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Least squares over the window with an intercept (docs/model.md §5 item 9),
    /// by the window's [`LeastSquares`] solver.
    pub fn fit(&mut self) -> Result<LinearModel, FitFailure> {
        if let Some(f) = self.updating.as_mut()
            && let Some(s) = f.solve(&self.rows)
        {
            self.solved_by = Some(LeastSquares::Updating);
            return Ok(LinearModel::from_solution(&s.beta, &s.ss, self.rows.len()));
        }
        self.solved_by = Some(LeastSquares::Direct);
        self.fit_direct()
    }

    /// Which solver gave the last fit: with [`LeastSquares::Updating`], the
    /// direct QR wherever the window is near rank deficiency.
    pub fn solved_by(&self) -> Option<LeastSquares> {
        self.solved_by
    }

    /// [`Window::fit`] by the direct QR.
    ///
    /// Householder QR on the mean-centred regressors with unit-norm columns:
    /// the same solution as the reference's QR on the raw 13-column matrix
    /// (the intercept drops out of the centred problem), without the
    /// near-collinearity of the parameter columns with the intercept, and
    /// with a rank test on `R`. Written out here rather than through
    /// nalgebra's dynamic QR because it runs every stride: it works in place
    /// in buffers allocated once, with no heap traffic (the test checks it
    /// against nalgebra's QR).
    fn fit_direct(&mut self) -> Result<LinearModel, FitFailure> {
        let n = self.rows.len();
        let cols = REGRESSORS + self.extra;
        let mut xm = [0.0; MAX_COLS];
        let mut ym = [0.0; OUTPUTS];
        for (x, y) in &self.rows {
            for j in 0..cols {
                xm[j] += x[j];
            }
            for k in 0..OUTPUTS {
                ym[k] += y[k];
            }
        }
        xm.iter_mut().for_each(|v| *v /= n as f64);
        ym.iter_mut().for_each(|v| *v /= n as f64);
        let (x, y) = (&mut self.x[..n * cols], &mut self.y[..n * OUTPUTS]);
        for (i, (xr, yr)) in self.rows.iter().enumerate() {
            for j in 0..cols {
                x[j * n + i] = xr[j] - xm[j];
            }
            for k in 0..OUTPUTS {
                y[k * n + i] = yr[k] - ym[k];
            }
        }
        let mut scale = [0.0; MAX_COLS];
        for (j, s) in scale.iter_mut().enumerate().take(cols) {
            let col = &mut x[j * n..(j + 1) * n];
            let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                return Err(FitFailure::RankDeficient { column: j });
            }
            *s = norm;
            col.iter_mut().for_each(|v| *v /= norm);
        }
        // Householder QR: column k of x becomes R's column k (upper part).
        let mut diag = [0.0; MAX_COLS];
        for k in 0..cols {
            let (head, tail) = x.split_at_mut((k + 1) * n);
            let v = &mut head[k * n + k..(k + 1) * n];
            // |R_kk|: the distance of column k from the span of the columns before it.
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            if !(norm >= RANK_TOLERANCE) {
                return Err(FitFailure::RankDeficient { column: k });
            }
            let alpha = if v[0] > 0.0 { -norm } else { norm };
            v[0] -= alpha;
            let vtv = v.iter().map(|a| a * a).sum::<f64>();
            diag[k] = alpha;
            let reflect = |col: &mut [f64]| {
                let dot: f64 = v.iter().zip(col.iter()).map(|(a, b)| a * b).sum();
                let f = 2.0 * dot / vtv;
                col.iter_mut().zip(v.iter()).for_each(|(c, a)| *c -= f * a);
            };
            for j in (k + 1)..cols {
                reflect(&mut tail[(j - k - 1) * n + k..(j - k) * n]);
            }
            for c in 0..OUTPUTS {
                reflect(&mut y[c * n + k..(c + 1) * n]);
            }
        }
        let r = |i: usize, j: usize| if i == j { diag[i] } else { x[j * n + i] };
        // Back substitution R beta = (Q^T y)[..12].
        let mut beta = [[0.0; OUTPUTS]; MAX_COLS];
        for c in 0..OUTPUTS {
            for i in (0..cols).rev() {
                let tail: f64 = (i + 1..cols).map(|j| r(i, j) * beta[j][c]).sum();
                beta[i][c] = (y[c * n + i] - tail) / r(i, i);
            }
        }
        for (j, row) in beta.iter_mut().enumerate().take(cols) {
            row.iter_mut().for_each(|b| *b /= scale[j]);
        }
        // The rows of Q^T y below R hold the residuals.
        let ss: [f64; OUTPUTS] = std::array::from_fn(|c| y[c * n + cols..(c + 1) * n].iter().map(|v| v * v).sum());
        Ok(LinearModel::from_solution(&beta, &ss, n))
    }
}

impl LinearModel {
    /// The model from the coefficients `beta[regressor][output]` and the
    /// outputs' residual sums of squares over `n` strides.
    fn from_solution(beta: &[[f64; OUTPUTS]; MAX_COLS], ss: &[f64; OUTPUTS], n: usize) -> Self {
        let rms = |outputs: std::ops::Range<usize>| {
            let width = outputs.len();
            (ss[outputs].iter().sum::<f64>() / (n * width) as f64).sqrt()
        };
        let a = Matrix4::from_fn(|i, j| beta[j][i]);
        let b = SMatrix::<f64, 4, 8>::from_fn(|i, k| beta[4 + k][i]);
        let f = SMatrix::<f64, 1, 4>::from_fn(|_, j| beta[j][4]);
        let h = SMatrix::<f64, 1, 8>::from_fn(|_, k| beta[4 + k][4]);
        LinearModel { a, b, f, h, cost_residual: rms(4..5), dynamics_residual: rms(0..4) }
    }

    /// The steady-state cost gradient `g = (F (I - A)^-1 B + H)^T`
    /// (docs/model.md §5 item 10); without the internal model, `g = H^T`.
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
        if g.iter().all(|v| v.is_finite()) { Ok(g) } else { Err(FitFailure::SingularDynamics) }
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
            let after = [next[0] + 1e-3 * n(), next[1] + 1e-3 * n(), next[2] + 1e-3 * n(), next[3] + 1e-3 * n()];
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
    fn agrees_with_nalgebra_qr_on_noisy_data() {
        use nalgebra::DMatrix;
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut w = Window::new(30);
        let mut rows = Vec::new();
        for _ in 0..30 {
            let s = [0.33 + 0.01 * n(), 0.01 * n(), -0.1 + 0.02 * n(), 0.37 + 0.003 * n()];
            let p: [f64; 8] = std::array::from_fn(|k| 0.3 - 0.01 * k as f64 + 2e-4 * n());
            let after = [0.33 + 0.01 * n(), 0.01 * n(), -0.1 + 0.02 * n(), 0.37 + 0.003 * n()];
            let j = 0.05 + 1e-4 * n();
            w.push(&s, &p, &after, j);
            rows.push((s, p, after, j));
        }
        let m = w.fit().unwrap();
        // nalgebra's QR on the raw 13-column problem (intercept last).
        let x = DMatrix::from_fn(30, 13, |i, c| match c {
            0..=3 => rows[i].0[c],
            4..=11 => rows[i].1[c - 4],
            _ => 1.0,
        });
        let y = DMatrix::from_fn(30, 5, |i, c| if c < 4 { rows[i].2[c] } else { rows[i].3 });
        let qr = x.clone().qr();
        let mut qty = y.clone();
        qr.q_tr_mul(&mut qty);
        let r = qr.r();
        let sol = r.solve_upper_triangular(&qty.rows(0, 13).into_owned()).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                assert!((m.a[(i, j)] - sol[(j, i)]).abs() < 1e-9 * (1.0 + sol[(j, i)].abs()), "A {i}{j}");
            }
            for k in 0..8 {
                assert!((m.b[(i, k)] - sol[(4 + k, i)]).abs() < 1e-9 * (1.0 + sol[(4 + k, i)].abs()), "B {i}{k}");
            }
        }
        for k in 0..8 {
            assert!((m.h[k] - sol[(4 + k, 4)]).abs() < 1e-9 * (1.0 + sol[(4 + k, 4)].abs()), "H {k}");
        }
    }

    #[test]
    fn constant_parameters_are_rank_deficient() {
        let mut w = Window::new(20);
        for i in 0..20 {
            let s = [0.3 + 0.01 * (i as f64).sin(), 0.01 * i as f64, (i as f64).cos(), 0.35 + 1e-3 * (i * i) as f64];
            w.push(&s, &[0.33; 8], &s, 0.05);
        }
        assert!(matches!(w.fit(), Err(FitFailure::RankDeficient { column: 4 })));
    }
}
