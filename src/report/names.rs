//! The file names of a report's figures: a stem says what a figure shows,
//! `<kind>_<measure>[_<token>=<value>]…`, from the columns a panel holds fixed
//! (in the summary's swept order), so that a reader finds a panel by its
//! values (`breakdown_sla_exploration_std=2e-4_memory_length=30`).
//!
//! The rules, all in [`stems`] since each depends on every panel of a kind:
//! a column with one value over the panels says nothing and is left out; a
//! column's token is the last part of its path (`a.p/b.q` gives `p_per_q`),
//! or the whole path where two columns would share a token; a value is a
//! name axis's name, `true`/`false`, or [`number`] (Rust's shortest
//! round-trip text where two values of the column read the same); every
//! character outside `[A-Za-z0-9._=-]` becomes `_`; a stem over
//! [`MAX_STEM`] bytes is cut at a token boundary and ends in 8 hex digits of
//! the full stem's SHA-256; stems that still collide get `_2`, `_3`, … in
//! order. `src/sweep/layout.rs` recognises exactly these stems as the
//! report's own.

use sha2::{Digest, Sha256};

use super::format::number;

/// A stem's length at most, in bytes (before a collision's `_K`).
pub const MAX_STEM: usize = 180;

/// A panel's fixed value in one column.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Number(f64),
    Name(String),
    Bool(bool),
}

impl Value {
    /// A design cell's value (a TOML number, string or boolean).
    pub fn of_toml(v: &toml::Value) -> Value {
        match v {
            toml::Value::Float(x) => Value::Number(*x),
            toml::Value::Integer(i) => Value::Number(*i as f64),
            toml::Value::Boolean(b) => Value::Bool(*b),
            toml::Value::String(s) => Value::Name(s.clone()),
            other => Value::Name(other.to_string()),
        }
    }

    fn text(&self, exact: bool) -> String {
        match self {
            Value::Number(x) if exact => format!("{x}"),
            Value::Number(x) => number(*x),
            Value::Name(s) => s.clone(),
            Value::Bool(b) => b.to_string(),
        }
    }
}

/// The token of a column: its path's last part, `p_per_q` for a multiplier
/// column `a.p/b.q`.
fn token(column: &str) -> String {
    let last = |p: &str| p.rsplit('.').next().unwrap_or(p).to_string();
    match column.split_once('/') {
        Some((path, of)) => format!("{}_per_{}", last(path), last(of)),
        None => last(column),
    }
}

/// Every character outside `[A-Za-z0-9._=-]` as `_`.
pub fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '=' | '-') { c } else { '_' }).collect()
}

/// The stems of the panels of one figure kind, in their order: `head` is
/// `<kind>` or `<kind>_<measure>`, `columns` the fixed columns and
/// `panels[k]` panel k's values in them.
pub fn stems(head: &str, columns: &[&str], panels: &[Vec<Value>]) -> Vec<String> {
    let varies = |j: usize| panels.iter().any(|p| p[j] != panels[0][j]);
    let named: Vec<usize> = (0..columns.len()).filter(|&j| varies(j)).collect();
    let tokens: Vec<String> = (named.iter())
        .map(|&j| {
            let t = token(columns[j]);
            let shared = named.iter().any(|&o| o != j && token(columns[o]) == t);
            if shared { columns[j].to_string() } else { t }
        })
        .collect();
    // A column whose values read alike under `number` is written exactly everywhere.
    let exact: Vec<bool> = (named.iter())
        .map(|&j| {
            let mut seen: Vec<(String, &Value)> = Vec::new();
            panels.iter().any(|p| {
                let text = p[j].text(false);
                let clash = seen.iter().any(|(t, v)| *t == text && *v != &p[j]);
                seen.push((text, &p[j]));
                clash
            })
        })
        .collect();
    let mut out: Vec<String> = Vec::with_capacity(panels.len());
    for p in panels {
        let mut parts = vec![sanitize(head)];
        for (k, &j) in named.iter().enumerate() {
            parts.push(sanitize(&format!("{}={}", tokens[k], p[j].text(exact[k]))));
        }
        let mut stem = shorten(&parts);
        if out.contains(&stem) {
            let base = stem.clone();
            stem = (2..).map(|n| format!("{base}_{n}")).find(|s| !out.contains(s)).unwrap_or(base);
        }
        out.push(stem);
    }
    out
}

