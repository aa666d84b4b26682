#![allow(non_snake_case)]
//! SVG figures.
//!
//! [`svg`]: one scenario in the style of the paper's Fig. 4, mode `off` red
//! dashed and the others solid, the phases as labelled bands:
//! - one panel per base coordinate: its spring torque (force on a prismatic
//!   coordinate) or, where it has no spring (stiffness 0, a free-floating
//!   base), its deflection in rad or m, since its torque is identically zero;
//! - the driven joints' torques;
//! - the compensating joints' torques: every joint when there are at most
//!   [`EVERY_JOINT_UP_TO`], else the norm ‖τ_c‖ and the three joints with the
//!   largest swing (in the first compensating mode);
//! - the driven and compensating error norms.
//!
//! [`tradeoff_svg`]: one sweep, a metric against each swept parameter, one
//! line per mode.
//!
//! Lines are thinned to at most [`BUCKETS`] × 4 points (first, min, max and
//! last of each bucket), which keeps every peak a reader could see at this
//! width and keeps a 20 s run's figure as small as a 1.5 s one.

use std::fmt::Write as _;

use plotters::prelude::*;

use crate::fmt::sig4;
use crate::report::Sweep;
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

/// Phase band fills, in the order of the scenario's phases.
const BANDS: [RGBColor; 4] =
    [RGBColor(255, 236, 179), RGBColor(200, 230, 201), RGBColor(187, 222, 251), RGBColor(225, 190, 231)];

/// Compensating joints shown one by one up to this many; beyond, the norm and the top three.
pub const EVERY_JOINT_UP_TO: usize = 4;

/// Thinning buckets per line: the plot area is ~800 px wide, so a bucket is
/// ~4 px and its four points keep its extremes (400 buckets doubled the
/// figures' size, 0.4 MB for set 1, with nothing more to see).
pub const BUCKETS: usize = 200;

const WIDTH: u32 = 1100;
const PANEL_HEIGHT: u32 = 240;
/// The strip right of each time panel that holds its legend: a legend inside
/// the plot covers the lines, and with four modes times three joints (set 1's
/// compensating panel) it ran out of the panel.
const LEGEND_WIDTH: u32 = 220;
/// The strip for an (x, y) panel's legend, which names modes only.
const XY_LEGEND_WIDTH: u32 = 110;

fn color(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// (label, mode index, shade, (t, value) points).
struct Line {
    label: String,
    mode: usize,
    shade: usize,
    points: Vec<(f64, f64)>,
}

struct Panel {
    title: String,
    unit: String,
    lines: Vec<Line>,
}

fn e<E: std::fmt::Debug>(x: E) -> String {
    format!("plot: {x:?}")
}

/// First, min, max and last of each of `buckets` equal time buckets, in time order.
pub fn thin(points: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if points.len() <= 4 * buckets || buckets == 0 {
        return points.to_vec();
    }
    let per = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(4 * buckets);
    for chunk in points.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let mut idx = vec![0, lo, hi, chunk.len() - 1];
        idx.sort_unstable();
        idx.dedup();
        out.extend(idx.into_iter().map(|i| chunk[i]));
    }
    out
}

fn series(tr: &Trace, name: &str) -> Option<Vec<(f64, f64)>> {
    let x = tr.signal(name)?;
    let pts: Vec<(f64, f64)> = tr.t.iter().copied().zip(x.iter().copied()).filter(|(_, v)| v.is_finite()).collect();
    Some(thin(&pts, BUCKETS))
}

fn swing(tr: &Trace, name: &str) -> f64 {
    tr.signal(name)
        .map(|x| {
            let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
            hi - lo
        })
        .unwrap_or(0.0)
}

