//! `ornithopter window3d ...`: the window traversal in 3-D. Same
//! scenario flags and CSV conventions as `yaw simulate` / `yaw montecarlo`; the third
//! dimension's parameters are `--set window3d.key=value`. See docs/3d.md.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use ornithopter::models::body3d::Vehicle3d;
use ornithopter::studies::shard::Shard;
use ornithopter::studies::window::protocol_starts::edge_protocol_starts3d;
use ornithopter::studies::window::protocol_starts::front_protocol_starts;
use ornithopter::studies::window::scenario_file::load_scenario;
use ornithopter::studies::window::trials::protocol_trials;
use ornithopter::studies::window::trials::success_map;
use ornithopter::studies::window::trials::success_rate;
use ornithopter::studies::window::trials::without_index;
use ornithopter::studies::window::trials::MapOptions;
use ornithopter::studies::window::trials::Select;
use ornithopter::studies::window::with_altitude::Window3dSim;
use ornithopter::studies::window::with_altitude::OUTCOME3D_REASONS;
use ornithopter::studies::window::with_altitude_batch::Cell3dResult;
use ornithopter::studies::window::with_altitude_keys::parse_window3d_params;
use ornithopter::studies::window::with_altitude_request::map_csv;
use ornithopter::studies::window::with_altitude_request::p2_of;
use ornithopter::studies::window::with_altitude_request::success_by_height;
use ornithopter::studies::window::with_altitude_request::MapKind;
use ornithopter::studies::window::with_altitude_request::Window3dMonteCarlo;
use ornithopter::studies::window::with_altitude_request::Window3dMonteCarloRequest;
use ornithopter::studies::window::with_altitude_request::Window3dRequestError;
use ornithopter::studies::window::with_altitude_request::Window3dSource;

use crate::args::ModelArg;
use crate::commands::yaw::ScenarioArgs;
use crate::plot;
use crate::plot::looks;
use crate::plot::HeatmapPlot;
use crate::plot::LinePlot;
use crate::plot::Series;
use crate::shard::ShardArg;
use crate::shard::ShardFile;
use crate::shard::ShardSet;

/// 3-D window commands.
#[derive(clap::Args, Debug)]
pub struct Window3dArgs {
    /// The window3d command to run.
    #[command(subcommand)]
    pub command: Window3dCommand,
}

/// The window3d subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum Window3dCommand {
    /// Fly one 3-D window approach; write its time history as CSV and its pictures.
    Simulate(SimulateArgs),
    /// Monte Carlo success map over launch position or launch height.
    Montecarlo(MontecarloArgs),
    /// The report's front and edge protocols in 3-D and, on the same starts and seeds,
    /// in the yaw plane.
    Protocols(ProtocolsArgs),
}

/// `window3d protocols`.
#[derive(clap::Args, Debug)]
pub struct ProtocolsArgs {
    /// Scenario (`--set window3d.key=value` for the 3-D parameters).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Vehicle model.
    #[command(flatten)]
    pub model: ModelArg,
    /// Launches of the front protocol (0.8 m in front of the camera).
    #[arg(long, default_value_t = 20)]
    pub front_launches: usize,
    /// Batches of each protocol, with seeds `seed`, `seed + 1`, ... (the edge protocol
    /// is 60 launches a batch).
    #[arg(long, default_value_t = 1)]
    pub repeats: u64,
    /// Seed of the first front batch (the edge batches use `seed + 1 + k`, as
    /// `reproduce` uses 42 and 43).
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
    /// Shard of the launches to fly (docs/distributed.md): writes the shard's launches
    /// to `--out`; `merge-shards` prints the unsharded command's summary.
    #[command(flatten)]
    pub shard: ShardArg,
    /// The shard's CSV (only with --shard: the unsharded command prints its summary).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Arithmetic of the 3-D batch the launches are flown on: `exact` (libm, the
    /// outcomes of flying one launch at a time, bit for bit) or a fast path. The
    /// default is the fast path because on the default study its maps and protocol
    /// summaries equal the exact ones (measured, docs/3d.md).
    #[arg(long, value_enum, default_value_t = crate::commands::batch::MathArg::Auto)]
    pub math: crate::commands::batch::MathArg,
    /// Output format on standard output.
    #[arg(long, value_enum, default_value_t = crate::args::Format::Text)]
    pub format: crate::args::Format,
}

/// `window3d simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Scenario (`--set window3d.key=value` for the 3-D parameters).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Vehicle model.
    #[command(flatten)]
    pub model: ModelArg,
    /// Launch x in the scenario frame, m.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub x_m: f64,
    /// Launch y in the scenario frame (distance in front of the camera), m.
    #[arg(long, default_value_t = 0.8, allow_negative_numbers = true)]
    pub y_m: f64,
    /// Launch height above the floor, m. [default: window3d.launch_height_m, 1.0]
    #[arg(long, allow_negative_numbers = true)]
    pub z_m: Option<f64>,
    /// Launch heading, degrees (0 = facing the window, +90 = parallel to it, right).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub heading_deg: f64,
    /// Add the scenario's launch noise and pixel noise, drawn from this seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output CSV; the pictures are written beside it (.svg, .png; _side.svg, _side.png).
    #[arg(long, default_value = "results/window3d/flight.csv")]
    pub out: PathBuf,
}

