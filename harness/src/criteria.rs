//! Criteria: a metric of one mode, or the reduction between two modes
//! (`1 − of / against`), against a bound. Anything that cannot be evaluated
//! (a mode that failed to run, a metric without samples, a zero baseline)
//! FAILS, with the reason. Every verdict carries actual, bound and margin
//! (margin > 0: passed with room; < 0: failed by that much).

use serde::{Deserialize, Serialize};

use crate::metrics::Metric;

#[derive(Clone, Debug, PartialEq)]
pub enum Subject {
    /// A metric of one mode (a registered law's name).
    Mode(String),
    /// `1 − of / against` between two modes.
    Reduction { of: String, against: String },
}

impl Subject {
    /// The modes it reads.
    pub fn modes(&self) -> Vec<&str> {
        match self {
            Subject::Mode(m) => vec![m],
            Subject::Reduction { of, against } => vec![of, against],
        }
    }

    pub fn label(&self) -> String {
        match self {
            Subject::Mode(m) => m.to_string(),
            Subject::Reduction { of, against } => format!("reduction 1 − {of}/{against}"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    AtLeast(f64),
    AtMost(f64),
    Between(f64, f64),
}

impl Bound {
    pub fn label(&self) -> String {
        match self {
            Bound::AtLeast(b) => format!("≥ {}", fmt_num(*b)),
            Bound::AtMost(b) => format!("≤ {}", fmt_num(*b)),
            Bound::Between(a, b) => format!("in [{}, {}]", fmt_num(*a), fmt_num(*b)),
        }
    }
    /// Margin of `x` (≥ 0 passes).
    pub fn margin(&self, x: f64) -> f64 {
        match *self {
            Bound::AtLeast(b) => x - b,
            Bound::AtMost(b) => b - x,
            Bound::Between(a, b) => (x - a).min(b - x),
        }
    }
}

/// A checked criterion.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub name: String,
    pub metric: Metric,
    pub subject: Subject,
    pub bound: Bound,
}

/// The outcome of one criterion (also its record in results.json).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    pub name: String,
    pub metric: String,
    /// `rns` or `reduction 1 − rns/off`.
    pub subject: String,
    pub actual: Option<f64>,
    pub bound: String,
    pub margin: Option<f64>,
    pub pass: bool,
    /// Why it could not be evaluated, if it could not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Deliberately not evaluated (its modes were left out of the run, e.g.
    /// `xtask run --mode rns`): neither a pass nor a failure.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub not_evaluated: bool,
}

impl Verdict {
    /// `PASS`, `FAIL` or `SKIP` (not evaluated).
    pub fn status(&self) -> &'static str {
        match (self.not_evaluated, self.pass) {
            (true, _) => "SKIP",
            (false, true) => "PASS",
            (false, false) => "FAIL",
        }
    }

    /// Whether it keeps the scenario from passing (a failure; not a skip).
    pub fn fails(&self) -> bool {
        !self.pass && !self.not_evaluated
    }

    /// Mark as not evaluated, with the reason.
    pub fn skip(&mut self, reason: String) {
        self.not_evaluated = true;
        self.pass = false;
        self.actual = None;
        self.margin = None;
        self.reason = Some(reason);
    }

    /// `PASS name: actual 0.7412 (bound ≥ 0.6, margin +0.1412)`.
    pub fn line(&self) -> String {
        let status = self.status();
        if self.not_evaluated {
            return format!(
                "{status} {}: {} of {} not evaluated: {} (bound {})",
                self.name,
                self.subject,
                self.metric,
                self.reason.as_deref().unwrap_or("unknown"),
                self.bound
            );
        }
        match (self.actual, self.margin) {
            (Some(a), Some(m)) => format!(
                "{status} {}: {} of {} = {} (bound {}, margin {}{})",
                self.name,
                self.subject,
                self.metric,
                fmt_num(a),
                self.bound,
                if m >= 0.0 { "+" } else { "" },
                fmt_num(m)
            ),
            _ => format!(
                "{status} {}: {} of {} could not be evaluated: {} (bound {})",
                self.name,
                self.subject,
                self.metric,
                self.reason.as_deref().unwrap_or("unknown"),
                self.bound
            ),
        }
    }
}

/// A metric value of a mode, or why there is none.
pub type Lookup<'a> = dyn Fn(&str, &Metric) -> Result<f64, String> + 'a;

pub fn evaluate(check: &Check, lookup: &Lookup) -> Verdict {
    let actual: Result<f64, String> = match &check.subject {
        Subject::Mode(m) => lookup(m, &check.metric),
        Subject::Reduction { of, against } => match (lookup(of, &check.metric), lookup(against, &check.metric)) {
            (Ok(a), Ok(b)) if b != 0.0 && b.is_finite() => Ok(1.0 - a / b),
            (Ok(_), Ok(b)) => Err(format!("baseline `{against}` is {b}: no reduction can be computed")),
            (Err(e), _) | (_, Err(e)) => Err(e),
        },
    };
    let label = check.bound.label();
    match actual {
        Ok(a) if a.is_finite() => {
            let margin = check.bound.margin(a);
            Verdict {
                name: check.name.clone(),
                metric: check.metric.name(),
                subject: check.subject.label(),
                actual: Some(a),
                bound: label,
                margin: Some(margin),
                pass: margin >= 0.0,
                reason: None,
                not_evaluated: false,
            }
        }
        other => Verdict {
            name: check.name.clone(),
            metric: check.metric.name(),
            subject: check.subject.label(),
            actual: None,
            bound: label,
            margin: None,
            pass: false,
            reason: Some(match other {
                Err(e) => e,
                Ok(a) => format!("value is {a}"),
            }),
            not_evaluated: false,
        },
    }
}

use crate::fmt::sig4 as fmt_num;

#[cfg(test)]
mod tests {
    use super::*;

    fn check(subject: Subject, bound: Bound) -> Check {
        Check { name: "c".into(), metric: Metric::parse("x.peak_abs.all").unwrap(), subject, bound }
    }

    #[test]
    fn reduction_margin_and_failures() {
        let lookup = |m: &str, _: &Metric| match m {
            "off" => Ok(10.0),
            "rns" => Ok(3.0),
            _ => Err("mode `rns_feedback` failed: diverged".to_string()),
        };
        let red = || Subject::Reduction { of: "rns".into(), against: "off".into() };
        let v = evaluate(&check(red(), Bound::AtLeast(0.6)), &lookup);
        assert!(v.pass && (v.actual.unwrap() - 0.7).abs() < 1e-12 && (v.margin.unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(v.line(), "PASS c: reduction 1 − rns/off of x.peak_abs.all = 0.7 (bound ≥ 0.6, margin +0.1)");
        let v = evaluate(&check(Subject::Mode("rns".into()), Bound::Between(4.0, 5.0)), &lookup);
        assert!(!v.pass && v.margin.unwrap() == -1.0);
        let v = evaluate(&check(Subject::Mode("rns_feedback".into()), Bound::AtMost(1.0)), &lookup);
        assert!(!v.pass && v.actual.is_none() && v.reason.as_deref().unwrap().contains("diverged"));
        let zero = |_: &str, _: &Metric| Ok(0.0);
        let v = evaluate(&check(red(), Bound::AtLeast(0.0)), &zero);
        assert!(!v.pass);
    }
}
