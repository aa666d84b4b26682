//! `base_pivot` and `base_modes`: the base's geometry and dynamics changed
//! by overrides, checked against independent computations.
#![allow(non_snake_case)]

mod common;

use common::*;
use nalgebra::DVector;
use rns_controller::coupling::crba_independent;
use rns_controller::model::BaseModes;
use rns_controller::{kinematics, Data, IndependentData, Model, ModelOverrides};

fn justin_with(ov: &ModelOverrides) -> Model {
    Model::load_with(model_path("justin"), ov).unwrap_or_else(|e| panic!("{e}"))
}

/// Moving the pivot up by h leaves every non-base link where it was and
/// changes the roll inertia about the pivot by the parallel-axis rule for
/// the whole robot: I' = I − 2 m h z_c + m h² (z_c its CoM height).
#[test]
fn base_pivot_moves_the_axes_not_the_robot() {
    let h = 0.3;
    let (m0, m1) = (
        justin_with(&ModelOverrides::default()),
        justin_with(&ModelOverrides { base_pivot: Some([0.0, 0.0, h]), ..Default::default() }),
    );
    let q = m0.pose("arms_extended").unwrap().clone();
    let poses = |m: &Model| {
        let mut d = Data::new(m);
        let mut qf = DVector::zeros(m.nq_full());
        rns_controller::coupling::expand_position(m, q.as_slice(), &mut qf);
        kinematics::forward_kinematics(m, &mut d, qf.as_slice());
        let frames: Vec<_> = m.frames.iter().map(|f| (f.link.clone(), kinematics::frame_pose(m, &d, f))).collect();
        (frames, d.mass, d.com)
    };
    let (f0, mass, com) = poses(&m0);
    let (f1, mass1, com1) = poses(&m1);
    let mut compared = 0;
    for ((l0, (R0, p0)), (l1, (R1, p1))) in f0.iter().zip(&f1) {
        assert_eq!(l0, l1);
        if ["world", "base_roll_link", "platform"].contains(&l0.as_str()) {
            continue;
        }
        assert!((R0 - R1).amax() < 1e-14 && (p0 - p1).amax() < 1e-14, "{l0} moved: {p0:?} → {p1:?}");
        compared += 1;
    }
    assert!(compared > 20, "compared {compared} frames");
    // Only the base links move with the pivot: base_roll_link's 0.01 kg filler
    // (the platform link carries the base's 150 kg and is shifted back).
    let m_filler = m0.bodies[0].inertia.m;
    let dz = (com1.z - com.z) * mass;
    println!("CoM shift × mass {dz:.3e} kg·m (filler × h = {:.3e})", m_filler * h);
    // measured 1e-16 kg and 1e-15 kg·m
    assert!((mass - mass1).abs() < 1e-12 && (dz - m_filler * h).abs() < 1e-12, "the mass distribution moved");
    let H = |m: &Model| {
        let (mut d, mut ind) = (Data::new(m), IndependentData::new(m));
        crba_independent(m, &mut d, &mut ind, q.as_slice());
        ind.H.clone()
    };
    let (H0, H1) = (H(&m0), H(&m1));
    // The filler stays at the pivot: its parallel-axis term does not change.
    let expected = H0[(0, 0)] - 2.0 * mass * h * com.z + (mass - m_filler) * h * h;
    println!(
        "roll inertia about the pivot: {:.4} at 0 m, {:.4} at {h} m (parallel axes: {expected:.4})",
        H0[(0, 0)],
        H1[(0, 0)]
    );
    // measured 3e-14 relative
    assert!((H1[(0, 0)] - expected).abs() < 1e-10 * expected, "{} vs {expected}", H1[(0, 0)]);
    assert!((H1[(0, 0)] - H0[(0, 0)]).abs() > 1.0, "the test does not exercise the pivot");
}

/// f = 3 Hz, ζ = 0.1 at the paper's pose gives the stiffness and damping
/// that models/check_urdf.py computes independently (from a Jacobian-built H
/// and m·g·h): roll 5.25e4 Nm/rad, 545 Nm·s/rad; pitch 4.74e4, 491.
#[test]
fn base_modes_match_the_independent_hand_derivation() {
    let modes = BaseModes { frequency_hz: 3.0, damping_ratio: 0.1, pose: "arms_extended".into() };
    let m = justin_with(&ModelOverrides { base_modes: Some(modes), ..Default::default() });
    let (roll, pitch) = (&m.base[0], &m.base[1]);
    println!(
        "roll k {:.5e} d {:.1}; pitch k {:.5e} d {:.1}",
        roll.stiffness, roll.damping, pitch.stiffness, pitch.damping
    );
    for (got, want) in
        [(roll.stiffness, 5.25e4), (roll.damping, 545.0), (pitch.stiffness, 4.74e4), (pitch.damping, 491.0)]
    {
        // check_urdf.py prints 3 significant digits: agree to 0.5 %
        assert!((got / want - 1.0).abs() < 5e-3, "{got} vs {want}");
    }
    let e = Model::load_with(
        model_path("justin"),
        &ModelOverrides {
            base_modes: Some(BaseModes { frequency_hz: 3.0, damping_ratio: 0.1, pose: "arms_extendd".into() }),
            ..Default::default()
        },
    )
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(e.contains("did you mean `arms_extended`?"), "{e}");
}
