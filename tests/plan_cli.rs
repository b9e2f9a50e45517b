//! `shoal plan` as a planner uses it: the real binary on the shipped missions and on missions
//! that must be refused, its JSON against the contract `docs/contracts/plan.schema.json`, its
//! exit codes and its errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

use crate::support::scratch;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn shoal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run shoal")
}

fn validator() -> jsonschema::Validator {
    let path = root().join("docs/contracts/plan.schema.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read the contract {}: {e}", path.display()));
    let schema: Value = serde_json::from_str(&text).expect("the contract is JSON");
    jsonschema::validator_for(&schema).expect("the contract is a valid JSON Schema")
}

/// stdout is one JSON object valid against the contract.
fn plan_json(out: &Output) -> Value {
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.trim_end().lines().count(), 1, "one line: {stdout}");
    let value: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    let errors: Vec<String> = validator()
        .iter_errors(&value)
        .map(|e| e.to_string())
        .collect();
    assert!(errors.is_empty(), "{errors:?}\n{value:#}");
    value
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {v}"))
}

#[test]
fn the_contract_rejects_what_it_should() {
    let v = validator();
    assert!(!v.is_valid(&serde_json::json!({})));
    assert!(!v.is_valid(&serde_json::json!({
        "mission": "m", "fleet": "f", "file": "m.toml", "description": "",
        "start": {"kind": "lead"}, "accepted": true, "end_s": 1.0, "vehicles": [],
        "deconfliction": {"strategy": "sideways", "safety_distance_m": 1.0, "sample_s": 0.1, "refused": null},
        "pairs": [], "conflicts": [], "refusals": []
    })));
}

