//! testbot (models/README.md): a 102-joint humanoid-like URDF with no base
//! joints, loaded unedited on a spring base and free-floating; its dynamics
//! equal those of its explicit twins, where the variant's base coordinates
//! and locked joints are written out as URDF joints.
#![allow(non_snake_case)]

mod common;

use std::path::Path;

use common::{model, random_vec, rng};
use nalgebra::DVector;
use rns_controller::model::{CableSource, CouplingOrigin};
use rns_controller::variant::{LockSpec, VariantFile};
use rns_controller::{coupling, Data, IndependentData, Model, ModelOverrides};

/// testbot's files live in models/testbot/.
fn models_dir() -> String {
    format!("{}/../models/testbot", env!("CARGO_MANIFEST_DIR"))
}

/// The twin: `testbot_<v>_explicit.urdf` with the variant's base entries as
/// URDF base joints (type, axis, pivot dropped) and no locks.
fn twin(variant: &str) -> Model {
    let dir = models_dir();
    let text = std::fs::read_to_string(format!("{dir}/testbot_{variant}.toml")).unwrap();
    let mut v: VariantFile = toml::from_str(&text).unwrap();
    for b in &mut v.base {
        b.joint_type = None;
        b.axis = None;
        b.pivot = None;
    }
    v.lock = LockSpec::default();
    v.urdf = format!("testbot_{variant}_explicit.urdf");
    let urdf_path = format!("{dir}/{}", v.urdf);
    let urdf = std::fs::read_to_string(&urdf_path).unwrap();
    Model::from_strings(&urdf, Path::new(&urdf_path), &v, Path::new("twin.toml"), &ModelOverrides::default())
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn testbot_loads_unedited_on_a_declared_spring_base() {
    let m = model("testbot/testbot_spring");
    let urdf =
        urdf_rs::read_from_string(&strip(&std::fs::read_to_string(format!("{}/testbot.urdf", models_dir())).unwrap()))
            .unwrap();
    let moving = urdf.joints.iter().filter(|j| j.joint_type != urdf_rs::JointType::Fixed).count();
    assert_eq!(moving, 102);
    assert_eq!(m.locked.len(), 67, "{:?}", m.locked.iter().map(|l| &l.joint).collect::<Vec<_>>());
    assert_eq!(m.nq_full(), 2 + 102 - 67);
    assert_eq!(m.nq(), m.nq_full() - 1, "one mimic left moving");
    assert_eq!(&m.joint_names()[..2], ["base_roll", "base_pitch"]);
    assert!(m.base.iter().all(|b| b.declared));
    // List-form locks hold 0 clamped into the limits.
    let value = |j: &str| m.locked.iter().find(|l| l.joint == j).map(|l| l.value);
    assert_eq!(value("left_eyelid"), Some(0.1));
    assert_eq!(value("backpack_slide"), Some(0.01));
    assert_eq!(value("left_hand_index_distal"), Some(0.0));
    // The right index's mimic is a coupling with a cable chosen from its inertia.
    assert_eq!(m.couplings.len(), 1);
    let c = &m.couplings[0];
    assert_eq!(m.bodies[c.joint].joint, "right_hand_index_distal");
    assert_eq!(c.origin, CouplingOrigin::Mimic);
    let CableSource::FromInertia { inertia, omega, zeta } = c.cable_source else { panic!("{:?}", c.cable_source) };
    let cable = c.cable.unwrap();
    assert!((cable.stiffness - inertia * omega * omega).abs() <= 1e-12 * cable.stiffness);
    assert!((cable.damping - 2.0 * zeta * inertia * omega).abs() <= 1e-12 * cable.damping);
    // The antenna's round-off inertia is repaired, with a warning naming it.
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].contains("testbot.urdf:") && m.warnings[0].contains("link `head_antenna`"),
        "{}",
        m.warnings[0]
    );
    for f in ["pelvis", "base_roll_link", "base_pitch_link", "head_antenna", "right_hand_index_tip"] {
        assert!(m.frame(f).is_some(), "frame {f}");
    }
}

/// The URDF with visuals dropped, as the loader reads it (urdf-rs alone rejects the texture).
fn strip(text: &str) -> String {
    rns_controller::urdf_source::UrdfSource::scan(Path::new("testbot.urdf"), text).unwrap().stripped().to_string()
}

