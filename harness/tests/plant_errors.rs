//! Bad input and exploding states are errors with the simulation time, never panics.

#[path = "plant_common.rs"]
mod common;

use common::{load, options};
use rns_harness::plant::{build, PlantError, PlantKind, PlantOptions};

fn kinds() -> [PlantKind; 2] {
    [PlantKind::Rapier, PlantKind::Reference]
}

#[test]
fn nan_torque_is_reported_with_joint_and_time() {
    let model = load("planar2");
    for kind in kinds() {
        let mut plant = build(&model, &options(kind, 1e-3, 1), &[0.0, 0.3, -0.2]).unwrap();
        plant.step(&[0.0, 0.0], 2e-3).unwrap();
        let err = plant.step(&[0.0, f64::NAN], 1e-3).unwrap_err();
        match &err {
            PlantError::NonFiniteInput { joint, t } => {
                assert_eq!(joint, "joint2");
                assert!((t - 2e-3).abs() < 1e-12, "{kind:?}: t = {t}");
            }
            e => panic!("{kind:?}: expected NonFiniteInput, got {e}"),
        }
        assert!(err.to_string().contains("t = 0.002"), "{err}");
    }
}

#[test]
fn bad_lengths_periods_and_options_are_errors() {
    let model = load("planar2");
    for kind in kinds() {
        let mut plant = build(&model, &options(kind, 1e-3, 1), &[0.0, 0.0, 0.0]).unwrap();
        assert!(matches!(plant.step(&[0.0], 1e-3), Err(PlantError::BadInput { .. })));
        assert!(matches!(plant.step(&[0.0, 0.0], 1.5e-3), Err(PlantError::BadInput { .. })));
        assert!(matches!(plant.step(&[0.0, 0.0], -1e-3), Err(PlantError::BadInput { .. })));
        assert!(matches!(plant.step(&[0.0, 0.0], f64::NAN), Err(PlantError::BadInput { .. })));
        assert!(build(&model, &options(kind, 1e-3, 1), &[0.0, 0.0]).is_err());
        assert!(build(&model, &options(kind, 1e-3, 1), &[0.0, f64::NAN, 0.0]).is_err());
        for bad in [
            PlantOptions { dt: -1e-3, ..options(kind, 1e-3, 1) },
            PlantOptions { dt: 0.0, ..options(kind, 1e-3, 1) },
            PlantOptions { substeps: 0, ..options(kind, 1e-3, 1) },
            PlantOptions { viscous_friction: vec![1.0, 2.0, 3.0], ..options(kind, 1e-3, 1) },
            PlantOptions { coulomb_friction: vec![-1.0], ..options(kind, 1e-3, 1) },
        ] {
            match build(&model, &bad, &[0.0, 0.0, 0.0]) {
                Err(PlantError::Build(msg)) => assert!(msg.starts_with("plant."), "names the field: {msg}"),
                Err(e) => panic!("expected a Build error, got {e}"),
                Ok(_) => panic!("{bad:?} should be rejected"),
            }
        }
    }
}

#[test]
fn exploding_state_is_reported_with_time() {
    let model = load("planar2");
    for kind in kinds() {
        // Unlimited torques (the effort limits, on by default, would cap 1e7 Nm).
        let mut o = options(kind, 1e-3, 1);
        o.torque_limits = false;
        let mut plant = build(&model, &o, &[0.0, 0.0, 0.0]).unwrap();
        let mut result = Ok(());
        for _ in 0..1000 {
            result = plant.step(&[1e7, -1e7], 1e-3);
            if result.is_err() {
                break;
            }
        }
        match result {
            Err(PlantError::Diverged { t, what }) => {
                assert!(t > 0.0 && t < 1.0, "{kind:?}: t = {t}");
                assert!(what.contains("joint"), "{what}");
            }
            other => panic!("{kind:?}: expected Diverged, got {other:?}"),
        }
    }
}

#[test]
fn saturation_is_applied_and_counted() {
    let model = load("justin");
    let q0 = model.pose("arms_extended").unwrap().as_slice().to_vec();
    let mut o = options(PlantKind::Rapier, 1e-3, 1);
    o.torque_limits = true;
    let mut plant = build(&model, &o, &q0).unwrap();
    let n = model.nq() - model.nb();
    let mut tau = vec![0.0; n];
    tau[3] = 1e4; // right_arm_joint_1, effort 176 Nm
    tau[16] = -50.0; // left_arm_joint_7, effort 38 Nm
    plant.step(&tau, 1e-3).unwrap();
    let s = plant.sensors();
    assert_eq!(s.saturated, 2);
    assert_eq!(s.saturated_total, 2);
    assert_eq!(s.tau_applied[3], 176.0);
    assert_eq!(s.tau_applied[16], -38.0);
}
