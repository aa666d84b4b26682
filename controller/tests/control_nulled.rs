//! `nulled_base`: on a free-floating base, nulling only the attitude rows
//! (the position rows eliminated as free coordinates) keeps the attitude
//! acceleration at zero when the plant is the controller's own rigid model.

mod common;

use common::model;
use nalgebra::DVector;
use rns_controller::control::{Controller, ControllerConfig, KdPolicy, Measured, Reference};
use rns_controller::{coupling, Data, IndependentData};

#[test]
fn attitude_rows_nulled_give_zero_attitude_acceleration() {
    let m = model("ets7");
    let (nb, nq) = (m.nb(), m.nq());
    let na = nq - nb;
    let q = m.pose("ready").unwrap().clone();
    let qa: Vec<f64> = q.as_slice()[nb..].to_vec();
    let zero = vec![0.0; na];
    let accel = |nulled: Vec<String>| {
        let cfg = ControllerConfig {
            law: "rns".into(),
            driven: vec!["arm_distal".into()],
            compensating: vec!["arm_proximal".into()],
            kp: vec![100.0; na],
            kd: KdPolicy::Constant { kd: vec![10.0; na] },
            nulled_base: nulled,
            ..Default::default()
        };
        let mut ctl = Controller::new(m.clone(), cfg).unwrap();
        let bq = q.as_slice()[..nb].to_vec();
        let bqd = vec![0.0; nb];
        let meas = Measured { q: &qa, qd: &zero, base_q: &bq, base_qd: &bqd };
        ctl.reset(&meas);
        // At rest on the reference, so the PD is zero and τ is the feedforward.
        let q_r = qa[3..6].to_vec();
        let r = Reference { q_r: &q_r, qd_r: &[0.0; 3], qdd_r: &[2.0, -1.0, 1.5] };
        let tau_a = ctl.tick(0.0, &meas, &r).unwrap().tau.clone();
        let mut tau = DVector::zeros(nq);
        tau.rows_mut(nb, na).copy_from(&tau_a);
        // The rigid own-model plant: every base coordinate free (no springs on ets7).
        let (mut d, mut ind) = (Data::new(&m), IndependentData::new(&m));
        coupling::forward_dynamics_independent(&m, &mut d, &mut ind, q.as_slice(), &vec![0.0; nq], tau.as_slice())
            .unwrap();
        ind.qdd
    };
    let all = accel(vec![]);
    let attitude = accel(vec!["float_roll".into(), "float_pitch".into(), "float_yaw".into()]);
    let att = |a: &DVector<f64>| a.rows(3, 3).norm();
    println!(
        "attitude acceleration: all rows nulled (rank-deficient, damped) {:.3e}, attitude rows {:.3e}",
        att(&all),
        att(&attitude)
    );
    // Measured 2e-14 rad/s² for the attitude rows (all six rows, damped: 1.3e-3).
    assert!(att(&attitude) < 1e-9, "attitude acceleration {:e}", att(&attitude));
    assert!(att(&all) > 1e3 * att(&attitude), "nulling all six rows with three joints cannot do this");
}
