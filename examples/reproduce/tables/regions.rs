//! Generated regions of the documentation: the text between
//! `<!-- KIND:NAME begin -->` and `<!-- KIND:NAME end -->` (each marker on
//! a line of its own) is made by code, and a region is either checked
//! (its text must be what the code makes now) or rewritten.
//!
//! A region may be indented (inside a list item): its lines carry the
//! begin marker's indentation, which is taken off before the text is
//! compared and put back when it is written.
//!
//! Shared by `examples/reproduce` (the results tables) and
//! `tests/generated_docs.rs` (the command-line reference and the column
//! dictionary, and the results tables that are quick to make).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The environment variable that makes a check rewrite the regions
/// instead of failing on a difference (`GAITSWEEP_UPDATE_DOCS=1 cargo test
/// --test generated_docs`; the tool itself writes unless `--check`).
#[allow(dead_code)]
pub const UPDATE_VARIABLE: &str = "GAITSWEEP_UPDATE_DOCS";

/// Whether [`UPDATE_VARIABLE`] asks for the regions to be rewritten.
#[allow(dead_code)]
pub fn update_requested() -> bool {
    std::env::var_os(UPDATE_VARIABLE).is_some_and(|v| !v.is_empty() && v != "0")
}

/// One region of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub name: String,
    /// The indentation of its markers.
    pub indent: String,
    /// Its text without the indentation (every line ends with a newline).
    pub text: String,
    /// The 1-based line of its begin marker.
    pub line: usize,
    /// Byte range of its lines in the file (between the markers' lines).
    range: std::ops::Range<usize>,
}

/// A file's regions that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}:{line}: {what}", file.display())]
pub struct MarkerError {
    pub file: PathBuf,
    pub line: usize,
    pub what: String,
}

/// A file whose regions cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RegionError {
    #[error("{}: {source}", file.display())]
    Io { file: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Marker(#[from] MarkerError),
}

fn read(file: &Path) -> Result<String, RegionError> {
    std::fs::read_to_string(file).map_err(|source| RegionError::Io { file: file.to_path_buf(), source })
}

/// `(kind, name, is_begin)` of a marker line, if it is one of `kind`.
fn marker<'a>(line: &'a str, kind: &str) -> Option<(&'a str, bool)> {
    let inner = line.trim().strip_prefix("<!--")?.strip_suffix("-->")?.trim();
    let rest = inner.strip_prefix(kind)?.strip_prefix(':')?;
    let (name, word) = rest.rsplit_once(' ')?;
    match word {
        "begin" => Some((name, true)),
        "end" => Some((name, false)),
        _ => None,
    }
}

/// Every region of `kind` in `text` (the file's contents; `file` names it
/// in errors), in order. A begin without its end, an end without its
/// begin, a region inside another and a name given twice are errors.
pub fn regions(file: &Path, text: &str, kind: &str) -> Result<Vec<Region>, MarkerError> {
    let err = |line: usize, what: String| MarkerError { file: file.to_path_buf(), line, what };
    let mut out: Vec<Region> = Vec::new();
    let mut open: Option<(String, String, usize, usize)> = None;
    let mut offset = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let start = offset;
        offset += line.len();
        let Some((name, begin)) = marker(line, kind) else { continue };
        match (begin, open.take()) {
            (true, None) => {
                let indent = line[..line.len() - line.trim_start().len()].to_string();
                open = Some((name.to_string(), indent, i + 1, offset));
            }
            (true, Some((outer, ..))) => {
                return Err(err(i + 1, format!("`{kind}:{name} begin` inside the region `{outer}`")));
            }
            (false, None) => return Err(err(i + 1, format!("`{kind}:{name} end` without its begin"))),
            (false, Some((open_name, indent, at, from))) if open_name == name => {
                if out.iter().any(|r| r.name == name) {
                    return Err(err(at, format!("a second region `{kind}:{name}`")));
                }
                let body = &text[from..start];
                let text = dedent(body, &indent)
                    .map_err(|l| err(at + l, format!("a line of `{kind}:{name}` is not indented as its markers")))?;
                out.push(Region { name: name.to_string(), indent, text, line: at, range: from..start });
            }
            (false, Some((open_name, _, at, _))) => {
                return Err(err(at, format!("`{kind}:{open_name} begin` ends with `{kind}:{name} end`")));
            }
        }
    }
    match open {
        Some((name, _, at, _)) => Err(err(at, format!("`{kind}:{name} begin` without its end"))),
        None => Ok(out),
    }
}

/// `body` with `indent` taken off every line that is not blank; the
/// 1-based line (within the body) of one that lacks it.
fn dedent(body: &str, indent: &str) -> Result<String, usize> {
    let mut out = String::new();
    for (i, line) in body.split_inclusive('\n').enumerate() {
        if line.trim().is_empty() {
            out.push('\n');
        } else {
            out.push_str(line.strip_prefix(indent).ok_or(i + 1)?);
        }
    }
    Ok(out)
}

