//! `rns_feedback`: the feedback routed through the Reaction Null Space causes
//! no base reaction on the controller's own rigid model (base held), except
//! the deliberate range-space return; and a closed-loop run on the own model
//! with the spring base measures the trade-off between residual base torque
//! and the compensating subsystem's final error.
#![allow(non_snake_case)]

mod common;

use common::*;
use nalgebra::DVector;
use rns_controller::control::{Controller, ControllerConfig, KdFrom, KdPolicy, Measured, Reference, VelocityTerm};
use rns_controller::coupling::{forward_dynamics_independent, gravity_independent};
use rns_controller::partition::{Partition, Set};
use rns_controller::{Data, IndependentData, Model};

const DRIVEN: &[&str] = &["right_arm"];
const COMP: &[&str] = &["left_arm"]; // torso held: exercises the o set too

fn perturbed_state(m: &Model) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let nb = m.nb();
    let q_a0: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    let na = q_a0.len();
    let q_a: Vec<f64> = (0..na).map(|k| q_a0[k] + 0.02 * ((k * 7 % 5) as f64 - 2.0)).collect();
    let qd_a: Vec<f64> = (0..na).map(|k| 0.2 * ((k * 3 % 7) as f64 - 3.0)).collect();
    (q_a0, q_a, qd_a)
}

#[test]
fn feedback_through_the_rns_causes_no_base_reaction() {
    let m = justin();
    let nb = m.nb();
    let (q_a0, q_a, qd_a) = perturbed_state(&m);
    let r_idx = actuated_of(&m, DRIVEN);
    let q_r: Vec<f64> = r_idx.iter().map(|&k| q_a0[k] + 0.05).collect();
    let qd_r = [0.5; 7];
    let qdd_r = [2.0; 7];
    let z = [0.0; 2];
    let q = full_q(&m, &z, &q_a);
    let mut results = Vec::new();
    // (mode, ω_ret, range_damping): the default damps the coupling momentum,
    // "velocity" the raw compensating velocity (the braking term of issue 11).
    for (mode, omega, damping) in [
        ("rns", 0.0, "momentum"),
        ("rns_feedback", 0.0, "momentum"),
        ("rns_feedback", 2.0, "momentum"),
        ("rns_feedback", 2.0, "velocity"),
    ] {
        for kd in [
            KdPolicy::Constant { kd: justin_kp(&m).iter().map(|k| 0.1 * k).collect() },
            KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled },
        ] {
            let mut cfg = justin_config(&m, mode, DRIVEN, COMP);
            cfg.kd = kd;
            cfg.velocity_term = VelocityTerm::Measured;
            if mode == "rns_feedback" {
                cfg.params = feedback_params(omega, 0.0);
                cfg.params.insert("range_damping".into(), toml::Value::String(damping.into()));
            }
            let mut ctl = Controller::new(m.clone(), cfg).unwrap();
            let rest = Measured { q: &q_a0, qd: &vec![0.0; q_a.len()], base_q: &z, base_qd: &z };
            ctl.reset(&rest);
            // One tick at rest first: rns_feedback takes p₀ = H_ba q̇_a = 0 there.
            ctl.tick(0.0, &rest, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).unwrap();
            let meas = Measured { q: &q_a, qd: &qd_a, base_q: &z, base_qd: &z };
            ctl.tick(1e-3, &meas, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).unwrap();
            let out = ctl.predict_base_reaction().unwrap();
            let reaction = held_base_reaction(&m, &q, &qd_a, &out.tau);
            let pred_err = (&reaction - &out.diagnostics.predicted_base_reaction).amax();
            // The deliberate reaction of the range-space return, H_bc r:
            // −ω² H_bc e_c plus its damping, −2ω H_bc ė_c on the raw velocity,
            // or −2ω (p − p₀) on the coupling momentum p = H_ba q̇_a (p₀ = 0,
            // from the tick at rest).
            let p = Partition::new(&m, DRIVEN, COMP).unwrap();
            let H = H_of(&m, &q);
            let H_bc = p.block(&H, Set::B, Set::C);
            let (e_c, ed_c): (Vec<f64>, Vec<f64>) =
                p.c.iter().map(|&i| (q_a[i - nb] - q_a0[i - nb], qd_a[i - nb])).unzip();
            let (e_c, ed_c) = (DVector::from_vec(e_c), DVector::from_vec(ed_c));
            let momentum = DVector::from_fn(nb, |i, _| (0..q_a.len()).map(|k| H[(i, nb + k)] * qd_a[k]).sum::<f64>());
            let expected = match damping {
                "velocity" => &H_bc * (&e_c * (-omega * omega) - &ed_c * (2.0 * omega)),
                _ => &H_bc * &e_c * (-omega * omega) - momentum * (2.0 * omega),
            };
            let err = (&reaction - &expected).amax();
            println!(
                "{mode:?} omega {omega} {damping}, {:?}: plant reaction {:?}, expected (H_bc r) {:?}, |tau_fb| {:.1}",
                ctl.config().kd,
                reaction.as_slice(),
                expected.as_slice(),
                ctl.output().tau_fb.amax()
            );
            assert!(pred_err < 1e-9, "diagnostic prediction off by {pred_err:e}");
            results.push((mode, omega, damping, err, reaction.amax()));
        }
    }
    for (mode, omega, damping, err, peak) in results {
        match mode {
            // measured 10–25 Nm from the feedback of a few-cm error.
            "rns" => assert!(peak > 1.0, "rns: the feedback should cause a reaction here, got {peak:e}"),
            // measured 1e-13 .. 1.1e-11 Nm, where the same feedback causes
            // 400–600 Nm in rns.
            _ => assert!(err < 1e-10, "rns_feedback omega {omega} {damping}: reaction differs from H_bc r by {err:e}"),
        }
    }
}

