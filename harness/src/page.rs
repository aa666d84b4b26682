//! The report page, `index.html`: what a reviewer opens from CI's artifact.
//!
//! One self-contained file: no scripts, no fonts, no style sheets or images
//! from elsewhere (the figures are inline SVG), so it renders the same from
//! a downloaded artifact, offline, as from a server. It holds the summary
//! (one row per scenario), the claims table, each sweep's trade-off figure
//! and table, and per scenario its criteria, golden state, figure and key
//! metrics (rows zero in every mode left out), with a link to its MCAP log.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use crate::fmt::sig4;
use crate::report::{self, Results, ScenarioReport};

/// Escape text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

const STYLE: &str = "
body { font-family: system-ui, sans-serif; margin: 1.5rem auto; max-width: 1100px; padding: 0 1rem; color: #222; }
h1 { font-size: 1.5rem; } h2 { margin-top: 2.2rem; border-bottom: 1px solid #ddd; } h3 { margin-top: 1.6rem; }
table { border-collapse: collapse; margin: 0.6rem 0; font-size: 0.9rem; }
td.st, td a code { white-space: nowrap; }
th, td { border: 1px solid #ddd; padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }
th { background: #f4f4f4; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.fail td { background: #fff0f0; } code { font-size: 0.85em; }
figure { margin: 0.8rem 0; } figure svg { max-width: 100%; height: auto; display: block; border: 1px solid #eee; }
figcaption { font-size: 0.85rem; color: #555; }
.pass { color: #1a7f37; } .fail { color: #cf222e; } .skip { color: #9a6700; }
nav a { margin-right: 0.8rem; }
";

fn mark(pass: bool) -> &'static str {
    if pass {
        "<span class=\"pass\">✔ pass</span>"
    } else {
        "<span class=\"fail\">✘ FAIL</span>"
    }
}

fn anchor(name: &str) -> String {
    let a: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
    format!("s-{a}")
}

/// An SVG to inline: without an XML prolog, labelled for assistive technology.
fn inline_svg(svg: &str, label: &str) -> String {
    let body = match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    };
    body.replacen("<svg ", &format!("<svg role=\"img\" aria-label=\"{}\" ", esc(label)), 1)
}

/// What the page inlines and links besides the results.
#[derive(Default)]
pub struct Assets {
    /// Scenario and sweep names → their SVG figure.
    pub figures: BTreeMap<String, String>,
    /// Scenarios whose MCAP log `<scenario>.mcap` sits beside the page.
    pub logs: BTreeSet<String>,
}

/// The page.
pub fn index_html(r: &Results, assets: &Assets) -> String {
    let figures = &assets.figures;
    let mut s = String::new();
    let passed = r.scenarios.iter().filter(|x| x.pass).count();
    let shard = r.shard.map(|x| format!(", shard {}/{} of {} cases", x.k, x.n, r.cases_total)).unwrap_or_default();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>rns: {passed}/{} scenarios pass</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        r.scenarios.len()
    );
    let _ = writeln!(
        s,
        "<h1>Reactionless motion: {passed}/{} scenarios pass {}</h1>\n<p>git revision <code>{}</code>{shard}. \
         Mode <code>off</code> is dashed in every figure.</p>",
        r.scenarios.len(),
        mark(r.pass),
        esc(&r.git_revision)
    );
    let sweeps = report::sweeps(r);
    let _ = writeln!(s, "<nav><a href=\"#summary\">Summary</a>");
    if !r.claims.is_empty() {
        let _ = writeln!(s, "<a href=\"#claims\">Claims</a>");
    }
    if !sweeps.is_empty() {
        let _ = writeln!(s, "<a href=\"#sweeps\">Sweeps</a>");
    }
    let _ = writeln!(s, "<a href=\"#scenarios\">Scenarios</a></nav>");
    summary_html(&mut s, r);
    claims_html(&mut s, r);
    if !sweeps.is_empty() {
        let _ = writeln!(s, "<h2 id=\"sweeps\">Sweeps</h2>");
        for sw in &sweeps {
            sweep_html(&mut s, sw, figures.get(&sw.name));
        }
    }
    let _ = writeln!(s, "<h2 id=\"scenarios\">Scenarios</h2>");
    for sc in &r.scenarios {
        scenario_html(&mut s, sc, figures.get(&sc.name), assets.logs.contains(&sc.name));
    }
    s.push_str("</body>\n</html>\n");
    s
}

fn summary_html(s: &mut String, r: &Results) {
    let _ = writeln!(
        s,
        "<h2 id=\"summary\">Summary</h2>\n<p>Key cut: each mode's change of the headline metric (the first \
         reduction criterion's) against <code>off</code>.</p>\n<table>\n<tr><th></th><th>scenario</th><th>key cut</th>\
         <th>worst criterion margin</th><th>golden</th></tr>"
    );
    for sc in &r.scenarios {
        let worst = report::worst_margin(sc)
            .map(|(m, n)| if m.is_finite() { format!("{} ({})", sig4(m), esc(n)) } else { format!("n/a ({})", esc(n)) })
            .unwrap_or_else(|| "—".into());
        let _ = writeln!(
            s,
            "<tr{}><td class=\"st\">{}</td><td><a href=\"#{}\"><code>{}</code></a></td><td>{}</td><td>{worst}</td><td>{}</td></tr>",
            if sc.pass { "" } else { " class=\"fail\"" },
            mark(sc.pass),
            anchor(&sc.name),
            esc(&sc.name),
            esc(&report::key_cut(sc)),
            esc(&sc.golden)
        );
    }
    s.push_str("</table>\n");
}

fn claims_html(s: &mut String, r: &Results) {
    if r.claims.is_empty() {
        return;
    }
    let ok = r.claims.iter().filter(|c| c.status == "ok").count();
    let _ = writeln!(
        s,
        "<h2 id=\"claims\">Claims: {ok}/{} as expected</h2>\n<table>\n<tr><th>claim</th><th>verdict</th><th>expected</th>\
         <th>margin</th><th>tests</th></tr>",
        r.claims.len()
    );
    for c in &r.claims {
        let class = match c.status.as_str() {
            "ok" => "pass",
            "not_evaluated" => "skip",
            _ => "fail",
        };
        let verdict = c.verdict.map(|v| v.as_str().to_string()).unwrap_or_else(|| c.status.replace('_', " "));
        let expected = c.expected.map(|v| v.as_str()).unwrap_or("requirement");
        let tests: Vec<String> = c
            .tests
            .iter()
            .map(|t| {
                let v = t.value.map(sig4).unwrap_or_else(|| "n/a".into());
                format!("{} {} = {v} ({})", if t.holds { "✔" } else { "✘" }, esc(&t.label), esc(&t.bound))
            })
            .collect();
        let _ = writeln!(
            s,
            "<tr><td><code>{}</code><br><small>{}</small></td><td class=\"{class}\">{}</td><td>{expected}</td>\
             <td class=\"num\">{}</td><td>{}</td></tr>",
            esc(&c.name),
            esc(&c.source),
            esc(&verdict),
            c.margin.map(sig4).unwrap_or_else(|| "—".into()),
            tests.join("<br>")
        );
    }
    s.push_str("</table>\n");
}

fn sweep_html(s: &mut String, sw: &report::Sweep, figure: Option<&String>) {
    let _ = writeln!(
        s,
        "<h3 id=\"{}\">Sweep <code>{}</code>: {} cases</h3>",
        anchor(&sw.name),
        esc(&sw.name),
        sw.cases.len()
    );
    if let Some(svg) = figure {
        let _ = writeln!(
            s,
            "<figure class=\"fig\">{}<figcaption>Trade-off of <code>{}</code> over {}</figcaption></figure>",
            inline_svg(svg, &format!("trade-off figure of sweep {}", sw.name)),
            esc(&sw.name),
            esc(&sw.params.join(", "))
        );
    }
    let Some((first, _)) = sw.cases.first() else { return };
    let Some(metric) = crate::report::sweep_metric(first) else { return };
    let modes: Vec<&String> = first.modes.keys().collect();
    let _ = write!(s, "<table>\n<tr>");
    for p in &sw.params {
        let _ = write!(s, "<th><code>{}</code></th>", esc(p));
    }
    if sw.params.is_empty() {
        s.push_str("<th>case</th>");
    }
    for m in &modes {
        let _ = write!(s, "<th>{} <code>{}</code></th>", esc(m), esc(&metric));
    }
    let _ = writeln!(s, "<th>pass</th><th>golden</th></tr>");
    for (sc, values) in &sw.cases {
        let _ = write!(s, "<tr>");
        for v in values {
            let _ = write!(s, "<td class=\"num\">{}</td>", sig4(*v));
        }
        if sw.params.is_empty() {
            let _ = write!(s, "<td><code>{}</code></td>", esc(report::case_label(sc)));
        }
        for m in &modes {
            let v =
                sc.modes.get(*m).and_then(|x| x.metrics.get(&metric)).map(|v| sig4(*v)).unwrap_or_else(|| "—".into());
            let _ = write!(s, "<td class=\"num\">{v}</td>");
        }
        let _ = writeln!(
            s,
            "<td><a href=\"#{}\">{}</a></td><td>{}</td></tr>",
            anchor(&sc.name),
            mark(sc.pass),
            esc(&sc.golden)
        );
    }
    s.push_str("</table>\n");
}

fn scenario_html(s: &mut String, sc: &ScenarioReport, figure: Option<&String>, log: bool) {
    let log = if log { format!(" · <a href=\"{}.mcap\">MCAP log</a>", esc(&sc.name)) } else { String::new() };
    let _ = writeln!(
        s,
        "<h3 id=\"{}\">{} <code>{}</code></h3>\n<p><code>{}</code> · golden: <b>{}</b> · key cut: {}{log}</p>",
        anchor(&sc.name),
        mark(sc.pass),
        esc(&sc.name),
        esc(&sc.file),
        esc(&sc.golden),
        esc(&report::key_cut(sc)),
    );
    if !sc.overrides.is_empty() {
        let _ = writeln!(s, "<p>overrides: <code>{}</code></p>", esc(&sc.overrides.join(" ")));
    }
    for w in &sc.model_warnings {
        let _ = writeln!(s, "<p class=\"skip\">model: {}</p>", esc(w));
    }
    for w in &sc.motion_warnings {
        let _ = writeln!(s, "<p class=\"skip\">motion: {}</p>", esc(w));
    }
    for (m, x) in &sc.modes {
        if let Some(e) = &x.error {
            let _ = writeln!(s, "<p class=\"fail\">mode <code>{}</code> failed: {}</p>", esc(m), esc(e));
        }
        for w in &x.warnings {
            let _ = writeln!(s, "<p class=\"skip\">mode <code>{}</code>: {}</p>", esc(m), esc(w));
        }
    }
    if !sc.criteria.is_empty() {
        let _ = writeln!(s, "<table>\n<tr><th></th><th>criterion</th><th>value</th><th>bound</th><th>margin</th></tr>");
        for c in &sc.criteria {
            let status = if c.not_evaluated { "<span class=\"skip\">not evaluated</span>" } else { mark(c.pass) };
            let v = c.actual.map(sig4).unwrap_or_else(|| c.reason.clone().unwrap_or_else(|| "n/a".into()));
            let _ = writeln!(
                s,
                "<tr><td class=\"st\">{status}</td><td>{}<br><small>{} of <code>{}</code></small></td><td class=\"num\">{}</td>\
                 <td>{}</td><td class=\"num\">{}</td></tr>",
                esc(&c.name),
                esc(&c.subject),
                esc(&c.metric),
                esc(&v),
                esc(&c.bound),
                c.margin.map(sig4).unwrap_or_else(|| "—".into())
            );
        }
        s.push_str("</table>\n");
    }
    if let Some(svg) = figure {
        let _ = writeln!(
            s,
            "<figure class=\"fig\">{}<figcaption>{}: base, driven and compensating torques and the error norms \
             per mode; the bands are the phases.</figcaption></figure>",
            inline_svg(svg, &format!("figure of {}", sc.name)),
            esc(&sc.name)
        );
    }
    let modes: Vec<&String> = sc.modes.keys().collect();
    let rows: Vec<&String> = sc
        .key_metrics
        .iter()
        .filter(|m| modes.iter().any(|x| sc.modes[*x].metrics.get(*m).is_some_and(|v| *v != 0.0)))
        .collect();
    if !rows.is_empty() {
        let _ = write!(s, "<table>\n<tr><th>metric</th>");
        for m in &modes {
            let _ = write!(s, "<th>{}</th>", esc(m));
        }
        s.push_str("</tr>\n");
        for metric in rows {
            let _ = write!(s, "<tr><td><code>{}</code></td>", esc(metric));
            for m in &modes {
                let v = sc.modes[*m].metrics.get(metric).map(|v| sig4(*v)).unwrap_or_else(|| "—".into());
                let _ = write!(s, "<td class=\"num\">{v}</td>");
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</table>\n");
    }
}
