//! The documentation is true to the code.
//!
//! docs/model.md points at the code: every ``(`src/FILE.rs`, `NAME`)`` in it
//! names a file that exists and a `fn NAME` in it (for `Type::NAME`, a
//! `fn NAME` in that file), and it keeps the section numbers 0 to 11 that
//! the code's doc comments cite. When the code moves, this test names what
//! to update.
//!
//! Every ```sh, ```python and ```toml snippet of the documentation runs
//! (the README, then the user guide's chapters in `SUMMARY.md`'s order,
//! then `CONTRIBUTING.md` and `sweeps/README.md`), in that order, in one
//! scratch folder holding copies of `sweeps/`, `protocols/` and
//! `tests/reference/` (so that a snippet may use what an earlier one wrote,
//! as a reader following the documentation would): shell snippets with
//! `bash -e` (`cargo run --release --` and `gaitsweep` are the binary under
//! test), Python with the pinned readers (`tests/python/requirements.txt`),
//! TOML read by gaitsweep as the kind its first line names: `# sweep spec`
//! (planned with `gaitsweep plan`), `# configuration file` (`simulate
//! --config` of 20 strides) or `# protocol file` (`simulate --protocol` of
//! 20 strides). An HTML comment on the line before a snippet,
//! `<!-- docs-test: ... -->`, says how, as `;`-separated directives:
//!
//! * `spec` (TOML): a complete sweep spec, planned with `gaitsweep plan`;
//!   `files: A, B` creates those files empty beside it; `locate-table`: a
//!   `[locate]` table, read into a spec;
//! * `each run: ARGS` (shell): ARGS is appended to every `gaitsweep run
//!   SPEC` of the snippet, to run it on a small sweep;
//! * `skip LINE: why` (shell): a line that is not run, and why;
//! * `package` (Python): a snippet that imports the Python package
//!   (`import gaitsweep`). The readers' environment does not have it, so it
//!   is listed here and run by tests/python_package.rs instead, in the
//!   environment where `pip install .` put the package: every such snippet
//!   of the documentation, in the same order, each in its own interpreter,
//!   in one folder of their own holding copies of `sweeps/` and
//!   `protocols/` (so they may use what an earlier one of them wrote, but
//!   not what the other snippets wrote).
//!
//! No snippet is left out silently: the test prints each snippet's file,
//! line and what it ran, and fails on a directive it does not know and on a
//! TOML snippet that names no kind. Every relative link and image of the
//! documentation resolves, to a file and, with `#anchor`, to a heading of
//! it (`every_relative_link_of_the_documentation_resolves`).

use std::path::Path;

mod common;

use common::docs::{Snippet, documentation, guide_chapters, links, snippets};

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

/// A shell snippet as it is run: the binary under test for `cargo run
/// --release --`, `each run:` arguments appended, `skip` lines left out
/// (and listed).
fn shell_script(s: &Snippet) -> Result<(String, Vec<String>), String> {
    let mut each_run = Vec::new();
    let mut skips = Vec::new();
    for d in &s.directives {
        if let Some(args) = d.strip_prefix("each run:") {
            each_run.push(args.trim().to_string());
        } else if let Some(rest) = d.strip_prefix("skip ") {
            let (line, why) = rest.split_once(':').ok_or_else(|| format!("`{d}`: skip LINE: why"))?;
            if why.trim().is_empty() {
                return Err(format!("`{d}`: a skipped line needs its reason"));
            }
            skips.push(line.trim().to_string());
        } else {
            return Err(format!("unknown directive `{d}` for a shell snippet"));
        }
    }
    let mut script = String::from("set -euo pipefail\n");
    let mut skipped = Vec::new();
    for line in s.body.lines() {
        if skips.iter().any(|k| line.trim_start().starts_with(k.as_str())) {
            skipped.push(line.to_string());
            continue;
        }
        let mut line = line.replace("cargo run --release --", "gaitsweep");
        if !each_run.is_empty() {
            line = with_run_args(&line, &each_run.join(" "));
        }
        script += &line;
        script.push('\n');
    }
    if skipped.len() != skips.len() {
        return Err(format!("a skip matches no line: {skips:?}"));
    }
    Ok((script, skipped))
}

/// `line` with `args` after the spec of every `gaitsweep run SPEC`.
fn with_run_args(line: &str, args: &str) -> String {
    let mut out = String::new();
    let mut rest = line;
    while let Some(at) = rest.find("gaitsweep run ") {
        let after = at + "gaitsweep run ".len();
        let spec_end = rest[after..].find(char::is_whitespace).map_or(rest.len(), |e| after + e);
        out += &rest[..spec_end];
        out += &format!(" {args}");
        rest = &rest[spec_end..];
    }
    out + rest
}

