//! Every transcendental function of the job path, in one place (so that every platform computes the same bits;
//! docs/model.md §6 and §11 use them): the stance's `sin`, `cos`, `asin`,
//! `atan`, `hypot`, the step-size control's and the memory weight's `powf`,
//! the summary's `exp` and `ln`, the spec's `log10`, Carlson's `R_C` cases'
//! `ln_1p`, and the standard-normal sampler's `exp` and `ln` ([`normal`]).
//!
//! By default they are the `libm` crate's, a pure-Rust port of musl's libm:
//! the same code, hence the same bits, on every target with IEEE double
//! arithmetic (x86-64, AArch64, any with SSE2 or NEON), whatever the C
//! library. The platform's C library (`std`'s `f64::sin` ...) gives results
//! that differ in the last bits between glibc versions, musl, macOS and
//! Windows, and a learning loop of thousands of strides amplifies them.
//! The cargo feature `platform-math` switches back to the platform's
//! functions (what they cost: docs/guide/src/determinism.md); the platform
//! fingerprint ([`crate::platform`]) then tells the platforms apart.
//!
//! `sqrt`, `abs`, `min`/`max`, `+ - * /` and integer-to-float conversions
//! are IEEE operations, correctly rounded everywhere: they are not here.

pub mod normal;
mod ziggurat_tables;

/// Which implementation the functions below are: `"portable"` (the
/// `libm` crate) or `"platform"` (the C library's, feature `platform-math`).
pub const MODE: &str = if cfg!(feature = "platform-math") { "platform" } else { "portable" };

macro_rules! unary {
    ($(#[$doc:meta] $name:ident => $libm:ident, $std:ident;)*) => {$(
        #[$doc]
        #[inline]
        pub fn $name(x: f64) -> f64 {
            #[cfg(feature = "platform-math")]
            {
                x.$std()
            }
            #[cfg(not(feature = "platform-math"))]
            {
                libm::$libm(x)
            }
        }
    )*};
}

unary! {
    /// `sin x`.
    sin => sin, sin;
    /// `cos x`.
    cos => cos, cos;
    /// `asin x`, in `[-pi/2, pi/2]`.
    asin => asin, asin;
    /// `atan x`, in `(-pi/2, pi/2)`.
    atan => atan, atan;
    /// `e^x`.
    exp => exp, exp;
    /// The natural logarithm.
    ln => log, ln;
    /// `ln(1 + x)`, accurate near 0.
    ln_1p => log1p, ln_1p;
    /// The decimal logarithm.
    log10 => log10, log10;
}

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(feature = "platform-math")]
    {
        x.sin_cos()
    }
    #[cfg(not(feature = "platform-math"))]
    {
        libm::sincos(x)
    }
}

/// `sqrt(x^2 + y^2)` without undue overflow or underflow.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    #[cfg(feature = "platform-math")]
    {
        x.hypot(y)
    }
    #[cfg(not(feature = "platform-math"))]
    {
        libm::hypot(x, y)
    }
}

/// `x^y`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    #[cfg(feature = "platform-math")]
    {
        x.powf(y)
    }
    #[cfg(not(feature = "platform-math"))]
    {
        libm::pow(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_functions_are_what_they_say_to_rounding() {
        // Both implementations are within an ulp or two of the true values.
        let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(f64::MIN_POSITIVE);
        for k in -200..=200 {
            let x = k as f64 / 61.0;
            assert!(close(sin(x), x.sin()) && close(cos(x), x.cos()), "{x}");
            assert_eq!(sin_cos(x), (sin(x), cos(x)));
            assert!(close(atan(x), x.atan()) && close(exp(x), x.exp()), "{x}");
            assert!(
                close(hypot(x, 1.0), x.hypot(1.0)) && close(powf(x.abs() + 0.5, -0.2), (x.abs() + 0.5).powf(-0.2)),
                "{x}"
            );
            let y = x / 3.4;
            assert!(close(asin(y), y.asin()) && close(ln_1p(y), y.ln_1p()), "{y}");
            let z = (x + 3.3) * 7.0;
            assert!(close(ln(z), z.ln()) && close(log10(z), z.log10()), "{z}");
        }
        assert_eq!(MODE, if cfg!(feature = "platform-math") { "platform" } else { "portable" });
    }
}
