//! Passive joint forces shared by both plants: the base spring-dampers and
//! the coupling cables.
//!
//! **Base.** Each base coordinate Δξ_k is a passive joint with
//! `τ_b,k = −k (Δξ_k − rest) − d Δξ̇_k`: the torque (force, for a prismatic
//! coordinate) the spring-damper exerts on the robot about (along) the base
//! joint's axis, in the joint's own positive sense. This is also the base
//! force-sensor reading of [`super::Sensors::base_tau`].
//!
//! **Cable.** A coupling `q_j = offset + Σ a_i q_i` with a cable is realised
//! by the potential `V = ½ k e²` and the dissipation `½ d ė²` of the violation
//! `e = q_j − offset − Σ a_i q_i`. With `F = −k e − d ė` the generalised forces
//! are `τ_j = F` on the dependent joint and `τ_i = −a_i F` on each source
//! (`τ = −∂V/∂q`): internal, so the cable's spring does no net work on the
//! robot (energy is exchanged with `V` only) and its damper only dissipates.
#![allow(non_snake_case)]

use rns_controller::Model;

use super::PlantError;

#[derive(Clone, Debug)]
pub(crate) struct BaseSpring {
    pub index: usize,
    pub stiffness: f64,
    /// The model's stiffness (`stiffness` may drift from it).
    pub nominal_stiffness: f64,
    pub damping: f64,
    pub rest: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct Cable {
    pub joint: usize,
    pub sources: Vec<(usize, f64)>,
    pub offset: f64,
    pub stiffness: f64,
    pub damping: f64,
}

impl Cable {
    #[inline]
    fn violation(&self, q: &[f64]) -> f64 {
        let mut e = q[self.joint] - self.offset;
        for &(i, a) in &self.sources {
            e -= a * q[i];
        }
        e
    }
    #[inline]
    fn violation_rate(&self, qd: &[f64]) -> f64 {
        let mut e = qd[self.joint];
        for &(i, a) in &self.sources {
            e -= a * qd[i];
        }
        e
    }
}

#[derive(Clone, Debug)]
pub(crate) struct Passive {
    pub base: Vec<BaseSpring>,
    pub cables: Vec<Cable>,
}

impl Passive {
    pub fn new(model: &Model) -> Result<Passive, PlantError> {
        let base = model
            .base
            .iter()
            .map(|b| BaseSpring {
                index: b.index,
                stiffness: b.stiffness,
                nominal_stiffness: b.stiffness,
                damping: b.damping,
                rest: b.rest,
            })
            .collect();
        let mut cables = Vec::new();
        for c in &model.couplings {
            let Some(spec) = c.cable else {
                return Err(PlantError::Build(format!(
                    "coupled joint `{}` has no cable: the plant realises couplings only as cables \
                     (add `cable = {{ stiffness, damping }}` to the variant's coupling)",
                    model.bodies[c.joint].joint
                )));
            };
            cables.push(Cable {
                joint: c.joint,
                sources: c.sources.clone(),
                offset: c.offset,
                stiffness: spec.stiffness,
                damping: spec.damping,
            });
        }
        Ok(Passive { base, cables })
    }

    /// Every base spring at `scale` × its model stiffness.
    pub fn scale_base_stiffness(&mut self, scale: f64) {
        for b in &mut self.base {
            b.stiffness = scale * b.nominal_stiffness;
        }
    }

    /// `out += τ_base + τ_cable` (full coordinates).
    #[inline]
    pub fn add_forces(&self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        for b in &self.base {
            out[b.index] += -b.stiffness * (q[b.index] - b.rest) - b.damping * qd[b.index];
        }
        for c in &self.cables {
            let F = -c.stiffness * c.violation(q) - c.damping * c.violation_rate(qd);
            out[c.joint] += F;
            for &(i, a) in &c.sources {
                out[i] -= a * F;
            }
        }
    }

    /// The base spring-damper torques τ_b, one per base coordinate.
    pub fn base_tau(&self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        for (k, b) in self.base.iter().enumerate() {
            out[k] = -b.stiffness * (q[b.index] - b.rest) - b.damping * qd[b.index];
        }
    }

    /// Coupling violation `e` per cable.
    pub fn coupling_violation(&self, q: &[f64], out: &mut [f64]) {
        for (k, c) in self.cables.iter().enumerate() {
            out[k] = c.violation(q);
        }
    }

    /// Spring potential energy of the base and the cables, J.
    pub fn potential(&self, q: &[f64]) -> f64 {
        let mut V = 0.0;
        for b in &self.base {
            V += 0.5 * b.stiffness * (q[b.index] - b.rest).powi(2);
        }
        for c in &self.cables {
            V += 0.5 * c.stiffness * c.violation(q).powi(2);
        }
        V
    }
}
