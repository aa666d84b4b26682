//! The control tick: [`Controller`] (the law is documented in [`super`]).
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::gains::DoubleDiagonalization;
use super::pinv::CouplingInverse;
use super::rns_feedback::{Inputs, RnsFeedback};
use super::{
    BaseState, CompensatingReference, ControlError, ControllerConfig, Diagnostics, KdPolicy, Measured, Mode, Output,
    Reference, VelocityTerm,
};
use crate::cholesky;
use crate::coupling::dynamics_independent;
use crate::data::Data;
use crate::independent_data::IndependentData;
use crate::model::Model;
use crate::partition::Partition;

/// The controller: owns its Model (the belief) and a preallocated workspace.
/// `model` and `config` are read-only after [`Controller::new`] (build a new
/// controller to change them).
pub struct Controller {
    pub model: Model,
    pub config: ControllerConfig,
    pub partition: Partition,
    ws: Workspace,
    out: Output,
}

struct Workspace {
    data: Data,
    ind: IndependentData,
    nb: usize,
    na: usize,
    /// Independent coordinates of the model: position, measured velocity,
    /// the velocity C multiplies, desired velocity and acceleration (nq).
    q: DVector<f64>,
    qd: DVector<f64>,
    qd_ref: DVector<f64>,
    qd_des: DVector<f64>,
    qdd_des: DVector<f64>,
    /// Initial actuated pose (na) and the tracked compensating reference (nc).
    q0_a: DVector<f64>,
    qc_des: DVector<f64>,
    qdc_des: DVector<f64>,
    initialised: bool,
    kp: DVector<f64>,
    Kd: DMatrix<f64>,
    H_aa: DMatrix<f64>,
    L_aa: DMatrix<f64>,
    dd: DoubleDiagonalization,
    H_bc: DMatrix<f64>,
    pinv: CouplingInverse,
    t_b: DVector<f64>,
    /// The base rows the compensation nulls (indices into the base coordinates).
    rows: Vec<usize>,
    /// The other base rows (free coordinates, eliminated: see `tick`), H_FF,
    /// its Cholesky factor, and one scratch column.
    free: Vec<usize>,
    H_ff: DMatrix<f64>,
    L_ff: DMatrix<f64>,
    y_f: DVector<f64>,
    e: DVector<f64>,
    ed: DVector<f64>,
    qdd_a: DVector<f64>,
    fb: RnsFeedback,
}

fn runtime(t: f64, message: String) -> ControlError {
    ControlError::Runtime { t, message }
}

fn check_len(t: f64, name: &str, v: &[f64], n: usize) -> Result<(), ControlError> {
    if v.len() != n {
        return Err(runtime(t, format!("{name} has length {}, expected {n}", v.len())));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(runtime(t, format!("{name}[{i}] is not finite ({})", v[i])));
    }
    Ok(())
}

impl Controller {
    /// Validate the configuration against the model (all errors are
    /// [`ControlError::Config`] naming the field) without building.
    pub fn validate(model: &Model, config: &ControllerConfig) -> Result<(), ControlError> {
        super::config::validate(model, config).map(|_| ())
    }

