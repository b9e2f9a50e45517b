//! What `shoal sweep --out DIR` writes: `sweep.csv` (one row per run, lane and axis),
//! `sweep.json` (the grid, the statistics and the GSTA-against-BBSC comparisons), `sweep.md`
//! (the same as tables) and a PNG per base scenario, axis and grid parameter: RMSE against the
//! parameter, the mean over seeds joined by lines, whiskers from the lowest to the highest run,
//! one panel per value of the other parameters.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::Serialize;

use super::plot::{self, fonts_available};
use super::write_err;
use crate::error::ScenarioError;
use crate::spec::{Axis, Controller};
use crate::sweep::{Comparison, Failed, GridSpec, Param, Point, Report, Stat, Sweep};

/// Writes `sweep.csv`, `sweep.json`, `sweep.md` and the plots into `dir` (created if needed);
/// returns the files written. `command` is how to regenerate them (for `sweep.md`).
pub fn write_all(
    dir: &Path,
    sweep: &Sweep,
    report: &Report,
    command: &str,
) -> Result<Vec<PathBuf>, ScenarioError> {
    fs::create_dir_all(dir).map_err(|e| write_err(dir, e))?;
    let csv = dir.join("sweep.csv");
    write_csv(&csv, sweep, report)?;
    let json = dir.join("sweep.json");
    let text = serde_json::to_string_pretty(&SweepJson::new(sweep, report))
        .map_err(|e| write_err(&json, e))?;
    fs::write(&json, text + "\n").map_err(|e| write_err(&json, e))?;
    let md = dir.join("sweep.md");
    fs::write(&md, markdown(sweep, report, command)).map_err(|e| write_err(&md, e))?;
    let mut files = vec![csv, json, md];
    files.extend(write_plots(dir, sweep, report)?);
    Ok(files)
}

/// One row per run, lane and tracked axis (report units: m, deg).
pub fn write_csv(path: &Path, sweep: &Sweep, report: &Report) -> Result<(), ScenarioError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| write_err(path, e))?;
    w.write_record([
        "scenario",
        "vehicle",
        "lane",
        "controller",
        "model_error",
        "disturbance",
        "compute_delay_periods",
        "seed",
        "axis",
        "unit",
        "rmse",
        "iae",
        "max_abs",
        "effort",
        "chattering",
        "saturated_s",
        "completed",
    ])
    .map_err(|e| write_err(path, e))?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for s in &report.samples {
        let case = &sweep.cases[s.case];
        let p = &sweep.points[case.point];
        let m = &s.metrics;
        w.write_record([
            sweep.bases[case.base].spec.name.clone(),
            s.vehicle_id.clone(),
            s.lane_name.clone(),
            s.controller.to_string(),
            opt(p.model_error),
            opt(p.disturbance),
            opt(p.get(Param::ComputeDelayPeriods)),
            s.seed.to_string(),
            s.axis.to_string(),
            m.unit.as_str().to_string(),
            m.rmse.to_string(),
            m.iae.to_string(),
            m.max_abs.to_string(),
            m.effort.to_string(),
            m.chattering.to_string(),
            m.saturated_s.to_string(),
            s.completed.to_string(),
        ])
        .map_err(|e| write_err(path, e))?;
    }
    w.flush().map_err(|e| write_err(path, e))
}

/// `sweep.json`: nothing that depends on the machine, so equal seeds give equal files.
#[derive(Serialize)]
struct SweepJson<'a> {
    name: &'a str,
    description: &'a str,
    file: String,
    scenarios: Vec<String>,
    lanes: &'a [String],
    seeds: u32,
    first_seed: u64,
    duration_s: Option<f64>,
    grid: &'a GridSpec,
    points: &'a [Point],
    runs: usize,
    stats: &'a [Stat],
    comparisons: &'a [Comparison],
    failed: &'a [Failed],
}

impl<'a> SweepJson<'a> {
    fn new(sweep: &'a Sweep, report: &'a Report) -> Self {
        Self {
            name: &sweep.spec.name,
            description: &sweep.spec.description,
            file: sweep.file.display().to_string(),
            scenarios: (sweep.bases.iter())
                .map(|b| b.file.display().to_string())
                .collect(),
            lanes: &sweep.spec.lanes,
            seeds: sweep.spec.seeds,
            first_seed: sweep.spec.first_seed,
            duration_s: sweep.spec.duration_s,
            grid: &sweep.spec.grid,
            points: &sweep.points,
            runs: sweep.jobs().len(),
            stats: &report.stats,
            comparisons: &report.comparisons,
            failed: &report.failed,
        }
    }
}

