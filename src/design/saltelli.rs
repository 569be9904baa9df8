//! Saltelli's scheme for Sobol' indices, row for row as SALib 1.6's
//! `SALib.sample.sobol.sample(problem, N, calc_second_order, scramble)` lays
//! it out (without groups and with its default `skip_values = 0`).
//!
//! Base point `i` of a Sobol' sequence of `2D` dimensions (`i = 0 .. N`,
//! point 0 included) gives the two points `A_i` (its first `D`
//! coordinates) and `B_i` (its last `D`). Sample `i` is the block of rows
//!
//! `A_i, AB_i^1 .. AB_i^D, [BA_i^1 .. BA_i^D,] B_i`
//!
//! where `AB^j` is `A` with coordinate `j` taken from `B`, and `BA^j` (only
//! with second-order indices) is `B` with coordinate `j` taken from `A`:
//! `N (D + 2)` rows, or `N (2D + 2)` with second order (A. Saltelli,
//! "Making best use of model evaluations to compute sensitivity indices",
//! Comput. Phys. Commun. 145, 280-297, 2002). Unscrambled, the points are
//! scipy's `qmc.Sobol(2D, scramble=False).random(N)`, so the rows equal
//! SALib's with `scramble=False` to the bit (before and after its linear
//! scaling). SALib warns but goes on when `N` is not a power of two; here it
//! is an error, since the sequence's balance is what the design is for.

use super::sobol::{self, Sobol};
use super::{Design, DesignError};

/// What a row of the layout is, within its sample's block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `A`: the first half of the base point.
    A,
    /// `AB^j`: `A` with coordinate `j` from `B`.
    AB(usize),
    /// `BA^j`: `B` with coordinate `j` from `A` (second order only).
    BA(usize),
    /// `B`: the second half of the base point.
    B,
}

/// The Saltelli layout of `N` samples of `D` parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Saltelli {
    sobol: Sobol,
    parameters: usize,
    samples: usize,
    second_order: bool,
}

impl Saltelli {
    /// The layout of `samples` (`N`, a power of two, at least 2) samples of
    /// `parameters` (`D`, 1 to half of [`sobol::MAX_DIMS`]) parameters, with
    /// the `BA` rows if `second_order`; the Sobol' points scrambled from the
    /// seed `scramble`, or scipy's plain ones if `None`.
    pub fn new(
        parameters: usize,
        samples: u64,
        second_order: bool,
        scramble: Option<u64>,
    ) -> Result<Saltelli, DesignError> {
        Saltelli::check(parameters, samples)?;
        let sobol = Sobol::new(2 * parameters, scramble)?;
        Ok(Saltelli { sobol, parameters, samples: samples as usize, second_order })
    }

    /// Checks the sizes [`Saltelli::new`] takes, without building the layout.
    pub fn check(parameters: usize, samples: u64) -> Result<(), DesignError> {
        if parameters == 0 {
            return Err(DesignError::NoParameters);
        }
        if 2 * parameters > sobol::MAX_DIMS {
            return Err(DesignError::TooManyParameters { parameters });
        }
        if !(2..=sobol::MAX_POINTS).contains(&samples) {
            return Err(DesignError::SamplesOutOfRange { samples, min: 2, max: sobol::MAX_POINTS });
        }
        if !samples.is_power_of_two() {
            return Err(DesignError::SamplesNotPowerOfTwo { samples });
        }
        Ok(())
    }

    /// `N`, the number of samples (blocks).
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Whether the layout has the `BA` rows for second-order indices.
    pub fn second_order(&self) -> bool {
        self.second_order
    }

    /// Rows per sample: `D + 2`, or `2D + 2` with second order.
    pub fn block_len(&self) -> usize {
        block_len(self.parameters, self.second_order)
    }

