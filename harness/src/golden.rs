//! Golden snapshots: one small, rounded, human-readable summary per scenario
//! (and per sweep case) in `golden/<name>.snap`, in insta's file format so
//! that `cargo insta review` works on them too. The summary holds the name,
//! the hash of the resolved spec, every metric of every mode (4 significant
//! digits), the criteria verdicts, and the base torques every 10 ms per mode
//! so that a change of shape shows in the PR diff.
//!
//! `check` never writes; `bless` writes. Numeric tolerance is the rounding:
//! a change below the 4th significant digit is not drift.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::runner::{Evaluated, Run};
use crate::validate::Scenario;

/// Decimation of the trace in the golden, s.
pub const TRACE_PERIOD: f64 = 0.01;

/// 4 significant digits, plain notation for 1e-3 ≤ |x| < 1e6.
pub fn sig4(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    // Round first so that 9.9996 → 10.00 picks the right exponent.
    let e0 = x.abs().log10().floor() as i32;
    let scale = 10f64.powi(3 - e0);
    let r = (x * scale).round() / scale;
    let e = r.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let decimals = (3 - e).max(0) as usize;
        let s = format!("{r:.decimals$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    } else {
        format!("{r:.3e}")
    }
}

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

/// Write `dir/<name>.snap` in insta's format.
pub fn bless(dir: &Path, name: &str, content: &str) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let text = format!("---\nsource: harness/tests/golden.rs\nexpression: summary\n---\n{}\n", normalize(content));
    std::fs::write(snap_path(dir, name), text)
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
    fn four_significant_digits() {
        assert_eq!(sig4(51.2345), "51.23");
        assert_eq!(sig4(-0.000123456), "-1.235e-4");
        assert_eq!(sig4(0.0012345), "0.001235");
        assert_eq!(sig4(9.99996), "10");
        assert_eq!(sig4(123456.0), "123500");
        assert_eq!(sig4(1.5e7), "1.500e7");
        assert_eq!(sig4(0.7), "0.7");
        assert_eq!(sig4(-0.0), "0");
    }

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
        let _ = std::fs::remove_dir_all(&dir);
    }
}
