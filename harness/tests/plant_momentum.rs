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

/// rapier's multibody integrator is first order, and so is its momentum
/// error: with the same internal torques over the same second, a quarter of
/// the step leaves about a quarter of the drift. This is what turns the free
/// base in a fast motion on rapier and not on the reference plant
/// (`return-ets7-plan-rapier` in specs/claims/beyond.toml).
#[test]
fn rapier_momentum_error_is_first_order_in_dt() {
    let model = load("ets7");
    let q0 = model.pose("ready").unwrap().as_slice().to_vec();
    let n = model.nq() - model.nb();
    let kick: Vec<f64> = (0..n).map(|k| [30.0, -20.0, 15.0, 5.0, -4.0, 3.0][k]).collect();
    let drift = |dt: f64| {
        let mut plant = build(&model, &options(PlantKind::Rapier, dt, 1), &q0).unwrap();
        let h0 = plant.momentum();
        let mut worst: f64 = 0.0;
        let steps = (1.0 / dt).round() as usize;
        for i in 0..steps {
            let t = i as f64 * dt;
            let sign = if ((t / 0.25) as usize).is_multiple_of(2) { 1.0 } else { -1.0 };
            let tau: Vec<f64> = kick.iter().map(|k| k * sign).collect();
            plant.step(&tau, dt).unwrap();
            worst = worst.max((plant.momentum() - h0).norm());
        }
        worst
    };
    let (coarse, fine) = (drift(1e-3), drift(2.5e-4));
    let ratio = fine / coarse;
    println!("rapier max |h - h0|: dt 1e-3 {coarse:.3e}, dt 2.5e-4 {fine:.3e}, ratio {ratio:.3}");
    // Measured: 5.5e-3 at 1e-3 s and 1.3e-3 at 2.5e-4 s (ratio 0.242), against
    // 1.2e-11 for the reference plant above: the band is first order ± 0.1.
    assert!(coarse > 1e-9, "rapier should not conserve momentum to round-off: {coarse:.3e}");
    assert!((0.15..0.35).contains(&ratio), "not first order: ratio {ratio:.3} (first order: 0.25)");
}
