//! The tick bench's setup (`benches/tick.rs`), shared by the examples that
//! profile its calls: Justin at `arms_extended`, the bench's controller
//! configuration, and its 3 kHz path of measured states.

use rns_controller::control::{Controller, ControllerConfig, KdPolicy};
use rns_controller::Model;

/// The measured base deflection and rate, and the driven reference's
/// velocity and acceleration, of every state of the path.
pub const BASE: [f64; 2] = [1e-4, -2e-4];
pub const QD_R: [f64; 7] = [0.5; 7];
pub const QDD_R: [f64; 7] = [3.0; 7];
/// States of the path (one second at 3 kHz).
pub const N: usize = 3000;

/// The Justin model and its actuated `arms_extended` pose.
pub fn justin() -> (Model, Vec<f64>) {
    let m = Model::load(format!("{}/../models/justin.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let q0 = m.pose("arms_extended").unwrap().as_slice()[m.nb()..].to_vec();
    (m, q0)
}

/// The bench's controller: `rns`, the right arm driven, torso and left arm
/// compensating, Kp 300 on every joint, the given Kd.
pub fn controller(m: &Model, kd: KdPolicy) -> Controller {
    let cfg = ControllerConfig {
        law: "rns".into(),
        driven: vec!["right_arm".into()],
        compensating: vec!["torso".into(), "left_arm".into()],
        kp: vec![300.0; m.nq() - m.nb()],
        kd,
        ..Default::default()
    };
    Controller::new(m.clone(), cfg).unwrap()
}

/// State i of the path from the actuated pose q0: the joints' position and
/// velocity and the driven joints' reference position.
pub fn state(q0: &[f64], i: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let t = i as f64 / 3000.0;
    let na = q0.len();
    let q = (0..na).map(|k| q0[k] + 0.3 * (2.0 * t + 0.3 * k as f64).sin()).collect();
    let qd = (0..na).map(|k| 0.6 * (2.0 * t + 0.3 * k as f64).cos()).collect();
    let q_r = (3..10).map(|k| q0[k] + 0.3 * (2.0 * t).sin()).collect();
    (q, qd, q_r)
}
