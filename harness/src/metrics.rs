//! Metrics: pure functions of a trace, named `<signal>.<statistic>[.<phase>]`
//! (no phase = `all`). Samples with a ≤ t ≤ b belong to the phase [a, b].
//! The statistics are [`Statistic`].

use std::fmt;
use std::str::FromStr;

use crate::trace::Trace;

/// A statistic of a signal over a phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Statistic {
    /// max |x|
    PeakAbs,
    /// √(mean x²)
    Rms,
    Max,
    Min,
    Mean,
    /// The last sample in the phase.
    Final,
    /// max − min
    PeakToPeak,
    /// The time from the end of the motion until the signal stays within
    /// [`SETTLING_BAND`] of its largest excursion from its final value (no phase).
    SettlingTime,
}

impl Statistic {
    pub const ALL: [Statistic; 8] = [
        Statistic::PeakAbs,
        Statistic::Rms,
        Statistic::Max,
        Statistic::Min,
        Statistic::Mean,
        Statistic::Final,
        Statistic::PeakToPeak,
        Statistic::SettlingTime,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Statistic::PeakAbs => "peak_abs",
            Statistic::Rms => "rms",
            Statistic::Max => "max",
            Statistic::Min => "min",
            Statistic::Mean => "mean",
            Statistic::Final => "final",
            Statistic::PeakToPeak => "peak_to_peak",
            Statistic::SettlingTime => "settling_time",
        }
    }

    /// Whether the statistic is measured over a phase (all but `settling_time`).
    pub fn takes_phase(self) -> bool {
        self != Statistic::SettlingTime
    }

    /// Every name, for messages.
    pub fn names() -> impl Iterator<Item = &'static str> {
        Statistic::ALL.into_iter().map(Statistic::as_str)
    }
}

impl fmt::Display for Statistic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Statistic {
    type Err = String;
    fn from_str(s: &str) -> Result<Statistic, String> {
        Statistic::ALL.into_iter().find(|x| x.as_str() == s).ok_or_else(|| format!("unknown statistic `{s}`"))
    }
}

/// Band of `settling_time`, as a fraction of the largest excursion from the final value.
pub const SETTLING_BAND: f64 = 0.05;

/// A parsed metric name.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Metric {
    pub signal: String,
    pub statistic: Statistic,
    pub phase: String,
}

impl Metric {
    /// Split a name; unknown signals and phases are checked by the caller.
    pub fn parse(name: &str) -> Result<Metric, String> {
        // Per-joint signals contain no dots (`tau[right_arm_joint_2]`), so split on dots.
        let parts: Vec<&str> = name.split('.').collect();
        let (signal, statistic, phase) = match parts.as_slice() {
            [s, st] => (*s, *st, "all"),
            [s, st, ph] => (*s, *st, *ph),
            _ => return Err(format!("`{name}` is not `<signal>.<statistic>[.<phase>]`")),
        };
        let statistic: Statistic = statistic.parse()?;
        if !statistic.takes_phase() && phase != "all" {
            return Err("`settling_time` takes no phase (it is measured from the end of the motion)".into());
        }
        Ok(Metric { signal: signal.into(), statistic, phase: phase.into() })
    }

    pub fn name(&self) -> String {
        if self.statistic.takes_phase() {
            format!("{}.{}.{}", self.signal, self.statistic, self.phase)
        } else {
            format!("{}.{}", self.signal, self.statistic)
        }
    }
}

/// Named phase windows of a scenario (including `all`).
#[derive(Clone, Debug, PartialEq)]
pub struct Phases {
    pub windows: Vec<(String, f64, f64)>,
    /// End of the motion (settling time reference), s.
    pub motion_end: f64,
}

impl Phases {
    pub fn get(&self, name: &str) -> Option<(f64, f64)> {
        self.windows.iter().find(|(n, _, _)| n == name).map(|(_, a, b)| (*a, *b))
    }
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.windows.iter().map(|(n, _, _)| n.as_str())
    }
}