/// The panels of one base coordinate: torque, or deflection where it has no spring.
fn base_panel(sc: &Scenario, runs: &[(&str, &Trace)], k: usize, index: &dyn Fn(&str) -> usize) -> Panel {
    let b = &sc.layout.base[k];
    let coordinate = sc.truth.base.iter().find(|c| &c.joint == b);
    let prismatic = sc
        .truth
        .body_index(b)
        .is_some_and(|i| sc.truth.bodies[i].joint_type == rns_controller::model::JointType::Prismatic);
    let springless = coordinate.is_some_and(|c| c.stiffness == 0.0);
    let (signal, what, unit) = match (springless, prismatic) {
        (true, true) => (format!("{b}_deflection"), "deflection, no spring", "m"),
        (true, false) => (format!("{b}_deflection"), "deflection, no spring", "rad"),
        (false, true) => (format!("{b}_torque"), "spring force", "N"),
        (false, false) => (format!("{b}_torque"), "spring torque", "Nm"),
    };
    Panel {
        title: format!("base {b}: {what} ({signal})"),
        unit: unit.into(),
        lines: runs
            .iter()
            .filter_map(|(m, tr)| {
                series(tr, &signal).map(|points| Line { label: m.to_string(), mode: index(m), shade: 0, points })
            })
            .collect(),
    }
}

/// One line per (joint, mode) of `tau[joint]`.
fn joint_lines(sc: &Scenario, runs: &[(&str, &Trace)], joints: &[usize], index: &dyn Fn(&str) -> usize) -> Vec<Line> {
    let mut lines = Vec::new();
    for (shade, &i) in joints.iter().enumerate() {
        let name = format!("tau[{}]", sc.layout.actuated[i]);
        for (m, tr) in runs {
            if let Some(points) = series(tr, &name) {
                lines.push(Line { label: format!("{m} {}", sc.layout.actuated[i]), mode: index(m), shade, points });
            }
        }
    }
    lines
}

/// The compensating panels: every joint, or the norm and the three with the largest swing.
fn compensating_panels(sc: &Scenario, runs: &[(&str, &Trace)], index: &dyn Fn(&str) -> usize) -> Vec<Panel> {
    let L = &sc.layout;
    if L.compensating.is_empty() {
        return Vec::new();
    }
    if L.compensating.len() <= EVERY_JOINT_UP_TO {
        return vec![Panel {
            title: "compensating joint torques".into(),
            unit: "Nm".into(),
            lines: joint_lines(sc, runs, &L.compensating, index),
        }];
    }
    let norm = Panel {
        title: format!("compensating torque norm ‖τ_c‖ over {} joints", L.compensating.len()),
        unit: "Nm".into(),
        lines: runs
            .iter()
            .filter_map(|(m, tr)| {
                series(tr, "compensating_torque_norm").map(|points| Line {
                    label: m.to_string(),
                    mode: index(m),
                    shade: 0,
                    points,
                })
            })
            .collect(),
    };
    let by = runs.iter().find(|(m, _)| index(m) != 0).or(runs.first());
    let mut top: Vec<usize> = L.compensating.clone();
    if let Some((_, tr)) = by {
        top.sort_by(|&a, &b| {
            swing(tr, &format!("tau[{}]", L.actuated[b])).total_cmp(&swing(tr, &format!("tau[{}]", L.actuated[a])))
        });
    }
    top.truncate(3);
    let names: Vec<&str> = top.iter().map(|&i| L.actuated[i].as_str()).collect();
    let joints = Panel {
        title: format!("the three compensating joints with the largest torque swing: {}", names.join(", ")),
        unit: "Nm".into(),
        lines: joint_lines(sc, runs, &top, index),
    };
    vec![norm, joints]
}

/// Render the scenario's figure to a string.
pub fn svg(sc: &Scenario, runs: &[(&str, &Trace)]) -> Result<String, String> {
    let index = |m: &str| sc.modes.iter().position(|x| x == m).unwrap_or(0);
    let L = &sc.layout;
    let mut panels: Vec<Panel> = (0..L.base.len()).map(|k| base_panel(sc, runs, k, &index)).collect();
    let moving: Vec<usize> =
        sc.trajectory.joints.iter().zip(&L.driven).filter(|(j, _)| !j.pieces.is_empty()).map(|(_, &i)| i).collect();
    panels.push(Panel {
        title: "driven joint torques".into(),
        unit: "Nm".into(),
        lines: joint_lines(sc, runs, &moving, &index),
    });
    panels.extend(compensating_panels(sc, runs, &index));
    let mut lines = Vec::new();
    for (shade, sig) in ["driven_error_norm", "compensating_error_norm"].iter().enumerate() {
        for (m, tr) in runs {
            if let Some(points) = series(tr, sig) {
                lines.push(Line {
                    label: format!("{m} {}", sig.trim_end_matches("_error_norm")),
                    mode: index(m),
                    shade,
                    points,
                });
            }
        }
    }
    panels.push(Panel { title: "joint error norms ‖q_des − q‖".into(), unit: "rad".into(), lines });
    for (k, p) in panels.iter_mut().enumerate() {
        p.title = format!("({}) {}", (b'a' + k as u8) as char, p.title);
    }
    let bands: Vec<(String, f64, f64)> =
        sc.phases.windows.iter().filter(|w| w.name != "all").map(|w| (w.name.clone(), w.start, w.end)).collect();
    let title = format!("{}: off dashed, compensation solid", sc.name);
    render(&title, &panels, &bands, sc.spec.scenario.duration, "t [s]", runs.len())
}

