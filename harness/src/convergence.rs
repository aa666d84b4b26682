//! Plant convergence of one spec: its modes on the rapier plant at several
//! plant steps, each against the reference plant (our dynamics, RK4) at a
//! finer step, compared on the peaks of the base torques.
//!
//! The compared metrics are the `peak_abs` of every base coordinate's torque
//! and torque change (the paper's base force sensors), over the whole run and
//! in each of the paper's phase windows the scenario has (acceleration,
//! deceleration, settling). Per rapier dt a row gives the worst absolute
//! difference over every mode and metric, that difference over a *scale*
//! (the largest whole-run peak of a compared metric in the `off` mode, i.e.
//! the reaction without compensation; every mode when there is no `off`),
//! the worst difference relative to the metric's own reference value (which
//! is small in a compensated mode), the order observed against the row
//! before, `log(e₁/e₂) / log(dt₁/dt₂)` of the worst absolute differences, and
//! the median wall time of one mode. The reference itself is also run at
//! twice its step, and the worst difference between the two says how far it
//! is from converged. `cargo xtask converge SPEC` prints the tables.
use std::path::Path;

use crate::fmt::sig4;
use crate::overrides::Set;
use crate::pipeline::{self, Goldens};
use crate::plant::PlantKind;
use crate::runner::{ModeResult, Watch};
use crate::trace::SignalKind;
use crate::validate::{self, LoadOptions, Scenario};

/// The paper's phase windows (each compared where the scenario has it).
const PHASES: [&str; 3] = ["acceleration", "deceleration", "settling"];

/// A reference value below this fraction of the scale has no meaningful own
/// relative error (a base coordinate the motion does not load).
const NEGLIGIBLE: f64 = 1e-9;

/// Where the worst difference is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Worst {
    pub value: f64,
    pub mode: String,
    pub metric: String,
}

impl Worst {
    fn offer(&mut self, value: f64, mode: &str, metric: &str) {
        if value > self.value || self.mode.is_empty() {
            *self = Worst { value, mode: mode.to_string(), metric: metric.to_string() };
        }
    }
}

/// One rapier plant step against the reference.
#[derive(Clone, Debug)]
pub struct Row {
    pub dt: f64,
    /// Plant steps per control period.
    pub steps: usize,
    pub worst_abs: Worst,
    /// `worst_abs` over the scale.
    pub worst_scaled: f64,
    pub worst_own: Worst,
    /// Observed order against the row before (None for the first row).
    pub order: Option<f64>,
    pub median_wall_s: f64,
    /// Modes that failed at this dt, with why.
    pub failed: Vec<(String, String)>,
}

/// The convergence of one scenario (one case of a spec).
#[derive(Clone, Debug)]
pub struct Study {
    pub scenario: String,
    pub metrics: Vec<String>,
    /// (value, mode, metric) of the scale.
    pub scale: Worst,
    pub reference_dt: f64,
    /// The reference at twice its step against itself.
    pub reference_self: Worst,
    pub rows: Vec<Row>,
    /// Per mode, the relative error of the first base torque's whole-run peak at each dt.
    pub peak_errors: Vec<(String, Vec<Option<f64>>)>,
}

/// The compared metrics of a scenario (see the module doc).
pub fn compared_metrics(sc: &Scenario) -> Vec<String> {
    let phases: Vec<&str> =
        std::iter::once("all").chain(PHASES.iter().copied().filter(|p| sc.phases.get(p).is_some())).collect();
    sc.layout
        .signals()
        .into_iter()
        .filter(|s| matches!(s.kind, SignalKind::BaseTorque | SignalKind::BaseTorqueChange))
        .flat_map(|s| phases.iter().map(move |p| format!("{}.peak_abs.{p}", s.name)).collect::<Vec<_>>())
        .collect()
}

/// The scale: the largest whole-run reference peak of a compared metric in
/// the `off` mode (every mode when there is none).
pub fn scale(reference: &[ModeResult], metrics: &[String]) -> Worst {
    let off = reference.iter().any(|m| m.mode == "off");
    let mut w = Worst::default();
    for m in reference.iter().filter(|m| !off || m.mode == "off") {
        for k in metrics.iter().filter(|k| k.ends_with(".peak_abs.all")) {
            if let Some(&v) = m.metrics.get(k) {
                w.offer(v.abs(), &m.mode, k);
            }
        }
    }
    w
}

