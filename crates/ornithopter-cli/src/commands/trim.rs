//! `trim`: the equilibrium at a duty cycle and its linear modes (`--sweep`: against duty).

use crate::shared::{load, print_modes, trim_json};

use anyhow::{Context, Result};
use clap::Args;
use ornithopter::studies::trim_request::TrimRequest;

use crate::args::Format;

use crate::args::ModelArg;

/// Arguments of `trim`.
#[derive(Args, Debug)]
pub struct TrimArgs {
    /// Duty cycle, percent (required unless `--sweep`).
    #[arg(
        long,
        value_name = "P",
        required_unless_present = "sweep",
        conflicts_with = "sweep"
    )]
    pub duty_pct: Option<f64>,
    #[command(flatten)]
    pub sweep: crate::commands::control::SweepArgs,
    #[command(flatten)]
    pub model: ModelArg,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// `ornithopter trim`.
pub fn trim(a: TrimArgs) -> Result<()> {
    if a.sweep.sweep {
        return crate::commands::control::trim_sweep(&a.model, &a.sweep, a.format);
    }
    let duty_pct = a
        .duty_pct
        .context("--duty-pct is required unless --sweep")?;
    let trim = TrimRequest { duty_pct }
        .check()
        .map_err(|e| crate::commands::control::refusal(&e))?;
    let m = load(&a.model)?;
    let t = trim.run(&m.vehicle())?;
    match a.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&trim_json(&t))?),
        Format::Text => {
            println!("Trim at {} % duty ({}):", t.duty_pct, m.name);
            println!("  airspeed          {:.4} m/s", t.airspeed_mps);
            println!("  angle of attack   {:.3} deg", t.aoa_rad.to_degrees());
            println!("  pitch             {:.3} deg", t.pitch_rad.to_degrees());
            println!(
                "  flight-path angle {:.3} deg",
                t.flight_path_rad.to_degrees()
            );
            println!("  u, w              {:.4}, {:.4} m/s", t.u_mps, t.w_mps);
            println!("  residual          {:.2e}", t.residual);
            print_modes(&t.modes, t.passively_stable);
        }
    }
    Ok(())
}
