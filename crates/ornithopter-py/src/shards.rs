//! The shard entry points of the studies (`ornithopter.distributed`, docs/distributed.md):
//! shard `i` of `n` of the window Monte Carlo map and of the reachable set, each row with
//! its global `cell_index`, so the rows of all shards sorted by that index are the whole
//! study's, whichever machine ran them. The scenario travels as TOML text, which any
//! worker can parse without the scenario file.

use numpy::PyArray1;
use ornithopter::studies::reachability::reachable_set_sharded;
use ornithopter::studies::shard::Shard;
use ornithopter::studies::window::{
    batch_size, success_map_sharded, CellResult, SuccessMapOptions, WindowSim, OUTCOME_REASONS,
};
use ornithopter::studies::window_scenario::parse_scenario;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::model::{bad_arg, chain, check_positive, sim_err, ModelError};
use crate::studies::WindowScenario;

fn shard_of(index: u64, count: u64, units: u64) -> PyResult<Shard> {
    let s =
        Shard::new(index, count).map_err(|e| bad_arg("shard_index, shard_count", e.to_string()))?;
    s.check_units(units, "cells")
        .map_err(|e| bad_arg("shard_count", e.to_string()))?;
    Ok(s)
}

fn sim_of(s: Option<&WindowScenario>) -> PyResult<WindowSim> {
    match s {
        Some(s) => Ok(s.sim.clone()),
        None => window_scenario_from_toml(
            ornithopter::studies::window_scenario::BUNDLED_WINDOW_SCENARIO_TOML,
            Vec::new(),
        )
        .map(|s| s.sim),
    }
}

/// A window scenario from TOML text (as `WindowScenario.to_toml()` writes it), with
/// `overrides` such as `"camera.latency_s=0.1"`: how a scenario travels to a worker.
#[pyfunction]
#[pyo3(signature = (text, overrides=Vec::new()))]
pub fn window_scenario_from_toml(text: &str, overrides: Vec<String>) -> PyResult<WindowScenario> {
    let sc = parse_scenario(text, "<scenario text>", &overrides)
        .map_err(|e| ModelError::new_err(chain("cannot load the scenario", &e)))?;
    let sim = WindowSim::new(&sc).map_err(|e| sim_err("invalid scenario", &e))?;
    Ok(WindowScenario { sim })
}

/// Number of start cells of the window grid of spacing `grid_m` (default: the
/// scenario's Monte Carlo grid): the units a sharded map or reachable set splits.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, grid_m=None))]
pub fn window_cells(scenario: Option<&WindowScenario>, grid_m: Option<f64>) -> PyResult<u64> {
    let sim = sim_of(scenario)?;
    let grid = grid_m.unwrap_or(sim.scenario.study.montecarlo_grid_m);
    check_positive("grid_m", grid, "m")?;
    if let Err(m) = batch_size(&sim.scenario, grid, 1) {
        return Err(bad_arg("grid_m", format!("{grid}: expected {m}")));
    }
    Ok(sim.start_cells(grid).len() as u64)
}

fn cells_dict<'py>(py: Python<'py>, cells: &[(usize, CellResult)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col =
        |f: &dyn Fn(&CellResult) -> f64| cells.iter().map(|(_, c)| f(c)).collect::<Vec<f64>>();
    let colu =
        |f: &dyn Fn(&CellResult) -> u64| cells.iter().map(|(_, c)| f(c)).collect::<Vec<u64>>();
    d.set_item(
        "cell_index",
        PyArray1::from_vec(py, cells.iter().map(|(i, _)| *i as u64).collect()),
    )?;
    d.set_item("x_m", PyArray1::from_vec(py, col(&|c| c.x_m)))?;
    d.set_item("y_m", PyArray1::from_vec(py, col(&|c| c.y_m)))?;
    d.set_item("trials", PyArray1::from_vec(py, colu(&|c| c.trials)))?;
    d.set_item("successes", PyArray1::from_vec(py, colu(&|c| c.successes)))?;
    d.set_item(
        "probability",
        PyArray1::from_vec(py, col(&|c| c.probability)),
    )?;
    for (k, name) in OUTCOME_REASONS.iter().enumerate().skip(1) {
        d.set_item(
            *name,
            PyArray1::from_vec(py, colu(&|c| c.outcome_counts[k])),
        )?;
    }
    Ok(d)
}

