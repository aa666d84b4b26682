//! Which URDF inertias the model accepts, which it repairs, which it rejects.
//!
//! What matters for the dynamics is the inertia of each *moving body* (a
//! moving joint's child link with every link fixed to it merged in), not
//! each link's on its own. So the checks are in two steps:
//!
//! 1. **Per link** (`check_link`): finite values, mass ≥ 0, and a physical
//!    tensor: principal moments ≥ 0 satisfying the triangle inequality
//!    `I_a + I_b ≥ I_c`. A *singular* tensor (a point mass: zero inertia
//!    with a positive mass; a thin rod) is physical and accepted here. A
//!    tensor that is not physical is marked for repair (`Flaw`): its
//!    negative principal moments are clamped to 0 and a triangle deficit
//!    `d = I_c − I_a − I_b` is closed by raising `I_a` and `I_b` by `d/2`
//!    each, in the tensor's own principal frame; an inertia on a massless
//!    link is dropped. Whether a repair is kept is decided once the link's
//!    body is known (`Accepted`): a link welded to the world is in no body
//!    (a warning: ignored); otherwise round-off of its body (below), or the
//!    variant's `repair_inertia` naming it, keeps it with a warning, and
//!    anything else is an error that says by how much and how to accept it.
//! 2. **Per moving body** (`check_body`), after merging: a positive mass
//!    and a positive definite rotational inertia about the body's centre of
//!    mass (smallest principal moment above [`SINGULAR`] times the largest),
//!    because both plants need it (rapier takes principal moments > 0 per
//!    body). So a 0.1 kg point-mass sensor link fixed to a palm is fine
//!    (Pinocchio and MuJoCo accept it too), while a point mass alone on a
//!    moving joint is an error. And a repair is kept, with a warning naming
//!    the link, only when its size (the largest change of a principal
//!    moment) is at most [`ROUNDOFF`] times the largest principal moment of
//!    the body the link ends up in; a larger one is an error.
//!
//! **Why [`ROUNDOFF`] = 1e-4, relative to the merged body.** CAD exports
//! mass properties with a fixed number of decimals (e.g. 1e-8 kg·m²), so a
//! tiny link's tensor can be mostly rounding: a real antenna link reads
//! eigenvalues (−3.5e-8, …, 9e-8) kg·m², negative by 40 % of its own largest
//! moment, yet it is rounding at the exported resolution, and it is bolted to
//! a head whose moments are ~1e-2 kg·m². Measured against the body it is
//! part of, such a repair changes the body's inertia by ≤ 1e-4 of its largest
//! moment, two orders below the ~1 % accuracy of CAD mass properties: the
//! repaired model is the URDF's within what the URDF can claim. A link that
//! is its own body is measured against itself, where 1e-4 still covers
//! five-digit rounding. Past that the tensor is wrong rather than rounded,
//! and the error says by how much.

#![allow(non_snake_case)]

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::error::{Location, ModelError};
use crate::spatial::SpatialInertia;

/// Largest repair (change of a principal moment) accepted as round-off,
/// relative to the largest principal moment of the body the link ends up in.
pub const ROUNDOFF: f64 = 1e-4;

/// A moving body's inertia about its CoM counts as singular when its smallest
/// principal moment is at most this times its largest.
pub const SINGULAR: f64 = 1e-9;

/// Below this times the largest moment a tensor is exactly physical (the
/// eigen-solver's own rounding, ~1e-16, with margin); the existing models'
/// triangle tolerance.
const EXACT: f64 = 1e-9;

/// A link's inertia after step 1.
#[derive(Clone, Debug)]
pub(crate) struct CheckedLink {
    /// Spatial inertia in the link frame (repaired if `repair` is set), before overrides.
    pub inertia: SpatialInertia,
    pub repair: Option<Repair>,
}

/// A not-quite-physical tensor and what it was repaired to (principal moments, ascending).
#[derive(Clone, Debug)]
pub(crate) struct Repair {
    pub moments: [f64; 3],
    pub repaired: [f64; 3],
    /// Largest change of a principal moment.
    pub size: f64,
    pub flaw: Flaw,
}

/// What was wrong with a repaired tensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Flaw {
    /// A negative principal moment, clamped to 0 (and the triangle closed).
    Negative,
    /// Principal moments violating the triangle inequality, closed.
    Triangle,
    /// An inertia on a link of zero mass, dropped (the link is a massless frame).
    Massless,
}

/// Why a repair is kept (a warning) rather than an error.
pub(crate) enum Accepted<'a> {
    /// Within [`ROUNDOFF`] of the largest principal moment `scale` of the body `body`.
    RoundOff { scale: f64, body: &'a str },
    /// The robot variant's `repair_inertia` entry `pattern` names the link.
    Asked { pattern: &'a str, scale: f64, body: &'a str },
    /// The link is welded to the world: its inertia is in no moving body.
    Welded,
}

