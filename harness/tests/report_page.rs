//! The outputs a reader opens, built from real runs (planar2 and its gain
//! sweep, ETS-VII's free-floating base, the paper's set 1 on Justin) the way
//! `cargo xtask verify` writes them:
//! - the figures show every base coordinate (set 1: roll *and* pitch), the
//!   compensating joints (the norm and the top three of ten), labelled phase
//!   bands and plain-text titles, and deflection, not an identically zero
//!   torque, on a springless coordinate;
//! - index.html is self-contained (nothing fetched), every link resolves to
//!   a file beside it or an anchor in it, every scenario has its section,
//!   criteria and inline figure, and each sweep its trade-off figure; spec
//!   files are named relative to the repository;
//! - index.html in headless Chromium (`browser/`): it loads with its title
//!   and heading, logs no error, requests nothing but itself, and shows every
//!   figure (a box of a readable size, displayed, not hidden or covered, once
//!   scrolled to); the checker itself fails broken copies of the page. The
//!   full-page screenshot lands in `target/tmp/report_page/index.png`.
//!   Without Chromium the browser tests say they were skipped, and why; with
//!   CI=true they fail (`cargo xtask ci` installs Debian's `chromium`).
//!
//! The specs run once for all these tests (`outputs`).

mod browser;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use rns_harness::pipeline::{self, Goldens};
use rns_harness::record::LogOptions;
use rns_harness::report::Results;

const SPECS: [&str; 4] = [
    "planar2-reactionless.toml",
    "planar2-gain-sweep.toml",
    "beyond-ets7-free-floating.toml",
    "paper-set1-left-arm-torso.toml",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Run the specs once and write every output to a folder; (folder, results).
fn outputs() -> &'static (PathBuf, Results) {
    static OUT: OnceLock<(PathBuf, Results)> = OnceLock::new();
    OUT.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report_page");
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).unwrap();
        let reg = rns_controller::control::Registry::builtin();
        let files: Vec<PathBuf> = SPECS.iter().map(|s| root().join("specs").join(s)).collect();
        let scenarios = pipeline::load_all(&files, &[], &rns_harness::validate::LoadOptions::new(&reg))
            .unwrap_or_else(|e| panic!("{e}"));
        let scenarios = pipeline::select(scenarios, None, None);
        let outcomes = pipeline::run(scenarios, 0, &reg, Goldens::Check(&root().join("golden")), &|_, _| {});
        let mut reports = Vec::new();
        for o in &outcomes {
            let (w, errs) = pipeline::write_scenario_outputs(o, &out, "test", &LogOptions::default());
            assert!(errs.is_empty(), "{errs:?}");
            assert!(w.svg.is_some() && w.mcap.is_some(), "{}: no figure or log", o.scenario.name);
            reports.push(o.report(&root()));
        }
        let results = Results::new("test".into(), reports);
        pipeline::write_reports(&results, &out).unwrap();
        (out, results)
    })
}

fn read(name: &str) -> String {
    let p = outputs().0.join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The text nodes of an SVG (titles, axis labels, legends, phase labels).
fn texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        let after = &rest[i..];
        let open = after.find('>').unwrap() + 1;
        let close = after.find("</text>").unwrap();
        out.push(after[open..close].to_string());
        rest = &after[close..];
    }
    out
}

fn has(texts: &[String], needle: &str) -> bool {
    texts.iter().any(|t| t.contains(needle))
}

#[test]
fn the_set1_figure_shows_roll_and_pitch_the_compensating_joints_and_labelled_phases() {
    let t = texts(&read("paper-set1-left-arm-torso.svg"));
    assert!(has(&t, "base base_roll: spring torque"), "{t:#?}");
    assert!(has(&t, "base base_pitch: spring torque"), "no pitch panel: {t:#?}");
    assert!(has(&t, "compensating torque norm ‖τ_c‖ over 10 joints"), "{t:#?}");
    let top = t
        .iter()
        .find(|x| x.contains("the three compensating joints with the largest torque swing"))
        .expect("a top-three panel");
    assert_eq!(top.rsplit(':').next().unwrap().split(',').count(), 3, "{top}");
    for phase in ["acceleration", "deceleration", "settling"] {
        assert!(t.iter().filter(|x| x.trim() == phase).count() >= 1, "the phase `{phase}` is not labelled: {t:#?}");
    }
    for x in &t {
        assert!(!x.contains('`'), "Markdown in a figure's text: {x}");
    }
}

#[test]
fn a_springless_base_plots_its_deflection_not_its_zero_torque() {
    let svg = read("beyond-ets7-free-floating.svg");
    let t = texts(&svg);
    assert!(has(&t, "base float_x: deflection, no spring (float_x_deflection)"), "{t:#?}");
    assert!(has(&t, "base float_roll: deflection, no spring (float_roll_deflection)"), "{t:#?}");
    assert!(!svg.contains("float_x_torque"), "a torque that is identically zero is plotted");
    // Prismatic coordinates in m, revolute ones in rad.
    assert!(t.iter().any(|x| x.trim() == "m") && t.iter().any(|x| x.trim() == "rad"), "{t:#?}");
}

