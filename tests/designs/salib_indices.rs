//! The indices against SALib 1.6's `analyze.sobol.analyze` and
//! `analyze.morris.analyze` on the same outputs (fixtures written by a
//! script from the pinned SALib): point estimates to 1e-9 (absolute below
//! 1, relative above), bootstrap half-widths of the same size.

use super::fixtures::{close, fixture, floats, usize_of, worst};
use std::sync::Arc;

use gaitsweep::sensitivity::{Bootstrap, MorrisOutputs, SobolOutputs, SobolTable, Trajectories};
use serde_json::Value;

const TOL: f64 = 1e-9;

/// Ours against SALib's; the largest difference.
fn compare(case: &str, what: &str, ours: &[f64], salib: &[f64]) -> f64 {
    assert_eq!(ours.len(), salib.len(), "{case} {what}");
    for (a, b) in ours.iter().zip(salib) {
        assert!(close(*a, *b, TOL), "{case} {what}: ours {ours:?}, SALib's {salib:?}");
        // Stricter than promised: numpy's order of summation is reproduced
        // (sensitivity::numpy), so the bits are SALib's.
        assert_eq!(a.to_bits(), b.to_bits(), "{case} {what}: ours {ours:?}, SALib's {salib:?}");
    }
    worst(ours, salib)
}

/// Both bootstraps estimate one standard deviation from 100 resamples:
/// their ratio stays well within [0.5, 2]; zero stays zero.
fn same_size(case: &str, what: &str, ours: &[f64], salib: &[f64]) {
    for (a, b) in ours.iter().zip(salib) {
        if *b == 0.0 {
            assert_eq!(*a, 0.0, "{case} {what}: ours {ours:?}, SALib's {salib:?}");
        } else {
            assert!((0.5..2.0).contains(&(a / b)), "{case} {what}: ours {ours:?}, SALib's {salib:?}");
        }
    }
}

fn sobol_table(case: &Value, seed: u64) -> SobolTable {
    let (d, n, so) = (usize_of(&case["d"]), usize_of(&case["n"]), case["second_order"].as_bool().unwrap());
    let mut outputs = SobolOutputs::with_layout(d, n, so);
    let y = floats(&case["y"]);
    // Any order: the rows go in from the last.
    for (row, v) in y.iter().enumerate().rev() {
        outputs.set(row, *v).unwrap();
    }
    outputs.analyze(&Bootstrap::new(seed)).unwrap()
}

#[test]
fn sobol_indices_equal_salibs() {
    let f = fixture("sobol_analyze.json");
    let mut worst_seen = 0.0f64;
    for case in f["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let t = sobol_table(case, 5);
        let s = &case["salib"];
        assert_eq!(t.dropped, usize_of(&case["dropped"]), "{name}");
        assert_eq!(t.samples + t.dropped, usize_of(&case["n"]), "{name}");
        let col = |f: fn(&gaitsweep::sensitivity::FirstOrder) -> f64| t.first.iter().map(f).collect::<Vec<_>>();
        worst_seen = worst_seen.max(compare(name, "S1", &col(|r| r.s1), &floats(&s["S1"])));
        worst_seen = worst_seen.max(compare(name, "ST", &col(|r| r.st), &floats(&s["ST"])));
        same_size(name, "S1_conf", &col(|r| r.s1_conf), &floats(&s["S1_conf"]));
        same_size(name, "ST_conf", &col(|r| r.st_conf), &floats(&s["ST_conf"]));
        if case["second_order"].as_bool().unwrap() {
            let s2: Vec<f64> = t.second.iter().map(|p| p.s2).collect();
            worst_seen = worst_seen.max(compare(name, "S2", &s2, &floats(&s["S2"])));
            let s2c: Vec<f64> = t.second.iter().map(|p| p.s2_conf).collect();
            same_size(name, "S2_conf", &s2c, &floats(&s["S2_conf"]));
            let pairs: Vec<(usize, usize)> = t.second.iter().map(|p| (p.i, p.j)).collect();
            let d = usize_of(&case["d"]);
            assert_eq!(pairs, (0..d).flat_map(|i| (i + 1..d).map(move |j| (i, j))).collect::<Vec<_>>());
        } else {
            assert!(t.second.is_empty());
        }
    }
    eprintln!("Sobol' point estimates: at most {worst_seen:e} from SALib's");
}

#[test]
fn morris_measures_equal_salibs() {
    let f = fixture("morris.json");
    let mut worst_seen = 0.0f64;
    for case in f["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let (d, levels) = (usize_of(&case["d"]), case["levels"].as_u64().unwrap());
        let tr = Arc::new(Trajectories::from_points(d, levels, &floats(&case["x"])).unwrap());
        let mut outputs = MorrisOutputs::new(tr);
        let y = floats(&case["y"]);
        let mut order: Vec<usize> = (0..y.len()).collect();
        order.reverse();
        order.rotate_left(y.len() / 3);
        for row in order {
            outputs.set(row, y[row]).unwrap();
        }
        let t = outputs.analyze(&Bootstrap::new(8)).unwrap();
        assert_eq!(
            (t.dropped, t.trajectories + t.dropped),
            (usize_of(&case["dropped"]), usize_of(&case["r"])),
            "{name}"
        );
        let s = &case["salib"];
        let col = |f: fn(&gaitsweep::sensitivity::MorrisRow) -> f64| t.rows.iter().map(f).collect::<Vec<_>>();
        worst_seen = worst_seen.max(compare(name, "mu", &col(|r| r.mu), &floats(&s["mu"])));
        worst_seen = worst_seen.max(compare(name, "mu_star", &col(|r| r.mu_star), &floats(&s["mu_star"])));
        worst_seen = worst_seen.max(compare(name, "sigma", &col(|r| r.sigma), &floats(&s["sigma"])));
        same_size(name, "mu_star_conf", &col(|r| r.mu_star_conf), &floats(&s["mu_star_conf"]));
    }
    eprintln!("Morris point estimates: at most {worst_seen:e} from SALib's");
}

#[test]
fn the_bootstrap_is_seeded_and_leaves_the_point_estimates_alone() {
    let f = fixture("sobol_analyze.json");
    let case = &f["cases"][0];
    let (a, b, c) = (sobol_table(case, 1), sobol_table(case, 1), sobol_table(case, 2));
    assert_eq!(a, b);
    assert_ne!(a.first[0].s1_conf, c.first[0].s1_conf);
    assert_eq!((a.first[0].s1, a.first[0].st), (c.first[0].s1, c.first[0].st));
}

#[test]
fn the_normal_quantile_is_scipys() {
    let f = fixture("sobol_analyze.json");
    for pair in f["z"].as_array().unwrap() {
        let (conf, z) = (pair[0].as_f64().unwrap(), pair[1].as_f64().unwrap());
        let ours = gaitsweep::sensitivity::normal::quantile(0.5 + conf / 2.0);
        assert!((ours - z).abs() <= 4.0 * f64::EPSILON * z, "conf_level {conf}: {ours} against scipy's {z}");
    }
}
