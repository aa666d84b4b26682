//! Claims: published statements as first-class objects, kept apart from
//! criteria (requirements) and goldens (regression guards).
//!
//! A claim (`specs/claims/*.toml`) carries the source sentence, the reason
//! for its thresholds (fixed in the claim before the run), one or more
//! tests (a [`Quantity`] computed from the runs' metrics, possibly across
//! scenarios or over a sweep, against a bound) and the verdict it expects:
//!
//! - `reproduces`: every test holds;
//! - `does_not_reproduce`: no test holds;
//! - `partly`: some hold.
//!
//! `cargo xtask verify` evaluates every claim whose scenarios ran and fails
//! when a verdict differs from the expected one, naming the claim: no change
//! can flip a finding silently. Changing an expected verdict is a deliberate
//! spec change, reviewed like a golden. A claim whose scenarios are not all
//! in the run (a filter, a shard) is *not evaluated*, not failed; `merge`
//! evaluates it from the joined results.
//!
//! An entry with `kind = "requirement"` is a cross-scenario criterion: all
//! its tests must hold (a failure fails the run), with no verdict to expect.
//!
//! The margin of a test is the bound's margin in the quantity's own unit
//! (≥ 0 holds); the margin of a claim is the margin of the test closest to
//! flipping (the smallest |margin|), signed: how far the finding is from
//! changing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::criteria::Bound;
use crate::fmt::sig4;
use crate::metrics::Metric;

/// One claims file.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClaimsFile {
    /// The claims, `[[claim]]`.
    #[serde(rename = "claim", default)]
    pub claims: Vec<ClaimSpec>,
}

/// A published statement and how it is tested.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    /// Unique name, `[a-z0-9_-]+`.
    pub name: String,
    /// `claim` (a published statement with an expected verdict) or `requirement`.
    #[serde(default)]
    pub kind: ClaimKind,
    /// The source sentence, quoted, with its place (section, figure).
    pub source: String,
    /// The reading of the source the tests encode, when there is more than one
    /// (e.g. the assumed time axis of the paper's phase windows).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<String>,
    /// Why the thresholds are what they are (fixed before the run, never from a measurement).
    pub reason: String,
    /// The verdict this claim is expected to get (claims only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expect: Option<Verdict>,
    /// The tests, `[[claim.test]]`.
    #[serde(rename = "test")]
    pub tests: Vec<TestSpec>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    #[default]
    Claim,
    Requirement,
}

/// A claim's verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Reproduces,
    DoesNotReproduce,
    Partly,
}

impl Verdict {
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Reproduces => "reproduces",
            Verdict::DoesNotReproduce => "does_not_reproduce",
            Verdict::Partly => "partly",
        }
    }
}

/// One test: a quantity against exactly one bound.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TestSpec {
    /// What this test checks, in a few words (e.g. `set 2`).
    pub label: String,
    pub quantity: Quantity,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_least: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_most: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub between: Option<[f64; 2]>,
}

/// A number computed from the runs' metrics.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Quantity {
    /// A metric of one mode of one scenario.
    Value { scenario: String, mode: String, metric: String },
    /// `1 − of/against` of a metric in one scenario.
    Reduction { scenario: String, metric: String, of: String, against: String },
    /// `a / b`.
    Ratio(Box<Quantity>, Box<Quantity>),
    /// `a − b`.
    Difference(Box<Quantity>, Box<Quantity>),
    /// `a / b − 1`: the relative change of `a` against `b`.
    Change(Box<Quantity>, Box<Quantity>),
    /// `|a|`.
    Abs(Box<Quantity>),
    /// `max / min` of several positive quantities (1 = all equal).
    Spread(Vec<Quantity>),
    /// Over the cases of a sweep, ordered by the swept value `over`: the
    /// smallest step of `of` in `direction` (≥ 0: monotonic). In `of`, the
    /// scenario is the sweep's name and stands for each case.
    Trend { sweep: String, over: String, direction: Direction, of: Box<Quantity> },
    /// The smallest (`take = "min"`) or largest (`"max"`) value of `of` over
    /// every case of a sweep (in `of`, the scenario is the sweep's name): "in every case".
    Extreme { sweep: String, take: Take, of: Box<Quantity> },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Take {
    Min,
    Max,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Increasing,
    Decreasing,
}