    pub fn new(model: Model, config: ControllerConfig) -> Result<Controller, ControlError> {
        let partition = super::config::validate(&model, &config)?;
        let rows = super::config::nulled_rows(&model, &config);
        let free: Vec<usize> = (0..model.nb()).filter(|k| !rows.contains(k)).collect();
        let nb = model.nb();
        let nq = model.nq();
        let na = nq - nb;
        let (nr, nc) = (partition.r.len(), partition.c.len());
        let mut Kd = DMatrix::zeros(na, na);
        if let KdPolicy::Constant { kd } = &config.kd {
            for (i, &k) in kd.iter().enumerate() {
                Kd[(i, i)] = k;
            }
        }
        let ws = Workspace {
            data: Data::new(&model),
            ind: IndependentData::new(&model),
            nb,
            na,
            q: DVector::zeros(nq),
            qd: DVector::zeros(nq),
            qd_ref: DVector::zeros(nq),
            qd_des: DVector::zeros(nq),
            qdd_des: DVector::zeros(nq),
            q0_a: DVector::zeros(na),
            qc_des: DVector::zeros(nc),
            qdc_des: DVector::zeros(nc),
            initialised: false,
            kp: DVector::from_column_slice(&config.kp),
            Kd,
            H_aa: DMatrix::zeros(na, na),
            L_aa: DMatrix::zeros(na, na),
            dd: DoubleDiagonalization::new(na),
            H_bc: DMatrix::zeros(rows.len(), nc),
            pinv: CouplingInverse::new(rows.len()),
            t_b: DVector::zeros(rows.len()),
            H_ff: DMatrix::zeros(free.len(), free.len()),
            L_ff: DMatrix::zeros(free.len(), free.len()),
            y_f: DVector::zeros(free.len()),
            rows,
            free,
            e: DVector::zeros(na),
            ed: DVector::zeros(na),
            qdd_a: DVector::zeros(na),
            fb: RnsFeedback::new(nb, na, nc),
        };
        let _ = nr;
        let out = Output {
            tau: DVector::zeros(na),
            tau_ff: DVector::zeros(na),
            tau_fb: DVector::zeros(na),
            q_des: DVector::zeros(na),
            qd_des: DVector::zeros(na),
            diagnostics: Diagnostics {
                sigma_min: 0.0,
                condition: f64::INFINITY,
                damped: false,
                predicted_base_reaction: DVector::zeros(nb),
                qdd_c: DVector::zeros(nc),
                base_reaction_ff: DVector::zeros(nb),
                sigma_max: 0.0,
            },
        };
        Ok(Controller { model, config, partition, ws, out })
    }

    /// Capture the initial measured state: the compensating (and held)
    /// joints' desired pose is their initial one. A state of the wrong shape
    /// is ignored here and reported by the next [`Controller::tick`] (which
    /// resets itself on its first call when `reset` was not called).
    pub fn reset(&mut self, measured: &Measured) {
        let ws = &mut self.ws;
        if measured.q.len() != ws.na {
            ws.initialised = false;
            return;
        }
        ws.q0_a.copy_from_slice(measured.q);
        for (j, &i) in self.partition.c.iter().enumerate() {
            ws.qc_des[j] = measured.q[i - ws.nb];
        }
        ws.qdc_des.fill(0.0);
        ws.fb.p0_valid = false;
        ws.dd.reset();
        ws.initialised = true;
    }

    /// The last tick's output.
    pub fn output(&self) -> &Output {
        &self.out
    }

    fn check_inputs(&self, t: f64, m: &Measured, r: &Reference) -> Result<(), ControlError> {
        let (nb, na, nr) = (self.ws.nb, self.ws.na, self.partition.r.len());
        if !t.is_finite() {
            return Err(runtime(t, "t is not finite".into()));
        }
        check_len(t, "measured.q", m.q, na)?;
        check_len(t, "measured.qd", m.qd, na)?;
        let zero_ok = self.config.base_state == BaseState::AssumedZero;
        for (name, v) in [("measured.base_q", m.base_q), ("measured.base_qd", m.base_qd)] {
            if !(zero_ok && v.is_empty()) {
                check_len(t, name, v, nb)?;
            }
        }
        check_len(t, "reference.q_r", r.q_r, nr)?;
        check_len(t, "reference.qd_r", r.qd_r, nr)?;
        check_len(t, "reference.qdd_r", r.qdd_r, nr)?;
        Ok(())
    }

