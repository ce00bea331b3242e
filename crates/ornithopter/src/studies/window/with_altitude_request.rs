//! The 3-D window Monte Carlo map as a user asks for it (`ornithopter window3d
//! montecarlo`, Python `window3d_success_map`): the map, the grid, trials and seed, the
//! scenario with its overrides, the model, the arithmetic and the shard.
//! [`Window3dMonteCarloRequest::check`] checks every value and builds the study before
//! any flight; [`Window3dMonteCarlo::run`] flies it.
//!
//! The request serialises as the `settings` of a shard's sidecar (docs/distributed.md):
//! the checked study's [`Window3dMonteCarlo::settings`] records the resolved grid,
//! trials, seed, scenario, 3-D parameters, model fingerprint and arithmetic, and a merge
//! deserialises them back into a request whose `check` rebuilds the same study.
//!
//! The checks run in dependency order: the values given on their own, then the scenario
//! and the model, then what the values (given or the scenario's defaults, named by where
//! they came from) imply together. Messages name other request fields in backticks
//! (`` `grid_m` ``) so each front end spells them its own way.

use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;

use crate::formats::error::DataError;
use crate::formats::io::BUNDLED_MODEL;
use crate::limits::fmt_value;
use crate::limits::human_count;
use crate::limits::MAX_BATCH_STEPS;
use crate::limits::MAX_WINDOW3D_FLIGHTS;
use crate::limits::MAX_WINDOW3D_TRIALS;
use crate::limits::MIN_WINDOW3D_GRID_M;
use crate::models::body3d::Vehicle3d;
use crate::pipeline::load_model;
use crate::pipeline::model_file::model_fingerprint;
use crate::sim::batch::BatchError;
use crate::sim::batch::BatchMath;
use crate::sim::request3d::RequestError;
use crate::studies::shard::Shard;
use crate::studies::shard::ShardError;
use crate::studies::window::scenario::ScenarioParamError;
use crate::studies::window::scenario::WindowScenario;
use crate::studies::window::scenario_file::load_scenario;
use crate::studies::window::scenario_file::parse_scenario;
use crate::studies::window::scenario_file::ScenarioError;
use crate::studies::window::trials::success_map;
use crate::studies::window::trials::MapOptions;
use crate::studies::window::trials::Select;
use crate::studies::window::with_altitude::Window3dBatch;
use crate::studies::window::with_altitude::Window3dSim;
use crate::studies::window::with_altitude::OUTCOME3D_REASONS;
use crate::studies::window::with_altitude_batch::Cell3dResult;
use crate::studies::window::with_altitude_keys::parse_window3d_params;
use crate::studies::window::with_altitude_keys::split_window3d_overrides;
use crate::studies::window::with_altitude_params::Window3dParams;

/// Which map the study computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapKind {
    /// Over launch position (x, y) at the nominal launch height, beside the 2-D map.
    #[default]
    Position,
    /// Over launch distance and height (y, z) in the vertical slice
    /// `window3d.height_map_x_m`.
    Height,
}

/// Where a 3-D window study's simulation comes from: the scenario with its overrides and
/// the model, or the resolved scenario and 3-D parameters a shard recorded. Field names
/// are those of a shard sidecar's `settings`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Window3dSource {
    /// Scenario file (None: the report's set-up).
    pub scenario_file: Option<PathBuf>,
    /// `section.key=value` overrides of the scenario, `window3d.key=value` for the 3-D
    /// parameters.
    pub overrides: Vec<String>,
    /// Model file (None: the bundled H2Bird).
    pub model: Option<PathBuf>,
    /// The fingerprint the model must have (a merge: the model the shards flew).
    pub model_fingerprint: Option<String>,
    /// The resolved scenario to fly instead of the one `scenario_file` and `overrides`
    /// give (a merge: the one the shards recorded).
    pub scenario: Option<WindowScenario>,
    /// The resolved 3-D parameters to fly instead of the overrides' (with `scenario`).
    pub window3d: Option<Window3dParams>,
    /// The scenario as TOML text, in place of `scenario_file` (how a scenario travels to
    /// a worker); not recorded.
    #[serde(skip)]
    pub scenario_text: Option<String>,
}

