//! Control-design commands: `trim --sweep` (the trim envelope), `linearize` and
//! `control compare`. Their requests are the library's
//! ([`ornithopter::studies::trim_request`], [`ornithopter::studies::compare_request`]); the
//! figures and tables are the control chapter's ([`crate::report::control`]).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};
use clap::{Args, Subcommand};
use ornithopter::analysis::linear::STATE_NAMES;
use ornithopter::pipeline::LoadedModel;
use ornithopter::sim::request3d::RequestError;
use ornithopter::studies::compare_request::CompareRequest;
use ornithopter::studies::reproduce::control::CompareSummary;
use ornithopter::studies::reproduce::index::computed_from;
use ornithopter::studies::trim_request::LinearInFileUnits;
use ornithopter::studies::trim_request::LinearizeRequest;
use ornithopter::studies::trim_request::TrimSweepRequest;
use serde_json::json;

use crate::args::Format;
use crate::args::ModelArg;
use crate::checks::flag_of;
use crate::shared::load;

/// A library request's refusal with its fields spelt as flags; one of the request as a
/// whole (no field) is its message alone.
pub fn refusal(e: &RequestError) -> anyhow::Error {
    if e.field.is_empty() {
        anyhow!(e.render_message(&flag_of))
    } else {
        crate::checks::request_error(e, &flag_of)
    }
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::output::write(path, text.as_bytes())
}

/// Stages the sidecar `NAME.csv.json` of a CSV written by a command on its own (in a
/// report, summary.json states the provenance once): the CSV has no comment lines.
fn write_sidecar(csv: &Path, m: &LoadedModel) -> Result<()> {
    let sidecar = ornithopter::formats::io::sidecar_path(csv);
    write_text(
        &sidecar,
        &ornithopter::formats::io::sidecar_json(&computed_from(m), m.reconstructed),
    )
}

// ----- trim --sweep -----

/// Options of `trim --sweep`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Sweep the trim envelope over duty cycle and flight-path angle instead of trimming
    /// at one duty; writes tables and a figure into `--out`.
    #[arg(long)]
    pub sweep: bool,
    /// Output folder of the sweep.
    #[arg(
        long,
        conflicts_with = "duty_pct",
        value_name = "DIR",
        default_value = "trim_envelope"
    )]
    pub out: PathBuf,
    /// Lowest duty of the sweep, percent.
    #[arg(long, conflicts_with = "duty_pct", default_value_t = TrimSweepRequest::default().duty_from_pct)]
    pub duty_from_pct: f64,
    /// Highest duty of the sweep, percent.
    #[arg(long, conflicts_with = "duty_pct", default_value_t = TrimSweepRequest::default().duty_to_pct)]
    pub duty_to_pct: f64,
    /// Duty step of the sweep, percent.
    #[arg(long, conflicts_with = "duty_pct", default_value_t = TrimSweepRequest::default().duty_step_pct)]
    pub duty_step_pct: f64,
    /// Lowest commanded flight-path angle, degrees (descent negative).
    #[arg(long, conflicts_with = "duty_pct", default_value_t = TrimSweepRequest::default().gamma_from_deg, allow_hyphen_values = true)]
    pub gamma_from_deg: f64,
    /// Highest commanded flight-path angle, degrees.
    #[arg(
        long,
        conflicts_with = "duty_pct",
        default_value_t = TrimSweepRequest::default().gamma_to_deg,
        allow_hyphen_values = true
    )]
    pub gamma_to_deg: f64,
    /// Flight-path step, degrees.
    #[arg(long, conflicts_with = "duty_pct", default_value_t = TrimSweepRequest::default().gamma_step_deg)]
    pub gamma_step_deg: f64,
}

