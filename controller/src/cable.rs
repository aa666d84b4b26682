//! The cable of a coupling whose variant gives none (every URDF `<mimic>`,
//! and variant couplings without `cable`), chosen from the inertia the
//! cable sees.
//!
//! The controller's model treats a coupling `q_j = offset + Σ a_i q_i` as
//! exact; both plants realise it as a cable, a spring-damper on the violation
//! `e = q_j − offset − Σ a_i q_i` (`harness/src/plant/passive.rs`). The cable
//! is one more mode of the plant: with the rest of the robot free, the
//! violation has the effective inertia
//!
//! ```text
//! m_e = 1 / (J H⁻¹ Jᵀ),   J = ∂e/∂q_full  (1 at j, −a_i at each source)
//! ```
//!
//! (H the full-coordinate mass matrix), and a cable `k, d` gives it the
//! natural frequency `ω = √(k / m_e)` and damping ratio `ζ = d / (2 √(k m_e))`.
//! The rule: **ω = [`CABLE_OMEGA`] = 2π·30 Hz and ζ = [`CABLE_ZETA`] = 1**, so
//! `k = m_e ω²`, `d = 2 ζ m_e ω`, with `m_e` at the zero configuration
//! (independent coordinates 0, coupled joints at their offsets, locked
//! joints at their lock values), **unless the cable must carry a gravity
//! load**: the dependent joint holds what hangs beyond it (the controller
//! actuates only the sources, so in the plant the cable carries that load),
//! and a cable sags by `τ_g / k`. The worst gravity torque about the joint's
//! axis, over every orientation of the robot, is `τ_g = |g| ‖a × M‖` (a the
//! axis, M = Σ m_i (c_i − o_j) the first mass moment of the subtree beyond
//! the joint about its origin, at the zero configuration), so the stiffness
//! is raised to `k = max(m_e ω², τ_g / `[`CABLE_SAG`]`)`, which keeps the
//! static sag within 0.005 rad (0.3°) in any pose; ω and d follow from that k
//! (`ω = √(k/m_e)`, `d = 2ζ √(k m_e)`). On testbot's index finger the
//! inertia rule alone (k = 1.32e-2 Nm/rad) would let the finger's weight
//! (τ_g = 1.96e-3 Nm) stretch the cable by up to 0.15 rad; its spec
//! (`specs/byor-testbot-spring.toml`) requires the mimic within 1°.
//!
//! Why these numbers: 30 Hz is ≥ 6× the few-Hz bandwidth of the joint
//! controllers the scenarios use, so the controller's exact coupling stays a
//! good description of the plant; and the plants integrate the cable force
//! explicitly (rapier at the scenarios' dt = 5e-4 s, 2.5e-4 s for the
//! convergence runs), so `ω·dt` must stay ≪ 1: 188 rad/s gives 0.094 at
//! 5e-4 s, below Justin's torso cable (~450 rad/s, the stiffest mode so far).
//! `m_e` changes with the configuration (by ~3× on Justin's torso between
//! q = 0 and `arms_extended`), so ω does by its square root; there is room
//! for that. Critical damping keeps the violation from ringing; the damper
//! acts on the violation rate only, so it adds no friction to the coupled
//! motion itself.

#![allow(non_snake_case)]

use nalgebra::DVector;

use crate::data::Data;
use crate::model::Model;
use crate::variant::CableSpec;

/// Natural frequency of a chosen cable, rad/s (30 Hz).
pub const CABLE_OMEGA: f64 = 2.0 * std::f64::consts::PI * 30.0;
/// Damping ratio of a chosen cable.
pub const CABLE_ZETA: f64 = 1.0;
/// Largest static sag of a chosen cable under the gravity load it carries, rad (m).
pub const CABLE_SAG: f64 = 0.005;

/// The effective inertia `m_e` the cable of each coupling (by index) sees at
/// the zero configuration; Err if H is not positive definite there.
pub(crate) fn effective_inertias(model: &Model, couplings: &[usize]) -> Result<Vec<f64>, String> {
    let mut data = Data::new(model);
    let q_full = model.q_offset.clone();
    crate::crba::crba(model, &mut data, q_full.as_slice());
    let Some(chol) = data.H.clone().cholesky() else {
        return Err("the mass matrix is not positive definite at the zero configuration".into());
    };
    let n = model.nq_full();
    let mut out = Vec::new();
    for &k in couplings {
        let c = &model.couplings[k];
        let mut J = DVector::zeros(n);
        J[c.joint] = 1.0;
        for &(s, a) in &c.sources {
            J[s] -= a;
        }
        let x = chol.solve(&J);
        let inv = J.dot(&x);
        if !(inv.is_finite() && inv > 0.0) {
            return Err(format!("the cable of `{}` sees no inertia", model.bodies[c.joint].joint));
        }
        out.push(1.0 / inv);
    }
    Ok(out)
}

/// The worst gravity torque (force) `|g| ‖a × M‖` about (along) each
/// coupling's dependent joint, over every orientation of the robot, at the
/// zero configuration (module doc). 0 without gravity.
pub(crate) fn gravity_loads(model: &Model, couplings: &[usize]) -> Vec<f64> {
    let mut data = Data::new(model);
    crate::kinematics::forward_kinematics(model, &mut data, model.q_offset.as_slice());
    let g = model.gravity.norm();
    couplings
        .iter()
        .map(|&k| {
            let j = model.couplings[k].joint;
            let (R_j, o_j) = data.X_world[j].pose();
            let axis = R_j * model.bodies[j].axis;
            let mut M = nalgebra::Vector3::zeros();
            for (i, body) in model.bodies.iter().enumerate().skip(j) {
                if !descends_from(model, i, j) {
                    continue;
                }
                let (R, p) = data.X_world[i].pose();
                M += body.inertia.m * (p - o_j) + R * body.inertia.h;
            }
            match model.bodies[j].joint_type {
                // Along a prismatic axis the load is the subtree's weight.
                crate::model::JointType::Prismatic => {
                    let m: f64 = (j..model.bodies.len())
                        .filter(|&i| descends_from(model, i, j))
                        .map(|i| model.bodies[i].inertia.m)
                        .sum();
                    g * m
                }
                _ => g * axis.cross(&M).norm(),
            }
        })
        .collect()
}

fn descends_from(model: &Model, mut i: usize, j: usize) -> bool {
    loop {
        if i == j {
            return true;
        }
        match model.bodies[i].parent {
            Some(p) if p >= j => i = p,
            _ => return false,
        }
    }
}

/// The cable for an effective inertia `m_e` and a gravity load `tau_g` by
/// the rule above, with the natural frequency it gets.
pub fn cable_for(m_e: f64, tau_g: f64) -> (CableSpec, f64) {
    let k = (m_e * CABLE_OMEGA * CABLE_OMEGA).max(tau_g / CABLE_SAG);
    let omega = (k / m_e).sqrt();
    (CableSpec { stiffness: k, damping: 2.0 * CABLE_ZETA * (k * m_e).sqrt() }, omega)
}
