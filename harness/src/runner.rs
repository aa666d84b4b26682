//! The closed loop: for each scenario and mode, build the plant (truth) and
//! the controller (belief), run at the control rate, record a [`Trace`].
//!
//! One tick k (t = k·period, computed from k so that time does not drift):
//! read the sensors, evaluate the driven reference, `Controller::tick`,
//! record, then `Plant::step(τ, period)` (the plant integrates period / dt
//! steps of its own dt, torques held). Runs are independent, so running
//! them on any number of threads gives bitwise the same traces.
#![allow(non_snake_case)]

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::time::Instant;

use nalgebra::{Rotation3, UnitQuaternion};
use rayon::prelude::*;
use rns_controller::control::{Controller, Measured, Reference};
use rns_controller::{kinematics, Data, IndependentData, Model};

use crate::criteria::{self, Verdict};
use crate::metrics::{self, Metric};
use crate::spec::Mode;
use crate::trace::{PoseSample, Trace};
use crate::validate::Scenario;

/// Link poses are logged every this many seconds.
pub const POSE_PERIOD: f64 = 0.01;

/// One mode of one scenario.
#[derive(Clone, Debug)]
pub struct Run {
    pub mode: Mode,
    pub trace: Result<Trace, String>,
    pub wall_s: f64,
}