/// Draw stacked panels sharing an x range.
fn render(
    title: &str,
    panels: &[Panel],
    bands: &[(String, f64, f64)],
    x_end: f64,
    x_desc: &str,
    modes: usize,
) -> Result<String, String> {
    let mut out = String::new();
    {
        let height = PANEL_HEIGHT * panels.len() as u32 + 40;
        let root = SVGBackend::with_string(&mut out, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
        let areas = root.split_evenly((panels.len(), 1));
        for (p, area) in panels.iter().zip(areas.iter()) {
            draw_panel(area, p, bands, x_end, x_desc)?;
        }
        root.present().map_err(e)?;
    }
    Ok(compact(&out, modes > 1))
}

/// The SVG made smaller without changing what it draws: each polyline
/// without its repeated points and the inner points of straight runs
/// (plotters writes whole-pixel coordinates, so a flat stretch of a line is
/// many points on one row); with `dash_first`, the first mode's lines (and
/// its legend sample) dashed by `stroke-dasharray` on one polyline, where
/// plotters' dashed series writes a polyline per dash (785 of them in the
/// set-1 figure).
pub fn compact(svg: &str, dash_first: bool) -> String {
    let first = PALETTE[0];
    let dashed = format!("stroke=\"#{:02X}{:02X}{:02X}\"", first.0, first.1, first.2);
    let mut out = String::with_capacity(svg.len());
    let mut rest = svg;
    while let Some(i) = rest.find("<polyline ") {
        out.push_str(&rest[..i]);
        let end = rest[i..].find("/>").map_or(rest.len(), |e| i + e + 2);
        let element = &rest[i..end];
        rest = &rest[end..];
        let Some(p) = element.find(" points=\"") else {
            out.push_str(element);
            continue;
        };
        let (head, tail) = element.split_at(p);
        let body = &tail[" points=\"".len()..];
        let close = body.find('"').unwrap_or(body.len());
        if dash_first && head.contains(&dashed) {
            out.push_str(&head.replacen(&dashed, &format!("{dashed} stroke-dasharray=\"6 4\""), 1));
        } else {
            out.push_str(head);
        }
        out.push_str(" points=\"");
        out.push_str(&simplify(&body[..close]));
        out.push_str(&body[close..]);
    }
    out.push_str(rest);
    out
}

/// `x,y x,y …` without repeated points and the inner points of straight,
/// same-direction runs.
fn simplify(points: &str) -> String {
    let parsed: Option<Vec<(i64, i64)>> = points
        .split_whitespace()
        .map(|p| p.split_once(',').and_then(|(x, y)| Some((x.parse().ok()?, y.parse().ok()?))))
        .collect();
    let Some(mut pts) = parsed else { return points.to_string() };
    pts.dedup();
    let mut keep: Vec<(i64, i64)> = Vec::with_capacity(pts.len());
    for p in pts {
        if let [.., a, b] = keep[..] {
            let (u, v) = ((b.0 - a.0, b.1 - a.1), (p.0 - b.0, p.1 - b.1));
            // Collinear and onward (not doubling back): b lies on the segment a–p.
            if u.0 * v.1 == u.1 * v.0 && u.0 * v.0 + u.1 * v.1 > 0 {
                keep.pop();
            }
        }
        keep.push(p);
    }
    let mut s = String::with_capacity(keep.len() * 8);
    for (x, y) in keep {
        let _ = write!(s, "{x},{y} ");
    }
    s
}

/// An axis label: 4 significant digits, and 0 for a tick that is zero but
/// for rounding (`4.337e-19` on a ±0.002 axis).
fn tick(v: f64, span: f64) -> String {
    if v.abs() < 1e-9 * span.abs() {
        "0".into()
    } else {
        sig4(v)
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
    bands: &[(String, f64, f64)],
    x_end: f64,
    x_desc: &str,
) -> Result<(), String> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in &p.lines {
        for (_, v) in &l.points {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-12 * hi.abs().max(lo.abs()).max(1e-300));
    let (y0, y1) = (lo - pad, hi + 2.5 * pad);
    let (plot, legend) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(LEGEND_WIDTH));
    let mut chart = ChartBuilder::on(&plot)
        .caption(&p.title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_end, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(p.unit.as_str())
        .y_label_formatter(&|v| tick(*v, y1 - y0))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e)?;
    for (k, (name, a, b)) in bands.iter().enumerate() {
        let fill = BANDS[k % BANDS.len()].mix(0.45).filled();
        chart.draw_series(std::iter::once(Rectangle::new([(*a, y0), (*b, y1)], fill))).map_err(e)?;
        let row = (k % 2) as f64;
        let y = y1 - (0.05 + 0.07 * row) * (y1 - y0);
        chart
            .draw_series(std::iter::once(Text::new(name.clone(), (*a + 0.005 * x_end, y), ("sans-serif", 11))))
            .map_err(e)?;
    }
    let mut entries = Vec::new();
    for l in &p.lines {
        let c = color(l.mode);
        let shade = c.mix(1.0 - 0.22 * (l.shade.min(3)) as f64);
        let style = ShapeStyle { color: shade, filled: false, stroke_width: if l.shade == 0 { 2 } else { 1 } };
        // Mode 0 is dashed by `compact` (one polyline, not one per dash).
        chart.draw_series(LineSeries::new(l.points.iter().copied(), style)).map_err(e)?;
        entries.push((l.label.as_str(), style));
    }
    draw_legend(&legend, &entries)
}

/// A legend in its own strip beside the plot: a sample line and the label
/// per entry, top down, closer together when there are many.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(&str, ShapeStyle)],
) -> Result<(), String> {
    const TOP: i32 = 34;
    let room = area.dim_in_pixel().1 as i32 - TOP - 20;
    let step = (room / entries.len().max(1) as i32).clamp(8, 15);
    for (k, (label, style)) in entries.iter().enumerate() {
        let y = TOP + step * k as i32;
        area.draw(&PathElement::new(vec![(4, y), (24, y)], *style)).map_err(e)?;
        area.draw(&Text::new(label.to_string(), (30, y - 6), ("sans-serif", 11))).map_err(e)?;
    }
    Ok(())
}

