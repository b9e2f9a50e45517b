//! `shoal plan MISSION [--json]`: a mission file planned and checked, without a fleet
//! (`shoal_shore::Plan`, `shoal_shore::deconflict`).
//!
//! Prints per vehicle how its path was made, its start (the deconfliction delay after the
//! common start epoch), duration, length, top speed and acceleration, hull and limits; the
//! closest approach of every pair and when; each conflict (pair, time, distance); and every
//! limit a path exceeds (vehicle, limit, time). With `--json`, one JSON object
//! (`docs/contracts/plan.schema.json`). Exit code 0 when the shore would send the plan, 3 when
//! it would refuse it (a conflict or a limit), 1 on an error in the file.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;
use shoal_shore::deconflict::{self, Conflict, Separation, Settings, Strategy, Track};
use shoal_shore::limits::{LimitsSpec, Refusal};
use shoal_shore::mission::{Origin, PlannedVehicle};
use shoal_shore::plan::epoch::StartEpoch;
use shoal_shore::{Mission, Plan};

use crate::CommandResult;

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The mission file (TOML), e.g. scenarios/missions/survey-four-bluerov2.toml
    #[arg(value_name = "MISSION")]
    pub mission: PathBuf,
    /// One JSON object on stdout (docs/contracts/plan.schema.json) instead of tables
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum StartOut {
    /// The fleet time at which the shore plans, plus `lead_s`.
    Lead {
        lead_s: f64,
    },
    Utc {
        utc: String,
        unix_s: f64,
    },
}

#[derive(Serialize)]
struct LimitsOut<'a> {
    #[serde(flatten)]
    spec: &'a LimitsSpec,
    from: &'a std::collections::BTreeMap<String, String>,
}

#[derive(Serialize)]
struct VehicleOut<'a> {
    id: &'a str,
    #[serde(flatten)]
    origin: &'a Origin,
    /// Axes the path drives.
    axes: Vec<&'static str>,
    /// Deconfliction delay: the path starts this long after the common start epoch, s.
    start_s: f64,
    duration_s: f64,
    /// When the path ends, s after the common start epoch.
    end_s: f64,
    length_m: f64,
    max_speed_m_s: f64,
    max_speed_t_s: f64,
    max_accel_m_s2: f64,
    max_accel_t_s: f64,
    /// False: bounds, not exact values (a sine among the axes).
    exact: bool,
    /// Most knots of one axis.
    knots: usize,
    hull_radius_m: f64,
    station_ne_m: Option<[f64; 2]>,
    /// x_d at the start and at the end (`null` for an axis the path does not drive).
    start_ned_m: [Option<f64>; 3],
    end_ned_m: [Option<f64>; 3],
    /// `null`: none known on shore (the vehicle's own check only).
    limits: Option<LimitsOut<'a>>,
}

#[derive(Serialize)]
struct SpareOut<'a> {
    id: &'a str,
    /// Where it waits (the mission file's `start_ned_m`), m.
    start_ned_m: Option<[f64; 3]>,
    hull_radius_m: f64,
}

#[derive(Serialize)]
struct DeconflictionOut<'a> {
    strategy: Strategy,
    safety_distance_m: f64,
    sample_s: f64,
    /// The conflict the strategy could not resolve.
    refused: Option<&'a Conflict>,
}

#[derive(Serialize)]
struct PlanOut<'a> {
    mission: &'a str,
    fleet: &'a str,
    file: String,
    description: &'a str,
    start: StartOut,
    /// The shore would send this plan: no conflict left, no limit exceeded.
    accepted: bool,
    /// When the last path ends, s after the common start epoch.
    end_s: f64,
    vehicles: Vec<VehicleOut<'a>>,
    /// Vehicles that wait to take over a lost vehicle's lanes.
    spares: Vec<SpareOut<'a>>,
    deconfliction: DeconflictionOut<'a>,
    pairs: &'a [Separation],
    conflicts: &'a [Conflict],
    refusals: &'a [Refusal],
}

