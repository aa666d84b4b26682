//! The controller: one control law (a [`ControlLaw`] from the [`Registry`])
//! on the model it believes in, and the tick every law shares: check the
//! inputs, load the measured state and the driven reference, let the law
//! fill the torques, add them, compute the diagnostics (the predicted base
//! reaction on request, [`Controller::predict_base_reaction`]). Allocation-free
//! after the first tick.

use std::sync::Arc;

use nalgebra::DVector;

use super::law::{BuildContext, ControlLaw, PlanContext, Preview};
use super::registry::Registry;
use super::steps::{Tick, Workspace};
use super::{BaseState, ControlError, ControllerConfig, Diagnostics, Measured, Output, Reference};
use crate::error::{did_you_mean, one_of, FieldError};
use crate::model::Model;
use crate::partition::Partition;

/// The controller: its Model (the belief), its law and a preallocated
/// workspace. The configuration is read-only after [`Controller::new`]
/// (build a new controller to change it).
pub struct Controller {
    ws: Workspace,
    law: Box<dyn ControlLaw>,
    out: Output,
    initialised: bool,
    /// The state of `out`'s predicted base reaction.
    prediction: Prediction,
    /// The time of the last tick.
    t: f64,
}

/// Whether the last tick's predicted base reaction is in the output.
#[derive(Clone, Copy, PartialEq)]
enum Prediction {
    /// No tick has finished (or the last one failed).
    NoTick,
    Pending,
    Done,
}

fn check_len(t: f64, name: &str, v: &[f64], n: usize) -> Result<(), ControlError> {
    if v.len() != n {
        return Err(ControlError::Runtime { t, message: format!("{name} has length {}, expected {n}", v.len()) });
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(ControlError::Runtime { t, message: format!("{name}[{i}] is not finite ({})", v[i]) });
    }
    Ok(())
}

/// Check the shared options and build the law (errors name their fields;
/// the law's own under `law.<name>`).
fn build_law(
    model: &Model,
    config: &ControllerConfig,
    registry: &Registry,
) -> Result<(Partition, Box<dyn ControlLaw>), ControlError> {
    let shared = super::config::validate(model, config);
    let Some(spec) = registry.get(&config.law) else {
        let names: Vec<&str> = registry.names().collect();
        let mut errs = shared.err().unwrap_or_default();
        errs.push(
            FieldError::new("law", format!("unknown control law `{}`", config.law))
                .expected(format!("a registered law: {}", one_of(names.iter().copied())))
                .hint(did_you_mean(&config.law, names.iter().copied())),
        );
        return Err(ControlError::Config(errs));
    };
    let partition = shared.map_err(ControlError::Config)?;
    let ctx = BuildContext { model, partition: &partition, config };
    let law = spec.build(&ctx, &config.params).map_err(|errs| {
        ControlError::Config(errs.into_iter().map(|e| e.under(&format!("law.{}", spec.name))).collect())
    })?;
    Ok((partition, law))
}

impl Controller {
    /// Validate the configuration against the model with the built-in laws
    /// (all errors are [`ControlError::Config`], each naming its field).
    pub fn validate(model: &Model, config: &ControllerConfig) -> Result<(), ControlError> {
        build_law(model, config, &Registry::builtin()).map(|_| ())
    }

    /// Validate against the laws of `registry`.
    pub fn validate_with(model: &Model, config: &ControllerConfig, registry: &Registry) -> Result<(), ControlError> {
        build_law(model, config, registry).map(|_| ())
    }

    /// A controller running one of the built-in laws.
    pub fn new(model: impl Into<Arc<Model>>, config: ControllerConfig) -> Result<Controller, ControlError> {
        Controller::with_registry(model, config, &Registry::builtin())
    }

    /// A controller running a law of `registry`.
    pub fn with_registry(
        model: impl Into<Arc<Model>>,
        config: ControllerConfig,
        registry: &Registry,
    ) -> Result<Controller, ControlError> {
        let model = model.into();
        let (partition, law) = build_law(&model, &config, registry)?;
        let (nb, na, nc) = (model.nb(), model.nq() - model.nb(), partition.c.len());
        let out = Output {
            tau: DVector::zeros(na),
            tau_ff: DVector::zeros(na),
            tau_fb: DVector::zeros(na),
            q_des: DVector::zeros(na),
            qd_des: DVector::zeros(na),
            diagnostics: Diagnostics {
                sigma_min: 0.0,
                condition: f64::INFINITY,
                damped: false,
                predicted_base_reaction: DVector::zeros(nb),
                qdd_c: DVector::zeros(nc),
                base_reaction_ff: DVector::zeros(nb),
                sigma_max: 0.0,
            },
        };
        Ok(Controller {
            ws: Workspace::new(model, partition, config),
            law,
            out,
            initialised: false,
            prediction: Prediction::NoTick,
            t: 0.0,
        })
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.ws.model
    }
    pub fn config(&self) -> &ControllerConfig {
        &self.ws.config
    }
    pub fn partition(&self) -> &Partition {
        &self.ws.partition
    }

