//! The whole job, shared by `cargo xtask verify|run|bless`: discover specs,
//! load and select cases, run, evaluate, compare with goldens, write the
//! outputs. Progress, the git revision and CI summaries belong to the
//! command line (xtask), not to this library.

use std::path::{Path, PathBuf};

use crate::diagnostic::SpecErrors;
use crate::golden::{self, Status};
use crate::output::{write_atomic, AtomicFile};
use crate::overrides::Set;
use crate::record::LogOptions;
use crate::report::{ModeReport, Results, ScenarioReport};
use crate::runner::{self, Evaluated, OnRun, Run};
use crate::validate::{self, Scenario};
use rns_controller::control::Registry;

/// `specs/*.toml`, sorted.
pub fn discover(specs_dir: &Path) -> Result<Vec<PathBuf>, String> {
    let rd = std::fs::read_dir(specs_dir).map_err(|e| format!("{}: {e}", specs_dir.display()))?;
    let mut v: Vec<PathBuf> =
        rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    v.sort();
    Ok(v)
}

/// What the loader repaired or ignored in the models these cases run (a
/// round-off inertia clamped, an element outside its link): each distinct
/// warning once, in the order of the cases, truth before belief, its URDF
/// named as [`display_path`] names it.
pub fn model_warnings(scenarios: &[Scenario], root: &Path) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for model in scenarios.iter().flat_map(|s| [&s.truth, &s.belief]) {
        let written = model.urdf_path.display().to_string();
        for w in &model.warnings {
            let w = match w.strip_prefix(&written) {
                Some(rest) => display_path(&model.urdf_path, root) + rest,
                None => w.clone(),
            };
            if !out.contains(&w) {
                out.push(w);
            }
        }
    }
    out
}