fn knots(v: &PlannedVehicle) -> usize {
    v.axes
        .iter()
        .map(|(_, r)| match r {
            shoal_msgs::Reference::PiecewiseLinear { knots }
            | shoal_msgs::Reference::Spline { knots, .. } => knots.len(),
            _ => 1,
        })
        .max()
        .unwrap_or(0)
}

fn position(v: &PlannedVehicle, tau: f64) -> [Option<f64>; 3] {
    let r = &v.references;
    let at = |x: &Option<shoal_control::Reference>| x.as_ref().map(|x| x.sample(tau).value);
    [at(&r.x), at(&r.y), at(&r.z)]
}

fn vehicle_out<'a>(v: &'a PlannedVehicle, shift_s: f64) -> VehicleOut<'a> {
    let k = &v.kinematics;
    VehicleOut {
        id: v.id.as_str(),
        origin: &v.origin,
        axes: v.axes.iter().map(|(a, _)| a.name()).collect(),
        start_s: shift_s,
        duration_s: v.duration_s,
        end_s: shift_s + v.duration_s,
        length_m: k.length_m,
        max_speed_m_s: k.speed.value,
        max_speed_t_s: k.speed.t_s,
        max_accel_m_s2: k.accel.value,
        max_accel_t_s: k.accel.t_s,
        exact: k.exact,
        knots: knots(v),
        hull_radius_m: v.hull_radius_m,
        station_ne_m: v.station_ne_m,
        start_ned_m: position(v, 0.0),
        end_ned_m: position(v, v.duration_s),
        limits: (!v.limits.is_empty()).then_some(LimitsOut {
            spec: &v.limits.spec,
            from: &v.limits.from,
        }),
    }
}