/// `ornithopter trim --sweep`.
pub fn trim_sweep(model: &ModelArg, a: &SweepArgs, format: Format) -> Result<()> {
    let sweep = TrimSweepRequest {
        duty_from_pct: a.duty_from_pct,
        duty_to_pct: a.duty_to_pct,
        duty_step_pct: a.duty_step_pct,
        gamma_from_deg: a.gamma_from_deg,
        gamma_to_deg: a.gamma_to_deg,
        gamma_step_deg: a.gamma_step_deg,
    }
    .check()
    .map_err(|e| refusal(&e))?;
    let m = load(model)?;
    let env = sweep.run(&m.vehicle());
    crate::report::control::write_trim_envelope(
        &m,
        &env,
        "Trim envelope over duty cycle",
        &a.out,
        "trim_envelope",
    )?;
    write_sidecar(&a.out.join("trim_envelope.csv"), &m)?;
    write_sidecar(&a.out.join("trim_flight_path.csv"), &m)?;
    let found = env.duties_trimmed();
    let reached = env.flight_path_trims();
    let (duties, gammas) = (sweep.duties_pct.len(), sweep.gammas_deg.len());
    if format == Format::Json {
        let files: Vec<String> = [
            "trim_envelope.csv",
            "trim_flight_path.csv",
            "trim_envelope.svg",
            "trim_envelope.png",
        ]
        .iter()
        .map(|f| a.out.join(f).display().to_string())
        .collect();
        let j = json!({
            "duties": duties,
            "duties_trimmed": found,
            "flight_path_angles": gammas,
            "flight_path_angles_reached": reached,
            "files": files,
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(());
    }
    println!(
        "trim envelope ({}): {found} of {duties} duties trimmed, {reached} of {gammas} flight-path angles reached; wrote {0}/trim_envelope.csv, trim_flight_path.csv (each with its .csv.json sidecar), trim_envelope.svg/.png",
        a.out.display(),
    );
    Ok(())
}

// ----- linearize -----

/// Arguments of `linearize`.
#[derive(Args, Debug)]
pub struct LinearizeArgs {
    /// Trim at this duty cycle, percent.
    #[arg(long, value_name = "P", conflicts_with = "flight_path_deg")]
    pub duty_pct: Option<f64>,
    /// Trim at this commanded flight-path angle, degrees (climb positive); the duty is
    /// solved for.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub flight_path_deg: Option<f64>,
    #[command(flatten)]
    pub model: ModelArg,
    /// Output format on standard output.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Also write the JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    pub out: Option<PathBuf>,
}

/// `ornithopter linearize`.
pub fn linearize(a: LinearizeArgs) -> Result<()> {
    let m = load(&a.model)?;
    let v = m.vehicle();
    let request = LinearizeRequest {
        duty_pct: a.duty_pct,
        flight_path_deg: a.flight_path_deg,
    };
    let lin = request.check(&v).map_err(|e| refusal(&e))?.run(&v)?;
    if let (Some(g), n @ 2..) = (a.flight_path_deg, lin.trims_found) {
        eprintln!("note: {n} trims reach {g} deg; using the first (lowest duty)");
    }
    let lm = lin.model;
    let j = json!(LinearInFileUnits::from(&lm));
    if let Some(p) = &a.out {
        write_text(p, &serde_json::to_string_pretty(&j)?)?;
    }
    match a.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&j)?),
        Format::Text => {
            let t = &lm.trim;
            println!(
                "Linearisation of equation 1.1 at {:.3} % duty ({}): airspeed {:.4} m/s, angle of attack {:.3} deg, pitch {:.3} deg, flight path {:.3} deg",
                t.duty_pct, m.name, t.airspeed_mps, t.aoa_rad.to_degrees(), t.pitch_rad.to_degrees(), t.flight_path_rad.to_degrees()
            );
            println!(
                "  exact derivatives of the interpolated model{}",
                if lm.kinks.is_empty() {
                    String::new()
                } else {
                    format!(
                        " (on a table node along {}: mean of the one-sided slopes)",
                        lm.kinks.join(", ")
                    )
                }
            );
            println!("  states: {}", STATE_NAMES.join(", "));
            println!("  A =");
            for r in 0..6 {
                let row: Vec<String> = (0..6).map(|c| format!("{:>11.4e}", lm.a[(r, c)])).collect();
                println!("    [{}]", row.join(" "));
            }
            let b: Vec<String> = lm.b.iter().map(|x| format!("{x:.4e}")).collect();
            println!("  B (per % duty) = [{}]'", b.join(", "));
            crate::shared::print_modes(&lm.modes, lm.passively_stable);
            if let Some(p) = &a.out {
                println!("  wrote {}", p.display());
            }
        }
    }
    Ok(())
}

// ----- control compare -----

