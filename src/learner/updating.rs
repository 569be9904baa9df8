//! The learner's windowed least squares (docs/model.md §5 item 9) kept up to
//! date as the window slides: one row enters, one leaves, and a triangular
//! factor follows in O(k^2) instead of a QR from scratch in O(N k^2).
//!
//! # What, and why
//!
//! The factor is `[R | Z]` of the shifted regressors `[1, x - x0]` and
//! outputs `y - y0` (`k = 13` columns, 15 with the phase input; 5 outputs).
//! A row enters by Givens rotations; a row leaves by LINPACK's `dchdd`
//! (Saunders' downdate, the outputs through its mixed recurrence), refused
//! when the row's leverage leaves `alpha^2 = 1 - h < 0.1`
//! ([`MIN_DOWNDATE_ALPHA2`]), where its error would grow like
//! `1 / alpha^2`. Downdates accumulate rounding, so a successor factor is
//! grown beside it by updates only, from the rows that entered since it
//! started; after `N` slides it holds exactly the window and replaces the
//! downdated one (no periodic rebuild burst: every stride costs two
//! updates and one downdate). The successor's shift `x0` is the current
//! window's mean (read off `R`'s row 0), which removes the near-collinearity
//! of `p` (about 0.3 +- 2e-4) with the intercept, as the direct QR's
//! centring does; moving a factor's shift afterwards is exact algebra but
//! measured 10x less accurate, and is not done.
//!
//! Not chosen (by argument, not measured here): the Gram matrix of shifted
//! data squares the window's condition number, so the direct QR's rank test
//! (a scaled `|R_kk|` of 1e-9) would become a pivot of 1e-18 of the Gram
//! matrix, below double precision, and the 1e-9 agreement asked for would
//! need frequent exact recomputation; hyperbolic rotations are `dchdd`'s
//! algebra with less control of the leverage. A sliding QR needs no
//! condition estimate beyond `R`'s diagonal.
//!
//! # Rank deficiency
//!
//! Decided by the direct QR exactly as before: a freshly built factor whose
//! scaled `|R_jj|` is below [`FRESH_TRUST`] (1e-6, a thousand times the
//! direct QR's [`super::lsq::RANK_TOLERANCE`]) defers every fit to the
//! direct QR until the next fresh factor; a downdated factor below
//! [`UPDATED_TRUST`] is rebuilt first. Non-finite strides defer too.
//!
//! # Measured
//!
//! Speed (criterion, `cargo bench --bench model`, one run, medians): see
//! the module doc of [`super::lsq`].
//!
//! Accuracy against the direct QR: on 11763 windows of 3 `classic-split`
//! runs, coefficients median 5.8e-14 relative (max 6.6e-10), gradient
//! median 3.1e-14 (max 5.7e-11); the unit tests below hold it to 1e-10 on
//! 4000-stride slides. Over a whole job the learner's closed loop
//! amplifies any difference, one unit in the last place of `p0` included,
//! about tenfold every 100-200 strides, so a job's summary metrics differ
//! from the direct path's by as much as they differ under a one-ulp change
//! of `p0`: two equally valid runs, not a loss of accuracy
//! (`examples/compare_least_squares.rs` measures both; figures in
//! [`super::lsq`]).

use std::collections::VecDeque;

use super::lsq::{MAX_COLS, MAX_EXTRA, OUTPUTS, REGRESSORS, Row};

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

/// The sliding factor of a window of `(s, p)` regressors, or of `(s, p)`
/// and the [`MAX_EXTRA`] phase inputs: sizes known at compile time, so that
/// the short loops of the rotations unroll.
#[derive(Debug, Clone)]
pub enum UpdatingFactor {
    Plain(Box<Factor<{ REGRESSORS + 1 }, { REGRESSORS + 1 + OUTPUTS }>>),
    Extra(Box<Factor<{ MAX_COLS + 1 }, { MAX_COLS + 1 + OUTPUTS }>>),
}

impl UpdatingFactor {
    /// A factor for `REGRESSORS + extra` columns besides the intercept.
    pub fn new(extra: usize) -> Self {
        match extra {
            0 => UpdatingFactor::Plain(Box::new(Factor::new())),
            MAX_EXTRA => UpdatingFactor::Extra(Box::new(Factor::new())),
            _ => panic!("a window has 0 or {MAX_EXTRA} extra inputs, not {extra}"),
        }
    }

