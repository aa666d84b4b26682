//! `rns`: the paper's Reaction Null Space feedforward, eqs. (10), (13), (14):
//! the compensating subsystem is commanded q̈_cᵈ = −H_bc⁺ (H_br q̈_rᵈ + c_b) and
//! the whole system the augmented PD of eq. (11) around it. With
//! `compensating_reference = "track"` the compensating reference integrates
//! q̈_cᵈ ([`super::track`]).

use super::law::{BuildContext, ControlLaw, LawSpec, NoParams};
use super::track::TrackedReference;
use super::{ControlError, Tick};
use crate::error::FieldError;
use crate::partition::Partition;

/// The registry entry.
pub fn spec() -> LawSpec {
    LawSpec::new("rns", "the paper's Reaction Null Space feedforward (eqs. 10, 13, 14)", build)
}

fn build(ctx: &BuildContext, _: NoParams) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    Ok(Box::new(Rns { track: TrackedReference::new(ctx.config.compensating_reference, ctx.nc()) }))
}

struct Rns {
    track: TrackedReference,
}

impl ControlLaw for Rns {
    fn reset(&mut self, q_a: &[f64], partition: &Partition) {
        self.track.reset(q_a, partition);
    }

    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        self.track.apply(tick);
        let v = tick.config().velocity_term;
        tick.dynamics(v)?;
        tick.rns_acceleration()?;
        tick.feedforward()?;
        tick.pd()?;
        self.track.integrate(tick)
    }
}
