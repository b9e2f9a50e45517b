//! Deconfliction: no two vehicles of a mission closer than a safety distance. A pure function
//! of the planned paths.
//!
//! Every vehicle's planned position at fleet time t (t = 0 at the common start epoch, shift
//! s_i ≥ 0 for vehicle i) is p_i(t) = x_d(clamp(t − s_i, 0, T_i)): before its start a vehicle
//! holds x_d(0), after its duration T_i it holds x_d(T_i) — what the agent does. A coordinate
//! the path does not drive is taken from the vehicle's station (`station_ne_m` for north and
//! east); one that is known for neither vehicle of a pair is assumed equal (the worst case), so
//! two vehicles that drive only depth and have no station are separated by depth alone.
//!
//! Paths are compared every `sample_s` over the whole mission. Between two samples two
//! vehicles approach by at most (v_i + v_j)·h/2 (v = the bound of the planned speed), so a
//! pair passes only if every sampled distance is at least `safety_distance_m` plus that margin:
//! the check is conservative, never optimistic.
//!
//! Strategies: `reject` refuses a mission with any conflict; `time-shift` delays vehicles, in
//! mission order, by the smallest multiple of `shift_step_s` (up to `max_shift_s`) that clears
//! every vehicle before it, and refuses the mission if none does; `off` checks nothing (the
//! vehicles cannot meet: each lane of a scenario run has its own copy of the tank).

use serde::{Deserialize, Serialize};
use shoal_control::ReferenceSet;
use shoal_msgs::VehicleId;

/// What to do with paths that come too close.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// Refuse the mission.
    Reject,
    /// Delay later vehicles' starts.
    TimeShift,
    /// No check: the vehicles cannot meet (separate tanks, as the lanes of `shoal run`).
    Off,
}

/// The settings (the mission's `[deconfliction]` table, validated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub safety_distance_m: f64,
    pub strategy: Strategy,
    pub max_shift_s: f64,
    pub shift_step_s: f64,
    pub sample_s: f64,
}

impl From<&crate::mission::DeconflictionSpec> for Settings {
    fn from(s: &crate::mission::DeconflictionSpec) -> Self {
        Self {
            safety_distance_m: s.safety_distance_m,
            strategy: s.strategy,
            max_shift_s: s.max_shift_s,
            shift_step_s: s.shift_step_s,
            sample_s: s.sample_s,
        }
    }
}

/// One vehicle's planned motion.
#[derive(Debug, Clone, Copy)]
pub struct Track<'a> {
    pub vehicle: &'a VehicleId,
    pub references: &'a ReferenceSet,
    pub duration_s: f64,
    pub station_ne_m: Option<[f64; 2]>,
    /// Upper bound of the planned speed, m/s.
    pub max_speed_m_s: f64,
}

impl<'a> From<&'a crate::mission::PlannedVehicle> for Track<'a> {
    fn from(v: &'a crate::mission::PlannedVehicle) -> Self {
        Self {
            vehicle: &v.id,
            references: &v.references,
            duration_s: v.duration_s,
            station_ne_m: v.station_ne_m,
            max_speed_m_s: v.max_speed_m_s,
        }
    }
}

impl Track<'_> {
    /// Planned (north, east, down) at mission time `t_s` with the start delayed by `shift_s`;
    /// `None` where neither the path nor the station says.
    pub fn position(&self, t_s: f64, shift_s: f64) -> [Option<f64>; 3] {
        let tau = (t_s - shift_s).clamp(0.0, self.duration_s);
        let r = self.references;
        let at = |x: &Option<shoal_control::Reference>| x.as_ref().map(|r| r.sample(tau).value);
        [
            at(&r.x).or(self.station_ne_m.map(|s| s[0])),
            at(&r.y).or(self.station_ne_m.map(|s| s[1])),
            at(&r.z),
        ]
    }
}

/// Distance over the coordinates both positions know; unknown ones count as equal.
pub fn distance(a: [Option<f64>; 3], b: [Option<f64>; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(a, b)| match (a, b) {
            (Some(a), Some(b)) => (a - b) * (a - b),
            _ => 0.0,
        })
        .sum::<f64>()
        .sqrt()
}

