//! `cargo xtask verify`: the main job, what CI runs. It checks every robot
//! model in models/ (loads; H symmetric positive definite at every named
//! pose; RNEA = H q̈ + c + g), that `specs/scenario.schema.json` is current,
//! then runs every scenario (or those matching FILTER / in shard K/N),
//! evaluates the criteria, compares with the goldens (never writes them;
//! on a mismatch outside CI it leaves `golden/*.snap.new` for review) and
//! writes the reports. Exit code: 0 all pass, 1 a criterion, a run or a
//! golden failed, 2 bad input.
#![allow(non_snake_case)]

use std::process::ExitCode;

use nalgebra::DVector;
use rns_controller::{coupling, crba, gravity, rnea, velocity_term, Data, Model};

#[derive(clap::Args, Default)]
pub struct Args {
    #[command(flatten)]
    pub common: crate::scenarios::Common,
    /// Run only shard K of N (1-based), e.g. `--shard 2/4`.
    #[arg(long, value_parser = crate::scenarios::parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Also print (and write to the step summary and `<out>/golden-diff.md`) every
    /// metric and verdict that differs from the goldens at git revision REV.
    #[arg(long, value_name = "REV")]
    pub against: Option<String>,
    /// Write pending `golden/*.snap.new` files on a mismatch even when CI is set.
    #[arg(long)]
    pub write_pending: bool,
}

pub fn run(args: Args) -> ExitCode {
    let models_failed = check_models();
    let job = crate::scenarios::Job {
        shard: args.shard,
        against: args.against.clone(),
        write_pending: args.write_pending,
        ..Default::default()
    };
    let code = crate::scenarios::verify(&args.common, &job);
    if models_failed > 0 && code == ExitCode::SUCCESS {
        return ExitCode::from(1);
    }
    code
}

/// Model checks of every variant in models/; prints one line, returns the number of failures.
fn check_models() -> usize {
    let dir = crate::workspace_root().join("models");
    let mut entries: Vec<_> = match std::fs::read_dir(&dir) {
        Ok(rd) => {
            rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect()
        }
        Err(e) => {
            eprintln!("error: {}: {e}", dir.display());
            return 1;
        }
    };
    entries.sort();
    let mut failed = 0;
    let mut checks = 0;
    for path in &entries {
        match check_model(path) {
            Ok(lines) => checks += lines.len(),
            Err(e) => {
                failed += 1;
                println!("FAIL {}: {e}", path.display());
            }
        }
    }
    println!("models: {} checked at {checks} poses, {failed} failed", entries.len());
    failed
}

/// Model checks at every named pose, with a moving state to exercise c.
pub fn check_model(path: &std::path::Path) -> Result<Vec<String>, String> {
    let model = Model::load(path).map_err(|e| e.to_string())?;
    let mut data = Data::new(&model);
    let n = model.nq_full();
    let mut out = Vec::new();
    for (name, q_ind) in &model.poses {
        let mut q = DVector::zeros(n);
        coupling::expand_position(&model, q_ind.as_slice(), &mut q);
        let qd = DVector::from_fn(n, |i, _| 0.3 * ((i as f64) * 0.7).sin());
        let qdd = DVector::from_fn(n, |i, _| 0.5 * ((i as f64) * 1.3).cos());
        crba::crba(&model, &mut data, q.as_slice());
        let H = data.H.clone();
        let asym = (&H - H.transpose()).abs().max();
        if asym > 1e-12 * H.abs().max() {
            return Err(format!("pose `{name}`: H is not symmetric (max |H − Hᵀ| = {asym:.3e})"));
        }
        let Some(chol) = H.clone().cholesky() else {
            return Err(format!("pose `{name}`: H is not positive definite"));
        };
        let min_pivot = chol.l().diagonal().min();
        gravity::gravity(&model, &mut data, q.as_slice());
        let g = data.g.clone();
        velocity_term::velocity_term(&model, &mut data, q.as_slice(), qd.as_slice(), qd.as_slice());
        let c = data.c.clone();
        rnea::rnea(&model, &mut data, q.as_slice(), qd.as_slice(), qdd.as_slice());
        let resid = (&data.tau - (&H * &qdd + &c + &g)).abs().max();
        let scale = data.tau.abs().max().max(1.0);
        // Measured residuals are ~1e-13 relative on these models; 1e-10 leaves room for other URDFs.
        if resid > 1e-10 * scale {
            return Err(format!("pose `{name}`: RNEA − (H q̈ + c + g) = {resid:.3e} (relative {:.1e})", resid / scale));
        }
        out.push(format!(
            "{} pose `{name}`: H SPD (min Cholesky pivot {min_pivot:.3e}), RNEA = Hq̈+c+g to {:.1e} relative",
            model.name,
            resid / scale
        ));
    }
    Ok(out)
}
