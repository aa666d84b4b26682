//! Double diagonalisation: with the controller's K_d every mode of the
//! linearised closed loop M ë + K_d ė + K_p e = 0 has damping ratio ζ,
//! checked in modal coordinates built independently (nalgebra's Cholesky and
//! SymmetricEigen) and through the closed loop's eigenvalues; K_d is
//! symmetric positive definite; along a smooth path the warm start (no
//! eigen-decomposition) agrees with an independent construction every
//! tick, and a jump, a gain change or a reset falls back to the exact path
//! (which gives the bits of a fresh workspace).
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
        // These configurations are far apart: the reused workspace's warm
        // start fails its bound and falls back, to the bits of a fresh one.
        assert!(!warm.warm, "config {s}: a jump taken warm");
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

/// Along a 3 kHz path (a new M every tick, as in the controller; all ticks
/// after the first warm) every tick is exact, and Kd agrees with an
/// independent construction,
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
    // Measured: Kd 4.9e-14 relative, ratios 3.4e-13 (4.1e-14 and 2.8e-13
    // with QL on every tick); at most 37 QL iterations for 17 modes (the
    // first tick), 1 F² product warm.
    assert!(worst_kd < 5e-13 && worst_ratio < 1e-9, "{worst_kd:e} {worst_ratio:e}");
    assert!(max_iter <= 3 * na, "{max_iter} QL iterations");
}

/// Kd from `2ζ P C^{1/2} P`, `C = P⁻¹ M P⁻¹`, with nalgebra's SymmetricEigen,
/// and C's eigenvalues and eigenvectors.
fn independent_kd(M: &DMatrix<f64>, kp: &DVector<f64>, zeta: f64) -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>) {
    let n = M.nrows();
    let p = kp.map(f64::sqrt);
    let C = DMatrix::from_fn(n, n, |i, j| M[(i, j)] / (p[i] * p[j]));
    let e = nalgebra::SymmetricEigen::new(C);
    let S = &e.eigenvectors * DMatrix::from_diagonal(&e.eigenvalues.map(f64::sqrt)) * e.eigenvectors.transpose();
    let P = DMatrix::from_diagonal(&p);
    (2.0 * zeta * &P * S * &P, e.eigenvalues, e.eigenvectors)
}

/// The error of Kd in C's modal norm: max |Vᵀ P⁻¹ (Kd − Kd_ref) P⁻¹ V|ᵢⱼ
/// / (2ζ (λᵢλⱼ)^{1/4}), the relative error of each mode's damping and
/// coupling (what the warm start's bound controls).
fn modal_norm_error(
    Kd: &DMatrix<f64>,
    reference: &DMatrix<f64>,
    kp: &DVector<f64>,
    lambda: &DVector<f64>,
    V: &DMatrix<f64>,
    zeta: f64,
) -> f64 {
    let Pi = DMatrix::from_diagonal(&kp.map(|k| 1.0 / k.sqrt()));
    let E = V.transpose() * &Pi * (Kd - reference) * &Pi * V / (2.0 * zeta);
    let n = lambda.len();
    let mut worst = 0.0_f64;
    for i in 0..n {
        for j in 0..n {
            worst = worst.max(E[(i, j)].abs() / (lambda[i] * lambda[j]).sqrt().sqrt());
        }
    }
    worst
}

