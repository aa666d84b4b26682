//! Determinism: two runs give bitwise-equal traces, and so do runs on 1 and
//! on 2 threads (rayon); the runs are independent, so scheduling cannot matter.

use std::path::Path;

#[test]
fn runs_are_bitwise_reproducible_across_thread_counts() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/planar2-reactionless.toml");
    let sc = rns_harness::validate::load(&spec, &[]).unwrap();
    // Two copies so that two threads actually run different scenarios at once.
    let mut two = sc.clone();
    let mut b = sc[0].clone();
    b.name.push_str("-copy");
    two.push(b);
    let reg = rns_controller::control::Registry::builtin();
    let one_thread = rns_harness::runner::run_all(&two, 1, &reg, &|_, _| {});
    let two_threads = rns_harness::runner::run_all(&two, 2, &reg, &|_, _| {});
    let again = rns_harness::runner::run_all(&two, 2, &reg, &|_, _| {});
    let mut compared = 0;
    for ((a, b), c) in one_thread.iter().flatten().zip(two_threads.iter().flatten()).zip(again.iter().flatten()) {
        let (ta, tb, tc) = (a.trace.as_ref().unwrap(), b.trace.as_ref().unwrap(), c.trace.as_ref().unwrap());
        assert!(ta.len() > 900, "the run is not exercising the loop: {} samples", ta.len());
        assert!(ta.bitwise_eq(tb), "1 vs 2 threads differ in mode {}", a.mode);
        assert!(tb.bitwise_eq(tc), "two runs differ in mode {}", a.mode);
        compared += 1;
    }
    assert_eq!(compared, 4);
    // The copies ran the same scenario: equal too.
    assert!(one_thread[0][0].trace.as_ref().unwrap().bitwise_eq(one_thread[1][0].trace.as_ref().unwrap()));
}
