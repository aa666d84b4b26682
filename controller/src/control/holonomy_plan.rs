//! The holonomy plan of `rns_return` (`plan = "holonomy"`): with one
//! redundant compensating direction, shape the reactionless path during the
//! driven motion so that after it the null-space return can reach home.
//!
//! # Why a plan (beyond the paper; issue 11's "plan the compensating motion
//! over the whole motion")
//!
//! Reactionless compensating velocities satisfy, on the nulled rows N with
//! the free base coordinates F eliminated (Ĥ_Nx = H_Nx − H_NF H_FF⁻¹ H_Fx),
//!
//! ```text
//! Ĥ_Nc q̇_c + Ĥ_Nr q̇_r = 0   ⇔   q̇_c = −Ĥ_Nc⁺ Ĥ_Nr q̇_r + n s,
//! ```
//!
//! n the unit null vector of the |N| × (|N| + 1) matrix Ĥ_Nc (its
//! generalised cross product: n_i = (−1)^i det Ĥ_Nc without column i), s a
//! free speed. Once the driven joints rest, q̇_r = 0 and q̇_c = n s: a field
//! of single directions, which is always integrable, so the compensating
//! joints can move without a reaction only along the one curve C through
//! where the motion left them. The law's null-space return then slides along
//! C and stops where C is locally nearest home: the displacement that
//! `rns_return` without a plan leaves on ETS-VII. Home is reachable only if the motion ends on the curve
//! C_home through home (at the driven joints' final pose). During the motion
//! the field n(q_c, q_r(t)) turns with the driven joints, so the speed
//! profile s(t) moves the end point across curves: this is the holonomy of
//! the path.
//!
//! # The plan
//!
//! s(t) = Σ_k a_k sin(kπτ), τ = (t − t₀)/(t₁ − t₀) over the driven motion
//! [t₀, t₁] (from one tick before the first to the last tick at which the
//! driven reference moves), zero at both ends. On the law's own model, the
//! kinematic path above is integrated (RK4, `STEP`), then the null-space
//! return after it, as the flow q̇_c = −n nᵀ(q_c − home) at the final driven
//! pose (for `RETURN_TIME`, in steps of at most `RETURN_ARC` along the
//! curve; it never increases the distance from home, and stops where the
//! curve through the end point is nearest home).
//! The residual is where that flow ends, minus home. The plan minimises
//! |residual|² + μ |a|² (μ = `plan_speed_weight`: the null-space speed costs)
//! by Levenberg–Marquardt on a (finite-difference Jacobian) from `starts`
//! starting points (a = 0, then seeded ChaCha8 draws of amplitudes 3, 6 and
//! 10 rad/s in turn); the best is kept. The plan is the path for that a,
//! integrated again at the control period, with its velocities and
//! accelerations (central differences).
//!
//! The plan is kinematic (no torque, speed or joint limits) and open loop on
//! the model the law believes in; in the window the law's reference is the
//! plan (see rns_return.rs), and after it the law's own null-space return
//! does what the flow above predicts.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::law::Preview;
use crate::reduced_coupling::{CouplingStart, ReducedCoupling};

/// RK4 step of the planning rollouts, s.
const STEP: f64 = 5e-3;
/// The null-space return after the motion, as the plan predicts it: unit
/// rate, this long (s), in RK4 steps that move at most `RETURN_ARC` (rad)
/// along the curve and last at most `RETURN_STEP` (s).
const RETURN_TIME: f64 = 12.0;
const RETURN_STEP: f64 = 0.5;
const RETURN_ARC: f64 = 0.04;
/// Levenberg–Marquardt iterations per start, finite-difference step.
const ITERATIONS: usize = 60;
/// A start has converged when an accepted step improves its objective by
/// less than this fraction.
const STALL: f64 = 1e-6;
const FD: f64 = 1e-5;

