//! The 3-D body ([`Vehicle3d`], 13 states) in the batch engine: [`Batch3d`], a stepping
//! object for controllers and Monte Carlo studies, and [`fly_batch3d`], every vehicle
//! for a duration at its own held inputs.
//!
//! One step of one vehicle is what `Stepper<Vehicle3d>` does under `simulate3d`: the
//! duty saturated to the model's duty grid, one RK4 step in the vehicle's steady wind,
//! the quaternion renormalised and the heading loop's unwrapped heading carried to the
//! next step, then the checks (non-finite state, a look-up outside an axis whose policy
//! is `error`, airspeed, largest body rate). A vehicle that fails is frozen at its last
//! good state with the time and reason; the others fly on. [`BatchMath::Exact`] is bit
//! for bit the single-vehicle step; the fast paths use [`super::vmath`]'s polynomials,
//! the batch look-up layout and fused multiply-adds (see `kernel3d.rs` and
//! `docs/batch.md`). Results never depend on the thread count, the chunk size, the
//! other vehicles of the batch or how the steps are split into calls.

use serde::Serialize;

use crate::models::aero::AeroModel;
use crate::models::aero::Axis;
use crate::models::aero::OutOfGrid;
use crate::models::body3d::Input3d;
use crate::models::body3d::State3d;
use crate::models::body3d::Vehicle3d;
use crate::models::vehicle::VehicleModel;
use crate::sim::batch::cells::CellTable;
use crate::sim::batch::cells::Lookup;
use crate::sim::batch::check_settings;
use crate::sim::batch::check_tables;
use crate::sim::batch::dispatch::choose_path;
use crate::sim::batch::dispatch::path_name;
use crate::sim::batch::dispatch::Path;
use crate::sim::batch::driver::check_step_work;
use crate::sim::batch::driver::check_vehicle_count;
use crate::sim::batch::driver::LaneArrays;
use crate::sim::batch::driver::Threads;
use crate::sim::batch::kernel::ST_OK;
use crate::sim::batch::kernel3d;
use crate::sim::batch::kernel3d::Batch3dLanes;
use crate::sim::batch::kernel3d::Batch3dSettings;
use crate::sim::batch::kernel3d::NP;
use crate::sim::batch::BatchError;
use crate::sim::batch::BatchMath;
use crate::sim::batch::VehicleStatus;

/// Per-vehicle parameters of the 3-D body; `None` takes the model's value (1 for a scale
/// factor, no wind).
///
/// The mass and inertia overrides change the body only: the model's corrections stay as
/// the model was loaded, including the equilibrium shift solved at the model file's mass.
/// A vehicle with `mass_kg` overridden is the nominal vehicle's aerodynamics carrying
/// another mass; a model file with another mass re-solves the shift and is pinned at the
/// free-flight point again (docs/batch.md, "Overrides and the model's corrections").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Vehicle3dParams {
    /// Mass, kg, above 0 up to [`crate::limits::MAX_MASS_KG`]. Default: the model body's.
    pub mass_kg: Option<f64>,
    /// Roll moment of inertia, kg m^2, above 0 and below 1. Default: the model's.
    pub ixx_kgm2: Option<f64>,
    /// Pitch moment of inertia, kg m^2, above 0 up to [`crate::limits::MAX_IYY_KGM2`].
    /// Default: the model body's.
    pub iyy_kgm2: Option<f64>,
    /// Yaw moment of inertia, kg m^2, above 0 and below 1. Default: the model's.
    pub izz_kgm2: Option<f64>,
    /// Linear pitch-rate damping, 1/s, 0 to [`crate::limits::MAX_PITCH_DAMPING_PER_S`].
    /// Default: the model body's.
    pub pitch_damping_per_s: Option<f64>,
    /// Factor on the table's thrust, 0 to [`crate::limits::MAX_TABLE_SCALE`]. Default 1.
    pub thrust_scale: Option<f64>,
    /// Factor on the table's lift. Default 1.
    pub lift_scale: Option<f64>,
    /// Factor on the table's pitch moment (the elevator's increment is not scaled).
    /// Default 1.
    pub moment_scale: Option<f64>,
    /// Steady wind in the world frame (x forward, y left, z up), m/s, each component
    /// within [`crate::models::wind::MAX_WIND_MPS`]. Default none (still air).
    pub wind_world_mps: Option<[f64; 3]>,
}

