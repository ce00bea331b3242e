//! The window task stepped by a Python agent (`ornithopter/Window-v0` and
//! `ornithopter/Window3d-v0`, one environment or a native vector of them): launches drawn
//! as the Monte Carlo study draws them, the flight flown by the library's
//! [`WindowEpisode`] / [`Window3dEpisode`]. One [`TaskSetup`] (scenario, start cells,
//! action bounds) serves every environment of a [`WindowTaskBatch`]; each holds only its
//! own [`TaskState`].

use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use ornithopter::models::body3d::Vehicle3d;
use ornithopter::studies::window::episode::{StationView, Window3dEpisode, WindowEpisode};
use ornithopter::studies::window::scenario_file::load_scenario;
use ornithopter::studies::window::with_altitude::Window3dSim;
use ornithopter::studies::window::with_altitude::OUTCOME3D_REASONS;
use ornithopter::studies::window::with_altitude_keys::{
    parse_window3d_params, split_window3d_overrides,
};
use ornithopter::studies::window::yaw_plane::WindowSim;
use pyo3::prelude::*;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::args::{f64_array, Count, Dim, Flag};
use crate::model::{bad_arg, chain, sim_err, Model, ModelError};

/// Length of the observation vector, 2-D and 3-D.
const OBS2: usize = 6;
const OBS3: usize = 9;

/// The outcomes a vector step reports, as codes: `k` is `OUTCOME3D_REASONS[k - 1]`
/// (the 2-D outcomes are among them), 0 a flight still going.
fn outcome_code(reason: Option<&str>) -> u8 {
    reason
        .and_then(|o| OUTCOME3D_REASONS.iter().position(|x| *x == o))
        .map_or(0, |k| k as u8 + 1)
}

fn obs_vec(
    view: &StationView,
    prev: Option<(f64, f64, f64)>,
    action: [f64; 2],
    three_d: bool,
) -> Vec<f32> {
    let a = view.image_angle_rad.unwrap_or(0.0);
    let e = view.elevation_rad.unwrap_or(0.0);
    let has = view.image_angle_rad.is_some();
    let age = view.capture_time_s.map(|t| view.time_s - t).unwrap_or(0.0);
    let (pa, pe) = match (prev, view.capture_time_s) {
        (Some((pa, pe, pt)), Some(t)) if t > pt => (pa, pe),
        _ => (a, e),
    };
    let mut o = vec![
        a as f32,
        pa as f32,
        age as f32,
        f32::from(u8::from(has)),
        action[0].to_radians() as f32,
        view.time_s as f32,
    ];
    if three_d {
        o.extend([e as f32, pe as f32, action[1] as f32]);
    }
    o
}

/// What every environment of one task shares: the scenario's simulations, start cells
/// and action bounds.
struct TaskSetup {
    plane: WindowSim,
    sim3: Option<Window3dSim>,
    cells2: Vec<(f64, f64)>,
    cells3: Vec<(f64, f64, f64)>,
    low: [f64; 2],
    high: [f64; 2],
}

/// One environment's flight.
#[derive(Default)]
struct TaskState {
    ep2: Option<WindowEpisode>,
    ep3: Option<Window3dEpisode>,
    /// Previous frame's (image angle, elevation, capture time), for the derivative the
    /// P-D law uses.
    prev: Option<(f64, f64, f64)>,
    last: Option<(f64, f64, f64)>,
    last_action: [f64; 2],
}

