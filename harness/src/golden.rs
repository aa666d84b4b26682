//! Golden snapshots: what a scenario's numbers were when a reviewer last
//! accepted them. This is the project's one golden checker.
//!
//! **Files** (insta's snapshot format, so `cargo insta review|accept|reject`
//! work on them):
//! - `golden/<case>.snap`: the case's name, [`spec_hash`], the verdicts and
//!   every metric of every mode, rounded to 4 significant digits for the
//!   reviewer; then a `full precision` section with the same numbers as
//!   Rust prints them (shortest text that reads back bit for bit).
//! - `golden/traces/<case>.snap`: the base torques every [`TRACE_PERIOD`] per
//!   mode (coarser for runs so long that a trace would exceed
//!   [`crate::stream::GOLDEN_SAMPLES`] samples: its size is fixed), in the same two forms; kept apart so that a change of shape or a
//!   gain change does not rewrite the metrics file, and the other way round.
//!
//! Order is stable (modes in run order, metrics by name), one number per line
//! in the metrics, so a diff shows the numbers that moved.
//!
//! **Comparison.** Only the full-precision numbers are compared, each within
//! [`RTOL`]: `|old − new| ≤ RTOL · max(|old|, |new|, scale)` where the scale
//! of a metric is the largest magnitude of its signal in that mode (so a
//! value near zero is judged against the signal's size, not its own) and of
//! a trace sample the series' peak. A settling time may move by one control
//! period (a threshold crossing moves by a sample under any perturbation),
//! counts must be equal. Verdicts compare by status (PASS, FAIL, SKIP). A
//! printed digit that flips because the value sits on a rounding edge is no
//! change; a change beyond the tolerance is.
//!
//! **Writing.** [`check`] never writes. [`merged`] is what a pending
//! (`.snap.new`) or blessed golden holds: this run's numbers, except that a
//! number within the tolerance of the stored one keeps the stored value, so
//! accepting a change rewrites only the lines that really changed. Files are
//! written atomically.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::fmt::sig4;
use crate::metrics::{Metric, Statistic};
use crate::output::write_atomic;
use crate::runner::{Evaluated, Run};
use crate::validate::Scenario;

/// Decimation of the trace in the golden, s.
pub use crate::stream::TRACE_PERIOD;

/// Relative tolerance of the comparison (module doc).
pub const RTOL: f64 = 1e-6;

/// Values per line of a trace.
const PER_LINE: usize = 10;

pub use crate::spec_hash::spec_hash;

/// One verdict as the golden keeps it.
#[derive(Clone, Debug, PartialEq)]
pub struct GoldenVerdict {
    /// The verdict's line (4 significant digits), what the reviewer reads.
    pub line: String,
    /// `PASS`, `FAIL` or `SKIP`.
    pub status: String,
    pub actual: Option<f64>,
}

/// One mode's metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct GoldenMode {
    pub mode: String,
    pub error: Option<String>,
    pub metrics: BTreeMap<String, f64>,
}

/// One decimated trace.
#[derive(Clone, Debug, PartialEq)]
pub struct GoldenTrace {
    pub mode: String,
    pub signal: String,
    pub values: Vec<f64>,
}

/// A scenario's golden: everything that is compared and shown.
#[derive(Clone, Debug, PartialEq)]
pub struct Golden {
    pub scenario: String,
    pub spec_hash: String,
    pub overrides: Vec<String>,
    pub verdicts: Vec<GoldenVerdict>,
    pub modes: Vec<GoldenMode>,
    /// Time between two trace samples, s.
    pub trace_every_s: f64,
    pub traces: Vec<GoldenTrace>,
    /// The control period of the run, s (for the settling-time tolerance; not stored).
    pub period: f64,
}

/// The golden of one run.
pub fn build(sc: &Scenario, ev: &Evaluated, runs: &[Run]) -> Golden {
    let every = crate::stream::golden_every(sc.period, sc.ticks);
    let mut traces = Vec::new();
    for r in runs.iter().filter(|r| r.trace.is_ok()) {
        for (signal, values) in &r.golden_traces {
            traces.push(GoldenTrace { mode: r.mode.clone(), signal: signal.clone(), values: values.clone() });
        }
    }
    Golden {
        scenario: sc.name.clone(),
        spec_hash: sc.spec_hash.clone(),
        overrides: sc.sets.clone(),
        verdicts: ev
            .verdicts
            .iter()
            .map(|v| GoldenVerdict { line: v.line(), status: v.status().to_string(), actual: v.actual })
            .collect(),
        modes: ev
            .modes
            .iter()
            .map(|m| GoldenMode {
                mode: m.mode.clone(),
                error: m.error.as_ref().map(|e| e.replace('\n', " ")),
                metrics: m.metrics.clone(),
            })
            .collect(),
        trace_every_s: every as f64 * sc.period,
        traces,
        period: sc.period,
    }
}

