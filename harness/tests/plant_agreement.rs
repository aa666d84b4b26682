//! The same controller and motion into both plants: they agree, and rapier's
//! error shrinks about 2× when its dt halves (first order).
#![allow(non_snake_case)]

#[path = "plant_common.rs"]
mod common;

use common::{load, options, paper_run, q0_paper, PaperRun};
use rns_harness::plant::{build, PlantKind, DEFAULT_DT, DEFAULT_SUBSTEPS};

const PERIOD: f64 = 1e-3;
const T_END: f64 = 0.9;

fn run(kind: PlantKind, dt: f64, substeps: usize) -> PaperRun {
    let model = load("justin");
    let mut plant = build(&model, &options(kind, dt, substeps), &q0_paper(&model)).unwrap();
    paper_run(&model, plant.as_mut(), PERIOD, T_END).unwrap()
}

/// The convergence table of the module doc (slow: `cargo test -- --ignored`).
#[test]
#[ignore]
fn convergence_table() {
    let truth = run(PlantKind::Reference, 1.25e-4, 1);
    let reference_coarse = run(PlantKind::Reference, 2.5e-4, 1);
    let peak = truth.peak_roll();
    println!("reference dt 1.25e-4: peak roll base torque {peak:.4} Nm");
    println!("reference dt 2.5e-4 vs 1.25e-4: max diff {:.3e} Nm", reference_coarse.max_diff_roll(&truth));
    println!("| dt | substeps | peak Nm | peak rel. diff | max abs diff Nm | max diff / peak |");
    for substeps in [1, 4] {
        // 1e-3 / 3: three plant steps per 1 kHz control period.
        for dt in [1e-3, 5e-4, 1e-3 / 3.0, 2.5e-4, 1.25e-4] {
            if substeps == 4 && dt < 5e-4 {
                continue;
            }
            let r = run(PlantKind::Rapier, dt, substeps);
            let d = r.max_diff_roll(&truth);
            println!(
                "| {dt:.3e} | {substeps} | {:.4} | {:.3e} | {d:.3e} | {:.3e} |",
                r.peak_roll(),
                (r.peak_roll() - peak).abs() / peak,
                d / peak
            );
        }
    }
}

#[test]
fn rapier_agrees_with_reference_and_converges_first_order() {
    // RK4 at 1e-3 is within 6e-5 Nm of RK4 at 1.25e-4 here (measured: 2.4e-7 Nm
    // between 2.5e-4 and 1.25e-4, fourth order), far below rapier's error.
    let truth = run(PlantKind::Reference, 1e-3, 1);
    let peak = truth.peak_roll();
    assert!(peak > 10.0, "the motion should load the base roll spring, peak {peak} Nm");
    let fine = run(PlantKind::Rapier, DEFAULT_DT, DEFAULT_SUBSTEPS);
    let coarse = run(PlantKind::Rapier, 2.0 * DEFAULT_DT, DEFAULT_SUBSTEPS);
    let (e_fine, e_coarse) = (fine.max_diff_roll(&truth), coarse.max_diff_roll(&truth));
    let peak_rel = (fine.peak_roll() - peak).abs() / peak;
    println!("peak {peak:.4} Nm, rapier peak rel diff {peak_rel:.3e}, max diff {e_fine:.3e} / {e_coarse:.3e} Nm");
    // Measured at dt = 5e-4, 1 substep: peak 0.24 %, max diff 0.30 % of the peak;
    // error ratio for dt 1e-3 / 5e-4: 2.00.
    assert!(peak_rel < 0.01, "peak base torque differs by {:.3} % (bound 1 %)", 100.0 * peak_rel);
    let ratio = e_coarse / e_fine;
    assert!((1.5..3.0).contains(&ratio), "halving dt shrank the error by {ratio:.2} (first order: ~2)");
}
