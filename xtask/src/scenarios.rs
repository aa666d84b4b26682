//! Scenario commands: verify (with `verify.rs`), run, bless, new, schema, merge.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rns_harness::golden::{self, Status};
use rns_harness::overrides::Set;
use rns_harness::pipeline::{self, Outcome};
use rns_harness::record::LogOptions;
use rns_harness::report::Results;
use rns_harness::runner::Run;

use crate::git::is_ci;
use crate::progress::Progress;

/// Options shared by verify and bless.
#[derive(clap::Args, Default)]
pub struct Common {
    /// Only scenarios (cases) whose name contains FILTER.
    pub filter: Option<String>,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Output folder (default target/rns).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override a spec field for this run, e.g. `--set plant.kind=reference` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// MCAP rate of the joints and diagnostics channels: Hz, or `full` for every
    /// control tick (base torques are always logged at every tick).
    #[arg(long, value_name = "HZ|full", value_parser = LogOptions::parse_rate, default_value = "100")]
    pub log_rate: LogOptions,
}

pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s.split_once('/').ok_or("expected K/N, e.g. 2/4")?;
    let (k, n): (usize, usize) =
        (k.parse().map_err(|_| "K is not a number")?, n.parse().map_err(|_| "N is not a number")?);
    if n == 0 || k == 0 || k > n {
        return Err(format!("shard {k}/{n}: need 1 ≤ K ≤ N"));
    }
    Ok((k, n))
}

/// `specs/claims/`: the published claims and cross-scenario requirements.
pub fn claims_dir() -> PathBuf {
    crate::workspace_root().join("specs").join("claims")
}

fn out_dir(out: &Option<PathBuf>) -> PathBuf {
    out.clone().unwrap_or_else(|| crate::workspace_root().join("target").join("rns"))
}

