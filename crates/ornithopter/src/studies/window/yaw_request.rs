//! The yaw-plane window studies as a user asks for them (`ornithopter yaw simulate`,
//! `yaw reachable`, `yaw montecarlo`): one approach flown from a launch, the backward
//! reachable sets on a grid, and the Monte Carlo success map, each of the last two
//! whole or as one shard. Each request's `check` loads the scenario (its file, then
//! the overrides) and checks every value before any work, in the order a user meets
//! them: the values on their own, then the scenario, then the values against the
//! scenario (the window plane, the grid's size, the shard against the cells). Its
//! `run` does the work and returns the results.
//!
//! An error names the value the user gave: a field of the request (`grid_m`), or the
//! scenario's key (`study.montecarlo_grid_m`) when the request leaves the value to the
//! scenario.
//!
//! The grid studies' requests serialise as the `settings` of a shard's sidecar
//! (docs/distributed.md): a checked study's `settings` is its request with the grid,
//! trials, seed and scenario resolved, and a merge deserialises them back into the
//! request whose `check` rebuilds the study the shards flew. Every key must be there
//! and no other, so a sidecar of another layout is refused by the key it lacks or adds.

use std::path::PathBuf;

use crate::limits::MAX_POSITION_M;
use crate::limits::MAX_THREADS;
use crate::sim::request3d::within;
use crate::sim::request3d::RequestError;
use crate::studies::reachability::reachable_set;
use crate::studies::reachability::reachable_set_sharded;
use crate::studies::reachability::ReachCell;
use crate::studies::shard::Shard;
use crate::studies::shard::ShardError;
use crate::studies::window::scenario::ScenarioParamError;
use crate::studies::window::scenario::WindowScenario;
use crate::studies::window::scenario_checks::batch_size;
use crate::studies::window::scenario_file::load_scenario;
use crate::studies::window::scenario_file::ScenarioError;
use crate::studies::window::trials::success_map;
use crate::studies::window::trials::Select;
use crate::studies::window::yaw_plane::CellResult;
use crate::studies::window::yaw_plane::Launch;
use crate::studies::window::yaw_plane::Outcome;
use crate::studies::window::yaw_plane::SuccessMapOptions;
use crate::studies::window::yaw_plane::TrajectoryPoint;
use crate::studies::window::yaw_plane::WindowSim;

/// Why a yaw request was refused before any work.
#[derive(Debug, thiserror::Error)]
pub enum YawRequestError {
    /// The scenario file or an override could not be read or is out of range.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario does not build a simulation.
    #[error(transparent)]
    Invalid(#[from] ScenarioParamError),
    /// A value of the request; its field and any other in backticks are request fields
    /// (`grid_m`) or scenario keys (`study.trials`, with a dot).
    #[error(transparent)]
    Field(#[from] RequestError),
    /// The shard does not fit the study's cells.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// The grid has no start cell.
    #[error("no start cells: the grid has no point inside the view and the room")]
    NoStartCells,
}

/// The scenario of a request: a TOML file (`None`: the report's set-up) and
/// `section.key=value` overrides applied on top, or the scenario they resolved to. Field
/// names are those of a shard sidecar's `settings`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScenarioRequest {
    /// Scenario file.
    #[serde(rename = "scenario_file", deserialize_with = "required")]
    pub file: Option<PathBuf>,
    /// Overrides, in order.
    pub overrides: Vec<String>,
    /// The resolved scenario to fly instead of the one `file` and `overrides` give (a
    /// merge: the one the shards recorded).
    #[serde(rename = "scenario", deserialize_with = "required")]
    pub resolved: Option<WindowScenario>,
}

impl ScenarioRequest {
    /// The scenario loaded, overridden and checked, as a simulation.
    pub fn load(&self) -> Result<WindowSim, YawRequestError> {
        let sc = match &self.resolved {
            Some(sc) => sc.clone(),
            None => load_scenario(self.file.as_deref(), &self.overrides)?,
        };
        Ok(WindowSim::new(&sc)?)
    }

