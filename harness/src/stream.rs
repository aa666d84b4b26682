//! A run recorded as it goes, in memory that does not grow with its duration.
//!
//! The runner hands every tick's row to a [`Recording`], which keeps:
//!
//! - **the metrics**, as online statistics over their phases at the full
//!   tick rate: `peak_abs`, `rms`, `max`, `min`, `mean`, `final` and
//!   `peak_to_peak` from running sums and extremes. They equal
//!   [`crate::metrics::evaluate`] on the whole trace bit for bit (same
//!   operations in the same order; a test checks it);
//! - **a statistics buffer** for what needs the end of the run
//!   (`settling_time`, `zero_crossings`, `damping_ratio`, which refer to the
//!   final value): only the signals those metrics read, every tick up to
//!   [`STAT_ROWS`] ticks, evenly decimated beyond ([`Trace::bounded`]); runs
//!   up to that length (20 s at 1 kHz) are evaluated exactly;
//! - **the plotted trace**: every signal, at most [`TRACE_ROWS`] rows
//!   (decimated the same way, the last tick always kept);
//! - **the golden's base-torque traces**, sampled every [`TRACE_PERIOD`], or
//!   coarser so that no trace exceeds [`GOLDEN_SAMPLES`] samples
//!   ([`golden_every`]);
//! - **the MCAP log**, spooled to disk ([`crate::spool`]) when one is wanted.

use std::collections::BTreeMap;

use crate::metrics::{self, Metric, Phases, Statistic};
use crate::spool::{Log, Spool};
use crate::trace::{Channel, PoseSample, Signal, Trace};

/// Rows of the plotted trace (every signal).
pub const TRACE_ROWS: usize = 4096;

/// Ticks of the statistics buffer kept exactly (then decimated).
pub const STAT_ROWS: usize = 32_768;

/// Period of the golden's decimated base-torque traces, s.
pub const TRACE_PERIOD: f64 = 0.01;

/// The most samples of one golden trace.
pub const GOLDEN_SAMPLES: usize = 2048;

/// Ticks between two golden trace samples: [`TRACE_PERIOD`], or a whole
/// multiple of it that keeps a run of `ticks` ticks within [`GOLDEN_SAMPLES`].
pub fn golden_every(period: f64, ticks: usize) -> usize {
    let every = ((TRACE_PERIOD / period).round() as usize).max(1);
    let samples = |e: usize| ticks / e + 1;
    let mut m = 1;
    while samples(every * m) > GOLDEN_SAMPLES {
        m += 1;
    }
    every * m
}

/// Whether a statistic is computed online (else from the statistics buffer).
fn is_online(s: Statistic) -> bool {
    !matches!(s, Statistic::SettlingTime | Statistic::ZeroCrossings | Statistic::DampingRatio)
}

/// Running statistics of one signal over one window.
#[derive(Clone, Copy, Debug)]
struct Running {
    n: usize,
    finite: bool,
    sum: f64,
    sum_sq: f64,
    peak_abs: f64,
    max: f64,
    min: f64,
    last: f64,
}

impl Running {
    fn new() -> Running {
        // The starting values of the batch statistics' folds (`Sum` starts at −0.0).
        Running {
            n: 0,
            finite: true,
            sum: -0.0,
            sum_sq: -0.0,
            peak_abs: 0.0,
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
            last: f64::NAN,
        }
    }

    fn add(&mut self, v: f64) {
        self.n += 1;
        self.finite &= v.is_finite();
        self.sum += v;
        self.sum_sq += v * v;
        self.peak_abs = self.peak_abs.max(v.abs());
        self.max = self.max.max(v);
        self.min = self.min.min(v);
        self.last = v;
    }

    /// As [`metrics::evaluate`]: None for an empty window, a non-finite sample or value.
    fn value(&self, s: Statistic) -> Option<f64> {
        if self.n == 0 || !self.finite {
            return None;
        }
        let n = self.n as f64;
        let v = match s {
            Statistic::PeakAbs => self.peak_abs,
            Statistic::Rms => (self.sum_sq / n).sqrt(),
            Statistic::Max => self.max,
            Statistic::Min => self.min,
            Statistic::Mean => self.sum / n,
            Statistic::Final => self.last,
            Statistic::PeakToPeak => self.max - self.min,
            Statistic::SettlingTime | Statistic::ZeroCrossings | Statistic::DampingRatio => return None,
        };
        v.is_finite().then_some(v)
    }
}

/// What a finished run kept.
#[derive(Debug)]
pub struct Recorded {
    /// Every signal, decimated to at most [`TRACE_ROWS`] (+1) rows.
    pub trace: Trace,
    /// The wanted metrics that have a value, by name.
    pub metrics: BTreeMap<String, f64>,
    /// The golden's traces: (signal, samples every `golden_every` ticks).
    pub golden_traces: Vec<(String, Vec<f64>)>,
    /// Ticks between two golden samples.
    pub golden_every: usize,
    /// The spooled MCAP log, when one was wanted.
    pub log: Option<Log>,
}

