//! No algorithm allocates after `Data::new`: a counting global allocator
//! proves it. Its own test binary, so no other test's allocations count.

use nalgebra::DVector;
use rns_controller::{
    coupling, crba, forward_dynamics, gravity, kinematics, rnea, velocity_term, Data, IndependentData, Model,
};

mod counting_alloc;
use counting_alloc::count;

#[test]
fn algorithms_do_not_allocate() {
    let m = Model::load(format!("{}/../models/justin.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut d = Data::new(&m);
    let mut ind = IndependentData::new(&m);
    let (n, k) = (m.nq_full(), m.nq());
    let q = DVector::from_fn(n, |i, _| 0.1 * i as f64);
    let qd = DVector::from_fn(n, |i, _| 0.2 - 0.03 * i as f64);
    let tau = DVector::from_fn(n, |i, _| (i as f64).sin());
    let qi = DVector::from_fn(k, |i, _| 0.1 * i as f64);
    let qdi = DVector::from_fn(k, |i, _| 0.2 - 0.03 * i as f64);
    let taui = DVector::from_fn(k, |i, _| (i as f64).cos());
    let calls = |d: &mut Data, ind: &mut IndependentData| {
        kinematics::forward_kinematics(&m, d, q.as_slice());
        crba::crba(&m, d, q.as_slice());
        rnea::rnea(&m, d, q.as_slice(), qd.as_slice(), tau.as_slice());
        gravity::gravity(&m, d, q.as_slice());
        velocity_term::velocity_term(&m, d, q.as_slice(), qd.as_slice(), tau.as_slice());
        forward_dynamics::forward_dynamics(&m, d, q.as_slice(), qd.as_slice(), tau.as_slice()).unwrap();
        rnea::nonlinear_effects(&m, d, q.as_slice(), qd.as_slice());
        coupling::crba_independent(&m, d, ind, qi.as_slice());
        coupling::gravity_independent(&m, d, ind, qi.as_slice());
        coupling::velocity_term_independent(&m, d, ind, qi.as_slice(), qdi.as_slice(), qdi.as_slice());
        coupling::dynamics_independent(&m, d, ind, qi.as_slice(), qdi.as_slice(), qdi.as_slice());
        coupling::rnea_independent(&m, d, ind, qi.as_slice(), qdi.as_slice(), taui.as_slice());
        coupling::forward_dynamics_independent(&m, d, ind, qi.as_slice(), qdi.as_slice(), taui.as_slice()).unwrap();
    };
    calls(&mut d, &mut ind);
    let before = count();
    for _ in 0..10 {
        calls(&mut d, &mut ind);
    }
    let after = count();
    // The counter works: a Vec allocation is seen.
    let v: Vec<f64> = Vec::with_capacity(3);
    assert!(count() > after, "the counting allocator did not count");
    drop(v);
    assert_eq!(after - before, 0, "algorithms allocated {} times in 10 rounds", after - before);
    assert!(ind.qdd.iter().all(|x| x.is_finite()));
}
