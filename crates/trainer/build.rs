//! Embeds the source revision into the trainer (for the run manifest, `trainer::manifest`):
//! `OBJNAV_GIT_REVISION` is `git rev-parse --short HEAD`, with `-dirty` when `git status
//! --porcelain` lists changes, or `unknown` where there is no git or no repository.

use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=build.rs");
    let revision = match git(&["rev-parse", "--short", "HEAD"]) {
        Some(rev) if !rev.is_empty() => {
            // --no-optional-locks: status must not refresh (and so touch) the index, which
            // would rerun this script on every build.
            let dirty = git(&["--no-optional-locks", "status", "--porcelain"])
                .is_some_and(|s| !s.is_empty());
            if dirty { format!("{rev}-dirty") } else { rev }
        }
        _ => "unknown".to_owned(),
    };
    // Rebuild when the checked-out commit or the index changes.
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        let dir = PathBuf::from(dir);
        let mut watched = vec![dir.join("HEAD"), dir.join("index"), dir.join("packed-refs")];
        if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watched.push(dir.join(r));
        }
        // A path that does not exist would rerun the script on every build.
        for f in watched.into_iter().filter(|f| f.exists()) {
            println!("cargo:rerun-if-changed={}", f.display());
        }
    }
    println!("cargo:rustc-env=OBJNAV_GIT_REVISION={revision}");
}