/// Why a quantity has no value.
#[derive(Clone, Debug, PartialEq)]
pub enum Missing {
    /// A scenario it needs is not in this run (a filter or a shard).
    NotRun(String),
    /// The scenario ran but the value is not there (a failed mode, no samples, a zero baseline).
    Error(String),
}

/// What quantities are computed from: every run's metrics and every sweep's cases.
pub trait Source {
    /// A metric of one mode of one scenario.
    fn metric(&self, scenario: &str, mode: &str, metric: &str) -> Result<f64, Missing>;
    /// The cases of a sweep (`<sweep>@...`) with the value each sets at `over`
    /// (every case, with 0, when `over` is empty).
    fn cases(&self, sweep: &str, over: &str) -> Vec<(String, f64)>;
}

impl Quantity {
    /// Every (scenario, metric) it reads; a trend names its sweep as `<sweep>@`.
    pub fn reads(&self, out: &mut Vec<(String, String)>) {
        match self {
            Quantity::Value { scenario, metric, .. } | Quantity::Reduction { scenario, metric, .. } => {
                out.push((scenario.clone(), metric.clone()))
            }
            Quantity::Ratio(a, b) | Quantity::Difference(a, b) | Quantity::Change(a, b) => {
                a.reads(out);
                b.reads(out);
            }
            Quantity::Abs(a) => a.reads(out),
            Quantity::Spread(v) => v.iter().for_each(|q| q.reads(out)),
            Quantity::Trend { sweep, of, .. } | Quantity::Extreme { sweep, of, .. } => {
                let mut inner = Vec::new();
                of.reads(&mut inner);
                out.extend(inner.into_iter().map(|(_, m)| (format!("{sweep}@"), m)));
            }
        }
    }

    /// The modes it reads.
    pub fn modes(&self, out: &mut Vec<String>) {
        match self {
            Quantity::Value { mode, .. } => out.push(mode.clone()),
            Quantity::Reduction { of, against, .. } => out.extend([of.clone(), against.clone()]),
            Quantity::Ratio(a, b) | Quantity::Difference(a, b) | Quantity::Change(a, b) => {
                a.modes(out);
                b.modes(out);
            }
            Quantity::Abs(a) => a.modes(out),
            Quantity::Spread(v) => v.iter().for_each(|q| q.modes(out)),
            Quantity::Trend { of, .. } | Quantity::Extreme { of, .. } => of.modes(out),
        }
    }

    /// A one-line description for reports.
    pub fn describe(&self) -> String {
        match self {
            Quantity::Value { scenario, mode, metric } => format!("{mode} {metric} @ {scenario}"),
            Quantity::Reduction { scenario, metric, of, against } => {
                format!("1 − {of}/{against} of {metric} @ {scenario}")
            }
            Quantity::Ratio(a, b) => format!("({}) / ({})", a.describe(), b.describe()),
            Quantity::Difference(a, b) => format!("({}) − ({})", a.describe(), b.describe()),
            Quantity::Change(a, b) => format!("({}) / ({}) − 1", a.describe(), b.describe()),
            Quantity::Abs(a) => format!("|{}|", a.describe()),
            Quantity::Spread(v) => {
                format!("max/min of [{}]", v.iter().map(Quantity::describe).collect::<Vec<_>>().join("; "))
            }
            Quantity::Trend { sweep, over, direction, of } => {
                format!("smallest {} step over {sweep} by {over} of {}", dir(*direction), of.describe())
            }
            Quantity::Extreme { sweep, take, of } => {
                let t = if *take == Take::Min { "min" } else { "max" };
                format!("{t} over every case of {sweep} of {}", of.describe())
            }
        }
    }

    /// The value, from `src`; `case` replaces the scenario inside a trend.
    pub fn eval(&self, src: &dyn Source) -> Result<f64, Missing> {
        self.eval_in(src, None)
    }

