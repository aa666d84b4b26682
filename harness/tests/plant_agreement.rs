//! The same controller and motion into both plants: they agree, and rapier's
//! error shrinks about 2× when its dt halves (first order). Also the
//! convergence study (`cargo xtask converge`) on the planar model: rapier's
//! worst peak difference from the converged reference halves with the plant
//! step, and the reference (RK4) at twice its step agrees with itself far
//! below that.
#![allow(non_snake_case)]

#[path = "plant_common.rs"]
mod common;

use std::path::Path;

use common::{load, options, paper_run, q0_paper, PaperRun};
use rns_controller::control::Registry;
use rns_harness::convergence::study;
use rns_harness::plant::{build, PlantKind, DEFAULT_DT, DEFAULT_SUBSTEPS};
use rns_harness::validate::LoadOptions;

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

#[test]
fn rapier_converges_to_the_reference_at_first_order() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/planar2-reactionless.toml");
    let reg = Registry::builtin();
    let (studies, same) = study(&spec, &[], &LoadOptions::new(&reg), &[5e-4, 2.5e-4], 1.25e-4, 1).unwrap();
    assert!(same.is_empty(), "{same:?}");
    assert_eq!(studies.len(), 1);
    let s = &studies[0];
    assert_eq!(s.metrics.len(), 8, "base torque and torque change, whole run and three phases: {:?}", s.metrics);
    assert_eq!((s.scale.mode.as_str(), s.scale.metric.as_str()), ("off", "base_torque.peak_abs.all"));
    let [coarse, fine] = &s.rows[..] else { panic!("two rows: {:?}", s.rows) };
    assert!(coarse.failed.is_empty() && fine.failed.is_empty());
    assert_eq!((coarse.steps, fine.steps), (2, 4));
    // First order predicts 1 (tests/plant_momentum.rs shows it for the momentum).
    let p = fine.order.expect("an order");
    assert!((0.8..=1.25).contains(&p), "observed order {p}");
    assert!(fine.worst_abs.value < coarse.worst_abs.value);
    // The reference is converged: its own step halving moves the peaks by
    // less than a thousandth of rapier's finest difference.
    assert!(s.reference_self.value < 1e-3 * fine.worst_abs.value, "{:?} vs {:?}", s.reference_self, fine.worst_abs);
    assert_eq!(s.peak_errors.len(), 2, "off and rns");
}

/// A sweep over `plant.kind` (as specs/byor-testbot-spring.toml's) gives
/// cases that are one case once the study sets the plant: studied once.
#[test]
fn cases_that_differ_only_in_the_plant_are_studied_once() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join("specs/planar2-reactionless.toml")).unwrap();
    let robot = root.join("models/planar2.toml").canonicalize().unwrap();
    let text = text.replace("robot = \"planar2\"", &format!("robot = {:?}", robot.display().to_string()))
        + "\n[sweep]\nkind = \"grid\"\nvalues = { \"plant.kind\" = [\"rapier\", \"reference\"] }\n";
    let dir = std::env::temp_dir().join(format!("rns-convergence-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("planar2-sweep.toml");
    std::fs::write(&spec, text).unwrap();
    let reg = Registry::builtin();
    let (studies, same) = study(&spec, &[], &LoadOptions::new(&reg), &[5e-4], 2.5e-4, 1).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(studies.len(), 1, "{studies:?}");
    assert_eq!(studies[0].scenario, "planar2-reactionless@kind=rapier");
    assert_eq!(
        same,
        ["case `planar2-reactionless@kind=reference` is case `planar2-reactionless@kind=rapier` once the plant is set"]
    );
    // The study's rapier row is rapier's (first order, far from the
    // reference's own agreement), not the reference's the case asked for.
    assert!(studies[0].rows[0].worst_abs.value > 1e3 * studies[0].reference_self.value, "{:?}", studies[0]);
}