/// The (base, vehicle, axis) triples of the report, in order.
fn panels_of(report: &Report) -> Vec<(usize, usize, Axis)> {
    let mut out: Vec<(usize, usize, Axis)> = Vec::new();
    for s in &report.stats {
        let k = (s.base, s.vehicle, s.axis);
        if !out.contains(&k) {
            out.push(k);
        }
    }
    out
}

/// `yaw-sine, yaw` (with the vehicle when the base has several).
fn heading(sweep: &Sweep, base: usize, vehicle: usize, axis: Axis) -> String {
    let spec = &sweep.bases[base].spec;
    if spec.vehicles.len() > 1 {
        format!("{} ({}), {axis}", spec.name, spec.vehicles[vehicle].id)
    } else {
        format!("{}, {axis}", spec.name)
    }
}

/// The point with these parameter values (each `Some` only for a swept parameter).
fn find_point(sweep: &Sweep, values: &[(Param, f64)]) -> Option<usize> {
    sweep
        .points
        .iter()
        .position(|p| values.iter().all(|&(k, v)| p.get(k) == Some(v)))
}

/// Every combination of the values of `params`.
fn combinations(params: &[(Param, Vec<f64>)]) -> Vec<Vec<(Param, f64)>> {
    let mut out = vec![Vec::new()];
    for (p, values) in params {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                values.iter().map(move |&v| {
                    let mut c = prefix.clone();
                    c.push((*p, v));
                    c
                })
            })
            .collect();
    }
    out
}

fn describe(values: &[(Param, f64)]) -> String {
    if values.is_empty() {
        return "the whole grid".into();
    }
    (values.iter())
        .map(|&(p, v)| p.show(v))
        .collect::<Vec<_>>()
        .join(", ")
}

/// How many points GSTA lane `g` is below BBSC lane `b` on one axis: (below, below in every
/// seed, points compared).
pub fn tally(
    report: &Report,
    base: usize,
    vehicle: usize,
    axis: Axis,
    g: &str,
    b: &str,
) -> (usize, usize, usize) {
    let cs: Vec<&Comparison> = (report.comparisons.iter())
        .filter(|c| {
            c.base == base && c.vehicle == vehicle && c.axis == axis && c.gsta == g && c.bbsc == b
        })
        .collect();
    let below = cs.iter().filter(|c| c.ratio < 1.0).count();
    let every = (cs.iter())
        .filter(|c| c.ratio < 1.0 && c.gsta_lower == c.paired)
        .count();
    (below, every, cs.len())
}

/// The pairs (GSTA lane, BBSC lane) compared, in lane order.
fn pairs(report: &Report) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for c in &report.comparisons {
        let k = (c.gsta.clone(), c.bbsc.clone());
        if !out.contains(&k) {
            out.push(k);
        }
    }
    out
}

/// The answer to "where does GSTA overtake BBSC": one line per scenario, axis and pair.
pub fn answer(sweep: &Sweep, report: &Report) -> String {
    let mut s = String::new();
    for (base, vehicle, axis) in panels_of(report) {
        for (g, b) in pairs(report) {
            let (below, every, n) = tally(report, base, vehicle, axis, &g, &b);
            if n == 0 {
                continue;
            }
            let _ = writeln!(
                s,
                "{}: {g} below {b} at {below} of {n} points ({every} of them in every seed)",
                heading(sweep, base, vehicle, axis)
            );
        }
    }
    s
}

