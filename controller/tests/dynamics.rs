//! Cross-checks of the rigid-body algorithms against each other, against a
//! closed form, and against energy. Tolerances: each bound sits about 10-100×
//! above the residual measured on this machine (printed with --nocapture).
#![allow(non_snake_case)]

mod common;

use common::{model, random_vec, rng};
use nalgebra::{DMatrix, DVector, Vector3};
use rns_controller::{
    coupling, crba, forward_dynamics, gravity, kinematics, rnea, velocity_term, Data, IndependentData, Model,
};

fn H_at(m: &Model, d: &mut Data, q: &DVector<f64>) -> DMatrix<f64> {
    crba::crba(m, d, q.as_slice());
    d.H.clone()
}

/// C(q, q̇) as a matrix: column j is C(q, q̇) e_j.
fn C_at(m: &Model, d: &mut Data, q: &DVector<f64>, qd: &DVector<f64>) -> DMatrix<f64> {
    let n = q.len();
    let mut C = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut e = DVector::zeros(n);
        e[j] = 1.0;
        velocity_term::velocity_term(m, d, q.as_slice(), qd.as_slice(), e.as_slice());
        C.set_column(j, &d.c);
    }
    C
}

// ---------------------------------------------------------------- planar2

struct Planar {
    m: [f64; 3],
    c: [f64; 3],
    l: [f64; 2],
    I: [f64; 3],
    g: f64,
}

/// models/planar2.urdf's parameters (models/README.md).
const P: Planar =
    Planar { m: [5.0, 2.0, 1.0], c: [0.2, 0.5, 0.4], l: [0.4, 1.0], I: [0.1, 2.0 / 12.0, 0.8 * 0.8 / 12.0], g: 9.81 };

impl Planar {
    fn coeffs(&self) -> (f64, f64, f64) {
        let [_, m1, m2] = self.m;
        let [_, c1, c2] = self.c;
        let [l0, l1] = self.l;
        (m1 * l0 * c1 + m2 * l0 * l1, m2 * l0 * c2, m2 * l1 * c2)
    }
    fn H(&self, q: &[f64]) -> DMatrix<f64> {
        let [m0, m1, m2] = self.m;
        let [c0, c1, c2] = self.c;
        let [l0, l1] = self.l;
        let [I0, I1, I2] = self.I;
        let (a, b, e) = self.coeffs();
        let (c1q, c2q, c12) = (q[1].cos(), q[2].cos(), (q[1] + q[2]).cos());
        let H22 = I2 + m2 * c2 * c2;
        let H11 = I1 + m1 * c1 * c1 + H22 + m2 * l1 * l1 + 2.0 * e * c2q;
        let H00 = I0 + m0 * c0 * c0 + m1 * l0 * l0 + m2 * l0 * l0 + H11 + 2.0 * a * c1q + 2.0 * b * c12;
        let H01 = H11 + a * c1q + b * c12;
        let H12 = H22 + e * c2q;
        let H02 = H12 + b * c12;
        DMatrix::from_row_slice(3, 3, &[H00, H01, H02, H01, H11, H12, H02, H12, H22])
    }
    /// ∂H/∂q_k.
    fn dH(&self, q: &[f64], k: usize) -> DMatrix<f64> {
        let (a, b, e) = self.coeffs();
        let (s1, s2, s12) = (q[1].sin(), q[2].sin(), (q[1] + q[2]).sin());
        let v = match k {
            0 => [0.0; 6],
            1 => [-2.0 * a * s1 - 2.0 * b * s12, -a * s1 - b * s12, -b * s12, 0.0, 0.0, 0.0],
            _ => {
                [-2.0 * e * s2 - 2.0 * b * s12, -2.0 * e * s2 - b * s12, -e * s2 - b * s12, -2.0 * e * s2, -e * s2, 0.0]
            }
        };
        DMatrix::from_row_slice(3, 3, &[v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5]])
    }
    /// Christoffel C(q, q̇)_ij = Σ_k ½(∂_k H_ij + ∂_j H_ik − ∂_i H_jk) q̇_k.
    fn C(&self, q: &[f64], qd: &[f64]) -> DMatrix<f64> {
        let dH: Vec<DMatrix<f64>> = (0..3).map(|k| self.dH(q, k)).collect();
        DMatrix::from_fn(3, 3, |i, j| {
            (0..3).map(|k| 0.5 * (dH[k][(i, j)] + dH[j][(i, k)] - dH[i][(j, k)]) * qd[k]).sum()
        })
    }
    /// g = ∂V/∂q with z of link i's CoM = −(Σ lengths · sin θ) (a +y rotation turns +x to −z).
    fn gvec(&self, q: &[f64]) -> DVector<f64> {
        let [m0, m1, m2] = self.m;
        let [c0, c1, c2] = self.c;
        let [l0, l1] = self.l;
        let t = [q[0], q[0] + q[1], q[0] + q[1] + q[2]];
        let k2 = m2 * c2 * t[2].cos();
        let k1 = (m1 * c1 + m2 * l1) * t[1].cos() + k2;
        let k0 = (m0 * c0 + (m1 + m2) * l0) * t[0].cos() + k1;
        -self.g * DVector::from_row_slice(&[k0, k1, k2])
    }
}

