//! The null-space return of `rns_return` (controller/src/control/rns_return.rs):
//! the projector P_W = U − H_bc⁺_W H_bc that `Tick::null_space_projection`
//! applies has the properties the derivation uses, for W = I and the
//! dynamically consistent W = H_cc; and the null-space vector ζ moves the
//! compensating subsystem without a predicted base reaction.
#![allow(non_snake_case)]

mod common;

use std::sync::Mutex;

use common::*;
use nalgebra::{DMatrix, DVector};
use rns_controller::control::steps::LawInverse;
use rns_controller::control::{
    BuildContext, CompensatingReference, ControlError, ControlLaw, Controller, LawSpec, Measured, PinvWeights,
    Reference, Registry, Tick, VelocityTerm,
};
use rns_controller::error::FieldError;

/// (P_W, H_cc, H_bc) of one tick.
type Seen = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// What the probe saw on its last tick.
static SEEN: Mutex<Option<Seen>> = Mutex::new(None);

#[derive(Debug, Default, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
struct ProbeParams {
    inertia: bool,
}

/// eq. (10) as `rns`, and P_W column by column (allocates: a probe, not a law).
struct Probe {
    inverse: LawInverse,
}

impl ControlLaw for Probe {
    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        tick.dynamics(VelocityTerm::Desired)?;
        let (H_cc, H_bc) = {
            let v = tick.coupling_view()?;
            let c = &v.partition.c;
            (DMatrix::from_fn(c.len(), c.len(), |i, j| v.H[(c[i], c[j])]), v.H_bc.clone())
        };
        let P = projector(tick, &mut self.inverse)?;
        *SEEN.lock().unwrap() = Some((P, H_cc, H_bc));
        tick.rns_acceleration()?;
        tick.feedforward()?;
        tick.pd()
    }
}

/// P_W of this tick, column by column (applied to each unit vector).
fn projector(tick: &mut Tick<'_>, inverse: &mut LawInverse) -> Result<DMatrix<f64>, ControlError> {
    let nc = tick.partition().c.len();
    let mut P = DMatrix::zeros(nc, nc);
    let mut out = DVector::zeros(nc);
    for j in 0..nc {
        let x = DVector::from_fn(nc, |i, _| if i == j { 1.0 } else { 0.0 });
        tick.null_space_projection(Some(inverse), &x, &mut out)?;
        P.set_column(j, &out);
    }
    Ok(P)
}

fn build_probe(ctx: &BuildContext, p: ProbeParams) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    let w = if p.inertia { PinvWeights::Inertia } else { PinvWeights::Identity };
    Ok(Box::new(Probe { inverse: LawInverse::new(ctx, &w) }))
}

