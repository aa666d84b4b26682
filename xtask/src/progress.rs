//! Progress of a verify run: a bar on a terminal, lines otherwise.
//!
//! Finished runs: the bar counts them; without a terminal one line each.
//! Running ones (from the runner's progress callback, every few hundred
//! ticks): on a terminal the bar's message shows the latest run's simulated
//! time and speed; without one (CI), a run that is still going after
//! [`LINE_EVERY_S`] of wall-clock time prints a line every [`LINE_EVERY_S`],
//! so a long run is never silent and a short one adds nothing.

use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use rns_harness::runner::{self, Run};

/// Seconds of wall-clock time between two progress lines of one run (no terminal).
pub const LINE_EVERY_S: f64 = 10.0;

pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: AtomicUsize,
    quiet: bool,
    /// Per running run (`scenario mode`): how many lines it has printed.
    lines: Mutex<HashMap<String, u64>>,
}

/// `name mode: t = 12.3 of 600 s simulated, 4.1 s/s, 143 s to go`.
pub fn line(p: &runner::Progress) -> String {
    let speed = if p.wall_s > 0.0 { p.t / p.wall_s } else { 0.0 };
    let left = if speed > 0.0 { format!(", {:.0} s to go", (p.duration - p.t) / speed) } else { String::new() };
    format!("{} {}: t = {:.1} of {} s simulated, {speed:.2} simulated s/s{left}", p.scenario, p.mode, p.t, p.duration)
}

/// The number of the line due at `wall_s` when `printed` lines are out, if one is due.
pub fn line_due(printed: u64, wall_s: f64) -> Option<u64> {
    let n = (wall_s / LINE_EVERY_S).floor() as u64;
    (n > printed).then_some(n)
}

impl Progress {
    pub fn new(total: usize, quiet: bool) -> Progress {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} runs {elapsed} {msg}") {
                b.set_style(style);
            }
            b
        });
        Progress { bar, total, done: 0.into(), quiet, lines: Mutex::new(HashMap::new()) }
    }

    /// A run is under way.
    pub fn running(&self, p: &runner::Progress) {
        if self.quiet {
            return;
        }
        match &self.bar {
            Some(b) => b.set_message(line(p)),
            None => {
                let key = format!("{} {}", p.scenario, p.mode);
                let mut lines = self.lines.lock().unwrap_or_else(|e| e.into_inner());
                let printed = lines.entry(key).or_insert(0);
                if let Some(n) = line_due(*printed, p.wall_s) {
                    *printed = n;
                    eprintln!("[running] {}", line(p));
                }
            }
        }
    }

    /// One run finished.
    pub fn finish_one(&self, name: &str, run: &Run) {
        let n = self.done.fetch_add(1, Ordering::SeqCst) + 1;
        match &self.bar {
            Some(b) => {
                b.set_message(format!("{name} {}", run.mode));
                b.inc(1);
            }
            None if !self.quiet => {
                let status = match &run.trace {
                    Ok(_) => "ok".to_string(),
                    Err(e) => format!("ERROR {e}"),
                };
                eprintln!("[{n}/{}] {name} {} {status} ({:.2} s)", self.total, run.mode, run.wall_s)
            }
            None => {}
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_every_ten_seconds_of_a_long_run_none_for_a_short_one() {
        assert_eq!(line_due(0, 3.0), None, "a short run prints no progress line");
        assert_eq!(line_due(0, 10.5), Some(1));
        assert_eq!(line_due(1, 19.9), None);
        assert_eq!(line_due(1, 31.0), Some(3), "a late report prints once, not for each missed period");
        let p = runner::Progress { scenario: "s", mode: "rns", t: 20.0, duration: 600.0, wall_s: 5.0 };
        assert_eq!(line(&p), "s rns: t = 20.0 of 600 s simulated, 4.00 simulated s/s, 145 s to go");
    }
}
