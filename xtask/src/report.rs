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

impl Doc<'_> {
    fn line(&mut self, s: impl AsRef<str>) {
        self.out.push_str(s.as_ref());
        self.out.push('\n');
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
    let mut d = Doc { out: String::new(), kept: hand_written(old), results };
    d.line("# Reproducing the Justin study, and going past it");
    d.line("");
    d.line("<!-- Generated by `cargo xtask report` from the results of `cargo xtask verify`; edit only the");
    d.line("     hand-written sections. `cargo xtask report --check` (CI) fails when it is stale. -->");
    d.line("");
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
            let peak = |ph: &str| {
                let v = d.metric(sc, m, &format!("base_roll_torque_change.peak_abs.{ph}"));
                let off = d.metric(sc, "off", &format!("base_roll_torque_change.peak_abs.{ph}"));
                match (v, off, m.as_str()) {
                    (Some(v), Some(o), mm) if mm != "off" && o != 0.0 => format!("{} ({})", sig4(v), sig4(1.0 - v / o)),
                    _ => num(v),
                }
            };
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
        let peak = |ph: &str| {
            let k = format!("base_roll_torque_change.peak_abs.{ph}");
            match (d.metric(sc, m, &k), d.metric(sc, "off", &k)) {
                (Some(v), Some(o)) if o != 0.0 => format!("{} ({})", sig4(v), sig4(1.0 - v / o)),
                (v, _) => num(v),
            }
        };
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
    let phases = ["acceleration", "deceleration", "settling"];
    let mark = |ok: bool| if ok { "✔" } else { "✘" };
    let mut cells = Vec::new();
    for ph in phases {
        let k = format!("base_roll_dynamic_torque.peak_abs.{ph}");
        cells.push(match (d.metric(sc, m, &k), d.metric(sc, "off", &k)) {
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
            match (d.metric(sc, m, &k), d.metric(sc, "off", &k)) {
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
    let mut d = Doc { out: String::new(), kept: hand_written(old), results };
    d.line("# Past the paper: remove the dynamic base reaction and bring the compensating subsystem home");
    d.line("");
    d.line("<!-- Generated by `cargo xtask report` from the results of `cargo xtask verify`; edit only the");
    d.line("     hand-written sections. `cargo xtask report --check` (CI) fails when it is stale. -->");
    d.line("");
    d.hand("law");
    d.line("");
    d.line("## The target, measured");
    d.line("");
    d.line(format!(
        "Peak |`base_roll_dynamic_torque`| in Nm per paper phase, with the cut 1 − mode/off (target ≥ {CUT_TARGET}); \
         the worst phase's peak |`base_pitch_dynamic_torque`| over off's (target ≤ 1); \
         `compensating_displacement_norm` peak over the last 0.5 s of the 3.0 s run (target ≤ {SETTLED_TARGET} rad); \
         `driven_error_norm` peak (target ≤ {DRIVEN_TARGET} rad); saturated joints (target 0). ✔/✘: the target met or not."
    ));
    d.line("");
    d.line(format!("| set, mode {RETURN_HEADER}"));
    d.line(RETURN_RULE);
    for (label, sc, _) in RETURN_SETS {
        let modes: Vec<String> = d.scenario(sc)?.modes.keys().cloned().collect();
        for m in ["off", "rns", "rns_feedback", "rns_return"].iter().filter(|m| modes.iter().any(|x| x == *m)) {
            let row = return_row(&d, sc, m);
            d.line(format!("| {label} {m} | {row} |"));
        }
    }
    d.line("");
    d.line("## The candidates");
    d.line("");
    d.line(
        "rns_return with each range return (`off`: the null-space return alone; `after_motion`; `throughout`) and \
         each weighting of its own H_bc⁺ (W = I, or W = H_cc: the dynamically consistent projector), same budget \
         and gains (`beyond-return-candidates-set1/2`, one sweep case each).",
    );
    d.line("");
    d.line(format!("| set, W, range return {RETURN_HEADER}"));
    d.line(RETURN_RULE);
    for (label, _, prefix) in RETURN_SETS {
        let cases: Vec<String> =
            d.results.scenarios.iter().filter(|s| s.name.starts_with(prefix)).map(|s| s.name.clone()).collect();
        if cases.is_empty() {
            return Err(format!("results have no case of {prefix}: run the full `cargo xtask verify`"));
        }
        for sc in cases {
            let case = sc[prefix.len()..].replace("pinv_weights=", "W = ").replace(",range_return=", ", ");
            let row = return_row(&d, &sc, "rns_return");
            d.line(format!("| {label}, {case} | {row} |"));
        }
    }
    d.line("");
    d.line("## The braking of rns_feedback");
    d.line("");
    d.line("Set 1, rns_feedback with its range-space damping on the raw compensating velocity (before) and on the coupling momentum (the fix), `beyond-return-feedback-damping`.");
    d.line("");
    d.line(format!("| damping {RETURN_HEADER}"));
    d.line(RETURN_RULE);
    for damping in ["velocity", "momentum"] {
        let sc = format!("beyond-return-feedback-damping@range_damping={damping}");
        d.scenario(&sc)?;
        let row = return_row(&d, &sc, "rns_feedback");
        d.line(format!("| {damping} | {row} |"));
    }
    d.line("");
    d.line("## Does it stay home?");
    d.line("");
    d.line(
        "Set 1 run to 5.0 s (`beyond-return-set1-long`): rns_return with its tracking PD routed through the \
         Reaction Null Space (the default) and not routed; settled = the last 0.5 s of the 5.0 s run.",
    );
    d.line("");
    d.line(format!("| route_feedback {RETURN_HEADER}"));
    d.line(RETURN_RULE);
    for routed in ["true", "false"] {
        let sc = format!("beyond-return-set1-long@route_feedback={routed}");
        d.scenario(&sc)?;
        let row = return_row(&d, &sc, "rns_return");
        d.line(format!("| {routed} | {row} |"));
    }
    d.line("");
    d.line("## Free-floating, redundant: ETS-VII");
    d.line("");
    d.line(
        "`beyond-return-ets7`: joints 1–4 compensate the three attitude rows (one redundant direction), the wrist \
         is driven; rns_return without a range return. Peak attitude change (rad) with the cut against off, and the \
         compensating displacement over the last 0.5 s.",
    );
    d.line("");
    d.line("| mode | roll | pitch | yaw | settled (rad) | driven error (rad) |");
    d.line("|---|---|---|---|---|---|");
    let ets = "beyond-return-ets7";
    d.scenario(ets)?;
    for m in ["off", "rns", "rns_return"] {
        let att = |ax: &str| {
            let k = format!("float_{ax}_deflection.peak_abs.all");
            match (d.metric(ets, m, &k), d.metric(ets, "off", &k)) {
                (Some(v), Some(o)) if m != "off" && o != 0.0 => format!("{} ({})", sig4(v), sig4(1.0 - v / o)),
                (v, _) => num(v),
            }
        };
        let cells = [
            att("roll"),
            att("pitch"),
            att("yaw"),
            num(d.metric(ets, m, "compensating_displacement_norm.peak_abs.settled")),
            num(d.metric(ets, m, "driven_error_norm.peak_abs.all")),
        ];
        d.line(format!("| {m} | {} |", cells.join(" | ")));
    }
    d.line("");
    claims_table(&mut d, files, "beyond", "The claims (specs/claims/beyond.toml)", |n| {
        n.starts_with("return-") || n.starts_with("feedback-")
    })?;
    d.hand("findings");
    d.line("");
    Ok(d.out)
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
