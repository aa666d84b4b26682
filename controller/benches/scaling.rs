//! How CRBA, RNEA and the control tick scale with the number of joints, on
//! generated robots: a serial chain and trees (a torso with two or four
//! arms), each on two revolute base coordinates with springs (so that the
//! RNS tick has a base to keep still), built from URDF text generated here.
//! Sizes 10, 20, 30, 40, 60 full coordinates (base included). After the runs
//! it prints, per robot and algorithm, the median times and the exponent p
//! of a log-log least-squares fit `t ≈ a · DOF^p`.
//!
//! `cargo bench -p rns-controller --bench scaling` (about 3 minutes;
//! criterion's usual arguments filter, e.g. `-- chain/tick`). Times are the
//! thread's CPU time per call (see `common::thread_time`).
//!
//! Expectations: CRBA is O(n·depth), O(n²) on a chain and less on a tree
//! (its ancestor walks are shorter); RNEA is O(n); the tick adds the law's
//! O(n²) products on H and the O(n³) Cholesky of H_aa, visible only at the
//! large sizes.

mod common;

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion};
use rns_controller::control::{Controller, ControllerConfig, KdPolicy, Measured, Reference};
use rns_controller::variant::VariantFile;
use rns_controller::{crba, rnea, Data, Model, ModelOverrides};

const SIZES: [usize; 5] = [10, 20, 30, 40, 60];
/// Samples per benchmark (criterion's measurement phase comes last, so the
/// last `SAMPLES` recorded samples are the measured ones).
const SAMPLES: usize = 40;

/// A generated robot: its URDF and its variant file (base coordinates, groups).
struct Robot {
    urdf: String,
    variant: String,
}

/// Robot shapes: arms hung from a torso (0 arms = one serial chain).
#[derive(Clone, Copy)]
enum Shape {
    Chain,
    Tree { arms: usize },
}

impl Shape {
    fn name(self) -> String {
        match self {
            Shape::Chain => "chain".into(),
            Shape::Tree { arms } => format!("tree{arms}"),
        }
    }
}

fn link(name: &str, m: f64) -> String {
    let i = 0.01 * m;
    format!(
        r#"<link name="{name}"><inertial><origin xyz="0.02 0.01 0.12" rpy="0 0 0"/><mass value="{m}"/>
<inertia ixx="{i}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial></link>"#,
        1.2 * i,
        0.8 * i
    )
}

fn joint(name: &str, parent: &str, child: &str, axis: &str, xyz: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/><limit lower="-3" upper="3" effort="100" velocity="5"/></joint>"#
    )
}

