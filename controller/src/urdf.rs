//! URDF → kinematic tree: one body per moving joint, fixed and locked joints
//! merged into their parent body, depth-first numbering in file order, base
//! coordinates declared in the variant inserted above the root.
//!
//! Every independent problem is collected: all structural errors (duplicate
//! names, unknown links, loops, roots) at once; then all joint and inertia
//! errors at once. Inertias are judged per moving body after merging
//! (`inertia_check.rs`).
#![allow(non_snake_case)]

use std::collections::{BTreeMap, HashMap, HashSet};

use nalgebra::{Matrix3, Vector3};

use crate::error::{hint_suffix, ModelError};
use crate::inertia_check::{self, Accepted, CheckedLink};
use crate::lock::LockedJoint;
use crate::model::{rpy_to_matrix, unit_axis, Body, Frame, JointLimit, JointType, ModelOverrides, Tree};
use crate::spatial::{SpatialInertia, Transform};
use crate::urdf_source::UrdfSource;
use crate::virtual_base::{self, DeclaredBase};

/// What the tree builder reads.
pub(crate) struct TreeInput<'a> {
    pub robot: &'a urdf_rs::Robot,
    pub src: &'a UrdfSource,
    pub overrides: &'a ModelOverrides,
    pub locked: &'a BTreeMap<String, LockedJoint>,
    pub declared: &'a [DeclaredBase],
    /// The variant's `repair_inertia` patterns: links whose repairs are kept whatever their size.
    pub repair: &'a [String],
}

/// A link's spatial inertia after the overrides (scales, unmodelled, payloads).
pub(crate) fn apply_overrides(link: &str, inertia: SpatialInertia, ov: &ModelOverrides) -> SpatialInertia {
    let mut scale = ov.mass_scale.unwrap_or(1.0);
    if let Some(s) = ov.link_mass_scale.get(link) {
        scale *= s;
    }
    if ov.unmodelled.iter().any(|u| u == link) {
        scale = 0.0;
    }
    let mut inertia = SpatialInertia { m: inertia.m * scale, h: inertia.h * scale, I: inertia.I * scale };
    for p in ov.payloads.iter().filter(|p| p.link == link) {
        let Ic = Matrix3::from_diagonal(&Vector3::from(p.inertia));
        inertia += SpatialInertia::from_com(p.mass, &Vector3::from(p.com), &Ic);
    }
    inertia
}

/// Duplicates, unknown links, loops and the single root; every error at once.
fn check_structure(robot: &urdf_rs::Robot, src: &UrdfSource) -> Result<String, Vec<ModelError>> {
    let mut errors = Vec::new();
    let link_names: HashSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    let mut reported = HashSet::new();
    for l in &robot.links {
        for at in src.link_duplicates(&l.name) {
            if reported.insert(("link", l.name.as_str())) {
                let first = src.link(&l.name);
                errors.push(ModelError::Link {
                    at,
                    link: l.name.clone(),
                    message: format!("defined more than once (first at line {})", first.line.unwrap_or(0)),
                });
            }
        }
    }
    let mut parent_of: HashMap<&str, &str> = HashMap::new();
    for j in &robot.joints {
        for at in src.joint_duplicates(&j.name) {
            if reported.insert(("joint", j.name.as_str())) {
                let first = src.joint(&j.name);
                errors.push(ModelError::Joint {
                    at,
                    joint: j.name.clone(),
                    message: format!("defined more than once (first at line {})", first.line.unwrap_or(0)),
                });
            }
        }
        for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !link_names.contains(l.as_str()) {
                errors.push(ModelError::UnknownLink {
                    at: src.joint_child(&j.name, role),
                    field: format!("joint `{}` <{role}>", j.name),
                    link: l.clone(),
                    hint: hint_suffix(l, robot.links.iter().map(|l| l.name.as_str())),
                });
            }
        }
        if let Some(first) = parent_of.insert(j.child.link.as_str(), j.name.as_str()) {
            if first != j.name {
                errors.push(ModelError::Loop { at: src.joint_child(&j.name, "child"), link: j.child.link.clone() });
            }
        }
    }
    if robot.links.is_empty() {
        return Err(vec![ModelError::UrdfParse { at: src.robot(), message: "<robot> has no <link>".into() }]);
    }
    let roots: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).filter(|l| !parent_of.contains_key(l)).collect();
    if roots.len() != 1 && errors.is_empty() {
        let at = roots.get(1).map(|r| src.link(r)).unwrap_or_else(|| src.robot());
        errors.push(ModelError::Roots { at, count: roots.len(), roots: roots.join(", ") });
    }
    if errors.is_empty() {
        Ok(roots[0].to_string())
    } else {
        Err(errors)
    }
}

