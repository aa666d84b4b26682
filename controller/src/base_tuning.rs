//! `base_modes`: a spring base given by its dynamics, natural frequency f and
//! damping ratio ζ, instead of its constants. For each sprung base
//! coordinate k, alone (the others held), at a named pose q with the base at
//! rest, the linearised equation is H_kk Δξ̈ + d Δξ̇ + (k + ∂g_k/∂q_k) Δξ = 0,
//! so with ω = 2π f:
//!
//! ```text
//! k = H_kk ω² − ∂g_k/∂q_k        (gravity's destabilising stiffness is −∂g_k/∂q_k > 0 to add)
//! d = 2 ζ H_kk ω
//! ```
//!
//! ∂g_k/∂q_k by a central difference of g with h = 1e-6 rad: g is smooth
//! (sines and cosines of q) and its truncation error h² g''' ≈ 1e-12 of
//! m·g·h is far below the model's uncertainty. On Justin at `arms_extended`
//! this gives 5.25e4 Nm/rad and 545 Nm·s/rad for 3 Hz and ζ = 0.1, the
//! variant's hand-derived 5.3e4 and 550 (models/README.md).
#![allow(non_snake_case)]

use crate::coupling::{crba_independent, gravity_independent};
use crate::data::Data;
use crate::error::{FieldError, ModelError};
use crate::independent_data::IndependentData;
use crate::model::{BaseModes, Model};

/// Set the stiffness and damping of every sprung base coordinate.
pub(crate) fn apply(model: &mut Model, modes: &BaseModes) -> Result<(), ModelError> {
    let Some(pose) = model.pose(&modes.pose).cloned() else {
        let names: Vec<&str> = model.poses.keys().map(String::as_str).collect();
        return Err(ModelError::Overrides(
            FieldError::new("base_modes.pose", format!("unknown pose `{}`", modes.pose))
                .expected(crate::error::one_of(names.iter().copied()))
                .hint(crate::error::did_you_mean(&modes.pose, names.iter().copied())),
        ));
    };
    let mut q = pose;
    for (k, b) in model.base.iter().enumerate() {
        q[k] = b.rest;
    }
    let (mut data, mut ind) = (Data::new(model), IndependentData::new(model));
    crba_independent(model, &mut data, &mut ind, q.as_slice());
    let H = ind.H.clone();
    let omega = 2.0 * std::f64::consts::PI * modes.frequency_hz;
    let h = 1e-6;
    let mut tuned = Vec::new();
    for (k, b) in model.base.iter().enumerate() {
        if b.stiffness == 0.0 {
            tuned.push((b.stiffness, b.damping));
            continue;
        }
        let mut g_at = |dq: f64| {
            let mut qq = q.clone();
            qq[k] += dq;
            gravity_independent(model, &mut data, &mut ind, qq.as_slice());
            ind.g[k]
        };
        let dg = (g_at(h) - g_at(-h)) / (2.0 * h);
        let H_kk = H[(k, k)];
        let stiffness = H_kk * omega * omega - dg;
        if !(stiffness.is_finite() && stiffness > 0.0) {
            return Err(ModelError::Overrides(
                FieldError::new(
                    "base_modes.frequency_hz",
                    format!("{} Hz needs a stiffness of {stiffness:.4e} for `{}`", modes.frequency_hz, b.joint),
                )
                .expected("a frequency at which the spring outweighs gravity's destabilising stiffness"),
            ));
        }
        tuned.push((stiffness, 2.0 * modes.damping_ratio * H_kk * omega));
    }
    for (b, (k, d)) in model.base.iter_mut().zip(tuned) {
        b.stiffness = k;
        b.damping = d;
    }
    Ok(())
}