    /// See [`Factor::slide`].
    pub fn slide(&mut self, entering: &Row, leaving: Option<&Row>, window: usize) {
        match self {
            UpdatingFactor::Plain(f) => f.slide(entering, leaving, window),
            UpdatingFactor::Extra(f) => f.slide(entering, leaving, window),
        }
    }

    /// See [`Factor::solve`].
    pub fn solve(&mut self, rows: &VecDeque<Row>) -> Option<&Solution> {
        match self {
            UpdatingFactor::Plain(f) => f.solve(rows),
            UpdatingFactor::Extra(f) => f.solve(rows),
        }
    }
}

/// What the current factor holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    /// The window's rows, added and never downdated since.
    Fresh,
    /// The window's rows, after downdates.
    Updated,
    /// Not the window: a downdate was refused; rebuilt at the next fit.
    Stale,
    /// The window, found too close to rank deficiency when fresh: the
    /// direct QR serves the fits until the next fresh factor.
    Unsure,
}

/// The window's factor, kept by updates and downdates, and its successor,
/// grown by updates only from the rows that entered since it started: once
/// it holds as many rows as the window, it is the window's factor afresh,
/// without the rounding error of any downdate, and the two swap.
#[derive(Debug, Clone)]
pub struct Factor<const K: usize, const W: usize> {
    current: Triangle<K, W>,
    status: Status,
    next: Triangle<K, W>,
    next_rows: usize,
    /// The last solution, kept here so that a fit copies none of its
    /// 600 bytes.
    solution: Solution,
}

impl<const K: usize, const W: usize> Factor<K, W> {
    fn new() -> Self {
        assert!(W == K + OUTPUTS && K <= MAX_COLS + 1);
        let solution = Solution { beta: [[0.0; OUTPUTS]; MAX_COLS], ss: [0.0; OUTPUTS] };
        Factor { current: Triangle::new(), status: Status::Stale, next: Triangle::new(), next_rows: 0, solution }
    }

    /// The window moved: `entering` was pushed, `leaving` (if any) dropped,
    /// and it now holds `window` rows.
    pub fn slide(&mut self, entering: &Row, leaving: Option<&Row>, window: usize) {
        if self.next_rows == 0 {
            let centre = match self.status {
                Status::Fresh | Status::Updated => self.current.mean(),
                Status::Stale | Status::Unsure => None,
            };
            self.next.start(centre.as_ref().unwrap_or(entering));
        }
        self.next_rows += 1;
        if matches!(self.status, Status::Fresh | Status::Updated) {
            Triangle::add_to_both(&mut self.current, &mut self.next, entering);
            let removed = leaving.is_none_or(|row| self.current.remove(row));
            self.status = if removed { Status::Updated } else { Status::Stale };
        } else {
            self.next.add(entering);
        }
        if self.next_rows == window {
            std::mem::swap(&mut self.current, &mut self.next);
            self.status = Status::Fresh;
            self.next_rows = 0;
        }
    }

    /// The least-squares solution over `rows` (the window this factor
    /// follows), or `None` where the direct QR must decide: the window is
    /// within [`FRESH_TRUST`] of rank deficiency (or not finite).
    pub fn solve(&mut self, rows: &VecDeque<Row>) -> Option<&Solution> {
        match self.status {
            Status::Unsure => return None,
            Status::Updated => {
                if self.current.solution(UPDATED_TRUST, &mut self.solution) {
                    return Some(&self.solution);
                }
                self.current.rebuild(rows);
            }
            Status::Stale => self.current.rebuild(rows),
            Status::Fresh => {}
        }
        let solved = self.current.solution(FRESH_TRUST, &mut self.solution);
        self.status = if solved { Status::Fresh } else { Status::Unsure };
        solved.then_some(&self.solution)
    }
}