/// One vehicle of a 3-D batch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Batch3dVehicle {
    /// Index of its model in the `models` slice.
    pub model: usize,
    /// Inputs held from the start: duty 0 to 100 % (saturated to the model's duty grid
    /// as `simulate3d` does), heading command, elevator (finite; the elevator within
    /// +-90 degrees).
    pub input: Input3d,
    /// Initial state (finite, a unit quaternion within 1e-9).
    pub initial: State3d,
    /// Overrides of the model's parameters.
    pub params: Vehicle3dParams,
}

impl Batch3dVehicle {
    /// A vehicle of model `model` with inputs `input` from `initial`, with the model's
    /// parameters.
    pub fn new(model: usize, input: Input3d, initial: State3d) -> Self {
        Self {
            model,
            input,
            initial,
            params: Vehicle3dParams::default(),
        }
    }
}

/// Settings of a 3-D batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Batch3dConfig {
    /// RK4 step, s, above 0 up to 1. Default 0.001 (as `Sim3dConfig`).
    pub step_s: f64,
    /// Worker threads, 1 to [`crate::limits::MAX_THREADS`]. Default: every core
    /// ([`crate::limits::default_threads`]); results do not depend on it.
    pub threads: usize,
    /// Vehicles a thread takes at a time, 1 to [`crate::limits::MAX_BATCH_VEHICLES`].
    /// Default 1024. Results do not depend on it.
    pub chunk_size: usize,
    /// Arithmetic. Default [`BatchMath::Auto`].
    pub math: BatchMath,
    /// Airspeed above which a vehicle is declared divergent, m/s. Default 50 (as
    /// `Sim3dConfig`).
    pub max_airspeed_mps: f64,
    /// Largest body rate `max(|p|, |q|, |r|)` above which a vehicle is declared
    /// divergent, rad/s. Default 200 (as `Sim3dConfig`).
    pub max_rate_radps: f64,
}

impl Default for Batch3dConfig {
    fn default() -> Self {
        Self {
            step_s: 1e-3,
            threads: crate::limits::default_threads(),
            chunk_size: 1024,
            math: BatchMath::Auto,
            max_airspeed_mps: 50.0,
            max_rate_radps: 200.0,
        }
    }
}

/// A finished [`fly_batch3d`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Batch3dResult {
    /// Final state of every vehicle (a frozen vehicle's last good state), in input order.
    pub final_states: Vec<State3d>,
    /// The heading loop's unwrapped heading at the end, rad, per vehicle.
    pub heading_ref_rad: Vec<f64>,
    /// Status of every vehicle.
    pub status: Vec<VehicleStatus>,
    /// Look-ups outside the grid per vehicle (every RK4 stage of a flown step counts).
    pub out_of_grid_lookups: Vec<u64>,
    /// The duty each vehicle flew after saturation to the grid, percent.
    pub duty_pct: Vec<f64>,
    /// RK4 steps of the flight.
    pub steps: u64,
    /// The arithmetic that ran: `avx512`, `avx2_fma`, `baseline` or `exact`.
    pub path: &'static str,
}

/// The engine's arrays: one per state component, the heading memory, and one per input
/// and parameter.
#[derive(Debug, Clone)]
struct Batch3dArrays {
    /// The 13 states, then the heading memory.
    y: [Vec<f64>; 14],
    status: Vec<u8>,
    event_t: Vec<f64>,
    oog: Vec<u64>,
    p: [Vec<f64>; NP],
    model: Vec<usize>,
}

