//! Double diagonalisation: with the controller's K_d every mode of the
//! linearised closed loop M ë + K_d ė + K_p e = 0 has damping ratio ζ,
//! checked in modal coordinates built independently (nalgebra's Cholesky and
//! SymmetricEigen) and through the closed loop's eigenvalues; K_d is
//! symmetric positive definite; the workspace keeps no state (a reused one
//! gives the bits of a fresh one).
#![allow(non_snake_case)]

mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use rns_controller::control::DoubleDiagonalization;
use rns_controller::Model;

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

/// Modal coordinates built independently of the controller: M = L Lᵀ,
/// L⁻¹ Kp L⁻ᵀ = W Ω² Wᵀ, x = Q e with Q⁻¹ = L⁻ᵀ W. Returns (ω, D = Q⁻ᵀ Kd Q⁻¹).
fn modal(M: &DMatrix<f64>, kp: &DVector<f64>, Kd: &DMatrix<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let L = M.clone().cholesky().expect("M positive definite").l();
    let Li = L.clone().try_inverse().unwrap();
    let B = &Li * DMatrix::from_diagonal(kp) * Li.transpose();
    let eig = nalgebra::SymmetricEigen::new(0.5 * (&B + B.transpose()));
    let Qi = Li.transpose() * &eig.eigenvectors;
    (eig.eigenvalues.map(|w2| w2.max(0.0).sqrt()), Qi.transpose() * Kd * &Qi)
}

/// Worst relative errors of the modal damping: max |ζᵢ/ζ − 1| over the modes
/// with ω > 0, and max |Dᵢⱼ| / (2ζ √(ωᵢωⱼ)) over i ≠ j (modal coupling).
fn modal_errors(omega: &DVector<f64>, D: &DMatrix<f64>, zeta: f64) -> (f64, f64) {
    let n = omega.len();
    let (mut ratio, mut coupling) = (0.0_f64, 0.0_f64);
    for i in 0..n {
        ratio = ratio.max((D[(i, i)] / (2.0 * omega[i]) / zeta - 1.0).abs());
        for j in 0..n {
            if i != j {
                coupling = coupling.max(D[(i, j)].abs() / (2.0 * zeta * (omega[i] * omega[j]).sqrt()));
            }
        }
    }
    (ratio, coupling)
}

/// H_aa of Justin on a path of configurations away from `arms_extended`.
fn justin_M(m: &Model, s: f64) -> DMatrix<f64> {
    let nb = m.nb();
    let na = m.nq() - nb;
    let mut q = m.pose("arms_extended").unwrap().clone();
    for k in nb..m.nq() {
        q[k] += 0.2 * s * ((k as f64) * 0.7).sin();
    }
    H_of(m, &q).view((nb, nb), (na, na)).into_owned()
}

