//! The posterior of a cell's crossing and the choice of its next probes, in
//! the manner of the Psi method of psychophysics: the measure's mean is a
//! logistic in the searched coordinate `u` (ln level on a log scale, the
//! level on a linear one) that passes the target at `u*` with scale `s`,
//!
//! `mu(u; u*, s) = target + (start - target) (2 / (1 + exp((u - u*) / s)) - 1)`,
//!
//! and the posterior of `(u*, s)` lives on a fixed grid (`u*` over the
//! range, `s` log-spaced), flat on the grid. Each probed level's mean of
//! `n` replicates enters as a Student-t likelihood with the pooled
//! replicate spread `sigma` (a prior spread with [`DF_PRIOR`] degrees of
//! freedom pooled in, so two replicates do not pass for a tight spread).
//! The next probes are the (level, replicates) that shrink the expected
//! 95 % width of `u*` most per job, the expectation taken over
//! [`FANTASIES`] quantiles of the predictive mean (no random draws: every
//! step is a pure function of the results, so a search is the same on any
//! thread count and after any resume).
//!
//! Hand-written: a two-parameter grid posterior with a fixed-quantile
//! expected-width rule is a few loops; no crate does this search, and the
//! functions it needs are `libm`'s (portable bits, as the job path's) and
//! `statrs`'s normal quantile.

use statrs::distribution::{ContinuousCDF, Normal};

/// Grid points of the crossing `u*` over the searched range.
pub const GRID_U: usize = 241;
/// Grid points of the logistic's scale `s`, log-spaced in [`S_MIN`, `S_MAX`] (`u` units).
pub const GRID_S: usize = 24;
pub const S_MIN: f64 = 0.05;
pub const S_MAX: f64 = 3.0;
/// The replicate sd assumed before there are replicates to pool, and its weight in degrees of freedom.
pub const SIGMA_PRIOR: f64 = 0.15;
pub const DF_PRIOR: f64 = 2.0;
/// The smallest replicate sd the likelihood uses.
pub const SIGMA_FLOOR: f64 = 0.02;
/// Candidate levels spread over the posterior's 99 % interval of `u*`.
pub const N_CAND: usize = 13;
/// Predictive quantiles averaged in a candidate's expected width.
pub const FANTASIES: usize = 9;

/// One probed level as the likelihood sees it: its coordinate, the mean of
/// its `n` finite (signed as measured) values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub u: f64,
    pub mean: f64,
    pub n: usize,
}

/// The fixed parts of a cell's posterior: the grid, the logistic's ends,
/// and the replicate spread with its degrees of freedom.
pub struct Posterior {
    u: Vec<f64>,
    s: Vec<f64>,
    target: f64,
    start: f64,
    sigma: f64,
    df: f64,
}

/// The pooled replicate sd over `levels` (each a level's finite values),
/// with the prior's [`DF_PRIOR`] degrees of freedom at [`SIGMA_PRIOR`]:
/// `(sigma, df)`, sigma at least [`SIGMA_FLOOR`].
pub fn pooled_sigma<'a>(levels: impl IntoIterator<Item = &'a [f64]>) -> (f64, f64) {
    let (mut ss, mut df) = (DF_PRIOR * SIGMA_PRIOR * SIGMA_PRIOR, DF_PRIOR);
    for v in levels {
        if v.len() >= 2 {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            ss += v.iter().map(|x| (x - m) * (x - m)).sum::<f64>();
            df += (v.len() - 1) as f64;
        }
    }
    ((ss / df).sqrt().max(SIGMA_FLOOR), df)
}

impl Posterior {
    /// The grid over `[u_low, u_high]` for a measure from `start` to its
    /// `target`; the scales `s` in units of `s_unit` (1 for `u` = ln level,
    /// where a unit is a relative change; the range's high level on a
    /// linear scale, so that the scales are the same fractions of it).
    pub fn new(u: [f64; 2], s_unit: f64, target: f64, start: f64, sigma: f64, df: f64) -> Posterior {
        let [u_low, u_high] = u;
        let u = (0..GRID_U).map(|i| u_low + (u_high - u_low) * i as f64 / (GRID_U - 1) as f64).collect();
        let ratio = libm::log(S_MAX / S_MIN);
        let s = (0..GRID_S).map(|j| s_unit * S_MIN * libm::exp(ratio * j as f64 / (GRID_S - 1) as f64)).collect();
        Posterior { u, s, target, start, sigma, df }
    }

