//! `rns_return`: compensate like `track` while the driven arm moves, and
//! bring the compensating subsystem home (beyond the paper; the paper's
//! Sec. VI wants it to "return to the initial state after task completion",
//! which its regulating PD does only by fighting the feedforward).
//!
//! # Derivation (paper notation; base held, ν_b = 0)
//!
//! The compensating subsystem follows its own reference (q_cʳ, q̇_cʳ),
//! integrated from the commanded acceleration as in `track`, so its PD never
//! pulls against the compensation. The commanded acceleration is eq. (7) in
//! full, with the null-space vector ζ_c that the paper sets to zero and a
//! deliberate reaction u:
//!
//! ```text
//! q̈_cᵈ = −H_bc⁺_W (H_br q̈_rᵈ + c_b − u) + P_W ζ_c,   P_W = U − H_bc⁺_W H_bc
//! H_br q̈_rᵈ + H_bc q̈_cᵈ + c_b = u                    (the predicted reaction)
//! ```
//!
//! With the weights W = H_cc, H_bc⁺_W = H_cc⁻¹ H_bcᵀ (H_bc H_cc⁻¹ H_bcᵀ)⁻¹ is
//! the dynamically consistent inverse and P_W the projector onto the
//! Reaction Null Space along the H_cc-orthogonal complement: idempotent,
//! H_bc P_W = 0, H_cc P_W = P_Wᵀ H_cc.
//!
//! The return splits e = q_cʳ − q_c(0) in two:
//!
//! 1. **Null-space return** (free): `ζ_c = −ω_n² e − 2 ω_n q̇_cʳ`. P_W removes
//!    from ζ_c everything in the range of H_bc⁺_W, in particular the RNS
//!    velocity −H_bc⁺_W H_br q̇_rᵈ itself, so the damping does not brake the
//!    compensation (the flaw of `rns_feedback`'s return on the raw velocity).
//!    It drives P_W e to zero and costs no reaction.
//! 2. **Range return** (budgeted): what is left, Y = H_bc e, can only be
//!    removed with a reaction ([`super::range_return`]: with the base held
//!    the reaction is ṗ, p = H_ba q̇_a, and Ẏ ≈ p). u is the time-optimal,
//!    rate-limited return of Y with |u_i| ≤ the reaction budget a_i of row i
//!    (`reaction_budget` on every row, or `row_budgets`), from the
//!    start of the motion (`throughout`) or after it (`after_motion`), or
//!    none (`none`: the null-space return alone). p is the reference's
//!    coupling momentum, p = H_ba q̇_aᵈ (driven desired, compensating
//!    reference, held joints at rest).
//!
//! Both together give e = 0: H_bc e = 0 and P_W e = 0 mean e = H_bc⁺_W H_bc e = 0.
//!
//! **P's time derivative.** Differentiating the velocity-level solution
//! q̇_c = −H_bc⁺_W H_br q̇_r + P_W v gives Ṗ_W v, whose range part is fixed by
//! H_bc P_W = 0: H_bc Ṗ_W v = −Ḣ_bc P_W v. That term is the part Ḣ_bc q̇_c of
//! c_b: with the base held, c_b = Ḣ_ba q̇_a (the same ∂T/∂ξ = 0), so eq. (7)
//! with c on the reference velocities (which contain the null-space
//! velocity) keeps the reaction at u exactly, whatever P does; and u = 0
//! keeps p constant. The null-space part of Ṗ_W v only bends the null-space
//! PD's path and is not cancelled. Both facts are checked by central finite
//! differences of P_W, H_bc and H along q̇ in `controller/tests/control_return.rs`
//! (`the_projector_derivative_matches_finite_differences`), which also
//! measures ∂T/∂ξ in c_b = Ḣ_ba q̇_a − ∂T/∂ξ: zero with the base held, since
//! H_aa does not depend on the base coordinates upstream of it.
//!
//! **Feedback.** The reference is tracked by the augmented PD; with
//! `route_feedback` its torques go through the Reaction Null Space as in
//! `rns_feedback`, so the tracking feedback causes no base reaction either,
//! except for one small range-space term. Routed alone, the feedback
//! regulates only P (q_c − q_cʳ): the range part H_bc (q_c − q_cʳ) of the
//! measured pose against the reference has no stiffness at all, and any
//! disturbance (the base deflection the model does not see, integration
//! error) makes it drift, reactionlessly and without bound. The routing
//! therefore keeps a range-space PD on the *tracking* error,
//!
//! ```text
//! H_bc r,   r = −ω_f² (q_c − q_cʳ) − 2 ω_f (q̇_c − q̇_cʳ)
//! ```
//!
//! (`rns_feedback`'s return with `range_damping = "velocity"`, but on the
//! error against the integrated reference: q̇_cʳ contains the RNS motion, so
//! this damping does not brake the compensation the way `rns_feedback`'s old
//! term on the raw velocity did). Its reaction is ω_f² H_bc (q_c − q_cʳ) +
//! 2ω_f H_bc (q̇_c − q̇_cʳ): the tracking error, millirad, times ω_f² (1 s⁻²
//! at the default ω_f = 1 rad/s, the same as `rns_feedback`'s
//! `range_return_omega`), far below the reaction budget. It must beat the
//! drift: without it the drift grows with an e-folding time of about 3 s
//! (set 3, beyond-return-set3-limits); ω_f² = 1 s⁻² is a stiffness well
//! above that rate's square, 0.1 s⁻². The return of the reference itself
//! stays in the reference.
//!
//! A free-floating base has no spring to carry a deliberate reaction (any u
//! turns the base for good), so there the law runs with `reaction_budget = 0`
//! and returns what the null space can: with as many compensating joints as
//! nulled rows, P_W = 0 and nothing.
//!
//! **Holonomy plan** (`plan = "holonomy"`). With one redundant direction and
//! no range return, the null-space return after the motion can only slide
//! along one curve; [`super::holonomy_plan`] plans the null-space speed during
//! the motion (before the run, from the driven reference of the whole run,
//! [`ControlLaw::plan`]) so that the slide ends near home. In the planned
//! window the reference is the plan (its state each tick, ζ_c = q̈_p); after
//! it, the null-space return as above.
//!
//! **Momentum hold** (`momentum_gain`, k_m). With u = 0 the law keeps the
//! reference's coupling momentum p̂ = Ĥ_Na q̇ᵈ_a (nulled rows, free base
//! coordinates eliminated, [`Tick::reference_coupling_momentum`]) constant
//! only in the continuous-time model with c on the exact velocities; the
//! integrated reference ends the motion with a p̂ ≠ 0 (which of the two
//! approximations leaves it is not measured apart). Nothing removes it (P_W takes ζ_c's range part out), so the reference keeps
//! moving after the driven arm has stopped, and on a free base that momentum
//! turns the base (in beyond-return-ets7 at k_m = 0 the reference still moves
//! at 0.02 rad/s at 3 s and the pitch cut misses 90 %). The hold sets
//! u = −k_m p̂, so the predicted ṗ̂ = u = −k_m p̂: the velocity-level
//! condition p̂ = 0 is stabilised, as a Baumgarte term stabilises a
//! constraint. It is only allowed without a range return, which moves p on
//! purpose (`build` rejects both). Measured: `return-ets7-momentum-hold`.
#![allow(non_snake_case)]