const PRECISE: &str = "full precision (compared within the tolerance; the numbers above are rounded):";

fn precise(v: f64) -> String {
    format!("{v:?}")
}

fn parse_num(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| format!("`{s}` is not a number"))
}

impl Golden {
    /// The content of `golden/<case>.snap`.
    pub fn summary_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "scenario: {}", self.scenario);
        let _ = writeln!(s, "spec_hash: {}", self.spec_hash);
        if !self.overrides.is_empty() {
            let _ = writeln!(s, "overrides: [{}]", self.overrides.join(", "));
        }
        let _ = writeln!(s, "tolerance: relative {RTOL:e} (settling times: one control period)");
        let _ = writeln!(s, "verdicts:");
        if self.verdicts.is_empty() {
            let _ = writeln!(s, "  (no criteria)");
        }
        for v in &self.verdicts {
            let _ = writeln!(s, "  - {}", v.line);
        }
        let _ = writeln!(s, "metrics:");
        for m in &self.modes {
            let _ = writeln!(s, "  {}:", m.mode);
            if let Some(e) = &m.error {
                let _ = writeln!(s, "    error: {}", e.replace('\n', " "));
            }
            for (k, v) in &m.metrics {
                let _ = writeln!(s, "    {k}: {}", sig4(*v));
            }
        }
        let _ = writeln!(s, "{PRECISE}");
        for (i, v) in self.verdicts.iter().enumerate() {
            let a = v.actual.map(precise).unwrap_or_else(|| "none".into());
            let _ = writeln!(s, "  verdict {i}: {} {a}", v.status);
        }
        for m in &self.modes {
            for (k, v) in &m.metrics {
                let _ = writeln!(s, "  {} {k}: {}", m.mode, precise(*v));
            }
        }
        s
    }

    /// The content of `golden/traces/<case>.snap`.
    pub fn trace_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "scenario: {}", self.scenario);
        let _ = writeln!(s, "trace: every {} ms", sig4(self.trace_every_s * 1e3));
        let mut mode = None;
        for t in &self.traces {
            if mode != Some(&t.mode) {
                let _ = writeln!(s, "{}:", t.mode);
                mode = Some(&t.mode);
            }
            let _ = writeln!(s, "  {}:", t.signal);
            for chunk in t.values.chunks(PER_LINE) {
                let _ = writeln!(s, "    {}", chunk.iter().map(|v| sig4(*v)).collect::<Vec<_>>().join(" "));
            }
        }
        let _ = writeln!(s, "{PRECISE}");
        for t in &self.traces {
            let _ = writeln!(s, "  {} {}:", t.mode, t.signal);
            for chunk in t.values.chunks(PER_LINE) {
                let _ = writeln!(s, "    {}", chunk.iter().map(|v| precise(*v)).collect::<Vec<_>>().join(" "));
            }
        }
        s
    }

    /// Read a golden back from its two files' contents (after insta's header).
    pub fn parse(summary: &str, trace: &str) -> Result<Golden, String> {
        let mut g = Golden {
            scenario: String::new(),
            spec_hash: String::new(),
            overrides: Vec::new(),
            verdicts: Vec::new(),
            modes: Vec::new(),
            trace_every_s: 0.0,
            traces: Vec::new(),
            period: 0.0,
        };
        let (text, exact) = summary
            .split_once(&format!("\n{PRECISE}\n"))
            .ok_or("no `full precision` section (a golden in the old layout: bless it again)")?;
        let mut lines = text.lines().peekable();
        let field = |lines: &mut std::iter::Peekable<std::str::Lines>, key: &str| -> Result<String, String> {
            let l = lines.next().ok_or(format!("no `{key}`"))?;
            l.strip_prefix(&format!("{key}: ")).map(str::to_string).ok_or(format!("expected `{key}: …`, found `{l}`"))
        };
        g.scenario = field(&mut lines, "scenario")?;
        g.spec_hash = field(&mut lines, "spec_hash")?;
        if lines.peek().is_some_and(|l| l.starts_with("overrides: [")) {
            let l = field(&mut lines, "overrides")?;
            let inner = l.strip_prefix('[').and_then(|x| x.strip_suffix(']')).unwrap_or(&l);
            g.overrides = split_top_level(inner);
        }
        field(&mut lines, "tolerance")?;
        if lines.next() != Some("verdicts:") {
            return Err("expected `verdicts:`".into());
        }
        let mut verdict_lines = Vec::new();
        while let Some(l) = lines.next_if(|l| l.starts_with("  ")) {
            if let Some(v) = l.strip_prefix("  - ") {
                verdict_lines.push(v.to_string());
            }
        }
        if lines.next() != Some("metrics:") {
            return Err("expected `metrics:`".into());
        }
        for l in lines {
            if let Some(m) = l.strip_prefix("  ").and_then(|m| m.strip_suffix(':')).filter(|m| !m.starts_with(' ')) {
                g.modes.push(GoldenMode { mode: m.to_string(), error: None, metrics: BTreeMap::new() });
            } else if let Some(e) = l.strip_prefix("    error: ") {
                g.modes.last_mut().ok_or("an error before any mode")?.error = Some(e.to_string());
            }
        }
        for l in exact.lines().filter(|l| !l.trim().is_empty()) {
            let l = l.strip_prefix("  ").ok_or(format!("unexpected line `{l}`"))?;
            if let Some(rest) = l.strip_prefix("verdict ") {
                let (i, rest) = rest.split_once(": ").ok_or(format!("bad verdict line `{l}`"))?;
                let i: usize = i.parse().map_err(|_| format!("bad verdict index in `{l}`"))?;
                let (status, actual) = rest.split_once(' ').ok_or(format!("bad verdict line `{l}`"))?;
                let line = verdict_lines.get(i).ok_or(format!("verdict {i} has no line above"))?.clone();
                let actual = if actual == "none" { None } else { Some(parse_num(actual)?) };
                g.verdicts.push(GoldenVerdict { line, status: status.to_string(), actual });
            } else {
                let (mode, rest) = l.split_once(' ').ok_or(format!("bad line `{l}`"))?;
                let (metric, v) = rest.rsplit_once(": ").ok_or(format!("bad line `{l}`"))?;
                let m = g.modes.iter_mut().find(|m| m.mode == mode).ok_or(format!("mode `{mode}` has no metrics"))?;
                m.metrics.insert(metric.to_string(), parse_num(v)?);
            }
        }
        if g.verdicts.len() != verdict_lines.len() {
            return Err(format!("{} verdict lines, {} full-precision verdicts", verdict_lines.len(), g.verdicts.len()));
        }
        let (head, exact) =
            trace.split_once(&format!("\n{PRECISE}\n")).ok_or("the trace file has no `full precision` section")?;
        let every = head
            .lines()
            .find_map(|l| l.strip_prefix("trace: every ").and_then(|x| x.strip_suffix(" ms")))
            .ok_or("the trace file has no `trace: every … ms`")?;
        g.trace_every_s = parse_num(every)? * 1e-3;
        for l in exact.lines().filter(|l| !l.trim().is_empty()) {
            if let Some(values) = l.strip_prefix("    ") {
                let t = g.traces.last_mut().ok_or("trace values before a trace")?;
                for v in values.split_whitespace() {
                    t.values.push(parse_num(v)?);
                }
            } else {
                let l = l.strip_prefix("  ").and_then(|l| l.strip_suffix(':')).ok_or(format!("bad line `{l}`"))?;
                let (mode, signal) = l.split_once(' ').ok_or(format!("bad trace header `{l}`"))?;
                g.traces.push(GoldenTrace { mode: mode.into(), signal: signal.into(), values: Vec::new() });
            }
        }
        Ok(g)
    }
}

