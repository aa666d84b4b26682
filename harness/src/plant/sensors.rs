//! The sensor model: what the controller reads, derived from the truth.
//!
//! Sign conventions (all in the model's joint conventions):
//! - `q`, `qd`: actuated joint positions (rad, or m for prismatic joints) and
//!   rates, in the model's independent order without the base coordinates.
//!   Gaussian noise (`q_std`, `qd_std`) is added, then `q` is quantised to the
//!   encoder resolution (`round(q / res) · res`).
//! - `base_q`, `base_qd`: the base coordinates Δξ and Δξ̇, noise-free truth.
//! - `base_tau`: `τ_b = −k (Δξ − rest) − d Δξ̇`, the torque the base spring-damper
//!   exerts on the robot about the base joint axis (positive along the joint's
//!   positive sense), plus Gaussian noise `base_torque_std`.
//! - `coupling_violation`: `q_j − (offset + Σ a_i q_i)` per coupling, truth.
//! - `tau_applied`, `saturated`: the torque held over the last period after
//!   saturation and how many joints were clipped (truth, no noise).
//!
//! Noise comes from one ChaCha8 stream seeded with `noise.seed`, drawn in a
//! fixed order per reading (q, qd, base_tau), so runs are reproducible. The
//! truth state is never touched.

use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::actuation::Actuation;
use super::passive::Passive;
use super::{NoiseOptions, Sensors};

pub(crate) struct SensorModel {
    noise: Option<(NoiseOptions, ChaCha8Rng)>,
    resolution: f64,
    nb: usize,
}

impl SensorModel {
    pub fn new(noise: Option<&NoiseOptions>, resolution: f64, nb: usize) -> SensorModel {
        SensorModel { noise: noise.map(|n| (n.clone(), ChaCha8Rng::seed_from_u64(n.seed))), resolution, nb }
    }

    pub fn empty(n_actuated: usize, nb: usize, ncouplings: usize) -> Sensors {
        Sensors {
            t: 0.0,
            q: DVector::zeros(n_actuated),
            qd: DVector::zeros(n_actuated),
            base_q: DVector::zeros(nb),
            base_qd: DVector::zeros(nb),
            base_tau: DVector::zeros(nb),
            coupling_violation: DVector::zeros(ncouplings),
            tau_applied: DVector::zeros(n_actuated),
            saturated: 0,
            saturated_total: 0,
        }
    }

    /// Fill `s` from the truth state (full coordinates) at time `t`.
    pub fn read(&mut self, t: f64, q: &[f64], qd: &[f64], actuation: &Actuation, passive: &Passive, s: &mut Sensors) {
        s.t = t;
        for (k, &i) in actuation.full_index.iter().enumerate() {
            s.q[k] = q[i];
            s.qd[k] = qd[i];
            s.tau_applied[k] = actuation.tau_applied[k];
        }
        for k in 0..self.nb {
            let i = passive.base[k].index;
            s.base_q[k] = q[i];
            s.base_qd[k] = qd[i];
        }
        passive.base_tau(q, qd, s.base_tau.as_mut_slice());
        passive.coupling_violation(q, s.coupling_violation.as_mut_slice());
        s.saturated = actuation.saturated;
        s.saturated_total = actuation.saturated_total;
        if let Some((n, rng)) = &mut self.noise {
            for x in s.q.iter_mut() {
                *x += n.q_std * gaussian(rng);
            }
            for x in s.qd.iter_mut() {
                *x += n.qd_std * gaussian(rng);
            }
            for x in s.base_tau.iter_mut() {
                *x += n.base_torque_std * gaussian(rng);
            }
        }
        if self.resolution > 0.0 {
            for x in s.q.iter_mut() {
                *x = (*x / self.resolution).round() * self.resolution;
            }
        }
    }
}

/// A standard normal sample (Box–Muller, one of the pair).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
