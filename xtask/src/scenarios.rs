//! Scenario commands: verify (with `verify.rs`), run, bless, new, schema, merge.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rns_harness::golden::{self, Status};
use rns_harness::output::OutLock;
use rns_harness::overrides::Set;
use rns_harness::pipeline::{self, Goldens, Outcome};
use rns_harness::record::LogOptions;
use rns_harness::report::{Results, Shard};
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
    /// Override a spec field for this run, e.g. `--set plant.kind=reference` (repeatable);
    /// the goldens are then not checked (they hold the committed specs).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// MCAP rate of the joints and diagnostics channels: Hz, or `full` for every
    /// control tick (base torques are always logged at every tick).
    #[arg(long, value_name = "HZ|full", value_parser = LogOptions::parse_rate, default_value = "25")]
    pub log_rate: LogOptions,
    #[command(flatten)]
    pub limits: Limits,
}

/// Limits on what a run may do (shared by verify, bless and run).
#[derive(clap::Args, Default, Clone)]
pub struct Limits {
    /// Wall-clock limit per run (one mode of a case), s: a run still going then fails,
    /// naming the simulated time it reached.
    #[arg(long, value_name = "SECONDS", value_parser = parse_timeout)]
    pub case_timeout: Option<f64>,
    /// With CI=true, allow robot variants and URDFs outside the repository (untrusted specs
    /// are confined to it by default; locally paths are never confined).
    #[arg(long)]
    pub allow_outside_paths: bool,
}

fn parse_timeout(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("`{s}`: expected a number of seconds > 0")),
    }
}

impl Limits {
    /// The folder specs are confined to: the repository in CI, unless allowed out.
    pub fn confine_to(&self) -> Option<PathBuf> {
        (is_ci() && !self.allow_outside_paths).then(crate::workspace_root)
    }

    /// Load options with this confinement.
    pub(crate) fn load_options<'a>(
        &self,
        reg: &'a rns_controller::control::Registry,
        confine: &'a Option<PathBuf>,
    ) -> rns_harness::validate::LoadOptions<'a> {
        rns_harness::validate::LoadOptions {
            confine_to: confine.as_deref(),
            ..rns_harness::validate::LoadOptions::new(reg)
        }
    }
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

pub(crate) fn parse_sets(sets: &[String]) -> Result<Vec<Set>, ExitCode> {
    sets.iter().map(|s| Set::parse(s)).collect::<Result<Vec<_>, _>>().map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

/// Lock the output folder for this command (exit 2 with the reason when another run holds it).
fn lock(out: &Path) -> Result<OutLock, ExitCode> {
    OutLock::acquire(out).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

/// Run the scenarios with a progress display.
fn run_with_progress(
    scenarios: Vec<rns_harness::validate::Scenario>,
    jobs: usize,
    quiet: bool,
    limits: &Limits,
    goldens: Goldens,
    log: LogOptions,
) -> Vec<Outcome> {
    let total = scenarios.iter().map(|s| s.modes.len()).sum();
    let progress = Progress::new(total, quiet);
    let on_run = |name: &str, run: &Run| progress.finish_one(name, run);
    let on_progress = |p: &rns_harness::runner::Progress| progress.running(p);
    let watch = rns_harness::runner::Watch {
        on_run: &on_run,
        on_progress: Some(&on_progress),
        timeout: limits.case_timeout.map(std::time::Duration::from_secs_f64),
        log: Some(log),
    };
    let outcomes = pipeline::run_watched(scenarios, jobs, &registry(), goldens, &watch);
    progress.finish();
    outcomes
}

/// The process's peak resident memory (VmHWM), MB, where the OS reports it
/// (Linux); how the bounded-memory claim of the runner is measured.
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 =
        status.lines().find_map(|l| l.strip_prefix("VmHWM:"))?.trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kb / 1024.0)
}

/// The control laws scenarios may name.
pub fn registry() -> rns_controller::control::Registry {
    rns_controller::control::Registry::builtin()
}

