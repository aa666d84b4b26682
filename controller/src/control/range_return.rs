//! The range-space return under a reaction budget: steer the part of the
//! compensating displacement that the Reaction Null Space cannot remove
//! back to zero, spending at most a given base reaction, smoothly.
//!
//! # Why a reaction must be spent
//!
//! With the base held, the reaction on base row i is the rate of change of
//! the coupling momentum, `ρ = H_b q̈ + c_b = ṗ`, `p = H_ba q̇_a` (the base
//! coordinates do not enter the kinetic energy of the upper body, so
//! ∂T/∂ξ = 0 and Lagrange's equation of the base row is `d/dt(∂T/∂ξ̇) = ρ`).
//! A reactionless motion from rest keeps p = 0. The RNS motion of eq. (10)
//! lies in the row space of H_bc; once the driven arm stops, the
//! displacement e = q_c − q_c(0) it left has a range part
//! `Y = H_bc e` (one value per nulled base row, kg·m²·rad) which no motion
//! with p = 0 removes to first order: `Ẏ ≈ H_bc q̇_c = p` after the motion.
//! Bringing Y back to zero therefore needs p ≠ 0, and p returns to zero at
//! the end: the return is a rest-to-rest motion of the double integrator
//!
//! ```text
//! Ẏ = p − H_br q̇_rᵈ      ṗ = u      (u: the deliberate reaction)
//! ```
//!
//! (during the driven motion H_br q̇_rᵈ pushes Y away; afterwards it is 0).
//! For a return of a range error Y₀ in a time T with |u| ≤ a, the
//! rest-to-rest bound is `a ≥ 4 |Y₀| / T²` (bang-bang, p triangular);
//! docs/reactionless-return.md derives it for the measured base torque and
//! checks it against the runs.
//!
//! # The law
//!
//! Per nulled row, time-optimal braking with two smoothings:
//!
//! 1. *The braking curve.* Stopping from momentum p with the reaction
//!    ramped over the rise time τ at deceleration a travels about
//!    `p²/(2a) + |p| τ`; the momentum that arrives at Y = 0 exactly is its
//!    inverse, `p*(Y) = −sign(Y) (√(a²τ² + 2a|Y|) − aτ)`. Far from zero it is
//!    the bang-bang curve √(2a|Y|); near zero it is linear, p* ≈ −Y/τ, so
//!    there is no chattering.
//! 2. *Tracking the curve.* `u* = sat_a((p* − p)/τ)`; in the linear zone
//!    (p* ≈ −Y/τ) Ÿ + (1/τ) Ẏ + (1/τ²) Y = 0: ω = 1/τ, ζ = 1/2, so a small
//!    range error overshoots by e^{−π/√3} ≈ 16 % and its envelope falls to
//!    1 % after 4.6/(ζω) ≈ 9.2 τ, whatever its size (the unit test).
//! 3. *Rate limit.* u moves towards u* by at most a·h/τ per tick: a full
//!    0 → a swing takes τ. A base spring of natural period T_b excited by a
//!    ramp of duration τ rings with |sin(π τ/T_b) / (π τ/T_b)| of the ramp's
//!    height (0 at τ = T_b): τ near the base period keeps the measured base
//!    torque at the commanded reaction.
//!
//! During the driven motion Y grows and u saturates at a against it, so the
//! return starts with the motion and p builds up while the driven arm still
//! moves: causally, this is the bang-bang schedule of the bound.
#![allow(non_snake_case)]

use nalgebra::DVector;

/// The budgeted return's state: the deliberate reaction u per nulled row.
#[derive(Clone, Debug)]
pub struct RangeReturn {
    /// a: the reaction budget per row (Nm for rotational base coordinates).
    pub budget: f64,
    /// τ: the rise time of the reaction, s.
    pub rise_time: f64,
    /// The deliberate reaction of this tick, u (rows).
    pub u: DVector<f64>,
}

impl RangeReturn {
    pub fn new(rows: usize, budget: f64, rise_time: f64) -> RangeReturn {
        RangeReturn { budget, rise_time, u: DVector::zeros(rows) }
    }

    pub fn reset(&mut self) {
        self.u.fill(0.0);
    }

    /// p*(Y): the momentum on the braking curve (see the module doc).
    pub fn braking_momentum(&self, Y: f64) -> f64 {
        let (a, tau) = (self.budget, self.rise_time);
        -Y.signum() * ((a * a * tau * tau + 2.0 * a * Y.abs()).sqrt() - a * tau)
    }

    /// One tick of period `h`: `Y` the range error, `p` the coupling momentum
    /// (rows); updates [`RangeReturn::u`].
    pub fn step(&mut self, Y: &DVector<f64>, p: &DVector<f64>, h: f64) {
        let (a, tau) = (self.budget, self.rise_time);
        let du = a * h / tau;
        for i in 0..self.u.len() {
            let target = ((self.braking_momentum(Y[i]) - p[i]) / tau).clamp(-a, a);
            self.u[i] += (target - self.u[i]).clamp(-du, du);
        }
    }

    /// One tick with the return switched off: u ramps to zero at the same rate.
    pub fn release(&mut self, h: f64) {
        let du = self.budget * h / self.rise_time;
        for u in self.u.iter_mut() {
            *u -= u.clamp(-du, du);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The double integrator Ẏ = p, ṗ = u from rest at Y₀: the return ends at
    /// Y = 0 with p = 0, never exceeds the budget or the rate limit, and is
    /// not much slower than the bang-bang bound 2 √(Y₀/a).
    #[test]
    fn returns_within_budget_and_rate() {
        let (a, tau, h) = (3.0, 0.3, 1e-3);
        for Y0 in [0.05, 1.0, 4.0, -4.0] {
            let mut r = RangeReturn::new(1, a, tau);
            let (mut Y, mut p) = (DVector::from_element(1, Y0), DVector::zeros(1));
            let (mut u_prev, mut t_done) = (0.0_f64, f64::NAN);
            for k in 0..20_000 {
                r.step(&Y, &p, h);
                let u = r.u[0];
                assert!(u.abs() <= a + 1e-12, "Y0 {Y0}: |u| {u} above the budget");
                assert!((u - u_prev).abs() <= a * h / tau + 1e-12, "Y0 {Y0}: rate limit broken");
                u_prev = u;
                p[0] += h * u;
                Y[0] += h * p[0];
                if t_done.is_nan() && Y[0].abs() < 0.01 * Y0.abs() && p[0].abs() < 0.01 * (a * Y0.abs()).sqrt() {
                    t_done = k as f64 * h;
                }
            }
            let bound = 2.0 * (Y0.abs() / a).sqrt();
            println!("Y0 {Y0}: within 1 % after {t_done:.3} s (bang-bang {bound:.3} s), final Y {:e}", Y[0]);
            assert!(Y[0].abs() < 1e-6 * Y0.abs().max(1.0) && p[0].abs() < 1e-6, "Y0 {Y0}: did not settle");
            // Derived bound: the bang-bang time (twice, for the rate limit and
            // the braking curve's offset) plus the linear zone's 1 % time,
            // 9.2 τ (ζ = 1/2, ω = 1/τ: module doc). Measured 2.68 s at
            // Y0 = 0.05 (the linear zone dominates, 9.2 τ = 2.76 s), 3.06 s
            // at 1, 3.74 s at 4.
            assert!(t_done < 2.0 * bound + 9.2 * tau, "Y0 {Y0}: {t_done} s, far from the bound {bound} s");
        }
    }
}
