//! The learner's windowed least squares (MODEL.md §5 item 9) kept up to
//! date as the window slides: one row enters, one leaves, and a triangular
//! factor follows in O(k^2) instead of a QR from scratch in O(N k^2).
//!
//! DOC-PLACEHOLDER

use std::collections::VecDeque;

use super::lsq::{MAX_COLS, OUTPUTS, Row};

/// Columns of the factor: the intercept, then up to [`MAX_COLS`] regressors.
const MAX_K: usize = MAX_COLS + 1;
/// Width of `[R | Z]`.
const WIDTH: usize = MAX_K + OUTPUTS;

/// Slides between two rebuilds of the factor from the window's rows: bounds
/// the rounding error the downdates accumulate.
pub const REFRESH_SLIDES: usize = 30;
/// A leaving row is downdated only while `alpha^2 = 1 - h` (`h` its leverage
/// in the window) is at least this; a row the fit leans on more is removed
/// by a rebuild (the downdate's error grows like `1 / alpha^2`).
pub const MIN_DOWNDATE_ALPHA2: f64 = 0.1;
/// An updated factor whose scaled `|R_kk|` (the distance of regressor `k`
/// from the span of the others, as in the direct QR's rank test) falls
/// below this is rebuilt before it is used.
pub const UPDATED_TRUST: f64 = 1e-3;
/// A freshly built factor below this defers to the direct QR, which then
/// decides on rank deficiency at [`super::lsq::RANK_TOLERANCE`] as always.
pub const FRESH_TRUST: f64 = 1e-6;

/// Coefficients of the regressors (intercept excluded) for each output, and
/// each output's residual sum of squares.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub beta: [[f64; OUTPUTS]; MAX_COLS],
    pub ss: [f64; OUTPUTS],
}

/// Whether the factor holds the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    /// It does, `slides` slides after its last rebuild.
    Current { slides: usize },
    /// It must be rebuilt before use: never built, a downdate refused, or
    /// [`REFRESH_SLIDES`] reached.
    Stale,
    /// The last rebuild found the window too close to rank deficiency: the
    /// direct QR serves the fits for this many more slides.
    Deferring { slides: usize },
}

/// `R` (`k x k`, upper triangular) and `Z = Q^T (Y - y0)` (`k x 5`) of the
/// regressors `[1, x - x0]` (intercept first) over the window, row-major in
/// one array, with `ss` the residual sums of squares of the outputs.
///
/// The shift `x0` (the window's mean at the last rebuild) keeps the
/// parameter columns (about 0.3 +- 2e-4) from being nearly collinear with
/// the intercept; the intercept first makes `R[1.., 1..]` the factor of the
/// centred regressors, so the solution and the rank test never read row 0.
#[derive(Debug, Clone)]
pub struct UpdatingFactor {
    k: usize,
    t: [[f64; WIDTH]; MAX_K],
    ss: [f64; OUTPUTS],
    x0: [f64; MAX_COLS],
    y0: [f64; OUTPUTS],
    status: Status,
}

impl UpdatingFactor {
    /// A factor for `regressors` columns besides the intercept.
    pub fn new(regressors: usize) -> Self {
        assert!(regressors <= MAX_COLS);
        UpdatingFactor {
            k: regressors + 1,
            t: [[0.0; WIDTH]; MAX_K],
            ss: [0.0; OUTPUTS],
            x0: [0.0; MAX_COLS],
            y0: [0.0; OUTPUTS],
            status: Status::Stale,
        }
    }

    /// The window moved: `entering` was pushed and `leaving` (if any)
    /// dropped.
    pub fn slide(&mut self, entering: &Row, leaving: Option<&Row>) {
        self.status = match self.status {
            Status::Current { slides } => {
                self.add(entering);
                let removed = leaving.is_none_or(|row| self.remove(row));
                if removed && slides + 1 < REFRESH_SLIDES { Status::Current { slides: slides + 1 } } else { Status::Stale }
            }
            Status::Stale | Status::Deferring { slides: 0 } => Status::Stale,
            Status::Deferring { slides } => Status::Deferring { slides: slides - 1 },
        };
    }

    /// The least-squares solution over `rows` (the window this factor
    /// follows), or `None` where the direct QR must decide: the window is
    /// within [`FRESH_TRUST`] of rank deficiency (or not finite).
    pub fn solve(&mut self, rows: &VecDeque<Row>) -> Option<Solution> {
        match self.status {
            Status::Deferring { .. } => return None,
            Status::Current { .. } => {
                if let Some(s) = self.solution(UPDATED_TRUST) {
                    return Some(s);
                }
            }
            Status::Stale => {}
        }
        self.rebuild(rows);
        let s = self.solution(FRESH_TRUST);
        if s.is_none() {
            self.status = Status::Deferring { slides: REFRESH_SLIDES };
        }
        s
    }

    /// The factor of `rows` from scratch, shifted by their mean.
    fn rebuild(&mut self, rows: &VecDeque<Row>) {
        let m = self.k - 1;
        let inv = 1.0 / rows.len() as f64;
        self.x0 = [0.0; MAX_COLS];
        self.y0 = [0.0; OUTPUTS];
        for (x, y) in rows {
            self.x0[..m].iter_mut().zip(x).for_each(|(s, v)| *s += v);
            self.y0.iter_mut().zip(y).for_each(|(s, v)| *s += v);
        }
        self.x0.iter_mut().chain(self.y0.iter_mut()).for_each(|s| *s *= inv);
        self.t = [[0.0; WIDTH]; MAX_K];
        self.ss = [0.0; OUTPUTS];
        rows.iter().for_each(|row| self.add(row));
        self.status = Status::Current { slides: 0 };
    }