/// Step 1 for one link.
pub(crate) fn check_link(at: Location, link: &urdf_rs::Link) -> Result<CheckedLink, ModelError> {
    let ine = &link.inertial;
    let m = ine.mass.value;
    let err = |message: String| ModelError::Link { at: at.clone(), link: link.name.clone(), message };
    if !(m.is_finite() && m >= 0.0) {
        return Err(err(format!("mass must be finite and >= 0, found {m}")));
    }
    let i = &ine.inertia;
    let I = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    if !I.iter().all(|x| x.is_finite()) {
        return Err(err("inertia has a non-finite component".into()));
    }
    if m == 0.0 {
        // A massless frame: an inertia without mass is dropped, as a repair
        // judged like the others (round-off of its body, asked, or welded).
        let repair = (I.norm() != 0.0).then(|| {
            let moments = principal_moments(&I);
            let size = moments.iter().fold(0.0, |a: f64, x| a.max(x.abs()));
            Repair { moments, repaired: [0.0; 3], size, flaw: Flaw::Massless }
        });
        return Ok(CheckedLink { inertia: SpatialInertia::zero(), repair });
    }
    let (I, repair) = physical(&I);
    let R = crate::model::rpy_to_matrix(*ine.origin.rpy);
    let c = Vector3::from(*ine.origin.xyz);
    Ok(CheckedLink { inertia: SpatialInertia::from_com(m, &c, &(R * I * R.transpose())), repair })
}

/// The tensor itself if physical, else its repair.
fn physical(I: &Matrix3<f64>) -> (Matrix3<f64>, Option<Repair>) {
    let eig = SymmetricEigen::new(*I);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let ev = order.map(|k| eig.eigenvalues[k]);
    let scale = ev[2].abs().max(ev[0].abs());
    let tol = EXACT * scale;
    let deficit = ev[2] - ev[0] - ev[1];
    if ev[0] >= -tol && deficit <= tol {
        return (*I, None);
    }
    let mut rep = ev.map(|e| e.max(0.0));
    let d = rep[2] - rep[0] - rep[1];
    if d > 0.0 {
        rep[0] += 0.5 * d;
        rep[1] += 0.5 * d;
    }
    let size = (0..3).map(|k| (rep[k] - ev[k]).abs()).fold(0.0, f64::max);
    let mut D = Matrix3::zeros();
    for (slot, &k) in order.iter().enumerate() {
        D[(k, k)] = rep[slot];
    }
    let V = eig.eigenvectors;
    let fixed = V * D * V.transpose();
    let fixed = 0.5 * (fixed + fixed.transpose());
    let flaw = if ev[0] < -tol { Flaw::Negative } else { Flaw::Triangle };
    (fixed, Some(Repair { moments: ev, repaired: rep, size, flaw }))
}

/// Principal moments (ascending) of a rotational inertia.
pub(crate) fn principal_moments(I: &Matrix3<f64>) -> [f64; 3] {
    let e = SymmetricEigen::new(0.5 * (I + I.transpose())).eigenvalues;
    let mut ev = [e[0], e[1], e[2]];
    ev.sort_by(f64::total_cmp);
    ev
}

/// The largest principal moment of a body about its CoM (0 when massless).
pub(crate) fn largest_moment(body: &SpatialInertia) -> f64 {
    if body.m.is_nan() || body.m <= 0.0 {
        return 0.0;
    }
    principal_moments(&body.inertia_about_com())[2]
}

/// Step 2 for one moving body: None if it is fine, else what is wrong.
pub(crate) fn check_body(body: &SpatialInertia) -> Option<String> {
    if !(body.m.is_finite() && body.m > 0.0) {
        return Some(format!("mass {}", body.m));
    }
    let ev = principal_moments(&body.inertia_about_com());
    let positive_definite = ev.iter().all(|x| x.is_finite()) && ev[0] > SINGULAR * ev[2];
    if !positive_definite {
        return Some(format!(
            "a singular inertia about its centre of mass (principal moments {} kg·m², mass {} kg)",
            moments(&ev),
            body.m
        ));
    }
    None
}

/// `(a, b, c)` with 3 significant digits.
pub(crate) fn moments(ev: &[f64; 3]) -> String {
    format!("({:.3e}, {:.3e}, {:.3e})", ev[0], ev[1], ev[2])
}