/// Whether two numbers are the same within `RTOL`, judged against `scale`.
fn close(a: f64, b: f64, scale: f64) -> bool {
    if a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()) {
        return true;
    }
    (a - b).abs() <= RTOL * a.abs().max(b.abs()).max(scale)
}

/// The largest magnitude of each signal's statistics in its own unit, per signal.
fn signal_scales(metrics: &BTreeMap<String, f64>) -> BTreeMap<String, f64> {
    let mut out: BTreeMap<String, f64> = BTreeMap::new();
    for (k, v) in metrics {
        let Ok(m) = Metric::parse(k) else { continue };
        let in_unit =
            !matches!(m.statistic, Statistic::SettlingTime | Statistic::ZeroCrossings | Statistic::DampingRatio);
        if in_unit && v.is_finite() {
            let e = out.entry(m.signal).or_insert(0.0);
            *e = e.max(v.abs());
        }
    }
    out
}

/// Whether a metric's value is the same in two runs (module doc).
fn metric_close(name: &str, a: f64, b: f64, scales: &BTreeMap<String, f64>, period: f64) -> bool {
    let Ok(m) = Metric::parse(name) else { return close(a, b, 0.0) };
    match m.statistic {
        Statistic::SettlingTime => close(a, b, 0.0) || (a - b).abs() <= period * (1.0 + 1e-9),
        Statistic::ZeroCrossings => a == b,
        Statistic::DampingRatio => close(a, b, 1.0),
        _ => close(a, b, scales.get(&m.signal).copied().unwrap_or(0.0)),
    }
}

