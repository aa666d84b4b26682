//! The `reference` plant: our own forward dynamics (CRBA + RNEA + Cholesky)
//! in full coordinates on a separate Model instance, integrated with the
//! classical fixed-step RK4. The generalised forces (actuation, friction,
//! base springs, cables) are re-evaluated at every RK4 stage, so the scheme
//! stays fourth order for smooth forces. The coupled joint is a free joint
//! held by its cable, exactly as in the rapier plant. Allocation-free after
//! [`build`].
#![allow(non_snake_case)]

use nalgebra::{DVector, Vector6};
use rns_controller::forward_dynamics::forward_dynamics;
use rns_controller::kinematics::forward_kinematics;
use rns_controller::{crba::crba, rnea::rnea, Data, Model};

use super::simulated::{start_configuration, Engine, Forces, Simulated};
use super::{PlantError, PlantOptions};

/// The reference plant's engine.
pub struct ReferenceEngine {
    model: Model,
    data: Data,
    q: DVector<f64>,
    qd: DVector<f64>,
    /// Stage states and derivatives.
    qs: DVector<f64>,
    qds: DVector<f64>,
    dq: DVector<f64>,
    dqd: DVector<f64>,
    tau: DVector<f64>,
}

/// The reference plant.
pub type ReferencePlant = Simulated<ReferenceEngine>;

/// Build the reference plant at rest at the independent configuration `q0`.
pub fn build(model: &Model, options: &PlantOptions, q0: &[f64]) -> Result<ReferencePlant, PlantError> {
    let q = start_configuration(model, options, q0)?;
    let n = model.nq_full();
    let engine = ReferenceEngine {
        model: model.clone(),
        data: Data::new(model),
        q,
        qd: DVector::zeros(n),
        qs: DVector::zeros(n),
        qds: DVector::zeros(n),
        dq: DVector::zeros(n),
        dqd: DVector::zeros(n),
        tau: DVector::zeros(n),
    };
    Simulated::new(model, options, engine)
}

impl ReferenceEngine {
    /// q̈ at (qs, qds) into `data.qdd`.
    fn accel(&mut self, forces: &Forces) -> Result<(), String> {
        forces.eval(self.qs.as_slice(), self.qds.as_slice(), self.tau.as_mut_slice());
        forward_dynamics(&self.model, &mut self.data, self.qs.as_slice(), self.qds.as_slice(), self.tau.as_slice())
            .map_err(|e| e.to_string())
    }
}

impl Engine for ReferenceEngine {
    fn advance(&mut self, dt: f64, forces: &Forces) -> Result<(), String> {
        let n = self.q.len();
        let h = 0.5 * dt;
        // Stage 1 at (q, q̇).
        self.qs.copy_from(&self.q);
        self.qds.copy_from(&self.qd);
        self.accel(forces)?;
        for i in 0..n {
            let (v, a) = (self.qds[i], self.data.qdd[i]);
            self.dq[i] = v;
            self.dqd[i] = a;
            self.qs[i] = self.q[i] + h * v;
            self.qds[i] = self.qd[i] + h * a;
        }
        // Stages 2 and 3 at the midpoint.
        for _ in 0..2 {
            self.accel(forces)?;
            for i in 0..n {
                let (v, a) = (self.qds[i], self.data.qdd[i]);
                self.dq[i] += 2.0 * v;
                self.dqd[i] += 2.0 * a;
                self.qs[i] = self.q[i] + h * v;
                self.qds[i] = self.qd[i] + h * a;
            }
        }
        // The loop's last pass set the stage-4 point with h; it needs dt.
        for i in 0..n {
            self.qs[i] = 2.0 * self.qs[i] - self.q[i];
            self.qds[i] = 2.0 * self.qds[i] - self.qd[i];
        }
        self.accel(forces)?;
        for i in 0..n {
            self.dq[i] += self.qds[i];
            self.dqd[i] += self.data.qdd[i];
            self.q[i] += dt / 6.0 * self.dq[i];
            self.qd[i] += dt / 6.0 * self.dqd[i];
        }
        Ok(())
    }

    fn read_state(&self, q: &mut DVector<f64>, qd: &mut DVector<f64>) {
        q.copy_from(&self.q);
        qd.copy_from(&self.qd);
    }

    fn mechanical_energy(&mut self) -> f64 {
        crba(&self.model, &mut self.data, self.q.as_slice());
        let T = 0.5 * self.qd.dot(&(&self.data.H * &self.qd));
        forward_kinematics(&self.model, &mut self.data, self.q.as_slice());
        let U = -self.data.mass * self.model.gravity.dot(&self.data.com);
        T + U
    }

    fn momentum(&mut self) -> Vector6<f64> {
        // RNEA's forward pass leaves the body velocities in data.v.
        let zero = DVector::zeros(self.q.len());
        rnea(&self.model, &mut self.data, self.q.as_slice(), self.qd.as_slice(), zero.as_slice());
        forward_kinematics(&self.model, &mut self.data, self.q.as_slice());
        let mut h = Vector6::zeros();
        for (i, body) in self.model.bodies.iter().enumerate() {
            let h_B = body.inertia.mul_motion(&self.data.v[i]);
            h += self.data.X_world[i].tr_apply_force(&h_B);
        }
        h
    }
}