/// The worst absolute and own-relative differences of `run` from `reference`
/// over the modes both have and the metrics both computed.
pub fn compare(reference: &[ModeResult], run: &[ModeResult], metrics: &[String], scale: f64) -> (Worst, Worst) {
    let (mut abs, mut own) = (Worst::default(), Worst::default());
    for r in reference {
        let Some(a) = run.iter().find(|a| a.mode == r.mode && a.error.is_none()) else { continue };
        for k in metrics {
            let (Some(&x), Some(&y)) = (a.metrics.get(k), r.metrics.get(k)) else { continue };
            let d = (x - y).abs();
            abs.offer(d, &r.mode, k);
            if y.abs() > NEGLIGIBLE * scale {
                own.offer(d / y.abs(), &r.mode, k);
            }
        }
    }
    (abs, own)
}

/// `log(e₁/e₂) / log(dt₁/dt₂)`; None when either error is zero.
pub fn observed_order(dt1: f64, e1: f64, dt2: f64, e2: f64) -> Option<f64> {
    (e1 > 0.0 && e2 > 0.0 && dt1 != dt2).then(|| (e1 / e2).ln() / (dt1 / dt2).ln())
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    match x.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => x[n / 2],
        n => 0.5 * (x[n / 2 - 1] + x[n / 2]),
    }
}

/// The cases of a spec run at one plant setting, by case name.
type Runs = Vec<(Scenario, Vec<ModeResult>)>;

/// Load the spec with the plant set to (`kind`, `dt`) after `sets` and after
/// each case's own overrides, and run every case (no log, no goldens).
fn run_at(
    spec: &Path,
    sets: &[Set],
    opts: &LoadOptions,
    kind: PlantKind,
    dt: f64,
    jobs: usize,
) -> Result<Runs, String> {
    // The spec's own spelling of the kind (its serde name), not a copy of it.
    let kind_value = toml::Value::try_from(kind).map_err(|e| format!("error: plant.kind {kind:?}: {e}"))?;
    let plant = [
        Set { path: "plant.kind".into(), value: kind_value },
        Set { path: "plant.dt".into(), value: toml::Value::Float(dt) },
    ];
    let opts = LoadOptions { last: &plant, ..*opts };
    let scenarios = validate::load_with_options(spec, sets, &opts).map_err(|e| e.to_string())?;
    let outcomes =
        pipeline::run_watched(scenarios, jobs, opts.registry, Goldens::Skip("convergence study"), &Watch::quiet());
    Ok(outcomes.into_iter().map(|o| (o.scenario, o.evaluated.modes)).collect())
}

/// The modes of case `name` in `runs` (empty when it was left out).
fn case<'r>(runs: &'r Runs, name: &str) -> &'r [ModeResult] {
    runs.iter().find(|(sc, _)| sc.name == name).map_or(&[], |(_, m)| m.as_slice())
}

/// The relative error of each mode's whole-run peak of `metric` at each dt.
fn peak_errors(reference: &[ModeResult], runs: &[&[ModeResult]], metric: &str) -> Vec<(String, Vec<Option<f64>>)> {
    let value = |ms: &[ModeResult], mode: &str| {
        ms.iter().find(|m| m.mode == mode && m.error.is_none()).and_then(|m| m.metrics.get(metric).copied())
    };
    reference
        .iter()
        .map(|r| {
            let errs = runs
                .iter()
                .map(|run| match (value(run, &r.mode), value(reference, &r.mode)) {
                    (Some(x), Some(y)) if y != 0.0 => Some((x - y).abs() / y.abs()),
                    _ => None,
                })
                .collect();
            (r.mode.clone(), errs)
        })
        .collect()
}

