//! Fault injection: the scenario's `[faults]` table and the injector the
//! closed loop runs it with.
//!
//! Faults sit between the plant and the controller, so that neither knows
//! about them: the plant stays the "real robot" and the controller gets what
//! a faulty robot would give it.
//!
//! - **Sensors** (what the controller reads; the trace keeps the truth):
//!   `encoder_bias` adds a constant offset to joint positions; then
//!   `sensor_delay` hands the controller the reading of `d` ticks ago (the
//!   initial reading before that); then `sensor_dropout` loses a reading
//!   with probability p per tick, and the controller keeps the last one it
//!   got (the whole reading: positions, velocities, base state).
//! - **Actuators** (what the plant receives): a `failed_actuator` gives zero
//!   torque from its time `from` on; `torque_saturation` clips every joint at
//!   that fraction of its URDF effort limit (joints without one are not
//!   clipped).
//! - **Base**: `base_stiffness_drift` changes every base spring's stiffness
//!   linearly over the run, `k(t) = k (1 + drift · t / duration)`, in the
//!   plant only; the controller's belief keeps the nominal one.
//!
//! Dropout draws come from one ChaCha8 stream seeded with `seed`, one draw
//! per tick (with a dropout at all), so a run is reproducible bit for bit;
//! without faults the injector passes readings and torques through
//! unchanged, bit for bit.

use std::collections::{BTreeMap, VecDeque};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rns_controller::error::FieldError;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::unit::Unit;

/// The most ticks a sensor reading may be late.
pub const MAX_SENSOR_DELAY: u32 = 1000;

/// `[faults]`: every fault is off unless given.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Faults {
    /// Seed of the dropout draws (ChaCha8).
    #[serde(default)]
    pub seed: u64,
    /// The controller reads the sensors this many control ticks late (0..=1000).
    #[serde(default)]
    pub sensor_delay: u32,
    /// Probability per tick that the reading is lost and the controller keeps the last one (0 ≤ p < 1).
    #[serde(default)]
    pub sensor_dropout: f64,
    /// Constant offset on a joint's position reading, per actuated joint name, in `unit`.
    #[serde(default)]
    pub encoder_bias: BTreeMap<String, f64>,
    /// Unit of `encoder_bias` (required when it is given; `deg` only for revolute joints: under `rad` a prismatic joint's bias is in m).
    #[serde(default)]
    pub unit: Option<Unit>,
    /// The actuators deliver at most this fraction of their URDF effort limit (0 < s ≤ 1; none when absent).
    #[serde(default)]
    pub torque_saturation: Option<f64>,
    /// Actuators that fail: zero torque on the joint from time `from` on.
    #[serde(default)]
    pub failed_actuator: Vec<FailedActuator>,
    /// Relative change of every base spring's stiffness over the run, linear in time
    /// (-0.9 ≤ drift ≤ 10; -0.3: 30 % softer at the end).
    #[serde(default)]
    pub base_stiffness_drift: f64,
}

/// A joint whose actuator gives zero torque from `from` on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FailedActuator {
    /// An actuated joint.
    pub joint: String,
    /// Time of the failure, s (0 ≤ from ≤ scenario.duration).
    pub from: f64,
}

impl Faults {
    /// Every problem, with field paths relative to `[faults]`, for a model whose
    /// actuated joints are `actuated` and a run of `duration` s.
    pub fn validate(&self, actuated: &[String], duration: f64) -> Vec<FieldError> {
        let mut out = Vec::new();
        let names = || actuated.iter().map(String::as_str);
        let unknown = |field: String, j: &str| -> Option<FieldError> {
            (!actuated.iter().any(|a| a == j)).then(|| {
                FieldError::new(field, format!("unknown joint `{j}`"))
                    .expected(format!("an actuated joint: {}", rns_controller::error::one_of(names())))
                    .hint(rns_controller::error::did_you_mean(j, names()))
            })
        };
        if self.sensor_delay > MAX_SENSOR_DELAY {
            out.push(
                FieldError::new("sensor_delay", format!("{} ticks", self.sensor_delay))
                    .expected(format!("0..={MAX_SENSOR_DELAY} ticks")),
            );
        }
        let p = self.sensor_dropout;
        if !(p.is_finite() && (0.0..1.0).contains(&p)) {
            out.push(FieldError::new("sensor_dropout", format!("probability {p}")).expected("0 ≤ p < 1"));
        }
        for (j, b) in &self.encoder_bias {
            let field = format!("encoder_bias.{j}");
            out.extend(unknown(field.clone(), j));
            if !b.is_finite() {
                out.push(FieldError::new(field, format!("bias {b}")).expected("a finite offset"));
            }
        }
        if !self.encoder_bias.is_empty() && self.unit.is_none() {
            out.push(FieldError::new("encoder_bias", "biases without a unit").expected("unit = \"deg\" or \"rad\""));
        }
        if let Some(s) = self.torque_saturation {
            if !(s.is_finite() && s > 0.0 && s <= 1.0) {
                out.push(
                    FieldError::new("torque_saturation", format!("scale {s}"))
                        .expected("0 < s ≤ 1 (a fraction of the URDF effort limits)"),
                );
            }
        }
        for (i, f) in self.failed_actuator.iter().enumerate() {
            out.extend(unknown(format!("failed_actuator[{i}].joint"), &f.joint));
            if !(f.from.is_finite() && f.from >= 0.0 && f.from <= duration) {
                out.push(
                    FieldError::new(format!("failed_actuator[{i}].from"), format!("from {} s", f.from))
                        .expected(format!("0 ≤ from ≤ scenario.duration = {duration} s")),
                );
            }
        }
        let d = self.base_stiffness_drift;
        if !(d.is_finite() && (-0.9..=10.0).contains(&d)) {
            out.push(
                FieldError::new("base_stiffness_drift", format!("drift {d}"))
                    .expected("-0.9 ≤ drift ≤ 10 (the stiffness stays positive)"),
            );
        }
        out
    }
}

