//! `lab generate`, `model build`, `validate`, the regeneration of the bundled data and
//! the validation figures of `reproduce`: the path from raw logs to a calibrated model.

use crate::output::{stage_files, stage_lab_files};
use crate::shared::stage_build;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use ornithopter::analysis::calibrate::CorrectionMethod;
use ornithopter::lab::lab_files::h2bird_pipeline_bundle;
use ornithopter::lab::lab_files::lab_files;
use ornithopter::lab::virtual_lab::run_lab;
use ornithopter::lab::virtual_lab::VirtualLab;
use ornithopter::models::sagittal::BodyParams;
use ornithopter::pipeline::build_request::BuildRequest;
use ornithopter::pipeline::build_request::BODY_FIELDS;
use ornithopter::pipeline::model_build::build_model;
use ornithopter::pipeline::model_build::H2BIRD_MODEL_NAME;
use ornithopter::studies::validate::validation_report;
use ornithopter::studies::validate::validation_text;
use ornithopter::studies::validate_request::FreeFlightSource;
use ornithopter::studies::validate_request::SteadySettings;
use ornithopter::studies::validate_request::ValidateError;
use ornithopter::studies::validate_request::ValidateRequest;

use crate::args::Format;
use crate::args::ModelArg;

/// `lab` subcommands.
#[derive(Subcommand, Debug)]
pub enum LabCommand {
    /// Write the virtual lab's synthetic raw logs: DIR/wind_tunnel (manifest.csv and one
    /// force-torque log per trial) and DIR/free_flight (flights.csv and one
    /// motion-capture log per flight).
    Generate {
        /// Output folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Seed of every random stream (the bundled data use 2013).
        #[arg(long, default_value_t = ornithopter::lab::virtual_lab::H2BIRD_LAB_SEED)]
        seed: u64,
        /// The true vehicle the lab measures.
        #[arg(long, value_enum, default_value_t = crate::report::truth::TruthArg::Reconstructed)]
        truth: crate::report::truth::TruthArg,
    },
}

/// Arguments of `lab`.
#[derive(Args, Debug)]
pub struct LabArgs {
    #[command(subcommand)]
    pub command: LabCommand,
}

/// Correction method of `model build`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CorrectionArg {
    /// The tunnel tables as measured.
    None,
    /// The report's airspeed moment term and equilibrium shift.
    Report,
    /// The airflow-interaction correction fitted to every free-flight equilibrium.
    Calibrated,
}

impl From<CorrectionArg> for CorrectionMethod {
    fn from(c: CorrectionArg) -> Self {
        match c {
            CorrectionArg::None => CorrectionMethod::None,
            CorrectionArg::Report => CorrectionMethod::Report,
            CorrectionArg::Calibrated => CorrectionMethod::Calibrated,
        }
    }
}

/// Arguments of `model build`.
#[derive(Args, Debug)]
pub struct BuildArgs {
    /// Wind-tunnel campaign folder (with manifest.csv).
    #[arg(long, value_name = "DIR")]
    pub wind_tunnel: PathBuf,
    /// Free-flight campaign folder (with flights.csv).
    #[arg(long, value_name = "DIR")]
    pub free_flight: PathBuf,
    /// How to correct the tunnel tables with the free-flight equilibria.
    #[arg(long, value_enum)]
    pub correction: CorrectionArg,
    /// Model file to write; its tables go next to it.
    #[arg(long, value_name = "MODEL.toml")]
    pub out: PathBuf,
    /// Model name.
    #[arg(long, default_value = H2BIRD_MODEL_NAME)]
    pub name: String,
    /// Mass, kg (not in the logs). Default: the H2Bird's 13.6 g.
    #[arg(long, default_value_t = BodyParams::h2bird().mass_kg)]
    pub mass_kg: f64,
    /// Pitch moment of inertia, kg m^2. Default: the H2Bird's 3.0e-5.
    #[arg(long, default_value_t = BodyParams::h2bird().iyy_kgm2)]
    pub iyy_kgm2: f64,
    /// Linear pitch-rate damping, 1/s. Default: the reconstructed H2Bird's 20.
    #[arg(long, default_value_t = BodyParams::h2bird().pitch_damping_per_s)]
    pub pitch_damping_per_s: f64,
    /// `report`: duty of the free-flight point of the equilibrium shift, percent.
    /// [default: the free-flight duty nearest the middle of the flights' duty range]
    #[arg(long, value_name = "P")]
    pub shift_duty_pct: Option<f64>,
    /// `report`: shift to the measured point exactly instead of rounding it as the report
    /// quotes it (0.1 m/s, 1 degree).
    #[arg(long)]
    pub exact_shift_point: bool,
    #[command(flatten)]
    pub steady: SteadyArgs,
}

/// How a free flight's steady segment is found (docs/raw-data.md).
#[derive(Args, Debug, Clone, Default)]
pub struct SteadyArgs {
    /// Width of the moving means of speed and pitch that average out the wing beat, s.
    /// [default: 1]
    #[arg(long, value_name = "S")]
    pub moving_mean_s: Option<f64>,
    /// Half-width of the band the moving-mean speed stays in over a steady segment, m/s.
    /// [default: 0.02]
    #[arg(long, value_name = "MPS")]
    pub steady_speed_tol_mps: Option<f64>,
    /// Half-width of the band the moving-mean pitch stays in, degrees. [default: 2]
    #[arg(long, value_name = "DEG")]
    pub steady_angle_tol_deg: Option<f64>,
    /// Shortest steady segment for a flight to count as settled, s. [default: 2]
    #[arg(long, value_name = "S")]
    pub min_steady_s: Option<f64>,
}