/// What the compensation costs: how far the compensating subsystem moves.
pub const COST_METRIC: &str = "compensating_displacement_norm.peak_abs.all";

/// One sweep's trade-off figure: per swept parameter, the sweep's metric and
/// the compensating displacement against the parameter, one line per mode.
pub fn tradeoff_svg(sweep: &Sweep) -> Result<String, String> {
    let Some(first) = sweep.cases.first() else { return Err("plot: a sweep without cases".into()) };
    let metric = crate::report::sweep_metric(first.0).ok_or("plot: the sweep has no metric")?;
    let modes: Vec<&String> = {
        let mut m: Vec<&String> = first.0.modes.keys().collect();
        m.sort_by_key(|x| (x.as_str() != "off", x.as_str()));
        m
    };
    let mut out = String::new();
    {
        let rows = [metric.as_str(), COST_METRIC];
        let cols = sweep.params.len().max(1);
        let height = PANEL_HEIGHT * rows.len() as u32 + 40;
        let width = WIDTH.max((450 + XY_LEGEND_WIDTH) * cols as u32);
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                &format!("{}: trade-off over {} cases, off dashed", sweep.name, sweep.cases.len()),
                ("sans-serif", 20),
            )
            .map_err(e)?;
        let areas = root.split_evenly((rows.len(), cols));
        for (r, m) in rows.iter().enumerate() {
            for (c, param) in sweep.params.iter().enumerate() {
                let area = &areas[r * cols + c];
                let mut lines = Vec::new();
                for (k, mode) in modes.iter().enumerate() {
                    let mut pts: Vec<(f64, f64)> = sweep
                        .cases
                        .iter()
                        .filter_map(|(sc, values)| {
                            let y = sc.modes.get(*mode)?.metrics.get(*m).copied()?;
                            y.is_finite().then_some((values[c], y))
                        })
                        .collect();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    lines.push(Line { label: mode.to_string(), mode: k, shade: 0, points: pts });
                }
                // One parameter: lines through the cases in its order. Several
                // varied together (a random mismatch): points only, since a
                // line through one parameter's order would zig-zag with the others.
                let title = if cols == 1 { format!("{m} against {param}") } else { m.to_string() };
                draw_xy(area, &title, param, &lines, cols == 1)?;
            }
        }
        root.present().map_err(e)?;
    }
    Ok(compact(&out, modes.len() > 1 && modes[0] == "off"))
}

