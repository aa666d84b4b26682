//! Parameter overrides applied before a model is built, and their one
//! validator: how the plant's truth or the controller's belief differ from
//! the nominal URDF (mass scales, unmodelled links, payloads, base spring
//! scales, gravity). A scenario file carries them (the harness derives its
//! schema from these types with the `schema` feature).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{did_you_mean, FieldError};

/// Parameter changes applied before the model is built: how the plant's truth
/// or the controller's belief differ from the nominal URDF.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ModelOverrides {
    /// Scale on every link's mass and inertia (finite, > 0).
    #[serde(default)]
    pub mass_scale: Option<f64>,
    /// Scale on the named links' mass and inertia, applied after `mass_scale`
    /// (finite, >= 0; 0 drops the link's mass).
    #[serde(default)]
    pub link_mass_scale: BTreeMap<String, f64>,
    /// Links whose mass is not modelled (dropped), e.g. hands and head.
    #[serde(default)]
    pub unmodelled: Vec<String>,
    /// Extra masses fixed to links (a carried object, an unmodelled tool).
    #[serde(default)]
    pub payloads: Vec<Payload>,
    /// Scale on every base coordinate's spring stiffness (finite, > 0).
    #[serde(default)]
    pub base_stiffness_scale: Option<f64>,
    /// Scale on every base coordinate's damping (finite, > 0).
    #[serde(default)]
    pub base_damping_scale: Option<f64>,
    /// Gravity in the world frame replacing the variant's, m/s².
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    /// Moves the pivot of the base coordinates by this vector, m, in the root
    /// frame, without moving the robot: e.g. `[0, 0, 0.3]` puts a floor-level
    /// spring base's rotation axes 0.3 m higher.
    #[serde(default)]
    pub base_pivot: Option<[f64; 3]>,
    /// Sets every sprung base coordinate's stiffness and damping for a natural
    /// frequency and damping ratio at a named pose (each coordinate alone, the
    /// others held; gravity's destabilising stiffness included).
    #[serde(default)]
    pub base_modes: Option<BaseModes>,
}

/// A spring base given by its dynamics instead of its constants: for base
/// coordinate k at `pose`, k_k = H_kk ω² − ∂g_k/∂q_k and d_k = 2ζ H_kk ω,
/// ω = 2π·`frequency_hz`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BaseModes {
    /// Natural frequency, Hz (finite, > 0).
    pub frequency_hz: f64,
    /// Damping ratio (finite, ≥ 0).
    pub damping_ratio: f64,
    /// A named pose of the variant at which H and g are taken.
    pub pose: String,
}

/// A rigid mass fixed to a link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// The link it is fixed to (any link of the model, virtual base links included).
    pub link: String,
    /// Mass, kg (finite, >= 0; 0 adds nothing).
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    #[serde(default)]
    pub com: [f64; 3],
    /// Principal moments about the CoM along the link axes, kg·m² (finite,
    /// >= 0, triangle inequality; all 0 for a point mass).
    #[serde(default)]
    pub inertia: [f64; 3],
}

impl ModelOverrides {
    /// Every problem with these overrides, for a model whose links are
    /// `links`; field paths are relative to the overrides table
    /// (`payloads[0].mass`, `link_mass_scale.hand`). Empty: valid.
    pub fn validate(&self, links: &[&str]) -> Vec<FieldError> {
        let mut out = Vec::new();
        let unknown = |field: String, link: &str| -> Option<FieldError> {
            (!links.contains(&link)).then(|| {
                FieldError::new(field, format!("unknown link `{link}`"))
                    .expected("a link of the robot (its URDF's links and virtual base links)")
                    .hint(did_you_mean(link, links.iter().copied()))
            })
        };
        let scale = |field: &str, v: Option<f64>, zero_ok: bool| -> Option<FieldError> {
            let v = v?;
            let ok = v.is_finite() && if zero_ok { v >= 0.0 } else { v > 0.0 };
            (!ok).then(|| FieldError::new(field, format!("scale {v}")).expected(if zero_ok { "≥ 0" } else { "> 0" }))
        };
        out.extend(scale("mass_scale", self.mass_scale, false));
        for (link, &s) in &self.link_mass_scale {
            let field = format!("link_mass_scale.{link}");
            out.extend(unknown(field.clone(), link));
            out.extend(scale(&field, Some(s), true));
        }
        for (i, link) in self.unmodelled.iter().enumerate() {
            out.extend(unknown(format!("unmodelled[{i}]"), link));
        }
        for (i, p) in self.payloads.iter().enumerate() {
            out.extend(p.validate(links).into_iter().map(|e| e.under(&format!("payloads[{i}]"))));
        }
        out.extend(scale("base_stiffness_scale", self.base_stiffness_scale, false));
        out.extend(scale("base_damping_scale", self.base_damping_scale, false));
        if let Some(g) = self.gravity {
            if !g.iter().all(|x| x.is_finite()) {
                out.push(FieldError::new("gravity", format!("gravity {g:?}")).expected("three finite values, m/s²"));
            }
        }
        if let Some(p) = self.base_pivot {
            if !p.iter().all(|x| x.is_finite()) {
                out.push(FieldError::new("base_pivot", format!("offset {p:?}")).expected("three finite values, m"));
            }
        }
        if let Some(m) = &self.base_modes {
            if !(m.frequency_hz.is_finite() && m.frequency_hz > 0.0) {
                out.push(
                    FieldError::new("base_modes.frequency_hz", format!("{} Hz", m.frequency_hz)).expected("> 0 Hz"),
                );
            }
            if !(m.damping_ratio.is_finite() && m.damping_ratio >= 0.0) {
                out.push(FieldError::new("base_modes.damping_ratio", format!("{}", m.damping_ratio)).expected("≥ 0"));
            }
            for (field, set) in
                [("base_stiffness_scale", self.base_stiffness_scale), ("base_damping_scale", self.base_damping_scale)]
            {
                if set.is_some() {
                    out.push(
                        FieldError::new(field, "given together with base_modes")
                            .expected("either base_modes or the base scales"),
                    );
                }
            }
        }
        out
    }
}

