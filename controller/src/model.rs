//! The immutable robot model in Featherstone form, built from a URDF and a
//! robot variant.
//!
//! **Joint order.** Bodies (one per moving joint) are numbered depth-first
//! from the root, visiting a link's child joints in the order they appear in
//! the URDF file. Base coordinates declared in the variant come first (a
//! chain of virtual bodies above the URDF root, `virtual_base.rs`); base
//! coordinates that are URDF joints must be the next, root-most joints. Full
//! coordinates `q_full` follow that order. Independent coordinates `q` are
//! the full coordinates without the coupled (dependent) joints, in the same
//! order: `q_full = S·q + q_offset`.
//!
//! Fixed joints and locked joints (`lock.rs`) are merged into their parent
//! body; every URDF link stays available as a [`Frame`] for kinematics.
//!
//! **Loading** ([`Model::load`]) is a pipeline of named steps, each
//! collecting every error it finds: the URDF's XML pass
//! (`urdf_source.rs`), urdf-rs, the declared base coordinates, the overrides,
//! the locks, the couplings (`coupling_spec.rs`), the tree
//! (`urdf.rs`), then `base_coordinates`, `couplings`, `coupling_map`,
//! `groups`, `poses` and the cables chosen for couplings without one
//! (`cable.rs`). All errors come back together as [`ModelErrors`].
#![allow(non_snake_case)]

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::coupling_spec::{CouplingDecl, CouplingInput};
use crate::error::{hint_suffix, FieldError, Location, ModelError, ModelErrors};
use crate::lock::{JointInfo, LockedJoint};
pub use crate::overrides::{BaseModes, ModelOverrides, Payload};
use crate::spatial::{SpatialInertia, Transform};
use crate::urdf::TreeInput;
use crate::urdf_source::UrdfSource;
use crate::variant::{AngleUnit, CableSpec, VariantFile};
use crate::variant_source::VariantSource;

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
    /// Declared in the variant (a virtual joint above the URDF root), not a URDF joint.
    pub declared: bool,
}

/// Where a coupling comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CouplingOrigin {
    /// A `[[coupling]]` of the variant.
    Variant,
    /// A URDF `<mimic>`.
    Mimic,
}

/// Where a coupling's cable comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CableSource {
    /// The variant's `cable = { stiffness, damping }`.
    Variant,
    /// Chosen by the loader (`cable.rs`) from the effective inertia the cable
    /// sees at the zero configuration, kg·m² (or kg), and the worst gravity
    /// load it carries, Nm (or N), for natural frequency `omega` (rad/s) and
    /// damping ratio `zeta`.
    FromInertia { inertia: f64, load: f64, omega: f64, zeta: f64 },
}

impl std::fmt::Display for CableSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CableSource::Variant => write!(f, "from the variant"),
            CableSource::FromInertia { inertia, load, omega, zeta } => {
                let hz = omega / (2.0 * std::f64::consts::PI);
                if *load / crate::cable::CABLE_SAG > inertia * crate::cable::CABLE_OMEGA.powi(2) {
                    write!(
                        f,
                        "chosen from the inertia {inertia:.4e} it sees and the gravity load {load:.3e} it carries (sag ≤ {}): {hz:.1} Hz, zeta {zeta}",
                        crate::cable::CABLE_SAG
                    )
                } else {
                    write!(f, "chosen from the inertia {inertia:.4e} it sees: {hz:.1} Hz, zeta {zeta}")
                }
            }
        }
    }
}

/// `q_full[joint] = offset + Σ coefficient · q_full[source]`, sources independent.
#[derive(Clone, Debug, PartialEq)]
pub struct Coupling {
    pub joint: usize,
    pub sources: Vec<(usize, f64)>,
    pub offset: f64,
    /// How the plants realise it: a spring-damper on the violation. Always
    /// set by the loader (from the variant or chosen, see `cable_source`).
    pub cable: Option<CableSpec>,
    pub origin: CouplingOrigin,
    pub cable_source: CableSource,
}

