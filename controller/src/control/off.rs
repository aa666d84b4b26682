//! `off`: the augmented PD controller of eq. (11) without the compensating
//! feedforward (q̈_cᵈ = 0): the baseline every compensation is compared with.

use super::law::{BuildContext, ControlLaw, LawSpec, NoParams};
use super::{ControlError, Tick};
use crate::error::FieldError;

/// The registry entry.
pub fn spec() -> LawSpec {
    LawSpec::new("off", "augmented PD (eq. 11), no compensating feedforward", build)
}

fn build(_: &BuildContext, _: NoParams) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    Ok(Box::new(Off))
}

struct Off;

impl ControlLaw for Off {
    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        let v = tick.config().velocity_term;
        tick.dynamics(v)?;
        tick.feedforward()?;
        tick.pd()
    }
}
