//! The standard normal quantile `Phi^-1(p)` of the bootstrap's half-widths
//! (SALib's `scipy.stats.norm.ppf(0.5 + conf_level / 2)`): Wichura's
//! algorithm AS 241, `PPND16` (M. J. Wichura, "The percentage points of the
//! normal distribution", Applied Statistics 37, 477-484, 1988), accurate to
//! about 1e-16.
//!
//! Written out rather than taken from `statrs` (whose `inverse_cdf` agrees
//! to 1e-15, a test checks) because `statrs` calls the platform's `ln`,
//! and the indices' table must have the same bits on every platform: this
//! one uses [`crate::math::ln`] (the portable `log` unless the
//! `platform-math` feature is on), as every transcendental function of a
//! job does.

// The coefficients are written with the digits Wichura published.
#![allow(clippy::excessive_precision)]

/// Horner's rule, the highest coefficient first: `((c0 r + c1) r + ..) r + c7`.
fn horner(c: &[f64; 8], r: f64) -> f64 {
    c[1..].iter().fold(c[0], |acc, ck| acc * r + ck)
}

/// The central region `|p - 0.5| <= 0.425`: numerator and denominator in
/// `r = 0.180625 - q^2`.
const CENTRAL: ([f64; 8], [f64; 8]) = (
    [
        2509.0809287301226727,
        33430.575583588128105,
        67265.770927008700853,
        45921.953931549871457,
        13731.693765509461125,
        1971.5909503065514427,
        133.14166789178437745,
        3.387132872796366608,
    ],
    [
        5226.495278852545925,
        28729.085735721942674,
        39307.89580009271061,
        21213.794301586595867,
        5394.1960214247511077,
        687.1870074920579083,
        42.313330701600911252,
        1.0,
    ],
);

/// The intermediate tails, `r = sqrt(-ln(tail)) <= 5`, in `r - 1.6`.
const NEAR: ([f64; 8], [f64; 8]) = (
    [
        7.7454501427834140764e-4,
        0.0227238449892691845833,
        0.24178072517745061177,
        1.27045825245236838258,
        3.64784832476320460504,
        5.7694972214606914055,
        4.6303378461565452959,
        1.42343711074968357734,
    ],
    [
        1.05075007164441684324e-9,
        5.475938084995344946e-4,
        0.0151986665636164571966,
        0.14810397642748007459,
        0.68976733498510000455,
        1.6763848301838038494,
        2.05319162663775882187,
        1.0,
    ],
);

/// The far tails, `r > 5`, in `r - 5`.
const FAR: ([f64; 8], [f64; 8]) = (
    [
        2.01033439929228813265e-7,
        2.71155556874348757815e-5,
        0.0012426609473880784386,
        0.026532189526576123093,
        0.29656057182850489123,
        1.7848265399172913358,
        5.4637849111641143699,
        6.6579046435011037772,
    ],
    [
        2.04426310338993978564e-15,
        1.4215117583164458887e-7,
        1.8463183175100546818e-5,
        7.868691311456132591e-4,
        0.0148753612908506148525,
        0.13692988092273580531,
        0.59983220655588793769,
        1.0,
    ],
);

/// `Phi^-1(p)` for `p` in `(0, 1)`.
pub fn quantile(p: f64) -> f64 {
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q * horner(&CENTRAL.0, r) / horner(&CENTRAL.1, r);
    }
    let tail = if q < 0.0 { p } else { 1.0 - p };
    let r = (-crate::math::ln(tail)).sqrt();
    let (c, r) = if r <= 5.0 { (&NEAR, r - 1.6) } else { (&FAR, r - 5.0) };
    let value = horner(&c.0, r) / horner(&c.1, r);
    if q < 0.0 { -value } else { value }
}

#[cfg(test)]
mod tests {
    use super::*;
    use statrs::distribution::{ContinuousCDF, Normal};

    #[test]
    fn agrees_with_statrs_across_the_range() {
        let n = Normal::standard();
        let mut worst = 0.0f64;
        for k in 1..2000 {
            for p in [k as f64 / 2000.0, 10f64.powf(-(k as f64) / 100.0)] {
                let (a, b) = (quantile(p), n.inverse_cdf(p));
                worst = worst.max((a - b).abs() / b.abs().max(1.0));
            }
        }
        assert!(worst < 1e-14, "{worst:e}");
        assert_eq!(quantile(0.5), 0.0);
        assert!(quantile(0.975) > 1.959_963_984_540_05 && quantile(0.975) < 1.959_963_984_540_06);
    }
}
