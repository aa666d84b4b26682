//! `cargo xtask report [--check]`: docs/paper-reproduction.md from the
//! results of a full `cargo xtask verify` (target/rns/results.json), so that
//! the report's numbers cannot drift from the runs.
//!
//! Every table is generated: the phase windows, the numbers of every mode in
//! the three sets, every claim with its verdict (the paper's, the decisive
//! experiments', the base sensitivity's) and the beyond-the-paper modes.
//! Hand-written analysis lives between `<!-- hand-written: NAME -->` and
//! `<!-- end hand-written -->` and is kept from the committed document; it
//! cites the claims that support each "why". The figures are copied from
//! target/rns into docs/figures.
//!
//! `--check` regenerates the document in memory and compares it with the
//! committed one, numbers with a tolerance: two numbers agree when they
//! differ by at most a unit in the last printed digit or 1e-6 relative (the
//! goldens' tolerance), so a last-bit difference cannot flip the check, and
//! a real change of a number (or any change of text) fails it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rns_harness::claims::ClaimReport;
use rns_harness::fmt::sig4;
use rns_harness::report::{Results, ScenarioReport};

#[derive(clap::Args)]
pub struct Args {
    /// Only check that docs/paper-reproduction.md is current (exit 1 if not).
    #[arg(long)]
    check: bool,
    /// The results to report (default target/rns/results.json).
    #[arg(long)]
    results: Option<PathBuf>,
}

impl Args {
    /// `--check` against the default results.
    pub fn check() -> Args {
        Args { check: true, results: None }
    }
}

type Render = fn(&Results, &BTreeMap<String, String>, &str) -> Result<String, String>;

/// The generated documents and how each is rendered.
const DOCS: [(&str, Render); 2] =
    [("docs/paper-reproduction.md", render), ("docs/reactionless-return.md", render_return)];

pub fn run(a: Args) -> ExitCode {
    let root = crate::workspace_root();
    let results_path = a.results.unwrap_or_else(|| root.join("target/rns/results.json"));
    let results = match rns_harness::report::read_results(&results_path) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}\n  run `cargo xtask verify` (all scenarios) first");
            return ExitCode::from(2);
        }
    };
    let claim_files = claim_files(&root);
    let mut stale = false;
    for (doc, render) in DOCS {
        let doc_path = root.join(doc);
        let old = std::fs::read_to_string(&doc_path).unwrap_or_default();
        let text = match render(&results, &claim_files, &old) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: {doc}: {e}");
                return ExitCode::from(2);
            }
        };
        if a.check {
            match compare(&old, &text) {
                Ok(()) => println!("current: {doc}"),
                Err(diff) => {
                    println!(
                        "stale: {doc}: {diff}\n  regenerate it with `cargo xtask report` after `cargo xtask verify`"
                    );
                    stale = true;
                }
            }
            continue;
        }
        if let Err(e) = rns_harness::output::write_atomic(&doc_path, &text) {
            eprintln!("error: {}: {e}", doc_path.display());
            return ExitCode::from(2);
        }
        println!("wrote {}", doc_path.display());
    }
    if a.check {
        return if stale { ExitCode::from(1) } else { ExitCode::SUCCESS };
    }
    for (name, svg) in DRAWN.with(|d| d.take()) {
        let to = root.join("docs/figures").join(format!("{name}.svg"));
        match rns_harness::output::write_atomic(&to, &svg) {
            Ok(()) => println!("wrote {}", to.display()),
            Err(e) => println!("warning: {}: {e}", to.display()),
        }
    }
    for f in FIGURES {
        let from = results_path.parent().unwrap_or(Path::new(".")).join(format!("{f}.svg"));
        let to = root.join("docs/figures").join(format!("{f}.svg"));
        match std::fs::copy(&from, &to) {
            Ok(_) => println!("wrote {}", to.display()),
            Err(e) => println!("warning: {}: {e}", from.display()),
        }
    }
    ExitCode::SUCCESS
}

/// The figures the report shows (copied from the verify run).
const FIGURES: [&str; 4] =
    ["paper-set1-left-arm-torso", "paper-set2-left-arm", "paper-set3-left-arm-low-gain", "paper-set1-track"];

/// Which claims file each claim comes from (`paper`, `ablations`, `sensitivity`, ...).
fn claim_files(root: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for c in rns_harness::claims::load_dir(&root.join("specs/claims")).unwrap_or_default() {
        let stem = c.file.file_stem().and_then(|s| s.to_str()).unwrap_or("").to_string();
        for claim in c.claims {
            out.insert(claim.name, stem.clone());
        }
    }
    out
}

/// The hand-written sections of a document, by name.
fn hand_written(doc: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut rest = doc;
    while let Some(a) = rest.find("<!-- hand-written: ") {
        let after = &rest[a + "<!-- hand-written: ".len()..];
        let Some(name_end) = after.find(" -->") else { break };
        let name = after[..name_end].to_string();
        let body_start = name_end + " -->".len();
        let Some(b) = after[body_start..].find("<!-- end hand-written -->") else { break };
        out.insert(name, after[body_start..body_start + b].to_string());
        rest = &after[body_start + b..];
    }
    out
}

struct Doc<'a> {
    out: String,
    kept: BTreeMap<String, String>,
    results: &'a Results,
}