/// Why a step was refused.
enum StepError {
    /// An action element outside the space: its index, value and bounds.
    Action(usize, f64, f64, f64),
    /// No flight to step: before a reset or after the end.
    Reset(&'static str),
}

impl TaskSetup {
    fn new(
        three_d: bool,
        model: Option<&Model>,
        scenario_path: Option<std::path::PathBuf>,
        overrides: Vec<String>,
    ) -> PyResult<Self> {
        let (plane_ov, ov3) = if three_d {
            split_window3d_overrides(&overrides)
        } else {
            (overrides.clone(), Vec::new())
        };
        let sc = load_scenario(scenario_path.as_deref(), &plane_ov)
            .map_err(|e| ModelError::new_err(chain("cannot load the scenario", &e)))?;
        let plane = WindowSim::new(&sc).map_err(|e| sim_err("invalid scenario", &e))?;
        let g = &sc.guidance;
        let approach = 0.0f64;
        let (sim3, low, high) = if three_d {
            let params = parse_window3d_params(&ov3)
                .map_err(|e| ModelError::new_err(chain("cannot read the 3-D parameters", &e)))?;
            let m = match model {
                Some(m) => m.clone(),
                None => crate::model::load_model_inner()?,
            };
            let v = Vehicle3d::with_default_lateral(m.vehicle.body, m.vehicle.aero.clone());
            let s3 = Window3dSim::new(&sc, &params, &v)
                .map_err(|e| sim_err("invalid 3-D scenario", &e))?;
            let (lo, hi) = (params.min_duty_pct, params.max_duty_pct);
            (
                Some(s3),
                [approach - g.max_command_deg, lo],
                [approach + g.max_command_deg, hi],
            )
        } else {
            if model.is_some() {
                return Err(bad_arg("model", "is not used by the 2-D window task (its vehicle is the scenario's heading model and Dubins car)"));
            }
            (
                None,
                [approach - g.max_command_deg, 0.0],
                [approach + g.max_command_deg, 0.0],
            )
        };
        let grid = sc.study.montecarlo_grid_m;
        // Launches start in the cells of this grid: its size is refused before they are
        // listed.
        ornithopter::studies::window::scenario_checks::grid_cells(&sc, grid).map_err(|m| {
            bad_arg(
                "overrides",
                format!("study.montecarlo_grid_m = {grid}: expected {m}"),
            )
        })?;
        let cells2 = plane.start_cells(grid);
        let cells3 = sim3
            .as_ref()
            .map(|s| s.position_cells(grid))
            .unwrap_or_default();
        if (three_d && cells3.is_empty()) || cells2.is_empty() {
            return Err(bad_arg(
                "overrides",
                "the scenario has no start cell (study.montecarlo_grid_m, room, view)",
            ));
        }
        Ok(Self {
            plane,
            sim3,
            cells2,
            cells3,
            low,
            high,
        })
    }

    fn action_len(&self) -> usize {
        if self.sim3.is_some() {
            2
        } else {
            1
        }
    }

    fn obs_len(&self) -> usize {
        if self.sim3.is_some() {
            OBS3
        } else {
            OBS2
        }
    }

    /// The first action element outside the space, if any.
    fn refuse(&self, a: &[f64]) -> Result<(), StepError> {
        for (i, &x) in a.iter().enumerate() {
            if !(x.is_finite() && x >= self.low[i] && x <= self.high[i]) {
                return Err(StepError::Action(i, x, self.low[i], self.high[i]));
            }
        }
        Ok(())
    }
}

impl TaskState {
    fn view(&self) -> Option<StationView> {
        match (&self.ep2, &self.ep3) {
            (Some(e), _) => Some(e.view()),
            (_, Some(e)) => Some(e.view()),
            _ => None,
        }
    }

    /// Tracks the last two distinct frames for the observation.
    fn note_frame(&mut self) {
        if let Some(v) = self.view() {
            if let (Some(a), Some(t)) = (v.image_angle_rad, v.capture_time_s) {
                let e = v.elevation_rad.unwrap_or(0.0);
                if self.last.is_none_or(|(_, _, lt)| t > lt) {
                    self.prev = self.last;
                    self.last = Some((a, e, t));
                }
            }
        }
    }

    fn obs(&self, three_d: bool) -> Vec<f32> {
        let v = self.view().unwrap_or(StationView {
            time_s: 0.0,
            image_angle_rad: None,
            elevation_rad: None,
            capture_time_s: None,
            new_frame: false,
        });
        obs_vec(&v, self.prev, self.last_action, three_d)
    }

    fn position_m(&self) -> Vec<f64> {
        match (&self.ep2, &self.ep3) {
            (Some(e), _) => vec![e.state().x_m, e.state().y_m],
            (_, Some(e)) => e.position_m().to_vec(),
            _ => Vec::new(),
        }
    }

    /// Starts a flight: a start cell, heading and launch noise drawn from `seed` as the
    /// Monte Carlo study draws them; pixel noise too unless `noise` is false.
    fn reset(&mut self, t: &TaskSetup, seed: u64, noise: bool) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let st = &t.plane.scenario.study;
        let (h0, h1) = (
            st.heading_min_deg.to_radians(),
            st.heading_max_deg.to_radians(),
        );
        self.prev = None;
        self.last = None;
        if let Some(s3) = &t.sim3 {
            let (x, y, z) = t.cells3[rng.random_range(0..t.cells3.len())];
            let heading = h0 + (h1 - h0) * rng.random::<f64>();
            let nominal = s3.nominal_launch(x, y, z, heading);
            let l = if noise {
                s3.perturb_launch(&nominal, &mut rng)
            } else {
                nominal
            };
            let ns = rng.random::<u64>();
            let ep = Window3dEpisode::new(s3, &l, noise.then_some(ns));
            let (_, inp) = ep.heading_and_input();
            self.last_action = [inp.heading_command_rad.to_degrees(), inp.duty_pct];
            self.ep3 = Some(ep);
        } else {
            let (x, y) = t.cells2[rng.random_range(0..t.cells2.len())];
            let heading = h0 + (h1 - h0) * rng.random::<f64>();
            let nominal = t.plane.nominal_launch(x, y, heading);
            let l = if noise {
                t.plane.perturb_launch(&nominal, &mut rng)
            } else {
                nominal
            };
            let ns = rng.random::<u64>();
            let ep = WindowEpisode::new(&t.plane, &l, noise.then_some(ns));
            self.last_action = [ep.command_rad().to_degrees(), 0.0];
            self.ep2 = Some(ep);
        }
        self.note_frame();
    }

