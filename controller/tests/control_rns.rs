//! The paper's law (modes off and rns): zero base reaction on the
//! controller's own rigid model, the RNS projector, eqs. (13)/(14) = (11),
//! and the detection of a singular H_bc.
#![allow(non_snake_case)]

mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use rns_controller::control::{Controller, CouplingInverse, Measured, Reference};
use rns_controller::model::{Group, Model};
use rns_controller::partition::{Partition, Set};

const DRIVEN: &[&str] = &["right_arm"];
const COMP_SETS: &[&[&str]] = &[&["left_arm"], &["torso", "left_arm"]];

/// Reference for the right arm of Justin: the paper's motion in joint 2 at
/// the start of the spline (rest, acceleration jump 10.4 rad/s²) or in its
/// middle (peak speed 1.43 rad/s), plus a little on every joint.
fn reference(q_r0: &[f64], mid: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = q_r0.len();
    let mut q = q_r0.to_vec();
    let mut qd = vec![0.0; n];
    let mut qdd: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 - 3.0)).collect();
    qdd[1] = 10.4;
    if mid {
        q[1] += 0.26;
        qd = (0..n).map(|i| 0.05 * i as f64).collect();
        qd[1] = 1.43;
        qdd[1] = 3.0;
    }
    (q, qd, qdd)
}

/// Justin at `arms_extended`: the model, its base size, the full pose, the
/// actuated pose, and the driven joints' actuated indices and pose.
struct Start {
    m: Model,
    nb: usize,
    q0: DVector<f64>,
    q_a0: Vec<f64>,
    r_idx: Vec<usize>,
    q_r0: Vec<f64>,
}

fn start() -> Start {
    let m = justin();
    let nb = m.nb();
    let q0 = m.pose("arms_extended").unwrap().clone();
    let q_a0: Vec<f64> = q0.as_slice()[nb..].to_vec();
    let r_idx = actuated_of(&m, DRIVEN);
    let q_r0: Vec<f64> = r_idx.iter().map(|&k| q_a0[k]).collect();
    Start { m, nb, q0, q_a0, r_idx, q_r0 }
}

#[test]
fn rns_feedforward_gives_zero_base_reaction_and_off_does_not() {
    let Start { m, q_a0, r_idx, q_r0, .. } = start();
    for comp in COMP_SETS {
        for mid in [false, true] {
            let (q_r, qd_r, qdd_r) = reference(&q_r0, mid);
            // The measured state equals the desired one (no feedback): the
            // driven arm on its reference, everything else at rest at the
            // initial pose; the base held at zero deflection.
            let mut q_a = q_a0.clone();
            let mut qd_a = vec![0.0; q_a.len()];
            for (j, &k) in r_idx.iter().enumerate() {
                q_a[k] = q_r[j];
                qd_a[k] = qd_r[j];
            }
            let mut peak = [0.0_f64; 2];
            for (slot, mode) in [(0, "off"), (1, "rns")] {
                let cfg = justin_config(&m, mode, DRIVEN, comp);
                let mut ctl = Controller::new(m.clone(), cfg).unwrap();
                let init = Measured { q: &q_a0, qd: &vec![0.0; q_a.len()], base_q: &[0.0; 2], base_qd: &[0.0; 2] };
                ctl.reset(&init);
                let meas = Measured { q: &q_a, qd: &qd_a, base_q: &[0.0; 2], base_qd: &[0.0; 2] };
                ctl.tick(0.0, &meas, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).unwrap();
                let out = ctl.predict_base_reaction().unwrap();
                assert!(out.tau_fb.norm() < 1e-9, "no feedback expected, |tau_fb| = {:e}", out.tau_fb.norm());
                let reaction = held_base_reaction(&m, &full_q(&m, &[0.0; 2], &q_a), &qd_a, &out.tau);
                // The diagnostic prediction is the same quantity computed inside the law.
                let pred_err = (&reaction - &out.diagnostics.predicted_base_reaction).amax();
                assert!(
                    pred_err < 1e-9,
                    "{comp:?} mid={mid} {mode:?}: predicted vs plant reaction differ by {pred_err:e}"
                );
                peak[slot] = reaction.amax();
                println!(
                    "{comp:?} mid={mid} {mode:?}: base reaction {:.3e}, sigma_min {:.3}",
                    reaction.amax(),
                    out.diagnostics.sigma_min
                );
            }
            // measured: rns 2e-14 .. 8e-14 Nm (of 45–68 Nm cancelled); off 45–68 Nm.
            assert!(peak[1] < 1e-12, "{comp:?} mid={mid}: rns reaction {:e} Nm", peak[1]);
            assert!(
                peak[0] > 10.0,
                "{comp:?} mid={mid}: off reaction only {:e} Nm: the test does not exercise compensation",
                peak[0]
            );
        }
    }
}