/// Attribute values `name="…"` in a page.
fn attributes<'a>(html: &'a str, name: &str) -> Vec<&'a str> {
    let key = format!(" {name}=\"");
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find(&key) {
        let v = &rest[i + key.len()..];
        let end = v.find('"').unwrap();
        out.push(&v[..end]);
        rest = &v[end..];
    }
    out
}

#[test]
fn the_report_page_is_self_contained_and_every_link_resolves() {
    let (out, results) = outputs();
    let html = read("index.html");
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    for fetch in ["<script", "<link", "<img", "<iframe", "@import", "url(", " src="] {
        assert!(!html.contains(fetch), "the page fetches or runs something: `{fetch}`");
    }
    let ids: BTreeSet<&str> = attributes(&html, "id").into_iter().collect();
    let hrefs = attributes(&html, "href");
    let files: Vec<&str> = hrefs.iter().copied().filter(|h| !h.starts_with('#')).collect();
    assert!(hrefs.len() > 2 * results.scenarios.len(), "the test is not exercising the links: {hrefs:?}");
    for h in &hrefs {
        if let Some(id) = h.strip_prefix('#') {
            assert!(ids.contains(id), "a link to a missing anchor: {h}");
        } else {
            assert!(!h.contains("://") && !h.starts_with('/'), "a link leaves the folder: {h}");
            assert!(out.join(h).is_file(), "a link to a missing file: {h}");
        }
    }
    assert_eq!(files.len(), results.scenarios.len(), "one MCAP link per scenario: {files:?}");
    // Spec files are named from the repository root, not by this machine's path.
    assert!(html.contains("<code>specs/planar2-reactionless.toml</code>"), "no repository-relative spec path");
    let here = root().display().to_string();
    assert!(!html.contains(&here), "the page shows this machine's path {here}");
    // Sections: every scenario with its criteria and its figure, inline.
    let sections: Vec<&str> = html.split("<h3 id=\"s-").skip(1).collect();
    for sc in &results.scenarios {
        let s = sections
            .iter()
            .find(|s| s.contains(&format!("<code>{}</code></h3>", sc.name)))
            .unwrap_or_else(|| panic!("no section for {}", sc.name));
        assert!(s.contains(&format!("aria-label=\"figure of {}\"", sc.name)), "{}: no inline figure", sc.name);
        for c in &sc.criteria {
            assert!(s.contains(&rns_harness::page::esc(&c.name)), "{}: criterion {} missing", sc.name, c.name);
        }
        assert!(
            html.contains(&format!("<a href=\"#s-{}\">", sc.name.replace(['@', '=', '.'], "_"))),
            "{} not in the summary",
            sc.name
        );
    }
    let sweeps = rns_harness::report::sweeps(results);
    assert_eq!(sweeps.len(), 1, "the planar2 gain sweep");
    assert!(html.contains("aria-label=\"trade-off figure of sweep planar2-gain-sweep\""));
    assert!(out.join("planar2-gain-sweep.svg").is_file());
    // Every inline figure is an SVG with a size, and none carries an XML prolog.
    let svgs = html.matches("<svg ").count();
    assert_eq!(svgs, results.scenarios.len() + sweeps.len());
    assert!(!html.contains("<?xml"));
}

#[test]
fn the_matrix_is_compact_with_its_summary_first() {
    let (_, results) = outputs();
    let md = read("matrix.md");
    let summary = md.find("| | scenario | key cut | worst criterion margin | golden |").expect("a summary table");
    let details = md.find("### Per scenario").unwrap();
    assert!(summary < details);
    let rows = md[summary..details].lines().filter(|l| l.starts_with("| ✅") || l.starts_with("| ❌")).count();
    assert_eq!(rows, results.scenarios.len(), "one summary row per scenario");
    assert!(md.contains("### Sweep `planar2-gain-sweep`"), "the sweep pivoted by its parameter");
    assert!(!md.contains("| off 0 | rns 0 |") && !md.lines().any(|l| l.ends_with("| 0 | 0 | 0 |")), "an all-zero row");
}

/// Straight to the terminal, past the test harness's capture: a skip and the
/// screenshot's place are seen without `--nocapture`.
fn say(line: &str) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// The system's Chromium; `None` after saying why `test` is skipped. With
/// CI=true a missing browser fails the test instead.
fn chromium(test: &str) -> Option<PathBuf> {
    match browser::find() {
        Ok(p) => Some(p),
        Err(why) if rns_harness::env::is_ci() => panic!(
            "CI=true and no Chromium ({why}). `cargo xtask ci` installs it (step `browser`: apt-get install chromium); \
             set CHROME=/path/to/chrome to use another Chrome or Chromium"
        ),
        Err(why) => {
            say(&format!(
                "SKIPPED {test}: no Chromium ({why}). Install it (`apt-get install chromium`) or set \
                 CHROME=/path/to/chrome to run it; with CI=true this fails"
            ));
            None
        }
    }
}

