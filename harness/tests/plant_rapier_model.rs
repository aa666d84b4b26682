//! The rapier multibody is the model: inertia round trip and mass matrix.
#![allow(non_snake_case)]

#[path = "plant_common.rs"]
mod common;

use common::{load, options, Lcg};
use nalgebra::DVector;
use rns_controller::coupling::expand_position;
use rns_controller::kinematics::forward_kinematics;
use rns_controller::{crba::crba, Data};
use rns_harness::plant::rapier;
use rns_harness::plant::{Plant, PlantKind};

#[test]
fn rapier_body_inertias_round_trip() {
    for name in ["justin", "planar2", "ets7"] {
        let model = load(name);
        let mut rng = Lcg(0x1234_5678);
        let q0: Vec<f64> = (0..model.nq()).map(|_| rng.uniform(-0.5, 0.5)).collect();
        let plant = rapier::build(&model, &options(PlantKind::Rapier, 1e-3, 1), &q0).unwrap();
        let (q_full, _) = plant.state_full();
        let mut data = Data::new(&model);
        forward_kinematics(&model, &mut data, q_full.as_slice());
        let mut worst: f64 = 0.0;
        for (i, (m, c, I)) in plant.body_inertias().into_iter().enumerate() {
            let body = &model.bodies[i];
            let (R, p) = data.X_world[i].pose();
            let c_ours = p + R * body.inertia.com();
            let I_ours = R * body.inertia.inertia_about_com() * R.transpose();
            let scale = I_ours.norm().max(1e-300);
            worst = worst
                .max((m - body.inertia.m).abs() / body.inertia.m)
                .max((c - c_ours).norm())
                .max((I - I_ours).norm() / scale);
        }
        // Measured: 9.8e-15 (justin), 1.1e-15 (planar2), 6.8e-15 (ets7): rounding of the
        // principal-frame quaternion.
        println!("{name}: worst inertia round-trip residual {worst:.3e}");
        assert!(worst < 1e-13, "{name}: rapier's inertias differ from the model's by {worst:.3e}");
    }
}

#[test]
fn rapier_mass_matrix_equals_crba() {
    let model = load("justin");
    let mut rng = Lcg(42);
    let mut worst: f64 = 0.0;
    for _ in 0..5 {
        let q0: Vec<f64> = (0..model.nq()).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let mut plant = rapier::build(&model, &options(PlantKind::Rapier, 1e-3, 1), &q0).unwrap();
        let M = plant.mass_matrix();
        let mut q_full = DVector::zeros(model.nq_full());
        expand_position(&model, &q0, &mut q_full);
        let mut data = Data::new(&model);
        crba(&model, &mut data, q_full.as_slice());
        let rel = (&M - &data.H).norm() / data.H.norm();
        worst = worst.max(rel);
    }
    // Measured: 3.8e-15 relative (Frobenius) over 5 random configurations; the
    // issue asks for ~1e-12.
    println!("worst relative mass-matrix difference {worst:.3e}");
    assert!(worst < 1e-12, "rapier's mass matrix differs from CRBA by {worst:.3e} (relative)");
}