    /// Flies one guidance period with the action `a` (already checked against the
    /// space); returns (reward, terminated, truncated, outcome).
    fn step(&mut self, a: &[f64]) -> Result<(f64, bool, bool, Option<&'static str>), StepError> {
        let reason = if let Some(ep) = self.ep3.as_mut() {
            if ep.outcome().is_some() {
                return Err(StepError::Reset(
                    "step() after the flight ended: call reset()",
                ));
            }
            self.last_action = [a[0], a[1]];
            ep.step(Some((a[0].to_radians(), a[1]))).map(|o| o.reason())
        } else if let Some(ep) = self.ep2.as_mut() {
            if ep.outcome().is_some() {
                return Err(StepError::Reset(
                    "step() after the flight ended: call reset()",
                ));
            }
            self.last_action = [a[0], 0.0];
            ep.step(Some(a[0].to_radians())).map(|o| o.reason())
        } else {
            return Err(StepError::Reset("step() before reset()"));
        };
        self.note_frame();
        let (reward, term, trunc) = match reason {
            None => (0.0, false, false),
            Some("success") => (1.0, true, false),
            Some("timeout") => (0.0, false, true),
            Some(_) => (-1.0, true, false),
        };
        Ok((reward, term, trunc, reason))
    }
}

fn step_error(e: StepError, what: &str) -> PyErr {
    match e {
        StepError::Action(i, x, lo, hi) => {
            let name = if i == 0 {
                "heading_command_deg"
            } else {
                "duty_pct"
            };
            bad_arg(
                what,
                format!("element {i} ({name}) is {x}; expected a finite value in [{lo}, {hi}]"),
            )
        }
        StepError::Reset(m) => pyo3::exceptions::PyRuntimeError::new_err(m),
    }
}

/// The task's constructor arguments, checked.
fn setup_of(
    three_d: Flag,
    model: Option<&Bound<'_, PyAny>>,
    scenario_path: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyAny>>,
) -> PyResult<TaskSetup> {
    let three_d = three_d.get("three_d")?;
    let model = model
        .map(|m| {
            crate::args::instance::<Model>(
                "model",
                m,
                "an ornithopter.Model (from ornithopter.load_model()) or None",
            )
        })
        .transpose()?;
    let model = model.as_ref().map(|m| m.get());
    let scenario_path = crate::args::path("scenario", scenario_path)?;
    let overrides = crate::args::strings("overrides", overrides)?;
    TaskSetup::new(three_d, model, scenario_path, overrides)
}

/// `n` window tasks stepped together (the engine of `WindowEnv`, with one, and of the
/// native vector environments): one call steps every environment, in parallel over the rayon threads with the GIL released;
/// each environment's flight depends only on its own seed and actions, so the results do
/// not depend on the thread count.
#[pyclass(module = "ornithopter._ornithopter")]
pub struct WindowTaskBatch {
    setup: Arc<TaskSetup>,
    states: Vec<TaskState>,
}

/// (observations (n, obs_len), rewards, terminated, truncated, outcome codes).
type BatchStep<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<u8>>,
);

impl WindowTaskBatch {
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let three = self.setup.sim3.is_some();
        let rows: Vec<Vec<f32>> = self.states.iter().map(|s| s.obs(three)).collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }
}

#[pymethods]
impl WindowTaskBatch {
    #[new]
    #[pyo3(signature = (num_envs, three_d=Flag::from(false), model=None, scenario_path=None, overrides=None))]
    fn new(
        num_envs: Count,
        three_d: Flag,
        model: Option<&Bound<'_, PyAny>>,
        scenario_path: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let n = num_envs.get("num_envs")?;
        let max = ornithopter::limits::MAX_BATCH_VEHICLES as u64;
        if !(1..=max).contains(&n) {
            return Err(bad_arg("num_envs", format!("expected 1 to {max}, got {n}")));
        }
        let setup = Arc::new(setup_of(three_d, model, scenario_path, overrides)?);
        Ok(Self {
            setup,
            states: (0..n).map(|_| TaskState::default()).collect(),
        })
    }

