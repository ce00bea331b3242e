//! `sysid`, the window scenario with its Monte Carlo success map and reachable set, and
//! `simulate3d`.

use std::path::PathBuf;

use numpy::PyArray1;
use ornithopter::analysis::sysid::{
    HeadingLog, InputKind, Signal, SysIdError, SysIdOptions, SysIdRequest,
};
use ornithopter::formats::csv_rows::CsvRow;
use ornithopter::models::wind::Severity;
use ornithopter::models::Vehicle;
use ornithopter::sim::request3d::{GustRequest, Simulate3dRequest};
use ornithopter::sim::simulate3d::Sample3d;
use ornithopter::studies::reachability::ReachCell;
use ornithopter::studies::window::scenario_file::load_scenario;
use ornithopter::studies::window::yaw_plane::{CellResult, WindowSim, OUTCOME_REASONS};
use ornithopter::studies::window::yaw_request::{
    YawMontecarlo, YawMontecarloRequest, YawReachable, YawReachableRequest, YawRequestError,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::args::{f64_array, instance, Count, Dim, Flag, Real, Text};
use crate::model::{bad_arg, chain, sim_err, Model, ModelError};

/// A 1-D array argument of real numbers (read by `f64_array`), or none.
type Arr<'py> = Option<Bound<'py, PyAny>>;

/// One signal from its time and value arrays, checked with the arguments' names.
fn signal(tname: &str, t: &[f64], vname: &str, v: &[f64]) -> PyResult<Signal> {
    if v.len() != t.len() {
        return Err(bad_arg(
            vname,
            format!(
                "expected length {} (that of {tname}), got {}",
                t.len(),
                v.len()
            ),
        ));
    }
    for (name, a) in [(tname, t), (vname, v)] {
        if let Some(i) = a.iter().position(|x| !x.is_finite()) {
            return Err(bad_arg(
                name,
                format!("element {i} is {}; every value must be finite", a[i]),
            ));
        }
    }
    if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(bad_arg(
            tname,
            format!(
                "must be strictly increasing; element {} ({}) is not after element {i} ({})",
                i + 1,
                t[i + 1],
                t[i]
            ),
        ));
    }
    Ok(Signal {
        name: vname.into(),
        time_s: t.to_vec(),
        value: v.to_vec(),
    })
}