/// A folder for the snippets: copies of `sweeps/` and `protocols/`, and
/// `bin/gaitsweep`, the binary under test.
fn snippet_folder(root: &Path) -> common::Scratch {
    let d = common::scratch("docs");
    for folder in ["sweeps", "protocols", "tests/reference"] {
        std::fs::create_dir_all(d.join(folder)).unwrap();
        for e in std::fs::read_dir(root.join(folder)).unwrap().filter_map(Result::ok) {
            std::fs::copy(e.path(), d.join(folder).join(e.file_name())).unwrap();
        }
    }
    std::fs::create_dir_all(d.join("bin")).unwrap();
    std::os::unix::fs::symlink(common::bin(), d.join("bin/gaitsweep")).unwrap();
    d
}

/// Runs one snippet in `dir`; what it ran, or why it failed.
fn run_snippet(s: &Snippet, dir: &Path, python: &dyn Fn() -> std::path::PathBuf) -> Result<String, String> {
    let path = format!("{}:{}", dir.join("bin").display(), std::env::var("PATH").unwrap_or_default());
    let output = |mut c: std::process::Command| {
        let o = c.current_dir(dir).env("PATH", &path).output().map_err(|e| e.to_string())?;
        if o.status.success() {
            Ok(())
        } else {
            Err(format!("exit {:?}\n{}{}", o.status.code(), common::stdout(&o), common::stderr(&o)))
        }
    };
    match s.lang.as_str() {
        "sh" => {
            let (script, skipped) = shell_script(s)?;
            let mut c = std::process::Command::new("bash");
            c.args(["-c", &script]);
            output(c)?;
            let skipped = skipped.iter().map(|l| format!("; not run: {l}")).collect::<String>();
            Ok(format!("bash{skipped}"))
        }
        "python" => {
            if s.needs_the_package() {
                return Ok("not here: tests/python_package.rs runs it, with the package installed".to_string());
            }
            if !s.directives.is_empty() {
                return Err(format!("unknown directives {:?} for a Python snippet", s.directives));
            }
            let mut c = std::process::Command::new(python());
            c.args(["-c", &s.body]);
            output(c).map(|()| "python".to_string())
        }
        "toml" => run_toml(s, dir, &output),
        other => Err(format!("no way to run a ```{other} snippet")),
    }
}

/// What a TOML snippet is, by its directives or, without any, by the kind
/// its first line names.
#[derive(Debug, Clone, Copy, PartialEq)]
enum TomlKind {
    Spec,
    LocateTable,
    Config,
    Protocol,
}

fn toml_kind(s: &Snippet) -> Result<TomlKind, String> {
    if s.directives.iter().any(|d| d == "locate-table") {
        return Ok(TomlKind::LocateTable);
    }
    if s.directives.iter().any(|d| d == "spec") {
        return Ok(TomlKind::Spec);
    }
    let first = s.body.lines().next().unwrap_or("").trim();
    let named = |kind: &str| first.strip_prefix('#').is_some_and(|c| c.trim_start().starts_with(kind));
    if named("sweep spec") {
        Ok(TomlKind::Spec)
    } else if named("configuration file") {
        Ok(TomlKind::Config)
    } else if named("protocol file") {
        Ok(TomlKind::Protocol)
    } else {
        Err(format!(
            "a ```toml snippet names its kind on its first line (`# sweep spec`, `# configuration file` or `# \
             protocol file`), or has a directive; this one starts `{first}`"
        ))
    }
}

