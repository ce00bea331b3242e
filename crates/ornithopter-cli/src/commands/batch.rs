//! `ornithopter batch`: many vehicles of either body at once on the batch engine, from
//! flags (N identical vehicles) or from a spec file with one row a vehicle; the flags
//! mapped onto the library's `sim::batch::request::BatchRequest`, which checks them,
//! reads the spec and flies the batch. Writes one row a vehicle with its final state
//! and status, and with `--record-every-s` the trajectories in long form.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use ornithopter::limits::{fmt_value, human_count};
use ornithopter::models::Vehicle;
use ornithopter::sim::batch::request::{BatchBody, BatchRequest, BatchRequestError};
use ornithopter::sim::batch::BatchMath;

use crate::args::ModelArg;
use crate::checks;
use crate::shared::load;

/// Arithmetic of the batch engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MathArg {
    /// The fastest path of this processor (AVX-512, AVX2 + FMA, or baseline).
    Auto,
    /// AVX-512 vectors with fused multiply-adds (refused where absent).
    Avx512,
    /// AVX2 vectors with fused multiply-adds (refused where absent).
    Avx2Fma,
    /// Baseline x86-64 vectors.
    Baseline,
    /// The reference: libm and the model's own look-up, bit for bit `simulate`.
    Exact,
}

/// The body the batch flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BodyArg {
    /// The sagittal body of equation 1.1 (6 states).
    Sagittal,
    /// The 3-D body (13 states, heading loop and elevator; docs/batch.md).
    #[value(name = "3d")]
    ThreeD,
}