/// The comparison tables: per scenario, axis and pair, a matrix over the first two grid
/// parameters (one per value of the others), each cell GSTA's mean RMSE over BBSC's and in how
/// many seeds GSTA was lower; bold where GSTA's mean is the lower.
pub fn comparison_tables(sweep: &Sweep, report: &Report) -> String {
    let params = sweep.params();
    let (rows, cols, rest) = match params.len() {
        0 => (None, None, Vec::new()),
        1 => (Some(params[0].clone()), None, Vec::new()),
        _ => (
            Some(params[0].clone()),
            Some(params[1].clone()),
            params[2..].to_vec(),
        ),
    };
    let mut s = String::new();
    for (base, vehicle, axis) in panels_of(report) {
        for (g, b) in pairs(report) {
            for fixed in combinations(&rest) {
                let _ = writeln!(
                    s,
                    "**{}: {g} / {b}**{}\n",
                    heading(sweep, base, vehicle, axis),
                    if fixed.is_empty() {
                        String::new()
                    } else {
                        format!(", {}", describe(&fixed))
                    }
                );
                let row_values = rows.as_ref().map_or(vec![None], |(_, v)| {
                    v.iter().copied().map(Some).collect::<Vec<_>>()
                });
                let col_values = cols.as_ref().map_or(vec![None], |(_, v)| {
                    v.iter().copied().map(Some).collect::<Vec<_>>()
                });
                let corner = match (&rows, &cols) {
                    (Some((r, _)), Some((c, _))) => format!("{} ↓ {} →", r.key(), c.key()),
                    (Some((r, _)), None) => r.key().to_string(),
                    _ => String::new(),
                };
                let _ = write!(s, "| {corner} |");
                for c in &col_values {
                    let _ = write!(s, " {} |", c.map_or("ratio".to_string(), |v| v.to_string()));
                }
                let _ = write!(s, "\n|---|");
                for _ in &col_values {
                    let _ = write!(s, "---:|");
                }
                s.push('\n');
                for r in &row_values {
                    let _ = write!(s, "| {} |", r.map_or("all".to_string(), |v| v.to_string()));
                    for c in &col_values {
                        let mut values = fixed.clone();
                        if let (Some((p, _)), Some(v)) = (&rows, r) {
                            values.push((*p, *v));
                        }
                        if let (Some((p, _)), Some(v)) = (&cols, c) {
                            values.push((*p, *v));
                        }
                        let cell = find_point(sweep, &values).and_then(|pi| {
                            report.comparisons.iter().find(|x| {
                                x.base == base
                                    && x.vehicle == vehicle
                                    && x.axis == axis
                                    && x.point == pi
                                    && x.gsta == g
                                    && x.bbsc == b
                            })
                        });
                        let text = match cell {
                            None => "—".to_string(),
                            Some(x) if x.ratio < 1.0 => {
                                format!("**{:.2}** ({}/{})", x.ratio, x.gsta_lower, x.paired)
                            }
                            Some(x) => format!("{:.2} ({}/{})", x.ratio, x.gsta_lower, x.paired),
                        };
                        let _ = write!(s, " {text} |");
                    }
                    s.push('\n');
                }
                s.push('\n');
            }
        }
    }
    s
}

/// Per scenario and axis: a row per grid point, each lane's mean ± std (min–max) over seeds.
pub fn stat_tables(sweep: &Sweep, report: &Report) -> String {
    let mut s = String::new();
    for (base, vehicle, axis) in panels_of(report) {
        let unit = (report.stats.iter())
            .find(|x| x.base == base && x.axis == axis)
            .map_or("", |x| x.unit.as_str());
        let _ = writeln!(
            s,
            "**{} ({unit}): RMSE mean ± std (min–max) over seeds**\n",
            heading(sweep, base, vehicle, axis)
        );
        let _ = write!(s, "| point |");
        for l in &sweep.spec.lanes {
            let _ = write!(s, " {l} |");
        }
        let _ = write!(s, "\n|---|");
        for _ in &sweep.spec.lanes {
            let _ = write!(s, "---:|");
        }
        s.push('\n');
        for (pi, p) in sweep.points.iter().enumerate() {
            let _ = write!(s, "| {} |", p.describe());
            for li in 0..sweep.spec.lanes.len() {
                let cell = match report.stat(base, vehicle, axis, li, pi) {
                    Some(x) => {
                        let failsafe = if x.completed < x.n {
                            format!(", {} failsafe", x.n - x.completed)
                        } else {
                            String::new()
                        };
                        format!(
                            "{:.3} ± {:.3} ({:.3}–{:.3}{failsafe})",
                            x.mean, x.std, x.min, x.max
                        )
                    }
                    None => "—".into(),
                };
                let _ = write!(s, " {cell} |");
            }
            s.push('\n');
        }
        s.push('\n');
    }
    s
}

