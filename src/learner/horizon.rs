//! The finite-horizon gradient (docs/model.md §5.8): the gradient of the
//! mean predicted cost over the next `K` strides with the set-points held,
//! under the fitted linear model of §5 item 9, instead of the steady-state
//! cost of item 10.
//!
//! With `s_i` the state at the start of stride `i` and `J_i = F s_i + H p_i + d`
//! its cost, the state after the stride just learned from, `s_1`, is
//! measured and does not depend on the set-points to come; holding `p` from
//! then on, `s_{k+1} = A s_k + B p + c` gives
//! `s_k = A^{k-1} s_1 + sum_{j<k-1} A^j (B p + c)`, so
//! `d J_k / d p = F S_{k-1} B + H` with `S_m = sum_{j<m} A^j`, and the mean over
//! `k = 1..K` has the gradient `g_K = (F M_K B + H)^T`,
//! `M_K = (1/K) sum_{m=0}^{K-1} S_m`. `K = 1` is the myopic `H^T`; as `K`
//! grows `M_K -> (I - A)^-1` (when `A` is stable) at the rate `1/K`.

use nalgebra::SMatrix;

use super::lsq::{FitFailure, LinearModel};

/// Longest horizon accepted, in strides.
pub const MAX_GRADIENT_HORIZON: usize = 100_000;

/// `g_K = (F M_K B + H)^T` for `horizon = K >= 1` (docs/model.md §5.8).
///
/// Accumulates the row `F M_K` as `(1/K) sum_{m<K} sum_{j<m} F A^j` with
/// one row-times-matrix product per stride of the horizon (`O(16 K)`),
/// rather than forming powers of `A`. A non-finite result (the fitted
/// dynamics blow up over the horizon) is [`FitFailure::DivergingHorizon`].
pub fn horizon_gradient(m: &LinearModel, horizon: usize) -> Result<[f64; 8], FitFailure> {
    assert!(horizon >= 1, "the horizon is at least one stride");
    let mut power = m.f; // F A^j
    let mut partial = SMatrix::<f64, 1, 4>::zeros(); // F S_m
    let mut total = SMatrix::<f64, 1, 4>::zeros(); // sum_{m<K} F S_m
    for _ in 0..horizon {
        total += partial;
        partial += power;
        power *= m.a;
    }
    let row = total / horizon as f64;
    let g: [f64; 8] = std::array::from_fn(|k| (0..4).map(|i| row[i] * m.b[(i, k)]).sum::<f64>() + m.h[k]);
    if g.iter().all(|v| v.is_finite()) { Ok(g) } else { Err(FitFailure::DivergingHorizon { horizon }) }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix4, SVector, Vector4};

    use super::*;

    fn model() -> LinearModel {
        let a = Matrix4::from_fn(|i, j| if i == j { 0.6 } else { 0.07 * (i as f64 - j as f64) });
        let b = SMatrix::<f64, 4, 8>::from_fn(|i, k| 0.1 * ((i + 3 * k) % 5) as f64 - 0.2);
        let f = SMatrix::<f64, 1, 4>::from_row_slice(&[0.3, -0.1, 0.2, 0.05]);
        let h = SMatrix::<f64, 1, 8>::from_row_slice(&[1.0, -2.0, 0.5, 0.0, 0.25, -0.75, 3.0, 0.1]);
        LinearModel { a, b, f, h, cost_residual: 0.0, dynamics_residual: 0.0 }
    }

    /// The mean predicted cost over strides `1..=K` from `s_1` with `p` held.
    fn mean_cost(m: &LinearModel, s1: Vector4<f64>, p: &SVector<f64, 8>, horizon: usize) -> f64 {
        let (c, d) = (Vector4::new(0.01, -0.02, 0.03, 0.0), 0.05);
        let mut s = s1;
        let mut sum = 0.0;
        for _ in 0..horizon {
            sum += (m.f * s + m.h * p)[0] + d;
            s = m.a * s + m.b * p + c;
        }
        sum / horizon as f64
    }

    #[test]
    fn agrees_with_a_finite_difference_of_the_mean_predicted_cost() {
        let m = model();
        let s1 = Vector4::new(0.3, 0.01, -0.1, 0.35);
        let p = SVector::<f64, 8>::from_fn(|k, _| 0.3 - 0.01 * k as f64);
        for horizon in [1, 2, 5, 20] {
            let g = horizon_gradient(&m, horizon).unwrap();
            for k in 0..8 {
                let h = 1e-5;
                let (mut up, mut down) = (p, p);
                up[k] += h;
                down[k] -= h;
                let fd = (mean_cost(&m, s1, &up, horizon) - mean_cost(&m, s1, &down, horizon)) / (2.0 * h);
                assert!((g[k] - fd).abs() < 1e-8, "K = {horizon}, p[{k}]: {} vs {fd}", g[k]);
            }
        }
        // One stride: only the cost's direct dependence on p.
        assert_eq!(horizon_gradient(&m, 1).unwrap().as_slice(), m.h.as_slice());
    }

    #[test]
    fn long_horizons_approach_the_steady_state_gradient() {
        let m = model();
        let steady = m.gradient(true).unwrap();
        let gap = |horizon| {
            let g = horizon_gradient(&m, horizon).unwrap();
            (0..8).map(|k| (g[k] - steady[k]).abs()).fold(0.0, f64::max)
        };
        let (g100, g1000, g10000) = (gap(100), gap(1000), gap(10_000));
        assert!(g100 > 1e-4, "{g100}");
        // The gap falls as 1/K.
        assert!((g100 / g1000 - 10.0).abs() < 0.5, "{g100} {g1000}");
        assert!((g1000 / g10000 - 10.0).abs() < 0.1, "{g1000} {g10000}");
        assert!(g10000 < 0.02 * g100, "{g100} {g10000}");
    }

    #[test]
    fn diverging_dynamics_are_a_failure_with_its_message() {
        let mut m = model();
        m.a = Matrix4::identity() * 3.0;
        let e = horizon_gradient(&m, 5000).unwrap_err();
        assert_eq!(e, FitFailure::DivergingHorizon { horizon: 5000 });
        assert_eq!(e.to_string(), "fitted dynamics diverge over the gradient horizon of 5000 strides");
        // Unstable but short: finite.
        assert!(horizon_gradient(&m, 10).is_ok());
    }
}