    /// One control tick; allocation-free after the first call (errors
    /// allocate their message).
    pub fn tick(&mut self, t: f64, measured: &Measured, reference: &Reference) -> Result<&Output, ControlError> {
        self.check_inputs(t, measured, reference)?;
        if !self.ws.initialised {
            self.reset(measured);
        }
        let cfg = &self.config;
        let part = &self.partition;
        let model = &self.model;
        let ws = &mut self.ws;
        let out = &mut self.out;
        let (nb, na) = (ws.nb, ws.na);
        let compensates = cfg.mode != Mode::Off;
        let track = compensates && cfg.compensating_reference == CompensatingReference::Track;

        // State of the model: [Δξ; q], [ν_b; q̇].
        for i in 0..nb {
            let measured_base = cfg.base_state == BaseState::Measured;
            ws.q[i] = if measured_base { measured.base_q[i] } else { 0.0 };
            ws.qd[i] = if measured_base { measured.base_qd[i] } else { 0.0 };
        }
        ws.q.rows_mut(nb, na).copy_from_slice(measured.q);
        ws.qd.rows_mut(nb, na).copy_from_slice(measured.qd);

        // Desired velocity q̇ᵈ = [0; q̇_rᵈ; q̇_cᵈ; 0] and the actuated desired pose.
        ws.qd_des.fill(0.0);
        for (j, &i) in part.r.iter().enumerate() {
            ws.qd_des[i] = reference.qd_r[j];
        }
        out.q_des.copy_from(&ws.q0_a);
        for (j, &i) in part.r.iter().enumerate() {
            out.q_des[i - nb] = reference.q_r[j];
        }
        if track {
            for (j, &i) in part.c.iter().enumerate() {
                ws.qd_des[i] = ws.qdc_des[j];
                out.q_des[i - nb] = ws.qc_des[j];
            }
        }
        out.qd_des.copy_from(&ws.qd_des.rows(nb, na));
        // rns_feedback always evaluates c on measured velocities: with desired
        // ones, c_b leaves out the compensating subsystem's own velocity terms
        // and "zero predicted reaction" no longer holds the coupling momentum
        // (derivation in `rns_feedback.rs`).
        let measured_c = cfg.velocity_term == VelocityTerm::Measured || cfg.mode == Mode::RnsFeedback;
        if measured_c {
            ws.qd_ref.copy_from(&ws.qd);
        } else {
            ws.qd_ref.copy_from(&ws.qd_des);
        }

        // H, c = C(q, q̇) q̇_ref, g.
        dynamics_independent(model, &mut ws.data, &mut ws.ind, ws.q.as_slice(), ws.qd.as_slice(), ws.qd_ref.as_slice());
        let H = &ws.ind.H;
        let c = &ws.ind.c;
        let g = &ws.ind.g;

        // H_bc⁺ and its conditioning, every tick in every mode.
        // With a subset N of the base rows nulled, the other base coordinates F
        // move freely (no spring: a free-floating base), ν̇_F = −H_FF⁻¹(H_FN ν̇_N +
        // H_Fa q̈_a + c_F); substituted into rows N, the reaction on N is the Schur
        // complement Ĥ_Nx = H_Nx − H_NF H_FF⁻¹ H_Fx, ĉ_N = c_N − H_NF H_FF⁻¹ c_F.
        // Nulling it keeps ν̇_N = 0 (e.g. the attitude, with the position free).
        for (a, &bi) in ws.rows.iter().enumerate() {
            for (j, &ci) in part.c.iter().enumerate() {
                ws.H_bc[(a, j)] = H[(bi, ci)];
            }
        }
        let eliminate = !ws.free.is_empty();
        if eliminate {
            for (a, &fa) in ws.free.iter().enumerate() {
                for (b, &fb) in ws.free.iter().enumerate() {
                    ws.H_ff[(a, b)] = H[(fa, fb)];
                }
            }
            if let Err(pivot) = cholesky::factor(&ws.H_ff, &mut ws.L_ff) {
                return Err(runtime(t, format!("H_FF of the free base coordinates is singular (pivot {pivot})")));
            }
            for (j, &ci) in part.c.iter().enumerate() {
                schur_column(H, &ws.free, &ws.rows, &ws.L_ff, &mut ws.y_f, |f| H[(f, ci)], |a, v| ws.H_bc[(a, j)] -= v);
            }
        }
        ws.pinv.update(&ws.H_bc, cfg.sigma_threshold);

        // Feedforward accelerations: q̈ᵈ = [0; q̈_rᵈ; q̈_cᵈ; 0], eq. (10).
        ws.qdd_des.fill(0.0);
        for (j, &i) in part.r.iter().enumerate() {
            ws.qdd_des[i] = reference.qdd_r[j];
        }
        let qdd_c = &mut out.diagnostics.qdd_c;
        if compensates {
            for (a, &bi) in ws.rows.iter().enumerate() {
                let mut s = c[bi];
                for (j, &i) in part.r.iter().enumerate() {
                    s += H[(bi, i)] * reference.qdd_r[j];
                }
                ws.t_b[a] = s;
            }
            if eliminate {
                // The same elimination for H_br q̈_r + c_b, as one column.
                let qdd_r = reference.qdd_r;
                let col = |f: usize| c[f] + part.r.iter().enumerate().map(|(j, &i)| H[(f, i)] * qdd_r[j]).sum::<f64>();
                schur_column(H, &ws.free, &ws.rows, &ws.L_ff, &mut ws.y_f, col, |a, v| ws.t_b[a] -= v);
            }
            ws.pinv.apply(&ws.H_bc, &ws.t_b, qdd_c);
            qdd_c.neg_mut();
            for (j, &i) in part.c.iter().enumerate() {
                ws.qdd_des[i] = qdd_c[j];
            }
        } else {
            qdd_c.fill(0.0);
        }

        // Free (eliminated) base coordinates do accelerate: ν̇_F = −H_FF⁻¹(H_Fa q̈ᵈ_a + c_F),
        // and the feedforward accounts for it, so the commanded joint accelerations
        // are the ones the free-floating system performs.
        if eliminate && compensates {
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

        // τ_ff = [H q̈ᵈ + c + g]_a, eqs. (11) = (13), (14) (the base columns are zero
        // unless free base coordinates were eliminated).
        for k in 0..na {
            let i = nb + k;
            let mut s = c[i] + g[i];
            for j in 0..(nb + na) {
                s += H[(i, j)] * ws.qdd_des[j];
            }
            out.tau_ff[k] = s;
        }

        // Gains; the Cholesky factor of H_aa serves the diagnostics and rns_feedback.
        for a in 0..na {
            for b in 0..na {
                ws.H_aa[(a, b)] = H[(nb + a, nb + b)];
            }
        }
        let pd = match cfg.kd {
            KdPolicy::Constant { .. } => cholesky::factor(&ws.H_aa, &mut ws.L_aa),
            KdPolicy::DoubleDiagonalization { zeta } => {
                let r = ws.dd.compute(&ws.H_aa, &ws.kp, zeta, &mut ws.Kd);
                ws.L_aa.copy_from(&ws.dd.L);
                r
            }
        };
        if let Err(pivot) = pd {
            return Err(runtime(t, format!("H_aa is not positive definite (Cholesky pivot {pivot})")));
        }

        // τ_PD = −K_d ė − K_p e.
        for k in 0..na {
            ws.e[k] = measured.q[k] - out.q_des[k];
            ws.ed[k] = measured.qd[k] - out.qd_des[k];
        }
        for k in 0..na {
            let mut s = -ws.kp[k] * ws.e[k];
            for j in 0..na {
                s -= ws.Kd[(k, j)] * ws.ed[j];
            }
            out.tau_fb[k] = s;
        }
        if cfg.mode == Mode::RnsFeedback {
            let x = Inputs { H, L_aa: &ws.L_aa, H_bc: &ws.H_bc, e: &ws.e, ed: &ws.ed, qd_a: measured.qd };
            ws.fb.route(&x, part, &cfg.feedback, &mut ws.pinv, &mut out.tau_fb);
        }
        for k in 0..na {
            out.tau[k] = out.tau_ff[k] + out.tau_fb[k];
        }

        // Predicted base reaction with the base held: q̈*_a = q̈ᵈ_a + H_aa⁻¹ τ_fb.
        ws.qdd_a.copy_from(&out.tau_fb);
        cholesky::solve(&ws.L_aa, &mut ws.qdd_a);
        let d = &mut out.diagnostics;
        for bi in 0..nb {
            let mut ff = c[bi];
            let mut fb = 0.0;
            for k in 0..na {
                ff += H[(bi, nb + k)] * ws.qdd_des[nb + k];
                fb += H[(bi, nb + k)] * ws.qdd_a[k];
            }
            d.base_reaction_ff[bi] = ff;
            d.predicted_base_reaction[bi] = ff + fb;
        }
        d.sigma_min = ws.pinv.sigma_min;
        d.sigma_max = ws.pinv.sigma_max;
        d.condition = ws.pinv.condition;
        d.damped = ws.pinv.damped;

        if let Some(k) = out.tau.iter().position(|x| !x.is_finite()) {
            return Err(runtime(t, format!("tau[{k}] is not finite")));
        }

        // Track: integrate q̈_cᵈ for the next tick (semi-implicit Euler).
        if track {
            let h = cfg.period;
            for j in 0..ws.qdc_des.len() {
                ws.qdc_des[j] += h * d.qdd_c[j];
                ws.qc_des[j] += h * ws.qdc_des[j];
            }
        }
        Ok(&self.out)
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
