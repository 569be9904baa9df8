//! Sobol' indices from the outputs of a Saltelli layout: SALib 1.6's
//! `SALib.analyze.sobol.analyze(problem, Y, calc_second_order)` (without
//! groups, `parallel=False`).
//!
//! SALib first normalises the outputs, `Y <- (Y - mean Y) / std Y`
//! (population standard deviation, over every row), then splits them into
//! `A`, `AB^j`, `[BA^j]`, `B` by position in the block and estimates, with
//! `V = var([A, B])` (the `2N` values, `ddof = 0`):
//!
//! - first order (A. Saltelli et al., "Variance based sensitivity analysis
//!   of model output. Design and estimator for the total sensitivity
//!   index", Comput. Phys. Commun. 181, 259-270, 2010):
//!   `S1_j = mean(B (AB^j - A)) / V`;
//! - total order (Jansen's, same paper): `ST_j = 0.5 mean((A - AB^j)^2) / V`;
//! - second order (Saltelli 2002): `S2_jk = mean(BA^j AB^k - A B) / V - S1_j
//!   - S1_k`, for `j < k`;
//!
//! each 0 where `V <= eps` (SALib's guard; its other guard, a range of
//! `[A, B]` below `eps`, implies this one). Constant outputs (`std Y = 0`)
//! give NaN normalised outputs in SALib and then, through the same guard,
//! all indices 0: so here. The sums are numpy's (pairwise), so the point
//! estimates equal SALib's to the last bits. The half-widths are
//! `z * std(ddof=1)` of each index over the bootstrap resamples of the `N`
//! samples (one resample of sample indices for all indices, as SALib).

use super::numpy::Order;
use super::{AnalysisError, Bootstrap, RowValues};
use crate::design::{Design, Saltelli, block_len};

/// numpy's `np.finfo(float).eps`, SALib's threshold on the variance.
const EPS: f64 = f64::EPSILON;

/// The outputs of one measure at the rows of a Saltelli layout.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolOutputs {
    parameters: usize,
    second_order: bool,
    values: RowValues,
}

/// One parameter's first- and total-order indices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrder {
    /// The parameter's column in the design.
    pub parameter: usize,
    pub s1: f64,
    pub s1_conf: f64,
    pub st: f64,
    pub st_conf: f64,
}

/// One pair's second-order index (`i < j`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrder {
    pub i: usize,
    pub j: usize,
    pub s2: f64,
    pub s2_conf: f64,
}

/// The indices of one measure: a row per parameter, a row per pair (with
/// second order), and how many samples were used and left out.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolTable {
    pub first: Vec<FirstOrder>,
    pub second: Vec<SecondOrder>,
    /// Samples with an output at every row of their block.
    pub samples: usize,
    /// Samples left out: some row without output.
    pub dropped: usize,
}

/// The normalised outputs of the complete samples, by role.
struct Blocks<'a> {
    y: &'a [f64],
    kept: &'a [usize],
    d: usize,
    len: usize,
    mean: f64,
    std: f64,
}

impl Blocks<'_> {
    /// The normalised output at position `pos` of kept sample `i`.
    fn at(&self, i: usize, pos: usize) -> f64 {
        (self.y[self.kept[i] * self.len + pos] - self.mean) / self.std
    }
    fn a(&self, i: usize) -> f64 {
        self.at(i, 0)
    }
    fn ab(&self, i: usize, j: usize) -> f64 {
        self.at(i, 1 + j)
    }
    fn ba(&self, i: usize, j: usize) -> f64 {
        self.at(i, 1 + self.d + j)
    }
    fn b(&self, i: usize) -> f64 {
        self.at(i, self.len - 1)
    }
}

/// The indices of one set of samples (all of them, or a resample): `S1`,
/// `ST` per parameter, `S2` per pair `j < k` in SALib's order.
struct Estimates {
    s1: Vec<f64>,
    st: Vec<f64>,
    s2: Vec<f64>,
}

