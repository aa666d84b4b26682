//! `cargo xtask converge SPEC`: the plant-convergence tables of one spec
//! ([`rns_harness::convergence`]): rapier at several plant steps against the
//! reference plant, so that a plant step is chosen from measurements.
use std::path::PathBuf;
use std::process::ExitCode;

use rns_harness::convergence;

use crate::scenarios::{parse_sets, registry, Limits};

#[derive(clap::Args)]
pub struct Args {
    /// A spec file.
    pub spec: PathBuf,
    /// A rapier plant step to compare, s (repeatable; default: the spec's
    /// step times 2, 1 and 1/2, those that divide the control period).
    #[arg(long = "dt", value_name = "SECONDS")]
    pub dts: Vec<f64>,
    /// The reference plant's step, s (default: half the finest rapier step).
    #[arg(long, value_name = "SECONDS")]
    pub reference_dt: Option<f64>,
    /// Override a spec field (repeatable), as `run --set`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Parallel runs (default 1, so that the wall times are one core's).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    #[command(flatten)]
    pub limits: Limits,
}

/// Whether `dt` is a finite step > 0 that divides `period` a whole number of
/// times (within the relative 1e-6 validation allows).
fn divides(period: f64, dt: f64) -> bool {
    let k = period / dt;
    dt.is_finite() && dt > 0.0 && k.round() >= 1.0 && (k - k.round()).abs() <= 1e-6 * k.round()
}

pub fn run(a: Args) -> ExitCode {
    let sets = match parse_sets(&a.sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let reg = registry();
    let confine = a.limits.confine_to();
    let opts = a.limits.load_options(&reg, &confine);
    let first = match rns_harness::validate::load_with_options(&a.spec, &sets, &opts) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let Some(sc) = first.first() else {
        eprintln!("error: {}: no scenario", a.spec.display());
        return ExitCode::from(2);
    };
    let mut dts = a.dts.clone();
    if dts.is_empty() {
        dts = [2.0, 1.0, 0.5].iter().map(|f| f * sc.plant.dt).filter(|&dt| divides(sc.period, dt)).collect();
    }
    dts.sort_by(|x, y| y.total_cmp(x));
    let reference_dt = a.reference_dt.unwrap_or(0.5 * dts.last().copied().unwrap_or(sc.plant.dt));
    let steps = dts
        .iter()
        .map(|dt| ("--dt", *dt))
        .chain([("--reference-dt", reference_dt), ("--reference-dt (× 2)", 2.0 * reference_dt)]);
    for (flag, dt) in steps {
        if !divides(sc.period, dt) {
            eprintln!(
                "error: {flag} {dt:e}: the control period {} s is not a whole number of plant steps of {dt:e} s\n  expected: a plant step > 0 s that divides the period",
                sc.period
            );
            return ExitCode::from(2);
        }
    }
    let (studies, left) = match convergence::study(&a.spec, &sets, &opts, &dts, reference_dt, a.jobs.max(1)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    for s in &studies {
        println!("{}", convergence::render(s));
    }
    for line in &left {
        println!("{line}: shown once");
    }
    if studies.is_empty() {
        eprintln!("error: {}: no case to compare", a.spec.display());
        return ExitCode::from(2);
    }
    if studies.iter().flat_map(|s| &s.rows).any(|r| !r.failed.is_empty()) {
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}