/// Shard `shard_index` of `shard_count` of `window_success_map`: the cells `i` with
/// `i % shard_count == shard_index`, the same columns plus `cell_index`. Every trial of the
/// whole map is drawn (cheap), so each cell is the same in any split.
#[pyfunction]
#[pyo3(signature = (shard_index, shard_count, scenario=None, *, grid_m=None, trials=None, seed=None))]
pub fn window_success_map_shard<'py>(
    py: Python<'py>,
    shard_index: u64,
    shard_count: u64,
    scenario: Option<&WindowScenario>,
    grid_m: Option<f64>,
    trials: Option<u64>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let sim = sim_of(scenario)?;
    let st = &sim.scenario.study;
    let opts = SuccessMapOptions {
        grid_m: grid_m.unwrap_or(st.montecarlo_grid_m),
        trials: trials.unwrap_or(st.trials),
        seed: seed.unwrap_or(st.seed),
    };
    check_positive("grid_m", opts.grid_m, "m")?;
    if opts.trials == 0 {
        return Err(bad_arg("trials", "must be at least 1"));
    }
    if let Err(m) = batch_size(&sim.scenario, opts.grid_m, opts.trials) {
        return Err(bad_arg(
            "grid_m",
            format!("{} with trials {}: expected {m}", opts.grid_m, opts.trials),
        ));
    }
    let shard = shard_of(
        shard_index,
        shard_count,
        sim.start_cells(opts.grid_m).len() as u64,
    )?;
    let cells = py.detach(|| success_map_sharded(&sim, &opts, shard, &|_| {}));
    cells_dict(py, &cells)
}

/// Shard `shard_index` of `shard_count` of `reachable_set`: its columns plus
/// `cell_index`.
#[pyfunction]
#[pyo3(signature = (shard_index, shard_count, scenario=None, *, grid_m=None))]
pub fn reachable_set_shard<'py>(
    py: Python<'py>,
    shard_index: u64,
    shard_count: u64,
    scenario: Option<&WindowScenario>,
    grid_m: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let sim = sim_of(scenario)?;
    let grid = grid_m.unwrap_or(sim.scenario.study.reachable_grid_m);
    check_positive("grid_m", grid, "m")?;
    if let Err(m) = batch_size(&sim.scenario, grid, 1) {
        return Err(bad_arg("grid_m", format!("{grid}: expected {m}")));
    }
    let shard = shard_of(shard_index, shard_count, sim.start_cells(grid).len() as u64)?;
    let cells = py.detach(|| reachable_set_sharded(&sim, grid, shard, &|_| {}));
    let d = PyDict::new(py);
    d.set_item(
        "cell_index",
        PyArray1::from_vec(py, cells.iter().map(|(i, _)| *i).collect()),
    )?;
    d.set_item(
        "x_m",
        PyArray1::from_vec(py, cells.iter().map(|(_, c)| c.x_m).collect()),
    )?;
    d.set_item(
        "y_m",
        PyArray1::from_vec(py, cells.iter().map(|(_, c)| c.y_m).collect()),
    )?;
    d.set_item(
        "geometric_feasible",
        PyArray1::from_vec(
            py,
            cells.iter().map(|(_, c)| c.geometric_feasible).collect(),
        ),
    )?;
    d.set_item(
        "closed_loop_success",
        PyArray1::from_vec(
            py,
            cells.iter().map(|(_, c)| c.closed_loop_success).collect(),
        ),
    )?;
    d.set_item(
        "outcome",
        cells.iter().map(|(_, c)| c.outcome).collect::<Vec<_>>(),
    )?;
    Ok(d)
}
