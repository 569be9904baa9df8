//! docs/model.md points at the code: every ``(`src/FILE.rs`, `NAME`)`` in it
//! names a file that exists and a `fn NAME` in it (for `Type::NAME`, a
//! `fn NAME` in that file), and it keeps the section numbers 0 to 11 that
//! the code's doc comments cite. When the code moves, this test names what
//! to update.

use std::path::Path;

/// A reference to the code found in the text: the file, and the function
/// if the reference names one.
#[derive(Debug, Clone, PartialEq)]
struct CodeRef {
    file: String,
    function: Option<String>,
}

impl std::fmt::Display for CodeRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.function {
            Some(name) => write!(f, "(`{}`, `{name}`)", self.file),
            None => write!(f, "(`{}`)", self.file),
        }
    }
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Parses one reference at the start of `s` (which begins with "(`src/"):
/// ``(`FILE`)`` or ``(`FILE`, `NAME`)``, any white space (line breaks
/// included) after the comma.
fn parse_one(s: &str) -> Option<CodeRef> {
    let rest = s.strip_prefix("(`")?;
    let (file, rest) = rest.split_once('`')?;
    if !file.ends_with(".rs") || file.contains(char::is_whitespace) {
        return None;
    }
    if rest.starts_with(')') {
        return Some(CodeRef { file: file.to_string(), function: None });
    }
    let rest = rest.strip_prefix(',')?.trim_start().strip_prefix('`')?;
    let (name, rest) = rest.split_once('`')?;
    let valid = !name.is_empty() && name.split("::").all(|part| !part.is_empty() && part.chars().all(is_ident));
    (valid && rest.starts_with(')')).then(|| CodeRef { file: file.to_string(), function: Some(name.to_string()) })
}

/// Every reference to the code in `text`. Errors, quoted: a parenthesis
/// that opens like one but is not in the fixed form, and a file followed by
/// a function outside parentheses (which the check would miss). A file
/// named in running text (`` `src/job.rs` ``) is fine.
fn code_refs(text: &str) -> (Vec<CodeRef>, Vec<String>) {
    let (mut refs, mut malformed) = (Vec::new(), Vec::new());
    let quote = |at: usize| text[at..].chars().take(60).collect::<String>().replace('\n', " ");
    for (at, _) in text.match_indices("`src/") {
        if text[..at].ends_with('(') {
            match parse_one(&text[at - 1..]) {
                Some(r) => refs.push(r),
                None => malformed.push(quote(at - 1)),
            }
            continue;
        }
        let after_file = text[at + 1..].split_once('`').map(|(_, rest)| rest);
        if after_file.and_then(|rest| rest.strip_prefix(',')).is_some_and(|rest| rest.trim_start().starts_with('`')) {
            malformed.push(quote(at));
        }
    }
    (refs, malformed)
}

/// Whether `source` defines `fn name` (followed by `(` or `<`).
fn defines_fn(source: &str, name: &str) -> bool {
    let needle = format!("fn {name}");
    source.match_indices(&needle).any(|(at, _)| {
        let before_ok = at == 0 || !source[..at].ends_with(is_ident);
        let after = source[at + needle.len()..].chars().next();
        before_ok && matches!(after, Some('(') | Some('<'))
    })
}

/// What is wrong with one reference, relative to the crate root `root`.
fn check_ref(root: &Path, r: &CodeRef) -> Option<String> {
    let Ok(source) = std::fs::read_to_string(root.join(&r.file)) else {
        return Some(format!("{r}: {} does not exist", r.file));
    };
    let name = r.function.as_deref()?;
    let short = name.rsplit("::").next().expect("split yields one part");
    (!defines_fn(&source, short)).then(|| format!("{r}: {} has no `fn {short}`", r.file))
}

fn model_md() -> (std::path::PathBuf, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf();
    let text = std::fs::read_to_string(root.join("docs/model.md")).expect("docs/model.md exists");
    (root, text)
}

#[test]
fn every_code_reference_in_the_model_documentation_exists() {
    let (root, text) = model_md();
    let (refs, malformed) = code_refs(&text);
    let mut problems: Vec<String> =
        malformed.iter().map(|q| format!("not in the form (`src/FILE.rs`, `NAME`): {q}")).collect();
    problems.extend(refs.iter().filter_map(|r| check_ref(&root, r)));
    let pairs = refs.iter().filter(|r| r.function.is_some()).count();
    println!("{} references to the code, {pairs} of them (file, function) pairs", refs.len());
    assert!(pairs >= 50, "docs/model.md names only {pairs} (file, function) pairs");
    assert!(problems.is_empty(), "docs/model.md is out of date:\n{}", problems.join("\n"));
}

#[test]
fn the_model_documentation_keeps_sections_0_to_11_in_order() {
    let (_, text) = model_md();
    let numbers: Vec<u32> = text
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter_map(|h| h.split_once('.').and_then(|(n, _)| n.parse().ok()))
        .collect();
    assert_eq!(numbers.iter().take(12).copied().collect::<Vec<_>>(), (0..=11).collect::<Vec<_>>(), "{numbers:?}");
    assert!(numbers.windows(2).all(|w| w[1] == w[0] + 1), "sections out of order: {numbers:?}");
}

#[test]
fn the_checker_finds_missing_files_functions_and_malformed_references() {
    let (root, _) = model_md();
    let text = "see (`src/model/step.rs`, `Walker::step`) and (`src/model/step.rs`,\n  `Walker::walk`), \
                (`src/nowhere.rs`, `f`), (`src/job/mod.rs`), (`src/job.rs`, `Job::run_with`; `sense`). \
                `Gains` in `src/model/step.rs`; (see `src/job.rs`, `sense`)";
    let (refs, malformed) = code_refs(text);
    assert_eq!(
        malformed,
        vec!["(`src/job.rs`, `Job::run_with`; `sense`). `Gains` in `src/mo", "`src/job.rs`, `sense`)"]
    );
    assert_eq!(refs.len(), 4);
    let problems: Vec<String> = refs.iter().filter_map(|r| check_ref(&root, r)).collect();
    assert_eq!(
        problems,
        vec![
            "(`src/model/step.rs`, `Walker::walk`): src/model/step.rs has no `fn walk`".to_string(),
            "(`src/nowhere.rs`, `f`): src/nowhere.rs does not exist".to_string(),
        ]
    );
    // `fn stepper` or `fn step_by` is not `fn step`.
    assert!(defines_fn("pub fn step(&self) {}", "step"));
    assert!(defines_fn("fn fit<T>(x: T) {}", "fit"));
    assert!(!defines_fn("fn stepper() {} fn step_by() {}", "step"));
    assert!(!defines_fn("myfn step()", "step"));
}