/// `R` (`K x K`, upper triangular) and `Z = Q^T (Y - y0)` (`K x 5`) of the
/// regressors `[1, x - x0]` (intercept first) over some rows, row-major in
/// one `K x W` array (`W = K + 5`), with `ss` the residual sums of squares
/// of the outputs.
///
/// The shift `x0` (near the rows' mean) keeps the parameter columns (about
/// 0.3 +- 2e-4) from being nearly collinear with the intercept; the
/// intercept first makes `R[1.., 1..]` the factor of the centred
/// regressors, so the solution and the rank test never read row 0.
#[derive(Debug, Clone)]
struct Triangle<const K: usize, const W: usize> {
    t: [[f64; W]; K],
    ss: [f64; OUTPUTS],
    x0: [f64; MAX_COLS],
    y0: [f64; OUTPUTS],
}

impl<const K: usize, const W: usize> Triangle<K, W> {
    fn new() -> Self {
        Triangle { t: [[0.0; W]; K], ss: [0.0; OUTPUTS], x0: [0.0; MAX_COLS], y0: [0.0; OUTPUTS] }
    }

    /// Empty, shifted by `centre`.
    ///
    /// The shift is chosen once, before the first row: moving it later
    /// (`R_0j -= d R_00`) is exact algebra but measured 10x less accurate
    /// against the direct QR.
    fn start(&mut self, (x, y): &Row) {
        self.t = [[0.0; W]; K];
        self.ss = [0.0; OUTPUTS];
        self.x0 = *x;
        self.y0 = *y;
    }

    /// The factor of `rows` from scratch, shifted by their mean.
    fn rebuild(&mut self, rows: &VecDeque<Row>) {
        let inv = 1.0 / rows.len() as f64;
        let mut m = ([0.0; MAX_COLS], [0.0; OUTPUTS]);
        for (x, y) in rows {
            m.0.iter_mut().zip(x).for_each(|(s, v)| *s += v);
            m.1.iter_mut().zip(y).for_each(|(s, v)| *s += v);
        }
        m.0.iter_mut().chain(m.1.iter_mut()).for_each(|s| *s *= inv);
        self.start(&m);
        rows.iter().for_each(|row| self.add(row));
    }

    /// The rows' mean, read off row 0: `R_0j` is `sqrt(n)` times the mean
    /// of column `j` less its shift.
    fn mean(&self) -> Option<Row> {
        let r00 = self.t[0][0];
        if !(r00 > 0.0) {
            return None;
        }
        let mut m = (self.x0, self.y0);
        for (x, r) in m.0[..K - 1].iter_mut().zip(&self.t[0][1..K]) {
            *x += r / r00;
        }
        for (y, r) in m.1.iter_mut().zip(&self.t[0][K..]) {
            *y += r / r00;
        }
        Some(m)
    }

    /// `[1, x - x0, y - y0]`, the row as the factor sees it.
    fn shifted(&self, (x, y): &Row) -> [f64; W] {
        let mut v = [0.0; W];
        v[0] = 1.0;
        for ((v, x), x0) in v[1..K].iter_mut().zip(x).zip(&self.x0) {
            *v = x - x0;
        }
        for ((v, y), y0) in v[K..].iter_mut().zip(y).zip(&self.y0) {
            *v = y - y0;
        }
        v
    }

    /// Adds a row: Givens rotations of it into `[R | Z]`; what remains of
    /// its outputs is their residual.
    fn add(&mut self, row: &Row) {
        let mut v = self.shifted(row);
        for i in 0..K {
            rotate_in(&mut self.t[i], &mut v, i);
        }
        self.add_residual(&v);
    }

    /// [`Triangle::add`] of the same row to two triangles, the rotations
    /// interleaved: each is a chain of square roots and divisions, and the
    /// two chains run side by side.
    fn add_to_both(one: &mut Self, two: &mut Self, row: &Row) {
        let (mut v1, mut v2) = (one.shifted(row), two.shifted(row));
        for i in 0..K {
            rotate_in(&mut one.t[i], &mut v1, i);
            rotate_in(&mut two.t[i], &mut v2, i);
        }
        one.add_residual(&v1);
        two.add_residual(&v2);
    }

    fn add_residual(&mut self, v: &[f64; W]) {
        for (ss, e) in self.ss.iter_mut().zip(&v[K..]) {
            *ss += e * e;
        }
    }