use std::sync::Arc;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::config::{non_negative, positive, weights_errors};
use super::holonomy_plan::{Plan, PlanInput};
use super::law::{BuildContext, ControlLaw, LawSpec, PlanContext};
use super::plan_cache;
use super::range_return::RangeReturn;
use super::rns_feedback::{self, RnsFeedback};
use super::steps::LawInverse;
use super::track::TrackedReference;
use super::{CompensatingReference, ControlError, PinvWeights, Tick, VelocityTerm};
use crate::error::FieldError;
use crate::partition::Partition;
use crate::reduced_coupling::CouplingStart;

/// When the range-space return acts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum RangeStart {
    /// No range return: the null-space return alone.
    Off,
    /// Once the driven reference has moved and come to rest.
    AfterMotion,
    /// From the first tick: the return starts with the motion.
    #[default]
    Throughout,
}

/// A plan of the compensating path over the driven motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum PathPlan {
    /// No plan: the null-space return alone after the motion.
    #[default]
    None,
    /// Shape the null-space speed during the motion so that the motion ends
    /// on the reactionless curve through home ([`super::holonomy_plan`]).
    Holonomy,
}

/// `[controller.law.rns_return]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// ω_n, rad/s: the null-space return, ζ_c = −ω_n² e − 2 ω_n q̇_cʳ (reactionless). 0 = off.
    pub null_space_omega: f64,
    /// When the range-space return acts: `off`, `after_motion` or `throughout`.
    pub range_return: RangeStart,
    /// a: the deliberate reaction the range return may spend, per nulled base
    /// row (Nm for a rotational coordinate). 0 = no range return.
    pub reaction_budget: f64,
    /// Per nulled base row, in the order of the rows (e.g. `[roll, pitch]`):
    /// that row's reaction budget, in place of `reaction_budget` (each > 0).
    /// The target differs per row (issue 11: roll cut by 95 %, pitch no worse
    /// than off), so the budget may too.
    pub row_budgets: Option<Vec<f64>>,
    /// τ, s: the reaction ramps over τ (a base spring of period τ is not excited).
    pub rise_time: f64,
    /// The law's own H_bc⁺ weights (absent: the shared `pinv_weights`);
    /// `inertia` (W = H_cc) makes the null-space projector dynamically consistent.
    pub pinv_weights: Option<PinvWeights>,
    /// Route the tracking PD through the Reaction Null Space (as `rns_feedback`).
    pub route_feedback: bool,
    /// ω_f, rad/s: with `route_feedback`, the range-space PD the routing keeps
    /// on the tracking error against the reference, H_bc r with
    /// r = −ω_f² (q_c − q_cʳ) − 2 ω_f (q̇_c − q̇_cʳ). 0 = none (the measured
    /// pose is then unregulated in the range space and drifts).
    pub feedback_range_omega: f64,
    /// The velocity term (absent: the shared `velocity_term`).
    pub velocity_term: Option<VelocityTerm>,
    /// k_m, 1/s: holds the reference's coupling momentum p̂ = Ĥ_Na q̇ᵈ_a at
    /// zero, u = −k_m p̂ (the law keeps ṗ̂ = u only to integration error; a
    /// free base turns with whatever p̂ is left). Only without a range
    /// return, which moves p on purpose. 0 = off.
    pub momentum_gain: f64,
    /// `holonomy`: plan the null-space speed over the driven motion so that
    /// the null-space return can reach home after it (one redundant
    /// direction, no range return; needs `Controller::plan`). `none` = off.
    pub plan: PathPlan,
    /// The plan's speed profile: this many sine terms over the motion.
    pub plan_basis: usize,
    /// Levenberg–Marquardt starts of the plan (the first from no plan).
    pub plan_starts: usize,
    /// μ, s²: the plan's weight on its speed, min |residual|² + μ |a|²
    /// (a: the sine amplitudes of the null-space speed, rad/s).
    pub plan_speed_weight: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            null_space_omega: 4.0,
            range_return: RangeStart::Throughout,
            reaction_budget: 2.5,
            row_budgets: None,
            rise_time: 0.2,
            pinv_weights: None,
            route_feedback: true,
            feedback_range_omega: 1.0,
            velocity_term: None,
            momentum_gain: 0.0,
            plan: PathPlan::None,
            plan_basis: 6,
            plan_starts: 24,
            plan_speed_weight: 1e-3,
        }
    }
}