/// Which map `montecarlo` computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MapArg {
    /// Over launch position (x, y) at the nominal launch height, beside the 2-D map
    /// (Figure 4.5).
    Position,
    /// Over launch distance and height (y, z) in the vertical slice
    /// `window3d.height_map_x_m`.
    Height,
}

impl From<MapArg> for MapKind {
    fn from(m: MapArg) -> Self {
        match m {
            MapArg::Position => MapKind::Position,
            MapArg::Height => MapKind::Height,
        }
    }
}

/// `window3d montecarlo`.
#[derive(clap::Args, Debug)]
pub struct MontecarloArgs {
    /// Scenario (`--set window3d.key=value` for the 3-D parameters).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Vehicle model.
    #[command(flatten)]
    pub model: ModelArg,
    /// The map.
    #[arg(long, value_enum, default_value_t = MapArg::Position)]
    pub map: MapArg,
    /// Grid spacing in x and y, m (heights: window3d.height_grid_m). [default:
    /// study.montecarlo_grid_m, 0.1]
    #[arg(long)]
    pub grid_m: Option<f64>,
    /// Trials per cell. [default: study.trials, 40]
    #[arg(long)]
    pub trials: Option<u64>,
    /// Seed. [default: study.seed, 2013]
    #[arg(long)]
    pub seed: Option<u64>,
    /// Arithmetic of the 3-D batch the launches are flown on: `exact` (libm, the
    /// outcomes of flying one launch at a time, bit for bit) or a fast path. The
    /// default is the fast path because on the default study its maps and protocol
    /// summaries equal the exact ones (measured, docs/3d.md).
    #[arg(long, value_enum, default_value_t = crate::commands::batch::MathArg::Auto)]
    pub math: crate::commands::batch::MathArg,
    /// Worker threads, 1 to 256 (results do not depend on it). [default: all cores]
    #[arg(long)]
    pub threads: Option<usize>,
    /// Shard of the cells to fly (docs/distributed.md); with `--map position` the 2-D
    /// comparison flies the same cells.
    #[command(flatten)]
    pub shard: ShardArg,
    /// Output CSV; the picture and the JSON sidecar are written beside it.
    #[arg(long, default_value = "results/window3d/montecarlo.csv")]
    pub out: PathBuf,
}

mod merge;
mod montecarlo;
mod protocols;
mod reproduce;
mod simulate;

pub use merge::{merge_montecarlo, merge_protocols};
pub use montecarlo::MONTECARLO_STUDY;
use montecarlo::*;
pub use protocols::PROTOCOLS_STUDY;
use protocols::*;
pub use reproduce::reproduce;
use simulate::*;

/// Runs a window3d command.
pub fn run(args: Window3dArgs) -> Result<()> {
    match args.command {
        Window3dCommand::Simulate(a) => simulate(a),
        Window3dCommand::Montecarlo(a) => montecarlo(a),
        Window3dCommand::Protocols(a) => protocols(a),
    }
}

/// The scenario and model flags as the library's source of a 3-D window study.
fn source(scenario: &ScenarioArgs, model: &ModelArg) -> Window3dSource {
    Window3dSource {
        scenario_file: scenario.scenario.clone(),
        overrides: scenario.set.clone(),
        model: model.model.clone(),
        ..Default::default()
    }
}

/// A refusal of the request with its fields spelt as flags (scenario keys as they are)
/// and `--math` as given (`math`).
fn refusal(e: Window3dRequestError, math: &str) -> anyhow::Error {
    use Window3dRequestError as E;
    let flag = |f: &str| {
        if f.contains('.') {
            f.to_string()
        } else {
            crate::checks::flag_of(f)
        }
    };
    match e {
        E::Value(r) => crate::checks::request_error(&r, &flag),
        E::Budget(r) => anyhow::anyhow!("{}", r.render_message(&flag)),
        E::Math(b) => anyhow::anyhow!("--math {math}: {b}"),
        E::Shard(s) => anyhow::anyhow!("--{s}"),
        E::ModelChanged { .. } => anyhow::anyhow!("{e}: merge with the same --model file"),
        other => other.into(),
    }
}

/// The command's outputs, all or nothing: every file goes through the process's staged
/// output set (`crate::output`), which renames them into place together at the commit and
/// removes them on an error or a signal.
struct Staging {
    target: PathBuf,
}

impl Staging {
    fn new(out: &Path) -> Result<Self> {
        let target = out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Ok(Self { target })
    }

    fn path(&self, name: &str) -> PathBuf {
        self.target.join(name)
    }

    /// Commits the staged set; returns the files' final paths.
    fn commit(self, files: &[PathBuf]) -> Result<Vec<PathBuf>> {
        crate::output::commit()?;
        Ok(files.to_vec())
    }
}

fn file_name(out: &Path) -> Result<String> {
    Ok(out
        .file_name()
        .with_context(|| format!("--out {} has no file name", out.display()))?
        .to_string_lossy()
        .into_owned())
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::output::write(path, text.as_bytes())
}

fn join_paths(files: &[PathBuf]) -> String {
    files
        .iter()
        .map(|f| f.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