#[test]
fn planar2_matches_its_closed_form() {
    let m = model("planar2");
    assert_eq!(m.joint_names(), ["base", "joint1", "joint2"]);
    let mut d = Data::new(&m);
    let mut r = rng(1);
    let mut worst = [0.0f64; 4];
    for _ in 0..50 {
        let q = random_vec(&mut r, 3, 3.0);
        let qd = random_vec(&mut r, 3, 2.0);
        let qr = random_vec(&mut r, 3, 2.0);
        let H = H_at(&m, &mut d, &q);
        worst[0] = worst[0].max((&H - P.H(q.as_slice())).abs().max());
        gravity::gravity(&m, &mut d, q.as_slice());
        worst[1] = worst[1].max((&d.g - P.gvec(q.as_slice())).abs().max());
        velocity_term::velocity_term(&m, &mut d, q.as_slice(), qd.as_slice(), qd.as_slice());
        let c_closed = P.C(q.as_slice(), qd.as_slice()) * &qd;
        worst[2] = worst[2].max((&d.c - c_closed).abs().max());
        // With q̇_ref ≠ q̇ the factorisation is Christoffel's for this model.
        velocity_term::velocity_term(&m, &mut d, q.as_slice(), qd.as_slice(), qr.as_slice());
        worst[3] = worst[3].max((&d.c - P.C(q.as_slice(), qd.as_slice()) * &qr).abs().max());
    }
    println!(
        "planar2 max abs error: H {:.2e}, g {:.2e}, c(q̇) {:.2e}, C q̇_ref {:.2e}",
        worst[0], worst[1], worst[2], worst[3]
    );
    // Measured: H 3e-13 (the URDF prints m L²/12 with 12 digits), g 7e-15, c 2e-15, C q̇_ref 2e-15.
    assert!(worst[0] < 1e-12 && worst[1] < 1e-12 && worst[2] < 1e-12 && worst[3] < 1e-12, "{worst:?}");
}

// ---------------------------------------------------------------- Justin & ets7 invariants

fn random_state(m: &Model, seed: u64) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let mut r = rng(seed);
    let n = m.nq_full();
    (random_vec(&mut r, n, 1.5), random_vec(&mut r, n, 1.0), random_vec(&mut r, n, 2.0))
}

#[test]
fn inertia_matrix_is_symmetric_positive_definite() {
    for name in ["justin", "ets7", "planar2"] {
        let m = model(name);
        let mut d = Data::new(&m);
        for s in 0..20 {
            let (q, _, _) = random_state(&m, s);
            let H = H_at(&m, &mut d, &q);
            let asym = (&H - H.transpose()).abs().max();
            assert!(asym == 0.0, "{name}: CRBA fills H symmetrically, got asymmetry {asym}");
            let eig = H.clone().symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "{name}: H not positive definite, eigenvalues {eig}");
        }
    }
}