/// A named, ordered set of independent coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    pub name: String,
    /// Indices into the independent coordinates.
    pub indices: Vec<usize>,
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
    /// Joints held fixed by the variant's `lock` (merged into their parent body), in URDF order.
    pub locked: Vec<LockedJoint>,
    /// What the loader repaired or chose that a user should know (e.g. a
    /// round-off inertia clamped), one sentence each, naming file, line and element.
    pub warnings: Vec<String>,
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
    pub fn load(variant_path: impl AsRef<Path>) -> Result<Model, ModelErrors> {
        Self::load_with(variant_path, &ModelOverrides::default())
    }

    /// Load with parameter overrides applied.
    pub fn load_with(variant_path: impl AsRef<Path>, overrides: &ModelOverrides) -> Result<Model, ModelErrors> {
        let vpath = variant_path.as_ref();
        let text = read(vpath)?;
        let (variant, vsrc) = VariantSource::parse(vpath, &text)?;
        let urdf_path = vpath.parent().unwrap_or(Path::new(".")).join(&variant.urdf);
        let urdf_text = read(&urdf_path)?;
        build(&urdf_text, &urdf_path, &variant, &vsrc, overrides)
    }

    /// Build from URDF and variant texts; the paths are for messages (and
    /// errors in either file carry their lines).
    pub fn from_texts(
        urdf_text: &str,
        urdf_path: &Path,
        variant_text: &str,
        variant_path: &Path,
        overrides: &ModelOverrides,
    ) -> Result<Model, ModelErrors> {
        let (variant, vsrc) = VariantSource::parse(variant_path, variant_text)?;
        build(urdf_text, urdf_path, &variant, &vsrc, overrides)
    }

    /// Build from URDF text and an already parsed variant; the paths are for
    /// messages (variant errors name the field but no line).
    pub fn from_strings(
        urdf_text: &str,
        urdf_path: &Path,
        variant: &VariantFile,
        variant_path: &Path,
        overrides: &ModelOverrides,
    ) -> Result<Model, ModelErrors> {
        build(urdf_text, urdf_path, variant, &VariantSource::unlocated(variant_path), overrides)
    }
}

fn read(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|e| ModelError::Io { at: Location::file(path), source: e })
}

/// What `urdf::build_tree` produces: bodies, frames, and warnings.
pub(crate) struct Tree {
    pub root_link: String,
    pub bodies: Vec<Body>,
    pub frames: Vec<Frame>,
    pub warnings: Vec<String>,
}

/// The whole pipeline, its errors in file and line order.
fn build(
    urdf_text: &str,
    urdf_path: &Path,
    variant: &VariantFile,
    vsrc: &VariantSource,
    overrides: &ModelOverrides,
) -> Result<Model, ModelErrors> {
    let mut model = pipeline(urdf_text, urdf_path, variant, vsrc, overrides).map_err(|mut e| {
        e.0.sort_by_key(sort_key);
        e
    })?;
    if let Some(modes) = &overrides.base_modes {
        crate::base_tuning::apply(&mut model, modes).map_err(|e| ModelErrors(vec![e]))?;
    }
    Ok(model)
}

/// (file, line, column) of an error; errors without a file (overrides) last.
fn sort_key(e: &ModelError) -> (bool, PathBuf, u32, u32) {
    let at = match e {
        ModelError::Io { at, .. }
        | ModelError::UrdfParse { at, .. }
        | ModelError::VariantParse { at, .. }
        | ModelError::Joint { at, .. }
        | ModelError::Link { at, .. }
        | ModelError::Roots { at, .. }
        | ModelError::Loop { at, .. }
        | ModelError::InertiaNotPositive { at, .. }
        | ModelError::InertiaTriangle { at, .. }
        | ModelError::BodyInertia { at, .. }
        | ModelError::UnknownJoint { at, .. }
        | ModelError::UnknownLink { at, .. }
        | ModelError::Variant { at, .. } => at,
        _ => return (true, PathBuf::new(), 0, 0),
    };
    (false, at.file.clone(), at.line.unwrap_or(0), at.column.unwrap_or(0))
}

