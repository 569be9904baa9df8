//! The qualitative signatures of each circumstance of the paper, over
//! several seeds (docs/model.md §1, §7, §8, §10): signs and directions, not one
//! lucky run.
#![allow(clippy::field_reassign_with_default)]

use gaitsweep::config::Config;
use gaitsweep::job::Job;
use gaitsweep::metrics::{PhaseMetrics, PhaseSummary};
use gaitsweep::protocol::Protocol;

const SEEDS: [u64; 4] = [1, 2, 3, 4];

fn run(
    protocol: &str,
    sets: &[(&str, &str)],
    seed: u64,
) -> (Vec<PhaseSummary>, Vec<(f64, f64)>, Vec<gaitsweep::job::StrideRecord>) {
    let mut c = Config::default();
    c.protocol = Protocol::preset(protocol).unwrap_or_else(|| panic!("built-in {protocol}"));
    for (p, v) in sets {
        c.set_str(p, v).unwrap();
    }
    let job = Job::new(c).unwrap();
    let mut metrics = PhaseMetrics::of(&job);
    let mut recorder = gaitsweep::job::Recorder::every(1);
    let r = job.run(seed, &mut [&mut metrics, &mut recorder]);
    assert!(!r.fell(), "{protocol} {sets:?} seed {seed}: {:?}", r.fall);
    let stats = metrics.stats();
    let extras = stats.iter().map(|s| (s.gradient_cosine, s.pulse_locking)).collect();
    (metrics.summaries(), extras, recorder.into_records())
}

fn phase<'a>(s: &'a [PhaseSummary], label: &str) -> &'a PhaseSummary {
    s.iter().find(|p| p.label == label).unwrap_or_else(|| panic!("no phase {label}"))
}

#[test]
fn every_built_in_protocol_parses_validates_and_walks() {
    for name in Protocol::preset_names() {
        let mut c = Config::default();
        c.protocol = Protocol::preset(name).unwrap();
        c.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        c.protocol.strides = Some(60);
        let r = Job::new(c).unwrap().run(1, &mut []);
        assert!(!r.fell(), "{name}");
    }
    // Per-phase switches and ramps come through.
    let p = Protocol::preset("leg-mass").unwrap();
    assert_eq!(p.phases[1].leg1_inertia, 1.1);
    assert_eq!(p.phases[0].leg1_inertia, 1.0);
    assert!(Protocol::preset("exoskeleton").unwrap().phases[1].exo);
    assert_eq!(Protocol::preset("gradual-split").unwrap().phases[2].ramp, Some(600.0));
    let s = Protocol::preset("gradual-split").unwrap().schedule().unwrap();
    let start = 600.0 / gaitsweep::model::TAU;
    let mid = s.speed(gaitsweep::model::Belt::One, start + 300.0 / gaitsweep::model::TAU);
    assert!((mid - (-0.4375)).abs() < 1e-12, "halfway up the 10-minute ramp: {mid}");
    // Tied speed changes: nine 2-minute phases.
    let t = Protocol::preset("tied-speed-changes").unwrap();
    assert_eq!(t.phases.len(), 9);
    assert!(t.phases.iter().all(|p| p.duration == 120.0 && p.belt1 == p.belt2));
}

#[test]
fn a_protocol_file_with_a_bad_phase_is_refused_with_its_path() {
    let d = tempfile::Builder::new().prefix("gaitsweep-proto-").tempdir().unwrap();
    let f = d.path().join("p.toml");
    std::fs::write(&f, "name = \"p\"\n[[phases]]\nduration = 60.0\nbelt1 = -0.35\nbelt2 = -0.35\nleg1_inertia = 0.5\n")
        .unwrap();
    let mut c = Config::default();
    c.protocol = Protocol::load(f.to_str().unwrap()).unwrap();
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("protocol.phases.0.leg1_inertia") && e.contains(">= 1"), "{e}");
    std::fs::write(&f, "name = \"p\"\n[[phases]]\nduraton = 60.0\n").unwrap();
    let e = Protocol::load(f.to_str().unwrap()).unwrap_err().to_string();
    assert!(e.contains("p.toml") && e.contains("duraton"), "{e}");
}