#[test]
fn rns_projector_is_a_projector_onto_the_kernel_of_H_bc() {
    let m = justin();
    let q = m.pose("arms_extended").unwrap().clone();
    let H = H_of(&m, &q);
    for comp in COMP_SETS {
        let p = Partition::new(&m, DRIVEN, comp).unwrap();
        let H_bc = p.block(&H, Set::B, Set::C);
        let mut inv = CouplingInverse::new(m.nb());
        inv.update(&H_bc, 1e-3);
        assert!(!inv.damped);
        let Hp = inv.matrix(&H_bc);
        let reference = H_bc.clone().pseudo_inverse(1e-12).unwrap();
        let e_pinv = (&Hp - &reference).amax() / reference.amax();
        let n = H_bc.ncols();
        let P = DMatrix::identity(n, n) - &Hp * &H_bc;
        let e_idem = (&P * &P - &P).amax();
        let e_sym = (&P - P.transpose()).amax();
        let e_null = (&H_bc * &P).amax() / H_bc.amax();
        let rank = n - P.trace().round() as usize;
        println!("{comp:?}: sigma {:.4?}, |H+ - svd H+|/|H+| {e_pinv:.1e}, P²-P {e_idem:.1e}, P-Pᵀ {e_sym:.1e}, H_bc P {e_null:.1e}", inv.sigma.as_slice());
        // measured 1e-17 .. 3.5e-15 for all four.
        assert!(e_pinv < 1e-13 && e_idem < 1e-13 && e_sym < 1e-13 && e_null < 1e-13);
        // The RNS has dimension nc − nb (15 for torso + left arm: 17 joints − 2).
        assert_eq!(rank, m.nb(), "trace of P = nc − rank(H_bc)");
    }
}

