//! Plans shared between runs: [`plan`] is [`holonomy_plan::plan`], computed
//! once per input. A spec's cases and modes often plan the same motion on
//! the same model from the same start and differ only in what the plan does
//! not read (the plant, its step, the gains: `beyond-return-ets7-plan`'s
//! four planning cases), and a plan takes seconds.
//!
//! The input is identified by its full text: the preview's
//! [`Preview::identity`](super::law::Preview) (its caller's guarantee that
//! equal identities are the same reference) and every other field of
//! [`PlanInput`], the model included, printed with `{:?}` (f64 prints the
//! shortest text that reads back to the same bits). A preview without an
//! identity is planned every time. The last [`KEPT`] inputs are kept; a
//! second run asking while the first plans waits for its result.
use std::sync::{Arc, Mutex, OnceLock};

use super::holonomy_plan::{self, Plan, PlanInput};

/// How many plans are kept (the oldest is dropped first).
pub const KEPT: usize = 16;

type Shared = Arc<OnceLock<Result<Arc<Plan>, String>>>;

static PLANS: Mutex<Vec<(String, Shared)>> = Mutex::new(Vec::new());

/// Everything the plan depends on, as text (None: the preview has no identity).
fn key(input: &PlanInput) -> Option<String> {
    let identity = input.preview.identity?;
    Some(format!(
        "{identity}\n{:?}\n{:?}\n{:?}\n{:?}\n{:?} {} {} {} {} {:?}",
        input.from.model,
        input.from.partition,
        input.from.rows,
        input.from.q0,
        input.preview.period,
        input.preview.ticks,
        input.basis,
        input.starts,
        input.seed,
        input.speed_weight,
    ))
}

/// The plan for `input`: computed, or shared with an earlier call of the same input.
pub fn plan(input: &PlanInput) -> Result<Arc<Plan>, String> {
    let Some(key) = key(input) else {
        return holonomy_plan::plan(input).map(Arc::new);
    };
    let cell = {
        let mut plans = PLANS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        match plans.iter().find(|(k, _)| *k == key) {
            Some((_, cell)) => cell.clone(),
            None => {
                if plans.len() >= KEPT {
                    plans.remove(0);
                }
                let cell = Shared::default();
                plans.push((key, cell.clone()));
                cell
            }
        }
    };
    cell.get_or_init(|| holonomy_plan::plan(input).map(Arc::new)).clone()
}
