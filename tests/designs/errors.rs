//! Bad designs and bad analysis input get the errors a user reads, through
//! the `[design]` table as a spec gives it.

use std::sync::Arc;

use gaitsweep::design::{Design, DesignError, DesignSpec, Morris, Saltelli, Sobol};
use gaitsweep::sensitivity::{AnalysisError, Bootstrap, MorrisOutputs, SobolOutputs, Trajectories};

fn error(design: &str) -> String {
    let doc: toml::Table = format!("[design]\n{design}").parse().expect("TOML");
    DesignSpec::from_table(doc["design"].as_table().unwrap()).unwrap_err().to_string()
}

const ONE: &str = "[design.parameters]\n\"learner.learning_rate\" = { range = [1e-5, 1e-3], scale = \"log\" }";

#[test]
fn samples_not_a_power_of_two() {
    assert_eq!(
        error(&format!("kind = \"sobol\"\nsamples = 100\n{ONE}")),
        "`design.samples` = 100: a Sobol' design needs a power of two (the sequence is balanced at powers of two), \
         e.g. 64 or 128"
    );
}

#[test]
fn ranges_empty_or_reversed() {
    assert_eq!(
        error("kind = \"sobol\"\nsamples = 64\n[design.parameters]\n\"noise.state\" = { range = [1e-3, 1e-3] }"),
        "`design.parameters.\"noise.state\".range` = [0.001, 0.001] is empty: the upper bound must be above the lower"
    );
    assert_eq!(
        error("kind = \"sobol\"\nsamples = 64\n[design.parameters]\n\"noise.state\" = { range = [2e-3, 0] }"),
        "`design.parameters.\"noise.state\".range` = [0.002, 0.0] is reversed: give it as [0.0, 0.002] (lower bound \
         first)"
    );
}

#[test]
fn log_scale_with_a_bound_not_above_zero() {
    assert_eq!(
        error(
            "kind = \"morris\"\ntrajectories = 8\n[design.parameters]\n\"noise.state\" = { range = [0, 1e-3], scale = \"log\" }"
        ),
        "`design.parameters.\"noise.state\".range` = [0.0, 0.001] with scale = \"log\": both bounds must be > 0 (the \
         range maps as lo*(hi/lo)^u)"
    );
}

#[test]
fn unknown_kind() {
    assert_eq!(
        error(&format!("kind = \"grid\"\nsamples = 64\n{ONE}")),
        "`design.kind` = \"grid\": unknown design; valid kinds: sobol, morris, lhs, random"
    );
}

#[test]
fn too_many_dimensions() {
    let many: String = (0..129).map(|j| format!("\"p{j}\" = {{ range = [0, 1] }}\n")).collect();
    assert_eq!(
        error(&format!("kind = \"sobol\"\nsamples = 64\n[design.parameters]\n{many}")),
        "`design.parameters`: a Sobol' design of 129 parameters needs 258 dimensions of the Sobol' sequence, which \
         has 256 here: at most 128 parameters"
    );
    assert_eq!(Saltelli::new(129, 64, false, None).unwrap_err(), DesignError::TooManyParameters { parameters: 129 });
    assert_eq!(Sobol::new(257, Some(1)).unwrap_err(), DesignError::SobolDimensions { dims: 257 });
    // Only the Sobol' sequence has a limit.
    let doc: toml::Table =
        format!("[design]\nkind = \"lhs\"\nsamples = 4\n[design.parameters]\n{many}").parse().unwrap();
    assert!(DesignSpec::from_table(doc["design"].as_table().unwrap()).is_ok());
}

#[test]
fn outputs_with_too_few_complete_samples() {
    let mut o = SobolOutputs::with_layout(2, 4, false);
    for row in 0..16 {
        // Sample 2 alone has an output at each of its 4 rows.
        o.set(row, if (8..12).contains(&row) { row as f64 } else { f64::NAN }).unwrap();
    }
    let e = o.analyze(&Bootstrap::new(0)).unwrap_err();
    assert_eq!(e, AnalysisError::TooFewComplete { complete: 1, total: 4, unit: "samples" });
    assert_eq!(
        e.to_string(),
        "only 1 of 4 samples have an output at every row: the indices need at least 2 (samples with a row without \
         output are left out)"
    );
    assert_eq!(
        o.set(16, 0.0).unwrap_err().to_string(),
        "design row 16 is out of range: the design has 16 rows (0 to 15)"
    );
}

#[test]
fn outputs_with_too_few_complete_trajectories() {
    let m = Morris::new(2, 3, 4, 0).unwrap();
    let mut o = MorrisOutputs::new(Arc::new(Trajectories::of(&m)));
    for row in 0..m.rows() {
        // Trajectories 0 and 2 each lack one output.
        o.set(row, if row == 1 || row == 8 { f64::INFINITY } else { 1.0 }).unwrap();
    }
    assert_eq!(
        o.analyze(&Bootstrap::new(0)).unwrap_err().to_string(),
        "only 1 of 3 trajectories have an output at every row: the indices need at least 2 (trajectories with a row \
         without output are left out)"
    );
    let bad = Bootstrap { conf_level: 0.0, ..Bootstrap::new(0) };
    assert_eq!(
        o.analyze(&bad).unwrap_err(),
        AnalysisError::ConfLevel { conf_level: 0.0 },
        "the options are checked first"
    );
}
