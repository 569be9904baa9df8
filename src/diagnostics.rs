//! What every error message of gaitsweep shares: a TOML parse error as one
//! line, and the "did you mean" suggestion of the nearest valid name.
//!
//! Both are written once here so that a typo in a sweep spec, a
//! configuration file, a protocol file or a `--set` path is reported the same
//! way everywhere.

/// A TOML parse error (with its line and column) as one line: the source
/// excerpt and the caret line that `toml` adds are dropped.
pub fn toml_message(e: &toml::de::Error) -> String {
    e.to_string()
        .trim_end()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "|" && !is_excerpt(l))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A line of the source excerpt `toml` prints (`2 | [grid`, `  |     ^`).
fn is_excerpt(line: &str) -> bool {
    match line.split_once('|') {
        Some((gutter, _)) => gutter.trim().chars().all(|c| c.is_ascii_digit()),
        None => false,
    }
}

/// The candidate nearest to `word`, if it is close enough to be a plausible
/// typo: within about a third of the word's length (Levenshtein distance),
/// measured on the whole dotted path or on its last part (so that
/// `learner.learnig_rate` and `learning_rat` both find
/// `learner.learning_rate`).
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let leaf = |p: &str| p.rsplit('.').next().unwrap_or(p).to_string();
    candidates
        .into_iter()
        .map(|k| {
            let whole = strsim::levenshtein(word, k);
            let last = strsim::levenshtein(&leaf(word), &leaf(k)) + usize::from(word.contains('.') || k.contains('.'));
            (whole.min(last), k)
        })
        .min_by_key(|(d, _)| *d)
        .filter(|(d, _)| *d <= 1 + word.chars().count() / 3)
        .map(|(_, k)| k)
}

/// ` (did you mean `x`?)`, or nothing.
pub fn did_you_mean(nearest: Option<&str>) -> String {
    nearest.map(|n| format!(" (did you mean `{n}`?)")).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_errors_are_one_line_with_their_location() {
        let e = toml::from_str::<toml::Table>("a = 1\n[grid\n").unwrap_err();
        let m = toml_message(&e);
        assert!(!m.contains('\n'), "{m}");
        assert!(m.starts_with("TOML parse error at line 2, column"), "{m}");
        assert!(!m.contains(" | "), "{m}");
    }

    #[test]
    fn the_nearest_name_is_a_plausible_typo_or_nothing() {
        let known = ["learner.learning_rate", "learner.exploration_std", "noise.state"];
        assert_eq!(nearest("learner.learning_rat", known), Some("learner.learning_rate"));
        assert_eq!(nearest("learner.learnig_rate", known), Some("learner.learning_rate"));
        assert_eq!(nearest("learning_rate", known), Some("learner.learning_rate"));
        assert_eq!(nearest("noise.stat", known), Some("noise.state"));
        assert_eq!(nearest("zzz", known), None);
        assert_eq!(nearest("body.foot_mass", known), None);
        assert_eq!(nearest("replicate", ["replicates", "seed"]), Some("replicates"));
        assert_eq!(did_you_mean(Some("seed")), " (did you mean `seed`?)");
        assert_eq!(did_you_mean(None), "");
    }
}
