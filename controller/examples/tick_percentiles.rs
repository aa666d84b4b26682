//! The tick bench's calls timed one by one, for ratios that a shared host
//! moves less: `cargo run --release -p rns-controller --example
//! tick_percentiles [ticks]`. Along the bench's 3 kHz path, in rounds of 64
//! calls of each kind in turn (the constant-Kd tick, the same tick with its
//! predicted base reaction, the double-diagonalised tick, the dynamics
//! alone), every call is timed by the time-stamp counter (x86_64; elsewhere
//! the monotonic clock, in ns) and the first four of each batch are
//! dropped (the others' data has left the cache). Prints the 10th, 25th and
//! 50th percentiles of each kind and the ratios at each: a call
//! that the host interrupts lands in the upper tail, so the lower
//! percentiles move little from run to run (±1 % where the bench's paired
//! medians move ±5 %). A cross-check of `cargo bench --bench tick`, which
//! states the targets.

mod common;

use rns_controller::control::{KdFrom, KdPolicy, Measured, Reference};
use std::hint::black_box;

/// The time-stamp counter (cycles at its fixed rate), or ns elsewhere.
fn now() -> u64 {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: RDTSC is on every x86_64 CPU.
    return unsafe { core::arch::x86_64::_rdtsc() };
    #[cfg(not(target_arch = "x86_64"))]
    {
        use std::sync::OnceLock;
        static T0: OnceLock<std::time::Instant> = OnceLock::new();
        T0.get_or_init(std::time::Instant::now).elapsed().as_nanos() as u64
    }
}

const KINDS: [&str; 4] = ["constant", "constant + prediction", "double diag", "dynamics only"];
const BATCH: usize = 64;
/// Calls of each batch not counted (warming the caches to this call's data).
const SKIP: usize = 4;

fn main() {
    let ticks: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(300_000);
    let (m, q0) = common::justin();
    let (nb, na) = (m.nb(), q0.len());
    let constant = || KdPolicy::Constant { kd: vec![20.0; na] };
    let mut ctl = [
        common::controller(&m, constant()),
        common::controller(&m, constant()),
        common::controller(&m, KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled }),
    ];
    let mut d = rns_controller::Data::new(&m);
    let mut ind = rns_controller::IndependentData::new(&m);
    let (base, qd_r, qdd_r) = (common::BASE, common::QD_R, common::QDD_R);
    const N: usize = common::N;
    let states: Vec<_> = (0..N).map(|i| common::state(&q0, i)).collect();
    let mut times: Vec<Vec<u64>> = vec![Vec::with_capacity(ticks); KINDS.len()];
    let (mut qi, mut qdi) = (vec![0.0; nb + na], vec![0.0; nb + na]);
    let mut sink = 0.0;
    for round in 0..ticks.div_ceil(BATCH) {
        for (kind, times) in times.iter_mut().enumerate() {
            for b in 0..BATCH {
                let i = round * BATCH + b;
                let (q, qd, q_r) = &states[i % N];
                let t = (i % N) as f64 / 3000.0;
                let meas = Measured { q, qd, base_q: &base, base_qd: &base };
                let r = Reference { q_r, qd_r: &qd_r, qdd_r: &qdd_r };
                let t0 = now();
                match kind {
                    0 | 2 => sink += ctl[kind].tick(t, black_box(&meas), &r).unwrap().tau[0],
                    1 => {
                        sink += ctl[1].tick(t, black_box(&meas), &r).unwrap().tau[0];
                        sink += ctl[1].predict_base_reaction().unwrap().diagnostics.predicted_base_reaction[0];
                    }
                    _ => {
                        qi[..nb].copy_from_slice(&base);
                        qdi[..nb].copy_from_slice(&base);
                        qi[nb..].copy_from_slice(q);
                        qdi[nb..].copy_from_slice(qd);
                        rns_controller::coupling::dynamics_independent(
                            &m,
                            &mut d,
                            &mut ind,
                            black_box(&qi),
                            &qdi,
                            &qdi,
                        );
                        sink += ind.c[0];
                    }
                }
                let dt = now() - t0;
                // The first pass over the path warms the double diagonalisation.
                if i >= N && b >= SKIP {
                    times.push(dt);
                }
            }
        }
    }
    assert!(sink.is_finite());
    let percentiles = [10, 25, 50];
    let at: Vec<Vec<f64>> = times
        .iter_mut()
        .map(|v| {
            v.sort_unstable();
            percentiles.iter().map(|&p| v[(v.len() - 1) * p / 100] as f64).collect()
        })
        .collect();
    let unit = if cfg!(target_arch = "x86_64") { "TSC cycles" } else { "ns" };
    println!("per call, {unit} (p10 / p25 / p50), {} calls of each:", times[0].len());
    for (name, p) in KINDS.iter().zip(&at) {
        println!("  {name:>22}: {:7.0} {:7.0} {:7.0}", p[0], p[1], p[2]);
    }
    for (k, p) in percentiles.iter().enumerate() {
        println!(
            "p{p}: constant / dynamics only {:.3}, constant + prediction / dynamics only {:.3}, DD / constant {:.3}",
            at[0][k] / at[3][k],
            at[1][k] / at[3][k],
            at[2][k] / at[0][k]
        );
    }
}