    fn eval_in(&self, src: &dyn Source, case: Option<(&str, &str)>) -> Result<f64, Missing> {
        let scen = |s: &str| -> String {
            match case {
                Some((sweep, c)) if s == sweep => c.to_string(),
                _ => s.to_string(),
            }
        };
        match self {
            Quantity::Value { scenario, mode, metric } => src.metric(&scen(scenario), mode, metric),
            Quantity::Reduction { scenario, metric, of, against } => {
                let (a, b) = (src.metric(&scen(scenario), of, metric)?, src.metric(&scen(scenario), against, metric)?);
                if b == 0.0 || !b.is_finite() {
                    return Err(Missing::Error(format!("baseline `{against}` of {metric} is {b}")));
                }
                Ok(1.0 - a / b)
            }
            Quantity::Ratio(a, b) => {
                let (a, b) = (a.eval_in(src, case)?, b.eval_in(src, case)?);
                if b == 0.0 {
                    return Err(Missing::Error("division by a zero quantity".into()));
                }
                Ok(a / b)
            }
            Quantity::Difference(a, b) => Ok(a.eval_in(src, case)? - b.eval_in(src, case)?),
            Quantity::Change(a, b) => {
                let (a, b) = (a.eval_in(src, case)?, b.eval_in(src, case)?);
                if b == 0.0 {
                    return Err(Missing::Error("a change against a zero quantity".into()));
                }
                Ok(a / b - 1.0)
            }
            Quantity::Abs(a) => Ok(a.eval_in(src, case)?.abs()),
            Quantity::Spread(v) => {
                let vals = v.iter().map(|q| q.eval_in(src, case)).collect::<Result<Vec<f64>, Missing>>()?;
                let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(*x), h.max(*x)));
                if lo.is_nan() || lo <= 0.0 {
                    return Err(Missing::Error(format!("a spread needs positive quantities, the smallest is {lo}")));
                }
                Ok(hi / lo)
            }
            Quantity::Trend { sweep, over, direction, of } => {
                let mut cases = src.cases(sweep, over);
                if cases.len() < 2 {
                    return Err(Missing::NotRun(format!("fewer than two cases of sweep `{sweep}`")));
                }
                cases.sort_by(|a, b| a.1.total_cmp(&b.1));
                let vals = cases
                    .iter()
                    .map(|(c, _)| of.eval_in(src, Some((sweep, c))))
                    .collect::<Result<Vec<f64>, Missing>>()?;
                let sign = if *direction == Direction::Increasing { 1.0 } else { -1.0 };
                Ok(vals.windows(2).map(|w| sign * (w[1] - w[0])).fold(f64::INFINITY, f64::min))
            }
            Quantity::Extreme { sweep, take, of } => {
                let cases = src.cases(sweep, "");
                if cases.is_empty() {
                    return Err(Missing::NotRun(format!("no case of sweep `{sweep}`")));
                }
                let vals = cases
                    .iter()
                    .map(|(c, _)| of.eval_in(src, Some((sweep, c))))
                    .collect::<Result<Vec<f64>, Missing>>()?;
                Ok(match take {
                    Take::Min => vals.iter().copied().fold(f64::INFINITY, f64::min),
                    Take::Max => vals.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                })
            }
        }
    }
}

fn dir(d: Direction) -> &'static str {
    match d {
        Direction::Increasing => "increasing",
        Direction::Decreasing => "decreasing",
    }
}

impl TestSpec {
    /// The bound, or what is wrong with it.
    pub fn bound(&self) -> Result<Bound, String> {
        match (self.at_least, self.at_most, self.between) {
            (Some(b), None, None) => Ok(Bound::AtLeast(b)),
            (None, Some(b), None) => Ok(Bound::AtMost(b)),
            (None, None, Some([a, b])) if a <= b => Ok(Bound::Between(a, b)),
            (None, None, Some([a, b])) => Err(format!("between [{a}, {b}] is empty")),
            _ => Err("give exactly one bound: `at_least`, `at_most` or `between`".into()),
        }
    }
}

/// A claims file as loaded, with its path (for messages).
#[derive(Clone, Debug)]
pub struct Claims {
    pub file: PathBuf,
    pub claims: Vec<ClaimSpec>,
}

/// Read every `*.toml` in `dir` (none is fine).
pub fn load_dir(dir: &Path) -> Result<Vec<Claims>, String> {
    let Ok(rd) = std::fs::read_dir(dir) else { return Ok(Vec::new()) };
    let mut files: Vec<PathBuf> =
        rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).map_err(|e| format!("{}: {e}", f.display()))?;
        let parsed: ClaimsFile = toml::from_str(&text).map_err(|e| {
            let at = e.span().map(|s| line_col(&text, s.start)).map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default();
            format!("{}{at}: {}", f.display(), e.message().trim())
        })?;
        out.push(Claims { file: f, claims: parsed.claims });
    }
    Ok(out)
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, col)
}

