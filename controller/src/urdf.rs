//! URDF → kinematic tree: one body per moving joint, fixed joints merged into
//! their parent body, depth-first numbering in file order.
#![allow(non_snake_case)]

use std::collections::{HashMap, HashSet};
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::error::{hint_suffix, ModelError};
use crate::model::{check_inertia, rpy_to_matrix, unit_axis, Body, Frame, JointLimit, JointType, ModelOverrides, Tree};
use crate::spatial::{SpatialInertia, Transform};

/// A link's spatial inertia in its own frame, after overrides; errors on invalid inertias.
fn link_inertia(file: &Path, link: &urdf_rs::Link, ov: &ModelOverrides) -> Result<SpatialInertia, ModelError> {
    let ine = &link.inertial;
    let m = ine.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(ModelError::Link {
            file: file.into(),
            link: link.name.clone(),
            message: format!("mass must be finite and >= 0, found {m}"),
        });
    }
    let i = &ine.inertia;
    let I = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let mut inertia = if m == 0.0 && I.norm() == 0.0 {
        SpatialInertia::zero()
    } else {
        check_inertia(file, &link.name, &I)?;
        if m == 0.0 {
            return Err(ModelError::Link {
                file: file.into(),
                link: link.name.clone(),
                message: "zero mass with a non-zero inertia".into(),
            });
        }
        let R = rpy_to_matrix(*ine.origin.rpy);
        let c = Vector3::from(*ine.origin.xyz);
        SpatialInertia::from_com(m, &c, &(R * I * R.transpose()))
    };
    let mut scale = ov.mass_scale.unwrap_or(1.0);
    if let Some(s) = ov.link_mass_scale.get(&link.name) {
        scale *= s;
    }
    if ov.unmodelled.iter().any(|u| u == &link.name) {
        scale = 0.0;
    }
    inertia = SpatialInertia { m: inertia.m * scale, h: inertia.h * scale, I: inertia.I * scale };
    for p in ov.payloads.iter().filter(|p| p.link == link.name) {
        let Ic = Matrix3::from_diagonal(&Vector3::from(p.inertia));
        inertia += SpatialInertia::from_com(p.mass, &Vector3::from(p.com), &Ic);
    }
    Ok(inertia)
}

fn check_override_links(file: &Path, robot: &urdf_rs::Robot, ov: &ModelOverrides) -> Result<(), ModelError> {
    let names = || robot.links.iter().map(|l| l.name.as_str());
    let known: HashSet<&str> = names().collect();
    let check = |field: &str, link: &str| {
        if known.contains(link) {
            Ok(())
        } else {
            Err(ModelError::UnknownLink {
                file: file.into(),
                field: field.into(),
                link: link.into(),
                hint: hint_suffix(link, names()),
            })
        }
    };
    for l in ov.link_mass_scale.keys() {
        check("link_mass_scale", l)?;
    }
    for l in &ov.unmodelled {
        check("unmodelled", l)?;
    }
    for p in &ov.payloads {
        check("payloads.link", &p.link)?;
        if !(p.mass.is_finite() && p.mass > 0.0) {
            return Err(ModelError::Variant {
                file: file.into(),
                field: "payloads.mass".into(),
                message: format!("expected a mass > 0, found {}", p.mass),
            });
        }
    }
    Ok(())
}