/// The 3-D window Monte Carlo map as asked for. Field names and values are those of a
/// shard sidecar's `settings`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Window3dMonteCarloRequest {
    /// The map.
    pub map: MapKind,
    /// Grid spacing in x and y, m. Default: `study.montecarlo_grid_m`.
    pub grid_m: Option<f64>,
    /// Trials per cell. Default: `study.trials`.
    pub trials: Option<u64>,
    /// Seed. Default: `study.seed`.
    pub seed: Option<u64>,
    /// The scenario and the model.
    #[serde(flatten)]
    pub source: Window3dSource,
    /// The batch's arithmetic; recorded as the bits it gives (`exact`, `fused`,
    /// `baseline`), so that shards flown on different bits do not merge.
    #[serde(rename = "arithmetic", with = "arithmetic")]
    pub math: BatchMath,
    /// The shard of the cells to fly (None: the whole map); not recorded (the sidecar
    /// names it apart).
    #[serde(skip)]
    pub shard: Option<Shard>,
}

/// Why a request was refused.
#[derive(Debug, thiserror::Error)]
pub enum Window3dRequestError {
    /// A value of the request, named by its field.
    #[error("{0}")]
    Value(RequestError),
    /// What the values imply together (cells, flights, steps); `field` is the one to
    /// change, the message names the others and stands on its own.
    #[error("{}", .0.message)]
    Budget(RequestError),
    /// The scenario or its overrides.
    #[error(transparent)]
    Scenario(Box<ScenarioError>),
    /// The model file.
    #[error("cannot load {}", path.display())]
    Model {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: Box<DataError>,
    },
    /// The scenario and the 3-D parameters together, with the vehicle.
    #[error("{scenario}: {error}")]
    Sim {
        /// The scenario file, or `<defaults>`.
        scenario: String,
        /// Why.
        error: Box<ScenarioParamError>,
    },
    /// An arithmetic this processor does not run.
    #[error("{0}")]
    Math(BatchError),
    /// More shards than cells.
    #[error("{0}")]
    Shard(ShardError),
    /// The model is not the one of `model_fingerprint`.
    #[error("the model {} is not the one the shards flew (fingerprint {found}, shards {expected})", path.display())]
    ModelChanged {
        /// The model file.
        path: PathBuf,
        /// Its fingerprint.
        found: String,
        /// The one asked for.
        expected: String,
    },
}

impl From<ScenarioError> for Window3dRequestError {
    fn from(e: ScenarioError) -> Self {
        Self::Scenario(Box::new(e))
    }
}

/// `math` recorded as the arithmetic it runs (`BatchMath::arithmetic`).
pub(crate) mod arithmetic {
    use crate::sim::batch::BatchMath;

