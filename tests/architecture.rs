//! The shape of the code, checked: the physics and the learner import
//! nothing above them, the engine reaches the biped model only through the
//! `Model` interface, the top-level modules import each other without
//! cycles, no function in `src/` is over 100 lines and no file over 800
//! lines of non-test code, and no `Result` of non-test code has a bare
//! `String` for its error.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Longest function, in lines (signature to closing brace).
const MAX_FUNCTION_LINES: usize = 100;
/// Longest file, in lines of non-test code.
const MAX_FILE_LINES: usize = 800;

/// Modules the model and the learner must not import.
const ABOVE_MODEL_AND_LEARNER: [&str; 9] =
    ["job", "config", "sweep", "report", "export", "cli", "biped", "optimum", "landscape"];

/// The biped model's modules: the engine reaches them only through the
/// `Model` interface (`sweep::Model`) and the values a model hands it.
const MODEL_SIDE: [&str; 7] = ["model", "learner", "job", "noise", "biped", "config", "protocol"];

/// The engine: nothing it imports, directly or through other modules,
/// is of [`MODEL_SIDE`].
const ENGINE: [&str; 3] = ["sweep", "design", "sensitivity"];

/// The search runs on the engine but reads the report's statistics,
/// number formatting and figures, and the report is the biped's (it
/// names its measures): so only the search's own imports are checked.
const BESIDE_ENGINE: [&str; 1] = ["search"];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The files of `src/` with their top-level module and their non-test
/// lines (test modules, comments and doc comments dropped).
fn files() -> Vec<(String, PathBuf, Vec<String>)> {
    let mut paths = Vec::new();
    sources(&src(), &mut paths);
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let rel = p.strip_prefix(src()).unwrap();
            let top =
                rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
            let text = std::fs::read_to_string(&p).unwrap();
            (top, p, code_lines(&text))
        })
        .collect()
}

/// The lines outside `#[cfg(test)]` items, without comment lines.
fn code_lines(text: &str) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        if l.trim() == "#[cfg(test)]" {
            // Skip the item that follows, up to its closing brace at the same indentation.
            let indent = l.len() - l.trim_start().len();
            i += 1;
            while i < lines.len() {
                let t = lines[i];
                let closes = t.len() - t.trim_start().len() == indent && t.trim_start().starts_with('}');
                let one_line = t.trim_end().ends_with(';') && t.len() - t.trim_start().len() == indent;
                i += 1;
                if closes || one_line {
                    break;
                }
            }
            continue;
        }
        if !l.trim_start().starts_with("//") {
            out.push(l.to_string());
        }
        i += 1;
    }
    out
}