/// A panel of (x, y) lines with markers.
fn draw_xy<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    lines: &[Line],
    joined: bool,
) -> Result<(), String> {
    let pts = lines.iter().flat_map(|l| l.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let (px, py) = (((x1 - x0) * 0.05).max(1e-9), ((y1 - y0) * 0.1).max(1e-12 * y1.abs().max(1e-300)));
    let (plot, legend) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(XY_LEGEND_WIDTH));
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 13))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .x_label_formatter(&|v| tick(*v, x1 - x0 + 2.0 * px))
        .y_label_formatter(&|v| tick(*v, y1 - y0 + 2.0 * py))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e)?;
    let mut entries = Vec::new();
    for l in lines {
        let style = ShapeStyle { color: color(l.mode).to_rgba(), filled: false, stroke_width: 2 };
        let points = if joined { l.points.clone() } else { Vec::new() };
        chart.draw_series(LineSeries::new(points, style)).map_err(e)?;
        let fill = color(l.mode).filled();
        chart.draw_series(l.points.iter().map(|p| Circle::new(*p, 3, fill))).map_err(e)?;
        entries.push((l.label.as_str(), style));
    }
    draw_legend(&legend, &entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compacting_drops_only_points_on_straight_runs_and_dashes_the_first_mode() {
        assert_eq!(simplify("1,5 2,5 2,5 3,5 9,5 9,6 9,9 8,9 "), "1,5 9,5 9,9 8,9 ");
        // A line that doubles back keeps its turning point; a diagonal run collapses.
        assert_eq!(simplify("1,1 5,1 3,1 "), "1,1 5,1 3,1 ");
        assert_eq!(simplify("0,0 1,1 2,2 3,3 3,4 "), "0,0 3,3 3,4 ");
        let svg = "<svg><polyline fill=\"none\" stroke=\"#D62728\" points=\"1,1 2,1 3,1 \"/>\
                   <polyline stroke=\"#1F77B4\" points=\"1,1 2,2 3,3 \"/><text>1,1</text></svg>";
        assert_eq!(
            compact(svg, true),
            "<svg><polyline fill=\"none\" stroke=\"#D62728\" stroke-dasharray=\"6 4\" points=\"1,1 3,1 \"/>\
             <polyline stroke=\"#1F77B4\" points=\"1,1 3,3 \"/><text>1,1</text></svg>"
        );
        assert!(!compact(svg, false).contains("dasharray"));
    }

    #[test]
    fn thinning_keeps_every_peak_and_the_ends() {
        let pts: Vec<(f64, f64)> = (0..20_000).map(|i| (i as f64, ((i * 7919) % 1000) as f64)).collect();
        let t = thin(&pts, 100);
        assert!(t.len() <= 400, "{}", t.len());
        assert_eq!(t.first(), pts.first());
        assert_eq!(t.last(), pts.last());
        let max = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert_eq!((max(&t), min(&t)), (max(&pts), min(&pts)));
        assert!(t.windows(2).all(|w| w[0].0 < w[1].0), "time order");
        assert_eq!(thin(&pts[..50], 100), pts[..50].to_vec(), "short lines are kept whole");
    }
}
