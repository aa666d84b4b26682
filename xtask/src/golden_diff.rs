//! `cargo xtask verify --against REV`: what a change does to the numbers.
//! Every metric, trace and verdict of this run that differs beyond the
//! golden tolerance from the goldens at REV (`git show REV:golden/...`), old
//! → new with Δ %, worst first: verdicts that changed status, modes that
//! started or stopped failing, then numbers by |Δ %|, then numbers that
//! appeared or disappeared. Printed, appended to the CI step summary and
//! written to `<out>/golden-diff.md`.

use std::path::Path;

use rns_harness::fmt::sig4;
use rns_harness::golden::{self, Difference};
use rns_harness::pipeline::Outcome;

/// Sort key: lower is worse.
fn rank(d: &Difference) -> (u8, i64) {
    match d {
        Difference::Verdict { .. } => (0, 0),
        Difference::Mode { .. } => (1, 0),
        _ => match d.delta_pct() {
            Some(p) => (2, -(p.abs() * 1e6) as i64),
            None => (3, 0),
        },
    }
}

fn cells(d: &Difference) -> Option<(String, String, String)> {
    let opt = |v: &Option<f64>| v.map(sig4).unwrap_or_else(|| "—".into());
    let short = |v: &Option<golden::GoldenVerdict>| v.as_ref().map(|v| v.line.clone()).unwrap_or_else(|| "—".into());
    Some(match d {
        Difference::SpecHash { .. } | Difference::Overrides { .. } => return None,
        Difference::Verdict { index, old, new } => (format!("verdict {index}"), short(old), short(new)),
        Difference::Mode { mode, old, new } => (
            format!("mode {mode}"),
            old.clone().unwrap_or_else(|| "ran".into()),
            new.clone().unwrap_or_else(|| "ran".into()),
        ),
        Difference::Metric { mode, metric, old, new } => (format!("{mode} `{metric}`"), opt(old), opt(new)),
        Difference::Trace { mode, signal, differing, of, worst } => match worst {
            Some((t, a, b)) => (
                format!("{mode} trace `{signal}` ({differing}/{of} samples; worst at t = {} s)", sig4(*t)),
                sig4(*a),
                sig4(*b),
            ),
            None => (format!("{mode} trace `{signal}`"), format!("{of} samples"), format!("{differing} samples")),
        },
    })
}

fn escape(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The Markdown table of the differences against `rev`.
pub fn table(root: &Path, rev: &str, outcomes: &[Outcome]) -> String {
    let mut rows: Vec<(String, Difference)> = Vec::new();
    let mut notes = Vec::new();
    let (mut unchanged, mut hash_only) = (0, 0);
    for o in outcomes {
        let name = &o.scenario.name;
        let Some(summary) = crate::git::show(root, rev, &format!("golden/{name}.snap")) else {
            notes.push(format!("`{name}`: new (no golden at {rev})"));
            continue;
        };
        let trace = crate::git::show(root, rev, &format!("golden/traces/{name}.snap"));
        let old = match golden::from_texts(&summary, trace.as_deref()) {
            Ok(g) => g,
            Err(e) => {
                notes.push(format!("`{name}`: the golden at {rev} cannot be compared: {e}"));
                continue;
            }
        };
        let diffs = golden::compare(&old, &o.snapshot);
        if diffs.iter().all(|d| matches!(d, Difference::SpecHash { .. } | Difference::Overrides { .. })) {
            if diffs.is_empty() {
                unchanged += 1;
            } else {
                hash_only += 1;
            }
        }
        rows.extend(diffs.into_iter().map(|d| (name.clone(), d)));
    }
    rows.retain(|(_, d)| cells(d).is_some());
    rows.sort_by(|a, b| rank(&a.1).cmp(&rank(&b.1)).then_with(|| a.0.cmp(&b.0)));
    let cases = {
        let mut v: Vec<&String> = rows.iter().map(|(n, _)| n).collect();
        v.dedup();
        v.sort();
        v.dedup();
        v.len()
    };
    let mut s = format!(
        "### Golden changes against `{rev}`: {} difference(s) in {cases} case(s)\n\n\
         {unchanged} case(s) unchanged, {hash_only} with only a changed spec hash; tolerance relative {:e}.\n\n",
        rows.len(),
        golden::RTOL
    );
    if !rows.is_empty() {
        s.push_str("| case | what | old | new | Δ % |\n|---|---|---|---|---|\n");
        for (name, d) in &rows {
            let (what, old, new) = cells(d).expect("retained");
            let pct = d.delta_pct().map(|p| format!("{p:+.3}")).unwrap_or_default();
            s.push_str(&format!("| `{name}` | {} | {} | {} | {pct} |\n", escape(&what), escape(&old), escape(&new)));
        }
    }
    for n in notes {
        s.push_str(&format!("\n- {n}"));
    }
    s.push('\n');
    s
}
