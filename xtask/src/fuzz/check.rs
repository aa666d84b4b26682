//! The checks of one input, in-process: no panic; a rejection whose every
//! error carries a location; an accepted input that can run.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rns_controller::control::Registry;
use rns_controller::{coupling, crba, gravity, Data, Model, ModelOverrides};
use rns_harness::criteria::Bound;
use rns_harness::overrides::Set;
use rns_harness::validate::{self, LoadOptions, Models, Scenario};

use super::gen::Input;

pub enum Verdict {
    Accepted,
    Rejected,
    Finding(String),
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Verdict::Accepted => write!(f, "accepted"),
            Verdict::Rejected => write!(f, "rejected with located errors"),
            Verdict::Finding(w) => write!(f, "FINDING: {w}"),
        }
    }
}

/// A model load: the model, or the loader's message.
type Loaded = Result<Arc<Model>, String>;

/// Each model loaded once (by variant path and overrides), then shared.
#[derive(Default)]
struct Cache {
    models: Mutex<HashMap<(PathBuf, String), Loaded>>,
}

/// Beyond this many entries the cache starts over (mutated overrides make new keys).
const CACHE_LIMIT: usize = 512;

impl Models for Cache {
    fn load(&self, path: &Path, overrides: &ModelOverrides) -> Loaded {
        let key = (path.to_path_buf(), format!("{overrides:?}"));
        if let Some(hit) = self.models.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
            return hit.clone();
        }
        let loaded = validate::FromDisk.load(path, overrides);
        let mut map = self.models.lock().unwrap_or_else(|e| e.into_inner());
        if map.len() >= CACHE_LIMIT {
            map.clear();
        }
        map.insert(key, loaded.clone());
        loaded
    }
}

pub struct Checker {
    registry: Registry,
    cache: Cache,
}

impl Checker {
    pub fn new() -> Checker {
        Checker { registry: Registry::builtin(), cache: Cache::default() }
    }

    /// The verdict, a panic caught as a finding.
    pub fn run(&self, input: &Input) -> Verdict {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.verdict(input))) {
            Ok(v) => v,
            Err(p) => Verdict::Finding(format!("panic: {}", rns_harness::runner::panic_message(p.as_ref()))),
        }
    }

    pub fn verdict(&self, input: &Input) -> Verdict {
        match input {
            Input::Spec { file, text, sets } => self.spec(file, text, sets),
            Input::Model { urdf_path, urdf, variant_path, variant, overrides } => {
                model(urdf_path, urdf, variant_path, variant, overrides)
            }
            Input::Set(s) => match Set::parse(s) {
                Ok(_) => Verdict::Accepted,
                Err(e) if e.starts_with("--set `") => Verdict::Rejected,
                Err(e) => Verdict::Finding(format!("a --set error that does not name the argument: {e}")),
            },
        }
    }

    fn spec(&self, file: &Path, text: &str, sets: &[String]) -> Verdict {
        let mut parsed = Vec::new();
        for s in sets {
            match Set::parse(s) {
                Ok(x) => parsed.push(x),
                Err(_) => return Verdict::Rejected,
            }
        }
        let opts = LoadOptions { models: &self.cache, ..LoadOptions::new(&self.registry) };
        match validate::load_str_with_options(file, text.to_string(), &parsed, &opts) {
            Ok(cases) => cases.iter().find_map(runnable).map(Verdict::Finding).unwrap_or(Verdict::Accepted),
            Err(errs) => {
                if errs.0.is_empty() {
                    return Verdict::Finding("a rejection without an error".into());
                }
                match errs.0.iter().find(|e| e.line.is_none() && e.path.is_empty()) {
                    Some(e) => Verdict::Finding(format!("an error without a location: {e}")),
                    None => Verdict::Rejected,
                }
            }
        }
    }
}