/// The error for a repair larger than [`ROUNDOFF`] allows, with the two ways out.
pub(crate) fn repair_error(at: Location, link: &str, r: &Repair, body_scale: f64, body: &str) -> ModelError {
    let detail = if body_scale > 0.0 {
        format!(
            "; {:.3e} kg·m² from physical, {:.2e} of the largest principal moment {body_scale:.3e} kg·m² of the body \
             it belongs to (`{body}`), more than round-off ({ROUNDOFF:e}): correct the URDF, or accept the repair \
             ({}) with `repair_inertia = [\"{link}\"]` in the robot variant",
            r.size,
            r.size / body_scale,
            repair_words(r),
        )
    } else {
        // Repaired, the body would have no rotational inertia: a repair is no way out.
        format!(
            "; {:.3e} kg·m² from physical, and the body it belongs to (`{body}`) has no other rotational inertia: \
             correct the URDF, or lock the joint that moves it",
            r.size
        )
    };
    match r.flaw {
        Flaw::Negative => ModelError::InertiaNotPositive { at, link: link.to_string(), eigenvalues: r.moments, detail },
        Flaw::Triangle => ModelError::InertiaTriangle { at, link: link.to_string(), moments: r.moments, detail },
        Flaw::Massless => ModelError::Link {
            at,
            link: link.to_string(),
            message: format!(
                "zero mass with a non-zero inertia (principal moments {} kg·m²){detail}",
                moments(&r.moments)
            ),
        },
    }
}

/// What a repair does, in words.
fn repair_words(r: &Repair) -> String {
    match r.flaw {
        Flaw::Massless => "the inertia dropped".into(),
        Flaw::Negative | Flaw::Triangle => format!("principal moments {}", moments(&r.repaired)),
    }
}

/// The warning for an accepted repair: what was wrong, what it became, and why it is kept.
pub(crate) fn repair_warning(at: &Location, link: &str, r: &Repair, why: Accepted<'_>) -> String {
    let what = match r.flaw {
        Flaw::Negative => "a negative principal moment",
        Flaw::Triangle => "principal moments violating the triangle inequality",
        Flaw::Massless => "zero mass but an inertia",
    };
    let head = format!("{at}: link `{link}`: inertia has {what} (principal moments {} kg·m²)", moments(&r.moments));
    let done = match r.flaw {
        Flaw::Massless => "dropped".to_string(),
        Flaw::Negative | Flaw::Triangle => format!("repaired to {}", moments(&r.repaired)),
    };
    let rel = |scale: f64| r.size / scale.max(f64::MIN_POSITIVE);
    match why {
        Accepted::RoundOff { scale, body } => format!(
            "{head}; {done} as round-off (a change of {:.2e} of the largest principal moment of body `{body}`, \
             within {ROUNDOFF:e})",
            rel(scale)
        ),
        Accepted::Asked { pattern, scale, body } => format!(
            "{head}; {done} as the variant's `repair_inertia` entry `{pattern}` asks (a change of {:.2e} of the \
             largest principal moment of body `{body}`)",
            rel(scale)
        ),
        Accepted::Welded => format!(
            "{head}; ignored: the link is welded to the world (no joint or base coordinate moves it), so its \
             inertia is in no moving body"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn physical_tensors_pass_unchanged() {
        let I = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.25, 0.03, -0.02, 0.03, 0.2);
        let (J, r) = physical(&I);
        assert!(r.is_none() && J == I);
        let point = Matrix3::zeros();
        assert!(physical(&point).1.is_none());
        let rod = Matrix3::from_diagonal(&Vector3::new(0.0, 1.0, 1.0));
        assert!(physical(&rod).1.is_none());
    }

    #[test]
    fn negative_moment_is_clamped_and_triangle_closed() {
        // Eigenvalues (-1e-3, 1, 1): clamping gives (0, 1, 1), triangle-valid.
        let I = Matrix3::from_diagonal(&Vector3::new(1.0, -1e-3, 1.0));
        let (J, r) = physical(&I);
        let r = r.unwrap();
        assert!(r.flaw == Flaw::Negative && (r.size - 1e-3).abs() < 1e-15);
        let ev = principal_moments(&J);
        assert!(ev[0].abs() < 1e-15 && (ev[2] - 1.0).abs() < 1e-15, "{ev:?}");
        // (0.1, 0.1, 0.3): deficit 0.1 closed by 0.05 each.
        let (J, r) = physical(&Matrix3::from_diagonal(&Vector3::new(0.1, 0.1, 0.3)));
        let r = r.unwrap();
        assert!(r.flaw == Flaw::Triangle && (r.size - 0.05).abs() < 1e-15);
        let ev = principal_moments(&J);
        assert!((ev[0] + ev[1] - ev[2]).abs() < 1e-15, "{ev:?}");
    }

    #[test]
    fn body_check_rejects_point_masses_and_rods() {
        let point = SpatialInertia::from_com(0.1, &Vector3::new(0.1, 0.0, 0.0), &Matrix3::zeros());
        assert!(check_body(&point).is_some());
        let rod =
            SpatialInertia::from_com(1.0, &Vector3::zeros(), &Matrix3::from_diagonal(&Vector3::new(0.0, 1.0, 1.0)));
        assert!(check_body(&rod).is_some());
        let mut palm = SpatialInertia::from_com(0.5, &Vector3::zeros(), &(Matrix3::identity() * 1e-4));
        assert!(check_body(&palm).is_none());
        palm += point;
        assert!(check_body(&palm).is_none());
        assert!(check_body(&SpatialInertia::zero()).is_some());
    }
}
