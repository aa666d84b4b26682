//! Which couplings the model has: the variant's `[[coupling]]` entries and
//! the URDF's `<mimic>` joints, merged by joint name and checked against the
//! base coordinates and the locked joints, before the tree is built (a
//! locked coupled joint must know its value by then).
//!
//! - A URDF `<mimic>` is a coupling `q_j = offset + multiplier·q_source`.
//!   A `[[coupling]]` for the same joint may only set its `cable` (its
//!   `sources` and `offset` left out, or equal to the mimic's).
//! - A coupled joint may not be a base coordinate, may be coupled once, may
//!   not be its own source, and its sources must be independent joints.
//! - A coupled joint and its sources are locked together or not at all. When
//!   all are locked, the coupling is dropped (nothing moves) and the coupled
//!   joint is held where its coupling puts it: `offset + Σ a·value_source`.

use std::collections::{BTreeMap, HashSet};

use crate::error::{hint_suffix, Location, ModelError};
use crate::lock::LockedJoint;
use crate::model::CouplingOrigin;
use crate::urdf_source::UrdfSource;
use crate::variant::{CableSpec, LockSpec, VariantFile};
use crate::variant_source::VariantSource;

/// A coupling by joint names, before the tree gives them indices.
#[derive(Clone, Debug)]
pub(crate) struct CouplingDecl {
    pub joint: String,
    pub sources: Vec<(String, f64)>,
    pub offset: f64,
    pub cable: Option<CableSpec>,
    pub origin: CouplingOrigin,
    /// Where it is declared (for errors found later).
    pub at: Location,
    pub field: String,
}

/// What the checks need to know about the URDF and the variant.
pub(crate) struct CouplingInput<'a> {
    pub robot: &'a urdf_rs::Robot,
    pub src: &'a UrdfSource,
    pub variant: &'a VariantFile,
    pub vsrc: &'a VariantSource,
    /// Names of all base coordinates (URDF and declared).
    pub base: &'a [&'a str],
}

fn moving_joints(robot: &urdf_rs::Robot) -> Vec<&str> {
    robot.joints.iter().filter(|j| j.joint_type != urdf_rs::JointType::Fixed).map(|j| j.name.as_str()).collect()
}

fn check_cable(c: &CableSpec, field: &str, vsrc: &VariantSource, errors: &mut Vec<ModelError>) {
    for (what, v, zero_ok) in [("stiffness", c.stiffness, false), ("damping", c.damping, true)] {
        if !(crate::error::in_range(v) && (v > 0.0 || (zero_ok && v == 0.0))) {
            let f = format!("{field}.cable.{what}");
            errors.push(ModelError::Variant {
                at: vsrc.locate(&f),
                field: f,
                message: format!("expected a finite value {} 0, found {v}", if zero_ok { ">=" } else { ">" }),
            });
        }
    }
}

/// The URDF's mimics, in file order.
fn mimics(inp: &CouplingInput<'_>, errors: &mut Vec<ModelError>) -> Vec<CouplingDecl> {
    let moving = moving_joints(inp.robot);
    let mut out = Vec::new();
    for j in inp.robot.joints.iter().filter(|j| j.joint_type != urdf_rs::JointType::Fixed) {
        let Some(m) = &j.mimic else { continue };
        let at = inp.src.joint_child(&j.name, "mimic");
        let field = format!("joint `{}` <mimic>", j.name);
        if !moving.contains(&m.joint.as_str()) {
            errors.push(ModelError::UnknownJoint {
                at,
                field,
                joint: m.joint.clone(),
                hint: hint_suffix(&m.joint, moving.iter().copied()),
            });
            continue;
        }
        out.push(CouplingDecl {
            joint: j.name.clone(),
            sources: vec![(m.joint.clone(), m.multiplier.unwrap_or(1.0))],
            offset: m.offset.unwrap_or(0.0),
            cable: None,
            origin: CouplingOrigin::Mimic,
            at,
            field,
        });
    }
    out
}

