//! `cargo xtask` — the project's automation, in Rust rather than shell (matklad's xtask pattern).
//!
//! - `cargo xtask test`: installs what the build and the tests need on a fresh Debian machine,
//!   then runs `cargo fmt --check` and the whole test suite, built once with clippy's lints
//!   (`-D warnings`) on the workspace's crates.
//! - `cargo xtask shoal ARGS…`: installs what is needed, builds `shoal` in release mode and runs it
//!   (e.g. `cargo xtask shoal run scenarios/paper/yaw-sine.toml --out out/yaw-sine`).
//! - `cargo xtask setup`: only the installation step.

use std::process::{Command, ExitCode};

/// Debian packages the workspace needs: the SDP solver (clarabel) links OpenBLAS and gfortran;
/// `shoal run --out` draws plot text with DejaVu Sans, loaded at run time (without it the plots
/// have no text); the security tests make network namespaces with iproute2's `ip`; the
/// console's browser test drives Debian's headless Chromium through its chromedriver (no
/// browser download; Selenium itself goes into the tests' Python venv, target/python-venv).
const DEBIAN_PACKAGES: &[&str] = &[
    "libopenblas-dev",
    "libgfortran-12-dev",
    "pkg-config",
    "fonts-dejavu-core",
    "iproute2",
    "chromium",
    "chromium-driver",
];

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("setup") => setup(),
        Some("test") => setup().and_then(|()| test()),
        Some("shoal") => setup().and_then(|()| shoal(&args[1..])),
        _ => {
            eprintln!(
                "usage: cargo xtask <command>\n\n\
                 commands:\n  \
                 setup          install the Debian packages the build needs ({})\n  \
                 test           setup, then cargo fmt --check and all tests, built with clippy -D warnings\n  \
                 shoal ARGS...  setup, then run the release `shoal` binary with ARGS",
                DEBIAN_PACKAGES.join(", ")
            );
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(program: &str, args: &[&str]) -> Result<(), String> {
    eprintln!("xtask: $ {program} {}", args.join(" "));
    let status = Command::new(program)
        .args(args)
        .status()
        .map_err(|e| format!("cannot start `{program}`: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{program} {}` failed ({status})", args.join(" ")))
    }
}

fn installed(package: &str) -> bool {
    Command::new("dpkg-query")
        .args(["-W", "-f=${Status}", package])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).contains("install ok installed"))
        .unwrap_or(false)
}

fn setup() -> Result<(), String> {
    let missing: Vec<&str> = DEBIAN_PACKAGES
        .iter()
        .copied()
        .filter(|p| !installed(p))
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    eprintln!("xtask: installing Debian packages: {}", missing.join(" "));
    let sudo = !is_root();
    let apt = |args: &[&str]| {
        if sudo {
            let mut all = vec!["apt-get"];
            all.extend_from_slice(args);
            run("sudo", &all)
        } else {
            run("apt-get", args)
        }
    };
    apt(&["update", "-qq"])?;
    let mut install = vec!["install", "-y", "-qq", "--no-install-recommends"];
    install.extend(missing.iter().copied());
    apt(&install)
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// fmt, then one build of everything with clippy's lints, then the tests.
///
/// `cargo clippy` would check every dependency a second time (check metadata is not a build):
/// instead clippy-driver is the rustc of the workspace's own crates (`RUSTC_WORKSPACE_WRAPPER`,
/// which is what `cargo clippy` does too) during the test build, so its lints, `-D warnings`
/// included, come out of the one compilation the tests need. No incremental compilation: CI
/// builds from scratch, where incremental state is pure overhead. See docs/performance.md,
/// "CI time".
fn test() -> Result<(), String> {
    run("cargo", &["fmt", "--all", "--", "--check"])?;
    let driver = clippy_driver()?;
    let lint = [
        ("RUSTC_WORKSPACE_WRAPPER", driver.as_str()),
        (
            "CLIPPY_ARGS",
            "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__",
        ),
        ("CARGO_INCREMENTAL", "0"),
    ];
    run_env(
        "cargo",
        &["test", "--workspace", "--all-targets", "--no-run"],
        &lint,
    )?;
    // Everything but the real-time fleets, on as many threads as cores; then those, all at
    // once and alone: each is a minute or more of wall time with little CPU (a real-time tank,
    // agents at 20 Hz, a shore), and beside the CPU-bound lockstep tests their agents would
    // miss control deadlines. The same binaries both times: nothing is built again.
    let mut rest = vec!["test", "--workspace", "--no-fail-fast", "--"];
    for m in REAL_TIME_FLEETS {
        rest.extend(["--skip", m]);
    }
    let first = run_env("cargo", &rest, &lint);
    let mut fleets = vec![
        "test",
        "--workspace",
        "--test",
        "system",
        "--no-fail-fast",
        "--",
    ];
    fleets.extend(REAL_TIME_FLEETS);
    fleets.extend(["--test-threads", "16"]);
    let second = run_env("cargo", &fleets, &lint);
    first.and(second)
}

/// The system tests that run fleets in real time, a minute or more each (tests/main.rs): the
/// fleet rehearsals, the shore restart, the fleet across network namespaces.
const REAL_TIME_FLEETS: &[&str] = &[
    "fleet_scenarios::",
    "fleet_spare::",
    "shore_restart::",
    "security::a_fleet_across_network_namespaces",
];

/// The clippy-driver of the active toolchain.
fn clippy_driver() -> Result<String, String> {
    let out = Command::new("rustup")
        .args(["which", "clippy-driver"])
        .output()
        .map_err(|e| format!("cannot start `rustup which clippy-driver`: {e}"))?;
    let path = String::from_utf8_lossy(&out.stdout).trim().to_owned();
    if out.status.success() && !path.is_empty() {
        Ok(path)
    } else {
        Err("clippy is not installed for this toolchain: `rustup component add clippy`".into())
    }
}

fn run_env(program: &str, args: &[&str], env: &[(&str, &str)]) -> Result<(), String> {
    eprintln!("xtask: $ {program} {}", args.join(" "));
    let status = Command::new(program)
        .args(args)
        .envs(env.iter().copied())
        .status()
        .map_err(|e| format!("cannot start `{program}`: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{program} {}` failed ({status})", args.join(" ")))
    }
}

fn shoal(args: &[String]) -> Result<(), String> {
    let mut all = vec!["run", "--quiet", "--release", "--bin", "shoal", "--"];
    all.extend(args.iter().map(String::as_str));
    run("cargo", &all)
}
