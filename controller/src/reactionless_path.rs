//! The reactionless path of a driven motion: where the compensating joints
//! must go so that the nulled base coordinates never move, integrated from
//! the start along the driven reference, before any law runs.
//!
//! With the base at rest on the nulled rows N (free base coordinates F
//! eliminated: [`crate::reduced_coupling`]), the base's momentum on N is
//! Ĥ_Nc q̇_c + Ĥ_Nr q̇_r; kept at zero from rest, with the minimum-norm
//! compensating velocities (W = I, the paper's eq. (10) at the velocity
//! level),
//!
//! ```text
//! q̇_c = −Ĥ_Nc⁺ Ĥ_Nr q̇_r(t),   q_c(0) = the start,
//! ```
//!
//! a path in q_c that depends on the model, the partition and the
//! reference only. On a free-floating base in zero gravity, starting at
//! rest, momentum is conserved and this is exactly the motion that nulls the
//! reaction (the one `rns` commands, up to its tracking error); on a sprung
//! base it is the velocity-level counterpart of eq. (10), whose
//! acceleration-level form adds the velocity terms c_b.
//!
//! **What it shows.** σ_min(Ĥ_Nc) along the path: where it falls below the
//! damping threshold, no bounded compensating motion nulls the reaction
//! (q̇_c grows as 1/σ_min), so a law that nulls it must damp and the base
//! moves; and the joint positions and speeds the path asks for.
//!
//! **Integration.** RK4 from the start to `t_end` with step doubling: a step
//! is accepted when one step of h and two of h/2 agree to [`TOLERANCE`] and
//! it moves q_c at most [`MAX_ARC`] rad (and lasts at most [`MAX_STEP`]).
//! Near a singularity q̇_c grows as 1/σ_min, the two disagree and the steps
//! shrink, so the path approaches it instead of stepping across it; it
//! stops at the first sample with σ_min below the threshold (beyond it the
//! path is not defined), or when a step would be shorter than [`MIN_STEP`].
#![allow(non_snake_case)]

use nalgebra::DVector;

use crate::control::law::ReferenceAt;
use crate::reduced_coupling::{CouplingStart, ReducedCoupling};

/// Longest RK4 step, s.
pub const MAX_STEP: f64 = 2e-2;
/// Largest motion of q_c (Euclidean norm, rad) per step.
pub const MAX_ARC: f64 = 2e-2;
/// Shortest step before the integration gives up, s.
pub const MIN_STEP: f64 = 1e-9;
/// Local error per step (rad, Euclidean norm over q_c) the step size keeps.
pub const TOLERANCE: f64 = 1e-6;

/// What the path is integrated from.
pub struct PathInput<'a> {
    pub from: CouplingStart<'a>,
    /// The driven reference (q_r, q̇_r, q̈_r) at t (driven order).
    pub reference: &'a ReferenceAt<'a>,
    pub t_end: f64,
    /// Where the path stops: σ_min(Ĥ_Nc) below this.
    pub sigma_threshold: f64,
}

/// One point of the path.
#[derive(Clone, Debug)]
pub struct PathSample {
    pub t: f64,
    /// σ_min(Ĥ_Nc) (0 when there are fewer compensating joints than rows).
    pub sigma_min: f64,
    /// Compensating positions and velocities (compensating order).
    pub q_c: DVector<f64>,
    pub qd_c: DVector<f64>,
}

/// Why the integration ended.
#[derive(Clone, Debug, PartialEq)]
pub enum PathEnd {
    /// It reached `t_end`.
    Completed,
    /// σ_min(Ĥ_Nc) fell below the threshold (at the last sample).
    Singular,
    /// H_FF of the free base coordinates is singular (at the last sample).
    FreeSingular,
    /// The step fell below [`MIN_STEP`] (at the last sample).
    Stalled,
}

/// The samples (the first is the start, then one per accepted step) and
/// how the integration ended.
#[derive(Clone, Debug)]
pub struct ReactionlessPath {
    pub samples: Vec<PathSample>,
    pub end: PathEnd,
}

