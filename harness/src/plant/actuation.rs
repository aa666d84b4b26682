//! The actuated joints: torque input (checked, saturated, counted) and joint
//! friction. Shared by both plants.
//!
//! Friction, per actuated joint: viscous `-b q̇` and smoothed Coulomb
//! `-F_c tanh(q̇ / v_c)` (smooth so that RK4 keeps its order; there is no
//! stiction: at rest the friction torque is zero and grows with speed over
//! `v_c`). Friction acts on the truth and is not part of `tau_applied`.

use rns_controller::Model;

use super::{PlantError, PlantOptions};

#[derive(Clone, Debug)]
pub(crate) struct Actuation {
    /// Full-coordinate index of each actuated joint.
    pub full_index: Vec<usize>,
    pub names: Vec<String>,
    /// Saturation bound per joint, Nm (infinite without limits).
    pub limit: Vec<f64>,
    pub viscous: Vec<f64>,
    pub coulomb: Vec<f64>,
    pub coulomb_velocity: f64,
    /// The torque held over the current period, after saturation.
    pub tau_applied: Vec<f64>,
    /// Joints saturated in the current period, and in total.
    pub saturated: usize,
    pub saturated_total: usize,
}

fn per_joint(v: &[f64], n: usize) -> Vec<f64> {
    match v.len() {
        0 => vec![0.0; n],
        1 => vec![v[0]; n],
        _ => v.to_vec(),
    }
}

impl Actuation {
    pub fn new(model: &Model, options: &PlantOptions) -> Actuation {
        let full_index: Vec<usize> = model.independent[model.nb()..].to_vec();
        let n = full_index.len();
        let names = full_index.iter().map(|&i| model.bodies[i].joint.clone()).collect();
        let limit = full_index
            .iter()
            .map(|&i| {
                let e = model.bodies[i].limit.effort;
                if options.torque_limits && e.is_finite() && e > 0.0 {
                    e
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        Actuation {
            full_index,
            names,
            limit,
            viscous: per_joint(&options.viscous_friction, n),
            coulomb: per_joint(&options.coulomb_friction, n),
            coulomb_velocity: options.coulomb_velocity,
            tau_applied: vec![0.0; n],
            saturated: 0,
            saturated_total: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.full_index.len()
    }

    /// Check and saturate the torques for the next period.
    pub fn set_input(&mut self, tau: &[f64], t: f64) -> Result<(), PlantError> {
        if tau.len() != self.len() {
            return Err(PlantError::BadInput {
                t,
                what: format!("expected {} actuated-joint torques, found {}", self.len(), tau.len()),
            });
        }
        if let Some(k) = tau.iter().position(|x| !x.is_finite()) {
            return Err(PlantError::NonFiniteInput { joint: self.names[k].clone(), t });
        }
        self.saturated = 0;
        for k in 0..tau.len() {
            let l = self.limit[k];
            let v = tau[k].clamp(-l, l);
            if v != tau[k] {
                self.saturated += 1;
            }
            self.tau_applied[k] = v;
        }
        self.saturated_total += self.saturated;
        Ok(())
    }

    /// `out[full] += τ_applied + τ_friction(q̇)`.
    #[inline]
    pub fn add_forces(&self, qd_full: &[f64], out: &mut [f64]) {
        for (k, &i) in self.full_index.iter().enumerate() {
            let qd = qd_full[i];
            let mut t = self.tau_applied[k] - self.viscous[k] * qd;
            if self.coulomb[k] != 0.0 {
                t -= self.coulomb[k] * (qd / self.coulomb_velocity).tanh();
            }
            out[i] += t;
        }
    }
}
