//! Is the sampled feedback loop stable? A check before each run: the plant
//! linearised at the initial state ([`crate::plant::linear`]), the
//! controller's torque differentiated with respect to what it reads, and
//! the two closed through the zero-order hold of the control period.
//!
//! A controller tuned on the held-base inertia H_aa can be unstable on the
//! plant it runs: on a light free-floating base a joint's effective inertia
//! is the base's, not the arm's, and an explicit damping loop diverges at
//! the Nyquist frequency once `K_d T / m_eff > 2` (every tick overshoots the
//! one before). The run then shows a limit cycle against the torque limits
//! and its metrics measure that as well as the law. This check names it.
//!
//! **The linear loop.** With x = (q, q̇) in full coordinates, the plant
//! `ẋ = A x + B τ` and the controller `τ_k = G x_k` (G = ∂τ/∂x through the
//! sensor map: the controller reads the actuated joints and the base
//! coordinates), the torque held over each period T gives
//! `x_{k+1} = (Φ + Γ G) x_k`, `[[Φ, Γ], [0, I]] = exp([[A, B], [0, 0]] T)`
//! (exact for the linear plant, whatever its own stiff modes: springs and
//! cables act continuously, only the controller samples). Its spectral
//! radius ρ is the growth per period of the fastest-growing mode; free
//! coordinates (a free-floating base's position) give eigenvalues at 1.
//!
//! **The verdict.** A mode is reported when it grows at least
//! [`GROWTH`]-fold within the run (ρ^ticks ≥ 10): a run that long is
//! dominated by it. The report gives ρ, the mode's frequency (the angle of
//! its eigenvalue; π is the Nyquist frequency) and the coordinates that
//! carry it (their shares of the mode's velocity, by inverse iteration).
//! For a reported mode it also checks the same gains at 2, 4, 8 and 16
//! times the control rate (the run as long, so that many more ticks) and
//! names the first rate the loop passes at: the remedy that keeps the
//! gains, where the other is lower gains on the carriers.
//!
//! **What it leaves out.** Torque limits, sensor noise, quantisation and
//! `[faults]` (a delay adds states this model does not have); the
//! controller's own states (a tracked reference, the warm start of its
//! damping) are held at their initial values: each perturbed tick starts
//! from the controller's reset state. It is local: a loop stable here can
//! still go unstable later along the motion.
#![allow(non_snake_case)]

use nalgebra::{Complex, DMatrix, DVector, Schur};
use rns_controller::control::{Controller, Measured, Reference, Registry};

use crate::fmt::sig4;
use crate::plant::linear::{self, Linearised};
use crate::validate::Scenario;

/// The growth within the run from which an unstable mode is reported.
pub const GROWTH: f64 = 10.0;

/// Multiples of the control rate tried for a reported mode.
pub const FASTER: [u32; 4] = [2, 4, 8, 16];

/// Central-difference step of the controller's readings (rad, m, rad/s, m/s).
const STEP: f64 = 1e-6;

/// The sampled loop of one mode at the initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopStability {
    /// Spectral radius of the closed loop over one control period.
    pub radius: f64,
    /// Frequency of the fastest-growing mode, Hz.
    pub frequency_hz: f64,
    /// The control rate, Hz (its half is the Nyquist frequency).
    pub rate_hz: f64,
    /// ρ^ticks: that mode's growth over the run.
    pub growth: f64,
    /// The coordinates carrying that mode, with their shares of its
    /// velocity (largest first, those ≥ 5 %).
    pub carriers: Vec<(String, f64)>,
    /// For a reported mode, after [`check`]: the faster rates tried.
    pub faster: Option<Faster>,
}

/// The same gains at [`FASTER`] times the control rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Faster {
    /// The first rate they pass the check at (None: none up to `up_to_hz`).
    pub passes_at_hz: Option<f64>,
    /// The fastest rate tried.
    pub up_to_hz: f64,
}

impl LoopStability {
    /// Whether the fastest-growing mode grows [`GROWTH`]-fold within the run.
    pub fn unstable(&self) -> bool {
        self.growth >= GROWTH
    }

