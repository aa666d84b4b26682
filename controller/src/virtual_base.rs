//! Base coordinates declared in the variant: joints that are not in the URDF,
//! inserted above its root link so a robot goes on a spring base or a
//! free-floating base without editing the URDF.
//!
//! A `[[base]]` entry whose `joint` is not a URDF joint declares one by
//! `type` (`revolute` or `prismatic`), `axis` and `pivot` (a point on the
//! axis), both in the URDF root link's frame. The declared entries come
//! first, root-most first; any `[[base]]` entries naming URDF joints follow
//! (they must be the URDF's first joints, as before).
//!
//! The loader builds a chain of virtual bodies, one per declared joint:
//! body k's frame is at `pivot_k` with the root link's orientation (so its
//! axis is the declared axis), its parent is body k − 1 (the world for
//! k = 0), and the last one carries the URDF root link, whose frame sits at
//! `−pivot` in it. The world frame is the root link's frame at q = 0, as for
//! a URDF without base joints. Each virtual body is also a frame named
//! `<joint>_link`.
//!
//! **Masses.** The last virtual body carries the URDF root link's inertia
//! with everything fixed to it (the root is what the base moves), so a
//! 2-coordinate spring base adds nothing the robot does not have. Every
//! other virtual body is a filler of [`FILLER_MASS`] kg with [`FILLER_INERTIA`]
//! kg·m² about each axis at its pivot: the plants need a positive mass and
//! inertia per body (rapier builds one rigid body per joint). These are the
//! values of ETS-VII's explicit float links (`models/ets7.urdf`), which both
//! plants already simulate; against any robot's mass and inertia they change
//! H by ~1e-6 relative or less, and both the controller and the plant see
//! the same filler, so it is no model mismatch.

#![allow(non_snake_case)]

use nalgebra::{Matrix3, Unit, Vector3};

use crate::error::{hint_suffix, ModelError};
use crate::model::{Body, Frame, JointLimit, JointType};
use crate::spatial::{SpatialInertia, Transform};
use crate::variant::{BaseJointType, VariantFile};
use crate::variant_source::VariantSource;

/// Mass of each intermediate virtual body, kg.
pub const FILLER_MASS: f64 = 1e-6;
/// Principal moment of each intermediate virtual body about each axis, kg·m².
pub const FILLER_INERTIA: f64 = 1e-9;

/// A base joint declared in the variant.
#[derive(Clone, Debug)]
pub(crate) struct DeclaredBase {
    pub joint: String,
    pub link: String,
    pub joint_type: JointType,
    pub axis: Unit<Vector3<f64>>,
    pub pivot: Vector3<f64>,
}