    pub fn serialize<S: serde::Serializer>(m: &BatchMath, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(m.arithmetic().map_err(serde::ser::Error::custom)?)
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<BatchMath, D::Error> {
        let v = <String as serde::Deserialize>::deserialize(d)?;
        Ok(match v.as_str() {
            "exact" => BatchMath::Exact,
            "fused" => BatchMath::Avx2Fma,
            "baseline" => BatchMath::Baseline,
            other => {
                return Err(serde::de::Error::custom(format!(
                    "arithmetic `{other}`: expected exact, fused or baseline"
                )))
            }
        })
    }
}

fn grid_ok(g: f64) -> bool {
    g.is_finite() && g >= MIN_WINDOW3D_GRID_M
}

fn trials_ok(t: u64) -> bool {
    (1..=MAX_WINDOW3D_TRIALS).contains(&t)
}

fn value(field: &str, message: String) -> Window3dRequestError {
    Window3dRequestError::Value(RequestError::new(field, message))
}

fn budget(field: &str, message: String) -> Window3dRequestError {
    Window3dRequestError::Budget(RequestError::new(field, message))
}

/// A checked 3-D window Monte Carlo map, ready to fly.
#[derive(Debug, Clone)]
pub struct Window3dMonteCarlo {
    /// The request, with its defaults resolved.
    pub request: Window3dMonteCarloRequest,
    /// The simulation.
    pub sim: Window3dSim,
    /// The start cells of the whole map, `(x, y, z)`.
    pub cells: Vec<(f64, f64, f64)>,
    /// Grid spacing, m.
    pub grid_m: f64,
    /// Trials per cell.
    pub trials: u64,
    /// Seed.
    pub seed: u64,
    /// The model's fingerprint.
    pub fingerprint: String,
}

impl Window3dMonteCarloRequest {
    /// The values given, on their own (the first part of [`Self::check`], which a
    /// front end may run before its own flags' checks).
    pub fn check_values(&self) -> Result<(), Window3dRequestError> {
        if let Some(g) = self.grid_m.filter(|&g| !grid_ok(g)) {
            return Err(value(
                "grid_m",
                format!("{g}: expected a spacing of at least {MIN_WINDOW3D_GRID_M} m"),
            ));
        }
        if let Some(t) = self.trials.filter(|&t| !trials_ok(t)) {
            return Err(value(
                "trials",
                format!("{t}: expected 1 to {MAX_WINDOW3D_TRIALS}"),
            ));
        }
        Ok(())
    }

    /// Checks the request and builds the study.
    pub fn check(&self) -> Result<Window3dMonteCarlo, Window3dRequestError> {
        self.check_values()?;
        let (mut sim, fingerprint) = self.source.simulation()?;
        sim.set_batch(Window3dBatch {
            math: self.math,
            ..sim.batch
        })
        .map_err(Window3dRequestError::Math)?;
        let st = &sim.plane.scenario.study;
        let grid = self.grid_m.unwrap_or(st.montecarlo_grid_m);
        let trials = self.trials.unwrap_or(st.trials);
        let seed = self.seed.unwrap_or(st.seed);
        if !grid_ok(grid) {
            return Err(value(
                "study.montecarlo_grid_m",
                format!("{grid} (the scenario's, used without `grid_m`): expected a spacing of at least {MIN_WINDOW3D_GRID_M} m"),
            ));
        }
        if !trials_ok(trials) {
            return Err(value(
                "study.trials",
                format!("{trials} (the scenario's, used without `trials`): expected 1 to {MAX_WINDOW3D_TRIALS}"),
            ));
        }
        let grid_name = if self.grid_m.is_some() {
            "`grid_m`"
        } else {
            "study.montecarlo_grid_m"
        };
        let trials_name = if self.trials.is_some() {
            "`trials`"
        } else {
            "study.trials"
        };
        let cells = match self.map {
            MapKind::Position => sim.position_cells(grid),
            MapKind::Height => sim.height_cells(grid),
        };
        if cells.is_empty() {
            return Err(budget(
                "grid_m",
                format!(
                    "no start cells: {grid_name} = {} m leaves no grid point inside the view and the room; use a smaller spacing",
                    fmt_value(grid)
                ),
            ));
        }
        let units = cells.len() as u64;
        if let Some(sh) = self.shard {
            sh.check_units(units, "cells")
                .map_err(Window3dRequestError::Shard)?;
        }
        let flights = units * trials;
        if flights > MAX_WINDOW3D_FLIGHTS {
            return Err(budget(
                "trials",
                format!("{units} cells ({grid_name} {grid}) x {trials_name} {trials} = {flights} flights: more than the limit of {MAX_WINDOW3D_FLIGHTS} (raise {grid_name} or lower {trials_name})"),
            ));
        }
        let per_flight = steps_per_flight(&sim);
        let steps = flights as f64 * per_flight;
        if steps > MAX_BATCH_STEPS as f64 {
            return Err(budget(
                "trials",
                format!(
                    "at most {} inner-loop steps per batch (limits::MAX_BATCH_STEPS, docs/limits.md): {flights} flights of up to {per_flight} steps (study.max_flight_s x vehicle.inner_loop_hz x window3d.rk4_steps_per_inner_step) are {}; shorten study.max_flight_s, lower {trials_name} or raise {grid_name}",
                    human_count(MAX_BATCH_STEPS as f64),
                    human_count(steps)
                ),
            ));
        }
        let request = Window3dMonteCarloRequest {
            grid_m: Some(grid),
            trials: Some(trials),
            seed: Some(seed),
            source: self.source.resolved(&sim, &fingerprint),
            ..self.clone()
        };
        Ok(Window3dMonteCarlo {
            request,
            sim,
            cells,
            grid_m: grid,
            trials,
            seed,
            fingerprint,
        })
    }
}

impl Window3dSource {
    /// The model file to load.
    pub fn model_path(&self) -> PathBuf {
        self.model
            .clone()
            .unwrap_or_else(|| PathBuf::from(BUNDLED_MODEL))
    }