/// The scenarios a check can resolve against: name → (modes, signals and phases known).
pub struct Catalogue<'a> {
    pub scenarios: &'a [crate::validate::Scenario],
}

impl Catalogue<'_> {
    /// Every problem of the claims against the loaded scenarios (names, modes, metrics, bounds).
    pub fn check(&self, all: &[Claims]) -> Vec<String> {
        let mut errs = Vec::new();
        let mut names: BTreeMap<&str, &Path> = BTreeMap::new();
        for c in all {
            for (i, claim) in c.claims.iter().enumerate() {
                let at = format!("{}: claim[{i}] `{}`", c.file.display(), claim.name);
                if !crate::validate::is_valid_name(&claim.name) {
                    errs.push(format!("{at}: name: expected lowercase letters, digits, `-` and `_`"));
                }
                if let Some(prev) = names.insert(&claim.name, &c.file) {
                    errs.push(format!("{at}: name: also used in {}", prev.display()));
                }
                match (claim.kind, claim.expect) {
                    (ClaimKind::Claim, None) => {
                        errs.push(format!("{at}: expect: a claim states the verdict it expects"))
                    }
                    (ClaimKind::Requirement, Some(_)) => {
                        errs.push(format!("{at}: expect: a requirement has no verdict"))
                    }
                    _ => {}
                }
                if claim.tests.is_empty() {
                    errs.push(format!("{at}: test: no test"));
                }
                for (k, t) in claim.tests.iter().enumerate() {
                    let tat = format!("{at}: test[{k}] ({})", t.label);
                    if let Err(e) = t.bound() {
                        errs.push(format!("{tat}: {e}"));
                    }
                    errs.extend(self.check_quantity(&t.quantity).into_iter().map(|e| format!("{tat}: {e}")));
                }
            }
        }
        errs
    }

    fn check_quantity(&self, q: &Quantity) -> Vec<String> {
        let mut errs = Vec::new();
        let mut reads = Vec::new();
        q.reads(&mut reads);
        let mut modes = Vec::new();
        q.modes(&mut modes);
        for (scenario, metric) in reads {
            let matching: Vec<&crate::validate::Scenario> = match scenario.strip_suffix('@') {
                Some(sweep) => self.scenarios.iter().filter(|s| s.name.starts_with(&format!("{sweep}@"))).collect(),
                None => self.scenarios.iter().filter(|s| s.name == scenario).collect(),
            };
            if matching.is_empty() {
                let known: Vec<&str> = self.scenarios.iter().map(|s| s.name.as_str()).collect();
                let hint = crate::diagnostic::hint_suffix(scenario.trim_end_matches('@'), known.iter().copied());
                errs.push(format!("unknown scenario `{scenario}`{hint}"));
                continue;
            }
            let m = match Metric::parse(&metric) {
                Ok(m) => m,
                Err(e) => {
                    errs.push(format!("metric `{metric}`: {e}"));
                    continue;
                }
            };
            for sc in matching {
                if !sc.layout.signal_names().contains(&m.signal) {
                    errs.push(format!("metric `{metric}`: `{}` has no signal `{}`", sc.name, m.signal));
                } else if m.statistic.takes_phase() && sc.phases.get(&m.phase).is_none() {
                    errs.push(format!("metric `{metric}`: `{}` has no phase `{}`", sc.name, m.phase));
                }
                for mode in &modes {
                    if !sc.modes.contains(mode) {
                        errs.push(format!("mode `{mode}` is not run by `{}`", sc.name));
                    }
                }
            }
        }
        errs.sort();
        errs.dedup();
        errs
    }

    /// The metrics each scenario must compute for the claims.
    pub fn wanted(all: &[Claims]) -> Vec<(String, Metric)> {
        let mut out = Vec::new();
        for c in all.iter().flat_map(|c| &c.claims) {
            for t in &c.tests {
                let mut reads = Vec::new();
                t.quantity.reads(&mut reads);
                for (s, m) in reads {
                    if let Ok(m) = Metric::parse(&m) {
                        out.push((s, m));
                    }
                }
            }
        }
        out
    }
}