impl LaneArrays for Batch3dArrays {
    type Settings = Batch3dSettings;
    type Lanes<'a> = Batch3dLanes<'a>;

    fn whole(&mut self) -> Batch3dLanes<'_> {
        Batch3dLanes {
            y: self.y.each_mut().map(|v| v.as_mut_slice()),
            status: &mut self.status,
            event_t: &mut self.event_t,
            oog: &mut self.oog,
            p: self.p.each_ref().map(|v| v.as_slice()),
            model: &self.model,
        }
    }

    fn chunks(&mut self, chunk: usize) -> Vec<Batch3dLanes<'_>> {
        let mut y: Vec<_> = self.y.iter_mut().map(|v| v.chunks_mut(chunk)).collect();
        let mut p: Vec<_> = self.p.iter().map(|v| v.chunks(chunk)).collect();
        let mut event_t = self.event_t.chunks_mut(chunk);
        let mut oog = self.oog.chunks_mut(chunk);
        let mut model = self.model.chunks(chunk);
        let mut out = Vec::new();
        // Every array has one entry a vehicle, so all iterators have the same length.
        for status in self.status.chunks_mut(chunk) {
            out.push(Batch3dLanes {
                y: std::array::from_fn(|k| y[k].next().unwrap_or_default()),
                status,
                event_t: event_t.next().unwrap_or_default(),
                oog: oog.next().unwrap_or_default(),
                p: std::array::from_fn(|k| p[k].next().unwrap_or_default()),
                model: model.next().unwrap_or_default(),
            });
        }
        out
    }
}

/// A batch of 3-D vehicles to step.
///
/// ```
/// use ornithopter::models::body3d::{Input3d, State3d, Vehicle3d};
/// use ornithopter::models::sagittal::SagittalState;
/// use ornithopter::pipeline::load_model;
/// use ornithopter::sim::batch::{Batch3d, Batch3dConfig, Batch3dVehicle};
///
/// let m = load_model(std::path::Path::new(ornithopter::formats::io::BUNDLED_MODEL))?;
/// let models = [Vehicle3d::with_default_lateral(m.body, m.aero)];
/// let start = State3d::from_sagittal(&SagittalState::report_initial());
/// let input = Input3d { duty_pct: 85.0, heading_command_rad: 0.0, elevator_rad: 0.0 };
/// let vehicles: Vec<_> = (0..8).map(|_| Batch3dVehicle::new(0, input, start)).collect();
/// let mut batch = Batch3d::new(&models, &vehicles, &Batch3dConfig::default())?;
/// batch.step(500, 0.0)?;
/// // Vehicle 3 turns right from t = 0.5 s.
/// batch.set_input(3, Input3d { heading_command_rad: 0.5, ..input })?;
/// batch.step(500, 0.5)?;
/// assert!(batch.heading_ref_rad(3) > 0.05 && batch.heading_ref_rad(0) == 0.0);
/// assert!(batch.status(3).as_str() == "ok");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Batch3d {
    soa: Batch3dArrays,
    cells: Option<CellTable>,
    exact_models: Vec<AeroModel>,
    /// Per model: the duty axis and the duty limits the input is saturated to.
    duty: Vec<(Axis, f64, f64)>,
    inputs: Vec<Input3d>,
    path: Path,
    settings: Batch3dSettings,
    threads: Threads,
}

fn check_models(models: &[Vehicle3d], path: Path) -> Result<u8, BatchError> {
    for (i, m) in models.iter().enumerate() {
        m.validate()
            .map_err(|what| BatchError::Model { index: i, what })?;
    }
    let tables: Vec<&AeroModel> = models.iter().map(|m| &m.aero).collect();
    check_tables(&tables, path)
}

