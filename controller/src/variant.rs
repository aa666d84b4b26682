//! The robot-variant file (`models/<robot>.toml`): what a URDF cannot say.
//!
//! The base coordinates (the paper's Δξ, with their spring and damper):
//! either joints of the URDF or joints declared here and inserted above the
//! URDF's root; which joints are locked (held at a value and merged like
//! fixed joints); the joint groups the controller partitions by; couplings
//! between joints (`q_joint = offset + Σ coefficient·q_source`, e.g. Justin's
//! torso `q4 = -(q2 + q3)`) and the cables that realise them in the plant;
//! and named poses. The format is documented in `models/README.md`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VariantFile {
    pub name: String,
    /// The URDF, relative to the variant file.
    pub urdf: String,
    /// Gravity in the world frame, m/s².
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Base coordinates, root first.
    #[serde(default)]
    pub base: Vec<BaseSpec>,
    /// Joints held at a value and merged like fixed joints.
    #[serde(default)]
    pub lock: LockSpec,
    /// Links (names or glob patterns) whose non-physical inertias are
    /// repaired whatever the size of the repair, each with a warning giving
    /// it (without, only round-off is repaired and the rest is an error).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub repair_inertia: Vec<String>,
    /// Groups of independent joints, in controller order.
    #[serde(default)]
    pub groups: BTreeMap<String, Vec<String>>,
    #[serde(default)]
    pub coupling: Vec<CouplingSpec>,
    #[serde(default)]
    pub poses: BTreeMap<String, PoseSpec>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

/// A base coordinate: a URDF joint (then only `joint`, the spring and the
/// damper), or, when `joint` is not in the URDF, a joint declared here by
/// `type` and `axis` (and `pivot`), inserted above the URDF's root link.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaseSpec {
    pub joint: String,
    /// Declared base joint: its type.
    #[serde(rename = "type", default, skip_serializing_if = "Option::is_none")]
    pub joint_type: Option<BaseJointType>,
    /// Declared base joint: its axis in the URDF root link's frame (normalised).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// Declared base joint: a point on its axis in the URDF root link's frame, m (default the origin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pivot: Option<[f64; 3]>,
    /// Nm/rad (revolute) or N/m (prismatic); 0 for a free coordinate.
    pub stiffness: f64,
    /// Nm·s/rad or N·s/m.
    pub damping: f64,
    /// Rest position of the spring.
    #[serde(default)]
    pub rest: f64,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum BaseJointType {
    Revolute,
    Prismatic,
}

/// `q_joint = offset + Σ coefficient·q_source`. For a joint with a URDF
/// `<mimic>`, `sources` and `offset` may be left out (the mimic's are used)
/// and the entry only sets the cable.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CouplingSpec {
    pub joint: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources: Option<BTreeMap<String, f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// How the plant realises the coupling (a stiff cable); the controller's
    /// model treats the coupling as exact. Absent: chosen from the inertia
    /// at the joint (`cable.rs`).
    pub cable: Option<CableSpec>,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CableSpec {
    pub stiffness: f64,
    pub damping: f64,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    Deg,
    Rad,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    pub unit: AngleUnit,
    #[serde(default)]
    pub joints: BTreeMap<String, f64>,
}

/// `lock = ["*finger*", "caster*"]` (each matching joint held at 0 clamped
/// into its limits) or `lock = { "*wheel*" = 0.0, gripper = 0.02 }` (held at
/// the value, rad or m). Names or glob patterns: `*` any run of characters,
/// `?` one character.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LockSpec {
    List(Vec<String>),
    Values(BTreeMap<String, f64>),
}

impl Default for LockSpec {
    fn default() -> Self {
        LockSpec::List(Vec::new())
    }
}

impl LockSpec {
    /// (pattern, value if given, field path), in the file's order for a list.
    pub fn entries(&self) -> Vec<(&str, Option<f64>, String)> {
        match self {
            LockSpec::List(v) => v.iter().enumerate().map(|(i, p)| (p.as_str(), None, format!("lock[{i}]"))).collect(),
            LockSpec::Values(m) => m.iter().map(|(p, &x)| (p.as_str(), Some(x), format!("lock.{p}"))).collect(),
        }
    }
    pub fn is_empty(&self) -> bool {
        match self {
            LockSpec::List(v) => v.is_empty(),
            LockSpec::Values(m) => m.is_empty(),
        }
    }
}

impl<'de> Deserialize<'de> for LockSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<LockSpec, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = LockSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a list of joint names or patterns, or a table { pattern = value }")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<LockSpec, A::Error> {
                let mut v = Vec::new();
                while let Some(p) = a.next_element::<String>()? {
                    v.push(p);
                }
                Ok(LockSpec::List(v))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<LockSpec, A::Error> {
                let mut m = BTreeMap::new();
                while let Some((k, x)) = a.next_entry::<String, f64>()? {
                    m.insert(k, x);
                }
                Ok(LockSpec::Values(m))
            }
        }
        d.deserialize_any(V)
    }
}
