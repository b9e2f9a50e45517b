//! `--transport zenoh` against `--transport direct`: for every paper scenario the summaries
//! are bit-identical except for the transport and the wall-clock fields; and the same scenario
//! run as separate processes (`shoal tank` + one `shoal agent` per vehicle, over a loopback
//! router) gives the same metrics again.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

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

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The summary with the fields that legitimately differ removed, as canonical JSON text
/// (shortest round-trip floats: equal text is equal bits, -0.0 included).
fn comparable(mut v: Value) -> String {
    let o = v.as_object_mut().expect("a summary object");
    for k in ["transport", "wall_time_s", "realtime_factor"] {
        o.remove(k);
    }
    serde_json::to_string(&v).unwrap()
}

fn summary(out: &Output, what: &str) -> Value {
    assert!(
        out.status.code().is_some_and(|c| c == 0 || c == 3),
        "{what} failed ({:?}): {}",
        out.status,
        text(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{what}: not JSON ({e}): {}", text(&out.stdout)))
}

#[test]
fn every_paper_scenario_is_bit_identical_over_zenoh() {
    let dir = root().join("scenarios/paper");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 7, "paper scenarios: {files:?}");
    for f in &files {
        let f = f.to_str().unwrap();
        let t = Instant::now();
        let direct = summary(&shoal(&["run", f, "--json"]), f);
        let t_direct = t.elapsed();
        let t = Instant::now();
        let zenoh = summary(&shoal(&["run", f, "--json", "--transport", "zenoh"]), f);
        let t_zenoh = t.elapsed();
        eprintln!(
            "{f}: direct {:.1} s, zenoh {:.1} s ({} ticks)",
            t_direct.as_secs_f64(),
            t_zenoh.as_secs_f64(),
            zenoh["ticks"]
        );
        assert_eq!(direct["transport"], "direct");
        assert_eq!(zenoh["transport"], "zenoh", "{f}");
        assert_eq!(zenoh["missed_deadlines"], 0, "{f}");
        assert!(zenoh["ticks"].as_u64().unwrap() > 0);
        let (a, b) = (comparable(direct), comparable(zenoh));
        assert!(
            a == b,
            "{f}: the transports disagree\ndirect: {a}\nzenoh:  {b}"
        );
    }
}

/// The 32-vehicle benchmark fleet (`scenarios/bench/lockstep-32.toml`, 1000 ticks) over Zenoh,
/// with the agents on one shared session and the tank's loop and Zenoh's thread on one CPU
/// (the defaults), and with a session each and no CPU placement: every vehicle completes its
/// path without a failsafe or a contact, no tick misses its deadline, and the summary is
/// bit-identical to the direct run's.
#[test]
fn a_32_vehicle_fleet_over_zenoh_completes_as_it_does_directly() {
    let _one = crate::support::ONE_HEAVY_TEST.blocking_lock();
    let f = root().join("scenarios/bench/lockstep-32.toml");
    let f = f.to_str().unwrap();
    let direct = comparable(summary(&shoal(&["run", f, "--json"]), f));
    for (sessions, chain_cpu) in [("shared", "auto"), ("each", "none")] {
        let args = [
            "run",
            f,
            "--json",
            "--transport",
            "zenoh",
            "--agent-sessions",
            sessions,
            "--chain-cpu",
            chain_cpu,
        ];
        let out = shoal(&args);
        let stderr = text(&out.stderr);
        let zenoh = summary(&out, f);
        let placed = stderr.contains("; tank and zenoh on CPU ");
        match chain_cpu {
            // More than one CPU to choose from: the chain gets one of them.
            "auto" => assert_eq!(placed, cpus_of_this_process() > 1, "{stderr}"),
            _ => assert!(stderr.contains("; no CPU placement"), "{stderr}"),
        }
        assert_eq!(zenoh["transport"], "zenoh", "{sessions}");
        assert_eq!(zenoh["ticks"], 1000, "{sessions}");
        assert_eq!(zenoh["missed_deadlines"], 0, "{sessions}");
        assert_eq!(
            zenoh["collisions"].as_array().map(Vec::len),
            Some(0),
            "{sessions}"
        );
        let vehicles = zenoh["vehicles"].as_array().expect("vehicles");
        assert_eq!(vehicles.len(), 32, "{sessions}");
        for v in vehicles {
            assert_eq!(v["completed"], true, "{sessions}: {v}");
            assert!(v["failsafe"].is_null(), "{sessions}: {v}");
        }
        let b = comparable(zenoh);
        assert!(
            direct == b,
            "{sessions}: the transports disagree\ndirect: {direct}\nzenoh:  {b}"
        );
    }
}

/// How many CPUs this process may run on (`Cpus_allowed_list` of /proc/self/status, e.g.
/// `0-1` or `0,2-3`); 1 when it cannot be read.
fn cpus_of_this_process() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let Some(list) = status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
    else {
        return 1;
    };
    list.trim()
        .split(',')
        .map(|r| match r.split_once('-') {
            Some((a, b)) => b.parse::<usize>().unwrap_or(0) + 1 - a.parse::<usize>().unwrap_or(0),
            None => 1,
        })
        .sum()
}

