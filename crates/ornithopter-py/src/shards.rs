//! The shard entry points of the studies (`ornithopter.distributed`, docs/distributed.md):
//! shard `i` of `n` of the window Monte Carlo map and of the reachable set, each row with
//! its global `cell_index`, so the rows of all shards sorted by that index are the whole
//! study's, whichever machine ran them. The scenario travels as TOML text, which any
//! worker can parse without the scenario file.

use numpy::PyArray1;
use ornithopter::studies::reachability::ReachCell;
use ornithopter::studies::shard::Shard;
use ornithopter::studies::window::scenario_file::parse_scenario;
use ornithopter::studies::window::with_altitude::OUTCOME3D_REASONS;
use ornithopter::studies::window::with_altitude_batch::Cell3dResult;
use ornithopter::studies::window::with_altitude_request::{
    MapKind, Window3dMonteCarloRequest, Window3dRequestError, Window3dSource,
};
use ornithopter::studies::window::yaw_plane::{CellResult, WindowSim};
use ornithopter::studies::window::yaw_request::{YawMontecarloRequest, YawReachableRequest};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::args::{Count, Real, Text};
use crate::model::{bad_arg, chain, sim_err, ModelError};
use crate::studies::{
    cell_columns, montecarlo_study, reach_columns, reachable_study, WindowScenario,
};

fn shard_of(index: u64, count: u64) -> PyResult<Shard> {
    Shard::new(index, count).map_err(|e| bad_arg("shard_index, shard_count", e.to_string()))
}

fn sim_of(s: Option<&Bound<'_, PyAny>>) -> PyResult<WindowSim> {
    match s {
        Some(_) => crate::studies::scenario_or_default(s),
        None => scenario_from_text(
            ornithopter::studies::window::scenario_file::BUNDLED_WINDOW_SCENARIO_TOML,
            Vec::new(),
        )
        .map(|s| s.sim),
    }
}

/// A window scenario from TOML text (as `WindowScenario.to_toml()` writes it), with
/// `overrides` such as `"camera.latency_s=0.1"`: how a scenario travels to a worker.
#[pyfunction]
#[pyo3(signature = (text, overrides=None))]
pub fn window_scenario_from_toml(
    text: Text,
    overrides: Option<&Bound<'_, PyAny>>,
) -> PyResult<WindowScenario> {
    let text = text.get("text")?;
    scenario_from_text(&text, crate::args::strings("overrides", overrides)?)
}

fn scenario_from_text(text: &str, overrides: Vec<String>) -> PyResult<WindowScenario> {
    let sc = parse_scenario(text, "<scenario text>", &overrides)
        .map_err(|e| ModelError::new_err(chain("cannot load the scenario", &e)))?;
    let sim = WindowSim::new(&sc).map_err(|e| sim_err("invalid scenario", &e))?;
    Ok(WindowScenario { sim })
}

/// Number of start cells `study` (`"window_success_map"` or `"reachable_set"`) splits
/// into shards at spacing `grid_m` (default: that study's grid in the scenario, as its
/// request resolves it).
#[pyfunction]
#[pyo3(signature = (scenario=None, *, study=Text::from("window_success_map".to_string()), grid_m=None))]
pub fn window_cells(
    scenario: Option<&Bound<'_, PyAny>>,
    study: Text,
    grid_m: Option<Real>,
) -> PyResult<u64> {
    let grid_m = Real::opt(&grid_m, "grid_m")?;
    let sim = sim_of(scenario)?;
    match study.get("study")?.as_str() {
        "window_success_map" => {
            let request = YawMontecarloRequest {
                grid_m,
                ..Default::default()
            };
            Ok(montecarlo_study(&request, sim)?.units)
        }
        "reachable_set" => {
            let request = YawReachableRequest {
                grid_m,
                ..Default::default()
            };
            Ok(reachable_study(&request, sim)?.units)
        }
        other => Err(bad_arg(
            "study",
            format!("expected 'window_success_map' or 'reachable_set', got {other:?}"),
        )),
    }
}