/// Fits the heading model (eq. 1.2) or the heading-rate lag to a logged step; see
/// `__init__.pyi`.
#[pyfunction]
#[pyo3(signature = (
    time_s=None, reference_rad=None, measured_rad=None, *, fit_delay=Flag::from(false), speed_mps=None,
    t0_s=None, t1_s=None, input_time_s=None, measured_time_s=None,
    reference_rate_radps=None, tail_command_pct=None, measured_rate_radps=None
))]
#[allow(clippy::too_many_arguments)]
pub fn sysid<'py>(
    py: Python<'py>,
    time_s: Arr<'py>,
    reference_rad: Arr<'py>,
    measured_rad: Arr<'py>,
    fit_delay: Flag,
    speed_mps: Option<Real>,
    t0_s: Option<Real>,
    t1_s: Option<Real>,
    input_time_s: Arr<'py>,
    measured_time_s: Arr<'py>,
    reference_rate_radps: Arr<'py>,
    tail_command_pct: Arr<'py>,
    measured_rate_radps: Arr<'py>,
) -> PyResult<Bound<'py, PyDict>> {
    let slice = |name: &str, a: &'_ Arr<'py>| -> PyResult<Option<Vec<f64>>> {
        a.as_ref()
            .map(|a| f64_array(name, a, &[Dim::Any]))
            .transpose()
    };
    let inputs: Vec<(&str, InputKind, Vec<f64>)> = [
        ("reference_rad", InputKind::ReferenceHeading, &reference_rad),
        (
            "reference_rate_radps",
            InputKind::ReferenceRate,
            &reference_rate_radps,
        ),
        (
            "tail_command_pct",
            InputKind::TailCommand,
            &tail_command_pct,
        ),
    ]
    .into_iter()
    .filter_map(|(n, k, a)| slice(n, a).transpose().map(|v| v.map(|v| (n, k, v))))
    .collect::<PyResult<_>>()?;
    let [(iname, kind, u)] = <[_; 1]>::try_from(inputs).map_err(|given: Vec<_>| {
        bad_arg(
            "reference_rad",
            format!(
                "give exactly one input (reference_rad, reference_rate_radps or tail_command_pct), got {}",
                if given.is_empty() {
                    "none".to_string()
                } else {
                    given.iter().map(|g| g.0).collect::<Vec<_>>().join(" and ")
                }
            ),
        )
    })?;
    let time = slice("time_s", &time_s)?;
    let own_input_time = slice("input_time_s", &input_time_s)?;
    let own_measured_time = slice("measured_time_s", &measured_time_s)?;
    let heading = slice("measured_rad", &measured_rad)?;
    let rate = slice("measured_rate_radps", &measured_rate_radps)?;
    if heading.is_none() && rate.is_none() {
        return Err(bad_arg(
            "measured_rad",
            "give the measurement: measured_rad and/or measured_rate_radps",
        ));
    }
    if time.is_some() && own_input_time.is_some() && own_measured_time.is_some() {
        return Err(bad_arg(
            "time_s",
            "is used by nothing (input_time_s and measured_time_s are given); leave it out",
        ));
    }
    let times = |own: Option<Vec<f64>>, own_name: &'static str| match own {
        Some(t) => Ok((own_name, t)),
        None => time
            .clone()
            .map(|t| ("time_s", t))
            .ok_or_else(|| bad_arg(own_name, "give the times: time_s (shared) or this argument")),
    };
    let (itn, it) = times(own_input_time, "input_time_s")?;
    let (mtn, mt) = times(own_measured_time, "measured_time_s")?;
    let log = HeadingLog {
        input_kind: kind,
        input: signal(itn, &it, iname, &u)?,
        heading: heading
            .map(|h| signal(mtn, &mt, "measured_rad", &h))
            .transpose()?,
        rate: rate
            .map(|r| signal(mtn, &mt, "measured_rate_radps", &r))
            .transpose()?,
    };
    let request = SysIdRequest {
        log,
        options: SysIdOptions {
            fit_delay: fit_delay.get("fit_delay")?,
            speed_mps: Real::opt(&speed_mps, "speed_mps")?,
            t0_s: Real::opt(&t0_s, "t0_s")?,
            t1_s: Real::opt(&t1_s, "t1_s")?,
        },
    };
    let out = py.detach(|| request.run()).map_err(|e| match e {
        SysIdError::Speed { value, reason } => bad_arg("speed_mps", format!("{value}: {reason}")),
        SysIdError::Segment {
            bound,
            value,
            reason,
        } => bad_arg(&bound.to_string(), format!("{value} s: {reason}")),
        e => sim_err("cannot fit the step response", &e),
    })?;
    let fit = out.fit;
    let d = PyDict::new(py);
    d.set_item("input", fit.input.as_str())?;
    d.set_item("input_unit", fit.input_unit)?;
    d.set_item("output", fit.output.as_str())?;
    d.set_item("model", fit.model)?;
    d.set_item("k", fit.k)?;
    d.set_item("k_std", fit.k_std)?;
    d.set_item("k_unit", fit.k_unit)?;
    d.set_item("r_s", fit.r_s)?;
    d.set_item("r_s_std", fit.r_s_std)?;
    d.set_item("delay_s", fit.delay_s)?;
    d.set_item("delay_s_std", fit.delay_s_std)?;
    d.set_item("delay_fitted", fit.delay_fitted)?;
    d.set_item("delay_ci95_s", fit.delay_ci95_s.map(|[a, b]| (a, b)))?;
    d.set_item("delay_search_max_s", fit.delay_search_max_s)?;
    d.set_item("r_squared", fit.r_squared)?;
    d.set_item("rms_residual_fraction", fit.rms_residual_fraction)?;
    d.set_item("poor_fit", fit.poor_fit)?;
    d.set_item("poor_fit_threshold", fit.poor_fit_threshold)?;
    d.set_item("rms_residual_rad", fit.rms_residual_rad)?;
    d.set_item("rms_residual_radps", fit.rms_residual_radps)?;
    d.set_item("samples", fit.samples)?;
    d.set_item("input_samples", fit.input_samples)?;
    d.set_item("segment_t0_s", fit.segment_t0_s)?;
    d.set_item("segment_t1_s", fit.segment_t1_s)?;
    let steps = pyo3::types::PyList::empty(py);
    for s in &fit.steps {
        let sd = PyDict::new(py);
        sd.set_item("time_s", s.time_s)?;
        sd.set_item("amplitude", s.amplitude)?;
        sd.set_item("hold_s", s.hold_s)?;
        sd.set_item("samples", s.samples)?;
        sd.set_item("rms_residual_fraction", s.rms_residual_fraction)?;
        sd.set_item("poor_fit", s.poor_fit)?;
        steps.append(sd)?;
    }
    d.set_item("steps", steps)?;
    d.set_item("step_time_s", fit.step_time_s)?;
    d.set_item("step_amplitude_rad", fit.step_amplitude_rad)?;
    d.set_item("rise_time_s", fit.rise_time_s)?;
    d.set_item("measured_rise_time_s", fit.measured_rise_time_s)?;
    d.set_item("min_turn_radius_m", fit.min_turn_radius_m)?;
    d.set_item("speed_mps", fit.speed_mps)?;
    d.set_item("unwrapped_input_wraps", fit.unwrapped_input_wraps)?;
    d.set_item("unwrapped_measured_wraps", fit.unwrapped_measured_wraps)?;
    d.set_item("notes", fit.notes)?;
    d.set_item("warnings", fit.warnings)?;
    Ok(d)
}

