//! One full control tick on the Justin model: H, c, g, the Gram-eigen SVD of
//! the 2×10 H_bc, the law and its diagnostics, with constant and with
//! double-diagonalised Kd; and the constant-Kd tick followed by its
//! predicted base reaction (`_predicted`: what the harness runs every tick;
//! a real-time loop asks for it only when it logs). The measured state moves along a 3 kHz
//! trajectory (a new state every iteration), so the warm start of the
//! double diagonalisation sees realistic tick-to-tick changes; the `cold`
//! case resets it every tick. Times are the thread's CPU time; at the end
//! the bench prints the ratios from this one run's medians, and
//! again measured paired ([`common::print_paired_ratio`]).

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use rns_controller::control::{Controller, ControllerConfig, KdFrom, KdPolicy, Measured, Reference};
use rns_controller::Model;
use std::hint::black_box;
use std::time::Duration;

const N: usize = 3000;
/// Samples per benchmark (the ratios use the medians of these).
const SAMPLES: usize = 200;

struct States {
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    q_r: Vec<Vec<f64>>,
}

fn setup(mode: &str, kd: KdPolicy) -> (Controller, States) {
    let m = Model::load(format!("{}/../models/justin.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let nb = m.nb();
    let q0: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    let na = q0.len();
    let cfg = ControllerConfig {
        law: mode.into(),
        driven: vec!["right_arm".into()],
        compensating: vec!["torso".into(), "left_arm".into()],
        kp: vec![300.0; na],
        kd,
        ..Default::default()
    };
    let ctl = Controller::new(m, cfg).unwrap();
    let h = 1.0 / 3000.0;
    let mut s = States { q: Vec::new(), qd: Vec::new(), q_r: Vec::new() };
    for i in 0..N {
        let t = i as f64 * h;
        s.q.push((0..na).map(|k| q0[k] + 0.3 * (2.0 * t + 0.3 * k as f64).sin()).collect());
        s.qd.push((0..na).map(|k| 0.6 * (2.0 * t + 0.3 * k as f64).cos()).collect());
        s.q_r.push((3..10).map(|k| q0[k] + 0.3 * (2.0 * t).sin()).collect());
    }
    (ctl, s)
}

/// One tick per call along the 3 kHz path (a new state every call); `cold`
/// resets the double diagonalisation's warm start first; `predict` asks for
/// the predicted base reaction after it, as the harness does on every tick.
fn tick_call(mode: &str, kd: KdPolicy, cold: bool, predict: bool) -> impl FnMut() {
    let (mut ctl, s) = setup(mode, kd);
    let base = [1e-4, -2e-4];
    let qd_r = [0.5; 7];
    let qdd_r = [3.0; 7];
    let mut i = 0;
    move || {
        i = (i + 1) % N;
        let meas = Measured { q: &s.q[i], qd: &s.qd[i], base_q: &base, base_qd: &base };
        if cold {
            ctl.reset(&meas);
        }
        let r = Reference { q_r: &s.q_r[i], qd_r: &qd_r, qdd_r: &qdd_r };
        black_box(ctl.tick(i as f64, black_box(&meas), &r).unwrap().tau[0]);
        if predict {
            black_box(ctl.predict_base_reaction().unwrap().diagnostics.predicted_base_reaction[0]);
        }
    }
}

/// For scale: the model dynamics alone (H, c, g), which every tick needs,
/// at the same states as the ticks: their measured base deflection and
/// rate, and the joints of sample i.
fn dynamics_call() -> impl FnMut() {
    let (ctl, s) = setup("rns", KdPolicy::Constant { kd: vec![20.0; 17] });
    let m = ctl.model().clone();
    let mut d = rns_controller::Data::new(&m);
    let mut ind = rns_controller::IndependentData::new(&m);
    let mut i = 0;
    let base = [1e-4, -2e-4];
    move || {
        i = (i + 1) % N;
        let mut q = [0.0; 19];
        let mut qd = [0.0; 19];
        q[..2].copy_from_slice(&base);
        qd[..2].copy_from_slice(&base);
        q[2..].copy_from_slice(&s.q[i]);
        qd[2..].copy_from_slice(&s.qd[i]);
        rns_controller::coupling::dynamics_independent(&m, &mut d, &mut ind, black_box(&q), &qd, &qd);
        black_box(ind.c[0]);
    }
}

fn dd() -> KdPolicy {
    KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("tick");
    g.sample_size(SAMPLES).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    let cases = [
        ("justin_rns_constant_kd", "rns", KdPolicy::Constant { kd: vec![20.0; 17] }, false, false),
        ("justin_rns_constant_kd_predicted", "rns", KdPolicy::Constant { kd: vec![20.0; 17] }, false, true),
        ("justin_rns_double_diag", "rns", dd(), false, false),
        ("justin_rns_double_diag_cold", "rns", dd(), true, false),
        ("justin_rns_feedback_double_diag", "rns_feedback", dd(), false, false),
        ("justin_rns_return_double_diag", "rns_return", dd(), false, false),
    ];
    for (name, mode, kd, cold, predict) in cases {
        let mut call = tick_call(mode, kd, cold, predict);
        g.bench_function(name, |b| b.iter_custom(common::timed(name, &mut call)));
    }
    let mut call = dynamics_call();
    g.bench_function("justin_dynamics_independent_only", |b| {
        b.iter_custom(common::timed("justin_dynamics_independent_only", &mut call))
    });
    g.finish();
    common::print_ratios_heading("ratios of this run (issue 9 targets: <= 2 and <= 1.3)");
    common::print_ratio("DD tick / constant tick", "justin_rns_double_diag", &["justin_rns_constant_kd"], SAMPLES);
    common::print_ratio(
        "constant tick / dynamics only",
        "justin_rns_constant_kd",
        &["justin_dynamics_independent_only"],
        SAMPLES,
    );
    common::print_ratio(
        "constant tick with its predicted base reaction / dynamics only",
        "justin_rns_constant_kd_predicted",
        &["justin_dynamics_independent_only"],
        SAMPLES,
    );
    // The same ratios with each round's parts timed back to back (fresh
    // controllers, warmed up by the first round).
    let constant_kd = || KdPolicy::Constant { kd: vec![20.0; 17] };
    let (mut constant, mut predicted, mut warm) = (
        tick_call("rns", constant_kd(), false, false),
        tick_call("rns", constant_kd(), false, true),
        tick_call("rns", dd(), false, false),
    );
    let mut dynamics = dynamics_call();
    common::print_paired_ratio(
        "DD tick / constant tick",
        ("justin_rns_double_diag", &mut warm),
        &mut [("justin_rns_constant_kd", &mut constant)],
    );
    common::print_paired_ratio(
        "constant tick / dynamics only",
        ("justin_rns_constant_kd", &mut constant),
        &mut [("justin_dynamics_independent_only", &mut dynamics)],
    );
    common::print_paired_ratio(
        "constant tick with its predicted base reaction / dynamics only",
        ("justin_rns_constant_kd_predicted", &mut predicted),
        &mut [("justin_dynamics_independent_only", &mut dynamics)],
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