/// Arguments of `batch`.
#[derive(Args, Debug)]
pub struct BatchArgs {
    /// The body: `sagittal` or `3d` (whose --spec columns are simulate3d's; docs/batch.md).
    #[arg(long, value_enum, default_value_t = BodyArg::Sagittal)]
    pub body: BodyArg,
    /// Number of identical vehicles (from the initial-condition flags), 1 to 1,000,000.
    /// Not with `--spec`.
    #[arg(long, value_name = "N")]
    pub vehicles: Option<usize>,
    /// Duty cycle of every vehicle, percent, inside the model's duty grid. Not with
    /// `--spec`, which gives one a vehicle.
    #[arg(long, value_name = "P")]
    pub duty_pct: Option<f64>,
    /// CSV with one row a vehicle: `duty_pct` and optionally the initial-condition
    /// columns `x_m,z_m,vx_mps,vz_mps,pitch_deg,q_dps` and the parameter columns
    /// `mass_kg,iyy_kgm2,pitch_damping_per_s,thrust_scale,lift_scale,moment_scale,wind_x_mps,wind_z_mps`
    /// (docs/batch.md).
    #[arg(long, value_name = "FILE.csv")]
    pub spec: Option<PathBuf>,
    /// Simulated time, s.
    #[arg(long, value_name = "T", default_value_t = 15.0)]
    pub duration_s: f64,
    /// Initial horizontal position, m (with `--vehicles`). [default: 0]
    #[arg(long)]
    pub x_m: Option<f64>,
    /// Initial height, m (with `--vehicles`). [default: 0]
    #[arg(long)]
    pub z_m: Option<f64>,
    /// Initial horizontal world speed, m/s (with `--vehicles`). [default: 0.85]
    #[arg(long)]
    pub vx_mps: Option<f64>,
    /// Initial vertical world speed, m/s, up positive (with `--vehicles`). [default: 0]
    #[arg(long)]
    pub vz_mps: Option<f64>,
    /// Initial pitch, degrees (with `--vehicles`). [default: 40]
    #[arg(long)]
    pub pitch_deg: Option<f64>,
    /// Initial pitch rate, degrees/s (with `--vehicles`). [default: 0]
    #[arg(long)]
    pub q_dps: Option<f64>,
    #[command(flatten)]
    pub model: ModelArg,
    /// Worker threads, 1 to 256 (results do not depend on it). [default: all cores]
    #[arg(long)]
    pub threads: Option<usize>,
    /// Arithmetic.
    #[arg(long, value_enum, default_value_t = MathArg::Auto)]
    pub math: MathArg,
    /// Record every vehicle's state at this interval, s, into `--trajectories`.
    #[arg(long, value_name = "S")]
    pub record_every_s: Option<f64>,
    /// Long-form trajectories CSV (`vehicle,t_s,...`), with `--record-every-s`.
    #[arg(long, value_name = "FILE.csv")]
    pub trajectories: Option<PathBuf>,
    /// Output CSV: one row a vehicle, its final state and status.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// The request's refusal with its fields spelt as flags.
fn refusal(e: BatchRequestError) -> anyhow::Error {
    let flag = |f: &str| checks::flag_of(f);
    let render =
        |m: &str| ornithopter::sim::request3d::RequestError::new("", m).render_message(&flag);
    match e {
        BatchRequestError::Field(e) => checks::request_error(&e, &flag),
        BatchRequestError::Request(m) => anyhow::anyhow!(render(&m)),
        BatchRequestError::SpecUnreadable { path, cause } => {
            anyhow::anyhow!("cannot read --spec {}: {cause}", path.display())
        }
        BatchRequestError::Spec(m) => anyhow::anyhow!(m),
    }
}

/// Writes `rows` rows to `path` through `row(i, body)`, in pieces of about 1 MiB.
fn write_rows(
    path: &Path,
    header: String,
    rows: impl Iterator<Item = (usize, usize)>,
    row: &dyn Fn(usize, usize, &mut String),
) -> Result<()> {
    let write_err = |e: std::io::Error| anyhow::anyhow!("cannot write {}: {e}", path.display());
    let mut f = crate::output::stream(path)?;
    let mut body = header;
    for (i, k) in rows {
        row(i, k, &mut body);
        if body.len() > 1 << 20 {
            f.write_all(body.as_bytes()).map_err(write_err)?;
            body.clear();
        }
    }
    f.write_all(body.as_bytes()).map_err(write_err)?;
    f.finish()
}

/// `ornithopter batch`, either body.
pub fn run(a: BatchArgs) -> Result<()> {
    crate::output::require_ext(&a.out, "csv", "out")?;
    if let Some(t) = &a.trajectories {
        crate::output::require_ext(t, "csv", "trajectories")?;
    }
    let request = BatchRequest {
        body: match a.body {
            BodyArg::Sagittal => BatchBody::Sagittal,
            BodyArg::ThreeD => BatchBody::ThreeD,
        },
        vehicles: a.vehicles,
        duty_pct: a.duty_pct,
        spec: a.spec.clone(),
        duration_s: a.duration_s,
        x_m: a.x_m,
        z_m: a.z_m,
        vx_mps: a.vx_mps,
        vz_mps: a.vz_mps,
        pitch_deg: a.pitch_deg,
        q_dps: a.q_dps,
        threads: a.threads,
        math: a.math.batch_math(),
        record_every_s: a.record_every_s,
        trajectories: a.trajectories.is_some(),
    };
    let m = load(&a.model)?;
    let model = Vehicle {
        body: m.body,
        aero: m.aero.clone(),
    };
    let flight = request.check(&model).map_err(refusal)?;
    if a.threads.is_some() {
        checks::thread_count(a.threads)?;
    }
    crate::output::ready()?;
    let pb = ProgressBar::new(flight.n_steps);
    let name = match a.body {
        BodyArg::Sagittal => "batch",
        BodyArg::ThreeD => "batch 3d",
    };
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{name} [{{bar:30}}] {{pos}}/{{len}} steps {{elapsed_precise}}"
        ))
        .expect("static template"),
    );
    let r = flight.run(&|done| pb.set_position(done)).context("batch")?;
    pb.finish_and_clear();
    let n = flight.len();
    write_rows(
        &a.out,
        r.final_header(),
        (0..n).map(|i| (i, 0)),
        &|i, _, s| r.write_final_row(i, s),
    )?;
    let mut written = vec![a.out.clone()];
    if let (Some(path), Some(_)) = (&a.trajectories, flight.record_every) {
        let rows = (0..n).flat_map(|i| (0..r.trajectory_len(i)).map(move |k| (i, k)));
        write_rows(path, r.trajectory_header(), rows, &|i, k, s| {
            r.write_trajectory_row(i, k, s)
        })?;
        written.push(path.clone());
    }
    crate::output::commit()?;
    let threads = flight.threads;
    println!(
        "flew {n} {}vehicles for {} s ({} vehicle-steps, {} path, {threads} thread{}) in {:.3} s: {:.1} ns a vehicle-step; {} frozen",
        if a.body == BodyArg::ThreeD { "3-D " } else { "" },
        fmt_value(a.duration_s),
        human_count(flight.work),
        r.path(),
        if threads == 1 { "" } else { "s" },
        r.stepping_s,
        r.stepping_s * 1e9 / flight.work,
        r.frozen()
    );
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

impl MathArg {
    /// The value as typed on the command line (`avx2-fma`), for error messages.
    pub(crate) fn flag_value(self) -> String {
        use clap::ValueEnum as _;
        self.to_possible_value()
            .map_or_else(|| format!("{self:?}"), |v| v.get_name().to_string())
    }

    /// The engine's arithmetic for this flag value.
    pub(crate) fn batch_math(self) -> BatchMath {
        match self {
            MathArg::Auto => BatchMath::Auto,
            MathArg::Avx512 => BatchMath::Avx512,
            MathArg::Avx2Fma => BatchMath::Avx2Fma,
            MathArg::Baseline => BatchMath::Baseline,
            MathArg::Exact => BatchMath::Exact,
        }
    }
}