/// SALib's estimators on the samples `pick(0 .. n)`.
fn estimates(bl: &Blocks, n: usize, second_order: bool, pick: &impl Fn(usize) -> usize) -> Estimates {
    let pw = Order::Pairwise;
    let var = pw.var(2 * n, 0, &|i| if i < n { bl.a(pick(i)) } else { bl.b(pick(i - n)) });
    let ratio = |num: f64| if var > EPS { num / var } else { 0.0 };
    let s1: Vec<f64> = (0..bl.d)
        .map(|j| {
            ratio(pw.mean(n, &|i| {
                let p = pick(i);
                bl.b(p) * (bl.ab(p, j) - bl.a(p))
            }))
        })
        .collect();
    let st = (0..bl.d)
        .map(|j| {
            ratio(
                0.5 * pw.mean(n, &|i| {
                    let p = pick(i);
                    let x = bl.a(p) - bl.ab(p, j);
                    x * x
                }),
            )
        })
        .collect();
    let mut s2 = Vec::new();
    if second_order {
        for j in 0..bl.d {
            for k in j + 1..bl.d {
                let vjk = ratio(pw.mean(n, &|i| {
                    let p = pick(i);
                    bl.ba(p, j) * bl.ab(p, k) - bl.a(p) * bl.b(p)
                }));
                s2.push(vjk - s1[j] - s1[k]);
            }
        }
    }
    Estimates { s1, st, s2 }
}

impl SobolOutputs {
    /// No outputs yet, for the rows of `design`.
    pub fn new(design: &Saltelli) -> SobolOutputs {
        SobolOutputs::with_layout(design.parameters(), design.samples(), design.second_order())
    }

    /// No outputs yet, for a layout of `samples` samples of `parameters`
    /// parameters (SALib's `N` and `D`).
    pub fn with_layout(parameters: usize, samples: usize, second_order: bool) -> SobolOutputs {
        let rows = samples * block_len(parameters, second_order);
        SobolOutputs { parameters, second_order, values: RowValues::new(rows) }
    }

    /// The output at design row `row` (NaN: none).
    pub fn set(&mut self, row: usize, value: f64) -> Result<(), AnalysisError> {
        self.values.set(row, value)
    }

    /// The indices, with bootstrap half-widths.
    pub fn analyze(&self, bootstrap: &Bootstrap) -> Result<SobolTable, AnalysisError> {
        let z = bootstrap.z()?;
        let (d, len) = (self.parameters, block_len(self.parameters, self.second_order));
        let total = self.values.rows() / len;
        let kept = self.values.complete_units(len);
        let n = kept.len();
        if n < 2 {
            return Err(AnalysisError::TooFewComplete { complete: n, total, unit: "samples" });
        }
        let y = &self.values.values;
        let row = |r: usize| y[kept[r / len] * len + r % len];
        let pw = Order::Pairwise;
        let (mean, std) = (pw.mean(n * len, &row), pw.std(n * len, 0, &row));
        let bl = Blocks { y, kept: &kept, d, len, mean, std };
        let point = estimates(&bl, n, self.second_order, &|i| i);
        let mut boot = Vec::with_capacity(bootstrap.num_resamples);
        bootstrap.resamples(n, |picks| boot.push(estimates(&bl, n, self.second_order, &|i| picks[i])));
        let conf = |of: &dyn Fn(&Estimates) -> f64| z * pw.std(boot.len(), 1, &|b| of(&boot[b]));
        let first = (0..d)
            .map(|j| FirstOrder {
                parameter: j,
                s1: point.s1[j],
                s1_conf: conf(&|e| e.s1[j]),
                st: point.st[j],
                st_conf: conf(&|e| e.st[j]),
            })
            .collect();
        let pairs = (0..d).flat_map(|i| (i + 1..d).map(move |j| (i, j)));
        let second = pairs
            .enumerate()
            .take(point.s2.len())
            .map(|(p, (i, j))| SecondOrder { i, j, s2: point.s2[p], s2_conf: conf(&|e| e.s2[p]) })
            .collect();
        Ok(SobolTable { first, second, samples: n, dropped: total - n })
    }
}