/// What the controller reads: actuated q, q̇ and the base state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Readings {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub base_q: Vec<f64>,
    pub base_qd: Vec<f64>,
}

impl Readings {
    fn copy_from(&mut self, other: &Readings) {
        for (dst, src) in [
            (&mut self.q, &other.q),
            (&mut self.qd, &other.qd),
            (&mut self.base_q, &other.base_q),
            (&mut self.base_qd, &other.base_qd),
        ] {
            dst.clear();
            dst.extend_from_slice(src);
        }
    }
}

/// The faults of one run, resolved against the model, with their state.
pub struct Injector {
    bias: Vec<f64>,
    delay: usize,
    /// The last `delay + 1` biased readings, oldest first.
    history: VecDeque<Readings>,
    dropout: f64,
    rng: ChaCha8Rng,
    /// What the controller got last (kept on a dropout).
    held: Option<Readings>,
    /// (actuated index, time of failure).
    failed: Vec<(usize, f64)>,
    /// Torque bound per actuated joint, Nm (infinite: none).
    limit: Vec<f64>,
    drift: f64,
    duration: f64,
    tau: Vec<f64>,
}

impl Injector {
    /// `faults` (validated) for a model with actuated joints `actuated` and
    /// effort limits `effort` (one per actuated joint; non-finite or ≤ 0: none).
    pub fn new(faults: Option<&Faults>, actuated: &[String], effort: &[f64], duration: f64) -> Injector {
        let f = faults.cloned().unwrap_or_default();
        let index = |j: &str| actuated.iter().position(|a| a == j);
        let unit = f.unit.unwrap_or(Unit::Rad);
        let mut bias = vec![0.0; actuated.len()];
        for (j, b) in &f.encoder_bias {
            if let Some(i) = index(j) {
                bias[i] = unit.to_rad(*b);
            }
        }
        let limit = effort
            .iter()
            .map(|&e| match f.torque_saturation {
                Some(s) if e.is_finite() && e > 0.0 => s * e,
                _ => f64::INFINITY,
            })
            .collect();
        Injector {
            bias,
            delay: f.sensor_delay as usize,
            history: VecDeque::new(),
            dropout: f.sensor_dropout,
            rng: ChaCha8Rng::seed_from_u64(f.seed),
            held: None,
            failed: f.failed_actuator.iter().filter_map(|a| index(&a.joint).map(|i| (i, a.from))).collect(),
            limit,
            drift: f.base_stiffness_drift,
            duration,
            tau: vec![0.0; actuated.len()],
        }
    }

    /// Replace this tick's fresh `reading` by what the controller reads.
    pub fn sense(&mut self, reading: &mut Readings) {
        // Without faults the reading passes untouched (not even `-0.0 + 0.0`).
        for (q, b) in reading.q.iter_mut().zip(&self.bias).filter(|(_, b)| **b != 0.0) {
            *q += b;
        }
        if self.delay > 0 {
            // Before d readings exist, the oldest (the initial one) stands for the missing ones.
            let mut slot =
                if self.history.len() > self.delay { self.history.pop_front() } else { None }.unwrap_or_default();
            slot.copy_from(reading);
            self.history.push_back(slot);
            if let Some(oldest) = self.history.front() {
                reading.copy_from(oldest);
            }
        }
        if self.dropout == 0.0 {
            return;
        }
        let lost = self.rng.random::<f64>() < self.dropout;
        match &mut self.held {
            Some(held) if lost => reading.copy_from(held),
            Some(held) => held.copy_from(reading),
            None => self.held = Some(reading.clone()),
        }
    }

