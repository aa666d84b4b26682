//! From a spec file to checked, runnable [`Scenario`]s.
//!
//! `load` reads the file, applies `--set` overrides to the parsed TOML,
//! types it (unknown fields are errors), expands a sweep into cases, and
//! checks each case against the robot model. Errors are collected, located
//! (file:line:column, field path) and carry what was expected and a
//! did-you-mean where a name was mistyped.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use rns_controller::control::{ControllerConfig, KdPolicy};
use rns_controller::{Model, ModelOverrides};
use toml::Table;

use crate::criteria::{Bound, Check, Subject};
use crate::diagnostic::{did_you_mean, one_of, Source, SpecError, SpecErrors};
use crate::metrics::{Metric, Phases};
use crate::overrides::{self, Set};
use crate::spec::{self, Kd, Mode, Spec};
use crate::trace::Layout;
use crate::trajectory::{derived_phases, JointReference, Piece, Trajectory};

/// A checked scenario (one case of a sweep), ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub name: String,
    pub file: PathBuf,
    /// The resolved spec (overrides applied, sweep removed).
    pub spec: Spec,
    /// FNV-1a 64 of the resolved spec's JSON, hex.
    pub spec_hash: String,
    /// Overrides applied on top of the file (command line, then sweep case).
    pub sets: Vec<String>,
    pub robot_path: PathBuf,
    pub truth: ModelOverrides,
    pub belief: ModelOverrides,
    pub plant: crate::plant::PlantOptions,
    pub period: f64,
    pub ticks: usize,
    pub modes: Vec<Mode>,
    /// The controller configuration (its `mode` is set per run).
    pub config: ControllerConfig,
    /// Initial configuration, independent coordinates (base first, at rest position).
    pub q0: Vec<f64>,
    pub trajectory: Trajectory,
    pub phases: Phases,
    pub criteria: Vec<Check>,
    pub layout: Layout,
}

/// Where to find robot variants: walk up from the spec to a folder with `models/`.
pub fn resolve_robot(spec_file: &Path, robot: &str) -> PathBuf {
    let p = Path::new(robot);
    let dir = spec_file.parent().unwrap_or(Path::new("."));
    if p.extension().is_some() || p.components().count() > 1 {
        return dir.join(p);
    }
    let abs = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let abs = abs.canonicalize().unwrap_or_else(|_| abs.to_path_buf());
    let mut cur = Some(abs.as_path());
    while let Some(d) = cur {
        let cand = d.join("models").join(format!("{robot}.toml"));
        if cand.exists() {
            return cand;
        }
        cur = d.parent();
    }
    dir.join("models").join(format!("{robot}.toml"))
}

/// Variant names in the nearest `models/` folder above the spec.
fn known_robots(spec_file: &Path) -> Vec<String> {
    let dir = spec_file.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let abs = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    let mut cur = Some(abs.as_path());
    while let Some(d) = cur {
        if let Ok(rd) = std::fs::read_dir(d.join("models")) {
            let mut v: Vec<String> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .filter_map(|p| p.file_stem().and_then(|s| s.to_str()).map(str::to_string))
                .collect();
            v.sort();
            return v;
        }
        cur = d.parent();
    }
    Vec::new()
}

fn fnv1a(s: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// Read, override, type, expand and check a spec file.
pub fn load(file: &Path, sets: &[Set]) -> Result<Vec<Scenario>, SpecErrors> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| SpecErrors(vec![SpecError::plain(file, "", format!("cannot read: {e}"))]))?;
    load_str(file, text, sets)
}

