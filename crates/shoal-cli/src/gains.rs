//! `shoal gains …`: controller gain design (the `shoal-gains` crate) from the command line.
//!
//! Human output is a small table; `--json` prints exactly one JSON object on stdout, in the shape
//! of `docs/contracts/gains.schema.json`.

use std::io::Write;
use std::process::ExitCode;

use clap::{Args, Subcommand};
use nalgebra::{Complex, Matrix2};
use serde::Serialize;
use shoal_gains::{BbscBound, GstaLmiPoint, GstaLmiSolution, LmiStatus};

use crate::CommandResult;

/// Exit status when the GSTA LMI has no verified solution (the output says why).
const EXIT_INFEASIBLE: u8 = 3;

#[derive(Debug, Args)]
#[command(
    long_about = "Design and check controller gains from the paper \"AUV Robust Path Tracking: \
GSTA and Block Backstepping Controllers\": the GSTA gains from the LMI of eqs. (26)-(33), and the \
ultimate bound of block backstepping from eqs. (45)-(54)."
)]
pub struct GainsArgs {
    #[command(subcommand)]
    design: Design,
}

#[derive(Debug, Subcommand)]
enum Design {
    /// GSTA gains k1, k2 from the LMI W(K0, P | alpha, L) <= 0 of eq. (32)
    #[command(long_about = GSTA_ABOUT)]
    Gsta(GstaArgs),
    /// Block-backstepping ultimate bound mu = 2 ||PB|| delta / lambda_min(Q) of eq. (54)
    #[command(long_about = BBSC_ABOUT)]
    Bbsc(BbscArgs),
}

const GSTA_ABOUT: &str = "\
GSTA gains k1, k2 from the LMI of the paper (eqs. 26-33).

