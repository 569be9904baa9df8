//! The designs against scipy's and SALib 1.6's own (fixtures written by a
//! script from the pinned SALib): Sobol' points, Saltelli layouts before
//! and after scaling, the log scale, Morris' grid.

use super::fixtures::{fixture, floats, ints, u64s, usize_of, weight};
use gaitsweep::design::sobol::Points;
use gaitsweep::design::{Design, Morris, Parameter, Problem, Saltelli, Scale, Sobol};

/// Per dimension, the wrapping sum of `q_i * weight(i)` over `points`.
fn digest(mut points: Points<'_>, d: usize, n: u64) -> Vec<u64> {
    let mut acc = vec![0u64; d];
    for i in 0..n {
        let q = points.next_integers().expect("within the sequence");
        let w = weight(i);
        for (a, qj) in acc.iter_mut().zip(q) {
            *a = a.wrapping_add(u64::from(*qj).wrapping_mul(w));
        }
    }
    acc
}

#[test]
fn the_plain_sobol_points_are_scipys() {
    let f = fixture("sobol_points.json");
    let plain = &f["plain"];
    let (d, n) = (usize_of(&plain["d"]), usize_of(&plain["n"]));
    let expect = ints(&plain["integers"]);
    let s = Sobol::new(d, None).unwrap();
    let mut q = vec![0u32; d];
    for i in 0..n {
        s.point_integers(i as u64, &mut q).unwrap();
        let got: Vec<i64> = q.iter().map(|x| i64::from(*x)).collect();
        assert_eq!(got, expect[i * d..(i + 1) * d], "point {i}");
    }
}

#[test]
fn the_first_2_20_points_of_64_dimensions_are_scipys() {
    let f = fixture("sobol_points.json");
    for case in f["digests"].as_array().unwrap() {
        let (d, n) = (usize_of(&case["d"]), case["n"].as_u64().unwrap());
        let s = Sobol::new(d, None).unwrap();
        assert_eq!(digest(s.points(), d, n), u64s(&case["digest"]), "{d} dimensions, {n} points");
    }
}

#[test]
fn every_direction_number_of_256_dimensions_is_scipys() {
    // Points 2^k - 1 and 2^k, k = 0..29: between them every direction number
    // of every dimension enters some point.
    let f = fixture("sobol_points.json");
    let sparse = &f["sparse"];
    let d = usize_of(&sparse["d"]);
    let s = Sobol::new(d, None).unwrap();
    let mut q = vec![0u32; d];
    for p in sparse["points"].as_array().unwrap() {
        let index = p["index"].as_u64().unwrap();
        s.point_integers(index, &mut q).unwrap();
        let got =
            q.iter().enumerate().fold(0u64, |a, (j, qj)| a.wrapping_add(u64::from(*qj).wrapping_mul(weight(j as u64))));
        assert_eq!(got.to_string(), p["digest"].as_str().unwrap(), "point {index}");
    }
}

fn rows(design: &impl Design) -> Vec<f64> {
    let d = design.parameters();
    let mut all = vec![0.0; design.rows() * d];
    for (r, row) in all.chunks_mut(d).enumerate() {
        design.unit_row(r, row);
    }
    all
}

#[test]
fn saltelli_layouts_are_salibs_to_the_bit_before_and_after_scaling() {
    let f = fixture("saltelli.json");
    for case in f["cases"].as_array().unwrap() {
        let (d, n, so) = (usize_of(&case["d"]), case["n"].as_u64().unwrap(), case["second_order"].as_bool().unwrap());
        let s = Saltelli::new(d, n, so, None).unwrap();
        let unit = rows(&s);
        let expect: Vec<f64> = ints(&case["unit"]).iter().map(|q| *q as f64 / (1u64 << 30) as f64).collect();
        assert_eq!(unit, expect, "unit cube, D {d}, N {n}, second order {so}");
        let bounds = case["bounds"].as_array().unwrap();
        let params = bounds
            .iter()
            .enumerate()
            .map(|(j, b)| {
                let b = floats(b);
                Parameter::new(&format!("x{j}"), b[0], b[1], Scale::Linear).unwrap()
            })
            .collect();
        let problem = Problem::new(params).unwrap();
        let mut scaled = vec![0.0; unit.len()];
        for (u, x) in unit.chunks(d).zip(scaled.chunks_mut(d)) {
            problem.scale_row(u, x);
        }
        let salib = floats(&case["scaled"]);
        assert!(scaled.iter().zip(&salib).all(|(a, b)| a.to_bits() == b.to_bits()), "scaled, D {d}, N {n}");
    }
}

#[test]
fn the_log_scale_agrees_with_salibs_logunif_to_some_ulps() {
    let f = fixture("saltelli.json");
    let log = &f["log"];
    let (lo, hi) = (log["lo"].as_f64().unwrap(), log["hi"].as_f64().unwrap());
    let p = Parameter::new("x", lo, hi, Scale::Log).unwrap();
    let ours: Vec<f64> = floats(&log["u"]).iter().map(|u| p.value(*u)).collect();
    let ulps =
        |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x.to_bits() as i64 - y.to_bits() as i64).abs()).max();
    let vs_salib = ulps(&ours, &floats(&log["salib"])).unwrap();
    let vs_numpy_power = ulps(&ours, &floats(&log["power"])).unwrap();
    eprintln!("log scale: at most {vs_salib} ulps from SALib's logunif, {vs_numpy_power} from numpy's lo*(hi/lo)**u");
    // SALib's exp(ln lo + u (ln hi - ln lo)) carries the rounding of ln lo
    // (about -11.5) into the exponent: it is itself some ulps off; the same
    // formula as ours with the C library's pow is within two.
    assert!(vs_salib <= 16, "{vs_salib} ulps");
    assert!(vs_numpy_power <= 2, "{vs_numpy_power} ulps");
    assert_eq!(ours[0], lo);
}

#[test]
fn morris_points_lie_on_numpys_grid() {
    let f = fixture("morris.json");
    for g in f["grids"].as_array().unwrap() {
        let levels = g["levels"].as_u64().unwrap();
        let allowed: Vec<u64> = floats(&g["lower"]).iter().chain(&floats(&g["upper"])).map(|x| x.to_bits()).collect();
        let m = Morris::new(3, 30, levels, levels).unwrap();
        let values = rows(&m);
        assert!(values.iter().all(|x| allowed.contains(&x.to_bits())), "levels {levels}");
        for a in &allowed {
            assert!(values.iter().any(|x| x.to_bits() == *a), "levels {levels}: level {} unused", f64::from_bits(*a));
        }
    }
    // SALib's own trajectories have the same structure as ours.
    for case in f["cases"].as_array().unwrap() {
        let (d, levels) = (usize_of(&case["d"]), case["levels"].as_u64().unwrap());
        let x = floats(&case["x"]);
        let g = f["grids"].as_array().unwrap().iter().find(|g| g["levels"].as_u64() == Some(levels)).unwrap();
        let allowed: Vec<u64> = floats(&g["lower"]).iter().chain(&floats(&g["upper"])).map(|x| x.to_bits()).collect();
        assert!(x.iter().all(|v| allowed.contains(&v.to_bits())), "SALib's points, levels {levels}, D {d}");
    }
}