/// Two hundred agents on the in-process fleet's one shared session (on Zenoh's one thread)
/// run as they do directly, and no link is blocked: when the shore leaves at the end while
/// agents still run, every one of them publishes a failsafe transition from the same callback
/// batch, which blocked the agents' link for 5 s until Zenoh closed it ("Unable to push non
/// droppable network message ... Closing transport!") when those were `express`. Whether the
/// agents are still running then is a race; the deterministic check of that put is
/// `shoal-link`'s `one_thread` test.
#[test]
fn two_hundred_agents_on_one_session_run_as_they_do_directly() {
    let _one = crate::support::ONE_HEAVY_TEST.blocking_lock();
    let dir = std::env::temp_dir().join(format!("shoal-200-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut text_toml = String::from(
        "name = \"lockstep-200\"\nduration_s = 2.0\ncontrol_period_s = 0.05\nseed = 1\n\
         controllers = [\"gsta\"]\n\n[tank]\nsize_m = [80.0, 80.0]\ndepth_m = 5.0\n",
    );
    for i in 0..200 {
        let (x, y) = (-37.5 + 5.0 * (i % 15) as f64, -37.5 + 5.0 * (i / 15) as f64);
        text_toml += &format!(
            "\n[[vehicles]]\nid = \"auv{i}\"\nmodel = \"lirmia3\"\n\
             initial = {{ position_m = [{x:.1}, {y:.1}, 2.0], attitude_deg = [0.0, 0.0, 100.0] }}\n\
             gains.preset = \"paper-table2\"\n\
             path.z = {{ type = \"sine\", offset = 2.0, amplitude = 0.5, period_s = 20.0 }}\n\
             path.yaw = {{ type = \"constant\", value = 100.0 }}\n"
        );
    }
    let f = dir.join("lockstep-200.toml");
    write(&f, &text_toml);
    let f = f.to_str().unwrap();
    let direct = comparable(summary(&shoal(&["run", f, "--json"]), f));
    let out = shoal(&["run", f, "--json", "--transport", "zenoh"]);
    let stderr = text(&out.stderr);
    let zenoh = summary(&out, f);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        !stderr.contains("Unable to push") && !stderr.contains("Closing transport"),
        "a link was blocked: {stderr}"
    );
    assert_eq!(zenoh["missed_deadlines"], 0);
    assert_eq!(zenoh["vehicles"].as_array().map(Vec::len), Some(200));
    let b = comparable(zenoh);
    assert!(
        direct == b,
        "the transports disagree\ndirect: {direct}\nzenoh:  {b}"
    );
}

/// Kills a child process when dropped (a failing test leaves nothing running).
struct Reaper(Vec<Child>);

