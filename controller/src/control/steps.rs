//! The steps control laws are made of, each named by the equation it
//! computes, on one preallocated workspace ([`Workspace`]) and one tick's
//! context ([`Tick`]). Each step runs at most once per tick and pulls in
//! what it needs (the RNS acceleration needs H_bc⁺, which needs the
//! dynamics); nothing allocates after the controller is built.
#![allow(non_snake_case)]

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use super::gains::DoubleDiagonalization;
use super::pinv::CouplingInverse;
use super::{
    BaseState, ControlError, ControllerConfig, KdFrom, KdPolicy, Measured, Output, PinvWeights, Reference, VelocityTerm,
};
use crate::cholesky;
use crate::coupling::dynamics_independent_prechecked;
use crate::data::Data;
use crate::independent_data::IndependentData;
use crate::ltl;
use crate::ltl_tree::TreeLtl;
use crate::model::Model;
use crate::partition::Partition;

/// The workspace every law shares. Built once per controller.
pub struct Workspace {
    pub(crate) model: Arc<Model>,
    pub(crate) partition: Partition,
    pub(crate) config: ControllerConfig,
    data: Data,
    ind: IndependentData,
    pub(crate) nb: usize,
    pub(crate) na: usize,
    /// Independent coordinates of the model: position, measured velocity,
    /// desired velocity and acceleration (nq).
    q: DVector<f64>,
    qd: DVector<f64>,
    pub(crate) qd_des: DVector<f64>,
    pub(crate) qdd_des: DVector<f64>,
    /// Initial actuated pose (na).
    pub(crate) q0_a: DVector<f64>,
    kp: DVector<f64>,
    /// The stiffness a double-diagonalised Kd is designed for (kp, or the unscaled Kp).
    kp_dd: DVector<f64>,
    Kd: DMatrix<f64>,
    H_aa: DMatrix<f64>,
    /// The Cholesky factor of H_aa, made here when no double-diagonalisation
    /// call made one this tick (`rns_feedback`, the diagnostics).
    L_aa: DMatrix<f64>,
    /// The trailing LTL factor of H (U_aa and U_ba) and a scratch vector
    /// (nq), for the diagnostics when no law needed the Cholesky factor of
    /// H_aa: H's branch-induced zeros make it cheaper.
    trailing: TrailingLtl,
    x: DVector<f64>,
    dd: DoubleDiagonalization,
    H_bc: DMatrix<f64>,
    pub(crate) pinv: CouplingInverse,
    /// Weighted H_bc⁺: H̃ = H_bc W^{-1/2} (what `pinv` inverts), W^{-1/2} of a
    /// diagonal W, and the Cholesky factor of W = H_cc.
    weights: Weighting,
    t_b: DVector<f64>,
    /// The base rows the compensation nulls (indices into the base coordinates).
    rows: Vec<usize>,
    /// The other base rows (free coordinates, eliminated: see
    /// [`Tick::coupling_inverse`]), H_FF, its Cholesky factor, one scratch column.
    free: Vec<usize>,
    H_ff: DMatrix<f64>,
    L_ff: DMatrix<f64>,
    y_f: DVector<f64>,
    e: DVector<f64>,
    ed: DVector<f64>,
    /// H_ab's columns and τ_fb, for the predicted base reaction from H_aa's
    /// Cholesky factor ([`cholesky::forms_through_inverse`]).
    forms: DVector<f64>,
    // What this tick has computed.
    dynamics: Option<VelocityTerm>,
    coupling: bool,
    damping: bool,
    /// Kd formed (double diagonalisation).
    gains: bool,
    /// [`factor_aa`] holds this tick's Cholesky factor of H_aa.
    dense: bool,
}

/// The trailing LTL factor of H ([`ltl::factor_solve_trailing`]): packed on
/// the model's tree structure ([`TreeLtl`], the same bits), or dense where
/// couplings across branches make the factor fill in.
enum TrailingLtl {
    Tree(TreeLtl),
    Dense { U: DMatrix<f64>, inv_diag: DVector<f64> },
}

impl TrailingLtl {
    /// Factors rows `nq−1 … nb` of `H` and solves `x` as
    /// [`ltl::factor_solve_trailing`] does; the first failed pivot on error.
    fn factor_solve(&mut self, H: &DMatrix<f64>, nb: usize, x: &mut DVector<f64>) -> Result<(), usize> {
        match self {
            TrailingLtl::Tree(tree) => tree.factor_solve_trailing(H, x.as_mut_slice()),
            TrailingLtl::Dense { U, inv_diag } => {
                U.copy_from(H);
                ltl::factor_solve_trailing(U, inv_diag, nb, x)
            }
        }
    }
}

