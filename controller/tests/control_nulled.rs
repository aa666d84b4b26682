//! `nulled_base`: on a free-floating base, nulling only the attitude rows
//! (the position rows eliminated as free coordinates) keeps the attitude
//! acceleration at zero when the plant is the controller's own rigid model;
//! and the reference's coupling momentum there is the free-floating one.
//! Also the holonomy plan of `rns_return` and its sharing
//! (control/plan_cache.rs): a plan is shared by inputs that are equal in
//! every field (the preview's identity included), and by nothing else.
#![allow(non_snake_case)]

mod common;

use common::model;
use nalgebra::DVector;
use rns_controller::control::{
    BuildContext, ControlError, ControlLaw, Controller, ControllerConfig, KdPolicy, LawSpec, Measured, Preview,
    Reference, Registry, Tick, VelocityTerm,
};
use rns_controller::{coupling, Data, IndependentData};
use std::sync::Arc;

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

/// What the momentum probe saw: (p̂ from the tick, H, q̇ᵈ, nulled rows).
type MomentumSeen = (DVector<f64>, nalgebra::DMatrix<f64>, DVector<f64>, Vec<usize>);
static MOMENTUM: std::sync::Mutex<Option<MomentumSeen>> = std::sync::Mutex::new(None);

#[derive(Debug, Default, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
struct NoParams {}

/// Sets a compensating desired velocity and reads `reference_coupling_momentum`.
struct MomentumProbe;

impl ControlLaw for MomentumProbe {
    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        let nc = tick.partition().c.len();
        let qd_c = DVector::from_fn(nc, |i, _| 0.7 - 0.45 * i as f64);
        tick.set_compensating_desired(&DVector::zeros(nc).add_scalar(0.3), &qd_c);
        tick.dynamics(VelocityTerm::Desired)?;
        let mut p = DVector::zeros(3);
        tick.reference_coupling_momentum(&mut p)?;
        let v = tick.coupling_view()?;
        *MOMENTUM.lock().unwrap() = Some((p, v.H.clone(), v.qd_des.clone(), v.rows.to_vec()));
        tick.rns_acceleration()?;
        tick.feedforward()?;
        tick.pd()
    }
}

/// `Tick::reference_coupling_momentum` on a free base (attitude rows nulled,
/// position rows free) is the momentum of the whole free-floating system on
/// the nulled rows: with ν_N = 0 and the free base velocity ν_F that keeps
/// the free rows' momentum zero (H_FF ν_F = −H_Fa q̇ᵈ_a, solved densely here
/// by LU), p̂ = (H q̇)_N, and (H q̇)_F = 0.
#[test]
fn the_reference_coupling_momentum_is_the_free_floating_momentum() {
    let m = model("ets7");
    let (nb, nq) = (m.nb(), m.nq());
    let na = nq - nb;
    let mut reg = Registry::builtin();
    reg.register(LawSpec::new("momentum_probe", "p̂ and what it is made of", |_: &BuildContext, _: NoParams| {
        Ok(Box::new(MomentumProbe) as Box<dyn ControlLaw>)
    }))
    .unwrap();
    let cfg = ControllerConfig {
        law: "momentum_probe".into(),
        driven: vec!["arm_distal".into()],
        compensating: vec!["arm_proximal".into()],
        kp: vec![100.0; na],
        kd: KdPolicy::Constant { kd: vec![10.0; na] },
        nulled_base: vec!["float_roll".into(), "float_pitch".into(), "float_yaw".into()],
        ..Default::default()
    };
    let mut ctl = Controller::with_registry(m.clone(), cfg, &reg).unwrap();
    let q = m.pose("ready").unwrap().clone();
    let qa: Vec<f64> = q.as_slice()[nb..].to_vec();
    let (bq, zero_b) = (q.as_slice()[..nb].to_vec(), vec![0.0; nb]);
    let meas = Measured { q: &qa, qd: &vec![0.0; na], base_q: &bq, base_qd: &zero_b };
    let q_r = qa[3..6].to_vec();
    let r = Reference { q_r: &q_r, qd_r: &[0.4, -0.9, 0.2], qdd_r: &[0.0; 3] };
    ctl.tick(0.0, &meas, &r).unwrap();
    let (p, H, qd_des, rows) = MOMENTUM.lock().unwrap().take().unwrap();
    let free: Vec<usize> = (0..nb).filter(|k| !rows.contains(k)).collect();
    let mut qd = qd_des.clone();
    for &b in &rows {
        qd[b] = 0.0;
    }
    let H_FF = nalgebra::DMatrix::from_fn(free.len(), free.len(), |i, j| H[(free[i], free[j])]);
    let rhs = DVector::from_fn(free.len(), |i, _| -(nb..nq).map(|k| H[(free[i], k)] * qd[k]).sum::<f64>());
    let nu_F = H_FF.lu().solve(&rhs).unwrap();
    for (i, &f) in free.iter().enumerate() {
        qd[f] = nu_F[i];
    }
    let h = &H * &qd;
    let h_N = DVector::from_iterator(rows.len(), rows.iter().map(|&b| h[b]));
    let h_F = free.iter().map(|&f| h[f].abs()).fold(0.0, f64::max);
    let err = (&p - &h_N).amax() / h_N.amax();
    println!(
        "p̂ {:.6} against the free-floating momentum {:.6}: relative {err:.1e} (free rows {h_F:.1e})",
        p.transpose(),
        h_N.transpose()
    );
    // The probe's velocities are not reactionless: p̂ is far from zero.
    assert!(h_N.amax() > 1e-2, "momentum too small to test: {h_N}");
    // Measured ~1e-16; the bound leaves room for the two solves' rounding.
    assert!(err < 1e-12 && h_F < 1e-12 * H.amax(), "p̂ {p} vs {h_N} ({err:e}), free rows {h_F:e}");
}

