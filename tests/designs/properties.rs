//! Properties over many seeds and sizes: the scramble keeps the Sobol'
//! net structure, the Latin hypercube its strata, and an analysis is the
//! same whatever order its rows come in. The cases come from a fixed seed
//! (as every proptest of this crate): the same cases on every run.

use gaitsweep::design::{Design, Saltelli, Sample, Sobol};
use gaitsweep::sensitivity::{Bootstrap, SobolOutputs};
use proptest::prelude::*;
use proptest::test_runner::{RngAlgorithm, RngSeed};

/// 48 cases a property, drawn from a fixed seed, nothing persisted.
fn budget() -> ProptestConfig {
    ProptestConfig {
        cases: 48,
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(0x6761_6974_7377_6565),
        ..ProptestConfig::default()
    }
}

/// How many of the first `2^m` points fall in each box of `2^k` by
/// `2^(m-k)` in dimensions (0, 1), flattened.
fn box_counts(s: &Sobol, m: u32, k: u32) -> Vec<u32> {
    let mut counts = vec![0u32; 1 << m];
    let mut q = vec![0u32; s.dims()];
    for i in 0..(1u64 << m) {
        s.point_integers(i, &mut q).unwrap();
        let (a, b) = (q[0] >> (30 - k), q[1] >> (30 - (m - k)));
        counts[((a << (m - k)) | b) as usize] += 1;
    }
    counts
}

/// Every elementary box of the first `2^m` scrambled points of dimensions
/// 0 and 1 holds one point.
fn check_net(seed: u64, m: u32) -> Result<(), TestCaseError> {
    let s = Sobol::new(3, Some(seed)).unwrap();
    for k in 0..=m {
        prop_assert!(box_counts(&s, m, k).iter().all(|c| *c == 1), "m {} k {}", m, k);
    }
    Ok(())
}

#[test]
fn a_scramble_that_once_broke_the_net_keeps_it() {
    // The case this property once shrank a failure to, while the scramble
    // was being written: kept as a fixed case.
    check_net(3487891578440273767, 3).unwrap();
}

proptest! {
    #![proptest_config(budget())]

    #[test]
    fn scrambled_points_stay_a_0_m_2_net(seed in any::<u64>(), m in 1u32..=9) {
        // Dimensions 0 and 1 of Sobol' are a (0, 2)-sequence: the first 2^m
        // points put one point in every elementary box of volume 2^-m. A
        // linear matrix scramble and a digital shift keep that.
        check_net(seed, m)?;
    }

    #[test]
    fn scrambled_coordinates_are_stratified_in_every_dimension(seed in any::<u64>(), m in 1u32..=8, d in 1usize..40) {
        let s = Sobol::new(d, Some(seed)).unwrap();
        let mut seen = vec![vec![false; 1 << m]; d];
        let mut q = vec![0u32; d];
        for i in 0..(1u64 << m) {
            s.point_integers(i, &mut q).unwrap();
            for (j, qj) in q.iter().enumerate() {
                let cell = (qj >> (30 - m)) as usize;
                prop_assert!(!seen[j][cell], "dimension {} cell {} twice", j, cell);
                seen[j][cell] = true;
            }
        }
    }

    #[test]
    fn latin_hypercubes_have_one_point_per_stratum(seed in any::<u64>(), n in 1u64..200, d in 1usize..6) {
        let s = Sample::latin(d, n, seed).unwrap();
        let mut x = vec![0.0; d];
        let mut seen = vec![vec![false; n as usize]; d];
        for r in 0..s.rows() {
            s.unit_row(r, &mut x);
            for j in 0..d {
                let cell = ((x[j] * n as f64).floor() as usize).min(n as usize - 1);
                prop_assert!(!seen[j][cell]);
                seen[j][cell] = true;
            }
        }
    }

    #[test]
    fn an_analysis_does_not_depend_on_the_order_rows_come_in(seed in any::<u64>(), missing in 0usize..40) {
        let s = Saltelli::new(3, 16, true, Some(seed)).unwrap();
        let f = |r: usize| {
            let mut u = [0.0; 3];
            s.unit_row(r, &mut u);
            if r == missing * 3 { f64::NAN } else { (6.0 * u[0]).sin() + u[1] * u[1] * (1.0 + u[2]) }
        };
        let mut in_order = SobolOutputs::new(&s);
        let mut shuffled = SobolOutputs::new(&s);
        for r in 0..s.rows() {
            in_order.set(r, f(r)).unwrap();
        }
        // A permutation of the rows: r -> (r * 37 + seed) mod rows (37 is
        // prime to 128).
        for i in 0..s.rows() {
            let r = (i * 37 + (seed % 128) as usize) % s.rows();
            shuffled.set(r, f(r)).unwrap();
        }
        let b = Bootstrap::new(seed);
        let (a, c) = (in_order.analyze(&b).unwrap(), shuffled.analyze(&b).unwrap());
        prop_assert_eq!(&a, &c);
        prop_assert_eq!(a.dropped, 1);
    }

    #[test]
    fn sobol_indices_ignore_the_outputs_scale_and_offset(seed in any::<u64>(), scale in 1e-6f64..1e6, offset in -1e3f64..1e3) {
        // SALib normalises the outputs first.
        let s = Saltelli::new(2, 32, false, Some(seed)).unwrap();
        let mut plain = SobolOutputs::new(&s);
        let mut moved = SobolOutputs::new(&s);
        for r in 0..s.rows() {
            let mut u = [0.0; 2];
            s.unit_row(r, &mut u);
            let y = u[0] + 2.0 * u[1] * u[1];
            plain.set(r, y).unwrap();
            moved.set(r, scale * y + offset).unwrap();
        }
        let b = Bootstrap::new(1);
        let (p, m) = (plain.analyze(&b).unwrap(), moved.analyze(&b).unwrap());
        for (x, y) in p.first.iter().zip(&m.first) {
            prop_assert!((x.s1 - y.s1).abs() < 1e-9 && (x.st - y.st).abs() < 1e-9, "{:?} {:?}", x, y);
        }
    }
}