/// The compensating velocity q̇_c = −Ĥ_Nc⁺ Ĥ_Nr q̇_r at (t, q_c), with
/// σ_min(Ĥ_Nc) and whether H_FF was singular.
fn rate(
    reduced: &mut ReducedCoupling,
    input: &PathInput,
    t: f64,
    q_c: &DVector<f64>,
    driven: &mut [Vec<f64>; 3],
) -> (DVector<f64>, f64, bool) {
    let [q_r, qd_r, qdd_r] = driven;
    (input.reference)(t, q_r, qd_r, qdd_r);
    let (A, B, free_singular) = reduced.blocks(q_c, q_r);
    let (rows, nc) = A.shape();
    let b = B * DVector::from_column_slice(qd_r);
    if rows == 0 {
        return (DVector::zeros(nc), f64::INFINITY, free_singular);
    }
    let svd = A.svd(true, true);
    let sigma_min = if nc < rows { 0.0 } else { svd.singular_values.min() };
    // Zero or NaN: no inverse.
    if sigma_min.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return (DVector::zeros(nc), 0.0, free_singular);
    }
    // −V Σ⁻¹ Uᵀ b (full row rank here).
    let (Some(U), Some(Vt)) = (&svd.u, &svd.v_t) else { unreachable!("the SVD was asked for U and Vᵀ") };
    let mut y = U.transpose() * b;
    for (y, s) in y.iter_mut().zip(svd.singular_values.iter()) {
        *y /= -s;
    }
    (Vt.transpose() * y, sigma_min, free_singular)
}

/// One RK4 step of length h from (t, q_c) whose first stage is `k1`.
fn rk4(
    reduced: &mut ReducedCoupling,
    input: &PathInput,
    driven: &mut [Vec<f64>; 3],
    t: f64,
    q_c: &DVector<f64>,
    k1: &DVector<f64>,
    h: f64,
) -> DVector<f64> {
    let mut f = |t: f64, x: &DVector<f64>| rate(reduced, input, t, x, driven).0;
    let k2 = f(t + h / 2.0, &(q_c + k1 * (h / 2.0)));
    let k3 = f(t + h / 2.0, &(q_c + &k2 * (h / 2.0)));
    let k4 = f(t + h, &(q_c + &k3 * h));
    q_c + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Integrate the reactionless path of `input`'s driven reference.
pub fn integrate(input: &PathInput) -> ReactionlessPath {
    let nr = input.from.partition.r.len();
    let mut reduced = ReducedCoupling::new(&input.from);
    let mut driven = [vec![0.0; nr], vec![0.0; nr], vec![0.0; nr]];
    let mut q_c = input.from.q_c();
    let (mut t, mut h) = (0.0, MAX_STEP);
    let mut samples = Vec::new();
    loop {
        let (k1, sigma_min, free_singular) = rate(&mut reduced, input, t, &q_c, &mut driven);
        samples.push(PathSample { t, sigma_min, q_c: q_c.clone(), qd_c: k1.clone() });
        if free_singular {
            return ReactionlessPath { samples, end: PathEnd::FreeSingular };
        }
        if sigma_min < input.sigma_threshold {
            return ReactionlessPath { samples, end: PathEnd::Singular };
        }
        let left = input.t_end - t;
        if left <= 0.0 {
            return ReactionlessPath { samples, end: PathEnd::Completed };
        }
        // Step doubling: a step of h against two of h/2; accepted when they
        // agree to TOLERANCE (and the step moves at most MAX_ARC).
        h = h.min(left).min(MAX_ARC / k1.norm().max(f64::MIN_POSITIVE));
        let next = loop {
            if h < MIN_STEP {
                return ReactionlessPath { samples, end: PathEnd::Stalled };
            }
            let whole = rk4(&mut reduced, input, &mut driven, t, &q_c, &k1, h);
            let half = rk4(&mut reduced, input, &mut driven, t, &q_c, &k1, h / 2.0);
            let k_mid = rate(&mut reduced, input, t + h / 2.0, &half, &mut driven).0;
            let two = rk4(&mut reduced, input, &mut driven, t + h / 2.0, &half, &k_mid, h / 2.0);
            let err = (&two - &whole).norm() / 15.0;
            if err <= TOLERANCE && (&two - &q_c).norm() <= MAX_ARC * (1.0 + 1e-12) {
                break (two, err);
            }
            h /= 2.0;
        };
        q_c = next.0;
        // The last step lands on t_end exactly.
        t = if h == left { input.t_end } else { t + h };
        h = (h * (0.9 * (TOLERANCE / next.1.max(f64::MIN_POSITIVE)).powf(0.2)).min(2.0)).min(MAX_STEP);
    }
}
