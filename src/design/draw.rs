//! The random numbers of the seeded designs and of the bootstrap: ChaCha20
//! streams, as gaitsweep's noise channels draw theirs, and the three ways a
//! design uses them (a uniform in `[0, 1)`, an integer below a bound, a
//! shuffle).
//!
//! The key is expanded from the seed (`SeedableRng::seed_from_u64`) and each
//! use has its own ChaCha stream id ([`Stream`]), so that, for one seed, the
//! scramble of a Sobol' design, a Morris design and the bootstrap of its
//! analysis never share random numbers. The ids are far from the noise
//! channels' (1 to 7), so a design seeded like a job draws nothing that job
//! draws.
//!
//! The three samplers are written out, not taken from `rand`'s
//! distributions: `rand` keeps its sampling algorithms only within a
//! version, and a design's points (hence its jobs, their seeds and every
//! byte of the sweep) must depend on the ChaCha20 stream alone. They are
//! the textbook algorithms: 53 random bits for a uniform float, Lemire's
//! multiply-and-reject for an integer below `n` (D. Lemire, "Fast random
//! integer generation in an interval", ACM TOMACS 29(1), 2019), and the
//! Fisher-Yates shuffle from the last element down.

use rand_chacha::ChaCha20Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

/// Which use a ChaCha20 stream serves: its stream id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u64)]
pub enum Stream {
    /// The linear matrix scramble and digital shift of a Sobol' sequence.
    SobolScramble = 0x6465_7369_676e_0001,
    /// Morris trajectories: the order, directions and start of each.
    Morris = 0x6465_7369_676e_0002,
    /// Latin hypercube: the point in each stratum, then the shuffles.
    LatinHypercube = 0x6465_7369_676e_0003,
    /// Uniform random points.
    Random = 0x6465_7369_676e_0004,
    /// The bootstrap resamples of a sensitivity analysis.
    Bootstrap = 0x6465_7369_676e_0005,
}

/// The ChaCha20 generator of `stream` for `seed`.
pub fn stream_rng(seed: u64, stream: Stream) -> ChaCha20Rng {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

/// A uniform float in `[0, 1)`: the top 53 bits of one `u64`, times `2^-53`.
pub fn unit_f64<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    (rng.next_u64() >> 11) as f64 * SCALE
}

/// A uniform integer in `0..n` (`n >= 1`), without bias: Lemire's method,
/// one `u64` a draw but for a rejection with probability below `n / 2^64`.
pub fn below<R: Rng + ?Sized>(rng: &mut R, n: u64) -> u64 {
    assert!(n > 0, "below(0): the range is empty");
    let threshold = n.wrapping_neg() % n;
    loop {
        let m = u128::from(rng.next_u64()) * u128::from(n);
        if (m as u64) >= threshold {
            return (m >> 64) as u64;
        }
    }
}

/// Shuffles `items` in place (Fisher-Yates: position `i` from the last
/// down swaps with a uniform position in `0..=i`).
pub fn shuffle<T, R: Rng + ?Sized>(rng: &mut R, items: &mut [T]) {
    for i in (1..items.len()).rev() {
        let j = below(rng, i as u64 + 1) as usize;
        items.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_of_one_seed_differ_and_repeat() {
        let a: Vec<u64> = (0..4).map(|_| stream_rng(7, Stream::Morris).next_u64()).collect();
        assert!(a.iter().all(|x| *x == a[0]), "one seed and stream is one sequence");
        let mut m = stream_rng(7, Stream::Morris);
        let mut b = stream_rng(7, Stream::Bootstrap);
        assert_ne!(m.next_u64(), b.next_u64());
    }

    #[test]
    fn unit_floats_are_in_the_half_open_interval_and_use_53_bits() {
        let mut rng = stream_rng(1, Stream::Random);
        let xs: Vec<f64> = (0..10_000).map(|_| unit_f64(&mut rng)).collect();
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
        // Every float is a multiple of 2^-53.
        assert!(xs.iter().all(|x| (x * (1u64 << 53) as f64).fract() == 0.0));
    }

    #[test]
    fn below_covers_the_range_evenly() {
        let mut rng = stream_rng(2, Stream::Random);
        let mut counts = [0u32; 6];
        for _ in 0..60_000 {
            counts[below(&mut rng, 6) as usize] += 1;
        }
        assert!(counts.iter().all(|c| (9_400..10_600).contains(c)), "{counts:?}");
        assert_eq!(below(&mut rng, 1), 0);
    }

    #[test]
    fn shuffle_is_a_permutation_and_moves_things() {
        let mut rng = stream_rng(3, Stream::Random);
        let mut v: Vec<usize> = (0..100).collect();
        shuffle(&mut rng, &mut v);
        let mut sorted = v.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..100).collect::<Vec<_>>());
        assert_ne!(v, sorted);
    }
}