/// The top-level modules a file's code names through `crate::`.
fn imports(lines: &[String]) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for l in lines {
        let mut rest = l.as_str();
        while let Some(k) = rest.find("crate::") {
            rest = &rest[k + "crate::".len()..];
            let name: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

#[test]
fn the_model_and_the_learner_import_nothing_above_them() {
    let mut bad = Vec::new();
    for (top, path, lines) in files() {
        if top != "model" && top != "learner" {
            continue;
        }
        for m in imports(&lines) {
            if ABOVE_MODEL_AND_LEARNER.contains(&m.as_str()) {
                bad.push(format!("{} imports crate::{m}", path.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// Which top-level modules each one's non-test code imports.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (top, _, lines) in files() {
        let deps = graph.entry(top.clone()).or_default();
        deps.extend(imports(&lines).into_iter().filter(|m| *m != top));
    }
    graph
}

/// The import chains from `start` (directly or transitively) to a module
/// of `forbidden`, breadth first: the shortest chain to each one reached.
fn chains_to(g: &BTreeMap<String, BTreeSet<String>>, start: &str, forbidden: &[&str]) -> Vec<Vec<String>> {
    let mut via: BTreeMap<String, Vec<String>> = BTreeMap::from([(start.to_string(), vec![start.to_string()])]);
    let mut queue = std::collections::VecDeque::from([start.to_string()]);
    let mut out = Vec::new();
    while let Some(n) = queue.pop_front() {
        for d in g.get(&n).into_iter().flatten() {
            if via.contains_key(d) {
                continue;
            }
            let mut chain = via[&n].clone();
            chain.push(d.clone());
            if forbidden.contains(&d.as_str()) {
                out.push(chain.clone());
            }
            via.insert(d.clone(), chain);
            queue.push_back(d.clone());
        }
    }
    out
}

#[test]
fn the_engine_reaches_the_model_only_through_its_interface() {
    let g = graph();
    let mut bad = Vec::new();
    for e in ENGINE {
        assert!(g.contains_key(e), "no module {e}");
        bad.extend(chains_to(&g, e, &MODEL_SIDE).into_iter().map(|c| c.join(" -> ")));
    }
    for e in BESIDE_ENGINE {
        bad.extend(g[e].iter().filter(|d| MODEL_SIDE.contains(&d.as_str())).map(|d| format!("{e} -> {d}")));
    }
    assert!(
        bad.is_empty(),
        "the engine imports the model's modules (pass what it needs through sweep::Model): {bad:#?}"
    );
}

#[test]
fn top_level_modules_import_each_other_without_cycles() {
    let graph = graph();
    // Depth-first search for a back edge.
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let start = path.iter().position(|p| p == n).unwrap();
                let mut cycle = path[start..].to_vec();
                cycle.push(n.to_string());
                return Some(cycle);
            }
            _ => {}
        }
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for d in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(d, g, state, path) {
                return Some(c);
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if let Some(cycle) = visit(n, &graph, &mut state, &mut Vec::new()) {
            panic!("import cycle: {}", cycle.join(" -> "));
        }
    }
}

/// Functions of non-test code and their length in lines.
fn functions(lines: &[String]) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let sig = ["fn ", "pub fn ", "pub(crate) fn ", "const fn ", "pub const fn ", "pub(super) fn "]
            .iter()
            .find_map(|p| t.strip_prefix(p));
        let Some(rest) = sig else { continue };
        let name: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
        let indent = l.len() - t.len();
        // The signature ends at its body's `{`, or at `;` for a declaration (trait method).
        let Some(open) = lines[i..].iter().position(|x| x.contains('{') || x.trim_end().ends_with(';')) else {
            continue;
        };
        if !lines[i + open].contains('{') {
            continue;
        }
        if lines[i + open].trim_end().ends_with('}') {
            out.push((name, open + 1));
            continue;
        }
        let Some(end) = lines[i..].iter().position(|x| {
            let xt = x.trim_start();
            x.len() - xt.len() == indent && xt.starts_with('}')
        }) else {
            continue;
        };
        out.push((name, end + 1));
    }
    out
}

#[test]
fn functions_and_files_are_of_a_size_a_person_can_hold() {
    let mut bad = Vec::new();
    for (_, path, lines) in files() {
        if lines.len() > MAX_FILE_LINES {
            bad.push(format!("{}: {} lines of non-test code (at most {MAX_FILE_LINES})", path.display(), lines.len()));
        }
        for (name, n) in functions(&lines) {
            if n > MAX_FUNCTION_LINES {
                bad.push(format!("{}: fn {name} is {n} lines (at most {MAX_FUNCTION_LINES})", path.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The `Result`s of non-test code whose error type is a bare `String`, as
/// `file: line` (errors are typed enums or structs: a message to match on
/// is not an error a caller can tell apart, or a test pin down).
fn string_errors(path: &str, lines: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let mut rest = l.as_str();
        while let Some(k) = rest.find("Result<") {
            rest = &rest[k + "Result<".len()..];
            // The generic arguments up to the matching `>`, split at top-level commas.
            let (mut depth, mut args, mut arg) = (0i32, Vec::new(), String::new());
            for c in rest.chars() {
                match c {
                    '<' | '(' | '[' => depth += 1,
                    '>' | ')' | ']' if depth == 0 => break,
                    '>' | ')' | ']' => depth -= 1,
                    ',' if depth == 0 => {
                        args.push(std::mem::take(&mut arg));
                        continue;
                    }
                    _ => {}
                }
                arg.push(c);
            }
            args.push(arg);
            if args.len() == 2 && ["String", "std::string::String"].contains(&args[1].trim()) {
                out.push(format!("{path}: {}: {}", i + 1, l.trim()));
            }
        }
    }
    out
}

#[test]
fn no_result_has_a_string_for_its_error() {
    let mut bad = Vec::new();
    for (_, path, lines) in files() {
        bad.extend(string_errors(&path.display().to_string(), &lines));
    }
    assert!(bad.is_empty(), "errors are typed (thiserror), not strings: {bad:#?}");
}

#[test]
fn the_checks_themselves_see_what_they_check() {
    let text =
        "use crate::model::Walker;\nfn a() {\n    x();\n}\n#[cfg(test)]\nmod tests {\n    use crate::job::Job;\n}\n";
    let lines = code_lines(text);
    assert_eq!(imports(&lines), BTreeSet::from(["model".to_string()]));
    assert_eq!(functions(&lines), vec![("a".to_string(), 3)]);
    assert!(files().iter().any(|(top, _, _)| top == "model"));
    let results = [
        "fn a() -> Result<(), String> {",
        "static X: OnceLock<Result<Vec<(u8, u8)>, std::string::String>> = OnceLock::new();",
        "fn b() -> Result<Option<String>, E> {",
        "fn c() -> Result<(Vec<u8>, Option<String>), E> {",
        "fn d() -> std::io::Result<String> {",
    ];
    let lines: Vec<String> = results.iter().map(|l| l.to_string()).collect();
    assert_eq!(
        string_errors("x.rs", &lines),
        vec![format!("x.rs: 1: {}", results[0]), format!("x.rs: 2: {}", results[1])]
    );
    // A forbidden module two imports away is found, with its chain.
    let set = |m: &[&str]| m.iter().map(|s| s.to_string()).collect::<BTreeSet<String>>();
    let g = BTreeMap::from([
        ("sweep".to_string(), set(&["export", "math"])),
        ("export".to_string(), set(&["job"])),
        ("job".to_string(), set(&["model"])),
    ]);
    let chains: Vec<String> = chains_to(&g, "sweep", &["job", "model"]).iter().map(|c| c.join(" -> ")).collect();
    assert_eq!(chains, ["sweep -> export -> job", "sweep -> export -> job -> model"]);
    assert!(chains_to(&g, "sweep", &["noise"]).is_empty());
}

/// CONTRIBUTING.md's architecture map has a row (`| `NAME` | role |
/// imports |`) for every module of `src/lib.rs`, and none for a module that
/// is gone.
#[test]
fn the_architecture_map_names_every_module() {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let modules: BTreeSet<String> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod ").or_else(|| l.trim().strip_prefix("mod ")))
        .map(|m| m.trim_end_matches(';').to_string())
        .collect();
    let map = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("CONTRIBUTING.md")).unwrap();
    let section = map.split("### Every module").nth(1).expect("CONTRIBUTING.md has its module map");
    let section = section.split("\n#").next().unwrap();
    let rows: BTreeSet<String> = section
        .lines()
        .filter_map(|l| l.strip_prefix("| `")?.split('`').next().map(str::to_string))
        .filter(|name| !name.contains('/'))
        .collect();
    assert!(modules.len() > 20 && modules.contains("sweep"), "{modules:?}");
    let missing: Vec<&String> = modules.difference(&rows).collect();
    let stale: Vec<&String> = rows.difference(&modules).collect();
    assert!(
        missing.is_empty() && stale.is_empty(),
        "CONTRIBUTING.md's map lacks {missing:?}, names no module {stale:?}"
    );
}