/// The parts joined by `_`; over [`MAX_STEM`] bytes, the leading parts that
/// fit and `_` + 8 hex digits of the full stem's SHA-256.
fn shorten(parts: &[String]) -> String {
    let full = parts.join("_");
    if full.len() <= MAX_STEM {
        return full;
    }
    let hash: String = Sha256::digest(full.as_bytes()).iter().take(4).map(|b| format!("{b:02x}")).collect();
    let room = MAX_STEM - 9;
    let mut kept = String::new();
    for p in parts {
        let next = if kept.is_empty() { p.clone() } else { format!("{kept}_{p}") };
        if next.len() > room {
            break;
        }
        kept = next;
    }
    if kept.is_empty() {
        // The parts are ASCII after `sanitize`: any byte is a boundary.
        kept = parts[0][..room].to_string();
    }
    format!("{kept}_{hash}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::layout::{Place, Role, role};

    fn n(x: f64) -> Value {
        Value::Number(x)
    }

    fn is_ours(stem: &str) -> bool {
        ["svg", "png"]
            .iter()
            .all(|ext| role(Place::ReportFigures, &format!("{stem}.{ext}"), false) == Some(Role::ReportFigure))
    }

    #[test]
    fn names_say_their_values_and_are_safe_file_names() {
        // The multiplier token; a one-valued column left out; the swept order kept.
        let cols = ["noise.exploration_std", "learner.memory_length", "noise.a/learner.b", "learner.fixed"];
        let panels = vec![vec![n(2e-4), n(30.0), n(0.5), n(1.0)], vec![n(2e-4), n(10.0), n(2.0), n(1.0)]];
        assert_eq!(
            stems("breakdown_sla", &cols, &panels),
            ["breakdown_sla_memory_length=30_a_per_b=0.5", "breakdown_sla_memory_length=10_a_per_b=2"]
        );
        // Shared tokens: both columns by their full path.
        let cols = ["learner.rate", "noise.rate"];
        let panels = vec![vec![n(1.0), n(2.0)], vec![n(3.0), n(4.0)]];
        assert_eq!(stems("heatmap_energy", &cols, &panels)[0], "heatmap_energy_learner.rate=1_noise.rate=2");
        // Booleans; a name with odd characters; a TOML design cell.
        let cols = ["learner.trust", "protocol.name", "learner.x"];
        let panels = vec![
            vec![Value::Bool(true), Value::Name("a b/c".into()), Value::of_toml(&toml::Value::Integer(3))],
            vec![Value::Bool(false), Value::Name("..hidden".into()), Value::of_toml(&toml::Value::Float(0.25))],
        ];
        assert_eq!(
            stems("sobol_split.energy_reduction", &cols, &panels),
            [
                "sobol_split.energy_reduction_trust=true_name=a_b_c_x=3",
                "sobol_split.energy_reduction_trust=false_name=..hidden_x=0.25"
            ]
        );
        // Two values alike under `number`: that column is written exactly.
        let panels = vec![vec![n(0.123456789)], vec![n(0.123456788)], vec![n(1.0)]];
        assert_eq!(
            stems("convergence", &["learner.k"], &panels),
            ["convergence_k=0.123456789", "convergence_k=0.123456788", "convergence_k=1"]
        );
        // One combination only: the head alone.
        assert_eq!(stems("convergence", &[], &[vec![]]), ["convergence"]);
        assert_eq!(stems("breakdown_sla", &["learner.x"], &[vec![n(1.0)]]), ["breakdown_sla"]);
        // A long stem is cut at a token boundary and hashed; collisions numbered.
        let long = "v".repeat(60);
        let cols = ["a.x", "a.y", "a.z", "a.w"];
        let panel =
            |k: f64| vec![Value::Name(long.clone()), Value::Name(long.clone()), Value::Name(long.clone()), n(k)];
        let panels = vec![panel(1.0), panel(2.0), vec![Value::Name("s".into()), n(0.0), n(0.0), n(1.0)]];
        let got = stems("quicklook_m", &cols, &panels);
        assert!(
            got[0].len() <= MAX_STEM && got[0].starts_with(&format!("quicklook_m_x={long}_y={long}_")),
            "{}",
            got[0]
        );
        assert_ne!(got[0], got[1], "the hash tells the cut stems apart");
        assert_eq!(got[0].len() - got[0].rfind('_').unwrap(), 9);
        let dup = stems("breakdown_sla", &["a.x"], &[vec![Value::Name("a b".into())], vec![Value::Name("a/b".into())]]);
        assert_eq!(dup, ["breakdown_sla_x=a_b", "breakdown_sla_x=a_b_2"]);
        for stem in got.iter().chain(&dup) {
            assert!(is_ours(stem), "{stem}");
            assert!(stem.bytes().all(|b| b.is_ascii_alphanumeric() || b"._=-".contains(&b)), "{stem}");
        }
        for stem in [
            "breakdown_sla_memory_length=30_a_per_b=0.5",
            "heatmap_energy_learner.rate=1_noise.rate=2",
            "convergence_k=1",
            "convergence",
        ] {
            assert!(is_ours(stem), "{stem}");
        }
    }
}