/// What index.html must show for these results: its title, heading and every figure.
fn expected_figures(results: &Results) -> Vec<String> {
    let scenarios = results.scenarios.iter().map(|sc| format!("figure of {}", sc.name));
    let sweeps = rns_harness::report::sweeps(results)
        .into_iter()
        .filter(|sw| !sw.params.is_empty())
        .map(|sw| format!("trade-off figure of sweep {}", sw.name));
    scenarios.chain(sweeps).collect()
}

fn title(results: &Results) -> String {
    let passed = results.scenarios.iter().filter(|s| s.pass).count();
    format!("rns: {passed}/{} scenarios pass", results.scenarios.len())
}

const HEADING: &str = "Reactionless motion:";

/// A Chromium profile folder of one test (tests run in parallel).
fn profile(test: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("chromium-profile-{test}"))
}

#[test]
fn the_report_page_renders_in_chromium_without_errors_and_shows_every_figure() {
    let Some(chrome) = chromium("the_report_page_renders_in_chromium_without_errors_and_shows_every_figure") else {
        return;
    };
    let (out, results) = outputs();
    let figures = expected_figures(results);
    assert_eq!(figures.len(), results.scenarios.len() + 1, "the test is not exercising the sweep's figure");
    let title = title(results);
    let expect = browser::Expect { title: &title, heading: HEADING, figures: &figures };
    let b = browser::launch(&chrome, &profile("renders")).unwrap_or_else(|e| panic!("{e}"));
    let shot = out.join("index.png");
    let checker = browser::Checker::new(&b).unwrap_or_else(|e| panic!("{e}"));
    let problems = checker.check(&out.join("index.html"), &expect, Some(&shot)).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        problems.is_empty(),
        "index.html in {}:\n  {}\nscreenshot: {}",
        chrome.display(),
        problems.join("\n  "),
        shot.display()
    );
    say(&format!("index.html in Chromium: {} figures shown; screenshot {}", figures.len(), shot.display()));
}

/// The checker works: copies of the page, each broken in one way a reader
/// would notice, fail it for that reason (and the page itself passes above).
#[test]
fn the_browser_check_fails_a_page_with_a_script_error_a_hidden_figure_or_a_fetch() {
    let Some(chrome) = chromium("the_browser_check_fails_a_page_with_a_script_error_a_hidden_figure_or_a_fetch") else {
        return;
    };
    let (out, results) = outputs();
    let html = read("index.html");
    let figures = expected_figures(results);
    let title = title(results);
    let expect = browser::Expect { title: &title, heading: HEADING, figures: &figures };
    let before_body = |extra: &str| html.replacen("</body>", &format!("{extra}</body>"), 1);
    let first_figure =
        |attrs: &str| html.replacen("<figure class=\"fig\">", &format!("<figure class=\"fig\" {attrs}>"), 1);
    let cases: Vec<(&str, String, &[&str])> = vec![
        ("script-error", before_body("<script>notDefined();</script>"), &["uncaught exception", "notDefined"]),
        (
            "console-error",
            before_body("<script>console.error('figure data missing')</script>"),
            &["console.error: figure data missing"],
        ),
        (
            "hidden-figure",
            first_figure("style=\"visibility: hidden\""),
            &["<figure>", "is hidden: display block, visibility hidden"],
        ),
        ("no-box", first_figure("style=\"display: none\""), &["<svg>", "is hidden", "is 0 × 0 px"]),
        ("transparent", first_figure("style=\"opacity: 0\""), &["<svg>", "hidden by an ancestor"]),
        (
            "covered",
            before_body("<div style=\"position: fixed; inset: 0; background: #fff\"></div>"),
            &["covered by <div>"],
        ),
        ("squeezed", first_figure("style=\"width: 40px\""), &["smaller than 300 × 150"]),
        ("fetch", before_body("<img src=\"missing.png\" alt=\"\">"), &["the page requested file://", "missing.png"]),
        ("no-figure", html.replacen("aria-label=\"figure of ", "aria-label=\"plot of ", 1), &["no figure `figure of"]),
        ("wrong-title", html.replacen("<title>rns: ", "<title>", 1), &["title `"]),
    ];
    let b = browser::launch(&chrome, &profile("self-check")).unwrap_or_else(|e| panic!("{e}"));
    let checker = browser::Checker::new(&b).unwrap_or_else(|e| panic!("{e}"));
    for (name, page, reasons) in &cases {
        assert_ne!(page, &html, "{name}: the test did not break the page");
        let file = out.join(format!("broken-{name}.html"));
        std::fs::write(&file, page).unwrap();
        let problems = checker.check(&file, &expect, None).unwrap_or_else(|e| panic!("{e}"));
        for reason in *reasons {
            assert!(
                problems.iter().any(|p| p.contains(reason)),
                "{name}: the check should report `{reason}`, it reported {problems:#?}"
            );
        }
    }
}
