//! criterion benchmarks of the rigid-body algorithms on the Justin model
//! (20 full coordinates). `cargo bench -p rns-controller --bench dynamics`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use rns_controller::{
    coupling, crba, forward_dynamics, gravity, kinematics, rnea, velocity_term, Data, IndependentData, Model,
};
use std::hint::black_box;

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
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| kinematics::forward_kinematics(&m, &mut d, black_box(q.as_slice())))
    });
    g.bench_function("crba", |b| b.iter(|| crba::crba(&m, &mut d, black_box(q.as_slice()))));
    g.bench_function("rnea", |b| {
        b.iter(|| rnea::rnea(&m, &mut d, black_box(q.as_slice()), black_box(qd.as_slice()), black_box(qdd.as_slice())))
    });
    g.bench_function("gravity", |b| b.iter(|| gravity::gravity(&m, &mut d, black_box(q.as_slice()))));
    g.bench_function("velocity_term", |b| {
        b.iter(|| velocity_term::velocity_term(&m, &mut d, black_box(q.as_slice()), qd.as_slice(), qdd.as_slice()))
    });
    g.bench_function("forward_dynamics", |b| {
        b.iter(|| {
            forward_dynamics::forward_dynamics(&m, &mut d, black_box(q.as_slice()), qd.as_slice(), qdd.as_slice())
        })
    });
    g.bench_function("dynamics_independent", |b| {
        b.iter(|| {
            coupling::dynamics_independent(
                &m,
                &mut d,
                &mut ind,
                black_box(qi.as_slice()),
                qdi.as_slice(),
                qdi.as_slice(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
