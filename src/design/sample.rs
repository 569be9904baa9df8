//! Designs stored as their points: a Latin hypercube (SALib 1.6's
//! `SALib.sample.latin.sample`) and independent uniform points.
//!
//! Latin hypercube (M. D. McKay, R. J. Beckman and W. J. Conover,
//! Technometrics 21, 239-245, 1979): with `d = 1/N`, row `s` first gets, in
//! each column, a uniform point of the stratum `[s d, (s + 1) d)` (numpy's
//! `uniform(low, high) = low + (high - low) U`), drawn row by row; then each
//! column is shuffled, column by column: SALib's order of draws. The draws
//! are ChaCha20's ([`Stream::LatinHypercube`]), not numpy's, so the points
//! are not SALib's for any numpy seed. Each column has exactly one point in
//! each of the `N` strata.
//!
//! Random: row after row, `D` uniforms in `[0, 1)` ([`Stream::Random`]).

use super::draw::{Stream, shuffle, stream_rng, unit_f64};
use super::{Design, DesignError};

/// Most points of a stored design.
pub const MAX_SAMPLES: u64 = 1 << 30;

/// A design held as its points in the unit cube, row after row.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    parameters: usize,
    values: Vec<f64>,
}

/// Checks a stored design's size.
pub fn check(parameters: usize, samples: u64) -> Result<(), DesignError> {
    if parameters == 0 {
        return Err(DesignError::NoParameters);
    }
    if !(1..=MAX_SAMPLES).contains(&samples) {
        return Err(DesignError::SamplesOutOfRange { samples, min: 1, max: MAX_SAMPLES });
    }
    Ok(())
}

impl Sample {
    /// A Latin hypercube of `samples` points of `parameters` parameters.
    pub fn latin(parameters: usize, samples: u64, seed: u64) -> Result<Sample, DesignError> {
        check(parameters, samples)?;
        let n = samples as usize;
        let mut rng = stream_rng(seed, Stream::LatinHypercube);
        let d = 1.0 / n as f64;
        let mut columns = vec![vec![0.0; n]; parameters];
        for s in 0..n {
            let (low, high) = (s as f64 * d, (s + 1) as f64 * d);
            for column in &mut columns {
                column[s] = low + (high - low) * unit_f64(&mut rng);
            }
        }
        for column in &mut columns {
            shuffle(&mut rng, column);
        }
        let values = (0..n).flat_map(|s| columns.iter().map(move |c| c[s])).collect();
        Ok(Sample { parameters, values })
    }

    /// `samples` independent uniform points of `parameters` parameters.
    pub fn random(parameters: usize, samples: u64, seed: u64) -> Result<Sample, DesignError> {
        check(parameters, samples)?;
        let mut rng = stream_rng(seed, Stream::Random);
        let values = (0..samples as usize * parameters).map(|_| unit_f64(&mut rng)).collect();
        Ok(Sample { parameters, values })
    }
}

impl Design for Sample {
    fn parameters(&self) -> usize {
        self.parameters
    }

    fn rows(&self) -> usize {
        self.values.len() / self.parameters
    }

    fn unit_row(&self, row: usize, out: &mut [f64]) {
        out[..self.parameters].copy_from_slice(&self.values[row * self.parameters..(row + 1) * self.parameters]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_column_of_a_latin_hypercube_has_one_point_per_stratum() {
        let n = 50;
        let s = Sample::latin(4, n, 8).unwrap();
        assert_eq!(s.rows(), 50);
        for j in 0..4 {
            let mut strata: Vec<usize> = (0..s.rows())
                .map(|r| {
                    let mut x = [0.0; 4];
                    s.unit_row(r, &mut x);
                    (x[j] * n as f64).floor() as usize
                })
                .collect();
            assert_ne!(strata, (0..50).collect::<Vec<_>>(), "column {j} is shuffled");
            strata.sort_unstable();
            assert_eq!(strata, (0..50).collect::<Vec<_>>(), "column {j}");
        }
    }

    #[test]
    fn random_points_are_in_the_cube_and_seeded() {
        let s = Sample::random(3, 1000, 4).unwrap();
        assert_eq!(s.rows(), 1000);
        assert!(s.values.iter().all(|x| (0.0..1.0).contains(x)));
        assert_eq!(s, Sample::random(3, 1000, 4).unwrap());
        assert_ne!(s, Sample::random(3, 1000, 5).unwrap());
        assert_ne!(Sample::latin(3, 10, 4).unwrap(), Sample::latin(3, 10, 5).unwrap());
    }

    #[test]
    fn sizes_are_checked() {
        assert_eq!(
            Sample::latin(2, 0, 0).unwrap_err().to_string(),
            "`design.samples` = 0: must be at least 1 and at most 1073741824"
        );
        assert_eq!(Sample::random(0, 3, 0).unwrap_err(), DesignError::NoParameters);
    }
}
