//! The seeded designs and the bootstrap, pinned: digests of their bytes for
//! one seed, recorded from this implementation. They are not SALib's (its
//! draws are numpy's); they guard what gaitsweep promises, that one spec
//! and seed give the same design and table on every platform and in every
//! later version, so a change to the ChaCha streams or to the order of the
//! draws shows here.

use super::fixtures::weight;
use gaitsweep::design::{Design, Morris, Saltelli, Sample};
use std::sync::Arc;

use gaitsweep::sensitivity::{Bootstrap, MorrisOutputs, SobolOutputs, Trajectories};

/// The wrapping sum of `bits(x_i) * weight(i)` over `xs`.
fn digest(xs: impl IntoIterator<Item = f64>) -> u64 {
    xs.into_iter().enumerate().fold(0u64, |a, (i, x)| a.wrapping_add(x.to_bits().wrapping_mul(weight(i as u64))))
}

fn design_digest(d: &impl Design) -> u64 {
    let mut x = vec![0.0; d.parameters()];
    digest((0..d.rows()).flat_map(|r| {
        d.unit_row(r, &mut x);
        x.clone()
    }))
}

#[test]
fn seeded_designs_are_pinned() {
    let got = [
        design_digest(&Saltelli::new(4, 64, true, Some(2024)).unwrap()),
        design_digest(&Morris::new(4, 20, 6, 2024).unwrap()),
        design_digest(&Sample::latin(4, 50, 2024).unwrap()),
        design_digest(&Sample::random(4, 50, 2024).unwrap()),
    ];
    assert_eq!(got, [2092425922811527168, 6059191910295400615, 12861562276412197702, 9491579559475879312]);
}

#[test]
fn bootstrap_half_widths_are_pinned() {
    let s = Saltelli::new(3, 32, true, Some(7)).unwrap();
    let mut sobol = SobolOutputs::new(&s);
    let mut u = [0.0; 3];
    for r in 0..s.rows() {
        s.unit_row(r, &mut u);
        sobol.set(r, u[0] + u[1] * u[2] * 4.0).unwrap();
    }
    let t = sobol.analyze(&Bootstrap::new(2024)).unwrap();
    let sobol_conf =
        digest(t.first.iter().flat_map(|r| [r.s1_conf, r.st_conf]).chain(t.second.iter().map(|p| p.s2_conf)));
    let m = Morris::new(3, 10, 4, 7).unwrap();
    let mut morris = MorrisOutputs::new(Arc::new(Trajectories::of(&m)));
    for r in 0..m.rows() {
        m.unit_row(r, &mut u);
        morris.set(r, u[0] * u[1] + u[2]).unwrap();
    }
    let t = morris.analyze(&Bootstrap::new(2024)).unwrap();
    let morris_conf = digest(t.rows.iter().map(|r| r.mu_star_conf));
    assert_eq!([sobol_conf, morris_conf], [12339183650760651249, 1041195873769110477]);
}