    /// `mu(u)` at every grid point (`u*` major).
    fn means_at(&self, u: f64) -> Vec<f64> {
        let mut out = Vec::with_capacity(GRID_U * GRID_S);
        for us in &self.u {
            for s in &self.s {
                let z = ((u - us) / s).clamp(-50.0, 50.0);
                out.push(self.target + (self.start - self.target) * (2.0 / (1.0 + libm::exp(z)) - 1.0));
            }
        }
        out
    }

    /// Adds to `lp` the log-likelihood (up to a constant) of a mean `y` of
    /// `n` values where the grid's means are `mu`.
    fn add(&self, lp: &mut [f64], mu: &[f64], y: f64, n: usize) {
        let se = self.sigma / (n as f64).sqrt();
        let k = -0.5 * (self.df + 1.0);
        for (l, m) in lp.iter_mut().zip(mu) {
            let t = (y - m) / se;
            *l += k * libm::log1p(t * t / self.df);
        }
    }

    /// The log posterior (unnormalized) given `points`.
    pub fn log_posterior(&self, points: &[Point]) -> Vec<f64> {
        let mut lp = vec![0.0; GRID_U * GRID_S];
        for p in points.iter().filter(|p| p.n > 0 && p.mean.is_finite()) {
            self.add(&mut lp, &self.means_at(p.u), p.mean, p.n);
        }
        lp
    }

    /// The normalized weights of a log posterior.
    pub fn weights(lp: &[f64]) -> Vec<f64> {
        let max = lp.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = lp.iter().map(|l| libm::exp(l - max)).collect();
        let sum: f64 = w.iter().sum();
        w.into_iter().map(|x| x / sum).collect()
    }

    /// The quantiles `ps` of `u*`'s marginal (linear interpolation of its
    /// cumulative distribution on the grid).
    pub fn quantiles<const N: usize>(&self, w: &[f64], ps: [f64; N]) -> [f64; N] {
        let mut cdf = Vec::with_capacity(GRID_U);
        let mut c = 0.0;
        for i in 0..GRID_U {
            c += w[i * GRID_S..(i + 1) * GRID_S].iter().sum::<f64>();
            cdf.push(c);
        }
        ps.map(|p| {
            let Some(k) = cdf.iter().position(|c| *c >= p) else { return self.u[GRID_U - 1] };
            if k == 0 || cdf[k] == cdf[k - 1] {
                return self.u[k];
            }
            self.u[k - 1] + (p - cdf[k - 1]) / (cdf[k] - cdf[k - 1]) * (self.u[k] - self.u[k - 1])
        })
    }

    /// The 95 % width of `u*` under the log posterior `lp`.
    fn width(&self, lp: &[f64]) -> f64 {
        let [a, b] = self.quantiles(&Posterior::weights(lp), [0.025, 0.975]);
        b - a
    }