/// The outcome of one test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestReport {
    pub label: String,
    pub quantity: String,
    pub value: Option<f64>,
    pub bound: String,
    pub margin: Option<f64>,
    pub holds: bool,
}

/// The outcome of one claim (results.json `claims`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClaimReport {
    pub name: String,
    pub kind: ClaimKind,
    pub source: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<String>,
    pub reason: String,
    /// The expected verdict (claims), or null (requirements).
    pub expected: Option<Verdict>,
    /// The verdict of this run (null when not evaluated).
    pub verdict: Option<Verdict>,
    /// Signed distance of the test closest to flipping, in its unit.
    pub margin: Option<f64>,
    /// `ok`, `changed` (a claim's verdict differs from the expected one, or a
    /// requirement does not hold), `not_evaluated` or `error`.
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    pub tests: Vec<TestReport>,
}

impl ClaimReport {
    /// Whether this claim fails the run.
    pub fn fails(&self) -> bool {
        matches!(self.status.as_str(), "changed" | "error")
    }

    /// `OK claim: reproduces (expected reproduces, margin +0.12)`.
    pub fn line(&self) -> String {
        let v = self.verdict.map(Verdict::as_str).unwrap_or("—");
        let m =
            self.margin.map(|m| format!(", margin {}{}", if m >= 0.0 { "+" } else { "" }, sig4(m))).unwrap_or_default();
        let exp = match (self.kind, self.expected) {
            (ClaimKind::Claim, Some(e)) => format!("expected {}", e.as_str()),
            _ => "requirement".into(),
        };
        let status = match self.status.as_str() {
            "ok" => "OK",
            "not_evaluated" => "NOT EVALUATED",
            "changed" => "CHANGED",
            _ => "ERROR",
        };
        let note = self.note.as_ref().map(|n| format!(": {n}")).unwrap_or_default();
        format!("{status} claim `{}`: {v} ({exp}{m}){note}", self.name)
    }
}

/// Evaluate every claim from `src`.
pub fn evaluate(all: &[Claims], src: &dyn Source) -> Vec<ClaimReport> {
    all.iter().flat_map(|c| &c.claims).map(|c| evaluate_one(c, src)).collect()
}

fn evaluate_one(c: &ClaimSpec, src: &dyn Source) -> ClaimReport {
    let mut tests = Vec::new();
    let mut missing: Option<Missing> = None;
    for t in &c.tests {
        let bound = t.bound().unwrap_or(Bound::AtLeast(f64::NAN));
        let value = match t.quantity.eval(src) {
            Ok(v) if v.is_finite() => Some(v),
            Ok(v) => {
                missing.get_or_insert(Missing::Error(format!("`{}` is {v}", t.label)));
                None
            }
            Err(m) => {
                if !matches!(missing, Some(Missing::NotRun(_))) {
                    missing = Some(m);
                }
                None
            }
        };
        let margin = value.map(|v| bound.margin(v));
        tests.push(TestReport {
            label: t.label.clone(),
            quantity: t.quantity.describe(),
            value,
            bound: bound.label(),
            margin,
            holds: margin.is_some_and(|m| m >= 0.0),
        });
    }
    let (verdict, status, note) = match &missing {
        Some(Missing::NotRun(why)) => (None, "not_evaluated", Some(format!("not evaluated: {why}"))),
        Some(Missing::Error(why)) => (None, "error", Some(why.clone())),
        None => {
            let held = tests.iter().filter(|t| t.holds).count();
            let v = if held == tests.len() {
                Verdict::Reproduces
            } else if held == 0 {
                Verdict::DoesNotReproduce
            } else {
                Verdict::Partly
            };
            let ok = match c.kind {
                ClaimKind::Claim => Some(v) == c.expect,
                ClaimKind::Requirement => v == Verdict::Reproduces,
            };
            (Some(v), if ok { "ok" } else { "changed" }, None)
        }
    };
    let margin = tests.iter().filter_map(|t| t.margin).min_by(|a, b| a.abs().total_cmp(&b.abs()));
    ClaimReport {
        name: c.name.clone(),
        kind: c.kind,
        source: c.source.clone(),
        reading: c.reading.clone(),
        reason: c.reason.clone(),
        expected: c.expect,
        verdict,
        margin: if verdict.is_some() { margin } else { None },
        status: status.into(),
        note,
        tests,
    }
}