#[test]
fn eqs_13_14_from_reduced_matrices_equal_eq_11_on_the_full_system() {
    let Start { m, nb, q_a0, q_r0, .. } = start();
    let (q_r, qd_r, qdd_r) = reference(&q_r0, true);
    // A measured state off the reference everywhere (so every PD term acts),
    // base deflected and moving (BaseState::Measured).
    let na = q_a0.len();
    let q_a: Vec<f64> = (0..na).map(|k| q_a0[k] + 0.01 * ((k * 7 % 5) as f64 - 2.0)).collect();
    let qd_a: Vec<f64> = (0..na).map(|k| 0.1 * ((k * 3 % 7) as f64 - 3.0)).collect();
    let (base_q, base_qd) = ([1e-3, -5e-4], [0.02, -0.01]);
    for comp in COMP_SETS {
        let cfg = justin_config(&m, "rns", DRIVEN, comp);
        let kp = DVector::from_column_slice(&cfg.kp);
        let kd = match &cfg.kd {
            rns_controller::control::KdPolicy::Constant { kd } => DVector::from_column_slice(kd),
            _ => unreachable!(),
        };
        let mut ctl = Controller::new(m.clone(), cfg).unwrap();
        ctl.reset(&Measured { q: &q_a0, qd: &vec![0.0; na], base_q: &base_q, base_qd: &base_qd });
        let meas = Measured { q: &q_a, qd: &qd_a, base_q: &base_q, base_qd: &base_qd };
        let out = ctl.tick(0.0, &meas, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).unwrap().clone();

        // The reduced matrices, with an independent pseudo-inverse (nalgebra SVD).
        let p = Partition::new(&m, DRIVEN, comp).unwrap();
        let q = full_q(&m, &base_q, &q_a);
        let mut d = rns_controller::Data::new(&m);
        let mut ind = rns_controller::IndependentData::new(&m);
        let mut qd = DVector::zeros(m.nq());
        qd.rows_mut(0, nb).copy_from_slice(&base_qd);
        qd.rows_mut(nb, na).copy_from_slice(&qd_a);
        let mut qd_des = DVector::zeros(m.nq());
        for (j, &i) in p.r.iter().enumerate() {
            qd_des[i] = qd_r[j];
        }
        rns_controller::coupling::dynamics_independent(
            &m,
            &mut d,
            &mut ind,
            q.as_slice(),
            qd.as_slice(),
            qd_des.as_slice(),
        );
        let (H, c, g) = (&ind.H, &ind.c, &ind.g);
        let B = p.block(H, Set::B, Set::C).pseudo_inverse(1e-12).unwrap();
        let (H_br, H_rr, H_rc, H_cc) = (p.H_br(H), p.H_rr(H), p.H_rc(H), p.H_cc(H));
        let (c_b, c_r, c_c) = (p.sub(c, Set::B), p.sub(c, Set::R), p.sub(c, Set::C));
        let Ht_rr = &H_rr - &H_rc * &B * &H_br;
        let Ht_rcT = H_rc.transpose() - &H_cc * &B * &H_br;
        let ct_r = &c_r - &H_rc * &B * &c_b;
        let ct_c = &c_c - &H_cc * &B * &c_b;
        let qdd_r = DVector::from_column_slice(&qdd_r);
        let pd = |set: &[usize], des: &dyn Fn(usize) -> (f64, f64)| -> DVector<f64> {
            DVector::from_iterator(
                set.len(),
                set.iter().map(|&i| {
                    let k = i - nb;
                    let (qd_, qdd_) = des(i);
                    -kd[k] * (qd_a[k] - qdd_) - kp[k] * (q_a[k] - qd_)
                }),
            )
        };
        let des_r = |i: usize| {
            let j = p.r.iter().position(|&x| x == i).unwrap();
            (q_r[j], qd_r[j])
        };
        let des_c = |i: usize| (q_a0[i - nb], 0.0);
        let tau_r = &Ht_rr * &qdd_r + &ct_r + p.sub(g, Set::R) + pd(&p.r, &des_r);
        let tau_c = &Ht_rcT * &qdd_r + &ct_c + p.sub(g, Set::C) + pd(&p.c, &des_c);
        let scale = out.tau.amax();
        let e_r = p.r.iter().enumerate().map(|(j, &i)| (tau_r[j] - out.tau[i - nb]).abs()).fold(0.0, f64::max);
        let e_c = p.c.iter().enumerate().map(|(j, &i)| (tau_c[j] - out.tau[i - nb]).abs()).fold(0.0, f64::max);
        println!("{comp:?}: |tau| {scale:.1} Nm, eq (13) residual {e_r:.1e}, eq (14) residual {e_c:.1e}");
        // measured 4e-15 .. 7e-14 Nm on torques up to 340 Nm.
        assert!(e_r < 1e-14 * scale.max(1.0) && e_c < 1e-14 * scale.max(1.0));
        // and eq. (10)
        let qdd_c = -&B * (&H_br * &qdd_r + &c_b);
        let e10 = (&qdd_c - &out.diagnostics.qdd_c).amax();
        assert!(e10 < 1e-10 * qdd_c.amax(), "eq (10) residual {e10:e}");
    }
}