    /// This source with the simulation's resolved scenario and 3-D parameters and the
    /// model's fingerprint recorded.
    pub fn resolved(&self, sim: &Window3dSim, fingerprint: &str) -> Self {
        Window3dSource {
            model_fingerprint: Some(fingerprint.to_string()),
            scenario: Some(sim.plane.scenario.clone()),
            window3d: Some(sim.params.clone()),
            ..self.clone()
        }
    }

    /// The simulation of the scenario (the recorded one, else the file's or text's with
    /// the overrides) with the model, and the model's fingerprint.
    pub fn simulation(&self) -> Result<(Window3dSim, String), Window3dRequestError> {
        let (sc, params) = match (&self.scenario, &self.window3d) {
            (Some(sc), Some(p)) => (sc.clone(), p.clone()),
            _ => {
                let (plane, w3) = split_window3d_overrides(&self.overrides);
                let sc = match &self.scenario_text {
                    Some(text) => parse_scenario(text, "<scenario text>", &plane)?,
                    None => load_scenario(self.scenario_file.as_deref(), &plane)?,
                };
                (sc, parse_window3d_params(&w3)?)
            }
        };
        let path = self.model_path();
        let m = load_model(&path).map_err(|source| Window3dRequestError::Model {
            path: path.clone(),
            source: Box::new(source),
        })?;
        let fingerprint = model_fingerprint(&m.body, &m.aero);
        let vehicle = Vehicle3d::with_default_lateral(m.body, m.aero);
        let sim = Window3dSim::new(&sc, &params, &vehicle).map_err(|error| {
            Window3dRequestError::Sim {
                scenario: self
                    .scenario_file
                    .as_ref()
                    .map_or("<defaults>".to_string(), |p| p.display().to_string()),
                error: Box::new(error),
            }
        })?;
        if let Some(expected) = self
            .model_fingerprint
            .as_ref()
            .filter(|e| **e != fingerprint)
        {
            return Err(Window3dRequestError::ModelChanged {
                path,
                found: fingerprint,
                expected: expected.clone(),
            });
        }
        Ok((sim, fingerprint))
    }
}

/// RK4 steps of the longest flight the scenario allows.
pub fn steps_per_flight(sim: &Window3dSim) -> f64 {
    let sc = &sim.plane.scenario;
    (sc.study.max_flight_s * sc.vehicle.inner_loop_hz).round()
        * f64::from(sim.params.rk4_steps_per_inner_step)
}

/// The flown map: the shard's cells and, for the position map, the yaw plane's
/// successes on the same cells and seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Window3dMap {
    /// The shard's 3-D cells with their global index, in index order.
    pub cells: Vec<(usize, Cell3dResult)>,
    /// Per 3-D cell, the matching 2-D cell's successes (its trials are the study's);
    /// None for the height map.
    pub successes_2d: Option<Vec<Option<u64>>>,
}

/// `(x, y)` of a cell as a key, with -0 and +0 alike (the maps match cells with `==`).
fn xy_key(x: f64, y: f64) -> (u64, u64) {
    ((x + 0.0).to_bits(), (y + 0.0).to_bits())
}

