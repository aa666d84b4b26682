//! From a spec file to checked, runnable [`Scenario`]s.
//!
//! `load` reads the file, applies `--set` overrides to the parsed TOML,
//! types it (unknown fields are errors), expands a sweep into cases, and
//! checks each case against the robot model in named steps
//! (`check_controller`, `check_plant`, `initial_q0`,
//! `build_trajectory`, `build_phases`, `check_criteria`) that share one
//! error collector. Errors are located (file:line:column, field path) and
//! carry what was expected and a did-you-mean where a name was mistyped.
//! What a library validates (model overrides, plant options, the controller
//! options and each law's parameters) is checked by the library; this
//! module only locates its [`FieldError`]s in the file.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rns_controller::control::{Controller, ControllerConfig, KdFrom, KdPolicy, Measured, Preview, Registry};
use rns_controller::error::FieldError;
use rns_controller::{Model, ModelOverrides};
use toml::Table;

use crate::criteria::{Bound, Check, Subject};
use crate::diagnostic::{did_you_mean, one_of, Source, SpecError, SpecErrors};
use crate::metrics::{Metric, Phases, Statistic, Window};
use crate::overrides::{self, Set};
use crate::plant::PlantOptions;
use crate::spec::{PerGroup, Spec};
use crate::trace::Layout;
use crate::trajectory::{derived_phases, JointReference, Piece, Trajectory};

/// A checked scenario (one case of a sweep), ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub name: String,
    pub file: PathBuf,
    /// The resolved spec (overrides applied, sweep removed).
    pub spec: Spec,
    /// What changes the numbers, hashed: [`crate::spec_hash::spec_hash`].
    pub spec_hash: String,
    /// Overrides applied on top of the file (command line, then sweep case).
    pub sets: Vec<String>,
    pub robot_path: PathBuf,
    /// The plant's model (the truth) and the controller's (the belief), built once per case.
    pub truth: Arc<Model>,
    pub belief: Arc<Model>,
    pub plant: PlantOptions,
    pub period: f64,
    pub ticks: usize,
    /// The control laws to run, by registered name.
    pub modes: Vec<String>,
    /// The controller configuration (its `law` and `params` are set per run: [`Scenario::config_for`]).
    pub config: ControllerConfig,
    /// Initial configuration, independent coordinates (base first, at rest position).
    pub q0: Vec<f64>,
    pub trajectory: Trajectory,
    pub phases: Phases,
    pub criteria: Vec<Check>,
    pub layout: Layout,
    /// Metrics others need from this scenario (the claims), computed with the standard ones.
    pub extra_metrics: Vec<Metric>,
}

impl Scenario {
    /// The controller configuration of one mode: its law and the law's table.
    pub fn config_for(&self, mode: &str) -> ControllerConfig {
        let mut c = self.config.clone();
        c.law = mode.to_string();
        c.params = self.spec.controller.law.0.get(mode).cloned().unwrap_or_default();
        c
    }

    /// Reset `ctrl` to `measured` and let a law that plans see the whole
    /// driven reference ([`Controller::plan`]).
    pub fn plan(&self, ctrl: &mut Controller, measured: &Measured) -> Result<(), String> {
        let trajectory = &self.trajectory;
        let ahead = |t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]| trajectory.eval(t, q, qd, qdd);
        let identity = format!("{trajectory:?}");
        let preview = Preview { period: self.period, ticks: self.ticks, reference: &ahead, identity: Some(&identity) };
        ctrl.plan(measured, &preview).map_err(|e| format!("planning: {e}"))
    }
}

/// The one rule for scenario names: lowercase letters, digits, `-` and `_`.
pub fn is_valid_name(n: &str) -> bool {
    !n.is_empty() && n.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "-_".contains(c))
}

/// Read, override, type, expand and check a spec file with the built-in laws.
pub fn load(file: &Path, sets: &[Set]) -> Result<Vec<Scenario>, SpecErrors> {
    load_with(file, sets, &Registry::builtin())
}

/// [`load`] with the laws of `registry`.
pub fn load_with(file: &Path, sets: &[Set], registry: &Registry) -> Result<Vec<Scenario>, SpecErrors> {
    load_with_options(file, sets, &LoadOptions::new(registry))
}

/// Where robot models come from: [`FromDisk`] loads them each time; a cache
/// (the fuzzer's) loads each once. The error is the loader's message.
pub trait Models: Sync {
    fn load(&self, path: &Path, overrides: &ModelOverrides) -> Result<Arc<Model>, String>;
}

/// Every model from its files, every time.
pub struct FromDisk;

impl Models for FromDisk {
    fn load(&self, path: &Path, overrides: &ModelOverrides) -> Result<Arc<Model>, String> {
        Model::load_with(path, overrides).map(Arc::new).map_err(|e| e.to_string())
    }
}

/// How specs are loaded.
#[derive(Clone, Copy)]
pub struct LoadOptions<'a> {
    /// The control laws modes may name.
    pub registry: &'a Registry,
    /// Untrusted specs (CI): robot variant and URDF paths must resolve, after
    /// symlinks, inside this folder (the repository).
    pub confine_to: Option<&'a Path>,
    pub models: &'a dyn Models,
    /// Overrides applied last, after a sweep case's own: a study that varies
    /// a field the cases also set (`xtask converge` sets the plant).
    pub last: &'a [Set],
}

impl<'a> LoadOptions<'a> {
    /// Models from disk, paths anywhere.
    pub fn new(registry: &'a Registry) -> LoadOptions<'a> {
        LoadOptions { registry, confine_to: None, models: &FromDisk, last: &[] }
    }
}

/// [`load`] with options.
pub fn load_with_options(file: &Path, sets: &[Set], opts: &LoadOptions) -> Result<Vec<Scenario>, SpecErrors> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| SpecErrors(vec![SpecError::plain(file, "", format!("cannot read: {e}"))]))?;
    load_str_with_options(file, text, sets, opts)
}

/// As [`load`], from text (`file` is for messages and relative paths).
pub fn load_str(file: &Path, text: String, sets: &[Set]) -> Result<Vec<Scenario>, SpecErrors> {
    load_str_with(file, text, sets, &Registry::builtin())
}

/// [`load_str`] with the laws of `registry`.
pub fn load_str_with(
    file: &Path,
    text: String,
    sets: &[Set],
    registry: &Registry,
) -> Result<Vec<Scenario>, SpecErrors> {
    load_str_with_options(file, text, sets, &LoadOptions::new(registry))
}