#[test]
fn rnea_bias_equals_velocity_term_plus_gravity() {
    let mut worst = 0.0f64;
    for name in ["justin", "ets7"] {
        let m = model(name);
        let mut d = Data::new(&m);
        for s in 0..20 {
            let (q, qd, _) = random_state(&m, 100 + s);
            let zero = DVector::zeros(m.nq_full());
            rnea::rnea(&m, &mut d, q.as_slice(), qd.as_slice(), zero.as_slice());
            let tau = d.tau.clone();
            gravity::gravity(&m, &mut d, q.as_slice());
            velocity_term::velocity_term(&m, &mut d, q.as_slice(), qd.as_slice(), qd.as_slice());
            let e = (&tau - &d.g - &d.c).abs().max() / tau.abs().max();
            worst = worst.max(e);
        }
    }
    println!("RNEA(q, q̇, 0) − g − C q̇: max relative {worst:.2e}");
    // Measured 4e-16.
    assert!(worst < 1e-13, "{worst:e}");
}

#[test]
fn forward_then_inverse_dynamics_returns_tau() {
    let mut worst = 0.0f64;
    for name in ["justin", "ets7", "planar2"] {
        let m = model(name);
        let mut d = Data::new(&m);
        for s in 0..20 {
            let (q, qd, tau) = random_state(&m, 200 + s);
            let tau = tau * 20.0;
            forward_dynamics::forward_dynamics(&m, &mut d, q.as_slice(), qd.as_slice(), tau.as_slice()).unwrap();
            let qdd = d.qdd.clone();
            rnea::rnea(&m, &mut d, q.as_slice(), qd.as_slice(), qdd.as_slice());
            worst = worst.max((&d.tau - &tau).abs().max() / tau.abs().max());
        }
    }
    println!("RNEA(FD(τ)) − τ: max relative {worst:.2e}");
    // Measured ~1e-13 (ets7's near-massless float links make H ill-conditioned: cond ~1e10).
    assert!(worst < 1e-10, "{worst:e}");
}

#[test]
fn hdot_minus_2c_is_skew_symmetric() {
    let mut worst = 0.0f64;
    for name in ["justin", "planar2"] {
        let m = model(name);
        let mut d = Data::new(&m);
        for s in 0..5 {
            let (q, qd, _) = random_state(&m, 300 + s);
            let h = 1e-5;
            let Hp = H_at(&m, &mut d, &(&q + &qd * h));
            let Hm = H_at(&m, &mut d, &(&q - &qd * h));
            let Hdot = (Hp - Hm) / (2.0 * h);
            let C = C_at(&m, &mut d, &q, &qd);
            let N = &Hdot - 2.0 * &C;
            let sym = (&N + N.transpose()).abs().max() / Hdot.abs().max();
            worst = worst.max(sym);
        }
    }
    println!("|(Ḣ − 2C) + (Ḣ − 2C)ᵀ| / |Ḣ|: max {worst:.2e} (Ḣ by central differences, h = 1e-5)");
    // Measured ~1e-10, the O(h²) truncation and rounding of the central difference.
    assert!(worst < 1e-8, "{worst:e}");
}

/// E = ½ q̇ᵀ H q̇ − m g·com; along the dynamics dE/dt = q̇ᵀ τ.
#[test]
fn power_balance_along_random_states() {
    let mut worst = 0.0f64;
    for name in ["justin", "planar2"] {
        let m = model(name);
        let mut d = Data::new(&m);
        let energy = |d: &mut Data, q: &DVector<f64>, qd: &DVector<f64>| {
            crba::crba(&m, d, q.as_slice());
            let T = 0.5 * qd.dot(&(&d.H * qd));
            kinematics::forward_kinematics(&m, d, q.as_slice());
            T - d.mass * m.gravity.dot(&d.com)
        };
        for s in 0..10 {
            // τ from a moderate q̈ (inverse dynamics), so that the light distal links do not see
            // q̈ ~ 1e4 rad/s² and the Taylor states below stay accurate.
            let (q, qd, qdd) = random_state(&m, 400 + s);
            rnea::rnea(&m, &mut d, q.as_slice(), qd.as_slice(), qdd.as_slice());
            let tau = d.tau.clone();
            forward_dynamics::forward_dynamics(&m, &mut d, q.as_slice(), qd.as_slice(), tau.as_slice()).unwrap();
            let qdd = d.qdd.clone();
            let h = 1e-5;
            // States at t ± h to second order; the central difference of E is then O(h²).
            let ep = energy(&mut d, &(&q + &qd * h + &qdd * (0.5 * h * h)), &(&qd + &qdd * h));
            let em = energy(&mut d, &(&q - &qd * h + &qdd * (0.5 * h * h)), &(&qd - &qdd * h));
            let dEdt = (ep - em) / (2.0 * h);
            let power = qd.dot(&tau);
            worst = worst.max((dEdt - power).abs() / power.abs().max(1.0));
        }
    }
    println!("dE/dt − q̇ᵀτ: max relative {worst:.2e}");
    // Measured 7e-10 (finite-difference truncation and cancellation in E at h = 1e-5).
    assert!(worst < 1e-7, "{worst:e}");
}