/// The joint type of the model, None for a fixed (or locked) joint; errors on unsupported types.
fn joint_type(j: &urdf_rs::Joint, locked: bool) -> Result<Option<JointType>, String> {
    match j.joint_type {
        _ if locked => Ok(None),
        urdf_rs::JointType::Fixed => Ok(None),
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Ok(Some(JointType::Revolute)),
        urdf_rs::JointType::Prismatic => Ok(Some(JointType::Prismatic)),
        ref other => Err(format!(
            "joint type {other:?} is not supported; lock it (`lock = [\"{}\"]`, held at its zero pose), and for a \
             floating base declare the base coordinates in the variant ([[base]] with `type` and `axis`)",
            j.name
        )),
    }
}

struct Builder<'a> {
    input: &'a TreeInput<'a>,
    links: Vec<Option<CheckedLink>>,
    link_idx: HashMap<&'a str, usize>,
    tree: Tree,
    /// The body each link ends up in (None: fixed to the world).
    link_body: Vec<Option<usize>>,
    errors: Vec<ModelError>,
}

impl<'a> Builder<'a> {
    fn inertia_of(&self, link: usize) -> SpatialInertia {
        let base = self.links[link].as_ref().map(|c| c.inertia).unwrap_or_default();
        apply_overrides(&self.input.robot.links[link].name, base, self.input.overrides)
    }

