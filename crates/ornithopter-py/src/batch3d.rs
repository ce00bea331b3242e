//! `ornithopter.Batch3d`: many 3-D vehicles stepped together on the library's SIMD batch
//! engine ([`Batch3d`], docs/batch.md), with numpy arrays in and out and the GIL released
//! while it steps. No task of its own: it is the engine a Monte Carlo study or a vector
//! environment over the 3-D body is written on.

use numpy::ToPyArray;
use numpy::{PyArray1, PyArray2, PyUntypedArray, PyUntypedArrayMethods};
use ornithopter::limits::{MAX_BATCH_VEHICLES, MAX_BATCH_VEHICLE_STEPS};
use ornithopter::models::body3d::{Input3d, State3d, Vehicle3d};
use ornithopter::models::sagittal::SagittalState;
use ornithopter::sim::batch::{Batch3d as Engine, Batch3dConfig, Batch3dVehicle, BatchMath};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::args::{f64_array, index_array, instance, real, Count, Dim, Real, Text};
use crate::engine::Status;
use crate::model::{bad_arg, check_positive, sim_err, Model};

/// The state columns of `Batch3d.state`, in the library's `State3d` order.
pub const STATE3D_COLUMNS: [&str; 13] = [
    "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz", "u_mps", "v_mps", "w_mps", "p_radps", "q_radps",
    "r_radps",
];

/// Many 3-D vehicles stepped together; see `Batch3d` in `__init__.pyi`.
#[pyclass(module = "ornithopter._ornithopter")]
pub struct Batch3d {
    engine: Engine,
    /// Simulated time since construction, s (the event times of frozen vehicles count
    /// from it).
    t_s: f64,
}

/// `value` as one float per vehicle: a number for every vehicle or an (n,) array of
/// real numbers; left out (`None`), vehicle `i`'s is `keep(i)`.
fn per_vehicle(
    name: &str,
    value: Option<&Bound<'_, PyAny>>,
    n: usize,
    keep: impl Fn(usize) -> f64,
) -> PyResult<Vec<f64>> {
    let Some(value) = value else {
        return Ok((0..n).map(keep).collect());
    };
    let is_array = value.cast::<PyUntypedArray>().is_ok_and(|a| a.ndim() > 0)
        || value.is_instance_of::<pyo3::types::PyList>()
        || value.is_instance_of::<pyo3::types::PyTuple>();
    let read = if is_array {
        f64_array(name, value, &[Dim::Is(n)])
    } else {
        real(name, value).map(|x| vec![x; n])
    };
    read.map_err(|e| {
        let py = value.py();
        if e.is_instance_of::<pyo3::exceptions::PyTypeError>(py) {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "{} (give a number for every vehicle or an array of one per vehicle)",
                e.value(py)
            ))
        } else {
            e
        }
    })
}

/// One held input per vehicle from the three arguments; an argument left out takes
/// `keep(i)`'s component for vehicle `i`.
fn inputs(
    n: usize,
    duty_pct: &Bound<'_, PyAny>,
    heading_command_rad: Option<&Bound<'_, PyAny>>,
    elevator_rad: Option<&Bound<'_, PyAny>>,
    keep: impl Fn(usize) -> Input3d,
) -> PyResult<Vec<Input3d>> {
    let d = per_vehicle("duty_pct", Some(duty_pct), n, |i| keep(i).duty_pct)?;
    let h = per_vehicle("heading_command_rad", heading_command_rad, n, |i| {
        keep(i).heading_command_rad
    })?;
    let e = per_vehicle("elevator_rad", elevator_rad, n, |i| keep(i).elevator_rad)?;
    Ok((0..n)
        .map(|i| Input3d {
            duty_pct: d[i],
            heading_command_rad: h[i],
            elevator_rad: e[i],
        })
        .collect())
}

fn parse_math(math: &str) -> PyResult<BatchMath> {
    Ok(match math {
        "auto" => BatchMath::Auto,
        "avx512" => BatchMath::Avx512,
        "avx2_fma" => BatchMath::Avx2Fma,
        "baseline" => BatchMath::Baseline,
        "exact" => BatchMath::Exact,
        other => {
            return Err(bad_arg(
                "math",
                format!("must be one of auto, avx512, avx2_fma, baseline, exact; got {other:?}"),
            ))
        }
    })
}