    /// Removes a row (LINPACK `dchdd`: Saunders' downdate of `R`, the
    /// outputs through its mixed recurrence). Refuses, leaving the factor
    /// to be rebuilt, when the row's leverage is too high (see
    /// [`MIN_DOWNDATE_ALPHA2`]) or a residual would turn negative.
    fn remove(&mut self, row: &Row) -> bool {
        let v = self.shifted(row);
        // a = R^-T [1, x - x0] (the divisions first, off the solve's chain).
        let inv_r: [f64; K] = std::array::from_fn(|i| 1.0 / self.t[i][i]);
        let mut a = [0.0; K];
        a.copy_from_slice(&v[..K]);
        for i in 0..K {
            a[i] *= inv_r[i];
            let ai = a[i];
            for (aj, r) in a[i + 1..].iter_mut().zip(&self.t[i][i + 1..K]) {
                *aj -= r * ai;
            }
        }
        // h_i^2 = 1 - sum_{j<i} a_j^2; h_K^2 = 1 - |a|^2 = alpha^2.
        let mut h = [0.0; K];
        let mut partial = 0.0f64;
        for (h, a) in h.iter_mut().zip(&a) {
            *h = (1.0 - partial).sqrt();
            partial += a * a;
        }
        let alpha2 = 1.0 - partial;
        if !(alpha2 >= MIN_DOWNDATE_ALPHA2) {
            return false;
        }
        // Rotation i takes (h_{i+1}, a_i) to (h_i, 0): c_i = h_{i+1} / h_i.
        let inv_h: [f64; K] = std::array::from_fn(|i| 1.0 / h[i]);
        let below = |i: usize| if i + 1 < K { h[i + 1] } else { alpha2.sqrt() };
        let c: [f64; K] = std::array::from_fn(|i| below(i) * inv_h[i]);
        let s: [f64; K] = std::array::from_fn(|i| a[i] * inv_h[i]);
        // Applied to [R; 0], last first, they give [R_new; x^T]. Over whole
        // rows: left of the diagonal both R and the row coming out are still
        // 0 (rotation i' touches columns from i' on), and the loops of fixed
        // length vectorize.
        let mut out = [0.0; K];
        for i in (0..K).rev() {
            let (ci, si) = (c[i], s[i]);
            for (o, r) in out.iter_mut().zip(&mut self.t[i][..K]) {
                let rotated = ci * *o + si * *r;
                *r = ci * *r - si * *o;
                *o = rotated;
            }
        }
        // Z: [Z_new; y^T] = U [Z; zeta^T], solved row by row. dchdd's
        // recurrence for zeta, unrolled: zeta_i = (y - sum_{j<i} a_j Z_j) / h_i
        // (a running sum, not a chain of rotations).
        let mut xi = [0.0; OUTPUTS];
        xi.copy_from_slice(&v[K..]);
        for i in 0..K {
            let (si, inv_h, inv_c, ai) = (s[i], inv_h[i], h[i] / below(i), a[i]);
            for (z, x) in self.t[i][K..].iter_mut().zip(&mut xi) {
                let zeta = *x * inv_h;
                *x -= ai * *z;
                *z = (*z - si * zeta) * inv_c;
            }
        }
        // The last zeta is the leaving row's residual over alpha: its share
        // of the residual sum of squares.
        let inv_alpha2 = 1.0 / alpha2;
        let mut ok = true;
        for (ss, x) in self.ss.iter_mut().zip(&xi) {
            *ss -= x * x * inv_alpha2;
            ok &= *ss >= 0.0;
        }
        ok
    }

    /// The solution, when every regressor is at least `trust` (relative to
    /// its centred norm) away from the span of those before it and every
    /// number is finite: written into `out` (its rows past `K - 1` are
    /// left as they are, 0), and `false` where there is none.
    fn solution(&self, trust: f64, out: &mut Solution) -> bool {
        let t = &self.t;
        for (j, row) in t.iter().enumerate().skip(1) {
            let norm2: f64 = t[1..=j].iter().map(|r| r[j] * r[j]).sum();
            let d2 = row[j] * row[j];
            if !(norm2 > 0.0 && norm2.is_finite() && d2 >= trust * trust * norm2) {
                return false;
            }
        }
        let beta = &mut out.beta;
        for i in (1..K).rev() {
            let mut b = [0.0; OUTPUTS];
            b.copy_from_slice(&t[i][K..]);
            // beta_{i+1}, the last found, last: the rest waits for it less.
            for (r, x) in t[i][i + 1..K].iter().zip(&beta[i..K - 1]).rev() {
                b.iter_mut().zip(x).for_each(|(b, x)| *b -= r * x);
            }
            let inv = 1.0 / t[i][i];
            b.iter_mut().for_each(|b| *b *= inv);
            beta[i - 1] = b;
        }
        // Outputs that are not finite (the regressors were tested above): a
        // NaN or infinity anywhere in an output's column of `Z` reaches its
        // first coefficient, the last one solved.
        out.ss = self.ss;
        beta[0].iter().chain(&self.ss).all(|v| v.is_finite())
    }
}