#[test]
fn singular_H_bc_is_detected_and_damped_not_inverted() {
    // (a) Justin, compensating with one left-wrist joint: H_bc is 2×1 and
    //     cannot span roll and pitch reactions (σ_min = 0 structurally).
    // (b) ETS-VII-like free flyer: 6 base coordinates, 3 compensating joints.
    let mut m = justin();
    let idx = m.independent_index("left_arm_joint_7").unwrap();
    m.groups.push(Group { name: "left_wrist".into(), indices: vec![idx] });
    let ets = model("ets7");
    let cases: Vec<(rns_controller::Model, Vec<&str>, Vec<&str>, &str)> = vec![
        (m, vec!["right_arm"], vec!["left_wrist"], "arms_extended"),
        (ets, vec!["arm_distal"], vec!["arm_proximal"], "ready"),
    ];
    for (m, driven, comp, pose) in cases {
        let nb = m.nb();
        let na = m.nq() - nb;
        let q_a: Vec<f64> = m.pose(pose).unwrap().as_slice()[nb..].to_vec();
        let mut cfg = justin_config(&justin(), "rns", &["right_arm"], &["left_arm"]);
        cfg.driven = driven.iter().map(|s| s.to_string()).collect();
        cfg.compensating = comp.iter().map(|s| s.to_string()).collect();
        cfg.kp = vec![100.0; na];
        cfg.kd = rns_controller::control::KdPolicy::Constant { kd: vec![10.0; na] };
        cfg.sigma_threshold = 1e-2;
        let nr = Partition::new(&m, &driven, &comp).unwrap().r.len();
        let mut ctl = Controller::new(m.clone(), cfg).unwrap();
        let z = vec![0.0; nb];
        let meas = Measured { q: &q_a, qd: &vec![0.0; na], base_q: &z, base_qd: &z };
        let r_idx = actuated_of(&m, &driven);
        let q_r: Vec<f64> = r_idx.iter().map(|&k| q_a[k]).collect();
        ctl.tick(0.0, &meas, &Reference { q_r: &q_r, qd_r: &vec![0.0; nr], qdd_r: &vec![5.0; nr] }).unwrap();
        let out = ctl.predict_base_reaction().unwrap();
        let d = &out.diagnostics;
        println!(
            "{} {comp:?}: sigma_min {:e}, condition {:e}, damped {}, |qdd_c| {:.3}",
            m.name,
            d.sigma_min,
            d.condition,
            d.damped,
            d.qdd_c.amax()
        );
        assert!(d.damped, "a singular H_bc must switch to the damped inverse");
        assert!(d.sigma_min < 1e-6 && d.condition.is_infinite(), "sigma_min {:e} must read as 0", d.sigma_min);
        assert!(d.qdd_c.iter().all(|x| x.is_finite()) && out.tau.iter().all(|x| x.is_finite()));
        // The reaction cannot be cancelled: the prediction says so.
        assert!(d.predicted_base_reaction.amax() > 1e-3, "residual reaction {:e}", d.predicted_base_reaction.amax());
    }
    // A well-conditioned set is not damped at the same threshold.
    let m = justin();
    let q_a: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[2..].to_vec();
    let mut ctl = Controller::new(m.clone(), justin_config(&m, "rns", &["right_arm"], &["left_arm"])).unwrap();
    let meas = Measured { q: &q_a, qd: &[0.0; 17], base_q: &[0.0; 2], base_qd: &[0.0; 2] };
    let q_r: Vec<f64> = actuated_of(&m, &["right_arm"]).iter().map(|&k| q_a[k]).collect();
    let out = ctl.tick(0.0, &meas, &Reference { q_r: &q_r, qd_r: &[0.0; 7], qdd_r: &[1.0; 7] }).unwrap();
    println!("justin left_arm: sigma_min {:.4}, condition {:.2}", out.diagnostics.sigma_min, out.diagnostics.condition);
    assert!(!out.diagnostics.damped && out.diagnostics.sigma_min > 0.1);
}