    /// A warning for an unstable loop (None when stable).
    pub fn warning(&self) -> Option<String> {
        if !self.unstable() {
            return None;
        }
        let nyquist = 0.5 * self.rate_hz;
        let at = if (self.frequency_hz - nyquist).abs() <= 1e-3 * nyquist {
            format!("{} Hz (the Nyquist frequency of the {} Hz control rate)", sig4(nyquist), sig4(self.rate_hz))
        } else {
            format!("{} Hz (control rate {} Hz)", sig4(self.frequency_hz), sig4(self.rate_hz))
        };
        let carriers: Vec<String> = self.carriers.iter().map(|(n, s)| format!("{n} {:.0} %", 100.0 * s)).collect();
        let doubling = std::f64::consts::LN_2 / self.radius.ln() / self.rate_hz;
        let remedy = match &self.faster {
            Some(Faster { passes_at_hz: Some(hz), .. }) => format!(
                "; with the same gains it passes at controller.rate = {} Hz (with a plant.dt that divides its period), \
                 or lower the gains of its carriers",
                sig4(*hz)
            ),
            Some(Faster { passes_at_hz: None, up_to_hz }) => {
                format!(
                    "; with the same gains it fails up to {} Hz too: lower the gains of its carriers",
                    sig4(*up_to_hz)
                )
            }
            None => String::new(),
        };
        Some(format!(
            "the sampled feedback loop is unstable at the initial state: a mode at {at} grows ×{:.3} per control \
             period (doubling every {} s), carried by {}; this mode's results measure that instability as well \
             as the law (a linearised check: plant at the initial state, torque limits and faults left out){remedy}",
            self.radius,
            sig4(doubling),
            carriers.join(", ")
        ))
    }
}

/// The sampled loop of `mode` in `sc` at the initial state `q0` (independent
/// coordinates, the plant's start); for a reported mode, the first faster
/// rate ([`FASTER`]) the same gains pass at.
pub fn check(sc: &Scenario, mode: &str, registry: &Registry, q0: &[f64]) -> Result<LoopStability, String> {
    let (plant, G) = linearise_loop(sc, mode, registry, q0)?;
    let mut l = closed_loop(&plant, &G, sc.period, sc.ticks)?;
    if l.unstable() {
        let mut faster = Faster { passes_at_hz: None, up_to_hz: l.rate_hz * FASTER[FASTER.len() - 1] as f64 };
        for k in FASTER {
            // The controller rebuilt at the faster rate (a law may use its
            // period), the run as long.
            let mut at = sc.clone();
            at.period = sc.period / k as f64;
            at.ticks = sc.ticks * k as usize;
            at.config.period = at.period;
            let (_, G) = linearise_loop(&at, mode, registry, q0)?;
            if !closed_loop(&plant, &G, at.period, at.ticks)?.unstable() {
                faster.passes_at_hz = Some(l.rate_hz * k as f64);
                break;
            }
        }
        l.faster = Some(faster);
    }
    Ok(l)
}

/// The plant linearised at `q0` and the controller's G = ∂τ/∂x there.
pub fn linearise_loop(
    sc: &Scenario,
    mode: &str,
    registry: &Registry,
    q0: &[f64],
) -> Result<(Linearised, DMatrix<f64>), String> {
    let mut ctl =
        Controller::with_registry(sc.belief.clone(), sc.config_for(mode), registry).map_err(|e| e.to_string())?;
    let nb = sc.truth.nb();
    // What the controller reads at the start (at rest), and its reference at t = 0.
    let base_q: Vec<f64> = q0[..nb].to_vec();
    let q: Vec<f64> = q0[nb..].to_vec();
    let (na, nr) = (q.len(), sc.layout.driven.len());
    let readings: Vec<f64> = [q.clone(), vec![0.0; na], base_q, vec![0.0; nb]].concat();
    let (mut q_r, mut qd_r, mut qdd_r) = (vec![0.0; nr], vec![0.0; nr], vec![0.0; nr]);
    sc.trajectory.eval(0.0, &mut q_r, &mut qd_r, &mut qdd_r);
    let split = |r: &[f64]| -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        (r[..na].to_vec(), r[na..2 * na].to_vec(), r[2 * na..2 * na + nb].to_vec(), r[2 * na + nb..].to_vec())
    };
    let initial = split(&readings);
    let at_start = Measured { q: &initial.0, qd: &initial.1, base_q: &initial.2, base_qd: &initial.3 };
    let mut tau = |r: &[f64]| -> Result<DVector<f64>, String> {
        sc.plan(&mut ctl, &at_start)?;
        let (q, qd, bq, bqd) = split(r);
        let m = Measured { q: &q, qd: &qd, base_q: &bq, base_qd: &bqd };
        let out = ctl.tick(0.0, &m, &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r }).map_err(|e| e.to_string())?;
        Ok(out.tau.clone())
    };
    let tau0 = tau(&readings)?;
    let plant = linear::linearise(&sc.truth, &sc.plant, q0, tau0.as_slice()).map_err(|e| e.to_string())?;
    // G: ∂τ/∂x in full coordinates, column by column of the readings.
    let n = plant.n;
    let columns: Vec<usize> = plant
        .actuated
        .iter()
        .copied()
        .chain(plant.actuated.iter().map(|&i| n + i))
        .chain(plant.base.iter().copied())
        .chain(plant.base.iter().map(|&i| n + i))
        .collect();
    let mut G = DMatrix::zeros(na, 2 * n);
    for (j, &col) in columns.iter().enumerate() {
        let (mut plus, mut minus) = (readings.clone(), readings.clone());
        plus[j] += STEP;
        minus[j] -= STEP;
        let d = (tau(&plus)? - tau(&minus)?) / (2.0 * STEP);
        G.column_mut(col).copy_from(&d);
    }
    Ok((plant, G))
}

