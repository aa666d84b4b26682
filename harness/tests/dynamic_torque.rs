//! `<base>_dynamic_torque` = the base spring-damper torque minus the static
//! gravity torque the robot exerts on that coordinate at the plant's true
//! configuration. Three properties, each on the rapier plant (whose statics
//! are rapier's, not our gravity code) through a spec:
//!
//! 1. it is zero at rest in three different poses, where the base torque
//!    itself (the static load) is large and differs from pose to pose, and
//!    where `torque_change` is not zero (the base starts at its springs' rest
//!    position and sinks into its equilibrium);
//! 2. with gravity off it equals `torque_change` at every sample, while the
//!    motion makes both large;
//! 3. a springless (free-floating) base coordinate has no torque signal.

use std::path::Path;

use rns_harness::runner::{run_mode, Run};
use rns_harness::trace::Trace;

fn spec_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/test-dynamic-torque.toml")
}

/// Justin holding `pose` (plus `joints`, deg) under `off`, the base starting at
/// its springs' rest position; with a trajectory when `motion`.
fn spec(pose: &str, joints: &str, gravity: Option<[f64; 3]>, motion: bool, duration: f64) -> String {
    let truth = gravity.map(|g| format!("[truth]\ngravity = {g:?}\n[belief]\ngravity = {g:?}\n")).unwrap_or_default();
    let trajectory = if motion {
        "[[trajectory]]\njoint = \"right_arm_joint_2\"\nstart = 0.1\nduration = 0.55\nby = 30.0\nunit = \"deg\"\nprofile = \"cubic\"\n"
    } else {
        ""
    };
    format!(
        r#"robot = "justin"
[scenario]
name = "test-dynamic-torque"
duration = {duration}
{truth}
[plant]
kind = "rapier"
dt = 5e-4
[controller]
driven = ["right_arm"]
compensating = ["left_arm"]
modes = ["off"]
kp.right_arm = [700.0, 700.0, 500.0, 500.0, 200.0, 300.0, 300.0]
kp.torso = [1500.0, 1500.0, 1500.0]
kp.left_arm = [300.0, 300.0, 300.0, 300.0, 120.0, 120.0, 120.0]
kd = {{ kind = "double_diagonalization", zeta = 0.7 }}
[initial]
pose = "{pose}"
unit = "deg"
joints = {{ {joints} }}
base = "rest"
[phases]
late = ["end-0.5", "end"]
{trajectory}"#
    )
}

fn run(text: String) -> Trace {
    let sc = rns_harness::validate::load_str(&spec_path(), text, &[]).unwrap_or_else(|e| panic!("{e}")).remove(0);
    let Run { trace, .. } = run_mode(&sc, "off", &rns_controller::control::Registry::builtin());
    trace.unwrap_or_else(|e| panic!("{e}"))
}

fn late(tr: &Trace, name: &str) -> Vec<f64> {
    let x = tr.signal(name).unwrap_or_else(|| panic!("no signal `{name}`"));
    let t_end = *tr.t.last().unwrap();
    tr.t.iter().zip(x).filter(|(t, _)| **t >= t_end - 0.5).map(|(_, v)| *v).collect()
}