/// The window-traversal scenario (yaw plane); see `WindowScenario` in `__init__.pyi`.
#[pyclass(module = "ornithopter._ornithopter", frozen)]
pub struct WindowScenario {
    pub sim: WindowSim,
}

#[pymethods]
impl WindowScenario {
    /// The scenario's default Monte Carlo grid spacing, m.
    #[getter]
    fn montecarlo_grid_m(&self) -> f64 {
        self.sim.scenario.study.montecarlo_grid_m
    }
    /// The scenario's default reachable-set grid spacing, m.
    #[getter]
    fn reachable_grid_m(&self) -> f64 {
        self.sim.scenario.study.reachable_grid_m
    }
    /// The scenario's default trials per cell.
    #[getter]
    fn trials(&self) -> u64 {
        self.sim.scenario.study.trials
    }
    /// The scenario's default seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.sim.scenario.study.seed
    }
    /// The scenario as TOML text (every key, with its value).
    fn to_toml(&self) -> PyResult<String> {
        toml_text(&self.sim.scenario)
    }
}

fn toml_text(s: &ornithopter::studies::window::scenario::WindowScenario) -> PyResult<String> {
    toml::to_string(s).map_err(|e| bad_arg("scenario", e))
}

/// Loads a window scenario (the bundled defaults, the report's set-up, when `path` is
/// None) with `overrides` such as `"camera.latency_s=0.1"` (the CLI's `--set`).
#[pyfunction]
#[pyo3(signature = (path=None, overrides=None))]
pub fn window_scenario(
    path: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyAny>>,
) -> PyResult<WindowScenario> {
    let path = crate::args::path("path", path)?;
    let overrides = crate::args::strings("overrides", overrides)?;
    scenario_from(path, overrides)
}

fn scenario_from(path: Option<PathBuf>, overrides: Vec<String>) -> PyResult<WindowScenario> {
    let sc = load_scenario(path.as_deref(), &overrides)
        .map_err(|e| ModelError::new_err(chain("cannot load the scenario", &e)))?;
    let sim = WindowSim::new(&sc).map_err(|e| sim_err("invalid scenario", &e))?;
    Ok(WindowScenario { sim })
}

/// The `scenario` argument: a `WindowScenario`, or None for the bundled one.
pub(crate) fn scenario_or_default(s: Option<&Bound<'_, PyAny>>) -> PyResult<WindowSim> {
    match s {
        Some(s) => Ok(instance::<WindowScenario>(
            "scenario",
            s,
            "an ornithopter.WindowScenario (from ornithopter.window_scenario()) or None",
        )?
        .get()
        .sim
        .clone()),
        None => Ok(scenario_from(None, Vec::new())?.sim),
    }
}

/// The Monte Carlo success map (Figure 4.5); see `__init__.pyi`.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, grid_m=None, trials=None, seed=None))]
pub fn window_success_map<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    grid_m: Option<Real>,
    trials: Option<Count>,
    seed: Option<Count>,
) -> PyResult<Bound<'py, PyDict>> {
    let request = YawMontecarloRequest {
        grid_m: Real::opt(&grid_m, "grid_m")?,
        trials: Count::opt(&trials, "trials")?,
        seed: Count::opt(&seed, "seed")?,
        ..Default::default()
    };
    let study = montecarlo_study(&request, scenario_or_default(scenario)?)?;
    let cells = py
        .detach(|| study.run(&|_| {}))
        .map_err(|e| sim_err("cannot start the workers", &e))?;
    let d = PyDict::new(py);
    let refs: Vec<&CellResult> = cells.iter().map(|(_, c)| c).collect();
    cell_columns(py, &d, &refs)?;
    Ok(d)
}

