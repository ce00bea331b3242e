//! `ornithopter simulate3d`: one flight of the 3-D body, with the tail's two controls
//! and wind, written as CSV.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use ornithopter::analysis::trim::solve_trim;
use ornithopter::models::body3d::Input3d;
use ornithopter::models::body3d::State3d;
use ornithopter::models::body3d::Vehicle3d;
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::wind::DrydenParams;
use ornithopter::models::wind::Gust;
use ornithopter::models::wind::Severity;
use ornithopter::models::wind::TurbulenceSeries;
use ornithopter::models::wind::WindField;
use ornithopter::models::wind::MAX_WIND_MPS;
use ornithopter::models::Vehicle;
use ornithopter::sim::three_d::simulate3d_into;
use ornithopter::sim::three_d::Sample3d;
use ornithopter::sim::three_d::Sim3dConfig;

use crate::checks;
use crate::shared::load;
use crate::ModelArg;

/// MIL-F-8785C turbulence severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TurbulenceArg {
    /// W_20 = 15 kt.
    Light,
    /// W_20 = 30 kt.
    Moderate,
    /// W_20 = 45 kt.
    Severe,
}

/// Arguments of `simulate3d`.
#[derive(Args, Debug)]
pub struct Simulate3dArgs {
    /// Wing-drive duty cycle, percent, inside the model's duty grid.
    #[arg(long, value_name = "P")]
    pub duty_pct: f64,
    /// Heading command sent to the on-board heading loop, degrees (positive to the
    /// right); the heading settles at K times it. [default: the command that holds the
    /// initial heading, --heading-deg / K]
    #[arg(long, value_name = "H")]
    pub heading_command_deg: Option<f64>,
    /// A step of the heading command by H degrees at --heading-step-at-s (the heading
    /// changes by K H).
    #[arg(long, value_name = "H")]
    pub heading_step_deg: Option<f64>,
    /// Time of the heading-command step, s. [default: 0.5]
    #[arg(long, value_name = "T")]
    pub heading_step_at_s: Option<f64>,
    /// Elevator deflection from its trim setting, degrees (positive pitches nose up).
    #[arg(long, value_name = "E", default_value_t = 0.0)]
    pub elevator_deg: f64,
    /// Steady wind, world frame (x forward, y left, z up), m/s: `X,Y,Z`.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub wind_mps: Option<String>,
    /// A 1-cosine gust (MIL-F-8785C shape), repeatable: `START_S:RAMP_M:VX,VY,VZ`, the
    /// time it is entered, its ramp length d_m (it rises over d_m and falls over
    /// another d_m, penetrated at the duty's trim airspeed) and its peak world velocity.
    #[arg(long, value_name = "T:D:X,Y,Z", allow_hyphen_values = true)]
    pub gust: Vec<String>,
    /// Dryden turbulence (MIL-F-8785C low-altitude model), seeded by --seed.
    #[arg(long, value_enum)]
    pub turbulence: Option<TurbulenceArg>,
    /// Altitude of the turbulence model, m (the standard's lowest is 10 ft = 3.05 m;
    /// below it its values hold). [default: 2]
    #[arg(long)]
    pub turbulence_altitude_m: Option<f64>,
    /// Seed of the turbulence. [default: 2013]
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulated time, s.
    #[arg(long, value_name = "T", default_value_t = 15.0)]
    pub duration_s: f64,
    /// Initial x (forward), m.
    #[arg(long, default_value_t = 0.0)]
    pub x_m: f64,
    /// Initial y (left), m.
    #[arg(long, default_value_t = 0.0)]
    pub y_m: f64,
    /// Initial height, m (up positive).
    #[arg(long, default_value_t = 0.0)]
    pub z_m: f64,
    /// Initial horizontal speed along the initial heading, m/s. The report: 0.85.
    #[arg(long, default_value_t = 0.85)]
    pub vx_mps: f64,
    /// Initial vertical speed, m/s, up positive.
    #[arg(long, default_value_t = 0.0)]
    pub vz_mps: f64,
    /// Initial pitch, degrees, nose-up positive. The report: 40.
    #[arg(long, default_value_t = 40.0)]
    pub pitch_deg: f64,
    /// Initial pitch rate, degrees/s.
    #[arg(long, default_value_t = 0.0)]
    pub q_dps: f64,
    /// Initial heading, degrees, positive to the right (clockwise seen from above).
    #[arg(long, default_value_t = 0.0)]
    pub heading_deg: f64,
    #[command(flatten)]
    pub model: ModelArg,
    /// RK4 integration step, s.
    #[arg(long, default_value_t = 0.001)]
    pub step_s: f64,
    /// Interval between written rows, s.
    #[arg(long, default_value_t = 0.01)]
    pub record_every_s: f64,
    /// Output CSV file.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// The CSV header of a 3-D flight.
pub const FLIGHT3D_CSV_HEADER: &str = "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,heading_deg,u_mps,v_mps,w_mps,p_dps,q_dps,r_dps,airspeed_mps,aoa_deg,sideslip_deg,duty_pct,heading_command_deg,elevator_deg\n";

/// Appends one CSV row of a 3-D sample.
pub fn flight3d_csv_row(row: &mut String, s: &Sample3d) {
    use std::fmt::Write as _;
    let (roll, pitch, _) = s.state.euler_rad();
    let p = s.state.position_m;
    let v = s.state.velocity_body_mps;
    let w = s.state.rates_body_radps;
    let _ = writeln!(
        row,
        "{:.4},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.6},{:.4},{:.4},{:.4},{:.4},{:.4}",
        s.t_s,
        p[0],
        p[1],
        p[2],
        roll.to_degrees(),
        pitch.to_degrees(),
        s.aux.heading_rad.to_degrees(),
        v[0],
        v[1],
        v[2],
        w[0].to_degrees(),
        w[1].to_degrees(),
        w[2].to_degrees(),
        s.aux.airspeed_mps,
        s.aux.aoa_rad.to_degrees(),
        s.aux.sideslip_rad.to_degrees(),
        s.input.duty_pct,
        s.input.heading_command_rad.to_degrees(),
        s.input.elevator_rad.to_degrees(),
    );
}

fn parse_vec3(flag: &str, text: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 3 {
        bail!("--{flag}: expected three comma-separated speeds X,Y,Z in m/s, found `{text}`");
    }
    let mut v = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        let x: f64 = p
            .trim()
            .parse()
            .with_context(|| format!("--{flag}: `{p}` is not a speed in m/s"))?;
        if !(x.is_finite() && x.abs() <= MAX_WIND_MPS) {
            bail!("--{flag}: component {x} in `{text}` must be a finite speed within +-{MAX_WIND_MPS} m/s");
        }
        v[k] = x;
    }
    Ok(v)
}

