//! The standard normal `N(0, 1)` of every noise channel (docs/model.md §6):
//! `rand_distr`'s ZIGNOR ziggurat (Doornik 2005), copied, with its density
//! and tail calling [`super::exp`] and [`super::ln`] instead of the
//! platform's.
//!
//! Written out rather than used from `rand_distr` 0.6.0 (`StandardNormal`
//! in `src/normal.rs`, `ziggurat` in `src/utils.rs`, the tables in
//! `src/ziggurat_tables.rs`; Copyright 2018 Developers of the Rand project,
//! Copyright 2013 The Rust Project Developers; MIT or Apache-2.0) because
//! that one calls `f64::exp` and `f64::ln`, the C library's. The algorithm,
//! the tables and the order of the random numbers drawn are unchanged, so
//! the draws are `rand_distr`'s but where a last-bit difference between
//! the two `exp` or `ln` flips an acceptance test (a test compares them).

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Open01};

use super::ziggurat_tables::{ZIG_NORM_F, ZIG_NORM_R, ZIG_NORM_X};

/// The standard normal distribution, drawn as `rand_distr::StandardNormal`
/// draws it (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StandardNormal;

impl Distribution<f64> for StandardNormal {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        loop {
            // The low 8 bits choose the layer; the top 52 make a float in
            // [2, 4) (exponent 1, as rand's `into_float_with_exponent(1)`),
            // less 3: a uniform in [-1, 1).
            let bits = rng.next_u64();
            let i = bits as usize & 0xff;
            let u = f64::from_bits((bits >> 12) | (1024u64 << 52)) - 3.0;
            let x = u * ZIG_NORM_X[i];
            if x.abs() < ZIG_NORM_X[i + 1] {
                return x;
            }
            if i == 0 {
                return tail(rng, u);
            }
            // In the wedge: accept under the density.
            if ZIG_NORM_F[i + 1] + (ZIG_NORM_F[i] - ZIG_NORM_F[i + 1]) * rng.random::<f64>() < density(x) {
                return x;
            }
        }
    }
}

/// The unnormalised density `exp(-x^2 / 2)`.
#[inline]
fn density(x: f64) -> f64 {
    super::exp(-x * x / 2.0)
}

/// A draw from the tail beyond `R` (Marsaglia's method), on the side of `u`.
fn tail<R: Rng + ?Sized>(rng: &mut R, u: f64) -> f64 {
    // The loop starts with values that fail its test, as rand_distr's does.
    let (mut x, mut y) = (1.0f64, 0.0f64);
    while -2.0 * y < x * x {
        let x_: f64 = rng.sample(Open01);
        let y_: f64 = rng.sample(Open01);
        x = super::ln(x_) / ZIG_NORM_R;
        y = super::ln(y_);
    }
    if u < 0.0 { x - ZIG_NORM_R } else { ZIG_NORM_R - x }
}

#[cfg(test)]
mod tests {
    use rand_chacha::ChaCha20Rng;
    use rand_chacha::rand_core::SeedableRng;

    use super::*;

    #[test]
    fn the_draws_are_rand_distrs_on_a_million_draws() {
        // Same stream, same draws: the algorithm, the tables and the order
        // of the random numbers are rand_distr's. A draw from the tail is
        // `R - ln(u) / R`, so where the portable and the platform's `ln`
        // differ in the last bit, so does it (by an ulp or two); every other
        // draw is the same bits. An acceptance test flipped by a last-bit
        // difference would shift the stream and every draw after it: none is.
        const DRAWS: usize = 1_000_000;
        let (mut tails, mut tails_differing, mut below) = (0, 0, 0);
        for seed in [1, 2, 3, 2024] {
            let mut ours = ChaCha20Rng::seed_from_u64(seed);
            let mut theirs = ours.clone();
            for k in 0..DRAWS {
                let a: f64 = StandardNormal.sample(&mut ours);
                let b: f64 = rand_distr::StandardNormal.sample(&mut theirs);
                if b.abs() > ZIG_NORM_R {
                    tails += 1;
                    let ulps = (a.to_bits() as i64 - b.to_bits() as i64).abs();
                    assert!(ulps <= 2, "seed {seed}, draw {k} (tail): {a} vs {b}");
                    tails_differing += usize::from(ulps > 0);
                } else {
                    assert_eq!(a.to_bits(), b.to_bits(), "seed {seed}, draw {k}: {a} vs {b}");
                }
                below += usize::from(a < 0.0);
            }
        }
        // The tail is drawn (P(|z| > R) = 2.6e-4), on both sides, and its
        // draws differ only now and then.
        assert!(tails > 4 * 150, "{tails}");
        assert!(tails_differing * 10 < tails, "{tails_differing} of {tails}");
        assert!((below as f64 / (4 * DRAWS) as f64 - 0.5).abs() < 0.002, "{below}");
    }

    #[test]
    fn the_tail_is_beyond_r_on_the_side_of_u() {
        let mut rng = ChaCha20Rng::seed_from_u64(1);
        for _ in 0..1000 {
            assert!(tail(&mut rng, 0.5) >= ZIG_NORM_R);
            assert!(tail(&mut rng, -0.5) <= -ZIG_NORM_R);
        }
    }
}