#[test]
fn split_belt_transients_and_after_effects() {
    for seed in SEEDS {
        let (s, _, _) = run("classic-split", &[], seed);
        let (split, wash) = (phase(&s, "split"), phase(&s, "washout"));
        // Step length asymmetry: negative at split onset, climbing through zero.
        assert!(split.early.step_length_asymmetry < -0.1, "{seed}: {:?}", split.early);
        assert!(split.late.step_length_asymmetry > 0.0, "{seed}: {:?}", split.late);
        // Step time asymmetry positive during split.
        assert!(split.early.step_time_asymmetry > 0.2 && split.late.step_time_asymmetry > 0.2, "{seed}");
        // After-effect on return to tied: positive, then decaying.
        assert!(wash.early.step_length_asymmetry > 0.1, "{seed}: {:?}", wash.early);
        assert!(wash.late.step_length_asymmetry.abs() < 0.02, "{seed}: {:?}", wash.late);
        // Energy falls over the adaptation phase.
        assert!(split.late.energy_rate < split.early.energy_rate - 0.05, "{seed}");
    }
}

#[test]
fn savings_second_split_adapts_faster_with_memory() {
    for seed in &SEEDS[..3] {
        let tau = |sets: &[(&str, &str)]| {
            let mut c = Config::default();
            c.protocol = Protocol::preset("split-savings").unwrap();
            for (p, v) in sets {
                c.set_str(p, v).unwrap();
            }
            let job = Job::new(c).unwrap();
            let (_, records) = job.run_recorded(*seed);
            let fit = |label: &str| {
                let p = job.phases.iter().find(|p| p.label == label).unwrap();
                let y: Vec<f64> = records
                    .iter()
                    .filter(|x| x.t_start >= p.ramp_end && x.t_start < p.end)
                    .map(|x| x.step_length_asymmetry)
                    .collect();
                gaitsweep::metrics::fit_exponential(&y).unwrap().tau
            };
            (fit("split1"), fit("split2"))
        };
        let (first, second) = tau(&[]);
        assert!(second < 0.7 * first, "memory on, seed {seed}: {first} -> {second}");
        let (first0, second0) = tau(&[("learner.toward_memory_rate", "0"), ("learner.memory_formation_rate", "0")]);
        assert!((second0 / first0 - 1.0).abs() < 0.1, "memory off, seed {seed}: {first0} -> {second0}");
    }
}

#[test]
fn an_assisting_exoskeleton_lowers_the_energy_cost_and_a_resisting_one_raises_it() {
    for seed in &SEEDS[..3] {
        let (assist, _, _) = run("exoskeleton-long", &[("exo.magnitude", "0.2")], *seed);
        let (resist, _, _) = run("exoskeleton-long", &[("exo.magnitude", "-0.2")], *seed);
        let (resist_fixed, _, _) =
            run("exoskeleton-long", &[("exo.magnitude", "-0.2"), ("learner.learning_rate", "0")], *seed);
        let base = phase(&assist, "baseline").late.energy_rate;
        assert!(phase(&assist, "exo").late.energy_rate < base - 0.005, "seed {seed}");
        assert!(phase(&resist, "exo").late.energy_rate > base + 0.01, "seed {seed}");
        // Under resistance learning finds a cheaper gait than the controller alone.
        assert!(phase(&resist, "exo").late.energy_rate < phase(&resist_fixed, "exo").late.energy_rate, "seed {seed}");
        // Learning lowers the cost over the resisted phase.
        assert!(
            phase(&resist, "exo").late.energy_rate < phase(&resist, "exo").early.energy_rate - 0.002,
            "seed {seed}"
        );
    }
    // The reference's 3-minute protocol: the torque acts after 50 s only.
    let (s, _, _) = run("exoskeleton", &[("exo.magnitude", "0.2")], 1);
    assert!(phase(&s, "exo").late.energy_rate < phase(&s, "baseline").late.energy_rate - 0.005);
}

#[test]
fn leg_mass_immediate_asymmetry_slow_return_and_opposite_after_effect() {
    for seed in &SEEDS[..3] {
        let (s, _, _) = run("leg-mass", &[], *seed);
        let (loaded, unloaded) = (phase(&s, "loaded"), phase(&s, "unloaded"));
        // Leg 1 (the even step's landing leg) falls short: negative asymmetry at once.
        assert!(loaded.early.step_length_asymmetry < -0.03, "seed {seed}: {:?}", loaded.early);
        // Learning returns the gait towards symmetry.
        assert!(
            loaded.late.step_length_asymmetry.abs() < loaded.early.step_length_asymmetry.abs() / 3.0,
            "seed {seed}"
        );
        // Removing the mass: an after-effect of the opposite sign.
        assert!(unloaded.early.step_length_asymmetry > 0.03, "seed {seed}: {:?}", unloaded.early);
    }
}

