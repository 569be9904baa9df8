//! The paths `gaitsweep slurm` writes into its scripts: the spec, the
//! folder and the binary, absolute and without `.` or `..`, as Snakemake
//! (`os.path.abspath`) and Nextflow (`Path.normalize()`) write theirs; and
//! which binary the tasks run (`gaitsweep` from `PATH` when that is this
//! binary, its absolute path otherwise).
//!
//! Written by hand: the standard library's `std::path::absolute` keeps
//! `..`, and dropping it lexically is only right where no symbolic link
//! comes before it, which only the file system can tell.

use std::path::{Component, Path, PathBuf};

/// `p` with `.` dropped and each `..` taking away the name before it.
fn lexical(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// Where the kernel takes the absolute path `p`: its longest part that
/// exists, resolved (links followed, `..` taken after them), and the rest
/// of it lexically.
fn resolved(p: &Path) -> PathBuf {
    let parts: Vec<Component> = p.components().collect();
    for k in (1..=parts.len()).rev() {
        let head: PathBuf = parts[..k].iter().collect();
        if let Ok(base) = head.canonicalize() {
            let rest: PathBuf = parts[k..].iter().collect();
            return lexical(&base.join(rest));
        }
    }
    lexical(p)
}

/// `p` absolute and without `.` or `..`: dropped lexically where that
/// names what the kernel would open (the links the user wrote are kept),
/// else (a `..` after a symbolic link) the kernel's resolution.
pub fn normalise(p: &Path) -> std::io::Result<PathBuf> {
    let abs = std::path::absolute(p)?;
    let plain = lexical(&abs);
    if plain == abs || resolved(&plain) == resolved(&abs) { Ok(plain) } else { Ok(resolved(&abs)) }
}

/// The binary the scripts run.
#[derive(Debug, Clone, PartialEq)]
pub struct Launcher {
    /// This binary, absolute and normalised.
    pub exe: PathBuf,
    /// Whether the scripts call it as `gaitsweep` (the first on `PATH` is this binary).
    pub on_path: bool,
}

impl Launcher {
    /// How the scripts and the printed hints name it.
    pub fn word(&self) -> String {
        if self.on_path { "gaitsweep".into() } else { super::slurm::sh_path(&self.exe) }
    }

    /// Whether it is a binary of a cargo build folder (`target/debug`, `target/release`),
    /// which a rebuild replaces under a running array.
    pub fn in_build_folder(&self) -> bool {
        let parent = self.exe.parent();
        let kind = parent.and_then(Path::file_name).is_some_and(|n| n == "debug" || n == "release");
        kind && parent.and_then(Path::parent).and_then(Path::file_name).is_some_and(|n| n == "target")
    }
}

/// Whether `a` and `b` are the same file (device and inode).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// The first `gaitsweep` on `path` (a `PATH` value) that is a file.
fn first_on_path(path: Option<&std::ffi::OsStr>) -> Option<PathBuf> {
    std::env::split_paths(path?).map(|d| d.join("gaitsweep")).find(|p| p.is_file())
}

/// The binary `exe` as the scripts run it, with `path` the submitter's
/// `PATH` (which sbatch exports to the tasks, unless `exports_path` is false).
pub fn launcher(exe: &Path, path: Option<&std::ffi::OsStr>, exports_path: bool) -> std::io::Result<Launcher> {
    let exe = exe.canonicalize()?;
    let on_path = exports_path && first_on_path(path).is_some_and(|p| same_file(&p, &exe));
    Ok(Launcher { exe, on_path })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_normalised_as_the_kernel_resolves_them() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().canonicalize().unwrap();
        std::fs::create_dir_all(d.join("a/deep")).unwrap();
        std::fs::create_dir_all(d.join("b")).unwrap();
        // Lexically: `.` dropped, `..` takes the name before it, also past names not there yet.
        assert_eq!(normalise(&d.join("a/../b/./s.toml")).unwrap(), d.join("b/s.toml"));
        assert_eq!(normalise(&d.join("new/x/../out")).unwrap(), d.join("new/out"));
        // A link the user wrote is kept where nothing follows it with `..`.
        std::os::unix::fs::symlink(d.join("a/deep"), d.join("link")).unwrap();
        assert_eq!(normalise(&d.join("link/./o")).unwrap(), d.join("link/o"));
        // `..` after a link is the link target's parent, as the kernel takes it: d/a, not d.
        assert_eq!(normalise(&d.join("link/../o")).unwrap(), d.join("a/o"));
        assert_eq!(normalise(&d.join("link/..")).unwrap(), d.join("a"));
        // Relative paths are made absolute from the working folder.
        let here = std::env::current_dir().unwrap();
        assert_eq!(normalise(Path::new("x/../y")).unwrap(), lexical(&here.join("y")));
    }

    #[test]
    fn the_launcher_is_gaitsweep_on_path_only_when_that_is_this_binary() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().canonicalize().unwrap();
        let exe = d.join("target/release/gaitsweep");
        std::fs::create_dir_all(exe.parent().unwrap()).unwrap();
        std::fs::write(&exe, "x").unwrap();
        let (linked, other) = (d.join("bin"), d.join("other"));
        std::fs::create_dir_all(&linked).unwrap();
        std::fs::create_dir_all(&other).unwrap();
        std::os::unix::fs::symlink(&exe, linked.join("gaitsweep")).unwrap();
        std::fs::write(other.join("gaitsweep"), "y").unwrap();
        let path = |dirs: &[&Path]| std::env::join_paths(dirs).unwrap();
        let l = launcher(&exe, Some(&path(&[&linked, &other])), true).unwrap();
        assert_eq!((l.word(), l.in_build_folder()), ("gaitsweep".to_string(), true));
        // Another gaitsweep first on PATH, none, or PATH not exported: the absolute path.
        for (p, exports) in [(Some(path(&[&other, &linked])), true), (None, true), (Some(path(&[&linked])), false)] {
            let l = launcher(&exe, p.as_deref(), exports).unwrap();
            assert_eq!(l, Launcher { exe: exe.clone(), on_path: false });
            assert_eq!(l.word(), exe.display().to_string());
        }
        let installed = launcher(&other.join("gaitsweep"), None, true).unwrap();
        assert!(!installed.in_build_folder());
    }
}