/// The holonomy plan of `rns_return` (control/holonomy_plan.rs) on the
/// ETS-VII-like robot with one redundant direction: its path is reactionless
/// (checked with the full mass matrix and a dense Schur complement, not the
/// planner's code), starts at home and at rest, and its predicted return ends
/// nearer home than the same return without a plan.
#[test]
fn the_holonomy_plan_is_reactionless_and_returns_nearer_home() {
    use rns_controller::control::holonomy_plan::{plan, PlanInput};
    use rns_controller::partition::Partition;
    use rns_controller::reduced_coupling::CouplingStart;
    let m = model("ets7-redundant");
    let nb = m.nb();
    let q0 = m.pose("ready").unwrap().clone();
    let p = Partition::new(&m, &["arm_wrist"], &["arm_proximal"]).unwrap();
    // Joint 5 by 40° in 1 s from t = 0.1 (cubic), joint 6 at rest.
    let reference = common::cubic_then_hold(q0[p.r[0]], q0[p.r[1]], (0.1, 1.0, 40f64.to_radians()));
    let preview = Preview { period: 1e-3, ticks: 3000, reference: &reference, identity: None };
    let rows = [3, 4, 5];
    let input = PlanInput {
        from: CouplingStart { model: &m, partition: &p, rows: &rows, q0: q0.as_slice() },
        preview: &preview,
        basis: 6,
        starts: 4,
        seed: 11,
        speed_weight: 1e-3,
    };
    let plan = plan(&input).unwrap();
    let home: Vec<f64> = p.c.iter().map(|&i| q0[i]).collect();
    let start_err = plan.q[0].iter().zip(&home).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let (first, last) = (plan.qd[0].amax(), plan.qd.last().unwrap().amax());
    // Reactionless: Ĥ_Nc q̇_c + Ĥ_Nr q̇_r on every 50th tick, against |Ĥ_Nr q̇_r|.
    let (mut d, mut worst, mut scale) = (Data::new(&m), 0.0f64, 0.0f64);
    let free = [0usize, 1, 2];
    for k in (1..plan.q.len() - 1).step_by(50) {
        let t = plan.t0 + k as f64 * plan.period;
        let (mut qr, mut qdr, mut qddr) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        reference(t, &mut qr, &mut qdr, &mut qddr);
        let mut q = q0.clone();
        let mut qd = DVector::zeros(m.nq());
        for (j, &i) in p.c.iter().enumerate() {
            q[i] = plan.q[k][j];
            qd[i] = plan.qd[k][j];
        }
        for (j, &i) in p.r.iter().enumerate() {
            q[i] = qr[j];
            qd[i] = qdr[j];
        }
        rns_controller::crba::crba(&m, &mut d, q.as_slice());
        let H = &d.H;
        let H_FF = nalgebra::DMatrix::from_fn(3, 3, |a, b| H[(free[a], free[b])]);
        let h_F = DVector::from_fn(3, |a, _| (nb..m.nq()).map(|i| H[(free[a], i)] * qd[i]).sum::<f64>());
        let nu_F = H_FF.lu().solve(&(-h_F)).unwrap();
        for (a, &f) in free.iter().enumerate() {
            qd[f] = nu_F[a];
        }
        let h = H * &qd;
        let push: f64 = rows.iter().map(|&b| (p.r.iter().map(|&i| H[(b, i)] * qd[i]).sum::<f64>()).abs()).sum();
        worst = worst.max(rows.iter().map(|&b| h[b].abs()).fold(0.0, f64::max));
        scale = scale.max(push);
    }
    println!(
        "plan: residual {:.4} rad (no plan {:.4}), peak null-space speed {:.2} rad/s; momentum {worst:.2e} against the driven push {scale:.2e}; start {start_err:.1e} rad, end speeds {first:.1e} / {last:.1e} rad/s",
        plan.residual, plan.residual_unplanned, plan.peak_speed
    );
    assert!(
        plan.residual < 0.5 * plan.residual_unplanned,
        "the plan does not help: {} vs {}",
        plan.residual,
        plan.residual_unplanned
    );
    // Central differences of a 1 ms RK4 path: the momentum is small against
    // what the driven joint alone would cause (measured 6e-4 of it).
    assert!(worst < 1e-2 * scale, "the plan is not reactionless: {worst:e} against {scale:e}");
    assert!(start_err < 1e-12, "the plan does not start at home: {start_err:e}");
    // The end speeds are one-sided differences over one tick of the start and
    // stop acceleration (measured 7.4e-3 and 8.0e-3 rad/s).
    assert!(first < 2e-2 && last < 2e-2, "the plan does not start and end at rest: {first:e} {last:e}");
}

