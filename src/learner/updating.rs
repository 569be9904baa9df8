//! The learner's windowed least squares (MODEL.md §5 item 9) kept up to
//! date as the window slides: one row enters, one leaves, and a triangular
//! factor follows in O(k^2) instead of a QR from scratch in O(N k^2).
//!
//! DOC-PLACEHOLDER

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
    pub fn solve(&mut self, rows: &VecDeque<Row>) -> Option<Solution> {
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
}

impl<const K: usize, const W: usize> Factor<K, W> {
    fn new() -> Self {
        assert!(W == K + OUTPUTS && K <= MAX_COLS + 1);
        Factor { current: Triangle::new(), status: Status::Stale, next: Triangle::new(), next_rows: 0 }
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
    pub fn solve(&mut self, rows: &VecDeque<Row>) -> Option<Solution> {
        match self.status {
            Status::Unsure => return None,
            Status::Updated => {
                if let Some(s) = self.current.solution(UPDATED_TRUST) {
                    return Some(s);
                }
                self.current.rebuild(rows);
            }
            Status::Stale => self.current.rebuild(rows),
            Status::Fresh => {}
        }
        let s = self.current.solution(FRESH_TRUST);
        self.status = if s.is_some() { Status::Fresh } else { Status::Unsure };
        s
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
        // Applied to [R; 0], last first, they give [R_new; x^T].
        let mut out = [0.0; K];
        for i in (0..K).rev() {
            let (ci, si) = (c[i], s[i]);
            for (o, r) in out[i..].iter_mut().zip(&mut self.t[i][i..K]) {
                let rotated = ci * *o + si * *r;
                *r = ci * *r - si * *o;
                *o = rotated;
            }
        }
        // Z: [Z_new; y^T] = U [Z; zeta^T], solved row by row.
        let mut zeta = [0.0; OUTPUTS];
        zeta.copy_from_slice(&v[K..]);
        for i in 0..K {
            let (ci, si, inv_c) = (c[i], s[i], h[i] / below(i));
            for (z, e) in self.t[i][K..].iter_mut().zip(&mut zeta) {
                *z = (*z - si * *e) * inv_c;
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
        let t = &self.t;
        for j in 1..K {
            let norm2: f64 = (1..=j).map(|i| t[i][j] * t[i][j]).sum();
            let d2 = t[j][j] * t[j][j];
            if !(norm2 > 0.0 && norm2.is_finite() && d2 >= trust * trust * norm2) {
                return None;
            }
        }
        let mut beta = [[0.0; OUTPUTS]; MAX_COLS];
        for i in (1..K).rev() {
            let mut b = [0.0; OUTPUTS];
            b.copy_from_slice(&t[i][K..]);
            for j in i + 1..K {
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