impl Workspace {
    pub(crate) fn new(model: Arc<Model>, partition: Partition, config: ControllerConfig) -> Workspace {
        let rows = super::config::nulled_rows(&model, &config);
        let free: Vec<usize> = (0..model.nb()).filter(|k| !rows.contains(k)).collect();
        let (nb, nq) = (model.nb(), model.nq());
        let na = nq - nb;
        let nc = partition.c.len();
        let mut Kd = DMatrix::zeros(na, na);
        if let KdPolicy::Constant { kd } = &config.kd {
            for (i, &k) in kd.iter().enumerate() {
                Kd[(i, i)] = k;
            }
        }
        Workspace {
            data: Data::new(&model),
            ind: IndependentData::new(&model),
            nb,
            na,
            q: DVector::zeros(nq),
            qd: DVector::zeros(nq),
            qd_des: DVector::zeros(nq),
            qdd_des: DVector::zeros(nq),
            q0_a: DVector::zeros(na),
            kp: DVector::from_column_slice(&config.kp),
            kp_dd: DVector::from_column_slice(match (&config.kd, &config.kd_stiffness) {
                (KdPolicy::DoubleDiagonalization { from: KdFrom::Unscaled, .. }, Some(k)) => k,
                _ => &config.kp,
            }),
            Kd,
            H_aa: DMatrix::zeros(na, na),
            L_aa: DMatrix::zeros(na, na),
            trailing: match TreeLtl::for_model(&model) {
                Some(tree) => TrailingLtl::Tree(tree),
                None => TrailingLtl::Dense { U: DMatrix::zeros(nq, nq), inv_diag: DVector::zeros(nq) },
            },
            x: DVector::zeros(nq),
            dd: DoubleDiagonalization::new(na),
            H_bc: DMatrix::zeros(rows.len(), nc),
            pinv: CouplingInverse::new(rows.len()),
            weights: Weighting::new(&config.pinv_weights, &config.kp, &partition, nb, rows.len()),
            t_b: DVector::zeros(rows.len()),
            H_ff: DMatrix::zeros(free.len(), free.len()),
            L_ff: DMatrix::zeros(free.len(), free.len()),
            y_f: DVector::zeros(free.len()),
            rows,
            free,
            e: DVector::zeros(na),
            ed: DVector::zeros(na),
            forms: DVector::zeros(na * (nb + 1)),
            dynamics: None,
            coupling: false,
            damping: false,
            gains: false,
            dense: false,
            model,
            partition,
            config,
        }
    }

    /// Forget the warm start of the gains (a new run).
    pub(crate) fn reset(&mut self, q_a: &[f64]) {
        self.q0_a.copy_from_slice(q_a);
        self.dd.reset();
    }

    /// The model state [Δξ; q], [ν_b; q̇] and the desired state of the driven
    /// and held joints: q̇ᵈ = [0; q̇_rᵈ; 0; 0], q_aᵈ = the initial pose with
    /// q_rᵈ, q̈ᵈ = [0; q̈_rᵈ; 0; 0]. The law may set the compensating part.
    pub(crate) fn begin(&mut self, m: &Measured, r: &Reference, out: &mut Output) {
        let nb = self.nb;
        let measured_base = self.config.base_state == BaseState::Measured;
        for i in 0..nb {
            self.q[i] = if measured_base { m.base_q[i] } else { 0.0 };
            self.qd[i] = if measured_base { m.base_qd[i] } else { 0.0 };
        }
        // Slice copies and fills: nalgebra's go through element iterators.
        self.q.as_mut_slice()[nb..].copy_from_slice(m.q);
        self.qd.as_mut_slice()[nb..].copy_from_slice(m.qd);
        self.qd_des.as_mut_slice().fill(0.0);
        out.q_des.as_mut_slice().copy_from_slice(self.q0_a.as_slice());
        self.qdd_des.as_mut_slice().fill(0.0);
        let (qd_des, q_des, qdd_des) =
            (self.qd_des.as_mut_slice(), out.q_des.as_mut_slice(), self.qdd_des.as_mut_slice());
        for (j, &i) in self.partition.r.iter().enumerate() {
            qd_des[i] = r.qd_r[j];
            q_des[i - nb] = r.q_r[j];
            qdd_des[i] = r.qdd_r[j];
        }
        out.diagnostics.qdd_c.as_mut_slice().fill(0.0);
        out.tau_ff.as_mut_slice().fill(0.0);
        out.tau_fb.as_mut_slice().fill(0.0);
        self.dynamics = None;
        self.coupling = false;
        self.damping = false;
        self.gains = false;
        self.dense = false;
    }
}

/// The Cholesky factor of H_aa: the double diagonalisation's where its
/// call made one (a cold call), else the one made for the laws and
/// diagnostics (`L_aa`, [`Tick::dense_factor`]).
fn factor_aa<'w>(kd: &KdPolicy, dd: &'w DoubleDiagonalization, L_aa: &'w DMatrix<f64>) -> &'w DMatrix<f64> {
    match kd {
        KdPolicy::DoubleDiagonalization { .. } if dd.factored() => &dd.L,
        _ => L_aa,
    }
}

/// One tick's context: the measured state, the driven reference, the output
/// being filled, and the steps (methods) a law is made of.
pub struct Tick<'a> {
    pub(crate) ws: &'a mut Workspace,
    /// Simulation (or controller) time, s.
    pub t: f64,
    pub measured: Measured<'a>,
    pub reference: Reference<'a>,
    /// The output being filled: a law writes `tau_ff` and `tau_fb` (and may
    /// set the compensating entries of `q_des` with [`Tick::set_compensating_desired`]).
    pub out: &'a mut Output,
}

/// The dynamics of the current tick, independent coordinates.
pub struct Dynamics<'a> {
    pub H: &'a DMatrix<f64>,
    pub c: &'a DVector<f64>,
    pub g: &'a DVector<f64>,
}

/// What a law reads to steer the compensating subsystem's range-space error
/// ([`Tick::coupling_view`]).
pub struct CouplingView<'a> {
    pub partition: &'a Partition,
    /// The nulled base rows (indices into the base coordinates), the rows of `H_bc`.
    pub rows: &'a [usize],
    pub H: &'a DMatrix<f64>,
    pub H_bc: &'a DMatrix<f64>,
    /// q̇ᵈ = [0; q̇_rᵈ; q̇_cᵈ; 0] (nq, independent coordinates).
    pub qd_des: &'a DVector<f64>,
}

/// What the feedback routing of `rns_feedback` reads and writes (disjoint borrows).
pub struct FeedbackParts<'a> {
    pub partition: &'a Partition,
    pub H: &'a DMatrix<f64>,
    pub L_aa: &'a DMatrix<f64>,
    pub H_bc: &'a DMatrix<f64>,
    pub e: &'a DVector<f64>,
    pub ed: &'a DVector<f64>,
    /// `out = H_bc⁺ x` with the configured weights.
    pub coupling: CouplingSolve<'a>,
    pub tau_fb: &'a mut DVector<f64>,
}

