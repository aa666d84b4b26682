//! Validation of the options every law shares ([`ControllerConfig`]) against
//! a [`Model`], and their defaults. Every problem is a [`FieldError`] naming
//! its field; all of them are reported at once; nothing here panics on bad
//! input. A law's own parameters are checked by the law (see
//! [`super::law::LawSpec::build`]).

use super::{
    BaseState, CompensatingReference, ControllerConfig, KdFrom, KdPolicy, PinvWeights, VelocityTerm, DEFAULT_LAW,
    DEFAULT_SIGMA_THRESHOLD,
};
use crate::error::{did_you_mean, one_of, FieldError};
use crate::model::Model;
use crate::partition::Partition;

impl Default for ControllerConfig {
    /// The paper's choices (rns, desired velocities, regulate, measured base),
    /// double-diagonalised damping with ζ = 0.7, a 3 kHz period. Groups and
    /// Kp are empty and must be set.
    fn default() -> Self {
        ControllerConfig {
            law: DEFAULT_LAW.into(),
            params: toml::Table::new(),
            driven: Vec::new(),
            compensating: Vec::new(),
            kp: Vec::new(),
            kd: KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled },
            base_state: BaseState::Measured,
            velocity_term: VelocityTerm::Desired,
            compensating_reference: CompensatingReference::Regulate,
            sigma_threshold: DEFAULT_SIGMA_THRESHOLD,
            period: 1.0 / 3000.0,
            kd_stiffness: None,
            pinv_weights: PinvWeights::Identity,
            nulled_base: Vec::new(),
        }
    }
}

/// `field` must be finite and ≥ 0 (the check of every gain and rate).
pub fn non_negative(field: impl Into<String>, x: f64) -> Option<FieldError> {
    (!(x.is_finite() && x >= 0.0)).then(|| FieldError::new(field, format!("got {x}")).expected("a finite value ≥ 0"))
}

/// `field` must be finite and > 0.
pub fn positive(field: impl Into<String>, x: f64) -> Option<FieldError> {
    (!(x.is_finite() && x > 0.0)).then(|| FieldError::new(field, format!("got {x}")).expected("a finite value > 0"))
}

fn check_gains(errs: &mut Vec<FieldError>, field: &str, v: &[f64], names: &[&str]) {
    if v.len() != names.len() {
        errs.push(FieldError::new(field, format!("has {} values", v.len())).expected(format!(
            "{} values, one per actuated joint ({})",
            names.len(),
            names.join(", ")
        )));
        return;
    }
    for (i, &x) in v.iter().enumerate() {
        if let Some(e) = non_negative(format!("{field}[{i}]"), x) {
            errs.push(FieldError { message: format!("({}) {}", names[i], e.message), ..e });
        }
    }
}

fn check_groups(errs: &mut Vec<FieldError>, model: &Model, config: &ControllerConfig) {
    for (field, groups) in [("driven", &config.driven), ("compensating", &config.compensating)] {
        if groups.is_empty() {
            errs.push(FieldError::new(field, "names no group").expected("at least one group"));
        }
        let known: Vec<&str> = model.groups.iter().map(|g| g.name.as_str()).collect();
        for (i, g) in groups.iter().enumerate() {
            if model.group(g).is_err() {
                errs.push(
                    FieldError::new(format!("{field}[{i}]"), format!("unknown group `{g}`"))
                        .expected(format!("{} (groups of `{}`)", one_of(known.iter().copied()), model.name))
                        .hint(did_you_mean(g, known.iter().copied())),
                );
            } else if groups[..i].contains(g) {
                errs.push(FieldError::new(format!("{field}[{i}]"), format!("group `{g}` is named twice")));
            }
        }
    }
    for (i, g) in config.compensating.iter().enumerate() {
        if config.driven.contains(g) {
            errs.push(
                FieldError::new(format!("compensating[{i}]"), format!("group `{g}` is both driven and compensating"))
                    .expected("disjoint driven and compensating groups"),
            );
        }
    }
}

/// The partition of a configuration whose groups are known to be valid.
fn partition(errs: &mut Vec<FieldError>, model: &Model, config: &ControllerConfig) -> Option<Partition> {
    let driven: Vec<&str> = config.driven.iter().map(String::as_str).collect();
    let compensating: Vec<&str> = config.compensating.iter().map(String::as_str).collect();
    let part = match Partition::new(model, &driven, &compensating) {
        Ok(p) => p,
        Err(e) => {
            errs.push(FieldError::new("groups", e.to_string()));
            return None;
        }
    };
    // Groups are independent coordinates; distinct groups may still share joints.
    let names = model.independent_names();
    let mut seen = vec![false; model.nq()];
    for (set, idx) in [("driven", &part.r), ("compensating", &part.c)] {
        for &i in idx.iter() {
            if i < model.nb() {
                errs.push(FieldError::new(set, format!("joint `{}` is a base coordinate, not actuated", names[i])));
            } else if seen[i] {
                errs.push(FieldError::new(
                    set,
                    format!("joint `{}` belongs to more than one driven/compensating group", names[i]),
                ));
            }
            seen[i] = true;
        }
    }
    Some(part)
}