/// The planned compensating path over [t0, t1], sampled every control period.
#[derive(Clone, Debug)]
pub struct Plan {
    pub t0: f64,
    pub t1: f64,
    pub period: f64,
    /// q_c, q̇_c, q̈_c per tick from t0 (compensating order).
    pub q: Vec<DVector<f64>>,
    pub qd: Vec<DVector<f64>>,
    pub qdd: Vec<DVector<f64>>,
    /// Distance of the end point from C_home, rad (0 = home reachable).
    pub residual: f64,
    /// The same without a plan (a = 0).
    pub residual_unplanned: f64,
    /// max |s|, rad/s: the largest null-space speed of the plan.
    pub peak_speed: f64,
    pub coefficients: Vec<f64>,
}

/// What a plan is computed from.
pub struct PlanInput<'a> {
    pub from: CouplingStart<'a>,
    pub preview: &'a Preview<'a>,
    pub basis: usize,
    pub starts: usize,
    pub seed: u64,
    /// μ, s²: the plan minimises |residual|² + μ |a|² (a in rad/s).
    pub speed_weight: f64,
}

/// The kinematic reactionless model: q̇_c for (q_c, q_r, q̇_r, s).
struct Kinematics<'a> {
    input: &'a PlanInput<'a>,
    reduced: ReducedCoupling<'a>,
    /// The previous null vector (its sign is kept continuous).
    n_prev: DVector<f64>,
    /// The first singular matrix met (H_FF, or Ĥ_Nc Ĥ_Ncᵀ: rank lost), if any:
    /// the plan is then an error, never a silently wrong path.
    singular: Option<String>,
}

impl<'a> Kinematics<'a> {
    fn new(input: &'a PlanInput<'a>) -> Kinematics<'a> {
        Kinematics {
            input,
            reduced: ReducedCoupling::new(&input.from),
            n_prev: DVector::zeros(input.from.partition.c.len()),
            singular: None,
        }
    }

    fn singular_at(&mut self, what: &str) {
        if self.singular.is_none() {
            let q: Vec<String> = self.reduced.q.iter().map(|x| format!("{x:.4}")).collect();
            self.singular = Some(format!("{what} is singular on the planned path, at q = [{}]", q.join(", ")));
        }
    }

    /// Ĥ_N over the columns c and r at (q_c, q_r).
    fn reduced(&mut self, q_c: &DVector<f64>, q_r: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let (c, r, singular) = self.reduced.blocks(q_c, q_r);
        if singular {
            self.singular_at("H_FF of the free base coordinates");
        }
        (c, r)
    }

    /// q̇_c = −Ĥ_Nc⁺ Ĥ_Nr q̇_r + n s, and n.
    fn rate(&mut self, q_c: &DVector<f64>, q_r: &[f64], qd_r: &[f64], s: f64) -> (DVector<f64>, DVector<f64>) {
        let (A, B) = self.reduced(q_c, q_r);
        let nc = A.ncols();
        let mut n = DVector::from_fn(nc, |i, _| {
            let cols: Vec<usize> = (0..nc).filter(|&j| j != i).collect();
            let minor = DMatrix::from_fn(A.nrows(), A.nrows(), |r, c| A[(r, cols[c])]);
            if i % 2 == 0 {
                minor.determinant()
            } else {
                -minor.determinant()
            }
        });
        n /= n.norm().max(f64::MIN_POSITIVE);
        if n.dot(&self.n_prev) < 0.0 {
            n.neg_mut();
        }
        self.n_prev.copy_from(&n);
        let b = B * DVector::from_column_slice(qd_r);
        let AAt = &A * A.transpose();
        let y = match AAt.cholesky() {
            Some(c) => c.solve(&b),
            None => {
                self.singular_at("Ĥ_Nc Ĥ_Ncᵀ (the compensating joints lost rank)");
                DVector::zeros(b.len())
            }
        };
        (-(A.transpose() * y) + &n * s, n)
    }
}

fn speed(a: &[f64], tau: f64) -> f64 {
    if !(0.0..=1.0).contains(&tau) {
        return 0.0;
    }
    a.iter().enumerate().map(|(k, c)| c * ((k + 1) as f64 * std::f64::consts::PI * tau).sin()).sum()
}