/// One difference between a stored golden and this run.
#[derive(Clone, Debug, PartialEq)]
pub enum Difference {
    SpecHash {
        old: String,
        new: String,
    },
    Overrides {
        old: Vec<String>,
        new: Vec<String>,
    },
    /// A verdict whose status changed, or a verdict added or removed.
    Verdict {
        index: usize,
        old: Option<GoldenVerdict>,
        new: Option<GoldenVerdict>,
    },
    /// A mode added, removed, or whose error changed.
    Mode {
        mode: String,
        old: Option<String>,
        new: Option<String>,
    },
    /// A metric beyond the tolerance (None: not there).
    Metric {
        mode: String,
        metric: String,
        old: Option<f64>,
        new: Option<f64>,
    },
    /// A trace beyond the tolerance: how many samples, and the worst one.
    Trace {
        mode: String,
        signal: String,
        differing: usize,
        of: usize,
        worst: Option<(f64, f64, f64)>,
    },
}

impl Difference {
    /// Relative change, %, where it has one.
    pub fn delta_pct(&self) -> Option<f64> {
        let rel = |a: f64, b: f64| if a != 0.0 { Some(100.0 * (b - a) / a.abs()) } else { None };
        match self {
            Difference::Metric { old: Some(a), new: Some(b), .. } => rel(*a, *b),
            Difference::Trace { worst: Some((_, a, b)), .. } => rel(*a, *b),
            _ => None,
        }
    }

    /// One line for the terminal.
    pub fn line(&self) -> String {
        let opt = |v: &Option<f64>| v.map(sig4).unwrap_or_else(|| "—".into());
        let pct = self.delta_pct().map(|d| format!(" ({d:+.3} %)")).unwrap_or_default();
        match self {
            Difference::SpecHash { old, new } => {
                format!("spec_hash {old} → {new} (the spec or its model files changed)")
            }
            Difference::Overrides { old, new } => format!("overrides [{}] → [{}]", old.join(", "), new.join(", ")),
            Difference::Verdict { index, old, new } => format!(
                "verdict {index}: {} → {}",
                old.as_ref().map(|v| v.line.as_str()).unwrap_or("(none)"),
                new.as_ref().map(|v| v.line.as_str()).unwrap_or("(none)")
            ),
            Difference::Mode { mode, old, new } => {
                format!("mode {mode}: {} → {}", old.as_deref().unwrap_or("ran"), new.as_deref().unwrap_or("ran"))
            }
            Difference::Metric { mode, metric, old, new } => {
                format!("{mode} {metric}: {} → {}{pct}", opt(old), opt(new))
            }
            Difference::Trace { mode, signal, differing, of, worst } => {
                let w = worst
                    .map(|(t, a, b)| format!(", worst at t = {} s: {} → {}", sig4(t), sig4(a), sig4(b)))
                    .unwrap_or_default();
                format!("trace {mode} {signal}: {differing} of {of} samples differ{w}{pct}")
            }
        }
    }
}

