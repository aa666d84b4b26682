//! The immutable robot model in Featherstone form, built from a URDF and a
//! robot variant.
//!
//! **Joint order.** Bodies (one per moving joint) are numbered depth-first
//! from the root, visiting a link's child joints in the order they appear in
//! the URDF file. Full coordinates `q_full` follow that order; the base
//! coordinates must come first (they are the root-most joints). Independent
//! coordinates `q` are the full coordinates without the coupled (dependent)
//! joints, in the same order: `q_full = S·q + q_offset`.
//!
//! Fixed joints are merged into their parent body; every URDF link stays
//! available as a [`Frame`] for kinematics.
#![allow(non_snake_case)]

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, SymmetricEigen, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{hint_suffix, ModelError};
use crate::spatial::{SpatialInertia, Transform};
use crate::variant::{AngleUnit, CableSpec, VariantFile};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum JointType {
    Revolute,
    Prismatic,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimit {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

/// One moving joint and the rigid body it carries (with every link fixed to it).
#[derive(Clone, Debug)]
pub struct Body {
    /// The URDF link that defines this body's frame.
    pub link: String,
    pub joint: String,
    pub parent: Option<usize>,
    pub joint_type: JointType,
    /// Unit joint axis in the body frame.
    pub axis: Vector3<f64>,
    /// `X_tree`: from the parent body's frame (or the root link's) to this
    /// body's frame at q = 0.
    pub X_tree: Transform,
    /// Spatial inertia in the body frame, including merged fixed links.
    pub inertia: SpatialInertia,
    pub limit: JointLimit,
}

/// A URDF link's frame, fixed to a body (or to the root when `body` is None).
#[derive(Clone, Debug)]
pub struct Frame {
    pub link: String,
    pub body: Option<usize>,
    /// From the body frame to the link frame.
    pub X_body: Transform,
}

/// A base coordinate Δξ_k: a passive joint with a linear spring and damper.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseCoordinate {
    /// Index in full (and independent) coordinates.
    pub index: usize,
    pub joint: String,
    pub stiffness: f64,
    pub damping: f64,
    pub rest: f64,
}

/// `q_full[joint] = offset + Σ coefficient · q_full[source]`, sources independent.
#[derive(Clone, Debug, PartialEq)]
pub struct Coupling {
    pub joint: usize,
    pub sources: Vec<(usize, f64)>,
    pub offset: f64,
    pub cable: Option<CableSpec>,
}

/// A named, ordered set of independent coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    pub name: String,
    /// Indices into the independent coordinates.
    pub indices: Vec<usize>,
}

/// Parameter changes applied before the model is built: how the plant's truth
/// or the controller's belief differ from the nominal URDF.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ModelOverrides {
    /// Scale on every link's mass and inertia.
    #[serde(default)]
    pub mass_scale: Option<f64>,
    /// Scale on the named links' mass and inertia (applied after `mass_scale`).
    #[serde(default)]
    pub link_mass_scale: BTreeMap<String, f64>,
    /// Links whose mass is not modelled (dropped), e.g. hands and head.
    #[serde(default)]
    pub unmodelled: Vec<String>,
    /// Extra masses fixed to links (e.g. a hand the model does not know).
    #[serde(default)]
    pub payloads: Vec<Payload>,
    /// Scale on every base coordinate's stiffness.
    #[serde(default)]
    pub base_stiffness_scale: Option<f64>,
    /// Scale on every base coordinate's damping.
    #[serde(default)]
    pub base_damping_scale: Option<f64>,
    /// Gravity replacement, m/s².
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// The URDF link it is fixed to.
    pub link: String,
    /// kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    #[serde(default)]
    pub com: [f64; 3],
    /// Principal moments about the CoM (link axes), kg·m².
    #[serde(default)]
    pub inertia: [f64; 3],
}

/// The robot: kinematic tree, inertias, coordinates, groups. Immutable.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    /// The variant file this model was loaded from (or a label).
    pub source: PathBuf,
    pub urdf_path: PathBuf,
    pub root_link: String,
    pub bodies: Vec<Body>,
    pub frames: Vec<Frame>,
    pub gravity: Vector3<f64>,
    pub base: Vec<BaseCoordinate>,
    pub couplings: Vec<Coupling>,
    /// Full-coordinate index of each independent coordinate.
    pub independent: Vec<usize>,
    /// Coupling map `q_full = S q + q_offset` (nq_full × nq), dense.
    pub S: DMatrix<f64>,
    /// Non-zero entries of S as (full row, independent column, value).
    pub S_entries: Vec<(usize, usize, f64)>,
    pub q_offset: DVector<f64>,
    pub groups: Vec<Group>,
    /// Named poses in independent coordinates.
    pub poses: BTreeMap<String, DVector<f64>>,
}