    /// Lowest action: [heading_command_deg] (2-D) or [heading_command_deg, duty_pct] (3-D).
    #[getter]
    fn action_low(&self) -> Vec<f64> {
        self.setup.low[..self.setup.action_len()].to_vec()
    }
    /// Highest action.
    #[getter]
    fn action_high(&self) -> Vec<f64> {
        self.setup.high[..self.setup.action_len()].to_vec()
    }
    /// Observation length.
    #[getter]
    fn obs_len(&self) -> usize {
        self.setup.obs_len()
    }
    /// Guidance period (one environment step), s.
    #[getter]
    fn period_s(&self) -> f64 {
        1.0 / self.setup.plane.scenario.guidance.rate_hz
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.states.len()
    }

    /// The outcome names of the codes `step` returns (code k is `outcome_names[k - 1]`).
    #[getter]
    fn outcome_names(&self) -> Vec<&'static str> {
        OUTCOME3D_REASONS.to_vec()
    }

    /// Positions of every environment's vehicle (scenario frame), m: (n, 2) in 2-D, (n, 3)
    /// in 3-D; zeros before the first reset.
    #[getter]
    fn positions_m<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let k = if self.setup.sim3.is_some() { 3 } else { 2 };
        let rows: Vec<Vec<f64>> = self
            .states
            .iter()
            .map(|s| {
                let p = s.position_m();
                if p.is_empty() {
                    vec![0.0; k]
                } else {
                    p
                }
            })
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// Starts the flights of the environments `indices`, environment `indices[j]` from
    /// `seeds[j]` (as `WindowTask.reset`); returns every environment's observation.
    #[pyo3(signature = (indices, seeds, noise=Flag::from(true)))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        indices: Vec<u64>,
        seeds: Vec<u64>,
        noise: Flag,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let noise = noise.get("noise")?;
        if indices.len() != seeds.len() {
            return Err(bad_arg(
                "seeds",
                format!(
                    "expected one seed per index ({}), got {}",
                    indices.len(),
                    seeds.len()
                ),
            ));
        }
        let n = self.states.len() as u64;
        if let Some(&bad) = indices.iter().find(|&&i| i >= n) {
            return Err(bad_arg(
                "indices",
                format!("expected environment indices 0 to {}, got {bad}", n - 1),
            ));
        }
        let mut seed_of: Vec<Option<u64>> = vec![None; self.states.len()];
        for (&i, &seed) in indices.iter().zip(&seeds) {
            if seed_of[i as usize].replace(seed).is_some() {
                return Err(bad_arg("indices", "expected each environment at most once"));
            }
        }
        let setup = &self.setup;
        let states = &mut self.states;
        py.detach(|| {
            states.par_iter_mut().zip(seed_of).for_each(|(s, seed)| {
                if let Some(seed) = seed {
                    s.reset(setup, seed, noise);
                }
            });
        });
        self.observations(py)
    }

    /// Flies one guidance period in every environment with `actions` ((n, action_len),
    /// each row inside the space; the whole call is refused naming the first bad element
    /// before any environment moves); returns (observations, rewards, terminated,
    /// truncated, outcome codes).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<BatchStep<'py>> {
        let k = self.setup.action_len();
        let n = self.states.len();
        let a = f64_array("actions", actions, &[Dim::Is(n), Dim::Is(k)])?;
        for (e, row) in a.chunks(k).enumerate() {
            self.setup
                .refuse(row)
                .map_err(|err| step_error(err, &format!("actions[{e}]")))?;
        }
        if let Some(e) = self
            .states
            .iter()
            .position(|s| s.ep2.is_none() && s.ep3.is_none())
        {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                "environment {e}: step() before reset()"
            )));
        }
        if let Some(e) = self.states.iter().position(|s| {
            s.ep2.as_ref().is_some_and(|x| x.outcome().is_some())
                || s.ep3.as_ref().is_some_and(|x| x.outcome().is_some())
        }) {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                "environment {e}: step() after the flight ended: reset it first"
            )));
        }
        let states = &mut self.states;
        let results: Vec<(f64, bool, bool, u8)> = py.detach(|| {
            states
                .par_iter_mut()
                .zip(a.par_chunks(k))
                .map(|(s, row)| match s.step(row) {
                    Ok((r, term, trunc, reason)) => (r, term, trunc, outcome_code(reason)),
                    // Checked above: every environment has a running flight.
                    Err(_) => (0.0, false, false, 0),
                })
                .collect()
        });
        let obs = self.observations(py)?;
        let reward = PyArray1::from_iter(py, results.iter().map(|r| r.0));
        let term = PyArray1::from_iter(py, results.iter().map(|r| r.1));
        let trunc = PyArray1::from_iter(py, results.iter().map(|r| r.2));
        let code = PyArray1::from_iter(py, results.iter().map(|r| r.3));
        Ok((obs, reward, term, trunc, code))
    }
}
