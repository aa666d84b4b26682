//! Reports: the comparison matrix (Markdown), `results.json` and `junit.xml`.
//!
//! `results.json` schema (`"schema": "rns-results/1"`, stable; fields are only added):
//! ```text
//! { "schema": "rns-results/1", "git_revision": "…", "pass": bool,
//!   "scenarios": [ { "name", "file", "spec_hash", "overrides": [..], "pass": bool,
//!       "golden": "match" | "drift" | "missing" | "not_checked",
//!       "modes": { "<mode>": { "error": null | "…", "wall_s": f, "metrics": { "<metric>": f } } },
//!       "criteria": [ { "name", "metric", "subject", "actual": f|null, "bound", "margin": f|null,
//!                       "pass": bool, "reason"? } ] } ],
//!   "claims": [ { "name", "kind": "claim" | "requirement", "source", "reading"?, "reason",
//!       "expected": verdict | null, "verdict": "reproduces" | "does_not_reproduce" | "partly" | null,
//!       "margin": f|null, "status": "ok" | "changed" | "not_evaluated" | "error", "note"?,
//!       "tests": [ { "label", "quantity", "value": f|null, "bound", "margin": f|null, "holds": bool } ] } ] }
//! ```
//! `merge` reads several `results.json` (shards) back with [`read_results`].

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::fmt::sig4;

/// One scenario in `results.json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ScenarioReport {
    pub name: String,
    pub file: String,
    pub spec_hash: String,
    #[serde(default)]
    pub overrides: Vec<String>,
    pub pass: bool,
    pub golden: String,
    pub modes: std::collections::BTreeMap<String, ModeReport>,
    pub criteria: Vec<CriterionReport>,
    /// Key metrics for the matrix columns, in order.
    #[serde(default)]
    pub key_metrics: Vec<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ModeReport {
    pub error: Option<String>,
    pub wall_s: f64,
    pub metrics: std::collections::BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CriterionReport {
    pub name: String,
    pub metric: String,
    pub subject: String,
    pub actual: Option<f64>,
    pub bound: String,
    pub margin: Option<f64>,
    pub pass: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Deliberately not evaluated (its modes were not run): neither pass nor failure.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub not_evaluated: bool,
}

/// Which shard of a sharded run: `k` of `n` (1-based).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Results {
    pub schema: String,
    pub git_revision: String,
    pub pass: bool,
    /// The shard these results are (none: the whole selection).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// Cases selected across all shards (`scenarios` holds this shard's).
    #[serde(default)]
    pub cases_total: usize,
    pub scenarios: Vec<ScenarioReport>,
    /// Every claim and cross-scenario requirement (`specs/claims/`), evaluated.
    #[serde(default)]
    pub claims: Vec<crate::claims::ClaimReport>,
}

pub const SCHEMA: &str = "rns-results/1";

impl Results {
    /// Unsharded results: the total is the number of scenarios.
    pub fn new(git_revision: String, scenarios: Vec<ScenarioReport>) -> Results {
        let n = scenarios.len();
        Results::sharded(git_revision, scenarios, None, n)
    }

    /// Results of shard `shard` of a selection of `cases_total` cases.
    pub fn sharded(
        git_revision: String,
        mut scenarios: Vec<ScenarioReport>,
        shard: Option<Shard>,
        cases_total: usize,
    ) -> Results {
        scenarios.sort_by(|a, b| a.name.cmp(&b.name));
        let pass = scenarios.iter().all(|s| s.pass);
        Results { schema: SCHEMA.into(), git_revision, pass, shard, cases_total, scenarios, claims: Vec::new() }
    }
    /// Evaluate the claims from these results; a failing claim fails the results.
    pub fn evaluate_claims(&mut self, claims: &[crate::claims::Claims]) {
        let reports = crate::claims::evaluate(claims, &crate::claims::ResultsSource { results: self });
        self.pass = self.scenarios.iter().all(|s| s.pass) && reports.iter().all(|c| !c.fails());
        self.claims = reports;
    }