/// Run one mode (never panics: a panic in the plant or controller becomes an error).
pub fn run_mode(sc: &Scenario, mode: Mode) -> Run {
    let start = Instant::now();
    let trace = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| simulate(sc, mode))) {
        Ok(r) => r,
        Err(p) => Err(format!(
            "panicked: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        )),
    };
    Run { mode, trace, wall_s: start.elapsed().as_secs_f64() }
}

fn simulate(sc: &Scenario, mode: Mode) -> Result<Trace, String> {
    let truth = Model::load_with(&sc.robot_path, &sc.truth).map_err(|e| format!("truth model: {e}"))?;
    let belief = Model::load_with(&sc.robot_path, &sc.belief).map_err(|e| format!("belief model: {e}"))?;
    let q0 = match sc.spec.initial.base {
        crate::spec::InitialBase::Rest => sc.q0.clone(),
        crate::spec::InitialBase::Equilibrium => static_equilibrium(&truth, &sc.q0)?,
    };
    let mut plant = crate::plant::build(&truth, &sc.plant, &q0).map_err(|e| e.to_string())?;
    let mut config = sc.config.clone();
    config.mode = mode.to_control();
    let mut ctrl = Controller::new(belief, config).map_err(|e| e.to_string())?;

    let L = &sc.layout;
    let (nb, na, nd) = (L.base.len(), L.actuated.len(), L.driven.len());
    let names = L.signal_names();
    let mut trace = Trace::new(names.clone(), sc.ticks + 1);
    trace.links = truth.frames.iter().map(|f| f.link.clone()).collect();
    let mut data = Data::new(&truth);
    let pose_every = ((POSE_PERIOD / sc.period).round() as usize).max(1);

    let (mut q, mut qd) = (vec![0.0; na], vec![0.0; na]);
    let (mut bq, mut bqd, mut btau) = (vec![0.0; nb], vec![0.0; nb], vec![0.0; nb]);
    let (mut q_r, mut qd_r, mut qdd_r) = (vec![0.0; nd], vec![0.0; nd], vec![0.0; nd]);
    let mut row = vec![0.0; names.len()];
    let mut tau = vec![0.0; na];
    let read = |plant: &dyn crate::plant::Plant,
                q: &mut [f64],
                qd: &mut [f64],
                bq: &mut [f64],
                bqd: &mut [f64],
                bt: &mut [f64]| {
        let s = plant.sensors();
        q.copy_from_slice(s.q.as_slice());
        qd.copy_from_slice(s.qd.as_slice());
        bq.copy_from_slice(s.base_q.as_slice());
        bqd.copy_from_slice(s.base_qd.as_slice());
        bt.copy_from_slice(s.base_tau.as_slice());
    };
    let check_len = |plant: &dyn crate::plant::Plant| -> Result<(), String> {
        let s = plant.sensors();
        if s.q.len() != na
            || s.qd.len() != na
            || s.base_q.len() != nb
            || s.base_tau.len() != nb
            || s.base_qd.len() != nb
        {
            return Err(format!(
                "plant sensors have {} joints / {} base coordinates, the model {na} / {nb}",
                s.q.len(),
                s.base_q.len()
            ));
        }
        Ok(())
    };
    check_len(plant.as_ref())?;
    read(plant.as_ref(), &mut q, &mut qd, &mut bq, &mut bqd, &mut btau);
    let btau0 = btau.clone();
    let q0 = q.clone();
    ctrl.reset(&Measured { q: &q, qd: &qd, base_q: &bq, base_qd: &bqd });

    for k in 0..=sc.ticks {
        let t = k as f64 * sc.period;
        read(plant.as_ref(), &mut q, &mut qd, &mut bq, &mut bqd, &mut btau);
        sc.trajectory.eval(t, &mut q_r, &mut qd_r, &mut qdd_r);
        let out = ctrl
            .tick(
                t,
                &Measured { q: &q, qd: &qd, base_q: &bq, base_qd: &bqd },
                &Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r },
            )
            .map_err(|e| e.to_string())?;
        if out.tau.len() != na || out.q_des.len() != na {
            return Err(format!("controller output has {} torques, expected {na}", out.tau.len()));
        }
        tau.copy_from_slice(out.tau.as_slice());
        let s = plant.sensors();
        let mut c = 0;
        for b in 0..nb {
            row[c] = btau[b];
            row[c + 1] = btau[b] - btau0[b];
            row[c + 2] = bq[b];
            row[c + 3] = bqd[b];
            row[c + 4] = out.diagnostics.predicted_base_reaction.get(b).copied().unwrap_or(f64::NAN);
            c += crate::trace::PER_BASE.len();
        }
        let norm = |idx: &[usize], f: &dyn Fn(usize) -> f64| idx.iter().map(|&i| f(i).powi(2)).sum::<f64>().sqrt();
        row[c] = norm(&L.driven, &|i| out.q_des[i] - q[i]);
        row[c + 1] = norm(&L.compensating, &|i| out.q_des[i] - q[i]);
        row[c + 2] = norm(&L.compensating, &|i| q[i] - q0[i]);
        row[c + 3] = norm(&L.driven, &|i| tau[i]);
        row[c + 4] = norm(&L.compensating, &|i| tau[i]);
        row[c + 5] = out.diagnostics.sigma_min;
        row[c + 6] = out.diagnostics.condition;
        row[c + 7] = if out.diagnostics.damped { 1.0 } else { 0.0 };
        row[c + 8] = s.coupling_violation.norm();
        row[c + 9] = s.saturated as f64;
        c += crate::trace::SCALARS.len();
        for fam in [
            &q[..],
            &qd[..],
            out.q_des.as_slice(),
            out.qd_des.as_slice(),
            &tau[..],
            out.tau_ff.as_slice(),
            out.tau_fb.as_slice(),
        ] {
            for i in 0..na {
                row[c] = fam.get(i).copied().unwrap_or(f64::NAN);
                c += 1;
            }
        }
        trace.push(t, &row);
        if k % pose_every == 0 {
            let (q_full, _) = plant.state_full();
            if q_full.len() == truth.nq_full() {
                kinematics::forward_kinematics(&truth, &mut data, q_full.as_slice());
                let poses = truth
                    .frames
                    .iter()
                    .map(|f| {
                        let (R, p) = kinematics::frame_pose(&truth, &data, f);
                        let uq = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(R));
                        ([p.x, p.y, p.z], [uq.i, uq.j, uq.k, uq.w])
                    })
                    .collect();
                trace.poses.push(PoseSample { t, poses });
            }
        }
        if k == sc.ticks {
            break;
        }
        if let Some(i) = tau.iter().position(|v| !v.is_finite()) {
            return Err(format!("controller: non-finite torque for `{}` at t = {t:.6} s", L.actuated[i]));
        }
        plant.step(&tau, sc.period).map_err(|e| e.to_string())?;
    }
    Ok(trace)
}

/// The base deflection at which the springs hold the robot against gravity
/// with the joints at `q0`: Δξ = rest − g_b(q)/k, by fixed-point iteration
/// (it contracts when k exceeds the gravity stiffness m·g·h, as a stable base must).
/// A coordinate without a spring (a free-floating base) stays at its rest
/// value when gravity does not load it; when it does, or when the iteration
/// does not converge, there is no static equilibrium and this is an error.
pub fn static_equilibrium(model: &Model, q0: &[f64]) -> Result<Vec<f64>, String> {
    let mut q = q0.to_vec();
    let mut data = Data::new(model);
    let mut ind = IndependentData::new(model);
    let mut converged = false;
    for _ in 0..100 {
        rns_controller::coupling::gravity_independent(model, &mut data, &mut ind, &q);
        let mut change = 0.0f64;
        for (k, b) in model.base.iter().enumerate() {
            if b.stiffness == 0.0 {
                if ind.g[k].abs() > 1e-9 {
                    return Err(format!(
                        "initial.base = \"equilibrium\": base coordinate `{}` has no spring and gravity loads it \
                         ({:.3e}); there is no static equilibrium (use `base = \"rest\"`)",
                        b.joint, ind.g[k]
                    ));
                }
                continue;
            }
            let next = b.rest - ind.g[k] / b.stiffness;
            change = change.max((next - q[k]).abs());
            q[k] = next;
        }
        // Rounding leaves ~1e-17 rad of jitter; 1e-13 rad is far below any sensor.
        if change < 1e-13 {
            converged = true;
            break;
        }
    }
    if !converged || q.iter().any(|x| !x.is_finite()) {
        return Err("initial.base = \"equilibrium\": the static equilibrium iteration did not converge (is the base \
                    stiffness below the gravity stiffness m·g·h?)"
            .into());
    }
    Ok(q)
}