    /// The transform of a locked joint at its value (identity for unsupported types).
    fn locked_motion(&mut self, j: &urdf_rs::Joint, value: f64) -> Transform {
        match j.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic => {
                let Some(axis) = self.axis(j) else { return Transform::identity() };
                if j.joint_type == urdf_rs::JointType::Prismatic {
                    Transform::translation(axis.into_inner() * value)
                } else {
                    Transform::rotation(&axis, value)
                }
            }
            _ => Transform::identity(),
        }
    }

    fn axis(&mut self, j: &urdf_rs::Joint) -> Option<nalgebra::Unit<Vector3<f64>>> {
        let axis = unit_axis(*j.axis.xyz);
        if axis.is_none() {
            self.errors.push(ModelError::Joint {
                at: self.input.src.joint_child(&j.name, "axis"),
                joint: j.name.clone(),
                message: format!("axis {:?} is not a non-zero finite vector", *j.axis.xyz),
            });
        }
        axis
    }

    /// Add joint `ji` (child of a link in `body`, `X_bl` from that body to the
    /// parent link); returns the child link's body and the transform to it.
    fn add_joint(&mut self, ji: usize, body: Option<usize>, X_bl: Transform) -> (Option<usize>, Transform) {
        let robot = self.input.robot;
        let j = &robot.joints[ji];
        let X_lj = Transform::from_pose(&rpy_to_matrix(*j.origin.rpy), &Vector3::from(*j.origin.xyz));
        let X_bj = X_lj.compose(&X_bl);
        let child = j.child.link.as_str();
        let ci = self.link_idx[child];
        let child_inertia = self.inertia_of(ci);
        let locked = self.input.locked.get(&j.name);
        let jt = match joint_type(j, locked.is_some()) {
            Ok(t) => t,
            Err(message) => {
                self.errors.push(ModelError::Joint {
                    at: self.input.src.joint(&j.name),
                    joint: j.name.clone(),
                    message,
                });
                None
            }
        };
        let Some(joint_type) = jt else {
            // Fixed or locked: merge the child into the current body (a link
            // welded to the world has no dynamics).
            let X_child = match locked {
                Some(l) => self.locked_motion(j, l.value).compose(&X_bj),
                None => X_bj,
            };
            if let Some(b) = body {
                self.tree.bodies[b].inertia += child_inertia.transform_to_parent(&X_child);
            }
            self.tree.frames.push(Frame { link: child.to_string(), body, X_body: X_child });
            self.link_body[ci] = body;
            return (body, X_child);
        };
        let axis = self.axis(j).map(|a| a.into_inner()).unwrap_or_else(Vector3::x);
        let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        if lower > upper {
            self.errors.push(ModelError::Joint {
                at: self.input.src.joint_child(&j.name, "limit"),
                joint: j.name.clone(),
                message: format!("lower limit {lower} > upper limit {upper}"),
            });
        }
        let index = self.tree.bodies.len();
        self.tree.bodies.push(Body {
            link: child.to_string(),
            joint: j.name.clone(),
            parent: body,
            joint_type,
            axis,
            X_tree: X_bj,
            inertia: child_inertia,
            limit: JointLimit { lower, upper, effort: j.limit.effort, velocity: j.limit.velocity },
        });
        self.tree.frames.push(Frame { link: child.to_string(), body: Some(index), X_body: Transform::identity() });
        self.link_body[ci] = Some(index);
        (Some(index), Transform::identity())
    }

    /// The virtual base bodies and the root link on the last of them.
    fn add_root(&mut self, root: &str) -> (Option<usize>, Transform) {
        let (bodies, frames, X_root) = virtual_base::virtual_bodies(self.input.declared);
        for (mut b, f) in bodies.into_iter().zip(frames) {
            b.inertia = apply_overrides(&b.link, b.inertia, self.input.overrides);
            self.tree.bodies.push(b);
            self.tree.frames.push(f);
        }
        let ri = self.link_idx[root];
        let body = self.tree.bodies.len().checked_sub(1);
        let X_body = if body.is_some() { X_root } else { Transform::identity() };
        if let Some(b) = body {
            let root_inertia = self.inertia_of(ri).transform_to_parent(&X_body);
            self.tree.bodies[b].inertia += root_inertia;
        }
        self.tree.frames.push(Frame { link: root.to_string(), body, X_body });
        self.link_body[ri] = body;
        (body, X_body)
    }

    /// Depth-first preorder over joints with an explicit stack of (joint, body
    /// of its parent link, X from that body to the parent link); a link's
    /// child joints are visited in file order. Returns the number of links reached.
    fn walk(&mut self, root: &str) -> usize {
        let robot = self.input.robot;
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (k, j) in robot.joints.iter().enumerate() {
            children.entry(j.parent.link.as_str()).or_default().push(k);
        }
        let (root_body, X_root) = self.add_root(root);
        let mut stack: Vec<(usize, Option<usize>, Transform)> =
            children.get(root).into_iter().flatten().rev().map(|&k| (k, root_body, X_root)).collect();
        let mut visited = 1usize;
        while let Some((ji, body, X_bl)) = stack.pop() {
            visited += 1;
            let (child_body, X_child) = self.add_joint(ji, body, X_bl);
            let child = robot.joints[ji].child.link.as_str();
            for &k in children.get(child).into_iter().flatten().rev() {
                stack.push((k, child_body, X_child));
            }
        }
        visited
    }

    /// Per repaired link: kept with a warning (welded to the world, round-off
    /// of its body, or asked for by `repair_inertia`) or an error; then per
    /// moving body: a positive mass and inertia (bodies with a link already
    /// in error are skipped, its own error says why).
    fn check_inertias(&mut self) {
        let robot = self.input.robot;
        let mut failed: HashSet<&str> =
            (robot.links.iter().zip(&self.links)).filter(|(_, c)| c.is_none()).map(|(l, _)| l.name.as_str()).collect();
        for (li, checked) in self.links.iter().enumerate() {
            let Some(r) = checked.as_ref().and_then(|c| c.repair.clone()) else { continue };
            let name = &robot.links[li].name;
            let at = self.input.src.link_child(name, "inertia");
            let Some(b) = self.link_body[li] else {
                self.tree.warnings.push(inertia_check::repair_warning(&at, name, &r, Accepted::Welded));
                continue;
            };
            let (scale, body) =
                (inertia_check::largest_moment(&self.tree.bodies[b].inertia), &self.tree.bodies[b].link);
            let asked = self.input.repair.iter().find(|p| crate::lock::glob_match(p, name));
            let why = if r.size <= inertia_check::ROUNDOFF * scale {
                Accepted::RoundOff { scale, body }
            } else if let Some(pattern) = asked {
                Accepted::Asked { pattern, scale, body }
            } else {
                self.errors.push(inertia_check::repair_error(at, name, &r, scale, body));
                failed.insert(name.as_str());
                continue;
            };
            self.tree.warnings.push(inertia_check::repair_warning(&at, name, &r, why));
        }
        for (i, b) in self.tree.bodies.iter().enumerate() {
            let links: Vec<&str> =
                self.tree.frames.iter().filter(|f| f.body == Some(i)).map(|f| f.link.as_str()).collect();
            if links.iter().any(|l| failed.contains(l)) {
                continue;
            }
            if let Some(what) = inertia_check::check_body(&b.inertia) {
                let root = &self.tree.root_link;
                let (at, hint) = if self.input.declared.iter().any(|d| d.joint == b.joint) {
                    (
                        self.input.src.link(root),
                        format!(
                            "a declared base coordinate moves the URDF root `{root}` and what is fixed to it, which \
                             must have a positive mass and inertia (is `{root}` a massless world or footprint link? \
                             then its child joint is the robot's base: lock it or make it the base)"
                        ),
                    )
                } else {
                    (
                        self.input.src.joint(&b.joint),
                        "the plants need a positive mass and a positive definite inertia per moving body (give one \
                         of these links an inertia, or lock the joint)"
                            .to_string(),
                    )
                };
                self.errors.push(ModelError::BodyInertia {
                    at,
                    joint: b.joint.clone(),
                    links: links.iter().map(|l| format!("`{l}`")).collect::<Vec<_>>().join(", "),
                    message: format!("{what}; {hint}"),
                });
            }
        }
    }
}