#[test]
fn spring_base_is_a_few_hertz() {
    // k_eff = k + dg/dq (gravity destabilises), wn = sqrt(k_eff / H_ii) at q = 0.
    let m = model("testbot/testbot_spring");
    let mut d = Data::new(&m);
    let mut ind = IndependentData::new(&m);
    let q0 = DVector::zeros(m.nq());
    coupling::crba_independent(&m, &mut d, &mut ind, q0.as_slice());
    let H = ind.H.clone();
    for (k, b) in m.base.iter().enumerate() {
        let h = 1e-6;
        let mut qp = q0.clone();
        qp[k] = h;
        coupling::gravity_independent(&m, &mut d, &mut ind, qp.as_slice());
        let gp = ind.g[k];
        qp[k] = -h;
        coupling::gravity_independent(&m, &mut d, &mut ind, qp.as_slice());
        let dg = (gp - ind.g[k]) / (2.0 * h);
        let keff = b.stiffness + dg;
        let f = (keff / H[(k, k)]).sqrt() / (2.0 * std::f64::consts::PI);
        let zeta = b.damping / (2.0 * (keff * H[(k, k)]).sqrt());
        println!(
            "{}: H {:.3} kg m^2, dg/dq {dg:.1} Nm/rad, k {} -> {f:.3} Hz, zeta {zeta:.3}",
            b.joint,
            H[(k, k)],
            b.stiffness
        );
        assert!((2.5..3.5).contains(&f) && (0.05..0.15).contains(&zeta), "{}: {f} Hz, zeta {zeta}", b.joint);
    }
}

#[test]
fn testbot_floats_free_with_six_declared_coordinates() {
    let m = model("testbot/testbot_floating");
    let names = m.joint_names();
    assert_eq!(&names[..6], ["float_x", "float_y", "float_z", "float_roll", "float_pitch", "float_yaw"]);
    assert!(m.base.iter().all(|b| b.stiffness == 0.0 && b.damping == 0.0 && b.declared));
    assert_eq!(m.gravity.norm(), 0.0);
    // Table-form values, a locked mimic held where its source puts it.
    let value = |j: &str| m.locked.iter().find(|l| l.joint == j).map(|l| l.value);
    assert_eq!(value("backpack_slide"), Some(0.05));
    assert_eq!(value("right_hand_thumb_distal"), Some(0.7 * 0.4));
    assert_eq!(value("left_toe_3_curl"), Some(0.3));
    // Intermediate virtual bodies carry the filler; the last one the pelvis and what is fixed to it.
    assert_eq!(m.bodies[0].inertia.m, rns_controller::virtual_base::FILLER_MASS);
    assert!(m.bodies[5].inertia.m > 8.0);
}

/// H, c, g in independent coordinates at random states, declared vs explicit.
fn agree(variant: &str) {
    let a = model(&format!("testbot/testbot_{variant}"));
    let b = twin(variant);
    assert_eq!(a.joint_names(), b.joint_names());
    assert_eq!(a.independent, b.independent);
    assert_eq!(a.S_entries, b.S_entries);
    assert_eq!(a.frames.len(), b.frames.len() - 1, "the twin's extra frame: its root `world`");
    assert_eq!(a.couplings.len(), b.couplings.len());
    for (x, y) in a.couplings.iter().zip(&b.couplings) {
        let (cx, cy) = (x.cable.unwrap(), y.cable.unwrap());
        assert!((cx.stiffness - cy.stiffness).abs() <= 1e-9 * cx.stiffness, "{cx:?} {cy:?}");
    }
    let (mut da, mut db) = (Data::new(&a), Data::new(&b));
    let (mut ia, mut ib) = (IndependentData::new(&a), IndependentData::new(&b));
    let mut r = rng(11);
    let (mut eH, mut ec, mut eg) = (0.0f64, 0.0f64, 0.0f64);
    let (mut sH, mut sc, mut sg) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..8 {
        let q = random_vec(&mut r, a.nq(), 1.0);
        let qd = random_vec(&mut r, a.nq(), 1.0);
        for (m, d, ind) in [(&a, &mut da, &mut ia), (&b, &mut db, &mut ib)] {
            coupling::dynamics_independent(m, d, ind, q.as_slice(), qd.as_slice(), qd.as_slice());
        }
        eH = eH.max((&ia.H - &ib.H).abs().max());
        ec = ec.max((&ia.c - &ib.c).abs().max());
        eg = eg.max((&ia.g - &ib.g).abs().max());
        sH = sH.max(ia.H.abs().max());
        sc = sc.max(ia.c.abs().max());
        sg = sg.max(ia.g.abs().max());
    }
    println!(
        "testbot_{variant}: declared vs explicit, max |dH| {eH:.2e} (|H| {sH:.1}), |dc| {ec:.2e} (|c| {sc:.1}), |dg| {eg:.2e} (|g| {sg:.1})"
    );
    // Relative to each quantity's largest entry. Measured: 0 (bit for bit; the
    // twins compose the same transforms, locked origins written with 17
    // digits). The bound is the 1e-12.
    assert!(!a.locked.is_empty() && b.locked.is_empty(), "the test compares locks against fixed joints");
    for (e, s, what) in [(eH, sH, "H"), (ec, sc, "c"), (eg, sg.max(1.0), "g")] {
        assert!(e <= 1e-12 * s, "{what}: {e:e} against {s}");
    }
}

#[test]
fn declared_spring_base_and_locks_equal_the_explicit_urdf() {
    agree("spring");
}

#[test]
fn declared_floating_base_and_lock_values_equal_the_explicit_urdf() {
    agree("floating");
}