/// Applies this tick's (weighted) H_bc⁺.
pub struct CouplingSolve<'a> {
    weights: &'a mut Weighting,
    pinv: &'a mut CouplingInverse,
    H_bc: &'a DMatrix<f64>,
}

impl CouplingSolve<'_> {
    /// `out = H_bc⁺ x` (nc from nb).
    pub fn apply(&mut self, x: &DVector<f64>, out: &mut DVector<f64>) {
        self.weights.apply(self.pinv, self.H_bc, x, out);
    }
}

fn runtime(t: f64, message: String) -> ControlError {
    ControlError::Runtime { t, message }
}

impl Tick<'_> {
    pub fn model(&self) -> &Model {
        &self.ws.model
    }
    pub fn partition(&self) -> &Partition {
        &self.ws.partition
    }
    /// The options every law shares.
    pub fn config(&self) -> &ControllerConfig {
        &self.ws.config
    }
    /// The initial actuated pose (the regulation target of c and o).
    pub fn initial_pose(&self) -> &DVector<f64> {
        &self.ws.q0_a
    }
    /// The desired accelerations q̈ᵈ (independent coordinates, base first):
    /// q̈_rᵈ from the reference, q̈_cᵈ after [`Tick::rns_acceleration`].
    pub fn qdd_des(&mut self) -> &mut DVector<f64> {
        &mut self.ws.qdd_des
    }

    /// The compensating subsystem's desired position and velocity (compensating
    /// order), e.g. an integrated reference; call before [`Tick::dynamics`].
    pub fn set_compensating_desired(&mut self, q_c: &DVector<f64>, qd_c: &DVector<f64>) {
        let nb = self.ws.nb;
        for (j, &i) in self.ws.partition.c.iter().enumerate() {
            self.ws.qd_des[i] = qd_c[j];
            self.out.q_des[i - nb] = q_c[j];
        }
    }

    /// H(q), c = C(q, q̇) q̇_ref and g(q) with q̇_ref the desired (`Desired`)
    /// or measured (`Measured`) velocity. Computed once per tick: asking
    /// again with another velocity reference is an error.
    pub fn dynamics(&mut self, v: VelocityTerm) -> Result<Dynamics<'_>, ControlError> {
        match self.ws.dynamics {
            Some(done) if done != v => {
                return Err(runtime(
                    self.t,
                    format!("the dynamics of this tick were computed with {done:?} velocities"),
                ))
            }
            Some(_) => {}
            None => {
                let ws = &mut *self.ws;
                let qd_ref = match v {
                    VelocityTerm::Measured => ws.qd.as_slice(),
                    VelocityTerm::Desired => ws.qd_des.as_slice(),
                };
                // The workspace was built for this model (`Workspace::new`).
                dynamics_independent_prechecked(
                    &ws.model,
                    &mut ws.data,
                    &mut ws.ind,
                    ws.q.as_slice(),
                    ws.qd.as_slice(),
                    qd_ref,
                );
                ws.dynamics = Some(v);
            }
        }
        let d = &self.ws.ind;
        Ok(Dynamics { H: &d.H, c: &d.c, g: &d.g })
    }

    /// The dynamics of this tick, computed with the configured velocity term
    /// if no law asked for them yet.
    fn ensure_dynamics(&mut self) -> Result<(), ControlError> {
        let v = self.ws.dynamics.unwrap_or(self.ws.config.velocity_term);
        self.dynamics(v).map(|_| ())
    }

    /// H_bc⁺ and its conditioning (σ_min, damping). With a subset N of the
    /// base rows nulled, the other base coordinates F move freely (no
    /// spring: a free-floating base), ν̇_F = −H_FF⁻¹(H_FN ν̇_N + H_Fa q̈_a + c_F);
    /// substituted into rows N, the reaction on N is the Schur complement
    /// Ĥ_Nx = H_Nx − H_NF H_FF⁻¹ H_Fx, ĉ_N = c_N − H_NF H_FF⁻¹ c_F. Nulling it
    /// keeps ν̇_N = 0 (e.g. the attitude, with the position free).
    pub fn coupling_inverse(&mut self) -> Result<&CouplingInverse, ControlError> {
        if !self.ws.coupling {
            self.ensure_dynamics()?;
            let t = self.t;
            let ws = &mut *self.ws;
            let H = &ws.ind.H;
            // Column by column of H_bc: row bi of H's column ci.
            let (Hs, nq, nr) = (H.as_slice(), H.nrows(), ws.rows.len());
            if nr > 0 {
                for (col, &ci) in ws.H_bc.as_mut_slice().chunks_exact_mut(nr).zip(&ws.partition.c) {
                    for (h, &bi) in col.iter_mut().zip(&ws.rows) {
                        *h = Hs[bi + ci * nq];
                    }
                }
            }
            if !ws.free.is_empty() {
                for (a, &fa) in ws.free.iter().enumerate() {
                    for (b, &fb) in ws.free.iter().enumerate() {
                        ws.H_ff[(a, b)] = H[(fa, fb)];
                    }
                }
                if let Err(pivot) = cholesky::factor(&ws.H_ff, &mut ws.L_ff) {
                    return Err(runtime(t, format!("H_FF of the free base coordinates is singular (pivot {pivot})")));
                }
                for (j, &ci) in ws.partition.c.iter().enumerate() {
                    let H_bc = &mut ws.H_bc;
                    schur_column(
                        H,
                        &ws.free,
                        &ws.rows,
                        &ws.L_ff,
                        &mut ws.y_f,
                        |f| H[(f, ci)],
                        |a, v| H_bc[(a, j)] -= v,
                    );
                }
            }
            ws.weights.update(H, &ws.partition, &ws.H_bc).map_err(|pivot| {
                runtime(t, format!("H_cc of the compensating joints is singular (pivot {pivot}): no inertia weights"))
            })?;
            let inverted = if ws.weights.is_identity() { &ws.H_bc } else { &ws.weights.H_w };
            ws.pinv.update(inverted, ws.config.sigma_threshold);
            ws.coupling = true;
        }
        Ok(&self.ws.pinv)
    }

    /// Eq. (10): q̈_cᵈ = −H_bc⁺ (H_br q̈_rᵈ + c_b), into `qdd_des` and the
    /// diagnostics. Free (eliminated) base coordinates do accelerate,
    /// ν̇_F = −H_FF⁻¹(H_Fa q̈ᵈ_a + c_F), and that goes into `qdd_des` too, so
    /// the feedforward commands the accelerations the free-floating system performs.
    pub fn rns_acceleration(&mut self) -> Result<(), ControlError> {
        self.compensating_acceleration(None, None, None)
    }

    /// Eq. (7) in full, with a deliberate reaction u on the nulled rows:
    ///
    /// ```text
    /// q̈_cᵈ = −H_bc⁺_W (H_br q̈_rᵈ + c_b − u) + P_W ζ,   P_W = U − H_bc⁺_W H_bc
    ///      = ζ − H_bc⁺_W (H_br q̈_rᵈ + c_b − u + H_bc ζ)      (one application of H_bc⁺_W)
    /// ```
    ///
    /// so the predicted reaction H_br q̈_rᵈ + H_bc q̈_cᵈ + c_b is u (full-rank
    /// H_bc), and ζ acts in the null space only. `inverse`: a law's own
    /// weights (None: the shared `pinv_weights`); `u`, `zeta`: None = 0
    /// (then this is [`Tick::rns_acceleration`], bit for bit). Free base
    /// coordinates are eliminated as in eq. (10).
    pub fn compensating_acceleration(
        &mut self,
        inverse: Option<&mut LawInverse>,
        u: Option<&DVector<f64>>,
        zeta: Option<&DVector<f64>>,
    ) -> Result<(), ControlError> {
        self.coupling_inverse()?;
        let t = self.t;
        let ws = &mut *self.ws;
        let (nb, na) = (ws.nb, ws.na);
        let (H, c) = (&ws.ind.H, &ws.ind.c);
        let part = &ws.partition;
        let qdd_r = self.reference.qdd_r;
        let (Hs, nq) = (H.as_slice(), H.nrows());
        for (t_b, &bi) in ws.t_b.as_mut_slice().iter_mut().zip(&ws.rows) {
            let mut s = c[bi];
            for (&i, &qdd) in part.r.iter().zip(qdd_r) {
                s += Hs[bi + i * nq] * qdd;
            }
            *t_b = s;
        }
        let eliminate = !ws.free.is_empty();
        if eliminate {
            // The same elimination for H_br q̈_r + c_b, as one column.
            let col = |f: usize| c[f] + part.r.iter().enumerate().map(|(j, &i)| H[(f, i)] * qdd_r[j]).sum::<f64>();
            let t_b = &mut ws.t_b;
            schur_column(H, &ws.free, &ws.rows, &ws.L_ff, &mut ws.y_f, col, |a, v| t_b[a] -= v);
        }
        if let Some(u) = u {
            ws.t_b -= u;
        }
        if let Some(z) = zeta {
            ws.t_b.gemv(1.0, &ws.H_bc, z, 1.0);
        }
        let qdd_c = &mut self.out.diagnostics.qdd_c;
        match inverse {
            None => ws.weights.apply(&mut ws.pinv, &ws.H_bc, &ws.t_b, qdd_c),
            Some(own) => {
                own.update(H, part, &ws.H_bc, ws.config.sigma_threshold).map_err(|pivot| {
                    runtime(t, format!("H_cc of the compensating joints is singular (pivot {pivot})"))
                })?;
                own.weights.apply(&mut own.pinv, &ws.H_bc, &ws.t_b, qdd_c);
            }
        }
        for x in qdd_c.as_mut_slice() {
            *x = -*x;
        }
        if let Some(z) = zeta {
            *qdd_c += z;
        }
        let qdd_des = ws.qdd_des.as_mut_slice();
        for (&i, &x) in part.c.iter().zip(qdd_c.as_slice()) {
            qdd_des[i] = x;
        }
        if eliminate {
            for (k, &f) in ws.free.iter().enumerate() {
                let mut s = c[f];
                for j in nb..(nb + na) {
                    s += H[(f, j)] * ws.qdd_des[j];
                }
                ws.y_f[k] = s;
            }
            cholesky::solve(&ws.L_ff, &mut ws.y_f);
            for (k, &f) in ws.free.iter().enumerate() {
                ws.qdd_des[f] = -ws.y_f[k];
            }
        }
        Ok(())
    }

    /// p̂_N = Ĥ_Na q̇ᵈ_a: the coupling momentum of this tick's desired
    /// velocities (driven desired, the compensating reference a law set, held
    /// joints at rest) on the nulled rows, with the nulled base coordinates at
    /// rest and the free ones eliminated as in [`Tick::coupling_inverse`]
    /// (Ĥ_Na = H_Na − H_NF H_FF⁻¹ H_Fa: a free base translates so that its
    /// linear momentum stays zero). Zero for a reactionless reference from rest.
    pub fn reference_coupling_momentum(&mut self, out: &mut DVector<f64>) -> Result<(), ControlError> {
        self.coupling_inverse()?;
        let ws = &mut *self.ws;
        let (nb, na) = (ws.nb, ws.na);
        let (H, qd) = (&ws.ind.H, &ws.qd_des);
        for (a, &bi) in ws.rows.iter().enumerate() {
            out[a] = (nb..(nb + na)).map(|k| H[(bi, k)] * qd[k]).sum();
        }
        if !ws.free.is_empty() {
            let col = |f: usize| (nb..(nb + na)).map(|k| H[(f, k)] * qd[k]).sum::<f64>();
            schur_column(H, &ws.free, &ws.rows, &ws.L_ff, &mut ws.y_f, col, |a, v| out[a] -= v);
        }
        Ok(())
    }

    /// `out = P_W x = x − H_bc⁺_W H_bc x`: the projection of a compensating
    /// vector onto the null space of this tick's H_bc (the Reaction Null
    /// Space), along the W-orthogonal complement (W = H_cc: dynamically
    /// consistent). `inverse` as in [`Tick::compensating_acceleration`].
    pub fn null_space_projection(
        &mut self,
        inverse: Option<&mut LawInverse>,
        x: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        self.coupling_inverse()?;
        let t = self.t;
        let ws = &mut *self.ws;
        ws.t_b.gemv(1.0, &ws.H_bc, x, 0.0);
        match inverse {
            None => ws.weights.apply(&mut ws.pinv, &ws.H_bc, &ws.t_b, out),
            Some(own) => {
                own.update(&ws.ind.H, &ws.partition, &ws.H_bc, ws.config.sigma_threshold).map_err(|pivot| {
                    runtime(t, format!("H_cc of the compensating joints is singular (pivot {pivot})"))
                })?;
                own.weights.apply(&mut own.pinv, &ws.H_bc, &ws.t_b, out);
            }
        }
        out.neg_mut();
        *out += x;
        Ok(())
    }

    /// Eq. (11), actuated rows (= eqs. (13), (14)): τ_ff = [H q̈ᵈ + c + g]_a,
    /// into `out.tau_ff` (the base columns of q̈ᵈ are zero unless free base
    /// coordinates were eliminated).
    pub fn feedforward(&mut self) -> Result<(), ControlError> {
        self.ensure_dynamics()?;
        let ws = &*self.ws;
        let (nb, nq) = (ws.nb, ws.nb + ws.na);
        let (H, c, g) = (ws.ind.H.as_slice(), &ws.ind.c.as_slice()[nb..], &ws.ind.g.as_slice()[nb..]);
        let tau = self.out.tau_ff.as_mut_slice();
        for ((t, &c), &g) in tau.iter_mut().zip(c).zip(g) {
            *t = c + g;
        }
        add_columns(tau, H, nq, nb, ws.qdd_des.as_slice());
        Ok(())
    }

    /// The double diagonalisation of (H_aa, K_p) for this tick (Kd's factors
    /// and H_aa's Cholesky factor, which the diagnostics and `rns_feedback`
    /// then read in place); nothing under constant K_d.
    fn damping(&mut self) -> Result<(), ControlError> {
        if !self.ws.damping {
            self.ensure_dynamics()?;
            let ws = &mut *self.ws;
            if let KdPolicy::DoubleDiagonalization { .. } = &ws.config.kd {
                gather_aa(&ws.ind.H, ws.nb, &mut ws.H_aa);
                if let Err(pivot) = ws.dd.factor(&ws.H_aa, &ws.kp_dd) {
                    return Err(runtime(self.t, format!("H_aa is not positive definite (Cholesky pivot {pivot})")));
                }
                // A warm call makes no factor of H_aa (the laws and the
                // diagnostics that need one then make it).
                ws.dense = ws.dd.factored();
            }
            ws.damping = true;
        }
        Ok(())
    }

    /// K_p and K_d: constant, or by double diagonalisation of (H_aa, K_p),
    /// formed on this call (the PD step itself applies the factors, O(n²)).
    pub fn gains(&mut self) -> Result<(&DVector<f64>, &DMatrix<f64>), ControlError> {
        self.damping()?;
        let ws = &mut *self.ws;
        if let KdPolicy::DoubleDiagonalization { zeta, .. } = &ws.config.kd {
            if !ws.gains {
                ws.dd.kd(*zeta, &mut ws.Kd);
                ws.gains = true;
            }
        }
        Ok((&ws.kp, &ws.Kd))
    }

    /// The Cholesky factor of H_aa (the double diagonalisation's, or made here).
    fn dense_factor(&mut self) -> Result<(), ControlError> {
        self.damping()?;
        let ws = &mut *self.ws;
        if !ws.dense {
            gather_aa(&ws.ind.H, ws.nb, &mut ws.L_aa);
            if let Err(pivot) = cholesky::factor_in_place(&mut ws.L_aa) {
                return Err(runtime(self.t, format!("H_aa is not positive definite (Cholesky pivot {pivot})")));
            }
            ws.dense = true;
        }
        Ok(())
    }

    /// τ_PD = −K_d ė − K_p e with e = q_a − q_aᵈ, ė = q̇_a − q̇_aᵈ, into `out.tau_fb`.
    pub fn pd(&mut self) -> Result<(), ControlError> {
        self.damping()?;
        let ws = &mut *self.ws;
        let (nb, na) = (ws.nb, ws.na);
        let (q, q_des) = (&self.measured.q[..na], self.out.q_des.as_slice());
        for ((e, &q), &q_des) in ws.e.as_mut_slice().iter_mut().zip(q).zip(q_des) {
            *e = q - q_des;
        }
        let (qd, qd_des) = (&self.measured.qd[..na], &ws.qd_des.as_slice()[nb..]);
        for ((ed, &qd), &qd_des) in ws.ed.as_mut_slice().iter_mut().zip(qd).zip(qd_des) {
            *ed = qd - qd_des;
        }
        let tau = self.out.tau_fb.as_mut_slice();
        for ((t, &kp), &e) in tau.iter_mut().zip(ws.kp.as_slice()).zip(ws.e.as_slice()) {
            *t = -kp * e;
        }
        match &ws.config.kd {
            // Diagonal K_d: the off-diagonal terms of the product are zeros
            // (subtracting them changes at most the sign of a zero τ).
            KdPolicy::Constant { kd } => {
                for ((t, &kd), &ed) in tau.iter_mut().zip(kd).zip(ws.ed.as_slice()) {
                    *t -= kd * ed;
                }
            }
            KdPolicy::DoubleDiagonalization { zeta, .. } => ws.dd.damp(*zeta, ws.ed.as_slice(), tau),
        }
        Ok(())
    }

    /// This tick's H (independent coordinates), H_bc (the nulled rows, free
    /// base coordinates eliminated) and desired velocity q̇ᵈ (with the
    /// compensating reference a law set), after [`Tick::coupling_inverse`].
    pub fn coupling_view(&mut self) -> Result<CouplingView<'_>, ControlError> {
        self.coupling_inverse()?;
        let ws = &*self.ws;
        Ok(CouplingView { partition: &ws.partition, rows: &ws.rows, H: &ws.ind.H, H_bc: &ws.H_bc, qd_des: &ws.qd_des })
    }

    /// The quantities the feedback routing of `rns_feedback` works on, after
    /// [`Tick::pd`] and [`Tick::coupling_inverse`].
    pub fn feedback_parts(&mut self) -> Result<FeedbackParts<'_>, ControlError> {
        self.coupling_inverse()?;
        self.dense_factor()?;
        let ws = &mut *self.ws;
        Ok(FeedbackParts {
            partition: &ws.partition,
            H: &ws.ind.H,
            L_aa: factor_aa(&ws.config.kd, &ws.dd, &ws.L_aa),
            H_bc: &ws.H_bc,
            e: &ws.e,
            ed: &ws.ed,
            coupling: CouplingSolve { weights: &mut ws.weights, pinv: &mut ws.pinv, H_bc: &ws.H_bc },
            tau_fb: &mut self.out.tau_fb,
        })
    }

    /// After the law: τ = τ_ff + τ_fb; the feedforward part of the base
    /// reaction, H_ba q̈ᵈ_a + c_b; the conditioning of H_bc (for every law:
    /// the monitor the paper asks for); a non-finite τ is an error. The
    /// predicted base reaction itself waits for [`Workspace::predict_base_reaction`]
    /// (NaN until then).
    pub(crate) fn finish(&mut self) -> Result<(), ControlError> {
        self.coupling_inverse()?;
        self.damping()?;
        let ws = &mut *self.ws;
        let (nb, na) = (ws.nb, ws.na);
        let out = &mut *self.out;
        for ((t, &ff), &fb) in out.tau.as_mut_slice().iter_mut().zip(out.tau_ff.as_slice()).zip(out.tau_fb.as_slice()) {
            *t = ff + fb;
        }
        let (H, c, nq) = (ws.ind.H.as_slice(), &ws.ind.c.as_slice()[..nb], nb + na);
        let d = &mut out.diagnostics;
        // H_ba q̈ᵈ_a + c_b: rows b of H's columns a, each row still summing
        // over k in order.
        let ff = d.base_reaction_ff.as_mut_slice();
        ff.copy_from_slice(c);
        add_columns(ff, &H[nb * nq..], nq, 0, &ws.qdd_des.as_slice()[nb..]);
        d.predicted_base_reaction.as_mut_slice().fill(f64::NAN);
        d.sigma_min = ws.pinv.sigma_min;
        d.sigma_max = ws.pinv.sigma_max;
        d.condition = ws.pinv.condition;
        d.damped = ws.pinv.damped;
        out.qd_des.as_mut_slice().copy_from_slice(&ws.qd_des.as_slice()[nb..]);
        if let Some(k) = out.tau.as_slice().iter().position(|x| !x.is_finite()) {
            return Err(runtime(self.t, format!("tau[{k}] is not finite")));
        }
        Ok(())
    }
}