/// Progress: a bar on a terminal, plain lines otherwise.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: std::sync::atomic::AtomicUsize,
}

impl Progress {
    pub fn new(total: usize, quiet: bool) -> Progress {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} runs {elapsed} {msg}") {
                b.set_style(style);
            }
            b
        });
        Progress { bar, total, done: 0.into() }
    }
    fn finish_one(&self, name: &str, run: &Run, quiet: bool) {
        let n = self.done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        let status = match &run.trace {
            Ok(_) => "ok".to_string(),
            Err(e) => format!("ERROR {e}"),
        };
        match &self.bar {
            Some(b) => {
                b.set_message(format!("{name} {}", run.mode));
                b.inc(1);
            }
            None if !quiet => eprintln!("[{n}/{}] {name} {} {status} ({:.2} s)", self.total, run.mode, run.wall_s),
            None => {}
        }
    }
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Run every mode of every scenario on `jobs` threads (0 = rayon's default).
/// The result is in scenario order, then mode order, whatever the thread count.
pub fn run_all(scenarios: &[Scenario], jobs: usize, quiet: bool) -> Vec<Vec<Run>> {
    let work: Vec<(usize, Mode)> =
        scenarios.iter().enumerate().flat_map(|(i, s)| s.modes.iter().map(move |m| (i, *m))).collect();
    let progress = Progress::new(work.len(), quiet);
    let go = || -> Vec<(usize, Run)> {
        work.par_iter()
            .map(|&(i, m)| {
                let r = run_mode(&scenarios[i], m);
                progress.finish_one(&scenarios[i].name, &r, quiet);
                (i, r)
            })
            .collect()
    };
    let runs = match rayon::ThreadPoolBuilder::new().num_threads(jobs).build() {
        Ok(pool) => pool.install(go),
        Err(_) => go(),
    };
    progress.finish();
    let mut out: Vec<Vec<Run>> = scenarios.iter().map(|_| Vec::new()).collect();
    for (i, r) in runs {
        out[i].push(r);
    }
    out
}

/// Metrics of one mode, by name.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeResult {
    pub mode: Mode,
    pub error: Option<String>,
    pub metrics: BTreeMap<String, f64>,
    pub wall_s: f64,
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
/// torques' settling times and the smallest σ(H_bc); plus the criteria's.
pub fn standard_metrics(sc: &Scenario) -> Vec<Metric> {
    let mut out = Vec::new();
    let key = sc.layout.key_signals();
    for s in &key {
        for (ph, _, _) in &sc.phases.windows {
            for st in ["peak_abs", "rms"] {
                out.push(Metric { signal: s.clone(), statistic: st.into(), phase: ph.clone() });
            }
        }
        out.push(Metric { signal: s.clone(), statistic: "final".into(), phase: "all".into() });
    }
    for b in &sc.layout.base {
        out.push(Metric { signal: format!("{b}_torque"), statistic: "settling_time".into(), phase: "all".into() });
    }
    out.push(Metric { signal: "hbc_sigma_min".into(), statistic: "min".into(), phase: "all".into() });
    for c in &sc.criteria {
        if !out.contains(&c.metric) {
            out.push(c.metric.clone());
        }
    }
    out
}

/// Metrics and criteria of one scenario's runs.
pub fn evaluate(sc: &Scenario, runs: &[Run]) -> Evaluated {
    let wanted = standard_metrics(sc);
    let modes: Vec<ModeResult> = runs
        .iter()
        .map(|r| match &r.trace {
            Ok(tr) => ModeResult {
                mode: r.mode,
                error: None,
                metrics: wanted
                    .iter()
                    .filter_map(|m| metrics::evaluate(tr, &sc.phases, m).map(|v| (m.name(), v)))
                    .collect(),
                wall_s: r.wall_s,
            },
            Err(e) => ModeResult { mode: r.mode, error: Some(e.clone()), metrics: BTreeMap::new(), wall_s: r.wall_s },
        })
        .collect();
    let lookup = |mode: Mode, m: &Metric| -> Result<f64, String> {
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