/// A run being recorded (see the module doc).
pub struct Recording {
    phases: Phases,
    /// (signal column, window index) of each running statistic.
    running_of: Vec<(usize, usize)>,
    running: Vec<Running>,
    /// (metric name, running index, statistic).
    online: Vec<(String, usize, Statistic)>,
    /// Metrics evaluated from the statistics buffer at the end.
    buffered: Vec<Metric>,
    stat: Trace,
    stat_cols: Vec<usize>,
    stat_row: Vec<f64>,
    inside: Vec<bool>,
    trace: Trace,
    golden: Vec<(String, usize, Vec<f64>)>,
    golden_every: usize,
    spool: Option<Spool>,
    tick: usize,
}

impl Recording {
    /// Record `signals` over a run of `ticks` + 1 samples, evaluating
    /// `wanted` (metrics of unknown signals or phases get no value) and
    /// keeping the golden traces of `golden_signals`; `log`: (ticks between
    /// two full rows, links) of the MCAP spool.
    pub fn new(
        signals: &[Signal],
        phases: &Phases,
        wanted: &[Metric],
        golden_signals: &[String],
        ticks: usize,
        period: f64,
        log: Option<(usize, usize)>,
    ) -> Result<Recording, String> {
        let names: Vec<String> = signals.iter().map(|s| s.name.clone()).collect();
        let column = |name: &str| names.iter().position(|n| n == name);
        let (mut running_of, mut online, mut buffered) = (Vec::new(), Vec::new(), Vec::new());
        let mut stat_cols: Vec<usize> = Vec::new();
        for m in wanted {
            let Some(c) = column(&m.signal) else { continue };
            if !is_online(m.statistic) {
                if !stat_cols.contains(&c) {
                    stat_cols.push(c);
                }
                buffered.push(m.clone());
                continue;
            }
            let Some(w) = phases.windows.iter().position(|w| w.name == m.phase) else { continue };
            let i = running_of.iter().position(|&x| x == (c, w)).unwrap_or_else(|| {
                running_of.push((c, w));
                running_of.len() - 1
            });
            online.push((m.name(), i, m.statistic));
        }
        let golden_every = golden_every(period, ticks);
        let golden = golden_signals
            .iter()
            .filter_map(|g| column(g).map(|c| (g.clone(), c, Vec::with_capacity(ticks / golden_every + 1))))
            .collect();
        let spool = match log {
            Some((every, links)) => {
                let base = signals.iter().enumerate().filter(|(_, s)| s.kind.channel() == Channel::Base);
                Some(Spool::new(names.len(), base.map(|(i, _)| i).collect(), every, links)?)
            }
            None => None,
        };
        let stat_names = stat_cols.iter().map(|&c| names[c].clone()).collect();
        Ok(Recording {
            phases: phases.clone(),
            running: vec![Running::new(); running_of.len()],
            running_of,
            online,
            buffered,
            stat: Trace::bounded(stat_names, ticks + 1, STAT_ROWS),
            stat_row: vec![0.0; stat_cols.len()],
            stat_cols,
            inside: vec![false; phases.windows.len()],
            trace: Trace::bounded(names, ticks + 1, TRACE_ROWS),
            golden,
            golden_every,
            spool,
            tick: 0,
        })
    }

    /// One tick's row (every signal, in layout order); `last`: the run's final tick.
    pub fn sample(&mut self, t: f64, row: &[f64], last: bool) -> Result<(), String> {
        for (inside, w) in self.inside.iter_mut().zip(&self.phases.windows) {
            *inside = w.contains(t);
        }
        for (r, &(c, w)) in self.running.iter_mut().zip(&self.running_of) {
            if self.inside[w] {
                r.add(row[c]);
            }
        }
        for (v, &c) in self.stat_row.iter_mut().zip(&self.stat_cols) {
            *v = row[c];
        }
        if last {
            self.stat.offer_last(t, &self.stat_row);
            self.trace.offer_last(t, row);
        } else {
            self.stat.offer(t, &self.stat_row);
            self.trace.offer(t, row);
        }
        if self.tick.is_multiple_of(self.golden_every) {
            for (_, c, v) in &mut self.golden {
                v.push(row[*c]);
            }
        }
        if let Some(s) = &mut self.spool {
            s.row(t, row)?;
        }
        self.tick += 1;
        Ok(())
    }

    /// One link-pose sample (to the log only).
    pub fn poses(&mut self, p: &PoseSample) -> Result<(), String> {
        match &mut self.spool {
            Some(s) => s.pose(p),
            None => Ok(()),
        }
    }

