//! Python bindings of the ornithopter library (the `ornithopter._ornithopter` extension
//! module): thin wrappers, no physics of their own. The Python package around it
//! (`python/ornithopter`) adds the Gymnasium environments.

mod args;
mod batch;
mod batch3d;
pub mod engine;
mod flight;
mod model;
mod shards;
mod studies;
mod window_env;

use pyo3::prelude::*;

#[pymodule]
fn _ornithopter(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("OrnithopterError", py.get_type::<model::OrnithopterError>())?;
    m.add("ModelError", py.get_type::<model::ModelError>())?;
    m.add("SimulationError", py.get_type::<model::SimulationError>())?;
    m.add(
        "FLIGHT_COLUMNS",
        ornithopter::sim::Sample::COLUMNS
            .iter()
            .map(|c| c.name)
            .collect::<Vec<_>>(),
    )?;
    // The library's bounds the environments check their settings against.
    let sim = ornithopter::sim::SimConfig::default();
    m.add("MAX_POSITION_M", ornithopter::limits::MAX_POSITION_M)?;
    m.add("MAX_AIRSPEED_MPS", sim.max_airspeed_mps)?;
    m.add("MAX_PITCH_RATE_RADPS", sim.max_pitch_rate_radps)?;
    m.add_class::<model::Model>()?;
    m.add_class::<batch::Batch>()?;
    m.add_class::<batch3d::Batch3d>()?;
    m.add("STATE3D_COLUMNS", batch3d::STATE3D_COLUMNS.to_vec())?;
    m.add_function(wrap_pyfunction!(model::load_model, m)?)?;
    m.add_function(wrap_pyfunction!(flight::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(flight::trim, m)?)?;
    m.add_function(wrap_pyfunction!(flight::linearize, m)?)?;
    m.add_function(wrap_pyfunction!(flight::_rust_simulate_time_s, m)?)?;
    m.add(
        "FLIGHT3D_COLUMNS",
        ornithopter::sim::simulate3d::Sample3d::COLUMNS
            .iter()
            .map(|c| c.name)
            .collect::<Vec<_>>(),
    )?;
    m.add_class::<studies::WindowScenario>()?;
    m.add_class::<window_env::WindowTaskBatch>()?;
    m.add_function(wrap_pyfunction!(studies::sysid, m)?)?;
    m.add_function(wrap_pyfunction!(studies::window_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(studies::window_success_map, m)?)?;
    m.add_function(wrap_pyfunction!(studies::reachable_set, m)?)?;
    m.add_function(wrap_pyfunction!(studies::simulate3d, m)?)?;
    // Shard entry points of the studies (ornithopter.distributed, docs/distributed.md).
    m.add_function(wrap_pyfunction!(shards::window_scenario_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(shards::window_cells, m)?)?;
    m.add_function(wrap_pyfunction!(shards::window_success_map_shard, m)?)?;
    m.add_function(wrap_pyfunction!(shards::reachable_set_shard, m)?)?;
    m.add_function(wrap_pyfunction!(shards::window3d_cells, m)?)?;
    m.add_function(wrap_pyfunction!(shards::window3d_success_map_shard, m)?)?;
    Ok(())
}
