//! Fault injection (`[faults]`): every fault lets a run complete, seeded
//! faults are reproducible bit for bit, and each fault changes the run (the
//! test exercises it: a fault that did nothing would pass "completes" too).

use std::path::Path;

use rns_controller::control::Registry;
use rns_harness::overrides::Set;
use rns_harness::runner;
use rns_harness::trace::Trace;

/// planar2-reactionless (1 s, joint 1 +20° from 0.1 s to 0.6 s), `rns` only, with `faults`.
fn run(faults: &str) -> Trace {
    let sets: Vec<Set> = ["controller.modes=[\"rns\"]".to_string(), "criteria=[]".into(), format!("faults={faults}")]
        .iter()
        .map(|s| Set::parse(s).unwrap())
        .collect();
    let sc = rns_harness::validate::load(Path::new("../specs/planar2-reactionless.toml"), &sets)
        .unwrap_or_else(|e| panic!("{faults}: {e}"))
        .remove(0);
    runner::run_mode(&sc, "rns", &Registry::builtin()).trace.unwrap_or_else(|e| panic!("{faults}: {e}"))
}

fn column(tr: &Trace, name: &str) -> Vec<f64> {
    tr.signal(name).unwrap_or_else(|| panic!("no signal {name}")).to_vec()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn every_fault_completes_changes_the_run_and_is_reproducible() {
    let nominal = run("{}");
    let base = column(&nominal, "base_torque");
    let tau2 = column(&nominal, "tau[joint2]");
    for faults in [
        "{ sensor_delay = 2 }",
        "{ sensor_delay = 20 }",
        "{ sensor_dropout = 0.3, seed = 7 }",
        "{ encoder_bias = { joint2 = 2.0 }, unit = \"deg\" }",
        "{ torque_saturation = 0.002 }",
        "{ failed_actuator = [{ joint = \"joint2\", from = 0.3 }] }",
        "{ base_stiffness_drift = -0.5 }",
        "{ base_stiffness_drift = 2.0 }",
    ] {
        let a = run(faults);
        let b = run(faults);
        assert!(a.bitwise_eq(&b), "{faults}: not reproducible");
        assert!(column(&a, "base_torque").iter().chain(&column(&a, "tau[joint2]")).all(|x| x.is_finite()), "{faults}");
        let changed = max_diff(&column(&a, "base_torque"), &base).max(max_diff(&column(&a, "tau[joint2]"), &tau2));
        assert!(changed > 1e-6, "{faults}: the fault did not change the run ({changed:e})");
    }
}

#[test]
fn a_failed_actuator_changes_the_run_from_its_time_on() {
    let nominal = run("{}");
    let failed = run("{ failed_actuator = [{ joint = \"joint2\", from = 0.3 }] }");
    let (a, b) = (column(&nominal, "base_torque"), column(&failed, "base_torque"));
    let first = a.iter().zip(&b).position(|(x, y)| x.to_bits() != y.to_bits()).expect("the failure changes the run");
    // The torque of tick k acts over (t_k, t_k+1]: the first changed sample is the one after 0.3 s.
    assert_eq!(nominal.t[first], 0.301, "first changed sample at t = {}", nominal.t[first]);
}
