//! Golden snapshots: one small, rounded, human-readable summary per scenario
//! (and per sweep case) in `golden/<name>.snap`, in insta's file format so
//! that `cargo insta review` works on them too. The summary holds the name,
//! the hash of the resolved spec, every metric of every mode (4 significant
//! digits), the criteria verdicts, and the base torques every 10 ms per mode
//! so that a change of shape shows in the PR diff.
//!
//! `check` never writes the golden; on a mismatch `write_pending` writes
//! `golden/<name>.snap.new` in insta's format beside it, so that
//! `cargo insta review` (accept / reject) works straight after the main job;
//! `bless` writes the golden. This is the project's one golden checker.
//! Numeric tolerance is the rounding: a change below the 4th significant
//! digit is not drift.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::fmt::sig4;
use crate::runner::{Evaluated, Run};
use crate::validate::Scenario;

/// Decimation of the trace in the golden, s.
pub const TRACE_PERIOD: f64 = 0.01;

/// The summary text of one scenario.
pub fn summary(sc: &Scenario, ev: &Evaluated, runs: &[Run]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "scenario: {}", sc.name);
    let _ = writeln!(s, "spec_hash: {}", sc.spec_hash);
    if !sc.sets.is_empty() {
        let _ = writeln!(s, "overrides: [{}]", sc.sets.join(", "));
    }
    let _ = writeln!(s, "verdicts:");
    if ev.verdicts.is_empty() {
        let _ = writeln!(s, "  (no criteria)");
    }
    for v in &ev.verdicts {
        let _ = writeln!(s, "  - {}", v.line());
    }
    let _ = writeln!(s, "metrics:");
    for m in &ev.modes {
        let _ = writeln!(s, "  {}:", m.mode);
        if let Some(e) = &m.error {
            let _ = writeln!(s, "    error: {e}");
            continue;
        }
        for (k, v) in &m.metrics {
            let _ = writeln!(s, "    {k}: {}", sig4(*v));
        }
    }
    let every = ((TRACE_PERIOD / sc.period).round() as usize).max(1);
    let _ = writeln!(s, "trace (every {} ms):", sig4(every as f64 * sc.period * 1e3));
    for r in runs {
        let Ok(tr) = &r.trace else { continue };
        let _ = writeln!(s, "  {}:", r.mode);
        for b in &sc.layout.base {
            let name = format!("{b}_torque");
            let Some(x) = tr.signal(&name) else { continue };
            let _ = writeln!(s, "    {name}:");
            let vals: Vec<String> = x.iter().step_by(every).map(|v| sig4(*v)).collect();
            for chunk in vals.chunks(10) {
                let _ = writeln!(s, "      {}", chunk.join(" "));
            }
        }
    }
    s
}

pub fn snap_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.snap"))
}

/// Where a mismatching run's summary goes for review (insta's pending snapshot).
pub fn pending_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.snap.new"))
}

/// insta's snapshot file: its `---` header, then the content.
fn snap_text(content: &str) -> String {
    format!("---\nsource: harness/src/golden.rs\nexpression: summary\n---\n{}\n", normalize(content))
}

/// The content of a snapshot file (after insta's `---` header).
pub fn read_content(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let body = match text.strip_prefix("---\n") {
        Some(rest) => rest.split_once("\n---\n").map(|(_, b)| b.to_string()).unwrap_or_else(|| rest.to_string()),
        None => text,
    };
    Some(body)
}

/// Whether the golden matches.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Match,
    Missing,
    /// A unified diff, golden (−) against this run (+).
    Drift(String),
}

impl Status {
    pub fn label(&self) -> &'static str {
        match self {
            Status::Match => "match",
            Status::Missing => "missing",
            Status::Drift(_) => "drift",
        }
    }
}

fn normalize(s: &str) -> String {
    s.replace("\r\n", "\n").trim_end().to_string()
}

/// Compare a summary with `dir/<name>.snap`; never writes.
pub fn check(dir: &Path, name: &str, content: &str) -> Status {
    match read_content(&snap_path(dir, name)) {
        None => Status::Missing,
        Some(old) if normalize(&old) == normalize(content) => Status::Match,
        Some(old) => {
            let (a, b) = (normalize(&old), normalize(content));
            let diff = similar::TextDiff::from_lines(&a, &b);
            let text = diff.unified_diff().context_radius(2).header("golden", "this run").to_string();
            Status::Drift(text)
        }
    }
}

/// Write `dir/<name>.snap` in insta's format (and drop a pending `.snap.new`).
pub fn bless(dir: &Path, name: &str, content: &str) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    crate::atomic::write(&snap_path(dir, name), snap_text(content))?;
    remove_pending(dir, name)
}

/// Write `dir/<name>.snap.new` for `cargo insta review`.
pub fn write_pending(dir: &Path, name: &str, content: &str) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    crate::atomic::write(&pending_path(dir, name), snap_text(content))
}

/// Drop a stale `dir/<name>.snap.new` (the golden matches again).
pub fn remove_pending(dir: &Path, name: &str) -> std::io::Result<()> {
    match std::fs::remove_file(pending_path(dir, name)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// Goldens in `dir` whose name is not in `names` (a golden without a spec is an error).
pub fn orphans(dir: &Path, names: &[String]) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut out: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "snap"))
        .filter(|p| {
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
            !names.iter().any(|n| n == stem)
        })
        .collect();
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_and_bless_round_trip() {
        let dir = std::env::temp_dir().join(format!("rns-golden-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(check(&dir, "a", "x: 1\n"), Status::Missing);
        bless(&dir, "a", "x: 1\n").unwrap();
        assert_eq!(check(&dir, "a", "x: 1"), Status::Match);
        let Status::Drift(d) = check(&dir, "a", "x: 2\n") else { panic!("no drift") };
        assert!(d.contains("-x: 1") && d.contains("+x: 2"), "{d}");
        assert_eq!(orphans(&dir, &["b".into()]), vec![dir.join("a.snap")]);
        write_pending(&dir, "a", "x: 2\n").unwrap();
        assert_eq!(read_content(&pending_path(&dir, "a")).as_deref(), Some("x: 2\n"));
        bless(&dir, "a", "x: 2\n").unwrap();
        assert!(!pending_path(&dir, "a").exists(), "bless removes the pending snapshot");
        assert_eq!(check(&dir, "a", "x: 2"), Status::Match);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