/// `request` checked on `sim`, refusals in Python's words.
pub(crate) fn montecarlo_study(
    request: &YawMontecarloRequest,
    sim: WindowSim,
) -> PyResult<YawMontecarlo> {
    let given: Vec<&str> = [
        ("grid_m", request.grid_m.is_some()),
        ("trials", request.trials.is_some()),
    ]
    .into_iter()
    .filter_map(|(n, g)| g.then_some(n))
    .collect();
    request.check_with(sim).map_err(|e| yaw_refused(e, &given))
}

/// `request` checked on `sim`, refusals in Python's words.
pub(crate) fn reachable_study(
    request: &YawReachableRequest,
    sim: WindowSim,
) -> PyResult<YawReachable> {
    let given: &[&str] = if request.grid_m.is_some() {
        &["grid_m"]
    } else {
        &[]
    };
    request.check_with(sim).map_err(|e| yaw_refused(e, given))
}

/// A refused yaw request in Python's words. Request fields are the arguments' names.
/// The scenario is one object to a Python caller, not keys it sets, so a scenario key
/// refused together with an argument the caller `given` (the library's message names
/// it) is reported under that argument.
fn yaw_refused(e: YawRequestError, given: &[&str]) -> PyErr {
    match e {
        YawRequestError::Field(f) => {
            let message = f.render_message(&|n| n.to_string());
            let blamed = f
                .message
                .split('`')
                .skip(1)
                .step_by(2)
                .find(|n| given.contains(n));
            match blamed {
                Some(arg) if f.field.contains('.') => {
                    bad_arg(arg, format!("{} {message}", f.field))
                }
                _ => bad_arg(&f.field, message),
            }
        }
        YawRequestError::Shard(s) => bad_arg("shard_count", s),
        e @ YawRequestError::NoStartCells => bad_arg("grid_m", e),
        YawRequestError::Scenario(e) => ModelError::new_err(chain("cannot load the scenario", &e)),
        YawRequestError::Invalid(e) => sim_err("invalid scenario", &e),
    }
}

/// The success map's columns of `cells` (those of its CSV, [`CellResult::COLUMNS`]) into
/// `d`: the one layout of a map for the whole call and for its shards.
pub(crate) fn cell_columns(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    cells: &[&CellResult],
) -> PyResult<()> {
    let col = |f: &dyn Fn(&CellResult) -> f64| cells.iter().map(|c| f(c)).collect::<Vec<f64>>();
    let colu = |f: &dyn Fn(&CellResult) -> u64| cells.iter().map(|c| f(c)).collect::<Vec<u64>>();
    for &name in CellResult::COLUMNS {
        let column = match name {
            "x_m" => PyArray1::from_vec(py, col(&|c| c.x_m)).into_any(),
            "y_m" => PyArray1::from_vec(py, col(&|c| c.y_m)).into_any(),
            "trials" => PyArray1::from_vec(py, colu(&|c| c.trials)).into_any(),
            "successes" => PyArray1::from_vec(py, colu(&|c| c.successes)).into_any(),
            "probability" => PyArray1::from_vec(py, col(&|c| c.probability)).into_any(),
            reason => {
                let k = OUTCOME_REASONS
                    .iter()
                    .position(|r| *r == reason)
                    .ok_or_else(|| ModelError::new_err(format!("no values for column {reason}")))?;
                PyArray1::from_vec(py, colu(&|c| c.outcome_counts[k])).into_any()
            }
        };
        d.set_item(name, column)?;
    }
    Ok(())
}

/// The reachable set's columns of `cells` (those of its CSV, [`ReachCell::COLUMNS`])
/// into `d`: the one layout for the whole call and for its shards.
pub(crate) fn reach_columns(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    cells: &[&ReachCell],
) -> PyResult<()> {
    for &name in ReachCell::COLUMNS {
        let column = match name {
            "x_m" => PyArray1::from_vec(py, cells.iter().map(|c| c.x_m).collect()).into_any(),
            "y_m" => PyArray1::from_vec(py, cells.iter().map(|c| c.y_m).collect()).into_any(),
            "geometric_feasible" => {
                PyArray1::from_vec(py, cells.iter().map(|c| c.geometric_feasible).collect())
                    .into_any()
            }
            "closed_loop_success" => {
                PyArray1::from_vec(py, cells.iter().map(|c| c.closed_loop_success).collect())
                    .into_any()
            }
            "outcome" => cells
                .iter()
                .map(|c| c.outcome)
                .collect::<Vec<_>>()
                .into_pyobject(py)?
                .into_any(),
            other => return Err(ModelError::new_err(format!("no values for column {other}"))),
        };
        d.set_item(name, column)?;
    }
    Ok(())
}

