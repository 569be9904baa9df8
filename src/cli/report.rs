//! `gaitsweep report`: a sweep folder's statistics, figures and notes.

use std::path::Path;

use super::{CliError, api, split_assignment};

/// `--curve COLUMN=VALUE` conditions as numbers (booleans 1 and 0).
pub(super) fn parse_curves(curves: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    let mut parsed = Vec::new();
    for c in curves {
        let (col, v) = split_assignment("--curve", c)?;
        let v: f64 = match v {
            "true" => 1.0,
            "false" => 0.0,
            _ => v.parse().map_err(|_| CliError::input(format!("--curve {c}: `{v}` is not a number or boolean")))?,
        };
        parsed.push((col.to_string(), v));
    }
    Ok(parsed)
}

/// `--where COLUMN=VALUE` conditions: a TOML value or a bare name; a list
/// means any of its values.
pub(super) fn parse_wheres(wheres: &[String]) -> Result<Vec<(String, toml::Value)>, CliError> {
    let mut parsed = Vec::new();
    for w in wheres {
        let (col, v) = split_assignment("--where", w)?;
        let value = crate::paths::parse_value(v).map_err(|e| CliError::input(format!("--where {w}: {e}")))?;
        parsed.push((col.to_string(), value));
    }
    Ok(parsed)
}

pub(super) fn report(dir: &Path, opts: &crate::report::ReportOptions) -> Result<(), CliError> {
    let r = match api::write_report(dir, opts)? {
        api::Written::Boundary(stem) => {
            say!("wrote {}.svg and {}.png", stem.display(), stem.display());
            return Ok(());
        }
        api::Written::Sweep(r) => r,
    };
    if let Some(s) = &r.sensitivity {
        say!("{}", s.design);
        for m in &s.measures {
            say!("{}{}: {}", m.measure, m.cell, m.none.as_deref().unwrap_or(&m.counts));
            for line in &m.indices {
                say!("  {line}");
            }
        }
        for n in &r.notes {
            say!("note: {n}");
        }
        say!("wrote {} files into {}", r.files.len() + 1, dir.join("report").display());
        return Ok(());
    }
    match &r.noise_axis {
        Some(n) => say!("unresolved noise axis: {n}"),
        None => say!("no unresolved noise axis"),
    }
    let num = crate::report::format::number;
    for b in &r.breakdown {
        let group: Vec<String> = b.group.iter().map(|(k, v)| format!("{k}={}", num(*v))).collect();
        let f = |x: Option<f64>| x.map_or("beyond the tested levels".to_string(), num);
        match b.status {
            crate::report::Status::NothingToMeasure(why) => {
                say!("{:<7} {}: nothing to measure ({why})", b.measure, group.join(" "))
            }
            _ => say!(
                "{:<7} {}: learning halves at noise {} (95 % range {} .. {})",
                b.measure,
                group.join(" "),
                f(b.half),
                f(b.half_low),
                f(b.half_high)
            ),
        }
    }
    if let Some(e) = &r.entrainment {
        say!("entrainment: {}", crate::report::notes::lock_definition(e));
        for b in &e.bands {
            say!("  {}", crate::report::notes::band_words(e, b));
        }
    }
    for n in &r.notes {
        say!("note: {n}");
    }
    say!("wrote {} files into {}", r.files.len() + 1, dir.join("report").display());
    Ok(())
}