    /// This request with `sim`'s scenario as the resolved one.
    fn resolved(&self, sim: &WindowSim) -> Self {
        Self {
            resolved: Some(sim.scenario.clone()),
            ..self.clone()
        }
    }
}

/// An optional value whose key must be present (`null` for none): a sidecar without
/// the key is of another layout, not a request that leaves the value to its default.
fn required<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::Deserialize<'de>,
{
    <Option<T> as serde::Deserialize>::deserialize(d)
}

/// `grid_m` must be finite and positive (the message shows the value as given).
fn positive_grid(v: f64) -> Result<(), RequestError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(RequestError::new(
            "grid_m",
            format!("must be a positive number, got {v}"),
        ));
    }
    Ok(())
}

/// The units of work of a grid: its start cells, at least one.
fn start_units(sim: &WindowSim, grid_m: f64) -> Result<u64, YawRequestError> {
    let units = sim.start_cells(grid_m).len() as u64;
    if units == 0 {
        return Err(YawRequestError::NoStartCells);
    }
    Ok(units)
}

/// `shard`, when given, against the study's `units` cells.
fn shard_fits(shard: Option<Shard>, units: u64) -> Result<(), ShardError> {
    match shard {
        Some(sh) => sh.check_units(units, "cells"),
        None => Ok(()),
    }
}

/// One window approach from a launch.
#[derive(Debug, Clone, PartialEq)]
pub struct YawSimulateRequest {
    /// The scenario.
    pub scenario: ScenarioRequest,
    /// Launch x in the scenario frame, m.
    pub x_m: f64,
    /// Launch y (distance in front of the camera), m; before the window plane.
    pub y_m: f64,
    /// Launch heading, degrees, -360 to 360 (reduced to (-180, 180]).
    pub heading_deg: f64,
    /// Draw the scenario's launch noise and pixel noise from this seed.
    pub seed: Option<u64>,
}

impl Default for YawSimulateRequest {
    fn default() -> Self {
        Self {
            scenario: ScenarioRequest::default(),
            x_m: 0.0,
            y_m: 0.8,
            heading_deg: 0.0,
            seed: None,
        }
    }
}

/// A checked [`YawSimulateRequest`], ready to fly.
#[derive(Debug, Clone)]
pub struct YawSimulation {
    /// The scenario's simulation.
    pub sim: WindowSim,
    nominal: Launch,
    seed: Option<u64>,
}

/// One flown approach.
#[derive(Debug, Clone)]
pub struct YawFlight {
    /// The launch as flown (with its noise, when seeded).
    pub launch: Launch,
    /// How it ended.
    pub outcome: Outcome,
    /// Every inner-loop sample.
    pub points: Vec<TrajectoryPoint>,
}

impl YawSimulateRequest {
    /// Checks every value and loads the scenario.
    pub fn check(&self) -> Result<YawSimulation, YawRequestError> {
        within("x_m", self.x_m, -MAX_POSITION_M, MAX_POSITION_M, "m")?;
        within("y_m", self.y_m, -MAX_POSITION_M, MAX_POSITION_M, "m")?;
        within("heading_deg", self.heading_deg, -360.0, 360.0, "degrees")?;
        let sim = self.scenario.load()?;
        let plane = sim.scenario.window.plane_y_m;
        if self.y_m >= plane {
            return Err(RequestError::new(
                "y_m",
                format!(
                    "{} is on or beyond the window plane (y = {plane} m); launches start in front of it",
                    self.y_m
                ),
            )
            .into());
        }
        let heading = crate::limits::principal_deg(self.heading_deg).to_radians();
        Ok(YawSimulation {
            nominal: sim.nominal_launch(self.x_m, self.y_m, heading),
            sim,
            seed: self.seed,
        })
    }
}

impl YawSimulation {
    /// Flies the approach, recording every inner-loop sample.
    pub fn run(&self) -> YawFlight {
        use rand::SeedableRng;
        let mut points = Vec::new();
        let (launch, outcome) = match self.seed {
            Some(seed) => {
                let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
                let l = self.sim.perturb_launch(&self.nominal, &mut rng);
                (l, self.sim.fly(&l, Some(&mut rng), Some(&mut points)))
            }
            None => (
                self.nominal,
                self.sim.fly(&self.nominal, None, Some(&mut points)),
            ),
        };
        YawFlight {
            launch,
            outcome,
            points,
        }
    }
}

