//! `ornithopter.Batch`: many vehicles stepped in one call that releases the GIL, writing
//! into numpy arrays allocated once; and the altitude-hold task computed in the same pass
//! (the vector environment's observation, reward, termination and truncation).

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use ornithopter::models::sagittal::{BodyParams, SagittalState};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::engine::{BatchEngine, Status};
use crate::model::{bad_arg, check_body, check_positive, indexed_rows, Model};

/// The altitude-hold task's settings (see docs/python.md).
#[derive(Debug, Clone, Copy)]
struct AltitudeHold {
    max_dz_m: f64,
    speed_weight: f64,
    speed_scale_mps: f64,
    max_steps: u32,
}

/// Many sagittal vehicles stepped together; see `Batch` in `__init__.pyi`.
#[pyclass(module = "ornithopter._ornithopter")]
pub struct Batch {
    engine: BatchEngine,
    substeps: u32,
    duty_lo: f64,
    duty_hi: f64,
    task: AltitudeHold,
    /// (n, 6) float64: x_m, z_m, u_mps, w_mps, theta_rad, q_radps.
    state: Py<PyArray2<f64>>,
    /// (n,) uint8: 0 flying, 1 diverged, 2 left the grid (policy error), 3 non-finite.
    status: Py<PyArray1<u8>>,
    /// (n, 6) float32 altitude-hold observation.
    obs: Py<PyArray2<f32>>,
    /// (n,) float32 altitude-hold reward of the last step.
    reward: Py<PyArray1<f32>>,
    /// (n,) bool.
    terminated: Py<PyArray1<bool>>,
    /// (n,) bool.
    truncated: Py<PyArray1<bool>>,
    /// (n,) float64, m: altitude set-points (writable).
    target_z_m: Py<PyArray1<f64>>,
    /// (n,) float64, m/s: airspeed set-points (writable).
    target_airspeed_mps: Py<PyArray1<f64>>,
    /// (n,) uint32: control steps since each vehicle's reset.
    elapsed_steps: Py<PyArray1<u32>>,
}

/// The altitude-hold observation of one state.
#[inline]
fn observe(s: &[f64; 6], tz: f64, tv: f64) -> [f64; 6] {
    let st = SagittalState::from_array(s);
    let v = st.airspeed_mps();
    [
        s[1] - tz,
        v * st.flight_path_rad().sin(),
        v - tv,
        st.aoa_rad(),
        s[4],
        s[5],
    ]
}

fn check_duties(d: &[f64], lo: f64, hi: f64) -> PyResult<()> {
    for (i, &v) in d.iter().enumerate() {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(bad_arg(
                "duty_pct",
                format!("element {i} is {v}; every duty must be a finite number in the model's duty grid, {lo} to {hi} %"),
            ));
        }
    }
    Ok(())
}