/// As [`load`], from text (`file` is for messages and relative paths).
pub fn load_str(file: &Path, text: String, sets: &[Set]) -> Result<Vec<Scenario>, SpecErrors> {
    let src = Source::new(file, text).map_err(|e| SpecErrors(vec![e]))?;
    let mut table: Table = src
        .text
        .parse()
        .map_err(|e: toml::de::Error| SpecErrors(vec![src.error_at(e.span(), e.message().trim().to_string())]))?;
    for s in sets {
        overrides::apply(&mut table, s).map_err(|e| SpecErrors(vec![SpecError::plain(file, &s.path, e)]))?;
    }
    let base = type_spec(&src, &table, !sets.is_empty())?;
    let set_strs: Vec<String> = sets.iter().map(Set::display).collect();
    match &base.sweep {
        None => Ok(vec![check(&src, base, set_strs).map_err(SpecErrors)?]),
        Some(sweep) => {
            let cases = crate::sweep::expand(sweep);
            if cases.is_empty() {
                return Err(SpecErrors(vec![src.error("sweep", "the sweep expands to no case")]));
            }
            let mut out = Vec::new();
            let mut errors = Vec::new();
            for case in cases {
                let mut t = table.clone();
                t.remove("sweep");
                let mut case_errors = Vec::new();
                for s in &case.sets {
                    if let Err(e) = overrides::apply(&mut t, s) {
                        case_errors.push(src.key_error(&format!("sweep.{}", s.path), e));
                    }
                }
                if !case_errors.is_empty() {
                    errors.extend(case_errors);
                    continue;
                }
                let name = format!("{}@{}", base.scenario.name, case.suffix);
                if let Some(sc) = t.get_mut("scenario").and_then(|v| v.as_table_mut()) {
                    sc.insert("name".into(), toml::Value::String(name.clone()));
                }
                let mut all_sets = set_strs.clone();
                all_sets.extend(case.sets.iter().map(Set::display));
                match type_spec(&src, &t, true) {
                    Ok(spec) => match check(&src, spec, all_sets) {
                        Ok(s) => out.push(s),
                        Err(es) => errors.extend(es.into_iter().map(|mut e| {
                            e.message = format!("sweep case `{name}`: {}", e.message);
                            e
                        })),
                    },
                    Err(es) => errors.extend(es.0),
                }
            }
            if errors.is_empty() {
                Ok(out)
            } else {
                Err(SpecErrors(errors))
            }
        }
    }
}

/// Type the (possibly overridden) document, locating serde errors.
fn type_spec(src: &Source, table: &Table, modified: bool) -> Result<Spec, SpecErrors> {
    let result = if modified {
        let text =
            toml::to_string(table).map_err(|e| SpecErrors(vec![SpecError::plain(&src.file, "", e.to_string())]))?;
        toml::from_str::<Spec>(&text).map_err(|e| {
            // Locate in the rewritten text, report at the same field of the original.
            let path = Source::new(&src.file, text.clone())
                .ok()
                .and_then(|s| e.span().and_then(|sp| s.path_at(sp.start).map(str::to_string)))
                .unwrap_or_default();
            let mut err = src.error(&path, e.message().trim().to_string());
            if src.span_of(&path).is_none() || path.is_empty() {
                err.hint = Some("the field comes from a --set or sweep override".into());
            }
            err
        })
    } else {
        toml::from_str::<Spec>(&src.text).map_err(|e| src.error_at(e.span(), e.message().trim().to_string()))
    };
    result.map_err(|e| SpecErrors(vec![e]))
}

fn is_valid_name(n: &str) -> bool {
    !n.is_empty() && n.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "-_".contains(c))
}