/// ρ, the dominant mode and its carriers of `x_{k+1} = (Φ + Γ G) x_k`.
pub fn closed_loop(plant: &Linearised, G: &DMatrix<f64>, period: f64, ticks: usize) -> Result<LoopStability, String> {
    let M = transition(plant, G, period);
    let dim = M.nrows();
    // nalgebra's QR iteration has no balancing and a fixed deflation rule:
    // as given, then balanced, then with a looser deflation (1e-14).
    let balanced = balanced(&M);
    let attempts = [(&M, f64::EPSILON), (&balanced, f64::EPSILON), (&M, 1e-14), (&balanced, 1e-14)];
    let Some(schur) = attempts.iter().find_map(|(m, eps)| Schur::try_new((*m).clone(), *eps, 100 * dim.max(1))) else {
        return Err("the eigenvalues of the sampled loop did not converge".into());
    };
    let eig = schur.complex_eigenvalues();
    let lambda = eig.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap_or(Complex::new(0.0, 0.0));
    let radius = lambda.norm();
    let rate_hz = 1.0 / period;
    let frequency_hz = lambda.arg().abs() / (2.0 * std::f64::consts::PI) * rate_hz;
    Ok(LoopStability {
        radius,
        frequency_hz,
        rate_hz,
        growth: radius.powf(ticks as f64),
        carriers: carriers(&M, lambda, plant),
        faster: None,
    })
}

/// The closed loop over one period, `Φ + Γ G`:
/// `[[Φ, Γ], [0, I]] = exp([[A, B], [0, 0]] T)`.
fn transition(plant: &Linearised, G: &DMatrix<f64>, period: f64) -> DMatrix<f64> {
    let (n2, na) = (2 * plant.n, plant.B.ncols());
    let mut Z = DMatrix::zeros(n2 + na, n2 + na);
    Z.view_mut((0, 0), (n2, n2)).copy_from(&(&plant.A * period));
    Z.view_mut((0, n2), (n2, na)).copy_from(&(&plant.B * period));
    let E = Z.exp();
    let Phi = E.view((0, 0), (n2, n2)).into_owned();
    let Gamma = E.view((0, n2), (n2, na)).into_owned();
    Phi + Gamma * G
}

/// `D⁻¹ M D` with D a diagonal of powers of two that makes each row and
/// its column about equal in norm (the balancing of LAPACK's `gebal`,
/// without permutations): the same eigenvalues, exactly, and a matrix the
/// QR iteration converges on when the state mixes scales (metres, radians,
/// their rates; a 2.5 t base beside a 0.2 kg wrist).
fn balanced(M: &DMatrix<f64>) -> DMatrix<f64> {
    let mut B = M.clone();
    let n = B.nrows();
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&k| k != i).map(|k| B[(k, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&k| k != i).map(|k| B[(i, k)].abs()).sum();
            if !(c > 0.0 && r > 0.0 && c.is_finite() && r.is_finite()) {
                continue;
            }
            // Column i times f, row i over f: their norms become c f and r / f.
            let (mut cf, mut rf, mut f) = (c, r, 1.0);
            while cf < rf / 2.0 {
                (cf, rf, f) = (2.0 * cf, rf / 2.0, 2.0 * f);
            }
            while cf >= 2.0 * rf {
                (cf, rf, f) = (cf / 2.0, 2.0 * rf, f / 2.0);
            }
            if cf + rf < 0.95 * (c + r) {
                converged = false;
                B.column_mut(i).scale_mut(f);
                B.row_mut(i).unscale_mut(f);
            }
        }
        if converged {
            break;
        }
    }
    B
}