fn indented(text: &str, indent: &str) -> String {
    text.split_inclusive('\n')
        .map(|l| if l.trim().is_empty() { "\n".to_string() } else { format!("{indent}{l}") })
        .collect()
}

/// What a check of one file found.
#[derive(Debug, Default)]
pub struct Outcome {
    /// A message per region that differs (a line diff naming the region).
    pub differences: Vec<String>,
    /// The file as it would be with every region made anew.
    pub rewritten: String,
}

/// Makes every region of `kind` of `text` anew with `made` (by name; a
/// region whose name `made` lacks is left as it is: the caller decides
/// what is missing) and compares.
pub fn compare(file: &Path, text: &str, kind: &str, made: &BTreeMap<String, String>) -> Result<Outcome, MarkerError> {
    let found = regions(file, text, kind)?;
    let mut out = Outcome::default();
    let mut at = 0;
    for r in &found {
        out.rewritten.push_str(&text[at..r.range.start]);
        let new = made.get(&r.name).map_or(r.text.as_str(), String::as_str);
        let new = if new.ends_with('\n') || new.is_empty() { new.to_string() } else { format!("{new}\n") };
        if new != r.text {
            out.differences.push(diff(file, kind, r, &new));
        }
        out.rewritten.push_str(&indented(&new, &r.indent));
        at = r.range.end;
    }
    out.rewritten.push_str(&text[at..]);
    Ok(out)
}

/// A unified line diff of a region: what the file has, what the code makes.
fn diff(file: &Path, kind: &str, r: &Region, new: &str) -> String {
    let d = similar::TextDiff::from_lines(r.text.as_str(), new);
    let body = d.unified_diff().context_radius(2).header("in the file", "made by the code").to_string();
    format!("{}:{}: region `{kind}:{}` differs from what the code makes:\n{body}", file.display(), r.line, r.name)
}

/// Checks the regions of `kind` in `file` against `made`, or, when
/// `update`, writes the file with them (only if anything differs). Returns
/// the differences found (empty when the file is up to date; after an
/// update, what was rewritten).
pub fn check_or_update(
    file: &Path,
    kind: &str,
    made: &BTreeMap<String, String>,
    update: bool,
) -> Result<Vec<String>, RegionError> {
    let text = read(file)?;
    let outcome = compare(file, &text, kind, made)?;
    if update && !outcome.differences.is_empty() {
        std::fs::write(file, &outcome.rewritten)
            .map_err(|source| RegionError::Io { file: file.to_path_buf(), source })?;
    }
    Ok(outcome.differences)
}

/// The names of the regions of `kind` in `file`.
pub fn names(file: &Path, kind: &str) -> Result<Vec<String>, RegionError> {
    Ok(regions(file, &read(file)?, kind)?.into_iter().map(|r| r.name).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_are_found_dedented_and_rewritten_in_place() {
        let text = "a\n<!-- x:one begin -->\nold\n<!-- x:one end -->\n   <!-- x:two begin -->\n   t\n\n   u\n   <!-- x:two end -->\nz\n";
        let f = Path::new("f.md");
        let found = regions(f, text, "x").unwrap();
        assert_eq!(
            found.iter().map(|r| (r.name.as_str(), r.text.as_str(), r.line)).collect::<Vec<_>>(),
            [("one", "old\n", 2), ("two", "t\n\nu\n", 5)]
        );
        let made =
            BTreeMap::from([("one".to_string(), "new".to_string()), ("two".to_string(), "t\n\nu\n".to_string())]);
        let o = compare(f, text, "x", &made).unwrap();
        assert_eq!(o.differences.len(), 1);
        assert!(o.differences[0].starts_with("f.md:2: region `x:one` differs"), "{}", o.differences[0]);
        assert!(o.differences[0].contains("-old\n+new\n"), "{}", o.differences[0]);
        assert_eq!(o.rewritten, text.replace("\nold\n", "\nnew\n"));
    }

    #[test]
    fn broken_markers_are_named() {
        let f = Path::new("f.md");
        let e = |t: &str| regions(f, t, "x").unwrap_err().to_string();
        assert_eq!(e("<!-- x:a begin -->\n"), "f.md:1: `x:a begin` without its end");
        assert_eq!(e("\n<!-- x:a end -->\n"), "f.md:2: `x:a end` without its begin");
        assert_eq!(e("<!-- x:a begin -->\n<!-- x:b end -->\n"), "f.md:1: `x:a begin` ends with `x:b end`");
        assert_eq!(e("<!-- x:a begin -->\n<!-- x:b begin -->\n"), "f.md:2: `x:b begin` inside the region `a`");
        assert_eq!(
            e("<!-- x:a begin -->\n<!-- x:a end -->\n<!-- x:a begin -->\n<!-- x:a end -->\n"),
            "f.md:3: a second region `x:a`"
        );
        assert_eq!(
            e("  <!-- x:a begin -->\nno\n  <!-- x:a end -->\n"),
            "f.md:2: a line of `x:a` is not indented as its markers"
        );
        assert!(regions(f, "<!-- y:a begin -->\n", "x").unwrap().is_empty());
    }
}