/// `dof` full coordinates: 2 base coordinates, then the chain, or a torso and
/// `arms` arms of equal length (the torso takes the remainder).
fn robot(shape: Shape, dof: usize) -> Robot {
    const AXES: [&str; 3] = ["0 0 1", "0 1 0", "1 0 0"];
    let mut links = vec![r#"<link name="world"/>"#.to_string()];
    let mut joints = Vec::new();
    links.push(link("roll", 0.1));
    links.push(link("platform", 50.0));
    joints.push(joint("base_roll", "world", "roll", "1 0 0", "0 0 0"));
    joints.push(joint("base_pitch", "roll", "platform", "0 1 0", "0 0 0"));
    let mut groups: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut add_segment = |group: &str, parent: &str, len: usize, side: f64, links: &mut Vec<String>| -> String {
        let mut parent = parent.to_string();
        for k in 0..len {
            let name = format!("{group}_{k}");
            links.push(link(&name, 3.0 / (1.0 + 0.1 * k as f64)));
            let xyz = if k == 0 { format!("0 {side} 0.3") } else { "0 0 0.2".into() };
            joints.push(joint(&format!("{name}_joint"), &parent, &name, AXES[k % 3], &xyz));
            groups.entry(group.into()).or_default().push(format!("{name}_joint"));
            parent = name;
        }
        parent
    };
    let n = dof - 2;
    match shape {
        Shape::Chain => {
            // The distal half is driven, the proximal half compensates.
            let tip = add_segment("proximal", "platform", n - n / 2, 0.0, &mut links);
            add_segment("distal", &tip, n / 2, 0.0, &mut links);
        }
        Shape::Tree { arms } => {
            let arm = (n - 1) / arms;
            let torso = n - arms * arm;
            let top = add_segment("torso", "platform", torso, 0.0, &mut links);
            for a in 0..arms {
                let side = (if a % 2 == 0 { 0.2 } else { -0.2 }) * (1 + a / 2) as f64;
                add_segment(&format!("arm{a}"), &top, arm, side, &mut links);
            }
        }
    }
    let urdf = format!(r#"<robot name="generated">{}{}</robot>"#, links.join("\n"), joints.join("\n"));
    let mut variant = String::from(
        "name = \"generated\"\nurdf = \"generated.urdf\"\n\
         [[base]]\njoint = \"base_roll\"\nstiffness = 5e4\ndamping = 500.0\n\
         [[base]]\njoint = \"base_pitch\"\nstiffness = 5e4\ndamping = 500.0\n[groups]\n",
    );
    for (g, js) in &groups {
        let list: Vec<String> = js.iter().map(|j| format!("\"{j}\"")).collect();
        variant += &format!("{g} = [{}]\n", list.join(", "));
    }
    Robot { urdf, variant }
}

fn model(r: &Robot) -> Model {
    let v: VariantFile = toml::from_str(&r.variant).expect("generated variant parses");
    let p = Path::new("generated.urdf");
    Model::from_strings(&r.urdf, p, &v, p, &ModelOverrides::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The RNS tick's configuration: one group driven, the others compensate.
fn controller(shape: Shape, m: Model) -> Controller {
    let groups: Vec<String> = m.groups.iter().map(|g| g.name.clone()).collect();
    let driven = match shape {
        Shape::Chain => "distal".to_string(),
        Shape::Tree { .. } => "arm0".to_string(),
    };
    let compensating = groups.into_iter().filter(|g| *g != driven).collect();
    let na = m.nq() - m.nb();
    let cfg = ControllerConfig {
        law: "rns".into(),
        driven: vec![driven],
        compensating,
        kp: vec![300.0; na],
        kd: KdPolicy::Constant { kd: vec![20.0; na] },
        ..Default::default()
    };
    Controller::new(m, cfg).unwrap_or_else(|e| panic!("{e}"))
}

/// (robot, algorithm, DOF).
type Key = (String, &'static str, usize);

/// Per-iteration times (ns) of the recorded samples.
static SAMPLES_NS: Mutex<BTreeMap<Key, Vec<f64>>> = Mutex::new(BTreeMap::new());

/// Time `f` as criterion asks (iter_custom, thread CPU time) and record each
/// sample's mean.
fn timed(key: Key, mut f: impl FnMut()) -> impl FnMut(u64) -> Duration {
    move |iters| {
        let t0 = common::thread_time();
        for _ in 0..iters {
            f();
        }
        let dt = common::thread_time() - t0;
        SAMPLES_NS.lock().unwrap().entry(key.clone()).or_default().push(dt.as_nanos() as f64 / iters as f64);
        dt
    }
}

fn bench_robot(c: &mut Criterion, shape: Shape) {
    let mut g = c.benchmark_group(format!("scaling/{}", shape.name()));
    g.sample_size(SAMPLES).warm_up_time(Duration::from_millis(800)).measurement_time(Duration::from_secs(2));
    for dof in SIZES {
        let m = model(&robot(shape, dof));
        assert_eq!(m.nq_full(), dof);
        let n = m.nq_full();
        let q: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 0.7).sin()).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.5 * ((i as f64) * 1.1).cos()).collect();
        let qdd: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.3).sin()).collect();
        let mut d = Data::new(&m);
        let key = |alg| (shape.name(), alg, dof);
        g.bench_function(BenchmarkId::new("crba", dof), |b| {
            b.iter_custom(timed(key("crba"), || crba::crba(&m, &mut d, black_box(&q))))
        });
        g.bench_function(BenchmarkId::new("rnea", dof), |b| {
            b.iter_custom(timed(key("rnea"), || rnea::rnea(&m, &mut d, black_box(&q), &qd, &qdd)))
        });
        // The tick on a moving state (a new state every tick, as at 3 kHz).
        let nb = m.nb();
        let mut ctl = controller(shape, m.clone());
        let na = n - nb;
        let nr = ctl.partition().r.len();
        let states: Vec<(Vec<f64>, Vec<f64>)> = (0..500)
            .map(|i| {
                let t = i as f64 / 3000.0;
                let q_a: Vec<f64> = (0..na).map(|k| 0.3 * (2.0 * t + 0.3 * k as f64).sin()).collect();
                let qd_a: Vec<f64> = (0..na).map(|k| 0.6 * (2.0 * t + 0.3 * k as f64).cos()).collect();
                (q_a, qd_a)
            })
            .collect();
        let (base, q_r, qd_r, qdd_r) = ([1e-4, -2e-4], vec![0.1; nr], vec![0.5; nr], vec![3.0; nr]);
        let mut i = 0;
        g.bench_function(BenchmarkId::new("tick", dof), |b| {
            b.iter_custom(timed(key("tick"), || {
                i = (i + 1) % states.len();
                let meas = Measured { q: &states[i].0, qd: &states[i].1, base_q: &base, base_qd: &base };
                let r = Reference { q_r: &q_r, qd_r: &qd_r, qdd_r: &qdd_r };
                black_box(ctl.tick(i as f64, black_box(&meas), &r).unwrap().tau[0]);
            }))
        });
    }
    g.finish();
}

/// Least-squares slope of log t against log DOF.
fn exponent(points: &[(usize, f64)]) -> f64 {
    let xs: Vec<f64> = points.iter().map(|p| (p.0 as f64).ln()).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.1.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / xs.len() as f64, ys.iter().sum::<f64>() / ys.len() as f64);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// The table of medians (µs) and fitted exponents, as Markdown.
fn report() {
    let samples = SAMPLES_NS.lock().unwrap();
    let mut rows: BTreeMap<(String, &'static str), Vec<(usize, f64)>> = BTreeMap::new();
    for ((robot, alg, dof), v) in samples.iter() {
        let measured = &v[v.len().saturating_sub(SAMPLES)..];
        rows.entry((robot.clone(), alg)).or_default().push((*dof, common::median(measured)));
    }
    if rows.is_empty() {
        return;
    }
    let header: Vec<String> = SIZES.iter().map(|n| format!("{n} DOF")).collect();
    println!("\nmedian time per call, µs, and the fitted exponent p (t ∝ DOF^p):\n");
    println!("| robot | algorithm | {} | p |", header.join(" | "));
    println!("|---|---|{}---|", "---:|".repeat(SIZES.len()));
    for ((robot, alg), pts) in &rows {
        let cells: Vec<String> = SIZES
            .iter()
            .map(|n| pts.iter().find(|p| p.0 == *n).map_or("–".into(), |p| format!("{:.2}", p.1 / 1e3)))
            .collect();
        let p = if pts.len() >= 2 { format!("{:.2}", exponent(pts)) } else { "–".into() };
        println!("| {robot} | {alg} | {} | {p} |", cells.join(" | "));
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    for shape in [Shape::Chain, Shape::Tree { arms: 2 }, Shape::Tree { arms: 4 }] {
        bench_robot(&mut c, shape);
    }
    c.final_summary();
    report();
}
