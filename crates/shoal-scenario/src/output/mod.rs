//! What `shoal run --out DIR` writes: `summary.json`, one CSV trajectory per vehicle, PNG plots
//! in the style of the paper's figures (reference vs each controller per axis, errors, control
//! outputs) and `report.md` with this run's RMSE beside the paper's Tables 3–5; [`sweep`]: what
//! `shoal sweep --out DIR` writes.

pub mod plot;
pub mod report;
pub mod sweep;

use std::fs;
use std::path::{Path, PathBuf};

use crate::error::ScenarioError;
use crate::load::Scenario;
use crate::runner::{LaneRecord, Run};
use crate::spec::{Axis, Controller, report_unit, to_report};
use crate::summary::RunSummary;

use plot::{Panel, Series};

fn write_err(file: &Path, e: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::Output {
        file: file.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes everything into `dir` (created if needed); returns the files written.
pub fn write_all(
    dir: &Path,
    scenario: &Scenario,
    run: &Run,
    summary: &RunSummary,
    command: &str,
) -> Result<Vec<PathBuf>, ScenarioError> {
    fs::create_dir_all(dir).map_err(|e| write_err(dir, e))?;
    let mut files = Vec::new();
    let json = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(|e| write_err(&json, e))?;
    fs::write(&json, text + "\n").map_err(|e| write_err(&json, e))?;
    files.push(json);
    for lane in run.lanes() {
        let path = dir.join(format!("{}.csv", lane.id()));
        write_csv(&path, scenario, lane)?;
        files.push(path);
    }
    let plots = write_plots(dir, scenario, run)?;
    files.extend(plots.iter().cloned());
    let report = dir.join("report.md");
    let md = report::markdown(scenario, summary, &plots, dir, command);
    fs::write(&report, md).map_err(|e| write_err(&report, e))?;
    files.push(report);
    Ok(files)
}

fn unit_label(axis: Axis) -> &'static str {
    report_unit(axis).as_str()
}

/// One CSV per vehicle: time, reference per tracked axis, what the controller used (estimate),
/// true pose and velocity, commanded and applied body wrench, thrust per thruster.
/// Distances in m, angles in deg, wrenches in N and N·m.
pub fn write_csv(path: &Path, scenario: &Scenario, lane: &LaneRecord) -> Result<(), ScenarioError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| write_err(path, e))?;
    let mut header = vec!["t_s".to_string()];
    for a in &lane.tracked {
        header.push(format!("ref_{a}_{}", unit_label(*a)));
    }
    for &a in &Axis::ALL {
        header.push(format!("est_{a}_{}", unit_label(a)));
    }
    for &a in &Axis::ALL {
        header.push(format!("true_{a}_{}", unit_label(a)));
    }
    for (k, name) in ["u", "v", "w"].iter().enumerate() {
        let _ = k;
        header.push(format!("true_{name}_m_s"));
    }
    for name in ["p", "q", "r"] {
        header.push(format!("true_{name}_deg_s"));
    }
    for c in ["x_n", "y_n", "z_n", "k_n_m", "m_n_m", "n_n_m"] {
        header.push(format!("cmd_{c}"));
    }
    for c in ["x_n", "y_n", "z_n", "k_n_m", "m_n_m", "n_n_m"] {
        header.push(format!("applied_{c}"));
    }
    let thrusters = &scenario.models[lane.vehicle()].thrusters;
    let n_thrust = lane.trace.first().map_or(0, |r| r.thrust_n.len());
    for j in 0..n_thrust {
        let name = thrusters.get(j).map_or(format!("{j}"), |t| t.name.clone());
        header.push(format!("thrust_{name}_n"));
    }
    w.write_record(&header).map_err(|e| write_err(path, e))?;
    for r in &lane.trace {
        let mut row: Vec<String> = vec![format!("{:.3}", r.t_s)];
        let num = |x: f64| format!("{x:.6}");
        for &a in &lane.tracked {
            row.push(num(to_report(a, r.reference[a.index()])));
        }
        for &a in &Axis::ALL {
            row.push(num(to_report(a, r.estimate[a.index()])));
        }
        for &a in &Axis::ALL {
            row.push(num(to_report(a, r.truth.eta[a.index()])));
        }
        for k in 0..3 {
            row.push(num(r.truth.nu[k]));
        }
        for k in 3..6 {
            row.push(num(r.truth.nu[k].to_degrees()));
        }
        row.extend(r.wrench_body.iter().map(|x| num(*x)));
        row.extend(r.achieved_body.iter().map(|x| num(*x)));
        row.extend(r.thrust_n.iter().map(|x| num(*x)));
        w.write_record(&row).map_err(|e| write_err(path, e))?;
    }
    w.flush().map_err(|e| write_err(path, e))
}