/// Every step; every independent error collected.
fn pipeline(
    urdf_text: &str,
    urdf_path: &Path,
    variant: &VariantFile,
    vsrc: &VariantSource,
    overrides: &ModelOverrides,
) -> Result<Model, ModelErrors> {
    let src = UrdfSource::scan(urdf_path, urdf_text)?;
    let mut robot = urdf_rs::read_from_string(src.stripped()).map_err(|e| src.urdf_rs_error(&e.to_string()))?;
    let mut errors = Vec::new();
    let in_urdf = |name: &str| robot.joints.iter().any(|j| j.name == name);
    let urdf_base: Vec<String> = variant.base.iter().filter(|b| in_urdf(&b.joint)).map(|b| b.joint.clone()).collect();
    let has_declared = variant.base.iter().any(|b| !in_urdf(&b.joint));
    if let (Some(p), false) = (overrides.base_pivot, has_declared) {
        if let Err(message) = crate::base_pivot::shift_urdf(&mut robot, &urdf_base, p) {
            errors.push(ModelError::Overrides(FieldError::new("base_pivot", message)));
        }
    }
    let urdf_joints: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
    let mut links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    let mut declared = crate::virtual_base::declared(variant, &urdf_joints, &links, vsrc, &mut errors);
    if let Some(p) = overrides.base_pivot {
        crate::base_pivot::shift_declared(&mut declared, p);
    }
    links.extend(declared.iter().map(|d| d.link.as_str()));
    let override_errors = overrides.validate(&links);
    // Invalid overrides would make the tree's inertias meaningless: build it
    // without them so the URDF's own errors are reported without cascades.
    let default_overrides = ModelOverrides::default();
    let tree_overrides = if override_errors.is_empty() { overrides } else { &default_overrides };
    errors.extend(override_errors.into_iter().map(ModelError::Overrides));
    let base_names: Vec<&str> = variant.base.iter().map(|b| b.joint.as_str()).collect();
    let info: Vec<JointInfo> = robot
        .joints
        .iter()
        .map(|j| JointInfo { name: &j.name, kind: &j.joint_type, lower: j.limit.lower, upper: j.limit.upper })
        .collect();
    let mut locked = crate::lock::resolve(&variant.lock, &info, &base_names, vsrc, &mut errors);
    let cin = CouplingInput { robot: &robot, src: &src, variant, vsrc, base: &base_names };
    let decls = crate::coupling_spec::declared_couplings(&cin, &mut errors);
    let decls = crate::coupling_spec::apply_locks(decls, &mut locked, &variant.lock, vsrc, &mut errors);
    repair_patterns_match(variant, &robot, vsrc, &mut errors);
    let input = TreeInput {
        robot: &robot,
        src: &src,
        overrides: tree_overrides,
        locked: &locked,
        declared: &declared,
        repair: &variant.repair_inertia,
    };
    let tree = match crate::urdf::build_tree(&input) {
        Ok(t) => t,
        Err(e) => {
            errors.extend(e);
            return Err(ModelErrors(errors));
        }
    };
    let locked: Vec<LockedJoint> = robot.joints.iter().filter_map(|j| locked.get(&j.name).cloned()).collect();
    let parts = Parts { tree, declared: declared.len(), decls, locked, urdf_path: urdf_path.to_path_buf() };
    finish(parts, variant, vsrc, overrides, errors)
}

/// Each `repair_inertia` entry must name a link of the URDF (or match one).
fn repair_patterns_match(
    variant: &VariantFile,
    robot: &urdf_rs::Robot,
    vsrc: &VariantSource,
    errors: &mut Vec<ModelError>,
) {
    for (i, pattern) in variant.repair_inertia.iter().enumerate() {
        if robot.links.iter().any(|l| crate::lock::glob_match(pattern, &l.name)) {
            continue;
        }
        let field = format!("repair_inertia[{i}]");
        let hint = hint_suffix(pattern, robot.links.iter().map(|l| l.name.as_str()));
        errors.push(ModelError::Variant {
            at: vsrc.locate_key(&field),
            field,
            message: format!("`{pattern}` matches no link of the URDF{hint}"),
        });
    }
}

/// The tree and what was resolved by name before it.
struct Parts {
    tree: Tree,
    /// Number of declared (virtual) base coordinates: bodies 0..declared.
    declared: usize,
    decls: Vec<CouplingDecl>,
    locked: Vec<LockedJoint>,
    urdf_path: PathBuf,
}

/// Joint-name lookups on the tree with the loader's messages.
struct Names<'a> {
    by_name: HashMap<&'a str, usize>,
    bodies: &'a [Body],
    locked: &'a [LockedJoint],
    vsrc: &'a VariantSource,
}

