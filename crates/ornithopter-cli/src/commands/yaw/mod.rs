//! `ornithopter yaw ...`: the yaw-plane heading model, its identification, and the
//! window-traversal studies (report Section 1.2 and Chapter 4). See docs/yaw.md. Each
//! study's flags map onto its library request (`studies::window::yaw_request`), which
//! checks them and does the work; the figures are the report's yaw chapter
//! (`report::yaw`).

use std::path::{Path, PathBuf};

use anyhow::Result;
use ornithopter::formats::csv_rows as rows;
use ornithopter::studies::reachability::ReachCell;
use ornithopter::studies::reproduce::yaw::ReachCounts;
use ornithopter::studies::window::trials::without_index;
use ornithopter::studies::window::yaw_plane::CellResult;
use ornithopter::studies::window::yaw_plane::WindowSim;
use ornithopter::studies::window::yaw_request::outcome_detail;
use ornithopter::studies::window::yaw_request::overall_pct;
use ornithopter::studies::window::yaw_request::ScenarioRequest;
use ornithopter::studies::window::yaw_request::YawMontecarloRequest;
use ornithopter::studies::window::yaw_request::YawReachableRequest;
use ornithopter::studies::window::yaw_request::YawRequestError;
use ornithopter::studies::window::yaw_request::YawSimulateRequest;

use crate::checks;
use crate::report::yaw as figures;
use crate::shard::ShardArg;
use crate::shard::ShardFile;
use crate::shard::ShardSet;

/// Yaw-plane commands.
#[derive(clap::Args, Debug)]
pub struct YawArgs {
    /// The yaw command to run.
    #[command(subcommand)]
    pub command: YawCommand,
}

/// Scenario selection shared by the scenario commands.
#[derive(clap::Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// Scenario file (TOML). [default: the report's set-up, as in
    /// data/h2bird/window_scenario.toml]
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Override one scenario parameter, `section.key=value` (TOML value), e.g.
    /// `--set guidance.kp=2.5 --set camera.hfov_deg=50`. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ScenarioArgs {
    fn request(&self) -> ScenarioRequest {
        ScenarioRequest {
            file: self.scenario.clone(),
            overrides: self.set.clone(),
            resolved: None,
        }
    }
}

/// The yaw subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum YawCommand {
    /// Fly one window approach; write its time history as CSV and its picture.
    Simulate(SimulateArgs),
    /// Fit the heading model K/(1+Rs) (and optionally a delay) to a step-response log.
    Sysid(crate::commands::sysid::SysidArgs),
    /// Backward reachable sets (Figure 4.4): geometric and closed-loop, per grid cell.
    Reachable(ReachableArgs),
    /// Monte Carlo success map (Figure 4.5): success probability per grid cell.
    Montecarlo(MontecarloArgs),
}

/// `yaw simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Launch x in the scenario frame, m.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub x_m: f64,
    /// Launch y in the scenario frame (distance in front of the camera), m.
    #[arg(long, default_value_t = 0.8, allow_negative_numbers = true)]
    pub y_m: f64,
    /// Launch heading, degrees (0 = facing the window, +90 = parallel to it, right).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub heading_deg: f64,
    /// Add the scenario's launch noise and pixel noise, drawn from this seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output CSV (must end in .csv); the picture is written beside it with the same
    /// stem (.svg, .png).
    #[arg(long, default_value = "results/yaw/flight.csv")]
    pub out: PathBuf,
}

/// `yaw reachable`.
#[derive(clap::Args, Debug)]
pub struct ReachableArgs {
    /// Scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Grid spacing, m. [default: the scenario's study.reachable_grid_m, 0.05]
    #[arg(long)]
    pub grid_m: Option<f64>,
    /// Shard of the cells to fly (docs/distributed.md).
    #[command(flatten)]
    pub shard: ShardArg,
    /// Output CSV (must end in .csv); the picture is written beside it with the same
    /// stem (.svg, .png).
    #[arg(long, default_value = "results/yaw/reachable.csv")]
    pub out: PathBuf,
}

/// `yaw montecarlo`.
#[derive(clap::Args, Debug)]
pub struct MontecarloArgs {
    /// Scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Grid spacing, m. [default: study.montecarlo_grid_m, 0.1]
    #[arg(long)]
    pub grid_m: Option<f64>,
    /// Trials per cell. [default: study.trials, 40]
    #[arg(long)]
    pub trials: Option<u64>,
    /// Seed. [default: study.seed, 2013]
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads, 1 to 256 (results do not depend on it). [default: all cores]
    #[arg(long)]
    pub threads: Option<usize>,
    /// Shard of the cells to fly (docs/distributed.md).
    #[command(flatten)]
    pub shard: ShardArg,
    /// Output CSV (must end in .csv); the picture is written beside it with the same
    /// stem (.svg, .png).
    #[arg(long, default_value = "results/yaw/montecarlo.csv")]
    pub out: PathBuf,
}

mod merge;
pub use merge::{merge_montecarlo, merge_reachable};

/// The study name of `yaw reachable` in shard sidecars.
pub const REACHABLE_STUDY: &str = "yaw reachable";
/// The study name of `yaw montecarlo` in shard sidecars.
pub const MONTECARLO_STUDY: &str = "yaw montecarlo";

/// Runs a yaw command.
pub fn run(args: YawArgs) -> Result<()> {
    match args.command {
        YawCommand::Simulate(a) => simulate(a),
        YawCommand::Sysid(a) => crate::commands::sysid::sysid(a),
        YawCommand::Reachable(a) => reachable(a),
        YawCommand::Montecarlo(a) => montecarlo(a),
    }
}