fn color(lane: &LaneRecord) -> plotters::style::RGBColor {
    if lane.variant().is_some() {
        return plot::OTHER;
    }
    match lane.controller() {
        Controller::Gsta => plot::GSTA,
        Controller::Bbsc => plot::BBSC,
        Controller::Pid => plot::PID,
        Controller::OpenLoop => plot::OTHER,
    }
}

const WRENCH_NAMES: [&str; 6] = ["X (N)", "Y (N)", "Z (N)", "K (N·m)", "M (N·m)", "N (N·m)"];

/// Per vehicle of the file and per tracked axis: `<id>-<axis>.png` with the reference and every
/// controller (like Figs. 5–8), the tracking error (Figs. 10, 14) and the control output
/// (Figs. 11, 15) stacked. Open-loop vehicles get their pose and thrusts.
pub fn write_plots(
    dir: &Path,
    scenario: &Scenario,
    run: &Run,
) -> Result<Vec<PathBuf>, ScenarioError> {
    let mut files = Vec::new();
    for (v, spec) in scenario.spec.vehicles.iter().enumerate() {
        let lanes: Vec<&LaneRecord> = run.lanes().filter(|l| l.vehicle() == v).collect();
        let Some(first) = lanes.first() else { continue };
        let axes: Vec<Axis> = if first.tracked.is_empty() {
            Axis::ALL.to_vec()
        } else {
            first.tracked.clone()
        };
        for axis in axes {
            let i = axis.index();
            let unit = unit_label(axis);
            let mut track = Vec::new();
            if !first.tracked.is_empty() {
                track.push(Series {
                    label: "reference",
                    color: plot::REFERENCE,
                    points: first
                        .trace
                        .iter()
                        .map(|r| (r.t_s, to_report(axis, r.reference[i])))
                        .collect(),
                    thin: true,
                });
            }
            let mut errors = Vec::new();
            let mut controls = Vec::new();
            for lane in &lanes {
                let label = lane.label();
                track.push(Series {
                    label,
                    color: color(lane),
                    points: lane
                        .trace
                        .iter()
                        .map(|r| (r.t_s, to_report(axis, r.truth.eta[i])))
                        .collect(),
                    thin: false,
                });
                if !lane.tracked.is_empty() {
                    errors.push(Series {
                        label,
                        color: color(lane),
                        points: lane
                            .trace
                            .iter()
                            .map(|r| {
                                let e = r.reference[i] - r.truth.eta[i];
                                let e = if axis.is_angle() {
                                    shoal_dynamics::wrap_angle(e)
                                } else {
                                    e
                                };
                                (r.t_s, to_report(axis, e))
                            })
                            .collect(),
                        thin: false,
                    });
                }
                controls.push(Series {
                    label,
                    color: color(lane),
                    points: lane
                        .trace
                        .iter()
                        .map(|r| (r.t_s, r.wrench_body[i]))
                        .collect(),
                    thin: false,
                });
            }
            let mut panels = vec![Panel {
                title: format!("{} — {} ({})", scenario.spec.name, axis, spec.id),
                x_label: "t (s)",
                y_label: format!("{axis} ({unit})"),
                series: track,
            }];
            if !errors.is_empty() {
                panels.push(Panel {
                    title: format!("tracking error, {axis}"),
                    x_label: "t (s)",
                    y_label: format!("e_{axis} ({unit})"),
                    series: errors,
                });
            }
            panels.push(Panel {
                title: format!("control output, body {}", WRENCH_NAMES[i]),
                x_label: "t (s)",
                y_label: WRENCH_NAMES[i].to_string(),
                series: controls,
            });
            let path = dir.join(format!("{}-{axis}.png", spec.id));
            plot::draw(&path, &panels).map_err(|e| write_err(&path, e))?;
            files.push(path);
        }
        // Horizontal path (the spiral of Fig. 4) when x and y are tracked.
        if first.tracked.contains(&Axis::X) && first.tracked.contains(&Axis::Y) {
            let mut series = vec![Series {
                label: "reference",
                color: plot::REFERENCE,
                points: first
                    .trace
                    .iter()
                    .map(|r| (r.reference[1], r.reference[0]))
                    .collect(),
                thin: true,
            }];
            for lane in &lanes {
                series.push(Series {
                    label: lane.label(),
                    color: color(lane),
                    points: lane
                        .trace
                        .iter()
                        .map(|r| (r.truth.eta[1], r.truth.eta[0]))
                        .collect(),
                    thin: false,
                });
            }
            let path = dir.join(format!("{}-xy.png", spec.id));
            plot::draw(
                &path,
                &[Panel {
                    title: format!("{} — horizontal path ({})", scenario.spec.name, spec.id),
                    x_label: "y, east (m)",
                    y_label: "x, north (m)".into(),
                    series,
                }],
            )
            .map_err(|e| write_err(&path, e))?;
            files.push(path);
        }
    }
    Ok(files)
}