/// Differences printed per drifted golden (the rest are counted).
const SHOWN_DIFFERENCES: usize = 25;

/// Print an outcome: the verdicts, errors and golden status.
fn print_outcome(o: &Outcome) {
    let status = if o.pass() { "PASS" } else { "FAIL" };
    println!("{status} {} ({})", o.scenario.name, o.scenario.file.display());
    for m in &o.evaluated.modes {
        if let Some(e) = &m.error {
            println!("  FAIL mode {}: {e}", m.mode);
        }
        for w in &m.warnings {
            println!("  warning: mode {}: {w}", m.mode);
        }
    }
    for w in &o.motion_warnings {
        println!("  warning: motion: {w}");
    }
    for v in &o.evaluated.verdicts {
        println!("  {}", v.line());
    }
    let name = &o.scenario.name;
    let review = |what: &str| {
        let pending = if is_ci() { String::new() } else { format!(" (this run is in {}.new)", golden_rel(name)) };
        println!(
            "  FAIL golden {} {what}; review it with `cargo insta review`{pending}, or accept it with `cargo xtask bless {name}`",
            golden_rel(name)
        )
    };
    match &o.golden {
        Status::Match => println!("  PASS golden {} (within relative {:e})", golden_rel(name), golden::RTOL),
        Status::Skipped(why) => println!("  SKIP golden {}: {why}", golden_rel(name)),
        Status::Missing => {
            println!("  FAIL golden {} is missing: review the run, then `cargo xtask bless {name}`", golden_rel(name))
        }
        Status::Unreadable(e) => review(&format!("cannot be read ({e})")),
        Status::Drift(d) => {
            review(&format!("drifted: {} difference(s) beyond the tolerance", d.len()));
            for x in d.iter().take(SHOWN_DIFFERENCES) {
                println!("    {}", x.line());
            }
            if d.len() > SHOWN_DIFFERENCES {
                println!("    ... and {} more", d.len() - SHOWN_DIFFERENCES);
            }
        }
    }
}

fn golden_rel(name: &str) -> String {
    format!("golden/{name}.snap")
}

/// A drifted or missing golden leaves this run's golden in `golden/<name>.snap.new`
/// (and `golden/traces/<name>.snap.new`) for `cargo insta review`: not in CI,
/// where goldens are only checked, unless `allow_in_ci`; a matching one removes
/// stale pending files.
fn record_pending(golden_dir: &Path, o: &Outcome, allow_in_ci: bool) {
    let r = match &o.golden {
        Status::Match => golden::remove_pending(golden_dir, &o.scenario.name),
        Status::Skipped(_) => Ok(()),
        _ if !is_ci() || allow_in_ci => golden::write_pending(golden_dir, &golden::to_write(golden_dir, &o.snapshot)),
        _ => Ok(()),
    };
    if let Err(e) = r {
        println!("  warning: {}.new: {e}", golden_rel(&o.scenario.name));
    }
}

/// What a verify-like run does besides running.
#[derive(Clone, Debug, Default)]
pub struct Job {
    pub shard: Option<(usize, usize)>,
    /// Also print and write the golden changes against the goldens at this git revision.
    pub against: Option<String>,
    /// Write pending `.snap.new` files even in CI.
    pub write_pending: bool,
    /// Write the goldens (bless), refusing cases with failing verdicts unless `allow_failing`.
    pub bless: bool,
    pub allow_failing: bool,
}

