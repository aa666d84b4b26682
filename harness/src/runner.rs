//! The closed loop: for each scenario and mode, build the plant (truth) and
//! the controller (belief), run at the control rate, record a [`Trace`].
//!
//! One tick k (t = k·period, computed from k so that time does not drift):
//! read the sensors, evaluate the driven reference, `Controller::tick`,
//! record every signal of the table, then `Plant::step(τ, period)` (the
//! plant integrates period / dt steps of its own dt, torques held). Runs are
//! independent, so running them on any number of threads gives bitwise the
//! same traces.
//!
//! Before the first tick, the sampled loop is checked at the initial state
//! ([`crate::loop_stability`]); what it finds goes to [`Run::warnings`].
//!
//! Faults (`[faults]`, [`crate::faults`]) sit between the two: the
//! controller reads the injector's readings, the plant gets the injector's
//! torques, and a drifting base stiffness is set on the plant every tick.
//!
//! A run is watched ([`Watch`]): every [`PROGRESS_TICKS`] ticks it reports
//! its simulated time to a callback (the command line draws progress from
//! it; this library prints nothing) and checks its wall-clock limit; a run
//! over the limit stops with an error naming the simulated time it reached.
//!
//! A run's memory does not grow with its duration: each tick's row goes to a
//! [`Recording`] (online metrics, bounded decimated buffers, the golden's
//! fixed-size traces, the MCAP log spooled to disk; [`crate::stream`]).
#![allow(non_snake_case)]

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use nalgebra::{Rotation3, UnitQuaternion};
use rayon::prelude::*;
use rns_controller::control::{Controller, Measured, Reference, Registry};
use rns_controller::equilibrium::base_equilibrium;
use rns_controller::{gravity, kinematics, Data, Model};

use crate::criteria::{self, Verdict};
use crate::faults::{Injector, Readings};
use crate::metrics::{Metric, Statistic};
use crate::plant::{Plant, Sensors};
use crate::record::LogOptions;
use crate::spool::Log;
use crate::stream::{Recorded, Recording};
pub use crate::trace::POSE_PERIOD;
use crate::trace::{PoseSample, Signal, TickView, Trace};
use crate::validate::Scenario;

/// A run reports progress and checks its wall-clock limit every this many ticks.
pub const PROGRESS_TICKS: usize = 256;

/// Where a run is: reported to [`Watch::on_progress`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress<'a> {
    pub scenario: &'a str,
    pub mode: &'a str,
    /// Simulated time reached, s.
    pub t: f64,
    /// The run's simulated duration, s.
    pub duration: f64,
    /// Wall-clock time since the run started, s.
    pub wall_s: f64,
}

/// Called with a run's progress (from the thread running it).
pub type OnProgress<'a> = dyn Fn(&Progress) + Sync + 'a;

/// How runs are watched: a callback per finished run, progress, a
/// wall-clock limit, and whether they spool an MCAP log.
#[derive(Clone, Copy)]
pub struct Watch<'a> {
    pub on_run: &'a OnRun<'a>,
    pub on_progress: Option<&'a OnProgress<'a>>,
    /// Each run (one mode of a case) that takes longer fails, with the simulated time it reached.
    pub timeout: Option<Duration>,
    /// Spool the MCAP log at these rates ([`Run::log`]); None: no log.
    pub log: Option<LogOptions>,
}

impl Watch<'_> {
    /// No progress, no limit, no log.
    pub fn quiet() -> Watch<'static> {
        Watch { on_run: &|_, _| {}, on_progress: None, timeout: None, log: None }
    }
}

/// One mode of one scenario.
#[derive(Debug)]
pub struct Run {
    pub mode: String,
    /// Every signal: every tick for runs of up to [`crate::stream::TRACE_ROWS`]
    /// ticks, evenly decimated beyond (for the figures); or why the run failed.
    pub trace: Result<Trace, String>,
    /// The standard metrics ([`standard_metrics`]) that have a value, computed over the whole run.
    pub metrics: BTreeMap<String, f64>,
    /// The golden's base-torque traces, one sample every `golden_every` ticks.
    pub golden_traces: Vec<(String, Vec<f64>)>,
    pub golden_every: usize,
    /// The spooled MCAP log ([`Watch::log`]).
    pub log: Option<Log>,
    pub wall_s: f64,
    /// What the checks before the run found ([`crate::loop_stability`]: an
    /// unstable sampled loop), each a sentence.
    pub warnings: Vec<String>,
}

/// Run one mode (never panics: a panic in the plant or controller becomes an error).
pub fn run_mode(sc: &Scenario, mode: &str, registry: &Registry) -> Run {
    run_mode_watched(sc, mode, registry, &Watch::quiet())
}

