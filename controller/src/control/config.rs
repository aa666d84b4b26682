//! Validation of a [`ControllerConfig`] against a [`Model`], and defaults.
//! Every error is a [`ControlError::Config`] naming the field; nothing here
//! panics on bad input.

use super::VelocityTerm;
use super::{BaseState, CompensatingReference, ControlError, ControllerConfig, FeedbackTuning, KdPolicy, Mode};
use crate::model::Model;
use crate::partition::Partition;

impl Default for ControllerConfig {
    /// The paper's choices (rns, desired velocities, regulate, measured base),
    /// double-diagonalised damping with ζ = 0.7, a 3 kHz period. Groups and
    /// Kp are empty and must be set.
    fn default() -> Self {
        ControllerConfig {
            mode: Mode::Rns,
            driven: Vec::new(),
            compensating: Vec::new(),
            kp: Vec::new(),
            kd: KdPolicy::DoubleDiagonalization { zeta: 0.7 },
            base_state: BaseState::Measured,
            velocity_term: VelocityTerm::Desired,
            compensating_reference: CompensatingReference::Regulate,
            sigma_threshold: 1e-2,
            period: 1.0 / 3000.0,
            feedback: FeedbackTuning::default(),
            nulled_base: Vec::new(),
        }
    }
}

fn err(field: impl Into<String>, message: impl Into<String>) -> ControlError {
    ControlError::Config { field: field.into(), message: message.into() }
}

fn check_gains(field: &str, v: &[f64], n: usize, names: &[&str]) -> Result<(), ControlError> {
    if v.len() != n {
        return Err(err(
            field,
            format!("has {} values, the model has {n} actuated joints ({})", v.len(), names.join(", ")),
        ));
    }
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() || x < 0.0 {
            return Err(err(format!("{field}[{i}]"), format!("({}) must be finite and >= 0, got {x}", names[i])));
        }
    }
    Ok(())
}

/// Check `config` against `model` and build the partition.
pub fn validate(model: &Model, config: &ControllerConfig) -> Result<Partition, ControlError> {
    let nb = model.nb();
    if nb == 0 {
        return Err(err("model", format!("model `{}` has no base coordinates: nothing to compensate", model.name)));
    }
    let names = model.independent_names();
    let actuated = &names[nb..];
    let na = actuated.len();
    for (field, groups) in [("driven", &config.driven), ("compensating", &config.compensating)] {
        if groups.is_empty() {
            return Err(err(field, "names no group"));
        }
        for (i, g) in groups.iter().enumerate() {
            model.group(g).map_err(|e| err(format!("{field}[{i}]"), e.to_string()))?;
            if groups[..i].contains(g) {
                return Err(err(format!("{field}[{i}]"), format!("group `{g}` is named twice")));
            }
        }
    }
    for (i, g) in config.compensating.iter().enumerate() {
        if config.driven.contains(g) {
            return Err(err(format!("compensating[{i}]"), format!("group `{g}` is also driven")));
        }
    }
    let driven: Vec<&str> = config.driven.iter().map(String::as_str).collect();
    let compensating: Vec<&str> = config.compensating.iter().map(String::as_str).collect();
    let part = Partition::new(model, &driven, &compensating).map_err(|e| err("groups", e.to_string()))?;
    // Groups are independent coordinates; distinct groups may still share joints.
    let mut seen = vec![false; model.nq()];
    for (set, idx) in [("driven", &part.r), ("compensating", &part.c)] {
        for &i in idx.iter() {
            if i < nb {
                return Err(err(set, format!("joint `{}` is a base coordinate, not actuated", names[i])));
            }
            if seen[i] {
                return Err(err(
                    set,
                    format!("joint `{}` belongs to more than one driven/compensating group", names[i]),
                ));
            }
            seen[i] = true;
        }
    }
    check_gains("kp", &config.kp, na, actuated)?;
    match &config.kd {
        KdPolicy::Constant { kd } => check_gains("kd.kd", kd, na, actuated)?,
        KdPolicy::DoubleDiagonalization { zeta } => {
            if !(zeta.is_finite() && *zeta > 0.0) {
                return Err(err("kd.zeta", format!("must be finite and > 0, got {zeta}")));
            }
        }
    }
    if !(config.sigma_threshold.is_finite() && config.sigma_threshold >= 0.0) {
        return Err(err("sigma_threshold", format!("must be finite and >= 0, got {}", config.sigma_threshold)));
    }
    if !(config.period.is_finite() && config.period > 0.0) {
        return Err(err("period", format!("must be finite and > 0 s, got {}", config.period)));
    }
    let f = &config.feedback;
    for (field, x) in
        [("feedback.range_return_omega", f.range_return_omega), ("feedback.momentum_gain", f.momentum_gain)]
    {
        if !(x.is_finite() && x >= 0.0) {
            return Err(err(field, format!("must be finite and >= 0, got {x}")));
        }
    }
    let base_names: Vec<&str> = model.base.iter().map(|b| b.joint.as_str()).collect();
    for (i, n) in config.nulled_base.iter().enumerate() {
        if !base_names.contains(&n.as_str()) {
            return Err(err(
                format!("nulled_base[{i}]"),
                format!(
                    "`{n}` is not a base coordinate of `{}`{}",
                    model.name,
                    crate::error::hint_suffix(n, base_names.iter().copied())
                ),
            ));
        }
        if config.nulled_base[..i].contains(n) {
            return Err(err(format!("nulled_base[{i}]"), format!("`{n}` is named twice")));
        }
    }
    if config.mode == Mode::RnsFeedback && !config.nulled_base.is_empty() && config.nulled_base.len() != nb {
        return Err(err(
            "nulled_base",
            "rns_feedback nulls every base coordinate; a subset is not supported in this mode",
        ));
    }
    Ok(part)
}

/// Indices of the base rows the compensation nulls (all when `nulled_base` is empty).
pub(crate) fn nulled_rows(model: &Model, config: &ControllerConfig) -> Vec<usize> {
    if config.nulled_base.is_empty() {
        (0..model.nb()).collect()
    } else {
        model.base.iter().enumerate().filter(|(_, b)| config.nulled_base.contains(&b.joint)).map(|(k, _)| k).collect()
    }
}