/// Every difference beyond the tolerance between a stored golden and this run's.
pub fn compare(old: &Golden, new: &Golden) -> Vec<Difference> {
    let mut out = Vec::new();
    if old.spec_hash != new.spec_hash {
        out.push(Difference::SpecHash { old: old.spec_hash.clone(), new: new.spec_hash.clone() });
    }
    if old.overrides != new.overrides {
        out.push(Difference::Overrides { old: old.overrides.clone(), new: new.overrides.clone() });
    }
    for i in 0..old.verdicts.len().max(new.verdicts.len()) {
        let (a, b) = (old.verdicts.get(i), new.verdicts.get(i));
        if a.map(|v| &v.status) != b.map(|v| &v.status) {
            out.push(Difference::Verdict { index: i, old: a.cloned(), new: b.cloned() });
        }
    }
    let modes: Vec<&String> = {
        let mut v: Vec<&String> = new.modes.iter().map(|m| &m.mode).collect();
        v.extend(old.modes.iter().map(|m| &m.mode).filter(|m| !new.modes.iter().any(|n| &n.mode == *m)));
        v
    };
    for mode in modes {
        let (a, b) = (old.modes.iter().find(|m| &m.mode == mode), new.modes.iter().find(|m| &m.mode == mode));
        let (ea, eb) = (a.map(|m| m.error.clone()), b.map(|m| m.error.clone()));
        if a.is_none() || b.is_none() || ea != eb {
            let label = |m: Option<&GoldenMode>, e: Option<Option<String>>| match (m, e) {
                (None, _) => Some("not run".to_string()),
                (_, Some(Some(e))) => Some(format!("error: {e}")),
                _ => None,
            };
            out.push(Difference::Mode { mode: mode.clone(), old: label(a, ea), new: label(b, eb) });
        }
        let (Some(a), Some(b)) = (a, b) else { continue };
        let mut scales = signal_scales(&a.metrics);
        for (k, v) in signal_scales(&b.metrics) {
            let e = scales.entry(k).or_insert(0.0);
            *e = e.max(v);
        }
        let mut keys: Vec<&String> = a.metrics.keys().chain(b.metrics.keys()).collect();
        keys.sort();
        keys.dedup();
        for k in keys {
            let (x, y) = (a.metrics.get(k).copied(), b.metrics.get(k).copied());
            let same = match (x, y) {
                (Some(x), Some(y)) => metric_close(k, x, y, &scales, new.period.max(old.period)),
                _ => false,
            };
            if !same {
                out.push(Difference::Metric { mode: mode.clone(), metric: k.clone(), old: x, new: y });
            }
        }
    }
    for t in &new.traces {
        let Some(o) = old.traces.iter().find(|o| o.mode == t.mode && o.signal == t.signal) else {
            out.push(Difference::Trace {
                mode: t.mode.clone(),
                signal: t.signal.clone(),
                differing: t.values.len(),
                of: t.values.len(),
                worst: None,
            });
            continue;
        };
        if let Some(d) = trace_difference(o, t, new.trace_every_s) {
            out.push(d);
        }
    }
    for o in old.traces.iter().filter(|o| !new.traces.iter().any(|t| t.mode == o.mode && t.signal == o.signal)) {
        out.push(Difference::Trace {
            mode: o.mode.clone(),
            signal: o.signal.clone(),
            differing: o.values.len(),
            of: 0,
            worst: None,
        });
    }
    out
}

fn peak(v: &[f64]) -> f64 {
    v.iter().filter(|x| x.is_finite()).fold(0.0f64, |m, x| m.max(x.abs()))
}

fn trace_difference(old: &GoldenTrace, new: &GoldenTrace, every_s: f64) -> Option<Difference> {
    let scale = peak(&old.values).max(peak(&new.values));
    let n = old.values.len().max(new.values.len());
    let mut differing = 0;
    let mut worst: Option<(f64, f64, f64, f64)> = None;
    for i in 0..n {
        match (old.values.get(i), new.values.get(i)) {
            (Some(&a), Some(&b)) if close(a, b, scale) => {}
            (Some(&a), Some(&b)) => {
                differing += 1;
                let d = (a - b).abs();
                if worst.is_none_or(|w| d > w.0) {
                    worst = Some((d, i as f64 * every_s, a, b));
                }
            }
            _ => differing += 1,
        }
    }
    (differing > 0).then(|| Difference::Trace {
        mode: new.mode.clone(),
        signal: new.signal.clone(),
        differing,
        of: n,
        worst: worst.map(|w| (w.1, w.2, w.3)),
    })
}

