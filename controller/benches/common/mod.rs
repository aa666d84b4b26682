//! What the controller's benches share: the thread's CPU time as the clock,
//! and a record of every sample so that a bench can print medians and
//! ratios measured within one run.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::Duration;

/// Per-iteration times (ns) of every sample, by benchmark name.
static SAMPLES_NS: Mutex<BTreeMap<String, Vec<f64>>> = Mutex::new(BTreeMap::new());

/// This thread's CPU time: on a shared machine a wall-clock sample that the
/// scheduler interrupts counts the other process's time too, and with a
/// few engineers compiling every sample is interrupted. (Wall clock where
/// the POSIX clock is not available.)
#[cfg(unix)]
pub fn thread_time() -> Duration {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    extern "C" {
        fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
    }
    // CLOCK_THREAD_CPUTIME_ID on Linux (3) and macOS (16).
    const CLOCK: i32 = if cfg!(target_os = "macos") { 16 } else { 3 };
    let mut t = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through the valid pointer.
    let r = unsafe { clock_gettime(CLOCK, &mut t) };
    assert_eq!(r, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

#[cfg(not(unix))]
pub fn thread_time() -> Duration {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed()
}

/// Time `f` as criterion asks (`iter_custom`, thread CPU time) and record
/// each sample's mean under `key`.
pub fn timed(key: impl Into<String>, mut f: impl FnMut()) -> impl FnMut(u64) -> Duration {
    let key = key.into();
    move |iters| {
        let t0 = thread_time();
        for _ in 0..iters {
            f();
        }
        let dt = thread_time() - t0;
        SAMPLES_NS.lock().unwrap().entry(key.clone()).or_default().push(dt.as_nanos() as f64 / iters as f64);
        dt
    }
}

pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

/// The median (µs) of the last `samples` recorded samples of `key`
/// (criterion's measurement phase comes last), or None if it did not run.
pub fn median_us(key: &str, samples: usize) -> Option<f64> {
    let all = SAMPLES_NS.lock().unwrap();
    let v = all.get(key)?;
    Some(median(&v[v.len().saturating_sub(samples)..]) / 1e3)
}

/// Print `name = num / (den₁ + den₂ + …)` with the medians beside it, for
/// the benchmarks of this run (skipped when a filter left one out).
pub fn print_ratio(name: &str, num: &str, den: &[&str], samples: usize) {
    let Some(n) = median_us(num, samples) else { return };
    let mut d = 0.0;
    for k in den {
        let Some(x) = median_us(k, samples) else { return };
        d += x;
    }
    let parts: Vec<String> = den.iter().map(|k| format!("{k} {:.2}", median_us(k, samples).unwrap())).collect();
    println!("{name}: {:.2}  ({num} {n:.2} µs / ({}) µs, thread CPU medians)", n / d, parts.join(" + "));
}
