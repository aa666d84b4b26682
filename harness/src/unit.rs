//! The angle unit of spec fields (`unit = "deg"` or `"rad"`).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Angle unit; stated explicitly wherever angles are given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    Deg,
    Rad,
}

impl Unit {
    pub fn to_rad(self, v: f64) -> f64 {
        match self {
            Unit::Deg => v.to_radians(),
            Unit::Rad => v,
        }
    }
    /// A value in rad (or m) back in this unit, for messages.
    pub fn from_rad(self, v: f64) -> f64 {
        match self {
            Unit::Deg => v.to_degrees(),
            Unit::Rad => v,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::Deg => "deg",
            Unit::Rad => "rad",
        }
    }
}
