//! The report's statistics: means with 95 % confidence intervals over
//! replicates, and where a falling curve crosses a level.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean and 95 % confidence half-width (Student's t) of the finite values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanCi {
    pub n: usize,
    pub mean: f64,
    /// NaN with fewer than two values.
    pub half_width: f64,
}

impl MeanCi {
    pub fn low(&self) -> f64 {
        self.mean - self.half_width
    }
    pub fn high(&self) -> f64 {
        self.mean + self.half_width
    }
}

/// The 97.5 % quantile of Student's t with `dof` degrees of freedom.
pub fn t975(dof: usize) -> f64 {
    StudentsT::new(0.0, 1.0, dof as f64).map_or(f64::NAN, |t| t.inverse_cdf(0.975))
}

pub fn mean_ci(xs: impl IntoIterator<Item = f64>) -> MeanCi {
    let v: Vec<f64> = xs.into_iter().filter(|x| x.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return MeanCi { n, mean: f64::NAN, half_width: f64::NAN };
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return MeanCi { n, mean, half_width: f64::NAN };
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    MeanCi { n, mean, half_width: t975(n - 1) * (var / n as f64).sqrt() }
}

/// Where `y(x)` (x increasing) first falls to `level`: linear interpolation
/// between the two points around the crossing, in `log x` when both are
/// positive. `None` if it never falls that low; `Some(x[0])` if it starts there.
pub fn crossing(x: &[f64], y: &[f64], level: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> =
        x.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).collect();
    let first = pts.first()?;
    if first.1 <= level {
        return Some(first.0);
    }
    for w in pts.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if y1 <= level {
            let f = (y0 - level) / (y0 - y1);
            return Some(if x0 > 0.0 && x1 > 0.0 {
                (x0.ln() + f * (x1.ln() - x0.ln())).exp()
            } else {
                x0 + f * (x1 - x0)
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confidence_interval_of_a_known_sample() {
        // [1, 2, 3]: mean 2, sd 1, t(0.975, 2) = 4.302653.
        let m = mean_ci([1.0, 2.0, 3.0, f64::NAN]);
        assert_eq!((m.n, m.mean), (3, 2.0));
        assert!((m.half_width - 4.302_652_729_7 / 3f64.sqrt()).abs() < 1e-6, "{}", m.half_width);
        assert!(mean_ci([5.0]).half_width.is_nan());
        assert!(mean_ci([]).mean.is_nan());
    }

    #[test]
    fn crossings_interpolate_in_log_x() {
        let x = [0.0, 1.0, 10.0, 100.0];
        let y = [1.0, 0.9, 0.7, 0.3];
        // Between 10 and 100 in log x: 0.5 is halfway, at 10^1.5.
        assert!((crossing(&x, &y, 0.5).unwrap() - 10f64.powf(1.5)).abs() < 1e-9);
        // Between 0 and 1: linear.
        assert!((crossing(&x, &[1.0, 0.0, 0.0, 0.0], 0.5).unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(crossing(&x, &[1.0, 0.9, 0.8, 0.7], 0.5), None);
        assert_eq!(crossing(&x, &[0.2, 0.1, 0.0, 0.0], 0.5), Some(0.0));
    }
}