thread_local! {
    /// Figures a render drew itself (name, SVG), written to docs/figures by `run`.
    static DRAWN: std::cell::RefCell<Vec<(String, String)>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl<'a> Doc<'a> {
    /// A generated document: its title and the note on how it is made.
    fn new(results: &'a Results, old: &str, title: &str) -> Doc<'a> {
        let mut d = Doc { out: String::new(), kept: hand_written(old), results };
        d.line(format!("# {title}"));
        d.line("");
        d.line("<!-- Generated by `cargo xtask report` from the results of `cargo xtask verify`; edit only the");
        d.line("     hand-written sections. `cargo xtask report --check` (CI) fails when it is stale. -->");
        d.line("");
        d
    }

    fn line(&mut self, s: impl AsRef<str>) {
        self.out.push_str(s.as_ref());
        self.out.push('\n');
    }
    /// A figure this document draws (written to docs/figures/NAME.svg).
    fn figure(&mut self, name: &str, svg: String) {
        DRAWN.with(|d| d.borrow_mut().push((name.to_string(), svg)));
    }
    fn hand(&mut self, name: &str) {
        let body = self.kept.get(name).cloned().unwrap_or_else(|| "\n(to be written)\n".into());
        self.line(format!("<!-- hand-written: {name} -->{}<!-- end hand-written -->", body));
    }
    fn scenario(&self, name: &str) -> Result<&ScenarioReport, String> {
        self.results
            .scenarios
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| format!("results have no scenario `{name}`: run the full `cargo xtask verify`"))
    }
    fn metric(&self, scenario: &str, mode: &str, metric: &str) -> Option<f64> {
        self.scenario(scenario).ok()?.modes.get(mode)?.metrics.get(metric).copied()
    }

    /// `mode`'s value of `metric` with its cut against `off` of the same
    /// scenario, `v (1 − v/off)`; the bare value for `off` itself.
    fn with_cut(&self, scenario: &str, mode: &str, metric: &str) -> String {
        match (self.metric(scenario, mode, metric), self.metric(scenario, "off", metric)) {
            (Some(v), Some(o)) if mode != "off" && o != 0.0 => format!("{} ({})", sig4(v), sig4(1.0 - v / o)),
            (v, _) => num(v),
        }
    }
}

fn num(x: Option<f64>) -> String {
    x.map(sig4).unwrap_or_else(|| "—".into())
}

const SETS: [(&str, &str, &str); 3] = [
    ("set 1 (left arm + torso)", "paper-set1-left-arm-torso", "paper-set1-settle"),
    ("set 2 (left arm)", "paper-set2-left-arm", "paper-set2-settle"),
    ("set 3 (left arm, Kp / 10)", "paper-set3-left-arm-low-gain", "paper-set3-settle"),
];

/// The whole document.
fn render(results: &Results, files: &BTreeMap<String, String>, old: &str) -> Result<String, String> {
    let mut d = Doc::new(results, old, "Reproducing the Justin study, and going past it");
    d.line(
        "The paper: T. Wimböck, D. Nenchev, A. Albu-Schäffer and G. Hirzinger, *Experimental Study on Dynamic \
         Reactionless Motions with DLR's Humanoid Robot Justin* (Sec. V, Figs. 4 and 5; Sec. VI). Every number \
         below is from the scenario files in `specs/` as run by `cargo xtask verify`; every finding is a claim in \
         `specs/claims/` with the source sentence, the reason for its thresholds (fixed before the run) and the \
         verdict it expects; a verdict that changes fails the run.",
    );
    d.line("");
    d.hand("setup");
    d.line("");
    windows(&mut d)?;
    experiments(&mut d)?;
    claims_section(&mut d, files, "paper", "The paper's claims")?;
    d.hand("analysis");
    d.line("");
    claims_section(&mut d, files, "ablations", "Why: the decisive experiments")?;
    d.hand("why");
    d.line("");
    claims_section(&mut d, files, "sensitivity", "Which findings survive another base")?;
    base_grid(&mut d)?;
    d.hand("sensitivity");
    d.line("");
    beyond(&mut d)?;
    d.hand("beyond");
    d.line("");
    d.line("## Figures");
    d.line("");
    for f in FIGURES {
        d.line(format!("![{f}](figures/{f}.svg)"));
        d.line("");
    }
    Ok(d.out)
}

fn windows(d: &mut Doc) -> Result<(), String> {
    d.line("## Phase windows");
    d.line("");
    d.line("| phase | the paper (Sec. V) | here: the paper's t = 0 at the motion start | the centred reading |");
    d.line("|---|---|---|---|");
    let rows = [
        ("acceleration", "\"the first 0.35 s\"", "[0.10, 0.45) s", "[0.025, 0.375) s"),
        ("deceleration", "\"between 0.35–0.7 s\"", "[0.45, 0.80) s", "[0.375, 0.725) s"),
        ("stabilising (settling)", "\"after 0.7 s\"", "[0.80, end] s", "[0.725, end] s"),
    ];
    for (p, paper, here, alt) in rows {
        d.line(format!("| {p} | {paper} | {here} | {alt} |"));
    }
    d.line("");
    d.line(
        "The motion (right-arm joint 2, +30° in 0.55 s, cubic) runs from 0.1 to 0.65 s. The paper's time axis \
         has no stated origin: the main claims are evaluated under both readings. Phases are half-open, so no \
         sample counts twice; a settled value is a statistic over the last 0.5 s (`settled`).",
    );
    d.line("");
    Ok(())
}

fn experiments(d: &mut Doc) -> Result<(), String> {
    d.line("## The experiments");
    d.line("");
    d.line(
        "Peak |Δτ_roll| (`base_roll_torque_change`, the base force sensors' variation) in Nm, with the cut \
         1 − mode/off; the base pitch peak in the deceleration phase; the driven arm's largest error; the \
         compensating subsystem's largest displacement, and settled (the last 0.5 s of the `-settle` run).",
    );
    d.line("");
    d.line("| set, mode | acceleration | deceleration | settling | pitch, decel. | driven error (rad) | compensating peak (rad) | settled (rad) |");
    d.line("|---|---|---|---|---|---|---|---|");
    for (label, sc, settle) in SETS {
        let modes: Vec<String> = d.scenario(sc)?.modes.keys().cloned().collect();
        let order = ["off", "rns", "rns_feedback"];
        let mut modes_sorted: Vec<&String> = modes.iter().filter(|m| order.contains(&m.as_str())).collect();
        modes_sorted.sort_by_key(|m| order.iter().position(|o| o == m));
        modes_sorted.extend(modes.iter().filter(|m| !order.contains(&m.as_str())));
        for m in modes_sorted {
            let peak = |ph: &str| d.with_cut(sc, m, &format!("base_roll_torque_change.peak_abs.{ph}"));
            let cells = [
                peak("acceleration"),
                peak("deceleration"),
                peak("settling"),
                num(d.metric(sc, m, "base_pitch_torque_change.peak_abs.deceleration")),
                num(d.metric(sc, m, "driven_error_norm.peak_abs.all")),
                num(d.metric(sc, m, "compensating_displacement_norm.peak_abs.all")),
                num(d.metric(settle, m, "compensating_displacement_norm.peak_abs.settled")),
            ];
            d.line(format!("| {label} {m} | {} |", cells.join(" | ")));
        }
    }
    d.line("");
    Ok(())
}

fn claims_section(d: &mut Doc, files: &BTreeMap<String, String>, file: &str, title: &str) -> Result<(), String> {
    claims_table(d, files, file, title, |_| true)
}

/// The claims of specs/claims/`file`.toml whose name passes `pick`.
fn claims_table(
    d: &mut Doc,
    files: &BTreeMap<String, String>,
    file: &str,
    title: &str,
    pick: impl Fn(&str) -> bool,
) -> Result<(), String> {
    d.line(format!("## {title}"));
    d.line("");
    d.line("| claim | source | reading | verdict | tests (value, bound) |");
    d.line("|---|---|---|---|---|");
    let claims: Vec<&ClaimReport> = d
        .results
        .claims
        .iter()
        .filter(|c| files.get(&c.name).map(String::as_str) == Some(file) && pick(&c.name))
        .collect();
    if claims.is_empty() {
        return Err(format!("results have no claims of specs/claims/{file}.toml: run the full `cargo xtask verify`"));
    }
    for c in claims {
        let verdict = match (c.verdict, c.status.as_str()) {
            (Some(v), "ok") => format!("**{}**", v.as_str().replace('_', " ")),
            (Some(v), _) => format!(
                "**{}** (expected {})",
                v.as_str().replace('_', " "),
                c.expected.map(|e| e.as_str()).unwrap_or("-")
            ),
            (None, s) => s.replace('_', " "),
        };
        let tests: Vec<String> = c
            .tests
            .iter()
            .map(|t| format!("{} {}: {} ({})", if t.holds { "✔" } else { "✘" }, t.label, num(t.value), t.bound))
            .collect();
        let source = c.source.replace('|', "\\|");
        d.line(format!(
            "| `{}` | {} | {} | {verdict} | {} |",
            c.name,
            source,
            c.reading.as_deref().unwrap_or(""),
            tests.join("<br>")
        ));
    }
    d.line("");
    Ok(())
}

/// The set-2 base grid, case by case: the main cuts.
fn base_grid(d: &mut Doc) -> Result<(), String> {
    let cases: Vec<&ScenarioReport> =
        d.results.scenarios.iter().filter(|s| s.name.starts_with("ablation-set2-base@")).collect();
    if cases.is_empty() {
        return Err("results have no case of ablation-set2-base".into());
    }
    d.line("Set 2 on every base of the grid: the rns cut of the peak |Δτ_roll| per phase.");
    d.line("");
    d.line("| pivot (m) | frequency (Hz) | ζ | acceleration | deceleration | settling |");
    d.line("|---|---|---|---|---|---|");
    let param = |s: &ScenarioReport, key: &str| -> String {
        s.overrides
            .iter()
            .find_map(|o| o.split_once('=').filter(|(k, _)| k.contains(key)).map(|(_, v)| v.to_string()))
            .unwrap_or_default()
    };
    for s in cases {
        let cut = |ph: &str| {
            let m = format!("base_roll_torque_change.peak_abs.{ph}");
            match (d.metric(&s.name, "rns", &m), d.metric(&s.name, "off", &m)) {
                (Some(v), Some(o)) if o != 0.0 => sig4(1.0 - v / o),
                _ => "—".into(),
            }
        };
        d.line(format!(
            "| {} | {} | {} | {} | {} | {} |",
            param(s, "base_pivot"),
            param(s, "frequency_hz"),
            param(s, "damping_ratio"),
            cut("acceleration"),
            cut("deceleration"),
            cut("settling")
        ));
    }
    d.line("");
    Ok(())
}

fn beyond(d: &mut Doc) -> Result<(), String> {
    d.line("## Beyond the paper");
    d.line("");
    d.line("Set 1, peak |Δτ_roll| per phase (cut against off) and the compensating subsystem at the end:");
    d.line("");
    d.line("| scenario, mode | acceleration | deceleration | settling | compensating at the end (rad) |");
    d.line("|---|---|---|---|---|");
    for (sc, m) in [
        ("paper-set1-left-arm-torso", "rns"),
        ("paper-set1-left-arm-torso", "rns_feedback"),
        ("paper-set1-track", "rns"),
    ] {
        let peak = |ph: &str| d.with_cut(sc, m, &format!("base_roll_torque_change.peak_abs.{ph}"));
        let end = num(d.metric(sc, m, "compensating_displacement_norm.final.all"));
        d.line(format!(
            "| `{sc}` {m} | {} | {} | {} | {end} |",
            peak("acceleration"),
            peak("deceleration"),
            peak("settling")
        ));
    }
    d.line("");
    Ok(())
}

/// The two sets of issue 11 and their candidate sweeps.
const RETURN_SETS: [(&str, &str, &str); 2] = [
    ("set 1 (left arm + torso)", "beyond-return-set1", "beyond-return-candidates-set1@"),
    ("set 2 (left arm)", "beyond-return-set2", "beyond-return-candidates-set2@"),
];

/// The target's thresholds (issue 11), as the specs and claims state them.
const CUT_TARGET: f64 = 0.95;
const SETTLED_TARGET: f64 = 0.05;
const DRIVEN_TARGET: f64 = 0.005;

/// One row of the issue-11 tables: the dynamic-roll cut per phase, the worst
/// phase's pitch against off, settled displacement, driven error, saturation;
/// each against its target (✔/✘).
fn return_row(d: &Doc, sc: &str, m: &str) -> String {
    return_row_against(d, sc, m, sc)
}

/// [`return_row`] with off taken from the scenario `off_sc` (the same run of
/// off, for a spec that runs the mode alone).
/// A table of [`return_row`]s: (first column, scenario, mode) per row.
fn return_table(d: &mut Doc, first: &str, rows: Vec<(String, String, String)>) {
    d.line(format!("| {first} {RETURN_HEADER}"));
    d.line(RETURN_RULE);
    for (label, sc, m) in rows {
        let row = return_row(d, &sc, &m);
        d.line(format!("| {label} | {row} |"));
    }
}

fn return_row_against(d: &Doc, sc: &str, m: &str, off_sc: &str) -> String {
    let phases = ["acceleration", "deceleration", "settling"];
    let mark = |ok: bool| if ok { "✔" } else { "✘" };
    let mut cells = Vec::new();
    for ph in phases {
        let k = format!("base_roll_dynamic_torque.peak_abs.{ph}");
        cells.push(match (d.metric(sc, m, &k), d.metric(off_sc, "off", &k)) {
            (Some(v), Some(o)) if m != "off" && o != 0.0 => {
                let cut = 1.0 - v / o;
                format!("{} ({} {})", sig4(v), sig4(cut), mark(cut >= CUT_TARGET))
            }
            (v, _) => num(v),
        });
    }
    let pitch = phases
        .iter()
        .map(|ph| {
            let k = format!("base_pitch_dynamic_torque.peak_abs.{ph}");
            match (d.metric(sc, m, &k), d.metric(off_sc, "off", &k)) {
                (Some(v), Some(o)) if o != 0.0 => Some(v / o),
                _ => None,
            }
        })
        .try_fold(f64::NEG_INFINITY, |a, x| x.map(|x| a.max(x)));
    cells.push(match pitch {
        Some(p) if m != "off" => format!("{} {}", sig4(p), mark(p <= 1.0)),
        p => num(p),
    });
    let settled = d.metric(sc, m, "compensating_displacement_norm.peak_abs.settled");
    cells.push(match settled {
        Some(v) => format!("{} {}", sig4(v), mark(v <= SETTLED_TARGET)),
        None => num(None),
    });
    let driven = d.metric(sc, m, "driven_error_norm.peak_abs.all");
    cells.push(match driven {
        Some(v) => format!("{} {}", sig4(v), mark(v <= DRIVEN_TARGET)),
        None => num(None),
    });
    cells.push(num(d.metric(sc, m, "saturated.max.all")));
    cells.join(" | ")
}

const RETURN_HEADER: &str = "| acceleration | deceleration | settling | pitch / off, worst phase | settled (rad) | driven error (rad) | saturated |";
const RETURN_RULE: &str = "|---|---|---|---|---|---|---|---|";

/// docs/reactionless-return.md: issue 11's target, the candidates, the
/// feedback fix and the free-floating case, every number from the run.
fn render_return(results: &Results, files: &BTreeMap<String, String>, old: &str) -> Result<String, String> {
    let mut d = Doc::new(
        results,
        old,
        "Past the paper: remove the dynamic base reaction and bring the compensating subsystem home",
    );
    d.hand("law");
    d.line("");
    return_target(&mut d)?;
    return_candidates(&mut d)?;
    return_braking(&mut d)?;
    return_stays_home(&mut d)?;
    return_set3_limits(&mut d)?;
    front(&mut d)?;
    return_ets7(&mut d)?;
    claims_table(&mut d, files, "beyond", "The claims (specs/claims/beyond.toml)", |n| {
        n.starts_with("return-") || n.starts_with("feedback-")
    })?;
    d.hand("findings");
    d.line("");
    Ok(d.out)
}

/// reactionless-return.md: issue 11's target, per set and mode.
fn return_target(d: &mut Doc) -> Result<(), String> {
    d.line("## The target, measured");
    d.line("");
    d.line(format!(
        "Peak |`base_roll_dynamic_torque`| in Nm per paper phase, with the cut 1 − mode/off (target ≥ {CUT_TARGET}); \
         the worst phase's peak |`base_pitch_dynamic_torque`| over off's (target ≤ 1); \
         `compensating_displacement_norm` peak over the last 0.5 s of the 3.0 s run (target ≤ {SETTLED_TARGET} rad); \
         `driven_error_norm` peak (target ≤ {DRIVEN_TARGET} rad); saturated joints (target 0). ✔/✘: the target met or not."
    ));
    d.line("");
    let mut rows = Vec::new();
    for (label, sc, _) in RETURN_SETS {
        let modes: Vec<String> = d.scenario(sc)?.modes.keys().cloned().collect();
        for m in ["off", "rns", "rns_feedback", "rns_return"].iter().filter(|m| modes.iter().any(|x| x == *m)) {
            rows.push((format!("{label} {m}"), sc.to_string(), m.to_string()));
        }
    }
    return_table(d, "set, mode", rows);
    d.line("");
    Ok(())
}

/// reactionless-return.md: the candidates (range returns × weightings).
fn return_candidates(d: &mut Doc) -> Result<(), String> {
    d.line("## The candidates");
    d.line("");
    d.line(
        "rns_return with each range return (`off`: the null-space return alone; `after_motion`; `throughout`) and \
         each weighting of its own H_bc⁺ (W = I, or W = H_cc: the dynamically consistent projector), same budget \
         and gains (`beyond-return-candidates-set1/2`, one sweep case each).",
    );
    d.line("");
    let mut rows = Vec::new();
    for (label, _, prefix) in RETURN_SETS {
        for (case, sc) in cases(d, prefix)? {
            let case = case.replace("pinv_weights=", "W = ").replace(",range_return=", ", ");
            rows.push((format!("{label}, {case}"), sc, "rns_return".to_string()));
        }
    }
    return_table(d, "set, W, range return", rows);
    d.line("");
    Ok(())
}

/// reactionless-return.md: rns_feedback's range damping, before and after the fix.
fn return_braking(d: &mut Doc) -> Result<(), String> {
    d.line("## The braking of rns_feedback");
    d.line("");
    d.line("Set 1, rns_feedback with its range-space damping on the raw compensating velocity (before) and on the coupling momentum (the fix), `beyond-return-feedback-damping`.");
    d.line("");
    let mut rows = Vec::new();
    for damping in ["velocity", "momentum"] {
        let sc = format!("beyond-return-feedback-damping@range_damping={damping}");
        d.scenario(&sc)?;
        rows.push((damping.to_string(), sc, "rns_feedback".to_string()));
    }
    return_table(d, "damping", rows);
    d.line("");
    Ok(())
}

/// reactionless-return.md: set 1 run to 5 s, with and without the range-space PD.
fn return_stays_home(d: &mut Doc) -> Result<(), String> {
    d.line("## Does it stay home?");
    d.line("");
    d.line(
        "Set 1 run to 5.0 s (`beyond-return-set1-long`): rns_return with its tracking PD routed through the \
         Reaction Null Space, without (ω_f = 0) and with (ω_f = 1 rad/s, the default) the routing's range-space \
         PD on the tracking error; settled = the last 0.5 s of the 5.0 s run.",
    );
    d.line("");
    let rows = cases(d, "beyond-return-set1-long@feedback_range_omega=")?;
    return_table(d, "feedback_range_omega", rows.into_iter().map(|(c, sc)| (c, sc, "rns_return".into())).collect());
    d.line("");
    Ok(())
}

/// reactionless-return.md: set 3 under the effort limits.
fn return_set3_limits(d: &mut Doc) -> Result<(), String> {
    d.line("## Set 3 under the effort limits");
    d.line("");
    d.line(
        "Set 3 (left arm, Kp / 10) run to 15 s under the URDF effort limits, rns_return with the law's defaults: \
         without the routing's range-space PD (`beyond-return-set3-limits`, ω_f = 0, the first version) and with it \
         (`paper-set3-settle`, ω_f = 1 rad/s). The cut's settling phase is [0.80, 15] s, settled = the last 0.5 s; \
         the last column is the largest tracking error of the compensating subsystem against its reference, \
         `compensating_error_norm` (rad). beyond-return-set3-limits runs rns_return alone: its cuts are against \
         paper-set3-settle's off (the same run of off).",
    );
    d.line("");
    d.line(format!("| feedback_range_omega {RETURN_HEADER} tracking error (rad) |"));
    d.line(format!("{RETURN_RULE}---|"));
    for (case, sc) in [("0", "beyond-return-set3-limits"), ("1 (default)", "paper-set3-settle")] {
        d.scenario(sc)?;
        let row = return_row_against(d, sc, "rns_return", "paper-set3-settle");
        let err = num(d.metric(sc, "rns_return", "compensating_error_norm.peak_abs.all"));
        d.line(format!("| {case} | {row} | {err} |"));
    }
    d.line("");
    Ok(())
}

/// reactionless-return.md: ETS-VII, free-floating and redundant.
fn return_ets7(d: &mut Doc) -> Result<(), String> {
    d.line("## Free-floating, redundant: ETS-VII");
    d.line("");
    d.line(
        "`beyond-return-ets7`: joints 1–4 compensate the three attitude rows (one redundant direction), the wrist \
         is driven; rns_return without a range return, with its momentum hold k_m = 10 1/s; then the same with \
         its holonomy plan (`beyond-return-ets7-plan`, run to 6 s, compensating Kp 3000 Nm/rad: on the RK4 \
         reference plant with and without the plan, on rapier at dt 5e-4 and 1e-4 s, and with the soft Kp of \
         100 Nm/rad on the reference plant). Below them, \
         `beyond-return-ets7-momentum`: rns_return with the hold off (k_m = 0, the first version) and at 2 and \
         30 1/s, on the spec's rapier plant and on the RK4 reference plant. Peak attitude change (rad) with the cut \
         against off of the same case, and the compensating displacement over the last 0.5 s.",
    );
    d.line("");
    d.line("| case | mode | roll | pitch | yaw | settled (rad) | driven error (rad) |");
    d.line("|---|---|---|---|---|---|---|");
    let ets = "beyond-return-ets7";
    d.scenario(ets)?;
    let mut rows: Vec<(String, String, &str)> = ["off", "rns", "rns_return"]
        .into_iter()
        .map(|m| ("k_m = 10, rapier".to_string(), ets.to_string(), m))
        .collect();
    for (case, sc) in cases(d, "beyond-return-ets7-plan@")? {
        rows.push((format!("k_m = 10, holonomy plan (6 s run): {case}"), sc, "rns_return"));
    }
    for (case, sc) in cases(d, "beyond-return-ets7-momentum@momentum_gain=")? {
        let case = case.replace(",kind=", ", ");
        rows.push((format!("k_m = {case}"), sc, "rns_return"));
    }
    for (case, sc, m) in &rows {
        let att = |ax: &str| d.with_cut(sc, m, &format!("float_{ax}_deflection.peak_abs.all"));
        let cells = [
            att("roll"),
            att("pitch"),
            att("yaw"),
            num(d.metric(sc, m, "compensating_displacement_norm.peak_abs.settled")),
            num(d.metric(sc, m, "driven_error_norm.peak_abs.all")),
        ];
        d.line(format!("| {case} | {m} | {} |", cells.join(" | ")));
    }
    d.line("");
    Ok(())
}

/// The cases of a sweep whose names start with `prefix`: (the rest of the name, the case).
fn cases(d: &Doc, prefix: &str) -> Result<Vec<(String, String)>, String> {
    let out: Vec<(String, String)> = d
        .results
        .scenarios
        .iter()
        .filter(|s| s.name.starts_with(prefix))
        .map(|s| (s.name[prefix.len()..].to_string(), s.name.clone()))
        .collect();
    if out.is_empty() {
        return Err(format!("results have no case of {prefix}: run the full `cargo xtask verify`"));
    }
    Ok(out)
}

/// The Pareto front's sweep (set 2) and its return-time windows
/// `retNNN` = [0.65 + NNN/100 s, end] (specs/beyond-return-front-set2.toml).
const FRONT: &str = "beyond-return-front-set2@";
/// The front runs rns_return alone; off is beyond-return-set2's, the same run.
const FRONT_OFF: &str = "beyond-return-set2";
const MOTION_END: f64 = 0.65;
const MOTION_START: f64 = 0.1;
const RET_WINDOWS: [u32; 10] = [50, 75, 100, 125, 150, 175, 200, 225, 250, 275];

/// The range error the motion leaves on each nulled row, to first order:
/// X* = ∫ H_br dq_r along the driven path with the compensating subsystem at
/// home (Simpson, 6 intervals), and the range error that is within the target,
/// Y_tol = 0.05 rad × ‖row of H_bc‖ (|e| = |H_bc⁺ Y| for the minimum-norm e,
/// H_bc H_bcᵀ nearly diagonal at this pose). Set 2: left arm compensating.
fn range_error_to_return() -> Result<([f64; 2], [f64; 2]), String> {
    use rns_controller::{coupling, Data, IndependentData, Model};
    let root = crate::workspace_root();
    let model = Model::load(root.join("models/justin.toml")).map_err(|e| e.to_string())?;
    let names = model.independent_names();
    let idx = |n: &str| names.iter().position(|x| *x == n).ok_or(format!("justin has no `{n}`"));
    let r2 = idx("right_arm_joint_2")?;
    let left: Vec<usize> = (1..=7).map(|k| idx(&format!("left_arm_joint_{k}"))).collect::<Result<_, _>>()?;
    let q0 = model.pose("arms_extended").ok_or("justin has no pose `arms_extended`")?.clone();
    let mut data = Data::new(&model);
    let mut ind = IndependentData::new(&model);
    let (n, by) = (6, 30f64.to_radians());
    let (mut x, mut y_tol) = ([0.0; 2], [0.0; 2]);
    for k in 0..=n {
        let mut q = q0.clone();
        q[r2] += by * k as f64 / n as f64;
        coupling::crba_independent(&model, &mut data, &mut ind, q.as_slice());
        let w = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        for (row, xr) in x.iter_mut().enumerate() {
            *xr += w * ind.H[(row, r2)] * by / n as f64 / 3.0;
            if k == 0 {
                y_tol[row] = SETTLED_TARGET * left.iter().map(|&j| ind.H[(row, j)].powi(2)).sum::<f64>().sqrt();
            }
        }
    }
    Ok((x, y_tol))
}

/// The bound: the fastest return, with |reaction| ≤ a from the start of the
/// motion, into the band |Y| ≤ Y_tol and staying there: bang-bang over
/// |X*| + Y_tol (it may overshoot to the far edge of the band), entering the
/// band when 2 Y_tol is left: t = (2/√a)(√(|X*| + Y_tol) − √Y_tol) after the
/// motion starts; the return time is that less the motion's 0.55 s.
fn bound_return_time(a: f64, x: f64, y_tol: f64) -> f64 {
    2.0 / a.sqrt() * ((x.abs() + y_tol).sqrt() - y_tol.sqrt()) - (MOTION_END - MOTION_START)
}

/// The measured return time's bracket: the first window `retNNN` whose peak
/// displacement is within the target (None: not back by the end of the run).
fn return_time(d: &Doc, sc: &str) -> Option<f64> {
    RET_WINDOWS.iter().find_map(|w| {
        let v = d.metric(sc, "rns_return", &format!("compensating_displacement_norm.peak_abs.ret{w:03}"))?;
        (v <= SETTLED_TARGET).then_some(*w as f64 / 100.0)
    })
}

/// One point of the front: a, τ, the worst-phase cut, the worst pitch / off,
/// settled over [2.5, 3.0] s and the return time.
struct FrontPoint {
    a: f64,
    tau: f64,
    cut: f64,
    pitch: f64,
    settled: f64,
    ret: Option<f64>,
}

fn front_points(d: &Doc) -> Result<Vec<FrontPoint>, String> {
    let mut out = Vec::new();
    for (case, sc) in cases(d, FRONT)? {
        // aNN-tauMM: a = NN / 10 Nm, τ = MM / 10 s.
        let parse = |s: &str| s.parse::<f64>().map(|v| v / 10.0).map_err(|e| format!("case `{case}`: {e}"));
        let (a, tau) = match case.strip_prefix('a').and_then(|r| r.split_once("-tau")) {
            Some((a, t)) => (parse(a)?, parse(t)?),
            None => return Err(format!("case `{case}`: expected aNN-tauMM")),
        };
        let phases = ["acceleration", "deceleration", "settling"];
        let ratio = |sig: &str, ph: &str| -> Result<f64, String> {
            let k = format!("base_{sig}_dynamic_torque.peak_abs.{ph}");
            match (d.metric(&sc, "rns_return", &k), d.metric(FRONT_OFF, "off", &k)) {
                (Some(v), Some(o)) if o != 0.0 => Ok(v / o),
                _ => Err(format!("{sc}: no {k}")),
            }
        };
        let mut cut = f64::INFINITY;
        let mut pitch = f64::NEG_INFINITY;
        for ph in phases {
            cut = cut.min(1.0 - ratio("roll", ph)?);
            pitch = pitch.max(ratio("pitch", ph)?);
        }
        let settled = d
            .metric(&sc, "rns_return", "compensating_displacement_norm.peak_abs.settled3")
            .ok_or(format!("{sc}: no settled3"))?;
        out.push(FrontPoint { a, tau, cut, pitch, settled, ret: return_time(d, &sc) });
    }
    Ok(out)
}

/// The front: a table, the bound against it, and the figure.
fn front(d: &mut Doc) -> Result<(), String> {
    let (x, y_tol) = range_error_to_return()?;
    let pts = front_points(d)?;
    d.line("## Set 2: the measured front, and the bound");
    d.line("");
    d.line(format!(
        "`beyond-return-front-set2`: the same law on set 2 with one reaction budget a on both rows per case (rise \
         time τ = 0.2 s), run to 3.5 s, against beyond-return-set2's off; the cut and the pitch over the paper phases of the 3.0 s run, settled = peak over [2.5, 3.0] s \
         (the 3.0 s run's last 0.5 s), return time = the first x of 0.50, 0.75, ..., 2.75 s after the motion's end \
         from which the displacement stays ≤ {SETTLED_TARGET} rad (to the end of the 3.5 s run). The bound is the \
         shortest return time any return with |reaction| ≤ a on the roll row can have, for the range error the \
         motion leaves, X*_roll = ∫ H_br dq_r = {} kg·m²·rad (pitch: {}), of which Y_tol = {} (pitch: {}) is \
         within the target (from the model; the derivation is under \"The bound\" above). The target: a point with \
         cut ≥ {CUT_TARGET}, pitch / off ≤ 1 and settled ≤ {SETTLED_TARGET} rad (a return time ≤ 1.85 s).",
        sig4(x[0]),
        sig4(x[1]),
        sig4(y_tol[0]),
        sig4(y_tol[1])
    ));
    d.line("");
    d.line("| a (Nm), τ (s) | worst-phase cut | pitch / off, worst phase | settled (rad) | return time (s) | bound (s) | target |");
    d.line("|---|---|---|---|---|---|---|");
    for p in &pts {
        let bound = bound_return_time(p.a, x[0], y_tol[0]);
        // The windows are 0.25 s apart: the return time is in (x − 0.25, x].
        let ret = match p.ret {
            Some(r) if r > 0.5 => format!("({}, {}]", sig4(r - 0.25), sig4(r)),
            Some(r) => format!("≤ {}", sig4(r)),
            None => "> 2.75".into(),
        };
        let above = p.ret.is_none_or(|r| r + 1e-9 >= bound);
        let met = p.cut >= CUT_TARGET && p.pitch <= 1.0 && p.settled <= SETTLED_TARGET;
        d.line(format!(
            "| {}, {} | {} | {} | {} | {ret} | {} {} | {} |",
            sig4(p.a),
            sig4(p.tau),
            sig4(p.cut),
            sig4(p.pitch),
            sig4(p.settled),
            sig4(bound),
            if above { "✔" } else { "✘ (below the bound)" },
            if met { "✔ met" } else { "✘" }
        ));
    }
    d.line("");
    d.line("![the measured front](figures/return-front-set2.svg)");
    d.line("");
    // The most budget a cut allows in the settling phase: a = (1 − cut) R, R =
    // off's smallest roll phase peak (the same off in every case).
    let r = ["acceleration", "deceleration", "settling"]
        .iter()
        .filter_map(|ph| d.metric(FRONT_OFF, "off", &format!("base_roll_dynamic_torque.peak_abs.{ph}")))
        .fold(f64::INFINITY, f64::min);
    d.figure("return-front-set2", front_svg(&pts, x[0], y_tol[0], r));
    Ok(())
}

/// The front as an SVG scatter: worst-phase cut (x) against return time (y),
/// each point labelled with (a, τ) and its settled displacement, the target
/// region shaded, and the bound as a curve (a = (1 − cut) · off's smallest
/// roll phase peak, the most budget a cut allows).
fn front_svg(pts: &[FrontPoint], x_star: f64, y_tol: f64, r_min: f64) -> String {
    let (w, h, l, r, t, b) = (640.0, 420.0, 70.0, 20.0, 20.0, 50.0);
    let (x0, x1, y0, y1) = (0.90, 1.0, 0.0, 3.5);
    let px = |c: f64| l + (c - x0) / (x1 - x0) * (w - l - r);
    let py = |s: f64| h - b - (s.min(y1) - y0) / (y1 - y0) * (h - t - b);
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n"
    );
    // The target region: cut ≥ 0.95 and return time ≤ 1.85 s.
    o += &format!(
        "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#dff0d8\"/>\n",
        px(CUT_TARGET),
        py(1.85),
        px(x1) - px(CUT_TARGET),
        py(0.0) - py(1.85)
    );
    o +=
        &format!("<text x=\"{:.1}\" y=\"{:.1}\" fill=\"#3c763d\">target</text>\n", px(CUT_TARGET) + 4.0, py(0.0) - 6.0);
    for k in 0..=5 {
        let c = x0 + (x1 - x0) * k as f64 / 5.0;
        o += &format!(
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{0:.1}\" y2=\"{2:.1}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{3:.1}\" text-anchor=\"middle\">{4:.2}</text>\n",
            px(c),
            py(y0),
            py(y1),
            h - b + 15.0,
            c
        );
    }
    for k in 0..=7 {
        let s = y0 + (y1 - y0) * k as f64 / 7.0;
        o += &format!(
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{2:.1}\" y2=\"{1:.1}\" stroke=\"#ddd\"/><text x=\"{3:.1}\" y=\"{4:.1}\" text-anchor=\"end\">{5:.1}</text>\n",
            l,
            py(s),
            w - r,
            l - 5.0,
            py(s) + 4.0,
            s
        );
    }
    o += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">worst-phase cut of the dynamic roll reaction (1 − rns_return/off)</text>\n",
        (l + w - r) / 2.0,
        h - 12.0
    );
    o += &format!(
        "<text transform=\"translate(16,{:.1}) rotate(-90)\" text-anchor=\"middle\">return time after the motion (s)</text>\n",
        (t + h - b) / 2.0
    );
    // The bound: with the settling phase's budget a = (1 − cut) · R, the
    // return time is at least bound_return_time(a).
    let mut path = String::new();
    for k in 0..=100 {
        let c = x0 + (0.99 - x0) * k as f64 / 100.0;
        let s = bound_return_time((1.0 - c) * r_min, x_star, y_tol);
        path += &format!("{}{:.1},{:.1} ", if k == 0 { "M" } else { "L" }, px(c), py(s.max(y0)));
    }
    o += &format!("<path d=\"{path}\" fill=\"none\" stroke=\"#a94442\" stroke-dasharray=\"5,3\"/>\n");
    o += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"#a94442\">bound, a = (1 − cut) × {} Nm (off's smallest phase peak)</text>\n",
        px(0.905),
        py(bound_return_time(0.095 * r_min, x_star, y_tol)) - 8.0,
        sig4(r_min)
    );
    for p in pts {
        let s = p.ret.unwrap_or(y1);
        let fill = if p.pitch <= 1.0 { "#31708f" } else { "#f0ad4e" };
        o += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"{fill}\"/><text x=\"{:.1}\" y=\"{:.1}\">a {}, τ {}: {} rad</text>\n",
            px(p.cut.max(x0)),
            py(s),
            px(p.cut.max(x0)) + 6.0,
            py(s) + 4.0,
            sig4(p.a),
            sig4(p.tau),
            sig4(p.settled)
        );
    }
    o += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\">blue: pitch ≤ off in every phase; orange: pitch worse than off. Label: settled (rad); at the top: not back by 2.75 s</text>\n",
        l,
        t - 6.0
    );
    o += "</svg>\n";
    o
}