impl Names<'_> {
    /// Full index of a moving joint named in the variant at `field`.
    fn lookup(&self, field: &str, name: &str, key: bool) -> Result<usize, ModelError> {
        if let Some(&i) = self.by_name.get(name) {
            return Ok(i);
        }
        let at = if key { self.vsrc.locate_key(field) } else { self.vsrc.locate(field) };
        if let Some(l) = self.locked.iter().find(|l| l.joint == name) {
            return Err(ModelError::Variant {
                at,
                field: field.to_string(),
                message: format!("joint `{name}` is locked (by `{}`); only moving joints can be named here", l.pattern),
            });
        }
        Err(ModelError::UnknownJoint {
            at,
            field: field.to_string(),
            joint: name.to_string(),
            hint: hint_suffix(name, self.bodies.iter().map(|b| b.joint.as_str())),
        })
    }
}

fn finish(
    parts: Parts,
    variant: &VariantFile,
    vsrc: &VariantSource,
    overrides: &ModelOverrides,
    mut errors: Vec<ModelError>,
) -> Result<Model, ModelErrors> {
    let Parts { tree, declared, decls, locked, urdf_path } = parts;
    let names = Names {
        by_name: tree.bodies.iter().enumerate().map(|(i, b)| (b.joint.as_str(), i)).collect(),
        bodies: &tree.bodies,
        locked: &locked,
        vsrc,
    };
    let base = base_coordinates(&names, variant, declared, overrides, &mut errors);
    let couplings = couplings(&names, &decls, &mut errors);
    let (independent, S, S_entries, q_offset) = coupling_map(tree.bodies.len(), &couplings);
    let col_of: HashMap<usize, usize> = independent.iter().enumerate().map(|(c, &i)| (i, c)).collect();
    let groups = groups(&names, variant, base.len(), &col_of, &mut errors);
    let poses = poses(&names, variant, &col_of, &mut errors);
    if !variant.gravity.iter().all(|x| x.is_finite()) {
        errors.push(ModelError::Variant {
            at: vsrc.locate("gravity"),
            field: "gravity".into(),
            message: format!("gravity {:?} is not finite", variant.gravity),
        });
    } else if !variant.gravity.iter().all(|x| crate::error::in_range(*x)) {
        errors.push(ModelError::Variant {
            at: vsrc.locate("gravity"),
            field: "gravity".into(),
            message: format!(
                "gravity {:?} has a component beyond ±{:e} m/s²",
                variant.gravity,
                crate::error::MAX_MAGNITUDE
            ),
        });
    }
    if !errors.is_empty() {
        return Err(ModelErrors(errors));
    }
    let g = overrides.gravity.unwrap_or(variant.gravity);
    let mut model = Model {
        name: variant.name.clone(),
        source: vsrc.file().to_path_buf(),
        urdf_path,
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
        locked,
        warnings: tree.warnings,
    };
    choose_cables(&mut model, &decls)?;
    Ok(model)
}

/// Base coordinates: the declared ones (bodies 0..declared), then URDF
/// joints that must be the next joints of the tree, in order.
fn base_coordinates(
    names: &Names<'_>,
    variant: &VariantFile,
    declared: usize,
    overrides: &ModelOverrides,
    errors: &mut Vec<ModelError>,
) -> Vec<BaseCoordinate> {
    let mut base = Vec::new();
    for (k, b) in variant.base.iter().enumerate() {
        let field = format!("base[{k}].joint");
        let i = match names.lookup(&field, &b.joint, false) {
            Ok(i) => i,
            Err(e) => {
                // A declared joint that failed its own checks has no body; it is reported already.
                if !already_reported(errors, &format!("base[{k}]")) {
                    errors.push(e);
                }
                continue;
            }
        };
        if i != k {
            errors.push(ModelError::Variant {
                at: names.vsrc.locate(&field),
                field,
                message: format!(
                    "base coordinates must be the first {} joints of the tree in order, but `{}` is joint {} ({} expected); \
                     to put the robot on a base without editing the URDF, declare the base joints here with `type` and `axis`",
                    variant.base.len(),
                    b.joint,
                    i,
                    names.bodies.get(k).map(|b| b.joint.as_str()).unwrap_or("?")
                ),
            });
        }
        for (what, v) in [("stiffness", b.stiffness), ("damping", b.damping)] {
            if !(crate::error::in_range(v) && v >= 0.0) {
                let f = format!("base[{k}].{what}");
                errors.push(ModelError::Variant {
                    at: names.vsrc.locate(&f),
                    field: f,
                    message: format!(
                        "expected a finite value >= 0 and <= {:e}, found {v}",
                        crate::error::MAX_MAGNITUDE
                    ),
                });
            }
        }
        if !crate::error::in_range(b.rest) {
            let f = format!("base[{k}].rest");
            errors.push(ModelError::Variant {
                at: names.vsrc.locate(&f),
                field: f,
                message: format!(
                    "rest position {} is not finite (or beyond ±{:e})",
                    b.rest,
                    crate::error::MAX_MAGNITUDE
                ),
            });
        }
        base.push(BaseCoordinate {
            index: i,
            joint: b.joint.clone(),
            stiffness: b.stiffness * overrides.base_stiffness_scale.unwrap_or(1.0),
            damping: b.damping * overrides.base_damping_scale.unwrap_or(1.0),
            rest: b.rest,
            declared: k < declared,
        });
    }
    base
}