/// Shard `shard_index` of `shard_count` of `window_success_map`: the cells `i` with
/// `i % shard_count == shard_index`, the same columns plus `cell_index`. Every trial of the
/// whole map is drawn (cheap), so each cell is the same in any split.
#[pyfunction]
#[pyo3(signature = (shard_index, shard_count, scenario=None, *, grid_m=None, trials=None, seed=None))]
pub fn window_success_map_shard<'py>(
    py: Python<'py>,
    shard_index: Count,
    shard_count: Count,
    scenario: Option<&Bound<'py, PyAny>>,
    grid_m: Option<Real>,
    trials: Option<Count>,
    seed: Option<Count>,
) -> PyResult<Bound<'py, PyDict>> {
    let shard = shard_of(
        shard_index.get("shard_index")?,
        shard_count.get("shard_count")?,
    )?;
    let request = YawMontecarloRequest {
        grid_m: Real::opt(&grid_m, "grid_m")?,
        trials: Count::opt(&trials, "trials")?,
        seed: Count::opt(&seed, "seed")?,
        shard: Some(shard),
        ..Default::default()
    };
    let study = montecarlo_study(&request, sim_of(scenario)?)?;
    let cells = py
        .detach(|| study.run(&|_| {}))
        .map_err(|e| sim_err("cannot start the workers", &e))?;
    let d = PyDict::new(py);
    d.set_item(
        "cell_index",
        PyArray1::from_vec(py, cells.iter().map(|(i, _)| *i as u64).collect()),
    )?;
    let refs: Vec<&CellResult> = cells.iter().map(|(_, c)| c).collect();
    cell_columns(py, &d, &refs)?;
    Ok(d)
}

/// Shard `shard_index` of `shard_count` of `reachable_set`: its columns plus
/// `cell_index`.
#[pyfunction]
#[pyo3(signature = (shard_index, shard_count, scenario=None, *, grid_m=None))]
pub fn reachable_set_shard<'py>(
    py: Python<'py>,
    shard_index: Count,
    shard_count: Count,
    scenario: Option<&Bound<'py, PyAny>>,
    grid_m: Option<Real>,
) -> PyResult<Bound<'py, PyDict>> {
    let shard = shard_of(
        shard_index.get("shard_index")?,
        shard_count.get("shard_count")?,
    )?;
    let request = YawReachableRequest {
        grid_m: Real::opt(&grid_m, "grid_m")?,
        shard: Some(shard),
        ..Default::default()
    };
    let study = reachable_study(&request, sim_of(scenario)?)?;
    let cells = py.detach(|| study.run(&|_| {}));
    let d = PyDict::new(py);
    d.set_item(
        "cell_index",
        PyArray1::from_vec(py, cells.iter().map(|(i, _)| *i).collect()),
    )?;
    let refs: Vec<&ReachCell> = cells.iter().map(|(_, c)| c).collect();
    reach_columns(py, &d, &refs)?;
    Ok(d)
}

/// The 3-D window map as the library's request: the plane scenario's TOML text (None:
/// the bundled one), overrides (`window3d.key=value` for the 3-D parameters, as the CLI's
/// `--set`), a model file (None: the bundled H2Bird), flown on the exact arithmetic.
struct Map3dArgs {
    scenario_toml: Option<String>,
    overrides: Vec<String>,
    model: Option<std::path::PathBuf>,
    map: String,
    grid_m: Option<f64>,
    trials: Option<u64>,
    seed: Option<u64>,
}

impl Map3dArgs {
    fn request(self, shard: Option<Shard>) -> PyResult<Window3dMonteCarloRequest> {
        let map = match self.map.as_str() {
            "position" => MapKind::Position,
            "height" => MapKind::Height,
            other => {
                return Err(bad_arg(
                    "map",
                    format!("expected \"position\" or \"height\", got {other:?}"),
                ))
            }
        };
        Ok(Window3dMonteCarloRequest {
            map,
            grid_m: self.grid_m,
            trials: self.trials,
            seed: self.seed,
            source: Window3dSource {
                overrides: self.overrides,
                model: self.model,
                scenario_text: Some(self.scenario_toml.unwrap_or_else(|| {
                    ornithopter::studies::window::scenario_file::BUNDLED_WINDOW_SCENARIO_TOML.into()
                })),
                ..Default::default()
            },
            math: ornithopter::sim::batch::BatchMath::Exact,
            shard,
        })
    }
}

/// The request's refusal as a Python error: a value error naming the argument, or the
/// scenario's or model's own error.
fn refused(e: Window3dRequestError) -> PyErr {
    use Window3dRequestError as E;
    let plain = |f: &str| f.to_string();
    match e {
        E::Value(r) | E::Budget(r) => bad_arg(&r.field, r.render_message(&plain)),
        E::Scenario(e) => ModelError::new_err(chain("cannot load the scenario", &e)),
        E::Model { path, source } => {
            ModelError::new_err(chain(&format!("cannot load {}", path.display()), &source))
        }
        E::Sim { error, .. } => sim_err("invalid 3-D window scenario", &error),
        E::Shard(s) => bad_arg("shard_count", s),
        other => ModelError::new_err(other.to_string()),
    }
}