/// The geometric and closed-loop reachable sets (Figure 4.4); see `__init__.pyi`.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, grid_m=None))]
pub fn reachable_set<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    grid_m: Option<Real>,
) -> PyResult<Bound<'py, PyDict>> {
    let request = YawReachableRequest {
        grid_m: Real::opt(&grid_m, "grid_m")?,
        ..Default::default()
    };
    let study = reachable_study(&request, scenario_or_default(scenario)?)?;
    let cells = py.detach(|| study.run(&|_| {}));
    let d = PyDict::new(py);
    let refs: Vec<&ReachCell> = cells.iter().map(|(_, c)| c).collect();
    reach_columns(py, &d, &refs)?;
    Ok(d)
}

/// A wind vector (vx, vy, vz), m/s: three real numbers (a tuple, list or array).
fn vec3(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let a = f64_array(name, v, &[Dim::Is(3)])?;
    Ok([a[0], a[1], a[2]])
}

/// `gusts`: a sequence of (start_s, ramp_length_m, (vx, vy, vz)).
fn gust_triples(g: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64, [f64; 3])>> {
    let shape = "expected a sequence of (start_s, ramp_length_m, (vx_mps, vy_mps, vz_mps)) gusts";
    let bad =
        |what: String| pyo3::exceptions::PyTypeError::new_err(format!("gusts: {shape}, {what}"));
    if g.is_instance_of::<pyo3::types::PyString>() {
        return Err(bad(format!("got {}", crate::args::describe(g))));
    }
    let mut out = Vec::new();
    for (k, item) in g
        .try_iter()
        .map_err(|_| bad(format!("got {}", crate::args::describe(g))))?
        .enumerate()
    {
        let item = item?;
        let parts: Vec<Bound<'_, PyAny>> = match item.try_iter() {
            Ok(it) if !item.is_instance_of::<pyo3::types::PyString>() => {
                it.collect::<PyResult<_>>()?
            }
            _ => Vec::new(),
        };
        if parts.len() != 3 {
            return Err(bad(format!(
                "element {k} is {}",
                crate::args::describe(&item)
            )));
        }
        out.push((
            crate::args::real(&format!("gusts[{k}] start_s"), &parts[0])?,
            crate::args::real(&format!("gusts[{k}] ramp_length_m"), &parts[1])?,
            vec3(&format!("gusts[{k}] amplitude"), &parts[2])?,
        ));
    }
    Ok(out)
}

fn d3() -> Simulate3dRequest {
    Simulate3dRequest::default()
}

/// Flies the 3-D body; see `simulate3d` in `__init__.pyi`.
#[pyfunction]
// Defaults are the library request's (`d3()`), so Python states none of its own.
#[pyo3(signature = (model, *, duty_pct, heading_command_deg=None, heading_step_deg=None,
    heading_step_at_s=None, elevator_deg=Real::from(d3().elevator_deg), wind_mps=None, gusts=None,
    turbulence=None, turbulence_altitude_m=None, seed=None, duration_s=Real::from(d3().duration_s),
    x_m=Real::from(d3().x_m), y_m=Real::from(d3().y_m), z_m=Real::from(d3().z_m),
    vx_mps=Real::from(d3().vx_mps), vz_mps=Real::from(d3().vz_mps),
    pitch_deg=Real::from(d3().pitch_deg), q_dps=Real::from(d3().q_dps),
    heading_deg=Real::from(d3().heading_deg), step_s=Real::from(d3().step_s),
    record_every_s=Real::from(ornithopter::sim::request3d::DEFAULT_RECORD_EVERY_S)))]
