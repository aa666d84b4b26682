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

/// The heading of a bench's ratios, with the CPU they were measured on (the
/// ratios differ between microarchitectures: README, "The speed ratios").
pub fn print_ratios_heading(what: &str) {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |key: &str| {
        info.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim() == key).then(|| v.trim().to_string())
        })
    };
    let cpu = match (field("model name"), field("cpu family"), field("model")) {
        (Some(name), Some(family), Some(model)) => format!("{name}, family {family} model {model}"),
        (Some(name), ..) => name,
        _ => "unknown".into(),
    };
    println!("\n{what} (CPU: {cpu}):");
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

/// Rounds of [`print_paired_ratio`] (after one for warm-up).
const ROUNDS: usize = 300;
/// Thread CPU time one batch of calls aims at.
const BATCH: Duration = Duration::from_micros(500);

/// The mean time (ns) of one call over a batch of `iters` calls.
fn batch_ns(f: &mut dyn FnMut(), iters: usize) -> f64 {
    let t0 = thread_time();
    for _ in 0..iters {
        f();
    }
    (thread_time() - t0).as_nanos() as f64 / iters as f64
}

/// `name = num / (den₁ + den₂ + …)` measured paired: [`ROUNDS`] rounds,
/// each timing one batch of calls of the numerator and then one of each
/// denominator (about 0.5 ms each, thread CPU), so that the speed of a
/// shared host, which drifts over the seconds between criterion's
/// benchmarks of one run, is nearly the same for the parts of each
/// round's ratio. Prints the median of the rounds' ratios with its
/// quartiles, and the medians of each part's per-call time beside it.
pub fn print_paired_ratio(name: &str, num: (&str, &mut dyn FnMut()), den: &mut [(&str, &mut dyn FnMut())]) {
    let (num_name, num) = num;
    // Batch sizes from one short calibration of each call.
    let iters = |f: &mut dyn FnMut()| ((BATCH.as_nanos() as f64 / batch_ns(f, 200)).ceil() as usize).max(1);
    let n_iters = iters(num);
    let d_iters: Vec<usize> = den.iter_mut().map(|(_, f)| iters(*f)).collect();
    let mut round = || {
        let n = batch_ns(num, n_iters);
        let d: Vec<f64> = den.iter_mut().zip(&d_iters).map(|((_, f), &it)| batch_ns(*f, it)).collect();
        (n, d)
    };
    round();
    let rounds: Vec<(f64, Vec<f64>)> = (0..ROUNDS).map(|_| round()).collect();
    let mut ratios: Vec<f64> = rounds.iter().map(|(n, d)| n / d.iter().sum::<f64>()).collect();
    ratios.sort_by(f64::total_cmp);
    let q = |p: f64| ratios[((ratios.len() - 1) as f64 * p).round() as usize];
    let n_us = median(&rounds.iter().map(|r| r.0).collect::<Vec<_>>()) / 1e3;
    let parts: Vec<String> = den
        .iter()
        .enumerate()
        .map(|(k, (name, _))| format!("{name} {:.2}", median(&rounds.iter().map(|r| r.1[k]).collect::<Vec<_>>()) / 1e3))
        .collect();
    println!(
        "{name}, paired: {:.2} (quartiles {:.2}-{:.2}, {ROUNDS} rounds; {num_name} {n_us:.2} µs / ({}) µs, thread CPU medians)",
        q(0.5),
        q(0.25),
        q(0.75),
        parts.join(" + ")
    );
}