fn parse_sets(sets: &[String]) -> Result<Vec<Set>, ExitCode> {
    sets.iter().map(|s| Set::parse(s)).collect::<Result<Vec<_>, _>>().map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

/// Run the scenarios with a progress display.
fn run_with_progress(
    scenarios: Vec<rns_harness::validate::Scenario>,
    c: &Common,
    golden_dir: Option<&Path>,
) -> Vec<Outcome> {
    let total = scenarios.iter().map(|s| s.modes.len()).sum();
    let progress = Progress::new(total, c.quiet);
    let on_run = |name: &str, run: &Run| progress.finish_one(name, run);
    let outcomes = pipeline::run(scenarios, c.jobs, &registry(), golden_dir, &on_run);
    progress.finish();
    outcomes
}

/// The control laws scenarios may name.
pub fn registry() -> rns_controller::control::Registry {
    rns_controller::control::Registry::builtin()
}

/// Print an outcome: the verdicts, errors and golden status.
fn print_outcome(o: &Outcome) {
    let status = if o.pass() { "PASS" } else { "FAIL" };
    println!("{status} {} ({})", o.scenario.name, o.scenario.file.display());
    for m in &o.evaluated.modes {
        if let Some(e) = &m.error {
            println!("  FAIL mode {}: {e}", m.mode);
        }
    }
    for v in &o.evaluated.verdicts {
        println!("  {}", v.line());
    }
    match &o.golden {
        Some(Status::Match) => println!("  PASS golden {}", golden_rel(&o.scenario.name)),
        Some(Status::Missing) => println!(
            "  FAIL golden {} is missing: review the run, then `cargo xtask bless {}`",
            golden_rel(&o.scenario.name),
            o.scenario.name
        ),
        Some(Status::Drift(d)) => {
            println!(
                "  FAIL golden {} drifted; review it with `cargo insta review` (this run is in {}.new), or \
                 accept it with `cargo xtask bless {}`",
                golden_rel(&o.scenario.name),
                golden_rel(&o.scenario.name),
                o.scenario.name
            );
            for l in d.lines() {
                println!("    {l}");
            }
        }
        None => {}
    }
}

fn golden_rel(name: &str) -> String {
    format!("golden/{name}.snap")
}

/// A drifted or missing golden leaves this run's summary in `golden/<name>.snap.new`
/// for `cargo insta review` (not in CI, where goldens are only checked); a
/// matching one removes a stale pending file.
fn record_pending(golden_dir: &Path, o: &Outcome) {
    let r = match &o.golden {
        Some(Status::Match) => golden::remove_pending(golden_dir, &o.scenario.name),
        Some(_) if !is_ci() => golden::write_pending(golden_dir, &o.scenario.name, &o.summary),
        _ => Ok(()),
    };
    if let Err(e) = r {
        println!("  warning: {}.new: {e}", golden_rel(&o.scenario.name));
    }
}

/// verify (and, with `write_goldens`, bless).
pub fn verify(c: &Common, shard: Option<(usize, usize)>, write_goldens: bool) -> ExitCode {
    let root = crate::workspace_root();
    let sets = match parse_sets(&c.sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let mut bad_input = false;
    match stale_generated() {
        Ok(stale) => {
            for p in stale {
                println!("FAIL {} is stale or missing: run `cargo xtask schema`", p.display());
                bad_input = true;
            }
        }
        Err(e) => {
            println!("FAIL {e}");
            bad_input = true;
        }
    }
    let files = match pipeline::discover(&root.join("specs")) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut all = match pipeline::load_all(&files, &sets, &registry()) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let claims = match pipeline::load_claims(&claims_dir(), &mut all) {
        Ok(c) => c,
        Err(errs) => {
            for e in errs {
                eprintln!("error: {e}");
            }
            return ExitCode::from(2);
        }
    };
    let golden_dir = root.join("golden");
    let names: Vec<String> = all.iter().map(|s| s.name.clone()).collect();
    let orphans = golden::orphans(&golden_dir, &names);
    for o in &orphans {
        println!(
            "FAIL {}: a golden without a spec (no scenario of that name in specs/); delete it or restore its spec",
            o.display()
        );
    }
    let selected = pipeline::select(all, c.filter.as_deref(), shard);
    if selected.is_empty() {
        eprintln!("error: no scenario matches{}", c.filter.as_ref().map(|f| format!(" `{f}`")).unwrap_or_default());
        return ExitCode::from(2);
    }
    if write_goldens && is_ci() {
        eprintln!("error: CI is set: goldens are never written in CI (run `cargo xtask bless` locally)");
        return ExitCode::from(2);
    }
    println!("running {} scenario(s) × modes ...", selected.len());
    let outcomes = run_with_progress(selected, c, Some(&golden_dir));
    let out = out_dir(&c.out);
    let _ = std::fs::create_dir_all(&out);
    let rev = crate::git::revision(&root);
    let mut reports = Vec::new();
    for o in &outcomes {
        if write_goldens {
            if o.golden != Some(Status::Match) {
                match golden::bless(&golden_dir, &o.scenario.name, &o.summary) {
                    Ok(()) => println!("blessed {}", golden_rel(&o.scenario.name)),
                    Err(e) => println!("FAIL writing {}: {e}", golden_rel(&o.scenario.name)),
                }
            }
        } else {
            print_outcome(o);
            record_pending(&golden_dir, o);
        }
        let (_, errs) = pipeline::write_scenario_outputs(o, &out, &rev, &c.log_rate);
        for e in errs {
            println!("  warning: {e}");
        }
        reports.push(o.report());
    }
    let mut results = Results::new(rev, reports);
    results.evaluate_claims(&claims);
    if !write_goldens {
        for c in &results.claims {
            println!("{}", c.line());
        }
    }
    let claims_failed = results.claims.iter().filter(|c| c.fails()).count();
    match pipeline::write_reports(&results, &out) {
        Ok(md) => {
            if !write_goldens {
                println!("\n{md}");
                crate::git::step_summary(&md);
            }
        }
        Err(e) => println!("warning: reports: {e}"),
    }
    let passed = outcomes.iter().filter(|o| o.pass()).count();
    let failed = outcomes.len() - passed;
    if write_goldens {
        return ExitCode::SUCCESS;
    }
    println!("outputs in {}", out.display());
    println!(
        "{passed} passed, {failed} failed; claims: {claims_failed} changed or failing of {}",
        results.claims.len()
    );
    if bad_input {
        ExitCode::from(2)
    } else if failed > 0 || !orphans.is_empty() || claims_failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

#[derive(clap::Args)]
pub struct RunArgs {
    /// A spec file.
    pub spec: PathBuf,
    /// Run only these modes (repeatable; default: the spec's).
    #[arg(long = "mode")]
    pub modes: Vec<String>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// MCAP rate of the joints and diagnostics channels: Hz, or `full`.
    #[arg(long, value_name = "HZ|full", value_parser = LogOptions::parse_rate, default_value = "100")]
    pub log_rate: LogOptions,
}

/// One spec, verbose: every verdict, every metric, where its MCAP and SVG are.
pub fn run(a: RunArgs) -> ExitCode {
    let mut sets = match parse_sets(&a.sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if !a.modes.is_empty() {
        let reg = registry();
        for m in &a.modes {
            if reg.get(m).is_none() {
                let names: Vec<&str> = reg.names().collect();
                eprintln!("error: unknown mode `{m}`; expected one of {}", names.join(", "));
                return ExitCode::from(2);
            }
        }
        sets.push(Set {
            path: "controller.modes".into(),
            value: toml::Value::Array(a.modes.iter().map(|m| toml::Value::String(m.clone())).collect()),
        });
    }
    let scenarios = match rns_harness::validate::load_with(&a.spec, &sets, &registry()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let root = crate::workspace_root();
    let common =
        Common { filter: None, jobs: a.jobs, out: a.out.clone(), sets: Vec::new(), quiet: false, log_rate: a.log_rate };
    let outcomes = run_with_progress(scenarios, &common, Some(&root.join("golden")));
    let out = out_dir(&a.out);
    let _ = std::fs::create_dir_all(&out);
    let rev = crate::git::revision(&root);
    let mut reports = Vec::new();
    for o in &outcomes {
        print_outcome(o);
        for m in &o.evaluated.modes {
            println!("  metrics of {} ({:.2} s wall):", m.mode, m.wall_s);
            for (k, v) in &m.metrics {
                println!("    {k} = {}", rns_harness::fmt::sig4(*v));
            }
        }
        let (w, errs) = pipeline::write_scenario_outputs(o, &out, &rev, &a.log_rate);
        for e in errs {
            println!("  warning: {e}");
        }
        if let Some(p) = w.mcap {
            println!("  MCAP: {}", p.display());
        }
        if let Some(p) = w.svg {
            println!("  SVG:  {}", p.display());
        }
        reports.push(o.report());
    }
    let results = Results::new(rev, reports);
    if let Ok(md) = pipeline::write_reports(&results, &out) {
        println!("\n{md}");
    }
    if outcomes.iter().all(|o| o.evaluated.pass()) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

#[derive(clap::Args)]
pub struct BlessArgs {
    #[command(flatten)]
    pub common: Common,
}

pub fn bless(a: BlessArgs) -> ExitCode {
    verify(&a.common, None, true)
}

#[derive(clap::Args)]
pub struct NewArgs {
    /// Scenario name (`[a-z0-9_-]+`); writes specs/NAME.toml.
    pub name: String,
    /// Robot variant.
    #[arg(long, default_value = "planar2")]
    pub robot: String,
}

const TEMPLATE: &str = include_str!("../template.toml");

pub fn new(a: NewArgs) -> ExitCode {
    if !rns_harness::validate::is_valid_name(&a.name) {
        eprintln!("error: scenario name `{}`: use lowercase letters, digits, `-` and `_`", a.name);
        return ExitCode::from(2);
    }
    let path = crate::workspace_root().join("specs").join(format!("{}.toml", a.name));
    if path.exists() {
        eprintln!("error: {} exists", path.display());
        return ExitCode::from(2);
    }
    let text = TEMPLATE.replace("{{name}}", &a.name).replace("{{robot}}", &a.robot);
    if let Err(e) = std::fs::write(&path, text) {
        eprintln!("error: {}: {e}", path.display());
        return ExitCode::from(2);
    }
    match rns_harness::validate::load(&path, &[]) {
        Ok(_) => println!("wrote {} (valid); edit it, then `cargo xtask run {}`", path.display(), path.display()),
        Err(e) => println!("wrote {}; it does not validate for robot `{}` yet:\n{e}", path.display(), a.robot),
    }
    ExitCode::SUCCESS
}

#[derive(clap::Args)]
pub struct SchemaArgs {
    /// Only check that the file is current (exit 1 if not).
    #[arg(long)]
    pub check: bool,
}

/// The generated files: the JSON Schema and docs/spec-format.md (its generated tables).
fn generated() -> Result<Vec<(PathBuf, String)>, String> {
    let root = crate::workspace_root();
    let docs = root.join("docs").join("spec-format.md");
    let text = std::fs::read_to_string(&docs).map_err(|e| format!("{}: {e}", docs.display()))?;
    let text = rns_harness::docs::regenerate(&text).map_err(|e| format!("{}: {e}", docs.display()))?;
    Ok(vec![
        (root.join("specs").join("scenario.schema.json"), rns_harness::spec::json_schema()),
        (root.join("specs").join("claims.schema.json"), rns_harness::claims::json_schema()),
        (docs, text),
    ])
}

/// The generated files that are stale (empty: all current).
pub fn stale_generated() -> Result<Vec<PathBuf>, String> {
    Ok(generated()?
        .into_iter()
        .filter(|(p, s)| std::fs::read_to_string(p).ok().as_deref() != Some(s.as_str()))
        .map(|(p, _)| p)
        .collect())
}

pub fn schema(a: SchemaArgs) -> ExitCode {
    let files = match generated() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut stale = false;
    for (path, text) in files {
        let current = std::fs::read_to_string(&path).ok().as_deref() == Some(text.as_str());
        if a.check || (is_ci() && !current) {
            println!("{} {}", if current { "current:" } else { "stale:" }, path.display());
            stale |= !current;
            continue;
        }
        match std::fs::write(&path, text) {
            Ok(()) => println!("wrote {}", path.display()),
            Err(e) => {
                eprintln!("error: {}: {e}", path.display());
                return ExitCode::from(2);
            }
        }
    }
    if stale {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Folders holding a results.json each (shard outputs).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn merge(a: MergeArgs) -> ExitCode {
    let mut parts = Vec::new();
    for d in &a.dirs {
        match rns_harness::report::read_results(&Path::new(d).join("results.json")) {
            Ok(r) => parts.push(r),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let mut merged = Results::merge(parts);
    match rns_harness::claims::load_dir(&claims_dir()) {
        Ok(claims) => merged.evaluate_claims(&claims),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    for c in &merged.claims {
        println!("{}", c.line());
    }
    let out = out_dir(&a.out);
    match pipeline::write_reports(&merged, &out) {
        Ok(md) => println!("{md}\nmerged {} scenario(s) into {}", merged.scenarios.len(), out.display()),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    if merged.pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
