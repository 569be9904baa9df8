//! The documentation as its tests read it: which files, in which order,
//! and their fenced code blocks with their `<!-- docs-test: ... -->`
//! directives. Shared by tests/docs.rs, which runs the snippets, and
//! tests/python_package.rs, which runs the Python snippets that need the
//! installed package (directive `package`).

use std::path::Path;

/// One fenced code block of a Markdown file.
#[derive(Debug, Clone, PartialEq)]
pub struct Snippet {
    /// The fence's language (`sh`, `python`, `toml`, ...).
    pub lang: String,
    /// The 1-based line of the opening fence.
    pub line: usize,
    pub body: String,
    /// The directives of a `<!-- docs-test: ... -->` line just before the fence.
    pub directives: Vec<String>,
}

impl Snippet {
    /// A Python snippet that imports the package: tests/docs.rs leaves it
    /// to tests/python_package.rs, whose environment has it installed.
    pub fn needs_the_package(&self) -> bool {
        self.lang == "python" && self.directives == ["package"]
    }
}

/// Every fenced code block of `text`, with its directives.
pub fn snippets(text: &str) -> Vec<Snippet> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let Some(lang) = lines[i].strip_prefix("```") else {
            i += 1;
            continue;
        };
        let start = i;
        let end = (i + 1..lines.len()).find(|&j| lines[j].trim_end() == "```").unwrap_or(lines.len());
        let previous = (0..start).rev().map(|j| lines[j].trim()).find(|l| !l.is_empty());
        let directives = previous
            .and_then(|l| l.strip_prefix("<!-- docs-test:"))
            .and_then(|l| l.strip_suffix("-->"))
            .map(|d| d.split(';').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect())
            .unwrap_or_default();
        let body = lines[start + 1..end].iter().map(|l| format!("{l}\n")).collect();
        out.push(Snippet { lang: lang.trim().to_string(), line: start + 1, body, directives });
        i = end + 1;
    }
    out
}

/// The link and image targets of a Markdown text, outside code, in order.
pub fn links(text: &str) -> Vec<String> {
    use pulldown_cmark::{Event, Parser, Tag};
    Parser::new(text)
        .filter_map(|e| match e {
            Event::Start(Tag::Link { dest_url, .. } | Tag::Image { dest_url, .. }) => Some(dest_url.to_string()),
            _ => None,
        })
        .collect()
}

/// The chapters of the user guide, in `SUMMARY.md`'s order (relative to the crate root).
pub fn guide_chapters(root: &Path) -> Vec<String> {
    let summary = std::fs::read_to_string(root.join("docs/guide/src/SUMMARY.md")).expect("the guide's SUMMARY.md");
    links(&summary).into_iter().map(|l| format!("docs/guide/src/{l}")).collect()
}

/// The documentation whose snippets run, in reading order.
pub fn documentation(root: &Path) -> Vec<String> {
    let mut files = vec!["README.md".to_string()];
    files.extend(guide_chapters(root));
    files.extend(["CONTRIBUTING.md".to_string(), "sweeps/README.md".to_string()]);
    files
}

/// Every snippet of the documentation, in reading order, with its file.
pub fn documentation_snippets(root: &Path) -> Vec<(String, Snippet)> {
    let mut out = Vec::new();
    for file in documentation(root) {
        let text = std::fs::read_to_string(root.join(&file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        out.extend(snippets(&text).into_iter().map(|s| (file.clone(), s)));
    }
    out
}
