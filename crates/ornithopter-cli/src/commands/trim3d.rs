//! `ornithopter trim3d`: steady flight of the 3-D body (straight, climbing, turning) with
//! its linear modes, and `--envelope`, the maneuver envelope against duty cycle. The
//! requests are the library's ([`Trim3dRequest`], the maneuver envelope's in
//! [`ornithopter::studies::turn_radius`]); the envelope's figure and files are the 3-D
//! chapter's ([`crate::report::body3d`]).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use ornithopter::analysis::trim3d::Trim3d;
use ornithopter::models::body3d::Vehicle3d;
use ornithopter::models::yaw::DEFAULT_MIN_TURN_RADIUS_M;
use ornithopter::models::yaw::DEFAULT_SPEED_MPS;
use ornithopter::pipeline::LoadedModel;
use ornithopter::studies::trim_request::Trim3dRequest;
use ornithopter::studies::turn_radius::ManeuverEnvelopeRequest;

use crate::args::Format;
use crate::args::ModelArg;
use crate::checks;
use crate::commands::control::refusal;
use crate::report::body3d::envelope_outputs;
use crate::shared::load;

/// Arguments of `trim3d`.
#[derive(Args, Debug)]
pub struct Trim3dArgs {
    /// Wing duty cycle, percent, inside the model's duty grid. Give two of --duty-pct,
    /// --elevator-deg and --flight-path-deg; the third is solved for (the elevator is 0,
    /// its trim setting, when only one of the others is given).
    #[arg(long, value_name = "P")]
    pub duty_pct: Option<f64>,
    /// Steady turn of this ground-track radius, m (positive turns right, negative left).
    #[arg(long, value_name = "R", allow_hyphen_values = true)]
    pub turn_radius_m: Option<f64>,
    /// Steady turn at this heading rate, degrees/s (positive right). 0: straight.
    #[arg(long, value_name = "W", allow_hyphen_values = true)]
    pub turn_rate_dps: Option<f64>,
    /// Flight-path angle, degrees (climb positive).
    #[arg(long, value_name = "G", allow_hyphen_values = true)]
    pub flight_path_deg: Option<f64>,
    /// Elevator deflection from its trim setting, degrees (within +-20).
    #[arg(long, value_name = "E", allow_hyphen_values = true)]
    pub elevator_deg: Option<f64>,
    /// Compute the maneuver envelope over the model's duty grid from 50 to 100 % and write
    /// envelope3d.csv, envelope3d.json and Figure 3D.2 into --out.
    #[arg(long)]
    pub envelope: bool,
    /// Output folder of --envelope (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub model: ModelArg,
    /// Output format on standard output.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// The 3-D vehicle of a loaded model: its body and tables, the lateral parameters and
/// heading loop at their documented defaults (the model file has none of its own).
pub fn vehicle3d(m: &LoadedModel) -> Vehicle3d {
    Vehicle3d::with_default_lateral(m.body, m.aero.clone())
}

/// `ornithopter trim3d`.
pub fn run(a: Trim3dArgs) -> Result<()> {
    let m = load(&a.model)?;
    let v = vehicle3d(&m);
    if a.envelope {
        for (flag, given) in [
            ("duty-pct", a.duty_pct.is_some()),
            ("turn-radius-m", a.turn_radius_m.is_some()),
            ("turn-rate-dps", a.turn_rate_dps.is_some()),
            ("flight-path-deg", a.flight_path_deg.is_some()),
            ("elevator-deg", a.elevator_deg.is_some()),
        ] {
            checks::unused(
                flag,
                given,
                "with --envelope (it scans the duty grid itself)",
            )?;
        }
        let out = a.out.as_deref().context("--envelope needs --out DIR")?;
        return envelope(&m, &v, out, a.format);
    }
    checks::unused(
        "out",
        a.out.is_some(),
        "without --envelope (a single trim prints to standard output)",
    )?;
    let request = Trim3dRequest {
        duty_pct: a.duty_pct,
        turn_radius_m: a.turn_radius_m,
        turn_rate_dps: a.turn_rate_dps,
        flight_path_deg: a.flight_path_deg,
        elevator_deg: a.elevator_deg,
    };
    let task = request.check(&v).map_err(|e| refusal(&e))?;
    let t = task.run(&v).context("no 3-D trim")?;
    match a.format {
        // Through a `Value`, so the keys come out in its (alphabetical) order.
        Format::Json => println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(t.in_file_units())?)?
        ),
        Format::Text => print_trim(&t, &m.name),
    }
    Ok(())
}

