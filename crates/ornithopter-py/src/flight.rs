//! `simulate`, `trim` and `linearize`.

use numpy::{PyArray1, PyArray2};
use ornithopter::analysis::linear::LinearModel;
use ornithopter::analysis::trim::{solve_trim, TrimPoint};
use ornithopter::control::{ConstantDuty, ControlError, Controller};
use ornithopter::models::sagittal::SagittalState;
use ornithopter::sim::request::{DutyControl, IntegratorChoice, SimulateRequest};
use ornithopter::sim::{simulate as lib_simulate, Sample, SimConfig, SimOutcome, Termination};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::args::{Count, Real, Text};
use crate::model::{bad_arg, check_positive, sim_err, Model};

/// A Python callable flying the vehicle: `controller(t_s, state) -> duty_pct`.
struct PyController<'py> {
    f: Bound<'py, PyAny>,
    err: Option<PyErr>,
    calls: u64,
}

impl Controller for PyController<'_> {
    fn duty_pct(&mut self, t_s: f64, s: &SagittalState) -> Result<f64, ControlError> {
        self.calls += 1;
        let fail = |reason: String| ControlError::Failed { t_s, reason };
        let args = (
            t_s,
            (s.x_m, s.z_m, s.u_mps, s.w_mps, s.theta_rad, s.q_radps),
        );
        let ret = self
            .f
            .call1(args)
            .and_then(|r| crate::args::real("controller's return value", &r));
        match ret {
            Ok(v) => Ok(v),
            Err(e) => {
                let msg = e.to_string();
                self.err = Some(e);
                Err(fail(format!("the Python controller raised {msg}")))
            }
        }
    }
}

fn row_columns(out: &SimOutcome) -> [Vec<f64>; 14] {
    let n = out.samples.len();
    let mut c: [Vec<f64>; 14] = std::array::from_fn(|_| Vec::with_capacity(n));
    for p in &out.samples {
        for (col, x) in c.iter_mut().zip(p.values()) {
            col.push(x);
        }
    }
    c
}

/// `schedule`: a sequence of (t_s, duty_pct) pairs of real numbers.
fn schedule_pairs(s: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64)>> {
    let bad = |what: String| {
        PyTypeError::new_err(format!(
            "schedule: expected a sequence of (t_s, duty_pct) pairs, {what}"
        ))
    };
    if s.is_instance_of::<pyo3::types::PyString>() {
        return Err(bad(format!("got {}", crate::args::describe(s))));
    }
    let mut out = Vec::new();
    for (k, item) in s
        .try_iter()
        .map_err(|_| bad(format!("got {}", crate::args::describe(s))))?
        .enumerate()
    {
        let item = item?;
        let pair: Vec<Bound<'_, PyAny>> = if item.is_instance_of::<pyo3::types::PyString>() {
            Vec::new()
        } else {
            match item.try_iter() {
                Ok(it) => it.collect::<PyResult<_>>()?,
                Err(_) => Vec::new(),
            }
        };
        if pair.len() != 2 {
            return Err(bad(format!(
                "element {k} is {}",
                crate::args::describe(&item)
            )));
        }
        out.push((
            crate::args::real(&format!("schedule[{k}] t_s"), &pair[0])?,
            crate::args::real(&format!("schedule[{k}] duty_pct"), &pair[1])?,
        ));
    }
    Ok(out)
}

fn d2() -> ornithopter::sim::request::SimulateRequest {
    ornithopter::sim::request::SimulateRequest::default()
}

