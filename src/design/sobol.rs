//! The Sobol' low-discrepancy sequence, point for point as
//! `scipy.stats.qmc.Sobol(d, scramble=False)` draws it, and a seeded
//! scramble of it.
//!
//! The direction numbers are Joe and Kuo's (`sobol_directions.rs`, taken from
//! the data file scipy ships), completed by the Bratley-Fox recurrence
//! (P. Bratley and B. L. Fox, "Algorithm 659", ACM TOMS 14(1), 88-100, 1988)
//! to 30 bits, as scipy completes them. Point `i` is the XOR of the direction
//! numbers at the set bits of its Gray code `i ^ (i >> 1)` (Antonov and
//! Saleev's order, the order of scipy's recurrence), times `2^-30`: every
//! coordinate is a multiple of `2^-30` in `[0, 1)`, exact in an `f64`, so
//! the unscrambled points equal scipy's to the bit. Point 0 is the origin,
//! and SALib 1.6 keeps it (it skips no points unless told to).
//!
//! Scrambled, as scipy scrambles (J. Matousek, "On the L2-discrepancy for
//! anchored boxes", J. Complexity 14, 527-556, 1998; A. B. Owen, "Scrambling
//! Sobol' and Niederreiter-Xing points", same volume, 466-489): each
//! dimension's direction numbers are multiplied by a random lower-triangular
//! binary matrix with unit diagonal (a linear matrix scramble: each digit
//! of a coordinate is XORed with random combinations of the more significant
//! ones) and every point is XORed with a random digital shift. The random
//! bits come from the ChaCha20 stream of [`Stream::SobolScramble`] for a
//! `u64` seed, so the scrambled points are not scipy's for any scipy seed
//! (scipy draws its bits from numpy's PCG64): they are a different draw from
//! the same family, and keep its properties (every `2^m` consecutive points
//! from index 0 are a (t, m, s)-net with the t of the unscrambled ones).

use rand_chacha::rand_core::Rng;

use super::DesignError;
use super::draw::{Stream, stream_rng};
use super::sobol_directions::{M_INIT, POLY};

/// Most dimensions of the sequence (the direction numbers embedded).
pub const MAX_DIMS: usize = super::sobol_directions::MAX_DIMS;

/// Bits of each coordinate, as scipy's default `bits=30`.
pub const BITS: usize = 30;

/// Most points of the sequence: `2^30`, as scipy's `maxn` for 30 bits.
pub const MAX_POINTS: u64 = 1 << BITS;

/// `2^-30`: an integer coordinate times this is the point in `[0, 1)`.
const SCALE: f64 = 1.0 / MAX_POINTS as f64;

/// The low 30 bits.
const MASK: u32 = (1 << BITS) - 1;

/// A Sobol' sequence of some dimensions, plain or scrambled; its points are
/// computed on demand, by index ([`Sobol::point`]) or in order
/// ([`Sobol::points`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Sobol {
    /// The (scrambled) direction numbers of each dimension, scaled to 30 bits.
    directions: Vec<[u32; BITS]>,
    /// The digital shift of each dimension (0 unscrambled).
    shift: Vec<u32>,
}

impl Sobol {
    /// The sequence of `dims` dimensions (1 to [`MAX_DIMS`]); `scramble`
    /// with a seed, or `None` for scipy's unscrambled points.
    pub fn new(dims: usize, scramble: Option<u64>) -> Result<Sobol, DesignError> {
        if dims == 0 || dims > MAX_DIMS {
            return Err(DesignError::SobolDimensions { dims });
        }
        let mut sobol = Sobol { directions: (0..dims).map(direction_numbers).collect(), shift: vec![0; dims] };
        if let Some(seed) = scramble {
            sobol.scramble(seed);
        }
        Ok(sobol)
    }

    /// How many dimensions.
    pub fn dims(&self) -> usize {
        self.directions.len()
    }

    /// The integer coordinate of dimension `d` of the point whose Gray code
    /// is `gray`.
    fn coordinate(&self, d: usize, gray: u64) -> u32 {
        let v = &self.directions[d];
        (0..BITS).filter(|k| (gray >> k) & 1 == 1).fold(self.shift[d], |q, k| q ^ v[k])
    }

    /// The integer coordinates of point `index` (each the point's coordinate
    /// times `2^30`) into `out` (one per dimension).
    pub fn point_integers(&self, index: u64, out: &mut [u32]) -> Result<(), DesignError> {
        if index >= MAX_POINTS {
            return Err(DesignError::SobolIndex { index });
        }
        let gray = index ^ (index >> 1);
        for (d, o) in out.iter_mut().enumerate().take(self.dims()) {
            *o = self.coordinate(d, gray);
        }
        Ok(())
    }

    /// Point `index` (0-based; below [`MAX_POINTS`]) into `out`, one
    /// coordinate in `[0, 1)` per dimension.
    pub fn point(&self, index: u64, out: &mut [f64]) -> Result<(), DesignError> {
        if index >= MAX_POINTS {
            return Err(DesignError::SobolIndex { index });
        }
        let gray = index ^ (index >> 1);
        for (d, o) in out.iter_mut().enumerate().take(self.dims()) {
            *o = f64::from(self.coordinate(d, gray)) * SCALE;
        }
        Ok(())
    }

