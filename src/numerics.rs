//! Small numerical kernels the stance solver needs (docs/model.md §11): Carlson's
//! `R_F` (from the `ellip` crate) and an adaptive Gauss–Legendre quadrature
//! (nodes from the `gauss-quad` crate).

use std::num::NonZeroUsize;
use std::sync::OnceLock;

/// Carlson's symmetric elliptic integral of the first kind,
/// `R_F(x, y, z) = 1/2 ∫_0^∞ dt / sqrt((t + x)(t + y)(t + z))`.
/// `None` for invalid arguments (negative, NaN, two zeros) or no convergence.
#[inline]
pub fn carlson_rf(x: f64, y: f64, z: f64) -> Option<f64> {
    ellip::elliprf(x, y, z).ok()
}

/// Number of nodes of the base Gauss–Legendre rule.
const GL_NODES: usize = 12;
/// Deepest bisection of an interval by [`integrate`].
const MAX_DEPTH: u32 = 30;

fn gauss_legendre() -> &'static [(f64, f64)] {
    static RULE: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    RULE.get_or_init(|| {
        let rule = gauss_quad::legendre::GaussLegendre::new(NonZeroUsize::new(GL_NODES).expect("non-zero"));
        rule.into_iter().collect()
    })
}

fn gl(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64) -> f64 {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    let mut s = 0.0;
    for &(x, w) in gauss_legendre() {
        s += w * f(c + h * x);
    }
    s * h
}

/// `∫_a^b f` by Gauss–Legendre on `[a, b]`, bisected until the two halves
/// agree with the whole to `tol` (absolute). Non-finite integrand values
/// propagate as a non-finite result.
pub fn integrate(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    let whole = gl(&mut f, a, b);
    refine(&mut f, a, b, whole, tol, 0)
}

fn refine(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64, whole: f64, tol: f64, depth: u32) -> f64 {
    let m = 0.5 * (a + b);
    let left = gl(f, a, m);
    let right = gl(f, m, b);
    let both = left + right;
    if !both.is_finite() {
        return f64::NAN;
    }
    if (both - whole).abs() <= tol || depth >= MAX_DEPTH {
        return both;
    }
    refine(f, a, m, left, 0.5 * tol, depth + 1) + refine(f, m, b, right, 0.5 * tol, depth + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rf_special_values() {
        // R_F(0, 1, 1) = pi / 2 ; R_F(x, x, x) = 1 / sqrt(x) (DLMF 19.20.1).
        assert!((carlson_rf(0.0, 1.0, 1.0).unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((carlson_rf(4.0, 4.0, 4.0).unwrap() - 0.5).abs() < 1e-15);
        // Lemniscate constant: R_F(0, 1, 2) = 1.3110287771460599...
        assert!((carlson_rf(0.0, 1.0, 2.0).unwrap() - 1.311_028_777_146_06).abs() < 1e-14);
        assert!(carlson_rf(-1.0, 1.0, 1.0).is_none());
    }

    #[test]
    fn quadrature_is_exact_to_rounding_on_smooth_and_peaked_integrands() {
        let i = integrate(f64::cos, 0.0, 1.0, 1e-15);
        assert!((i - 1f64.sin()).abs() < 1e-15);
        // 1/sqrt(x + 1e-4) on [0, 1]: near-singular at 0.
        let i = integrate(|x| 1.0 / (x + 1e-4).sqrt(), 0.0, 1.0, 1e-14);
        let exact = 2.0 * ((1.0f64 + 1e-4).sqrt() - 1e-2);
        assert!((i - exact).abs() < 1e-12, "{i} vs {exact}");
    }
}