/// Flies one sagittal flight; see `simulate` in `__init__.pyi`.
#[pyfunction]
// Defaults are the library request's (`d2()`), so Python states none of its own.
#[pyo3(signature = (model, *, duty_pct=None, duration_s=Real::from(d2().duration_s),
    x_m=Real::from(d2().x_m), z_m=Real::from(d2().z_m), vx_mps=Real::from(d2().vx_mps),
    vz_mps=Real::from(d2().vz_mps), pitch_deg=Real::from(d2().pitch_deg),
    q_dps=Real::from(d2().q_dps), controller=None, schedule=None, target_z_m=None,
    kp_pct_per_m=None, ki_pct_per_m_s=None, kd_pct_per_mps=None, control_period_s=None,
    integrator=Text::from("rk4".to_string()), step_s=None,
    record_every_s=Real::from(ornithopter::sim::request::DEFAULT_RECORD_EVERY_S),
    ground_z_m=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    model: &Model,
    duty_pct: Option<Real>,
    duration_s: Real,
    x_m: Real,
    z_m: Real,
    vx_mps: Real,
    vz_mps: Real,
    pitch_deg: Real,
    q_dps: Real,
    controller: Option<Bound<'py, PyAny>>,
    schedule: Option<Bound<'py, PyAny>>,
    target_z_m: Option<Real>,
    kp_pct_per_m: Option<Real>,
    ki_pct_per_m_s: Option<Real>,
    kd_pct_per_mps: Option<Real>,
    control_period_s: Option<Real>,
    integrator: Text,
    step_s: Option<Real>,
    record_every_s: Real,
    ground_z_m: Option<Real>,
) -> PyResult<Bound<'py, PyDict>> {
    let schedule = schedule.map(|s| schedule_pairs(&s)).transpose()?;
    let controller = match controller {
        Some(c) => c,
        None => pyo3::types::PyString::new(py, "constant").into_any(),
    };
    let kind = if controller.is_callable() {
        DutyControl::Custom
    } else {
        let name = controller.extract::<String>().map_err(|_| {
            PyTypeError::new_err(format!(
                "controller: expected 'constant', 'schedule', 'pid' or a callable (t_s, state) -> duty_pct, got {}",
                crate::args::describe(&controller)
            ))
        })?;
        match name.as_str() {
            "constant" => DutyControl::Constant,
            "schedule" => DutyControl::Schedule,
            "pid" => DutyControl::Pid,
            _ => {
                return Err(bad_arg(
                    "controller",
                    format!("expected 'constant', 'schedule', 'pid' or a callable, got {name:?}"),
                ))
            }
        }
    };
    let integrator = match integrator.get("integrator")?.as_str() {
        "rk4" => IntegratorChoice::Rk4,
        "dopri" => IntegratorChoice::Dopri,
        other => {
            return Err(bad_arg(
                "integrator",
                format!("expected 'rk4' or 'dopri', got {other:?}"),
            ))
        }
    };
    let request = SimulateRequest {
        duty_pct: Real::opt(&duty_pct, "duty_pct")?,
        controller: kind,
        schedule,
        target_z_m: Real::opt(&target_z_m, "target_z_m")?,
        kp_pct_per_m: Real::opt(&kp_pct_per_m, "kp_pct_per_m")?,
        ki_pct_per_m_s: Real::opt(&ki_pct_per_m_s, "ki_pct_per_m_s")?,
        kd_pct_per_mps: Real::opt(&kd_pct_per_mps, "kd_pct_per_mps")?,
        control_period_s: Real::opt(&control_period_s, "control_period_s")?,
        duration_s: duration_s.get("duration_s")?,
        x_m: x_m.get("x_m")?,
        z_m: z_m.get("z_m")?,
        vx_mps: vx_mps.get("vx_mps")?,
        vz_mps: vz_mps.get("vz_mps")?,
        pitch_deg: pitch_deg.get("pitch_deg")?,
        q_dps: q_dps.get("q_dps")?,
        integrator,
        step_s: Real::opt(&step_s, "step_s")?,
        record_every_s: Some(record_every_s.get("record_every_s")?),
        ground_z_m: Real::opt(&ground_z_m, "ground_z_m")?,
    };
    let flight = request
        .check(&model.vehicle)
        .map_err(|e| bad_arg(&e.field, e.render_message(&|f| f.to_string())))?;
    let (out, calls) = match flight.controller() {
        Some(mut c) => (
            py.detach(|| flight.run(c.as_mut()))
                .map_err(|e| sim_err("simulation failed", &e))?,
            0,
        ),
        None => {
            let mut c = PyController {
                f: controller,
                err: None,
                calls: 0,
            };
            let r = flight.run(&mut c);
            if let Some(e) = c.err.take() {
                return Err(e);
            }
            (r.map_err(|e| sim_err("simulation failed", &e))?, c.calls)
        }
    };
    flight_dict(py, &out, calls)
}

fn flight_dict<'py>(py: Python<'py>, out: &SimOutcome, calls: u64) -> PyResult<Bound<'py, PyDict>> {
    let cols = row_columns(out);
    let columns = PyDict::new(py);
    for (column, c) in Sample::COLUMNS.iter().zip(cols) {
        columns.set_item(column.name, PyArray1::from_vec(py, c))?;
    }
    let meta = PyDict::new(py);
    match out.termination {
        Termination::Completed => {
            meta.set_item("termination", "completed")?;
            meta.set_item("ground_contact_t_s", py.None())?;
        }
        Termination::GroundContact { t_s } => {
            meta.set_item("termination", "ground_contact")?;
            meta.set_item("ground_contact_t_s", t_s)?;
        }
    }
    let g = out.out_of_grid;
    meta.set_item("out_of_grid_lookups", g.total())?;
    let d = out.duty_saturation;
    meta.set_item("control_steps", d.control_steps)?;
    meta.set_item("duty_below_limit_steps", d.below_steps)?;
    meta.set_item("duty_above_limit_steps", d.above_steps)?;
    meta.set_item("controller_calls", calls)?;
    let r = PyDict::new(py);
    r.set_item("columns", columns)?;
    r.set_item("meta", meta)?;
    Ok(r)
}

