//! What every error message of gaitsweep shares: a TOML parse error as one
//! line, and the "did you mean" suggestion of the nearest valid name.
//!
//! Both are written once here so that a typo in a sweep spec, a
//! configuration file, a protocol file or a `--set` path is reported the same
//! way everywhere.

/// Whose an I/O error reading a file the user named is (the exit-code rule:
/// bad input 2, a failure 1): a path that does not exist or is a folder,
/// and a file that is not text, are the user's to fix; any other error
/// (permissions, the device, the operating system) is an I/O failure.
pub fn io_error_is_input(kind: std::io::ErrorKind) -> bool {
    use std::io::ErrorKind::{InvalidData, IsADirectory, NotFound};
    matches!(kind, NotFound | IsADirectory | InvalidData)
}

/// The I/O error's kind of a `csv` error, if it is one.
pub fn csv_io_kind(e: &csv::Error) -> Option<std::io::ErrorKind> {
    match e.kind() {
        csv::ErrorKind::Io(io) => Some(io.kind()),
        _ => None,
    }
}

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
/// typo: at most a third of the word's length in edits (optimal string
/// alignment: a swap of two neighbours is one edit; words under three
/// characters must match exactly), on the whole dotted path, or on its last
/// part when the rest is the same or was left out (so that
/// `learner.learnig_rate` and `learning_rat` both find
/// `learner.learning_rate`, and `learner.x` finds nothing).
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let split = |p: &'a str| p.rsplit_once('.').unwrap_or(("", p));
    let (word_head, word_leaf) = word.rsplit_once('.').unwrap_or(("", word));
    candidates
        .into_iter()
        .filter_map(|k| {
            let whole = Some(strsim::osa_distance(word, k)).filter(|d| *d <= tolerance(word));
            let (head, leaf) = split(k);
            let by_leaf = (word_head.is_empty() || word_head == head)
                .then(|| strsim::osa_distance(word_leaf, leaf))
                .filter(|d| *d <= tolerance(word_leaf));
            whole.into_iter().chain(by_leaf).min().map(|d| (d, k))
        })
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

/// Edits a typo of `word` may have: a third of its length, at least one
/// from three characters on, none below.
fn tolerance(word: &str) -> usize {
    let n = word.chars().count();
    if n < 3 { 0 } else { (n / 3).max(1) }
}

/// `text` with every control character (and every Unicode bidirectional
/// override, which can make a line read differently than it is) written as
/// an escape, `\n` or `\u{202e}`: what a message may echo of the user's input.
pub fn printable(text: &str) -> std::borrow::Cow<'_, str> {
    let hidden = |c: char| c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}');
    if !text.chars().any(hidden) {
        return text.into();
    }
    text.chars().map(|c| if hidden(c) { c.escape_default().to_string() } else { c.to_string() }).collect()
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
        assert_eq!(nearest("gird", ["grid", "zip"]), Some("grid"));
        assert_eq!(nearest("sed", ["replicates", "seed"]), Some("seed"));
    }

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert_eq!(printable("plain `text` \"é\""), "plain `text` \"é\"");
        assert_eq!(printable("x\ntouch pwned"), "x\\ntouch pwned");
        assert_eq!(printable("a\u{1b}[31m\u{202e}b"), "a\\u{1b}[31m\\u{202e}b");
    }

    #[test]
    fn unrelated_words_get_no_suggestion() {
        let known = [
            "learner.learning_rate",
            "learner.memory_context.0",
            "learner.momentum",
            "noise.state",
            "exo.magnitude",
            "protocol.name",
            "protocol.phases.0.belt1",
        ];
        for word in ["learner.x", "learner.0", "noise.foo", "exo.mu", "x", "ab", "body.state"] {
            assert_eq!(nearest(word, known), None, "{word}");
        }
        assert_eq!(nearest("output", ["name", "seed", "set", "zip"]), None);
        assert_eq!(nearest("lin", ["linspace", "logspace", "values", "multiples_of"]), None);
        assert_eq!(did_you_mean(Some("seed")), " (did you mean `seed`?)");
        assert_eq!(did_you_mean(None), "");
    }
}
