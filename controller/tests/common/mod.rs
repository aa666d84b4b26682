//! Shared helpers of the controller's integration tests: models, seeded
//! random states, Justin configurations and a rigid own-model "plant" with
//! the base held still.
#![allow(dead_code, non_snake_case)]

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rns_controller::control::{ControllerConfig, KdPolicy};
use rns_controller::coupling::{crba_independent, gravity_independent, rnea_independent};
use rns_controller::{Data, IndependentData, Model};

pub fn model_path(name: &str) -> String {
    format!("{}/../models/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

pub fn model(name: &str) -> Model {
    Model::load(model_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

pub fn justin() -> Model {
    model("justin")
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed)
}

/// Uniform in [-a, a] per entry.
pub fn random_vec(rng: &mut ChaCha8Rng, n: usize, a: f64) -> DVector<f64> {
    DVector::from_fn(n, |_, _| rng.random_range(-a..=a))
}

/// Max |x| relative to max(|scale|, floor).
pub fn rel(err: f64, scale: f64) -> f64 {
    err / scale.abs().max(1e-300)
}

/// Table I gains (SI) per actuated joint of Justin.
pub fn justin_kp(m: &Model) -> Vec<f64> {
    let right = [700.0, 700.0, 500.0, 500.0, 200.0, 300.0, 300.0];
    let left = [30.0, 30.0, 30.0, 30.0, 12.0, 12.0, 12.0];
    m.independent_names()[m.nb()..]
        .iter()
        .map(|n| {
            let k: usize = n.rsplit('_').next().unwrap().parse().unwrap();
            if n.starts_with("torso") {
                1500.0
            } else if n.starts_with("right") {
                right[k - 1]
            } else {
                left[k - 1]
            }
        })
        .collect()
}

pub fn justin_config(m: &Model, mode: &str, driven: &[&str], compensating: &[&str]) -> ControllerConfig {
    let kp = justin_kp(m);
    ControllerConfig {
        law: mode.into(),
        driven: driven.iter().map(|s| s.to_string()).collect(),
        compensating: compensating.iter().map(|s| s.to_string()).collect(),
        kd: KdPolicy::Constant { kd: kp.iter().map(|k| 0.1 * k).collect() },
        kp,
        ..Default::default()
    }
}

/// The base reaction a rigid plant identical to the model produces under
/// actuated torques `tau_a` with the base held at `q_b`, ν_b = 0:
/// q̈_a = H_aa⁻¹ (τ_a − [C q̇ + g]_a), reaction = [RNEA(q, q̇, [0; q̈_a])]_b − g_b.
/// Computed with RNEA and CRBA only, independently of the control law.
pub fn held_base_reaction(m: &Model, q: &DVector<f64>, qd_a: &[f64], tau_a: &DVector<f64>) -> DVector<f64> {
    let (nb, nq) = (m.nb(), m.nq());
    let na = nq - nb;
    let (mut d, mut ind) = (Data::new(m), IndependentData::new(m));
    let mut qd = DVector::zeros(nq);
    qd.rows_mut(nb, na).copy_from_slice(qd_a);
    let zero = DVector::zeros(nq);
    rnea_independent(m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), zero.as_slice());
    let bias = ind.tau.clone();
    crba_independent(m, &mut d, &mut ind, q.as_slice());
    let H_aa = ind.H.view((nb, nb), (na, na)).into_owned();
    let rhs = tau_a - bias.rows(nb, na);
    let qdd_a = H_aa.cholesky().expect("H_aa positive definite").solve(&rhs);
    let mut qdd = DVector::zeros(nq);
    qdd.rows_mut(nb, na).copy_from(&qdd_a);
    rnea_independent(m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), qdd.as_slice());
    let tau_b = ind.tau.rows(0, nb).into_owned();
    gravity_independent(m, &mut d, &mut ind, q.as_slice());
    tau_b - ind.g.rows(0, nb)
}

/// Independent-coordinate configuration [q_b; q_a].
pub fn full_q(m: &Model, q_b: &[f64], q_a: &[f64]) -> DVector<f64> {
    let mut q = DVector::zeros(m.nq());
    q.rows_mut(0, m.nb()).copy_from_slice(q_b);
    q.rows_mut(m.nb(), q_a.len()).copy_from_slice(q_a);
    q
}

pub fn H_of(m: &Model, q: &DVector<f64>) -> DMatrix<f64> {
    let (mut d, mut ind) = (Data::new(m), IndependentData::new(m));
    crba_independent(m, &mut d, &mut ind, q.as_slice());
    ind.H
}

/// Positions of a group's joints in the actuated vector.
pub fn actuated_of(m: &Model, groups: &[&str]) -> Vec<usize> {
    groups.iter().flat_map(|g| m.group(g).unwrap().indices.iter().map(|&i| i - m.nb()).collect::<Vec<_>>()).collect()
}

/// `[controller.law.rns_feedback]` parameters.
pub fn feedback_params(range_return_omega: f64, momentum_gain: f64) -> toml::Table {
    let mut t = toml::Table::new();
    t.insert("range_return_omega".into(), toml::Value::Float(range_return_omega));
    t.insert("momentum_gain".into(), toml::Value::Float(momentum_gain));
    t
}

/// A two-joint driven reference: the first joint from `q1` by `by` rad in
/// `dur` s from `t0` (cubic), the second held at `q2`; (q, q̇, q̈) into the slices.
pub fn cubic_then_hold(
    q1: f64,
    q2: f64,
    (t0, dur, by): (f64, f64, f64),
) -> impl Fn(f64, &mut [f64], &mut [f64], &mut [f64]) {
    move |t, q, qd, qdd| {
        let s = ((t - t0) / dur).clamp(0.0, 1.0);
        let inside = t > t0 && t < t0 + dur;
        q[0] = q1 + by * (3.0 * s * s - 2.0 * s * s * s);
        qd[0] = if inside { by * 6.0 * s * (1.0 - s) / dur } else { 0.0 };
        qdd[0] = if inside { by * (6.0 - 12.0 * s) / (dur * dur) } else { 0.0 };
        (q[1], qd[1], qdd[1]) = (q2, 0.0, 0.0);
    }
}