// ---------------------------------------------------------------- coupled coordinates

#[test]
fn independent_coordinates_reduce_with_S() {
    let m = model("justin");
    assert_eq!((m.nq_full(), m.nq(), m.nb()), (20, 19, 2));
    let (mut d, mut ind) = (Data::new(&m), IndependentData::new(&m));
    let mut r = rng(7);
    let mut worst = 0.0f64;
    for _ in 0..10 {
        let q = random_vec(&mut r, m.nq(), 1.0);
        let qd = random_vec(&mut r, m.nq(), 1.0);
        coupling::crba_independent(&m, &mut d, &mut ind, q.as_slice());
        let H_ind = ind.H.clone();
        let mut qf = DVector::zeros(m.nq_full());
        coupling::expand_position(&m, q.as_slice(), &mut qf);
        let H = H_at(&m, &mut d, &qf);
        let reduced = m.S.transpose() * &H * &m.S;
        worst = worst.max((&H_ind - reduced).abs().max() / H.abs().max());
        // c and g reduce with Sᵀ too.
        coupling::velocity_term_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), qd.as_slice());
        let c_ind = ind.c.clone();
        let qdf = &m.S * &qd;
        velocity_term::velocity_term(&m, &mut d, qf.as_slice(), qdf.as_slice(), qdf.as_slice());
        worst = worst.max((c_ind - m.S.transpose() * &d.c).abs().max() / d.c.abs().max());
    }
    // The coupled row of S is [0, -1, -1] on torso joints 2, 3.
    let i4 = m.body_index("torso_joint_4").unwrap();
    let (j2, j3) = (m.independent_index("torso_joint_2").unwrap(), m.independent_index("torso_joint_3").unwrap());
    assert_eq!((m.S[(i4, j2)], m.S[(i4, j3)]), (-1.0, -1.0));
    println!("H_ind − SᵀHS, c_ind − Sᵀc: max relative {worst:.2e}");
    assert!(worst < 1e-14, "{worst:e}");
}

#[test]
fn coupled_forward_dynamics_keeps_the_coupling() {
    let m = model("justin");
    let (mut d, mut ind) = (Data::new(&m), IndependentData::new(&m));
    let mut r = rng(8);
    let (i2, i3, i4) = (
        m.body_index("torso_joint_2").unwrap(),
        m.body_index("torso_joint_3").unwrap(),
        m.body_index("torso_joint_4").unwrap(),
    );
    let mut worst_constraint = 0.0f64;
    let mut worst_reduced = 0.0f64;
    for _ in 0..10 {
        let q = random_vec(&mut r, m.nq(), 1.0);
        let qd = random_vec(&mut r, m.nq(), 1.0);
        let tau = random_vec(&mut r, m.nq(), 20.0);
        coupling::forward_dynamics_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), tau.as_slice())
            .unwrap();
        let qdd_full = &m.S * &ind.qdd;
        // The coupling holds at acceleration level: q̈4 + q̈2 + q̈3 = 0.
        worst_constraint = worst_constraint.max((qdd_full[i4] + qdd_full[i2] + qdd_full[i3]).abs());
        // The full system's residual H q̈ + b − Sτ lies in the constraint direction: Sᵀ(...) = 0.
        let mut qf = DVector::zeros(m.nq_full());
        coupling::expand_position(&m, q.as_slice(), &mut qf);
        let qdf = &m.S * &qd;
        rnea::rnea(&m, &mut d, qf.as_slice(), qdf.as_slice(), qdd_full.as_slice());
        let resid = m.S.transpose() * &d.tau - &tau;
        worst_reduced = worst_reduced.max(resid.abs().max() / tau.abs().max());
    }
    println!("coupled FD: constraint q̈4+q̈2+q̈3 {worst_constraint:.2e}, Sᵀ(RNEA) − τ relative {worst_reduced:.2e}");
    assert!(worst_constraint < 1e-12, "{worst_constraint:e}");
    assert!(worst_reduced < 1e-10, "{worst_reduced:e}");
}

