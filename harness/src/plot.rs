#![allow(non_snake_case)]
//! SVG plots in the style of the paper's Fig. 4: (a) the base torque of the
//! first base coordinate (roll on Justin), mode `off` red dashed, the others
//! solid; (b) the driven joints' torques; (c) the compensating joint with the
//! largest torque swing; (d) the driven and compensating error norms.

use plotters::prelude::*;

use crate::trace::Trace;
use crate::validate::Scenario;

/// Line colours by the mode's index in the scenario's `modes` (the first,
/// usually `off`, red and dashed like the paper's "without compensation").
const PALETTE: [RGBColor; 8] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn color(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// (label, mode index, (t, value) points).
type Line = (String, usize, Vec<(f64, f64)>);

struct Panel {
    title: String,
    unit: &'static str,
    lines: Vec<Line>,
}

fn e<E: std::fmt::Debug>(x: E) -> String {
    format!("plot: {x:?}")
}

fn series(tr: &Trace, name: &str) -> Option<Vec<(f64, f64)>> {
    let x = tr.signal(name)?;
    Some(tr.t.iter().copied().zip(x.iter().copied()).filter(|(_, v)| v.is_finite()).collect())
}

fn swing(tr: &Trace, name: &str) -> f64 {
    tr.signal(name)
        .map(|x| {
            let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
            hi - lo
        })
        .unwrap_or(0.0)
}

/// Render the SVG to a string.
pub fn svg(sc: &Scenario, runs: &[(&str, &Trace)]) -> Result<String, String> {
    let index = |m: &str| sc.modes.iter().position(|x| x == m).unwrap_or(0);
    let L = &sc.layout;
    let mut panels = Vec::new();
    if let Some(b) = L.base.first() {
        let name = format!("{b}_torque");
        panels.push(Panel {
            title: format!("(a) base disturbance torque `{name}`"),
            unit: "Nm",
            lines: runs.iter().filter_map(|(m, tr)| series(tr, &name).map(|s| (m.to_string(), index(m), s))).collect(),
        });
    }
    let moving: Vec<usize> =
        sc.trajectory.joints.iter().zip(&L.driven).filter(|(j, _)| !j.pieces.is_empty()).map(|(_, &i)| i).collect();
    let mut lines = Vec::new();
    for &i in &moving {
        let name = format!("tau[{}]", L.actuated[i]);
        for (m, tr) in runs {
            if let Some(s) = series(tr, &name) {
                lines.push((format!("{m} {}", L.actuated[i]), index(m), s));
            }
        }
    }
    panels.push(Panel { title: "(b) driven joint torque".into(), unit: "Nm", lines });
    let comp_mode = runs.iter().find(|(m, _)| index(m) != 0).or(runs.first());
    if let Some((_, tr)) = comp_mode {
        let best = L.compensating.iter().copied().max_by(|&a, &b| {
            swing(tr, &format!("tau[{}]", L.actuated[a])).total_cmp(&swing(tr, &format!("tau[{}]", L.actuated[b])))
        });
        if let Some(i) = best {
            let name = format!("tau[{}]", L.actuated[i]);
            panels.push(Panel {
                title: format!("(c) compensating joint torque `{}`", L.actuated[i]),
                unit: "Nm",
                lines: runs
                    .iter()
                    .filter_map(|(m, tr)| series(tr, &name).map(|s| (m.to_string(), index(m), s)))
                    .collect(),
            });
        }
    }
    let mut lines = Vec::new();
    for sig in ["driven_error_norm", "compensating_error_norm"] {
        for (m, tr) in runs {
            if let Some(s) = series(tr, sig) {
                lines.push((format!("{m} {}", sig.trim_end_matches("_error_norm")), index(m), s));
            }
        }
    }
    panels.push(Panel { title: "(d) joint error norms".into(), unit: "rad", lines });

    let mut out = String::new();
    {
        let height = 260 * panels.len() as u32 + 40;
        let root = SVGBackend::with_string(&mut out, (900, height)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(&format!("{} — off (dashed) vs compensation (solid)", sc.name), ("sans-serif", 20))
            .map_err(e)?;
        let areas = root.split_evenly((panels.len(), 1));
        for (p, area) in panels.iter().zip(areas.iter()) {
            let t_end = sc.spec.scenario.duration;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (_, _, s) in &p.lines {
                for (_, v) in s {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
            }
            if !lo.is_finite() {
                (lo, hi) = (-1.0, 1.0);
            }
            let pad = ((hi - lo) * 0.08).max(1e-9);
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, ("sans-serif", 15))
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
                .map_err(e)?;
            chart.configure_mesh().x_desc("t [s]").y_desc(p.unit).light_line_style(WHITE.mix(0.0)).draw().map_err(e)?;
            for w in &sc.phases.windows {
                if w.name == "all" {
                    continue;
                }
                for x in [w.start, w.end] {
                    chart
                        .draw_series(LineSeries::new(vec![(x, lo - pad), (x, hi + pad)], BLACK.mix(0.15)))
                        .map_err(e)?;
                }
            }
            for (k, (label, mode, s)) in p.lines.iter().enumerate() {
                let c = color(*mode);
                let shade = c.mix(1.0 - 0.25 * (k / runs.len().max(1)).min(3) as f64);
                let style = ShapeStyle { color: shade, filled: false, stroke_width: 2 };
                if *mode == 0 {
                    chart.draw_series(DashedLineSeries::new(s.iter().copied(), 6, 4, style)).map_err(e)?
                } else {
                    chart.draw_series(LineSeries::new(s.iter().copied(), style)).map_err(e)?
                }
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    Ok(out)
}
