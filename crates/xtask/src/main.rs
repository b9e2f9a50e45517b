//! `cargo xtask` — the project's automation, in Rust rather than shell (matklad's xtask pattern).
//!
//! - `cargo xtask test`: installs what the build and the tests need on a fresh Debian machine,
//!   then runs `cargo fmt --check`, `cargo clippy -D warnings` and the whole test suite.
//! - `cargo xtask shoal ARGS…`: installs what is needed, builds `shoal` in release mode and runs it
//!   (e.g. `cargo xtask shoal run scenarios/paper/yaw-sine.toml --out out/yaw-sine`).
//! - `cargo xtask setup`: only the installation step.

use std::process::{Command, ExitCode};

/// Debian packages the workspace needs: the SDP solver (clarabel) links OpenBLAS and gfortran;
/// `shoal run --out` draws plot text with DejaVu Sans, loaded at run time (without it the plots
/// have no text).
const DEBIAN_PACKAGES: &[&str] = &[
    "libopenblas-dev",
    "libgfortran-12-dev",
    "pkg-config",
    "fonts-dejavu-core",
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
                 test           setup, then cargo fmt --check, clippy -D warnings and all tests\n  \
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

fn test() -> Result<(), String> {
    run("cargo", &["fmt", "--all", "--", "--check"])?;
    run(
        "cargo",
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    )?;
    run("cargo", &["test", "--workspace", "--no-fail-fast"])
}

fn shoal(args: &[String]) -> Result<(), String> {
    let mut all = vec!["run", "--quiet", "--release", "--bin", "shoal", "--"];
    all.extend(args.iter().map(String::as_str));
    run("cargo", &all)
}
