//! Locked joints: the variant's `lock` list or table, resolved against the
//! URDF's joints.
//!
//! A locked joint is held at a value and merged like a fixed joint: its
//! child link (with everything fixed to it) becomes part of the parent body,
//! placed at the joint's transform at that value. It gets no coordinate, so
//! it needs no gain, and the plants see it as fixed. This is how a 101-joint
//! URDF (hands, wheels, casters, grippers) becomes the 15-joint model a
//! scenario drives, without editing the URDF.
//!
//! - `lock = ["*finger*", "caster*"]`: each matching joint is held at 0
//!   clamped into its limits (continuous joints at 0);
//! - `lock = { "*wheel*" = 0.0, gripper = 0.02 }`: held at the value (rad or
//!   m), which must lie within the joint's limits.
//!
//! Patterns are joint names or globs (`*` any run of characters, `?` one
//! character) matched against the URDF's non-fixed joints. A pattern that
//! matches nothing is an error (with a did-you-mean for a plain name), and so
//! is one that matches a base coordinate, or a joint two table entries give
//! different values. Joints of types the model cannot simulate (`floating`,
//! `planar`, `spherical`) may be locked, at their zero pose only: that is how
//! a URDF's own floating base joint is replaced by base coordinates declared
//! in the variant. Couplings and locks are checked together in
//! `model::couplings` (a coupled joint and its sources are locked together
//! or not at all; a locked dependent is held where its coupling puts it).

use std::collections::BTreeMap;

use crate::error::{hint_suffix, ModelError};
use crate::variant::LockSpec;
use crate::variant_source::VariantSource;

/// A joint the model holds fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct LockedJoint {
    pub joint: String,
    /// rad or m.
    pub value: f64,
    /// The `lock` entry that matched it.
    pub pattern: String,
}

/// `*` matches any run of characters (also none), `?` exactly one; the rest literally.
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let n: Vec<char> = name.chars().collect();
    // Iterative matcher with one backtrack point (the last `*`).
    let (mut i, mut j) = (0usize, 0usize);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    while i < p.len() && p[i] == '*' {
        i += 1;
    }
    i == p.len()
}

fn is_glob(p: &str) -> bool {
    p.contains(['*', '?'])
}

/// What the resolver needs to know about each URDF joint.
pub(crate) struct JointInfo<'a> {
    pub name: &'a str,
    pub kind: &'a urdf_rs::JointType,
    pub lower: f64,
    pub upper: f64,
}

impl JointInfo<'_> {
    fn limits(&self) -> (f64, f64) {
        match self.kind {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => (self.lower, self.upper),
            urdf_rs::JointType::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
            // Unsupported types: only their zero pose.
            _ => (0.0, 0.0),
        }
    }
}

/// Resolve the `lock` entries: joint name → locked joint, and every error.
pub(crate) fn resolve(
    spec: &LockSpec,
    joints: &[JointInfo<'_>],
    base: &[&str],
    vsrc: &VariantSource,
    errors: &mut Vec<ModelError>,
) -> BTreeMap<String, LockedJoint> {
    let mut out: BTreeMap<String, LockedJoint> = BTreeMap::new();
    let moving: Vec<&JointInfo> = joints.iter().filter(|j| *j.kind != urdf_rs::JointType::Fixed).collect();
    for (pattern, value, field) in spec.entries() {
        let at = vsrc.locate_key(&field);
        let err = |message: String| ModelError::Variant { at: at.clone(), field: field.clone(), message };
        let based: Vec<&str> = base.iter().copied().filter(|b| glob_match(pattern, b)).collect();
        if !based.is_empty() {
            errors.push(err(format!(
                "`{pattern}` matches base coordinate{} `{}`; base coordinates cannot be locked",
                if based.len() > 1 { "s" } else { "" },
                based.join("`, `")
            )));
            continue;
        }
        let matched: Vec<&&JointInfo> = moving.iter().filter(|j| glob_match(pattern, j.name)).collect();
        if matched.is_empty() {
            let fixed: Vec<&str> = joints.iter().filter(|j| glob_match(pattern, j.name)).map(|j| j.name).collect();
            let message = if !fixed.is_empty() {
                format!("`{pattern}` matches only fixed joints ({}); nothing to lock", fixed.join(", "))
            } else if is_glob(pattern) {
                format!("`{pattern}` matches no joint of the URDF")
            } else {
                format!("unknown joint `{pattern}`{}", hint_suffix(pattern, moving.iter().map(|j| j.name)))
            };
            errors.push(err(message));
            continue;
        }
        for j in matched {
            let (lo, hi) = j.limits();
            let v = match value {
                // 0 clamped into the limits (written out: `f64::clamp` panics on NaN bounds).
                None => {
                    if lo > 0.0 {
                        lo
                    } else if hi < 0.0 {
                        hi
                    } else {
                        0.0
                    }
                }
                Some(v) => {
                    if !(crate::error::in_range(v) && lo <= v && v <= hi) {
                        errors.push(err(format!(
                            "lock value {v} for `{}` is outside its limits [{lo}, {hi}]{}",
                            j.name,
                            if j.limits() == (0.0, 0.0) {
                                " (a joint of this type locks at its zero pose only)"
                            } else {
                                ""
                            }
                        )));
                        continue;
                    }
                    v
                }
            };
            if let Some(prev) = out.get(j.name) {
                if prev.value != v {
                    errors.push(err(format!(
                        "`{}` is also matched by `{}` with value {}; give each joint one value",
                        j.name, prev.pattern, prev.value
                    )));
                }
                continue;
            }
            out.insert(
                j.name.to_string(),
                LockedJoint { joint: j.name.to_string(), value: v, pattern: pattern.to_string() },
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs() {
        assert!(glob_match("*finger*", "left_finger_2"));
        assert!(glob_match("caster*", "caster_wheel"));
        assert!(!glob_match("caster*", "front_caster"));
        assert!(glob_match("j?", "j1") && !glob_match("j?", "j12"));
        assert!(glob_match("*", "") && glob_match("a*b*c", "axxbyyc") && !glob_match("a*b*c", "axxbyy"));
        assert!(glob_match("exact", "exact") && !glob_match("exact", "exactly"));
    }
}