impl Window3dMonteCarlo {
    /// Whether the map has the yaw plane's comparison (the position map).
    pub fn with_2d(&self) -> bool {
        self.request.map == MapKind::Position
    }

    /// The shard flown (the whole map without one).
    pub fn shard(&self) -> Shard {
        self.request.shard.unwrap_or(Shard::WHOLE)
    }

    /// The 3-D flights of the shard (for progress).
    pub fn flights(&self) -> u64 {
        self.shard().len(self.cells.len() as u64) * self.trials
    }

    /// The shard sidecar's settings: the resolved request.
    pub fn settings(&self) -> Result<serde_json::Value, serde_json::Error> {
        serde_json::to_value(&self.request)
    }

    fn options(&self) -> MapOptions {
        MapOptions {
            trials: self.trials,
            seed: self.seed,
        }
    }

    /// Flies the shard's 3-D cells on the current rayon pool, without the yaw plane's
    /// comparison; `progress` receives the flights done.
    pub fn run_3d(&self, progress: &(dyn Fn(u64) + Sync)) -> Vec<(usize, Cell3dResult)> {
        success_map(
            &self.sim,
            &self.cells,
            &self.options(),
            Select::Shard(self.shard()),
            progress,
        )
    }

    /// Flies the shard's cells on the current rayon pool, and for the position map the
    /// yaw plane's on the same cells and seed; `progress` receives the 3-D flights done.
    pub fn run(&self, progress: &(dyn Fn(u64) + Sync)) -> Window3dMap {
        let (opts, sim) = (self.options(), &self.sim);
        let r3 = self.run_3d(progress);
        // The 2-D cells that match one of this shard's cells, on the same seed.
        let successes_2d = self.with_2d().then(|| {
            let mine: HashSet<(u64, u64)> = r3.iter().map(|(_, c)| xy_key(c.x_m, c.y_m)).collect();
            let cells2 = sim.plane.start_cells(self.grid_m);
            let mine_2d = |j: usize| {
                let (x, y) = cells2[j];
                mine.contains(&xy_key(x, y))
            };
            let m = success_map(&sim.plane, &cells2, &opts, Select::Only(&mine_2d), &|_| {});
            r3.iter()
                .map(|(_, c)| {
                    m.iter()
                        .find(|(_, d)| d.x_m == c.x_m && d.y_m == c.y_m)
                        .map(|(_, d)| d.successes)
                })
                .collect()
        });
        Window3dMap {
            cells: r3,
            successes_2d,
        }
    }

    /// The probabilities of the 2-D comparison, per cell (NaN: no matching 2-D cell).
    pub fn probabilities_2d(&self, map: &Window3dMap) -> Option<Vec<f64>> {
        map.successes_2d
            .as_ref()
            .map(|s| s.iter().map(|&s| p2_of(s, self.trials)).collect())
    }

    /// The shard CSV's header after the index column: the map's columns, and with the
    /// 2-D comparison its exact successes.
    pub fn shard_header(&self) -> String {
        let h = map_header(self.with_2d());
        if self.with_2d() {
            format!("{h},successes_2d")
        } else {
            h
        }
    }

    /// The shard CSV's rows after the index column, with their global index.
    pub fn shard_rows(&self, map: &Window3dMap) -> Vec<(u64, String)> {
        map.cells
            .iter()
            .enumerate()
            .map(|(k, (i, c))| {
                (
                    *i as u64,
                    self.shard_row(c, map.successes_2d.as_ref().map(|s| s[k])),
                )
            })
            .collect()
    }

    fn shard_row(&self, c: &Cell3dResult, s2: Option<Option<u64>>) -> String {
        match s2 {
            Some(s2) => format!(
                "{},{}",
                map_row(c, Some(p2_of(s2, self.trials))),
                s2.map_or(String::new(), |s| s.to_string())
            ),
            None => map_row(c, None),
        }
    }

