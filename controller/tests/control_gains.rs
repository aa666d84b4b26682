//! Double diagonalisation: the linearised closed loop M ë + K_d ė + K_p e = 0
//! with the controller's K_d has modal damping ratios equal to ζ; the warm
//! start converges to the same K_d as a cold decomposition.
#![allow(non_snake_case)]

mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use rns_controller::control::DoubleDiagonalization;

/// Damping ratios −Re λ / |λ| of the 2n eigenvalues of [[0, I], [−M⁻¹Kp, −M⁻¹Kd]].
fn modal_damping(M: &DMatrix<f64>, Kp: &DMatrix<f64>, Kd: &DMatrix<f64>) -> Vec<f64> {
    let n = M.nrows();
    let Mi = M.clone().try_inverse().unwrap();
    let mut A = DMatrix::zeros(2 * n, 2 * n);
    A.view_mut((0, n), (n, n)).copy_from(&DMatrix::identity(n, n));
    A.view_mut((n, 0), (n, n)).copy_from(&(-&Mi * Kp));
    A.view_mut((n, n), (n, n)).copy_from(&(-&Mi * Kd));
    A.complex_eigenvalues().iter().map(|l| -l.re / l.norm()).collect()
}

#[test]
fn double_diagonalisation_gives_modal_damping_zeta() {
    let m = justin();
    let nb = m.nb();
    let kp = DVector::from_vec(justin_kp(&m));
    let na = kp.len();
    let q0 = m.pose("arms_extended").unwrap().clone();
    let mut dd = DoubleDiagonalization::new(na);
    let mut Kd = DMatrix::zeros(na, na);
    let mut worst = 0.0_f64;
    // A path of configurations (the warm start carries over between them),
    // and two damping ratios.
    for (s, zeta) in [(0, 0.7), (1, 0.7), (2, 0.7), (3, 0.3), (4, 0.3)] {
        let mut q = q0.clone();
        for k in nb..m.nq() {
            q[k] += 0.2 * s as f64 * ((k as f64) * 0.7).sin();
        }
        let H = H_of(&m, &q);
        let M = H.view((nb, nb), (na, na)).into_owned();
        dd.compute(&M, &kp, zeta, &mut Kd).unwrap();
        let sweeps = dd.sweeps;
        let ratios = modal_damping(&M, &DMatrix::from_diagonal(&kp), &Kd);
        let err = ratios.iter().map(|r| (r - zeta).abs()).fold(0.0, f64::max);
        // And the warm result equals a cold decomposition.
        let mut cold = DoubleDiagonalization::new(na);
        let mut Kd_cold = DMatrix::zeros(na, na);
        cold.compute(&M, &kp, zeta, &mut Kd_cold).unwrap();
        let e_warm = (&Kd - &Kd_cold).amax() / Kd_cold.amax();
        // Kd is symmetric positive definite.
        let e_sym = (&Kd - Kd.transpose()).amax();
        let min_eig = Kd.clone().symmetric_eigenvalues().min();
        println!(
            "config {s} zeta {zeta}: max |zeta_i - zeta| {err:.1e}, sweeps {sweeps} (cold {}), warm vs cold {e_warm:.1e}, min eig Kd {min_eig:.3}",
            cold.sweeps
        );
        worst = worst.max(err);
        // measured 2.5e-13 .. 1.3e-12 (the test's nonsymmetric eigen-solver
        // dominates); warm vs cold up to 5e-13.
        assert!(err < 1e-11, "modal damping off by {err:e}");
        assert!(e_warm < 1e-11 && e_sym == 0.0 && min_eig > 0.0);
        assert_eq!(ratios.len(), 2 * na);
    }
    assert!(worst > 0.0, "the eigenvalues were computed");
}

#[test]
fn warm_start_along_a_3khz_path_is_exact_in_few_sweeps() {
    let m = justin();
    let nb = m.nb();
    let kp = DVector::from_vec(justin_kp(&m));
    let na = kp.len();
    let q0 = m.pose("arms_extended").unwrap().clone();
    let mut dd = DoubleDiagonalization::new(na);
    let mut cold = DoubleDiagonalization::new(na);
    let (mut Kd, mut Kd_cold) = (DMatrix::zeros(na, na), DMatrix::zeros(na, na));
    let mut sweeps = Vec::new();
    let mut worst = 0.0_f64;
    for i in 0..30 {
        // 0.6 rad/s on every joint, ticks of 1/3000 s.
        let q = q0.map_with_location(|k, _, x| if k >= nb { x + 0.6 * i as f64 / 3000.0 } else { x });
        let M = H_of(&m, &q).view((nb, nb), (na, na)).into_owned();
        dd.compute(&M, &kp, 0.7, &mut Kd).unwrap();
        cold.reset();
        cold.compute(&M, &kp, 0.7, &mut Kd_cold).unwrap();
        sweeps.push(dd.sweeps);
        worst = worst.max((&Kd - &Kd_cold).amax() / Kd_cold.amax());
    }
    println!("warm sweeps {sweeps:?}, worst warm vs cold {worst:.1e}");
    // measured: cold 7 sweeps, warm 3 per tick; warm vs cold up to 4.8e-13.
    assert!(sweeps[1..].iter().all(|&s| s <= 4), "{sweeps:?}");
    assert!(worst < 5e-12);
}

#[test]
fn constant_kd_does_not_give_uniform_damping() {
    // The property above is not automatic: a constant diagonal Kd (10 % of
    // Kp) gives damping ratios spread far from any single ζ.
    let m = justin();
    let nb = m.nb();
    let kp = DVector::from_vec(justin_kp(&m));
    let na = kp.len();
    let H = H_of(&m, m.pose("arms_extended").unwrap());
    let M = H.view((nb, nb), (na, na)).into_owned();
    let Kd = DMatrix::from_diagonal(&(&kp * 0.1));
    let r = modal_damping(&M, &DMatrix::from_diagonal(&kp), &Kd);
    let (lo, hi) = r.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    println!("constant Kd: damping ratios {lo:.3} .. {hi:.3}");
    assert!(hi - lo > 0.1);
}