    /// The torques the plant receives at time `t` for the controller's `tau`.
    pub fn actuate(&mut self, t: f64, tau: &[f64]) -> &[f64] {
        self.tau.clear();
        self.tau.extend(tau.iter().zip(&self.limit).map(|(&x, &l)| x.clamp(-l, l)));
        for &(i, from) in &self.failed {
            if t >= from {
                self.tau[i] = 0.0;
            }
        }
        &self.tau
    }

    /// The base stiffness scale at time `t`, when it drifts.
    pub fn base_stiffness_scale(&self, t: f64) -> Option<f64> {
        (self.drift != 0.0).then(|| 1.0 + self.drift * (t / self.duration).clamp(0.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(x: f64) -> Readings {
        Readings { q: vec![x, -x], qd: vec![10.0 * x, 0.0], base_q: vec![x], base_qd: vec![0.0] }
    }

    fn names() -> Vec<String> {
        vec!["a".into(), "b".into()]
    }

    #[test]
    fn delay_hands_over_the_reading_of_d_ticks_ago() {
        let f = Faults { sensor_delay: 2, ..Default::default() };
        let mut inj = Injector::new(Some(&f), &names(), &[1.0, 1.0], 1.0);
        let got: Vec<f64> = (0..6)
            .map(|k| {
                let mut r = reading(k as f64);
                inj.sense(&mut r);
                r.q[0]
            })
            .collect();
        assert_eq!(got, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn dropout_holds_the_last_reading_and_is_seeded() {
        let f = Faults { sensor_dropout: 0.5, seed: 3, ..Default::default() };
        let run = || {
            let mut inj = Injector::new(Some(&f), &names(), &[1.0, 1.0], 1.0);
            (0..200)
                .map(|k| {
                    let mut r = reading(k as f64);
                    inj.sense(&mut r);
                    r.q[0]
                })
                .collect::<Vec<f64>>()
        };
        let a = run();
        assert_eq!(a, run(), "seeded");
        let held = a.windows(2).filter(|w| w[0] == w[1]).count();
        assert!((70..130).contains(&held), "about half the readings are lost: {held} of 199");
        assert!(a.windows(2).all(|w| w[1] >= w[0]), "a held value is an old one, never a new one");
    }

    #[test]
    fn bias_saturation_failure_and_drift() {
        let f = Faults {
            encoder_bias: [("b".to_string(), 90.0)].into(),
            unit: Some(Unit::Deg),
            torque_saturation: Some(0.5),
            failed_actuator: vec![FailedActuator { joint: "a".into(), from: 0.5 }],
            base_stiffness_drift: -0.3,
            ..Default::default()
        };
        let mut inj = Injector::new(Some(&f), &names(), &[10.0, f64::INFINITY], 2.0);
        let mut r = reading(0.0);
        inj.sense(&mut r);
        assert!((r.q[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(inj.actuate(0.1, &[20.0, -1e4]), [5.0, -1e4]);
        assert_eq!(inj.actuate(0.5, &[1.0, 1.0]), [0.0, 1.0]);
        assert_eq!(inj.base_stiffness_scale(1.0), Some(0.85));
        assert_eq!(inj.base_stiffness_scale(2.0), Some(0.7));
        assert_eq!(Injector::new(None, &names(), &[1.0, 1.0], 1.0).base_stiffness_scale(1.0), None);
    }

    #[test]
    fn every_bad_value_names_its_field() {
        let f = Faults {
            sensor_delay: 5000,
            sensor_dropout: 1.0,
            encoder_bias: [("c".to_string(), 1.0)].into(),
            torque_saturation: Some(0.0),
            failed_actuator: vec![FailedActuator { joint: "a".into(), from: 3.0 }],
            base_stiffness_drift: -1.0,
            ..Default::default()
        };
        let fields: Vec<String> = f.validate(&names(), 2.0).into_iter().map(|e| e.field).collect();
        assert_eq!(
            fields,
            [
                "sensor_delay",
                "sensor_dropout",
                "encoder_bias.c",
                "encoder_bias",
                "torque_saturation",
                "failed_actuator[0].from",
                "base_stiffness_drift"
            ]
        );
        assert!(Faults::default().validate(&names(), 1.0).is_empty());
    }
}
