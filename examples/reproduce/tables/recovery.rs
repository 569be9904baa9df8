//! `fit_recovery` (fitting.md): what `gaitsweep fit` recovers from data
//! made by gaitsweep at known values (`fit_recipe.rs`, the recipe that
//! `tests/fit.rs` tests too): the learning rate alone, then with the
//! exploration.

use gaitsweep::fit::{FitResult, fit};

use super::fit_recipe::{EXPLORATION, RATE, rate_alone, rate_and_exploration};
use super::format::{sci, sig, table, value};
use super::{Error, Outputs};

/// `value (low – high)` of a fitted parameter.
fn fitted(r: &FitResult, i: usize) -> String {
    let p = &r.parameters[i];
    format!("{} ({} – {})", sci(p.value, 3), sci(p.low, 3), sci(p.high, 3))
}

/// The residual RMS of each measure at the fit.
fn residuals(r: &FitResult) -> String {
    let rms: Vec<String> = r.residual_rms.iter().map(|(m, x)| format!("{} {m}", sig(*x, 2))).collect();
    rms.join(", ")
}

pub fn make(out: &Outputs) -> Result<String, Error> {
    let dir = out.folder("fit_recovery");
    let io = |source| Error::Io { path: dir.clone(), source };
    std::fs::create_dir_all(dir.join("alone")).map_err(io)?;
    std::fs::create_dir_all(dir.join("both")).map_err(io)?;
    // The fit's answer does not depend on the thread count (its means are
    // summed in replicate order).
    let run = |what: &'static str, req| fit(&req).map_err(|source| Error::Fit { what, source });
    let alone = run("the learning rate alone", rate_alone(&dir.join("alone")))?;
    let both = run("learning rate and exploration", rate_and_exploration(&dir.join("both")))?;
    let rows = vec![
        vec![
            format!("learning rate {}, alone (step length asymmetry only)", value(RATE)),
            fitted(&alone, 0),
            format!("{} ({})", alone.evaluations, alone.jobs),
            residuals(&alone),
        ],
        vec![
            format!("learning rate {}, with exploration", value(RATE)),
            fitted(&both, 0),
            format!("{} ({}), both", both.evaluations, both.jobs),
            residuals(&both),
        ],
        vec![
            format!("exploration {}, with the rate", value(EXPLORATION)),
            fitted(&both, 1),
            String::new(),
            String::new(),
        ],
    ];
    Ok(table(&["truth", "fitted (95 % range)", "evaluations (jobs)", "residual RMS at the fit"], &rows))
}