    /// Cell `i` read back from a shard row's fields by column name; returns the cell,
    /// its 2-D successes and the row as this study writes it, for the caller to compare
    /// with the row read. A message names the field that does not add up.
    pub fn read_shard_row(
        &self,
        i: usize,
        fields: &BTreeMap<String, String>,
    ) -> Result<(Cell3dResult, Option<u64>, String), String> {
        let int = |name: &str| -> Result<u64, String> {
            let v = fields.get(name).map_or("", String::as_str);
            v.parse()
                .map_err(|_| format!("{name} `{v}` is not a non-negative integer"))
        };
        let (t, successes) = (int("trials")?, int("successes")?);
        let mut outcome_counts = [0u64; 10];
        outcome_counts[0] = successes;
        for (k, r) in OUTCOME3D_REASONS.iter().enumerate().skip(1) {
            outcome_counts[k] = int(r)?;
        }
        let (x_m, y_m, z_m) = self.cells[i];
        let c = Cell3dResult {
            x_m,
            y_m,
            z_m,
            trials: t,
            successes,
            probability: successes as f64 / t.max(1) as f64,
            outcome_counts,
        };
        c.check_counts(self.trials)?;
        let s2 = if self.with_2d() && fields.get("successes_2d").is_some_and(|v| !v.is_empty()) {
            let s = int("successes_2d")?;
            if s > self.trials {
                return Err(format!(
                    "successes_2d {s} is more than the {} trials",
                    self.trials
                ));
            }
            Some(s)
        } else {
            None
        };
        let row = self.shard_row(&c, self.with_2d().then_some(s2));
        Ok((c, s2, row))
    }
}

/// Success by launch height over a height map's cells (its rows on the grid `dz`):
/// `(height, successes, trials, cells)`, lowest first.
pub fn success_by_height(cells: &[Cell3dResult], dz: f64) -> Vec<(f64, u64, u64, usize)> {
    let mut rows: Vec<(i64, u64, u64, usize)> = Vec::new();
    for c in cells {
        let k = (c.z_m / dz).round() as i64;
        match rows.iter_mut().find(|r| r.0 == k) {
            Some(r) => {
                r.1 += c.successes;
                r.2 += c.trials;
                r.3 += 1;
            }
            None => rows.push((k, c.successes, c.trials, 1)),
        }
    }
    rows.sort_by_key(|r| r.0);
    rows.into_iter()
        .map(|(k, s, n, cells)| (k as f64 * dz, s, n, cells))
        .collect()
}

/// The 2-D probability of a cell from its successes (none: no matching 2-D cell).
pub fn p2_of(successes: Option<u64>, trials: u64) -> f64 {
    successes.map_or(f64::NAN, |s| s as f64 / trials.max(1) as f64)
}

/// The map CSV's header, with the 2-D comparison's column or without.
pub fn map_header(with_2d: bool) -> String {
    let mut s = String::from("x_m,y_m,z_m,trials,successes,probability");
    if with_2d {
        s.push_str(",probability_2d");
    }
    for r in &OUTCOME3D_REASONS[1..] {
        s.push(',');
        s.push_str(r);
    }
    s
}

/// A cell's row of the map CSV (`p2`: the 2-D comparison's probability).
pub fn map_row(c: &Cell3dResult, p2: Option<f64>) -> String {
    use std::fmt::Write as _;
    let mut s = format!(
        "{:.4},{:.4},{:.4},{},{},{:.4}",
        c.x_m, c.y_m, c.z_m, c.trials, c.successes, c.probability
    );
    if let Some(p) = p2 {
        let _ = write!(s, ",{p:.4}");
    }
    for n in &c.outcome_counts[1..] {
        let _ = write!(s, ",{n}");
    }
    s
}