#[test]
fn the_four_vehicle_survey_is_planned_and_clear() {
    let out = shoal(&[
        "plan",
        "scenarios/missions/survey-four-bluerov2.toml",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let p = plan_json(&out);
    assert_eq!(p["accepted"], true);
    assert_eq!(p["start"]["kind"], "lead");
    let vehicles = p["vehicles"].as_array().unwrap();
    assert_eq!(vehicles.len(), 4);
    for v in vehicles {
        assert_eq!(v["pattern"], "lawnmower");
        assert_eq!(v["survey"], 0);
        // Limits and hull from the agent file.
        assert_eq!(
            v["limits"]["from"]["max_speed_m_s"],
            "agent file fleet/survey-bluerov2-agent.toml"
        );
        assert!((num(v, "hull_radius_m") - 0.3886).abs() < 1e-3);
        assert!(num(v, "max_speed_m_s") <= num(&v["limits"], "max_speed_m_s"));
        // Two 11 m lanes, a half circle and a 1.8 m approach.
        let length = num(v, "length_m");
        assert!(length > 24.0 && length < 26.0, "{length}");
        assert_eq!(v["start_s"], 0.0);
        assert_eq!(v["start_ned_m"][2], 0.5);
        assert_eq!(v["end_ned_m"][2], 1.5);
    }
    let pairs = p["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 6);
    for s in pairs {
        assert!(num(s, "lower_bound_m") >= num(s, "required_m"), "{s}");
    }
    // Neighbours are 2 m apart throughout (translated copies of one route).
    let closest = pairs
        .iter()
        .map(|s| num(s, "min_distance_m"))
        .fold(f64::INFINITY, f64::min);
    assert!((closest - 2.0).abs() < 1e-6, "{closest}");
    assert_eq!(p["conflicts"], serde_json::json!([]));
    assert_eq!(p["refusals"], serde_json::json!([]));
}

#[test]
fn every_shipped_mission_plans() {
    let dir = root().join("scenarios/missions");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let rel = path
            .strip_prefix(root())
            .unwrap()
            .to_str()
            .unwrap()
            .to_owned();
        let out = shoal(&["plan", &rel, "--json"]);
        assert!(
            out.status.success(),
            "{rel}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let p = plan_json(&out);
        assert_eq!(p["accepted"], true, "{rel}");
        n += 1;
    }
    assert!(n >= 5, "{n}");
}

const CROSSING: &str = r#"
mission = "crossing"
fleet = "lab"

[deconfliction]
safety_distance_m = 0.5
strategy = "reject"

[[vehicles]]
id = "north"
hull_radius_m = 0.4
pattern = { kind = "transit", heading_rad = 0.0, waypoints = [[0.0, -5.0, 0.0, 1.0], [40.0, 5.0, 0.0, 1.0]] }

[[vehicles]]
id = "east"
hull_radius_m = 0.4
pattern = { kind = "transit", heading_rad = 1.57, waypoints = [[0.0, 0.0, -5.0, 1.0], [40.0, 0.0, 5.0, 1.0]] }
"#;

#[test]
fn a_conflict_is_reported_with_pair_time_and_distance() {
    let dir = scratch("plan-conflict");
    let file = dir.join("crossing.toml");
    std::fs::write(&file, CROSSING).unwrap();
    let out = shoal(&["plan", file.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(3), "{out:?}");
    let p = plan_json(&out);
    assert_eq!(p["accepted"], false);
    let c = &p["deconfliction"]["refused"];
    assert_eq!(
        (c["a"].as_str(), c["b"].as_str()),
        (Some("north"), Some("east"))
    );
    // Both cross the origin at t = 20 s (symmetric clamped splines).
    assert!((num(c, "t_s") - 20.0).abs() < 1e-6, "{c}");
    assert!(num(c, "distance_m") < 1e-6);
    assert!(num(c, "required_m") > 1.3);
    assert_eq!(p["conflicts"].as_array().unwrap().len(), 1);
    let pair = &p["pairs"][0];
    assert!(num(pair, "min_distance_m") < 1e-6 && num(pair, "required_m") == 1.3);

    // Time-shifted instead: accepted, the second vehicle later.
    std::fs::write(&file, CROSSING.replace("\"reject\"", "\"time-shift\"")).unwrap();
    let out = shoal(&["plan", file.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{out:?}");
    let p = plan_json(&out);
    assert!(num(&p["vehicles"][1], "start_s") > 0.0);
    assert!(num(&p["pairs"][0], "lower_bound_m") >= 1.3);

    // The table says the same in words.
    std::fs::write(&file, CROSSING).unwrap();
    let out = shoal(&["plan", file.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("REFUSED by deconfliction: `north` and `east` come within 0.00 m of each other at t = 20.0 s"), "{text}");
    assert!(text.contains("the shore would refuse this plan"), "{text}");
}

#[test]
fn a_path_beyond_its_limits_is_refused_naming_vehicle_limit_and_time() {
    let dir = scratch("plan-limits");
    let file = dir.join("fast.toml");
    let text = format!(
        "{}\n[limits]\nmax_speed_m_s = 0.3\n",
        CROSSING.replace("\"reject\"", "\"time-shift\"")
    );
    std::fs::write(&file, &text).unwrap();
    let out = shoal(&["plan", file.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(3), "{out:?}");
    let p = plan_json(&out);
    let r = p["refusals"].as_array().unwrap();
    // 10 m in 40 s from rest to rest: 0.375 m/s at τ = 20 s, for both.
    assert_eq!(r.len(), 2, "{r:?}");
    assert_eq!(r[0]["vehicle"], "north");
    assert_eq!(r[0]["limit"], "max_speed_m_s");
    assert_eq!(r[0]["from"], "[limits]");
    assert!((num(&r[0], "value") - 0.375).abs() < 1e-9, "{}", r[0]);
    assert!((num(&r[0], "t_s") - 20.0).abs() < 1e-6);
    assert!(
        r[0]["detail"]
            .as_str()
            .unwrap()
            .contains("between waypoints 0 and 1")
    );
    // The shore itself refuses to load it, naming the same.
    let out = shoal(&["shore", "--mission", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("vehicles[0]: 2 path limit(s) exceeded, nothing is sent"),
        "{err}"
    );
    assert!(
        err.contains("`north`: the speed reaches 0.3750 m/s at τ = 20.00 s"),
        "{err}"
    );
}

#[test]
fn an_absolute_start_is_printed_as_utc_and_unix_time() {
    let dir = scratch("plan-utc");
    let file = dir.join("utc.toml");
    let text = CROSSING.replace("\"reject\"", "\"time-shift\"").replace(
        "fleet = \"lab\"",
        "fleet = \"lab\"\nstart_utc = 2025-07-01T11:30:00+02:00",
    );
    std::fs::write(&file, text).unwrap();
    let out = shoal(&["plan", file.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{out:?}");
    let p = plan_json(&out);
    assert_eq!(p["start"]["kind"], "utc");
    assert_eq!(p["start"]["utc"], "2025-07-01T11:30:00+02:00");
    // `date -u -d 2025-07-01T09:30:00Z +%s`
    assert_eq!(p["start"]["unix_s"], 1_751_362_200.0);
}

#[test]
fn a_bad_file_names_file_line_and_field() {
    let dir = scratch("plan-bad");
    let file = dir.join("bad.toml");
    std::fs::write(
        &file,
        CROSSING.replace("[40.0, 5.0, 0.0, 1.0]", "[0.0, 5.0, 0.0, 1.0]"),
    )
    .unwrap();
    let out = shoal(&["plan", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "bad.toml:12: vehicles[0].pattern.waypoints[1][0]: waypoint times must increase"
        ),
        "{err}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn a_spare_is_listed_apart_without_a_path() {
    let out = shoal(&["plan", "scenarios/fleet/spare/mission.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let p = plan_json(&out);
    let ids: Vec<&str> = p["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["rov1", "rov2"]);
    let spares = p["spares"].as_array().unwrap();
    assert_eq!(spares.len(), 1);
    assert_eq!(spares[0]["id"], "rov3");
    assert_eq!(
        spares[0]["start_ned_m"],
        serde_json::json!([-1.25, 4.0, 0.5])
    );
    let text = shoal(&["plan", "scenarios/fleet/spare/mission.toml"]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("rov3         spare: waits at (-1.25, 4, 0.5) m"),
        "{text}"
    );
}