/// [`run_mode`], watched.
pub fn run_mode_watched(sc: &Scenario, mode: &str, registry: &Registry, watch: &Watch) -> Run {
    let start = Instant::now();
    let mut warnings = Vec::new();
    let recorded = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let q0 = initial_state(sc)?;
        warnings = preflight(sc, mode, registry, &q0);
        simulate(sc, mode, registry, watch, start, &q0)
    })) {
        Ok(r) => r,
        Err(p) => Err(format!("panicked: {}", panic_message(p.as_ref()))),
    };
    let wall_s = start.elapsed().as_secs_f64();
    let mode = mode.to_string();
    match recorded {
        Ok(r) => Run {
            mode,
            trace: Ok(r.trace),
            metrics: r.metrics,
            golden_traces: r.golden_traces,
            golden_every: r.golden_every,
            log: r.log,
            wall_s,
            warnings,
        },
        Err(e) => Run {
            mode,
            trace: Err(e),
            metrics: BTreeMap::new(),
            golden_traces: Vec::new(),
            golden_every: 1,
            log: None,
            wall_s,
            warnings,
        },
    }
}

/// The checks before a run from `q0`: is the sampled feedback loop stable
/// at the initial state ([`crate::loop_stability`])? A check that cannot
/// run says so (and the run goes on).
fn preflight(sc: &Scenario, mode: &str, registry: &Registry, q0: &[f64]) -> Vec<String> {
    guarded_check("the sampled-loop check", || {
        crate::loop_stability::check(sc, mode, registry, q0).map(|l| l.warning().into_iter().collect())
    })
}

/// The warnings of a check that must not stop a run: its error, or its
/// panic, becomes the one warning "`what` could not run: …".
pub fn guarded_check(what: &str, check: impl FnOnce() -> Result<Vec<String>, String>) -> Vec<String> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(check)) {
        Ok(Ok(w)) => w,
        Ok(Err(e)) => vec![format!("{what} could not run: {e}")],
        Err(p) => vec![format!("{what} could not run: it panicked: {}", panic_message(p.as_ref()))],
    }
}

/// The message a panic was raised with (a `String` or `&str` payload), or "".
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

/// The initial state: the base at its static equilibrium in the truth model, or at rest.
pub fn initial_state(sc: &Scenario) -> Result<Vec<f64>, String> {
    match sc.spec.initial.base {
        crate::spec::InitialBase::Rest => Ok(sc.q0.clone()),
        crate::spec::InitialBase::Equilibrium => base_equilibrium(&sc.truth, &sc.q0)
            .map_err(|e| format!("initial.base = \"equilibrium\": {e} (use `base = \"rest\"`)")),
    }
}

/// The sensor readings as the controller's inputs.
fn read(inputs: &mut Readings, s: &Sensors) {
    for (dst, src) in [
        (&mut inputs.q, &s.q),
        (&mut inputs.qd, &s.qd),
        (&mut inputs.base_q, &s.base_q),
        (&mut inputs.base_qd, &s.base_qd),
    ] {
        dst.clear();
        dst.extend_from_slice(src.as_slice());
    }
}

fn measured(inputs: &Readings) -> Measured<'_> {
    Measured { q: &inputs.q, qd: &inputs.qd, base_q: &inputs.base_q, base_qd: &inputs.base_qd }
}

/// Each actuated joint's URDF effort limit in the truth model (the faults' torque saturation).
fn effort_limits(truth: &Model) -> Vec<f64> {
    truth.independent[truth.nb()..].iter().map(|&i| truth.bodies[i].limit.effort).collect()
}

fn check_sensor_shape(sc: &Scenario, s: &Sensors) -> Result<(), String> {
    let (nb, na) = (sc.layout.base.len(), sc.layout.actuated.len());
    let ok =
        s.q.len() == na && s.qd.len() == na && s.base_q.len() == nb && s.base_tau.len() == nb && s.base_qd.len() == nb;
    if ok {
        Ok(())
    } else {
        Err(format!(
            "plant sensors have {} joints / {} base coordinates, the model {na} / {nb}",
            s.q.len(),
            s.base_q.len()
        ))
    }
}

/// The static gravity torque g_b on each base coordinate at the plant's true
/// state: the truth model's g in full coordinates (the base rows are not
/// coupled, so no cable violation enters), into `out`.
fn base_gravity(truth: &Model, data: &mut Data, plant: &dyn Plant, out: &mut [f64]) {
    let (q_full, _) = plant.state_full();
    gravity::gravity(truth, data, q_full.as_slice());
    for (o, b) in out.iter_mut().zip(&truth.base) {
        *o = data.g[b.index];
    }
}