impl Payload {
    /// Problems with this payload; field paths relative to it.
    pub fn validate(&self, links: &[&str]) -> Vec<FieldError> {
        let mut out = Vec::new();
        if !links.contains(&self.link.as_str()) {
            out.push(
                FieldError::new("link", format!("unknown link `{}`", self.link))
                    .expected("a link of the robot (its URDF's links and virtual base links)")
                    .hint(did_you_mean(&self.link, links.iter().copied())),
            );
        }
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            out.push(FieldError::new("mass", format!("mass {}", self.mass)).expected("≥ 0 kg"));
        }
        if !self.com.iter().all(|x| x.is_finite()) {
            out.push(FieldError::new("com", format!("com {:?}", self.com)).expected("three finite values, m"));
        }
        let [a, b, c] = self.inertia;
        if !self.inertia.iter().all(|x| x.is_finite() && *x >= 0.0) {
            out.push(FieldError::new("inertia", format!("inertia {:?}", self.inertia)).expected("≥ 0 kg·m²"));
        } else if a + b < c || b + c < a || a + c < b {
            out.push(
                FieldError::new(
                    "inertia",
                    format!("principal moments {:?} violate the triangle inequality", self.inertia),
                )
                .expected("I_a + I_b ≥ I_c for every order"),
            );
        } else if self.mass == 0.0 && self.inertia != [0.0; 3] {
            out.push(
                FieldError::new("inertia", "a zero mass with a non-zero inertia")
                    .expected("a mass > 0, or a zero inertia"),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_problem_is_reported_with_its_path() {
        let ov = ModelOverrides {
            mass_scale: Some(0.0),
            link_mass_scale: [("hnad".to_string(), -1.0)].into(),
            unmodelled: vec!["head".into(), "haed".into()],
            payloads: vec![
                Payload { link: "hand".into(), mass: 0.0, com: [0.0; 3], inertia: [0.0; 3] },
                Payload { link: "hand".into(), mass: 0.0, com: [0.0; 3], inertia: [0.1, 0.1, 0.1] },
                Payload { link: "hand".into(), mass: -1.0, com: [f64::NAN, 0.0, 0.0], inertia: [0.1, 0.1, 0.5] },
            ],
            base_stiffness_scale: Some(f64::INFINITY),
            base_damping_scale: None,
            gravity: Some([0.0, 0.0, f64::NAN]),
            base_pivot: None,
            base_modes: None,
        };
        let e: Vec<String> = ov.validate(&["hand", "head"]).iter().map(|e| e.to_string()).collect();
        let want = [
            "mass_scale: scale 0 (expected > 0)",
            "link_mass_scale.hnad: unknown link `hnad` (expected a link of the robot (its URDF's links and virtual base links)) (did you mean `head`?)",
            "link_mass_scale.hnad: scale -1 (expected ≥ 0)",
            "unmodelled[1]: unknown link `haed` (expected a link of the robot (its URDF's links and virtual base links)) (did you mean `hand`?)",
            "payloads[1].inertia: a zero mass with a non-zero inertia (expected a mass > 0, or a zero inertia)",
            "payloads[2].mass: mass -1 (expected ≥ 0 kg)",
            "payloads[2].com: com [NaN, 0.0, 0.0] (expected three finite values, m)",
            "payloads[2].inertia: principal moments [0.1, 0.1, 0.5] violate the triangle inequality (expected I_a + I_b ≥ I_c for every order)",
            "base_stiffness_scale: scale inf (expected > 0)",
            "gravity: gravity [0.0, 0.0, NaN] (expected three finite values, m/s²)",
        ];
        assert_eq!(e, want);
        assert!(ModelOverrides::default().validate(&[]).is_empty());
    }
}
