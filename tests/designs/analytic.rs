//! Known indices recovered: Ishigami's Sobol' indices and a linear model's,
//! within the bootstrap half-widths, on scrambled designs; a linear model's
//! elementary effects exactly.

use gaitsweep::design::{Design, Morris, Parameter, Problem, Saltelli, Scale};
use std::sync::Arc;

use gaitsweep::sensitivity::{Bootstrap, MorrisOutputs, SobolOutputs, SobolTable, Trajectories};

/// The indices of `f` on a scrambled Saltelli design over `problem`.
fn sobol_of(problem: &Problem, samples: u64, seed: u64, f: impl Fn(&[f64]) -> f64) -> SobolTable {
    let s = Saltelli::new(problem.len(), samples, true, Some(seed)).unwrap();
    let mut outputs = SobolOutputs::new(&s);
    let (mut u, mut x) = (vec![0.0; problem.len()], vec![0.0; problem.len()]);
    for row in 0..s.rows() {
        s.unit_row(row, &mut u);
        problem.scale_row(&u, &mut x);
        outputs.set(row, f(&x)).unwrap();
    }
    outputs.analyze(&Bootstrap::new(seed)).unwrap()
}

fn within(what: &str, estimate: f64, conf: f64, truth: f64) {
    assert!(conf > 0.0, "{what}: a half-width");
    assert!((estimate - truth).abs() <= conf, "{what}: {estimate} +- {conf} misses {truth}");
}

#[test]
fn ishigamis_indices_are_recovered_within_the_bootstrap_ranges() {
    let (a, b) = (7.0f64, 0.1f64);
    let pi = std::f64::consts::PI;
    // T. Ishigami and T. Homma 1990; the variances of A. Saltelli et al.,
    // "Global Sensitivity Analysis: The Primer", 2008.
    let v1 = 0.5 * (1.0 + b * pi.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * pi.powi(8) * 8.0 / 225.0;
    let v = v1 + v2 + v13;
    let (s1, st, s2) = ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v], [0.0, v13 / v, 0.0]);
    let params = (0..3).map(|j| Parameter::new(&format!("x{j}"), -pi, pi, Scale::Linear).unwrap()).collect();
    let problem = Problem::new(params).unwrap();
    let t = sobol_of(&problem, 1 << 12, 42, |x| x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin());
    for (j, row) in t.first.iter().enumerate() {
        within(&format!("S1[{j}]"), row.s1, row.s1_conf, s1[j]);
        within(&format!("ST[{j}]"), row.st, row.st_conf, st[j]);
        assert!((row.s1 - s1[j]).abs() < 0.03 && (row.st - st[j]).abs() < 0.03, "{row:?}");
    }
    for (p, pair) in t.second.iter().enumerate() {
        within(&format!("S2[{}, {}]", pair.i, pair.j), pair.s2, pair.s2_conf, s2[p]);
    }
}

#[test]
fn a_linear_models_indices_are_its_shares_of_the_variance() {
    // y = sum a_j x_j, x_j uniform on [lo_j, hi_j]: S1_j = ST_j = a_j^2
    // (hi_j - lo_j)^2 / 12 over the sum; no interactions.
    let coef = [1.0, -2.0, 0.5, 3.0];
    let ranges = [(0.0, 1.0), (-1.0, 1.0), (10.0, 14.0), (2e-3, 3e-3)];
    let params =
        ranges.iter().enumerate().map(|(j, r)| Parameter::new(&format!("x{j}"), r.0, r.1, Scale::Linear).unwrap());
    let problem = Problem::new(params.collect()).unwrap();
    let var: Vec<f64> = coef.iter().zip(&ranges).map(|(c, r)| c * c * (r.1 - r.0) * (r.1 - r.0) / 12.0).collect();
    let total: f64 = var.iter().sum();
    let t = sobol_of(&problem, 1 << 11, 3, |x| x.iter().zip(&coef).map(|(x, c)| x * c).sum());
    for (j, row) in t.first.iter().enumerate() {
        within(&format!("S1[{j}]"), row.s1, row.s1_conf, var[j] / total);
        within(&format!("ST[{j}]"), row.st, row.st_conf, var[j] / total);
    }
    for pair in &t.second {
        within(&format!("S2[{}, {}]", pair.i, pair.j), pair.s2, pair.s2_conf, 0.0);
    }
    // x3's share is 3e-7 of the variance.
    assert!(t.first[3].st.abs() < 1e-3, "{:?}", t.first[3]);
}

#[test]
fn a_linear_models_elementary_effects_are_its_slopes_in_the_unit_cube() {
    // In the unit cube y = sum a_j (hi_j - lo_j) u_j (+ const), and on a
    // log scale ln x = ln lo + u ln(hi/lo): every effect is that slope.
    let params = vec![
        Parameter::new("a", -1.0, 3.0, Scale::Linear).unwrap(),
        Parameter::new("b", 0.0, 0.5, Scale::Linear).unwrap(),
        Parameter::new("c", 1e-4, 1e-2, Scale::Log).unwrap(),
    ];
    let problem = Problem::new(params).unwrap();
    let m = Morris::new(3, 30, 6, 17).unwrap();
    let mut outputs = MorrisOutputs::new(Arc::new(Trajectories::of(&m)));
    let (mut u, mut x) = ([0.0; 3], [0.0; 3]);
    for row in 0..m.rows() {
        m.unit_row(row, &mut u);
        problem.scale_row(&u, &mut x);
        outputs.set(row, 2.0 * x[0] - 4.0 * x[1] + x[2].ln()).unwrap();
    }
    let t = outputs.analyze(&Bootstrap::new(1)).unwrap();
    let slopes = [2.0 * 4.0, -4.0 * 0.5, 100f64.ln()];
    for (row, slope) in t.rows.iter().zip(slopes) {
        assert!((row.mu - slope).abs() < 1e-9, "{row:?}");
        assert!((row.mu_star - slope.abs()).abs() < 1e-9, "{row:?}");
        assert!(row.sigma < 1e-9 && row.mu_star_conf < 1e-9, "{row:?}");
    }
    assert_eq!((t.trajectories, t.dropped), (30, 0));
}