fn check_config(cfg: &Batch3dConfig) -> Result<(), BatchError> {
    check_settings(
        &[
            ("step_s", cfg.step_s),
            ("max_airspeed_mps", cfg.max_airspeed_mps),
            ("max_rate_radps", cfg.max_rate_radps),
        ],
        cfg.step_s,
        cfg.threads,
        cfg.chunk_size,
    )
}

/// Checks held inputs (finite; the elevator within +-90 degrees); `duty_range` also
/// bounds the duty to 0 to 100 % (a vehicle's initial inputs; a controller's later
/// commands are saturated instead, as `simulate3d` does).
fn check_input(index: usize, input: &Input3d, duty_range: bool) -> Result<(), BatchError> {
    let bad = |what: String| Err(BatchError::Vehicle { index, what });
    for (name, v) in [
        ("duty_pct", input.duty_pct),
        ("heading_command_rad", input.heading_command_rad),
        ("elevator_rad", input.elevator_rad),
    ] {
        if !v.is_finite() {
            return bad(format!("{name} must be finite, got {v}"));
        }
    }
    if duty_range && !(0.0..=100.0).contains(&input.duty_pct) {
        return bad(format!(
            "duty_pct must be between 0 and 100, got {}",
            input.duty_pct
        ));
    }
    if input.heading_command_rad.abs() > crate::limits::MAX_BATCH3D_HEADING_RAD {
        return bad(format!(
            "heading_command_rad must be within +-{} rad, got {}",
            crate::limits::MAX_BATCH3D_HEADING_RAD,
            input.heading_command_rad
        ));
    }
    if input.elevator_rad.abs() > std::f64::consts::FRAC_PI_2 {
        return bad(format!(
            "elevator_rad must be within +-pi/2, got {}",
            input.elevator_rad
        ));
    }
    Ok(())
}

/// A state a vehicle of a batch may start from ([`State3d::check_start`]) with its
/// position within [`crate::limits::MAX_POSITION_M`]; `what` names it ("initial", "reset").
fn check_start(index: usize, s: &State3d, what: &str) -> Result<(), BatchError> {
    let bad = |what: String| Err(BatchError::Vehicle { index, what });
    if let Err(e) = s.check_start(what) {
        return bad(e);
    }
    if let Some(k) = s
        .position_m
        .iter()
        .position(|p| p.abs() > crate::limits::MAX_POSITION_M)
    {
        return bad(format!(
            "{what} position component {k} is {} m; the limit is +-{} m",
            s.position_m[k],
            crate::limits::MAX_POSITION_M
        ));
    }
    Ok(())
}

fn check_vehicle(i: usize, v: &Batch3dVehicle, models: &[Vehicle3d]) -> Result<(), BatchError> {
    use crate::limits::{MAX_IYY_KGM2, MAX_MASS_KG, MAX_PITCH_DAMPING_PER_S, MAX_TABLE_SCALE};
    use crate::models::wind::MAX_WIND_MPS;
    let bad = |what: String| Err(BatchError::Vehicle { index: i, what });
    if v.model >= models.len() {
        return bad(format!(
            "model index {} but only {} models are given",
            v.model,
            models.len()
        ));
    }
    check_input(i, &v.input, true)?;
    check_start(i, &v.initial, "initial")?;
    let p = &v.params;
    let [wx, wy, wz] = match p.wind_world_mps {
        Some(w) => w.map(Some),
        None => [None; 3],
    };
    // (name, value, low, high, low included, high included)
    type Check<'a> = (&'a str, Option<f64>, f64, f64, bool, bool);
    let checks: [Check; 11] = [
        ("mass_kg", p.mass_kg, 0.0, MAX_MASS_KG, false, true),
        ("ixx_kgm2", p.ixx_kgm2, 0.0, 1.0, false, false),
        ("iyy_kgm2", p.iyy_kgm2, 0.0, MAX_IYY_KGM2, false, true),
        ("izz_kgm2", p.izz_kgm2, 0.0, 1.0, false, false),
        (
            "pitch_damping_per_s",
            p.pitch_damping_per_s,
            0.0,
            MAX_PITCH_DAMPING_PER_S,
            true,
            true,
        ),
        (
            "thrust_scale",
            p.thrust_scale,
            0.0,
            MAX_TABLE_SCALE,
            true,
            true,
        ),
        ("lift_scale", p.lift_scale, 0.0, MAX_TABLE_SCALE, true, true),
        (
            "moment_scale",
            p.moment_scale,
            0.0,
            MAX_TABLE_SCALE,
            true,
            true,
        ),
        ("wind_x_mps", wx, -MAX_WIND_MPS, MAX_WIND_MPS, true, true),
        ("wind_y_mps", wy, -MAX_WIND_MPS, MAX_WIND_MPS, true, true),
        ("wind_z_mps", wz, -MAX_WIND_MPS, MAX_WIND_MPS, true, true),
    ];
    for (name, val, lo, hi, lo_in, hi_in) in checks {
        if let Some(x) = val {
            let above = if lo_in { x >= lo } else { x > lo };
            let below = if hi_in { x <= hi } else { x < hi };
            if !(x.is_finite() && above && below) {
                let lo_s = if lo_in { "" } else { " (exclusive)" };
                let hi_s = if hi_in { "" } else { " (exclusive)" };
                return bad(format!(
                    "{name} must be between {lo}{lo_s} and {hi}{hi_s}, got {x}"
                ));
            }
        }
    }
    Ok(())
}