/// [`load_str`] with options.
pub fn load_str_with_options(
    file: &Path,
    text: String,
    sets: &[Set],
    opts: &LoadOptions,
) -> Result<Vec<Scenario>, SpecErrors> {
    let src = Source::new(file, text).map_err(|e| SpecErrors(vec![e]))?;
    let mut table: Table = src
        .text
        .parse()
        .map_err(|e: toml::de::Error| SpecErrors(vec![src.error_at(e.span(), e.message().trim().to_string())]))?;
    check_numbers(&src, &table, sets)?;
    check_numbers(&src, &table, opts.last)?;
    for s in sets {
        overrides::apply(&mut table, s).map_err(|e| SpecErrors(vec![SpecError::plain(file, &s.path, e)]))?;
    }
    let mut set_strs: Vec<String> = sets.iter().map(Set::display).collect();
    if table.get("sweep").is_none() {
        for s in opts.last {
            overrides::apply(&mut table, s).map_err(|e| SpecErrors(vec![SpecError::plain(file, &s.path, e)]))?;
        }
        set_strs.extend(opts.last.iter().map(Set::display));
    }
    let base = type_spec(&src, &table, !sets.is_empty() || !opts.last.is_empty())?;
    match &base.sweep {
        None => Ok(vec![check(&src, &table, base, set_strs, opts).map_err(SpecErrors)?]),
        Some(sweep) => expand_sweep(&src, &table, &base, sweep, &set_strs, opts),
    }
}