/// The driven reference at t.
fn driven(p: &Preview, t: f64, nr: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut qd, mut qdd) = (vec![0.0; nr], vec![0.0; nr], vec![0.0; nr]);
    (p.reference)(t, &mut q, &mut qd, &mut qdd);
    (q, qd)
}

impl Kinematics<'_> {
    /// The path for coefficients `a` from t0 to t1 with step h: the states at
    /// every step (the first is the start), and the largest |s|.
    fn rollout(&mut self, a: &[f64], t0: f64, t1: f64, h: f64) -> (Vec<DVector<f64>>, f64) {
        let nr = self.input.from.partition.r.len();
        let mut q_c = self.input.from.q_c();
        self.n_prev.fill(0.0);
        let steps = ((t1 - t0) / h).round().max(1.0) as usize;
        let h = (t1 - t0) / steps as f64;
        let mut out = Vec::with_capacity(steps + 1);
        out.push(q_c.clone());
        let mut peak: f64 = 0.0;
        for k in 0..steps {
            let t = t0 + k as f64 * h;
            let tau = |t: f64| (t - t0) / (t1 - t0);
            let f = |tt: f64, x: &DVector<f64>, this: &mut Self| {
                let (qr, qdr) = driven(this.input.preview, tt, nr);
                let s = speed(a, tau(tt));
                this.rate(x, &qr, &qdr, s).0
            };
            let k1 = f(t, &q_c, self);
            let k2 = f(t + h / 2.0, &(&q_c + &k1 * (h / 2.0)), self);
            let k3 = f(t + h / 2.0, &(&q_c + &k2 * (h / 2.0)), self);
            let k4 = f(t + h, &(&q_c + &k3 * h), self);
            q_c += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            peak = peak.max(speed(a, tau(t)).abs());
            out.push(q_c.clone());
        }
        (out, peak)
    }
}

impl Kinematics<'_> {
    /// Where the null-space return takes `x` at the final driven pose: the
    /// flow q̇_c = −n nᵀ(q_c − home) (which never increases the distance from
    /// home), RK4 over `RETURN_TIME` (steps of at most `RETURN_ARC` rad and
    /// `RETURN_STEP` s); returns q_c − home.
    fn returned(&mut self, x: &DVector<f64>, q_r_end: &[f64]) -> DVector<f64> {
        let home = self.input.from.q_c();
        let zero = vec![0.0; q_r_end.len()];
        let mut x = x.clone();
        let f = |y: &DVector<f64>, this: &mut Self| {
            let n = this.rate(y, q_r_end, &zero, 0.0).1;
            -(&n * n.dot(&(y - &home)))
        };
        let mut t = 0.0;
        while t < RETURN_TIME {
            let k1 = f(&x, self);
            // Short steps where the return moves fast, long ones on its
            // exponential tail (RK4's factor at h = 0.5 is e^-0.5 to 4e-4).
            let h = (RETURN_ARC / k1.norm().max(f64::MIN_POSITIVE)).min(RETURN_STEP).min(RETURN_TIME - t);
            t += h;
            let k2 = f(&(&x + &k1 * (h / 2.0)), self);
            let k3 = f(&(&x + &k2 * (h / 2.0)), self);
            let k4 = f(&(&x + &k3 * h), self);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        x - home
    }
}

/// The first and last time the driven reference moves, on the control ticks.
fn motion_window(p: &Preview, nr: usize) -> Option<(f64, f64)> {
    let (mut q, mut qd, mut qdd) = (vec![0.0; nr], vec![0.0; nr], vec![0.0; nr]);
    let mut window: Option<(f64, f64)> = None;
    for k in 0..=p.ticks {
        let t = k as f64 * p.period;
        (p.reference)(t, &mut q, &mut qd, &mut qdd);
        if qd.iter().chain(&qdd).any(|v| *v != 0.0) {
            window = Some((window.map_or(t, |w| w.0), t));
        }
    }
    window
}