/// The duty axis of a model and the limits `simulate3d` saturates a command to
/// (`DutyLimits::ModelGrid`).
fn duty_limits(m: &Vehicle3d) -> (Axis, f64, f64) {
    let axis = m.aero.table().axes()[0].clone();
    let (lo, hi) = if axis.policy() == OutOfGrid::Extrapolate {
        (0.0, 100.0)
    } else {
        (axis.min().max(0.0), axis.max().min(100.0))
    };
    (axis, lo, hi)
}

impl Batch3d {
    /// Checks everything (models, settings, every vehicle) and lays the batch out.
    pub fn new(
        models: &[Vehicle3d],
        vehicles: &[Batch3dVehicle],
        config: &Batch3dConfig,
    ) -> Result<Self, BatchError> {
        check_config(config)?;
        let path = choose_path(config.math)?;
        let error_mask = check_models(models, path)?;
        check_vehicle_count(vehicles.len())?;
        for (i, v) in vehicles.iter().enumerate() {
            check_vehicle(i, v, models)?;
        }
        let (cells, exact_models) = if path == Path::Exact {
            (None, models.iter().map(|m| m.aero.clone()).collect())
        } else {
            let t: Vec<&AeroModel> = models.iter().map(|m| &m.aero).collect();
            (Some(CellTable::new(&t)), Vec::new())
        };
        let per_model = cells.as_ref().map_or(0, |c| c.per_model);
        let n = vehicles.len();
        let mut soa = Batch3dArrays {
            y: std::array::from_fn(|_| Vec::with_capacity(n)),
            status: vec![ST_OK; n],
            event_t: vec![0.0; n],
            oog: vec![0; n],
            p: std::array::from_fn(|_| vec![0.0; n]),
            model: Vec::with_capacity(n),
        };
        use kernel3d::*;
        for (i, v) in vehicles.iter().enumerate() {
            let m = &models[v.model];
            let x = v.initial.to_array();
            for (k, &xk) in x.iter().enumerate() {
                soa.y[k].push(xk);
            }
            soa.y[HREF].push(m.initial_memory(&x));
            soa.model.push(v.model);
            let pr = &v.params;
            let l = &m.lateral;
            let mass = pr.mass_kg.unwrap_or(m.body.mass_kg);
            let wind = pr.wind_world_mps.unwrap_or([0.0; 3]);
            let values: [(usize, f64); 24] = [
                (P_CELL_BASE, (v.model * per_model) as f64),
                (P_MASS, mass),
                (P_INV_MASS, 1.0 / mass),
                (P_IXX, pr.ixx_kgm2.unwrap_or(l.ixx_kgm2)),
                (P_IYY, pr.iyy_kgm2.unwrap_or(m.body.iyy_kgm2)),
                (P_IZZ, pr.izz_kgm2.unwrap_or(l.izz_kgm2)),
                (P_G, m.body.gravity_mps2),
                (
                    P_CQ,
                    pr.pitch_damping_per_s.unwrap_or(m.body.pitch_damping_per_s),
                ),
                (P_CP, l.roll_damping_per_s),
                (P_CR, l.yaw_damping_per_s),
                (P_CV, l.side_force_per_s),
                (P_LV, l.dihedral_nm_per_mps),
                (P_WH, l.heading_loop_bandwidth_per_s),
                (P_MAX_TAIL, l.max_tail_moment_nm.unwrap_or(f64::INFINITY)),
                (P_KE, l.elevator_nm_per_mps2_rad),
                (P_HK, m.heading.k),
                (P_HR, m.heading.r_s),
                (P_ST, pr.thrust_scale.unwrap_or(1.0)),
                (P_SL, pr.lift_scale.unwrap_or(1.0)),
                (P_SM, pr.moment_scale.unwrap_or(1.0)),
                (P_WX, wind[0]),
                (P_WY, wind[1]),
                (P_WZ, wind[2]),
                (P_DUTY, 0.0),
            ];
            for (k, val) in values {
                soa.p[k][i] = val;
            }
        }
        let threads = Threads::new(config.threads, config.chunk_size)?;
        let mut b = Self {
            soa,
            cells,
            exact_models,
            duty: models.iter().map(duty_limits).collect(),
            inputs: vec![Input3d::default(); n],
            path,
            settings: Batch3dSettings {
                h_s: config.step_s,
                t0_s: 0.0,
                n_steps: 0,
                max_airspeed_mps: config.max_airspeed_mps,
                max_rate_radps: config.max_rate_radps,
                error_mask,
            },
            threads,
        };
        for (i, v) in vehicles.iter().enumerate() {
            b.set_input(i, v.input)?;
        }
        Ok(b)
    }