/// The first step, before anything is typed: every number of the file and
/// of the `--set` values is finite ([`crate::numbers`]).
fn check_numbers(src: &Source, table: &Table, sets: &[Set]) -> Result<(), SpecErrors> {
    let mut errors: Vec<SpecError> = crate::numbers::out_of_range_in_table(table)
        .into_iter()
        .map(|(path, x)| src.error(&path, crate::numbers::message(x)).expected("a finite number within ±1e9"))
        .collect();
    for set in sets {
        for (path, x) in crate::numbers::out_of_range(&set.value, &set.path) {
            let e = SpecError::plain(
                &src.file,
                &path,
                format!("--set `{}`: {}", set.display(), crate::numbers::message(x)),
            );
            errors.push(e.expected("a finite number within ±1e9"));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(SpecErrors(errors))
    }
}

/// A sweep's size, ranges and case names, before it is expanded.
fn check_sweep(src: &Source, sweep: &crate::spec::Sweep) -> Vec<SpecError> {
    let mut errors = Vec::new();
    match crate::sweep::count(sweep) {
        Some(n) if n <= crate::spec::MAX_SWEEP_CASES => {}
        n => {
            let path = if matches!(sweep, crate::spec::Sweep::Random { .. }) { "sweep.count" } else { "sweep" };
            let n = n.map(|n| n.to_string()).unwrap_or_else(|| "too many".into());
            errors.push(
                src.error(path, format!("the sweep expands to {n} cases"))
                    .expected(format!("at most {} cases", crate::spec::MAX_SWEEP_CASES)),
            );
        }
    }
    match sweep {
        crate::spec::Sweep::Random { ranges, .. } => {
            for (k, [lo, hi]) in ranges {
                if !(lo <= hi && (hi - lo).is_finite()) {
                    errors.push(
                        src.error(&format!("sweep.ranges.{k}"), format!("range [{lo}, {hi}]"))
                            .expected("[low, high] with low ≤ high, finite"),
                    );
                }
            }
        }
        crate::spec::Sweep::Cases { cases } => {
            let mut seen = BTreeSet::new();
            for (i, (c, expanded)) in cases.iter().zip(crate::sweep::expand(sweep)).enumerate() {
                let path = format!("sweep.cases[{i}]");
                // `{ name, sett }` falls through to the untagged `--set` form; say what it is.
                if let crate::spec::SweepCase::Sets(t) = c {
                    if t.contains_key("name") {
                        let unknown: Vec<String> = t
                            .keys()
                            .filter(|k| !["name", "set"].contains(&k.as_str()))
                            .map(|k| format!("`{k}`"))
                            .collect();
                        errors.push(
                            src.error(
                                &path,
                                format!("a case with a `name` takes only `set`, not {}", unknown.join(", ")),
                            )
                            .expected("`{ name = \"...\", set = { \"<path>\" = <value>, ... } }`"),
                        );
                        continue;
                    }
                }
                if let crate::spec::SweepCase::Named(n) = c {
                    if !is_valid_name(&n.name) {
                        errors.push(
                            src.error(&format!("{path}.name"), format!("invalid case name `{}`", n.name))
                                .expected("lowercase letters, digits, `-` and `_` (it names the golden file)"),
                        );
                        continue;
                    }
                }
                if !seen.insert(expanded.suffix.clone()) {
                    let at = if matches!(c, crate::spec::SweepCase::Named(_)) { format!("{path}.name") } else { path };
                    errors.push(src.error(&at, format!("case `{}` is named twice", expanded.suffix)));
                }
            }
        }
        crate::spec::Sweep::Grid { .. } => {}
    }
    errors
}

/// One checked scenario per case of a sweep; every case's errors are collected.
fn expand_sweep(
    src: &Source,
    table: &Table,
    base: &Spec,
    sweep: &crate::spec::Sweep,
    set_strs: &[String],
    opts: &LoadOptions,
) -> Result<Vec<Scenario>, SpecErrors> {
    let sweep_errors = check_sweep(src, sweep);
    if !sweep_errors.is_empty() {
        return Err(SpecErrors(sweep_errors));
    }
    let cases = crate::sweep::expand(sweep);
    if cases.is_empty() {
        return Err(SpecErrors(vec![src.error("sweep", "the sweep expands to no case")]));
    }
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for case in cases {
        let mut t = table.clone();
        t.remove("sweep");
        let case_errors: Vec<SpecError> = case
            .sets
            .iter()
            .chain(opts.last)
            .flat_map(|s| {
                let not_finite = crate::numbers::out_of_range(&s.value, &s.path).into_iter().map(|(p, x)| {
                    src.key_error("sweep", format!("case `{}`: {p}: {}", case.suffix, crate::numbers::message(x)))
                });
                let not_applied =
                    overrides::apply(&mut t, s).err().map(|e| src.key_error(&format!("sweep.{}", s.path), e));
                not_finite.chain(not_applied).collect::<Vec<_>>()
            })
            .collect();
        if !case_errors.is_empty() {
            errors.extend(case_errors);
            continue;
        }
        let name = format!("{}@{}", base.scenario.name, case.suffix);
        if let Some(sc) = t.get_mut("scenario").and_then(|v| v.as_table_mut()) {
            sc.insert("name".into(), toml::Value::String(name.clone()));
        }
        let mut all_sets = set_strs.to_vec();
        all_sets.extend(case.sets.iter().chain(opts.last).map(Set::display));
        match type_spec(src, &t, true) {
            Ok(spec) => match check(src, &t, spec, all_sets, opts) {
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

/// The error collector every check step writes to.
struct Errors<'a> {
    src: &'a Source,
    list: Vec<SpecError>,
    /// The overrides applied (`path=value`, command line then sweep case):
    /// an error on a field they set says so, since the line shown is the file's.
    overridden: &'a [String],
}

/// `inner` is `outer` or a field inside it (`a.b` in `a`, `a[0]` in `a`).
fn is_within(inner: &str, outer: &str) -> bool {
    inner.strip_prefix(outer).is_some_and(|rest| rest.is_empty() || rest.starts_with(['.', '[']))
}

impl Errors<'_> {
    fn push(&mut self, mut e: SpecError) {
        if e.hint.is_none() {
            let set = self.overridden.iter().rev().find(|s| {
                let path = s.split_once('=').map(|(p, _)| p).unwrap_or(s);
                is_within(&e.path, path) || is_within(path, &e.path)
            });
            if let Some(set) = set {
                e.hint = Some(format!(
                    "the value comes from the override `{set}` (--set or sweep case), not the line shown"
                ));
            }
        }
        self.list.push(e);
    }
    /// A library's field error, located under `section` (e.g. `plant`).
    fn field(&mut self, section: &str, e: FieldError) {
        let e = e.under(section);
        let mut s = self.src.error(&e.field, e.message);
        s.expected = e.expected;
        s.hint = e.hint;
        self.push(s);
    }
    fn count(&self) -> usize {
        self.list.len()
    }
}

/// The robot model and what the scenario's groups mean in it.
struct Robot {
    nominal: Arc<Model>,
    actuated: Vec<String>,
}

impl Robot {
    fn nb(&self) -> usize {
        self.nominal.nb()
    }
    /// The URDF joint of actuated joint `i`.
    fn body(&self, i: usize) -> &rns_controller::model::Body {
        let m = &self.nominal;
        &m.bodies[m.independent[m.nb() + i]]
    }
    fn group_names(&self) -> Vec<&str> {
        self.nominal.groups.iter().map(|g| g.name.as_str()).collect()
    }
    /// The actuated indices of a group.
    /// The variant's group holding actuated joint `i`, and its size.
    fn group_of(&self, i: usize) -> Option<(&str, usize)> {
        let q = self.nb() + i;
        self.nominal.groups.iter().find(|g| g.indices.contains(&q)).map(|g| (g.name.as_str(), g.indices.len()))
    }
    fn group(&self, g: &str) -> Option<Vec<usize>> {
        let nb = self.nb();
        self.nominal.groups.iter().find(|x| x.name == g).map(|x| x.indices.iter().map(|&i| i - nb).collect())
    }
    fn unknown_group(&self, src: &Source, path: &str, g: &str, key: bool) -> SpecError {
        let e = if key {
            src.key_error(path, format!("unknown group `{g}`"))
        } else {
            src.error(path, format!("unknown group `{g}`"))
        };
        let names = self.group_names();
        e.expected(format!("{} (groups of `{}`)", one_of(names.iter().copied()), self.nominal.name))
            .hint(did_you_mean(g, names.iter().copied()))
    }
    fn unknown_joint(&self, src: &Source, path: &str, j: &str, key: bool) -> SpecError {
        let e = if key {
            src.key_error(path, format!("unknown joint `{j}`"))
        } else {
            src.error(path, format!("unknown joint `{j}`"))
        };
        e.expected(format!("an actuated joint: {}", one_of(self.actuated.iter().map(String::as_str))))
            .hint(did_you_mean(j, self.actuated.iter().map(String::as_str)))
    }
}

/// Check a typed spec (`doc` is its document) against its robot model.
fn check(
    src: &Source,
    doc: &Table,
    spec: Spec,
    sets: Vec<String>,
    opts: &LoadOptions,
) -> Result<Scenario, Vec<SpecError>> {
    let mut errs = Errors { src, list: Vec::new(), overridden: &sets };
    check_scenario_section(&mut errs, &spec);
    let Some((robot_path, robot)) = load_robot(&mut errs, &spec, opts) else { return Err(errs.list) };
    let models = build_models(&mut errs, &spec, &robot_path, &robot, opts.models);
    let (config, driven, compensating) = check_controller(&mut errs, &spec, &robot, models.as_ref(), opts.registry);
    let rate_ok = rate_in_range(spec.controller.rate);
    let period = 1.0 / spec.controller.rate;
    let dt_given = doc.get("plant").and_then(|p| p.as_table()).is_some_and(|p| p.contains_key("dt"));
    let plant = check_plant(&mut errs, &spec.plant, rate_ok.then_some(period), robot.actuated.len(), dt_given);
    if let Some(f) = &spec.faults {
        for e in f.validate(&robot.actuated, spec.scenario.duration) {
            errs.field("faults", e);
        }
        for j in f.encoder_bias.keys() {
            if let (Some(i), Some(unit)) = (robot.actuated.iter().position(|a| a == j), f.unit) {
                check_unit_fits(&mut errs, "faults.unit", unit, robot.body(i));
            }
        }
    }
    let q0 = initial_q0(&mut errs, &spec, &robot);
    let errs_before_trajectory = errs.count();
    let trajectory = build_trajectory(&mut errs, &spec, &robot, &driven, &q0);
    let trajectory_failed = errs_before_trajectory < errs.count();
    let phases = build_phases(&mut errs, &spec, &trajectory);
    let layout = Layout {
        base: robot.nominal.base.iter().map(|b| b.joint.clone()).collect(),
        sprung: robot.nominal.base.iter().map(|b| b.stiffness > 0.0).collect(),
        actuated: robot.actuated.clone(),
        driven,
        compensating,
    };
    let has_motion = trajectory.motion_window().is_some();
    let criteria = check_criteria(&mut errs, &spec, &layout, &phases, (has_motion, trajectory_failed));
    if !errs.list.is_empty() {
        return Err(errs.list);
    }
    let (truth, belief) = models.expect("no errors, so the models loaded");
    let ticks = (spec.scenario.duration / period).round() as usize;
    let spec_hash = crate::spec_hash::spec_hash(&spec, &robot_path, &truth.urdf_path);
    Ok(Scenario {
        name: spec.scenario.name.clone(),
        file: src.file.clone(),
        spec_hash,
        sets,
        robot_path,
        truth,
        belief,
        plant,
        period,
        ticks,
        modes: spec.controller.modes.clone(),
        config: ControllerConfig { period, ..config },
        q0,
        trajectory,
        phases,
        criteria,
        layout,
        extra_metrics: Vec::new(),
        spec,
    })
}

fn check_scenario_section(errs: &mut Errors, s: &Spec) {
    let base_name = s.scenario.name.split('@').next().unwrap_or("");
    if !is_valid_name(base_name) {
        let e = errs
            .src
            .error("scenario.name", format!("invalid scenario name `{}`", s.scenario.name))
            .expected("lowercase letters, digits, `-` and `_` (it names the golden file)");
        errs.push(e);
    }
    let d = s.scenario.duration;
    if !(d.is_finite() && d > 0.0) {
        let e = errs.src.error("scenario.duration", format!("duration {d} s")).expected("> 0 s");
        errs.push(e);
    } else if d > crate::spec::MAX_DURATION && !s.scenario.allow_long {
        let e = errs
            .src
            .error("scenario.duration", format!("duration {d} s is above {} s", crate::spec::MAX_DURATION))
            .expected(format!(
                "≤ {} s, or `allow_long = true` in [scenario] for a long run",
                crate::spec::MAX_DURATION
            ));
        errs.push(e);
    } else if rate_in_range(s.controller.rate) && d * s.controller.rate > crate::spec::MAX_TICKS {
        let e = errs
            .src
            .error(
                "scenario.duration",
                format!("{d} s at {} Hz is {:e} control ticks", s.controller.rate, d * s.controller.rate),
            )
            .expected(format!("at most {:e} ticks", crate::spec::MAX_TICKS));
        errs.push(e);
    }
}

/// A control rate the loop can run: finite, > 0, ≤ [`crate::spec::MAX_RATE`].
fn rate_in_range(rate: f64) -> bool {
    rate.is_finite() && rate > 0.0 && rate <= crate::spec::MAX_RATE
}

/// The robot variant and its nominal model; None (with an error) when it cannot load.
fn load_robot(errs: &mut Errors, s: &Spec, opts: &LoadOptions) -> Option<(PathBuf, Robot)> {
    let dir = crate::robots::spec_dir(&errs.src.file);
    let robot_path = crate::robots::resolve(dir, &s.robot);
    if !robot_path.exists() {
        let known = crate::robots::known(dir);
        let e = errs
            .src
            .error("robot", format!("no robot variant `{}`", s.robot))
            .expected(if known.is_empty() {
                "a path to a robot variant .toml (no models/ folder was found at or above the spec)".to_string()
            } else {
                format!(
                    "a variant in models/: {}, or a path to a variant .toml",
                    one_of(known.iter().map(String::as_str))
                )
            })
            .hint(did_you_mean(&s.robot, known.iter().map(String::as_str)));
        errs.push(e);
        return None;
    }
    if let Some(root) = opts.confine_to {
        if let Err(why) = crate::robots::confined(root, &robot_path) {
            let e = errs
                .src
                .error("robot", why)
                .expected("with CI=true, robot variants and URDFs inside the repository (or `--allow-outside-paths`)");
            errs.push(e);
            return None;
        }
    }
    match opts.models.load(&robot_path, &ModelOverrides::default()) {
        Ok(m) => {
            let actuated = m.independent_names()[m.nb()..].iter().map(|s| s.to_string()).collect();
            Some((robot_path, Robot { nominal: m, actuated }))
        }
        Err(e) => {
            let e = errs.src.error("robot", format!("cannot load robot `{}`: {e}", s.robot));
            errs.push(e);
            None
        }
    }
}

/// The truth and belief models (the nominal one where a side has no overrides).
fn build_models(
    errs: &mut Errors,
    s: &Spec,
    robot_path: &Path,
    robot: &Robot,
    models: &dyn Models,
) -> Option<(Arc<Model>, Arc<Model>)> {
    let links: Vec<&str> = robot.nominal.frames.iter().map(|f| f.link.as_str()).collect();
    let before = errs.count();
    for (section, o) in [("truth", &s.truth), ("belief", &s.belief)] {
        check_overrides(errs, section, o, &links);
    }
    if errs.count() > before {
        return None;
    }
    let mut build = |section: &str, o: &ModelOverrides| -> Option<Arc<Model>> {
        if *o == ModelOverrides::default() {
            return Some(Arc::clone(&robot.nominal));
        }
        match models.load(robot_path, o) {
            Ok(m) => Some(m),
            Err(e) => {
                let e = errs.src.error(section, format!("the overrides do not give a valid model: {e}"));
                errs.push(e);
                None
            }
        }
    };
    let truth = build("truth", &s.truth);
    let belief = build("belief", &s.belief);
    Some((truth?, belief?))
}

/// Per-group values (Kp, constant Kd) into one value per actuated joint; NaN
/// where a joint has none.
fn per_joint(errs: &mut Errors, field: &str, map: &PerGroup, robot: &Robot) -> Vec<f64> {
    let mut out = vec![f64::NAN; robot.actuated.len()];
    for (g, vals) in map {
        let path = format!("{field}.{g}");
        let Some(joints) = robot.group(g) else {
            let e = robot.unknown_group(errs.src, &path, g, true);
            errs.push(e);
            continue;
        };
        if vals.len() != joints.len() {
            let names: Vec<&str> = joints.iter().map(|&i| robot.actuated[i].as_str()).collect();
            let e = errs
                .src
                .error(&path, format!("{} values for group `{g}` of {} joints", vals.len(), joints.len()))
                .expected(format!("one value per joint: {}", names.join(", ")));
            errs.push(e);
            continue;
        }
        for (k, (&i, v)) in joints.iter().zip(vals).enumerate() {
            if !(v.is_finite() && *v >= 0.0) {
                let e = errs.src.error(&format!("{path}[{k}]"), format!("gain {v}")).expected("≥ 0");
                errs.push(e);
            }
            if !out[i].is_nan() {
                let e = errs
                    .src
                    .error(&path, format!("joint `{}` is in two groups", robot.actuated[i]))
                    .expected("each joint in one group");
                errs.push(e);
            }
            out[i] = *v;
        }
    }
    out
}

/// Kp (with `kp_scale`), the Kd policy, the modes and every law's parameters;
/// returns the configuration and the driven and compensating joints (actuated indices).
fn check_controller(
    errs: &mut Errors,
    s: &Spec,
    robot: &Robot,
    models: Option<&(Arc<Model>, Arc<Model>)>,
    registry: &Registry,
) -> (ControllerConfig, Vec<usize>, Vec<usize>) {
    let c = &s.controller;
    let collect = |list: &[String]| -> Vec<usize> { list.iter().filter_map(|g| robot.group(g)).flatten().collect() };
    let (driven, compensating) = (collect(&c.driven), collect(&c.compensating));
    let before_gains = errs.count();
    let mut kp = per_joint(errs, "controller.kp", &c.kp, robot);
    let kp_unscaled = kp.clone();
    for (g, scale) in &c.kp_scale {
        let path = format!("controller.kp_scale.{g}");
        if !c.kp.contains_key(g) {
            let e = errs
                .src
                .key_error(&path, format!("no Kp for group `{g}` to scale"))
                .expected(one_of(c.kp.keys().map(String::as_str)));
            errs.push(e);
        } else if !(scale.is_finite() && *scale >= 0.0) {
            let e = errs.src.error(&path, format!("scale {scale}")).expected("≥ 0");
            errs.push(e);
        } else if let Some(j) = robot.group(g) {
            for i in j {
                kp[i] *= scale;
            }
        }
    }
    if let Some(i) = kp.iter().position(|v| v.is_nan()) {
        if errs.count() == before_gains {
            let joint = &robot.actuated[i];
            let message = match robot.group_of(i) {
                Some((g, n)) => format!("joint `{joint}` has no Kp: its group `{g}` has none (add `kp.{g} = [...]`, {n} values)"),
                None => format!(
                    "joint `{joint}` has no Kp: it is in no group of the robot variant (add it to one there, or lock it)"
                ),
            };
            let e = errs
                .src
                .error("controller.kp", message)
                .expected("every actuated joint in exactly one group of [controller.kp]");
            errs.push(e);
        }
    }
    let kd = match &c.kd {
        KdPolicy::DoubleDiagonalization { zeta, from } => KdPolicy::DoubleDiagonalization { zeta: *zeta, from: *from },
        KdPolicy::Constant { kd } => {
            let v = per_joint(errs, "controller.kd.kd", kd, robot);
            if v.iter().any(|x| x.is_nan()) && errs.count() == before_gains {
                let e = errs
                    .src
                    .error("controller.kd.kd", "not every actuated joint has a Kd")
                    .expected("every actuated joint in exactly one group");
                errs.push(e);
            }
            KdPolicy::Constant { kd: v }
        }
    };
    let gains_ok = errs.count() == before_gains;
    if !rate_in_range(c.rate) {
        let e = errs
            .src
            .error("controller.rate", format!("rate {} Hz", c.rate))
            .expected(format!("> 0 Hz and ≤ {} Hz", crate::spec::MAX_RATE));
        errs.push(e);
    }
    check_modes(errs, s, registry);
    let na = robot.actuated.len();
    let config = ControllerConfig {
        law: c.modes.first().cloned().unwrap_or_default(),
        params: Table::new(),
        driven: c.driven.clone(),
        compensating: c.compensating.clone(),
        // Gains the harness already reported on are replaced, so the library does not repeat them.
        kd_stiffness: match c.kd {
            KdPolicy::DoubleDiagonalization { from: KdFrom::Unscaled, .. } if gains_ok => Some(kp_unscaled),
            KdPolicy::DoubleDiagonalization { from: KdFrom::Unscaled, .. } => Some(vec![0.0; na]),
            _ => None,
        },
        pinv_weights: c.pinv_weights.clone(),
        kp: if gains_ok { kp } else { vec![0.0; na] },
        kd: match kd {
            KdPolicy::Constant { kd } if !gains_ok => KdPolicy::Constant { kd: vec![0.0; kd.len().max(na)] },
            other => other,
        },
        base_state: c.base_state,
        velocity_term: c.velocity_term,
        compensating_reference: c.compensating_reference,
        sigma_threshold: c.sigma_threshold,
        period: if rate_in_range(c.rate) { 1.0 / c.rate } else { 1.0 },
        nulled_base: c.nulled_base.clone(),
    };
    if let Some((_, belief)) = models {
        check_laws(errs, s, belief, &config, registry);
    }
    (config, driven, compensating)
}

/// `modes` lists registered laws, once each; every `[controller.law.<name>]` names one.
fn check_modes(errs: &mut Errors, s: &Spec, registry: &Registry) {
    let c = &s.controller;
    let names: Vec<&str> = registry.names().collect();
    if c.modes.is_empty() {
        let e = errs.src.error("controller.modes", "no mode to run").expected("e.g. [\"off\", \"rns\"]");
        errs.push(e);
    }
    let mut seen = BTreeSet::new();
    for (i, m) in c.modes.iter().enumerate() {
        let path = format!("controller.modes[{i}]");
        if registry.get(m).is_none() {
            let e = errs
                .src
                .error(&path, format!("unknown control law `{m}`"))
                .expected(format!("a registered law: {}", one_of(names.iter().copied())))
                .hint(did_you_mean(m, names.iter().copied()));
            errs.push(e);
        } else if !seen.insert(m.as_str()) {
            let e = errs.src.error(&path, format!("mode `{m}` listed twice"));
            errs.push(e);
        }
    }
    for name in c.law.0.keys() {
        if registry.get(name).is_none() {
            let e = errs
                .src
                .key_error(&format!("controller.law.{name}"), format!("no control law `{name}`"))
                .expected(format!("a registered law: {}", one_of(names.iter().copied())))
                .hint(did_you_mean(name, names.iter().copied()));
            errs.push(e);
        }
    }
}

/// The controller library's own checks (groups, Kd, σ threshold, nulled base
/// rows) once, and every mode's law parameters, located under `controller`.
fn check_laws(errs: &mut Errors, s: &Spec, belief: &Model, config: &ControllerConfig, registry: &Registry) {
    let c = &s.controller;
    let mut shared_reported = false;
    for m in c.modes.iter().filter(|m| registry.get(m).is_some()) {
        let mut cfg = config.clone();
        cfg.law = m.clone();
        cfg.params = c.law.0.get(m).cloned().unwrap_or_default();
        if let Err(e) = Controller::validate_with(belief, &cfg, registry) {
            let rns_controller::control::ControlError::Config(list) = e else { continue };
            for fe in list {
                let is_law = fe.field.starts_with("law.");
                if is_law || !shared_reported {
                    errs.field("controller", fe);
                }
            }
            shared_reported = true;
        }
    }
}

/// The plant options (the plant's own validator) and the control period in
/// whole plant steps ([`crate::plant::steps_per_period`], the plants' rule);
/// returns the options with `dt` from `steps_per_tick` when that is given.
fn check_plant(
    errs: &mut Errors,
    p: &PlantOptions,
    period: Option<f64>,
    n_actuated: usize,
    dt_given: bool,
) -> PlantOptions {
    let mut out = p.clone();
    let before = errs.count();
    for e in p.validate(n_actuated) {
        errs.field("plant", e);
    }
    let Some(period) = period else { return out };
    match p.steps_per_tick {
        Some(_) if dt_given => {
            let e = errs
                .src
                .error("plant.steps_per_tick", "both `dt` and `steps_per_tick` are given")
                .expected("one of them: `steps_per_tick` sets dt = 1 / (controller.rate · steps_per_tick)");
            errs.push(e);
        }
        Some(n) if errs.count() == before => out.dt = period / f64::from(n),
        Some(_) => {}
        None if p.dt.is_finite() && p.dt > 0.0 => {
            if let Err(why) = crate::plant::steps_per_period(period, p.dt) {
                let path = if dt_given { "plant.dt" } else { "controller.rate" };
                let e = errs.src.error(path, why).expected(
                    "controller.rate and plant.dt with a control period that is a whole number of plant steps \
                     (period / dt within a relative 1e-6 of an integer), or `plant.steps_per_tick`",
                );
                errs.push(e);
            }
        }
        None => {}
    }
    out
}

/// The initial configuration: the base at rest, the pose, then `joints` on top.
fn initial_q0(errs: &mut Errors, s: &Spec, robot: &Robot) -> Vec<f64> {
    let m = &robot.nominal;
    let nb = m.nb();
    let mut q0 = vec![0.0; m.nq()];
    for (k, b) in m.base.iter().enumerate() {
        q0[k] = b.rest;
    }
    if let Some(pose) = &s.initial.pose {
        match m.pose(pose) {
            Some(v) => q0[nb..].copy_from_slice(&v.as_slice()[nb..]),
            None => {
                let names: Vec<&str> = m.poses.keys().map(String::as_str).collect();
                let e = errs
                    .src
                    .error("initial.pose", format!("unknown pose `{pose}`"))
                    .expected(format!("{} (poses of `{}`)", one_of(names.iter().copied()), m.name))
                    .hint(did_you_mean(pose, names.iter().copied()));
                errs.push(e);
            }
        }
    }
    if !s.initial.joints.is_empty() && s.initial.unit.is_none() {
        let e = errs
            .src
            .error("initial.joints", "joint values without a unit")
            .expected("initial.unit = \"deg\" or \"rad\"");
        errs.push(e);
    }
    let unit = s.initial.unit.unwrap_or(crate::spec::Unit::Rad);
    for (j, v) in &s.initial.joints {
        match robot.actuated.iter().position(|a| a == j) {
            Some(i) => {
                check_unit_fits(errs, "initial.unit", unit, robot.body(i));
                check_rad_slip(errs, &format!("initial.joints.{j}"), *v, unit, robot.body(i));
                q0[nb + i] = unit.to_rad(*v);
            }
            None => {
                let e = robot.unknown_joint(errs.src, &format!("initial.joints.{j}"), j, true);
                errs.push(e);
            }
        }
    }
    for i in 0..robot.actuated.len() {
        let field = if s.initial.joints.contains_key(&robot.actuated[i]) {
            format!("initial.joints.{}", robot.actuated[i])
        } else if s.initial.pose.is_some() {
            "initial.pose".to_string()
        } else {
            "initial".to_string()
        };
        check_within_limits(errs, &field, "the initial pose puts", q0[nb + i], unit, robot.body(i));
    }
    q0
}

/// `unit = "deg"` on a prismatic joint would convert its metres as degrees:
/// an error, and false.
fn check_unit_fits(
    errs: &mut Errors,
    field: &str,
    unit: crate::spec::Unit,
    body: &rns_controller::model::Body,
) -> bool {
    let fits = !(unit == crate::spec::Unit::Deg && body.joint_type == rns_controller::model::JointType::Prismatic);
    if !fits {
        let e = errs
            .src
            .error(
                field,
                format!(
                    "`{}` is prismatic: its values are metres, which unit = \"deg\" would convert as degrees",
                    body.joint
                ),
            )
            .expected("unit = \"rad\" (values as written: rad on a revolute joint, m on a prismatic one)");
        errs.push(e);
    }
    fits
}

/// A revolute value over 2π given in rad is almost surely degrees.
fn check_rad_slip(errs: &mut Errors, field: &str, v: f64, unit: crate::spec::Unit, body: &rns_controller::model::Body) {
    let revolute = body.joint_type == rns_controller::model::JointType::Revolute;
    if unit == crate::spec::Unit::Rad && revolute && v.abs() > std::f64::consts::TAU {
        let e = errs
            .src
            .error(field, format!("{v} rad on `{}` is more than a full turn", body.joint))
            .expected("|value| ≤ 2π rad")
            .hint(Some(format!("did you mean deg? (`unit = \"deg\"`: {v}° = {:.4} rad)", v.to_radians())));
        errs.push(e);
    }
}

/// `q` (rad or m) within the joint's URDF position limits; the message in the user's unit.
fn check_within_limits(
    errs: &mut Errors,
    field: &str,
    what: &str,
    q: f64,
    unit: crate::spec::Unit,
    body: &rns_controller::model::Body,
) {
    let (lo, hi) = (body.limit.lower, body.limit.upper);
    if !(lo.is_finite() && hi.is_finite()) || (lo == 0.0 && hi == 0.0) || (q >= lo - 1e-9 && q <= hi + 1e-9) {
        return;
    }
    let revolute = body.joint_type == rns_controller::model::JointType::Revolute;
    let u = if revolute { unit.as_str() } else { "m" };
    let f = |x: f64| if revolute { unit.from_rad(x) } else { x };
    let e = errs
        .src
        .error(field, format!("{what} `{}` at {:.4} {u}, outside its URDF limits", body.joint, f(q)))
        .expected(format!("{:.4} ≤ {} ≤ {:.4} {u}", f(lo), body.joint, f(hi)));
    errs.push(e);
}

/// The driven joints' references from the segments (in start order per joint).
fn build_trajectory(errs: &mut Errors, s: &Spec, robot: &Robot, driven: &[usize], q0: &[f64]) -> Trajectory {
    let nb = robot.nb();
    let duration = s.scenario.duration;
    let mut refs: Vec<JointReference> =
        driven.iter().map(|&i| JointReference { q0: q0[nb + i], pieces: Vec::new() }).collect();
    let mut order: Vec<usize> = (0..s.trajectory.len()).collect();
    order.sort_by(|&a, &b| s.trajectory[a].start.total_cmp(&s.trajectory[b].start));
    for k in order {
        if let Some((di, piece)) = check_segment(errs, s, k, robot, driven, &refs, duration) {
            refs[di].pieces.push(piece);
        }
    }
    Trajectory { joints: refs }
}

/// One segment: its joint (in the driven set), times and target; None (with errors) when unusable.
fn check_segment(
    errs: &mut Errors,
    s: &Spec,
    k: usize,
    robot: &Robot,
    driven: &[usize],
    refs: &[JointReference],
    duration: f64,
) -> Option<(usize, Piece)> {
    let seg = &s.trajectory[k];
    let path = format!("trajectory[{k}]");
    let src = errs.src;
    let Some(ai) = robot.actuated.iter().position(|a| *a == seg.joint) else {
        let e = robot.unknown_joint(src, &format!("{path}.joint"), &seg.joint, false);
        errs.push(e);
        return None;
    };
    let Some(di) = driven.iter().position(|&d| d == ai) else {
        let names: Vec<&str> = driven.iter().map(|&i| robot.actuated[i].as_str()).collect();
        errs.push(
            src.error(&format!("{path}.joint"), format!("joint `{}` is not in a driven group", seg.joint))
                .expected(format!("a joint of the driven groups: {}", one_of(names.iter().copied()))),
        );
        return None;
    };
    if !(seg.start.is_finite() && seg.start >= 0.0) {
        errs.push(src.error(&format!("{path}.start"), format!("start {} s", seg.start)).expected("≥ 0 s"));
        return None;
    }
    let period = 1.0 / s.controller.rate;
    if !(seg.duration.is_finite()
        && seg.duration > 0.0
        && (!rate_in_range(s.controller.rate) || seg.duration >= period))
    {
        errs.push(
            src.error(&format!("{path}.duration"), format!("duration {} s", seg.duration)).expected(format!(
                "≥ one control period ({period} s): a shorter motion is never seen by the controller"
            )),
        );
        return None;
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
    let jr = &refs[di];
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
    // Every number of the segment after this would be the wrong conversion.
    if !check_unit_fits(errs, &format!("{path}.unit"), seg.unit, robot.body(ai)) {
        return None;
    }
    let to = match (seg.by, seg.to) {
        (Some(by), None) => from + seg.unit.to_rad(by),
        (None, Some(to)) => seg.unit.to_rad(to),
        _ => {
            errs.push(
                src.error(&path, "give exactly one of `by` (relative) and `to` (absolute)")
                    .expected("`by = 30.0` or `to = -0.5`"),
            );
            return None;
        }
    };
    // Finite inputs can still overflow: a huge target or a tiny duration gives an infinite q̈.
    let peak_qdd = (to - from) / (seg.duration * seg.duration);
    if !(to.is_finite() && peak_qdd.is_finite()) {
        let field = if seg.by.is_some() { "by" } else { "to" };
        errs.push(
            src.error(
                &format!("{path}.{field}"),
                format!("the segment's target {to} rad or acceleration {peak_qdd} rad/s² is not finite"),
            )
            .expected("a target and a duration whose motion is finite"),
        );
        return None;
    }
    let body = robot.body(ai);
    for (field, v) in [("by", seg.by), ("to", seg.to)] {
        if let Some(v) = v {
            check_rad_slip(errs, &format!("{path}.{field}"), v, seg.unit, body);
        }
    }
    let target = if seg.to.is_some() { "to" } else { "by" };
    check_within_limits(errs, &format!("{path}.{target}"), "the segment moves", to, seg.unit, body);
    check_speed(errs, &path, seg, (to - from).abs(), body);
    Some((di, Piece { t0: seg.start, t1: end, from, to, profile: seg.profile }))
}

/// The segment's peak speed against the joint's URDF velocity limit (an
/// error unless `allow_over_limit`): 1.5 Δ/T for a cubic, 1.875 Δ/T for a quintic.
fn check_speed(
    errs: &mut Errors,
    path: &str,
    seg: &crate::spec::Segment,
    delta: f64,
    body: &rns_controller::model::Body,
) {
    let factor = match seg.profile {
        crate::spec::Profile::Cubic => 1.5,
        crate::spec::Profile::Quintic => 1.875,
    };
    let peak = factor * delta / seg.duration;
    let limit = body.limit.velocity;
    if limit.is_finite() && limit > 0.0 && peak > limit * (1.0 + 1e-9) && !seg.allow_over_limit {
        let revolute = body.joint_type == rns_controller::model::JointType::Revolute;
        let u = if revolute { "rad/s" } else { "m/s" };
        let e = errs
            .src
            .error(
                &format!("{path}.duration"),
                format!(
                    "the segment's peak speed {peak:.4} {u} exceeds `{}`'s URDF velocity limit {limit:.4} {u}",
                    body.joint
                ),
            )
            .expected(format!(
                "a duration ≥ {:.4} s, or `allow_over_limit = true` on the segment",
                factor * delta / limit
            ));
        errs.push(e);
    }
}

/// The derived phases, `[phases]` on top, and `all`.
fn build_phases(errs: &mut Errors, s: &Spec, trajectory: &Trajectory) -> Phases {
    let duration = s.scenario.duration;
    let window = trajectory.motion_window();
    let mut windows = derived_phases(window, duration);
    for (name, [a, b]) in &s.phases {
        let path = format!("phases.{name}");
        if name == "all" {
            let e = errs.src.key_error(&path, "`all` is the whole run and cannot be redefined");
            errs.push(e);
            continue;
        }
        let (a, b) = match (a.resolve(duration), b.resolve(duration)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => {
                let e = errs.src.error(&path, e).expected("seconds, `\"end\"` or `\"end-<s>\"`");
                errs.push(e);
                continue;
            }
        };
        if !(a.is_finite() && b.is_finite() && a >= 0.0 && a < b && b <= duration + 1e-12) {
            let e = errs
                .src
                .error(&path, format!("window [{a}, {b}) s"))
                .expected(format!("0 ≤ start < end ≤ scenario.duration = {duration} s"));
            errs.push(e);
            continue;
        }
        let w = Window::new(name.clone(), a, b, duration);
        match windows.iter_mut().find(|x| x.name == *name) {
            Some(x) => *x = w,
            None => windows.push(w),
        }
    }
    windows.push(Window::new("all", 0.0, duration, duration));
    Phases { windows, motion_end: window.map(|w| w.1).unwrap_or(0.0) }
}

/// Each criterion: its metric (signal, statistic, phase), subject and bound.
fn check_criteria(errs: &mut Errors, s: &Spec, layout: &Layout, phases: &Phases, motion: (bool, bool)) -> Vec<Check> {
    let signals = layout.signal_names();
    let mut out = Vec::new();
    for (k, cr) in s.criteria.iter().enumerate() {
        let path = format!("criteria[{k}]");
        let metric = check_metric(errs, &format!("{path}.metric"), &cr.metric, &signals, phases, motion);
        let subject = check_subject(errs, s, &path, cr);
        let bound = check_bound(errs, &path, cr);
        if let (Some(metric), Some(subject), Some(bound)) = (metric, subject, bound) {
            let name = cr.name.clone().unwrap_or_else(|| metric.name());
            out.push(Check { name, metric, subject, bound });
        }
    }
    out
}

/// A metric name against the scenario's signals and phases.
fn check_metric(
    errs: &mut Errors,
    path: &str,
    name: &str,
    signals: &[String],
    phases: &Phases,
    (has_motion, trajectory_failed): (bool, bool),
) -> Option<Metric> {
    let src = errs.src;
    let metric = match Metric::parse(name) {
        Ok(m) => m,
        Err(e) => {
            errs.push(
                src.error(path, format!("bad metric `{name}`: {e}"))
                    .expected(format!("`<signal>.<statistic>[.<phase>]`, statistic {}", one_of(Statistic::names()))),
            );
            return None;
        }
    };
    let mut ok = true;
    if !signals.contains(&metric.signal) {
        errs.push(
            src.error(path, format!("unknown signal `{}` in metric `{name}`", metric.signal))
                .expected(format!(
                    "a signal of this scenario, e.g. {}",
                    one_of(signals.iter().take(8).map(String::as_str))
                ))
                .hint(did_you_mean(&metric.signal, signals.iter().map(String::as_str))),
        );
        ok = false;
    }
    if phases.get(&metric.phase).is_none() {
        ok = false;
        // A failed trajectory already has its error; its derived phases are missing because of it.
        if has_motion || !trajectory_failed {
            let names: Vec<&str> = phases.names().collect();
            let derived = ["acceleration", "deceleration", "settling"].contains(&metric.phase.as_str());
            let why = if derived && !has_motion {
                format!("phase `{}` is derived from the trajectory, which is empty", metric.phase)
            } else {
                format!("unknown phase `{}` in metric `{name}`", metric.phase)
            };
            errs.push(
                src.error(path, why)
                    .expected(one_of(names.iter().copied()))
                    .hint(did_you_mean(&metric.phase, names.iter().copied())),
            );
        }
    }
    ok.then_some(metric)
}

/// `mode` or `reduction`, with modes the scenario runs.
fn check_subject(errs: &mut Errors, s: &Spec, path: &str, cr: &crate::spec::Criterion) -> Option<Subject> {
    let src = errs.src;
    let subject = match (&cr.mode, &cr.reduction) {
        (Some(m), None) => Subject::Mode(m.clone()),
        (None, Some(r)) => {
            if r.of == r.against {
                errs.push(
                    src.error(&format!("{path}.reduction"), "a reduction of a mode against itself")
                        .expected("two different modes"),
                );
            }
            Subject::Reduction { of: r.of.clone(), against: r.against.clone() }
        }
        _ => {
            errs.push(
                src.error(path, "give exactly one of `mode` and `reduction`")
                    .expected("`mode = \"rns\"` or `reduction = { of = \"rns\", against = \"off\" }`"),
            );
            return None;
        }
    };
    let used: Vec<&String> = match &subject {
        Subject::Mode(m) => vec![m],
        Subject::Reduction { of, against } => vec![of, against],
    };
    let modes = &s.controller.modes;
    let mut ok = true;
    for m in used {
        if !modes.contains(m) {
            errs.push(
                src.error(path, format!("mode `{m}` is not run by this scenario"))
                    .expected(format!("a mode of controller.modes: {}", one_of(modes.iter().map(String::as_str)))),
            );
            ok = false;
        }
    }
    ok.then_some(subject)
}

/// Exactly one of `at_least`, `at_most`, `between`.
fn check_bound(errs: &mut Errors, path: &str, cr: &crate::spec::Criterion) -> Option<Bound> {
    let src = errs.src;
    match (cr.at_least, cr.at_most, cr.between) {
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
            errs.push(src.error(path, "give exactly one bound").expected("`at_least`, `at_most` or `between`"));
            None
        }
    }
}

/// The overrides' own validator (the controller crate's), located under `section`.
fn check_overrides(errs: &mut Errors, section: &str, o: &ModelOverrides, links: &[&str]) {
    for e in o.validate(links) {
        errs.field(section, e);
    }
}