/// Equal text, and numbers within the report's printing precision.
fn compare(old: &str, new: &str) -> Result<(), String> {
    let (a, b) = (tokens(old), tokens(new));
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        let same = match (x, y) {
            (Token::Num(p, dp), Token::Num(q, dq)) => {
                let unit = 10f64.powi(-(*dp.max(dq) as i32));
                (p - q).abs() <= unit * 1.0001 || (p - q).abs() <= 1e-6 * q.abs()
            }
            _ => x == y,
        };
        if !same {
            return Err(format!("token {i} differs: `{x}` in the committed report, `{y}` now"));
        }
    }
    if a.len() != b.len() {
        return Err(format!("{} tokens committed, {} now", a.len(), b.len()));
    }
    Ok(())
}

#[derive(Debug, PartialEq)]
enum Token {
    Text(String),
    /// A number and its decimal places (of the mantissa).
    Num(f64, usize),
}

impl std::fmt::Display for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Token::Text(s) => f.write_str(s),
            Token::Num(x, _) => write!(f, "{x}"),
        }
    }
}

/// Words and numbers (`-1.23e-4` is one number).
fn tokens(s: &str) -> Vec<Token> {
    let mut out = Vec::new();
    let chars: Vec<char> = s.chars().collect();
    let mut i = 0;
    let mut text = String::new();
    let flush = |text: &mut String, out: &mut Vec<Token>| {
        for w in text.split_whitespace() {
            out.push(Token::Text(w.to_string()));
        }
        text.clear();
    };
    while i < chars.len() {
        let c = chars[i];
        let starts_number = c.is_ascii_digit() || (c == '-' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()));
        if starts_number && !chars.get(i.wrapping_sub(1)).is_some_and(|p| p.is_alphanumeric() || *p == '_') {
            let start = i;
            i += 1;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            let mantissa: String = chars[start..i].iter().collect();
            if i + 1 < chars.len() && chars[i] == 'e' && (chars[i + 1].is_ascii_digit() || chars[i + 1] == '-') {
                i += 2;
                while i < chars.len() && chars[i].is_ascii_digit() {
                    i += 1;
                }
            }
            let lit: String = chars[start..i].iter().collect();
            let lit = lit.trim_end_matches('.');
            match lit.parse::<f64>() {
                Ok(x) => {
                    flush(&mut text, &mut out);
                    let decimals = mantissa.split_once('.').map(|(_, d)| d.len()).unwrap_or(0);
                    let exp: i32 = lit.split_once('e').and_then(|(_, e)| e.parse().ok()).unwrap_or(0);
                    out.push(Token::Num(x, (decimals as i32 - exp).max(0) as usize));
                }
                Err(_) => text.push_str(lit),
            }
            continue;
        }
        text.push(c);
        i += 1;
    }
    flush(&mut text, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_compare_within_their_printed_precision() {
        assert!(compare("cut 0.4928 of 97.29 Nm", "cut 0.4929 of 97.29 Nm").is_ok(), "a last-digit flip passes");
        assert!(compare("cut 0.4928 of 97.29 Nm", "cut 0.4931 of 97.29 Nm").is_err(), "a real change fails");
        assert!(compare("peak 1.235e-4", "peak 1.236e-4").is_ok());
        assert!(compare("peak 1.235e-4", "peak 1.245e-4").is_err());
        assert!(compare("set 1 reproduces", "set 1 partly").is_err(), "text changes fail");
        assert!(compare("a b", "a b c").is_err());
        assert_eq!(
            hand_written("x <!-- hand-written: a -->\nkeep me\n<!-- end hand-written --> y")["a"],
            "\nkeep me\n"
        );
    }
}