    /// Join the shards of one run: exactly shards 1..=N of the same N, each
    /// once, of the same total, whose cases add up to it, each case once.
    /// Results without a shard count as shard 1/1. Errors name every problem.
    pub fn merge(parts: Vec<(String, Results)>) -> Result<Results, Vec<String>> {
        let mut errs = Vec::new();
        let shard = |r: &Results| r.shard.unwrap_or(Shard { k: 1, n: 1 });
        let Some((_, first)) = parts.first() else { return Err(vec!["no results to merge".into()]) };
        let (n, total) = (shard(first).n, first.cases_total);
        let mut seen: Vec<(usize, &str)> = Vec::new();
        for (from, r) in &parts {
            let s = shard(r);
            if s.n != n {
                errs.push(format!("{from}: shard {}/{}, but {} is shard {}/{n}", s.k, s.n, parts[0].0, shard(first).k));
            }
            if r.cases_total != total {
                errs.push(format!("{from}: a run of {} cases, {} is of {total}", r.cases_total, parts[0].0));
            }
            match seen.iter().find(|(k, _)| *k == s.k) {
                Some((_, other)) => errs.push(format!("{from}: shard {}/{} is also {other}", s.k, s.n)),
                None => seen.push((s.k, from)),
            }
        }
        let missing: Vec<String> =
            (1..=n).filter(|k| !seen.iter().any(|(x, _)| x == k)).map(|k| format!("{k}/{n}")).collect();
        if !missing.is_empty() {
            errs.push(format!("shard(s) {} missing", missing.join(", ")));
        }
        let mut all: Vec<ScenarioReport> = Vec::new();
        for (from, r) in &parts {
            for s in &r.scenarios {
                if all.iter().any(|x| x.name == s.name) {
                    errs.push(format!("{from}: case `{}` is in two shards", s.name));
                } else {
                    all.push(s.clone());
                }
            }
        }
        if errs.is_empty() && all.len() != total {
            errs.push(format!("the shards hold {} cases, the run selected {total}", all.len()));
        }
        if !errs.is_empty() {
            return Err(errs);
        }
        Ok(Results::sharded(first.git_revision.clone(), all, None, total))
    }
}

pub fn read_results(path: &std::path::Path) -> Result<Results, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let r: Results = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if r.schema != SCHEMA {
        return Err(format!("{}: schema `{}`, expected `{SCHEMA}`", path.display(), r.schema));
    }
    Ok(r)
}

/// The comparison matrix: a row per scenario; per key metric the value per mode and the reduction
/// of each mode against the first (`1 − mode/first`); pass/fail per criterion.
pub fn matrix_md(r: &Results) -> String {
    let mut s = String::new();
    let passed = r.scenarios.iter().filter(|x| x.pass).count();
    let _ = writeln!(
        s,
        "## Reactionless motion: {passed}/{} scenarios pass {}\n",
        r.scenarios.len(),
        if r.pass { "✅" } else { "❌" }
    );
    let _ = writeln!(s, "| scenario | metric | modes (change vs off) | criteria | golden |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for sc in &r.scenarios {
        let mode_names: Vec<&String> = sc.modes.keys().collect();
        let first = sc.modes.keys().find(|m| *m == "off").or(mode_names.first().copied());
        let crit = if sc.criteria.is_empty() {
            "—".to_string()
        } else {
            sc.criteria
                .iter()
                .map(|c| {
                    let a = c.actual.map(sig4).unwrap_or_else(|| "n/a".into());
                    format!("{} {} = {a} ({})", if c.pass { "✅" } else { "❌" }, c.name, c.bound)
                })
                .collect::<Vec<_>>()
                .join("<br>")
        };
        let errors: Vec<String> =
            sc.modes.iter().filter_map(|(m, x)| x.error.as_ref().map(|e| format!("`{m}` error: {e}"))).collect();
        for (k, metric) in sc.key_metrics.iter().enumerate() {
            let base = first.and_then(|f| sc.modes[f].metrics.get(metric)).copied();
            let cells: Vec<String> = sc
                .modes
                .iter()
                .map(|(m, x)| {
                    let v = x.metrics.get(metric).copied();
                    let red = match (v, base, Some(m) != first) {
                        (Some(v), Some(b), true) if b != 0.0 => format!(" ({:+.0} %)", -100.0 * (1.0 - v / b)),
                        _ => String::new(),
                    };
                    format!("{m} {}{red}", v.map(sig4).unwrap_or_else(|| "—".into()))
                })
                .collect();
            let (name, crit_cell, golden) = if k == 0 {
                let status = if sc.pass { "✅" } else { "❌" };
                (format!("{status} `{}`", sc.name), format!("{crit}{}", errors.join("<br>")), sc.golden.clone())
            } else {
                (String::new(), String::new(), String::new())
            };
            let _ = writeln!(s, "| {name} | `{metric}` | {} | {crit_cell} | {golden} |", cells.join(" · "));
        }
        if sc.key_metrics.is_empty() {
            let _ = writeln!(s, "| `{}` | | | {crit}{} | {} |", sc.name, errors.join("<br>"), sc.golden);
        }
    }
    s
}