fn trim_dict<'py>(py: Python<'py>, t: &TrimPoint) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("duty_pct", t.duty_pct)?;
    d.set_item("airspeed_mps", t.airspeed_mps)?;
    d.set_item("aoa_deg", t.aoa_rad.to_degrees())?;
    d.set_item("pitch_deg", t.pitch_rad.to_degrees())?;
    d.set_item("flight_path_deg", t.flight_path_rad.to_degrees())?;
    d.set_item("u_mps", t.u_mps)?;
    d.set_item("w_mps", t.w_mps)?;
    d.set_item("thrust_n", t.forces.thrust_n)?;
    d.set_item("lift_n", t.forces.lift_n)?;
    d.set_item("moment_nmm", t.forces.moment_nm * 1e3)?;
    d.set_item("residual", t.residual)?;
    d.set_item("passively_stable", t.passively_stable)?;
    let modes: Vec<Bound<'py, PyDict>> = t
        .modes
        .iter()
        .map(|m| {
            let md = PyDict::new(py);
            md.set_item("re_per_s", m.re_per_s)?;
            md.set_item("im_radps", m.im_radps)?;
            md.set_item("damping_ratio", m.damping_ratio)?;
            md.set_item("period_s", m.period_s)?;
            Ok(md)
        })
        .collect::<PyResult<_>>()?;
    d.set_item("modes", modes)?;
    Ok(d)
}

fn solve(py: Python<'_>, model: &Model, duty_pct: f64) -> PyResult<TrimPoint> {
    model.check_duty("duty_pct", duty_pct)?;
    let v = &model.vehicle;
    py.detach(|| solve_trim(v, duty_pct))
        .map_err(|e| sim_err("trim failed", &e))
}

/// Equilibrium at a duty cycle; see `trim` in `__init__.pyi`.
#[pyfunction]
pub fn trim<'py>(py: Python<'py>, model: &Model, duty_pct: Real) -> PyResult<Bound<'py, PyDict>> {
    let t = solve(py, model, duty_pct.get("duty_pct")?)?;
    trim_dict(py, &t)
}

/// Linearisation of equation 1.1 about the trim at `duty_pct`; see `__init__.pyi`.
#[pyfunction]
pub fn linearize<'py>(
    py: Python<'py>,
    model: &Model,
    duty_pct: Real,
) -> PyResult<Bound<'py, PyDict>> {
    let t = solve(py, model, duty_pct.get("duty_pct")?)?;
    let lm = LinearModel::about(&model.vehicle, &t);
    let a = PyArray2::from_vec2(
        py,
        &(0..6)
            .map(|r| (0..6).map(|c| lm.a[(r, c)]).collect())
            .collect::<Vec<Vec<f64>>>(),
    )
    .map_err(|e| sim_err("linearize", &e))?;
    let b = PyArray2::from_vec2(
        py,
        &(0..6).map(|r| vec![lm.b[r]]).collect::<Vec<Vec<f64>>>(),
    )
    .map_err(|e| sim_err("linearize", &e))?;
    let d = PyDict::new(py);
    d.set_item("A", a)?;
    d.set_item("B", b)?;
    d.set_item(
        "states",
        PyTuple::new(py, ["x_m", "z_m", "u_mps", "w_mps", "theta_rad", "q_radps"])?,
    )?;
    d.set_item("inputs", PyTuple::new(py, ["duty_pct"])?)?;
    d.set_item("trim", trim_dict(py, &t)?)?;
    d.set_item("passively_stable", lm.passively_stable)?;
    d.set_item("kinks", lm.kinks.clone())?;
    d.set_item("out_of_grid", lm.out_of_grid)?;
    Ok(d)
}

/// Times `simulate` inside Rust (no Python on the way), for the call-overhead
/// benchmark: the median of `repeats` runs of a constant-duty flight, s.
#[pyfunction]
#[pyo3(signature = (model, duty_pct, duration_s, repeats=Count::from(5)))]
pub fn _rust_simulate_time_s(
    py: Python<'_>,
    model: &Model,
    duty_pct: Real,
    duration_s: Real,
    repeats: Count,
) -> PyResult<f64> {
    let duty_pct = duty_pct.get("duty_pct")?;
    let duration_s = duration_s.get("duration_s")?;
    let repeats = repeats.get("repeats")?;
    model.check_duty("duty_pct", duty_pct)?;
    check_positive("duration_s", duration_s, "s")?;
    if !(1..=1000).contains(&repeats) {
        return Err(bad_arg(
            "repeats",
            format!("must be 1 to 1000, got {repeats}"),
        ));
    }
    let cfg = SimConfig {
        duration_s,
        ..SimConfig::default()
    };
    let v = &model.vehicle;
    cfg.check(v, &SagittalState::report_initial())
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(crate::model::chain("", &e)))?;
    py.detach(|| {
        let mut times = Vec::new();
        for _ in 0..repeats {
            let t0 = std::time::Instant::now();
            let r = lib_simulate(
                v,
                &mut ConstantDuty { duty_pct },
                SagittalState::report_initial(),
                &cfg,
            );
            times.push(t0.elapsed().as_secs_f64());
            r.map_err(|e| sim_err("simulation failed", &e))?;
        }
        times.sort_by(|a, b| a.total_cmp(b));
        Ok(times[times.len() / 2])
    })
}