#[test]
fn the_null_space_projector_is_a_w_orthogonal_projector_onto_the_rns() {
    let m = justin();
    let nb = m.nb();
    let mut reg = Registry::builtin();
    reg.register(LawSpec::new("projector_probe", "P_W, column by column", build_probe)).unwrap();
    let q_a0: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    // Away from the symmetric pose too, so H_cc is not nearly diagonal.
    let q_a1: Vec<f64> = q_a0.iter().enumerate().map(|(k, q)| q + 0.2 * (k as f64).sin()).collect();
    let mut checked = 0;
    for inertia in [false, true] {
        for q_a in [&q_a0, &q_a1] {
            let mut cfg = justin_config(&m, "projector_probe", &["right_arm"], &["torso", "left_arm"]);
            cfg.params.insert("inertia".into(), toml::Value::Boolean(inertia));
            let mut ctl = Controller::with_registry(m.clone(), cfg, &reg).unwrap();
            let z = vec![0.0; q_a.len()];
            let meas = Measured { q: q_a, qd: &z, base_q: &[0.0; 2], base_qd: &[0.0; 2] };
            let q_r: Vec<f64> = q_a[3..10].to_vec();
            let r = Reference { q_r: &q_r, qd_r: &[0.0; 7], qdd_r: &[0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0] };
            ctl.tick(0.0, &meas, &r).unwrap();
            let (P, H_cc, H_bc) = SEEN.lock().unwrap().take().expect("the probe ran");
            let (rows, nc) = H_bc.shape();
            let scale_P = P.amax().max(1.0);
            let in_rns = (&H_bc * &P).amax() / (H_bc.amax() * scale_P);
            let idempotent = (&P * &P - &P).amax() / scale_P;
            let HP = &H_cc * &P;
            let w_orthogonal = (&HP - HP.transpose()).amax() / (H_cc.amax() * scale_P);
            let trace = P.trace();
            println!(
                "W = {}, pose {}: |H_bc P|/.. {in_rns:.1e}, |PP − P| {idempotent:.1e}, |H_cc P − (H_cc P)ᵀ| {w_orthogonal:.1e}, tr P {trace:.12} (nc − rows = {})",
                if inertia { "H_cc" } else { "I" },
                checked % 2,
                nc - rows
            );
            // Measured 1e-16 .. 3e-15 on both poses and weights; bound ~100× above.
            assert!(in_rns < 1e-12, "H_bc P_W ≠ 0: {in_rns:e}");
            assert!(idempotent < 1e-12, "P_W not idempotent: {idempotent:e}");
            // Rank nc − rows: an idempotent matrix has its rank as trace.
            assert!((trace - (nc - rows) as f64).abs() < 1e-10, "tr P_W = {trace}, expected {}", nc - rows);
            if inertia {
                assert!(w_orthogonal < 1e-12, "H_cc P_W not symmetric: {w_orthogonal:e}");
            } else {
                let sym = (&P - P.transpose()).amax() / scale_P;
                assert!(sym < 1e-12, "P_I not symmetric: {sym:e}");
                // The test can fail: with W = I, H_cc P is not symmetric (H_cc is not ∝ I).
                assert!(w_orthogonal > 1e-6, "H_cc P_I symmetric ({w_orthogonal:e}): the test cannot tell W apart");
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 4);
}

/// Feed the law its own desired state as the measurement (perfect tracking)
/// along a driven acceleration pulse; returns the largest predicted
/// feedforward base reaction and the compensating desired pose at the end.
fn run_return(m: &rns_controller::Model, params: &str) -> (f64, DVector<f64>) {
    let nb = m.nb();
    let mut cfg = justin_config(m, "rns_return", &["right_arm"], &["torso", "left_arm"]);
    cfg.compensating_reference = CompensatingReference::Track;
    cfg.params = toml::from_str(params).unwrap();
    let mut ctl = Controller::new(m.clone(), cfg).unwrap();
    let mut q: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    let mut qd = vec![0.0; q.len()];
    let (mut q_r, mut qd_r) = (q[3..10].to_vec(), vec![0.0; 7]);
    let h = 1e-3;
    let mut worst: f64 = 0.0;
    let c: Vec<usize> = (0..3).chain(10..17).collect();
    for k in 0..1500 {
        // 0.3 s of +10 rad/s² on right-arm joint 2, 0.3 s of −10 (0.9 rad, rest
        // to rest), then 0.9 s at rest while the return acts.
        let a = match k {
            0..300 => 10.0,
            300..600 => -10.0,
            _ => 0.0,
        };
        let qdd_r = [0.0, a, 0.0, 0.0, 0.0, 0.0, 0.0];
        let meas = Measured { q: &q, qd: &qd, base_q: &[0.0; 2], base_qd: &[0.0; 2] };
        let r = Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r };
        let out = ctl.tick(k as f64 * h, &meas, &r).unwrap();
        worst = worst.max(out.diagnostics.base_reaction_ff.amax());
        q.copy_from_slice(out.q_des.as_slice());
        qd.copy_from_slice(out.qd_des.as_slice());
        for i in 0..7 {
            q_r[i] += h * qd_r[i] + 0.5 * h * h * qdd_r[i];
            qd_r[i] += h * qdd_r[i];
        }
    }
    (worst, DVector::from_iterator(c.len(), c.iter().map(|&i| q[i])))
}

#[test]
fn the_null_space_return_moves_the_compensating_subsystem_without_a_reaction() {
    let m = justin();
    let off = "range_return = \"off\"\nroute_feedback = false\n";
    for w in ["identity", "inertia"] {
        let (r_still, q_still) = run_return(&m, &format!("{off}pinv_weights = \"{w}\"\nnull_space_omega = 0.0"));
        let (r_ret, q_ret) = run_return(&m, &format!("{off}pinv_weights = \"{w}\"\nnull_space_omega = 4.0"));
        let moved = (&q_ret - &q_still).amax();
        println!("W = {w}: reaction without return {r_still:.2e} Nm, with {r_ret:.2e} Nm; the return moved the compensating pose by {moved:.3} rad");
        // The test exercises the return: ζ changed the compensating motion
        // (measured 0.002 rad with W = I, 1.48 rad with W = H_cc: the W-minimal
        // pose of a range error is far from home in radians when W = H_cc).
        assert!(moved > 1e-3, "W = {w}: the null-space return did not act ({moved:e} rad)");
        // Measured ~1e-13 Nm against a ~50 Nm uncompensated reaction; bound 1e-9.
        assert!(r_ret < 1e-9, "W = {w}: the null-space return causes a reaction {r_ret:e} Nm");
    }
}

/// (P_W, H, c) of one tick: the projector, the whole inertia matrix and the
/// velocity term on the measured velocities (independent coordinates).
type SeenFd = (DMatrix<f64>, DMatrix<f64>, DVector<f64>);

/// What the finite-difference probe saw on its last tick.
static SEEN_FD: Mutex<Option<SeenFd>> = Mutex::new(None);

/// As [`Probe`], with c on the measured velocities and the whole H kept.
struct FdProbe {
    inverse: LawInverse,
}

impl ControlLaw for FdProbe {
    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        let (H, c) = {
            let d = tick.dynamics(VelocityTerm::Measured)?;
            (d.H.clone(), d.c.clone())
        };
        let P = projector(tick, &mut self.inverse)?;
        *SEEN_FD.lock().unwrap() = Some((P, H, c));
        tick.rns_acceleration()?;
        tick.feedforward()?;
        tick.pd()
    }
}

