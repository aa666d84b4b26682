//! Helpers shared by the plant tests (included with `#[path]`; also built as
//! its own empty test target).
#![allow(dead_code, non_snake_case)]

use std::path::PathBuf;

use rns_controller::Model;
use rns_harness::plant::{PlantKind, PlantOptions};

pub fn model_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models").join(format!("{name}.toml"))
}

pub fn load(name: &str) -> Model {
    Model::load(model_path(name)).expect("model loads")
}

pub fn options(kind: PlantKind, dt: f64, substeps: usize) -> PlantOptions {
    PlantOptions { kind, dt, substeps, ..PlantOptions::default() }
}

/// A small deterministic generator for test configurations (xorshift64*).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

use rns_controller::coupling::{crba_independent, gravity_independent};
use rns_controller::{Data, IndependentData};
use rns_harness::plant::{Plant, PlantError};

/// The paper-like experiment: from pose `arms_extended`, settle for `T_SETTLE`,
/// then right_arm_joint_2 moves +30° in 0.55 s along a cubic; a joint PD with
/// gravity compensation (reduced gravity `Sᵀ g` from the model at the sensed
/// state) holds every other joint.
pub const T_SETTLE: f64 = 0.2;
pub const T_MOVE: f64 = 0.55;

pub struct PaperRun {
    pub t: Vec<f64>,
    /// Base torques (roll, pitch) per control period.
    pub base_tau: Vec<[f64; 2]>,
}

impl PaperRun {
    /// Peak |τ_roll| over the motion and after it.
    pub fn peak_roll(&self) -> f64 {
        self.t.iter().zip(&self.base_tau).filter(|(t, _)| **t >= T_SETTLE).fold(0.0f64, |a, (_, b)| a.max(b[0].abs()))
    }
    /// max |Δτ_roll| against another run sampled at the same times, from T_SETTLE on.
    pub fn max_diff_roll(&self, other: &PaperRun) -> f64 {
        self.t
            .iter()
            .zip(self.base_tau.iter().zip(&other.base_tau))
            .filter(|(t, _)| **t >= T_SETTLE)
            .fold(0.0f64, |a, (_, (x, y))| a.max((x[0] - y[0]).abs()))
    }
}

pub fn q0_paper(model: &Model) -> Vec<f64> {
    model.pose("arms_extended").expect("pose arms_extended").as_slice().to_vec()
}

pub fn paper_run(model: &Model, plant: &mut dyn Plant, period: f64, t_end: f64) -> Result<PaperRun, PlantError> {
    let nb = model.nb();
    let nq = model.nq();
    let q0 = q0_paper(model);
    let j = model.independent_index("right_arm_joint_2").expect("joint") - nb;
    let mut data = Data::new(model);
    let mut ind = IndependentData::new(model);
    crba_independent(model, &mut data, &mut ind, &q0);
    let kp: Vec<f64> = model.independent_names()[nb..]
        .iter()
        .map(|name| {
            let k = name.rsplit('_').next().unwrap().parse::<usize>().unwrap();
            if name.starts_with("torso") {
                1500.0
            } else if name.starts_with("right_arm") {
                [700.0, 700.0, 500.0, 500.0, 200.0, 300.0, 300.0][k - 1]
            } else {
                [300.0, 300.0, 200.0, 200.0, 100.0, 100.0, 100.0][k - 1]
            }
        })
        .collect();
    // Table-I-like stiffnesses, capped so that every joint's closed loop stays
    // well inside the 1 kHz sampling (ω_n ≤ 60 rad/s against the effective
    // inertia 1/(H⁻¹)_kk; the model has no rotor inertia), damping ratio 0.7.
    let Hinv = ind.H.clone().try_inverse().expect("H_ind invertible");
    let I_eff: Vec<f64> = (0..nq - nb).map(|k| 1.0 / Hinv[(nb + k, nb + k)]).collect();
    let kp: Vec<f64> = (0..nq - nb).map(|k| kp[k].min(I_eff[k] * 60.0 * 60.0)).collect();
    let kd: Vec<f64> = (0..nq - nb).map(|k| 2.0 * 0.7 * (kp[k] * I_eff[k]).sqrt()).collect();
    let mut run = PaperRun { t: Vec::new(), base_tau: Vec::new() };
    let mut q_ind = vec![0.0; nq];
    let mut tau = vec![0.0; nq - nb];
    let steps = (t_end / period).round() as usize;
    let dq = 30f64.to_radians();
    for _ in 0..steps {
        let s = plant.sensors();
        let t = s.t;
        q_ind[..nb].copy_from_slice(s.base_q.as_slice());
        q_ind[nb..].copy_from_slice(s.q.as_slice());
        gravity_independent(model, &mut data, &mut ind, &q_ind);
        for k in 0..nq - nb {
            let mut qd_des = 0.0;
            let mut q_des = q0[nb + k];
            if k == j {
                let x = ((t - T_SETTLE) / T_MOVE).clamp(0.0, 1.0);
                q_des += dq * (3.0 * x * x - 2.0 * x * x * x);
                if (0.0..1.0).contains(&x) && t >= T_SETTLE {
                    qd_des = dq * (6.0 * x - 6.0 * x * x) / T_MOVE;
                }
            }
            tau[k] = ind.g[nb + k] + kp[k] * (q_des - s.q[k]) + kd[k] * (qd_des - s.qd[k]);
        }
        run.t.push(t);
        run.base_tau.push([s.base_tau[0], s.base_tau[1]]);
        plant.step(&tau, period)?;
    }
    Ok(run)
}