fn check_nulled_base(errs: &mut Vec<FieldError>, model: &Model, config: &ControllerConfig) {
    let base_names: Vec<&str> = model.base.iter().map(|b| b.joint.as_str()).collect();
    for (i, n) in config.nulled_base.iter().enumerate() {
        if !base_names.contains(&n.as_str()) {
            errs.push(
                FieldError::new(format!("nulled_base[{i}]"), format!("`{n}` is not a base coordinate"))
                    .expected(format!("{} (base coordinates of `{}`)", one_of(base_names.iter().copied()), model.name))
                    .hint(did_you_mean(n, base_names.iter().copied())),
            );
        } else if config.nulled_base[..i].contains(n) {
            errs.push(FieldError::new(format!("nulled_base[{i}]"), format!("`{n}` is named twice")));
        }
    }
}

/// Check the shared options of `config` against `model` and build the
/// partition; every problem is reported.
pub fn validate(model: &Model, config: &ControllerConfig) -> Result<Partition, Vec<FieldError>> {
    let mut errs = Vec::new();
    if model.nb() == 0 {
        errs.push(FieldError::new(
            "model",
            format!("model `{}` has no base coordinates: nothing to compensate", model.name),
        ));
        return Err(errs);
    }
    check_groups(&mut errs, model, config);
    let part = if errs.is_empty() { partition(&mut errs, model, config) } else { None };
    let names = model.independent_names();
    let actuated = &names[model.nb()..];
    check_gains(&mut errs, "kp", &config.kp, actuated);
    match &config.kd {
        KdPolicy::Constant { kd } => check_gains(&mut errs, "kd.kd", kd, actuated),
        KdPolicy::DoubleDiagonalization { zeta, from } => {
            errs.extend(positive("kd.zeta", *zeta));
            match (from, &config.kd_stiffness) {
                (KdFrom::Unscaled, Some(k)) => check_gains(&mut errs, "kd_stiffness", k, actuated),
                (KdFrom::Unscaled, None) => errs.push(
                    FieldError::new("kd.from", "`unscaled` without the unscaled stiffness")
                        .expected("kd_stiffness: the Kp before scaling, one per actuated joint"),
                ),
                (KdFrom::Scaled, _) => {}
            }
        }
    }
    if let Some(p) = &part {
        check_weights(&mut errs, config, p, model.nb());
    }
    errs.extend(non_negative("sigma_threshold", config.sigma_threshold));
    errs.extend(positive("period", config.period));
    check_nulled_base(&mut errs, model, config);
    match part {
        Some(p) if errs.is_empty() => Ok(p),
        _ => Err(errs),
    }
}

fn check_weights(errs: &mut Vec<FieldError>, config: &ControllerConfig, part: &Partition, nb: usize) {
    errs.extend(weights_errors("pinv_weights", &config.pinv_weights, config, part, nb));
}

/// What is wrong with pseudo-inverse weights `w` named `field` (the shared
/// `pinv_weights`, or a law's own weights): Kp weights need Kp > 0 on every
/// compensating joint, diagonal weights one positive value per compensating joint.
pub fn weights_errors(
    field: &str,
    w: &PinvWeights,
    config: &ControllerConfig,
    part: &Partition,
    nb: usize,
) -> Vec<FieldError> {
    let mut errs = Vec::new();
    let nc = part.c.len();
    match w {
        PinvWeights::Identity | PinvWeights::Inertia => {}
        PinvWeights::Kp => {
            for &i in &part.c {
                if config.kp.get(i - nb).is_some_and(|k| !(k.is_finite() && *k > 0.0)) {
                    errs.push(
                        FieldError::new(field, format!("Kp of compensating joint {} is {}", i - nb, config.kp[i - nb]))
                            .expected("Kp > 0 on every compensating joint (the weights are Kp)"),
                    );
                }
            }
        }
        PinvWeights::Diagonal(w) => {
            if w.len() != nc {
                errs.push(
                    FieldError::new(format!("{field}.diagonal"), format!("{} weights", w.len()))
                        .expected(format!("{nc}, one per compensating joint")),
                );
            }
            errs.extend(w.iter().enumerate().filter_map(|(i, x)| positive(format!("{field}.diagonal[{i}]"), *x)));
        }
    }
    errs
}

/// Indices of the base rows the compensation nulls (all when `nulled_base` is empty).
pub fn nulled_rows(model: &Model, config: &ControllerConfig) -> Vec<usize> {
    if config.nulled_base.is_empty() {
        (0..model.nb()).collect()
    } else {
        model.base.iter().enumerate().filter(|(_, b)| config.nulled_base.contains(&b.joint)).map(|(k, _)| k).collect()
    }
}