impl Model {
    /// Number of full coordinates (moving joints).
    pub fn nq_full(&self) -> usize {
        self.bodies.len()
    }
    /// Number of independent coordinates.
    pub fn nq(&self) -> usize {
        self.independent.len()
    }
    /// Number of base coordinates.
    pub fn nb(&self) -> usize {
        self.base.len()
    }
    /// Joint names in full order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.bodies.iter().map(|b| b.joint.as_str()).collect()
    }
    /// Joint names in independent order.
    pub fn independent_names(&self) -> Vec<&str> {
        self.independent.iter().map(|&i| self.bodies[i].joint.as_str()).collect()
    }
    pub fn body_index(&self, joint: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.joint == joint)
    }
    pub fn independent_index(&self, joint: &str) -> Option<usize> {
        self.independent.iter().position(|&i| self.bodies[i].joint == joint)
    }
    pub fn frame(&self, link: &str) -> Option<&Frame> {
        self.frames.iter().find(|f| f.link == link)
    }
    pub fn group(&self, name: &str) -> Result<&Group, ModelError> {
        self.groups.iter().find(|g| g.name == name).ok_or_else(|| ModelError::UnknownGroup {
            group: name.to_string(),
            hint: hint_suffix(name, self.groups.iter().map(|g| g.name.as_str())),
        })
    }
    pub fn pose(&self, name: &str) -> Option<&DVector<f64>> {
        self.poses.get(name)
    }
    /// Total mass of all bodies.
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.m).sum()
    }
    /// Whether full coordinate `i` is independent.
    pub fn is_independent(&self, i: usize) -> bool {
        self.couplings.iter().all(|c| c.joint != i)
    }

    /// Load a robot variant file and its URDF.
    pub fn load(variant_path: impl AsRef<Path>) -> Result<Model, ModelError> {
        Self::load_with(variant_path, &ModelOverrides::default())
    }

    /// Load with parameter overrides applied.
    pub fn load_with(variant_path: impl AsRef<Path>, overrides: &ModelOverrides) -> Result<Model, ModelError> {
        let vpath = variant_path.as_ref();
        let text = read(vpath)?;
        let variant: VariantFile = toml::from_str(&text)
            .map_err(|e| ModelError::VariantParse { file: vpath.to_path_buf(), message: e.to_string() })?;
        let urdf_path = vpath.parent().unwrap_or(Path::new(".")).join(&variant.urdf);
        let urdf_text = read(&urdf_path)?;
        Self::from_strings(&urdf_text, &urdf_path, &variant, vpath, overrides)
    }

    /// Build from URDF text and a parsed variant; the paths are for messages.
    pub fn from_strings(
        urdf_text: &str,
        urdf_path: &Path,
        variant: &VariantFile,
        variant_path: &Path,
        overrides: &ModelOverrides,
    ) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_from_string(urdf_text)
            .map_err(|e| ModelError::UrdfParse { file: urdf_path.to_path_buf(), message: e.to_string() })?;
        let tree = crate::urdf::build_tree(&robot, urdf_path, overrides)?;
        finish(tree, variant, urdf_path, variant_path, overrides)
    }
}

fn read(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|e| ModelError::Io { file: path.to_path_buf(), source: e })
}

/// What `urdf::build_tree` produces: bodies, frames and the mimic joints.
pub(crate) struct Tree {
    pub root_link: String,
    pub bodies: Vec<Body>,
    pub frames: Vec<Frame>,
    /// (joint, source joint, multiplier, offset) for URDF `<mimic>`.
    pub mimics: Vec<(String, String, f64, f64)>,
}