/// Justin with the left wrist coupled to the right one (q_l7 = −q_r7): a
/// coupling across branches, so H has no packed LTL form and the constant-Kd
/// diagnostic takes the dense trailing factor. Its predicted base reaction
/// is still the held plant's, under feedback.
#[test]
fn a_coupling_across_branches_predicts_the_held_reaction_with_the_dense_factor() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let urdf = std::fs::read_to_string(dir.join("justin.urdf")).unwrap();
    let variant = std::fs::read_to_string(dir.join("justin.toml")).unwrap();
    // The left arm's group without its (now coupled) wrist joint.
    let group_end = r#""left_arm_joint_6", "left_arm_joint_7"]"#;
    assert!(variant.contains(group_end), "justin.toml's left_arm group changed: update this test");
    let variant = variant.replace(group_end, r#""left_arm_joint_6"]"#)
        + "\n[[coupling]]\njoint = \"left_arm_joint_7\"\nsources = { right_arm_joint_7 = -1.0 }\noffset = 0.0\n";
    let m = Model::from_texts(
        &urdf,
        &dir.join("justin.urdf"),
        &variant,
        std::path::Path::new("justin-wrists.toml"),
        &Default::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(rns_controller::ltl_tree::TreeLtl::for_model(&m).is_none(), "the coupling should make the factor fill in");
    let (q_a0, q_a, qd_a) = perturbed_state(&m);
    let r_idx = actuated_of(&m, DRIVEN);
    let q_r: Vec<f64> = r_idx.iter().map(|&k| q_a0[k] + 0.05).collect();
    let (qd_r, qdd_r, z) = ([0.5; 7], [2.0; 7], [0.0; 2]);
    let q = full_q(&m, &z, &q_a);
    for kd in [
        KdPolicy::Constant { kd: justin_kp(&m).iter().map(|k| 0.1 * k).collect() },
        KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled },
    ] {
        let mut cfg = justin_config(&m, "rns", DRIVEN, COMP);
        cfg.kd = kd.clone();
        cfg.velocity_term = VelocityTerm::Measured;
        let mut ctl = Controller::new(m.clone(), cfg).unwrap();
        ctl.reset(&Measured { q: &q_a0, qd: &vec![0.0; q_a.len()], base_q: &z, base_qd: &z });
        let meas = Measured { q: &q_a, qd: &qd_a, base_q: &z, base_qd: &z };
        ctl.tick(0.0, &meas, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).unwrap();
        let out = ctl.predict_base_reaction().unwrap();
        let reaction = held_base_reaction(&m, &q, &qd_a, &out.tau);
        let err = (&reaction - &out.diagnostics.predicted_base_reaction).amax();
        println!("{kd:?}: plant reaction {:?}, prediction off by {err:e}", reaction.as_slice());
        // The feedback of the perturbed state does cause a reaction here
        // (rns routes none of it), so the check is not on zeros.
        assert!(reaction.amax() > 1.0, "reaction only {:e} Nm", reaction.amax());
        assert!(err < 1e-9, "{kd:?}: diagnostic prediction off by {err:e}");
    }
}

