//! `shoal sweep FILE [--out DIR] [--jobs N] [--seeds N]`: a robustness sweep
//! (`shoal_scenario::sweep`): every lane of the file's base scenarios over its grid of model
//! errors, disturbance magnitudes and computation delays, each point with many seeds, on `--jobs`
//! threads (default: the machine's cores). Prints where GSTA's RMSE is below BBSC's, as text
//! and as tables; `--out DIR` also writes `sweep.csv`, `sweep.json`, `sweep.md` and PNG plots.
//!
//! Each run is the ordinary direct-transport `Run` of `shoal run`; the runs are independent and
//! the results are gathered in job order, so the files do not depend on `--jobs`. A progress
//! bar (runs done) is drawn on stderr when it is a terminal.

use std::io::IsTerminal;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use shoal_scenario::output::sweep as out;
use shoal_scenario::sweep::{self, MAX_SEEDS, Sweep};

use crate::CommandResult;

#[derive(Debug, Args)]
#[command(after_help = "\
The sweep file names its scenarios (relative to it), the lanes (controllers or variants of each), \
the seeds per point and a [grid]: model_error (k scales the file's model error about the exact \
model: 0 exact, 1 as written, -1 the other sign), disturbance (k scales every disturbance: 0 none) \
and compute_delay_periods; every combination runs. See scenarios/README.md, \"Sweeps\".

Exit status: 0 when every run ran to its end with every lane failsafe-free; 3 when one did not \
(the files are written all the same); 1 on invalid input.")]
pub struct SweepArgs {
    /// The sweep file (TOML), e.g. scenarios/sweeps/lirmia-robustness.toml; its format is in
    /// scenarios/README.md
    pub sweep: PathBuf,
    /// Write sweep.csv (every run), sweep.json (statistics and comparisons), sweep.md (tables)
    /// and PNG plots of RMSE against each grid parameter into this directory
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs at once, one thread each [default: the number of cores]
    #[arg(long, value_name = "N")]
    pub jobs: Option<NonZeroUsize>,
    /// Seeds per grid point, instead of the file's `seeds`
    #[arg(long, value_name = "N")]
    pub seeds: Option<u32>,
}

fn progress_bar(len: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40.cyan/blue}] {pos}/{len} runs, {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

pub fn run(args: &SweepArgs) -> CommandResult {
    let mut sweep = Sweep::load(&args.sweep)?;
    if let Some(n) = args.seeds {
        if n == 0 || n > MAX_SEEDS {
            return Err(format!("--seeds: must be 1 to {MAX_SEEDS}, got {n}").into());
        }
        sweep.spec.seeds = n;
    }
    let jobs = sweep.jobs();
    let workers = args
        .jobs
        .or_else(|| std::thread::available_parallelism().ok())
        .map_or(2, NonZeroUsize::get)
        .min(jobs.len().max(1));
    let bar = progress_bar(jobs.len() as u64);
    bar.set_prefix(sweep.spec.name.clone());
    let start = Instant::now();
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel();
    let outcomes = std::thread::scope(|scope| {
        let (next, jobs, sweep) = (&next, &jobs, &sweep);
        for _ in 0..workers {
            let tx = tx.clone();
            scope.spawn(move || {
                while let Some(job) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let r = sweep.run_job(job).map_err(|e| e.to_string());
                    if tx.send((*job, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut got = Vec::with_capacity(jobs.len());
        for o in rx {
            bar.inc(1);
            got.push(o);
        }
        got
    });
    bar.finish_and_clear();
    let wall_s = start.elapsed().as_secs_f64();
    let report = sweep::aggregate(&sweep, outcomes);
    println!(
        "{}: {} runs ({} grid points × {} seeds × {} scenario(s), {} lanes each) in {wall_s:.1} s on {workers} thread(s)",
        sweep.spec.name,
        jobs.len(),
        sweep.points.len(),
        sweep.spec.seeds,
        sweep.bases.len(),
        sweep.spec.lanes.len()
    );
    for f in &report.failed {
        println!(
            "stopped: {} at {}, seed {}: {}",
            f.scenario,
            sweep.points[f.point].describe(),
            f.seed,
            f.message
        );
    }
    let stopped = report.samples.iter().filter(|s| !s.completed).count();
    if stopped > 0 {
        println!("{stopped} lane-axis result(s) from lanes that entered a failsafe");
    }
    println!(
        "\nWhere GSTA's RMSE is below BBSC's:\n{}",
        out::answer(&sweep, &report)
    );
    println!(
        "GSTA's mean RMSE / BBSC's over the same seeds (bold: GSTA lower), and in how many seeds GSTA was lower:\n"
    );
    print!("{}", out::comparison_tables(&sweep, &report));
    if let Some(dir) = &args.out {
        // As a person would type it: `shoal sweep …`, whatever the binary's path.
        let command = std::iter::once("shoal".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" ");
        let files = out::write_all(dir, &sweep, &report, &command)?;
        println!("wrote {} files to {}", files.len(), dir.display());
    }
    Ok(if report.all_completed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}