fn finish(
    tree: Tree,
    variant: &VariantFile,
    urdf_path: &Path,
    vpath: &Path,
    overrides: &ModelOverrides,
) -> Result<Model, ModelError> {
    let file = vpath.to_path_buf();
    let n = tree.bodies.len();
    let by_name: HashMap<&str, usize> = tree.bodies.iter().enumerate().map(|(i, b)| (b.joint.as_str(), i)).collect();
    let joint_names = || tree.bodies.iter().map(|b| b.joint.as_str());
    let lookup = |field: String, name: &str| -> Result<usize, ModelError> {
        by_name.get(name).copied().ok_or_else(|| ModelError::UnknownJoint {
            file: file.clone(),
            field,
            joint: name.to_string(),
            hint: hint_suffix(name, joint_names()),
        })
    };

    // Base coordinates: root-most joints, in order.
    let mut base = Vec::new();
    for (k, b) in variant.base.iter().enumerate() {
        let field = format!("base[{k}].joint");
        let i = lookup(field.clone(), &b.joint)?;
        if i != k {
            return Err(ModelError::Variant {
                file: file.clone(),
                field,
                message: format!(
                    "base coordinates must be the first {} joints of the tree in order, but `{}` is joint {} ({} expected)",
                    variant.base.len(),
                    b.joint,
                    i,
                    tree.bodies.get(k).map(|b| b.joint.as_str()).unwrap_or("?")
                ),
            });
        }
        for (what, v) in [("stiffness", b.stiffness), ("damping", b.damping)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ModelError::Variant {
                    file: file.clone(),
                    field: format!("base[{k}].{what}"),
                    message: format!("expected a finite value >= 0, found {v}"),
                });
            }
        }
        base.push(BaseCoordinate {
            index: i,
            joint: b.joint.clone(),
            stiffness: b.stiffness * overrides.base_stiffness_scale.unwrap_or(1.0),
            damping: b.damping * overrides.base_damping_scale.unwrap_or(1.0),
            rest: b.rest,
        });
    }

    // Couplings: variant entries and URDF mimics.
    let mut couplings: Vec<Coupling> = Vec::new();
    for (k, c) in variant.coupling.iter().enumerate() {
        let j = lookup(format!("coupling[{k}].joint"), &c.joint)?;
        let mut sources = Vec::new();
        for (s, &coef) in &c.sources {
            let si = lookup(format!("coupling[{k}].sources.{s}"), s)?;
            if si == j {
                return Err(ModelError::Variant {
                    file: file.clone(),
                    field: format!("coupling[{k}].sources.{s}"),
                    message: "a joint cannot be coupled to itself".into(),
                });
            }
            sources.push((si, coef));
        }
        sources.sort_by_key(|s| s.0);
        couplings.push(Coupling { joint: j, sources, offset: c.offset, cable: c.cable });
    }
    for (joint, src, mult, off) in &tree.mimics {
        let urdf_file = urdf_path.to_path_buf();
        let j = by_name[joint.as_str()];
        let si = by_name.get(src.as_str()).copied().ok_or_else(|| ModelError::UnknownJoint {
            file: urdf_file.clone(),
            field: format!("joint `{joint}` mimic"),
            joint: src.clone(),
            hint: hint_suffix(src, joint_names()),
        })?;
        if couplings.iter().any(|c| c.joint == j) {
            return Err(ModelError::Variant {
                file: file.clone(),
                field: "coupling".into(),
                message: format!("joint `{joint}` has a URDF <mimic> and a variant coupling; keep one"),
            });
        }
        couplings.push(Coupling { joint: j, sources: vec![(si, *mult)], offset: *off, cable: None });
    }
    for c in &couplings {
        let name = &tree.bodies[c.joint].joint;
        if c.joint < base.len() {
            return Err(ModelError::Variant {
                file: file.clone(),
                field: "coupling".into(),
                message: format!("base coordinate `{name}` cannot be coupled"),
            });
        }
        if couplings.iter().filter(|d| d.joint == c.joint).count() > 1 {
            return Err(ModelError::Variant {
                file: file.clone(),
                field: "coupling".into(),
                message: format!("joint `{name}` is coupled twice"),
            });
        }
        for (s, _) in &c.sources {
            if couplings.iter().any(|d| d.joint == *s) {
                return Err(ModelError::Variant {
                    file: file.clone(),
                    field: "coupling".into(),
                    message: format!(
                        "joint `{name}` depends on `{}`, which is itself coupled; couplings must name independent joints",
                        tree.bodies[*s].joint
                    ),
                });
            }
        }
    }
    let dependent: Vec<bool> = (0..n).map(|i| couplings.iter().any(|c| c.joint == i)).collect();
    let independent: Vec<usize> = (0..n).filter(|&i| !dependent[i]).collect();
    let col_of: HashMap<usize, usize> = independent.iter().enumerate().map(|(c, &i)| (i, c)).collect();
    let mut S = DMatrix::zeros(n, independent.len());
    let mut q_offset = DVector::zeros(n);
    for (c, &i) in independent.iter().enumerate() {
        S[(i, c)] = 1.0;
    }
    for cp in &couplings {
        for &(s, coef) in &cp.sources {
            S[(cp.joint, col_of[&s])] += coef;
        }
        q_offset[cp.joint] = cp.offset;
    }
    let mut S_entries = Vec::new();
    for i in 0..n {
        for c in 0..independent.len() {
            if S[(i, c)] != 0.0 {
                S_entries.push((i, c, S[(i, c)]));
            }
        }
    }

    // Groups of independent joints; no overlaps, no base coordinates.
    let mut groups = Vec::new();
    let mut owner: HashMap<usize, String> = HashMap::new();
    for (gname, joints) in &variant.groups {
        let mut indices = Vec::new();
        for (k, jn) in joints.iter().enumerate() {
            let field = format!("groups.{gname}[{k}]");
            let i = lookup(field.clone(), jn)?;
            let Some(&c) = col_of.get(&i) else {
                return Err(ModelError::Variant {
                    file: file.clone(),
                    field,
                    message: format!("joint `{jn}` is coupled (dependent); groups list independent joints only"),
                });
            };
            if i < base.len() {
                return Err(ModelError::Variant {
                    file: file.clone(),
                    field,
                    message: format!("joint `{jn}` is a base coordinate; groups list actuated joints only"),
                });
            }
            if let Some(other) = owner.insert(c, gname.clone()) {
                return Err(ModelError::Variant {
                    file: file.clone(),
                    field,
                    message: format!("joint `{jn}` is already in group `{other}`; groups must not overlap"),
                });
            }
            indices.push(c);
        }
        groups.push(Group { name: gname.clone(), indices });
    }

    // Named poses (independent coordinates).
    let mut poses = BTreeMap::new();
    for (pname, p) in &variant.poses {
        let mut q = DVector::zeros(independent.len());
        for (jn, &v) in &p.joints {
            let field = format!("poses.{pname}.joints.{jn}");
            let i = lookup(field.clone(), jn)?;
            let Some(&c) = col_of.get(&i) else {
                return Err(ModelError::Variant {
                    file: file.clone(),
                    field,
                    message: format!("joint `{jn}` is coupled; poses set independent joints only"),
                });
            };
            let is_rev = tree.bodies[i].joint_type == JointType::Revolute;
            q[c] = if p.unit == AngleUnit::Deg && is_rev { v.to_radians() } else { v };
        }
        poses.insert(pname.clone(), q);
    }

    let g = overrides.gravity.unwrap_or(variant.gravity);
    Ok(Model {
        name: variant.name.clone(),
        source: vpath.to_path_buf(),
        urdf_path: urdf_path.to_path_buf(),
        root_link: tree.root_link,
        bodies: tree.bodies,
        frames: tree.frames,
        gravity: Vector3::new(g[0], g[1], g[2]),
        base,
        couplings,
        independent,
        S,
        S_entries,
        q_offset,
        groups,
        poses,
    })
}