    /// `[1, x - x0, y - y0]`, the row as the factor sees it.
    fn shifted(&self, (x, y): &Row) -> [f64; WIDTH] {
        let k = self.k;
        let mut v = [0.0; WIDTH];
        v[0] = 1.0;
        for ((v, x), x0) in v[1..k].iter_mut().zip(x).zip(&self.x0) {
            *v = x - x0;
        }
        for ((v, y), y0) in v[k..k + OUTPUTS].iter_mut().zip(y).zip(&self.y0) {
            *v = y - y0;
        }
        v
    }

    /// Adds a row: Givens rotations of it into `[R | Z]`; what remains of
    /// its outputs is their residual.
    fn add(&mut self, row: &Row) {
        let (k, w) = (self.k, self.k + OUTPUTS);
        let mut v = self.shifted(row);
        for i in 0..k {
            let (a, b) = (self.t[i][i], v[i]);
            if b == 0.0 {
                continue;
            }
            let h = (a * a + b * b).sqrt();
            let (c, s) = (a / h, b / h);
            self.t[i][i] = h;
            for (r, x) in self.t[i][i + 1..w].iter_mut().zip(&mut v[i + 1..w]) {
                let rotated = c * *r + s * *x;
                *x = c * *x - s * *r;
                *r = rotated;
            }
        }
        for (ss, e) in self.ss.iter_mut().zip(&v[k..w]) {
            *ss += e * e;
        }
    }

    /// Removes a row (LINPACK `dchdd`: Saunders' downdate of `R`, the
    /// outputs through its mixed recurrence). Refuses, leaving the factor
    /// to be rebuilt, when the row's leverage is too high (see
    /// [`MIN_DOWNDATE_ALPHA2`]) or a residual would turn negative.
    fn remove(&mut self, row: &Row) -> bool {
        let k = self.k;
        let v = self.shifted(row);
        // a = R^-T [1, x - x0].
        let mut a = [0.0; MAX_K];
        a[..k].copy_from_slice(&v[..k]);
        for i in 0..k {
            a[i] /= self.t[i][i];
            let ai = a[i];
            for (aj, r) in a[i + 1..k].iter_mut().zip(&self.t[i][i + 1..k]) {
                *aj -= r * ai;
            }
        }
        let alpha2 = 1.0 - a[..k].iter().map(|x| x * x).sum::<f64>();
        if !(alpha2 >= MIN_DOWNDATE_ALPHA2) {
            return false;
        }
        // Rotations taking (a, alpha) to (0, 1), last component first.
        let (mut c, mut s) = ([0.0; MAX_K], [0.0; MAX_K]);
        let mut alpha = alpha2.sqrt();
        for i in (0..k).rev() {
            let h = (alpha * alpha + a[i] * a[i]).sqrt();
            c[i] = alpha / h;
            s[i] = a[i] / h;
            alpha = h;
        }
        // Applied to [R; 0] they give [R_new; x^T]: the row comes out.
        let mut out = [0.0; MAX_K];
        for i in (0..k).rev() {
            let (ci, si) = (c[i], s[i]);
            for (o, r) in out[i..k].iter_mut().zip(&mut self.t[i][i..k]) {
                let rotated = ci * *o + si * *r;
                *r = ci * *r - si * *o;
                *o = rotated;
            }
        }
        // Z: [Z_new; y^T] = U [Z; zeta^T], solved row by row.
        let mut zeta = [0.0; OUTPUTS];
        zeta.copy_from_slice(&v[k..k + OUTPUTS]);
        for i in 0..k {
            let (ci, si) = (c[i], s[i]);
            for (z, e) in self.t[i][k..k + OUTPUTS].iter_mut().zip(&mut zeta) {
                *z = (*z - si * *e) / ci;
                *e = ci * *e - si * *z;
            }
        }
        let mut ok = true;
        for (ss, e) in self.ss.iter_mut().zip(&zeta) {
            *ss -= e * e;
            ok &= *ss >= 0.0;
        }
        ok
    }

    /// The solution, when every regressor is at least `trust` (relative to
    /// its centred norm) away from the span of those before it.
    fn solution(&self, trust: f64) -> Option<Solution> {
        let k = self.k;
        let t = &self.t;
        for j in 1..k {
            let norm2: f64 = (1..=j).map(|i| t[i][j] * t[i][j]).sum();
            let d2 = t[j][j] * t[j][j];
            if !(norm2 > 0.0 && norm2.is_finite() && d2 >= trust * trust * norm2) {
                return None;
            }
        }
        let mut beta = [[0.0; OUTPUTS]; MAX_COLS];
        for i in (1..k).rev() {
            let mut b = [0.0; OUTPUTS];
            b.copy_from_slice(&t[i][k..k + OUTPUTS]);
            for j in i + 1..k {
                let r = t[i][j];
                b.iter_mut().zip(&beta[j - 1]).for_each(|(b, x)| *b -= r * x);
            }
            let inv = 1.0 / t[i][i];
            b.iter_mut().for_each(|b| *b *= inv);
            beta[i - 1] = b;
        }
        Some(Solution { beta, ss: self.ss })
    }
}