impl Workspace {
    /// The predicted base reaction of the tick just finished (`out` its
    /// output, `t` its time), with the base held: H_ba q̈*_a + c_b with
    /// q̈*_a = q̈ᵈ_a + H_aa⁻¹ τ_fb, i.e. `base_reaction_ff` + H_ba H_aa⁻¹ τ_fb.
    /// A diagnostic no law needs for τ, so a tick leaves it to whoever
    /// records it ([`super::Controller::predict_base_reaction`]).
    pub(crate) fn predict_base_reaction(&mut self, t: f64, out: &mut Output) -> Result<(), ControlError> {
        let (nb, na) = (self.nb, self.na);
        let (H, nq) = (self.ind.H.as_slice(), nb + na);
        let d = &mut out.diagnostics;
        let (ff, fb) = (d.base_reaction_ff.as_slice(), d.predicted_base_reaction.as_mut_slice());
        if self.dense {
            // H_ba H_aa⁻¹ τ_fb = (L⁻¹ H_ab)ᵀ (L⁻¹ τ_fb): H_ab's columns are
            // H's columns b from row nb (contiguous).
            let w = self.forms.as_mut_slice();
            for (wb, col) in w.chunks_exact_mut(na).zip(H.chunks_exact(nq)).take(nb) {
                wb.copy_from_slice(&col[nb..]);
            }
            let L = factor_aa(&self.config.kd, &self.dd, &self.L_aa);
            cholesky::forms_through_inverse(L, out.tau_fb.as_slice(), w, fb);
            for (fb, &ff) in fb.iter_mut().zip(ff.iter()) {
                *fb += ff;
            }
        } else {
            // No law needed a factor of H_aa: the LTL one of all of H, its
            // rows from the last up to the first actuated one (U_aa and
            // U_ba, H_ba = U_ba U_aaᵀ), so that H_ba H_aa⁻¹ τ_fb = U_ba U_aa⁻¹
            // τ_fb is one triangular pass, made with the factor (packed on
            // the tree, [`TreeLtl`]: τ_fb as one more row; dense: row by row
            // as the factor's rows are done).
            let x = self.x.as_mut_slice();
            x[..nb].fill(0.0);
            x[nb..].copy_from_slice(out.tau_fb.as_slice());
            if let Err(pivot) = self.trailing.factor_solve(&self.ind.H, nb, &mut self.x) {
                return Err(runtime(t, format!("H_aa is not positive definite (LTL pivot {pivot})")));
            }
            for ((fb, &ff), &x) in fb.iter_mut().zip(ff.iter()).zip(&self.x.as_slice()[..nb]) {
                *fb = ff - x;
            }
        }
        Ok(())
    }
}

