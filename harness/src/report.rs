//! Reports: the comparison matrix (Markdown), `results.json` and `junit.xml`.
//!
//! `results.json` schema (`"schema": "rns-results/1"`, stable; fields are only added):
//! ```text
//! { "schema": "rns-results/1", "git_revision": "…", "pass": bool,
//!   "scenarios": [ { "name", "file", "spec_hash", "overrides": [..], "pass": bool,
//!       "golden": "match" | "drift" | "missing" | "not_checked",
//!       "modes": { "<mode>": { "error": null | "…", "wall_s": f, "metrics": { "<metric>": f },
//!                              "warnings"?: [ "…" ] } },
//!       "criteria": [ { "name", "metric", "subject", "actual": f|null, "bound", "margin": f|null,
//!                       "pass": bool, "reason"? } ],
//!       "model_warnings"?: [ "…" ], "motion_warnings"?: [ "…" ] } ],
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
    /// What the loader repaired or ignored in the case's models (a round-off
    /// inertia, a link welded to the world, `repair_inertia`), located.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub model_warnings: Vec<String>,
    /// What the check of the driven motion found ([`crate::motion_check`]:
    /// its reactionless path meets a singularity, a position or speed limit).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub motion_warnings: Vec<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ModeReport {
    pub error: Option<String>,
    pub wall_s: f64,
    pub metrics: std::collections::BTreeMap<String, f64>,
    /// What the checks before the run found (an unstable sampled loop).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// A criterion's outcome in results.json: the verdict itself.
pub use crate::criteria::Verdict as CriterionReport;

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
        let reports = crate::claims::evaluate(claims, &ResultsSource { results: self });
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

/// A sweep's cases with the values of its swept parameters.
pub struct Sweep<'a> {
    pub name: String,
    /// The swept `--set` keys (those whose value differs between cases).
    pub params: Vec<String>,
    /// Each case and its parameter values (in `params` order).
    pub cases: Vec<(&'a ScenarioReport, Vec<f64>)>,
}

/// The sweeps among the results: cases `<sweep>@<case>` grouped by sweep,
/// with the numeric overrides that vary between the cases as parameters.
pub fn sweeps(r: &Results) -> Vec<Sweep<'_>> {
    let mut names: Vec<&str> = r.scenarios.iter().filter_map(|s| s.name.split_once('@').map(|(a, _)| a)).collect();
    names.dedup();
    let mut out = Vec::new();
    for name in names {
        let cases: Vec<&ScenarioReport> =
            r.scenarios.iter().filter(|s| s.name.split_once('@').is_some_and(|(a, _)| a == name)).collect();
        let value = |s: &ScenarioReport, key: &str| -> Option<f64> {
            s.overrides
                .iter()
                .find_map(|o| o.split_once('=').filter(|(k, _)| *k == key))
                .and_then(|(_, v)| v.parse().ok())
        };
        let mut keys: Vec<String> =
            cases[0].overrides.iter().filter_map(|o| o.split_once('=')).map(|(k, _)| k.to_string()).collect();
        keys.retain(|k| {
            let vals: Vec<Option<f64>> = cases.iter().map(|c| value(c, k)).collect();
            vals.iter().all(Option::is_some) && vals.windows(2).any(|w| w[0] != w[1])
        });
        keys.dedup();
        let cases =
            cases.into_iter().map(|c| (c, keys.iter().map(|k| value(c, k).unwrap_or(f64::NAN)).collect())).collect();
        out.push(Sweep { name: name.to_string(), params: keys, cases });
    }
    out
}

/// The case of a sweep, `r03` of `sweep@r03`.
pub fn case_label(sc: &ScenarioReport) -> &str {
    sc.name.split_once('@').map_or(sc.name.as_str(), |(_, c)| c)
}

/// The baseline mode of a scenario: `off` if it ran, else the first.
fn baseline(sc: &ScenarioReport) -> Option<&String> {
    sc.modes.keys().find(|m| *m == "off").or(sc.modes.keys().next())
}

/// The headline metric: the first reduction criterion's, else the first key metric.
pub fn key_metric(sc: &ScenarioReport) -> Option<&str> {
    sc.criteria
        .iter()
        .find(|c| c.subject.starts_with("reduction"))
        .map(|c| c.metric.as_str())
        .or(sc.key_metrics.first().map(String::as_str))
}

