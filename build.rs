//! Records the git revision the binary is built from, for the metadata of
//! every table gaitsweep writes: the short commit hash, with `-dirty` when
//! tracked files differ from it; and the target triple, for the platform
//! fingerprint (`src/platform.rs`).
//!
//! Nothing here may write into the repository: the script reruns when
//! `HEAD`, the branch ref or the index changes, so a `git status` that
//! refreshed the index (as a plain one does in a fresh clone) would make
//! the next `cargo build` run it, and recompile the crate, again. Hence
//! `--no-optional-locks`. The git paths come from `git rev-parse
//! --git-path`, which also finds them in a worktree, where `.git` is a file.
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").arg("--no-optional-locks").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    // What goes into the binary, besides Cargo.toml and build.rs (which
    // cargo watches anyway): a change there can change `-dirty`.
    for dir in ["src", "protocols", "assets"] {
        println!("cargo:rerun-if-changed={dir}");
    }
    let mut watched = vec!["HEAD".to_string(), "index".to_string(), "packed-refs".to_string()];
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watched.push(branch);
    }
    // Only files that exist: cargo reruns a script on every build while a
    // path it watches is missing (`packed-refs` often is).
    for name in watched {
        if let Some(path) = git(&["rev-parse", "--git-path", &name]).filter(|p| std::path::Path::new(p).exists()) {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    let rev = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    println!("cargo:rustc-env=GAITSWEEP_GIT_REVISION={rev}{}", if dirty { "-dirty" } else { "" });
    let target = std::env::var("TARGET").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=GAITSWEEP_TARGET={target}");
}