    /// Checks one vehicle as [`Batch3d::new`] does (index `index` in the errors), for
    /// callers that read vehicles from a file and report the offending row.
    pub fn check_vehicle(
        index: usize,
        vehicle: &Batch3dVehicle,
        models: &[Vehicle3d],
    ) -> Result<(), BatchError> {
        check_vehicle(index, vehicle, models)
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.soa.status.len()
    }

    /// Always false: a batch has at least one vehicle.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The arithmetic that runs: `avx512`, `avx2_fma`, `baseline` or `exact`.
    pub fn path(&self) -> &'static str {
        path_name(self.path)
    }

    /// The RK4 step, s.
    pub fn step_s(&self) -> f64 {
        self.settings.h_s
    }

    /// Sets vehicle `i`'s inputs, held until the next call. Every component must be
    /// finite (the heading command within [`crate::limits::MAX_BATCH3D_HEADING_RAD`],
    /// the elevator within +-90 degrees); the duty is saturated to the model's duty grid
    /// as `simulate3d` saturates a pilot's command.
    pub fn set_input(&mut self, i: usize, input: Input3d) -> Result<(), BatchError> {
        if i >= self.len() {
            return Err(BatchError::InvalidSetting(format!(
                "set_input {i}: the batch has {} vehicles",
                self.len()
            )));
        }
        check_input(i, &input, false)?;
        use kernel3d::*;
        let (axis, lo, hi) = &self.duty[self.soa.model[i]];
        let d = input.duty_pct.clamp(*lo, *hi);
        let l = axis.locate(d);
        let p = &mut self.soa.p;
        p[P_DUTY][i] = d;
        p[P_DUTY_IDX][i] = l.index as f64;
        p[P_DUTY_FRAC][i] = l.frac;
        p[P_DUTY_OUT][i] = l.outside as u8 as f64;
        p[P_CMD][i] = input.heading_command_rad;
        p[P_ELEV][i] = input.elevator_rad;
        self.inputs[i] = Input3d {
            duty_pct: d,
            ..input
        };
        Ok(())
    }

    /// Vehicle `i`'s held inputs (the duty after saturation).
    pub fn input(&self, i: usize) -> Input3d {
        self.inputs[i]
    }

    /// Advances every flying vehicle by `n_steps` RK4 steps of `step_s`; frozen and
    /// retired vehicles stay. `t0_s` is the time at the first step: events are stamped
    /// `t0_s + k step_s` (the step's start for a look-up outside the grid, its end for a
    /// divergence), so a caller stepping in pieces passes the time it has reached.
    pub fn step(&mut self, n_steps: u64, t0_s: f64) -> Result<(), BatchError> {
        if !t0_s.is_finite() {
            return Err(BatchError::InvalidSetting(format!(
                "t0_s must be finite, got {t0_s}"
            )));
        }
        check_step_work(n_steps, self.len())?;
        if n_steps == 0 {
            return Ok(());
        }
        let mut s = self.settings;
        s.t0_s = t0_s;
        s.n_steps = n_steps;
        let lk = match &self.cells {
            Some(c) => Lookup::Cells(c),
            None => Lookup::Models(&self.exact_models, s.error_mask),
        };
        self.threads.run(&mut self.soa, self.path, lk, &s);
        Ok(())
    }

    /// Vehicle `i`'s state in `State3d::to_array`'s layout: position (3), attitude
    /// quaternion `[w, x, y, z]` (4), body velocity (3), body rates (3). Panics for an
    /// index outside the batch, as a slice does.
    pub fn state(&self, i: usize) -> [f64; 13] {
        std::array::from_fn(|k| self.soa.y[k][i])
    }

    /// Vehicle `i`'s heading-loop memory: the unwrapped heading at its last step, rad.
    pub fn heading_ref_rad(&self, i: usize) -> f64 {
        self.soa.y[kernel3d::HREF][i]
    }

    /// Sets vehicle `i`'s heading-loop memory (the unwrapped heading reference), rad,
    /// as a caller sets `Stepper::memory` (the window study starts it at the launch
    /// heading, not at the heading read back from the quaternion). Must be finite.
    /// Panics for an index outside the batch, as a slice does.
    pub fn set_heading_ref_rad(
        &mut self,
        i: usize,
        heading_ref_rad: f64,
    ) -> Result<(), BatchError> {
        if !heading_ref_rad.is_finite() {
            return Err(BatchError::InvalidSetting(format!(
                "set_heading_ref_rad {i}: {heading_ref_rad} is not finite"
            )));
        }
        self.soa.y[kernel3d::HREF][i] = heading_ref_rad;
        Ok(())
    }

    /// Vehicle `i`'s status (a retired vehicle keeps the status it had).
    pub fn status(&self, i: usize) -> VehicleStatus {
        VehicleStatus::from_code(self.soa.status[i] & !kernel3d::RETIRED, self.soa.event_t[i])
    }

    /// Whether vehicle `i` is still stepped (neither frozen nor retired).
    pub fn is_flying(&self, i: usize) -> bool {
        self.soa.status[i] == ST_OK
    }

    /// Whether the caller retired vehicle `i`.
    pub fn is_retired(&self, i: usize) -> bool {
        self.soa.status[i] & kernel3d::RETIRED != 0
    }

    /// Stops stepping vehicle `i` (a flight the caller ended: it hit the window, say);
    /// its state and status stay as they are. A block whose vehicles are all frozen or
    /// retired costs one pass over its status bytes a call. Panics for an index outside
    /// the batch.
    pub fn retire(&mut self, i: usize) {
        self.soa.status[i] |= kernel3d::RETIRED;
    }

    /// Look-ups outside the grid so far, per vehicle.
    pub fn out_of_grid_lookups(&self) -> &[u64] {
        &self.soa.oog
    }

    /// Checks a state as [`Batch3d::reset_vehicle`] does (vehicle `index` in the error),
    /// for callers that check a whole set of resets before applying any.
    pub fn check_reset_state(index: usize, state: &State3d) -> Result<(), BatchError> {
        check_start(index, state, "reset")
    }

    /// Checks a held input as [`Batch3d::new`] does (finite; duty 0 to 100 %; heading
    /// command within [`crate::limits::MAX_BATCH3D_HEADING_RAD`]; elevator within
    /// +-pi/2), vehicle `index` in the error.
    pub fn check_vehicle_input(index: usize, input: &Input3d) -> Result<(), BatchError> {
        check_input(index, input, true)
    }

    /// Puts vehicle `i` at `state` and flies it again (a vector environment's reset):
    /// frozen or retired, it is flying afterwards, with its heading-loop memory read
    /// from the new attitude (as at the start of a flight), its event time and
    /// out-of-grid count cleared. The state is checked as an initial state is
    /// ([`Batch3d::check_reset_state`]).
    pub fn reset_vehicle(&mut self, i: usize, state: State3d) -> Result<(), BatchError> {
        if i >= self.len() {
            return Err(BatchError::InvalidSetting(format!(
                "reset_vehicle {i}: the batch has {} vehicles",
                self.len()
            )));
        }
        Self::check_reset_state(i, &state)?;
        let x = state.to_array();
        for (k, &xk) in x.iter().enumerate() {
            self.soa.y[k][i] = xk;
        }
        self.soa.y[kernel3d::HREF][i] = state.euler_rad().2;
        self.soa.status[i] = ST_OK;
        self.soa.event_t[i] = 0.0;
        self.soa.oog[i] = 0;
        Ok(())
    }
}