#[allow(clippy::too_many_arguments)]
pub fn simulate3d<'py>(
    py: Python<'py>,
    model: &Model,
    duty_pct: Real,
    heading_command_deg: Option<Real>,
    heading_step_deg: Option<Real>,
    heading_step_at_s: Option<Real>,
    elevator_deg: Real,
    wind_mps: Option<&Bound<'py, PyAny>>,
    gusts: Option<&Bound<'py, PyAny>>,
    turbulence: Option<Text>,
    turbulence_altitude_m: Option<Real>,
    seed: Option<Count>,
    duration_s: Real,
    x_m: Real,
    y_m: Real,
    z_m: Real,
    vx_mps: Real,
    vz_mps: Real,
    pitch_deg: Real,
    q_dps: Real,
    heading_deg: Real,
    step_s: Real,
    record_every_s: Real,
) -> PyResult<Bound<'py, PyDict>> {
    let duty_pct = duty_pct.get("duty_pct")?;
    let heading_command_deg = Real::opt(&heading_command_deg, "heading_command_deg")?;
    let heading_step_deg = Real::opt(&heading_step_deg, "heading_step_deg")?;
    let heading_step_at_s = Real::opt(&heading_step_at_s, "heading_step_at_s")?;
    let elevator_deg = elevator_deg.get("elevator_deg")?;
    let gusts = gusts.map(gust_triples).transpose()?.unwrap_or_default();
    let wind_mps = wind_mps.map(|w| vec3("wind_mps", w)).transpose()?;
    let turbulence = turbulence.map(|t| t.get("turbulence")).transpose()?;
    let turbulence_altitude_m = Real::opt(&turbulence_altitude_m, "turbulence_altitude_m")?;
    let seed = Count::opt(&seed, "seed")?;
    let duration_s = duration_s.get("duration_s")?;
    let x_m = x_m.get("x_m")?;
    let y_m = y_m.get("y_m")?;
    let z_m = z_m.get("z_m")?;
    let vx_mps = vx_mps.get("vx_mps")?;
    let vz_mps = vz_mps.get("vz_mps")?;
    let pitch_deg = pitch_deg.get("pitch_deg")?;
    let q_dps = q_dps.get("q_dps")?;
    let heading_deg = heading_deg.get("heading_deg")?;
    let step_s = step_s.get("step_s")?;
    let record_every_s = record_every_s.get("record_every_s")?;
    let turbulence = match turbulence.as_deref() {
        None => None,
        Some("light") => Some(Severity::Light),
        Some("moderate") => Some(Severity::Moderate),
        Some("severe") => Some(Severity::Severe),
        Some(other) => {
            return Err(bad_arg(
                "turbulence",
                format!("expected 'light', 'moderate' or 'severe', got {other:?}"),
            ))
        }
    };
    let request = Simulate3dRequest {
        duty_pct,
        heading_command_deg,
        heading_step_deg,
        heading_step_at_s,
        elevator_deg,
        wind_mps,
        gusts: gusts
            .iter()
            .map(|&(start_s, ramp_length_m, amplitude_mps)| GustRequest {
                start_s,
                ramp_length_m,
                amplitude_mps,
            })
            .collect(),
        turbulence,
        turbulence_altitude_m,
        seed,
        duration_s,
        x_m,
        y_m,
        z_m,
        vx_mps,
        vz_mps,
        pitch_deg,
        q_dps,
        heading_deg,
        step_s,
        record_every_s: Some(record_every_s),
    };
    let v = Vehicle {
        body: model.vehicle.body,
        aero: model.vehicle.aero.clone(),
    };
    let flight = request
        .check(&v)
        .map_err(|e| bad_arg(&e.field, e.render_message(&|f| f.to_string())))?;
    let out = py
        .detach(|| {
            let mut samples = Vec::new();
            flight.run(&mut |s| samples.push(*s)).map(|mut o| {
                o.samples = samples;
                o
            })
        })
        .map_err(|e| sim_err("simulation failed", &e))?;
    let n = out.samples.len();
    let mut cols: Vec<Vec<f64>> = (0..19).map(|_| Vec::with_capacity(n)).collect();
    for s in &out.samples {
        for (c, x) in cols.iter_mut().zip(s.values()) {
            c.push(x);
        }
    }
    let columns = PyDict::new(py);
    for (column, c) in Sample3d::COLUMNS.iter().zip(cols) {
        columns.set_item(column.name, PyArray1::from_vec(py, c))?;
    }
    let meta = PyDict::new(py);
    meta.set_item("out_of_grid_lookups", out.out_of_grid.total())?;
    meta.set_item("tail_saturated_steps", out.tail_saturated_steps)?;
    let r = PyDict::new(py);
    r.set_item("columns", columns)?;
    r.set_item("meta", meta)?;
    Ok(r)
}