fn parse_gust(text: &str, penetration_speed_mps: f64) -> Result<Gust> {
    let mut it = text.splitn(3, ':');
    let (Some(t), Some(d), Some(v)) = (it.next(), it.next(), it.next()) else {
        bail!("--gust: expected `START_S:RAMP_M:VX,VY,VZ`, found `{text}`");
    };
    let start_s: f64 = t
        .trim()
        .parse()
        .with_context(|| format!("--gust: `{t}` is not a time in s"))?;
    let ramp_length_m: f64 = d
        .trim()
        .parse()
        .with_context(|| format!("--gust: `{d}` is not a length in m"))?;
    let g = Gust {
        start_s,
        ramp_length_m,
        amplitude_mps: parse_vec3("gust", v)?,
        penetration_speed_mps,
    };
    g.validate().with_context(|| format!("--gust `{text}`"))?;
    if ramp_length_m > ornithopter::limits::MAX_POSITION_M {
        bail!(
            "--gust `{text}`: ramp length {ramp_length_m} m is beyond {} m",
            ornithopter::limits::MAX_POSITION_M
        );
    }
    Ok(g)
}

/// `ornithopter simulate3d`.
pub fn simulate3d(a: Simulate3dArgs) -> Result<()> {
    crate::output::require_ext(&a.out, "csv", "--out")?;
    for (flag, v) in [("x-m", a.x_m), ("y-m", a.y_m), ("z-m", a.z_m)] {
        checks::position(flag, v)?;
    }
    checks::within(
        "vx-mps",
        a.vx_mps,
        -50.0,
        50.0,
        "m/s (the divergence bound)",
    )?;
    checks::within(
        "vz-mps",
        a.vz_mps,
        -50.0,
        50.0,
        "m/s (the divergence bound)",
    )?;
    checks::within("pitch-deg", a.pitch_deg, -360.0, 360.0, "degrees")?;
    checks::within("heading-deg", a.heading_deg, -360.0, 360.0, "degrees")?;
    let max_q = 200f64.to_degrees();
    checks::within(
        "q-dps",
        a.q_dps,
        -max_q,
        max_q,
        "degrees/s (the divergence bound)",
    )?;
    checks::within("elevator-deg", a.elevator_deg, -45.0, 45.0, "degrees")?;
    if let Some(h) = a.heading_command_deg {
        checks::within("heading-command-deg", h, -3600.0, 3600.0, "degrees")?;
        if a.heading_step_deg.is_some() {
            bail!("--heading-command-deg and --heading-step-deg exclude each other: give a constant command or a step");
        }
    }
    if let Some(h) = a.heading_step_deg {
        checks::within("heading-step-deg", h, -3600.0, 3600.0, "degrees")?;
    }
    checks::unused(
        "heading-step-at-s",
        a.heading_step_at_s.is_some() && a.heading_step_deg.is_none(),
        "without --heading-step-deg",
    )?;
    let step_at_s = a.heading_step_at_s.unwrap_or(0.5);
    checks::within(
        "heading-step-at-s",
        step_at_s,
        0.0,
        a.duration_s.max(0.0),
        "s (inside the flight)",
    )?;
    checks::unused(
        "seed",
        a.seed.is_some() && a.turbulence.is_none(),
        "without --turbulence",
    )?;
    checks::unused(
        "turbulence-altitude-m",
        a.turbulence_altitude_m.is_some() && a.turbulence.is_none(),
        "without --turbulence",
    )?;
    checks::positive("duration-s", a.duration_s)?;
    checks::positive("step-s", a.step_s)?;
    checks::positive("record-every-s", a.record_every_s)?;
    if a.duration_s < a.step_s {
        bail!(
            "--duration-s {} is shorter than --step-s {}",
            a.duration_s,
            a.step_s
        );
    }
    if a.record_every_s < a.step_s * (1.0 - 1e-9) {
        bail!(
            "--record-every-s {} is shorter than --step-s {}: rows are recorded on steps",
            a.record_every_s,
            a.step_s
        );
    }
    checks::sim_budget(
        "duration-s",
        a.duration_s,
        a.step_s,
        "--step-s",
        a.record_every_s,
    )?;
    let steady = match &a.wind_mps {
        Some(t) => parse_vec3("wind-mps", t)?,
        None => [0.0; 3],
    };

    let m = load(&a.model)?;
    checks::duty_in_grid(&format!("--duty-pct {}", a.duty_pct), a.duty_pct, &m)?;
    let v2 = Vehicle {
        body: m.body,
        aero: m.aero.clone(),
    };
    let vehicle = Vehicle3d::with_default_lateral(m.body, m.aero);
    // Gusts and turbulence are penetrated at the duty's trim airspeed (the initial
    // airspeed if the duty has no trim).
    let initial_speed = a.vx_mps.hypot(a.vz_mps);
    let reference_speed = solve_trim(&v2, a.duty_pct)
        .map(|t| t.airspeed_mps)
        .unwrap_or(initial_speed)
        .max(0.1);
    let gusts = a
        .gust
        .iter()
        .map(|g| parse_gust(g, reference_speed))
        .collect::<Result<Vec<_>>>()?;
    for (g, text) in gusts.iter().zip(&a.gust) {
        if g.start_s >= a.duration_s {
            bail!(
                "--gust `{text}` starts at {} s, at or after the end of the flight (--duration-s {}): it would do nothing",
                g.start_s,
                a.duration_s
            );
        }
    }
    let heading0 = a.heading_deg.to_radians();
    let turbulence = match a.turbulence {
        None => None,
        Some(sev) => {
            let alt = a.turbulence_altitude_m.unwrap_or(2.0);
            checks::within(
                "turbulence-altitude-m",
                alt,
                0.0,
                304.8,
                "m (the low-altitude model's range, 1000 ft)",
            )?;
            let severity = match sev {
                TurbulenceArg::Light => Severity::Light,
                TurbulenceArg::Moderate => Severity::Moderate,
                TurbulenceArg::Severe => Severity::Severe,
            };
            let p = DrydenParams::low_altitude(severity, alt)?;
            let sigma = p.sigma_mps.iter().cloned().fold(0.0, f64::max);
            if sigma > 0.5 * reference_speed {
                eprintln!(
                    "warning: MIL-F-8785C {sev:?} turbulence at {alt} m has a gust intensity of {sigma:.2} m/s (one sigma), against the vehicle's {reference_speed:.2} m/s airspeed: the flight will leave the tables' range and may tumble (the standard's intensities are for aircraft outdoors; see docs/3d.md)"
                );
            }
            // Sampled at 100 Hz (the Dryden spectra have no power near it at these
            // speeds) and interpolated at the integration stages.
            let dt = a.step_s.max(0.01);
            // The world course is measured from +x towards +y (left); heading is to the
            // right.
            Some(TurbulenceSeries::generate(
                &p,
                reference_speed,
                -heading0,
                a.duration_s,
                dt,
                a.seed.unwrap_or(2013),
            )?)
        }
    };
    let wind = WindField {
        steady_mps: steady,
        gusts,
        turbulence,
    };
    wind.validate()?;

    let k = vehicle.heading.k;
    let hold = heading0 / k;
    let duty = a.duty_pct;
    let elevator = a.elevator_deg.to_radians();
    let command_at = |t: f64| match (a.heading_command_deg, a.heading_step_deg) {
        (Some(h), _) => h.to_radians(),
        (None, Some(step)) if t >= step_at_s => hold + step.to_radians(),
        _ => hold,
    };
    let mut pilot = |t: f64, _s: &State3d| {
        Ok(Input3d {
            duty_pct: duty,
            heading_command_rad: command_at(t),
            elevator_rad: elevator,
        })
    };
    let planar = SagittalState::from_world_velocity(
        a.x_m,
        a.z_m,
        a.vx_mps,
        a.vz_mps,
        a.pitch_deg.to_radians(),
        a.q_dps.to_radians(),
    );
    let initial = State3d::from_euler(
        [a.x_m, a.y_m, a.z_m],
        0.0,
        planar.theta_rad,
        heading0,
        [planar.u_mps, 0.0, planar.w_mps],
        [0.0, planar.q_radps, 0.0],
    );
    let cfg = Sim3dConfig {
        duration_s: a.duration_s,
        step_s: a.step_s,
        control_period_s: a.step_s,
        record_every_s: a.record_every_s,
        ..Sim3dConfig::default()
    };

    let mut csv = crate::output::CsvStream::new(&a.out, FLIGHT3D_CSV_HEADER)?;
    let out = simulate3d_into(&vehicle, &mut pilot, initial, &wind, &cfg, &mut |s| {
        csv.row(|r| flight3d_csv_row(r, s))
    })
    .context("simulation failed; nothing written")?;
    let rows = csv.finish()?;
    crate::output::commit()?;
    let Some(last) = out.samples.last() else {
        bail!("the flight recorded no sample; nothing written");
    };
    let (roll, pitch, _) = last.state.euler_rad();
    let p = last.state.position_m;
    println!(
        "wrote {} ({rows} rows). Final: t = {:.3} s, x = {:.3} m, y = {:.3} m, z = {:.3} m, airspeed {:.3} m/s, roll {:.2} deg, pitch {:.2} deg, heading {:.2} deg",
        a.out.display(),
        last.t_s,
        p[0],
        p[1],
        p[2],
        last.aux.airspeed_mps,
        roll.to_degrees(),
        pitch.to_degrees(),
        last.aux.heading_rad.to_degrees()
    );
    if out.out_of_grid.total() > 0 {
        eprintln!(
            "note: {} table look-ups fell outside the model grid (their values are the edge's, by the model's policy)",
            out.out_of_grid.total()
        );
    }
    if out.tail_saturated_steps > 0 {
        eprintln!(
            "note: the tail moment was saturated on {} steps",
            out.tail_saturated_steps
        );
    }
    Ok(())
}