/// Number of start cells of the 3-D window map (`map` "position" or "height"): the units
/// a sharded 3-D map splits, with the map's checks (`trials` for its budget).
#[pyfunction]
#[pyo3(signature = (scenario_toml=None, *, overrides=None, model=None, map=Text::from("position".to_string()), grid_m=None, trials=None))]
pub fn window3d_cells(
    scenario_toml: Option<Text>,
    overrides: Option<&Bound<'_, PyAny>>,
    model: Option<&Bound<'_, PyAny>>,
    map: Text,
    grid_m: Option<Real>,
    trials: Option<Count>,
) -> PyResult<u64> {
    let args = Map3dArgs {
        scenario_toml: scenario_toml.map(|t| t.get("scenario_toml")).transpose()?,
        overrides: crate::args::strings("overrides", overrides)?,
        model: crate::args::path("model", model)?,
        map: map.get("map")?,
        grid_m: Real::opt(&grid_m, "grid_m")?,
        trials: Count::opt(&trials, "trials")?,
        seed: None,
    };
    let study = args.request(None)?.check().map_err(refused)?;
    Ok(study.cells.len() as u64)
}

/// Shard `shard_index` of `shard_count` of the 3-D window Monte Carlo map (the CLI's
/// `window3d montecarlo --map MAP`, without its 2-D comparison): columns `cell_index`,
/// `x_m`, `y_m`, `z_m`, `trials`, `successes`, `probability` and one count per failure
/// outcome, named as the CLI's CSV. `shard_count=1` is the whole map.
#[pyfunction]
#[pyo3(signature = (shard_index, shard_count, scenario_toml=None, *, overrides=None, model=None, map=Text::from("position".to_string()), grid_m=None, trials=None, seed=None))]
#[allow(clippy::too_many_arguments)]
pub fn window3d_success_map_shard<'py>(
    py: Python<'py>,
    shard_index: Count,
    shard_count: Count,
    scenario_toml: Option<Text>,
    overrides: Option<&Bound<'py, PyAny>>,
    model: Option<&Bound<'py, PyAny>>,
    map: Text,
    grid_m: Option<Real>,
    trials: Option<Count>,
    seed: Option<Count>,
) -> PyResult<Bound<'py, PyDict>> {
    let (shard_index, shard_count) = (
        shard_index.get("shard_index")?,
        shard_count.get("shard_count")?,
    );
    let args = Map3dArgs {
        scenario_toml: scenario_toml.map(|t| t.get("scenario_toml")).transpose()?,
        overrides: crate::args::strings("overrides", overrides)?,
        model: crate::args::path("model", model)?,
        map: map.get("map")?,
        grid_m: Real::opt(&grid_m, "grid_m")?,
        trials: Count::opt(&trials, "trials")?,
        seed: Count::opt(&seed, "seed")?,
    };
    let shard = Shard::new(shard_index, shard_count)
        .map_err(|e| bad_arg("shard_index, shard_count", e.to_string()))?;
    let study = args.request(Some(shard))?.check().map_err(refused)?;
    let r = py.detach(|| study.run_3d(&|_| {}));
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&Cell3dResult) -> f64| r.iter().map(|(_, c)| f(c)).collect::<Vec<f64>>();
    let colu = |f: &dyn Fn(&Cell3dResult) -> u64| r.iter().map(|(_, c)| f(c)).collect::<Vec<u64>>();
    d.set_item(
        "cell_index",
        PyArray1::from_vec(py, r.iter().map(|(i, _)| *i as u64).collect()),
    )?;
    d.set_item("x_m", PyArray1::from_vec(py, col(&|c| c.x_m)))?;
    d.set_item("y_m", PyArray1::from_vec(py, col(&|c| c.y_m)))?;
    d.set_item("z_m", PyArray1::from_vec(py, col(&|c| c.z_m)))?;
    d.set_item("trials", PyArray1::from_vec(py, colu(&|c| c.trials)))?;
    d.set_item("successes", PyArray1::from_vec(py, colu(&|c| c.successes)))?;
    d.set_item(
        "probability",
        PyArray1::from_vec(py, col(&|c| c.probability)),
    )?;
    for (k, name) in OUTCOME3D_REASONS.iter().enumerate().skip(1) {
        d.set_item(
            *name,
            PyArray1::from_vec(py, colu(&|c| c.outcome_counts[k])),
        )?;
    }
    Ok(d)
}
