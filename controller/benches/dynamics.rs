//! criterion benchmarks of the rigid-body algorithms on the Justin model
//! (20 full coordinates). `cargo bench -p rns-controller --bench dynamics`.
//! Times are the thread's CPU time; at the end the bench prints the fused
//! call's ratio to the two passes it fuses, from this one run's medians,
//! and again measured paired (`common::print_paired_ratio`).

#![allow(non_snake_case)]

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use rns_controller::ltl_tree::TreeLtl;
use rns_controller::{
    coupling, crba, forward_dynamics, gravity, kinematics, ltl, rnea, velocity_term, Data, IndependentData, Model,
};
use std::hint::black_box;
use std::time::Duration;

/// Samples per benchmark (the ratio uses the medians of these).
const SAMPLES: usize = 200;

fn bench(c: &mut Criterion) {
    let m = Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/justin.toml")).unwrap();
    let mut d = Data::new(&m);
    let mut ind = IndependentData::new(&m);
    let (n, k) = (m.nq_full(), m.nq());
    let q = DVector::from_fn(n, |i, _| 0.3 * ((i as f64) * 0.7).sin());
    let qd = DVector::from_fn(n, |i, _| 0.5 * ((i as f64) * 1.1).cos());
    let qdd = DVector::from_fn(n, |i, _| ((i as f64) * 0.3).sin());
    let qi = DVector::from_fn(k, |i, _| 0.3 * ((i as f64) * 0.7).sin());
    let qdi = DVector::from_fn(k, |i, _| 0.5 * ((i as f64) * 1.1).cos());
    let mut g = c.benchmark_group("justin");
    g.sample_size(SAMPLES).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    // (name, call): each call is one benchmark, timed on the thread's CPU clock.
    macro_rules! bench {
        ($name:expr, $call:expr) => {
            g.bench_function($name, |b| {
                b.iter_custom(common::timed($name, || {
                    $call;
                }))
            });
        };
    }
    bench!("forward_kinematics", kinematics::forward_kinematics(&m, &mut d, black_box(q.as_slice())));
    bench!("crba", crba::crba(&m, &mut d, black_box(q.as_slice())));
    bench!(
        "rnea",
        rnea::rnea(&m, &mut d, black_box(q.as_slice()), black_box(qd.as_slice()), black_box(qdd.as_slice()))
    );
    bench!("gravity", gravity::gravity(&m, &mut d, black_box(q.as_slice())));
    bench!(
        "velocity_term",
        velocity_term::velocity_term(&m, &mut d, black_box(q.as_slice()), qd.as_slice(), qdd.as_slice())
    );
    bench!(
        "forward_dynamics",
        forward_dynamics::forward_dynamics(&m, &mut d, black_box(q.as_slice()), qd.as_slice(), qdd.as_slice()).unwrap()
    );
    bench!(
        "dynamics_independent",
        coupling::dynamics_independent(&m, &mut d, &mut ind, black_box(qi.as_slice()), qdi.as_slice(), qdi.as_slice())
    );
    // The constant-Kd tick's diagnostic: the trailing LTL factor of H and
    // its solve, dense (any pattern) and packed on the tree.
    coupling::dynamics_independent(&m, &mut d, &mut ind, qi.as_slice(), qdi.as_slice(), qdi.as_slice());
    let H = ind.H.clone();
    let nb = m.nb();
    let t = DVector::from_fn(k, |i, _| if i < nb { 0.0 } else { 10.0 * ((i as f64) * 0.9).sin() });
    let (mut U, mut inv, mut x) = (H.clone(), DVector::zeros(k), t.clone());
    bench!("ltl_trailing_dense", {
        U.copy_from(black_box(&H));
        x.copy_from(&t);
        ltl::factor_solve_trailing(&mut U, &mut inv, nb, &mut x).unwrap()
    });
    let mut tree = TreeLtl::for_model(&m).unwrap();
    let mut y = t.clone();
    bench!("ltl_trailing_tree", {
        y.copy_from(&t);
        tree.factor_solve_trailing(black_box(&H), y.as_mut_slice()).unwrap()
    });
    g.finish();
    common::print_ratios_heading("ratio of this run (issue 9 target: <= 1)");
    common::print_ratio(
        "fused H+c+g / (CRBA + velocity term)",
        "dynamics_independent",
        &["crba", "velocity_term"],
        SAMPLES,
    );
    // The same ratio with each round's three calls timed back to back
    // (each with its own workspace).
    let (mut d1, mut d2, mut d3) = (Data::new(&m), Data::new(&m), Data::new(&m));
    let mut fused = || {
        coupling::dynamics_independent(&m, &mut d1, &mut ind, black_box(qi.as_slice()), qdi.as_slice(), qdi.as_slice())
    };
    let mut crba = || crba::crba(&m, &mut d2, black_box(q.as_slice()));
    let mut velocity =
        || velocity_term::velocity_term(&m, &mut d3, black_box(q.as_slice()), qd.as_slice(), qdd.as_slice());
    common::print_paired_ratio(
        "fused H+c+g / (CRBA + velocity term)",
        ("dynamics_independent", &mut fused),
        &mut [("crba", &mut crba), ("velocity_term", &mut velocity)],
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
