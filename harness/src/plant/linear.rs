//! The plant linearised at a state: the truth dynamics both plants
//! integrate (the equations of motion in full coordinates under the same
//! generalised forces: actuation, joint friction, base spring-dampers,
//! cables), differentiated by central differences, and where in the full
//! state the controller's readings are.
//!
//! With x = (q, q̇) in full coordinates and τ the actuated torques, the
//! equations of motion `H(q) q̈ = r(q, q̇, τ)`, `r = F − C(q, q̇) q̇ − g(q)`
//! (F: every generalised force the plants apply), are linearised about
//! (q₀, q̇ = 0, τ₀) taken as an equilibrium: `ẋ ≈ A x + B τ` (deviations),
//! `A = [[0, I], [H⁻¹ ∂r/∂q, H⁻¹ ∂r/∂q̇]]`, `B = [[0], [H⁻¹ ∂r/∂τ]]`, H at q₀.
//! Where the start is not an equilibrium (a cable not yet stretched by the
//! load it carries, a base released at rest under gravity) the terms in its
//! initial acceleration, `(∂H/∂q) q̈₀`, are left out: they describe the
//! settling transient, not the loop. r is linear in τ, so B's differences
//! are exact to rounding; A's carry the O(h²) error of central differences
//! at h = 1e-6 (rad, m, rad/s, m/s). Torque saturation is left out (the
//! limits are a nonlinearity, not part of the local dynamics); Coulomb
//! friction enters through its smooth `tanh` form, as both plants
//! integrate it: at rest a viscous F_c / v_c.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};
use rns_controller::{crba::crba, rnea::rnea, Data, Model};

use super::actuation::Actuation;
use super::passive::Passive;
use super::simulated::start_configuration;
use super::{PlantError, PlantOptions};

/// The plant linearised at (q₀, q̇ = 0, τ₀); see the module doc.
pub struct Linearised {
    /// Full-coordinate count N (the state has 2N components).
    pub n: usize,
    /// 2N × 2N.
    pub A: DMatrix<f64>,
    /// 2N × n_actuated.
    pub B: DMatrix<f64>,
    /// Full-coordinate index of each actuated joint, in the sensors' order.
    pub actuated: Vec<usize>,
    /// Full-coordinate index of each base coordinate, in the sensors' order.
    pub base: Vec<usize>,
    /// The name of each full coordinate.
    pub names: Vec<String>,
}

/// Central-difference step (rad, m, rad/s, m/s, Nm).
const STEP: f64 = 1e-6;