/// The shares of the eigenvector of `lambda` in each coordinate's velocity
/// (inverse iteration with a shift just off `lambda`), those ≥ 5 %.
fn carriers(M: &DMatrix<f64>, lambda: Complex<f64>, plant: &Linearised) -> Vec<(String, f64)> {
    let n = plant.n;
    let dim = M.nrows();
    let shift = lambda * (1.0 + 1e-9) + Complex::new(1e-12, 1e-12);
    let mut S: DMatrix<Complex<f64>> = M.map(|x| Complex::new(x, 0.0));
    for i in 0..dim {
        S[(i, i)] -= shift;
    }
    let lu = S.lu();
    let mut v: DVector<Complex<f64>> = DVector::from_element(dim, Complex::new(1.0, 0.0));
    for _ in 0..4 {
        let Some(w) = lu.solve(&v) else { return Vec::new() };
        let norm = w.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Vec::new();
        }
        v = w.unscale(norm);
    }
    let energy: Vec<f64> = (0..n).map(|i| v[n + i].norm_sqr()).collect();
    let total: f64 = energy.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    let mut out: Vec<(String, f64)> = energy
        .iter()
        .enumerate()
        .map(|(i, e)| (plant.names[i].clone(), e / total))
        .filter(|(_, s)| *s >= 0.05)
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One joint of inertia `m`, no forces but the controller's.
    fn double_integrator(m: f64) -> Linearised {
        Linearised {
            n: 1,
            A: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
            B: DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / m]),
            actuated: vec![0],
            base: Vec::new(),
            names: vec!["j".into()],
        }
    }

    /// PD u = −kp q − kd q̇.
    fn pd(kp: f64, kd: f64) -> DMatrix<f64> {
        DMatrix::from_row_slice(1, 2, &[-kp, -kd])
    }

    #[test]
    fn the_transition_of_a_held_torque_on_a_double_integrator_is_exact() {
        let (m, kp, kd, T) = (0.01, 30.0, 0.5, 1e-3);
        let M = transition(&double_integrator(m), &pd(kp, kd), T);
        // q' = q + T q̇ + T²/2m u, q̇' = q̇ + T/m u.
        let exact = DMatrix::from_row_slice(
            2,
            2,
            &[1.0 - kp * T * T / (2.0 * m), T - kd * T * T / (2.0 * m), -kp * T / m, 1.0 - kd * T / m],
        );
        assert!((&M - &exact).abs().max() < 1e-14, "{M} against {exact}");
    }

    #[test]
    fn the_explicit_damping_bound_kd_t_over_m_below_2_is_where_the_loop_turns_unstable() {
        // Jury's test on z² − (2 − a/2 − b) z + (1 − b + a/2), a = kp T²/m,
        // b = kd T/m: stable iff a/2 < b < 2 (for small a the bound is b < 2).
        let (m, kp, T) = (0.01, 1.0, 1e-3);
        for (b, stable) in [(1.99, true), (2.01, false)] {
            let l = closed_loop(&double_integrator(m), &pd(kp, b * m / T), T, 1000).unwrap();
            assert_eq!(l.radius < 1.0, stable, "b = {b}: {l:?}");
            if !stable {
                assert_eq!(l.frequency_hz, 500.0, "a real negative eigenvalue: the Nyquist frequency");
            }
        }
        // And the other bound: kp T / 2 < kd (a/2 < b), here at b = 0.1.
        for (a, stable) in [(0.19, true), (0.21, false)] {
            let l = closed_loop(&double_integrator(m), &pd(a * m / (T * T), 0.1 * m / T), T, 1000).unwrap();
            assert_eq!(l.radius < 1.0, stable, "a = {a}: {l:?}");
        }
        let l = closed_loop(&double_integrator(m), &pd(kp, 2.2 * m / T), T, 1000).unwrap();
        assert!(l.unstable() && l.warning().unwrap().contains("Nyquist"), "{l:?}");
        assert_eq!(l.carriers, vec![("j".to_string(), 1.0)]);
        // The remedy is named only once faster rates were tried.
        assert!(!l.warning().unwrap().contains("same gains"));
        let tried = |passes_at_hz| LoopStability { faster: Some(Faster { passes_at_hz, up_to_hz: 16e3 }), ..l.clone() };
        assert!(tried(Some(2e3)).warning().unwrap().ends_with(
            "with the same gains it passes at controller.rate = 2000 Hz (with a plant.dt that divides its period), \
             or lower the gains of its carriers"
        ));
        assert!(tried(None)
            .warning()
            .unwrap()
            .ends_with("with the same gains it fails up to 16000 Hz too: lower the gains of its carriers"));
    }

    #[test]
    fn balancing_keeps_the_eigenvalues() {
        let M = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 2.0, 1e3, 0.0, 1e-3, 3.0]);
        let B = balanced(&M);
        let sorted = |m: &DMatrix<f64>| {
            let mut e: Vec<f64> = m.complex_eigenvalues().iter().map(|z| z.re).collect();
            e.sort_by(f64::total_cmp);
            e
        };
        for (x, y) in sorted(&M).iter().zip(sorted(&B)) {
            assert!((x - y).abs() < 1e-12, "{x} {y}");
        }
        assert!(B.abs().max() < 1e3, "balanced: {B}");
    }
}
