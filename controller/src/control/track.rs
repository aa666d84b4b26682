//! `compensating_reference = "track"`: the compensating subsystem's desired
//! state integrates the commanded q̈_cᵈ (semi-implicit Euler with the control
//! period), so the PD no longer pulls the compensating joints back against
//! the feedforward (the paper's `Regulate`: q̇_cᵈ = 0, q_cᵈ = the initial pose).
//! Used by every law that compensates; it is part of the law's state.

use nalgebra::DVector;

use super::{CompensatingReference, ControlError, Tick};
use crate::partition::Partition;

/// The integrated compensating reference (compensating order).
#[derive(Clone, Debug)]
pub struct TrackedReference {
    active: bool,
    q_c: DVector<f64>,
    qd_c: DVector<f64>,
}

impl TrackedReference {
    /// Active when the configuration says `Track`.
    pub fn new(policy: CompensatingReference, nc: usize) -> TrackedReference {
        TrackedReference {
            active: policy == CompensatingReference::Track,
            q_c: DVector::zeros(nc),
            qd_c: DVector::zeros(nc),
        }
    }

    /// Start from the measured compensating pose, at rest.
    pub fn reset(&mut self, q_a: &[f64], partition: &Partition) {
        let nb = partition.b.len();
        for (j, &i) in partition.c.iter().enumerate() {
            self.q_c[j] = q_a[i - nb];
        }
        self.qd_c.fill(0.0);
    }

    /// Put the reference at (q_c, q̇_c) (e.g. a planned path), compensating order.
    pub fn set(&mut self, q_c: &[f64], qd_c: &[f64]) {
        self.q_c.copy_from_slice(q_c);
        self.qd_c.copy_from_slice(qd_c);
    }

    /// The reference (q_cʳ, q̇_cʳ), compensating order.
    pub fn state(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.q_c, &self.qd_c)
    }

    /// Before the dynamics: the compensating desired state of this tick.
    pub fn apply(&self, tick: &mut Tick) {
        if self.active {
            tick.set_compensating_desired(&self.q_c, &self.qd_c);
        }
    }

    /// After the tick: integrate this tick's q̈_cᵈ for the next one.
    pub fn integrate(&mut self, tick: &Tick) -> Result<(), ControlError> {
        if self.active {
            let h = tick.config().period;
            let qdd_c = &tick.out.diagnostics.qdd_c;
            for j in 0..self.qd_c.len() {
                self.qd_c[j] += h * qdd_c[j];
                self.q_c[j] += h * self.qd_c[j];
            }
        }
        Ok(())
    }
}
