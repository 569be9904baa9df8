//! Small numerical kernels the stance solver needs (docs/model.md §11): Carlson's
//! `R_F` and an adaptive Gauss–Legendre quadrature (nodes from the
//! `gauss-quad` crate).
//!
//! `R_F` is written here, not taken from the `ellip` crate as it was:
//! `ellip::elliprf` computes its stopping constant with `powf` and, where
//! two arguments are equal (which the stance meets when `cos u` rounds to
//! 1), switches to `R_C`, with `atan` and `ln`: the platform's C library's,
//! whose last bits differ between platforms (so results would too, src/platform.rs). Carlson's
//! duplication needs only `sqrt` and arithmetic, correctly rounded
//! everywhere, and converges for every argument it accepts; a test checks
//! it against `ellip`. `gauss-quad` computes its nodes with its own `libm`
//! (its `std` feature is off), so they are the same on every platform.

use std::num::NonZeroUsize;
use std::sync::OnceLock;

/// Carlson's symmetric elliptic integral of the first kind,
/// `R_F(x, y, z) = 1/2 ∫_0^∞ dt / sqrt((t + x)(t + y)(t + z))`, by
/// Carlson's duplication (B. C. Carlson, Numer. Algorithms 10, 1995, §2;
/// DLMF 19.36.1), stopped when the truncation error of its fifth-order
/// series is below rounding (the threshold `(3 eps)^(-1/8)` of Boost and
/// `ellip`). `None` for invalid arguments (negative, NaN, two zeros); 0
/// when one is infinite.
pub fn carlson_rf(x: f64, y: f64, z: f64) -> Option<f64> {
    if !(x >= 0.0 && y >= 0.0 && z >= 0.0) || [x, y, z].iter().filter(|v| **v == 0.0).count() > 1 {
        return None;
    }
    if x.is_infinite() || y.is_infinite() || z.is_infinite() {
        return Some(0.0);
    }
    // Homogeneity, R_F(4^k x, 4^k y, 4^k z) = 2^-k R_F(x, y, z), keeps the
    // products of the duplication in range; powers of two scale exactly.
    let top = x.max(y).max(z);
    let k: i32 = if top > 1e150 {
        -250
    } else if top < 1e-150 {
        250
    } else {
        0
    };
    if k == 0 {
        // The stance's case: no scaling, and no calls to `powi`.
        return duplication(x, y, z);
    }
    let four_k = 2f64.powi(2 * k);
    let rf = duplication(x * four_k, y * four_k, z * four_k)?;
    Some(rf * 2f64.powi(k))
}

/// Duplication steps allowed (the stance's arguments need 4 or 5; two
/// arguments near 0 relative to the third need more).
const MAX_DUPLICATIONS: usize = 64;

fn duplication(x: f64, y: f64, z: f64) -> Option<f64> {
    let (mut xn, mut yn, mut zn) = (x, y, z);
    let a0 = (x + y + z) / 3.0;
    let mut an = a0;
    // (3 eps)^(-1/8) by three square roots: correctly rounded, hence portable.
    let threshold = 1.0 / (3.0 * f64::EPSILON).sqrt().sqrt().sqrt();
    let mut q = threshold * an.abs().max((an - x).abs()).max((an - y).abs()).max((an - z).abs());
    let mut f = 1.0;
    for _ in 0..MAX_DUPLICATIONS {
        let (rx, ry, rz) = (xn.sqrt(), yn.sqrt(), zn.sqrt());
        let lambda = rx * ry + rx * rz + ry * rz;
        an = (an + lambda) / 4.0;
        xn = (xn + lambda) / 4.0;
        yn = (yn + lambda) / 4.0;
        zn = (zn + lambda) / 4.0;
        q /= 4.0;
        f *= 4.0;
        if q < an.abs() {
            let dx = (a0 - x) / (an * f);
            let dy = (a0 - y) / (an * f);
            let dz = -dx - dy;
            let e2 = dx * dy - dz * dz;
            let e3 = dx * dy * dz;
            let series = 1.0
                + e3 * (1.0 / 14.0 + 3.0 * e3 / 104.0)
                + e2 * (-0.1 + e2 / 24.0 - (3.0 * e3) / 44.0 - 5.0 * e2 * e2 / 208.0 + e2 * e3 / 16.0);
            let rf = series / an.sqrt();
            return rf.is_finite().then_some(rf);
        }
    }
    None
}

/// Number of nodes of the base Gauss–Legendre rule.
const GL_NODES: usize = 12;
/// Deepest bisection of an interval by [`integrate`].
const MAX_DEPTH: u32 = 30;

/// The nodes and weights `(x, w)` of the base Gauss–Legendre rule on `[-1, 1]`.
pub fn gauss_legendre() -> &'static [(f64, f64)] {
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
        assert!(carlson_rf(f64::NAN, 1.0, 1.0).is_none());
        assert!(carlson_rf(0.0, 0.0, 1.0).is_none());
        assert_eq!(carlson_rf(1.0, f64::INFINITY, 1.0), Some(0.0));
        // Homogeneity at the extremes: R_F(l x, l y, l z) = R_F(x, y, z) / sqrt(l).
        let base = carlson_rf(0.5, 1.0, 2.0).unwrap();
        for l in [1e-200, 1e200, 1e300] {
            let scaled = carlson_rf(0.5 * l, l, 2.0 * l).unwrap() * l.sqrt();
            assert!((scaled - base).abs() < 4.0 * f64::EPSILON * base, "{l}: {scaled} vs {base}");
        }
    }

    #[test]
    fn rf_agrees_with_ellip_to_rounding() {
        // The stance's arguments: (alpha c^2, w, alpha) and (gamma s^2, w,
        // gamma), with equal pairs (c = 1) and a zero (s = 0) among them;
        // ellip takes other routes there (R_C, an AGM).
        let mut worst: f64 = 0.0;
        let mut same = 0;
        let mut n = 0;
        for i in 0..=40 {
            for j in 1..=40 {
                for k in [0.0, 0.3, 1.0] {
                    let (x, y, z) = (k * i as f64 / 40.0, j as f64 / 13.0, 1.0 + i as f64 / 17.0);
                    let ours = carlson_rf(x, y, z).unwrap();
                    let theirs = ellip::elliprf(x, y, z).unwrap();
                    worst = worst.max((ours - theirs).abs() / theirs);
                    if x != 0.0 && x != y && x != z && y != z {
                        same += usize::from(ours == theirs);
                        n += 1;
                    }
                }
            }
        }
        for (x, y, z) in [(1.0, 1.0, 2.0), (0.3, 2.0, 0.3), (0.0, 1.0, 1.0), (2.0, 0.7, 0.7), (0.0, 1e-20, 1.0)] {
            let (ours, theirs) = (carlson_rf(x, y, z).unwrap(), ellip::elliprf(x, y, z).unwrap());
            worst = worst.max((ours - theirs).abs() / theirs);
        }
        assert!(worst <= 4.0 * f64::EPSILON, "worst relative difference {worst:e}");
        // Off the special cases the two are the same algorithm: the same bits.
        assert_eq!(same, n);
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