impl Batch {
    /// Recomputes the outputs of vehicle `i` (after a step or a reset).
    #[allow(clippy::too_many_arguments)]
    fn write_outputs(
        engine: &BatchEngine,
        task: &AltitudeHold,
        i: usize,
        stepped: bool,
        state: &mut [f64],
        status: &mut [u8],
        obs: &mut [f32],
        reward: &mut [f32],
        terminated: &mut [bool],
        truncated: &mut [bool],
        tz: &[f64],
        tv: &[f64],
        elapsed: &mut [u32],
    ) {
        let s = engine.state(i);
        state[6 * i..6 * i + 6].copy_from_slice(&s);
        let st = engine.status(i);
        status[i] = st as u8;
        let o = observe(&s, tz[i], tv[i]);
        for k in 0..6 {
            obs[6 * i + k] = o[k] as f32;
        }
        if stepped {
            elapsed[i] = elapsed[i].saturating_add(1);
        } else {
            elapsed[i] = 0;
        }
        let dz = o[0] / task.max_dz_m;
        let dv = (o[2] / task.speed_scale_mps).powi(2).min(1.0);
        let bad = st != Status::Ok || !o.iter().all(|v| v.is_finite());
        terminated[i] = stepped && (bad || o[0].abs() > task.max_dz_m);
        truncated[i] = stepped && !terminated[i] && elapsed[i] >= task.max_steps;
        reward[i] = if stepped {
            if bad {
                0.0
            } else {
                (1.0 - dz * dz - task.speed_weight * dv) as f32
            }
        } else {
            0.0
        };
    }
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (model, num_envs, *, step_s=0.001, substeps=10, max_dz_m=1.0,
        speed_weight=0.25, speed_scale_mps=0.5, max_steps=1000))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &Model,
        num_envs: usize,
        step_s: f64,
        substeps: u32,
        max_dz_m: f64,
        speed_weight: f64,
        speed_scale_mps: f64,
        max_steps: u32,
    ) -> PyResult<Self> {
        if !(1..=1 << 20).contains(&num_envs) {
            return Err(bad_arg(
                "num_envs",
                format!(
                    "must be 1 to {} (the arrays it allocates grow with it), got {num_envs}",
                    1 << 20
                ),
            ));
        }
        check_positive("step_s", step_s, "s")?;
        if step_s > 0.1 {
            return Err(bad_arg(
                "step_s",
                format!("must be at most 0.1 s for RK4 on this body, got {step_s}"),
            ));
        }
        if !(1..=10_000).contains(&substeps) {
            return Err(bad_arg(
                "substeps",
                format!("must be 1 to 10000, got {substeps}"),
            ));
        }
        check_positive("max_dz_m", max_dz_m, "m")?;
        check_positive("speed_scale_mps", speed_scale_mps, "m/s")?;
        if !(speed_weight.is_finite() && speed_weight >= 0.0) {
            return Err(bad_arg(
                "speed_weight",
                format!("must be a finite number >= 0, got {speed_weight}"),
            ));
        }
        if max_steps == 0 {
            return Err(bad_arg("max_steps", "must be at least 1"));
        }
        let (duty_lo, duty_hi) = model.duty_range_pct();
        let n = num_envs;
        Ok(Self {
            engine: BatchEngine::new(&model.vehicle, n, step_s)
                .map_err(pyo3::exceptions::PyValueError::new_err)?,
            substeps,
            duty_lo,
            duty_hi,
            task: AltitudeHold {
                max_dz_m,
                speed_weight,
                speed_scale_mps,
                max_steps,
            },
            state: PyArray2::zeros(py, [n, 6], false).unbind(),
            status: PyArray1::zeros(py, n, false).unbind(),
            obs: PyArray2::zeros(py, [n, 6], false).unbind(),
            reward: PyArray1::zeros(py, n, false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            target_z_m: PyArray1::zeros(py, n, false).unbind(),
            target_airspeed_mps: PyArray1::zeros(py, n, false).unbind(),
            elapsed_steps: PyArray1::zeros(py, n, false).unbind(),
        })
    }

    /// Number of vehicles.
    #[getter]
    fn num_envs(&self) -> usize {
        self.engine.len()
    }
    /// Integration step, s.
    #[getter]
    fn step_s(&self) -> f64 {
        self.engine.step_s()
    }
    /// RK4 steps per `step` call.
    #[getter]
    fn substeps(&self) -> u32 {
        self.substeps
    }
    /// Control period, s (`step_s * substeps`).
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.engine.step_s() * self.substeps as f64
    }
    /// (lowest, highest) duty `step` accepts, percent.
    #[getter]
    fn duty_range_pct(&self) -> (f64, f64) {
        (self.duty_lo, self.duty_hi)
    }
    /// Table look-ups that left the model grid since construction (all vehicles).
    #[getter]
    fn out_of_grid_lookups(&self) -> u64 {
        self.engine.out_of_grid_lookups()
    }
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.state.bind(py).clone()
    }
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        self.status.bind(py).clone()
    }
    #[getter]
    fn obs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        self.obs.bind(py).clone()
    }
    #[getter]
    fn reward<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.reward.bind(py).clone()
    }
    #[getter]
    fn terminated<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.terminated.bind(py).clone()
    }
    #[getter]
    fn truncated<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.truncated.bind(py).clone()
    }
    #[getter]
    fn target_z_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.target_z_m.bind(py).clone()
    }
    #[getter]
    fn target_airspeed_mps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.target_airspeed_mps.bind(py).clone()
    }
    #[getter]
    fn elapsed_steps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.elapsed_steps.bind(py).clone()
    }

    /// Sets the states of vehicles `index` (k,) int64 to `states` (k, 6) float64
    /// [x_m, z_m, u_mps, w_mps, theta_rad, q_radps], marks them flying, zeroes their
    /// elapsed steps and recomputes their observation.
    fn set_states(
        &mut self,
        py: Python<'_>,
        index: PyReadonlyArray1<'_, i64>,
        states: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        let (idx, st) = indexed_rows(&index, &states, 6, self.engine.len())?;
        for k in 0..idx.len() {
            let row = &st[6 * k..6 * k + 6];
            if !row.iter().all(|v| v.is_finite()) {
                return Err(bad_arg(
                    "states",
                    format!("row {k} has a non-finite value: {row:?}"),
                ));
            }
        }
        self.with_outputs(py, |e, task, out| {
            for (k, &i) in idx.iter().enumerate() {
                e.set_state(i, std::array::from_fn(|j| st[6 * k + j]));
                out.write(e, task, i, false);
            }
        })
    }

    /// Sets the body parameters of vehicles `index`: mass_kg (kg), iyy_kgm2 (kg m^2),
    /// pitch_damping_per_s (1/s), each (k,) float64 (domain randomisation).
    fn set_bodies(
        &mut self,
        index: PyReadonlyArray1<'_, i64>,
        mass_kg: PyReadonlyArray1<'_, f64>,
        iyy_kgm2: PyReadonlyArray1<'_, f64>,
        pitch_damping_per_s: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        let idx = index
            .as_slice()
            .map_err(|_| bad_arg("index", "must be a contiguous int64 array"))?;
        let n = self.engine.len();
        let get = |name: &str, a: &PyReadonlyArray1<'_, f64>| -> PyResult<Vec<f64>> {
            let s = a
                .as_slice()
                .map_err(|_| bad_arg(name, "must be a contiguous float64 array"))?;
            if s.len() != idx.len() {
                return Err(bad_arg(
                    name,
                    format!(
                        "expected length {} (one per index), got {}",
                        idx.len(),
                        s.len()
                    ),
                ));
            }
            Ok(s.to_vec())
        };
        let (m, iy, c) = (
            get("mass_kg", &mass_kg)?,
            get("iyy_kgm2", &iyy_kgm2)?,
            get("pitch_damping_per_s", &pitch_damping_per_s)?,
        );
        let mut bodies = Vec::with_capacity(idx.len());
        for (k, &i) in idx.iter().enumerate() {
            if i < 0 || i as usize >= n {
                return Err(bad_arg(
                    "index",
                    format!("element {k} is {i}; indices must be 0 to {}", n - 1),
                ));
            }
            let b = BodyParams {
                mass_kg: m[k],
                iyy_kgm2: iy[k],
                pitch_damping_per_s: c[k],
                gravity_mps2: self.engine.body(i as usize).gravity_mps2,
            };
            check_body(&b).map_err(|e| PyValueError::new_err(format!("element {k}: {e}")))?;
            bodies.push((i as usize, b));
        }
        for (i, b) in bodies {
            self.engine.set_body(i, b);
        }
        Ok(())
    }

    /// Advances every vehicle by one control period (`substeps` RK4 steps at `step_s`)
    /// at duty `duty_pct` (n,) float64, percent, with the GIL released for the whole
    /// batch; writes `state`, `status`, `obs`, `reward`, `terminated`, `truncated` and
    /// `elapsed_steps` in place. Vehicles not flying (`status != 0`) stay frozen.
    fn step(&mut self, py: Python<'_>, duty_pct: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let d = duty_pct
            .as_slice()
            .map_err(|_| bad_arg("duty_pct", "must be a contiguous float64 array"))?;
        if d.len() != self.engine.len() {
            return Err(bad_arg(
                "duty_pct",
                format!(
                    "expected shape ({},), got ({},)",
                    self.engine.len(),
                    d.len()
                ),
            ));
        }
        check_duties(d, self.duty_lo, self.duty_hi)?;
        let substeps = self.substeps;
        self.with_outputs(py, |e, task, out| {
            e.step(d, substeps);
            for i in 0..e.len() {
                out.write(e, task, i, true);
            }
        })
    }
}

