//! The convergence study (`cargo xtask converge`) on the planar model:
//! rapier's integrator is first order, so its worst peak difference from the
//! converged reference halves with the plant step, and the reference (RK4)
//! at twice its step agrees with itself far below that.
use std::path::Path;

use rns_controller::control::Registry;
use rns_harness::convergence::study;
use rns_harness::validate::LoadOptions;

#[test]
fn rapier_converges_to_the_reference_at_first_order() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/planar2-reactionless.toml");
    let reg = Registry::builtin();
    let (studies, left) = study(&spec, &[], &LoadOptions::new(&reg), &[5e-4, 2.5e-4], 1.25e-4, 1).unwrap();
    assert!(left.is_empty(), "{left:?}");
    assert_eq!(studies.len(), 1);
    let s = &studies[0];
    assert_eq!(s.metrics.len(), 8, "base torque and torque change, whole run and three phases: {:?}", s.metrics);
    assert_eq!((s.scale.mode.as_str(), s.scale.metric.as_str()), ("off", "base_torque.peak_abs.all"));
    let [coarse, fine] = &s.rows[..] else { panic!("two rows: {:?}", s.rows) };
    assert!(coarse.failed.is_empty() && fine.failed.is_empty());
    assert_eq!((coarse.steps, fine.steps), (2, 4));
    // First order predicts 1 (tests/plant_momentum.rs shows it for the momentum).
    let p = fine.order.expect("an order");
    assert!((0.8..=1.25).contains(&p), "observed order {p}");
    assert!(fine.worst_abs.value < coarse.worst_abs.value);
    // The reference is converged: its own step halving moves the peaks by
    // less than a thousandth of rapier's finest difference.
    assert!(s.reference_self.value < 1e-3 * fine.worst_abs.value, "{:?} vs {:?}", s.reference_self, fine.worst_abs);
    assert_eq!(s.peak_errors.len(), 2, "off and rns");
}