/// Every URDF link's pose in the world at the plant's true state.
fn link_poses(truth: &Model, data: &mut Data, plant: &dyn Plant, t: f64) -> Option<PoseSample> {
    let (q_full, _) = plant.state_full();
    if q_full.len() != truth.nq_full() {
        return None;
    }
    kinematics::forward_kinematics(truth, data, q_full.as_slice());
    let poses = truth
        .frames
        .iter()
        .map(|f| {
            let (R, p) = kinematics::frame_pose(truth, data, f);
            let uq = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(R));
            ([p.x, p.y, p.z], [uq.i, uq.j, uq.k, uq.w])
        })
        .collect();
    Some(PoseSample { t, poses })
}

fn simulate(
    sc: &Scenario,
    mode: &str,
    registry: &Registry,
    watch: &Watch,
    start: Instant,
    q0: &[f64],
) -> Result<Recorded, String> {
    let mut plant = crate::plant::build(&sc.truth, &sc.plant, q0).map_err(|e| e.to_string())?;
    let mut ctrl =
        Controller::with_registry(sc.belief.clone(), sc.config_for(mode), registry).map_err(|e| e.to_string())?;
    let signals: Vec<Signal> = sc.layout.signals();
    let golden_signals: Vec<String> = sc.layout.base.iter().map(|b| format!("{b}_torque")).collect();
    let log = watch.log.map(|o| (o.every(sc.period), sc.truth.frames.len()));
    let mut rec =
        Recording::new(&signals, &sc.phases, &standard_metrics(sc), &golden_signals, sc.ticks, sc.period, log)?;
    let mut data = Data::new(&sc.truth);
    let pose_every = ((POSE_PERIOD / sc.period).round() as usize).max(1);
    let nd = sc.layout.driven.len();
    let (mut q_r, mut qd_r, mut qdd_r) = (vec![0.0; nd], vec![0.0; nd], vec![0.0; nd]);
    let mut row = vec![0.0; signals.len()];
    let mut inputs = Readings::default();
    let duration = sc.spec.scenario.duration;
    let mut faults = Injector::new(sc.spec.faults.as_ref(), &sc.layout.actuated, &effort_limits(&sc.truth), duration);
    let progress = |t: f64| Progress { scenario: &sc.name, mode, t, duration, wall_s: start.elapsed().as_secs_f64() };

    check_sensor_shape(sc, plant.sensors())?;
    read(&mut inputs, plant.sensors());
    let base_tau0: Vec<f64> = plant.sensors().base_tau.iter().copied().collect();
    let q_a0 = inputs.q.clone();
    let mut g_b = vec![0.0; sc.truth.nb()];
    sc.plan(&mut ctrl, &measured(&inputs))?;

    for k in 0..=sc.ticks {
        let t = k as f64 * sc.period;
        if k % PROGRESS_TICKS == 0 && k > 0 {
            let p = progress(t);
            if let Some(f) = watch.on_progress {
                f(&p);
            }
            if let Some(limit) = watch.timeout.filter(|l| p.wall_s > l.as_secs_f64()) {
                return Err(format!(
                    "wall-clock limit of {} s (--case-timeout) reached at t = {t:.3} s of {duration} s simulated",
                    limit.as_secs_f64()
                ));
            }
        }
        read(&mut inputs, plant.sensors());
        faults.sense(&mut inputs);
        sc.trajectory.eval(t, &mut q_r, &mut qd_r, &mut qdd_r);
        ctrl.tick(t, &measured(&inputs), &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r })
            .map_err(|e| e.to_string())?;
        let out = ctrl.predict_base_reaction().map_err(|e| e.to_string())?;
        base_gravity(&sc.truth, &mut data, plant.as_ref(), &mut g_b);
        let view = TickView {
            layout: &sc.layout,
            sensors: plant.sensors(),
            output: out,
            base_tau0: &base_tau0,
            base_gravity: &g_b,
            q0: &q_a0,
        };
        for (r, s) in row.iter_mut().zip(&signals) {
            *r = s.value(&view);
        }
        rec.sample(t, &row, k == sc.ticks)?;
        if log.is_some() && k % pose_every == 0 {
            if let Some(p) = link_poses(&sc.truth, &mut data, plant.as_ref(), t) {
                rec.poses(&p)?;
            }
        }
        if k == sc.ticks {
            break;
        }
        if let Some(i) = out.tau.iter().position(|v| !v.is_finite()) {
            return Err(format!("controller: non-finite torque for `{}` at t = {t:.6} s", sc.layout.actuated[i]));
        }
        if let Some(scale) = faults.base_stiffness_scale(t) {
            plant.set_base_stiffness_scale(scale);
        }
        let tau = faults.actuate(t, out.tau.as_slice());
        plant.step(tau, sc.period).map_err(|e| e.to_string())?;
    }
    if let Some(f) = watch.on_progress {
        f(&progress(duration));
    }
    rec.finish()
}

