//! Plant benchmarks (`cargo bench -p rns-harness --bench plant`).
//!
//! - `plant_step/*`: one plant step (`Plant::step` over one dt) on Justin at
//!   dt = 2.5e-4 s, the paper-set specs' plant step, with the robot held at
//!   `arms_extended` by a joint PD around the start pose's gravity torque:
//!   rapier at 1 and 4 substeps, the RK4 reference.
//! - `paper_mode/*`: one 1.5 s paper-set-like mode at a 1 kHz control rate
//!   (4 plant steps per tick; `rapier_dt5e-4`: 2, the suite's default dt): right_arm_joint_2 moves +30° in 0.55 s from
//!   0.1 s on (cubic), the other joints held by a PD with gravity
//!   compensation from the model (a few µs per tick, cheaper than the RNS
//!   law, so this is mostly plant). Plant construction is not timed.
//! - `plant_scaling` (printed, not a criterion benchmark): one rapier step and
//!   one reference step on generated serial chains and branched trees of 10,
//!   20, 30, 40 and 60 DOF, each with one spring base coordinate, and the
//!   exponent p of `time ∝ DOF^p` fitted by least squares on log-log medians.
//!   Runs when no filter is given or the filter matches `plant_scaling`.
//!
//! Times are this thread's on-CPU time (`CLOCK_THREAD_CPUTIME_ID`; wall time
//! where that is unavailable): on a machine shared with other jobs it is what
//! the same run takes on an idle core, where wall time would count the waits.
#![allow(non_snake_case)]
// Index loops over several parallel arrays read like the math here.
#![allow(clippy::needless_range_loop)]

use std::path::Path;
use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, BatchSize, Criterion};
use rns_controller::coupling::{crba_independent, gravity_independent};
use rns_controller::variant::{BaseSpec, VariantFile};
use rns_controller::{Data, IndependentData, Model, ModelOverrides};
use rns_harness::plant::{build, Plant, PlantKind, PlantOptions, DEFAULT_DT};

/// The paper-set specs' plant step and control period.
const DT: f64 = 2.5e-4;
const PERIOD: f64 = 1e-3;

