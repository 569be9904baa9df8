//! numpy's sums, means and variances, in numpy's order of operations, so
//! that the indices computed from them equal SALib's to the last bits.
//!
//! A 1-D `np.sum` / `np.mean` / `np.var` adds by pairwise summation
//! (numpy's `pairwise_sum`: blocks of at most 128 values summed with 8
//! accumulators, larger runs split in two at a multiple of 8); a reduction
//! along the non-contiguous axis of a 2-D array adds in order
//! ([`sequential_sum`]). Both read values through a closure `value(i)`, so a
//! caller can sum a strided, gathered or transformed view without copying
//! it. Hand-written because their exact order is the point: no crate
//! promises numpy's.

/// numpy's `PW_BLOCKSIZE`.
const BLOCK: usize = 128;

/// `0.0 + pairwise_sum(value(0) .. value(n - 1))`: numpy's `np.sum` of a
/// 1-D float64 array.
pub fn pairwise_sum(n: usize, value: &impl Fn(usize) -> f64) -> f64 {
    pairwise(0, n, value)
}

fn pairwise(start: usize, n: usize, value: &impl Fn(usize) -> f64) -> f64 {
    if n < 8 {
        (start..start + n).fold(0.0, |res, i| res + value(i))
    } else if n <= BLOCK {
        let mut r = [0.0; 8];
        for (j, rj) in r.iter_mut().enumerate() {
            *rj = value(start + j);
        }
        let whole = n - n % 8;
        let mut i = 8;
        while i < whole {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += value(start + i + j);
            }
            i += 8;
        }
        let res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        (start + whole..start + n).fold(res, |res, i| res + value(i))
    } else {
        let half = n / 2;
        let half = half - half % 8;
        pairwise(start, half, value) + pairwise(start + half, n - half, value)
    }
}

/// `((0.0 + value(0)) + value(1)) + ...`: numpy's sum along an axis whose
/// values are not contiguous.
pub fn sequential_sum(n: usize, value: &impl Fn(usize) -> f64) -> f64 {
    (0..n).fold(0.0, |res, i| res + value(i))
}

/// Which of numpy's orders a reduction adds in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    Pairwise,
    Sequential,
}

impl Order {
    /// The sum of `value(0 .. n)` in this order.
    pub fn sum(self, n: usize, value: &impl Fn(usize) -> f64) -> f64 {
        match self {
            Order::Pairwise => pairwise_sum(n, value),
            Order::Sequential => sequential_sum(n, value),
        }
    }

    /// `np.mean`: the sum, divided by `n`.
    pub fn mean(self, n: usize, value: &impl Fn(usize) -> f64) -> f64 {
        self.sum(n, value) / n as f64
    }

    /// `np.var(ddof=ddof)`: the mean, then the sum of the squared
    /// deviations `(x - mean) * (x - mean)`, divided by `n - ddof`.
    pub fn var(self, n: usize, ddof: usize, value: &impl Fn(usize) -> f64) -> f64 {
        let mean = self.mean(n, value);
        let deviation = |i| {
            let x = value(i) - mean;
            x * x
        };
        self.sum(n, &deviation) / n.saturating_sub(ddof) as f64
    }

    /// `np.std(ddof=ddof)`: the square root of [`Order::var`].
    pub fn std(self, n: usize, ddof: usize, value: &impl Fn(usize) -> f64) -> f64 {
        self.var(n, ddof, value).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairwise_sums_are_exact_on_integers_and_split_as_numpy_does() {
        for n in [0, 1, 7, 8, 9, 127, 128, 129, 1000, 4097] {
            let s = pairwise_sum(n, &|i| i as f64);
            assert_eq!(s, (n * n.saturating_sub(1) / 2) as f64, "n {n}");
        }
        // 2^53 + 1 rounds back to 2^53: in order, the seven ones are lost;
        // pairwise, (2^53 + 1) + (1 + 1) and (1 + 1) + (1 + 1) keep six.
        let big = (1u64 << 53) as f64;
        let v = [big, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, -big];
        assert_eq!(pairwise_sum(9, &|i| v[i]), 6.0);
        assert_eq!(sequential_sum(9, &|i| v[i]), 0.0);
    }

    #[test]
    fn var_and_std_follow_numpys_definitions() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(Order::Pairwise.var(4, 0, &|i| v[i]), 1.25);
        assert_eq!(Order::Pairwise.var(4, 1, &|i| v[i]), 5.0 / 3.0);
        assert_eq!(Order::Sequential.std(4, 0, &|i| v[i]), 1.25f64.sqrt());
    }
}