/// Flies every vehicle from its initial state for `duration_s` (rounded to whole steps)
/// at its held inputs; final states and statuses. Checks the models, the settings, every
/// vehicle and the vehicle-steps implied against `crate::limits` before the first step.
pub fn fly_batch3d(
    models: &[Vehicle3d],
    vehicles: &[Batch3dVehicle],
    duration_s: f64,
    config: &Batch3dConfig,
) -> Result<Batch3dResult, BatchError> {
    check_config(config)?;
    let h = config.step_s;
    if !(duration_s.is_finite() && duration_s >= h) {
        return Err(BatchError::InvalidSetting(format!(
            "duration_s must be a finite time of at least one step ({h} s), got {duration_s}"
        )));
    }
    let n_steps = (duration_s / h).round();
    let work = n_steps * vehicles.len() as f64;
    if work > crate::limits::MAX_BATCH_VEHICLE_STEPS {
        return Err(BatchError::InvalidSetting(format!(
            "{} vehicles for {duration_s} s at {h} s are {} vehicle-steps; the limit is {} (limits::MAX_BATCH_VEHICLE_STEPS)",
            vehicles.len(),
            crate::limits::human_count(work),
            crate::limits::human_count(crate::limits::MAX_BATCH_VEHICLE_STEPS)
        )));
    }
    let mut b = Batch3d::new(models, vehicles, config)?;
    b.step(n_steps as u64, 0.0)?;
    let n = b.len();
    Ok(Batch3dResult {
        final_states: (0..n).map(|i| State3d::from_array(&b.state(i))).collect(),
        heading_ref_rad: (0..n).map(|i| b.heading_ref_rad(i)).collect(),
        status: (0..n).map(|i| b.status(i)).collect(),
        out_of_grid_lookups: b.soa.oog.clone(),
        duty_pct: b.inputs.iter().map(|i| i.duty_pct).collect(),
        steps: n_steps as u64,
        path: b.path(),
    })
}
