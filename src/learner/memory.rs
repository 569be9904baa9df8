//! The learner's context memory (docs/model.md §5 items 3, 4, 11): a linear map
//! from the sensed belt speeds (the context) to the set-points and energy
//! that were good in that context.

use crate::model::SetPoints;

/// `p_mem = c0 + S (ctx - ctx0)`, `E_mem = E0 + e (ctx - ctx0)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Memory {
    pub c0: SetPoints,
    pub ctx0: [f64; 2],
    /// `S`, 8 x 2.
    pub s: [[f64; 2]; 8],
    pub e0: f64,
    /// `e`, 1 x 2.
    pub e: [f64; 2],
}

impl Memory {
    pub fn new(c0: SetPoints, ctx0: [f64; 2], e0: f64) -> Self {
        Memory { c0, ctx0, s: [[0.0; 2]; 8], e0, e: [0.0; 2] }
    }

    fn delta(&self, ctx: &[f64; 2]) -> [f64; 2] {
        [ctx[0] - self.ctx0[0], ctx[1] - self.ctx0[1]]
    }

    /// `p_mem` for a context (item 3).
    pub fn control(&self, ctx: &[f64; 2]) -> SetPoints {
        control_with(&self.c0, &self.s, self.delta(ctx))
    }

    /// `E_mem` for a context (item 3).
    pub fn energy(&self, ctx: &[f64; 2]) -> f64 {
        energy_with(self.e0, &self.e, self.delta(ctx))
    }

    /// Item 11: one step of `S -= mu grad_S |p_good - p_mem(S)|` and
    /// `e -= mu grad_e |J_hat - E_mem(e)|`, both gradients by forward
    /// differences of step `h`, one entry at a time, at the current `S` and `e`.
    pub fn form(&mut self, p_good: &SetPoints, j_hat: f64, ctx: &[f64; 2], mu: f64, h: f64) {
        let d = self.delta(ctx);
        // |p_good - p_mem(S)| over its 8 squared terms: a step in row k of S
        // moves term k only, so each difference replaces that one term and
        // sums the 8 in the same order (the same bits as summing afresh).
        let term = |k: usize, s: &[f64; 2]| {
            let pm = control_component(self.c0[k], s, d);
            (p_good[k] - pm) * (p_good[k] - pm)
        };
        let terms: [f64; 8] = std::array::from_fn(|k| term(k, &self.s[k]));
        let base = terms.iter().sum::<f64>().sqrt();
        let mut grad_s = [[0.0; 2]; 8];
        for k in 0..8 {
            for j in 0..2 {
                let mut row = self.s[k];
                row[j] += h;
                let mut stepped = terms;
                stepped[k] = term(k, &row);
                grad_s[k][j] = (stepped.iter().sum::<f64>().sqrt() - base) / h;
            }
        }
        let energy_error = |e: &[f64; 2]| (j_hat - energy_with(self.e0, e, d)).abs();
        let base_e = energy_error(&self.e);
        let mut grad_e = [0.0; 2];
        for (j, g) in grad_e.iter_mut().enumerate() {
            let mut e = self.e;
            e[j] += h;
            *g = (energy_error(&e) - base_e) / h;
        }
        for (row, grad) in self.s.iter_mut().zip(grad_s) {
            for (s, g) in row.iter_mut().zip(grad) {
                *s -= mu * g;
            }
        }
        for (e, g) in self.e.iter_mut().zip(grad_e) {
            *e -= mu * g;
        }
    }
}

fn control_with(c0: &SetPoints, s: &[[f64; 2]; 8], d: [f64; 2]) -> SetPoints {
    SetPoints::from_fn(|k| control_component(c0[k], &s[k], d))
}

/// Component `k` of `p_mem`: `c0_k + S_k0 d_0 + S_k1 d_1`.
#[inline(always)]
fn control_component(c0: f64, s: &[f64; 2], d: [f64; 2]) -> f64 {
    c0 + s[0] * d[0] + s[1] * d[1]
}

fn energy_with(e0: f64, e: &[f64; 2], d: [f64; 2]) -> f64 {
    e0 + e[0] * d[0] + e[1] * d[1]
}

/// The weight of the pull towards memory (item 4): `kappa` when the cosine
/// `c` is undefined, else `kappa ((1 + c) / 2)^power`, and 0 when `c < 0`.
pub fn memory_weight(kappa: f64, cosine: Option<f64>, power: f64) -> f64 {
    match cosine {
        None => kappa,
        Some(c) if c < 0.0 => 0.0,
        Some(c) => kappa * crate::math::powf((1.0 + c) / 2.0, power),
    }
}

/// `c = d . (-g) / (|d| |g|)`, undefined when `d = 0` or `g = 0` (item 4).
pub fn cosine_to_descent(d: &[f64; 8], g: &[f64; 8]) -> Option<f64> {
    let nd = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    let ng = g.iter().map(|x| x * x).sum::<f64>().sqrt();
    if nd == 0.0 || ng == 0.0 {
        return None;
    }
    let dot: f64 = d.iter().zip(g).map(|(a, b)| -a * b).sum();
    Some(dot / (nd * ng))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_cases() {
        assert_eq!(memory_weight(0.01, None, 10.0), 0.01);
        assert_eq!(memory_weight(0.01, Some(-0.1), 10.0), 0.0);
        assert_eq!(memory_weight(0.01, Some(1.0), 10.0), 0.01);
        assert!((memory_weight(0.01, Some(0.0), 10.0) - 0.01 / 1024.0).abs() < 1e-18);
        assert!((memory_weight(0.01, Some(0.5), 2.0) - 0.01 * 0.5625).abs() < 1e-18);
    }

    #[test]
    fn cosine_cases() {
        let d = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let g = [-2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(cosine_to_descent(&d, &g), Some(1.0));
        let g2 = [0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(cosine_to_descent(&d, &g2), Some(0.0));
        assert_eq!(cosine_to_descent(&d, &[0.0; 8]), None);
        assert_eq!(cosine_to_descent(&[0.0; 8], &g), None);
    }

    #[test]
    fn formation_moves_memory_towards_the_good_parameters() {
        let mut m = Memory::new(SetPoints([0.3; 8]), [-0.35, -0.35], 0.051);
        let ctx = [-0.5, -0.25];
        let target = SetPoints([0.31; 8]);
        let before = m.control(&ctx);
        for _ in 0..200 {
            m.form(&target, 0.04, &ctx, 0.03, 1e-4);
        }
        let after = m.control(&ctx);
        let err = |p: SetPoints| p.iter().zip(target.iter()).map(|(a, b)| (a - b).abs()).sum::<f64>();
        assert!(err(after) < err(before) * 0.5, "{} -> {}", err(before), err(after));
        assert!((m.energy(&ctx) - 0.04).abs() < (0.051f64 - 0.04).abs());
        // No change in the reference context: ctx - ctx0 = 0 there.
        assert_eq!(m.control(&[-0.35, -0.35]), SetPoints([0.3; 8]));
    }
}