/// H_bc⁺_W with a law's own weights W (instead of the shared
/// `pinv_weights`), e.g. W = H_cc for a dynamically consistent null-space
/// projector while the other modes of a scenario keep the paper's W = I.
/// Built once (allocates), updated in place on each tick's H_bc.
pub struct LawInverse {
    weights: Weighting,
    pinv: CouplingInverse,
}

impl LawInverse {
    /// Weights `kind` for the law being built (check them first with
    /// [`super::config::weights_errors`]).
    pub fn new(ctx: &super::law::BuildContext, kind: &PinvWeights) -> LawInverse {
        let rows = super::config::nulled_rows(ctx.model, ctx.config).len();
        LawInverse {
            weights: Weighting::new(kind, &ctx.config.kp, ctx.partition, ctx.nb(), rows),
            pinv: CouplingInverse::new(rows),
        }
    }

    fn update(&mut self, H: &DMatrix<f64>, part: &Partition, H_bc: &DMatrix<f64>, threshold: f64) -> Result<(), usize> {
        self.weights.update(H, part, H_bc)?;
        let inverted = if self.weights.is_identity() { H_bc } else { &self.weights.H_w };
        self.pinv.update(inverted, threshold);
        Ok(())
    }

    /// The decomposition of the last update (σ of H_bc W^{-1/2}, damping).
    pub fn inverse(&self) -> &CouplingInverse {
        &self.pinv
    }
}