/// Evaluate a metric; None when it cannot be evaluated (unknown signal or
/// phase, no samples in the window, a non-finite value).
pub fn evaluate(trace: &Trace, phases: &Phases, m: &Metric) -> Option<f64> {
    let x = trace.signal(&m.signal)?;
    let t = &trace.t;
    if m.statistic == Statistic::SettlingTime {
        return settling_time(t, x, phases.motion_end);
    }
    let (a, b) = phases.get(&m.phase)?;
    // Half a tick of slack so that windows on tick boundaries include them despite rounding.
    let eps = 1e-9 * b.abs().max(1.0);
    let w: Vec<f64> = t.iter().zip(x).filter(|(ti, _)| **ti >= a - eps && **ti <= b + eps).map(|(_, v)| *v).collect();
    if w.is_empty() {
        return None;
    }
    let n = w.len() as f64;
    let v = match m.statistic {
        Statistic::PeakAbs => w.iter().fold(0.0f64, |acc, v| acc.max(v.abs())),
        Statistic::Rms => (w.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
        Statistic::Max => w.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        Statistic::Min => w.iter().cloned().fold(f64::INFINITY, f64::min),
        Statistic::Mean => w.iter().sum::<f64>() / n,
        Statistic::Final => *w.last()?,
        Statistic::PeakToPeak => {
            w.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - w.iter().cloned().fold(f64::INFINITY, f64::min)
        }
        Statistic::SettlingTime => return None,
    };
    if w.iter().any(|v| !v.is_finite()) {
        return None;
    }
    v.is_finite().then_some(v)
}

fn settling_time(t: &[f64], x: &[f64], motion_end: f64) -> Option<f64> {
    let last = *x.last()?;
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let excursion = x.iter().fold(0.0f64, |acc, v| acc.max((v - last).abs()));
    let band = SETTLING_BAND * excursion;
    let mut settled_at = motion_end;
    for (ti, v) in t.iter().zip(x) {
        if *ti > motion_end && (v - last).abs() > band {
            settled_at = *ti;
        }
    }
    Some((settled_at - motion_end).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace() -> (Trace, Phases) {
        let mut tr = Trace::new(vec!["x".into()], 11);
        for k in 0..=10 {
            let t = k as f64 * 0.1;
            tr.push(t, &[if k <= 5 { k as f64 } else { -(k as f64) }]);
        }
        let ph = Phases { windows: vec![("all".into(), 0.0, 1.0), ("first".into(), 0.0, 0.3)], motion_end: 0.5 };
        (tr, ph)
    }

    #[test]
    fn statistics() {
        let (tr, ph) = trace();
        let ev = |n: &str| evaluate(&tr, &ph, &Metric::parse(n).unwrap());
        assert_eq!(ev("x.peak_abs.all"), Some(10.0));
        assert_eq!(ev("x.max.first"), Some(3.0));
        assert_eq!(ev("x.final"), Some(-10.0));
        assert_eq!(ev("x.mean.first"), Some(1.5));
        assert_eq!(ev("x.rms.first"), Some((14.0f64 / 4.0).sqrt()));
        assert_eq!(ev("x.peak_to_peak.all"), Some(15.0));
        assert_eq!(ev("x.min.nowhere"), None);
        assert_eq!(ev("y.min.all"), None);
        // |x − x_final| ≤ 5 % of 15 only at t = 1.0: settles at the last excursion (0.9 s), 0.4 s after 0.5 s.
        assert!((ev("x.settling_time").unwrap() - 0.4).abs() < 1e-12);
        assert!(Metric::parse("x.settling_time.all").is_ok());
        assert!(Metric::parse("x.settling_time.first").is_err());
        assert!(Metric::parse("x.bogus").is_err());
        assert!(Metric::parse("x").is_err());
    }
}