/// Two vehicles too close.
#[derive(Debug, Clone, PartialEq)]
pub struct Conflict {
    pub a: VehicleId,
    pub b: VehicleId,
    /// Mission time of the closest sampled approach, s after the common start epoch.
    pub t_s: f64,
    pub distance_m: f64,
    /// What the pair had to keep (safety distance plus the sampling margin), m.
    pub required_m: f64,
    /// The delay `b` had when it failed (the largest tried, under `time-shift`).
    pub shift_s: f64,
}

impl std::fmt::Display for Conflict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}` and `{}` come within {:.2} m of each other at t = {:.1} s after the start (at least {:.2} m required",
            self.a, self.b, self.distance_m, self.t_s, self.required_m
        )?;
        if self.shift_s > 0.0 {
            write!(
                f,
                "; no delay of `{}` up to {} s clears it",
                self.b, self.shift_s
            )?;
        }
        f.write_str(")")
    }
}

/// The closest approach of two tracks with the given delays, if it violates the distance.
fn check_pair(a: &Track, sa: f64, b: &Track, sb: f64, s: &Settings) -> Option<Conflict> {
    let h = s.sample_s;
    let required = s.safety_distance_m + (a.max_speed_m_s + b.max_speed_m_s) * h / 2.0;
    let end = (sa + a.duration_s).max(sb + b.duration_s);
    let steps = (end / h).ceil() as usize;
    let mut worst: Option<(f64, f64)> = None;
    for k in 0..=steps {
        let t = (k as f64 * h).min(end);
        let d = distance(a.position(t, sa), b.position(t, sb));
        if d < required && worst.is_none_or(|(_, w)| d < w) {
            worst = Some((t, d));
        }
    }
    worst.map(|(t_s, distance_m)| Conflict {
        a: a.vehicle.clone(),
        b: b.vehicle.clone(),
        t_s,
        distance_m,
        required_m: required,
        shift_s: sb,
    })
}

/// The start delay of every track (in order), or the conflict that refuses the mission.
pub fn deconflict(tracks: &[Track], s: &Settings) -> Result<Vec<f64>, Conflict> {
    if s.strategy == Strategy::Off {
        return Ok(vec![0.0; tracks.len()]);
    }
    let mut shifts: Vec<f64> = Vec::with_capacity(tracks.len());
    for (i, track) in tracks.iter().enumerate() {
        let first_conflict = |shift: f64, shifts: &[f64]| {
            tracks[..i]
                .iter()
                .zip(shifts)
                .find_map(|(other, &so)| check_pair(other, so, track, shift, s))
        };
        let Some(conflict) = first_conflict(0.0, &shifts) else {
            shifts.push(0.0);
            continue;
        };
        if s.strategy == Strategy::Reject {
            return Err(conflict);
        }
        let tries = (s.max_shift_s / s.shift_step_s + 1e-9).floor() as usize;
        let mut last = conflict;
        let mut found = None;
        for k in 1..=tries {
            let shift = k as f64 * s.shift_step_s;
            match first_conflict(shift, &shifts) {
                None => {
                    found = Some(shift);
                    break;
                }
                Some(c) => last = c,
            }
        }
        match found {
            Some(shift) => shifts.push(shift),
            None => return Err(last),
        }
    }
    Ok(shifts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{prop, prop_assert, proptest};
    use shoal_control::Reference;

    fn id(s: &str) -> VehicleId {
        VehicleId::new(s).unwrap()
    }

    fn settings(strategy: Strategy) -> Settings {
        Settings {
            safety_distance_m: 1.0,
            strategy,
            max_shift_s: 30.0,
            shift_step_s: 1.0,
            sample_s: 0.1,
        }
    }

    fn ramp(v0: f64, slope: f64) -> Option<Reference> {
        Some(Reference::Ramp {
            value_at_zero: v0,
            slope_per_s: slope,
        })
    }

    fn konst(v: f64) -> Option<Reference> {
        Some(Reference::Constant { value: v })
    }

    /// Two vehicles crossing: one runs north along y = 0, the other east along x = 0, both pass
    /// the origin at t = 5 s.
    fn crossing() -> (ReferenceSet, ReferenceSet) {
        (
            ReferenceSet {
                x: ramp(-5.0, 1.0),
                y: konst(0.0),
                z: konst(2.0),
                ..Default::default()
            },
            ReferenceSet {
                x: konst(0.0),
                y: ramp(-5.0, 1.0),
                z: konst(2.0),
                ..Default::default()
            },
        )
    }

    fn track<'a>(v: &'a VehicleId, r: &'a ReferenceSet, speed: f64) -> Track<'a> {
        Track {
            vehicle: v,
            references: r,
            duration_s: 10.0,
            station_ne_m: None,
            max_speed_m_s: speed,
        }
    }

    #[test]
    fn separated_paths_pass_unshifted() {
        let (a, b) = (id("a"), id("b"));
        let ra = ReferenceSet {
            z: konst(1.0),
            ..Default::default()
        };
        let rb = ReferenceSet {
            z: konst(3.0),
            ..Default::default()
        };
        let tracks = [track(&a, &ra, 0.0), track(&b, &rb, 0.0)];
        assert_eq!(
            deconflict(&tracks, &settings(Strategy::Reject)).unwrap(),
            [0.0, 0.0]
        );
    }

    #[test]
    fn crossing_paths_are_rejected_with_the_pair_named() {
        let (a, b) = (id("north"), id("east"));
        let (ra, rb) = crossing();
        let tracks = [track(&a, &ra, 1.0), track(&b, &rb, 1.0)];
        let c = deconflict(&tracks, &settings(Strategy::Reject)).unwrap_err();
        assert_eq!((c.a.as_str(), c.b.as_str()), ("north", "east"));
        assert!((c.t_s - 5.0).abs() < 1e-9 && c.distance_m < 1e-9, "{c:?}");
        let text = c.to_string();
        assert!(
            text.contains("`north` and `east`") && text.contains("t = 5.0 s"),
            "{text}"
        );
    }

    #[test]
    fn off_lets_crossing_paths_through_unshifted() {
        let (a, b) = (id("north"), id("east"));
        let (ra, rb) = crossing();
        let tracks = [track(&a, &ra, 1.0), track(&b, &rb, 1.0)];
        assert_eq!(
            deconflict(&tracks, &settings(Strategy::Off)).unwrap(),
            [0.0, 0.0]
        );
    }

    #[test]
    fn crossing_paths_are_time_shifted_just_enough() {
        let (a, b) = (id("north"), id("east"));
        let (ra, rb) = crossing();
        let tracks = [track(&a, &ra, 1.0), track(&b, &rb, 1.0)];
        let s = settings(Strategy::TimeShift);
        let shifts = deconflict(&tracks, &s).unwrap();
        assert_eq!(shifts[0], 0.0);
        // With a delay δ, the closest approach is δ/√2 (at t = 5 + δ/2): δ ≥ √2 · (1 + 0.1).
        assert_eq!(shifts[1], 2.0, "{shifts:?}");
        assert!(check_pair(&tracks[0], 0.0, &tracks[1], 1.0, &s).is_some());
        // And the shifted plan really is clear, on a fine grid.
        let fine = Settings {
            sample_s: 0.001,
            ..s
        };
        for k in 0..=20_000 {
            let t = k as f64 * 0.001;
            let d = distance(tracks[0].position(t, 0.0), tracks[1].position(t, 2.0));
            assert!(d >= fine.safety_distance_m, "t = {t}: {d}");
        }
    }

    #[test]
    fn time_shift_gives_up_past_the_largest_delay() {
        let (a, b) = (id("a"), id("b"));
        // Both hold the same point: no delay helps.
        let r = ReferenceSet {
            z: konst(2.0),
            ..Default::default()
        };
        let tracks = [track(&a, &r, 0.0), track(&b, &r, 0.0)];
        let c = deconflict(&tracks, &settings(Strategy::TimeShift)).unwrap_err();
        assert_eq!(c.shift_s, 30.0);
        assert!(c.to_string().contains("no delay of `b` up to 30 s"), "{c}");
    }

    #[test]
    fn stations_separate_depth_only_vehicles_and_unknowns_are_the_worst_case() {
        let (a, b) = (id("a"), id("b"));
        let r = ReferenceSet {
            z: konst(2.0),
            yaw: konst(1.0),
            ..Default::default()
        };
        let mut ta = track(&a, &r, 0.0);
        let mut tb = track(&b, &r, 0.0);
        let s = settings(Strategy::Reject);
        assert!(
            deconflict(&[ta, tb], &s).is_err(),
            "no stations: same x-y assumed"
        );
        ta.station_ne_m = Some([0.0, 0.0]);
        assert!(
            deconflict(&[ta, tb], &s).is_err(),
            "one station is not enough"
        );
        tb.station_ne_m = Some([0.0, 1.5]);
        assert_eq!(deconflict(&[ta, tb], &s).unwrap(), [0.0, 0.0]);
        assert_eq!(
            distance(
                [Some(0.0), None, Some(3.0)],
                [Some(4.0), Some(9.0), Some(0.0)]
            ),
            5.0
        );
    }

    #[test]
    fn later_vehicles_clear_every_earlier_one() {
        // Three vehicles through the origin at t = 5 s: north along y = 0, east along x = 0,
        // and north-east along the diagonal. Each later one must clear all before it.
        let ids = [id("a"), id("b"), id("c")];
        let (ra, rb) = crossing();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let rc = ReferenceSet {
            x: ramp(-5.0 * h, h),
            y: ramp(-5.0 * h, h),
            z: konst(2.0),
            ..Default::default()
        };
        let tracks = [
            track(&ids[0], &ra, 1.0),
            track(&ids[1], &rb, 1.0),
            track(&ids[2], &rc, 1.0),
        ];
        let s = settings(Strategy::TimeShift);
        let shifts = deconflict(&tracks, &s).unwrap();
        assert_eq!(shifts[..2], [0.0, 2.0]);
        assert!(shifts[2] > 0.0, "{shifts:?}");
        for i in 0..3 {
            for j in 0..i {
                assert!(check_pair(&tracks[j], shifts[j], &tracks[i], shifts[i], &s).is_none());
            }
        }
    }

    proptest! {
        /// Whatever the paths, an accepted plan keeps every pair apart at every sample of a
        /// grid ten times finer than the planner's.
        #[test]
        fn accepted_plans_keep_the_distance(
            x0 in prop::collection::vec(-5.0f64..5.0, 3),
            vx in prop::collection::vec(-0.5f64..0.5, 3),
            y0 in prop::collection::vec(-5.0f64..5.0, 3),
            depth in prop::collection::vec(0.5f64..3.0, 3),
        ) {
            let ids: Vec<VehicleId> = (0..3).map(|i| id(&format!("v{i}"))).collect();
            let sets: Vec<ReferenceSet> = (0..3)
                .map(|i| ReferenceSet {
                    x: ramp(x0[i], vx[i]),
                    y: konst(y0[i]),
                    z: konst(depth[i]),
                    ..Default::default()
                })
                .collect();
            let tracks: Vec<Track> = (0..3).map(|i| track(&ids[i], &sets[i], vx[i].abs())).collect();
            let s = settings(Strategy::TimeShift);
            if let Ok(shifts) = deconflict(&tracks, &s) {
                let end = shifts.iter().cloned().fold(0.0, f64::max) + 10.0;
                let n = (end / 0.01) as usize;
                for k in 0..=n {
                    let t = k as f64 * 0.01;
                    for i in 0..3 {
                        for j in 0..i {
                            let d = distance(tracks[i].position(t, shifts[i]), tracks[j].position(t, shifts[j]));
                            prop_assert!(d >= s.safety_distance_m, "{i},{j} at t = {t}: {d} ({shifts:?})");
                        }
                    }
                }
            }
        }
    }
}