pub fn run(args: &PlanArgs) -> CommandResult {
    let plan = Plan::load(&args.mission)?;
    let m: &Mission = &plan.mission;
    let tracks: Vec<Track> = m.vehicles.iter().map(Track::from).collect();
    let settings = Settings::from(&m.deconfliction);
    let outcome = deconflict::plan(&tracks, &settings);
    let pairs = deconflict::separations(&tracks, &outcome.shifts_s, &settings);
    let conflicts = deconflict::conflicts(&tracks, &outcome.shifts_s, &settings);
    // With `off` the conflicts are reported but do not refuse the plan.
    let accepted = plan.refusals.is_empty()
        && outcome.refused.is_none()
        && (settings.strategy == Strategy::Off || conflicts.is_empty());
    let vehicles: Vec<VehicleOut> = m
        .vehicles
        .iter()
        .zip(&outcome.shifts_s)
        .map(|(v, &s)| vehicle_out(v, s))
        .collect();
    let out = PlanOut {
        mission: m.id.as_str(),
        fleet: m.fleet.as_str(),
        file: args.mission.display().to_string(),
        description: &m.description,
        start: match &m.start {
            StartEpoch::Lead { lead_s } => StartOut::Lead { lead_s: *lead_s },
            StartEpoch::Utc { unix_s, text } => StartOut::Utc {
                utc: text.clone(),
                unix_s: *unix_s,
            },
        },
        accepted,
        end_s: vehicles.iter().map(|v| v.end_s).fold(0.0, f64::max),
        vehicles,
        spares: m
            .spares
            .iter()
            .map(|s| SpareOut {
                id: s.id.as_str(),
                start_ned_m: s.start().ned_m,
                hull_radius_m: s.hull_radius_m(),
            })
            .collect(),
        deconfliction: DeconflictionOut {
            strategy: settings.strategy,
            safety_distance_m: settings.safety_distance_m,
            sample_s: settings.sample_s,
            refused: outcome.refused.as_ref(),
        },
        pairs: &pairs,
        conflicts: &conflicts,
        refusals: &plan.refusals,
    };
    let mut stdout = std::io::stdout().lock();
    if args.json {
        writeln!(stdout, "{}", serde_json::to_string(&out)?)?;
    } else {
        print_text(&mut stdout, &out)?;
    }
    stdout.flush()?;
    Ok(if accepted {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_owned(), |x| format!("{x:.digits$}"))
}

fn print_text(w: &mut impl Write, p: &PlanOut) -> std::io::Result<()> {
    writeln!(
        w,
        "mission `{}` (fleet `{}`) from {}",
        p.mission, p.fleet, p.file
    )?;
    if !p.description.is_empty() {
        writeln!(w, "  {}", p.description)?;
    }
    match &p.start {
        StartOut::Lead { lead_s } => writeln!(
            w,
            "start: the fleet time the shore plans at + {lead_s} s; last path ends {:.1} s after",
            p.end_s
        )?,
        StartOut::Utc { utc, unix_s } => writeln!(
            w,
            "start: {utc} (Unix {unix_s} s); last path ends {:.1} s after",
            p.end_s
        )?,
    }
    writeln!(
        w,
        "\n{:<12} {:<14} {:>8} {:>9} {:>9} {:>9} {:>8} {:>9} {:>6} {:>6} {:>8}  limits",
        "vehicle",
        "pattern",
        "start s",
        "duration",
        "length m",
        "speed m/s",
        "at s",
        "acc m/s²",
        "hull m",
        "knots",
        "dev m"
    )?;
    for v in &p.vehicles {
        let limits = match &v.limits {
            None => "none on shore".to_owned(),
            Some(l) => {
                let mut from: Vec<&str> = l.from.values().map(String::as_str).collect();
                from.sort_unstable();
                from.dedup();
                from.join(", ")
            }
        };
        writeln!(
            w,
            "{:<12} {:<14} {:>8.1} {:>9.1} {:>9.1} {:>9.3} {:>8.1} {:>9.3} {:>6.2} {:>6} {:>8}  {limits}",
            v.id,
            v.origin.pattern,
            v.start_s,
            v.duration_s,
            v.length_m,
            v.max_speed_m_s,
            v.max_speed_t_s,
            v.max_accel_m_s2,
            v.hull_radius_m,
            v.knots,
            opt(v.origin.deviation_m, 4),
        )?;
    }
    for s in &p.spares {
        let at = s.start_ned_m.map_or("where it is".to_owned(), |[n, e, d]| {
            format!("at ({n}, {e}, {d}) m")
        });
        writeln!(
            w,
            "{:<12} spare: waits {at} (hull {:.2} m) to take over a lost vehicle's lanes",
            s.id, s.hull_radius_m
        )?;
    }
    writeln!(
        w,
        "\ndeconfliction: {} between hulls {} m, compared every {} s",
        serde_json::to_value(p.deconfliction.strategy)
            .ok()
            .and_then(|s| s.as_str().map(str::to_owned))
            .unwrap_or_default(),
        p.deconfliction.safety_distance_m,
        p.deconfliction.sample_s
    )?;
    writeln!(
        w,
        "{:<12} {:<12} {:>10} {:>9} {:>10} {:>10}",
        "a", "b", "closest m", "at s", "needed m", "bound m"
    )?;
    for s in p.pairs {
        writeln!(
            w,
            "{:<12} {:<12} {:>10.3} {:>9.1} {:>10.3} {:>10.3}{}",
            s.a.as_str(),
            s.b.as_str(),
            s.min_distance_m,
            s.t_s,
            s.required_m,
            s.lower_bound_m,
            if s.lower_bound_m < s.required_m {
                "  too close"
            } else {
                ""
            }
        )?;
    }
    if let Some(c) = p.deconfliction.refused {
        writeln!(w, "\nREFUSED by deconfliction: {c}")?;
    }
    for c in p.conflicts {
        writeln!(w, "conflict: {c}")?;
    }
    for r in p.refusals {
        writeln!(w, "REFUSED: {r}")?;
    }
    writeln!(
        w,
        "\n{}",
        if p.accepted {
            "the shore would send this plan"
        } else {
            "the shore would refuse this plan"
        }
    )
}