/// Check a typed spec against its robot model.
fn check(src: &Source, spec: Spec, sets: Vec<String>) -> Result<Scenario, Vec<SpecError>> {
    let mut errs: Vec<SpecError> = Vec::new();
    let s = &spec;
    let base_name = s.scenario.name.split('@').next().unwrap_or("");
    if !is_valid_name(base_name) {
        errs.push(
            src.error("scenario.name", format!("invalid scenario name `{}`", s.scenario.name))
                .expected("lowercase letters, digits, `-` and `_` (it names the golden file)"),
        );
    }
    if !(s.scenario.duration.is_finite() && s.scenario.duration > 0.0) {
        errs.push(src.error("scenario.duration", format!("duration {} s", s.scenario.duration)).expected("> 0 s"));
    }
    let robot_path = resolve_robot(&src.file, &s.robot);
    if !robot_path.exists() {
        let known = known_robots(&src.file);
        errs.push(
            src.error("robot", format!("no robot variant `{}`", s.robot))
                .expected(format!(
                    "a variant in models/: {}, or a path to a variant .toml",
                    one_of(known.iter().map(String::as_str))
                ))
                .hint(did_you_mean(&s.robot, known.iter().map(String::as_str))),
        );
        return Err(errs);
    }
    let nominal = match Model::load(&robot_path) {
        Ok(m) => m,
        Err(e) => {
            errs.push(src.error("robot", format!("cannot load robot `{}`: {e}", s.robot)));
            return Err(errs);
        }
    };
    let links: Vec<&str> = nominal.frames.iter().map(|f| f.link.as_str()).collect();
    let errs_before_overrides = errs.len();
    for (section, o) in [("truth", &s.truth), ("belief", &s.belief)] {
        check_overrides(src, section, o, &links, &mut errs);
    }
    let truth = s.truth.to_model();
    let belief = s.belief.to_model();
    for (section, o) in [("truth", &truth), ("belief", &belief)] {
        if errs.len() > errs_before_overrides {
            break;
        }
        if let Err(e) = Model::load_with(&robot_path, o) {
            errs.push(src.error(section, format!("the overrides do not give a valid model: {e}")));
        }
    }

    // Joints and groups.
    let nb = nominal.nb();
    let actuated: Vec<String> = nominal.independent_names()[nb..].iter().map(|s| s.to_string()).collect();
    let group_names: Vec<&str> = nominal.groups.iter().map(|g| g.name.as_str()).collect();
    let group_joints = |g: &str| -> Option<Vec<usize>> {
        nominal.groups.iter().find(|x| x.name == g).map(|x| x.indices.iter().map(|&i| i - nb).collect())
    };
    let unknown_group = |path: &str, g: &str, key: bool| {
        let e = if key {
            src.key_error(path, format!("unknown group `{g}`"))
        } else {
            src.error(path, format!("unknown group `{g}`"))
        };
        e.expected(format!("{} (groups of `{}`)", one_of(group_names.iter().copied()), nominal.name))
            .hint(did_you_mean(g, group_names.iter().copied()))
    };
    let c = &s.controller;
    let base_names: Vec<&str> = nominal.base.iter().map(|b| b.joint.as_str()).collect();
    for (i, b) in c.nulled_base.iter().enumerate() {
        if !base_names.contains(&b.as_str()) {
            errs.push(
                src.error(&format!("controller.nulled_base[{i}]"), format!("`{b}` is not a base coordinate"))
                    .expected(format!(
                        "{} (base coordinates of `{}`)",
                        one_of(base_names.iter().copied()),
                        nominal.name
                    ))
                    .hint(did_you_mean(b, base_names.iter().copied())),
            );
        }
    }
    if !c.nulled_base.is_empty() && c.nulled_base.len() != nominal.nb() && c.modes.contains(&spec::Mode::RnsFeedback) {
        errs.push(
            src.error("controller.nulled_base", "rns_feedback nulls every base coordinate")
                .expected("all base coordinates, or no rns_feedback mode"),
        );
    }
    let mut driven = Vec::new();
    let mut compensating = Vec::new();
    for (field, list, out) in [("driven", &c.driven, &mut driven), ("compensating", &c.compensating, &mut compensating)]
    {
        if list.is_empty() {
            errs.push(
                src.error(&format!("controller.{field}"), format!("no {field} group")).expected("at least one group"),
            );
        }
        for (i, g) in list.iter().enumerate() {
            match group_joints(g) {
                Some(j) => out.extend(j),
                None => errs.push(unknown_group(&format!("controller.{field}[{i}]"), g, false)),
            }
        }
    }
    for (i, g) in c.compensating.iter().enumerate() {
        if c.driven.contains(g) {
            errs.push(
                src.error(
                    &format!("controller.compensating[{i}]"),
                    format!("group `{g}` is both driven and compensating"),
                )
                .expected("disjoint driven and compensating groups"),
            );
        }
    }
    let mut kp = vec![f64::NAN; actuated.len()];
    let errs_before_kp = errs.len();
    check_per_group(src, "controller.kp", &c.kp, &group_joints, &unknown_group, &actuated, &mut kp, &mut errs);
    for (g, scale) in &c.kp_scale {
        let path = format!("controller.kp_scale.{g}");
        if !c.kp.contains_key(g) {
            errs.push(
                src.key_error(&path, format!("no Kp for group `{g}` to scale"))
                    .expected(one_of(c.kp.keys().map(String::as_str))),
            );
        } else if !(scale.is_finite() && *scale >= 0.0) {
            errs.push(src.error(&path, format!("scale {scale}")).expected("≥ 0"));
        } else if let Some(j) = group_joints(g) {
            for i in j {
                kp[i] *= scale;
            }
        }
    }
    for (i, v) in kp.iter().enumerate() {
        if v.is_nan() && errs.len() == errs_before_kp {
            errs.push(
                src.error("controller.kp", format!("joint `{}` has no Kp", actuated[i]))
                    .expected("every actuated joint in exactly one group of [controller.kp]"),
            );
            break;
        }
    }
    let kd = match &c.kd {
        Kd::DoubleDiagonalization { zeta } => {
            if !(zeta.is_finite() && *zeta > 0.0) {
                errs.push(src.error("controller.kd.zeta", format!("zeta = {zeta}")).expected("> 0 (e.g. 0.7)"));
            }
            KdPolicy::DoubleDiagonalization { zeta: *zeta }
        }
        Kd::Constant { kd } => {
            let mut v = vec![f64::NAN; actuated.len()];
            check_per_group(src, "controller.kd.kd", kd, &group_joints, &unknown_group, &actuated, &mut v, &mut errs);
            if v.iter().any(|x| x.is_nan()) {
                errs.push(
                    src.error("controller.kd.kd", "not every actuated joint has a Kd")
                        .expected("every actuated joint in exactly one group"),
                );
            }
            KdPolicy::Constant { kd: v }
        }
    };
    if !(c.rate.is_finite() && c.rate > 0.0) {
        errs.push(src.error("controller.rate", format!("rate {} Hz", c.rate)).expected("> 0 Hz"));
    }
    if c.modes.is_empty() {
        errs.push(src.error("controller.modes", "no mode to run").expected("e.g. [\"off\", \"rns\"]"));
    }
    let mut seen = BTreeSet::new();
    for (i, m) in c.modes.iter().enumerate() {
        if !seen.insert(*m) {
            errs.push(src.error(&format!("controller.modes[{i}]"), format!("mode `{m}` listed twice")));
        }
    }
    if !(c.sigma_threshold.is_finite() && c.sigma_threshold >= 0.0) {
        errs.push(src.error("controller.sigma_threshold", format!("{}", c.sigma_threshold)).expected("≥ 0"));
    }

    // Plant and timing.
    let p = &s.plant;
    let period = 1.0 / c.rate;
    if !(p.dt.is_finite() && p.dt > 0.0) {
        errs.push(src.error("plant.dt", format!("dt = {} s", p.dt)).expected("> 0 s"));
    } else {
        let steps = period / p.dt;
        if (steps - steps.round()).abs() > 1e-6 * steps.max(1.0) || steps.round() < 1.0 {
            errs.push(
                src.error("plant.dt", format!("the control period {period} s is {steps} plant steps of {} s", p.dt))
                    .expected("a control period that is a whole number of plant steps (period / dt integer)"),
            );
        }
    }
    if p.substeps == 0 {
        errs.push(src.error("plant.substeps", "0 substeps").expected("≥ 1"));
    }
    for (field, v) in [("viscous_friction", &p.viscous_friction), ("coulomb_friction", &p.coulomb_friction)] {
        if !(v.is_empty() || v.len() == 1 || v.len() == actuated.len()) {
            errs.push(
                src.error(&format!("plant.{field}"), format!("{} values", v.len()))
                    .expected(format!("0, 1 or {} (one per actuated joint)", actuated.len())),
            );
        }
    }

    if let Err(msg) = s.plant.to_options().validate(actuated.len()) {
        let (path, rest) = msg.split_once(": ").unwrap_or(("plant", msg.as_str()));
        if !errs.iter().any(|e| e.path == path) {
            errs.push(src.error(path, rest.to_string()));
        }
    }

    // Initial configuration.
    let mut q0 = vec![0.0; nominal.nq()];
    for (k, b) in nominal.base.iter().enumerate() {
        q0[k] = b.rest;
    }
    if let Some(pose) = &s.initial.pose {
        match nominal.pose(pose) {
            Some(v) => {
                for i in nb..q0.len() {
                    q0[i] = v[i];
                }
            }
            None => {
                let names: Vec<&str> = nominal.poses.keys().map(String::as_str).collect();
                errs.push(
                    src.error("initial.pose", format!("unknown pose `{pose}`"))
                        .expected(format!("{} (poses of `{}`)", one_of(names.iter().copied()), nominal.name))
                        .hint(did_you_mean(pose, names.iter().copied())),
                );
            }
        }
    }
    if !s.initial.joints.is_empty() && s.initial.unit.is_none() {
        errs.push(
            src.error("initial.joints", "joint values without a unit").expected("initial.unit = \"deg\" or \"rad\""),
        );
    }
    let unit = s.initial.unit.unwrap_or(spec::Unit::Rad);
    for (j, v) in &s.initial.joints {
        match actuated.iter().position(|a| a == j) {
            Some(i) => q0[nb + i] = unit.to_rad(*v),
            None => errs.push(unknown_joint(src, &format!("initial.joints.{j}"), j, &actuated, true)),
        }
    }

    // Trajectory.
    let duration = s.scenario.duration;
    let mut refs: Vec<JointReference> =
        driven.iter().map(|&i| JointReference { q0: q0[nb + i], pieces: Vec::new() }).collect();
    let errs_before_trajectory = errs.len();
    let mut order: Vec<usize> = (0..s.trajectory.len()).collect();
    order.sort_by(|&a, &b| s.trajectory[a].start.total_cmp(&s.trajectory[b].start));
    for k in order {
        let seg = &s.trajectory[k];
        let path = format!("trajectory[{k}]");
        let Some(ai) = actuated.iter().position(|a| *a == seg.joint) else {
            errs.push(unknown_joint(src, &format!("{path}.joint"), &seg.joint, &actuated, false));
            continue;
        };
        let Some(di) = driven.iter().position(|&d| d == ai) else {
            let driven_names: Vec<&str> = driven.iter().map(|&i| actuated[i].as_str()).collect();
            errs.push(
                src.error(&format!("{path}.joint"), format!("joint `{}` is not in a driven group", seg.joint))
                    .expected(format!("a joint of the driven groups: {}", one_of(driven_names.iter().copied()))),
            );
            continue;
        };
        if !(seg.start.is_finite() && seg.start >= 0.0) {
            errs.push(src.error(&format!("{path}.start"), format!("start {} s", seg.start)).expected("≥ 0 s"));
            continue;
        }
        if !(seg.duration.is_finite() && seg.duration > 0.0) {
            errs.push(src.error(&format!("{path}.duration"), format!("duration {} s", seg.duration)).expected("> 0 s"));
            continue;
        }
        let end = seg.start + seg.duration;
        if end > duration + 1e-12 {
            errs.push(
                src.error(
                    &format!("{path}.duration"),
                    format!("the segment ends at {end} s, after the scenario ({duration} s)"),
                )
                .expected(format!("start + duration ≤ scenario.duration = {duration} s")),
            );
        }
        let jr = &mut refs[di];
        let from = jr.pieces.last().map(|p| p.to).unwrap_or(jr.q0);
        if let Some(prev) = jr.pieces.last() {
            if seg.start < prev.t1 - 1e-12 {
                errs.push(
                    src.error(
                        &format!("{path}.start"),
                        format!("overlaps the previous segment of `{}` (ends at {} s)", seg.joint, prev.t1),
                    )
                    .expected(format!("start ≥ {} s", prev.t1)),
                );
            }
        }
        let to = match (seg.by, seg.to) {
            (Some(by), None) => from + seg.unit.to_rad(by),
            (None, Some(to)) => seg.unit.to_rad(to),
            _ => {
                errs.push(
                    src.error(&path, "give exactly one of `by` (relative) and `to` (absolute)")
                        .expected("`by = 30.0` or `to = -0.5`"),
                );
                continue;
            }
        };
        jr.pieces.push(Piece { t0: seg.start, t1: end, from, to, profile: seg.profile });
    }
    let trajectory = Trajectory { joints: refs };

    // Phases.
    let window = trajectory.motion_window();
    let mut windows = derived_phases(window, duration);
    for (name, [a, b]) in &s.phases {
        let path = format!("phases.{name}");
        if name == "all" {
            errs.push(src.key_error(&path, "`all` is the whole run and cannot be redefined"));
            continue;
        }
        if !(a.is_finite() && b.is_finite() && *a >= 0.0 && a < b && *b <= duration + 1e-12) {
            errs.push(
                src.error(&path, format!("window [{a}, {b}] s"))
                    .expected(format!("0 ≤ start < end ≤ scenario.duration = {duration} s")),
            );
            continue;
        }
        match windows.iter_mut().find(|(n, _, _)| n == name) {
            Some(w) => *w = (name.clone(), *a, *b),
            None => windows.push((name.clone(), *a, *b)),
        }
    }
    windows.push(("all".into(), 0.0, duration));
    let phases = Phases { windows, motion_end: window.map(|w| w.1).unwrap_or(0.0) };

    // Criteria.
    let layout = Layout {
        base: nominal.base.iter().map(|b| b.joint.clone()).collect(),
        actuated: actuated.clone(),
        driven: driven.clone(),
        compensating: compensating.clone(),
    };
    let signals = layout.signal_names();
    let mut criteria = Vec::new();
    for (k, cr) in s.criteria.iter().enumerate() {
        let path = format!("criteria[{k}]");
        let metric = match Metric::parse(&cr.metric) {
            Ok(m) => m,
            Err(e) => {
                errs.push(src.error(&format!("{path}.metric"), format!("bad metric `{}`: {e}", cr.metric)).expected(
                    format!("`<signal>.<statistic>[.<phase>]`, statistic {}", one_of(crate::metrics::STATISTICS)),
                ));
                continue;
            }
        };
        let mut ok = true;
        if !signals.contains(&metric.signal) {
            errs.push(
                src.error(
                    &format!("{path}.metric"),
                    format!("unknown signal `{}` in metric `{}`", metric.signal, cr.metric),
                )
                .expected(format!(
                    "a signal of this scenario, e.g. {}",
                    one_of(signals.iter().take(8).map(String::as_str))
                ))
                .hint(did_you_mean(&metric.signal, signals.iter().map(String::as_str))),
            );
            ok = false;
        }
        let trajectory_failed = errs_before_trajectory < errs.len() && window.is_none();
        if phases.get(&metric.phase).is_none() && trajectory_failed {
            ok = false;
        } else if phases.get(&metric.phase).is_none() {
            let names: Vec<&str> = phases.names().collect();
            let why =
                if window.is_none() && ["acceleration", "deceleration", "settling"].contains(&metric.phase.as_str()) {
                    format!("phase `{}` is derived from the trajectory, which is empty", metric.phase)
                } else {
                    format!("unknown phase `{}` in metric `{}`", metric.phase, cr.metric)
                };
            errs.push(
                src.error(&format!("{path}.metric"), why)
                    .expected(one_of(names.iter().copied()))
                    .hint(did_you_mean(&metric.phase, names.iter().copied())),
            );
            ok = false;
        }
        let subject = match (&cr.mode, &cr.reduction) {
            (Some(m), None) => Some(Subject::Mode(*m)),
            (None, Some(r)) => {
                if r.of == r.against {
                    errs.push(
                        src.error(&format!("{path}.reduction"), "a reduction of a mode against itself")
                            .expected("two different modes"),
                    );
                }
                Some(Subject::Reduction { of: r.of, against: r.against })
            }
            _ => {
                errs.push(
                    src.error(&path, "give exactly one of `mode` and `reduction`")
                        .expected("`mode = \"rns\"` or `reduction = { of = \"rns\", against = \"off\" }`"),
                );
                None
            }
        };
        if let Some(subj) = &subject {
            let used: Vec<Mode> = match subj {
                Subject::Mode(m) => vec![*m],
                Subject::Reduction { of, against } => vec![*of, *against],
            };
            for m in used {
                if !c.modes.contains(&m) {
                    errs.push(src.error(&path, format!("mode `{m}` is not run by this scenario")).expected(format!(
                        "a mode of controller.modes: {}",
                        one_of(c.modes.iter().map(|m| m.as_str()))
                    )));
                    ok = false;
                }
            }
        }
        let bound = match (cr.at_least, cr.at_most, cr.between) {
            (Some(b), None, None) => Some(Bound::AtLeast(b)),
            (None, Some(b), None) => Some(Bound::AtMost(b)),
            (None, None, Some([a, b])) if a <= b => Some(Bound::Between(a, b)),
            (None, None, Some([a, b])) => {
                errs.push(
                    src.error(&format!("{path}.between"), format!("[{a}, {b}] is empty"))
                        .expected("[low, high] with low ≤ high"),
                );
                None
            }
            _ => {
                errs.push(src.error(&path, "give exactly one bound").expected("`at_least`, `at_most` or `between`"));
                None
            }
        };
        if let (true, Some(subject), Some(bound)) = (ok, subject, bound) {
            let name = cr.name.clone().unwrap_or_else(|| metric.name());
            criteria.push(Check { name, metric, subject, bound });
        }
    }

    if !errs.is_empty() {
        return Err(errs);
    }
    let config = ControllerConfig {
        mode: c.modes[0].to_control(),
        driven: c.driven.clone(),
        compensating: c.compensating.clone(),
        kp,
        kd,
        base_state: match c.base_state {
            spec::BaseState::Measured => rns_controller::control::BaseState::Measured,
            spec::BaseState::AssumedZero => rns_controller::control::BaseState::AssumedZero,
        },
        velocity_term: match c.velocity_term {
            spec::VelocityTerm::Desired => rns_controller::control::VelocityTerm::Desired,
            spec::VelocityTerm::Measured => rns_controller::control::VelocityTerm::Measured,
        },
        compensating_reference: match c.compensating_reference {
            spec::CompensatingReference::Regulate => rns_controller::control::CompensatingReference::Regulate,
            spec::CompensatingReference::Track => rns_controller::control::CompensatingReference::Track,
        },
        sigma_threshold: c.sigma_threshold,
        period,
        feedback: {
            let spec::FeedbackTuning { range_return_omega, momentum_gain } = c.feedback.clone();
            rns_controller::control::FeedbackTuning { range_return_omega, momentum_gain }
        },
        nulled_base: c.nulled_base.clone(),
    };
    let ticks = (duration / period).round() as usize;
    let spec_hash = fnv1a(&serde_json::to_string(&spec).unwrap_or_default());
    Ok(Scenario {
        name: spec.scenario.name.clone(),
        file: src.file.clone(),
        spec_hash,
        sets,
        robot_path,
        truth,
        belief,
        plant: spec.plant.to_options(),
        period,
        ticks,
        modes: spec.controller.modes.clone(),
        config,
        q0,
        trajectory,
        phases,
        criteria,
        layout,
        spec,
    })
}