/// The weighting of H_bc⁺ (see [`PinvWeights`]): with W = Vᵀ V, the weighted
/// inverse is H_bc⁺_W = V⁻¹ H̃⁺ with H̃ = H_bc V⁻¹, so the unweighted
/// pseudo-inverse of H̃ (and its conditioning, damping and diagnostics)
/// serves every weighting. Diagonal W: V⁻¹ = W^{-1/2}; W = H_cc = L Lᵀ:
/// V = Lᵀ, H̃ᵀ = L⁻¹ H_bcᵀ (forward substitution), V⁻¹ y = L⁻ᵀ y.
pub(crate) struct Weighting {
    kind: PinvWeights,
    /// W^{-1/2} for a diagonal W (nc).
    w_isqrt: DVector<f64>,
    /// H̃ (rows × nc).
    pub(crate) H_w: DMatrix<f64>,
    H_cc: DMatrix<f64>,
    L_cc: DMatrix<f64>,
    y: DVector<f64>,
}

impl Weighting {
    /// Weights `kind` (Kp weights read `kp`, per actuated joint) for the
    /// compensating set of `part`, on `rows` nulled base rows.
    fn new(kind: &PinvWeights, kp: &[f64], part: &Partition, nb: usize, rows: usize) -> Weighting {
        let nc = part.c.len();
        let w_isqrt = match kind {
            PinvWeights::Kp => DVector::from_iterator(nc, part.c.iter().map(|&i| 1.0 / kp[i - nb].sqrt())),
            PinvWeights::Diagonal(w) => DVector::from_iterator(nc, w.iter().map(|x| 1.0 / x.sqrt())),
            PinvWeights::Identity | PinvWeights::Inertia => DVector::from_element(nc, 1.0),
        };
        let n_cc = if *kind == PinvWeights::Inertia { nc } else { 0 };
        Weighting {
            kind: kind.clone(),
            w_isqrt,
            H_w: DMatrix::zeros(rows, nc),
            H_cc: DMatrix::zeros(n_cc, n_cc),
            L_cc: DMatrix::zeros(n_cc, n_cc),
            y: DVector::zeros(nc),
        }
    }