pub(crate) fn build_tree(robot: &urdf_rs::Robot, file: &Path, ov: &ModelOverrides) -> Result<Tree, ModelError> {
    check_override_links(file, robot, ov)?;
    let link_idx: HashMap<&str, usize> = robot.links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();
    if link_idx.len() != robot.links.len() {
        let mut seen = HashSet::new();
        let dup =
            robot.links.iter().find(|l| !seen.insert(l.name.as_str())).map(|l| l.name.clone()).unwrap_or_default();
        return Err(ModelError::Link { file: file.into(), link: dup, message: "defined more than once".into() });
    }
    let mut seen_joint = HashSet::new();
    let mut parent_of: HashMap<&str, usize> = HashMap::new();
    for (ji, j) in robot.joints.iter().enumerate() {
        if !seen_joint.insert(j.name.as_str()) {
            return Err(ModelError::Joint {
                file: file.into(),
                joint: j.name.clone(),
                message: "defined more than once".into(),
            });
        }
        for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !link_idx.contains_key(l.as_str()) {
                return Err(ModelError::UnknownLink {
                    file: file.into(),
                    field: format!("joint `{}` {role}", j.name),
                    link: l.clone(),
                    hint: hint_suffix(l, robot.links.iter().map(|l| l.name.as_str())),
                });
            }
        }
        if parent_of.insert(j.child.link.as_str(), ji).is_some() {
            return Err(ModelError::Loop { file: file.into(), link: j.child.link.clone() });
        }
    }
    let roots: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).filter(|l| !parent_of.contains_key(l)).collect();
    if roots.len() != 1 {
        return Err(ModelError::Roots { file: file.into(), count: roots.len(), roots: roots.join(", ") });
    }
    let root = roots[0];

    let mut tree = Tree { root_link: root.to_string(), bodies: Vec::new(), frames: Vec::new(), mimics: Vec::new() };
    tree.frames.push(Frame { link: root.to_string(), body: None, X_body: Transform::identity() });
    // Depth-first preorder over joints with an explicit stack of
    // (joint, body of its parent link, X from that body to the parent link);
    // a link's child joints are visited in file order.
    let child_joints = |link: &str| -> Vec<usize> {
        (0..robot.joints.len()).filter(|&k| robot.joints[k].parent.link == link).collect()
    };
    let mut stack: Vec<(usize, Option<usize>, Transform)> =
        child_joints(root).into_iter().rev().map(|k| (k, None, Transform::identity())).collect();
    let mut visited = 1usize;
    while let Some((ji, body, X_bl)) = stack.pop() {
        visited += 1;
        let j = &robot.joints[ji];
        let X_lj = Transform::from_pose(&rpy_to_matrix(*j.origin.rpy), &Vector3::from(*j.origin.xyz));
        let X_bj = X_lj.compose(&X_bl);
        let child = j.child.link.as_str();
        let child_inertia = link_inertia(file, &robot.links[link_idx[child]], ov)?;
        let jt = match j.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointType::Revolute),
            urdf_rs::JointType::Prismatic => Some(JointType::Prismatic),
            ref other => {
                return Err(ModelError::Joint {
                    file: file.into(),
                    joint: j.name.clone(),
                    message: format!("joint type {other:?} is not supported; use a chain of revolute/prismatic joints"),
                })
            }
        };
        let (child_body, X_child) = match jt {
            None => {
                // Merge the fixed child into the current body (a link welded to
                // the world has no dynamics).
                if let Some(b) = body {
                    tree.bodies[b].inertia += child_inertia.transform_to_parent(&X_bj);
                }
                tree.frames.push(Frame { link: child.to_string(), body, X_body: X_bj });
                (body, X_bj)
            }
            Some(joint_type) => {
                let axis = unit_axis(*j.axis.xyz).ok_or_else(|| ModelError::Joint {
                    file: file.into(),
                    joint: j.name.clone(),
                    message: format!("axis {:?} is not a non-zero finite vector", *j.axis.xyz),
                })?;
                let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (j.limit.lower, j.limit.upper)
                };
                if lower > upper {
                    return Err(ModelError::Joint {
                        file: file.into(),
                        joint: j.name.clone(),
                        message: format!("lower limit {lower} > upper limit {upper}"),
                    });
                }
                let index = tree.bodies.len();
                tree.bodies.push(Body {
                    link: child.to_string(),
                    joint: j.name.clone(),
                    parent: body,
                    joint_type,
                    axis: axis.into_inner(),
                    X_tree: X_bj,
                    inertia: child_inertia,
                    limit: JointLimit { lower, upper, effort: j.limit.effort, velocity: j.limit.velocity },
                });
                if let Some(m) = &j.mimic {
                    tree.mimics.push((
                        j.name.clone(),
                        m.joint.clone(),
                        m.multiplier.unwrap_or(1.0),
                        m.offset.unwrap_or(0.0),
                    ));
                }
                tree.frames.push(Frame { link: child.to_string(), body: Some(index), X_body: Transform::identity() });
                (Some(index), Transform::identity())
            }
        };
        for k in child_joints(child).into_iter().rev() {
            stack.push((k, child_body, X_child));
        }
    }
    if visited != robot.links.len() {
        return Err(ModelError::Roots {
            file: file.into(),
            count: 1,
            roots: format!("{root} (some links are unreachable from it)"),
        });
    }
    Ok(tree)
}