/// The weighted pseudo-inverse: H_bc q̈_c still cancels the reaction, and
/// q̈_c is W⁻¹ H_bcᵀ (H_bc W⁻¹ H_bcᵀ)⁻¹ (−H_br q̈_r − c_b), computed here with
/// nalgebra's dense inverse independently of the controller's factorisations.
#[test]
fn weighted_pseudo_inverses_still_cancel_the_reaction_and_minimise_their_norm() {
    use rns_controller::control::PinvWeights;
    let Start { m, nb, q0, q_a0, q_r0: q_r, .. } = start();
    let (_, qd_r, qdd_r) = reference(&q_r, false);
    let comp = ["torso", "left_arm"];
    let p = Partition::new(&m, DRIVEN, &comp).unwrap();
    let H = H_of(&m, &q0);
    let H_bc = p.block(&H, Set::B, Set::C);
    let rhs = -(p.block(&H, Set::B, Set::R) * DVector::from_column_slice(&qdd_r));
    let nc = p.c.len();
    let kp = justin_kp(&m);
    let diag: Vec<f64> = (0..nc).map(|j| 1.0 + j as f64).collect();
    for (weights, W) in [
        (PinvWeights::Identity, DMatrix::identity(nc, nc)),
        (PinvWeights::Kp, DMatrix::from_diagonal(&DVector::from_iterator(nc, p.c.iter().map(|&i| kp[i - nb])))),
        (PinvWeights::Inertia, p.block(&H, Set::C, Set::C)),
        (PinvWeights::Diagonal(diag.clone()), DMatrix::from_diagonal(&DVector::from_column_slice(&diag))),
    ] {
        let mut cfg = justin_config(&m, "rns", DRIVEN, &comp);
        cfg.pinv_weights = weights.clone();
        let mut ctl = Controller::new(m.clone(), cfg).unwrap();
        let z = vec![0.0; q_a0.len()];
        let meas = Measured { q: &q_a0, qd: &z, base_q: &[0.0; 2], base_qd: &[0.0; 2] };
        ctl.reset(&meas);
        let out = ctl.tick(0.0, &meas, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).unwrap();
        let Wi = W.clone().try_inverse().unwrap();
        let expected = &Wi * H_bc.transpose() * (&H_bc * &Wi * H_bc.transpose()).try_inverse().unwrap() * &rhs;
        let err = (&out.diagnostics.qdd_c - &expected).amax() / expected.amax();
        let reaction = held_base_reaction(&m, &q0, &z, &out.tau);
        println!("{weights:?}: |q̈_c − formula|/|q̈_c| {err:.1e}, base reaction {:.1e} Nm", reaction.amax());
        // measured 1e-15 .. 1e-13 relative; reactions ~1e-13 Nm
        assert!(err < 1e-10, "{weights:?}: q̈_c off by {err:e}");
        assert!(reaction.amax() < 1e-9, "{weights:?}: reaction {:e}", reaction.amax());
    }
}

/// The predicted base reaction is computed on request after a tick: NaN in
/// the tick's output until then (never a stale value), the same bits on a
/// second request, an error before any tick and after a failed one; and a
/// tick that asks for it gives the same τ as one that does not.
#[test]
fn the_predicted_base_reaction_comes_on_request_after_each_tick() {
    let Start { m, q_a0, q_r0, .. } = start();
    let (q_r, qd_r, qdd_r) = reference(&q_r0, true);
    let r = Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r };
    let qd: Vec<f64> = (0..q_a0.len()).map(|k| 0.1 * k as f64).collect();
    let meas = Measured { q: &q_a0, qd: &qd, base_q: &[1e-3, -2e-3], base_qd: &[0.0; 2] };
    for kd_dd in [false, true] {
        let mut cfg = justin_config(&m, "rns", DRIVEN, &["torso", "left_arm"]);
        if kd_dd {
            cfg.kd = rns_controller::control::KdPolicy::DoubleDiagonalization {
                zeta: 0.7,
                from: rns_controller::control::KdFrom::Scaled,
            };
        }
        let (mut asking, mut silent) =
            (Controller::new(m.clone(), cfg.clone()).unwrap(), Controller::new(m.clone(), cfg).unwrap());
        let before = asking.predict_base_reaction().unwrap_err().to_string();
        assert!(before.contains("no tick"), "{before}");
        for k in 0..3 {
            let t = k as f64 * 1e-3;
            let out = asking.tick(t, &meas, &r).unwrap();
            assert!(out.diagnostics.predicted_base_reaction.iter().all(|x| x.is_nan()), "not NaN before the request");
            let first = asking.predict_base_reaction().unwrap().clone();
            let again = asking.predict_base_reaction().unwrap();
            assert!(first.diagnostics.predicted_base_reaction.iter().all(|x| x.is_finite()));
            assert_eq!(&first, again, "a second request changed the output");
            let tau = &silent.tick(t, &meas, &r).unwrap().tau;
            let same = tau.iter().zip(first.tau.iter()).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "kd_dd {kd_dd}: τ depends on whether the last tick's reaction was predicted");
            // The prediction is the feedforward part plus a feedback part
            // (this state has a PD error), so it differs from it.
            let d = &first.diagnostics;
            assert!((&d.predicted_base_reaction - &d.base_reaction_ff).amax() > 1e-6);
        }
        // A failed tick leaves nothing to predict.
        let bad = Measured { q: &q_a0[1..], ..meas };
        assert!(asking.tick(1.0, &bad, &r).is_err());
        let after = asking.predict_base_reaction().unwrap_err().to_string();
        assert!(after.contains("no tick"), "{after}");
    }
}