/// The registry entry.
pub fn spec() -> LawSpec {
    LawSpec::new(
        "rns_return",
        "RNS on an integrated compensating reference that returns home: through the null space, and the range part under a reaction budget (beyond the paper)",
        build,
    )
}

fn build(ctx: &BuildContext, p: Params) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    let mut errs: Vec<FieldError> = [
        non_negative("null_space_omega", p.null_space_omega),
        non_negative("reaction_budget", p.reaction_budget),
        non_negative("feedback_range_omega", p.feedback_range_omega),
        non_negative("momentum_gain", p.momentum_gain),
    ]
    .into_iter()
    .flatten()
    .collect();
    errs.extend(positive("rise_time", p.rise_time));
    let rows = super::config::nulled_rows(ctx.model, ctx.config).len();
    if let Some(b) = &p.row_budgets {
        if b.len() != rows {
            errs.push(
                FieldError::new("row_budgets", format!("{} values", b.len()))
                    .expected(format!("one per nulled base row ({rows})")),
            );
        }
        errs.extend(b.iter().enumerate().filter_map(|(i, x)| positive(format!("row_budgets[{i}]"), *x)));
    }
    if let Some(w) = &p.pinv_weights {
        errs.extend(weights_errors("pinv_weights", w, ctx.config, ctx.partition, ctx.nb()));
    }
    let partial = !ctx.config.nulled_base.is_empty() && ctx.config.nulled_base.len() != ctx.nb();
    if partial && (p.reaction_budget > 0.0 || p.row_budgets.is_some()) && p.range_return != RangeStart::Off {
        errs.push(
            FieldError::new("reaction_budget", format!("{} with free base coordinates", p.reaction_budget)).expected(
                "0 (or range_return = \"off\"): a free-floating base has no spring to take the reaction back",
            ),
        );
    }
    let ranged = p.range_return != RangeStart::Off && (p.reaction_budget > 0.0 || p.row_budgets.is_some());
    if p.momentum_gain > 0.0 && ranged {
        errs.push(
            FieldError::new("momentum_gain", format!("{} with a range return", p.momentum_gain))
                .expected("0, or range_return = \"off\": the range return moves the coupling momentum on purpose"),
        );
    }
    if p.plan == PathPlan::Holonomy {
        if ranged {
            errs.push(
                FieldError::new("plan", "holonomy with a range return")
                    .expected("range_return = \"off\" (or no reaction budget): the plan keeps the path reactionless"),
            );
        }
        let nc = ctx.partition.c.len();
        if nc != rows + 1 {
            errs.push(
                FieldError::new("plan", format!("holonomy with {nc} compensating joints against {rows} nulled rows"))
                    .expected("exactly one redundant compensating direction (compensating joints = nulled rows + 1)"),
            );
        }
        if !(1..=20).contains(&p.plan_basis) {
            errs.push(FieldError::new("plan_basis", format!("{}", p.plan_basis)).expected("1 to 20 sine terms"));
        }
        if !(1..=100).contains(&p.plan_starts) {
            errs.push(FieldError::new("plan_starts", format!("{}", p.plan_starts)).expected("1 to 100 starts"));
        }
        errs.extend(non_negative("plan_speed_weight", p.plan_speed_weight));
    }
    if partial && p.route_feedback {
        errs.push(
            FieldError::new("route_feedback", "true with free base coordinates")
                .expected("false: the routing nulls every base coordinate (controller.nulled_base)"),
        );
    }
    if !errs.is_empty() {
        return Err(errs);
    }
    let nc = ctx.nc();
    // The range return runs on one budget a; row i with budget a_i is run on
    // Y_i and p_i scaled by k_i = a / a_i, which gives k_i times the return
    // with budget a_i (the law is homogeneous: p*_a(kY) = k p*_{a/k}(Y), and
    // its clamp and rate limit scale with a), so u_i = u'_i / k_i.
    let budget = p.row_budgets.as_ref().map_or(p.reaction_budget, |b| b.iter().copied().fold(0.0, f64::max));
    let scale = DVector::from_iterator(rows, (0..rows).map(|i| p.row_budgets.as_ref().map_or(1.0, |b| budget / b[i])));
    Ok(Box::new(RnsReturn {
        inverse: p.pinv_weights.as_ref().map(|w| LawInverse::new(ctx, w)),
        velocity_term: p.velocity_term.unwrap_or(ctx.config.velocity_term),
        range: RangeReturn::new(rows, budget, p.rise_time),
        scale,
        u: DVector::zeros(rows),
        track: TrackedReference::new(CompensatingReference::Track, nc),
        fb: RnsFeedback::new(ctx.nb(), ctx.na(), nc),
        q0_c: DVector::zeros(nc),
        zeta: DVector::zeros(nc),
        Y: DVector::zeros(rows),
        p: DVector::zeros(rows),
        p_hat: DVector::zeros(rows),
        Y_prev: DVector::zeros(rows),
        Y_prev_valid: false,
        moved: false,
        planned: None,
        params: p,
    }))
}