/// Per non-baseline mode, the change of `metric` against the baseline, %.
fn cuts(sc: &ScenarioReport, metric: &str) -> Vec<(String, Option<f64>)> {
    let Some(base) = baseline(sc) else { return Vec::new() };
    let b = sc.modes[base].metrics.get(metric).copied();
    sc.modes
        .iter()
        .filter(|(m, _)| *m != base)
        .map(|(m, x)| {
            let change = match (x.metrics.get(metric), b) {
                (Some(v), Some(b)) if b != 0.0 && b.is_finite() => Some(100.0 * (v / b - 1.0)),
                _ => None,
            };
            (m.clone(), change)
        })
        .collect()
}

fn pct(x: Option<f64>) -> String {
    x.map(|v| format!("{v:+.0} %").replace('-', "−")).unwrap_or_else(|| "—".into())
}

fn mark(pass: bool) -> &'static str {
    if pass {
        "✅"
    } else {
        "❌"
    }
}

fn criterion_mark(c: &CriterionReport) -> &'static str {
    if c.not_evaluated {
        "⏸"
    } else {
        mark(c.pass)
    }
}

/// The criterion closest to failing (or failing by most): (margin, name).
pub fn worst_margin(sc: &ScenarioReport) -> Option<(f64, &str)> {
    sc.criteria
        .iter()
        .filter(|c| !c.not_evaluated)
        .map(|c| (c.margin.unwrap_or(f64::NEG_INFINITY), c.name.as_str()))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The key cut of a scenario, e.g. `rns −62 %, rns_feedback −70 %`.
pub fn key_cut(sc: &ScenarioReport) -> String {
    let Some(m) = key_metric(sc) else { return "—".into() };
    let c = cuts(sc, m);
    if c.is_empty() {
        return "—".into();
    }
    c.iter().map(|(mode, x)| format!("{mode} {}", pct(*x))).collect::<Vec<_>>().join(", ")
}

/// The comparison matrix (Markdown): a summary table first (one row per
/// scenario: pass, key cut, worst criterion margin, golden), then each
/// sweep pivoted by its parameters, then per scenario its criteria and key
/// metrics (rows that are zero in every mode left out).
pub fn matrix_md(r: &Results) -> String {
    let mut s = String::new();
    let passed = r.scenarios.iter().filter(|x| x.pass).count();
    let shard = r.shard.map(|x| format!(" (shard {}/{} of {} cases)", x.k, x.n, r.cases_total)).unwrap_or_default();
    let _ =
        writeln!(s, "## Reactionless motion: {passed}/{} scenarios pass {}{shard}\n", r.scenarios.len(), mark(r.pass));
    let _ = writeln!(
        s,
        "Key cut: the change of each mode's headline metric against `off` (the first reduction criterion's metric).\n"
    );
    let _ = writeln!(s, "| | scenario | key cut | worst criterion margin | golden |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for sc in &r.scenarios {
        let worst = worst_margin(sc)
            .map(|(m, n)| if m.is_finite() { format!("{} ({n})", sig4(m)) } else { format!("not evaluated ({n})") })
            .unwrap_or_else(|| "—".into());
        let errors = sc.modes.values().filter(|m| m.error.is_some()).count();
        let err = if errors > 0 { format!(" · {errors} mode(s) failed") } else { String::new() };
        let _ = writeln!(s, "| {} | `{}` | {}{err} | {worst} | {} |", mark(sc.pass), sc.name, key_cut(sc), sc.golden);
    }
    for sw in sweeps(r) {
        s.push_str(&sweep_md(&sw));
    }
    let _ = writeln!(s, "\n### Per scenario\n");
    for sc in &r.scenarios {
        s.push_str(&details_md(sc));
    }
    s
}

/// One sweep as a table: a row per case, its parameters, the sweep metric per mode and the change.
fn sweep_md(sw: &Sweep) -> String {
    let mut s = String::new();
    let Some((first, _)) = sw.cases.first() else { return s };
    let Some(metric) = sweep_metric(first) else { return s };
    let modes: Vec<&String> = first.modes.keys().collect();
    let _ = writeln!(s, "\n### Sweep `{}`: `{metric}`\n", sw.name);
    // A `|` (linked parameters `a|b`) would split a Markdown cell.
    let mut params: Vec<String> = sw.params.iter().map(|p| format!("`{}`", p.replace('|', "\\|"))).collect();
    if params.is_empty() {
        params.push("case".into());
    }
    let _ = writeln!(
        s,
        "| {} | {} | change | pass | golden |",
        params.join(" | "),
        modes.iter().map(|m| m.as_str()).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(s, "|{}", "---|".repeat(params.len() + modes.len() + 3));
    for (sc, values) in &sw.cases {
        let vals: Vec<String> = if sw.params.is_empty() {
            vec![case_label(sc).to_string()]
        } else {
            values.iter().map(|v| sig4(*v)).collect()
        };
        let per: Vec<String> = modes
            .iter()
            .map(|m| {
                sc.modes.get(*m).and_then(|x| x.metrics.get(&metric)).map(|v| sig4(*v)).unwrap_or_else(|| "—".into())
            })
            .collect();
        let change = cuts(sc, &metric).iter().map(|(m, x)| format!("{m} {}", pct(*x))).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "| {} | {} | {change} | {} | {} |",
            vals.join(" | "),
            per.join(" | "),
            mark(sc.pass),
            sc.golden
        );
    }
    s
}

/// One scenario's criteria and key metrics, folded.
fn details_md(sc: &ScenarioReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<details><summary>{} <code>{}</code>: {}</summary>\n",
        mark(sc.pass),
        xml_escape(&sc.name),
        key_cut(sc)
    );
    for (m, x) in &sc.modes {
        if let Some(e) = &x.error {
            let _ = writeln!(s, "- ❌ mode `{m}` failed: {e}");
        }
    }
    for w in &sc.model_warnings {
        let _ = writeln!(s, "- ⚠️ model: {}", xml_escape(w));
    }
    for w in &sc.motion_warnings {
        let _ = writeln!(s, "- ⚠️ motion: {}", xml_escape(w));
    }
    for (m, x) in &sc.modes {
        for w in &x.warnings {
            let _ = writeln!(s, "- ⚠️ mode `{m}`: {}", xml_escape(w));
        }
    }
    if !sc.model_warnings.is_empty()
        || !sc.motion_warnings.is_empty()
        || sc.modes.values().any(|x| !x.warnings.is_empty())
    {
        s.push('\n');
    }
    if sc.criteria.is_empty() {
        let _ = writeln!(s, "No criteria.\n");
    } else {
        let _ = writeln!(s, "| | criterion | value | bound | margin |\n|---|---|---|---|---|");
        for c in &sc.criteria {
            let v = c.actual.map(sig4).unwrap_or_else(|| c.reason.clone().unwrap_or_else(|| "n/a".into()));
            let m = c.margin.map(sig4).unwrap_or_else(|| "—".into());
            let _ = writeln!(
                s,
                "| {} | {} ({} of `{}`) | {v} | {} | {m} |",
                criterion_mark(c),
                c.name,
                c.subject,
                c.metric,
                c.bound
            );
        }
        s.push('\n');
    }
    let base = baseline(sc);
    let modes: Vec<&String> = sc.modes.keys().collect();
    let mut omitted = 0;
    let mut header = false;
    for metric in &sc.key_metrics {
        let vals: Vec<Option<f64>> = modes.iter().map(|m| sc.modes[*m].metrics.get(metric).copied()).collect();
        if vals.iter().all(|v| v.is_none_or(|x| x == 0.0)) {
            omitted += 1;
            continue;
        }
        if !std::mem::replace(&mut header, true) {
            let _ = writeln!(
                s,
                "| metric | {} |\n|---|{}",
                modes.iter().map(|m| m.as_str()).collect::<Vec<_>>().join(" | "),
                "---|".repeat(modes.len())
            );
        }
        let b = base.and_then(|m| sc.modes[m].metrics.get(metric)).copied();
        let cells: Vec<String> = modes
            .iter()
            .zip(&vals)
            .map(|(m, v)| {
                let change = match (v, b, Some(*m) != base) {
                    (Some(v), Some(b), true) if b != 0.0 => format!(" ({})", pct(Some(100.0 * (v / b - 1.0)))),
                    _ => String::new(),
                };
                format!("{}{change}", v.map(sig4).unwrap_or_else(|| "—".into()))
            })
            .collect();
        let _ = writeln!(s, "| `{metric}` | {} |", cells.join(" | "));
    }
    if omitted > 0 {
        let _ = writeln!(s, "\n{omitted} metric(s) zero in every mode left out.");
    }
    let _ = writeln!(s, "\n</details>\n");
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

/// JUnit: a testsuite per scenario, a testcase per criterion, plus `golden`
/// and one per failed mode; what was deliberately not checked is `skipped`.
pub fn junit_xml(r: &Results) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let golden_fails = |g: &str| g != "match" && g != "skipped";
    let fails = |x: &ScenarioReport| {
        x.criteria.iter().filter(|c| !c.pass && !c.not_evaluated).count() + usize::from(golden_fails(&x.golden))
    };
    let total: usize = r.scenarios.iter().map(|x| x.criteria.len() + 1).sum();
    let failures: usize = r.scenarios.iter().map(fails).sum();
    let _ = writeln!(s, "<testsuites name=\"rns\" tests=\"{total}\" failures=\"{failures}\">");
    for sc in &r.scenarios {
        let n = sc.criteria.len() + 1;
        let _ = writeln!(s, "  <testsuite name=\"{}\" tests=\"{n}\" failures=\"{}\">", xml_escape(&sc.name), fails(sc));
        for c in &sc.criteria {
            let _ = write!(s, "    <testcase classname=\"{}\" name=\"{}\"", xml_escape(&sc.name), xml_escape(&c.name));
            if c.not_evaluated {
                let msg = format!("not evaluated: {}", c.reason.as_deref().unwrap_or(""));
                let _ = writeln!(s, ">\n      <skipped message=\"{}\"/>\n    </testcase>", xml_escape(&msg));
            } else if c.pass {
                let _ = writeln!(s, "/>");
            } else {
                let msg = match c.actual {
                    Some(a) => format!("{} of {} = {} (bound {})", c.subject, c.metric, sig4(a), c.bound),
                    None => format!("could not be evaluated: {}", c.reason.as_deref().unwrap_or("")),
                };
                let _ = writeln!(s, ">\n      <failure message=\"{}\"/>\n    </testcase>", xml_escape(&msg));
            }
        }
        let _ = write!(s, "    <testcase classname=\"{}\" name=\"golden\"", xml_escape(&sc.name));
        match sc.golden.as_str() {
            "match" => {
                let _ = writeln!(s, "/>");
            }
            "skipped" => {
                let _ = writeln!(s, ">\n      <skipped message=\"golden not checked\"/>\n    </testcase>");
            }
            g => {
                let _ = writeln!(s, ">\n      <failure message=\"golden: {}\"/>\n    </testcase>", xml_escape(g));
            }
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

/// The metric a sweep's trade-off figure plots first: the metric of its
/// first criterion, else its first key metric.
pub fn sweep_metric(case: &ScenarioReport) -> Option<String> {
    case.criteria.first().map(|c| c.metric.clone()).or_else(|| case.key_metrics.first().cloned())
}

/// Claims evaluated from results.json (verify and merge).
pub struct ResultsSource<'a> {
    pub results: &'a Results,
}

impl crate::claims::Source for ResultsSource<'_> {
    fn metric(&self, scenario: &str, mode: &str, metric: &str) -> Result<f64, crate::claims::Missing> {
        let Some(sc) = self.results.scenarios.iter().find(|s| s.name == scenario) else {
            return Err(crate::claims::Missing::NotRun(format!("scenario `{scenario}` is not in this run")));
        };
        let Some(m) = sc.modes.get(mode) else {
            return Err(crate::claims::Missing::Error(format!("mode `{mode}` was not run in `{scenario}`")));
        };
        if let Some(e) = &m.error {
            return Err(crate::claims::Missing::Error(format!("mode `{mode}` of `{scenario}` failed: {e}")));
        }
        m.metrics.get(metric).copied().ok_or_else(|| {
            crate::claims::Missing::Error(format!("`{metric}` has no value in mode `{mode}` of `{scenario}`"))
        })
    }

    fn cases(&self, sweep: &str, over: &str) -> Vec<(String, f64)> {
        let prefix = format!("{sweep}@");
        self.results
            .scenarios
            .iter()
            .filter(|s| s.name.starts_with(&prefix))
            .filter_map(|s| {
                if over.is_empty() {
                    return Some((s.name.clone(), 0.0));
                }
                let v = s.overrides.iter().find_map(|o| o.strip_prefix(&format!("{over}=")))?;
                Some((s.name.clone(), v.parse().ok()?))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(name: &str, overrides: &[&str], off: f64, rns: f64, zero: bool) -> ScenarioReport {
        let mut modes = std::collections::BTreeMap::new();
        for (m, v) in [("off", off), ("rns", rns)] {
            let mut metrics = std::collections::BTreeMap::new();
            metrics.insert("x.peak_abs.all".to_string(), v);
            metrics.insert("float_x_torque_change.peak_abs.all".to_string(), if zero { 0.0 } else { 1.0 });
            modes.insert(m.to_string(), ModeReport { error: None, wall_s: 0.1, metrics, warnings: Vec::new() });
        }
        ScenarioReport {
            name: name.into(),
            file: "specs/a.toml".into(),
            spec_hash: "0".into(),
            overrides: overrides.iter().map(|s| s.to_string()).collect(),
            pass: 1.0 - rns / off >= 0.875,
            golden: "drift".into(),
            modes,
            criteria: vec![CriterionReport {
                name: "cut".into(),
                metric: "x.peak_abs.all".into(),
                subject: "reduction 1 − rns/off".into(),
                actual: Some(1.0 - rns / off),
                bound: "≥ 0.875".into(),
                margin: Some(1.0 - rns / off - 0.875),
                pass: 1.0 - rns / off >= 0.875,
                reason: None,
                not_evaluated: false,
            }],
            key_metrics: vec!["float_x_torque_change.peak_abs.all".into(), "x.peak_abs.all".into()],
            model_warnings: Vec::new(),
            motion_warnings: Vec::new(),
        }
    }

    #[test]
    fn a_scenario_without_a_nonzero_key_metric_has_no_empty_metric_table() {
        let mut sc = case("free", &[], 16.0, 4.0, true);
        sc.key_metrics = vec!["float_x_torque_change.peak_abs.all".into()];
        let md = details_md(&sc);
        assert!(!md.contains("| metric |"), "{md}");
        assert!(md.contains("1 metric(s) zero in every mode left out"), "{md}");
        sc.key_metrics.push("x.peak_abs.all".into());
        assert_eq!(details_md(&sc).matches("| metric | off | rns |").count(), 1);
    }

    #[test]
    fn model_and_motion_warnings_are_listed_with_their_scenario_and_kept_in_results_json() {
        let mut sc = case("w", &[], 16.0, 4.0, true);
        let json = serde_json::to_string(&sc).unwrap();
        assert!(!json.contains("model_warnings"), "absent when there are none: {json}");
        assert!(!json.contains("motion_warnings"), "absent when there are none: {json}");
        sc.model_warnings = vec!["models/r.urdf:3:5: link `a<b>`: repaired".into()];
        sc.motion_warnings = vec!["the path takes `j<1>` beyond".into()];
        let md = details_md(&sc);
        assert!(md.contains("- ⚠️ model: models/r.urdf:3:5: link `a&lt;b&gt;`: repaired\n"), "{md}");
        assert!(md.contains("- ⚠️ motion: the path takes `j&lt;1&gt;` beyond\n"), "{md}");
        let back: ScenarioReport = serde_json::from_str(&serde_json::to_string(&sc).unwrap()).unwrap();
        assert_eq!(back, sc);
    }

    #[test]
    fn a_mode_warning_is_listed_under_its_mode_and_kept_in_results_json() {
        let mut sc = case("w", &[], 16.0, 4.0, true);
        assert!(!serde_json::to_string(&sc).unwrap().contains("warnings"), "absent when there are none");
        sc.modes.get_mut("off").unwrap().warnings = vec!["the sampled feedback loop is unstable <here>".into()];
        let md = details_md(&sc);
        assert!(md.contains("- ⚠️ mode `off`: the sampled feedback loop is unstable &lt;here&gt;\n"), "{md}");
        assert!(!md.contains("mode `rns`:"), "{md}");
        let back: ScenarioReport = serde_json::from_str(&serde_json::to_string(&sc).unwrap()).unwrap();
        assert_eq!(back, sc);
    }

    #[test]
    fn the_matrix_summarises_first_omits_zero_rows_and_pivots_sweeps() {
        let r = Results::new(
            "abc".into(),
            vec![
                // Dyadic values, so that results.json round-trips them exactly.
                case("a<b", &[], 16.0, 4.0, true),
                case("s@k=1", &["controller.kp_scale.c=1.0"], 16.0, 1.0, false),
                case("s@k=5", &["controller.kp_scale.c=5.0"], 16.0, 0.5, false),
                // Non-numeric values: the case names the row.
                case("t@near", &["truth.base_pivot=[0.0, 0.0, 0.3]"], 16.0, 1.0, false),
                case("t@far", &["truth.base_pivot=[0.0, 0.0, 0.6]"], 16.0, 1.0, false),
                // Linked parameters: one key `a|b`.
                case("u@1", &["truth.k|belief.k=1.0"], 16.0, 1.0, false),
                case("u@2", &["truth.k|belief.k=2.0"], 16.0, 1.0, false),
            ],
        );
        let md = matrix_md(&r);
        let summary = md.find("| | scenario | key cut | worst criterion margin | golden |").unwrap();
        assert!(summary < md.find("### Per scenario").unwrap(), "the summary comes first");
        assert!(md.contains("| ❌ | `a<b` | rns −75 % | -0.125 (cut) | drift |"), "{md}");
        assert!(md.contains("### Sweep `s`: `x.peak_abs.all`"), "{md}");
        assert!(md.contains("| 1 | 16 | 1 | rns −94 % | ✅ | drift |"), "{md}");
        assert!(md.contains("| 5 | 16 | 0.5 | rns −97 % | ✅ | drift |"), "{md}");
        let a = &md[md.find("<code>a&lt;b</code>").unwrap()..];
        let a = &a[..a.find("</details>").unwrap()];
        assert!(!a.contains("float_x_torque_change"), "an all-zero row: {a}");
        assert!(a.contains("1 metric(s) zero in every mode left out"), "{a}");
        assert!(
            md.contains("| case | off | rns | change | pass | golden |\n|---|---|---|---|---|---|\n| far | 16 |"),
            "{md}"
        );
        assert!(md.contains("| `truth.k\\|belief.k` | off | rns |"), "{md}");
        let sw = sweeps(&r);
        assert_eq!(sw.len(), 3);
        assert_eq!(sw[0].params, ["controller.kp_scale.c"]);
        assert!(sw[1].params.is_empty());
        let xml = junit_xml(&r);
        // a<b fails its criterion and its golden; the other six their golden only.
        assert!(xml.contains("<testsuite name=\"a&lt;b\" tests=\"2\" failures=\"2\">"), "{xml}");
        assert!(xml.contains("<testsuites name=\"rns\" tests=\"14\" failures=\"8\">"), "{xml}");
        let back: Results = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn merge_refuses_missing_duplicated_and_short_shards() {
        let part = |k, n, names: &[&str], total| {
            let sc: Vec<ScenarioReport> = names.iter().map(|x| case(x, &[], 10.0, 2.5, false)).collect();
            Results::sharded("abc".into(), sc, Some(Shard { k, n }), total)
        };
        let ok = Results::merge(vec![("1".into(), part(1, 2, &["a", "c"], 3)), ("2".into(), part(2, 2, &["b"], 3))])
            .unwrap();
        assert_eq!(ok.scenarios.len(), 3);
        assert_eq!((ok.shard, ok.cases_total), (None, 3));
        let missing = Results::merge(vec![("1".into(), part(1, 2, &["a", "c"], 3))]).unwrap_err();
        assert!(missing.iter().any(|e| e.contains("shard(s) 2/2 missing")), "{missing:?}");
        let twice = Results::merge(vec![
            ("1".into(), part(1, 2, &["a", "c"], 3)),
            ("1 again".into(), part(1, 2, &["a", "c"], 3)),
        ])
        .unwrap_err();
        assert!(twice.iter().any(|e| e.contains("shard 1/2 is also 1")), "{twice:?}");
        let short =
            Results::merge(vec![("1".into(), part(1, 2, &["a"], 3)), ("2".into(), part(2, 2, &["b"], 3))]).unwrap_err();
        assert!(short.iter().any(|e| e.contains("the shards hold 2 cases, the run selected 3")), "{short:?}");
        let unsharded = Results::new("abc".into(), vec![case("a", &[], 10.0, 2.5, false)]);
        let same_folder_twice =
            Results::merge(vec![("d".into(), unsharded.clone()), ("d".into(), unsharded)]).unwrap_err();
        assert!(!same_folder_twice.is_empty());
    }
}