fn print_trim(t: &Trim3d, model: &str) {
    let kind = match t.turn_radius_m {
        None => "straight flight".to_string(),
        Some(r) => {
            format!(
                "steady {} turn",
                if t.turn_rate_radps > 0.0 {
                    "right"
                } else {
                    "left"
                }
            ) + &format!(" of radius {r:.4} m")
        }
    };
    println!("3-D trim, {kind} ({model}):");
    println!("  duty              {:.4} %", t.duty_pct);
    println!("  elevator          {:.3} deg", t.elevator_rad.to_degrees());
    println!("  airspeed          {:.4} m/s", t.airspeed_mps);
    println!("  angle of attack   {:.3} deg", t.aoa_rad.to_degrees());
    println!("  sideslip          {:.3} deg", t.sideslip_rad.to_degrees());
    println!("  roll (bank)       {:.3} deg", t.roll_rad.to_degrees());
    println!("  pitch             {:.3} deg", t.pitch_rad.to_degrees());
    println!(
        "  flight-path angle {:.3} deg (climb rate {:.4} m/s)",
        t.flight_path_rad.to_degrees(),
        t.climb_rate_mps
    );
    println!(
        "  turn rate         {:.3} deg/s",
        t.turn_rate_radps.to_degrees()
    );
    match t.turn_radius_m {
        Some(r) => println!("  turn radius       {r:.4} m"),
        None => println!("  turn radius       none (straight)"),
    }
    println!("  tail moment       {:.4} N mm", t.tail_moment_nm * 1e3);
    println!(
        "  residual          {:.2e} ({} Newton iterations)",
        t.residual, t.iterations
    );
    println!("  modes of the nine states that feed back (x, y, z add three zero eigenvalues):");
    crate::shared::print_mode_lines(&t.modes);
    println!(
        "  stable: {}",
        if t.stable {
            "yes (every mode decays)"
        } else {
            "NO (a mode grows)"
        }
    );
}

fn envelope(m: &LoadedModel, v: &Vehicle3d, out: &Path, format: Format) -> Result<()> {
    let request = ManeuverEnvelopeRequest::default();
    let env = (request.check(v).map_err(|e| refusal(&e))?).run(v)?;
    let summary = envelope_outputs(m, v, &request.settings, &env, out)?;
    let written = crate::output::commit()?;
    match format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&summary)?),
        Format::Text => {
            println!("Maneuver envelope of the 3-D body ({}):", m.name);
            println!(
                "  duty_%  min_level_turn_radius_m  bank_deg  airspeed_m/s  bound | climb_rate_m/s: elevator 0, range over +-20 deg"
            );
            for r in &env.rows {
                let t = r.tightest_turn.as_ref();
                println!(
                    "  {:6.1}  {:>23}  {:>8}  {:>12}  {} | {:+.4}, {:+.4} to {:+.4}",
                    r.duty_pct,
                    t.and_then(|t| t.turn_radius_m)
                        .map_or("none".into(), |x| format!("{x:.4}")),
                    t.map_or(String::new(), |t| format!("{:.2}", t.roll_rad.to_degrees())),
                    t.map_or(String::new(), |t| format!("{:.4}", t.airspeed_mps)),
                    r.turn_bound.describe(),
                    r.straight.climb_rate_mps,
                    r.min_climb.climb_rate_mps,
                    r.max_climb.climb_rate_mps
                );
            }
            println!(
                "  minimum turn radius at {DEFAULT_SPEED_MPS} m/s (report: {DEFAULT_MIN_TURN_RADIUS_M} m):"
            );
            for s in &env.at_speed {
                println!(
                    "    duty {:.3} %: step rule {:.4} m (10-90 % rise {:.4} s); tightest steady level turn {}",
                    s.duty_pct,
                    s.step_rule.radius_m,
                    s.step_rule.rise_time_s,
                    s.tightest_turn
                        .as_ref()
                        .and_then(|t| t.turn_radius_m)
                        .map_or("none".into(), |r| format!("{r:.4} m"))
                );
            }
        }
    }
    // On standard error, so that `--format json` leaves standard output pure JSON.
    for p in &written {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
