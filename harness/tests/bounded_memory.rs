//! A run's memory does not grow with its duration (issue 14): what a run
//! keeps in memory is the same size for a 40 s run as for a 4 s one, the
//! golden's traces have a fixed size, the metrics (online and buffered) are
//! still evaluated, and the MCAP log, spooled to disk, holds every tick.
//! The peak resident memory of a Justin run is measured by `cargo xtask run`
//! (it prints it; the figures are in the issue note and docs/spec-format.md).

use std::path::Path;

use rns_controller::control::Registry;
use rns_harness::overrides::Set;
use rns_harness::record::LogOptions;
use rns_harness::runner::{self, Run, Watch};
use rns_harness::stream::{GOLDEN_SAMPLES, TRACE_ROWS};

fn run(duration: f64) -> Run {
    let sets: Vec<Set> = [
        format!("scenario.duration={duration}"),
        "controller.modes=[\"rns\"]".to_string(),
        "criteria=[]".to_string(),
        "plant.dt=1e-3".to_string(),
    ]
    .iter()
    .map(|s| Set::parse(s).unwrap())
    .collect();
    let sc = rns_harness::validate::load(Path::new("../specs/planar2-reactionless.toml"), &sets).unwrap().remove(0);
    let watch = Watch { log: Some(LogOptions::default()), ..Watch::quiet() };
    runner::run_mode_watched(&sc, "rns", &Registry::builtin(), &watch)
}

/// Everything a finished run holds in memory, in f64 values.
fn held(r: &Run) -> usize {
    let tr = r.trace.as_ref().unwrap();
    tr.t.len() * (1 + tr.columns.len()) + r.golden_traces.iter().map(|(_, v)| v.len()).sum::<usize>()
}

#[test]
fn what_a_run_keeps_does_not_grow_with_its_duration() {
    let (short, long) = (run(4.0), run(40.0));
    for (r, ticks) in [(&short, 4_001), (&long, 40_001)] {
        let tr = r.trace.as_ref().unwrap_or_else(|e| panic!("{e}"));
        assert!(tr.len() <= TRACE_ROWS + 1, "{} rows", tr.len());
        let end = tr.t.last().copied().unwrap();
        assert!((end - (ticks - 1) as f64 * 1e-3).abs() < 1e-9, "the trace ends at {end} s");
        for (s, v) in &r.golden_traces {
            assert!(v.len() <= GOLDEN_SAMPLES, "{s}: {} samples", v.len());
        }
        // The log holds every tick, on disk.
        assert_eq!(r.log.as_ref().unwrap().ticks, ticks);
        // Online and buffered metrics both have values.
        for m in ["base_torque.peak_abs.all", "base_torque.rms.settling", "base_torque.settling_time"] {
            assert!(r.metrics.get(m).is_some_and(|v| v.is_finite()), "{m}: {:?}", r.metrics.get(m));
        }
    }
    // Ten times the duration: the short run already fills the plotted trace,
    // so the long one holds at most as much (one trace of 2048 samples vs 401).
    let (a, b) = (held(&short) as f64, held(&long) as f64);
    assert!(b <= 1.05 * a, "the 40 s run holds {b} values, the 4 s run {a}");
    // The golden's traces: every 10 ms up to 2048 samples, then coarser.
    assert_eq!(short.golden_every, 10);
    assert_eq!(long.golden_every, 20);
    // The statistics of the whole run still see its end: the last value is the run's.
    let last = |r: &Run| *r.trace.as_ref().unwrap().signal("base_torque").unwrap().last().unwrap();
    assert_eq!(long.metrics["base_torque.final.all"].to_bits(), last(&long).to_bits());
}
