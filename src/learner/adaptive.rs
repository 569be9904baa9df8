//! The adaptive learning rate (docs/model.md §5.10): the seed paper's "variable
//! learning rate that turns down the learning rate when the internal model
//! is not accurate". The step is scaled by `1 / (1 + (r / r0)^2)`, with `r`
//! the internal model's cost residual and `r0` = `learner.adaptive_scale`:
//! the full step while the model predicts the cost to within well under
//! `r0`, half at `r0`, and falling as `r^-2` beyond, so a model that
//! predicts badly barely moves the set-points.

/// Default `r0`: the cost residual at which the step is halved.
pub const DEFAULT_SCALE: f64 = 1e-5;

/// `1 / (1 + (residual / scale)^2)` (docs/model.md §5.10).
pub fn rate_factor(residual: f64, scale: f64) -> f64 {
    let x = residual / scale;
    1.0 / (1.0 + x * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_at_the_scale_and_falls_as_the_inverse_square() {
        assert_eq!(rate_factor(0.0, 1e-5), 1.0);
        assert!((rate_factor(1e-5, 1e-5) - 0.5).abs() < 1e-15);
        assert!((rate_factor(3e-5, 1e-5) - 0.1).abs() < 1e-12);
        assert!((rate_factor(1e-3, 1e-5) * 1e4 - 1.0).abs() < 1e-3);
    }
}
