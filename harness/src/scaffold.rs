//! `cargo xtask new`: a commented spec from `harness/template.toml`, filled
//! in from the robot it names, so that it validates as written: its groups
//! (driven: the group named `driven`, else the first; compensating: the
//! group named `compensating`, else all the others), a Kp for every group
//! (200 per joint, 20 on the compensating ones), its first named pose, a
//! motion of the first driven joint (±20°, or ±5 cm on a prismatic joint,
//! the sign that stays within its position limits, slow enough for its
//! velocity limit), and a reduction criterion on the first nulled base
//! coordinate: its torque change in the acceleration phase where it has a
//! spring, else its deflection. A free-floating base (every base coordinate
//! springless, some prismatic) nulls its revolute coordinates only and
//! tracks the compensating reference, as the ETS-VII specs do.

use rns_controller::model::JointType;
use rns_controller::Model;

const TEMPLATE: &str = include_str!("../template.toml");

/// The motion's size: 20° on a revolute joint, 5 cm on a prismatic one.
const REVOLUTE_BY_DEG: f64 = 20.0;
const PRISMATIC_BY_M: f64 = 0.05;
/// The template's duration, s, and the share of a velocity limit a longer
/// one keeps the quintic's peak speed (1.875 Δ/T) under.
const DURATION: f64 = 0.5;
const SPEED_SHARE: f64 = 0.8;
/// The template's scenario duration, s (longer for a slow motion).
const SCENARIO_DURATION: f64 = 1.0;

fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ")
}

/// The spec text for scenario `name` on `model`, whose `robot` field reads
/// `robot` (a name under models/ or a path relative to specs/) and which
/// was loaded from `robot_file`.
pub fn scaffold(name: &str, robot: &str, robot_file: &str, model: &Model) -> Result<String, String> {
    let groups: Vec<&str> = model.groups.iter().map(|g| g.name.as_str()).collect();
    if groups.len() < 2 {
        return Err(format!(
            "robot `{robot}` has {} group(s) ({}); a scenario drives one group and compensates with another: \
             name them under [groups] in its variant file (models/README.md, \"Bring your own robot\", step 6)",
            groups.len(),
            groups.join(", ")
        ));
    }
    let driven = if groups.contains(&"driven") { "driven" } else { groups[0] };
    let compensating: Vec<&str> = if groups.contains(&"compensating") {
        vec!["compensating"]
    } else {
        groups.iter().copied().filter(|g| *g != driven).collect()
    };
    let kp: String = model
        .groups
        .iter()
        .map(|g| {
            let k = if compensating.contains(&g.name.as_str()) { "20.0" } else { "200.0" };
            format!("kp.{} = [{}]\n", g.name, vec![k; g.indices.len()].join(", "))
        })
        .collect();
    let (pose_line, q0) = match model.poses.iter().next() {
        Some((p, q)) => (format!("pose = \"{p}\"                       # a [poses.*] of the robot variant"), q.clone()),
        None => ("# pose = \"...\"                     # none in the robot variant: all joints at 0".into(), {
            nalgebra::DVector::zeros(model.nq())
        }),
    };
    let g = model.group(driven).map_err(|e| e.to_string())?;
    let Some(&joint) = g.indices.first() else { return Err(format!("group `{driven}` of robot `{robot}` is empty")) };
    let body = &model.bodies[model.independent[joint]];
    let revolute = body.joint_type == JointType::Revolute;
    let delta = if revolute { REVOLUTE_BY_DEG.to_radians() } else { PRISMATIC_BY_M };
    let sign = if q0[joint] + delta <= body.limit.upper { 1.0 } else { -1.0 };
    let v = body.limit.velocity;
    let duration = if v.is_finite() && v > 0.0 { DURATION.max(1.875 * delta / (SPEED_SHARE * v)) } else { DURATION };
    let duration = (duration * 100.0).ceil() / 100.0;
    // A prismatic joint's values are in metres under `unit = "rad"` (no conversion).
    let (by, unit) = if revolute { (sign * REVOLUTE_BY_DEG, "deg") } else { (sign * PRISMATIC_BY_M, "rad") };
    let springless = model.base.iter().all(|b| b.stiffness == 0.0);
    let prismatic =
        |b: &rns_controller::model::BaseCoordinate| model.bodies[b.index].joint_type == JointType::Prismatic;
    let free_floating = springless && model.base.iter().any(prismatic);
    let (base_lines, nulled): (String, Vec<&str>) = if free_floating {
        let attitude: Vec<&str> = model.base.iter().filter(|b| !prismatic(b)).map(|b| b.joint.as_str()).collect();
        (
            format!(
                "nulled_base = [{}]   # the attitude; the position moves freely\ncompensating_reference = \"track\"\n",
                quoted(&attitude)
            ),
            attitude,
        )
    } else {
        (String::new(), model.base.iter().map(|b| b.joint.as_str()).collect())
    };
    let Some(first) = nulled.first() else {
        return Err(format!("robot `{robot}` has no base coordinates to keep still (declare them under [[base]])"));
    };
    let sprung = model.base.iter().any(|b| b.joint == *first && b.stiffness > 0.0);
    let (metric, criterion) = if sprung {
        (format!("{first}_torque_change.peak_abs.acceleration"), "acceleration-phase peak base torque reduction")
    } else {
        (format!("{first}_deflection.peak_abs.all"), "peak base deflection reduction")
    };
    let fmt_num = |x: f64| if x == x.trunc() { format!("{x:.1}") } else { format!("{x}") };
    // The motion starts at 0.1 s; the run goes on at least 0.4 s after it.
    let scenario_duration = SCENARIO_DURATION.max(((0.1 + duration + 0.4) * 10.0).ceil() / 10.0);
    Ok(TEMPLATE
        .replace("{{name}}", name)
        .replace("{{scenario_duration}}", &fmt_num(scenario_duration))
        .replace("{{robot}}", robot)
        .replace("{{robot_file}}", robot_file)
        .replace("{{driven}}", &quoted(&[driven]))
        .replace("{{compensating}}", &quoted(&compensating))
        .replace("{{base}}", &base_lines)
        .replace("{{kp}}", &kp)
        .replace("{{pose}}", &pose_line)
        .replace("{{joint}}", model.independent_names()[joint])
        .replace("{{duration}}", &fmt_num(duration))
        .replace("{{by}}", &fmt_num(by))
        .replace("{{unit}}", unit)
        .replace("{{metric}}", &metric)
        .replace("{{criterion}}", criterion))
}