fn already_reported(errors: &[ModelError], prefix: &str) -> bool {
    errors.iter().any(|e| match e {
        ModelError::UnknownJoint { field, .. } | ModelError::Variant { field, .. } => field.starts_with(prefix),
        _ => false,
    })
}

/// The couplings by index: variant entries (file order), then mimics (tree order).
fn couplings(names: &Names<'_>, decls: &[CouplingDecl], errors: &mut Vec<ModelError>) -> Vec<Coupling> {
    let mut out: Vec<Coupling> = Vec::new();
    for d in decls {
        let (Some(&j), Some(sources)) = (
            names.by_name.get(d.joint.as_str()),
            d.sources.iter().map(|(s, a)| names.by_name.get(s.as_str()).map(|&i| (i, *a))).collect::<Option<Vec<_>>>(),
        ) else {
            // Every name was checked against the URDF's moving joints and the locks.
            errors.push(ModelError::Variant {
                at: d.at.clone(),
                field: d.field.clone(),
                message: format!("coupling of `{}` names a joint the model does not have", d.joint),
            });
            continue;
        };
        let mut sources = sources;
        sources.sort_by_key(|s| s.0);
        let cable_source = if d.cable.is_some() {
            CableSource::Variant
        } else {
            CableSource::FromInertia { inertia: 0.0, load: 0.0, omega: 0.0, zeta: 0.0 }
        };
        out.push(Coupling { joint: j, sources, offset: d.offset, cable: d.cable, origin: d.origin, cable_source });
    }
    let variant_count = out.iter().filter(|c| c.origin == CouplingOrigin::Variant).count();
    out[variant_count..].sort_by_key(|c| c.joint);
    out
}