    /// The sample of row `row` and the row's role in it.
    pub fn role(&self, row: usize) -> (usize, Role) {
        let d = self.parameters;
        let (sample, pos) = (row / self.block_len(), row % self.block_len());
        let role = match pos {
            0 => Role::A,
            p if p <= d => Role::AB(p - 1),
            p if self.second_order && p <= 2 * d => Role::BA(p - 1 - d),
            _ => Role::B,
        };
        (sample, role)
    }
}

/// Rows per sample of `parameters` parameters: `D + 2`, or `2D + 2` with
/// second order.
pub fn block_len(parameters: usize, second_order: bool) -> usize {
    if second_order { 2 * parameters + 2 } else { parameters + 2 }
}

impl Design for Saltelli {
    fn parameters(&self) -> usize {
        self.parameters
    }

    fn rows(&self) -> usize {
        self.samples * self.block_len()
    }

    fn unit_row(&self, row: usize, out: &mut [f64]) {
        let d = self.parameters;
        let (sample, role) = self.role(row);
        let mut base = vec![0.0; 2 * d];
        self.sobol.point(sample as u64, &mut base).expect("a sample's index is below the sequence's length");
        let (a, b) = base.split_at(d);
        for (j, o) in out.iter_mut().enumerate().take(d) {
            *o = match role {
                Role::A => a[j],
                Role::AB(k) => {
                    if j == k {
                        b[j]
                    } else {
                        a[j]
                    }
                }
                Role::BA(k) => {
                    if j == k {
                        a[j]
                    } else {
                        b[j]
                    }
                }
                Role::B => b[j],
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_counts_and_roles_follow_salibs_layout() {
        let s = Saltelli::new(3, 4, true, None).unwrap();
        assert_eq!((s.rows(), s.block_len()), (32, 8));
        let roles: Vec<Role> = (0..8).map(|r| s.role(r).1).collect();
        use Role::*;
        assert_eq!(roles, [A, AB(0), AB(1), AB(2), BA(0), BA(1), BA(2), B]);
        assert_eq!(s.role(9), (1, AB(0)));
        let f = Saltelli::new(3, 4, false, None).unwrap();
        assert_eq!((f.rows(), f.block_len()), (20, 5));
        assert_eq!((0..5).map(|r| f.role(r).1).collect::<Vec<_>>(), [A, AB(0), AB(1), AB(2), B]);
    }

    #[test]
    fn ab_and_ba_rows_cross_a_and_b() {
        let s = Saltelli::new(2, 8, true, Some(3)).unwrap();
        let row = |r| {
            let mut x = vec![0.0; 2];
            s.unit_row(r, &mut x);
            x
        };
        for i in 0..8 {
            let (a, ab0, ab1, ba0, ba1, b) =
                (row(6 * i), row(6 * i + 1), row(6 * i + 2), row(6 * i + 3), row(6 * i + 4), row(6 * i + 5));
            assert_eq!(ab0, [b[0], a[1]]);
            assert_eq!(ab1, [a[0], b[1]]);
            assert_eq!(ba0, [a[0], b[1]]);
            assert_eq!(ba1, [b[0], a[1]]);
        }
    }

    #[test]
    fn bad_sample_counts_and_too_many_parameters_are_errors() {
        let e = |d, n| Saltelli::new(d, n, false, None).unwrap_err().to_string();
        assert_eq!(
            e(3, 1000),
            "`design.samples` = 1000: a Sobol' design needs a power of two (the sequence is balanced at powers of \
             two), e.g. 512 or 1024"
        );
        assert_eq!(e(3, 1), "`design.samples` = 1: must be at least 2 and at most 1073741824");
        assert_eq!(e(3, 0), "`design.samples` = 0: must be at least 2 and at most 1073741824");
        assert_eq!(
            e(129, 8),
            "`design.parameters`: a Sobol' design of 129 parameters needs 258 dimensions of the Sobol' sequence, \
             which has 256 here: at most 128 parameters"
        );
        assert!(Saltelli::new(128, 8, true, None).is_ok());
        assert_eq!(Saltelli::new(0, 8, true, None).unwrap_err(), DesignError::NoParameters);
    }
}