/// Rotates row `v` into row `i` of `[R | Z]`, zeroing `v[i]` (a Givens
/// rotation; none when `v[i]` is already 0).
#[inline(always)]
fn rotate_in<const W: usize>(r: &mut [f64; W], v: &mut [f64; W], i: usize) {
    let (a, b) = (r[i], v[i]);
    if b == 0.0 {
        return;
    }
    let h = (a * a + b * b).sqrt();
    let inv = 1.0 / h;
    let (c, s) = (a * inv, b * inv);
    r[i] = h;
    for (r, x) in r[i + 1..].iter_mut().zip(&mut v[i + 1..]) {
        let rotated = c * *r + s * *x;
        *x = c * *x - s * *r;
        *r = rotated;
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    use super::super::lsq::{FitFailure, LeastSquares, LinearModel, Window};

    /// Strides like the learner's: `p` drifts by steps up to the trust
    /// region (1.4e-4) and explores by 2e-4 around it, the states follow a
    /// stable linear map with a little curvature, `J_hat` a quadratic cost
    /// with 1e-4 multiplicative noise. `extra` phase inputs turn with a
    /// period of 7.3 strides.
    struct Strides {
        rng: ChaCha8Rng,
        s: [f64; 4],
        p_bar: [f64; 8],
        i: usize,
        extra: usize,
    }

    /// One stride: `(before, p, extra, after, j_hat)`.
    type Stride = ([f64; 4], [f64; 8], Vec<f64>, [f64; 4], f64);

    impl Strides {
        fn new(seed: u64, extra: usize) -> Self {
            let p_bar = crate::model::INITIAL_SET_POINTS.0;
            Strides { rng: ChaCha8Rng::seed_from_u64(seed), s: [0.33, 0.0, -0.1, 0.37], p_bar, i: 0, extra }
        }

        fn z(&mut self) -> f64 {
            StandardNormal.sample(&mut self.rng)
        }

        fn next(&mut self, exploration: f64) -> Stride {
            self.i += 1;
            let dir: [f64; 8] = std::array::from_fn(|_| self.z());
            let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
            let step = 1.4e-4 * self.z().abs().min(1.0) / norm;
            for (p, d) in self.p_bar.iter_mut().zip(dir) {
                *p += step * d;
            }
            let p: [f64; 8] = std::array::from_fn(|k| self.p_bar[k] + exploration * self.z());
            let phase = std::f64::consts::TAU * self.i as f64 / 7.3;
            let extra = [phase.cos(), phase.sin()][..self.extra].to_vec();
            let before = self.s;
            let dp: [f64; 8] = std::array::from_fn(|k| p[k] - 0.3);
            let after: [f64; 4] = std::array::from_fn(|r| {
                let linear: f64 = (0..8).map(|k| 0.1 * ((r + 2 * k) % 5) as f64 * dp[k]).sum();
                let curvature = 3.0 * dp[r] * dp[r + 4];
                let pulse = extra.iter().map(|e| 1e-3 * e).sum::<f64>();
                0.3 + 0.5 * (before[r] - 0.3)
                    + 0.05 * before[(r + 1) % 4]
                    + linear
                    + curvature
                    + pulse
                    + 1e-6 * self.z()
            });
            let cost =
                0.05 + dp.iter().enumerate().map(|(k, d)| (0.1 + 0.02 * k as f64) * d + 2.0 * d * d).sum::<f64>();
            let j_hat = cost * (1.0 + 1e-4 * self.z()) + 0.01 * before[0];
            self.s = after;
            (before, p, extra, after, j_hat)
        }
    }

    /// The model as rows of coefficients, one per output.
    fn coefficients(m: &LinearModel) -> [[f64; 12]; 5] {
        std::array::from_fn(|o| {
            std::array::from_fn(|j| match (o, j) {
                (0..4, 0..4) => m.a[(o, j)],
                (0..4, _) => m.b[(o, j - 4)],
                (_, 0..4) => m.f[j],
                _ => m.h[j - 4],
            })
        })
    }

    /// Largest difference of the two models' coefficients, relative to the
    /// largest coefficient of each output in `direct`, and of their
    /// residuals, relative.
    fn difference(direct: &LinearModel, updating: &LinearModel) -> (f64, f64) {
        let (d, u) = (coefficients(direct), coefficients(updating));
        let mut coefficient: f64 = 0.0;
        for (d, u) in d.iter().zip(&u) {
            let scale = d.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
            for (a, b) in d.iter().zip(u) {
                coefficient = coefficient.max((a - b).abs() / scale);
            }
        }
        let rel = |a: f64, b: f64| (a - b).abs() / a;
        let residual = rel(direct.cost_residual, updating.cost_residual)
            .max(rel(direct.dynamics_residual, updating.dynamics_residual));
        (coefficient, residual)
    }

    /// Both windows, fed the same strides.
    struct Pair {
        direct: Window,
        updating: Window,
    }

    impl Pair {
        fn new(n: usize, extra: usize) -> Self {
            Pair {
                direct: Window::with_solver(n, extra, LeastSquares::Direct),
                updating: Window::with_solver(n, extra, LeastSquares::Updating),
            }
        }

        fn push(&mut self, (before, p, extra, after, j_hat): &Stride) {
            self.direct.push_with(before, p, extra, after, *j_hat);
            self.updating.push_with(before, p, extra, after, *j_hat);
        }

        /// Both fits, and which solver gave the updating window's.
        fn fit(&mut self) -> (Result<LinearModel, FitFailure>, Result<LinearModel, FitFailure>, LeastSquares) {
            let (d, u) = (self.direct.fit(), self.updating.fit());
            (d, u, self.updating.solved_by().unwrap())
        }
    }

    /// Slides `rows` windows over the strides of `seed` and returns the
    /// worst coefficient and residual differences, and how many fits the
    /// updating path served itself.
    fn slide_and_compare(seed: u64, n: usize, extra: usize, rows: usize) -> (f64, f64, usize) {
        let mut strides = Strides::new(seed, extra);
        let mut pair = Pair::new(n, extra);
        let (mut worst, mut served) = ((0.0f64, 0.0f64), 0);
        for i in 0..rows {
            pair.push(&strides.next(2e-4));
            if i + 1 < n {
                continue;
            }
            let (d, u, by) = pair.fit();
            let (c, r) = difference(&d.unwrap(), &u.unwrap());
            worst = (worst.0.max(c), worst.1.max(r));
            served += (by == LeastSquares::Updating) as usize;
        }
        (worst.0, worst.1, served)
    }

    #[test]
    fn follows_the_direct_qr_over_thousands_of_strides() {
        for seed in 1..=3 {
            let (coefficient, residual, served) = slide_and_compare(seed, 30, 0, 4000);
            assert!(coefficient < 1e-10, "seed {seed}: coefficients differ by {coefficient:e}");
            assert!(residual < 1e-8, "seed {seed}: residuals differ by {residual:e}");
            assert!(served > 3900, "seed {seed}: the updating path served only {served} of 3971 fits");
        }
    }

    #[test]
    fn follows_the_direct_qr_with_the_phase_inputs_and_other_lengths() {
        for (n, extra) in [(30, 2), (15, 0), (17, 2), (200, 0)] {
            let (coefficient, residual, served) = slide_and_compare(7, n, extra, 2000);
            assert!(coefficient < 1e-10, "N {n}, extra {extra}: coefficients differ by {coefficient:e}");
            assert!(residual < 1e-8, "N {n}, extra {extra}: residuals differ by {residual:e}");
            assert!(served > 1900 - n, "N {n}, extra {extra}: the updating path served only {served} fits");
        }
    }

    #[test]
    fn rank_deficiency_is_decided_by_the_direct_qr() {
        // Without exploration p only drifts: p[3] is held constant, so the
        // first dependent regressor is p[3] (column 7) in both paths.
        let mut strides = Strides::new(11, 0);
        let mut pair = Pair::new(30, 0);
        for i in 0..200 {
            let (before, mut p, extra, after, j_hat) = strides.next(2e-4);
            p[3] = 0.3;
            pair.push(&(before, p, extra, after, j_hat));
            if i >= 29 {
                let (d, u, by) = pair.fit();
                assert_eq!(d, Err(FitFailure::RankDeficient { column: 7 }), "stride {i}");
                assert_eq!(u, d, "stride {i}");
                assert_eq!(by, LeastSquares::Direct);
            }
        }
    }

    #[test]
    fn a_window_that_becomes_full_rank_again_is_updated_again() {
        // 100 strides without exploration (p drifts along one line: rank
        // deficient), then exploration again.
        let mut strides = Strides::new(5, 0);
        let mut pair = Pair::new(30, 0);
        let (mut last_failure, mut first_served) = (None, None);
        for i in 0..400 {
            let mut stride = strides.next(if i < 100 { 0.0 } else { 2e-4 });
            if i < 100 {
                stride.1 = std::array::from_fn(|k| 0.3 + 1e-3 * k as f64 + 1e-5 * i as f64);
            }
            pair.push(&stride);
            if i < 29 {
                continue;
            }
            let (d, u, by) = pair.fit();
            match (d, u) {
                (Ok(d), Ok(u)) => {
                    let (c, r) = difference(&d, &u);
                    assert!(c < 1e-10 && r < 1e-8, "stride {i}: {c:e} {r:e}");
                }
                (d, u) => {
                    assert!(matches!(d, Err(FitFailure::RankDeficient { .. })), "stride {i}: {d:?}");
                    assert_eq!(u, d, "stride {i}");
                    assert!(i < 129, "stride {i}: a full window of exploration is full rank");
                    last_failure = Some(i);
                }
            }
            if by == LeastSquares::Updating {
                first_served.get_or_insert(i);
            } else {
                assert!(first_served.is_none(), "stride {i}: back to the direct QR once updated");
            }
        }
        // With the first fresh factor of a window of full rank: at most
        // two swaps (2 N slides) after the last failure.
        let (last, first) = (last_failure.expect("rank deficient at first"), first_served.expect("resumes"));
        assert!(last > 100 && first > last && first <= last + 60, "failed until {last}, resumed at {first}");
    }

    #[test]
    fn a_row_of_high_leverage_leaves_by_a_rebuild() {
        // One stride far off the others holds the fit's weight in its
        // direction: downdating it would lose digits, so it is refused and
        // the factor rebuilt; the fits still follow the direct QR.
        let mut strides = Strides::new(3, 0);
        let mut pair = Pair::new(30, 0);
        for i in 0..120 {
            let mut stride = strides.next(2e-4);
            if i == 40 {
                stride.1[2] += 0.05;
            }
            pair.push(&stride);
            if i >= 29 {
                let (d, u, by) = pair.fit();
                let (c, r) = difference(&d.unwrap(), &u.unwrap());
                assert!(c < 1e-10 && r < 1e-8, "stride {i}: {c:e} {r:e}");
                assert_eq!(by, LeastSquares::Updating, "stride {i}");
            }
        }
    }

    #[test]
    fn a_stride_that_is_not_finite_is_left_to_the_direct_qr() {
        let mut strides = Strides::new(9, 0);
        let mut pair = Pair::new(30, 0);
        for i in 0..150 {
            let mut stride = strides.next(2e-4);
            if i == 50 {
                stride.4 = f64::NAN;
            }
            pair.push(&stride);
            if i < 29 {
                continue;
            }
            let (d, u, by) = pair.fit();
            if (50..80).contains(&i) {
                // The direct QR finds the non-finite column (the outputs are
                // not tested: NaN coefficients, as the reference would give).
                assert!(d.is_err() || coefficients(d.as_ref().unwrap())[4][0].is_nan(), "stride {i}");
                assert_eq!(by, LeastSquares::Direct, "stride {i}");
            } else {
                let (c, r) = difference(&d.unwrap(), &u.unwrap());
                assert!(c < 1e-10 && r < 1e-8, "stride {i}: {c:e} {r:e}");
            }
        }
    }
}