/// Which `[[base]]` entries are declared (with their joints), checked.
pub(crate) fn declared(
    variant: &VariantFile,
    urdf_joints: &[&str],
    urdf_links: &[&str],
    vsrc: &VariantSource,
    errors: &mut Vec<ModelError>,
) -> Vec<DeclaredBase> {
    let mut out = Vec::new();
    let mut seen_urdf_entry = false;
    for (k, b) in variant.base.iter().enumerate() {
        let field = |f: &str| format!("base[{k}].{f}");
        let err =
            |f: &str, message: String| ModelError::Variant { at: vsrc.locate(&field(f)), field: field(f), message };
        let has_decl = b.joint_type.is_some() || b.axis.is_some() || b.pivot.is_some();
        if urdf_joints.contains(&b.joint.as_str()) {
            seen_urdf_entry = true;
            if has_decl {
                errors.push(err(
                    "joint",
                    format!(
                        "`{}` is a URDF joint; `type`, `axis` and `pivot` declare base coordinates that are not in the URDF",
                        b.joint
                    ),
                ));
            }
            continue;
        }
        let (Some(t), Some(a)) = (b.joint_type, b.axis) else {
            if has_decl {
                errors.push(err(
                    if b.joint_type.is_none() { "type" } else { "axis" },
                    format!(
                        "declared base coordinate `{}` needs both `type` and `axis`{}",
                        b.joint,
                        hint_suffix(&b.joint, urdf_joints.iter().copied())
                    ),
                ));
            } else {
                errors.push(ModelError::UnknownJoint {
                    at: vsrc.locate(&field("joint")),
                    field: field("joint"),
                    joint: b.joint.clone(),
                    hint: format!(
                        "{}; to declare a base coordinate that is not in the URDF, give `type` and `axis`",
                        hint_suffix(&b.joint, urdf_joints.iter().copied())
                    ),
                });
            }
            // A placeholder keeps the later entries' indices (the errors stop the load).
            out.push(DeclaredBase {
                joint: b.joint.clone(),
                link: format!("{}_link", b.joint),
                joint_type: JointType::Revolute,
                axis: Unit::new_unchecked(Vector3::x()),
                pivot: Vector3::zeros(),
            });
            continue;
        };
        if seen_urdf_entry {
            errors.push(err(
                "joint",
                format!(
                    "declared base coordinate `{}` follows a URDF base joint; declared ones sit above the URDF root, so list them first",
                    b.joint
                ),
            ));
        }
        let axis = match crate::model::unit_axis(a) {
            Some(u) => u,
            None => {
                errors.push(err("axis", format!("axis {a:?} is not a non-zero finite vector")));
                Unit::new_unchecked(Vector3::x())
            }
        };
        let pivot = Vector3::from(b.pivot.unwrap_or([0.0; 3]));
        if !pivot.iter().all(|x| crate::error::in_range(*x)) {
            let m = crate::error::MAX_MAGNITUDE;
            errors.push(err(
                "pivot",
                format!("pivot {:?} is not finite (or beyond ±{m:e} m)", b.pivot.unwrap_or([0.0; 3])),
            ));
        }
        let link = format!("{}_link", b.joint);
        if urdf_links.contains(&link.as_str()) {
            errors.push(err(
                "joint",
                format!("its virtual link would be named `{link}`, which the URDF already has; rename the base joint"),
            ));
        }
        if out.iter().any(|d: &DeclaredBase| d.joint == b.joint) {
            errors.push(err("joint", format!("base coordinate `{}` is declared twice", b.joint)));
        }
        let joint_type = match t {
            BaseJointType::Revolute => JointType::Revolute,
            BaseJointType::Prismatic => JointType::Prismatic,
        };
        out.push(DeclaredBase { joint: b.joint.clone(), link, joint_type, axis, pivot });
    }
    out
}

/// The virtual bodies and their frames, root-most first, and the transform
/// from the last body's frame to the URDF root link's (identity if none).
pub(crate) fn virtual_bodies(declared: &[DeclaredBase]) -> (Vec<Body>, Vec<Frame>, Transform) {
    let mut bodies = Vec::new();
    let mut frames = Vec::new();
    let mut previous = Vector3::zeros();
    let n = declared.len();
    for (k, d) in declared.iter().enumerate() {
        let filler = if k + 1 < n {
            SpatialInertia::from_com(FILLER_MASS, &Vector3::zeros(), &(Matrix3::identity() * FILLER_INERTIA))
        } else {
            // The last one carries the URDF root link (merged by the tree builder).
            SpatialInertia::zero()
        };
        bodies.push(Body {
            link: d.link.clone(),
            joint: d.joint.clone(),
            parent: k.checked_sub(1),
            joint_type: d.joint_type,
            axis: d.axis.into_inner(),
            X_tree: Transform::translation(d.pivot - previous),
            inertia: filler,
            limit: JointLimit { lower: f64::NEG_INFINITY, upper: f64::INFINITY, effort: 0.0, velocity: f64::INFINITY },
        });
        frames.push(Frame { link: d.link.clone(), body: Some(k), X_body: Transform::identity() });
        previous = d.pivot;
    }
    (bodies, frames, Transform::translation(-previous))
}
