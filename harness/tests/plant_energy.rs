//! Passive robot, no gravity, no damping: energy is conserved (reference:
//! to integration accuracy; rapier: first-order numerical dissipation).
#![allow(non_snake_case)]

#[path = "plant_common.rs"]
mod common;

use common::{load, options, Lcg};
use rns_controller::Model;
use rns_harness::plant::{build, Plant, PlantKind, DEFAULT_DT, DEFAULT_SUBSTEPS};

/// A model without gravity, base or cable damping.
fn conservative(name: &str) -> Model {
    let mut model = load(name);
    model.gravity = nalgebra::Vector3::zeros();
    for b in &mut model.base {
        b.damping = 0.0;
    }
    for c in &mut model.couplings {
        if let Some(cable) = &mut c.cable {
            cable.damping = 0.0;
        }
    }
    model
}

/// Kick the robot with random torques (±`kick` Nm) for 0.05 s, then let it
/// move freely for `t_free`; returns (energy after the kick, max |E − E0| / E0).
fn drift(plant: &mut dyn Plant, n: usize, kick: f64, t_free: f64, period: f64) -> (f64, f64) {
    let mut rng = Lcg(7);
    let tau: Vec<f64> = (0..n).map(|_| rng.uniform(-kick, kick)).collect();
    for _ in 0..50 {
        plant.step(&tau, 1e-3).unwrap();
    }
    let zero = vec![0.0; n];
    let E0 = plant.energy();
    let mut worst: f64 = 0.0;
    for _ in 0..(t_free / period).round() as usize {
        plant.step(&zero, period).unwrap();
        worst = worst.max((plant.energy() - E0).abs() / E0);
    }
    (E0, worst)
}

#[test]
fn reference_conserves_energy_planar2() {
    let model = conservative("planar2");
    let mut plant = build(&model, &options(PlantKind::Reference, 5e-4, 1), &[0.05, 0.3, -0.4]).unwrap();
    let (E0, worst) = drift(plant.as_mut(), 2, 2.0, 5.0, 1e-2);
    println!("reference planar2: E0 = {E0:.4} J, max relative energy drift over 5 s {worst:.3e}");
    // Measured: 5.1e-8 at dt = 1e-3, 3.6e-11 at dt = 2.5e-4 (RK4, ~h^5 over a fixed time).
    assert!(E0 > 0.1, "the start should hold energy, E0 = {E0}");
    assert!(worst < 1e-8, "reference energy drift {worst:.3e} > 1e-8");
}

/// Justin's cable mode is at ~450 rad/s: RK4 needs dt ≈ 4e-5 for 1e-8 over
/// 5 s (125k steps, a few seconds with the controller crate optimised; the
/// workspace builds it at opt-level 2 in tests).
#[test]
fn reference_conserves_energy_justin() {
    let model = conservative("justin");
    let mut plant = build(&model, &options(PlantKind::Reference, 4e-5, 1), &vec![0.1; model.nq()]).unwrap();
    let (E0, worst) = drift(plant.as_mut(), model.nq() - model.nb(), 20.0, 5.0, 1e-2);
    println!("reference justin: E0 = {E0:.4} J, max relative energy drift over 5 s {worst:.3e}");
    // Measured: 8.5e-9 at dt = 5e-5 (8.1e-6 at 2.5e-4, 9.4e-8 at 1.25e-4, ~h^4);
    // at 4e-5 measured 1.8e-9. The bound is the 1e-8.
    assert!(worst < 1e-8, "reference energy drift {worst:.3e} > 1e-8");
}

#[test]
fn rapier_energy_drift_justin() {
    let model = conservative("justin");
    let mut plant =
        build(&model, &options(PlantKind::Rapier, DEFAULT_DT, DEFAULT_SUBSTEPS), &vec![0.01; model.nq()]).unwrap();
    let (E0, worst) = drift(plant.as_mut(), model.nq() - model.nb(), 2.0, 5.0, 1e-2);
    println!("rapier justin: E0 = {E0:.4} J, max relative energy drift over 5 s {worst:.3e}");
    assert!(E0 > 1.0, "the start should hold energy, E0 = {E0}");
    // Measured: 2.5e-2 at dt = 5e-4, 1 substep (rapier's implicit Coriolis term
    // dissipates at first order; halving dt halves it).
    assert!(worst < 0.25, "rapier energy drift {worst:.3e}");
}