/// Independent coordinates and the coupling map `q_full = S q + q_offset`.
#[allow(clippy::type_complexity)]
fn coupling_map(
    n: usize,
    couplings: &[Coupling],
) -> (Vec<usize>, DMatrix<f64>, Vec<(usize, usize, f64)>, DVector<f64>) {
    let dependent: Vec<bool> = (0..n).map(|i| couplings.iter().any(|c| c.joint == i)).collect();
    let independent: Vec<usize> = (0..n).filter(|&i| !dependent[i]).collect();
    let col_of: HashMap<usize, usize> = independent.iter().enumerate().map(|(c, &i)| (i, c)).collect();
    let mut S = DMatrix::zeros(n, independent.len());
    let mut q_offset = DVector::zeros(n);
    for (c, &i) in independent.iter().enumerate() {
        S[(i, c)] = 1.0;
    }
    for cp in couplings {
        for &(s, coef) in &cp.sources {
            if let Some(&c) = col_of.get(&s) {
                S[(cp.joint, c)] += coef;
            }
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
    (independent, S, S_entries, q_offset)
}

/// Groups of independent actuated joints; no overlaps, no base coordinates.
fn groups(
    names: &Names<'_>,
    variant: &VariantFile,
    nb: usize,
    col_of: &HashMap<usize, usize>,
    errors: &mut Vec<ModelError>,
) -> Vec<Group> {
    let mut groups = Vec::new();
    let mut owner: HashMap<usize, String> = HashMap::new();
    for (gname, joints) in &variant.groups {
        let mut indices = Vec::new();
        for (k, jn) in joints.iter().enumerate() {
            let field = format!("groups.{gname}[{k}]");
            let i = match names.lookup(&field, jn, false) {
                Ok(i) => i,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            };
            let err =
                |message: String| ModelError::Variant { at: names.vsrc.locate(&field), field: field.clone(), message };
            let Some(&c) = col_of.get(&i) else {
                errors.push(err(format!("joint `{jn}` is coupled (dependent); groups list independent joints only")));
                continue;
            };
            if i < nb {
                errors.push(err(format!("joint `{jn}` is a base coordinate; groups list actuated joints only")));
                continue;
            }
            if let Some(other) = owner.insert(c, gname.clone()) {
                errors.push(err(format!("joint `{jn}` is already in group `{other}`; groups must not overlap")));
                continue;
            }
            indices.push(c);
        }
        groups.push(Group { name: gname.clone(), indices });
    }
    groups
}

/// Named poses in independent coordinates.
fn poses(
    names: &Names<'_>,
    variant: &VariantFile,
    col_of: &HashMap<usize, usize>,
    errors: &mut Vec<ModelError>,
) -> BTreeMap<String, DVector<f64>> {
    let mut poses = BTreeMap::new();
    for (pname, p) in &variant.poses {
        let mut q = DVector::zeros(col_of.len());
        for (jn, &v) in &p.joints {
            let field = format!("poses.{pname}.joints.{jn}");
            let i = match names.lookup(&field, jn, true) {
                Ok(i) => i,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            };
            let Some(&c) = col_of.get(&i) else {
                errors.push(ModelError::Variant {
                    at: names.vsrc.locate_key(&field),
                    field,
                    message: format!("joint `{jn}` is coupled; poses set independent joints only"),
                });
                continue;
            };
            if !crate::error::in_range(v) {
                errors.push(ModelError::Variant {
                    at: names.vsrc.locate(&field),
                    field,
                    message: format!("value {v} is not finite (or beyond ±{:e})", crate::error::MAX_MAGNITUDE),
                });
                continue;
            }
            let is_rev = names.bodies[i].joint_type == JointType::Revolute;
            q[c] = if p.unit == AngleUnit::Deg && is_rev { v.to_radians() } else { v };
        }
        poses.insert(pname.clone(), q);
    }
    poses
}

/// Fill the cable of every coupling the variant gives none (`cable.rs`).
fn choose_cables(model: &mut Model, decls: &[CouplingDecl]) -> Result<(), ModelErrors> {
    let todo: Vec<usize> = (0..model.couplings.len()).filter(|&k| model.couplings[k].cable.is_none()).collect();
    if todo.is_empty() {
        return Ok(());
    }
    let m_e = crate::cable::effective_inertias(model, &todo).map_err(|message| {
        let c = &model.couplings[todo[0]];
        let d = decls.iter().find(|d| d.joint == model.bodies[c.joint].joint);
        ModelError::Variant {
            at: d.map(|d| d.at.clone()).unwrap_or_else(|| Location::file(&model.urdf_path)),
            field: d.map(|d| d.field.clone()).unwrap_or_default(),
            message: format!("cannot choose a cable: {message}"),
        }
    })?;
    let loads = crate::cable::gravity_loads(model, &todo);
    for ((&k, &m), &load) in todo.iter().zip(&m_e).zip(&loads) {
        let c = &mut model.couplings[k];
        let (cable, omega) = crate::cable::cable_for(m, load);
        c.cable = Some(cable);
        c.cable_source = CableSource::FromInertia { inertia: m, load, omega, zeta: crate::cable::CABLE_ZETA };
    }
    Ok(())
}

/// Rotation matrix from URDF roll-pitch-yaw (`Rz(y)·Ry(p)·Rx(r)`).
pub fn rpy_to_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix()
}

/// A unit axis, or None for a zero vector.
pub(crate) fn unit_axis(a: [f64; 3]) -> Option<Unit<Vector3<f64>>> {
    let v = Vector3::new(a[0], a[1], a[2]);
    (v.iter().all(|x| crate::error::in_range(*x)) && v.norm() > 1e-12).then(|| Unit::new_normalize(v))
}