    /// The run's metrics, traces and log.
    pub fn finish(self) -> Result<Recorded, String> {
        let mut metrics: BTreeMap<String, f64> = BTreeMap::new();
        for (name, i, s) in &self.online {
            if let Some(v) = self.running[*i].value(*s) {
                metrics.insert(name.clone(), v);
            }
        }
        for m in &self.buffered {
            if let Some(v) = metrics::evaluate(&self.stat, &self.phases, m) {
                metrics.insert(m.name(), v);
            }
        }
        Ok(Recorded {
            trace: self.trace,
            metrics,
            golden_traces: self.golden.into_iter().map(|(n, _, v)| (n, v)).collect(),
            golden_every: self.golden_every,
            log: self.spool.map(Spool::finish).transpose()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::Window;

    #[test]
    fn golden_traces_have_a_fixed_size() {
        assert_eq!(golden_every(1e-3, 1500), 10, "10 ms at 1 kHz");
        assert_eq!(golden_every(1e-3, 20_000), 10, "20 s still every 10 ms: 2001 samples");
        for ticks in [20_480, 60_000, 600_000, 2_400_000] {
            let e = golden_every(1e-3, ticks);
            assert_eq!(e % 10, 0, "a whole multiple of 10 ms");
            assert!(ticks / e < GOLDEN_SAMPLES, "{ticks}: every {e}");
            assert!(ticks / (e - 10) + 1 > GOLDEN_SAMPLES, "{ticks}: every {e} is the finest that fits");
        }
    }

    #[test]
    fn a_bounded_trace_stays_bounded_and_evenly_spaced() {
        let mut tr = Trace::bounded(vec!["x".into()], 100_000, 64);
        let n = 100_001;
        for k in 0..n {
            let v = k as f64;
            if k + 1 == n {
                tr.offer_last(v, &[v]);
            } else {
                tr.offer(v, &[v]);
            }
        }
        assert!(tr.len() <= 65, "{}", tr.len());
        assert!(tr.len() > 32);
        let s = tr.stride as f64;
        for (i, &t) in tr.t[..tr.len() - 1].iter().enumerate() {
            assert_eq!(t, i as f64 * s);
        }
        assert_eq!(tr.t.last(), Some(&100_000.0), "the last sample is kept");
        assert_eq!(tr.columns[0], tr.t);
    }

    /// The online statistics equal the batch ones on the whole trace, bit for
    /// bit, in half-open and closed windows, with a NaN in one window only.
    #[test]
    fn online_statistics_equal_the_batch_ones() {
        let names = ["a".to_string(), "b".to_string()];
        let duration = 2.0;
        let phases = Phases {
            windows: vec![
                Window::new("all", 0.0, duration, duration),
                Window::new("early", 0.0, 0.7, duration),
                Window::new("late", 0.7, duration, duration),
            ],
            motion_end: 0.9,
        };
        let mut wanted = Vec::new();
        for s in &names {
            for st in Statistic::ALL {
                for ph in ["all", "early", "late"] {
                    if st.takes_phase() || ph == "all" {
                        wanted.push(Metric { signal: s.clone(), statistic: st, phase: ph.into() });
                    }
                }
            }
        }
        let sig = |name: &str| Signal {
            name: name.into(),
            kind: crate::trace::SignalKind::SigmaMin,
            index: 0,
            of: String::new(),
        };
        let signals = vec![sig("a"), sig("b")];
        let ticks = 2000;
        let mut rec = Recording::new(&signals, &phases, &wanted, &["a".into()], ticks, 1e-3, None).unwrap();
        let mut full = Trace::new(names.to_vec(), ticks + 1);
        for k in 0..=ticks {
            let t = k as f64 * 1e-3;
            let a = (-1.5 * t).exp() * (9.0 * t).sin() + 0.1;
            let b = if k == 1500 { f64::NAN } else { t * t - 1.0 / 3.0 };
            rec.sample(t, &[a, b], k == ticks).unwrap();
            full.push(t, &[a, b]);
        }
        let got = rec.finish().unwrap();
        let mut compared = 0;
        for m in &wanted {
            let batch = metrics::evaluate(&full, &phases, m);
            assert_eq!(got.metrics.get(&m.name()).map(|v| v.to_bits()), batch.map(f64::to_bits), "{}", m.name());
            compared += usize::from(batch.is_some());
        }
        // b has a NaN in `late` and `all`: its statistics there have no value, `early` ones do.
        assert!(got.metrics.contains_key("b.rms.early") && !got.metrics.contains_key("b.rms.late"));
        assert!(compared > 30, "{compared}");
        assert_eq!(got.golden_every, 10);
        assert_eq!(got.golden_traces[0].1.len(), 201);
        assert!(got.trace.bitwise_eq(&full), "2001 rows fit the plotted trace: kept whole");
    }
}