/// The plan, or why there is none.
pub fn plan(input: &PlanInput) -> Result<Plan, String> {
    let p = input.from.partition;
    let (nc, nr) = (p.c.len(), p.r.len());
    if nc != input.from.rows.len() + 1 {
        return Err(format!(
            "the holonomy plan needs exactly one redundant compensating direction: {nc} compensating joints against {} nulled rows",
            input.from.rows.len()
        ));
    }
    let Some((t0, t1)) = motion_window(input.preview, nr) else {
        return Err("the driven reference never moves: nothing to plan".into());
    };
    // Back one tick, so that the window holds the whole motion.
    let t0 = (t0 - input.preview.period).max(0.0);
    let mut kin = Kinematics::new(input);
    let (q_r_end, _) = driven(input.preview, t1, nr);
    let eval = |a: &[f64], kin: &mut Kinematics| {
        let (path, _) = kin.rollout(a, t0, t1, STEP);
        kin.returned(path.last().unwrap(), &q_r_end)
    };
    let K = input.basis;
    let unplanned = eval(&vec![0.0; K], &mut kin).norm();
    let mut rng = ChaCha8Rng::seed_from_u64(input.seed);
    // The objective |e|² + μ|a|²: LM on the stacked residual [e; √μ a].
    let sq = input.speed_weight.sqrt();
    let stacked =
        |e: &DVector<f64>, a: &[f64]| DVector::from_iterator(nc + K, e.iter().copied().chain(a.iter().map(|x| sq * x)));
    let mut best: (f64, Vec<f64>) = (unplanned, vec![0.0; K]);
    for start in 0..input.starts {
        let amplitude = [0.0, 3.0, 6.0, 10.0][start % 4];
        let mut a: Vec<f64> = (0..K).map(|_| amplitude * rng.random_range(-1.0..=1.0)).collect();
        let mut e = stacked(&eval(&a, &mut kin), &a);
        let mut lambda = 1e-2;
        for _ in 0..ITERATIONS {
            let mut J = DMatrix::zeros(nc + K, K);
            for k in 0..K {
                let mut ap = a.clone();
                ap[k] += FD;
                J.set_column(k, &((stacked(&eval(&ap, &mut kin), &ap) - &e) / FD));
            }
            let lhs = J.transpose() * &J + DMatrix::identity(K, K) * lambda;
            let Some(step) = lhs.lu().solve(&(-(J.transpose() * &e))) else { break };
            let scale = (2.0 / step.amax().max(f64::MIN_POSITIVE)).min(1.0);
            let trial: Vec<f64> = a.iter().zip(step.iter()).map(|(x, s)| x + scale * s).collect();
            let et = stacked(&eval(&trial, &mut kin), &trial);
            let before = e.norm();
            if et.norm() < before {
                (a, e) = (trial, et);
                lambda = (lambda * 0.3).max(1e-9);
                // Converged: an accepted step that no longer improves.
                if before - e.norm() < STALL * before {
                    break;
                }
            } else {
                lambda *= 10.0;
            }
            if e.norm() < 1e-6 || lambda > 1e8 {
                break;
            }
        }
        if e.norm() < best.0 {
            best = (e.norm(), a);
        }
    }
    let residual_planned = eval(&best.1, &mut kin).norm();
    let period = input.preview.period;
    // Only the chosen path must avoid singular matrices (a trial may cross one).
    kin.singular = None;
    let (path, peak) = kin.rollout(&best.1, t0, t1, period);
    if let Some(why) = kin.singular {
        return Err(why);
    }
    let qd: Vec<DVector<f64>> = (0..path.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(path.len() - 1));
            (&path[b] - &path[a]) / ((b - a) as f64 * period)
        })
        .collect();
    let qdd: Vec<DVector<f64>> = (0..path.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(path.len() - 1));
            (&qd[b] - &qd[a]) / ((b - a) as f64 * period)
        })
        .collect();
    Ok(Plan {
        t0,
        t1,
        period,
        q: path,
        qd,
        qdd,
        residual: residual_planned,
        residual_unplanned: unplanned,
        peak_speed: peak,
        coefficients: best.1,
    })
}