/// The claims table (Markdown): one row per claim with its verdict and margin.
pub fn claims_md(r: &Results) -> String {
    let mut s = String::new();
    if r.claims.is_empty() {
        return s;
    }
    let ok = r.claims.iter().filter(|c| c.status == "ok").count();
    let _ = writeln!(s, "\n### Claims: {ok}/{} as expected\n", r.claims.len());
    let _ = writeln!(s, "| claim | verdict | expected | margin | tests |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for c in &r.claims {
        let mark = match c.status.as_str() {
            "ok" => "✅",
            "not_evaluated" => "⏸",
            _ => "❌",
        };
        let verdict = c.verdict.map(|v| v.as_str().to_string()).unwrap_or_else(|| c.status.replace('_', " "));
        let expected = c.expected.map(|v| v.as_str()).unwrap_or("requirement");
        let margin = c.margin.map(sig4).unwrap_or_else(|| "—".into());
        let tests: Vec<String> = c
            .tests
            .iter()
            .map(|t| {
                let v = t.value.map(sig4).unwrap_or_else(|| "n/a".into());
                format!("{} {} = {v} ({})", if t.holds { "✔" } else { "✘" }, t.label, t.bound)
            })
            .collect();
        let _ = writeln!(s, "| {mark} `{}` | {verdict} | {expected} | {margin} | {} |", c.name, tests.join("<br>"));
    }
    s
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// JUnit: a testsuite per scenario, a testcase per criterion, plus `golden` and one per failed mode.
pub fn junit_xml(r: &Results) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let total: usize = r.scenarios.iter().map(|x| x.criteria.len() + 1).sum();
    let failures: usize = r
        .scenarios
        .iter()
        .map(|x| x.criteria.iter().filter(|c| !c.pass).count() + usize::from(x.golden != "match"))
        .sum();
    let _ = writeln!(s, "<testsuites name=\"rns\" tests=\"{total}\" failures=\"{failures}\">");
    for sc in &r.scenarios {
        let n = sc.criteria.len() + 1;
        let f = sc.criteria.iter().filter(|c| !c.pass).count() + usize::from(sc.golden != "match");
        let _ = writeln!(s, "  <testsuite name=\"{}\" tests=\"{n}\" failures=\"{f}\">", xml_escape(&sc.name));
        for c in &sc.criteria {
            let _ = write!(s, "    <testcase classname=\"{}\" name=\"{}\"", xml_escape(&sc.name), xml_escape(&c.name));
            if c.pass {
                let _ = writeln!(s, "/>");
            } else {
                let msg = match c.actual {
                    Some(a) => format!("{} of {} = {} (bound {})", c.subject, c.metric, sig4(a), c.bound),
                    None => format!("not evaluated: {}", c.reason.as_deref().unwrap_or("")),
                };
                let _ = writeln!(s, ">\n      <failure message=\"{}\"/>\n    </testcase>", xml_escape(&msg));
            }
        }
        let _ = write!(s, "    <testcase classname=\"{}\" name=\"golden\"", xml_escape(&sc.name));
        if sc.golden == "match" {
            let _ = writeln!(s, "/>");
        } else {
            let _ = writeln!(s, ">\n      <failure message=\"golden: {}\"/>\n    </testcase>", xml_escape(&sc.golden));
        }
        let _ = writeln!(s, "  </testsuite>");
    }
    if !r.claims.is_empty() {
        let f = r.claims.iter().filter(|c| c.fails()).count();
        let _ = writeln!(s, "  <testsuite name=\"claims\" tests=\"{}\" failures=\"{f}\">", r.claims.len());
        for c in &r.claims {
            let _ = write!(s, "    <testcase classname=\"claims\" name=\"{}\"", xml_escape(&c.name));
            if c.status == "not_evaluated" {
                let _ = writeln!(s, ">\n      <skipped message=\"{}\"/>\n    </testcase>", xml_escape(&c.line()));
            } else if c.fails() {
                let _ = writeln!(s, ">\n      <failure message=\"{}\"/>\n    </testcase>", xml_escape(&c.line()));
            } else {
                let _ = writeln!(s, "/>");
            }
        }
        let _ = writeln!(s, "  </testsuite>");
    }
    s.push_str("</testsuites>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_and_junit_render() {
        let mut modes = std::collections::BTreeMap::new();
        for (m, v) in [("off", 10.0), ("rns", 2.5)] {
            let mut metrics = std::collections::BTreeMap::new();
            metrics.insert("x.peak_abs.all".to_string(), v);
            modes.insert(m.to_string(), ModeReport { error: None, wall_s: 0.1, metrics });
        }
        let sc = ScenarioReport {
            name: "a<b".into(),
            file: "specs/a.toml".into(),
            spec_hash: "0".into(),
            overrides: vec![],
            pass: false,
            golden: "drift".into(),
            modes,
            criteria: vec![CriterionReport {
                name: "c".into(),
                metric: "x.peak_abs.all".into(),
                subject: "rns".into(),
                actual: Some(2.5),
                bound: "≤ 1".into(),
                margin: Some(-1.5),
                pass: false,
                reason: None,
                not_evaluated: false,
            }],
            key_metrics: vec!["x.peak_abs.all".into()],
        };
        let r = Results::new("abc".into(), vec![sc]);
        let md = matrix_md(&r);
        assert!(md.contains("off 10 · rns 2.5 (-75 %)"), "{md}");
        let xml = junit_xml(&r);
        assert!(xml.contains("name=\"a&lt;b\"") && xml.contains("failures=\"2\""), "{xml}");
        let back: Results = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back, r);
    }
}