// ---------------------------------------------------------------- URDF import

/// Mass, CoM and inertia about the world origin at q = 0 summed over the URDF
/// links directly (urdf-rs, 4×4 homogeneous transforms) versus the merged model.
#[test]
fn fixed_joint_merging_preserves_mass_com_and_inertia() {
    use nalgebra::{Matrix3, Matrix4};
    let path = format!("{}/../models/justin.urdf", env!("CARGO_MANIFEST_DIR"));
    let robot = urdf_rs::read_file(&path).unwrap();
    let rpy = |r: [f64; 3]| *nalgebra::Rotation3::from_euler_angles(r[0], r[1], r[2]).matrix();
    let hom = |xyz: [f64; 3], r: [f64; 3]| -> Matrix4<f64> {
        let mut T = Matrix4::identity();
        T.fixed_view_mut::<3, 3>(0, 0).copy_from(&rpy(r));
        T.fixed_view_mut::<3, 1>(0, 3).copy_from(&Vector3::from(xyz));
        T
    };
    // World pose of every link at q = 0 by walking joints from the root.
    let mut pose: std::collections::HashMap<String, Matrix4<f64>> = std::collections::HashMap::new();
    pose.insert("world".to_string(), Matrix4::identity());
    for _ in 0..robot.joints.len() {
        for j in &robot.joints {
            if let (Some(Tp), false) = (pose.get(&j.parent.link).copied(), pose.contains_key(&j.child.link)) {
                pose.insert(j.child.link.clone(), Tp * hom(*j.origin.xyz, *j.origin.rpy));
            }
        }
    }
    let (mut mass, mut mc, mut I_O) = (0.0, Vector3::<f64>::zeros(), Matrix3::<f64>::zeros());
    for l in &robot.links {
        let i = &l.inertial;
        if i.mass.value == 0.0 {
            continue;
        }
        let T = pose[&l.name] * hom(*i.origin.xyz, *i.origin.rpy);
        let R = T.fixed_view::<3, 3>(0, 0).into_owned();
        let p = T.fixed_view::<3, 1>(0, 3).into_owned();
        let t = &i.inertia;
        let Ic = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
        mass += i.mass.value;
        mc += i.mass.value * p;
        // Parallel axis: I_O = R Ic Rᵀ + m (|p|² 1 − p pᵀ).
        I_O += R * Ic * R.transpose() + i.mass.value * (p.norm_squared() * Matrix3::identity() - p * p.transpose());
    }
    let m = model("justin");
    let mut d = Data::new(&m);
    let zero = DVector::zeros(m.nq_full());
    kinematics::forward_kinematics(&m, &mut d, zero.as_slice());
    let mut I_model = Matrix3::zeros();
    for (b, body) in m.bodies.iter().enumerate() {
        let (R, p) = d.X_world[b].pose();
        let Ic = body.inertia.inertia_about_com();
        let c = p + R * body.inertia.com();
        I_model +=
            R * Ic * R.transpose() + body.inertia.m * (c.norm_squared() * Matrix3::identity() - c * c.transpose());
    }
    let e_mass = (m.total_mass() - mass).abs();
    let e_com = (d.com - mc / mass).norm();
    let e_I = (I_model - I_O).abs().max() / I_O.abs().max();
    println!(
        "merge: mass {e_mass:.2e} kg, CoM {e_com:.2e} m, inertia about O {e_I:.2e} relative (URDF mass {mass} kg)"
    );
    assert!((mass - 201.461).abs() < 1e-9, "URDF total mass {mass}");
    // Measured: 0, 1e-16 m, 3e-16.
    assert!(e_mass < 1e-10 && e_com < 1e-12 && e_I < 1e-12);
    // 20 moving joints, 6 fixed ones merged (torso base, two mounts, two hands, head).
    assert_eq!(m.nq_full(), 20);
    assert_eq!(robot.joints.len(), 26);
}