    fn is_identity(&self) -> bool {
        self.kind == PinvWeights::Identity
    }

    /// H̃ for this tick's H_bc; errors with the pivot when H_cc is not positive definite.
    fn update(&mut self, H: &DMatrix<f64>, part: &Partition, H_bc: &DMatrix<f64>) -> Result<(), usize> {
        let (rows, nc) = H_bc.shape();
        match self.kind {
            PinvWeights::Identity => {}
            PinvWeights::Kp | PinvWeights::Diagonal(_) => {
                for a in 0..rows {
                    for j in 0..nc {
                        self.H_w[(a, j)] = H_bc[(a, j)] * self.w_isqrt[j];
                    }
                }
            }
            PinvWeights::Inertia => {
                for (a, &i) in part.c.iter().enumerate() {
                    for (b, &j) in part.c.iter().enumerate() {
                        self.H_cc[(a, b)] = H[(i, j)];
                    }
                }
                cholesky::factor(&self.H_cc, &mut self.L_cc)?;
                for a in 0..rows {
                    // row a of H̃ = (L⁻¹ H_bc[a, :]ᵀ)ᵀ
                    for j in 0..nc {
                        let mut s = H_bc[(a, j)];
                        for k in 0..j {
                            s -= self.L_cc[(j, k)] * self.H_w[(a, k)];
                        }
                        self.H_w[(a, j)] = s / self.L_cc[(j, j)];
                    }
                }
            }
        }
        Ok(())
    }