/// What is wrong with an accepted scenario that would fail or mislead at run time, if anything.
fn runnable(sc: &Scenario) -> Option<String> {
    let name = &sc.name;
    let d = sc.spec.scenario.duration;
    if !(sc.period.is_finite() && sc.period > 0.0) {
        return Some(format!("{name}: accepted with control period {}", sc.period));
    }
    if !(d.is_finite() && d > 0.0) || (d > rns_harness::spec::MAX_DURATION && !sc.spec.scenario.allow_long) {
        return Some(format!("{name}: accepted with duration {d} s"));
    }
    if sc.ticks as f64 > rns_harness::spec::MAX_TICKS {
        return Some(format!("{name}: accepted with {} ticks", sc.ticks));
    }
    if let Err(e) = rns_harness::plant::steps_per_period(sc.period, sc.plant.dt) {
        return Some(format!("{name}: accepted, but the plant would refuse the period: {e}"));
    }
    if let Some(i) = sc.q0.iter().position(|x| !x.is_finite()) {
        return Some(format!("{name}: accepted with q0[{i}] = {}", sc.q0[i]));
    }
    let nd = sc.layout.driven.len();
    let (mut q, mut qd, mut qdd) = (vec![0.0; nd], vec![0.0; nd], vec![0.0; nd]);
    let mut times = vec![0.0, d];
    for j in &sc.trajectory.joints {
        for p in &j.pieces {
            times.extend([p.t0, 0.5 * (p.t0 + p.t1), p.t1 - 1e-9 * (p.t1 - p.t0)]);
        }
    }
    for t in times {
        sc.trajectory.eval(t, &mut q, &mut qd, &mut qdd);
        if !q.iter().chain(&qd).chain(&qdd).all(|x| x.is_finite()) {
            return Some(format!("{name}: accepted with a non-finite reference at t = {t}"));
        }
    }
    for w in &sc.phases.windows {
        if !(w.start.is_finite() && w.end.is_finite() && w.start <= w.end) {
            return Some(format!("{name}: accepted with phase `{}` = [{}, {})", w.name, w.start, w.end));
        }
    }
    for c in &sc.criteria {
        let ok = match c.bound {
            Bound::AtLeast(b) | Bound::AtMost(b) => b.is_finite(),
            Bound::Between(a, b) => a.is_finite() && b.is_finite() && a <= b,
        };
        if !ok {
            return Some(format!("{name}: accepted with criterion `{}` bound {:?}", c.name, c.bound));
        }
    }
    if let Some(f) = &sc.spec.faults {
        if let Some(e) = f.validate(&sc.layout.actuated, d).first() {
            return Some(format!("{name}: accepted with a bad fault: {e}"));
        }
    }
    None
}

/// A model: loaded with every number finite and finite dynamics, or rejected with located errors.
fn model(urdf_path: &Path, urdf: &str, variant_path: &Path, variant: &str, overrides: &ModelOverrides) -> Verdict {
    match Model::from_texts(urdf, urdf_path, variant, variant_path, overrides) {
        Ok(m) => match model_is_finite(&m) {
            Some(what) => Verdict::Finding(format!("model accepted with {what}")),
            None => Verdict::Accepted,
        },
        Err(e) => {
            let files = [urdf_path.display().to_string(), variant_path.display().to_string()];
            // Per error (a quoted name may hold a line break): it starts with `file:line`.
            let located = |text: &str| {
                text.starts_with("overrides: ")
                    || files.iter().any(|f| {
                        text.strip_prefix(f.as_str())
                            .and_then(|r| r.strip_prefix(':'))
                            .is_some_and(|r| r.starts_with(|c: char| c.is_ascii_digit()))
                    })
            };
            let texts: Vec<String> = e.iter().map(|x| x.to_string()).collect();
            match texts.iter().find(|t| !located(t)) {
                Some(t) => Verdict::Finding(format!("a model error without file:line: {t}")),
                None if texts.is_empty() => Verdict::Finding("a model rejection without an error".into()),
                None => Verdict::Rejected,
            }
        }
    }
}

/// A non-finite number the model would compute with (gravity, base springs,
/// poses, H and g at zero and at every pose), if any.
fn model_is_finite(m: &Model) -> Option<String> {
    if !m.gravity.iter().all(|x| x.is_finite()) {
        return Some(format!("gravity {:?}", m.gravity));
    }
    for b in &m.base {
        if ![b.stiffness, b.damping, b.rest].iter().all(|x| x.is_finite()) {
            return Some(format!("base `{}`: k {}, d {}, rest {}", b.joint, b.stiffness, b.damping, b.rest));
        }
    }
    let mut data = Data::new(m);
    let zero = nalgebra::DVector::zeros(m.nq());
    let configurations = std::iter::once(("zero", &zero)).chain(m.poses.iter().map(|(n, q)| (n.as_str(), q)));
    for (name, q_ind) in configurations {
        if !q_ind.iter().all(|x| x.is_finite()) {
            return Some(format!("pose `{name}` not finite"));
        }
        let mut q = nalgebra::DVector::zeros(m.nq_full());
        coupling::expand_position(m, q_ind.as_slice(), &mut q);
        crba::crba(m, &mut data, q.as_slice());
        gravity::gravity(m, &mut data, q.as_slice());
        if !(data.H.iter().all(|x| x.is_finite()) && data.g.iter().all(|x| x.is_finite())) {
            return Some(format!("non-finite H or g at pose `{name}`"));
        }
    }
    None
}