/// Where a flight ended, in words.
pub fn outcome_detail(o: &Outcome) -> String {
    match *o {
        Outcome::Success { cross_x_m, .. } => {
            format!("crossed the window plane inside the opening at x = {cross_x_m:.3} m")
        }
        Outcome::Missed { cross_x_m, .. } => {
            format!("crossed the window plane outside the opening at x = {cross_x_m:.3} m")
        }
        Outcome::LeftView { x_m, y_m, .. } => {
            format!("the camera lost it at x = {x_m:.3} m, y = {y_m:.3} m")
        }
        Outcome::Wall { x_m, y_m, .. } => format!("hit a wall at x = {x_m:.3} m, y = {y_m:.3} m"),
        Outcome::Timeout { .. } => "still flying at study.max_flight_s".into(),
    }
}

/// The backward reachable sets (Figure 4.4) on a grid, whole or one shard.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YawReachableRequest {
    /// The scenario.
    #[serde(flatten)]
    pub scenario: ScenarioRequest,
    /// Grid spacing, m. Default: the scenario's `study.reachable_grid_m`.
    #[serde(deserialize_with = "required")]
    pub grid_m: Option<f64>,
    /// Only this shard of the cells; not recorded (the sidecar names it apart).
    #[serde(skip)]
    pub shard: Option<Shard>,
}

/// A checked [`YawReachableRequest`].
#[derive(Debug, Clone)]
pub struct YawReachable {
    /// The request, with its grid and scenario resolved.
    pub request: YawReachableRequest,
    /// The scenario's simulation.
    pub sim: WindowSim,
    /// Grid spacing, m.
    pub grid_m: f64,
    /// The shard, if one.
    pub shard: Option<Shard>,
    /// Start cells of the whole grid.
    pub units: u64,
}

impl YawReachableRequest {
    /// Loads the scenario and checks the grid and the shard against it.
    pub fn check(&self) -> Result<YawReachable, YawRequestError> {
        self.check_with(self.scenario.load()?)
    }

    /// [`Self::check`] on a scenario already loaded (`self.scenario` unused): for a
    /// front end that holds the scenario as an object.
    pub fn check_with(&self, sim: WindowSim) -> Result<YawReachable, YawRequestError> {
        let grid_m = self.grid_m.unwrap_or(sim.scenario.study.reachable_grid_m);
        positive_grid(grid_m)?;
        if let Err(m) = batch_size(&sim.scenario, grid_m, 1) {
            let e = match self.grid_m {
                Some(_) => RequestError::new("grid_m", format!("{grid_m}: expected {m}")),
                None => RequestError::new(
                    "study.reachable_grid_m",
                    format!("(the scenario's, used without `grid_m`) {grid_m}: expected {m}"),
                ),
            };
            return Err(e.into());
        }
        let units = start_units(&sim, grid_m)?;
        shard_fits(self.shard, units)?;
        Ok(YawReachable {
            request: Self {
                scenario: self.scenario.resolved(&sim),
                grid_m: Some(grid_m),
                shard: self.shard,
            },
            sim,
            grid_m,
            shard: self.shard,
            units,
        })
    }
}

impl YawReachable {
    /// The shard sidecar's settings: the resolved request.
    pub fn settings(&self) -> Result<serde_json::Value, serde_json::Error> {
        serde_json::to_value(&self.request)
    }

    /// Cells flown, for a progress bar.
    pub fn work(&self) -> u64 {
        self.shard.map_or(self.units, |sh| sh.len(self.units))
    }

    /// Flies every cell of the grid or the shard (on the current rayon pool); each
    /// with its index among the grid's cells, in index order. `progress` gets the
    /// cells done.
    pub fn run(&self, progress: &(dyn Fn(u64) + Sync)) -> Vec<(u64, ReachCell)> {
        match self.shard {
            Some(sh) => reachable_set_sharded(&self.sim, self.grid_m, sh, progress),
            None => (0..)
                .zip(reachable_set(&self.sim, self.grid_m, progress))
                .collect(),
        }
    }
}

/// The Monte Carlo success map (Figure 4.5), whole or one shard.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YawMontecarloRequest {
    /// The scenario.
    #[serde(flatten)]
    pub scenario: ScenarioRequest,
    /// Grid spacing, m. Default: the scenario's `study.montecarlo_grid_m`.
    #[serde(deserialize_with = "required")]
    pub grid_m: Option<f64>,
    /// Trials per cell. Default: `study.trials`.
    #[serde(deserialize_with = "required")]
    pub trials: Option<u64>,
    /// Seed. Default: `study.seed`.
    #[serde(deserialize_with = "required")]
    pub seed: Option<u64>,
    /// Worker threads, 1 to [`MAX_THREADS`]. Default: every core. Not recorded (the
    /// results do not depend on it).
    #[serde(skip)]
    pub threads: Option<usize>,
    /// Only this shard of the cells; not recorded (the sidecar names it apart).
    #[serde(skip)]
    pub shard: Option<Shard>,
}