    /// Capture the initial measured state: the compensating (and held)
    /// joints' desired pose is their initial one. A state of the wrong shape
    /// is ignored here and reported by the next [`Controller::tick`] (which
    /// resets itself on its first call when `reset` was not called).
    pub fn reset(&mut self, measured: &Measured) {
        if measured.q.len() != self.ws.na {
            self.initialised = false;
            return;
        }
        self.ws.reset(measured.q);
        self.law.reset(measured.q, &self.ws.partition);
        self.initialised = true;
    }

    /// Reset to `measured` and let the law plan the run ahead
    /// ([`ControlLaw::plan`]) from the driven reference `preview`. Optional:
    /// only a law that plans needs it (it says so on its first tick).
    pub fn plan(&mut self, measured: &Measured, preview: &Preview) -> Result<(), ControlError> {
        let (nb, na) = (self.ws.nb, self.ws.na);
        check_len(0.0, "measured.q", measured.q, na)?;
        let mut q0 = vec![0.0; nb + na];
        if measured.base_q.len() == nb {
            q0[..nb].copy_from_slice(measured.base_q);
        }
        q0[nb..].copy_from_slice(measured.q);
        self.reset(measured);
        let ctx = PlanContext {
            model: &self.ws.model,
            partition: &self.ws.partition,
            config: &self.ws.config,
            q0: &q0,
            preview,
        };
        self.law.plan(&ctx)
    }

    /// The last tick's output.
    pub fn output(&self) -> &Output {
        &self.out
    }

    fn check_inputs(&self, t: f64, m: &Measured, r: &Reference) -> Result<(), ControlError> {
        let (nb, na, nr) = (self.ws.nb, self.ws.na, self.ws.partition.r.len());
        if !t.is_finite() {
            return Err(ControlError::Runtime { t, message: "t is not finite".into() });
        }
        check_len(t, "measured.q", m.q, na)?;
        check_len(t, "measured.qd", m.qd, na)?;
        let zero_ok = self.ws.config.base_state == BaseState::AssumedZero;
        for (name, v) in [("measured.base_q", m.base_q), ("measured.base_qd", m.base_qd)] {
            if !(zero_ok && v.is_empty()) {
                check_len(t, name, v, nb)?;
            }
        }
        check_len(t, "reference.q_r", r.q_r, nr)?;
        check_len(t, "reference.qd_r", r.qd_r, nr)?;
        check_len(t, "reference.qdd_r", r.qdd_r, nr)?;
        Ok(())
    }

    /// One control tick; allocation-free after the first call (errors
    /// allocate their message).
    pub fn tick(&mut self, t: f64, measured: &Measured, reference: &Reference) -> Result<&Output, ControlError> {
        self.prediction = Prediction::NoTick;
        self.check_inputs(t, measured, reference)?;
        if !self.initialised {
            self.reset(measured);
        }
        self.ws.begin(measured, reference, &mut self.out);
        let mut tick = Tick { ws: &mut self.ws, t, measured: *measured, reference: *reference, out: &mut self.out };
        self.law.tick(&mut tick)?;
        tick.finish()?;
        self.t = t;
        self.prediction = Prediction::Pending;
        Ok(&self.out)
    }

    /// The last tick's output with its predicted base reaction
    /// (`diagnostics.predicted_base_reaction`, NaN after [`Controller::tick`]
    /// until this is called): computed on the first call after a tick, from
    /// what the tick left in the workspace (its H and τ_fb, and H_aa's
    /// Cholesky factor where a double-diagonalised Kd or the law made one;
    /// otherwise the trailing LTL factor of H is made here); allocation-free.
    /// A diagnostic, not needed for τ: a loop records it when it logs
    /// (the harness on every tick). Errors before the first successful tick,
    /// or if H_aa is not positive definite.
    pub fn predict_base_reaction(&mut self) -> Result<&Output, ControlError> {
        match self.prediction {
            Prediction::Done => {}
            Prediction::NoTick => {
                return Err(ControlError::Runtime {
                    t: self.t,
                    message: "no tick to predict the base reaction of (the last one failed, or none ran)".into(),
                })
            }
            Prediction::Pending => {
                self.ws.predict_base_reaction(self.t, &mut self.out)?;
                self.prediction = Prediction::Done;
            }
        }
        Ok(&self.out)
    }
}