/// A refused request in the command line's words: request fields as flags (`grid_m` is
/// `--grid-m`), scenario keys (`study.trials`) as they are.
fn refused(e: YawRequestError) -> anyhow::Error {
    let name = |f: &str| {
        if f.contains('.') {
            f.to_string()
        } else {
            checks::flag_of(f)
        }
    };
    match e {
        YawRequestError::Field(f) => checks::request_error(&f, &name),
        YawRequestError::Shard(s) => anyhow::anyhow!("--{s}"),
        YawRequestError::Scenario(s) => s.into(),
        YawRequestError::Invalid(s) => s.into(),
        e @ YawRequestError::NoStartCells => e.into(),
    }
}

fn simulate(a: SimulateArgs) -> Result<()> {
    crate::output::require_ext(&a.out, "csv", "--out")?;
    let study = YawSimulateRequest {
        scenario: a.scenario.request(),
        x_m: a.x_m,
        y_m: a.y_m,
        heading_deg: a.heading_deg,
        seed: a.seed,
    }
    .check()
    .map_err(refused)?;
    let flight = study.run();
    crate::output::write(&a.out, rows::csv_text(&flight.points)?.as_bytes())?;
    let files = figures::flight_figure(&study.sim, &flight, &a.out.with_extension(""))?;
    let (launch, outcome) = (flight.launch, flight.outcome);
    println!(
        "launch x = {:.3} m, y = {:.3} m, heading = {:.2} deg, speed = {:.3} m/s",
        launch.x_m,
        launch.y_m,
        launch.heading_rad.to_degrees(),
        launch.speed_mps
    );
    println!(
        "outcome: {} after {:.3} s ({})",
        outcome.reason(),
        outcome.time_s(),
        outcome_detail(&outcome)
    );
    crate::output::commit()?;
    println!("wrote {} and {}", a.out.display(), join_paths(&files));
    Ok(())
}

fn reachable(a: ReachableArgs) -> Result<()> {
    crate::output::require_ext(&a.out, "csv", "--out")?;
    let study = YawReachableRequest {
        scenario: a.scenario.request(),
        grid_m: a.grid_m,
        shard: a.shard.get()?,
    }
    .check()
    .map_err(refused)?;
    let cells = figures::run_reachable(&study);
    let Some(sh) = study.shard else {
        let cells: Vec<ReachCell> = cells.into_iter().map(|(_, c)| c).collect();
        return write_reachable(&study.sim, &cells, &a.out);
    };
    let files = crate::shard::write(
        &a.out,
        &ShardFile {
            study: REACHABLE_STUDY,
            settings: study.settings()?,
            shard: sh,
            units: study.units,
            unit: "cell",
            header: &rows::header::<ReachCell>(),
            rows: cells.iter().map(|(i, c)| (*i, rows::line(c))).collect(),
        },
    )?;
    println!("shard {sh}: {} of {} cells", cells.len(), study.units);
    crate::output::commit()?;
    println!("wrote {}", join_paths(&files));
    Ok(())
}

/// Writes `yaw reachable`'s CSV and figure at `out` and commits (the unsharded command
/// and the merge of its shards).
fn write_reachable(sim: &WindowSim, cells: &[ReachCell], out: &Path) -> Result<()> {
    let files = figures::write_reachable(sim, cells, out)?;
    let n = ReachCounts::of(cells);
    println!(
        "{} cells: {} geometrically feasible, {} closed-loop success",
        n.cells, n.geometric_feasible, n.closed_loop_success
    );
    crate::output::commit()?;
    println!("wrote {} and {}", out.display(), join_paths(&files));
    Ok(())
}

fn montecarlo(a: MontecarloArgs) -> Result<()> {
    crate::output::require_ext(&a.out, "csv", "--out")?;
    let study = YawMontecarloRequest {
        scenario: a.scenario.request(),
        grid_m: a.grid_m,
        trials: a.trials,
        seed: a.seed,
        threads: a.threads,
        shard: a.shard.get()?,
    }
    .check()
    .map_err(refused)?;
    // The request has checked the count; this warns when it is above the cores.
    checks::thread_count(a.threads)?;
    let opts = study.options;
    let t0 = std::time::Instant::now();
    let cells = figures::run_montecarlo(&study)?;
    let elapsed = t0.elapsed();
    let Some(sh) = study.shard else {
        let cells: Vec<CellResult> = without_index(cells);
        let files =
            figures::write_montecarlo(&study.sim, &cells, opts.grid_m, opts.trials, &a.out)?;
        println!(
            "{} cells x {} trials = {} flights in {:.2} s: overall success {:.1} %",
            cells.len(),
            opts.trials,
            cells.iter().map(|c| c.trials).sum::<u64>(),
            elapsed.as_secs_f64(),
            overall_pct(&cells)
        );
        crate::output::commit()?;
        println!("wrote {} and {}", a.out.display(), join_paths(&files));
        return Ok(());
    };
    let files = crate::shard::write(
        &a.out,
        &ShardFile {
            study: MONTECARLO_STUDY,
            settings: study.settings()?,
            shard: sh,
            units: study.units,
            unit: "cell",
            header: &rows::header::<CellResult>(),
            rows: cells
                .iter()
                .map(|(i, c)| (*i as u64, rows::line(c)))
                .collect(),
        },
    )?;
    println!(
        "shard {sh}: {} of {} cells x {} trials in {:.2} s",
        cells.len(),
        study.units,
        opts.trials,
        elapsed.as_secs_f64()
    );
    crate::output::commit()?;
    println!("wrote {}", join_paths(&files));
    Ok(())
}

/// The written files as one comma-separated list for a status line.
fn join_paths(files: &[PathBuf]) -> String {
    files
        .iter()
        .map(|f| f.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
