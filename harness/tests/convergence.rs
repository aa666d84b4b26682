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
    let (studies, same) = study(&spec, &[], &LoadOptions::new(&reg), &[5e-4, 2.5e-4], 1.25e-4, 1).unwrap();
    assert!(same.is_empty(), "{same:?}");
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

/// A sweep over `plant.kind` (as specs/byor-testbot-spring.toml's) gives
/// cases that are one case once the study sets the plant: studied once.
#[test]
fn cases_that_differ_only_in_the_plant_are_studied_once() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join("specs/planar2-reactionless.toml")).unwrap();
    let robot = root.join("models/planar2.toml").canonicalize().unwrap();
    let text = text.replace("robot = \"planar2\"", &format!("robot = {:?}", robot.display().to_string()))
        + "\n[sweep]\nkind = \"grid\"\nvalues = { \"plant.kind\" = [\"rapier\", \"reference\"] }\n";
    let dir = std::env::temp_dir().join(format!("rns-convergence-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("planar2-sweep.toml");
    std::fs::write(&spec, text).unwrap();
    let reg = Registry::builtin();
    let (studies, same) = study(&spec, &[], &LoadOptions::new(&reg), &[5e-4], 2.5e-4, 1).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(studies.len(), 1, "{studies:?}");
    assert_eq!(studies[0].scenario, "planar2-reactionless@kind=rapier");
    assert_eq!(
        same,
        ["case `planar2-reactionless@kind=reference` is case `planar2-reactionless@kind=rapier` once the plant is set"]
    );
    // The study's rapier row is rapier's (first order, far from the
    // reference's own agreement), not the reference's the case asked for.
    assert!(studies[0].rows[0].worst_abs.value > 1e3 * studies[0].reference_self.value, "{:?}", studies[0]);
}