/// Variant couplings merged with the mimics; every error collected.
pub(crate) fn declared_couplings(inp: &CouplingInput<'_>, errors: &mut Vec<ModelError>) -> Vec<CouplingDecl> {
    let moving = moving_joints(inp.robot);
    let vsrc = inp.vsrc;
    let mut mimic = mimics(inp, errors);
    let mut out: Vec<CouplingDecl> = Vec::new();
    for (k, c) in inp.variant.coupling.iter().enumerate() {
        let field = format!("coupling[{k}]");
        let jf = format!("{field}.joint");
        if !moving.contains(&c.joint.as_str()) {
            errors.push(ModelError::UnknownJoint {
                at: vsrc.locate(&jf),
                field: jf,
                joint: c.joint.clone(),
                hint: hint_suffix(&c.joint, moving.iter().copied()),
            });
            continue;
        }
        if let Some(cable) = &c.cable {
            check_cable(cable, &field, vsrc, errors);
        }
        if let Some(m) = mimic.iter_mut().find(|m| m.joint == c.joint) {
            let same_sources = c
                .sources
                .as_ref()
                .is_none_or(|s| s.len() == 1 && s.iter().all(|(n, &a)| m.sources[0].0 == *n && m.sources[0].1 == a));
            let same_offset = c.offset.is_none_or(|o| o == m.offset);
            if !(same_sources && same_offset) {
                let at = vsrc.locate(&field);
                errors.push(ModelError::Variant {
                    at,
                    field,
                    message: format!(
                        "joint `{}` has a URDF <mimic> (q = {} + {}·q_{}); a [[coupling]] for it may only set `cable` \
                         (leave out `sources` and `offset`, or make them the mimic's)",
                        c.joint, m.offset, m.sources[0].1, m.sources[0].0
                    ),
                });
            } else {
                m.cable = c.cable;
            }
            continue;
        }
        let sources = match &c.sources {
            Some(s) if !s.is_empty() => s,
            _ => {
                errors.push(ModelError::Variant {
                    at: vsrc.locate(&field),
                    field: format!("{field}.sources"),
                    message: format!("joint `{}` has no URDF <mimic>, so its coupling needs `sources`", c.joint),
                });
                continue;
            }
        };
        let mut ok = true;
        if !crate::error::in_range(c.offset.unwrap_or(0.0)) {
            let f = format!("{field}.offset");
            errors.push(ModelError::Variant {
                at: vsrc.locate(&f),
                field: f,
                message: format!("offset {} is not finite", c.offset.unwrap_or(0.0)),
            });
            ok = false;
        }
        for (s, a) in sources {
            let sf = format!("{field}.sources.{s}");
            if !crate::error::in_range(*a) {
                errors.push(ModelError::Variant {
                    at: vsrc.locate(&sf),
                    field: sf.clone(),
                    message: format!("coefficient {a} is not finite"),
                });
                ok = false;
            }
            if !moving.contains(&s.as_str()) {
                errors.push(ModelError::UnknownJoint {
                    at: vsrc.locate_key(&sf),
                    field: sf,
                    joint: s.clone(),
                    hint: hint_suffix(s, moving.iter().copied()),
                });
                ok = false;
            } else if *s == c.joint {
                errors.push(ModelError::Variant {
                    at: vsrc.locate_key(&sf),
                    field: sf,
                    message: "a joint cannot be coupled to itself".into(),
                });
                ok = false;
            }
        }
        if out.iter().any(|d| d.joint == c.joint) {
            errors.push(ModelError::Variant {
                at: vsrc.locate(&jf),
                field: jf,
                message: format!("joint `{}` is coupled twice", c.joint),
            });
            ok = false;
        }
        if ok {
            out.push(CouplingDecl {
                joint: c.joint.clone(),
                sources: sources.iter().map(|(s, &a)| (s.clone(), a)).collect(),
                offset: c.offset.unwrap_or(0.0),
                cable: c.cable,
                origin: CouplingOrigin::Variant,
                at: vsrc.locate(&field),
                field,
            });
        }
    }
    out.extend(mimic);
    check_structure(&out, inp.base, errors);
    out
}