struct RnsReturn {
    params: Params,
    inverse: Option<LawInverse>,
    velocity_term: VelocityTerm,
    range: RangeReturn,
    /// k_i = a / a_i per row, and the deliberate reaction u_i = u'_i / k_i.
    scale: DVector<f64>,
    u: DVector<f64>,
    track: TrackedReference,
    fb: RnsFeedback,
    /// The home pose q_c(0), ζ_c, Y = H_bc e and p = H_ba q̇_aᵈ (workspaces).
    q0_c: DVector<f64>,
    zeta: DVector<f64>,
    Y: DVector<f64>,
    p: DVector<f64>,
    /// p̂ = Ĥ_Na q̇ᵈ_a for the momentum hold (workspace).
    p_hat: DVector<f64>,
    /// Y of the previous tick (for Ẏ), valid after the first tick of a return.
    Y_prev: DVector<f64>,
    Y_prev_valid: bool,
    /// The driven reference has moved since reset.
    moved: bool,
    /// The holonomy plan (`plan = "holonomy"`), from [`ControlLaw::plan`].
    planned: Option<Arc<Plan>>,
}

/// The driven reference moves (velocity or acceleration not zero).
fn moving(tick: &Tick) -> bool {
    tick.reference.qd_r.iter().chain(tick.reference.qdd_r).any(|v| *v != 0.0)
}

