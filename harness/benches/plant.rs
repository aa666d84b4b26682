//! One plant step on the Justin model: rapier at 1 and 4 substeps, reference RK4.

use criterion::{criterion_group, criterion_main, Criterion};
use rns_controller::Model;
use rns_harness::plant::{build, PlantKind, PlantOptions};

fn justin() -> Model {
    Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/justin.toml")).expect("justin loads")
}

fn bench(c: &mut Criterion) {
    let model = justin();
    let q0 = model.pose("arms_extended").expect("pose").as_slice().to_vec();
    let n = model.nq() - model.nb();
    let tau: Vec<f64> = (0..n).map(|k| (k as f64 - 8.0) * 0.5).collect();
    let dt = 5e-4;
    for (name, kind, substeps) in [
        ("rapier_1_substep", PlantKind::Rapier, 1),
        ("rapier_4_substeps", PlantKind::Rapier, 4),
        ("reference_rk4", PlantKind::Reference, 1),
    ] {
        let options = PlantOptions { kind, dt, substeps, ..PlantOptions::default() };
        let mut plant = build(&model, &options, &q0).expect("plant builds");
        c.bench_function(&format!("plant_step/{name}"), |b| b.iter(|| plant.step(&tau, dt).expect("step")));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
