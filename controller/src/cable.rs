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
//! joints at their lock values).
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

/// The cable for an effective inertia `m_e` by the rule above.
pub fn cable_for(m_e: f64) -> CableSpec {
    CableSpec { stiffness: m_e * CABLE_OMEGA * CABLE_OMEGA, damping: 2.0 * CABLE_ZETA * m_e * CABLE_OMEGA }
}