    /// The points in order from index 0, by scipy's recurrence (one XOR a
    /// coordinate a point).
    pub fn points(&self) -> Points<'_> {
        Points { sobol: self, next: 0, quasi: self.shift.clone() }
    }

    /// The linear matrix scramble and digital shift (module documentation):
    /// first one shift per dimension, then, per dimension, one row of the
    /// matrix per digit from the most significant: 30 bits each, from the
    /// low bits of one `u32` each.
    fn scramble(&mut self, seed: u64) {
        let mut rng = stream_rng(seed, Stream::SobolScramble);
        for s in &mut self.shift {
            *s = rng.next_u32() & MASK;
        }
        for v in &mut self.directions {
            let rows: Vec<u32> = (0..BITS)
                .map(|digit| {
                    let pos = BITS - 1 - digit;
                    let above = MASK & !((1u32 << (pos + 1)) - 1);
                    (1u32 << pos) | (rng.next_u32() & above)
                })
                .collect();
            for vj in v.iter_mut() {
                let mut scrambled = 0u32;
                for (digit, row) in rows.iter().enumerate() {
                    scrambled |= ((row & *vj).count_ones() & 1) << (BITS - 1 - digit);
                }
                *vj = scrambled;
            }
        }
    }
}

/// The direction numbers of dimension `dim`, scaled to 30 bits: scipy's
/// `_initialize_v` for one dimension.
fn direction_numbers(dim: usize) -> [u32; BITS] {
    let mut v = [1u32; BITS];
    if dim > 0 {
        let poly = POLY[dim];
        let m = (u32::BITS - poly.leading_zeros() - 1) as usize;
        v[..m].copy_from_slice(M_INIT[dim]);
        for j in m..BITS {
            let mut newv = v[j - m];
            let mut pow2 = 1u32;
            for k in 0..m {
                pow2 <<= 1;
                if (poly >> (m - 1 - k)) & 1 == 1 {
                    newv ^= pow2 * v[j - k - 1];
                }
            }
            v[j] = newv;
        }
    }
    for (j, vj) in v.iter_mut().enumerate() {
        *vj <<= BITS - 1 - j;
    }
    v
}

/// The points of a [`Sobol`] sequence in order.
#[derive(Debug, Clone)]
pub struct Points<'a> {
    sobol: &'a Sobol,
    next: u64,
    quasi: Vec<u32>,
}

impl Points<'_> {
    /// The integer coordinates of the next point (times `2^30`), or `None`
    /// past [`MAX_POINTS`].
    pub fn next_integers(&mut self) -> Option<&[u32]> {
        if self.next >= MAX_POINTS {
            return None;
        }
        if self.next > 0 {
            // Point i is point i - 1 with the direction number at the lowest
            // zero bit of i - 1 flipped in (Gray code order).
            let l = (self.next - 1).trailing_ones() as usize;
            for (q, v) in self.quasi.iter_mut().zip(&self.sobol.directions) {
                *q ^= v[l];
            }
        }
        self.next += 1;
        Some(&self.quasi)
    }

    /// The next point into `out`; `false` past [`MAX_POINTS`].
    pub fn next_into(&mut self, out: &mut [f64]) -> bool {
        match self.next_integers() {
            Some(q) => {
                for (o, qi) in out.iter_mut().zip(q) {
                    *o = f64::from(*qi) * SCALE;
                }
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_points_are_the_textbook_ones() {
        let s = Sobol::new(2, None).unwrap();
        let mut p = [0.0; 2];
        let expect = [[0.0, 0.0], [0.5, 0.5], [0.75, 0.25], [0.25, 0.75], [0.375, 0.375], [0.875, 0.875]];
        for (i, e) in expect.iter().enumerate() {
            s.point(i as u64, &mut p).unwrap();
            assert_eq!(&p, e, "point {i}");
        }
    }

    #[test]
    fn in_order_equals_by_index_plain_and_scrambled() {
        for scramble in [None, Some(11)] {
            let s = Sobol::new(9, scramble).unwrap();
            let mut it = s.points();
            let mut q = vec![0u32; 9];
            for i in 0..3000 {
                s.point_integers(i, &mut q).unwrap();
                assert_eq!(it.next_integers().unwrap(), &q[..], "point {i}");
            }
        }
    }

    #[test]
    fn the_scramble_depends_on_the_seed_only() {
        let a = Sobol::new(4, Some(5)).unwrap();
        assert_eq!(a, Sobol::new(4, Some(5)).unwrap());
        assert_ne!(a, Sobol::new(4, Some(6)).unwrap());
        assert_ne!(a, Sobol::new(4, None).unwrap());
    }

    #[test]
    fn dimensions_and_indices_out_of_range_are_errors() {
        assert_eq!(
            Sobol::new(MAX_DIMS + 1, None).unwrap_err().to_string(),
            "the Sobol' sequence has 1 to 256 dimensions here, not 257"
        );
        assert!(Sobol::new(0, None).is_err());
        let s = Sobol::new(1, None).unwrap();
        let mut p = [0.0];
        assert_eq!(
            s.point(MAX_POINTS, &mut p).unwrap_err().to_string(),
            "Sobol' point 1073741824 is past the sequence's 2^30 points"
        );
        assert!(s.point(MAX_POINTS - 1, &mut p).is_ok());
    }
}