    /// `out = H_bc⁺_W x` with `pinv` updated for H̃.
    fn apply(&mut self, pinv: &mut CouplingInverse, H_bc: &DMatrix<f64>, x: &DVector<f64>, out: &mut DVector<f64>) {
        match self.kind {
            PinvWeights::Identity => pinv.apply(H_bc, x, out),
            PinvWeights::Kp | PinvWeights::Diagonal(_) => {
                pinv.apply(&self.H_w, x, out);
                for j in 0..out.len() {
                    out[j] *= self.w_isqrt[j];
                }
            }
            PinvWeights::Inertia => {
                pinv.apply(&self.H_w, x, &mut self.y);
                // out = L⁻ᵀ y (back substitution)
                let n = out.len();
                for i in (0..n).rev() {
                    let mut s = self.y[i];
                    for k in (i + 1)..n {
                        s -= self.L_cc[(k, i)] * out[k];
                    }
                    out[i] = s / self.L_cc[(i, i)];
                }
            }
        }
    }
}

/// `dst += H[row0.., :] x` for the column-major `H` (nq rows; its first
/// `x.len()` columns), each row summing over j in order, rows in registers
/// ([`super::dense::add_times`]). Compiled for AVX too, picked at run time
/// (the same bits: lanes are independent rows).
#[inline(never)]
fn add_columns(dst: &mut [f64], H: &[f64], nq: usize, row0: usize, x: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    if super::dense::has_avx() {
        // SAFETY: the CPU has AVX, the only requirement of `add_columns_avx`.
        return unsafe { add_columns_avx(dst, H, nq, row0, x) };
    }
    add_columns_lanes(dst, H, nq, row0, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn add_columns_avx(dst: &mut [f64], H: &[f64], nq: usize, row0: usize, x: &[f64]) {
    add_columns_lanes(dst, H, nq, row0, x)
}

/// [`super::dense::add_times`] on H's rows from `row0`, as many as `dst`
/// has and H has from there, and its first `x.len()` columns.
#[inline(always)]
fn add_columns_lanes(dst: &mut [f64], H: &[f64], nq: usize, row0: usize, x: &[f64]) {
    let rows = dst.len().min(nq.saturating_sub(row0));
    let cols = x.len().min(H.len() / nq.max(1));
    super::dense::add_times(H, nq, row0, &x[..cols], &mut dst[..rows]);
}

/// H_aa (the actuated block of the independent-coordinate `H`, from row
/// and column `nb`) into `dst`, column by column.
fn gather_aa(H: &DMatrix<f64>, nb: usize, dst: &mut DMatrix<f64>) {
    let (nq, na) = (H.nrows(), dst.nrows());
    let H = H.as_slice();
    for (b, col) in dst.as_mut_slice().chunks_exact_mut(na).enumerate() {
        col.copy_from_slice(&H[(nb + b) * nq + nb..(nb + b + 1) * nq]);
    }
}

/// For one column x: y = H_FF⁻¹ x_F (x_F from `col`), then `sub(a, (H_NF y)_a)`
/// for each nulled row a. Allocation-free.
fn schur_column(
    H: &DMatrix<f64>,
    free: &[usize],
    rows: &[usize],
    L_ff: &DMatrix<f64>,
    y: &mut DVector<f64>,
    col: impl Fn(usize) -> f64,
    mut sub: impl FnMut(usize, f64),
) {
    for (k, &f) in free.iter().enumerate() {
        y[k] = col(f);
    }
    cholesky::solve(L_ff, y);
    for (a, &n) in rows.iter().enumerate() {
        let mut v = 0.0;
        for (k, &f) in free.iter().enumerate() {
            v += H[(n, f)] * y[k];
        }
        sub(a, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX build of `add_columns` gives the plain build's bits, and both
    /// the plain per-column loop's (Justin's shape, 19 coordinates and 2
    /// base rows, and others: every block of rows and a tail).
    #[test]
    fn add_columns_avx_gives_the_same_bits() {
        if !super::super::dense::has_avx() {
            println!("no AVX on this CPU: nothing to compare");
            return;
        }
        let mut rand = crate::test_rand::uniform(9);
        let shapes = [(19, 2), (7, 0), (26, 6), (3, 2), (40, 1)];
        for (nq, nb) in shapes.into_iter().flat_map(|shape| std::iter::repeat_n(shape, 10)) {
            let H: Vec<f64> = (0..nq * nq).map(|_| rand()).collect();
            let x: Vec<f64> = (0..nq).map(|_| rand()).collect();
            let dst0: Vec<f64> = (0..nq - nb).map(|_| rand()).collect();
            let (mut a, mut b) = (dst0.clone(), dst0);
            let mut c = b.clone();
            add_columns(&mut a, &H, nq, nb, &x);
            add_columns_lanes(&mut b, &H, nq, nb, &x);
            // The plain loop: one `*d += h * x` per column.
            for (col, &s) in H.chunks_exact(nq).zip(&x) {
                for (d, &h) in c.iter_mut().zip(&col[nb..]) {
                    *d += h * s;
                }
            }
            assert!(a.iter().zip(&b).all(|(a, b)| a.to_bits() == b.to_bits()));
            assert!(b.iter().zip(&c).all(|(b, c)| b.to_bits() == c.to_bits()));
            // The diagnostics' H_ba q̈ᵈ_a: the first nb rows of the columns from nb.
            let mut ff0: Vec<f64> = (0..nb).map(|_| rand()).collect();
            let mut ff1 = ff0.clone();
            add_columns(&mut ff0, &H[nb * nq..], nq, 0, &x[nb..]);
            for (col, &s) in H[nb * nq..].chunks_exact(nq).zip(&x[nb..]) {
                for (d, &h) in ff1.iter_mut().zip(&col[..nb]) {
                    *d += h * s;
                }
            }
            assert!(ff0.iter().zip(&ff1).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