#[test]
fn a_plan_is_shared_by_equal_inputs_only() {
    use rns_controller::control::holonomy_plan::{self, PlanInput};
    use rns_controller::control::plan_cache;
    use rns_controller::partition::Partition;
    use rns_controller::reduced_coupling::CouplingStart;
    let m = model("ets7-redundant");
    let q0 = m.pose("ready").unwrap().as_slice().to_vec();
    let p = Partition::new(&m, &["arm_wrist"], &["arm_proximal"]).unwrap();
    let (q5, q6) = (q0[p.r[0]], q0[p.r[1]]);
    // Joint 5 by 20° in 0.3 s from t = 0.05 (cubic), joint 6 at rest.
    let reference = common::cubic_then_hold(q5, q6, (0.05, 0.3, 20f64.to_radians()));
    let identity = format!("cubic 20 deg from {q5:?}, hold {q6:?} (plan_cache test)");
    let preview = Preview { period: 1e-3, ticks: 500, reference: &reference, identity: Some(&identity) };
    let anonymous = Preview { identity: None, ..preview };
    let rows = [3, 4, 5];
    let input = |preview, q0| PlanInput {
        from: CouplingStart { model: &m, partition: &p, rows: &rows, q0 },
        preview,
        basis: 2,
        starts: 1,
        seed: 11,
        speed_weight: 1e-3,
    };
    let first = plan_cache::plan(&input(&preview, &q0)).unwrap();
    let again = plan_cache::plan(&input(&preview, &q0)).unwrap();
    assert!(Arc::ptr_eq(&first, &again), "an equal input shares the plan");
    // The shared plan is the planner's own, bit for bit.
    let direct = holonomy_plan::plan(&input(&preview, &q0)).unwrap();
    assert_eq!((first.q.clone(), first.qd.clone(), first.qdd.clone()), (direct.q, direct.qd, direct.qdd));
    // One bit of one start coordinate is another input.
    let mut nudged = q0.clone();
    nudged[p.c[0]] = f64::from_bits(nudged[p.c[0]].to_bits() + 1);
    let other = plan_cache::plan(&input(&preview, &nudged)).unwrap();
    assert!(!Arc::ptr_eq(&first, &other));
    // Without an identity nothing is shared.
    let a = plan_cache::plan(&input(&anonymous, &q0)).unwrap();
    let b = plan_cache::plan(&input(&anonymous, &q0)).unwrap();
    assert!(!Arc::ptr_eq(&a, &b) && !Arc::ptr_eq(&a, &first));
    assert_eq!(a.q, first.q, "the same plan, computed again");
}