impl RnsReturn {
    /// ζ_c = −ω_n² e − 2 ω_n q̇_cʳ on the reference, e = q_cʳ − q_c(0).
    fn null_space_vector(&mut self) {
        let w = self.params.null_space_omega;
        let (q, qd) = self.track.state();
        for j in 0..self.zeta.len() {
            self.zeta[j] = -w * w * (q[j] - self.q0_c[j]) - 2.0 * w * qd[j];
        }
    }

    /// The planned window's tick index at t, if t is in it.
    fn plan_tick(&self, t: f64) -> Option<usize> {
        let plan = self.planned.as_ref()?;
        let k = ((t - plan.t0) / plan.period).round();
        (k >= 0.0 && (k as usize) < plan.q.len()).then_some(k as usize)
    }

    /// In the planned window the reference is the plan: (q_cʳ, q̇_cʳ) = (q_p,
    /// q̇_p) and ζ_c = q̈_p. P_W keeps ζ's null-space part, and eq. (7) gives
    /// the range part that keeps the reference reactionless at the plan's
    /// state (the plan is reactionless to its integration error).
    fn follow_plan(&mut self, k: usize) {
        if let Some(plan) = &self.planned {
            self.track.set(plan.q[k].as_slice(), plan.qd[k].as_slice());
            self.zeta.copy_from(&plan.qdd[k]);
        }
    }

    /// u: the budgeted range return of Y = H_bc e with p = H_ba q̇_aᵈ.
    fn range_reaction(&mut self, tick: &mut Tick) -> Result<(), ControlError> {
        let h = tick.config().period;
        let moving = moving(tick);
        self.moved |= moving;
        let on = match self.params.range_return {
            RangeStart::Off => false,
            RangeStart::AfterMotion => self.moved && !moving,
            RangeStart::Throughout => true,
        };
        if !on || self.range.budget == 0.0 {
            self.range.release(h);
            self.Y_prev_valid = false;
            self.u.copy_from(&self.range.u);
            self.u.component_div_assign(&self.scale);
            return Ok(());
        }
        let v = tick.coupling_view()?;
        let nb = v.partition.b.len();
        let na = v.H.ncols() - nb;
        let (q, _) = self.track.state();
        let r = &v.partition.r;
        for (a, &bi) in v.rows.iter().enumerate() {
            let mut y = 0.0;
            for j in 0..q.len() {
                y += v.H_bc[(a, j)] * (q[j] - self.q0_c[j]);
            }
            self.Y[a] = y;
            // The rate of Y without the driven motion's push: Ẏ + H_br q̇_rᵈ
            // = p + Ḣ_bc e (the Ḣ_bc e part is what p alone misses), from the
            // change of Y over the tick; p = H_ba q̇_aᵈ on the first tick.
            self.p[a] = if self.Y_prev_valid {
                let push: f64 = r.iter().map(|&i| v.H[(bi, i)] * v.qd_des[i]).sum();
                (y - self.Y_prev[a]) / h + push
            } else {
                (nb..(nb + na)).map(|k| v.H[(bi, k)] * v.qd_des[k]).sum()
            };
        }
        self.Y_prev.copy_from(&self.Y);
        self.Y_prev_valid = true;
        // Row budgets: the scaled rows (k_i = 1 with one budget).
        self.Y.component_mul_assign(&self.scale);
        self.p.component_mul_assign(&self.scale);
        self.range.step(&self.Y, &self.p, h);
        self.u.copy_from(&self.range.u);
        self.u.component_div_assign(&self.scale);
        Ok(())
    }
}