Per axis the GSTA closed loop is chi' = phi1'(s1) [A chi + B rho] (eq. 16) with \
A = [[-k1, 1], [-k2, 0]], B = [0; 1] (eq. 17), and the perturbation obeys the sector condition \
rho^2 <= L^2 (C chi)^2, C = [1, 0] (eq. 25). Writing A = A0 - K0 C0 (eqs. 26-27) and Y = P K0 \
(eq. 31), robustness is the LMI in P > 0 and Y

  W = [[A0'P + P A0 - C0'Y' - Y C0 + alpha P + L^2 C'C, PB], [B'P, -1]] <= 0   (eq. 32)

and K0 = P^-1 Y = (k1, k2) (eq. 33). It is solved with the clarabel conic solver; among its \
solutions the smallest gains (minimum ||K0||) are returned, and the result is checked \
independently: lambda_min(P) > 0 and the margin max_eig_w = lambda_max(W), rebuilt from P and \
K0, is <= 0.

Exit status: 0 with verified gains; 3 when there is no verified solution (the output says what \
the solver reported); 1 or 2 on invalid input.";

const BBSC_ABOUT: &str = "\
Ultimate bound of the block-backstepping controller for one axis (eqs. 45-54).

With the control law (34) the tracking errors e1 = x_d - x and e2 = x' - x_d' - gamma e1 obey \
e1' = -gamma e1 - e2, e2' = e1 - upsilon e2 + omega (eq. 45), i.e. e' = A e + B omega with \
A = [[-gamma, -1], [1, -upsilon]], B = [0; 1] (eq. 46). If A is Hurwitz, P solves \
A'P + P A = -Q; here Q = I, so lambda_min(Q) = 1. Then V = e'Pe decreases whenever \
||e|| > mu = 2 ||PB|| delta / lambda_min(Q) (eq. 54): after a transient ||e|| <= mu (eq. 53). \
Also printed: the eigenvalues of A and mu * sqrt(cond P), the radius of the smallest level set \
of V containing that ball.

Exit status: 0 with a bound; 1 when A is not Hurwitz (no bound exists) or on invalid input; 2 on \
a malformed command line.";

#[derive(Debug, Args)]
struct GstaArgs {
    /// L >= 0 of the sector condition (eqs. 23-25): the bound |rho| <= L |phi1(s1)| on the
    /// transformed perturbation rho = beta / phi1'(s1), i.e. how hard the disturbance may push
    /// relative to the sliding variable. Larger L needs larger gains (k2 >= L at least). Its unit
    /// follows that of sigma (SI: m/s for depth, rad/s for yaw); phi1 mixes |sigma|^(1/2) and
    /// sigma, so the gains depend on that choice.
    #[arg(long = "lipschitz", value_name = "L", value_parser = lipschitz, allow_hyphen_values = true)]
    lipschitz: f64,
    /// alpha-bar > 0 of eqs. (28)-(30), in 1/s: the decay rate asked of the Lyapunov function
    /// V = chi'P chi (V' <= -alpha V - ...). Larger alpha means faster convergence and larger
    /// gains (k1 > alpha always).
    #[arg(long, value_name = "ALPHA", value_parser = positive, allow_hyphen_values = true)]
    alpha: f64,
    /// Print exactly one JSON object (docs/contracts/gains.schema.json) instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct BbscArgs {
    /// gamma: this axis' entry of Gamma = diag(gamma1..gamma6) in the control law (34), in 1/s:
    /// the rate at which the position error e1 is driven to zero. Paper, Table 2: 5.0 (depth),
    /// 8.0 (yaw); Table 1: 7 (surge, sway, heave), 10 (roll, pitch, yaw).
    #[arg(long, value_name = "GAMMA", value_parser = finite, allow_hyphen_values = true)]
    gamma: f64,
    /// upsilon: this axis' entry of Upsilon = diag(upsilon1..upsilon6) in (34), in 1/s: the
    /// damping of the velocity error e2. Paper, Table 2: 4.0 (depth and yaw); Table 1: 2.
    #[arg(long, value_name = "UPSILON", value_parser = finite, allow_hyphen_values = true)]
    upsilon: f64,
    /// delta >= 0: bound |omega(t)| <= delta of the disturbance entering e2' (eq. 45), an
    /// acceleration: m/s^2 for a translation (depth), rad/s^2 for a rotation (yaw).
    #[arg(long, value_name = "DELTA", value_parser = non_negative, allow_hyphen_values = true)]
    delta: f64,
    /// Print exactly one JSON object (docs/contracts/gains.schema.json) instead of the table.
    #[arg(long)]
    json: bool,
}

/// `shoal gains …`
pub fn run(args: &GainsArgs) -> CommandResult {
    let mut out = std::io::stdout().lock();
    match &args.design {
        Design::Gsta(gsta) => run_gsta(gsta, &mut out),
        Design::Bbsc(bbsc) => run_bbsc(bbsc, &mut out),
    }
}

fn run_gsta(args: &GstaArgs, out: &mut impl Write) -> CommandResult {
    let solution = shoal_gains::gsta_gains_lmi(args.lipschitz, args.alpha)?;
    if args.json {
        serde_json::to_writer(&mut *out, &GstaJson::from(&solution))?;
        writeln!(out)?;
    } else {
        write!(out, "{}", gsta_table(&solution))?;
    }
    out.flush()?;
    if solution.feasible {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "error: no verified solution of the GSTA LMI for L = {}, alpha = {}: {} ({})",
            args.lipschitz, args.alpha, solution.status, solution.solver_summary
        );
        Ok(ExitCode::from(EXIT_INFEASIBLE))
    }
}

fn run_bbsc(args: &BbscArgs, out: &mut impl Write) -> CommandResult {
    let bound = shoal_gains::bbsc_ultimate_bound(args.gamma, args.upsilon, args.delta)?;
    if args.json {
        serde_json::to_writer(&mut *out, &BbscJson::from(&bound))?;
        writeln!(out)?;
    } else {
        write!(out, "{}", bbsc_table(&bound))?;
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

// ---- argument parsing -------------------------------------------------------------------------

fn number(text: &str) -> Result<f64, String> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is not a number"))?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(format!("must be a finite number, got {value:?}"))
    }
}

fn finite(text: &str) -> Result<f64, String> {
    number(text)
}

fn non_negative(text: &str) -> Result<f64, String> {
    let value = number(text)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(format!("must be >= 0, got {value:?}"))
    }
}

/// L of the sector condition: ≥ 0, and L² must be representable (the LMI contains L²).
fn lipschitz(text: &str) -> Result<f64, String> {
    let value = non_negative(text)?;
    if (value * value).is_finite() {
        Ok(value)
    } else {
        Err(format!("is too large: L^2 overflows ({value:e})"))
    }
}

fn positive(text: &str) -> Result<f64, String> {
    let value = number(text)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(format!("must be > 0, got {value:?}"))
    }
}

// ---- JSON (docs/contracts/gains.schema.json) --------------------------------------------------