/// This run's golden, keeping each stored number that is within the
/// tolerance of this run's (and a verdict's line when its status and value
/// are), so that accepting it rewrites only what changed.
pub fn merged(old: &Golden, new: &Golden) -> Golden {
    let mut g = new.clone();
    for (i, v) in g.verdicts.iter_mut().enumerate() {
        if let Some(o) = old.verdicts.get(i) {
            let same_value = match (o.actual, v.actual) {
                (Some(a), Some(b)) => close(a, b, 1.0),
                (None, None) => true,
                _ => false,
            };
            if o.status == v.status && same_value && o.line.split(':').next() == v.line.split(':').next() {
                *v = o.clone();
            }
        }
    }
    for m in g.modes.iter_mut() {
        let Some(o) = old.modes.iter().find(|x| x.mode == m.mode) else { continue };
        let mut scales = signal_scales(&o.metrics);
        for (k, v) in signal_scales(&m.metrics) {
            let e = scales.entry(k).or_insert(0.0);
            *e = e.max(v);
        }
        for (k, v) in m.metrics.iter_mut() {
            if let Some(&x) = o.metrics.get(k) {
                if metric_close(k, x, *v, &scales, new.period) {
                    *v = x;
                }
            }
        }
    }
    for t in g.traces.iter_mut() {
        let Some(o) = old.traces.iter().find(|x| x.mode == t.mode && x.signal == t.signal) else { continue };
        let scale = peak(&o.values).max(peak(&t.values));
        for (i, v) in t.values.iter_mut().enumerate() {
            if let Some(&x) = o.values.get(i) {
                if close(x, *v, scale) {
                    *v = x;
                }
            }
        }
    }
    g
}

pub fn snap_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.snap"))
}

pub fn trace_path(dir: &Path, name: &str) -> PathBuf {
    dir.join("traces").join(format!("{name}.snap"))
}

/// Where a file's pending version goes for review (insta's `.snap.new`).
pub fn pending_of(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".new");
    PathBuf::from(s)
}

/// insta's snapshot file: its `---` header, then the content.
fn snap_text(content: &str, expression: &str) -> String {
    format!("---\nsource: harness/src/golden.rs\nexpression: {expression}\n---\n{}\n", normalize(content))
}

fn normalize(s: &str) -> String {
    s.replace("\r\n", "\n").trim_end().to_string()
}

/// The content of a snapshot file (after insta's `---` header).
pub fn strip_header(text: &str) -> String {
    let text = text.replace("\r\n", "\n");
    match text.strip_prefix("---\n") {
        Some(rest) => rest.split_once("\n---\n").map(|(_, b)| b.to_string()).unwrap_or_else(|| rest.to_string()),
        None => text,
    }
}

/// The content of a snapshot file, if it exists.
pub fn read_content(path: &Path) -> Option<String> {
    std::fs::read_to_string(path).ok().map(|t| strip_header(&t))
}

/// Whether the golden matches.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Match,
    Missing,
    /// The stored golden cannot be read (e.g. an old layout).
    Unreadable(String),
    /// What differs beyond the tolerance.
    Drift(Vec<Difference>),
    /// Not checked, and why (the run is not the committed spec: `--set`, `--mode`, `--no-golden`).
    Skipped(String),
}

impl Status {
    pub fn label(&self) -> &'static str {
        match self {
            Status::Match => "match",
            Status::Missing => "missing",
            Status::Unreadable(_) | Status::Drift(_) => "drift",
            Status::Skipped(_) => "skipped",
        }
    }

    /// Whether it fails the scenario.
    pub fn fails(&self) -> bool {
        !matches!(self, Status::Match | Status::Skipped(_))
    }
}

/// Read the stored golden of `name` from `dir`: None when missing.
pub fn read(dir: &Path, name: &str) -> Option<Result<Golden, String>> {
    let summary = read_content(&snap_path(dir, name))?;
    let trace = read_content(&trace_path(dir, name)).unwrap_or_default();
    Some(Golden::parse(&summary, &trace))
}

/// Read a golden from texts (the two files, e.g. from `git show`).
pub fn from_texts(summary: &str, trace: Option<&str>) -> Result<Golden, String> {
    Golden::parse(&strip_header(summary), &trace.map(strip_header).unwrap_or_default())
}

/// Compare this run's golden with `dir`'s; never writes.
pub fn check(dir: &Path, new: &Golden) -> Status {
    match read(dir, &new.scenario) {
        None => Status::Missing,
        Some(Err(e)) => Status::Unreadable(e),
        Some(Ok(old)) => {
            let d = compare(&old, new);
            if d.is_empty() {
                Status::Match
            } else {
                Status::Drift(d)
            }
        }
    }
}

/// What to write for this run: [`merged`] with the stored golden when it is readable.
pub fn to_write(dir: &Path, new: &Golden) -> Golden {
    match read(dir, &new.scenario) {
        Some(Ok(old)) => merged(&old, new),
        _ => new.clone(),
    }
}