#[test]
fn every_mode_has_damping_ratio_zeta_cold_and_warm() {
    let m = justin();
    let kp = DVector::from_vec(justin_kp(&m));
    let na = kp.len();
    let mut warm = DoubleDiagonalization::new(na);
    let (mut Kd, mut Kd_cold) = (DMatrix::zeros(na, na), DMatrix::zeros(na, na));
    let (mut worst_ratio, mut worst_coupling, mut worst_closed) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (s, zeta) in [(0.0, 0.7), (1.0, 0.7), (2.0, 0.7), (3.0, 0.3), (4.0, 0.3), (5.0, 1.0)] {
        let M = justin_M(&m, s);
        warm.compute(&M, &kp, zeta, &mut Kd).unwrap();
        let mut cold = DoubleDiagonalization::new(na);
        cold.compute(&M, &kp, zeta, &mut Kd_cold).unwrap();
        assert!(warm.converged && cold.converged);
        // No state between calls: the reused workspace gives the same bits.
        assert!(Kd.iter().zip(Kd_cold.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "config {s}");
        let (omega, D) = modal(&M, &kp, &Kd);
        let (ratio, coupling) = modal_errors(&omega, &D, zeta);
        let closed = modal_damping(&M, &DMatrix::from_diagonal(&kp), &Kd)
            .iter()
            .map(|r| (r / zeta - 1.0).abs())
            .fold(0.0, f64::max);
        // Kd is symmetric positive definite.
        assert_eq!((&Kd - Kd.transpose()).amax(), 0.0, "Kd exactly symmetric");
        let min_eig = Kd.clone().symmetric_eigenvalues().min();
        assert!(min_eig > 0.0, "Kd not positive definite: {min_eig}");
        println!(
            "config {s} zeta {zeta}: |zeta_i/zeta - 1| {ratio:.1e}, modal coupling {coupling:.1e}, \
             closed loop {closed:.1e}, QL iterations {}, omega {:.2}..{:.2} rad/s, min eig Kd {min_eig:.3}",
            warm.iterations,
            omega.min(),
            omega.max()
        );
        worst_ratio = worst_ratio.max(ratio);
        worst_coupling = worst_coupling.max(coupling);
        worst_closed = worst_closed.max(closed);
    }
    // Measured: ratio 2.3e-13, coupling 6.3e-14 (κ(B) = (ω_max/ω_min)² ≈ 1e4,
    // so ε·κ ≈ 3e-12 is the scale for both constructions); closed loop
    // 2.2e-12 (nalgebra's nonsymmetric eigen-solver dominates). The
    // requirement is 1e-9, three decades above.
    assert!(worst_ratio < 1e-9 && worst_coupling < 1e-9, "{worst_ratio:e} {worst_coupling:e}");
    assert!(worst_closed < 1e-9, "{worst_closed:e}");
    assert!(worst_ratio > 0.0, "the ratios were computed");
}

/// Along a 3 kHz path (a new M every tick, as in the controller) every tick
/// is exact, and Kd agrees with an independent construction,
/// `2ζ L W Ω^{1/2} Wᵀ Lᵀ` from nalgebra's Cholesky and SymmetricEigen.
#[test]
fn kd_along_a_3khz_path_matches_an_independent_construction() {
    let m = justin();
    let nb = m.nb();
    let kp = DVector::from_vec(justin_kp(&m));
    let na = kp.len();
    let q0 = m.pose("arms_extended").unwrap().clone();
    let mut dd = DoubleDiagonalization::new(na);
    let mut Kd = DMatrix::zeros(na, na);
    let (mut worst_kd, mut worst_ratio, mut max_iter) = (0.0_f64, 0.0_f64, 0);
    for i in 0..30 {
        // 0.6 rad/s on every joint, ticks of 1/3000 s.
        let q = q0.map_with_location(|k, _, x| if k >= nb { x + 0.6 * i as f64 / 3000.0 } else { x });
        let M = H_of(&m, &q).view((nb, nb), (na, na)).into_owned();
        dd.compute(&M, &kp, 0.7, &mut Kd).unwrap();
        let L = M.clone().cholesky().unwrap().l();
        let Li = L.clone().try_inverse().unwrap();
        let B = &Li * DMatrix::from_diagonal(&kp) * Li.transpose();
        let eig = nalgebra::SymmetricEigen::new(0.5 * (&B + B.transpose()));
        let S = &eig.eigenvectors
            * DMatrix::from_diagonal(&eig.eigenvalues.map(|w2| w2.sqrt()))
            * eig.eigenvectors.transpose();
        let reference = 1.4 * &L * S * L.transpose();
        worst_kd = worst_kd.max((&Kd - &reference).amax() / reference.amax());
        let (omega, D) = modal(&M, &kp, &Kd);
        worst_ratio = worst_ratio.max(modal_errors(&omega, &D, 0.7).0);
        max_iter = max_iter.max(dd.iterations);
    }
    println!("3 kHz path: Kd vs independent {worst_kd:.1e}, |zeta_i/zeta - 1| {worst_ratio:.1e}, QL iterations <= {max_iter}");
    // Measured: Kd 4.1e-14 relative, ratios 2.8e-13; at most 31 QL
    // iterations for 17 modes.
    assert!(worst_kd < 5e-13 && worst_ratio < 1e-9, "{worst_kd:e} {worst_ratio:e}");
    assert!(max_iter <= 3 * na, "{max_iter} QL iterations");
}

#[test]
fn a_joint_without_stiffness_gets_no_damping_and_kd_stays_semidefinite() {
    let m = justin();
    let mut kp = DVector::from_vec(justin_kp(&m));
    let na = kp.len();
    kp[na - 1] = 0.0;
    let M = justin_M(&m, 1.0);
    let mut dd = DoubleDiagonalization::new(na);
    let mut Kd = DMatrix::zeros(na, na);
    dd.compute(&M, &kp, 0.7, &mut Kd).unwrap();
    let (omega, D) = modal(&M, &kp, &Kd);
    let k0 = omega.imin();
    let eig = Kd.clone().symmetric_eigenvalues();
    println!(
        "kp = 0 on one joint: omega_min {:.1e}, its modal damping {:.1e}, Kd eigenvalues {:.1e}..{:.1e}",
        omega[k0],
        D[(k0, k0)],
        eig.min(),
        eig.max()
    );
    // The zero-stiffness mode: ω = 0 to rounding (measured 6e-7 rad/s, from an
    // eigenvalue ~4e-13 of B), its damping 1.7e-6 (of Kd's 240); Kd ⪰ 0
    // (smallest eigenvalue measured +1.8e-7).
    assert!(omega[k0] < 1e-5 && D[(k0, k0)].abs() < 1e-6 * Kd.amax(), "{} {}", omega[k0], D[(k0, k0)]);
    assert!(eig.min() > -1e-12 * eig.max());
    // Every other mode keeps its damping ratio ζ.
    let worst =
        (0..na).filter(|&i| i != k0).map(|i| (D[(i, i)] / (2.0 * omega[i]) / 0.7 - 1.0).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9, "{worst:e}");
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