fn unknown_joint(src: &Source, path: &str, j: &str, actuated: &[String], key: bool) -> SpecError {
    let e = if key {
        src.key_error(path, format!("unknown joint `{j}`"))
    } else {
        src.error(path, format!("unknown joint `{j}`"))
    };
    e.expected(format!("an actuated joint: {}", one_of(actuated.iter().map(String::as_str))))
        .hint(did_you_mean(j, actuated.iter().map(String::as_str)))
}

#[allow(clippy::too_many_arguments)]
fn check_per_group(
    src: &Source,
    field: &str,
    map: &std::collections::BTreeMap<String, Vec<f64>>,
    group_joints: &dyn Fn(&str) -> Option<Vec<usize>>,
    unknown_group: &dyn Fn(&str, &str, bool) -> SpecError,
    actuated: &[String],
    out: &mut [f64],
    errs: &mut Vec<SpecError>,
) {
    for (g, vals) in map {
        let path = format!("{field}.{g}");
        let Some(joints) = group_joints(g) else {
            errs.push(unknown_group(&path, g, true));
            continue;
        };
        if vals.len() != joints.len() {
            errs.push(
                src.error(&path, format!("{} values for group `{g}` of {} joints", vals.len(), joints.len())).expected(
                    format!(
                        "one value per joint: {}",
                        joints.iter().map(|&i| actuated[i].as_str()).collect::<Vec<_>>().join(", ")
                    ),
                ),
            );
            continue;
        }
        for (k, (&i, v)) in joints.iter().zip(vals).enumerate() {
            if !(v.is_finite() && *v >= 0.0) {
                errs.push(src.error(&format!("{path}[{k}]"), format!("gain {v}")).expected("≥ 0"));
            }
            if !out[i].is_nan() {
                errs.push(
                    src.error(&path, format!("joint `{}` is in two groups", actuated[i]))
                        .expected("each joint in one group"),
                );
            }
            out[i] = *v;
        }
    }
}