/// A TOML snippet: a spec planned by the binary, a `[locate]` table read
/// into a spec, a configuration or protocol file walked for 20 strides.
fn run_toml(
    s: &Snippet,
    dir: &Path,
    output: &dyn Fn(std::process::Command) -> Result<(), String>,
) -> Result<String, String> {
    let kind = toml_kind(s)?;
    for d in &s.directives {
        if d == "spec" || d == "locate-table" {
        } else if let Some(files) = d.strip_prefix("files:") {
            for f in files.split(',').map(str::trim) {
                std::fs::write(dir.join(f), "").map_err(|e| e.to_string())?;
            }
        } else {
            return Err(format!("unknown directive `{d}` for a TOML snippet"));
        }
    }
    if kind == TomlKind::LocateTable {
        let text = format!("name = \"readme\"\n[grid]\n\"learner.learning_rate\" = [1e-4]\n{}", s.body);
        let spec = gaitsweep::sweep::spec::parse(&text, "README").map_err(|e| e.to_string())?;
        let l = gaitsweep::search::LocateSpec::of(&spec).map_err(|e| e.to_string())?;
        return Ok(format!("a [locate] table over {}", l.axis));
    }
    let file = dir.join(format!("snippet-{}.toml", s.line));
    std::fs::write(&file, &s.body).map_err(|e| e.to_string())?;
    let file = file.to_str().unwrap();
    let (args, what): (Vec<&str>, &str) = match kind {
        TomlKind::Spec => (vec!["plan", file, "--threads", "1"], "gaitsweep plan"),
        TomlKind::Config => (vec!["simulate", "--config", file, "--strides", "20"], "gaitsweep simulate --config"),
        TomlKind::Protocol => {
            (vec!["simulate", "--protocol", file, "--strides", "20"], "gaitsweep simulate --protocol")
        }
        TomlKind::LocateTable => unreachable!("read above"),
    };
    let mut c = std::process::Command::new(common::bin());
    c.args(args);
    output(c).map(|()| what.to_string())
}