/// Run the study: rapier at each of `dts`, the reference at `reference_dt`
/// and at twice it. Cases that differ only in the plant (a sweep over
/// `plant.kind`) are one case here: the study is of the first, and the
/// second list names the others. Errors, each a whole message: the spec
/// does not load at one of the steps (one that does not divide the control
/// period, say), or the reference fails in a mode.
pub fn study(
    spec: &Path,
    sets: &[Set],
    opts: &LoadOptions,
    dts: &[f64],
    reference_dt: f64,
    jobs: usize,
) -> Result<(Vec<Study>, Vec<String>), String> {
    let reference = run_at(spec, sets, opts, PlantKind::Reference, reference_dt, jobs)?;
    let coarse = run_at(spec, sets, opts, PlantKind::Reference, 2.0 * reference_dt, jobs)?;
    let rapier =
        dts.iter().map(|&dt| run_at(spec, sets, opts, PlantKind::Rapier, dt, jobs)).collect::<Result<Vec<_>, _>>()?;
    let (mut out, mut same) = (Vec::new(), Vec::new());
    for (k, (sc, ref_modes)) in reference.iter().enumerate() {
        if let Some((first, _)) = reference[..k].iter().find(|(f, _)| f.spec_hash == sc.spec_hash) {
            same.push(format!("case `{}` is case `{}` once the plant is set", sc.name, first.name));
            continue;
        }
        if let Some(m) = ref_modes.iter().find(|m| m.error.is_some()) {
            let why = m.error.as_deref().unwrap_or("");
            let (name, mode) = (&sc.name, &m.mode);
            return Err(format!(
                "error: {name}: the reference plant at dt {reference_dt} fails in mode `{mode}`: {why}"
            ));
        }
        let runs: Vec<&[ModeResult]> = rapier.iter().map(|r| case(r, &sc.name)).collect();
        out.push(study_of(sc, ref_modes, case(&coarse, &sc.name), dts, &runs, reference_dt));
    }
    Ok((out, same))
}

/// One case's study from its runs.
fn study_of(
    sc: &Scenario,
    ref_modes: &[ModeResult],
    coarse: &[ModeResult],
    dts: &[f64],
    runs: &[&[ModeResult]],
    reference_dt: f64,
) -> Study {
    let metrics = compared_metrics(sc);
    let scale = scale(ref_modes, &metrics);
    let (reference_self, _) = compare(ref_modes, coarse, &metrics, scale.value);
    let mut rows: Vec<Row> = Vec::new();
    for (&dt, modes) in dts.iter().zip(runs) {
        let (worst_abs, worst_own) = compare(ref_modes, modes, &metrics, scale.value);
        let order = rows.last().and_then(|p| observed_order(p.dt, p.worst_abs.value, dt, worst_abs.value));
        rows.push(Row {
            dt,
            steps: (sc.period / dt).round() as usize,
            worst_scaled: worst_abs.value / scale.value,
            worst_abs,
            worst_own,
            order,
            median_wall_s: median(modes.iter().map(|m| m.wall_s).collect()),
            failed: modes.iter().filter_map(|m| m.error.clone().map(|e| (m.mode.clone(), e))).collect(),
        });
    }
    let first_peak = metrics.first().cloned().unwrap_or_default();
    Study {
        scenario: sc.name.clone(),
        peak_errors: peak_errors(ref_modes, runs, &first_peak),
        metrics,
        scale,
        reference_dt,
        reference_self,
        rows,
    }
}

fn percent(x: f64) -> String {
    format!("{} %", sig4(100.0 * x))
}