/// Build the tree. Structural errors are returned together; then joint and
/// inertia errors together.
pub(crate) fn build_tree(input: &TreeInput<'_>) -> Result<Tree, Vec<ModelError>> {
    let robot = input.robot;
    let root = check_structure(robot, input.src)?;
    let mut errors = Vec::new();
    let links: Vec<Option<CheckedLink>> = robot
        .links
        .iter()
        .map(|l| match inertia_check::check_link(input.src.link_child(&l.name, "inertial"), l) {
            Ok(c) => Some(c),
            Err(e) => {
                errors.push(e);
                None
            }
        })
        .collect();
    let mut b = Builder {
        input,
        links,
        link_idx: robot.links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect(),
        tree: Tree {
            root_link: root.clone(),
            bodies: Vec::new(),
            frames: Vec::new(),
            warnings: input.src.warnings().to_vec(),
        },
        link_body: vec![None; robot.links.len()],
        errors,
    };
    let visited = b.walk(&root);
    if visited != robot.links.len() {
        b.errors.push(ModelError::Roots {
            at: input.src.robot(),
            count: 1,
            roots: format!("{root} (some links are unreachable from it)"),
        });
    }
    b.check_inertias();
    if b.errors.is_empty() {
        Ok(b.tree)
    } else {
        Err(b.errors)
    }
}
