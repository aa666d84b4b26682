//! Bitwise determinism: twice in one process and across two processes (the
//! test re-runs its own binary with an environment variable and compares the
//! hash the child prints).

#[path = "plant_common.rs"]
mod common;

use std::collections::hash_map::DefaultHasher;
use std::hash::Hasher;

use common::{load, options, q0_paper};
use rns_harness::plant::{build, NoiseOptions, PlantKind};

const CHILD: &str = "RNS_PLANT_DETERMINISM_CHILD";

/// Hash of every sensor reading and the final state over 0.2 s of a
/// torque history, with sensor noise on.
fn run_hash(kind: PlantKind) -> u64 {
    let model = load("justin");
    let mut o = options(kind, 1e-3, 1);
    o.noise = Some(NoiseOptions { seed: 11, q_std: 1e-4, qd_std: 1e-3, base_torque_std: 0.5 });
    o.encoder_resolution = 1e-5;
    o.viscous_friction = vec![0.5];
    o.coulomb_friction = vec![0.2];
    let mut plant = build(&model, &o, &q0_paper(&model)).unwrap();
    let n = model.nq() - model.nb();
    let mut h = DefaultHasher::new();
    for i in 0..200 {
        let tau: Vec<f64> = (0..n).map(|k| ((i * 7 + k * 13) % 17) as f64 - 8.0).collect();
        plant.step(&tau, 1e-3).unwrap();
        let s = plant.sensors();
        for v in s.q.iter().chain(&s.qd).chain(&s.base_tau).chain(&s.coupling_violation) {
            h.write_u64(v.to_bits());
        }
    }
    let (q, qd) = plant.state_full();
    for v in q.iter().chain(&qd) {
        h.write_u64(v.to_bits());
    }
    h.finish()
}

#[test]
fn child_process_prints_hashes() {
    if std::env::var(CHILD).is_ok() {
        println!("HASH rapier {}", run_hash(PlantKind::Rapier));
        println!("HASH reference {}", run_hash(PlantKind::Reference));
    }
}

#[test]
fn bitwise_identical_in_process_and_across_processes() {
    let rapier = run_hash(PlantKind::Rapier);
    let reference = run_hash(PlantKind::Reference);
    assert_eq!(rapier, run_hash(PlantKind::Rapier), "rapier differs between two runs in one process");
    assert_eq!(reference, run_hash(PlantKind::Reference), "reference differs between two runs in one process");
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "child_process_prints_hashes", "--nocapture", "--test-threads=1"])
        .env(CHILD, "1")
        .output()
        .expect("re-run the test binary");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let child = |name: &str| -> u64 {
        stdout
            .lines()
            // libtest may print "test ... " before the first line of output.
            .find_map(|l| l.split_once(&format!("HASH {name} ")).map(|(_, h)| h))
            .unwrap_or_else(|| panic!("child printed no {name} hash:\n{stdout}"))
            .trim()
            .parse()
            .unwrap()
    };
    assert_eq!(child("rapier"), rapier, "rapier differs across processes");
    assert_eq!(child("reference"), reference, "reference differs across processes");
}
