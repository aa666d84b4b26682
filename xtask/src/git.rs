//! What the command line knows about its surroundings: the git revision of
//! the checkout and the CI step summary.

use std::path::Path;

/// `git rev-parse --short HEAD` (+ `-dirty`), or `unknown`.
pub fn revision(root: &Path) -> String {
    let out = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match out(&["rev-parse", "--short=12", "HEAD"]) {
        Some(rev) => {
            let dirty = out(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{rev}-dirty")
            } else {
                rev
            }
        }
        None => "unknown".into(),
    }
}

/// Append Markdown to `$GITHUB_STEP_SUMMARY` when CI sets it.
pub fn step_summary(md: &str) {
    if let Ok(p) = std::env::var("GITHUB_STEP_SUMMARY") {
        if !p.is_empty() {
            use std::io::Write;
            if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(&p) {
                let _ = writeln!(f, "{md}");
            }
        }
    }
}

pub use rns_harness::env::is_ci;

/// Check that `rev` names a commit.
pub fn verify_revision(root: &Path, rev: &str) -> Result<(), String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "--verify", "--quiet", &format!("{rev}^{{commit}}")])
        .current_dir(root)
        .output()
        .map_err(|e| format!("git: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err("not a commit of this repository".into())
    }
}

/// A file's content at `rev` (`git show REV:PATH`), None when it is not there.
pub fn show(root: &Path, rev: &str, path: &str) -> Option<String> {
    std::process::Command::new("git")
        .args(["show", &format!("{rev}:{path}")])
        .current_dir(root)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
}
