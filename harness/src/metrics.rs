//! Metrics: pure functions of a trace, named `<signal>.<statistic>[.<phase>]`
//! (no phase = `all`). The statistics are [`Statistic`].
//!
//! **Phases are half-open**, `[a, b)`: a sample at t belongs to the phase
//! when a ≤ t < b, so a sample on a boundary counts in one phase only. A
//! phase that ends at the end of the run is closed, `[a, end]` (the last
//! sample belongs to it), and so is `all`. A *settled* value is a plain
//! statistic over a trailing window, e.g. `peak_abs` over
//! `settled = ["end-0.5", "end"]`: the largest |x| over the last 0.5 s, not
//! the value at one instant.
//!
//! **Damping.** `zero_crossings` and `damping_ratio` work on the deviation
//! d = x − x_ref from the window's final level x_ref (the mean of its last
//! 10 % of samples), with a deadband of 2 % of max |d| so that round-off and
//! the final creep do not count: `zero_crossings` counts the changes between
//! d > band and d < −band; `damping_ratio` estimates ζ from the logarithmic
//! decrement of the successive half-cycle extrema A_k of d (δ = 2·mean
//! ln(A_k / A_{k+1}), ζ = δ / √(4π² + δ²)); with fewer than two extrema the
//! response does not oscillate and the statistic is 1 (critically damped or
//! overdamped). Under-damped versus over-damped is then a measurable claim.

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
    /// Sign changes of the deviation from the final level (module doc).
    ZeroCrossings,
    /// ζ from the logarithmic decrement of the deviation's extrema; 1 when it does not oscillate.
    DampingRatio,
}

impl Statistic {
    pub const ALL: [Statistic; 10] = [
        Statistic::PeakAbs,
        Statistic::Rms,
        Statistic::Max,
        Statistic::Min,
        Statistic::Mean,
        Statistic::Final,
        Statistic::PeakToPeak,
        Statistic::SettlingTime,
        Statistic::ZeroCrossings,
        Statistic::DampingRatio,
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
            Statistic::ZeroCrossings => "zero_crossings",
            Statistic::DampingRatio => "damping_ratio",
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

/// One named window of a run, s.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    pub name: String,
    pub start: f64,
    pub end: f64,
    /// Whether the end belongs to the window (it ends at the end of the run).
    pub closed: bool,
}

impl Window {
    /// `[start, end)`, or `[start, end]` when the window reaches `duration`.
    pub fn new(name: impl Into<String>, start: f64, end: f64, duration: f64) -> Window {
        let closed = end >= duration - 1e-9 * duration.abs().max(1.0);
        Window { name: name.into(), start, end, closed }
    }