/// `shoal gains gsta --json`. `feasible`, `k1`, `k2`, `P`, `max_eig_w` are the contract; the
/// gains and P are null unless the LMI was solved and verified. The rest is extra detail.
#[derive(Debug, Serialize)]
struct GstaJson {
    feasible: bool,
    k1: Option<f64>,
    k2: Option<f64>,
    #[serde(rename = "P")]
    p: Option<[[f64; 2]; 2]>,
    max_eig_w: Option<f64>,
    min_eig_p: Option<f64>,
    status: &'static str,
    solver: String,
    lipschitz: f64,
    alpha: f64,
    sdp_solves: usize,
    /// When not feasible: the solver's point closest to feasibility, for diagnosis.
    rejected_candidate: Option<CandidateJson>,
}

#[derive(Debug, Serialize)]
struct CandidateJson {
    k1: f64,
    k2: f64,
    #[serde(rename = "P")]
    p: [[f64; 2]; 2],
    max_eig_w: f64,
    min_eig_p: f64,
}

fn rows(m: &Matrix2<f64>) -> [[f64; 2]; 2] {
    [[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]]
}

fn status_name(status: &LmiStatus) -> &'static str {
    match status {
        LmiStatus::Verified => "verified",
        LmiStatus::PrimalInfeasible => "primal_infeasible",
        LmiStatus::DualInfeasible => "dual_infeasible",
        LmiStatus::VerificationFailed => "verification_failed",
        LmiStatus::SolverFailed(_) => "solver_failed",
    }
}

impl From<&GstaLmiSolution> for GstaJson {
    fn from(solution: &GstaLmiSolution) -> Self {
        let verified = solution.verified();
        let rejected = solution.point.as_ref().filter(|_| !solution.feasible);
        Self {
            feasible: solution.feasible,
            k1: verified.map(|p| p.k1),
            k2: verified.map(|p| p.k2),
            p: verified.map(|p| rows(&p.p)),
            max_eig_w: verified.map(|p| p.max_eig_w),
            min_eig_p: verified.map(|p| p.min_eig_p),
            status: status_name(&solution.status),
            solver: solution.solver_summary.clone(),
            lipschitz: solution.lipschitz_l,
            alpha: solution.alpha,
            sdp_solves: solution.sdp_solves,
            rejected_candidate: rejected.map(|p| CandidateJson {
                k1: p.k1,
                k2: p.k2,
                p: rows(&p.p),
                max_eig_w: p.max_eig_w,
                min_eig_p: p.min_eig_p,
            }),
        }
    }
}

/// `shoal gains bbsc --json`. `mu` and `eigenvalues` ([re, im] pairs) are the contract.
#[derive(Debug, Serialize)]
struct BbscJson {
    mu: f64,
    eigenvalues: Vec<[f64; 2]>,
    hurwitz: bool,
    gamma: f64,
    upsilon: f64,
    delta: f64,
    /// Q of the Lyapunov equation A'P + PA = -Q.
    #[serde(rename = "Q")]
    q: [[f64; 2]; 2],
    #[serde(rename = "P")]
    p: [[f64; 2]; 2],
    pb_norm: f64,
    min_eig_q: f64,
    lyapunov_residual: f64,
    level_set_bound: f64,
}

impl From<&BbscBound> for BbscJson {
    fn from(bound: &BbscBound) -> Self {
        Self {
            mu: bound.mu,
            eigenvalues: bound.eigenvalues.iter().map(|z| [z.re, z.im]).collect(),
            hurwitz: true,
            gamma: bound.gamma,
            upsilon: bound.upsilon,
            delta: bound.delta,
            q: rows(&bound.q),
            p: rows(&bound.p),
            pb_norm: bound.pb_norm,
            min_eig_q: bound.min_eig_q,
            lyapunov_residual: bound.lyapunov_residual,
            level_set_bound: bound.level_set_bound,
        }
    }
}

// ---- human output -----------------------------------------------------------------------------

/// A number in a readable fixed width: plain decimals in the usual range, scientific outside.
fn num(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || (1e-3..1e6).contains(&magnitude) {
        format!("{x:.6}")
    } else {
        format!("{x:.4e}")
    }
}

fn complex(z: &Complex<f64>) -> String {
    if z.im == 0.0 {
        num(z.re)
    } else {
        format!(
            "{} {} {}i",
            num(z.re),
            if z.im < 0.0 { "-" } else { "+" },
            num(z.im.abs())
        )
    }
}