fn amax(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

#[test]
fn dynamic_torque_is_zero_at_rest_in_three_poses() {
    // Three poses with different static loads: the paper's symmetric pose
    // (pitch load only), both arms down, and an asymmetric one (roll load).
    let poses = [
        ("arms_extended", ""),
        ("zero", ""),
        ("arms_extended", "torso_joint_2 = 15.0, left_arm_joint_2 = 60.0, left_arm_joint_4 = 60.0"),
    ];
    let mut static_loads = Vec::new();
    let mut worst = Vec::new();
    for (pose, joints) in poses {
        // 5 s: the base (3 Hz, zeta 0.1, decay rate 1.9/s) rings down from
        // its rest position to e^-8.5 of the initial excursion.
        let tr = run(spec(pose, joints, None, false, 5.0));
        for b in ["base_roll", "base_pitch"] {
            let tau = late(&tr, &format!("{b}_torque"));
            let change = late(&tr, &format!("{b}_torque_change"));
            let dynamic = late(&tr, &format!("{b}_dynamic_torque"));
            println!(
                "{pose} {{{joints}}} {b}: |τ_b| {:.3} Nm, |Δτ_b| {:.3} Nm, |τ_dyn| {:.2e} Nm (last 0.5 s)",
                amax(&tau),
                amax(&change),
                amax(&dynamic)
            );
            // Measured: at most 4.0e-7 Nm over the three poses (arms_extended,
            // roll: what is left of the ring-down after 4.5 s, and rapier's
            // statics against our gravity code). Bound 10x above it, seven
            // orders below the loads (≥ 33 Nm in one coordinate per pose).
            worst.push((format!("{pose} {{{joints}}} {b}"), amax(&dynamic)));
            static_loads.push(tau[tau.len() - 1]);
        }
        // The test exercises the subtraction: the static load it removes is
        // large, and torque_change (the initial-load subtraction) does not remove it.
        let load = amax(&late(&tr, "base_roll_torque")).max(amax(&late(&tr, "base_pitch_torque")));
        let change = amax(&late(&tr, "base_roll_torque_change")).max(amax(&late(&tr, "base_pitch_torque_change")));
        assert!(load > 20.0, "{pose}: the static load is only {load} Nm: not exercising the subtraction");
        assert!(change > 20.0, "{pose}: torque_change is {change} Nm at rest: the base did not sink in");
    }
    for (what, d) in &worst {
        assert!(*d < 4e-6, "{what}: dynamic torque {d:e} Nm at rest");
    }
    // Three different poses: the static loads differ (measured: by 9.5 Nm
    // at the least, in pitch between `arms_extended` and `zero`).
    for i in 0..poses.len() {
        for j in (i + 1)..poses.len() {
            let d = (0..2).map(|b| (static_loads[2 * i + b] - static_loads[2 * j + b]).abs()).fold(0.0, f64::max);
            assert!(d > 5.0, "poses {i} and {j} have the same static load ({d} Nm apart)");
        }
    }
}

#[test]
fn without_gravity_dynamic_torque_is_the_torque_change() {
    let tr = run(spec("arms_extended", "", Some([0.0, 0.0, 0.0]), true, 1.5));
    for b in ["base_roll", "base_pitch"] {
        let change = tr.signal(&format!("{b}_torque_change")).unwrap();
        let dynamic = tr.signal(&format!("{b}_dynamic_torque")).unwrap();
        let diff = change.iter().zip(dynamic).map(|(a, d)| (a - d).abs()).fold(0.0, f64::max);
        println!("{b}: peak |Δτ_b| {:.3} Nm, max |Δτ_b − τ_dyn| {diff:e}", amax(change));
        // g = 0 exactly without gravity, and the base starts undeflected at
        // rest (τ_b(0) = 0): the two are the same numbers.
        assert_eq!(diff, 0.0, "{b}: dynamic torque differs from the torque change without gravity");
    }
    // ... and the motion exercises it (the roll reaction of the paper's motion).
    assert!(amax(tr.signal("base_roll_torque_change").unwrap()) > 20.0, "the motion causes no base reaction");
}

#[test]
fn a_free_floating_base_has_no_torque_signal() {
    let sc = rns_harness::validate::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/beyond-ets7-free-floating.toml"),
        &[],
    )
    .unwrap_or_else(|e| panic!("{e}"))
    .remove(0);
    let names = sc.layout.signal_names();
    assert!(names.iter().any(|n| n == "float_roll_deflection"), "{names:?}");
    let torque: Vec<&String> = names.iter().filter(|n| n.starts_with("float_") && n.contains("torque")).collect();
    assert!(torque.is_empty(), "springless coordinates have torque signals: {torque:?}");
}