#[test]
fn every_snippet_of_the_documentation_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut runnable = Vec::new();
    for file in documentation(root) {
        let text = std::fs::read_to_string(root.join(&file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        for s in snippets(&text) {
            match s.lang.as_str() {
                "sh" | "python" | "toml" => runnable.push((file.clone(), s)),
                "text" => {}
                other => panic!("{file}:{}: a ```{other} block: tag it sh, python, toml or text", s.line),
            }
        }
    }
    for lang in ["sh", "python", "toml"] {
        let n = runnable.iter().filter(|(_, s)| s.lang == lang).count();
        assert!(n >= 2, "the documentation has {n} ```{lang} snippets; the extraction is broken");
    }
    let dir = snippet_folder(root);
    let mut failures = Vec::new();
    for (file, s) in &runnable {
        match run_snippet(s, &dir, &common::venv_python) {
            Ok(what) => println!("{file}:{}: ```{} ran ({what})", s.line, s.lang),
            Err(why) => failures.push(format!("{file}:{}: ```{}: {why}", s.line, s.lang)),
        }
    }
    assert!(failures.is_empty(), "{} of {} snippets fail:\n{}", failures.len(), runnable.len(), failures.join("\n"));
}

#[test]
fn snippets_and_their_directives_are_read_as_written() {
    let text = "a\n\n<!-- docs-test: each run: --set replicates=1; skip ./test.sh: it runs this test -->\n```sh\n\
                cargo run --release -- run sweeps/q.toml && cargo run --release -- report results/q\n./test.sh\n```\n\
                ```text\nnot code\n```\n```python\nprint(1)\n```\n";
    let s = snippets(text);
    assert_eq!(s.len(), 3);
    assert_eq!((s[0].lang.as_str(), s[0].line, s[2].line), ("sh", 4, 11));
    assert_eq!(s[0].directives, ["each run: --set replicates=1", "skip ./test.sh: it runs this test"]);
    assert!(s[1].directives.is_empty() && s[2].body == "print(1)\n");
    let (script, skipped) = shell_script(&s[0]).unwrap();
    assert_eq!(
        script,
        "set -euo pipefail\ngaitsweep run sweeps/q.toml --set replicates=1 && gaitsweep report results/q\n"
    );
    assert_eq!(skipped, ["./test.sh"]);
    let bad = Snippet { directives: vec!["skip ./test.sh".into()], ..s[0].clone() };
    assert!(shell_script(&bad).is_err(), "a skip without its reason");
    let unknown = Snippet { directives: vec!["quickly".into()], ..s[0].clone() };
    assert_eq!(shell_script(&unknown).unwrap_err(), "unknown directive `quickly` for a shell snippet");
}

#[test]
fn a_python_snippet_marked_package_is_left_to_the_package_test() {
    let text = "<!-- docs-test: package -->\n```python\nimport gaitsweep\n```\n\
                <!-- docs-test: packages -->\n```python\nx = 1\n```\n<!-- docs-test: package -->\n```sh\nls\n```\n";
    let s = snippets(text);
    assert!(s[0].needs_the_package() && !s[1].needs_the_package() && !s[2].needs_the_package());
    let dir = common::scratch("docs-package");
    let no_python = || -> std::path::PathBuf { panic!("the readers' Python asked for a snippet of the package") };
    assert_eq!(
        run_snippet(&s[0], &dir, &no_python).unwrap(),
        "not here: tests/python_package.rs runs it, with the package installed"
    );
    assert_eq!(
        run_snippet(&s[1], &dir, &no_python).unwrap_err(),
        "unknown directives [\"packages\"] for a Python snippet"
    );
    assert_eq!(shell_script(&s[2]).unwrap_err(), "unknown directive `package` for a shell snippet");
}

/// mdBook's (and GitHub's) id of a heading: lower case, white space to
/// `-`, other punctuation dropped.
fn heading_id(heading: &str) -> String {
    heading
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '_' || c == '-' {
                Some(c.to_lowercase().next().unwrap_or(c))
            } else if c.is_whitespace() {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

/// The ids of a Markdown text's headings (a repeated heading's next ids
/// are `-1`, `-2`, ...).
fn anchors(text: &str) -> std::collections::HashSet<String> {
    use pulldown_cmark::{Event, Parser, Tag, TagEnd};
    let (mut ids, mut seen) = (std::collections::HashSet::new(), std::collections::HashMap::new());
    let mut heading: Option<String> = None;
    for e in Parser::new(text) {
        match e {
            Event::Start(Tag::Heading { .. }) => heading = Some(String::new()),
            Event::Text(t) | Event::Code(t) => {
                if let Some(h) = heading.as_mut() {
                    h.push_str(&t);
                }
            }
            Event::End(TagEnd::Heading(_)) => {
                let base = heading_id(heading.take().unwrap_or_default().trim());
                let n: &mut usize = seen.entry(base.clone()).or_default();
                ids.insert(if *n == 0 { base.clone() } else { format!("{base}-{n}") });
                *n += 1;
            }
            _ => {}
        }
    }
    ids
}

/// What is wrong with the link `target` of the Markdown file `from`
/// (relative to the crate root `root`): a file that does not exist, or an
/// `#anchor` that is no heading of its Markdown file.
fn check_link(root: &Path, from: &Path, target: &str) -> Option<String> {
    let external = ["http://", "https://", "mailto:"].iter().any(|s| target.starts_with(s));
    if external || target.starts_with('/') {
        return None;
    }
    let (file, anchor) = target.split_once('#').map_or((target, None), |(f, a)| (f, Some(a)));
    let path = if file.is_empty() { root.join(from) } else { root.join(from).parent().unwrap().join(file) };
    if !path.exists() {
        return Some(format!("{}: `{target}`: no such file", from.display()));
    }
    let anchor = anchor.filter(|_| path.extension().is_some_and(|x| x == "md"))?;
    let text = std::fs::read_to_string(&path).ok()?;
    (!anchors(&text).contains(anchor)).then(|| format!("{}: `{target}`: no heading #{anchor}", from.display()))
}

/// Every Markdown file of the repository's documentation (not `target/`
/// or a built book).
fn markdown_files(root: &Path) -> Vec<std::path::PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(root.join(dir)).unwrap().filter_map(Result::ok) {
            let rel = dir.join(e.file_name());
            if e.path().is_dir() {
                if !["target", "book", ".git", "node_modules"].contains(&e.file_name().to_str().unwrap_or("")) {
                    walk(root, &rel, out);
                }
            } else if rel.extension().is_some_and(|x| x == "md") {
                out.push(rel);
            }
        }
    }
    let mut out = vec!["README.md".into(), "CONTRIBUTING.md".into()];
    for dir in ["docs", "sweeps", "results", "tests", "python", "examples"] {
        if root.join(dir).is_dir() {
            walk(root, Path::new(dir), &mut out);
        }
    }
    out.sort();
    out
}

#[test]
fn every_relative_link_of_the_documentation_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut problems = Vec::new();
    let mut checked = 0;
    for file in markdown_files(root) {
        let text = std::fs::read_to_string(root.join(&file)).unwrap();
        for target in links(&text) {
            checked += 1;
            problems.extend(check_link(root, &file, &target));
        }
    }
    // Every chapter in SUMMARY.md exists (above), and every chapter file is in it.
    let listed: std::collections::HashSet<String> = guide_chapters(root).into_iter().collect();
    for e in std::fs::read_dir(root.join("docs/guide/src")).unwrap().filter_map(Result::ok) {
        let name = e.file_name().to_string_lossy().to_string();
        if name.ends_with(".md") && name != "SUMMARY.md" && !listed.contains(&format!("docs/guide/src/{name}")) {
            problems.push(format!("docs/guide/src/{name}: a chapter that SUMMARY.md does not list"));
        }
    }
    println!("{checked} links checked");
    assert!(checked >= 100, "only {checked} links found; the extraction is broken");
    assert!(problems.is_empty(), "{} broken links:\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn the_link_checker_finds_missing_files_and_anchors() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = "# A `code` heading, twice!\n\n# A `code` heading, twice!\n\n[a](#a-code-heading-twice-1) \
                [b](docs/model.md) ![c](nowhere.png) [d](README.md#no-such) `[e](inline.md)`\n\n```text\n[f](x.md)\n```\n";
    assert_eq!(links(text), ["#a-code-heading-twice-1", "docs/model.md", "nowhere.png", "README.md#no-such"]);
    let ids = anchors(text);
    assert!(ids.contains("a-code-heading-twice") && ids.contains("a-code-heading-twice-1"), "{ids:?}");
    let from = Path::new("README.md");
    assert_eq!(check_link(root, from, "docs/model.md"), None);
    assert_eq!(check_link(root, from, "https://example.org/x"), None);
    assert_eq!(check_link(root, from, "nowhere.png").unwrap(), "README.md: `nowhere.png`: no such file");
    assert_eq!(
        check_link(root, from, "README.md#no-such").unwrap(),
        "README.md: `README.md#no-such`: no heading #no-such"
    );
}

/// Every text file of the repository (not `target/`, `.git/`, results or a
/// built book), relative to the crate root.
fn repository_texts(root: &Path) -> Vec<(std::path::PathBuf, String)> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(std::path::PathBuf, String)>) {
        for e in std::fs::read_dir(root.join(dir)).unwrap().filter_map(Result::ok) {
            let rel = dir.join(e.file_name());
            let name = e.file_name().to_string_lossy().to_string();
            if e.path().is_dir() {
                let skipped = ["target", ".git", "book", "node_modules", "__pycache__", ".venv"];
                if !skipped.contains(&name.as_str()) && rel != Path::new("results") {
                    walk(root, &rel, out);
                }
            } else if let Ok(text) = std::fs::read_to_string(e.path()) {
                out.push((rel, text));
            }
        }
    }
    let mut out = Vec::new();
    walk(root, Path::new(""), &mut out);
    out.push(("results/README.md".into(), std::fs::read_to_string(root.join("results/README.md")).unwrap()));
    out.sort();
    out
}