/// Linearise the truth `model` under `options` at the independent
/// configuration `q0`, at rest, with the actuated torques `tau0`.
pub fn linearise(model: &Model, options: &PlantOptions, q0: &[f64], tau0: &[f64]) -> Result<Linearised, PlantError> {
    let q_full = start_configuration(model, options, q0)?;
    let mut actuation = Actuation::new(model, options);
    let passive = Passive::new(model)?;
    let n = model.nq_full();
    let na = actuation.len();
    if tau0.len() != na {
        return Err(PlantError::Build(format!("tau0 has {} values, the model {na} actuated joints", tau0.len())));
    }
    let mut data = Data::new(model);
    let mut forces = DVector::zeros(n);
    let zero = vec![0.0; n];
    // r(q, q̇) = F(q, q̇, τ) − C(q, q̇) q̇ − g(q): the generalised force left to accelerate the robot.
    let mut r = |actuation: &Actuation, q: &[f64], qd: &[f64]| -> DVector<f64> {
        forces.fill(0.0);
        actuation.add_forces(qd, forces.as_mut_slice());
        passive.add_forces(q, qd, forces.as_mut_slice());
        rnea(model, &mut data, q, qd, &zero);
        &forces - &data.tau
    };
    actuation.tau_applied.copy_from_slice(tau0);
    let q = q_full.as_slice().to_vec();
    let qd = vec![0.0; n];
    let mut dr = DMatrix::zeros(n, 2 * n + na);
    for j in 0..2 * n {
        let (mut qp, mut qdp) = (q.clone(), qd.clone());
        let (mut qm, mut qdm) = (q.clone(), qd.clone());
        if j < n {
            qp[j] += STEP;
            qm[j] -= STEP;
        } else {
            qdp[j - n] += STEP;
            qdm[j - n] -= STEP;
        }
        let d = (r(&actuation, &qp, &qdp) - r(&actuation, &qm, &qdm)) / (2.0 * STEP);
        dr.column_mut(j).copy_from(&d);
    }
    for k in 0..na {
        let mut plus = actuation.clone();
        plus.tau_applied[k] += STEP;
        let mut minus = actuation.clone();
        minus.tau_applied[k] -= STEP;
        let d = (r(&plus, &q, &qd) - r(&minus, &q, &qd)) / (2.0 * STEP);
        dr.column_mut(2 * n + k).copy_from(&d);
    }
    crba(model, &mut data, &q);
    let Some(chol) = data.H.clone().cholesky() else {
        return Err(PlantError::Build("linearising the plant: H is not positive definite".into()));
    };
    let accel = chol.solve(&dr);
    let mut A = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        A[(i, n + i)] = 1.0;
    }
    A.view_mut((n, 0), (n, 2 * n)).copy_from(&accel.columns(0, 2 * n));
    let mut B = DMatrix::zeros(2 * n, na);
    B.view_mut((n, 0), (n, na)).copy_from(&accel.columns(2 * n, na));
    Ok(Linearised {
        n,
        A,
        B,
        actuated: actuation.full_index.clone(),
        base: passive.base.iter().map(|b| b.index).collect(),
        names: model.joint_names().iter().map(|s| s.to_string()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rns_controller::equilibrium::base_equilibrium;
    use rns_controller::gravity::gravity;

    #[test]
    fn at_a_static_equilibrium_the_stiffness_is_symmetric_and_the_damping_too() {
        // testbot on its spring base (gravity, base springs, a mimic cable),
        // its base at equilibrium, the joints held by their gravity torques:
        // K = −H A_qq is the Hessian of the potential and D = −H A_qq̇ the
        // dampers' matrix, both symmetric; a sign or index slip in the
        // differences or the solve breaks that.
        let path = format!("{}/../models/testbot/testbot_spring.toml", env!("CARGO_MANIFEST_DIR"));
        let model = Model::load(&path).unwrap();
        let q0 = base_equilibrium(&model, model.pose("arms_forward").unwrap().as_slice()).unwrap();
        let mut q_full = DVector::zeros(model.nq_full());
        rns_controller::coupling::expand_position(&model, &q0, &mut q_full);
        let mut data = Data::new(&model);
        gravity(&model, &mut data, q_full.as_slice());
        let tau0: Vec<f64> = model.independent[model.nb()..].iter().map(|&i| data.g[i]).collect();
        let lin = linearise(&model, &PlantOptions::default(), &q0, &tau0).unwrap();
        let n = lin.n;
        crba(&model, &mut data, q_full.as_slice());
        for (what, block) in [("stiffness", 0), ("damping", n)] {
            let K = -(&data.H * lin.A.view((n, block), (n, n)));
            let asym = (&K - K.transpose()).abs().max();
            assert!(asym <= 1e-6 * K.abs().max(), "{what}: asymmetry {asym:e} of max {:e}", K.abs().max());
        }
        // B: H B_lower selects the actuated joints.
        let S = &data.H * lin.B.view((n, 0), (n, lin.actuated.len()));
        for (k, &i) in lin.actuated.iter().enumerate() {
            for r in 0..n {
                let want = if r == i { 1.0 } else { 0.0 };
                assert!((S[(r, k)] - want).abs() < 1e-8, "H B at ({r}, {k}): {}", S[(r, k)]);
            }
        }
    }
}