fn check_overrides(src: &Source, section: &str, o: &spec::Overrides, links: &[&str], errs: &mut Vec<SpecError>) {
    let unknown_link = |path: &str, l: &str, key: bool| {
        let e = if key {
            src.key_error(path, format!("unknown link `{l}`"))
        } else {
            src.error(path, format!("unknown link `{l}`"))
        };
        e.expected("a URDF link of the robot").hint(did_you_mean(l, links.iter().copied()))
    };
    for (l, s) in &o.link_mass_scale {
        let path = format!("{section}.link_mass_scale.{l}");
        if !links.contains(&l.as_str()) {
            errs.push(unknown_link(&path, l, true));
        } else if !(s.is_finite() && *s >= 0.0) {
            errs.push(src.error(&path, format!("scale {s}")).expected("≥ 0"));
        }
    }
    for (i, l) in o.unmodelled.iter().enumerate() {
        if !links.contains(&l.as_str()) {
            errs.push(unknown_link(&format!("{section}.unmodelled[{i}]"), l, false));
        }
    }
    for (i, p) in o.payloads.iter().enumerate() {
        if !links.contains(&p.link.as_str()) {
            errs.push(unknown_link(&format!("{section}.payloads[{i}].link"), &p.link, false));
        }
        if !(p.mass.is_finite() && p.mass >= 0.0) {
            errs.push(
                src.error(&format!("{section}.payloads[{i}].mass"), format!("mass {}", p.mass)).expected("≥ 0 kg"),
            );
        }
    }
    for (field, v) in [
        ("mass_scale", o.mass_scale),
        ("base_stiffness_scale", o.base_stiffness_scale),
        ("base_damping_scale", o.base_damping_scale),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                errs.push(src.error(&format!("{section}.{field}"), format!("scale {v}")).expected("> 0"));
            }
        }
    }
}