/// Called after each run finishes (scenario name, run): progress reporting lives with the caller.
pub type OnRun<'a> = dyn Fn(&str, &Run) + Sync + 'a;

/// Run every mode of every scenario on `jobs` threads (0 = rayon's default).
/// The result is in scenario order, then mode order, whatever the thread count.
pub fn run_all(scenarios: &[Scenario], jobs: usize, registry: &Registry, on_run: &OnRun) -> Vec<Vec<Run>> {
    run_all_watched(scenarios, jobs, registry, &Watch { on_run, ..Watch::quiet() })
}

/// [`run_all`], watched.
pub fn run_all_watched(scenarios: &[Scenario], jobs: usize, registry: &Registry, watch: &Watch) -> Vec<Vec<Run>> {
    let work: Vec<(usize, &str)> =
        scenarios.iter().enumerate().flat_map(|(i, s)| s.modes.iter().map(move |m| (i, m.as_str()))).collect();
    let go = || -> Vec<(usize, Run)> {
        work.par_iter()
            .map(|&(i, m)| {
                let r = run_mode_watched(&scenarios[i], m, registry, watch);
                (watch.on_run)(&scenarios[i].name, &r);
                (i, r)
            })
            .collect()
    };
    let runs = match rayon::ThreadPoolBuilder::new().num_threads(jobs).build() {
        Ok(pool) => pool.install(go),
        Err(_) => go(),
    };
    let mut out: Vec<Vec<Run>> = scenarios.iter().map(|_| Vec::new()).collect();
    for (i, r) in runs {
        out[i].push(r);
    }
    out
}

/// Metrics of one mode, by name.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeResult {
    pub mode: String,
    pub error: Option<String>,
    pub metrics: BTreeMap<String, f64>,
    pub wall_s: f64,
    /// The run's [`Run::warnings`].
    pub warnings: Vec<String>,
}

/// Everything evaluated about one scenario.
#[derive(Clone, Debug)]
pub struct Evaluated {
    pub modes: Vec<ModeResult>,
    pub verdicts: Vec<Verdict>,
}

impl Evaluated {
    pub fn pass(&self) -> bool {
        self.modes.iter().all(|m| m.error.is_none()) && self.verdicts.iter().all(|v| v.pass)
    }
}

/// The metrics every scenario reports (goldens, matrix, results.json): the
/// key signals' peak_abs and rms in every phase, final values, the base
/// torques' settling times and the smallest σ(H_bc); plus the criteria's and
/// those the claims read.
pub fn standard_metrics(sc: &Scenario) -> Vec<Metric> {
    let metric =
        |signal: &str, statistic, phase: &str| Metric { signal: signal.into(), statistic, phase: phase.into() };
    let mut out = Vec::new();
    for s in &sc.layout.key_signals() {
        for w in &sc.phases.windows {
            for st in [Statistic::PeakAbs, Statistic::Rms] {
                out.push(metric(s, st, &w.name));
            }
        }
        out.push(metric(s, Statistic::Final, "all"));
    }
    for b in &sc.layout.base {
        out.push(metric(&format!("{b}_torque"), Statistic::SettlingTime, "all"));
    }
    out.push(metric("hbc_sigma_min", Statistic::Min, "all"));
    // Saturations at the effort limits, per mode: 0 unless a limit hid the demand.
    out.push(metric("saturated", Statistic::Max, "all"));
    for m in sc.criteria.iter().map(|c| &c.metric).chain(&sc.extra_metrics) {
        if !out.contains(m) {
            out.push(m.clone());
        }
    }
    out
}

/// Metrics (computed by the runs, over the whole run) and criteria of one scenario's runs.
pub fn evaluate(sc: &Scenario, runs: &[Run]) -> Evaluated {
    let modes: Vec<ModeResult> = runs
        .iter()
        .map(|r| ModeResult {
            mode: r.mode.clone(),
            error: r.trace.as_ref().err().cloned(),
            metrics: r.metrics.clone(),
            wall_s: r.wall_s,
            warnings: r.warnings.clone(),
        })
        .collect();
    let lookup = |mode: &str, m: &Metric| -> Result<f64, String> {
        let Some(mr) = modes.iter().find(|x| x.mode == mode) else {
            return Err(format!("mode `{mode}` was not run"));
        };
        if let Some(e) = &mr.error {
            return Err(format!("mode `{mode}` failed: {e}"));
        }
        mr.metrics.get(&m.name()).copied().ok_or_else(|| format!("`{}` has no value in mode `{mode}`", m.name()))
    };
    let verdicts = sc.criteria.iter().map(|c| criteria::evaluate(c, &lookup)).collect();
    Evaluated { modes, verdicts }
}