impl ControlLaw for RnsReturn {
    fn plan(&mut self, ctx: &PlanContext<'_>) -> Result<(), ControlError> {
        if self.params.plan != PathPlan::Holonomy {
            return Ok(());
        }
        let rows = super::config::nulled_rows(ctx.model, ctx.config);
        let input = PlanInput {
            from: CouplingStart { model: ctx.model, partition: ctx.partition, rows: &rows, q0: ctx.q0 },
            preview: ctx.preview,
            basis: self.params.plan_basis,
            starts: self.params.plan_starts,
            seed: 11,
            speed_weight: self.params.plan_speed_weight,
        };
        let plan = plan_cache::plan(&input).map_err(|message| ControlError::Runtime { t: 0.0, message })?;
        self.planned = Some(plan);
        Ok(())
    }

    fn reset(&mut self, q_a: &[f64], partition: &Partition) {
        self.track.reset(q_a, partition);
        self.q0_c.copy_from(self.track.state().0);
        self.range.reset();
        self.u.fill(0.0);
        self.Y_prev_valid = false;
        self.fb.p0_valid = false;
        self.moved = false;
    }

    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        if self.params.plan == PathPlan::Holonomy && self.planned.is_none() {
            return Err(ControlError::Runtime {
                t: tick.t,
                message: "rns_return with plan = \"holonomy\" needs Controller::plan before the run".into(),
            });
        }
        let planned = self.plan_tick(tick.t);
        if let Some(k) = planned {
            self.follow_plan(k);
        }
        self.track.apply(tick);
        tick.dynamics(self.velocity_term)?;
        if planned.is_none() {
            self.null_space_vector();
        }
        self.range_reaction(tick)?;
        if self.params.momentum_gain > 0.0 {
            tick.reference_coupling_momentum(&mut self.p_hat)?;
            self.u.axpy(-self.params.momentum_gain, &self.p_hat, 1.0);
        }
        tick.compensating_acceleration(self.inverse.as_mut(), Some(&self.u), Some(&self.zeta))?;
        tick.feedforward()?;
        tick.pd()?;
        if self.params.route_feedback {
            let qd_a = tick.measured.qd;
            // The range-space PD on the tracking error: with a tracked
            // reference, `Velocity` damping acts on q̇_c − q̇_cʳ, which is zero
            // while the reference's RNS motion is followed (no braking).
            let range = rns_feedback::Params {
                range_return_omega: self.params.feedback_range_omega,
                momentum_gain: 0.0,
                range_damping: rns_feedback::RangeDamping::Velocity,
            };
            self.fb.route(tick.feedback_parts()?, qd_a, &range);
        }
        self.track.integrate(tick)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Row budgets by scaling (see `build`): the return with budget a on
    /// (k Y, k p), divided by k = a / a_i, is the return with budget a_i,
    /// tick for tick, on the double integrator Ẏ = p, ṗ = u.
    #[test]
    fn a_scaled_row_is_the_return_with_its_own_budget() {
        let (a, a_i, tau, h) = (3.0, 2.5, 0.2, 1e-3);
        let k = a / a_i;
        let mut scaled = RangeReturn::new(1, a, tau);
        let mut own = RangeReturn::new(1, a_i, tau);
        let (mut Y, mut p) = (DVector::from_element(1, 4.0), DVector::zeros(1));
        let mut worst: f64 = 0.0;
        for _ in 0..4000 {
            scaled.step(&(&Y * k), &(&p * k), h);
            own.step(&Y, &p, h);
            let u = scaled.u[0] / k;
            worst = worst.max((u - own.u[0]).abs());
            assert!(u.abs() <= a_i + 1e-12, "|u| {u} above the row's budget {a_i}");
            p[0] += h * u;
            Y[0] += h * p[0];
        }
        // Equal up to the rounding of the scaling (measured ~1e-15 Nm).
        assert!(worst < 1e-12, "scaled row differs from its own budget by {worst:e} Nm");
        assert!(Y[0].abs() < 1e-3, "the return did not come home: Y = {}", Y[0]);
    }
}
