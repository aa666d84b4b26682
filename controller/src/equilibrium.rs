//! The static base equilibrium: the base deflection at which the springs
//! hold the robot against gravity with the joints at a given pose,
//! Δξ = rest − g_b(q)/k (the paper's `g_b = −K_b Δξ`), by fixed-point
//! iteration. It contracts when k exceeds the gravity stiffness m·g·h, as a
//! stable base must. A coordinate without a spring (a free-floating base)
//! stays at its rest value when gravity does not load it; when it does, or
//! when the iteration does not converge, there is no static equilibrium.

use crate::coupling::gravity_independent;
use crate::data::Data;
use crate::independent_data::IndependentData;
use crate::model::Model;

/// Why a configuration has no static base equilibrium.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EquilibriumError {
    #[error(
        "base coordinate `{joint}` has no spring and gravity loads it ({load:.3e}); there is no static equilibrium"
    )]
    Unsprung { joint: String, load: f64 },
    #[error(
        "the static equilibrium iteration did not converge (is the base stiffness below the gravity stiffness m·g·h?)"
    )]
    NotConverged,
    #[error("q0 has {found} values, model `{model}` has {expected} independent coordinates")]
    Shape { model: String, found: usize, expected: usize },
}

/// `q0` (independent coordinates, base first) with the base coordinates
/// replaced by their static equilibrium deflection.
pub fn base_equilibrium(model: &Model, q0: &[f64]) -> Result<Vec<f64>, EquilibriumError> {
    if q0.len() != model.nq() {
        return Err(EquilibriumError::Shape { model: model.name.clone(), found: q0.len(), expected: model.nq() });
    }
    let mut q = q0.to_vec();
    let (mut data, mut ind) = (Data::new(model), IndependentData::new(model));
    for _ in 0..100 {
        gravity_independent(model, &mut data, &mut ind, &q);
        let mut change = 0.0f64;
        for (k, b) in model.base.iter().enumerate() {
            if b.stiffness == 0.0 {
                if ind.g[k].abs() > 1e-9 {
                    return Err(EquilibriumError::Unsprung { joint: b.joint.clone(), load: ind.g[k] });
                }
                continue;
            }
            let next = b.rest - ind.g[k] / b.stiffness;
            change = change.max((next - q[k]).abs());
            q[k] = next;
        }
        // Rounding leaves ~1e-17 rad of jitter; 1e-13 rad is far below any sensor.
        if change < 1e-13 {
            return if q.iter().all(|x| x.is_finite()) { Ok(q) } else { Err(EquilibriumError::NotConverged) };
        }
    }
    Err(EquilibriumError::NotConverged)
}