#[test]
fn tied_speed_changes_cost_more_at_higher_speed_and_stay_symmetric() {
    let (s, _, _) = run("tied-speed-changes", &[], 1);
    let e = |l: &str| phase(&s, l).late.energy_rate;
    assert!(
        e("veryslow") < e("slow") && e("slow") < e("normal1") && e("normal1") < e("fast") && e("fast") < e("veryfast")
    );
    assert!(s.iter().all(|p| p.late.step_length_asymmetry.abs() < 0.01), "{s:?}");
}

#[test]
fn a_periodic_pulse_entrains_the_gait_at_the_right_detuning() {
    // Learning off: locked near one period (3.72 at magnitude 0.05), not at 3.6.
    let locking = |period: &str, sets: &[(&str, &str)], seed: u64| {
        let mut all =
            vec![("periodic_exo.magnitude", "0.05"), ("periodic_exo.width", "0.3"), ("periodic_exo.period", period)];
        all.extend_from_slice(sets);
        let (_, extras, _) = run("periodic-exo", &all, seed);
        extras[1].1
    };
    for seed in &SEEDS[..3] {
        assert!(locking("3.72", &[("learner.enabled", "false")], *seed) > 0.99, "seed {seed}");
        assert!(locking("3.6", &[("learner.enabled", "false")], *seed) < 0.5, "seed {seed}");
        // With the pulse phase as an input of the internal model the lock holds.
        assert!(locking("3.72", &[("learner.phase_input", "true")], *seed) > 0.99, "seed {seed}");
    }
}

#[test]
fn the_split_belt_optimum_has_positive_asymmetries_and_learning_ends_near_it() {
    use gaitsweep::model::INITIAL_SET_POINTS;
    use gaitsweep::model::steady::Settling;
    use gaitsweep::model::{Belt, WalkerParams};
    let params = WalkerParams::default();
    let o =
        gaitsweep::optimum::optimum(&params, [-0.5, -0.25], Belt::One, &INITIAL_SET_POINTS, Settling::default(), 3000)
            .unwrap();
    assert!(o.gait.step_length_asymmetry > 0.0 && o.gait.step_time_asymmetry > 0.0, "{:?}", o.gait);
    // The classic protocol's learner, late in the split phase, is near it.
    let (s, _, _) = run("classic-split", &[], 1);
    let late = phase(&s, "split").late;
    assert!((late.step_length_asymmetry - o.gait.step_length_asymmetry).abs() < 0.01, "{late:?} vs {:?}", o.gait);
}

#[test]
fn the_seed_objectives_landscape_is_more_curved_along_step_time_and_the_fast_legs_work_falls_along_step_length() {
    use gaitsweep::config::Config;
    use gaitsweep::landscape::{Axis, LandscapeRequest, through};
    use gaitsweep::optimum::{OptimumRequest, compare};
    // The seed paper's pure energy objective (lambda = 1), classic split speeds (docs/model.md §10.1).
    let config = Config::preset("seed2021").unwrap();
    let req = OptimumRequest { speeds: [-0.5, -0.25], learn_strides: 0, seed: 1, max_iters: 4000 };
    let c = compare(&config, &req).unwrap();
    let l = through(&config, &c, &LandscapeRequest { points: 3, step: 0.02, max_iters: 4000 }).unwrap();
    let g = &l.optimum.gait;
    assert!(g.step_length_asymmetry > 0.1 && g.step_time_asymmetry > 0.1, "{g:?}");
    let [along_sla, along_sta] = l.curvature.map(Option::unwrap);
    assert!(along_sta > 3.0 * along_sla, "curvatures: step length {along_sla}, step time {along_sta}");
    let fast: Vec<f64> =
        l.points.iter().filter(|q| q.axis == Axis::StepLength).map(|q| q.gait.components.positive_fast).collect();
    assert!(fast.windows(2).all(|w| w[1] < w[0]), "fast leg's positive work along step length asymmetry: {fast:?}");
}