/// Rotation matrix from URDF roll-pitch-yaw (`Rz(y)·Ry(p)·Rx(r)`).
pub fn rpy_to_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix()
}

/// Check an inertia tensor (about the CoM) for positive definiteness and the
/// triangle inequality; returns its principal moments.
pub fn check_inertia(file: &Path, link: &str, I: &Matrix3<f64>) -> Result<[f64; 3], ModelError> {
    let eig = SymmetricEigen::new(*I).eigenvalues;
    let ev = [eig[0], eig[1], eig[2]];
    let scale = ev.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-300);
    if ev.iter().any(|&e| !(e.is_finite() && e > 0.0)) {
        return Err(ModelError::InertiaNotPositive {
            file: file.to_path_buf(),
            link: link.to_string(),
            eigenvalues: ev,
        });
    }
    let tol = 1e-9 * scale;
    if ev[0] + ev[1] < ev[2] - tol || ev[1] + ev[2] < ev[0] - tol || ev[0] + ev[2] < ev[1] - tol {
        return Err(ModelError::InertiaTriangle { file: file.to_path_buf(), link: link.to_string(), moments: ev });
    }
    Ok(ev)
}

/// A unit axis, or None for a zero vector.
pub(crate) fn unit_axis(a: [f64; 3]) -> Option<Unit<Vector3<f64>>> {
    let v = Vector3::new(a[0], a[1], a[2]);
    (v.norm() > 1e-12 && v.iter().all(|x| x.is_finite())).then(|| Unit::new_normalize(v))
}
