//! No algorithm allocates after `Data::new`: a counting global allocator
//! proves it. Its own test binary, so no other test's allocations count.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DVector;
use rns_controller::{coupling, crba, forward_dynamics, gravity, kinematics, rnea, velocity_term, Data, Model};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn algorithms_do_not_allocate() {
    let m = Model::load(format!("{}/../models/justin.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut d = Data::new(&m);
    let (n, k) = (m.nq_full(), m.nq());
    let q = DVector::from_fn(n, |i, _| 0.1 * i as f64);
    let qd = DVector::from_fn(n, |i, _| 0.2 - 0.03 * i as f64);
    let tau = DVector::from_fn(n, |i, _| (i as f64).sin());
    let qi = DVector::from_fn(k, |i, _| 0.1 * i as f64);
    let qdi = DVector::from_fn(k, |i, _| 0.2 - 0.03 * i as f64);
    let taui = DVector::from_fn(k, |i, _| (i as f64).cos());
    let calls = |d: &mut Data| {
        kinematics::forward_kinematics(&m, d, q.as_slice());
        crba::crba(&m, d, q.as_slice());
        rnea::rnea(&m, d, q.as_slice(), qd.as_slice(), tau.as_slice());
        gravity::gravity(&m, d, q.as_slice());
        velocity_term::velocity_term(&m, d, q.as_slice(), qd.as_slice(), tau.as_slice());
        forward_dynamics::forward_dynamics(&m, d, q.as_slice(), qd.as_slice(), tau.as_slice()).unwrap();
        coupling::dynamics_independent(&m, d, qi.as_slice(), qdi.as_slice(), qdi.as_slice());
        coupling::rnea_independent(&m, d, qi.as_slice(), qdi.as_slice(), taui.as_slice());
        coupling::forward_dynamics_independent(&m, d, qi.as_slice(), qdi.as_slice(), taui.as_slice()).unwrap();
    };
    calls(&mut d);
    let before = ALLOCS.load(Ordering::SeqCst);
    for _ in 0..10 {
        calls(&mut d);
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    // The counter works: a Vec allocation is seen.
    let v: Vec<f64> = Vec::with_capacity(3);
    assert!(ALLOCS.load(Ordering::SeqCst) > after, "the counting allocator did not count");
    drop(v);
    assert_eq!(after - before, 0, "algorithms allocated {} times in 10 rounds", after - before);
    assert!(d.qdd_ind.iter().all(|x| x.is_finite()));
}