fn build_fd_probe(ctx: &BuildContext, p: ProbeParams) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    let w = if p.inertia { PinvWeights::Inertia } else { PinvWeights::Identity };
    Ok(Box::new(FdProbe { inverse: LawInverse::new(ctx, &w) }))
}

/// Ṗ_W by central finite differences along q(s) = q + s q̇, and the two facts
/// the derivation of rns_return.rs ("P's time derivative") rests on:
///
/// 1. the range part of Ṗ_W v is fixed by H_bc P_W = 0:
///    H_bc Ṗ_W v = −Ḣ_bc P_W v (for W = I and W = H_cc);
/// 2. that term is part of c_b: with the base held, Lagrange's base rows are
///    c_b = Ḣ_ba q̇_a − ∂T/∂ξ, and ∂T/∂ξ = ½ q̇_aᵀ (∂H_aa/∂ξ) q̇_a = 0 because
///    the upper body's inertia in its own joints does not depend on the base
///    coordinates upstream of it (measured here, by differences over ξ).
///    So with c on the velocities that contain the null-space velocity,
///    "predicted reaction = u" is ṗ = u, whatever P_W does.
#[test]
fn the_projector_derivative_matches_finite_differences() {
    let m = justin();
    let nb = m.nb();
    let mut reg = Registry::builtin();
    reg.register(LawSpec::new("projector_fd_probe", "P_W, H and c", build_fd_probe)).unwrap();
    let q_a0: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    let q_a: Vec<f64> = q_a0.iter().enumerate().map(|(k, q)| q + 0.2 * (k as f64).sin()).collect();
    let na = q_a.len();
    // A joint velocity with every joint moving (rad/s).
    let qd_a: Vec<f64> = (0..na).map(|k| 0.6 * (1.3 * k as f64 + 0.4).cos()).collect();
    let c_idx: Vec<usize> = (0..3).chain(10..17).collect();
    let h = 1e-5;
    for inertia in [false, true] {
        let mut cfg = justin_config(&m, "projector_fd_probe", &["right_arm"], &["torso", "left_arm"]);
        cfg.params.insert("inertia".into(), toml::Value::Boolean(inertia));
        let mut ctl = Controller::with_registry(m.clone(), cfg, &reg).unwrap();
        let mut at = |s: f64, base: [f64; 2], qd: &[f64]| -> SeenFd {
            let q: Vec<f64> = q_a.iter().zip(&qd_a).map(|(q, v)| q + s * v).collect();
            let meas = Measured { q: &q, qd, base_q: &base, base_qd: &[0.0; 2] };
            let q_r: Vec<f64> = q[3..10].to_vec();
            let r = Reference { q_r: &q_r, qd_r: &[0.0; 7], qdd_r: &[0.0; 7] };
            ctl.tick(0.0, &meas, &r).unwrap();
            SEEN_FD.lock().unwrap().take().expect("the probe ran")
        };
        let (P, H, c) = at(0.0, [0.0; 2], &qd_a);
        let (P_p, H_p, _) = at(h, [0.0; 2], &qd_a);
        let (P_m, H_m, _) = at(-h, [0.0; 2], &qd_a);
        let Pdot = (&P_p - &P_m) / (2.0 * h);
        let Hdot = (&H_p - &H_m) / (2.0 * h);
        let H_bc = DMatrix::from_fn(nb, c_idx.len(), |i, j| H[(i, nb + c_idx[j])]);
        let Hdot_bc = DMatrix::from_fn(nb, c_idx.len(), |i, j| Hdot[(i, nb + c_idx[j])]);
        let v = DVector::from_fn(c_idx.len(), |j, _| (0.7 * j as f64 + 1.0).sin());
        // 1. The range part of Ṗ_W v.
        let lhs = &H_bc * &Pdot * &v;
        let rhs = -(&Hdot_bc * &P * &v);
        let range_residual = (&lhs - &rhs).amax() / rhs.amax();
        // The null-space part (what the doc says is not cancelled) is not zero:
        // the test exercises a moving projector.
        let moving = (&P * &Pdot * &v).amax();
        // 2. c_b against Ḣ_ba q̇_a − ∂T/∂ξ, ∂T/∂ξ_i = ½ q̇ᵀ ∂H/∂ξ_i q̇ (FD over ξ).
        let qd = DVector::from_vec(qd_a.clone());
        let mut worst_lagrange: f64 = 0.0;
        let mut dT_dxi = [0.0; 2];
        for i in 0..nb {
            let mut e = [0.0; 2];
            e[i] = h;
            let (_, H_xp, _) = at(0.0, e, &qd_a);
            e[i] = -h;
            let (_, H_xm, _) = at(0.0, e, &qd_a);
            let dH = (&H_xp - &H_xm) / (2.0 * h);
            let dH_aa = dH.view((nb, nb), (na, na));
            dT_dxi[i] = 0.5 * qd.dot(&(dH_aa * &qd));
            let hdot_ba: f64 = (0..na).map(|k| Hdot[(i, nb + k)] * qd_a[k]).sum();
            worst_lagrange = worst_lagrange.max((c[i] - (hdot_ba - dT_dxi[i])).abs() / c[i].abs().max(1e-3));
        }
        println!(
            "W = {}: |H_bc Ṗ v + Ḣ_bc P v| / |Ḣ_bc P v| = {range_residual:.1e} (|Ḣ_bc P v| = {:.3}), |P Ṗ v| = {moving:.3}, \
             |c_b| {:.3} Nm, c_b vs Ḣ_ba q̇_a − ∂T/∂ξ: {worst_lagrange:.1e}, ∂T/∂ξ = [{:.2e}, {:.2e}] Nm",
            if inertia { "H_cc" } else { "I" },
            rhs.amax(),
            c.rows(0, nb).amax(),
            dT_dxi[0],
            dT_dxi[1]
        );
        // Central differences at h = 1e-5: truncation ~h² and rounding
        // ~1e-16/h ≈ 1e-11. Measured: range residual 4.8e-10 (W = I) and
        // 1.4e-10 (W = H_cc), Lagrange residual 1.9e-11; bound 1e-8, ~20× above.
        assert!(rhs.amax() > 1e-3, "Ḣ_bc P v ≈ 0: the identity is not exercised");
        assert!(range_residual < 1e-8, "H_bc Ṗ_W v ≠ −Ḣ_bc P_W v: {range_residual:e}");
        assert!(moving > 1e-3, "P_W does not move along q̇: the test does not exercise Ṗ_W");
        assert!(worst_lagrange < 1e-8, "c_b ≠ Ḣ_ba q̇_a − ∂T/∂ξ: {worst_lagrange:e}");
        // The held base does not enter T (measured exactly 0).
        assert!(dT_dxi.iter().all(|x| x.abs() < 1e-8), "∂T/∂ξ = {dT_dxi:?} ≠ 0");
        // c_b is not zero: the identity of step 2 is exercised.
        assert!(c.rows(0, nb).amax() > 1e-2, "c_b ≈ 0 ({:e}): step 2 not exercised", c.rows(0, nb).amax());
    }
}