impl Drop for Reaper {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind(("127.0.0.1", 0))
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn write(path: &Path, text: &str) {
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .unwrap();
}

#[test]
fn tank_and_agent_processes_match_the_direct_run() {
    let tmp = std::env::temp_dir().join(format!("shoal-procs-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    // A short two-controller scenario: the yaw sine of the paper, 12 s.
    let base = std::fs::read_to_string(root().join("scenarios/paper/yaw-sine.toml")).unwrap();
    let scenario = base
        .replace("duration_s = 90.0", "duration_s = 12.0")
        .replace(
            "controllers = [\"gsta\", \"bbsc\", \"pid\"]",
            "controllers = [\"gsta\", \"bbsc\"]",
        )
        .replace("start_s = 30.0", "start_s = 5.0")
        .replace("end_s = 31.0", "end_s = 6.0");
    assert_ne!(scenario, base);
    let scen = tmp.join("yaw-short.toml");
    write(&scen, &scenario);
    let port = free_port();
    let router = tmp.join("router.json5");
    write(
        &router,
        &format!(
            r#"{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
                 connect: {{ endpoints: [] }}, scouting: {{ multicast: {{ enabled: false }} }} }}"#
        ),
    );
    let client = tmp.join("client.json5");
    write(
        &client,
        &format!(
            // The agents start with the tank, whose session is the router: they wait for it.
            r#"{{ mode: "client", connect: {{ endpoints: ["tcp/127.0.0.1:{port}"], timeout_ms: 60000 }},
                 scouting: {{ multicast: {{ enabled: false }} }} }}"#
        ),
    );
    // The agents' files, as the tank derives them from the scenario.
    let agents_dir = tmp.join("agents");
    let out = shoal(&[
        "tank",
        "--scenario",
        scen.to_str().unwrap(),
        "--fleet",
        "procs",
        "--write-agent-files",
        agents_dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let bin = env!("CARGO_BIN_EXE_shoal");
    let tank = Command::new(bin)
        .args([
            "tank",
            "--scenario",
            scen.to_str().unwrap(),
            "--fleet",
            "procs",
            "--json",
        ])
        .args([
            "--zenoh-config",
            router.to_str().unwrap(),
            "--startup-timeout-s",
            "60",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut procs = Reaper(vec![]);
    // One agent per file the tank wrote (the scenario's variants run too).
    let files: Vec<PathBuf> = std::fs::read_dir(&agents_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(files.len() >= 2, "{files:?}");
    for file in &files {
        procs.0.push(
            Command::new(bin)
                .args(["agent", "--config", file.to_str().unwrap()])
                .args(["--zenoh-config", client.to_str().unwrap()])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
    }
    let start = Instant::now();
    let out = tank.wait_with_output().unwrap();
    assert!(start.elapsed() < Duration::from_secs(120));
    let over_processes = summary(&out, "shoal tank");
    drop(procs);
    let direct = summary(
        &shoal(&["run", scen.to_str().unwrap(), "--json"]),
        "shoal run",
    );
    assert_eq!(over_processes["missed_deadlines"], 0);
    let (a, b) = (comparable(direct), comparable(over_processes));
    assert!(
        a == b,
        "processes disagree with direct\ndirect: {a}\nprocs:  {b}"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn an_agent_file_with_a_typo_names_the_file_line_and_field() {
    let tmp = std::env::temp_dir().join(format!("shoal-agentfile-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let good = std::fs::read_to_string(root().join("deploy/agents/lirmia-gsta.toml")).unwrap();
    let f = tmp.join("bad.toml");
    let typo = good.replace("link_timeout_s = 5.0", "link_timeout = 5.0");
    assert_ne!(typo, good);
    write(&f, &typo);
    let line = typo
        .lines()
        .position(|l| l.starts_with("link_timeout ="))
        .unwrap()
        + 1;
    let out = shoal(&["agent", "--config", f.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.toml")
            && err.contains(&format!("line {line}"))
            && err.contains("link_timeout"),
        "{err}"
    );
    // A value out of range: found after parsing, located all the same.
    let g = tmp.join("negative.toml");
    let negative = good.replace("state_period_s = 0.18", "state_period_s = -1.0");
    assert_ne!(negative, good);
    write(&g, &negative);
    let line = negative
        .lines()
        .position(|l| l.starts_with("state_period_s"))
        .unwrap()
        + 1;
    let out = shoal(&["agent", "--config", g.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("negative.toml")
            && err.contains(&format!("line {line}"))
            && err.contains("state_period_s")
            && err.contains("got -1"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn print_config_shows_every_setting_of_a_deployable_agent_file() {
    let f = root().join("deploy/agents/lirmia-gsta.toml");
    let out = shoal(&[
        "agent",
        "--config",
        f.to_str().unwrap(),
        "--vehicle",
        "auv7",
        "--print-config",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let printed = text(&out.stdout);
    for key in [
        "vehicle = \"auv7\"",
        "controller = \"gsta\"",
        "preset = \"paper-table2\"",
        "[failsafe]",
        "link_timeout_s = 5.0",
        "[mission]",
        "kind = \"tank\"",
    ] {
        assert!(printed.contains(key), "`{key}` missing from:\n{printed}");
    }
    // What it prints is itself a valid agent file with the same settings.
    let tmp = std::env::temp_dir().join(format!("shoal-printed-{}.toml", std::process::id()));
    write(&tmp, &printed);
    let again = shoal(&["agent", "--config", tmp.to_str().unwrap(), "--print-config"]);
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert_eq!(text(&again.stdout), printed);
    let _ = std::fs::remove_file(&tmp);
}