/// No base coordinate coupled; sources independent.
fn check_structure(decls: &[CouplingDecl], base: &[&str], errors: &mut Vec<ModelError>) {
    let dependent: HashSet<&str> = decls.iter().map(|d| d.joint.as_str()).collect();
    for d in decls {
        let err = |message: String| ModelError::Variant { at: d.at.clone(), field: d.field.clone(), message };
        if base.contains(&d.joint.as_str()) {
            errors.push(err(format!("base coordinate `{}` cannot be coupled", d.joint)));
        }
        for (s, _) in &d.sources {
            if dependent.contains(s.as_str()) {
                errors.push(err(format!(
                    "joint `{}` depends on `{s}`, which is itself coupled; couplings must name independent joints",
                    d.joint
                )));
            }
        }
    }
}

/// The lock entry's field path for a pattern (for locating lock errors).
fn lock_field(spec: &LockSpec, pattern: &str) -> String {
    spec.entries().into_iter().find(|(p, _, _)| *p == pattern).map(|(_, _, f)| f).unwrap_or_else(|| "lock".into())
}

/// Locked couplings: all-or-nothing; a fully locked one is dropped and its
/// coupled joint held where the coupling puts it. Returns the couplings that remain.
pub(crate) fn apply_locks(
    decls: Vec<CouplingDecl>,
    locked: &mut BTreeMap<String, LockedJoint>,
    spec: &LockSpec,
    vsrc: &VariantSource,
    errors: &mut Vec<ModelError>,
) -> Vec<CouplingDecl> {
    let mut out = Vec::new();
    for d in decls {
        let dep = locked.get(&d.joint).cloned();
        let free: Vec<&str> =
            d.sources.iter().filter(|(s, _)| !locked.contains_key(s)).map(|(s, _)| s.as_str()).collect();
        let held: Vec<&LockedJoint> = d.sources.iter().filter_map(|(s, _)| locked.get(s)).collect();
        match (&dep, free.is_empty()) {
            (None, _) if held.is_empty() => out.push(d),
            (Some(l), true) => {
                let value = d.offset + d.sources.iter().map(|(s, a)| a * locked[s].value).sum::<f64>();
                let explicit = matches!(spec, LockSpec::Values(_));
                if explicit && (l.value - value).abs() > 1e-12 {
                    let f = lock_field(spec, &l.pattern);
                    errors.push(ModelError::Variant {
                        at: vsrc.locate_key(&f),
                        field: f,
                        message: format!(
                            "coupled joint `{}` is locked at {}, but its coupling ({}) holds it at {value} with its \
                             sources locked; give it that value",
                            d.joint, l.value, d.field
                        ),
                    });
                } else if let Some(e) = locked.get_mut(&d.joint) {
                    e.value = value;
                }
            }
            (Some(l), false) => {
                let f = lock_field(spec, &l.pattern);
                errors.push(ModelError::Variant {
                    at: vsrc.locate_key(&f),
                    field: f,
                    message: format!(
                        "`{}` is locked, but it is coupled ({}) to `{}`, which move{}; lock {} too, or unlock `{}`",
                        d.joint,
                        d.field,
                        free.join("`, `"),
                        if free.len() == 1 { "s" } else { "" },
                        if free.len() == 1 { "it" } else { "them" },
                        d.joint
                    ),
                });
            }
            (None, _) => {
                let l = held[0];
                let f = lock_field(spec, &l.pattern);
                errors.push(ModelError::Variant {
                    at: vsrc.locate_key(&f),
                    field: f,
                    message: format!(
                        "`{}` is locked, but `{}` follows it ({}) and is not locked; lock `{}` too (a coupled joint \
                         and its sources are locked together)",
                        l.joint, d.joint, d.field, d.joint
                    ),
                });
            }
        }
    }
    out
}