/// The JSON Schema of a claims file.
pub fn json_schema() -> String {
    let schema = schemars::schema_for!(ClaimsFile);
    let mut s = serde_json::to_string_pretty(&schema).expect("schema serialises");
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fake;
    impl Source for Fake {
        fn metric(&self, scenario: &str, mode: &str, _: &str) -> Result<f64, Missing> {
            match (scenario, mode) {
                ("a", "off") => Ok(10.0),
                ("a", "rns") => Ok(4.0),
                ("b", "rns") => Ok(8.0),
                ("s@k=1", "rns") => Ok(3.0),
                ("s@k=2", "rns") => Ok(2.0),
                ("s@k=3", "rns") => Ok(2.5),
                _ => Err(Missing::NotRun(format!("`{scenario}` not run"))),
            }
        }
        fn cases(&self, _: &str, _: &str) -> Vec<(String, f64)> {
            vec![("s@k=3".into(), 3.0), ("s@k=1".into(), 1.0), ("s@k=2".into(), 2.0)]
        }
    }

    fn value(s: &str, m: &str) -> Quantity {
        Quantity::Value { scenario: s.into(), mode: m.into(), metric: "x.peak_abs.all".into() }
    }

    fn claim(expect: Verdict, tests: Vec<(Quantity, f64)>) -> ClaimSpec {
        ClaimSpec {
            name: "c".into(),
            kind: ClaimKind::Claim,
            source: "s".into(),
            reading: None,
            reason: "r".into(),
            expect: Some(expect),
            tests: tests
                .into_iter()
                .map(|(q, b)| TestSpec {
                    label: "t".into(),
                    quantity: q,
                    at_least: Some(b),
                    at_most: None,
                    between: None,
                })
                .collect(),
        }
    }

    #[test]
    fn quantities_and_verdicts() {
        let red =
            Quantity::Reduction { scenario: "a".into(), metric: "x".into(), of: "rns".into(), against: "off".into() };
        assert_eq!(red.eval(&Fake), Ok(0.6));
        assert_eq!(Quantity::Ratio(Box::new(value("b", "rns")), Box::new(value("a", "rns"))).eval(&Fake), Ok(2.0));
        assert_eq!(Quantity::Spread(vec![value("a", "rns"), value("b", "rns")]).eval(&Fake), Ok(2.0));
        let change = Quantity::Change(Box::new(value("a", "rns")), Box::new(value("b", "rns")));
        assert_eq!(change.eval(&Fake), Ok(-0.5));
        assert_eq!(Quantity::Abs(Box::new(change)).eval(&Fake), Ok(0.5));
        let trend =
            |d| Quantity::Trend { sweep: "s".into(), over: "k".into(), direction: d, of: Box::new(value("s", "rns")) };
        // 3 → 2 → 2.5: not monotonic either way; the smallest step says by how much.
        assert_eq!(trend(Direction::Decreasing).eval(&Fake), Ok(-0.5));
        assert_eq!(trend(Direction::Increasing).eval(&Fake), Ok(-1.0));
        let all = claim(Verdict::Reproduces, vec![(red.clone(), 0.5), (red.clone(), 0.55)]);
        let r = evaluate_one(&all, &Fake);
        assert_eq!((r.verdict, r.status.as_str()), (Some(Verdict::Reproduces), "ok"));
        assert!((r.margin.unwrap() - 0.05).abs() < 1e-12, "closest to flipping: {:?}", r.margin);
        let some = claim(Verdict::Reproduces, vec![(red.clone(), 0.5), (red.clone(), 0.7)]);
        let r = evaluate_one(&some, &Fake);
        assert_eq!((r.verdict, r.status.as_str()), (Some(Verdict::Partly), "changed"));
        assert!(r.fails() && r.line().contains("CHANGED"), "{}", r.line());
        let none = claim(Verdict::DoesNotReproduce, vec![(red, 0.9)]);
        assert_eq!(evaluate_one(&none, &Fake).status, "ok");
        let absent = claim(Verdict::Reproduces, vec![(value("zzz", "rns"), 0.0)]);
        let r = evaluate_one(&absent, &Fake);
        assert_eq!((r.verdict, r.status.as_str()), (None, "not_evaluated"));
        assert!(!r.fails());
    }
}