/// `sweep.md`.
pub fn markdown(sweep: &Sweep, report: &Report, command: &str) -> String {
    let spec = &sweep.spec;
    let mut s = String::new();
    let _ = writeln!(s, "# Sweep `{}`\n", spec.name);
    if !spec.description.is_empty() {
        let _ = writeln!(s, "{}\n", spec.description);
    }
    let _ = writeln!(s, "Regenerate: `{command}`\n");
    let grid: Vec<String> = (sweep.params().iter())
        .map(|(p, v)| format!("{} {v:?}", p.key()))
        .collect();
    let _ = writeln!(
        s,
        "{} base scenario(s), {} grid points ({}), seeds {}–{}: {} runs; lanes {}.\n",
        sweep.bases.len(),
        sweep.points.len(),
        if grid.is_empty() {
            "none swept".into()
        } else {
            grid.join("; ")
        },
        spec.first_seed,
        spec.first_seed + u64::from(spec.seeds) - 1,
        sweep.jobs().len(),
        spec.lanes.join(", ")
    );
    if !report.failed.is_empty() {
        let _ = writeln!(s, "Runs that stopped:\n");
        for f in &report.failed {
            let _ = writeln!(
                s,
                "- {} at {}, seed {}: {}",
                f.scenario,
                sweep.points[f.point].describe(),
                f.seed,
                f.message
            );
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Where GSTA's RMSE is below BBSC's\n");
    let _ = writeln!(s, "```\n{}```\n", answer(sweep, report));
    let _ = writeln!(
        s,
        "Each cell: GSTA's mean RMSE / BBSC's over the same seeds (below 1, in bold: GSTA lower), \
         and in how many of the seeds GSTA's was the lower.\n"
    );
    s.push_str(&comparison_tables(sweep, report));
    let _ = writeln!(s, "## RMSE\n");
    s.push_str(&stat_tables(sweep, report));
    s
}

/// A lane's colour: the paper's for the plain controllers, others for variants.
fn lane_color(sweep: &Sweep, stat: &Stat) -> RGBColor {
    let plain = sweep.bases[stat.base]
        .spec
        .controllers
        .iter()
        .any(|c| c.as_str() == stat.lane_name);
    if plain {
        return match stat.controller {
            Controller::Gsta => plot::GSTA,
            Controller::Bbsc => plot::BBSC,
            Controller::Pid => plot::PID,
            Controller::OpenLoop => plot::OTHER,
        };
    }
    const VARIANTS: [RGBColor; 4] = [
        RGBColor(140, 40, 170),
        RGBColor(0, 140, 150),
        RGBColor(140, 90, 40),
        plot::OTHER,
    ];
    // The n-th variant among the sweep's lanes gets the n-th colour.
    let n = (sweep.spec.lanes[..stat.lane].iter())
        .filter(|l| {
            let controller = [Controller::Gsta, Controller::Bbsc, Controller::Pid];
            !controller.iter().any(|c| c.as_str() == l.as_str())
        })
        .count();
    VARIANTS[n % VARIANTS.len()]
}

/// Per base scenario, vehicle, tracked axis and grid parameter with at least three values (or
/// every parameter, when none has three): `<scenario>-<axis>-<parameter>.png`.
pub fn write_plots(
    dir: &Path,
    sweep: &Sweep,
    report: &Report,
) -> Result<Vec<PathBuf>, ScenarioError> {
    let params = sweep.params();
    let long: Vec<usize> = (0..params.len())
        .filter(|&i| params[i].1.len() >= 3)
        .collect();
    let xs: Vec<usize> = if long.is_empty() {
        (0..params.len()).collect()
    } else {
        long
    };
    let mut files = Vec::new();
    for (base, vehicle, axis) in panels_of(report) {
        for &xi in &xs {
            let (param, values) = &params[xi];
            let others: Vec<(Param, Vec<f64>)> = (params.iter().enumerate())
                .filter(|&(i, _)| i != xi)
                .map(|(_, p)| p.clone())
                .collect();
            let spec = &sweep.bases[base].spec;
            let name = if spec.vehicles.len() > 1 {
                format!(
                    "{}-{}-{axis}-{}.png",
                    spec.name,
                    spec.vehicles[vehicle].id,
                    param.key().replace('_', "-")
                )
            } else {
                format!("{}-{axis}-{}.png", spec.name, param.key().replace('_', "-"))
            };
            let path = dir.join(name);
            let cols = match others.len() {
                0 => 1,
                1 if others[0].1.len() >= 4 => 2,
                1 => 1,
                _ => others[others.len() - 1].1.len(),
            };
            draw_param(
                &path,
                sweep,
                report,
                (base, vehicle, axis),
                *param,
                values,
                &combinations(&others),
                cols,
            )
            .map_err(|e| write_err(&path, e))?;
            files.push(path);
        }
    }
    Ok(files)
}

#[allow(clippy::too_many_arguments)]
fn draw_param(
    path: &Path,
    sweep: &Sweep,
    report: &Report,
    (base, vehicle, axis): (usize, usize, Axis),
    param: Param,
    values: &[f64],
    panels: &[Vec<(Param, f64)>],
    cols: usize,
) -> Result<(), String> {
    let text = fonts_available();
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let (pw, ph) = (560u32, 340u32);
    let title_h = if text { 40 } else { 0 };
    let (w, h) = (pw * cols as u32, ph * rows as u32 + title_h);
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    // The drawing borrows the buffer until the end of this block.
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let unit = (report.stats.iter())
            .find(|x| x.base == base && x.axis == axis)
            .map_or("", |x| x.unit.as_str());
        let body = if text {
            let (top, body) = root.split_vertically(title_h);
            top.titled(
                &format!(
                    "{}: RMSE vs {} (mean over seeds, whiskers min–max)",
                    heading(sweep, base, vehicle, axis),
                    param.label()
                ),
                ("sans-serif", 22),
            )
            .map_err(|e| e.to_string())?;
            body
        } else {
            root.clone()
        };
        let areas = body.split_evenly((rows, cols));
        let (x_lo, x_hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let span = (x_hi - x_lo).max(1e-9);
        let (x0, x1) = (x_lo - 0.06 * span, x_hi + 0.06 * span);
        let n_lanes = sweep.spec.lanes.len();
        for (k, (fixed, area)) in panels.iter().zip(areas.iter()).enumerate() {
            // Every lane's (x, stat) in this panel.
            let mut lines: Vec<(usize, Vec<(f64, &Stat)>)> = Vec::new();
            for li in 0..n_lanes {
                let mut pts = Vec::new();
                for &v in values {
                    let mut q = fixed.clone();
                    q.push((param, v));
                    if let Some(pi) = find_point(sweep, &q)
                        && let Some(st) = report.stat(base, vehicle, axis, li, pi)
                    {
                        pts.push((v, st));
                    }
                }
                if !pts.is_empty() {
                    lines.push((li, pts));
                }
            }
            let y_hi = (lines.iter())
                .flat_map(|(_, p)| p.iter().map(|(_, s)| s.max))
                .filter(|y| y.is_finite())
                .fold(0.0f64, f64::max);
            let y1 = if y_hi > 0.0 { y_hi * 1.08 } else { 1.0 };
            let mut builder = ChartBuilder::on(area);
            builder.margin(10);
            if text {
                builder
                    .caption(describe(fixed), ("sans-serif", 16))
                    .x_label_area_size(34)
                    .y_label_area_size(56);
            } else {
                builder.x_label_area_size(8).y_label_area_size(8);
            }
            let mut chart = builder
                .build_cartesian_2d(x0..x1, 0.0..y1)
                .map_err(|e| e.to_string())?;
            let mut mesh = chart.configure_mesh();
            // Bold grid lines only: the fine ones cost more bytes than they help at this size.
            mesh.max_light_lines(0);
            if text {
                mesh.x_desc(param.label())
                    .y_desc(format!("RMSE {axis} ({unit})"))
                    .label_style(("sans-serif", 13));
            } else {
                mesh.x_labels(0).y_labels(0);
            }
            mesh.draw().map_err(|e| e.to_string())?;
            for (li, pts) in &lines {
                let color = lane_color(sweep, pts[0].1);
                // Lanes side by side around each x, so that the whiskers do not hide each other.
                let dx = (*li as f64 - (n_lanes as f64 - 1.0) / 2.0) * 0.012 * span;
                let style = color.stroke_width(2);
                let drawn = chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(|(x, s)| (x + dx, s.mean)),
                        style,
                    ))
                    .map_err(|e| e.to_string())?;
                if text && k == 0 {
                    drawn
                        .label(sweep.spec.lanes[*li].as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                }
                chart
                    .draw_series(pts.iter().map(|(x, s)| {
                        PathElement::new(
                            vec![(x + dx, s.min), (x + dx, s.max)],
                            color.stroke_width(1),
                        )
                    }))
                    .map_err(|e| e.to_string())?;
                chart
                    .draw_series(
                        pts.iter()
                            .map(|(x, s)| Circle::new((x + dx, s.mean), 3, color.filled())),
                    )
                    .map_err(|e| e.to_string())?;
            }
            if text && k == 0 {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.3))
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    encode_png(path, w, h, &buf)
}

/// An RGB buffer as a PNG at the best compression.
fn encode_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), String> {
    let file = fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())
}