/// A checked [`YawMontecarloRequest`].
#[derive(Debug, Clone)]
pub struct YawMontecarlo {
    /// The request, with its grid, trials, seed and scenario resolved.
    pub request: YawMontecarloRequest,
    /// The scenario's simulation.
    pub sim: WindowSim,
    /// Grid, trials and seed.
    pub options: SuccessMapOptions,
    /// Worker threads.
    pub threads: usize,
    /// The shard, if one.
    pub shard: Option<Shard>,
    /// Start cells of the whole grid.
    pub units: u64,
}

impl YawMontecarloRequest {
    /// Loads the scenario and checks the grid, trials, threads and shard.
    pub fn check(&self) -> Result<YawMontecarlo, YawRequestError> {
        self.check_with(self.scenario.load()?)
    }

    /// [`Self::check`] on a scenario already loaded (`self.scenario` unused): for a
    /// front end that holds the scenario as an object.
    pub fn check_with(&self, sim: WindowSim) -> Result<YawMontecarlo, YawRequestError> {
        let st = &sim.scenario.study;
        let options = SuccessMapOptions {
            grid_m: self.grid_m.unwrap_or(st.montecarlo_grid_m),
            trials: self.trials.unwrap_or(st.trials),
            seed: self.seed.unwrap_or(st.seed),
        };
        positive_grid(options.grid_m)?;
        if options.trials == 0 {
            return Err(RequestError::new("trials", "must be at least 1").into());
        }
        if let Err(m) = batch_size(&sim.scenario, options.grid_m, options.trials) {
            let grid = self.grid_m.map_or("study.montecarlo_grid_m", |_| "grid_m");
            let trials = self.trials.map_or("study.trials", |_| "trials");
            return Err(RequestError::new(
                grid,
                format!(
                    "{} with `{trials}` {}: expected {m}",
                    options.grid_m, options.trials
                ),
            )
            .into());
        }
        let threads = match self.threads {
            Some(0) => return Err(RequestError::new("threads", "must be at least 1, got 0").into()),
            Some(n) if n > MAX_THREADS => {
                return Err(RequestError::new(
                    "threads",
                    format!("{n} is above the limit of {MAX_THREADS} threads (docs/limits.md)"),
                )
                .into())
            }
            Some(n) => n,
            None => crate::limits::default_threads(),
        };
        let units = start_units(&sim, options.grid_m)?;
        shard_fits(self.shard, units)?;
        Ok(YawMontecarlo {
            request: Self {
                scenario: self.scenario.resolved(&sim),
                grid_m: Some(options.grid_m),
                trials: Some(options.trials),
                seed: Some(options.seed),
                ..self.clone()
            },
            sim,
            options,
            threads,
            shard: self.shard,
            units,
        })
    }
}

impl YawMontecarlo {
    /// The shard sidecar's settings: the resolved request.
    pub fn settings(&self) -> Result<serde_json::Value, serde_json::Error> {
        serde_json::to_value(&self.request)
    }

    /// Flights to fly, for a progress bar.
    pub fn work(&self) -> u64 {
        self.shard.map_or(self.units, |sh| sh.len(self.units)) * self.options.trials
    }

    /// Flies every trial of the grid or the shard on `threads` workers; each cell with
    /// its index among the grid's cells, in index order. `progress` gets the flights
    /// done.
    pub fn run(
        &self,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<(usize, CellResult)>, rayon::ThreadPoolBuildError> {
        let starts = self.sim.start_cells(self.options.grid_m);
        let select = self.shard.map_or(Select::All, Select::Shard);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads)
            .build()?;
        Ok(pool.install(|| {
            success_map(
                &self.sim,
                &starts,
                &self.options.map_options(),
                select,
                progress,
            )
        }))
    }
}