/// The map CSV of `cells`, with the 2-D comparison's probabilities or without.
pub fn map_csv(cells: &[Cell3dResult], p2: Option<&[f64]>) -> String {
    let mut s = map_header(p2.is_some());
    s.push('\n');
    for (i, c) in cells.iter().enumerate() {
        s.push_str(&map_row(c, p2.map(|p| p[i])));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(r: &Window3dMonteCarloRequest) -> Window3dRequestError {
        match r.check() {
            Ok(_) => panic!("{r:?} was accepted"),
            Err(e) => e,
        }
    }

    fn field_of(e: &Window3dRequestError) -> &str {
        match e {
            Window3dRequestError::Value(r) | Window3dRequestError::Budget(r) => &r.field,
            other => panic!("not a value error: {other}"),
        }
    }

    #[test]
    fn a_refused_grid_or_trials_names_its_field_value_and_limit() {
        let e = refused(&Window3dMonteCarloRequest {
            grid_m: Some(0.001),
            ..Default::default()
        });
        assert_eq!(field_of(&e), "grid_m");
        assert_eq!(
            e.to_string(),
            "grid_m: 0.001: expected a spacing of at least 0.01 m"
        );
        let e = refused(&Window3dMonteCarloRequest {
            trials: Some(0),
            ..Default::default()
        });
        assert_eq!(e.to_string(), "trials: 0: expected 1 to 1000000");
        let e = refused(&Window3dMonteCarloRequest {
            source: Window3dSource {
                overrides: vec!["study.montecarlo_grid_m=0.001".into()],
                ..Default::default()
            },
            ..Default::default()
        });
        assert_eq!(field_of(&e), "study.montecarlo_grid_m");
        assert!(
            e.to_string()
                .contains("0.001 (the scenario's, used without `grid_m`)"),
            "{e}"
        );
    }

    #[test]
    fn too_many_flights_name_the_fields_and_the_limit() {
        let e = refused(&Window3dMonteCarloRequest {
            grid_m: Some(0.01),
            trials: Some(1_000_000),
            ..Default::default()
        });
        assert_eq!(field_of(&e), "trials");
        let m = e.to_string();
        assert!(m.contains("(`grid_m` 0.01) x `trials` 1000000"), "{m}");
        assert!(m.contains("limit of 5000000"), "{m}");
    }

    #[test]
    fn a_grid_with_no_start_cell_names_the_grid_and_its_value() {
        let e = refused(&Window3dMonteCarloRequest {
            grid_m: Some(1e12),
            trials: Some(1),
            ..Default::default()
        });
        assert_eq!(field_of(&e), "grid_m");
        let m = e.to_string();
        assert!(m.contains("`grid_m` = 1e12 m"), "{m}");
        assert!(m.contains("use a smaller spacing"), "{m}");
    }

    #[test]
    fn more_shards_than_cells_are_refused() {
        let e = refused(&Window3dMonteCarloRequest {
            grid_m: Some(0.6),
            trials: Some(1),
            shard: Some(Shard::new(0, 10_000).unwrap()),
            ..Default::default()
        });
        assert!(matches!(e, Window3dRequestError::Shard(_)), "{e}");
    }

    #[test]
    fn settings_deserialise_into_the_request_that_rebuilds_the_study() {
        let study = Window3dMonteCarloRequest {
            grid_m: Some(0.6),
            trials: Some(1),
            math: BatchMath::Exact,
            ..Default::default()
        }
        .check()
        .unwrap();
        let settings = study.settings().unwrap();
        assert_eq!(settings["arithmetic"], "exact");
        assert_eq!(settings["map"], "position");
        assert!(settings.get("shard").is_none() && settings.get("scenario_text").is_none());
        let back: Window3dMonteCarloRequest = serde_json::from_value(settings).unwrap();
        assert_eq!(back, study.request);
        let again = back.check().unwrap();
        assert_eq!(again.cells, study.cells);
        assert_eq!(again.seed, study.seed);
        let e = Window3dMonteCarloRequest {
            source: Window3dSource {
                model_fingerprint: Some("fnv1a64:0".into()),
                ..back.source
            },
            ..back
        }
        .check()
        .unwrap_err();
        assert!(
            matches!(e, Window3dRequestError::ModelChanged { .. }),
            "{e}"
        );
    }
}