    /// Up to `items` probes, greedily: each the candidate (`(u, level)`)
    /// and size (one of `sizes`, costing `2 m` jobs: `m` at the level and
    /// their `m` level-0 pairs, within `budget`) that shrinks the expected
    /// 95 % width of `u*` most per job, the posterior then updated with the
    /// predictive mean as that probe's outcome before the next item.
    pub fn choose(
        &self,
        lp: &[f64],
        candidates: &[(f64, f64)],
        sizes: &[usize],
        items: usize,
        mut budget: usize,
    ) -> Vec<(f64, usize)> {
        let normal = Normal::standard();
        let z: Vec<f64> = (0..FANTASIES).map(|j| normal.inverse_cdf((j as f64 + 0.5) / FANTASIES as f64)).collect();
        let mut lp = lp.to_vec();
        let mut width = self.width(&lp);
        let means: Vec<Vec<f64>> = candidates.iter().map(|(u, _)| self.means_at(*u)).collect();
        let mut batch = Vec::new();
        for _ in 0..items {
            let w = Posterior::weights(&lp);
            let mut best: Option<(f64, usize, usize, f64)> = None;
            for (c, mu) in means.iter().enumerate() {
                let mbar: f64 = w.iter().zip(mu).map(|(w, m)| w * m).sum();
                let spread: f64 = w.iter().zip(mu).map(|(w, m)| w * (m - mbar) * (m - mbar)).sum();
                for &m in sizes.iter().filter(|m| 2 * **m <= budget) {
                    let sd = (spread + self.sigma * self.sigma / m as f64).sqrt();
                    let mut expected = 0.0;
                    for zj in &z {
                        let mut lp2 = lp.clone();
                        self.add(&mut lp2, mu, mbar + sd * zj, m);
                        expected += self.width(&lp2) / FANTASIES as f64;
                    }
                    let score = (width - expected) / (2 * m) as f64;
                    if best.is_none_or(|b| score > b.0) {
                        best = Some((score, c, m, mbar));
                    }
                }
            }
            let Some((_, c, m, mbar)) = best else { break };
            batch.push((candidates[c].1, m));
            budget -= 2 * m;
            self.add(&mut lp, &means[c], mbar, m);
            width = self.width(&lp);
        }
        batch
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_posterior_centres_on_the_crossing_of_exact_means() {
        // Means of the logistic with u* = 0.3, s = 0.5 at five levels, 8 replicates each.
        let p = Posterior::new([-2.0, 2.0], 1.0, 0.5, 1.0, 0.05, 10.0);
        let mu = |u: f64| 0.5 + 0.5 * (2.0 / (1.0 + ((u - 0.3) / 0.5f64).exp()) - 1.0);
        let points: Vec<Point> = [-1.0, -0.3, 0.2, 0.6, 1.2].map(|u| Point { u, mean: mu(u), n: 8 }).to_vec();
        let w = Posterior::weights(&p.log_posterior(&points));
        let [a, m, b] = p.quantiles(&w, [0.025, 0.5, 0.975]);
        assert!(a < 0.3 && 0.3 < b && (m - 0.3).abs() < 0.02 && b - a < 0.3, "{a} {m} {b}");
        // With no points the marginal of u* is flat: its median is the range's middle.
        let [m0] = p.quantiles(&Posterior::weights(&p.log_posterior(&[])), [0.5]);
        // (within a grid step: the cdf is interpolated between the grid points)
        assert!(m0.abs() < 4.0 / (GRID_U - 1) as f64, "{m0}");
    }

    #[test]
    fn the_pooled_spread_weighs_in_the_prior() {
        let (s, df) = pooled_sigma([&[1.0, 1.2][..], &[0.5][..]]);
        assert_eq!(df, DF_PRIOR + 1.0);
        assert!((s - ((DF_PRIOR * SIGMA_PRIOR * SIGMA_PRIOR + 0.02) / 3.0).sqrt()).abs() < 1e-15, "{s}");
        assert_eq!(pooled_sigma([&[1.0, 1.0, 1.0][..]; 100]).0, SIGMA_FLOOR);
    }

    #[test]
    fn probes_go_where_the_crossing_is_uncertain_and_within_the_budget() {
        // Only the two ends are known: the best probe is inside, not at an end.
        let p = Posterior::new([-2.0, 2.0], 1.0, 0.5, 1.0, 0.07, 10.0);
        let lp = p.log_posterior(&[Point { u: -2.0, mean: 0.95, n: 8 }, Point { u: 2.0, mean: 0.05, n: 8 }]);
        let cands: Vec<(f64, f64)> = (0..9).map(|i| (-2.0 + 0.5 * i as f64, i as f64)).collect();
        let batch = p.choose(&lp, &cands, &[8, 16], 3, 1000);
        assert_eq!(batch.len(), 3);
        assert!(batch.iter().all(|(level, _)| *level > 0.0 && *level < 8.0), "{batch:?}");
        // A budget for one item of 8 (16 jobs) only.
        assert_eq!(p.choose(&lp, &cands, &[8, 16], 3, 20).iter().map(|b| b.1).collect::<Vec<_>>(), [8]);
        assert!(p.choose(&lp, &cands, &[8, 16], 3, 15).is_empty());
    }
}