/// Where `text` speaks of a tracker's numbers ("issue" and a number) or of
/// a path outside the repository (the folder beside a checkout): the
/// repository speaks of itself alone.
fn outside_references(text: &str) -> Vec<String> {
    let lower = text.to_lowercase();
    let beside = format!("..{}shared", '/');
    let mut found = Vec::new();
    for (at, _) in lower.match_indices("issue") {
        let rest = lower[at + "issue".len()..].trim_start_matches('s');
        let rest = rest.trim_start_matches([' ', '#', '\n']);
        if rest.starts_with(|c: char| c.is_ascii_digit()) && !lower[..at].ends_with(|c: char| c.is_alphanumeric()) {
            found.push(text[at..].chars().take(19).collect::<String>().replace('\n', " "));
        }
    }
    found.extend(lower.match_indices(&beside).map(|(at, _)| text[at..].chars().take(11).collect::<String>()));
    found
}

#[test]
fn the_repository_speaks_of_itself_alone() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let texts = repository_texts(root);
    assert!(texts.len() > 100, "only {} text files found", texts.len());
    let problems: Vec<String> = texts
        .iter()
        .flat_map(|(p, t)| outside_references(t).into_iter().map(move |q| format!("{}: `{q}`", p.display())))
        .collect();
    assert!(problems.is_empty(), "tracker numbers or paths outside the repository:\n{}", problems.join("\n"));
    let readme = texts.iter().find(|(p, _)| p == Path::new("README.md")).expect("README.md").1.lines().count();
    assert!(readme <= 250, "README.md has {readme} lines: it is the door, the guide is the house (at most 250)");
}

#[test]
fn tracker_numbers_and_outside_paths_are_found() {
    // Written in pieces, so that this file does not hold what it looks for.
    let (word, beside) = (["Is", "sue"].concat(), format!("..{}shared", '/'));
    let t = format!("see {word} 13; {word}s #4 and 5. No t{word} 3, {word}-free, {word}d. {beside}/x");
    let want = [format!("{word} 13; {word}s #4"), format!("{word}s #4 and 5. No"), format!("{beside}/x")];
    assert_eq!(outside_references(&t), want);
}
