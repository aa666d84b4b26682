//! The robot-variant file (`models/<robot>.toml`): what a URDF cannot say.
//!
//! Which URDF joints are base coordinates (the paper's Δξ, with their spring
//! and damper), the joint groups the controller partitions by, couplings
//! between joints (`q_joint = offset + Σ coefficient·q_source`, e.g. Justin's
//! torso `q4 = -(q2 + q3)`), and named poses. The format is documented in
//! `models/README.md`.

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

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaseSpec {
    pub joint: String,
    /// Nm/rad (revolute) or N/m (prismatic); 0 for a free coordinate.
    pub stiffness: f64,
    /// Nm·s/rad or N·s/m.
    pub damping: f64,
    /// Rest position of the spring.
    #[serde(default)]
    pub rest: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CouplingSpec {
    pub joint: String,
    pub sources: BTreeMap<String, f64>,
    #[serde(default)]
    pub offset: f64,
    /// How the plant realises the coupling (a stiff cable); the controller's
    /// model treats the coupling as exact.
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
