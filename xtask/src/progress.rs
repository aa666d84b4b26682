//! Progress of a verify run: a bar on a terminal, one line per run otherwise.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};

use rns_harness::runner::Run;

pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: AtomicUsize,
    quiet: bool,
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
        Progress { bar, total, done: 0.into(), quiet }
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