/// The study as Markdown: the dt table, then the per-mode peak errors.
pub fn render(s: &Study) -> String {
    let mut md = format!(
        "## {}: rapier against the reference plant (RK4, dt {:e})\n\n\
         Compared: the peaks of {} metrics (every base torque and torque change, whole run and the paper's phases).\n\
         Scale: {} Nm (`{}`, mode `{}`). The reference at dt {:e} differs from it by at most {} Nm (`{}`, mode `{}`).\n\n\
         | rapier dt | steps per period | worst Δ peak (Nm) | ÷ scale | where | worst ÷ own peak | where | observed order | median wall per mode |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        s.scenario,
        s.reference_dt,
        s.metrics.len(),
        sig4(s.scale.value),
        s.scale.metric,
        s.scale.mode,
        2.0 * s.reference_dt,
        sig4(s.reference_self.value),
        s.reference_self.metric,
        s.reference_self.mode,
    );
    for r in &s.rows {
        md.push_str(&format!(
            "| {:e} | {} | {} | {} | {} `{}` | {} | {} `{}` | {} | {:.3} s |\n",
            r.dt,
            r.steps,
            sig4(r.worst_abs.value),
            percent(r.worst_scaled),
            r.worst_abs.mode,
            r.worst_abs.metric,
            percent(r.worst_own.value),
            r.worst_own.mode,
            r.worst_own.metric,
            r.order.map_or("—".to_string(), |p| format!("{p:.2}")),
            r.median_wall_s,
        ));
    }
    for r in &s.rows {
        for (mode, e) in &r.failed {
            md.push_str(&format!("\nrapier at dt {:e} fails in mode `{mode}`: {e}\n", r.dt));
        }
    }
    if let Some(metric) = s.metrics.first() {
        md.push_str(&format!("\nRelative error of each mode's peak `{metric}`:\n\n| mode |"));
        for r in &s.rows {
            md.push_str(&format!(" dt {:e} |", r.dt));
        }
        md.push_str(&format!("\n|---|{}\n", "---|".repeat(s.rows.len())));
        for (mode, errs) in &s.peak_errors {
            let cells: Vec<String> = errs.iter().map(|e| e.map_or("—".to_string(), percent)).collect();
            md.push_str(&format!("| {mode} | {} |\n", cells.join(" | ")));
        }
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn mode(name: &str, metrics: &[(&str, f64)]) -> ModeResult {
        ModeResult {
            mode: name.into(),
            error: None,
            metrics: metrics.iter().map(|(k, v)| (k.to_string(), *v)).collect::<BTreeMap<_, _>>(),
            wall_s: 0.1,
            warnings: Vec::new(),
        }
    }

    const ALL: &str = "b_torque.peak_abs.all";
    const ACC: &str = "b_torque.peak_abs.acceleration";

    #[test]
    fn compare_finds_the_worst_absolute_and_own_differences() {
        let metrics = vec![ALL.to_string(), ACC.to_string()];
        let reference = [mode("off", &[(ALL, 100.0), (ACC, 80.0)]), mode("rns", &[(ALL, 4.0), (ACC, 2.0)])];
        let run = [mode("off", &[(ALL, 100.3), (ACC, 80.1)]), mode("rns", &[(ALL, 4.1), (ACC, 2.2)])];
        let s = scale(&reference, &metrics);
        assert_eq!((s.value, s.mode.as_str(), s.metric.as_str()), (100.0, "off", ALL));
        let (abs, own) = compare(&reference, &run, &metrics, s.value);
        assert!((abs.value - 0.3).abs() < 1e-12 && abs.mode == "off" && abs.metric == ALL, "{abs:?}");
        assert!((own.value - 0.1).abs() < 1e-12 && own.mode == "rns" && own.metric == ACC, "{own:?}");
    }

    #[test]
    fn a_failed_mode_and_a_negligible_reference_are_left_out() {
        let metrics = vec![ALL.to_string()];
        let reference = [mode("off", &[(ALL, 100.0)]), mode("rns", &[(ALL, 1e-12)])];
        let mut failed = mode("off", &[(ALL, 1e6)]);
        failed.error = Some("diverged".into());
        let run = [failed, mode("rns", &[(ALL, 2e-12)])];
        let (abs, own) = compare(&reference, &run, &metrics, 100.0);
        assert_eq!(abs.mode, "rns", "the failed mode is not compared");
        assert!(own.mode.is_empty(), "a reference of 1e-12 Nm against a scale of 100 Nm has no own error: {own:?}");
    }

    #[test]
    fn observed_order_is_one_for_an_error_that_halves_with_dt() {
        let p = observed_order(5e-4, 0.2, 2.5e-4, 0.1).unwrap();
        assert!((p - 1.0).abs() < 1e-12, "{p}");
        let p = observed_order(1e-3, 0.4, 2.5e-4, 0.025).unwrap();
        assert!((p - 2.0).abs() < 1e-12, "{p}");
        assert_eq!(observed_order(5e-4, 0.0, 2.5e-4, 0.1), None);
    }

    #[test]
    fn without_an_off_mode_the_scale_is_the_largest_peak_of_any_mode() {
        let metrics = vec![ALL.to_string()];
        let reference = [mode("rns", &[(ALL, 3.0)]), mode("track", &[(ALL, -7.0)])];
        assert_eq!(scale(&reference, &metrics).value, 7.0);
    }
}
