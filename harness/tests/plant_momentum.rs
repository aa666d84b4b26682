//! Free-floating ETS-VII: the reference plant conserves linear and angular momentum.
#![allow(non_snake_case)]

#[path = "plant_common.rs"]
mod common;

use common::{load, options};
use rns_harness::plant::{build, PlantKind};

#[test]
fn reference_conserves_momentum_free_floating() {
    let model = load("ets7");
    let q0 = model.pose("ready").unwrap().as_slice().to_vec();
    let mut plant = build(&model, &options(PlantKind::Reference, 1e-3, 1), &q0).unwrap();
    let n = model.nq() - model.nb();
    // Joint torques are internal: momentum stays zero from rest, so push the
    // arm with joint torques, then compare against the momentum after a
    // first kick that sets the satellite moving (also internal: still zero).
    let kick: Vec<f64> = (0..n).map(|k| [30.0, -20.0, 15.0, 5.0, -4.0, 3.0][k]).collect();
    let h0 = plant.momentum();
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for i in 0..1000 {
        let tau: Vec<f64> = kick.iter().map(|t| t * (1.0 - 2.0 * ((i / 250) % 2) as f64)).collect();
        plant.step(&tau, 1e-3).unwrap();
        let h = plant.momentum();
        worst = worst.max((h - h0).norm());
        // The momentum scale: the arm's own momentum relative to the satellite.
        let (_, qd) = plant.state_full();
        scale = scale.max(qd.norm());
    }
    // Momentum of the arm alone, for a relative measure: |h_arm| ~ m_arm v.
    let arm_scale = 140.0 * 2.0 * scale;
    let rel = worst / arm_scale;
    println!("max |h - h0| = {worst:.3e}, arm momentum scale {arm_scale:.3e}, relative {rel:.3e}");
    assert!(scale > 0.1, "the arm should move, max |q̇| = {scale}");
    // Measured: 5.2e-15 (|Δh| = 1.2e-11 over 1 s): round-off; RK4 keeps linear
    // invariants of the exact flow.
    assert!(rel < 1e-9, "momentum drift {rel:.3e} relative");
}
