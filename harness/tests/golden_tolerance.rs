//! The goldens are robust to last-bit differences and still catch real
//! changes: on the committed planar2 golden, an initial state perturbed by
//! 1e-12 rad changes no number beyond the tolerance (only the spec hash and
//! the overrides, which name the perturbation), while a compensating gain
//! 1 % higher changes the numbers beyond it.

use std::path::{Path, PathBuf};

use rns_harness::golden::{self, Difference, Golden, Status};
use rns_harness::overrides::Set;
use rns_harness::pipeline::{self, Goldens};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The golden of planar2-reactionless with `sets`, and the initial state.
fn golden_of(sets: &[&str]) -> (Golden, Vec<f64>, rns_harness::trace::Trace) {
    let sets: Vec<Set> = sets.iter().map(|s| Set::parse(s).unwrap()).collect();
    let spec = root().join("specs/planar2-reactionless.toml");
    let scenarios = rns_harness::validate::load(&spec, &sets).unwrap_or_else(|e| panic!("{e}"));
    let q0 = scenarios[0].q0.clone();
    let reg = rns_controller::control::Registry::builtin();
    let mut o = pipeline::run(scenarios, 0, &reg, Goldens::Skip("a test"), &|_, _| {}).remove(0);
    let trace = o.runs.remove(1).trace.unwrap();
    (o.snapshot, q0, trace)
}

fn numbers_only(d: &[Difference]) -> Vec<&Difference> {
    d.iter().filter(|x| !matches!(x, Difference::SpecHash { .. } | Difference::Overrides { .. })).collect()
}

#[test]
fn a_perturbation_of_1e_12_passes_and_a_gain_change_of_1_percent_fails() {
    let dir = root().join("golden");
    let stored = golden::read(&dir, "planar2-reactionless").expect("a committed golden").expect("readable");
    let (plain, q0, plain_trace) = golden_of(&[]);
    assert_eq!(golden::check(&dir, &plain), Status::Match, "the committed golden matches this code");

    // joint1 starts at the pose's 30° (bent); 1e-12 rad more.
    let nb = q0.len() - 2;
    let joint1 = q0[nb] + 1e-12;
    let (perturbed, q0p, trace) = golden_of(&["initial.unit=rad", &format!("initial.joints.joint1={joint1:?}")]);
    assert!(
        (q0p[nb] - q0[nb] - 1e-12).abs() < 1e-15,
        "the test is not perturbing the state: {} vs {}",
        q0p[nb],
        q0[nb]
    );
    assert!(!trace.bitwise_eq(&plain_trace), "the perturbation does not reach the run");
    let d = golden::compare(&stored, &perturbed);
    assert!(numbers_only(&d).is_empty(), "{:#?}", numbers_only(&d));

    let (stiffer, ..) = golden_of(&["controller.kp.compensating=[20.2]"]);
    let d = golden::compare(&stored, &stiffer);
    let metrics = d.iter().filter(|x| matches!(x, Difference::Metric { .. })).count();
    assert!(metrics > 10, "a 1 % gain change moves many numbers beyond the tolerance: {d:#?}");
    let worst = d.iter().filter_map(Difference::delta_pct).fold(0.0f64, |m, p| m.max(p.abs()));
    assert!(worst > 1e-3, "{worst} %");
}