fn matrix_rows(label: &str, m: &Matrix2<f64>) -> String {
    let cells = rows(m).map(|row| row.map(num));
    let width = cells.iter().flatten().map(String::len).max().unwrap_or(0);
    let line = |row: &[String; 2]| format!("[ {:>width$}  {:>width$} ]", row[0], row[1]);
    format!(
        "  {label:<14}{}\n  {:<14}{}\n",
        line(&cells[0]),
        "",
        line(&cells[1])
    )
}

fn row(label: &str, value: &str) -> String {
    format!("  {label:<14}{value}\n")
}

fn point_rows(point: &GstaLmiPoint) -> String {
    let margin = if point.max_eig_w <= -point.w_rounding {
        "(<= 0: LMI holds)".to_owned()
    } else if point.max_eig_w <= 0.0 {
        format!(
            "(within its rounding error {}: not verified)",
            num(point.w_rounding)
        )
    } else {
        "(> 0: LMI violated)".to_owned()
    };
    let mut text = String::new();
    text += &row("k1", &num(point.k1));
    text += &row("k2", &num(point.k2));
    text += &matrix_rows("P", &point.p);
    text += &row("max eig W", &format!("{}  {margin}", num(point.max_eig_w)));
    text += &row("min eig P", &num(point.min_eig_p));
    text += &row(
        "eig A (17)",
        &point
            .eigenvalues_a
            .iter()
            .map(complex)
            .collect::<Vec<_>>()
            .join(",  "),
    );
    text
}

fn gsta_table(solution: &GstaLmiSolution) -> String {
    let mut text = format!(
        "GSTA gains from the LMI (32), L = {}, alpha = {}\n",
        solution.lipschitz_l, solution.alpha
    );
    text += &row("status", &solution.status.to_string());
    text += &row(
        "solver",
        &format!(
            "clarabel, {} SDPs: {}",
            solution.sdp_solves, solution.solver_summary
        ),
    );
    match (&solution.point, solution.feasible) {
        (Some(point), true) => text += &point_rows(point),
        (Some(point), false) => {
            text += "  closest rejected candidate:\n";
            text += &point_rows(point);
        }
        (None, _) => text += "  no point returned\n",
    }
    text
}

fn bbsc_table(bound: &BbscBound) -> String {
    let mut text = format!(
        "Block-backstepping ultimate bound (54), gamma = {}, upsilon = {}, delta = {}\n",
        bound.gamma, bound.upsilon, bound.delta
    );
    text += &row("mu", &num(bound.mu));
    text += &row(
        "eig A (46)",
        &bound
            .eigenvalues
            .iter()
            .map(complex)
            .collect::<Vec<_>>()
            .join(",  "),
    );
    text += &row("Hurwitz", "yes");
    text += &matrix_rows("P (Q = I)", &bound.p);
    text += &row("||PB||", &num(bound.pb_norm));
    text += &row("residual", &num(bound.lyapunov_residual));
    text += &row(
        "level set",
        &format!("{}  (mu * sqrt(cond P))", num(bound.level_set_bound)),
    );
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argument_parsers_name_the_problem() {
        assert_eq!(positive("2.5"), Ok(2.5));
        assert!(positive("0").unwrap_err().contains("> 0"));
        assert!(positive("-1").unwrap_err().contains("> 0"));
        assert!(non_negative("nan").unwrap_err().contains("finite"));
        assert!(non_negative("inf").unwrap_err().contains("finite"));
        assert!(finite("ten").unwrap_err().contains("not a number"));
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(lipschitz("1e200").unwrap_err().contains("too large"));
        assert_eq!(lipschitz("1e5"), Ok(1e5));
    }

    #[test]
    fn numbers_read_well() {
        assert_eq!(num(12.459_412), "12.459412");
        assert_eq!(num(-9.93e-7), "-9.9300e-7");
        assert_eq!(num(0.0), "0.000000");
        assert_eq!(
            complex(&Complex::new(-4.5, -0.866)),
            "-4.500000 - 0.866000i"
        );
    }

    #[test]
    fn bbsc_table_and_json_carry_the_bound() {
        let bound = shoal_gains::bbsc_ultimate_bound(5.0, 4.0, 1.0).expect("Hurwitz");
        let table = bbsc_table(&bound);
        assert!(table.contains("0.248734"), "{table}");
        let json = serde_json::to_value(BbscJson::from(&bound)).expect("serialises");
        assert_eq!(json["eigenvalues"][0][0], -4.5);
    }
}