fn files(g: &Golden, dir: &Path) -> [(PathBuf, String); 2] {
    [
        (snap_path(dir, &g.scenario), snap_text(&g.summary_text(), "summary")),
        (trace_path(dir, &g.scenario), snap_text(&g.trace_text(), "traces")),
    ]
}

/// Write the golden (both files, atomically) and drop pending `.snap.new` files.
pub fn bless(dir: &Path, g: &Golden) -> std::io::Result<()> {
    std::fs::create_dir_all(dir.join("traces"))?;
    for (path, text) in files(g, dir) {
        if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            write_atomic(&path, text)?;
        }
    }
    remove_pending(dir, &g.scenario)
}

/// Write `.snap.new` beside each file whose content would change, for
/// `cargo insta review`; a file that would not change gets none.
pub fn write_pending(dir: &Path, g: &Golden) -> std::io::Result<()> {
    std::fs::create_dir_all(dir.join("traces"))?;
    for (path, text) in files(g, dir) {
        let pending = pending_of(&path);
        if std::fs::read_to_string(&path).ok().as_deref() == Some(text.as_str()) {
            remove_file(&pending)?;
        } else {
            write_atomic(&pending, text)?;
        }
    }
    Ok(())
}

/// Split `a=1, b={ x = 1, y = "p, q" }` at the `, ` that are outside brackets,
/// braces and strings: the inverse of joining the overrides with `, `.
fn split_top_level(s: &str) -> Vec<String> {
    let (mut out, mut cur, mut depth, mut quote) = (Vec::new(), String::new(), 0i32, None::<char>);
    let mut chars = s.chars().peekable();
    while let Some(ch) = chars.next() {
        match (quote, ch) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), '\\') => {
                cur.push(ch);
                if let Some(n) = chars.next() {
                    cur.push(n);
                }
                continue;
            }
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(ch),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 && chars.peek() == Some(&' ') => {
                chars.next();
                out.push(std::mem::take(&mut cur));
                continue;
            }
            _ => {}
        }
        cur.push(ch);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn remove_file(p: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// Drop stale `.snap.new` files of `name` (the golden matches again).
pub fn remove_pending(dir: &Path, name: &str) -> std::io::Result<()> {
    remove_file(&pending_of(&snap_path(dir, name)))?;
    remove_file(&pending_of(&trace_path(dir, name)))
}

/// Golden files in `dir` (and `dir/traces`) whose case is not in `names`.
pub fn orphans(dir: &Path, names: &[String]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in [dir.to_path_buf(), dir.join("traces")] {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        out.extend(
            rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "snap")).filter(
                |p| {
                    let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
                    !names.iter().any(|n| n == stem)
                },
            ),
        );
    }
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn overrides_with_tables_and_arrays_read_back_as_written() {
        let written = vec![
            r#"faults={ encoder_bias = { left_arm_joint_2 = 0.5 }, unit = "deg" }"#.to_string(),
            "phases.settling=[0.8, 1.5]".to_string(),
            r#"scenario.description="a, b""#.to_string(),
        ];
        let line = written.join(", ");
        assert_eq!(super::split_top_level(&line), written);
    }

    use super::*;

    fn golden(x: f64) -> Golden {
        let mut metrics = BTreeMap::new();
        metrics.insert("base_torque.peak_abs.all".to_string(), 29.48 * x);
        metrics.insert("base_torque.final.all".to_string(), 1e-9 * x);
        metrics.insert("base_torque.settling_time".to_string(), 0.275);
        Golden {
            scenario: "a".into(),
            spec_hash: "0123".into(),
            overrides: vec!["plant.kind=reference".into()],
            verdicts: vec![GoldenVerdict {
                line: format!("PASS c: rns of x = {} (bound ≤ 100, margin +70.52)", sig4(29.48 * x)),
                status: "PASS".into(),
                actual: Some(29.48 * x),
            }],
            modes: vec![GoldenMode { mode: "rns".into(), error: None, metrics }],
            trace_every_s: 0.01,
            traces: vec![GoldenTrace {
                mode: "rns".into(),
                signal: "base_torque".into(),
                values: vec![0.0, 1.5 * x, -3.0],
            }],
            period: 1e-3,
        }
    }

    #[test]
    fn texts_read_back_bit_for_bit() {
        let g = golden(1.0 + 1e-13);
        let back = Golden::parse(&g.summary_text(), &g.trace_text()).unwrap();
        assert_eq!(back, Golden { period: 0.0, ..g.clone() });
        assert!(g.summary_text().contains("    base_torque.peak_abs.all: 29.48\n"), "{}", g.summary_text());
        assert!(Golden::parse("scenario: a\nspec_hash: 1\nverdicts:\n", "").unwrap_err().contains("old layout"));
    }

    #[test]
    fn tolerance_decides_not_the_printed_digit() {
        let a = golden(1.0);
        // 29.48 × (1 ± 2e-7) prints the same; a value on a rounding edge may not, and must still match.
        assert!(compare(&a, &golden(1.0 + 2e-7)).is_empty());
        let mut edge = golden(1.0);
        edge.modes[0].metrics.insert("x.peak_abs.all".into(), 1.23449999999);
        let mut flipped = edge.clone();
        flipped.modes[0].metrics.insert("x.peak_abs.all".into(), 1.2345000001);
        assert_ne!(sig4(1.23449999999), sig4(1.2345000001), "the printed digit flips");
        assert!(compare(&edge, &flipped).is_empty());
        // The near-zero final value is judged against the signal's size: 1e-9 → 2e-9 is no change.
        let mut tiny = golden(1.0);
        tiny.modes[0].metrics.insert("base_torque.final.all".into(), 2e-9);
        assert!(compare(&a, &tiny).is_empty());
        // A settling time may move by one control period, not two.
        let mut later = golden(1.0);
        later.modes[0].metrics.insert("base_torque.settling_time".into(), 0.276);
        assert!(compare(&a, &later).is_empty());
        later.modes[0].metrics.insert("base_torque.settling_time".into(), 0.277);
        assert_eq!(compare(&a, &later).len(), 1);
        // 1e-5 relative is a change, in the metric, the verdict's line aside, and the trace.
        let d = compare(&a, &golden(1.0 + 1e-5));
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(d[0].line().contains("rns base_torque.peak_abs.all: 29.48 → 29.48 (+0.001 %)"), "{}", d[0].line());
        assert!(d[1].line().starts_with("trace rns base_torque: 1 of 3 samples differ"), "{}", d[1].line());
    }

    #[test]
    fn merged_keeps_what_did_not_change() {
        let old = golden(1.0);
        let mut new = golden(1.0 + 1e-9);
        new.modes[0].metrics.insert("base_torque.rms.all".into(), 5.0);
        let m = merged(&old, &new);
        assert_eq!(m.modes[0].metrics["base_torque.peak_abs.all"], 29.48, "kept: within the tolerance");
        assert_eq!(m.modes[0].metrics["base_torque.rms.all"], 5.0);
        assert_eq!(m.traces[0].values, old.traces[0].values);
        let changed = merged(&old, &golden(2.0));
        assert_eq!(changed.modes[0].metrics["base_torque.peak_abs.all"], 58.96);
        assert_eq!(changed.verdicts[0].line, golden(2.0).verdicts[0].line);
    }

    #[test]
    fn bless_check_pending_round_trip() {
        let dir = std::env::temp_dir().join(format!("rns-golden-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let g = golden(1.0);
        assert_eq!(check(&dir, &g), Status::Missing);
        bless(&dir, &g).unwrap();
        assert_eq!(check(&dir, &g), Status::Match);
        assert!(trace_path(&dir, "a").exists());
        let Status::Drift(d) = check(&dir, &golden(2.0)) else { panic!("no drift") };
        assert!(!d.is_empty());
        // The metrics, the verdict and the trace's sample 1 move: both files get a pending version.
        write_pending(&dir, &to_write(&dir, &golden(2.0))).unwrap();
        assert!(pending_of(&snap_path(&dir, "a")).exists() && pending_of(&trace_path(&dir, "a")).exists());
        // A run within the tolerance writes no pending file, and drops stale ones.
        write_pending(&dir, &to_write(&dir, &golden(1.0 + 1e-9))).unwrap();
        assert!(!pending_of(&snap_path(&dir, "a")).exists() && !pending_of(&trace_path(&dir, "a")).exists());
        assert_eq!(orphans(&dir, &["b".into()]), vec![dir.join("a.snap"), dir.join("traces").join("a.snap")]);
        bless(&dir, &golden(2.0)).unwrap();
        assert_eq!(check(&dir, &golden(2.0)), Status::Match);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
