//! Can the compensating joints follow the driven motion without a reaction?
//! A check of the scenario before its modes run: the reactionless path of
//! the driven reference ([`rns_controller::reactionless_path`]) on the
//! controller's model, from the plant's start, and what it meets:
//!
//! - a singularity of H_bc: σ_min(Ĥ_Nc) below `controller.sigma_threshold`.
//!   Beyond it no bounded compensating motion nulls the base reaction, so a
//!   law that nulls it damps there and the base moves; the run's
//!   `hbc_sigma_min` signal shows it;
//! - a compensating joint beyond its URDF position limit, or faster than its
//!   URDF velocity limit (the plants enforce neither).
//!
//! It reads the minimum-norm path (W = I) and the velocity level: exact on a
//! free-floating base in zero gravity from rest (momentum is conserved),
//! the velocity-level counterpart of eq. (10) on a sprung base; `rns` with
//! the compensating reference tracked follows it within 7 mrad on both
//! (ETS-VII and planar2 on its spring: harness/tests/motion_check.rs). A scenario
//! with no compensating joints, no nulled rows or no driven motion has
//! nothing to check.

use rns_controller::control::config;
use rns_controller::model::JointType;
use rns_controller::reactionless_path::{self, PathEnd, PathInput, ReactionlessPath};
use rns_controller::reduced_coupling::CouplingStart;
use rns_controller::Partition;

use crate::fmt::sig4;
use crate::validate::Scenario;

/// The path of `sc`'s driven motion from `q0` (independent coordinates,
/// the plant's start), or None when there is nothing to check.
pub fn path(sc: &Scenario, q0: &[f64]) -> Option<ReactionlessPath> {
    checked(sc, q0).map(|(_, path)| path)
}

/// The partition and the path, or None when there is nothing to check.
fn checked(sc: &Scenario, q0: &[f64]) -> Option<(Partition, ReactionlessPath)> {
    let model = &sc.belief;
    let partition = config::validate(model, &sc.config).ok()?;
    let rows = config::nulled_rows(model, &sc.config);
    let (_, motion_end) = sc.trajectory.motion_window()?;
    if partition.c.is_empty() || rows.is_empty() {
        return None;
    }
    let trajectory = &sc.trajectory;
    let reference = |t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]| trajectory.eval(t, q, qd, qdd);
    let path = reactionless_path::integrate(&PathInput {
        from: CouplingStart { model, partition: &partition, rows: &rows, q0 },
        reference: &reference,
        t_end: motion_end.min(sc.ticks as f64 * sc.period),
        sigma_threshold: sc.config.sigma_threshold,
    });
    Some((partition, path))
}

/// What the path of `sc` from `q0` meets, one warning each.
pub fn warnings(sc: &Scenario, q0: &[f64]) -> Vec<String> {
    let Some((partition, path)) = checked(sc, q0) else { return Vec::new() };
    let model = &sc.belief;
    let names = model.independent_names();
    let last = path.samples.last().expect("a path has its start");
    let at = |s: &reactionless_path::PathSample| {
        let q: Vec<String> =
            partition.c.iter().zip(s.q_c.iter()).map(|(&i, x)| format!("{} {}", names[i], sig4(*x))).collect();
        q.join(", ")
    };
    let mut out = Vec::new();
    let path_is = "reactionless path (q̇_c = −H_bc⁺ H_br q̇_r from the start, on the controller's model)";
    let instant = |t: f64| if t == 0.0 { "the start".to_string() } else { format!("t = {} s", sig4(t)) };
    let when = |t: f64| format!("at {}", instant(t));
    match path.end {
        PathEnd::Completed => {}
        PathEnd::Singular => out.push(format!(
            "{path_is}: H_bc turns singular {} (σ_min {} < controller.sigma_threshold {}, at {}): beyond it no \
             bounded compensating motion nulls the base reaction, so a law that nulls it damps and the base moves \
             (see hbc_sigma_min)",
            when(last.t),
            sig4(last.sigma_min),
            sig4(sc.config.sigma_threshold),
            at(last),
        )),
        PathEnd::FreeSingular => {
            out.push(format!("{path_is}: H_FF of the free base coordinates turns singular {}", when(last.t)))
        }
        PathEnd::Stalled => out.push(format!(
            "{path_is}: stalls {} (its step fell below {:e} s, at {})",
            when(last.t),
            reactionless_path::MIN_STEP,
            at(last),
        )),
    }
    for (j, &i) in partition.c.iter().enumerate() {
        let body = &model.bodies[model.independent[i]];
        let (lim, unit) = (body.limit, if body.joint_type == JointType::Revolute { "rad" } else { "m" });
        let beyond = path.samples.iter().find(|s| s.q_c[j] < lim.lower || s.q_c[j] > lim.upper);
        if let Some(s) = beyond {
            let (which, bound) = if s.q_c[j] > lim.upper { ("upper", lim.upper) } else { ("lower", lim.lower) };
            out.push(format!(
                "{path_is}: takes `{}` beyond its {which} URDF position limit {} {unit} {}",
                names[i],
                sig4(bound),
                when(s.t)
            ));
        }
        let fast = lim.velocity.is_finite() && lim.velocity > 0.0;
        if let Some(s) = path.samples.iter().find(|s| fast && s.qd_c[j].abs() > lim.velocity) {
            let peak = path.samples.iter().map(|s| s.qd_c[j].abs()).fold(0.0, f64::max);
            out.push(format!(
                "{path_is}: needs `{}` faster than its URDF velocity limit {} {unit}/s from {} (up to {} {unit}/s)",
                names[i],
                sig4(lim.velocity),
                instant(s.t),
                sig4(peak)
            ));
        }
    }
    out
}