impl SteadyArgs {
    /// The settings given.
    pub fn settings(&self) -> SteadySettings {
        SteadySettings {
            moving_mean_s: self.moving_mean_s,
            steady_speed_tol_mps: self.steady_speed_tol_mps,
            steady_angle_tol_deg: self.steady_angle_tol_deg,
            min_steady_s: self.min_steady_s,
        }
    }
}

/// Arguments of `validate`.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    #[command(flatten)]
    pub model: ModelArg,
    /// Free flight: a campaign folder (with flights.csv) or a free-flight table CSV
    /// (duty_pct,airspeed_mps,aoa_deg,pitch_deg). Default: the model's own table.
    #[arg(long, value_name = "DIR")]
    pub free_flight: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    #[command(flatten)]
    pub steady: SteadyArgs,
}

/// `ornithopter lab ...`.
pub fn lab(a: LabArgs) -> Result<()> {
    match a.command {
        LabCommand::Generate { out, seed, truth } => {
            crate::output::ready()?;
            if truth == crate::report::truth::TruthArg::BladeElement {
                return crate::report::truth::generate(&out, seed);
            }
            let lab = VirtualLab {
                seed,
                ..VirtualLab::h2bird()
            };
            let o = run_lab(&lab);
            // Each campaign folder replaces an older one of the same name as a whole at commit.
            let dirs = stage_lab_files(&out, lab_files(&o, seed))?;
            println!(
                "wrote {} wind-tunnel trials and {} free flights (SYNTHETIC, seed {seed}) to {}",
                o.trials.len(),
                o.flights.len(),
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(" and ")
            );
        }
    }
    Ok(())
}

/// `ornithopter model build`.
pub fn build(a: BuildArgs) -> Result<()> {
    let request = BuildRequest {
        method: a.correction.into(),
        name: a.name.clone(),
        body: BodyParams {
            mass_kg: a.mass_kg,
            iyy_kgm2: a.iyy_kgm2,
            pitch_damping_per_s: a.pitch_damping_per_s,
            ..BodyParams::h2bird()
        },
        shift_duty_pct: a.shift_duty_pct,
        exact_shift_point: a.exact_shift_point,
        mocap: a.steady.settings().processing(),
    };
    let opts = request.check().map_err(|e| {
        if BODY_FIELDS.contains(&e.field.as_str()) {
            anyhow::anyhow!(
                "invalid body parameter (--mass-kg, --iyy-kgm2, --pitch-damping-per-s): {} {}",
                e.field,
                e.message
            )
        } else {
            crate::checks::request_error(&e, &crate::checks::flag_of)
        }
    })?;
    crate::output::ready()?;
    let b = build_model(&a.wind_tunnel, &a.free_flight, &opts)
        .context("model build failed; nothing written")?;
    let written = stage_build(&a.out, &b).context("cannot write the model")?;
    println!(
        "built {} ({} correction) from {} wind-tunnel trials and {} flights; wrote {} files:",
        a.out.display(),
        opts.method.as_str(),
        b.wind_tunnel.trials.len(),
        b.free_flight.flights.len(),
        written.len()
    );
    for w in &written {
        println!("  {}", w.display());
    }
    for f in &b.free_flight.flights {
        if let Some(r) = &f.unsettled_reason {
            eprintln!(
                "note: flight `{}` ({} %) is not averaged: {r}",
                f.spec.flight, f.spec.duty_pct
            );
        }
    }
    if let Some(c) = &b.provenance.calibration {
        println!(
            "calibration: {} parameters from {} equations; rms residuals thrust {:.2e} N, lift {:.2e} N, moment {:.4} N mm",
            c.parameters, c.equations, c.rms_thrust_n, c.rms_lift_n, c.rms_moment_nmm
        );
    }
    Ok(())
}

/// `ornithopter validate`.
pub fn validate(a: ValidateArgs) -> Result<()> {
    let m = crate::shared::load(&a.model)?;
    let request = ValidateRequest {
        free_flight: FreeFlightSource::of(a.free_flight.as_deref()),
        steady: a.steady.settings(),
    };
    let v = request.run(&m).map_err(|e| match e {
        ValidateError::Request(e) => crate::checks::request_error(&e, &crate::checks::flag_of),
        e => anyhow::Error::new(e),
    })?;
    match a.format {
        Format::Json => println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(validation_report(&v))?)?
        ),
        Format::Text => {
            println!("Validation of {} ({})", m.name, m.path.display());
            if m.reconstructed {
                println!("  [RECONSTRUCTED data, not measurements]");
            }
            print!("{}", validation_text(&v));
        }
    }
    Ok(())
}

/// `ornithopter data generate`: the bundled data set through the lab and the pipeline.
pub fn generate_bundle(out: &Path) -> Result<()> {
    let scratch = std::env::temp_dir().join(format!("ornithopter-bundle-{}", std::process::id()));
    crate::output::register_scratch(&scratch);
    let files = h2bird_pipeline_bundle(&scratch);
    let _ = std::fs::remove_dir_all(&scratch);
    crate::output::forget_scratch(&scratch);
    let files = files?;
    let refs: Vec<(String, &str)> = files.iter().map(|(n, t)| (n.clone(), t.as_str())).collect();
    let written = stage_files(out, &refs)?;
    crate::output::commit()?;
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
