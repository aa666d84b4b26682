//! `cargo xtask dynamics`: H, c, g, mass, centre of mass and the partition
//! blocks of a robot model at a configuration, for inspection and for
//! comparison with other tools (Pinocchio, MuJoCo).
#![allow(non_snake_case)]

use std::process::ExitCode;

use nalgebra::{DMatrix, DVector};
use rns_controller::{
    coupling, crba, gravity, kinematics, velocity_term, Data, IndependentData, Model, Partition, Set,
};
use serde_json::json;

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Coords {
    /// Every URDF joint (coupled joints included).
    Full,
    /// Independent coordinates q = [base; joints] without coupled joints.
    Independent,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Unit {
    Rad,
    Deg,
}

#[derive(clap::Args)]
pub struct Args {
    /// Robot name (`justin` → models/justin.toml) or a variant file path.
    #[arg(long, default_value = "justin")]
    model: String,
    /// Named pose from the variant (default: zero); `--q` overrides it.
    #[arg(long)]
    pose: Option<String>,
    /// Coordinates, comma-separated, in the printed joint order (independent
    /// coordinates, length nq), or the name of a pose from the variant.
    #[arg(long, allow_hyphen_values = true)]
    q: Option<String>,
    /// Independent velocities, comma-separated (default zero); c is C(q, q̇) q̇.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    qd: Option<Vec<f64>>,
    /// Unit of --q and --qd.
    #[arg(long, value_enum, default_value = "rad")]
    unit: Unit,
    #[arg(long, value_enum, default_value = "independent")]
    coords: Coords,
    /// Driven groups (comma-separated); with --compensating prints the blocks.
    #[arg(long, value_delimiter = ',')]
    driven: Vec<String>,
    #[arg(long, value_delimiter = ',')]
    compensating: Vec<String>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> ExitCode {
    match report(&args) {
        Ok(text) => {
            println!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn report(args: &Args) -> Result<String, String> {
    let path = crate::resolve_model(&args.model);
    let model = Model::load(&path).map_err(|e| e.to_string())?;
    let (q, qd) = configuration(args, &model, &path)?;
    let ev = evaluate(args, &model, &q, &qd, &path)?;
    if args.json {
        json_report(args, &model, &ev)
    } else {
        Ok(text_report(&model, &path, &ev))
    }
}

/// The dynamics at one state, in the coordinates of --coords.
struct Evaluated<'m> {
    /// Labels of the rows and columns of H, c, g.
    names: Vec<&'m str>,
    q: DVector<f64>,
    qd: DVector<f64>,
    mass: f64,
    com: nalgebra::Vector3<f64>,
    H: DMatrix<f64>,
    c: DVector<f64>,
    g: DVector<f64>,
    partition: Option<Partition>,
}

/// q and q̇ (independent coordinates) from --q / --pose and --qd.
fn configuration(args: &Args, model: &Model, path: &std::path::Path) -> Result<(DVector<f64>, DVector<f64>), String> {
    let nq = model.nq();
    let scale = if args.unit == Unit::Deg { std::f64::consts::PI / 180.0 } else { 1.0 };
    let (q_values, pose) = match &args.q {
        Some(text) => match parse_values(text) {
            Some(v) => (Some(v), args.pose.clone()),
            None => (None, Some(text.clone())),
        },
        None => (None, args.pose.clone()),
    };
    let q: DVector<f64> = match (&q_values, &pose) {
        (Some(v), _) => {
            if v.len() != nq {
                return Err(format!(
                    "--q: {} values given, model `{}` has {nq} independent coordinates ({})",
                    v.len(),
                    model.name,
                    model.independent_names().join(", ")
                ));
            }
            DVector::from_iterator(nq, v.iter().map(|x| x * scale))
        }
        (None, Some(p)) => model.pose(p).cloned().ok_or_else(|| {
            format!(
                "--pose: unknown pose `{p}`; {} has: {}",
                path.display(),
                model.poses.keys().cloned().collect::<Vec<_>>().join(", ")
            )
        })?,
        (None, None) => DVector::zeros(nq),
    };
    let qd: DVector<f64> = match &args.qd {
        Some(v) if v.len() != nq => return Err(format!("--qd: {} values given, expected {nq}", v.len())),
        Some(v) => DVector::from_iterator(nq, v.iter().map(|x| x * scale)),
        None => DVector::zeros(nq),
    };
    if !q.iter().chain(qd.iter()).all(|x| x.is_finite()) {
        return Err("--q/--qd: values must be finite".into());
    }
    Ok((q, qd))
}

/// Mass, centre of mass, H, c, g and the partition at (q, q̇).
fn evaluate<'m>(
    args: &Args,
    model: &'m Model,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    path: &std::path::Path,
) -> Result<Evaluated<'m>, String> {
    let mut data = Data::new(model);
    let mut q_full = DVector::zeros(model.nq_full());
    coupling::expand_position(model, q.as_slice(), &mut q_full);
    kinematics::forward_kinematics(model, &mut data, q_full.as_slice());
    let (mass, com) = (data.mass, data.com);
    let (names, H, c, g): (Vec<&str>, DMatrix<f64>, DVector<f64>, DVector<f64>) = match args.coords {
        Coords::Independent => {
            let mut ind = IndependentData::new(model);
            coupling::crba_independent(model, &mut data, &mut ind, q.as_slice());
            coupling::gravity_independent(model, &mut data, &mut ind, q.as_slice());
            coupling::velocity_term_independent(model, &mut data, &mut ind, q.as_slice(), qd.as_slice(), qd.as_slice());
            (model.independent_names(), ind.H, ind.c, ind.g)
        }
        Coords::Full => {
            let mut qd_full = DVector::zeros(model.nq_full());
            coupling::expand_velocity(model, qd.as_slice(), &mut qd_full);
            crba::crba(model, &mut data, q_full.as_slice());
            gravity::gravity(model, &mut data, q_full.as_slice());
            velocity_term::velocity_term(model, &mut data, q_full.as_slice(), qd_full.as_slice(), qd_full.as_slice());
            (model.joint_names(), data.H.clone(), data.c.clone(), data.g.clone())
        }
    };
    let partition = if args.driven.is_empty() && args.compensating.is_empty() {
        None
    } else {
        if args.coords == Coords::Full {
            return Err(
                "--driven/--compensating: the partition is defined on independent coordinates; drop --coords full"
                    .into(),
            );
        }
        let d: Vec<&str> = args.driven.iter().map(String::as_str).collect();
        let cset: Vec<&str> = args.compensating.iter().map(String::as_str).collect();
        Some(Partition::new(model, &d, &cset).map_err(|e| format!("{}: {e}", path.display()))?)
    };

    Ok(Evaluated { names, q: q.clone(), qd: qd.clone(), mass, com, H, c, g, partition })
}

fn json_report(args: &Args, model: &Model, ev: &Evaluated<'_>) -> Result<String, String> {
    let Evaluated { names, q, qd, mass, com, H, c, g, partition } = ev;
    // `names` label the rows and columns of H, c and g (full or independent
    // coordinates, per --coords); `q_names` label q and qd, which are always
    // independent coordinates.
    let mut out = json!({
        "model": model.name,
        "coords": if args.coords == Coords::Full { "full" } else { "independent" },
        "names": names,
        "q_names": model.independent_names(),
        "q": q.as_slice(),
        "qd": qd.as_slice(),
        "locked": model.locked.iter().map(|l| json!({ "joint": l.joint, "value": l.value, "pattern": l.pattern })).collect::<Vec<_>>(),
        "couplings": couplings_json(model),
        "warnings": model.warnings,
        "mass": *mass,
        "com": [com.x, com.y, com.z],
        "H": rows(H),
        "c": c.as_slice(),
        "g": g.as_slice(),
    });
    if let Some(p) = partition {
        let mut blocks = serde_json::Map::new();
        for (name, r, k) in BLOCKS {
            blocks.insert(name.to_string(), json!(rows(&p.block(H, *r, *k))));
        }
        for (name, s) in [("c_b", Set::B), ("c_r", Set::R), ("c_c", Set::C)] {
            blocks.insert(name.to_string(), json!(p.sub(c, s).as_slice()));
        }
        let sv = p.block(H, Set::B, Set::C).singular_values();
        out["partition"] = json!({
            "b": p.b, "r": p.r, "c": p.c, "o": p.o,
            "blocks": blocks,
            "H_bc_singular_values": sv.as_slice(),
        });
    }
    serde_json::to_string_pretty(&out).map_err(|e| e.to_string())
}

fn text_report(model: &Model, path: &std::path::Path, ev: &Evaluated<'_>) -> String {
    let Evaluated { names, mass, com, H, c, g, partition, .. } = ev;
    let mut s = String::new();
    use std::fmt::Write;
    let _ = writeln!(s, "model {} ({}), {} coordinates", model.name, path.display(), names.len());
    if !model.locked.is_empty() {
        let _ = writeln!(s, "locked {} joints (held fixed, merged into their parent bodies)", model.locked.len());
    }
    for c in &model.couplings {
        let cable = c.cable.map(|k| format!("cable k {:.4e}, d {:.4e} ({})", k.stiffness, k.damping, c.cable_source));
        let _ = writeln!(
            s,
            "coupling {} ({:?}): {}",
            model.bodies[c.joint].joint,
            c.origin,
            cable.unwrap_or_else(|| "no cable".into())
        );
    }
    for w in &model.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    for (i, n) in names.iter().enumerate() {
        let _ = writeln!(s, "  {i:2} {n:<22} g {:>12.5}  c {:>12.5}", g[i], c[i]);
    }
    let _ = writeln!(s, "mass {mass:.4} kg, centre of mass ({:.5}, {:.5}, {:.5}) m (world)", com.x, com.y, com.z);
    let _ = writeln!(s, "H ({}x{}):", H.nrows(), H.ncols());
    let _ = write!(s, "{}", fmt_matrix(H));
    if let Some(p) = partition {
        let label = |set: &[usize]| set.iter().map(|&i| names[i]).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "partition: b = [{}]\n  r = [{}]\n  c = [{}]\n  o = [{}]",
            label(&p.b),
            label(&p.r),
            label(&p.c),
            label(&p.o)
        );
        for (name, r, k) in BLOCKS {
            let _ = writeln!(s, "{name}:");
            let _ = write!(s, "{}", fmt_matrix(&p.block(H, *r, *k)));
        }
        let _ = writeln!(s, "c_b = {}", fmt_row(p.sub(c, Set::B).as_slice()));
        let sv = p.block(H, Set::B, Set::C).singular_values();
        let (mx, mn) = (sv.max(), sv.min());
        let _ = writeln!(s, "singular values of H_bc: {} (condition {:.3e})", fmt_row(sv.as_slice()), mx / mn);
    }
    s
}

/// Each coupling: joint, sources, offset, origin, cable and where the cable came from.
fn couplings_json(model: &Model) -> Vec<serde_json::Value> {
    model
        .couplings
        .iter()
        .map(|c| {
            json!({
                "joint": model.bodies[c.joint].joint,
                "sources": c.sources.iter().map(|&(i, a)| json!([model.bodies[i].joint, a])).collect::<Vec<_>>(),
                "offset": c.offset,
                "origin": format!("{:?}", c.origin).to_lowercase(),
                "cable": c.cable.map(|k| json!({ "stiffness": k.stiffness, "damping": k.damping })),
                "cable_source": c.cable_source.to_string(),
            })
        })
        .collect()
}

const BLOCKS: &[(&str, Set, Set)] = &[
    ("H_bb", Set::B, Set::B),
    ("H_br", Set::B, Set::R),
    ("H_bc", Set::B, Set::C),
    ("H_rr", Set::R, Set::R),
    ("H_rc", Set::R, Set::C),
    ("H_cc", Set::C, Set::C),
];

/// `1, -0.5,2` → values; None if any part is not a number (then it names a pose).
fn parse_values(text: &str) -> Option<Vec<f64>> {
    text.split(',').map(|p| p.trim().parse::<f64>().ok()).collect()
}

fn rows(M: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..M.nrows()).map(|i| M.row(i).iter().copied().collect()).collect()
}

fn fmt_row(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.6}")).collect();
    format!("[{}]", parts.join(", "))
}

fn fmt_matrix(M: &DMatrix<f64>) -> String {
    let mut s = String::new();
    for i in 0..M.nrows() {
        s.push_str("  ");
        for j in 0..M.ncols() {
            s.push_str(&format!("{:>10.4}", M[(i, j)]));
        }
        s.push('\n');
    }
    s
}