/// `control` subcommands.
#[derive(Subcommand, Debug)]
pub enum ControlCommand {
    /// Fly PID, LQR and MPC through the four tasks (hold altitude, altitude step, speed
    /// step, pitch disturbance); write the table of measures and the figures.
    Compare(CompareArgs),
}

/// Arguments of `control compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "control_compare")]
    pub out: PathBuf,
    #[command(flatten)]
    pub model: ModelArg,
    /// Controller rate of all three controllers, Hz.
    #[arg(long, default_value_t = CompareRequest::default().rate_hz)]
    pub rate_hz: f64,
    /// MPC horizon, steps.
    #[arg(long, default_value_t = CompareRequest::default().horizon)]
    pub horizon: usize,
    /// Duty rate limit (enforced by the MPC, counted for all), %/s.
    #[arg(long, default_value_t = CompareRequest::default().rate_limit_pct_per_s)]
    pub rate_limit_pct_per_s: f64,
    /// Flight time of each task, s.
    #[arg(long, default_value_t = CompareRequest::default().duration_s)]
    pub duration_s: f64,
    /// Altitude step, m.
    #[arg(long, default_value_t = CompareRequest::default().altitude_step_m, allow_hyphen_values = true)]
    pub altitude_step_m: f64,
    /// Target airspeed of the speed step, m/s.
    #[arg(long, default_value_t = CompareRequest::default().target_airspeed_mps)]
    pub target_airspeed_mps: f64,
    /// Pitch-rate kick of the disturbance task, degrees/s.
    #[arg(long, default_value_t = CompareRequest::default().pitch_kick_dps, allow_hyphen_values = true)]
    pub pitch_kick_dps: f64,
}

/// `ornithopter control ...`.
pub fn run(c: ControlCommand) -> Result<()> {
    let ControlCommand::Compare(a) = c;
    let comparison = CompareRequest {
        rate_hz: a.rate_hz,
        horizon: a.horizon,
        rate_limit_pct_per_s: a.rate_limit_pct_per_s,
        duration_s: a.duration_s,
        altitude_step_m: a.altitude_step_m,
        target_airspeed_mps: a.target_airspeed_mps,
        pitch_kick_dps: a.pitch_kick_dps,
    }
    .check()
    .map_err(|e| refusal(&e))?;
    let m = load(&a.model)?;
    let pb = crate::progress::spinner("flying PID, LQR and MPC through the four tasks");
    let runs = comparison.run(&m.vehicle())?;
    let (figs, summary) = crate::report::control::write_comparison(&m, &comparison, &runs, &a.out)?;
    pb.finish_and_clear();
    print_table(&summary);
    let written = crate::output::commit()?;
    println!(
        "wrote {} files ({} figures as SVG + PNG with their time histories, control_compare.csv, control_compare.json):",
        written.len(),
        figs.len()
    );
    for p in &written {
        println!("  {}", p.display());
    }
    Ok(())
}

/// Prints the table of measures. A value serde_json would write as `null` (none, or
/// not finite) is a `-`, as it has always been read back from the summary.
fn print_table(summary: &CompareSummary) {
    println!(
        "{:<18} {:<5} {:>8} {:>10} {:>9} {:>9} {:>8} {:>6} {:>10}",
        "task", "ctrl", "rise s", "overshoot%", "settle s", "peak err", "effort%", "viol", "MPC ms"
    );
    let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
    let f = |v: Option<f64>| finite(v).map_or("-".to_string(), |x| format!("{x:.2}"));
    for r in &summary.runs {
        let m = r.metrics.as_ref();
        println!(
            "{:<18} {:<5} {:>8} {:>10} {:>9} {:>9.4} {:>8} {:>6} {:>10}{}",
            r.task,
            r.controller,
            f(m.and_then(|m| m.rise_time_s)),
            f(m.and_then(|m| m.overshoot_pct)),
            f(m.and_then(|m| m.settling_time_s)),
            finite(m.map(|m| m.peak_error)).unwrap_or(f64::NAN),
            f(m.map(|m| m.effort_rms_pct)),
            m.map_or("-".into(), |m| m.constraint_violations.to_string()),
            finite(r.mpc_solve_stats.map(|s| s.mean_s))
                .map_or(String::new(), |s| format!("{:.3}", s * 1e3)),
            r.diverged
                .as_ref()
                .map_or(String::new(), |d| format!("  DIVERGED: {}", json!(d)))
        );
    }
}