/// The overall success of a map's cells, percent.
pub fn overall_pct(cells: &[CellResult]) -> f64 {
    let total: u64 = cells.iter().map(|c| c.trials).sum();
    let succ: u64 = cells.iter().map(|c| c.successes).sum();
    100.0 * succ as f64 / total.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(e: YawRequestError) -> RequestError {
        match e {
            YawRequestError::Field(f) => f,
            other => panic!("expected a field error, got {other}"),
        }
    }

    #[test]
    fn simulate_refuses_values_naming_field_and_limit() {
        let bad = |r: YawSimulateRequest| field(r.check().unwrap_err());
        let e = bad(YawSimulateRequest {
            x_m: f64::NAN,
            ..Default::default()
        });
        assert_eq!(e.field, "x_m");
        assert!(e.message.contains("between -10000 and 10000 m"), "{e}");
        let e = bad(YawSimulateRequest {
            heading_deg: 400.0,
            ..Default::default()
        });
        assert_eq!(e.field, "heading_deg");
        assert_eq!(e.message, "must be between -360 and 360 degrees, got 400");
        let e = bad(YawSimulateRequest {
            y_m: 5.0,
            ..Default::default()
        });
        assert_eq!(e.field, "y_m");
        assert!(
            e.message
                .starts_with("5 is on or beyond the window plane (y = 3.66 m)"),
            "{e}"
        );
    }

    #[test]
    fn simulate_flies_the_default_launch_through_the_window() {
        let f = YawSimulateRequest::default().check().unwrap().run();
        assert!(f.outcome.is_success(), "{}", outcome_detail(&f.outcome));
        assert_eq!((f.launch.x_m, f.launch.y_m), (0.0, 0.8));
        assert!(f.points.len() > 10);
    }

    #[test]
    fn a_bad_override_is_the_scenarios_error() {
        let r = YawSimulateRequest {
            scenario: ScenarioRequest {
                overrides: vec!["vehicle.k=0".into()],
                ..Default::default()
            },
            ..Default::default()
        };
        let e = r.check().unwrap_err();
        assert!(matches!(e, YawRequestError::Scenario(_)), "{e}");
        assert!(e.to_string().contains("vehicle.k"), "{e}");
    }

    #[test]
    fn reachable_refuses_grids_naming_flag_or_scenario_key() {
        let e = field(
            YawReachableRequest {
                grid_m: Some(-1.0),
                ..Default::default()
            }
            .check()
            .unwrap_err(),
        );
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("grid_m", "must be a positive number, got -1")
        );
        let e = field(
            YawReachableRequest {
                grid_m: Some(1e-6),
                ..Default::default()
            }
            .check()
            .unwrap_err(),
        );
        assert_eq!(e.field, "grid_m");
        assert!(e.message.contains("cells over the room"), "{e}");
        let e = field(
            YawReachableRequest {
                scenario: ScenarioRequest {
                    overrides: vec!["study.reachable_grid_m=1e-6".into()],
                    ..Default::default()
                },
                ..Default::default()
            }
            .check()
            .unwrap_err(),
        );
        assert_eq!(e.field, "study.reachable_grid_m");
        assert!(
            e.message
                .starts_with("(the scenario's, used without `grid_m`) 0.000001"),
            "{e}"
        );
    }

    #[test]
    fn shards_must_not_outnumber_the_cells() {
        let r = YawReachableRequest {
            grid_m: Some(1.0),
            shard: Some(Shard::new(0, 1000).unwrap()),
            ..Default::default()
        };
        match r.check().unwrap_err() {
            YawRequestError::Shard(e) => assert!(e.to_string().contains("at most"), "{e}"),
            other => panic!("expected a shard error, got {other}"),
        }
        let ok = YawReachableRequest {
            grid_m: Some(1.0),
            ..Default::default()
        }
        .check()
        .unwrap();
        assert_eq!(ok.work(), ok.units);
    }

    #[test]
    fn montecarlo_refuses_trials_grid_and_threads_with_their_limits() {
        let bad = |r: YawMontecarloRequest| field(r.check().unwrap_err());
        let e = bad(YawMontecarloRequest {
            trials: Some(0),
            ..Default::default()
        });
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("trials", "must be at least 1")
        );
        let e = bad(YawMontecarloRequest {
            trials: Some(1_000_000_000),
            ..Default::default()
        });
        assert_eq!(e.field, "study.montecarlo_grid_m");
        assert!(
            e.message
                .contains("with `trials` 1000000000: expected at most"),
            "{e}"
        );
        assert!(e.message.contains("flights per batch"), "{e}");
        let e = bad(YawMontecarloRequest {
            threads: Some(100_000),
            ..Default::default()
        });
        assert_eq!(e.field, "threads");
        assert!(e.message.contains("limit of 256 threads"), "{e}");
        let e = bad(YawMontecarloRequest {
            threads: Some(0),
            ..Default::default()
        });
        assert_eq!(e.message, "must be at least 1, got 0");
    }

    #[test]
    fn a_small_map_runs_with_its_trials_in_every_cell() {
        let m = YawMontecarloRequest {
            grid_m: Some(0.5),
            trials: Some(2),
            threads: Some(1),
            ..Default::default()
        }
        .check()
        .unwrap();
        let cells = m.run(&|_| {}).unwrap();
        assert_eq!(cells.len() as u64, m.units);
        assert!(cells.iter().all(|(_, c)| c.trials == 2));
        let all: Vec<CellResult> = cells.into_iter().map(|(_, c)| c).collect();
        let pct = overall_pct(&all);
        assert!((0.0..=100.0).contains(&pct));
    }

    #[test]
    fn a_loaded_scenario_is_checked_as_a_loaded_one() {
        let sim = ScenarioRequest::default().load().unwrap();
        let e = field(
            YawMontecarloRequest {
                trials: Some(0),
                ..Default::default()
            }
            .check_with(sim.clone())
            .unwrap_err(),
        );
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("trials", "must be at least 1")
        );
        let e = field(
            YawReachableRequest {
                grid_m: Some(f64::INFINITY),
                ..Default::default()
            }
            .check_with(sim.clone())
            .unwrap_err(),
        );
        assert_eq!(e.field, "grid_m");
        assert_eq!(e.message, "must be a positive number, got inf");
        let whole = YawReachableRequest {
            grid_m: Some(1.0),
            ..Default::default()
        };
        assert_eq!(
            whole.check_with(sim).unwrap().units,
            whole.check().unwrap().units
        );
    }

    #[test]
    fn settings_deserialise_into_the_request_that_rebuilds_the_study() {
        let study = YawMontecarloRequest {
            grid_m: Some(0.5),
            trials: Some(2),
            threads: Some(1),
            ..Default::default()
        }
        .check()
        .unwrap();
        let settings = study.settings().unwrap();
        let keys: Vec<&str> = settings
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(
            keys,
            [
                "grid_m",
                "overrides",
                "scenario",
                "scenario_file",
                "seed",
                "trials"
            ]
        );
        assert_eq!(settings["seed"], 2013);
        assert_eq!(settings["scenario_file"], serde_json::Value::Null);
        let back: YawMontecarloRequest = serde_json::from_value(settings.clone()).unwrap();
        assert_eq!(back.scenario.resolved.as_ref(), Some(&study.sim.scenario));
        let again = back.check().unwrap();
        assert_eq!((again.options, again.units), (study.options, study.units));
        let reach = YawReachableRequest {
            grid_m: Some(1.0),
            ..Default::default()
        }
        .check()
        .unwrap();
        let back: YawReachableRequest = serde_json::from_value(reach.settings().unwrap()).unwrap();
        assert_eq!(back.check().unwrap().units, reach.units);
    }

    #[test]
    fn settings_missing_or_adding_a_key_are_refused_naming_it() {
        let study = YawMontecarloRequest {
            grid_m: Some(0.5),
            trials: Some(2),
            ..Default::default()
        }
        .check()
        .unwrap();
        let refused = |edit: &dyn Fn(&mut serde_json::Value)| {
            let mut v = study.settings().unwrap();
            edit(&mut v);
            serde_json::from_value::<YawMontecarloRequest>(v)
                .unwrap_err()
                .to_string()
        };
        for key in [
            "trials",
            "seed",
            "grid_m",
            "scenario_file",
            "scenario",
            "overrides",
        ] {
            let e = refused(&|v| {
                v.as_object_mut().unwrap().remove(key);
            });
            assert!(e.contains(&format!("missing field `{key}`")), "{key}: {e}");
        }
        let e = refused(&|v| v["threads"] = 2.into());
        assert!(e.contains("unknown field `threads`"), "{e}");
        let mut v = study.settings().unwrap();
        v.as_object_mut().unwrap().remove("trials");
        let e = serde_json::from_value::<YawReachableRequest>(v).unwrap_err();
        assert!(e.to_string().contains("unknown field `seed`"), "{e}");
    }
}