#[pymethods]
impl Batch3d {
    #[new]
    #[pyo3(signature = (model, num_vehicles, *, duty_pct, heading_command_rad=None,
        elevator_rad=None, step_s=Real::from(0.001), math=Text::from("auto".to_string()),
        threads=Count::from(1)))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &Bound<'_, PyAny>,
        num_vehicles: Count,
        duty_pct: &Bound<'_, PyAny>,
        heading_command_rad: Option<&Bound<'_, PyAny>>,
        elevator_rad: Option<&Bound<'_, PyAny>>,
        step_s: Real,
        math: Text,
        threads: Count,
    ) -> PyResult<Self> {
        let model = instance::<Model>(
            "model",
            model,
            "an ornithopter.Model (from ornithopter.load_model())",
        )?;
        let model = model.get();
        let num_vehicles = num_vehicles.get("num_vehicles")?;
        if !(1..=MAX_BATCH_VEHICLES as u64).contains(&num_vehicles) {
            return Err(bad_arg(
                "num_vehicles",
                format!("must be 1 to {MAX_BATCH_VEHICLES} (limits::MAX_BATCH_VEHICLES), got {num_vehicles}"),
            ));
        }
        let num_vehicles = num_vehicles as usize;
        let step_s = step_s.get("step_s")?;
        check_positive("step_s", step_s, "s")?;
        let threads = threads.get("threads")?;
        let threads = ornithopter::request::threads(
            "threads",
            Some(usize::try_from(threads).unwrap_or(usize::MAX)),
        )
        .map_err(|e| bad_arg(&e.field, e.message))?;
        let cfg = Batch3dConfig {
            step_s,
            threads,
            math: parse_math(&math.get("math")?)?,
            ..Batch3dConfig::default()
        };
        let vehicle =
            Vehicle3d::with_default_lateral(model.vehicle.body, model.vehicle.aero.clone());
        // `simulate3d`'s default start: 0.85 m/s level at 40 degrees pitch, wings
        // level, heading 0, at the origin.
        let start = State3d::from_sagittal(&SagittalState::report_initial());
        let vehicles: Vec<Batch3dVehicle> = inputs(
            num_vehicles,
            duty_pct,
            heading_command_rad,
            elevator_rad,
            |_| Input3d::default(),
        )?
        .into_iter()
        .map(|input| Batch3dVehicle::new(0, input, start))
        .collect();
        let engine = Engine::new(std::slice::from_ref(&vehicle), &vehicles, &cfg)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { engine, t_s: 0.0 })
    }

    /// Number of vehicles.
    #[getter]
    fn num_vehicles(&self) -> usize {
        self.engine.len()
    }
    /// RK4 step, s.
    #[getter]
    fn step_s(&self) -> f64 {
        self.engine.step_s()
    }
    /// Simulated time since construction, s.
    #[getter]
    fn t_s(&self) -> f64 {
        self.t_s
    }
    /// The arithmetic that runs: avx512, avx2_fma, baseline or exact.
    #[getter]
    fn path(&self) -> &'static str {
        self.engine.path()
    }
    /// (n, 13) float64, a new array each time: the columns of `STATE3D_COLUMNS`.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let n = self.engine.len();
        let mut flat = Vec::with_capacity(13 * n);
        for i in 0..n {
            flat.extend_from_slice(&self.engine.state(i));
        }
        numpy::ndarray::Array2::from_shape_vec((n, 13), flat)
            .expect("13 columns a vehicle")
            .to_pyarray(py)
    }
    /// (n,) uint8: 0 flying, 1 diverged, 2 left a grid axis whose policy is error, 3
    /// non-finite.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        let s: Vec<u8> = (0..self.engine.len())
            .map(|i| Status::from(self.engine.status(i)) as u8)
            .collect();
        PyArray1::from_vec(py, s)
    }
    /// (n,) float64: when each vehicle stopped (s since construction), NaN while flying.
    #[getter]
    fn event_t_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s: Vec<f64> = (0..self.engine.len())
            .map(|i| self.engine.status(i).event_t_s().unwrap_or(f64::NAN))
            .collect();
        PyArray1::from_vec(py, s)
    }
    /// (n,) float64: the heading loop's unwrapped heading, rad.
    #[getter]
    fn heading_ref_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s: Vec<f64> = (0..self.engine.len())
            .map(|i| self.engine.heading_ref_rad(i))
            .collect();
        PyArray1::from_vec(py, s)
    }
    /// (n,) uint64: table look-ups outside the grid since each vehicle's start.
    #[getter]
    fn out_of_grid_lookups<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_slice(py, self.engine.out_of_grid_lookups())
    }

    /// Sets every vehicle's held inputs: duty (percent, saturated to the model's duty
    /// grid as `simulate3d` does), heading command (rad) and elevator (rad, within +-90
    /// degrees); each a number for all vehicles or an (n,) float64 array. Checked whole
    /// before any vehicle changes.
    #[pyo3(signature = (duty_pct, heading_command_rad=None, elevator_rad=None))]
    fn set_inputs(
        &mut self,
        duty_pct: &Bound<'_, PyAny>,
        heading_command_rad: Option<&Bound<'_, PyAny>>,
        elevator_rad: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        // An input left out keeps each vehicle's current one.
        let engine = &self.engine;
        let inputs = inputs(
            engine.len(),
            duty_pct,
            heading_command_rad,
            elevator_rad,
            |i| engine.input(i),
        )?;
        // Every input is checked before the first is applied: all or none.
        for (i, inp) in inputs.iter().enumerate() {
            Engine::check_vehicle_input(i, inp)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
        }
        for (i, inp) in inputs.into_iter().enumerate() {
            self.engine
                .set_input(i, inp)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
        }
        Ok(())
    }

    /// Puts vehicles `index` (k,) int64 at `states` (k, 13) float64 (the columns of
    /// `STATE3D_COLUMNS`; the quaternion a unit one within 1e-9) and flies them again
    /// (a reset): status, event time, out-of-grid count and heading memory start over.
    /// Checked whole before any vehicle changes.
    fn set_states(&mut self, index: &Bound<'_, PyAny>, states: &Bound<'_, PyAny>) -> PyResult<()> {
        let idx = index_array("index", index, self.engine.len(), "vehicles")?;
        let st = f64_array("states", states, &[Dim::Is(idx.len()), Dim::Is(13)])?;
        let mut rows = Vec::with_capacity(idx.len());
        for (k, &i) in idx.iter().enumerate() {
            let x: [f64; 13] = std::array::from_fn(|j| st[13 * k + j]);
            let s = State3d::from_array(&x);
            Engine::check_reset_state(i, &s)
                .map_err(|e| bad_arg("states", format!("row {k}: {e}")))?;
            rows.push((i, s));
        }
        for (i, s) in rows {
            self.engine
                .reset_vehicle(i, s)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
        }
        Ok(())
    }

    /// Advances every flying vehicle by `steps` RK4 steps at its held inputs, with the
    /// GIL released. At most `limits::MAX_BATCH_VEHICLE_STEPS` vehicle-steps a call.
    #[pyo3(signature = (steps=Count::from(1)))]
    fn step(&mut self, py: Python<'_>, steps: Count) -> PyResult<()> {
        let steps = steps.get("steps")?;
        let work = steps as f64 * self.engine.len() as f64;
        if steps == 0 || work > MAX_BATCH_VEHICLE_STEPS {
            return Err(bad_arg(
                "steps",
                format!(
                    "must be at least 1 and at most {MAX_BATCH_VEHICLE_STEPS:e} vehicle-steps a call \
                     (limits::MAX_BATCH_VEHICLE_STEPS), got {steps} steps of {} vehicles",
                    self.engine.len()
                ),
            ));
        }
        let t0 = self.t_s;
        let engine = &mut self.engine;
        py.detach(|| engine.step(steps, t0))
            .map_err(|e| sim_err("batch step failed", &e))?;
        self.t_s = t0 + steps as f64 * self.engine.step_s();
        Ok(())
    }
}