    /// Whether a sample at `t` belongs to the window. Half a nanosecond of
    /// slack so that boundaries on tick times are decided by the tick, not by
    /// the rounding of `k · period`.
    pub fn contains(&self, t: f64) -> bool {
        let eps = 1e-9 * self.end.abs().max(1.0);
        t >= self.start - eps && (t < self.end - eps || (self.closed && t <= self.end + eps))
    }
}

/// Named phase windows of a scenario (including `all`).
#[derive(Clone, Debug, PartialEq)]
pub struct Phases {
    pub windows: Vec<Window>,
    /// End of the motion (settling time reference), s.
    pub motion_end: f64,
}

impl Phases {
    pub fn get(&self, name: &str) -> Option<&Window> {
        self.windows.iter().find(|w| w.name == name)
    }
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.windows.iter().map(|w| w.name.as_str())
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
    let window = phases.get(&m.phase)?;
    let w: Vec<f64> = t.iter().zip(x).filter(|(ti, _)| window.contains(**ti)).map(|(_, v)| *v).collect();
    if w.is_empty() || w.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let v = statistic(m.statistic, &w)?;
    v.is_finite().then_some(v)
}

/// A statistic of the samples of one window (in time order, all finite).
pub fn statistic(s: Statistic, w: &[f64]) -> Option<f64> {
    let n = w.len() as f64;
    let max = || w.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min = || w.iter().cloned().fold(f64::INFINITY, f64::min);
    Some(match s {
        Statistic::PeakAbs => w.iter().fold(0.0f64, |acc, v| acc.max(v.abs())),
        Statistic::Rms => (w.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
        Statistic::Max => max(),
        Statistic::Min => min(),
        Statistic::Mean => w.iter().sum::<f64>() / n,
        Statistic::Final => *w.last()?,
        Statistic::PeakToPeak => max() - min(),
        Statistic::ZeroCrossings => half_cycles(w).0.saturating_sub(1) as f64,
        Statistic::DampingRatio => damping_ratio(&half_cycles(w).1),
        Statistic::SettlingTime => return None,
    })
}

/// The extrema |d| of the half-cycles of d = x − x_ref outside the deadband
/// (module doc), in time order, and how many half-cycles there are. A
/// half-cycle whose extremum lies on the window's first or last sample is cut
/// by the window (its true extremum is outside it): it counts as a crossing
/// but not as an amplitude.
fn half_cycles(w: &[f64]) -> (usize, Vec<f64>) {
    let tail = (w.len() / 10).max(1);
    let x_ref = w[w.len() - tail..].iter().sum::<f64>() / tail as f64;
    let band = 0.02 * w.iter().fold(0.0f64, |m, x| m.max((x - x_ref).abs()));
    if band == 0.0 {
        return (0, Vec::new());
    }
    // (|d| at the extremum, its sample index) per half-cycle
    let mut cycles: Vec<(f64, usize)> = Vec::new();
    let mut sign = 0.0;
    for (k, x) in w.iter().enumerate() {
        let d = x - x_ref;
        if d.abs() <= band {
            continue;
        }
        if d.signum() != sign {
            sign = d.signum();
            cycles.push((d.abs(), k));
        } else if let Some(last) = cycles.last_mut() {
            if d.abs() > last.0 {
                *last = (d.abs(), k);
            }
        }
    }
    let n = cycles.len();
    let inner = cycles.into_iter().filter(|&(_, k)| k != 0 && k != w.len() - 1).map(|(a, _)| a).collect();
    (n, inner)
}

/// ζ from the logarithmic decrement of successive half-cycle extrema.
fn damping_ratio(extrema: &[f64]) -> f64 {
    if extrema.len() < 2 {
        return 1.0;
    }
    let pairs = extrema.windows(2).map(|p| (p[0] / p[1]).ln());
    let delta_half = pairs.sum::<f64>() / (extrema.len() - 1) as f64;
    let delta = 2.0 * delta_half;
    if delta <= 0.0 {
        return 0.0;
    }
    delta / (4.0 * std::f64::consts::PI.powi(2) + delta * delta).sqrt()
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
        let ph = Phases {
            windows: vec![
                Window::new("all", 0.0, 1.0, 1.0),
                Window::new("first", 0.0, 0.3, 1.0),
                Window::new("last", 0.3, 1.0, 1.0),
            ],
            motion_end: 0.5,
        };
        (tr, ph)
    }

    #[test]
    fn statistics() {
        let (tr, ph) = trace();
        let ev = |n: &str| evaluate(&tr, &ph, &Metric::parse(n).unwrap());
        assert_eq!(ev("x.peak_abs.all"), Some(10.0));
        // Half-open: the sample at 0.3 s belongs to `last`, not to `first`.
        assert_eq!(ev("x.max.first"), Some(2.0));
        assert_eq!(ev("x.min.last"), Some(-10.0));
        assert_eq!(ev("x.peak_abs.last"), Some(10.0));
        assert_eq!(ev("x.final"), Some(-10.0));
        assert_eq!(ev("x.mean.first"), Some(1.0));
        assert_eq!(ev("x.rms.first"), Some((5.0f64 / 3.0).sqrt()));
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

    /// A damped oscillation x = e^(−ζωt) cos(ω_d t) sampled finely: the
    /// log-decrement estimate recovers ζ, and the crossings count its half-cycles.
    #[test]
    fn damping_statistics_recover_a_known_damping_ratio() {
        for zeta in [0.05f64, 0.2, 0.5] {
            let w = 2.0 * std::f64::consts::PI;
            let wd = w * (1.0 - zeta * zeta).sqrt();
            let x: Vec<f64> =
                (0..20000).map(|k| k as f64 * 1e-3).map(|t| (-zeta * w * t).exp() * (wd * t).cos()).collect();
            let est = statistic(Statistic::DampingRatio, &x).unwrap();
            // measured |est − ζ| < 2e-3 for these three (the deadband trims the last tiny cycles)
            assert!((est - zeta).abs() < 0.01, "ζ {zeta}: estimated {est}");
            assert!(statistic(Statistic::ZeroCrossings, &x).unwrap() >= 2.0);
        }
        // Over-damped: a monotonic creep does not oscillate.
        let creep: Vec<f64> = (0..2000).map(|k| (-(k as f64) * 1e-3).exp()).collect();
        assert_eq!(statistic(Statistic::ZeroCrossings, &creep), Some(0.0));
        assert_eq!(statistic(Statistic::DampingRatio, &creep), Some(1.0));
    }
}