/// The output arrays borrowed mutably for one pass.
struct Outputs<'a> {
    state: &'a mut [f64],
    status: &'a mut [u8],
    obs: &'a mut [f32],
    reward: &'a mut [f32],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
    tz: &'a [f64],
    tv: &'a [f64],
    elapsed: &'a mut [u32],
}

impl Outputs<'_> {
    #[inline]
    fn write(&mut self, e: &BatchEngine, task: &AltitudeHold, i: usize, stepped: bool) {
        Batch::write_outputs(
            e,
            task,
            i,
            stepped,
            self.state,
            self.status,
            self.obs,
            self.reward,
            self.terminated,
            self.truncated,
            self.tz,
            self.tv,
            self.elapsed,
        );
    }
}

impl Batch {
    /// Borrows every output array, then runs `f` with the GIL released.
    fn with_outputs<F>(&mut self, py: Python<'_>, f: F) -> PyResult<()>
    where
        F: FnOnce(&mut BatchEngine, &AltitudeHold, &mut Outputs<'_>) + Send,
    {
        let n = self.engine.len();
        let err = |name: &str| {
            bad_arg(name, format!("the batch's array was replaced or made non-contiguous; keep the (n={n}) arrays as allocated"))
        };
        let mut state = self
            .state
            .bind(py)
            .try_readwrite()
            .map_err(|_| err("state"))?;
        let mut status = self
            .status
            .bind(py)
            .try_readwrite()
            .map_err(|_| err("status"))?;
        let mut obs = self.obs.bind(py).try_readwrite().map_err(|_| err("obs"))?;
        let mut reward = self
            .reward
            .bind(py)
            .try_readwrite()
            .map_err(|_| err("reward"))?;
        let mut term = self
            .terminated
            .bind(py)
            .try_readwrite()
            .map_err(|_| err("terminated"))?;
        let mut trunc = self
            .truncated
            .bind(py)
            .try_readwrite()
            .map_err(|_| err("truncated"))?;
        let tz = self
            .target_z_m
            .bind(py)
            .try_readonly()
            .map_err(|_| err("target_z_m"))?;
        let tv = self
            .target_airspeed_mps
            .bind(py)
            .try_readonly()
            .map_err(|_| err("target_airspeed_mps"))?;
        let mut el = self
            .elapsed_steps
            .bind(py)
            .try_readwrite()
            .map_err(|_| err("elapsed_steps"))?;
        let mut out = Outputs {
            state: state.as_slice_mut().map_err(|_| err("state"))?,
            status: status.as_slice_mut().map_err(|_| err("status"))?,
            obs: obs.as_slice_mut().map_err(|_| err("obs"))?,
            reward: reward.as_slice_mut().map_err(|_| err("reward"))?,
            terminated: term.as_slice_mut().map_err(|_| err("terminated"))?,
            truncated: trunc.as_slice_mut().map_err(|_| err("truncated"))?,
            tz: tz.as_slice().map_err(|_| err("target_z_m"))?,
            tv: tv.as_slice().map_err(|_| err("target_airspeed_mps"))?,
            elapsed: el.as_slice_mut().map_err(|_| err("elapsed_steps"))?,
        };
        let engine = &mut self.engine;
        let task = &self.task;
        py.detach(|| f(engine, task, &mut out));
        Ok(())
    }
}
