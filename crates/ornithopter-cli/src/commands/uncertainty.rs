//! `ornithopter uncertainty`: the wind-tunnel tables' per-cell uncertainty carried
//! through to the open-loop steady states (docs/uncertainty.md). The flags map onto the
//! library's `studies::uncertainty_request::UncertaintyRequest`, which checks them and
//! runs the study; the tables come from the library, the figures and summary from
//! `report::uncertainty`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use ornithopter::studies::reproduce::uncertainty::StudySummary;
use ornithopter::studies::uncertainty::Method;
use ornithopter::studies::uncertainty::Spread;
use ornithopter::studies::uncertainty_request::UncertaintyRequest;
use ornithopter::studies::uncertainty_request::{flights_csv, uncertainty_csv};
use serde_json::json;

use crate::args::ModelArg;
use crate::report::uncertainty::{study_error, write_figures};
use crate::shared::load;

/// Arguments of `uncertainty`.
#[derive(clap::Args, Debug)]
pub struct UncertaintyArgs {
    /// Perturbed models to draw, 1 to 10 000 (docs/limits.md).
    #[arg(long, value_name = "N")]
    pub samples: u64,
    /// Seed of the generator every perturbation is drawn from.
    #[arg(long, value_name = "S")]
    pub seed: u64,
    #[command(flatten)]
    pub model: ModelArg,
    /// How the cells' errors are related: `independent` (every cell and channel on its
    /// own) or `correlated` (one draw per table and channel moves the whole surface).
    #[arg(long, value_enum, default_value = "independent")]
    pub method: MethodArg,
    /// The sigma of a cell: `sem` (the standard error of the tabulated mean) or `std`
    /// (the sample standard deviation of the loads within a trial: mostly the wing
    /// beat, a pessimistic bound).
    #[arg(long, value_enum, default_value = "sem")]
    pub spread: SpreadArg,
    /// Worker threads, 1 to 256 (results do not depend on it). [default: all cores]
    #[arg(long, value_name = "K")]
    pub threads: Option<usize>,
    /// Output folder: uncertainty.csv, flights.csv, summary.json and three figures (SVG
    /// and PNG). Written as a whole at the end; an existing folder must be empty or an
    /// earlier output of this command.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// `--method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Independent cells.
    Independent,
    /// Correlated surfaces.
    Correlated,
}

/// `--spread`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SpreadArg {
    /// Standard error of the mean.
    Sem,
    /// Sample standard deviation.
    Std,
}

/// `ornithopter uncertainty`.
pub fn run(a: UncertaintyArgs) -> Result<()> {
    let request = UncertaintyRequest {
        samples: a.samples,
        seed: a.seed,
        method: match a.method {
            MethodArg::Independent => Method::Independent,
            MethodArg::Correlated => Method::Correlated,
        },
        spread: match a.spread {
            SpreadArg::Sem => Spread::Sem,
            SpreadArg::Std => Spread::Std,
        },
        threads: a.threads,
        ..UncertaintyRequest::default()
    };
    let m = load(&a.model)?;
    let study = request
        .check(&m)
        .map_err(|e| study_error(e, &crate::checks::flag_of))?;
    crate::checks::warn_above_cores(study.threads);
    let (opts, spread) = (&study.opts, &study.free_flight_spread);
    crate::output::ready()?;
    let staging = crate::output::stage_dir(&a.out, "uncertainty.csv")?;
    let t0 = std::time::Instant::now();
    let pb = ProgressBar::new(study.flights());
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} flights {elapsed_precise}")
            .expect("static template")
            .progress_chars("=> "),
    );
    pb.set_prefix("uncertainty");
    let r = study.run(&m, &|d| pb.set_position(d))?;
    pb.finish_and_clear();
    let elapsed = t0.elapsed().as_secs_f64();
    let mut files = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<()> {
        crate::output::write(&staging.join(name), bytes)?;
        files.push(name.to_string());
        Ok(())
    };
    put("uncertainty.csv", uncertainty_csv(&r).as_bytes())?;
    put("flights.csv", flights_csv(&r).as_bytes())?;
    files.extend(write_figures(&m, &r, opts, spread.as_ref(), &staging)?);
    files.push("summary.json".into());
    let summary = json!(StudySummary::new(&m, &study, &r, files.clone()));
    crate::output::write(
        &staging.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    let flights: u64 = r.duties.iter().map(|d| d.finished + d.failed).sum();
    let failed: u64 = r.duties.iter().map(|d| d.failed).sum();
    eprintln!(
        "{} perturbed models x {} duties: {flights} flights ({failed} failed) and the nominal's in {elapsed:.2} s",
        opts.samples,
        opts.duties_pct.len()
    );
    eprintln!(
        "free-flight point: {}",
        ornithopter::studies::reproduce::uncertainty::point_text(opts)
    );
    println!(
        "wrote {} in {}",
        files.join(", "),
        Path::new(&a.out).display()
    );
    Ok(())
}