/// verify (and, with `job.bless`, bless).
pub fn verify(c: &Common, job: &Job) -> ExitCode {
    let root = crate::workspace_root();
    let sets = match parse_sets(&c.sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if let Err(code) = check_job(job, &sets, &root) {
        return code;
    }
    let bad_input = stale_inputs();
    let Selection { all, selected, claims } = match select(c, job, &sets, &root) {
        Ok(s) => s,
        Err(code) => return code,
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
    let cases_total = all.iter().filter(|s| c.filter.as_deref().is_none_or(|f| s.name.contains(f))).count();
    if selected.is_empty() {
        eprintln!("error: no scenario matches{}", c.filter.as_ref().map(|f| format!(" `{f}`")).unwrap_or_default());
        return ExitCode::from(2);
    }
    let out = out_dir(&c.out);
    let _lock = match lock(&out) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let goldens =
        if sets.is_empty() { Goldens::Check(&golden_dir) } else { Goldens::Skip("--set changes the committed spec") };
    print_model_warnings(&selected);
    println!("running {} scenario(s) × modes ...", selected.len());
    let outcomes = run_with_progress(selected, c.jobs, c.quiet, &c.limits, goldens, c.log_rate);
    let rev = crate::git::revision(&root);
    let (reports, refused) = record_outcomes(c, job, &outcomes, &golden_dir, &out, &rev);
    let shard = job.shard.map(|(k, n)| Shard { k, n });
    let mut results = Results::sharded(rev, reports, shard, cases_total);
    results.evaluate_claims(&claims);
    write_results(job, &results, &outcomes, &out, &root);
    if job.bless {
        return bless_exit(refused);
    }
    let failed = outcomes.iter().filter(|o| !o.pass()).count();
    let too_big = print_size(c, job, &out, &results);
    let claims_failed = results.claims.iter().filter(|c| c.fails()).count();
    println!(
        "{} passed, {failed} failed; claims: {claims_failed} changed or failing of {}",
        outcomes.len() - failed,
        results.claims.len()
    );
    if bad_input {
        ExitCode::from(2)
    } else if failed > 0 || !orphans.is_empty() || claims_failed > 0 || too_big {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// What a job may not do: bless in CI or with --set; compare against a revision that is not one.
fn check_job(job: &Job, sets: &[Set], root: &Path) -> Result<(), ExitCode> {
    if job.bless && is_ci() {
        eprintln!("error: CI is set: goldens are never written in CI (run `cargo xtask bless` locally)");
        return Err(ExitCode::from(2));
    }
    if job.bless && !sets.is_empty() {
        eprintln!("error: bless takes no --set: a golden holds the committed spec's numbers");
        return Err(ExitCode::from(2));
    }
    if let Some(rev) = &job.against {
        if let Err(e) = crate::git::verify_revision(root, rev) {
            eprintln!("error: --against {rev}: {e}");
            return Err(ExitCode::from(2));
        }
    }
    Ok(())
}

/// The models' warnings (what their loader repaired or ignored), once each.
fn print_model_warnings(scenarios: &[rns_harness::validate::Scenario]) {
    for w in pipeline::model_warnings(scenarios, &crate::workspace_root()) {
        println!("warning: {w}");
    }
}

/// Whether a generated file is stale or missing (each printed as a FAIL).
fn stale_inputs() -> bool {
    match stale_generated() {
        Ok(stale) => {
            for p in &stale {
                println!("FAIL {} is stale or missing: run `cargo xtask schema`", p.display());
            }
            !stale.is_empty()
        }
        Err(e) => {
            println!("FAIL {e}");
            true
        }
    }
}

/// Every scenario, the selected ones (with the metrics the claims read), and the claims.
struct Selection {
    all: Vec<rns_harness::validate::Scenario>,
    selected: Vec<rns_harness::validate::Scenario>,
    claims: Vec<rns_harness::claims::Claims>,
}

/// Load every spec and the claims, and select this job's scenarios.
fn select(c: &Common, job: &Job, sets: &[Set], root: &Path) -> Result<Selection, ExitCode> {
    let files = pipeline::discover(&root.join("specs")).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })?;
    let reg = registry();
    let confine = c.limits.confine_to();
    let opts = c.limits.load_options(&reg, &confine);
    let loaded = pipeline::load_selected(&files, sets, &opts, c.filter.as_deref(), job.shard).map_err(|e| {
        eprintln!("{e}");
        ExitCode::from(2)
    })?;
    let mut all = loaded.all;
    let claims = pipeline::load_claims(&claims_dir(), &mut all).map_err(|errs| {
        for e in errs {
            eprintln!("error: {e}");
        }
        ExitCode::from(2)
    })?;
    let mut selected = loaded.selected;
    pipeline::attach_claim_metrics(&claims, &mut selected);
    Ok(Selection { all, selected, claims })
}

/// Per outcome: bless it, or print it and leave a pending golden; write its
/// outputs. Returns the reports and how many goldens bless refused.
fn record_outcomes(
    c: &Common,
    job: &Job,
    outcomes: &[Outcome],
    golden_dir: &Path,
    out: &Path,
    rev: &str,
) -> (Vec<rns_harness::report::ScenarioReport>, usize) {
    let root = crate::workspace_root();
    let mut reports = Vec::new();
    let mut refused = 0;
    for o in outcomes {
        if job.bless {
            refused += usize::from(!bless_one(golden_dir, o, job.allow_failing));
        } else {
            print_outcome(o);
            record_pending(golden_dir, o, job.write_pending);
        }
        let (_, errs) = pipeline::write_scenario_outputs(o, out, rev, &c.log_rate);
        for e in errs {
            println!("  warning: {e}");
        }
        reports.push(o.report(&root));
    }
    (reports, refused)
}

/// The claims' lines, the reports (printed and in the step summary unless
/// blessing) and the golden diff against `--against`.
fn write_results(job: &Job, results: &Results, outcomes: &[Outcome], out: &Path, root: &Path) {
    if !job.bless {
        for c in &results.claims {
            println!("{}", c.line());
        }
    }
    match pipeline::write_reports(results, out) {
        Ok(md) => {
            if !job.bless {
                println!("\n{md}");
                crate::git::step_summary(&md);
            }
        }
        Err(e) => println!("warning: reports: {e}"),
    }
    if let Some(against) = &job.against {
        let md = crate::golden_diff::table(root, against, outcomes);
        println!("\n{md}");
        crate::git::step_summary(&md);
        if let Err(e) = rns_harness::output::write_atomic(&out.join("golden-diff.md"), &md) {
            println!("warning: {e}");
        }
    }
}

/// bless's exit: 1 when a golden was refused (its verdicts fail).
fn bless_exit(refused: usize) -> ExitCode {
    if refused > 0 {
        println!(
            "{refused} golden(s) not written: their verdicts fail; fix the scenario, or bless with \
             `--allow-failing` to record a failing result on purpose"
        );
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

/// Print the outputs' size; whether a whole run at the default log rate is over the bound.
fn print_size(c: &Common, job: &Job, out: &Path, results: &Results) -> bool {
    let size = OutputSize::of(out, results);
    println!("outputs in {}: {size}", out.display());
    let whole_run = c.filter.is_none() && job.shard.is_none() && c.log_rate == LogOptions::default();
    let too_big = whole_run && size.total() > OUTPUT_BOUND;
    if too_big {
        println!(
            "FAIL the outputs of a whole verify at the default log rate take {:.1} MB, over the bound of {:.0} MB",
            size.total() as f64 / 1e6,
            OUTPUT_BOUND as f64 / 1e6
        );
    }
    too_big
}

/// The bound on what a whole `cargo xtask verify` writes at the default log
/// rate (issue 13: a verify once wrote 374 MB; CI uploads all of it).
const OUTPUT_BOUND: u64 = 60_000_000;

/// Bytes this run wrote, by kind (files of other runs in the folder left out).
struct OutputSize {
    logs: u64,
    figures: u64,
    page: u64,
    reports: u64,
}

impl OutputSize {
    fn of(out: &Path, results: &Results) -> OutputSize {
        let len = |name: &str| std::fs::metadata(out.join(name)).map(|m| m.len()).unwrap_or(0);
        let names = results.scenarios.iter().map(|s| s.name.clone());
        let sweeps = rns_harness::report::sweeps(results).into_iter().map(|s| s.name);
        OutputSize {
            logs: results.scenarios.iter().map(|s| len(&format!("{}.mcap", s.name))).sum(),
            figures: names.chain(sweeps).map(|n| len(&format!("{n}.svg"))).sum(),
            page: len("index.html"),
            reports: ["matrix.md", "results.json", "junit.xml", "golden-diff.md"].iter().map(|n| len(n)).sum(),
        }
    }

    fn total(&self) -> u64 {
        self.logs + self.figures + self.page + self.reports
    }
}

impl std::fmt::Display for OutputSize {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mb = |b: u64| b as f64 / 1e6;
        write!(
            f,
            "{:.1} MB (MCAP logs {:.1}, figures {:.1}, index.html {:.1}, matrix, results and junit {:.1})",
            mb(self.total()),
            mb(self.logs),
            mb(self.figures),
            mb(self.page),
            mb(self.reports)
        )
    }
}

/// Bless one case; false when refused (failing verdicts without `allow_failing`).
fn bless_one(golden_dir: &Path, o: &Outcome, allow_failing: bool) -> bool {
    let name = &o.scenario.name;
    let failing: Vec<String> = o
        .evaluated
        .modes
        .iter()
        .filter_map(|m| m.error.as_ref().map(|e| format!("mode {}: {e}", m.mode)))
        .chain(o.evaluated.verdicts.iter().filter(|v| v.fails()).map(|v| v.line()))
        .collect();
    if !failing.is_empty() && !allow_failing {
        println!("REFUSED {}: its verdicts fail (bless with --allow-failing to record them):", golden_rel(name));
        for f in failing {
            println!("  {f}");
        }
        return false;
    }
    if o.golden == Status::Match {
        return true;
    }
    match golden::bless(golden_dir, &golden::to_write(golden_dir, &o.snapshot)) {
        Ok(()) => {
            println!("blessed {}{}", golden_rel(name), if failing.is_empty() { "" } else { " (with failing verdicts)" })
        }
        Err(e) => println!("FAIL writing {}: {e}", golden_rel(name)),
    }
    true
}

#[derive(clap::Args)]
pub struct RunArgs {
    /// A spec file.
    pub spec: PathBuf,
    /// Run only these modes (repeatable; default: the spec's). Criteria that
    /// compare with a mode left out are reported as not evaluated.
    #[arg(long = "mode")]
    pub modes: Vec<String>,
    /// Override a spec field (repeatable); the golden is then not checked.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Output folder (default `target/rns/run/<scenario>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// MCAP rate of the joints and diagnostics channels: Hz, or `full`.
    #[arg(long, value_name = "HZ|full", value_parser = LogOptions::parse_rate, default_value = "25")]
    pub log_rate: LogOptions,
    /// Do not compare with the golden.
    #[arg(long)]
    pub no_golden: bool,
    #[command(flatten)]
    pub limits: Limits,
}

/// Load a spec for `run`, restricted to `modes` (each a registered law; one the
/// spec does not run is validated with its parameters as if listed).
fn load_for_run(a: &RunArgs, sets: &[Set]) -> Result<Vec<rns_harness::validate::Scenario>, ExitCode> {
    let reg = registry();
    for m in &a.modes {
        if reg.get(m).is_none() {
            let names: Vec<&str> = reg.names().collect();
            eprintln!("error: --mode `{m}`: unknown mode; expected one of {}", names.join(", "));
            return Err(ExitCode::from(2));
        }
    }
    let confine = a.limits.confine_to();
    let opts = a.limits.load_options(&reg, &confine);
    let load = |sets: &[Set]| {
        rns_harness::validate::load_with_options(&a.spec, sets, &opts).map_err(|e| {
            eprintln!("{e}");
            ExitCode::from(2)
        })
    };
    let mut scenarios = load(sets)?;
    if a.modes.is_empty() {
        return Ok(scenarios);
    }
    let listed = scenarios.first().map(|s| s.modes.clone()).unwrap_or_default();
    if a.modes.iter().any(|m| !listed.contains(m)) {
        let mut all = listed.clone();
        all.extend(a.modes.iter().filter(|m| !listed.contains(m)).cloned());
        let mut with = sets.to_vec();
        with.push(Set {
            path: "controller.modes".into(),
            value: toml::Value::Array(all.into_iter().map(toml::Value::String).collect()),
        });
        scenarios = load(&with)?;
    }
    for sc in &mut scenarios {
        sc.modes = a.modes.clone();
    }
    Ok(scenarios)
}

/// One spec, verbose: every verdict, every metric, where its outputs are.
/// Exit codes as verify's: 1 when a criterion, a mode or the golden fails.
pub fn run(a: RunArgs) -> ExitCode {
    let sets = match parse_sets(&a.sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let mut scenarios = match load_for_run(&a, &sets) {
        Ok(s) => s,
        Err(code) => return code,
    };
    // The metrics the claims read are in the goldens too: without them a run
    // of a spec the claims read would report its golden as drifted. The claims
    // themselves are verify's to check; here an unreadable claims folder only warns.
    match rns_harness::claims::load_dir(&claims_dir()) {
        Ok(claims) => pipeline::attach_claim_metrics(&claims, &mut scenarios),
        Err(e) => println!("warning: claims not read ({e}): the metrics they read are left out"),
    }
    print_model_warnings(&scenarios);
    let root = crate::workspace_root();
    let golden_dir = root.join("golden");
    let subset = scenarios.first().is_some_and(|s| s.modes != s.spec.controller.modes);
    let goldens = if a.no_golden {
        Goldens::Skip("--no-golden")
    } else if !sets.is_empty() {
        Goldens::Skip("--set changes the committed spec")
    } else if subset {
        Goldens::Skip("--mode runs a subset of the spec's modes")
    } else {
        Goldens::Check(&golden_dir)
    };
    let spec_name = scenarios.first().map(|s| s.name.split('@').next().unwrap_or("").to_string()).unwrap_or_default();
    let out = a.out.clone().unwrap_or_else(|| root.join("target").join("rns").join("run").join(&spec_name));
    let _lock = match lock(&out) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let outcomes = run_with_progress(scenarios, a.jobs, false, &a.limits, goldens, a.log_rate);
    let rev = crate::git::revision(&root);
    let mut reports = Vec::new();
    for o in &outcomes {
        print_outcome(o);
        record_pending(&golden_dir, o, false);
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
        reports.push(o.report(&root));
    }
    let results = Results::new(rev, reports);
    match pipeline::write_reports(&results, &out) {
        Ok(md) => println!("\n{md}\noutputs in {}", out.display()),
        Err(e) => println!("warning: reports: {e}"),
    }
    if let Some(mb) = peak_memory_mb() {
        println!("peak memory: {mb:.1} MB (resident, the whole command)");
    }
    if outcomes.iter().all(|o| o.pass()) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

#[derive(clap::Args)]
pub struct BlessArgs {
    #[command(flatten)]
    pub common: Common,
    /// Also write goldens whose verdicts fail (recording a failing result on purpose).
    #[arg(long)]
    pub allow_failing: bool,
}

pub fn bless(a: BlessArgs) -> ExitCode {
    verify(&a.common, &Job { bless: true, allow_failing: a.allow_failing, ..Job::default() })
}

#[derive(clap::Args)]
pub struct NewArgs {
    /// Scenario name (`[a-z0-9_-]+`); writes specs/NAME.toml.
    pub name: String,
    /// Robot variant: a name under models/ or a path to a variant file
    /// (relative to the working directory); its groups, poses, joints and
    /// base fill the spec in.
    #[arg(long, default_value = "planar2")]
    pub robot: String,
}

/// The spec's `robot` field for `--robot` (a name stays a name; a path,
/// read from the working directory, becomes relative to specs/ inside the
/// repository, absolute outside it) and the variant file it resolves to.
fn robot_field(robot: &str, specs: &Path) -> (String, PathBuf) {
    if rns_harness::robots::is_name(robot) {
        return (robot.to_string(), rns_harness::robots::resolve(specs, robot));
    }
    let p = Path::new(robot);
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let root = crate::workspace_root();
    let field = match abs.strip_prefix(&root) {
        Ok(inside) => format!("../{}", inside.display()),
        Err(_) => abs.display().to_string(),
    };
    (field, abs)
}

pub fn new(a: NewArgs) -> ExitCode {
    if !rns_harness::validate::is_valid_name(&a.name) {
        eprintln!("error: scenario name `{}`: use lowercase letters, digits, `-` and `_`", a.name);
        return ExitCode::from(2);
    }
    let specs = crate::workspace_root().join("specs");
    let path = specs.join(format!("{}.toml", a.name));
    if path.exists() {
        eprintln!("error: {} exists", path.display());
        return ExitCode::from(2);
    }
    let (robot, file) = robot_field(&a.robot, &specs);
    if !file.is_file() {
        let known = rns_harness::robots::known(&specs);
        eprintln!(
            "error: --robot {}: no variant file {}; expected a name under models/ ({}) or a path to a variant .toml",
            a.robot,
            file.display(),
            known.join(", ")
        );
        return ExitCode::from(2);
    }
    let model = match rns_controller::Model::load(&file) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: --robot {}: {}: {e}", a.robot, file.display());
            return ExitCode::from(2);
        }
    };
    let shown = pipeline::display_path(&file, &crate::workspace_root());
    let text = match rns_harness::scaffold::scaffold(&a.name, &robot, &shown, &model) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: --robot {}: {e}", a.robot);
            return ExitCode::from(2);
        }
    };
    if let Err(e) = std::fs::write(&path, text) {
        eprintln!("error: {}: {e}", path.display());
        return ExitCode::from(2);
    }
    match rns_harness::validate::load(&path, &[]) {
        Ok(_) => println!(
            "wrote {} (valid); edit it, then `cargo xtask run {}`; once its numbers are right, \
             `cargo xtask bless {}` records its golden (until then the run reports it missing)",
            path.display(),
            path.display(),
            a.name
        ),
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
        match rns_harness::output::write_atomic(&path, text) {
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
            Ok(r) => parts.push((d.display().to_string(), r)),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let sources: Vec<(PathBuf, Vec<String>)> = a
        .dirs
        .iter()
        .zip(&parts)
        .map(|(d, (_, r))| (d.clone(), r.scenarios.iter().map(|s| s.name.clone()).collect()))
        .collect();
    let mut merged = match Results::merge(parts) {
        Ok(m) => m,
        Err(errs) => {
            for e in errs {
                eprintln!("error: merge: {e}");
            }
            return ExitCode::from(1);
        }
    };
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
    let _lock = match lock(&out) {
        Ok(l) => l,
        Err(code) => return code,
    };
    for (dir, names) in &sources {
        if let Err(e) = gather(dir, names, &out) {
            eprintln!("error: merge: {e}");
            return ExitCode::from(2);
        }
    }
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

/// Bring each merged scenario's figure and log from its shard's folder into
/// `out` (a hard link where the file system allows, else a copy), so that the
/// merged report page inlines and links them like a single run's.
fn gather(dir: &Path, names: &[String], out: &Path) -> Result<(), String> {
    let same = |a: &Path, b: &Path| a.canonicalize().ok().is_some_and(|a| b.canonicalize().ok() == Some(a));
    if same(dir, out) {
        return Ok(());
    }
    for name in names {
        for ext in ["svg", "mcap"] {
            let (from, to) = (dir.join(format!("{name}.{ext}")), out.join(format!("{name}.{ext}")));
            match std::fs::remove_file(&to) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(format!("{}: {e}", to.display())),
                _ => {}
            }
            if !from.is_file() {
                continue;
            }
            if std::fs::hard_link(&from, &to).is_err() {
                std::fs::copy(&from, &to).map_err(|e| format!("{} → {}: {e}", from.display(), to.display()))?;
            }
        }
    }
    Ok(())
}
