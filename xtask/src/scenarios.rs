//! Scenario commands: verify (with `verify.rs`), run, bless, new, schema, merge.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rns_harness::golden::{self, Status};
use rns_harness::overrides::Set;
use rns_harness::pipeline::{self, Outcome};
use rns_harness::report::Results;
use rns_harness::spec::Mode;

/// Options shared by verify and bless.
#[derive(clap::Args)]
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

fn out_dir(out: &Option<PathBuf>) -> PathBuf {
    out.clone().unwrap_or_else(|| crate::workspace_root().join("target").join("rns"))
}

fn parse_sets(sets: &[String]) -> Result<Vec<Set>, ExitCode> {
    sets.iter().map(|s| Set::parse(s)).collect::<Result<Vec<_>, _>>().map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

fn is_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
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
                "  FAIL golden {} drifted; if the change is intended: `cargo xtask bless {}` (or `cargo insta review`)",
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

/// verify (and, with `write_goldens`, bless).
pub fn verify(c: &Common, shard: Option<(usize, usize)>, write_goldens: bool) -> ExitCode {
    let root = crate::workspace_root();
    let sets = match parse_sets(&c.sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let mut bad_input = false;
    let schema_path = root.join("specs").join("scenario.schema.json");
    let schema = rns_harness::spec::json_schema();
    if std::fs::read_to_string(&schema_path).ok().as_deref() != Some(schema.as_str()) {
        println!("FAIL {} is stale or missing: run `cargo xtask schema`", schema_path.display());
        bad_input = true;
    }
    let files = match pipeline::discover(&root.join("specs")) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let all = match pipeline::load_all(&files, &sets) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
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
    let outcomes = pipeline::run(selected, c.jobs, c.quiet, Some(&golden_dir));
    let out = out_dir(&c.out);
    let _ = std::fs::create_dir_all(&out);
    let rev = pipeline::git_revision(&root);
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
        }
        let (_, errs) = pipeline::write_scenario_outputs(o, &out, &rev);
        for e in errs {
            println!("  warning: {e}");
        }
        reports.push(o.report());
    }
    let results = Results::new(rev, reports);
    match pipeline::write_reports(&results, &out) {
        Ok(md) => {
            if !write_goldens {
                println!("\n{md}");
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
    println!("{passed} passed, {failed} failed");
    if bad_input {
        ExitCode::from(2)
    } else if failed > 0 || !orphans.is_empty() {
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
}

/// One spec, verbose: every verdict, every metric, where its MCAP and SVG are.
pub fn run(a: RunArgs) -> ExitCode {
    let mut sets = match parse_sets(&a.sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if !a.modes.is_empty() {
        for m in &a.modes {
            if Mode::parse(m).is_none() {
                eprintln!("error: unknown mode `{m}`; expected one of off, rns, rns_feedback");
                return ExitCode::from(2);
            }
        }
        sets.push(Set {
            path: "controller.modes".into(),
            value: toml::Value::Array(a.modes.iter().map(|m| toml::Value::String(m.clone())).collect()),
        });
    }
    let scenarios = match rns_harness::validate::load(&a.spec, &sets) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let root = crate::workspace_root();
    let outcomes = pipeline::run(scenarios, a.jobs, false, Some(&root.join("golden")));
    let out = out_dir(&a.out);
    let _ = std::fs::create_dir_all(&out);
    let rev = pipeline::git_revision(&root);
    let mut reports = Vec::new();
    for o in &outcomes {
        print_outcome(o);
        for m in &o.evaluated.modes {
            println!("  metrics of {} ({:.2} s wall):", m.mode, m.wall_s);
            for (k, v) in &m.metrics {
                println!("    {k} = {}", golden::sig4(*v));
            }
        }
        let (w, errs) = pipeline::write_scenario_outputs(o, &out, &rev);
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
    if a.name.is_empty() || !a.name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "-_".contains(c)) {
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

pub fn schema(a: SchemaArgs) -> ExitCode {
    let path = crate::workspace_root().join("specs").join("scenario.schema.json");
    let s = rns_harness::spec::json_schema();
    let current = std::fs::read_to_string(&path).ok().as_deref() == Some(s.as_str());
    if a.check {
        println!("{} {}", if current { "current:" } else { "stale:" }, path.display());
        return if current { ExitCode::SUCCESS } else { ExitCode::from(1) };
    }
    if is_ci() && !current {
        eprintln!("error: {} is stale; CI does not write it", path.display());
        return ExitCode::from(1);
    }
    match std::fs::write(&path, s) {
        Ok(()) => {
            println!("wrote {}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            ExitCode::from(2)
        }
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
    let merged = Results::merge(parts);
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