/// This thread's on-CPU time, s.
#[cfg(all(target_os = "linux", target_pointer_width = "64"))]
fn cpu_seconds() -> f64 {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    extern "C" {
        fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut ts = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec (64-bit Linux layout).
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Wall time since the first call, s (no per-thread CPU clock here).
#[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
fn cpu_seconds() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_secs_f64()
}

/// Criterion's measurement on [`cpu_seconds`], printed like wall time.
struct CpuTime;

impl Measurement for CpuTime {
    type Intermediate = f64;
    type Value = Duration;
    fn start(&self) -> f64 {
        cpu_seconds()
    }
    fn end(&self, start: f64) -> Duration {
        Duration::from_secs_f64((cpu_seconds() - start).max(0.0))
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        // Nanoseconds, as WallTime's.
        WallTime.formatter()
    }
}

fn justin() -> Model {
    Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/justin.toml")).expect("justin loads")
}

fn options(kind: PlantKind, dt: f64, substeps: usize) -> PlantOptions {
    PlantOptions { kind, dt, substeps, ..PlantOptions::default() }
}

/// A joint PD (per actuated joint) around the gravity torque of `q0`: Table-I
/// like stiffnesses capped at ω_n = 60 rad/s against the effective inertia
/// `1/(H⁻¹)_kk` at `q0`, damping ratio 0.7 (as `tests/plant_common.rs`).
struct Hold {
    q0: Vec<f64>,
    g0: Vec<f64>,
    kp: Vec<f64>,
    kd: Vec<f64>,
}

impl Hold {
    fn new(model: &Model, q0: &[f64], kp_nominal: f64) -> Hold {
        let (nb, nq) = (model.nb(), model.nq());
        let (mut data, mut ind) = (Data::new(model), IndependentData::new(model));
        crba_independent(model, &mut data, &mut ind, q0);
        gravity_independent(model, &mut data, &mut ind, q0);
        let Hinv = ind.H.clone().try_inverse().expect("H_ind invertible");
        let I_eff: Vec<f64> = (nb..nq).map(|k| 1.0 / Hinv[(k, k)]).collect();
        let kp: Vec<f64> = I_eff.iter().map(|I| kp_nominal.min(I * 60.0 * 60.0)).collect();
        let kd = kp.iter().zip(&I_eff).map(|(kp, I)| 2.0 * 0.7 * (kp * I).sqrt()).collect();
        Hold { q0: q0[nb..].to_vec(), g0: ind.g.as_slice()[nb..].to_vec(), kp, kd }
    }

    fn torques(&self, plant: &dyn Plant, tau: &mut [f64]) {
        let s = plant.sensors();
        for k in 0..tau.len() {
            tau[k] = self.g0[k] + self.kp[k] * (self.q0[k] - s.q[k]) - self.kd[k] * s.qd[k];
        }
    }
}

fn plant_step(c: &mut Criterion<CpuTime>) {
    let model = justin();
    let q0 = model.pose("arms_extended").expect("pose").as_slice().to_vec();
    let hold = Hold::new(&model, &q0, 500.0);
    let mut tau = vec![0.0; model.nq() - model.nb()];
    let mut group = c.benchmark_group("plant_step");
    for (name, kind, substeps) in [
        ("rapier_1_substep", PlantKind::Rapier, 1),
        ("rapier_4_substeps", PlantKind::Rapier, 4),
        ("reference_rk4", PlantKind::Reference, 1),
    ] {
        let mut plant = build(&model, &options(kind, DT, substeps), &q0).expect("plant builds");
        group.bench_function(name, |b| {
            b.iter(|| {
                hold.torques(plant.as_ref(), &mut tau);
                plant.step(&tau, DT).expect("step")
            })
        });
    }
    group.finish();
}

/// The paper's motion under a PD with gravity compensation, 1.5 s at 1 kHz.
fn paper_mode(
    model: &Model,
    (data, ind): (&mut Data, &mut IndependentData),
    hold: &Hold,
    plant: &mut dyn Plant,
) -> f64 {
    let nb = model.nb();
    let j = model.independent_index("right_arm_joint_2").expect("joint") - nb;
    let (t0, T, dq) = (0.1, 0.55, 30f64.to_radians());
    let mut q = vec![0.0; model.nq()];
    let mut tau = vec![0.0; model.nq() - nb];
    let mut peak = 0.0f64;
    for _ in 0..(1.5 / PERIOD).round() as usize {
        let s = plant.sensors();
        q[..nb].copy_from_slice(s.base_q.as_slice());
        q[nb..].copy_from_slice(s.q.as_slice());
        gravity_independent(model, data, ind, &q);
        let x = ((s.t - t0) / T).clamp(0.0, 1.0);
        for k in 0..tau.len() {
            let (mut q_des, mut qd_des) = (hold.q0[k], 0.0);
            if k == j {
                q_des += dq * (3.0 * x * x - 2.0 * x * x * x);
                qd_des = dq * (6.0 * x - 6.0 * x * x) / T;
            }
            tau[k] = ind.g[nb + k] + hold.kp[k] * (q_des - s.q[k]) + hold.kd[k] * (qd_des - s.qd[k]);
        }
        peak = peak.max(s.base_tau[0].abs());
        plant.step(&tau, PERIOD).expect("step");
    }
    peak
}

fn paper_modes(c: &mut Criterion<CpuTime>) {
    let model = justin();
    let q0 = model.pose("arms_extended").expect("pose").as_slice().to_vec();
    let hold = Hold::new(&model, &q0, 700.0);
    let (mut data, mut ind) = (Data::new(&model), IndependentData::new(&model));
    let mut group = c.benchmark_group("paper_mode");
    group.sample_size(10).measurement_time(Duration::from_secs(8));
    // The paper-set specs' dt, and the scenario suite's default (issue 9's
    // 0.25 s target; its accuracy is the paper-set table in plant/mod.rs).
    let cases = [
        ("rapier", PlantKind::Rapier, DT),
        ("rapier_dt5e-4", PlantKind::Rapier, DEFAULT_DT),
        ("reference_rk4", PlantKind::Reference, DT),
    ];
    for (name, kind, dt) in cases {
        group.bench_function(name, |b| {
            b.iter_batched(
                || build(&model, &options(kind, dt, 1), &q0).expect("plant builds"),
                |mut plant| paper_mode(&model, (&mut data, &mut ind), &hold, plant.as_mut()),
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

#[derive(Clone, Copy, PartialEq)]
enum Topology {
    /// Each body hangs from the previous one.
    Chain,
    /// Body i hangs from body (i - 1) / 2: a binary tree of depth log2(n).
    Tree,
}

/// A URDF with `n` revolute joints: `base` (about x, from the world; the
/// variant makes it a spring-damper base coordinate) and `j1..j{n-1}`. Links
/// hang along -z (0.25 m, 1 kg, CoM at mid-length); axes cycle y, x, y, z;
/// siblings are offset ±0.1 m in x.
fn generated_urdf(topology: Topology, n: usize) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"generated\">\n  <link name=\"world\"/>\n");
    let axes = ["0 1 0", "1 0 0", "0 1 0", "0 0 1"];
    for i in 0..n {
        s += &format!(
            "  <link name=\"l{i}\"><inertial><origin xyz=\"0 0 -0.125\" rpy=\"0 0 0\"/><mass value=\"1\"/>\
             <inertia ixx=\"0.006\" ixy=\"0\" ixz=\"0\" iyy=\"0.006\" iyz=\"0\" izz=\"0.001\"/></inertial></link>\n"
        );
        let (name, parent, origin, axis) = if i == 0 {
            ("base".to_string(), "world".to_string(), "0 0 0".to_string(), "1 0 0")
        } else {
            let (parent, x) = match topology {
                Topology::Chain => (i - 1, 0.0),
                Topology::Tree => ((i - 1) / 2, if i % 2 == 1 { 0.1 } else { -0.1 }),
            };
            (format!("j{i}"), format!("l{parent}"), format!("{x} 0 -0.25"), axes[i % axes.len()])
        };
        s += &format!(
            "  <joint name=\"{name}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"{origin}\" rpy=\"0 0 0\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-3.14\" upper=\"3.14\" effort=\"100\" velocity=\"10\"/></joint>\n"
        );
    }
    s + "</robot>\n"
}

fn generated_model(topology: Topology, n: usize) -> Model {
    let variant = VariantFile {
        name: format!("generated-{n}"),
        urdf: "generated.urdf".into(),
        gravity: [0.0, 0.0, -9.81],
        base: vec![BaseSpec {
            joint: "base".into(),
            joint_type: None,
            axis: None,
            pivot: None,
            stiffness: 2e4,
            damping: 200.0,
            rest: 0.0,
        }],
        groups: Default::default(),
        coupling: Vec::new(),
        poses: Default::default(),
        lock: Default::default(),
        repair_inertia: Vec::new(),
    };
    let urdf = generated_urdf(topology, n);
    Model::from_strings(
        &urdf,
        Path::new("generated.urdf"),
        &variant,
        Path::new("generated.toml"),
        &ModelOverrides::default(),
    )
    .expect("generated model builds")
}

/// A plant on a generated model whose joints swing from a perturbed start
/// under viscous friction, with zero torque.
fn scaling_plant(model: &Model, kind: PlantKind) -> Box<dyn Plant> {
    let q0: Vec<f64> = (0..model.nq()).map(|i| if i == 0 { 0.0 } else { 0.1 * (i as f64).sin() }).collect();
    let options = PlantOptions { viscous_friction: vec![1.0], ..options(kind, DT, 1) };
    build(model, &options, &q0).expect("plant builds")
}

/// Median time of one plant step, µs: 21 samples of a batch of steps lasting
/// about 5 ms each, after 0.2 s of warm-up.
fn median_step_us(model: &Model, kind: PlantKind) -> f64 {
    let mut plant = scaling_plant(model, kind);
    let tau = vec![0.0; model.nq() - model.nb()];
    let mut step = || plant.step(&tau, DT).expect("step");
    let warm = cpu_seconds();
    let mut steps = 0usize;
    while cpu_seconds() - warm < 0.2 {
        step();
        steps += 1;
    }
    let batch = ((steps as f64 * 5e-3 / (cpu_seconds() - warm)) as usize).max(1);
    let mut samples: Vec<f64> = (0..21)
        .map(|_| {
            let t = cpu_seconds();
            for _ in 0..batch {
                step();
            }
            (cpu_seconds() - t) * 1e6 / batch as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Least-squares slope of ln t against ln n.
fn exponent(n: &[usize], t: &[f64]) -> f64 {
    let x: Vec<f64> = n.iter().map(|&n| (n as f64).ln()).collect();
    let y: Vec<f64> = t.iter().map(|t| t.ln()).collect();
    let (mx, my) = (x.iter().sum::<f64>() / x.len() as f64, y.iter().sum::<f64>() / y.len() as f64);
    let sxy: f64 = x.iter().zip(&y).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = x.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

fn plant_scaling() {
    // Criterion's options that take a value; any other positional argument is a filter.
    const WITH_VALUE: [&str; 13] = [
        "--save-baseline",
        "--baseline",
        "--baseline-lenient",
        "--load-baseline",
        "--profile-time",
        "--sample-size",
        "--warm-up-time",
        "--measurement-time",
        "--nresamples",
        "--noise-threshold",
        "--confidence-level",
        "--significance-level",
        "--color",
    ];
    let args: Vec<String> = std::env::args().skip(1).collect();
    let filters: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with('-') && (*i == 0 || !WITH_VALUE.contains(&args[i - 1].as_str())))
        .map(|(_, a)| a)
        .collect();
    if !filters.is_empty() && !filters.iter().any(|f| "plant_scaling".contains(f.as_str())) {
        return;
    }
    let dofs = [10, 20, 30, 40, 60];
    let columns = [
        ("chain rapier", Topology::Chain, PlantKind::Rapier),
        ("chain reference", Topology::Chain, PlantKind::Reference),
        ("tree rapier", Topology::Tree, PlantKind::Rapier),
        ("tree reference", Topology::Tree, PlantKind::Reference),
    ];
    // `cargo test --benches` runs bench binaries without `--bench`: check
    // that every model builds and steps, measure nothing.
    if !args.iter().any(|a| a == "--bench") {
        for &(_, topology, kind) in &columns {
            for &n in &dofs {
                let model = generated_model(topology, n);
                let tau = vec![0.0; model.nq() - model.nb()];
                scaling_plant(&model, kind).step(&tau, DT).expect("step");
            }
        }
        println!("Testing plant_scaling\nSuccess");
        return;
    }
    let table: Vec<Vec<f64>> = columns
        .iter()
        .map(|&(_, topology, kind)| dofs.iter().map(|&n| median_step_us(&generated_model(topology, n), kind)).collect())
        .collect();
    println!("\nplant_scaling: median on-CPU µs per plant step (dt {DT:e} s, one spring base coordinate)");
    println!("| DOF | {} |", columns.map(|c| c.0).join(" | "));
    println!("|---|{}", "---|".repeat(columns.len()));
    for (r, n) in dofs.iter().enumerate() {
        let row: Vec<String> = table.iter().map(|col| format!("{:.1}", col[r])).collect();
        println!("| {n} | {} |", row.join(" | "));
    }
    let p: Vec<String> = table.iter().map(|col| format!("{:.2}", exponent(&dofs, col))).collect();
    println!("| exponent p (t ∝ DOF^p) | {} |\n", p.join(" | "));
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = plant_step, paper_modes
}

fn main() {
    benches();
    plant_scaling();
    Criterion::default().with_measurement(CpuTime).configure_from_args().final_summary();
}