/// The fused tick dynamics (two passes over the tree, g from composite
/// inertias) equals the separate algorithms: H and c bit for bit, g to rounding.
#[test]
fn fused_dynamics_equal_the_separate_calls() {
    let m = model("justin");
    let (mut d, mut ind) = (Data::new(&m), IndependentData::new(&m));
    let mut r = rng(9);
    let mut worst = 0.0f64;
    for _ in 0..10 {
        let q = random_vec(&mut r, m.nq(), 1.5);
        let qd = random_vec(&mut r, m.nq(), 1.0);
        let qr = random_vec(&mut r, m.nq(), 1.0);
        coupling::dynamics_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), qr.as_slice());
        let (H, c, g) = (ind.H.clone(), ind.c.clone(), ind.g.clone());
        coupling::crba_independent(&m, &mut d, &mut ind, q.as_slice());
        coupling::velocity_term_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), qr.as_slice());
        let c_separate = ind.c.clone();
        coupling::gravity_independent(&m, &mut d, &mut ind, q.as_slice());
        // H and c: the same operations in the same order (fused_dynamics.rs), so the same bits.
        let bits = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(bits(H.as_slice(), ind.H.as_slice()), "fused H differs from CRBA's");
        assert!(bits(c.as_slice(), c_separate.as_slice()), "fused c differs from the velocity term's");
        worst = worst.max((g - &ind.g).abs().max() / ind.g.abs().max());
    }
    println!("fused vs separate g: max relative {worst:.2e}");
    // Measured ~4e-16 (g by composite inertias rounds differently from Newton–Euler).
    assert!(worst < 1e-13, "{worst:e}");
}

