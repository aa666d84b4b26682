//! The part every plant shares: input checking, the period → plant-step loop,
//! the generalised forces (actuation, friction, base springs, cables),
//! divergence detection and the sensors. An [`Engine`] only integrates.

use nalgebra::{DVector, Vector6};
use rns_controller::coupling::expand_position;
use rns_controller::Model;

use super::actuation::Actuation;
use super::passive::Passive;
use super::sensors::SensorModel;
use super::{Plant, PlantError, PlantOptions, Sensors};

/// Joint speeds above this (rad/s or m/s) count as an exploded simulation.
pub const MAX_SPEED: f64 = 1.0e3;

/// The generalised forces the plant applies besides gravity, full coordinates.
pub struct Forces {
    pub(crate) actuation: Actuation,
    pub(crate) passive: Passive,
}

impl Forces {
    /// `out = τ_applied + τ_friction(q̇) + τ_base(q, q̇) + τ_cable(q, q̇)`.
    #[inline]
    pub fn eval(&self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        self.actuation.add_forces(qd, out);
        self.passive.add_forces(q, qd, out);
    }

    /// Spring potential (base and cables), J.
    pub fn potential(&self, q: &[f64]) -> f64 {
        self.passive.potential(q)
    }
}

/// A time integrator for the truth dynamics in full coordinates.
pub trait Engine: Send {
    /// Advance by `dt` under `forces` (evaluated on the engine's own state).
    fn advance(&mut self, dt: f64, forces: &Forces) -> Result<(), String>;
    /// The state in full coordinates.
    fn read_state(&self, q: &mut DVector<f64>, qd: &mut DVector<f64>);
    /// Kinetic + gravity potential energy (springs excluded), J.
    fn mechanical_energy(&mut self) -> f64;
    /// Spatial momentum `[angular about the world origin; linear]`, world frame.
    fn momentum(&mut self) -> Vector6<f64>;
}

/// A plant: an `Engine` (the integrator) plus the shared machinery.
pub struct Simulated<E: Engine> {
    pub(crate) engine: E,
    forces: Forces,
    sensor_model: SensorModel,
    sensors: Sensors,
    dt: f64,
    steps: u64,
    q: DVector<f64>,
    qd: DVector<f64>,
    joint_names: Vec<String>,
}

impl<E: Engine> Simulated<E> {
    pub(crate) fn new(model: &Model, options: &PlantOptions, engine: E) -> Result<Self, PlantError> {
        let actuation = Actuation::new(model, options);
        let passive = Passive::new(model)?;
        let n = actuation.len();
        let sensors = SensorModel::empty(n, model.nb(), passive.cables.len());
        let mut s = Simulated {
            engine,
            forces: Forces { actuation, passive },
            sensor_model: SensorModel::new(options.noise.as_ref(), options.encoder_resolution, model.nb()),
            sensors,
            dt: options.dt,
            steps: 0,
            q: DVector::zeros(model.nq_full()),
            qd: DVector::zeros(model.nq_full()),
            joint_names: model.joint_names().iter().map(|s| s.to_string()).collect(),
        };
        s.engine.read_state(&mut s.q, &mut s.qd);
        s.update_sensors();
        Ok(s)
    }

    fn update_sensors(&mut self) {
        let t = self.time();
        self.sensor_model.read(
            t,
            self.q.as_slice(),
            self.qd.as_slice(),
            &self.forces.actuation,
            &self.forces.passive,
            &mut self.sensors,
        );
    }

    /// The number of plant steps in `period` ([`super::steps_per_period`]), or an error.
    fn steps_in(&self, period: f64) -> Result<u64, PlantError> {
        super::steps_per_period(period, self.dt).map_err(|what| PlantError::BadInput { t: self.time(), what })
    }

    fn check_state(&self) -> Result<(), PlantError> {
        for i in 0..self.q.len() {
            let (q, qd) = (self.q[i], self.qd[i]);
            if !(q.is_finite() && qd.is_finite()) || qd.abs() > MAX_SPEED {
                return Err(PlantError::Diverged {
                    t: self.time(),
                    what: format!("joint `{}` has q = {q}, q̇ = {qd} (limit |q̇| ≤ {MAX_SPEED})", self.joint_names[i]),
                });
            }
        }
        Ok(())
    }
}

/// The independent start configuration, expanded and checked.
pub(crate) fn start_configuration(
    model: &Model,
    options: &PlantOptions,
    q0: &[f64],
) -> Result<DVector<f64>, PlantError> {
    let errs = options.validate(model.nq() - model.nb());
    if !errs.is_empty() {
        let msgs: Vec<String> = errs.into_iter().map(|e| e.under("plant").to_string()).collect();
        return Err(PlantError::Build(msgs.join("; ")));
    }
    if q0.len() != model.nq() {
        return Err(PlantError::Build(format!(
            "q0 has {} values, model `{}` has {} independent coordinates",
            q0.len(),
            model.name,
            model.nq()
        )));
    }
    if let Some(i) = q0.iter().position(|x| !x.is_finite()) {
        return Err(PlantError::Build(format!("q0[{i}] is not finite")));
    }
    let mut q = DVector::zeros(model.nq_full());
    expand_position(model, q0, &mut q);
    Ok(q)
}

impl<E: Engine> Plant for Simulated<E> {
    fn step(&mut self, tau: &[f64], period: f64) -> Result<(), PlantError> {
        let n = self.steps_in(period)?;
        self.forces.actuation.set_input(tau, self.time())?;
        for _ in 0..n {
            let t = self.time();
            self.engine.advance(self.dt, &self.forces).map_err(|what| PlantError::Diverged { t, what })?;
            self.steps += 1;
            self.engine.read_state(&mut self.q, &mut self.qd);
            self.check_state()?;
        }
        self.update_sensors();
        Ok(())
    }

    fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    fn state_full(&self) -> (DVector<f64>, DVector<f64>) {
        (self.q.clone(), self.qd.clone())
    }

    fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    fn energy(&mut self) -> f64 {
        self.engine.mechanical_energy() + self.forces.potential(self.q.as_slice())
    }

    fn momentum(&mut self) -> Vector6<f64> {
        self.engine.momentum()
    }

    fn set_base_stiffness_scale(&mut self, scale: f64) {
        self.forces.passive.scale_base_stiffness(scale);
    }
}