/// Load every spec; all errors of all files are collected. Case names must be unique.
pub fn load_all(files: &[PathBuf], sets: &[Set], opts: &validate::LoadOptions) -> Result<Vec<Scenario>, SpecErrors> {
    let mut out: Vec<Scenario> = Vec::new();
    let mut errors = Vec::new();
    for f in files {
        match validate::load_with_options(f, sets, opts) {
            Ok(v) => {
                for s in v {
                    if let Some(prev) = out.iter().find(|x| x.name == s.name) {
                        errors.push(crate::diagnostic::SpecError::plain(
                            f,
                            "scenario.name",
                            format!("scenario `{}` is also defined in {}", s.name, prev.file.display()),
                        ));
                    } else {
                        out.push(s);
                    }
                }
            }
            Err(e) => errors.extend(e.0),
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(SpecErrors(errors))
    }
}

/// Every spec as written and the selected cases with the overrides.
pub struct Loaded {
    /// Every case of every file, without `--set` (the catalogue: names, claims, orphans).
    pub all: Vec<Scenario>,
    /// The cases `filter` and `shard` select, loaded with `--set`, sorted by name.
    pub selected: Vec<Scenario>,
}

/// Load every spec as written, select by name (`filter`, `shard`, see
/// [`select`]), then load the selected cases' files again with `sets`: a
/// `--set` applies to the selected specs only, so an override meant for one
/// family of specs does not fail on the others. A selected case is found
/// again by its place in its file (a `--set` may rename it), or by name when
/// the override changed the file's number of cases.
pub fn load_selected(
    files: &[PathBuf],
    sets: &[Set],
    opts: &validate::LoadOptions,
    filter: Option<&str>,
    shard: Option<(usize, usize)>,
) -> Result<Loaded, SpecErrors> {
    let all = load_all(files, &[], opts)?;
    let chosen: Vec<String> = select(all.clone(), filter, shard).into_iter().map(|s| s.name).collect();
    if sets.is_empty() {
        let selected = select(all.clone(), filter, shard);
        return Ok(Loaded { all, selected });
    }
    let mut selected = Vec::new();
    let mut errors = Vec::new();
    for f in files {
        let written: Vec<&Scenario> = all.iter().filter(|s| s.file == *f).collect();
        if !written.iter().any(|s| chosen.contains(&s.name)) {
            continue;
        }
        match validate::load_with_options(f, sets, opts) {
            Ok(cases) if cases.len() == written.len() => selected
                .extend(cases.into_iter().zip(&written).filter(|(_, w)| chosen.contains(&w.name)).map(|(c, _)| c)),
            Ok(cases) => selected.extend(cases.into_iter().filter(|c| chosen.contains(&c.name))),
            Err(e) => errors.extend(e.0),
        }
    }
    if !errors.is_empty() {
        return Err(SpecErrors(errors));
    }
    selected.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(Loaded { all, selected })
}

/// The claims in `claims_dir`, checked against every loaded scenario; each
/// scenario is told which extra metrics the claims read from it.
pub fn load_claims(claims_dir: &Path, scenarios: &mut [Scenario]) -> Result<Vec<crate::claims::Claims>, Vec<String>> {
    let claims = crate::claims::load_dir(claims_dir).map_err(|e| vec![e])?;
    let errs = crate::claims::Catalogue { scenarios }.check(&claims);
    if !errs.is_empty() {
        return Err(errs);
    }
    attach_claim_metrics(&claims, scenarios);
    Ok(claims)
}

/// Tell each scenario which extra metrics the claims read from it.
pub fn attach_claim_metrics(claims: &[crate::claims::Claims], scenarios: &mut [Scenario]) {
    for (target, metric) in crate::claims::Catalogue::wanted(claims) {
        for sc in scenarios.iter_mut() {
            let hit = match target.strip_suffix('@') {
                Some(sweep) => sc.name.starts_with(&format!("{sweep}@")),
                None => sc.name == target,
            };
            if hit && !sc.extra_metrics.contains(&metric) {
                sc.extra_metrics.push(metric.clone());
            }
        }
    }
}

/// Keep the cases whose name contains `filter`, then shard `k` of `n` (1-based):
/// the i-th selected case (by sorted name) belongs to shard i mod n + 1.
pub fn select(mut all: Vec<Scenario>, filter: Option<&str>, shard: Option<(usize, usize)>) -> Vec<Scenario> {
    all.sort_by(|a, b| a.name.cmp(&b.name));
    let filtered: Vec<Scenario> = all.into_iter().filter(|s| filter.is_none_or(|f| s.name.contains(f))).collect();
    match shard {
        Some((k, n)) => filtered.into_iter().enumerate().filter(|(i, _)| i % n + 1 == k).map(|(_, s)| s).collect(),
        None => filtered,
    }
}

/// One scenario's complete outcome.
pub struct Outcome {
    pub scenario: Scenario,
    pub runs: Vec<Run>,
    pub evaluated: Evaluated,
    /// This run's golden (what `bless` or a pending `.snap.new` would hold, before merging).
    pub snapshot: golden::Golden,
    pub golden: Status,
    /// What the check of the driven motion found ([`crate::motion_check`]).
    pub motion_warnings: Vec<String>,
}

/// What to do with the goldens.
#[derive(Clone, Copy, Debug)]
pub enum Goldens<'a> {
    /// Compare with the goldens in this folder (never writes).
    Check(&'a Path),
    /// Do not compare, and why (`--set`, `--mode`, `--no-golden`).
    Skip(&'a str),
}

impl Outcome {
    /// Every mode ran, no criterion failed (skipped ones do not count) and the golden did not fail.
    pub fn pass(&self) -> bool {
        self.evaluated.modes.iter().all(|m| m.error.is_none())
            && !self.evaluated.verdicts.iter().any(|v| v.fails())
            && !self.golden.fails()
    }

    /// The scenario's entry in results.json and on the page; its spec file is
    /// named relative to the repository `root` when it lies inside it.
    pub fn report(&self, root: &Path) -> ScenarioReport {
        let sc = &self.scenario;
        let phases: Vec<&str> =
            ["acceleration", "deceleration", "settling"].into_iter().filter(|p| sc.phases.get(p).is_some()).collect();
        let key = report_key_metrics(&sc.layout.key_signals(), &phases);
        ScenarioReport {
            name: sc.name.clone(),
            file: display_path(&sc.file, root),
            spec_hash: sc.spec_hash.clone(),
            overrides: sc.sets.clone(),
            pass: self.pass(),
            golden: self.golden.label().to_string(),
            modes: self
                .evaluated
                .modes
                .iter()
                .map(|m| {
                    (
                        m.mode.clone(),
                        ModeReport {
                            error: m.error.clone(),
                            wall_s: m.wall_s,
                            metrics: m.metrics.clone(),
                            warnings: m.warnings.clone(),
                        },
                    )
                })
                .collect(),
            criteria: self.evaluated.verdicts.to_vec(),
            key_metrics: key,
            model_warnings: model_warnings(std::slice::from_ref(sc), root),
            motion_warnings: self.motion_warnings.clone(),
        }
    }
}

/// The metrics a report tabulates per mode: the base's reaction, i.e. per
/// base coordinate its torque change where it has a spring, else (a free
/// coordinate, which transmits no torque) its deflection; each as the peak
/// per phase of `phases`, or over the whole run when there are none.
pub fn report_key_metrics(key_signals: &[String], phases: &[&str]) -> Vec<String> {
    let sprung =
        |s: &str| s.strip_suffix("_deflection").is_some_and(|b| key_signals.contains(&format!("{b}_torque_change")));
    key_signals
        .iter()
        .filter(|s| s.ends_with("_torque_change") || (s.ends_with("_deflection") && !sprung(s)))
        .flat_map(|s| {
            if phases.is_empty() {
                vec![format!("{s}.peak_abs.all")]
            } else {
                phases.iter().map(|p| format!("{s}.peak_abs.{p}")).collect()
            }
        })
        .collect()
}

/// `file` as a reader should see it: relative to `root` (the repository), with
/// `/` separators, when it lies inside; otherwise as given. A relative `file`
/// is taken from the working directory. An absolute path of the machine that
/// ran would mean nothing to the reviewer who opens CI's artifact.
pub fn display_path(file: &Path, root: &Path) -> String {
    let abs = if file.is_absolute() {
        file.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(file)).unwrap_or_else(|_| file.to_path_buf())
    };
    // Canonical where both exist (through `..` and symlinks), else as written.
    let canonical = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    let inside = canonical(&abs).strip_prefix(canonical(root)).map(Path::to_path_buf).ok();
    match inside {
        Some(rel) => rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/"),
        None => file.display().to_string(),
    }
}

/// Run and evaluate; compare with the goldens (never writes them). The runs
/// spool their MCAP log at the default rates ([`LogOptions::default`]).
pub fn run(
    scenarios: Vec<Scenario>,
    jobs: usize,
    registry: &Registry,
    goldens: Goldens,
    on_run: &OnRun,
) -> Vec<Outcome> {
    let watch = runner::Watch { on_run, log: Some(LogOptions::default()), ..runner::Watch::quiet() };
    run_watched(scenarios, jobs, registry, goldens, &watch)
}

/// [`run`], with progress and a wall-clock limit per run.
pub fn run_watched(
    scenarios: Vec<Scenario>,
    jobs: usize,
    registry: &Registry,
    goldens: Goldens,
    watch: &runner::Watch,
) -> Vec<Outcome> {
    let runs = runner::run_all_watched(&scenarios, jobs, registry, watch);
    scenarios
        .into_iter()
        .zip(runs)
        .map(|(sc, runs)| {
            let mut evaluated = runner::evaluate(&sc, &runs);
            skip_criteria_of_modes_not_run(&sc, &mut evaluated);
            let snapshot = golden::build(&sc, &evaluated, &runs);
            let golden = match goldens {
                Goldens::Check(d) => golden::check(d, &snapshot),
                Goldens::Skip(why) => Status::Skipped(why.to_string()),
            };
            let motion_warnings = motion_warnings(&sc);
            Outcome { scenario: sc, runs, evaluated, snapshot, golden, motion_warnings }
        })
        .collect()
}

/// The check of `sc`'s driven motion from the plant's start; a check that
/// cannot run says so.
pub fn motion_warnings(sc: &Scenario) -> Vec<String> {
    runner::guarded_check("the motion check", || {
        runner::initial_state(sc).map(|q0| crate::motion_check::warnings(sc, &q0))
    })
}

/// A criterion that reads a mode the run left out (`xtask run --mode rns` of a
/// spec comparing `rns` against `off`) is not evaluated rather than failed.
fn skip_criteria_of_modes_not_run(sc: &Scenario, ev: &mut Evaluated) {
    for (v, c) in ev.verdicts.iter_mut().zip(&sc.criteria) {
        if let Some(m) = c.subject.modes().into_iter().find(|m| !sc.modes.iter().any(|x| x == m)) {
            v.skip(format!("mode `{m}` is not in this run"));
        }
    }
}

/// Paths written by [`write_scenario_outputs`] per scenario.
pub struct Written {
    pub mcap: Option<PathBuf>,
    pub svg: Option<PathBuf>,
}

/// Write `<out>/<scenario>.mcap` and `<out>/<scenario>.svg` (each atomically);
/// returns the paths (errors are reported as strings).
pub fn write_scenario_outputs(o: &Outcome, out: &Path, rev: &str, log: &LogOptions) -> (Written, Vec<String>) {
    let mut errs = Vec::new();
    let traces: Vec<(&str, &crate::trace::Trace)> =
        o.runs.iter().filter_map(|r| r.trace.as_ref().ok().map(|t| (r.mode.as_str(), t))).collect();
    let logs: Vec<(&str, &crate::spool::Log)> = o
        .runs
        .iter()
        .filter(|r| r.trace.is_ok())
        .filter_map(|r| r.log.as_ref().map(|l| (r.mode.as_str(), l)))
        .collect();
    let mut w = Written { mcap: None, svg: None };
    let mcap_path = out.join(format!("{}.mcap", o.scenario.name));
    let svg_path = out.join(format!("{}.svg", o.scenario.name));
    // A previous run's log or figure must not pass for this run's (the report
    // page inlines and links what it finds).
    for p in [&mcap_path, &svg_path] {
        if let Err(e) = std::fs::remove_file(p) {
            if e.kind() != std::io::ErrorKind::NotFound {
                errs.push(format!("{}: {e}", p.display()));
            }
        }
    }
    if traces.is_empty() {
        return (w, errs);
    }
    if logs.len() == traces.len() {
        let mcap = AtomicFile::create(&mcap_path)
            .map_err(|e| e.to_string())
            .and_then(|f| crate::record::write(f, &o.scenario, &logs, rev, log)?.commit().map_err(|e| e.to_string()));
        match mcap {
            Ok(()) => w.mcap = Some(mcap_path),
            Err(e) => errs.push(format!("{}: {e}", mcap_path.display())),
        }
    } else {
        errs.push(format!(
            "{}: not written: the runs spooled no log (run them with `Watch::log`)",
            mcap_path.display()
        ));
    }
    match crate::plot::svg(&o.scenario, &traces).and_then(|s| write_atomic(&svg_path, s).map_err(|e| e.to_string())) {
        Ok(()) => w.svg = Some(svg_path),
        Err(e) => errs.push(format!("{}: {e}", svg_path.display())),
    }
    (w, errs)
}

/// Write matrix.md (with the claims table), results.json, junit.xml, each
/// sweep's trade-off figure `<sweep>.svg` and the report page index.html
/// (inlining each scenario's figure `<out>/<scenario>.svg` and linking its
/// log `<out>/<scenario>.mcap` where they exist); returns the matrix.
pub fn write_reports(results: &Results, out: &Path) -> Result<String, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let md = crate::report::matrix_md(results) + &crate::report::claims_md(results);
    let w = |name: &str, text: &str| write_atomic(&out.join(name), text).map_err(|e| e.to_string());
    w("matrix.md", &md)?;
    w("results.json", &(serde_json::to_string_pretty(results).map_err(|e| e.to_string())? + "\n"))?;
    w("junit.xml", &crate::report::junit_xml(results))?;
    let mut figures = std::collections::BTreeMap::new();
    for sw in crate::report::sweeps(results) {
        if sw.params.is_empty() {
            continue;
        }
        let svg = crate::plot::tradeoff_svg(&sw)?;
        w(&format!("{}.svg", sw.name), &svg)?;
        figures.insert(sw.name.clone(), svg);
    }
    let mut logs = std::collections::BTreeSet::new();
    for sc in &results.scenarios {
        if let Ok(svg) = std::fs::read_to_string(out.join(format!("{}.svg", sc.name))) {
            figures.insert(sc.name.clone(), svg);
        }
        if out.join(format!("{}.mcap", sc.name)).is_file() {
            logs.insert(sc.name.clone());
        }
    }
    w("index.html", &crate::page::index_html(results, &crate::page::Assets { figures, logs }))?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_inside_the_repository_is_named_relative_to_it() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let spec = root.join("specs").join("planar2-reactionless.toml");
        assert_eq!(display_path(&spec, root), "specs/planar2-reactionless.toml");
        // Through a `..` detour too (resolved by canonicalising both).
        let detour = root.join("harness").join("..").join("specs").join("planar2-reactionless.toml");
        assert_eq!(display_path(&detour, root), "specs/planar2-reactionless.toml");
        // Outside, the path stays as given.
        let outside = Path::new("/nonexistent/elsewhere/x.toml");
        assert_eq!(display_path(outside, root), "/nonexistent/elsewhere/x.toml");
    }

    #[test]
    fn a_report_tabulates_torque_changes_of_sprung_coordinates_and_deflections_of_free_ones() {
        let signals: Vec<String> =
            ["roll_torque_change", "roll_deflection", "float_x_deflection", "damped"].map(String::from).to_vec();
        assert_eq!(
            report_key_metrics(&signals, &["acceleration", "settling"]),
            [
                "roll_torque_change.peak_abs.acceleration",
                "roll_torque_change.peak_abs.settling",
                "float_x_deflection.peak_abs.acceleration",
                "float_x_deflection.peak_abs.settling"
            ]
        );
        assert_eq!(
            report_key_metrics(&signals, &[]),
            ["roll_torque_change.peak_abs.all", "float_x_deflection.peak_abs.all"]
        );
        // The free-floating scenario's layout: six free coordinates, no spring.
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let ets7 = validate::load(&root.join("specs").join("beyond-ets7-free-floating.toml"), &[]).unwrap();
        let key = report_key_metrics(&ets7[0].layout.key_signals(), &[]);
        assert_eq!(key.len(), 6, "{key:?}");
        assert!(key.iter().all(|k| k.starts_with("float_") && k.ends_with("_deflection.peak_abs.all")), "{key:?}");
    }

    #[test]
    fn model_warnings_are_listed_once_for_every_case_that_shares_them() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        // Two cases (a sweep over the plant), each with a truth and a belief
        // model of testbot, whose antenna inertia is repaired as round-off.
        let cases = validate::load(&root.join("specs").join("byor-testbot-spring.toml"), &[]).unwrap();
        assert_eq!(cases.len(), 2);
        let w = model_warnings(&cases, root);
        assert_eq!(w.len(), 1, "{w:?}");
        // Named from the repository's root, as a reviewer of CI's output reads it.
        assert!(w[0].starts_with("models/testbot/testbot.urdf:100:7: link `head_antenna`"), "{}", w[0]);
        assert!(w[0].contains("repaired"), "{}", w[0]);
        // A model without warnings adds none.
        let planar = validate::load(&root.join("specs").join("planar2-reactionless.toml"), &[]).unwrap();
        assert!(model_warnings(&planar, root).is_empty());
    }
}