/// A closed-loop run on the controller's own model with the spring base:
/// the paper's motion (right arm joint 2, 30° in 0.55 s, cubic), simulated
/// to 2.0 s. Returns (peak |Δτ_roll| in 0–0.7 s, peak |Δτ_roll| in 0.7–2 s,
/// max |q_c − q_c0| at 2 s, max |e_r| at 2 s).
fn closed_loop(cfg: ControllerConfig) -> (f64, f64, f64, f64) {
    let m = justin();
    let nb = m.nb();
    let nq = m.nq();
    let na = nq - nb;
    let q_a0: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    let (kb, db): (Vec<f64>, Vec<f64>) = m.base.iter().map(|b| (b.stiffness, b.damping)).unzip();
    let (mut d, mut ind) = (Data::new(&m), IndependentData::new(&m));
    // Static equilibrium of the base: K Δξ + g_b(Δξ) = 0 (fixed point, K ≫ m g h).
    let mut q = full_q(&m, &[0.0; 2], &q_a0);
    for _ in 0..20 {
        gravity_independent(&m, &mut d, &mut ind, q.as_slice());
        for i in 0..nb {
            q[i] = -ind.g[i] / kb[i];
        }
    }
    let spring = |q: &DVector<f64>, qd: &DVector<f64>, i: usize| kb[i] * q[i] + db[i] * qd[i];
    let tau0: Vec<f64> = (0..nb).map(|i| spring(&q, &DVector::zeros(nq), i)).collect();
    let mut qd = DVector::zeros(nq);
    let r_idx = actuated_of(&m, DRIVEN);
    let comp_idx = actuated_of(&m, &cfg.compensating.iter().map(String::as_str).collect::<Vec<_>>());
    let mut ctl = Controller::new(m.clone(), cfg).unwrap();
    let (h_c, sub) = (1.0 / 3000.0, 4);
    let h = h_c / sub as f64;
    let (T, dq, t_end) = (0.55, 30f64.to_radians(), 2.0);
    let q_r0: Vec<f64> = r_idx.iter().map(|&k| q_a0[k]).collect();
    let (mut peak_acc, mut peak_settle) = (0.0_f64, 0.0_f64);
    let mut tau = DVector::zeros(nq);
    let steps = (t_end / h_c) as usize;
    let mut e_r_end = 0.0;
    for step in 0..=steps {
        let t = step as f64 * h_c;
        let s = (t / T).min(1.0);
        let (pos, vel, acc) = if t < T {
            (3.0 * s * s - 2.0 * s.powi(3), (6.0 * s - 6.0 * s * s) / T, (6.0 - 12.0 * s) / (T * T))
        } else {
            (1.0, 0.0, 0.0)
        };
        let mut q_r = q_r0.clone();
        let mut qd_r = vec![0.0; 7];
        let mut qdd_r = vec![0.0; 7];
        q_r[1] += dq * pos;
        qd_r[1] = dq * vel;
        qdd_r[1] = dq * acc;
        let (qb, qdb) = (q.as_slice()[..nb].to_vec(), qd.as_slice()[..nb].to_vec());
        let (qa, qda) = (q.as_slice()[nb..].to_vec(), qd.as_slice()[nb..].to_vec());
        let meas = Measured { q: &qa, qd: &qda, base_q: &qb, base_qd: &qdb };
        if step == 0 {
            ctl.reset(&meas);
        }
        let out = ctl.tick(t, &meas, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).unwrap();
        tau.rows_mut(nb, na).copy_from(&out.tau);
        e_r_end = r_idx.iter().enumerate().map(|(j, &k)| (qa[k] - q_r[j]).abs()).fold(0.0, f64::max);
        for _ in 0..sub {
            for i in 0..nb {
                tau[i] = -spring(&q, &qd, i);
            }
            forward_dynamics_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), tau.as_slice()).unwrap();
            qd += h * &ind.qdd;
            q += h * &qd;
        }
        let roll = (spring(&q, &qd, 0) - tau0[0]).abs();
        if t < 0.7 {
            peak_acc = peak_acc.max(roll);
        } else {
            peak_settle = peak_settle.max(roll);
        }
    }
    let e_c = comp_idx.iter().map(|&k| (q[nb + k] - q_a0[k]).abs()).fold(0.0, f64::max);
    (peak_acc, peak_settle, e_c, e_r_end)
}