/// A tree with couplings of every shape the reduction must handle: non-unit
/// coefficients, two sources, an offset, and a dependent joint ahead of its
/// source in the joint order (j1 = 0.7 k2), so a column's identity entry is
/// not always its first.
fn coupled_tree() -> Model {
    let link = |name: &str, m: f64| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0.05 0.02 0.1" rpy="0 0 0"/><mass value="{m}"/>
            <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.025"/></inertial></link>"#
        )
    };
    let joint = |name: &str, parent: &str, child: &str, axis: &str| {
        format!(
            r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
            <origin xyz="0.1 0 0.2" rpy="0.1 0 0.2"/><axis xyz="{axis}"/>
            <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>"#
        )
    };
    let mut urdf = String::from(r#"<robot name="coupled"><link name="world"/>"#);
    for (l, m) in [("b", 5.0), ("l1", 2.0), ("l2", 1.5), ("l3", 1.0), ("m1", 2.0), ("m2", 1.0)] {
        urdf += &link(l, m);
    }
    for (j, p, c, a) in [
        ("base", "world", "b", "1 0 0"),
        ("j1", "b", "l1", "0 1 0"),
        ("j2", "l1", "l2", "0 0 1"),
        ("j3", "l2", "l3", "0 1 0"),
        ("k1", "b", "m1", "1 0 0"),
        ("k2", "m1", "m2", "0 1 0"),
    ] {
        urdf += &joint(j, p, c, a);
    }
    urdf += "</robot>";
    let variant = r#"
        name = "coupled"
        urdf = "coupled.urdf"
        [[base]]
        joint = "base"
        stiffness = 1000.0
        damping = 10.0
        [groups]
        arm = ["j2", "k1", "k2"]
        [[coupling]]
        joint = "j1"
        sources = { k2 = 0.7 }
        [[coupling]]
        joint = "j3"
        sources = { j2 = 0.5, k1 = -1.5 }
        offset = 0.2
    "#;
    let v: rns_controller::variant::VariantFile = toml::from_str(variant).unwrap();
    let path = std::path::Path::new("coupled.urdf");
    Model::from_strings(&urdf, path, &v, path, &Default::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The coupled algorithms reduce by columns of S (mostly a gather); that
/// equals the plain definitions `reduce_matrix`/`reduce_vector` bit for bit
/// (at these states, whose H holds no −0: the gather copies a −0 as −0).
#[test]
fn reduction_by_columns_is_bitwise_the_plain_one() {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut coupled_columns = 0;
    for m in [model("justin"), coupled_tree(), model("ets7")] {
        let (mut d, mut ind) = (Data::new(&m), IndependentData::new(&m));
        coupled_columns += (0..m.nq()).filter(|&a| m.S.column(a).iter().filter(|&&s| s != 0.0).count() > 1).count();
        let mut plain_H = DMatrix::zeros(m.nq(), m.nq());
        let mut plain = DVector::zeros(m.nq());
        let mut r = rng(11);
        for _ in 0..5 {
            let (q, qd, qdd) =
                (random_vec(&mut r, m.nq(), 1.5), random_vec(&mut r, m.nq(), 1.0), random_vec(&mut r, m.nq(), 2.0));
            coupling::crba_independent(&m, &mut d, &mut ind, q.as_slice());
            coupling::reduce_matrix(&m, &d.H, &mut plain_H);
            assert_eq!(bits(ind.H.as_slice()), bits(plain_H.as_slice()), "{}: H", m.name);
            coupling::gravity_independent(&m, &mut d, &mut ind, q.as_slice());
            coupling::reduce_vector(&m, &d.g, &mut plain);
            assert_eq!(bits(ind.g.as_slice()), bits(plain.as_slice()), "{}: g", m.name);
            coupling::velocity_term_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), qdd.as_slice());
            coupling::reduce_vector(&m, &d.c, &mut plain);
            assert_eq!(bits(ind.c.as_slice()), bits(plain.as_slice()), "{}: c", m.name);
            coupling::rnea_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), qdd.as_slice());
            coupling::reduce_vector(&m, &d.tau, &mut plain);
            assert_eq!(bits(ind.tau.as_slice()), bits(plain.as_slice()), "{}: tau", m.name);
            coupling::dynamics_independent(&m, &mut d, &mut ind, q.as_slice(), qd.as_slice(), qdd.as_slice());
            coupling::reduce_matrix(&m, &d.H, &mut plain_H);
            assert_eq!(bits(ind.H.as_slice()), bits(plain_H.as_slice()), "{}: fused H", m.name);
            coupling::reduce_vector(&m, &d.c, &mut plain);
            assert_eq!(bits(ind.c.as_slice()), bits(plain.as_slice()), "{}: fused c", m.name);
            coupling::reduce_vector(&m, &d.g, &mut plain);
            assert_eq!(bits(ind.g.as_slice()), bits(plain.as_slice()), "{}: fused g", m.name);
        }
    }
    // Justin's torso joints 2 and 3; j2, k1 and k2 of the test tree; none on ets7.
    assert_eq!(coupled_columns, 5, "the coupled columns (the sums) were exercised");
}

#[test]
fn nonlinear_effects_are_rnea_with_zero_acceleration_bitwise() {
    for name in ["justin", "ets7", "planar2"] {
        let m = model(name);
        let mut d = Data::new(&m);
        let zero = DVector::zeros(m.nq_full());
        for s in 0..5 {
            let (q, qd, _) = random_state(&m, 500 + s);
            rnea::rnea(&m, &mut d, q.as_slice(), qd.as_slice(), zero.as_slice());
            let tau = d.tau.clone();
            rnea::nonlinear_effects(&m, &mut d, q.as_slice(), qd.as_slice());
            assert!(tau.iter().zip(d.tau.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "{name}");
        }
    }
}