/// The warm start along the tick bench's 3 kHz path (every joint moving,
/// up to 0.6 rad/s), with two jumps (0.5 s of path skipped and restored), a
/// gain change and a reset: every tick's Kd against [`independent_kd`],
/// and the modal damping ratios through the independent modal coordinates.
#[test]
fn warm_start_along_a_3khz_path_with_jumps_matches_an_independent_construction() {
    let m = justin();
    let nb = m.nb();
    let na = m.nq() - nb;
    let q0 = m.pose("arms_extended").unwrap().clone();
    for kp0 in [DVector::from_element(na, 300.0), DVector::from_vec(justin_kp(&m))] {
        let mut dd = DoubleDiagonalization::new(na);
        let mut Kd = DMatrix::zeros(na, na);
        let (mut worst_warm, mut worst_cold, mut worst_kd, mut worst_ratio, mut worst_bound) =
            (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
        let (mut warm_ticks, mut max_products, mut worst_damp) = (0, 0, 0.0_f64);
        let ticks = 3000;
        for i in 0..ticks {
            let jumped = (1000..1010).contains(&i);
            let t = i as f64 / 3000.0 + if jumped { 0.5 } else { 0.0 };
            let kp = if i >= 2000 { &kp0 * 1.1 } else { kp0.clone() };
            if i == 2500 {
                dd.reset();
            }
            let q = q0.map_with_location(
                |k, _, x| if k >= nb { x + 0.3 * (2.0 * t + 0.3 * (k - nb) as f64).sin() } else { x },
            );
            let M = H_of(&m, &q).view((nb, nb), (na, na)).into_owned();
            dd.compute(&M, &kp, 0.7, &mut Kd).unwrap();
            // The first tick, the jumps, the gain change and the reset are cold.
            if matches!(i, 0 | 1000 | 1010 | 2000 | 2500) {
                assert!(!dd.warm, "tick {i} taken warm (bound {:.1e})", dd.error_bound);
            }
            let (reference, lambda, V) = independent_kd(&M, &kp, 0.7);
            let err = modal_norm_error(&Kd, &reference, &kp, &lambda, &V, 0.7);
            if dd.warm {
                warm_ticks += 1;
                worst_warm = worst_warm.max(err);
                worst_bound = worst_bound.max(dd.error_bound);
                max_products = max_products.max(dd.iterations);
            } else {
                worst_cold = worst_cold.max(err);
            }
            worst_kd = worst_kd.max((&Kd - &reference).amax() / reference.amax());
            worst_damp = worst_damp.max(damp_error(&mut dd, &reference, i));
            assert_eq!((&Kd - Kd.transpose()).amax(), 0.0, "Kd exactly symmetric");
            if i % 50 == 0 {
                let (omega, D) = modal(&M, &kp, &Kd);
                worst_ratio = worst_ratio.max(modal_errors(&omega, &D, 0.7).0);
            }
        }
        println!(
            "3 kHz path, kp {:.0}..{:.0}: {warm_ticks}/{ticks} ticks warm (at most {max_products} F² products, bound <= {worst_bound:.1e}); \
             modal-norm error warm {worst_warm:.1e}, cold {worst_cold:.1e}; Kd vs independent {worst_kd:.1e}; \
             Kd e from the factors {worst_damp:.1e}; |zeta_i/zeta - 1| {worst_ratio:.1e}",
            kp0.min(),
            kp0.max()
        );
        // The test exercises the warm start: all but a few ticks after each
        // cold one are warm.
        assert!(warm_ticks >= ticks - 20, "{warm_ticks} warm ticks");
        // Measured (uniform kp; Justin's gains): modal-norm error warm
        // 1.5e-13; 4.4e-13 (rounding of the construction: the iteration's
        // own bound is <= 1e-14), cold 8.4e-13; 3.3e-13 (QL's ε·κ, up to
        // 1.3e-12 over 6000 ticks); Kd 1.2e-14; 1.9e-14 of max |Kd|; damping
        // ratios 8.2e-13; 3.0e-13. Bounds about 10× above, the ratios' the
        // requirement.
        assert!(worst_bound <= 1e-14, "{worst_bound:e}");
        assert!(worst_warm < 5e-12 && worst_cold < 2e-11, "{worst_warm:e} {worst_cold:e}");
        assert!(worst_kd < 3e-13 && worst_ratio < 1e-9, "{worst_kd:e} {worst_ratio:e}");
        // Measured (uniform kp; Justin's gains): 5.9e-15; 1.1e-14 against the
        // independent Kd, the size of the formed Kd's own error.
        assert!(worst_damp < 1e-13, "{worst_damp:e}");
    }
}

/// `Kd e` as the PD step applies it ([`DoubleDiagonalization::damp`], from
/// Kd's factors) against `reference · e`, relative to ‖reference‖∞ ‖e‖∞,
/// for an e that changes with the tick.
fn damp_error(dd: &mut DoubleDiagonalization, reference: &DMatrix<f64>, tick: usize) -> f64 {
    let n = reference.nrows();
    let e = DVector::from_fn(n, |k, _| (0.7 * tick as f64 + 1.3 * k as f64).sin());
    let mut out = DVector::from_element(n, 1.0);
    dd.damp(0.7, e.as_slice(), out.as_mut_slice());
    let expected = DVector::from_element(n, 1.0) - reference * &e;
    let norm = reference.row_iter().map(|r| r.abs().sum()).fold(0.0, f64::max) * e.amax();
    (out - expected).amax() / norm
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
    // The PD step's Kd e, from this (factor) form's Y, against the formed Kd
    // (measured 1.8e-16 of ‖Kd‖∞ ‖e‖∞).
    let damp = damp_error(&mut dd, &Kd, 0);
    println!("kp = 0 on one joint: Kd e from the factors {damp:.1e}");
    assert!(damp < 1e-13, "{damp:e}");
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
    // eigenvalue ~4e-13 of B), its damping 2.3e-26 (of Kd's 240); Kd ⪰ 0
    // (smallest eigenvalue measured −2.8e-40: zero to rounding). (Before the
    // QL path, bf55e79, Jacobi sweeps left 1.7e-6 and +1.8e-7.)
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