/// A few seconds (the controller crate is optimised in test builds);
/// `--nocapture` prints the trade-off table.
#[test]
fn closed_loop_trade_off_on_the_own_model() {
    let m = justin();
    let base = |mode: &str, vt: VelocityTerm, omega: f64, km: f64| {
        let mut c = justin_config(&m, mode, DRIVEN, &["torso", "left_arm"]);
        c.kd = KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled };
        c.velocity_term = vt;
        if mode == "rns_feedback" {
            c.params = feedback_params(omega, km);
        }
        c
    };
    let cases = [
        ("off", base("off", VelocityTerm::Desired, 0.0, 0.0)),
        ("rns", base("rns", VelocityTerm::Desired, 0.0, 0.0)),
        ("rns_feedback w=0", base("rns_feedback", VelocityTerm::Measured, 0.0, 0.0)),
        ("rns_feedback w=0.5", base("rns_feedback", VelocityTerm::Measured, 0.5, 0.0)),
        ("rns_feedback w=1", base("rns_feedback", VelocityTerm::Measured, 1.0, 0.0)),
        ("rns_feedback w=3", base("rns_feedback", VelocityTerm::Measured, 3.0, 0.0)),
        ("rns_feedback w=1 km=5", base("rns_feedback", VelocityTerm::Measured, 1.0, 5.0)),
        ("rns_feedback w=1 km=20", base("rns_feedback", VelocityTerm::Measured, 1.0, 20.0)),
        ("rns track", {
            let mut c = base("rns", VelocityTerm::Desired, 0.0, 0.0);
            c.compensating_reference = rns_controller::control::CompensatingReference::Track;
            c
        }),
        ("rns_feedback w=1 desired-c", base("rns_feedback", VelocityTerm::Desired, 1.0, 0.0)),
    ];
    println!(
        "{:<28} {:>14} {:>14} {:>12} {:>12}",
        "case", "roll 0-0.7 Nm", "roll 0.7-2 Nm", "|e_c| 2s rad", "|e_r| 2s rad"
    );
    let mut res = Vec::new();
    for (name, cfg) in cases {
        let r = closed_loop(cfg);
        println!("{name:<28} {:>14.3} {:>14.3} {:>12.2e} {:>12.2e}", r.0, r.1, r.2, r.3);
        res.push(r);
    }
    let (off, rns, fb0, _fb05, fb1, fb3) = (res[0], res[1], res[2], res[3], res[4], res[5]);
    // The paper's result on the own model: rns cuts the acceleration-phase
    // reaction (measured 139 -> 92 Nm only: the stiff torso PD, Kp = 1500,
    // fights the compensating feedforward under `Regulate`).
    assert!(rns.0 < 0.8 * off.0, "rns {:.2} vs off {:.2}", rns.0, off.0);
    // Routing the feedback through the RNS cuts it further.
    assert!(fb1.0 < rns.0, "rns_feedback {:.3} vs rns {:.3}", fb1.0, rns.0);
    // The range-space return trades residual reaction for final error.
    assert!(fb3.2 < fb0.2 && fb1.2 < fb0.2, "range return should reduce the final compensating error");
}
