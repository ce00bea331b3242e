//! The sagittal body (equation 1.1) in the batch engine: [`SagittalBatch`], a stepping
//! object for controllers and vector environments, and [`fly_sagittal_batch`], every
//! vehicle for a duration at its own open-loop duty.

use serde::Serialize;

use crate::models::aero::AeroModel;
use crate::models::aero::OutOfGrid;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::sim::batch::cells::CellTable;
use crate::sim::batch::cells::Lookup;
use crate::sim::batch::cells::CELL_BYTES;
use crate::sim::batch::check_settings;
use crate::sim::batch::check_tables;
use crate::sim::batch::dispatch::choose_path;
use crate::sim::batch::dispatch::path_name;
use crate::sim::batch::dispatch::Path;
use crate::sim::batch::driver::check_step_work;
use crate::sim::batch::driver::check_vehicle_count;
use crate::sim::batch::driver::LaneArrays;
use crate::sim::batch::driver::Threads;
use crate::sim::batch::kernel::SagittalLanes;
use crate::sim::batch::kernel::SagittalSettings;
use crate::sim::batch::kernel::ST_OK;
use crate::sim::batch::BatchError;
use crate::sim::batch::BatchMath;
use crate::sim::batch::VehicleStatus;

/// Per-vehicle parameters; `None` takes the model's value (or 1 for a scale factor, 0
/// for the wind).
///
/// The mass and inertia overrides change the body only: the model's corrections stay as
/// the model was loaded, including the equilibrium shift solved at the model file's mass.
/// A vehicle with `mass_kg` overridden is the nominal vehicle's aerodynamics carrying
/// another mass; a model file with another mass re-solves the shift and is pinned at the
/// free-flight point again (docs/batch.md, "Overrides and the model's corrections").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct VehicleParams {
    /// Mass, kg. Default: the model body's.
    pub mass_kg: Option<f64>,
    /// Pitch moment of inertia, kg m^2. Default: the model body's.
    pub iyy_kgm2: Option<f64>,
    /// Linear pitch-rate damping, 1/s. Default: the model body's.
    pub pitch_damping_per_s: Option<f64>,
    /// Factor on the table's thrust, 0 to [`crate::limits::MAX_TABLE_SCALE`]. Default 1.
    pub thrust_scale: Option<f64>,
    /// Factor on the table's lift. Default 1.
    pub lift_scale: Option<f64>,
    /// Factor on the table's pitch moment. Default 1.
    pub moment_scale: Option<f64>,
    /// Steady horizontal wind in the world frame (forward positive), m/s. Default 0.
    pub wind_x_mps: Option<f64>,
    /// Steady vertical wind in the world frame (up positive), m/s. Default 0.
    pub wind_z_mps: Option<f64>,
}

/// One vehicle of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BatchVehicle {
    /// Index of its model in the `models` slice.
    pub model: usize,
    /// Open-loop duty, percent, 0 to 100; saturated to the model's duty grid as
    /// [`crate::sim::DutyLimits::ModelGrid`] does (unless the model extrapolates in
    /// duty).
    pub duty_pct: f64,
    /// Initial state.
    pub initial: SagittalState,
    /// Overrides of the model's parameters.
    pub params: VehicleParams,
}

impl BatchVehicle {
    /// A vehicle of model `model` at `duty_pct` from `initial`, with the model's
    /// parameters.
    pub fn new(model: usize, duty_pct: f64, initial: SagittalState) -> Self {
        Self {
            model,
            duty_pct,
            initial,
            params: VehicleParams::default(),
        }
    }
}

/// Settings of a batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatchConfig {
    /// Simulated time of [`fly_sagittal_batch`], s. Default 15.
    pub duration_s: f64,
    /// RK4 step, s. Default 0.001 (the report's 1 kHz, as `SimConfig`).
    pub step_s: f64,
    /// Worker threads, 1 to [`crate::limits::MAX_THREADS`]. Default: every core
    /// ([`crate::limits::default_threads`]); results do not depend on it.
    pub threads: usize,
    /// Vehicles a thread takes at a time. Default 1024. Results do not depend on it.
    pub chunk_size: usize,
    /// Interval between recorded trajectory samples of [`fly_sagittal_batch`], s
    /// (a whole number of steps); `None` records nothing. Default `None`.
    pub record_every_s: Option<f64>,
    /// Arithmetic. Default [`BatchMath::Auto`].
    pub math: BatchMath,
    /// Airspeed above which a vehicle is declared divergent, m/s. Default 50 (as
    /// `SimConfig`).
    pub max_airspeed_mps: f64,
    /// Pitch rate above which a vehicle is declared divergent, rad/s. Default 200.
    pub max_pitch_rate_radps: f64,
}

impl Default for BatchConfig {
    fn default() -> Self {
        Self {
            duration_s: 15.0,
            step_s: 1e-3,
            threads: crate::limits::default_threads(),
            chunk_size: 1024,
            record_every_s: None,
            math: BatchMath::Auto,
            max_airspeed_mps: 50.0,
            max_pitch_rate_radps: 200.0,
        }
    }
}

/// Recorded trajectories of a batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectories {
    /// Sample times, s, shared by all vehicles (0, the record interval, ..., the end).
    pub t_s: Vec<f64>,
    /// Per vehicle, its states at `t_s` while it flew: a frozen vehicle's list stops at
    /// its last sample before the event.
    pub states: Vec<Vec<SagittalState>>,
}

/// A finished batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatchRun {
    /// Final state of every vehicle (a frozen vehicle's last good state), in input order.
    pub final_states: Vec<SagittalState>,
    /// Status of every vehicle.
    pub status: Vec<VehicleStatus>,
    /// Look-ups outside the grid per vehicle (every RK4 stage counts, as
    /// `OutOfGridCounts`).
    pub out_of_grid_lookups: Vec<u64>,
    /// The duty each vehicle flew after saturation to the grid, percent.
    pub duty_pct: Vec<f64>,
    /// Recorded trajectories, if [`BatchConfig::record_every_s`] was set.
    pub trajectories: Option<Trajectories>,
    /// RK4 steps of the flight.
    pub steps: u64,
    /// The arithmetic that ran: `avx2_fma`, `baseline` or `exact`.
    pub path: &'static str,
}

/// The engine's arrays, one per state component, input and parameter.
#[derive(Debug, Clone, Default)]
struct SagittalArrays {
    x: Vec<f64>,
    z: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
    theta: Vec<f64>,
    q: Vec<f64>,
    status: Vec<u8>,
    event_t: Vec<f64>,
    oog: Vec<u64>,
    /// The air velocity (body axes) and angle of attack of each vehicle's last step's
    /// first stage, which the next step turns from (NaN: none, the next step computes
    /// its angle in full), and how many turns that angle is from one computed in full.
    /// See `kernel::ANCHOR_EVERY`.
    ref_ua: Vec<f64>,
    ref_wa: Vec<f64>,
    ref_aoa: Vec<f64>,
    ref_turns: Vec<u32>,
    /// The sine and cosine of each vehicle's pitch angle, which its next step turns from
    /// (NaN: none, the next step computes them in full), and how many turns they are from
    /// ones computed in full. See `kernel::step_trig`.
    ref_sin: Vec<f64>,
    ref_cos: Vec<f64>,
    ref_trig_turns: Vec<u32>,
    duty: Vec<f64>,
    duty_idx: Vec<usize>,
    duty_frac: Vec<f64>,
    duty_out: Vec<u8>,
    model: Vec<usize>,
    inv_mass: Vec<f64>,
    inv_iyy: Vec<f64>,
    gravity: Vec<f64>,
    damping: Vec<f64>,
    scale_t: Vec<f64>,
    scale_l: Vec<f64>,
    scale_m: Vec<f64>,
    wind_x: Vec<f64>,
    wind_z: Vec<f64>,
}

impl LaneArrays for SagittalArrays {
    type Settings = SagittalSettings;
    type Lanes<'a> = SagittalLanes<'a>;

    fn whole(&mut self) -> SagittalLanes<'_> {
        SagittalLanes {
            x: &mut self.x,
            z: &mut self.z,
            u: &mut self.u,
            w: &mut self.w,
            theta: &mut self.theta,
            q: &mut self.q,
            status: &mut self.status,
            event_t: &mut self.event_t,
            oog: &mut self.oog,
            ref_ua: &mut self.ref_ua,
            ref_wa: &mut self.ref_wa,
            ref_aoa: &mut self.ref_aoa,
            ref_turns: &mut self.ref_turns,
            ref_sin: &mut self.ref_sin,
            ref_cos: &mut self.ref_cos,
            ref_trig_turns: &mut self.ref_trig_turns,
            duty: &self.duty,
            duty_idx: &self.duty_idx,
            duty_frac: &self.duty_frac,
            duty_out: &self.duty_out,
            model: &self.model,
            inv_mass: &self.inv_mass,
            inv_iyy: &self.inv_iyy,
            gravity: &self.gravity,
            damping: &self.damping,
            scale_t: &self.scale_t,
            scale_l: &self.scale_l,
            scale_m: &self.scale_m,
            wind_x: &self.wind_x,
            wind_z: &self.wind_z,
        }
    }

    fn chunks(&mut self, chunk: usize) -> Vec<SagittalLanes<'_>> {
        macro_rules! cut_mut {
            ($($f:ident),*) => {
                ($(self.$f.chunks_mut(chunk)),*)
            };
        }
        macro_rules! cut {
            ($($f:ident),*) => {
                ($(self.$f.chunks(chunk)),*)
            };
        }
        let (mut x, mut z, mut u, mut w, mut theta, mut q, mut status, mut event_t, mut oog) =
            cut_mut!(x, z, u, w, theta, q, status, event_t, oog);
        let (mut ref_ua, mut ref_wa, mut ref_aoa, mut ref_turns) =
            cut_mut!(ref_ua, ref_wa, ref_aoa, ref_turns);
        let (mut ref_sin, mut ref_cos, mut ref_trig_turns) =
            cut_mut!(ref_sin, ref_cos, ref_trig_turns);
        let (mut duty, mut duty_idx, mut duty_frac, mut duty_out, mut model, mut inv_mass) =
            cut!(duty, duty_idx, duty_frac, duty_out, model, inv_mass);
        let (mut inv_iyy, mut gravity, mut damping, mut scale_t, mut scale_l, mut scale_m) =
            cut!(inv_iyy, gravity, damping, scale_t, scale_l, scale_m);
        let (mut wind_x, mut wind_z) = cut!(wind_x, wind_z);
        let mut out = Vec::new();
        for xc in x.by_ref() {
            // All iterators have the same length: every array has one entry a vehicle.
            out.push(SagittalLanes {
                x: xc,
                z: z.next().unwrap_or_default(),
                u: u.next().unwrap_or_default(),
                w: w.next().unwrap_or_default(),
                theta: theta.next().unwrap_or_default(),
                q: q.next().unwrap_or_default(),
                status: status.next().unwrap_or_default(),
                event_t: event_t.next().unwrap_or_default(),
                oog: oog.next().unwrap_or_default(),
                ref_ua: ref_ua.next().unwrap_or_default(),
                ref_wa: ref_wa.next().unwrap_or_default(),
                ref_aoa: ref_aoa.next().unwrap_or_default(),
                ref_turns: ref_turns.next().unwrap_or_default(),
                ref_sin: ref_sin.next().unwrap_or_default(),
                ref_cos: ref_cos.next().unwrap_or_default(),
                ref_trig_turns: ref_trig_turns.next().unwrap_or_default(),
                duty: duty.next().unwrap_or_default(),
                duty_idx: duty_idx.next().unwrap_or_default(),
                duty_frac: duty_frac.next().unwrap_or_default(),
                duty_out: duty_out.next().unwrap_or_default(),
                model: model.next().unwrap_or_default(),
                inv_mass: inv_mass.next().unwrap_or_default(),
                inv_iyy: inv_iyy.next().unwrap_or_default(),
                gravity: gravity.next().unwrap_or_default(),
                damping: damping.next().unwrap_or_default(),
                scale_t: scale_t.next().unwrap_or_default(),
                scale_l: scale_l.next().unwrap_or_default(),
                scale_m: scale_m.next().unwrap_or_default(),
                wind_x: wind_x.next().unwrap_or_default(),
                wind_z: wind_z.next().unwrap_or_default(),
            });
        }
        out
    }
}

/// A batch of sagittal vehicles to step: the stepping object behind
/// [`fly_sagittal_batch`], for controllers and vector environments.
///
/// ```
/// use ornithopter::models::sagittal::SagittalState;
/// use ornithopter::models::Vehicle;
/// use ornithopter::pipeline::load_model;
/// use ornithopter::sim::batch::{BatchConfig, BatchVehicle, SagittalBatch};
///
/// let m = load_model(std::path::Path::new(ornithopter::formats::io::BUNDLED_MODEL))?;
/// let models = [Vehicle { body: m.body, aero: m.aero }];
/// let start = SagittalState::report_initial();
/// let vehicles: Vec<_> = (0..8).map(|i| BatchVehicle::new(0, 70.0 + 4.0 * i as f64, start)).collect();
/// let mut batch = SagittalBatch::new(&models, &vehicles, &BatchConfig::default())?;
/// for _ in 0..100 {
///     // One duty a vehicle from the states, then 10 RK4 steps (10 ms).
///     let duty: Vec<f64> = batch.z_m().iter().map(|&z| if z < 0.0 { 100.0 } else { 80.0 }).collect();
///     batch.set_duty(&duty)?;
///     batch.step(10)?;
/// }
/// assert!((batch.t_s() - 1.0).abs() < 1e-12);
/// assert!(batch.statuses().iter().all(|s| s.as_str() == "ok"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct SagittalBatch {
    soa: SagittalArrays,
    cells: Option<CellTable>,
    exact_models: Vec<AeroModel>,
    error_mask: u8,
    duty_axis: crate::models::aero::Axis,
    duty_lo: f64,
    duty_hi: f64,
    path: Path,
    settings: SagittalSettings,
    threads: Threads,
    steps_done: u64,
}

/// The most models of `aero`'s grid one batch on the arithmetic `math` takes: the fast
/// paths lay every model's table out by cells (256 bytes a cell) within
/// [`crate::limits::MAX_BATCH_TABLE_BYTES`]; `None` on the exact path, which has no such
/// layout. A study flying many perturbed models checks its count against this before it
/// starts, instead of failing every flight.
pub fn max_models(aero: &AeroModel, math: BatchMath) -> Result<Option<u64>, BatchError> {
    if choose_path(math)? == Path::Exact {
        return Ok(None);
    }
    Ok(Some(
        (crate::limits::MAX_BATCH_TABLE_BYTES / model_table_bytes(aero)).floor() as u64,
    ))
}

/// Bytes one model of `aero`'s grid takes in the fast paths' table layout.
pub fn model_table_bytes(aero: &AeroModel) -> f64 {
    aero.table()
        .axes()
        .iter()
        .map(|a| (a.len() - 1) as f64)
        .product::<f64>()
        * CELL_BYTES
}

fn check_models(models: &[Vehicle], path: Path) -> Result<(), BatchError> {
    for (i, m) in models.iter().enumerate() {
        m.body.validate().map_err(|e| BatchError::Model {
            index: i,
            what: e.into(),
        })?;
    }
    let tables: Vec<&AeroModel> = models.iter().map(|m| &m.aero).collect();
    check_tables(&tables, path).map(|_| ())
}

fn check_config(cfg: &BatchConfig) -> Result<(), BatchError> {
    check_settings(
        &[
            ("step_s", cfg.step_s),
            ("duration_s", cfg.duration_s),
            ("max_airspeed_mps", cfg.max_airspeed_mps),
            ("max_pitch_rate_radps", cfg.max_pitch_rate_radps),
        ],
        cfg.step_s,
        cfg.threads,
        cfg.chunk_size,
    )
}

fn check_vehicle(i: usize, v: &BatchVehicle, n_models: usize) -> Result<(), BatchError> {
    use crate::limits::{MAX_IYY_KGM2, MAX_MASS_KG, MAX_PITCH_DAMPING_PER_S, MAX_TABLE_SCALE};
    use crate::models::wind::MAX_WIND_MPS;
    let bad = |what: String| Err(BatchError::Vehicle { index: i, what });
    if v.model >= n_models {
        return bad(format!(
            "model index {} but only {n_models} models are given",
            v.model
        ));
    }
    if !(v.duty_pct.is_finite() && (0.0..=100.0).contains(&v.duty_pct)) {
        return bad(format!(
            "duty_pct must be between 0 and 100, got {}",
            v.duty_pct
        ));
    }
    let s = &v.initial;
    for (name, x) in [
        ("x_m", s.x_m),
        ("z_m", s.z_m),
        ("u_mps", s.u_mps),
        ("w_mps", s.w_mps),
        ("theta_rad", s.theta_rad),
        ("q_radps", s.q_radps),
    ] {
        if !x.is_finite() {
            return bad(format!("initial {name} must be finite, got {x}"));
        }
    }
    let p = &v.params;
    let checks: [(&str, Option<f64>, f64, f64, bool); 8] = [
        ("mass_kg", p.mass_kg, 0.0, MAX_MASS_KG, false),
        ("iyy_kgm2", p.iyy_kgm2, 0.0, MAX_IYY_KGM2, false),
        (
            "pitch_damping_per_s",
            p.pitch_damping_per_s,
            0.0,
            MAX_PITCH_DAMPING_PER_S,
            true,
        ),
        ("thrust_scale", p.thrust_scale, 0.0, MAX_TABLE_SCALE, true),
        ("lift_scale", p.lift_scale, 0.0, MAX_TABLE_SCALE, true),
        ("moment_scale", p.moment_scale, 0.0, MAX_TABLE_SCALE, true),
        (
            "wind_x_mps",
            p.wind_x_mps,
            -MAX_WIND_MPS,
            MAX_WIND_MPS,
            true,
        ),
        (
            "wind_z_mps",
            p.wind_z_mps,
            -MAX_WIND_MPS,
            MAX_WIND_MPS,
            true,
        ),
    ];
    for (name, val, lo, hi, lo_closed) in checks {
        if let Some(x) = val {
            let above_lo = if lo_closed { x >= lo } else { x > lo };
            if !(x.is_finite() && above_lo && x <= hi) {
                let open = if lo_closed { "" } else { " (exclusive)" };
                return bad(format!(
                    "{name} must be between {lo}{open} and {hi}, got {x}"
                ));
            }
        }
    }
    Ok(())
}

impl SagittalBatch {
    /// Checks everything (models, settings, every vehicle) and lays the batch out. The
    /// models are copied in the layout the chosen path needs.
    pub fn new(
        models: &[Vehicle],
        vehicles: &[BatchVehicle],
        cfg: &BatchConfig,
    ) -> Result<Self, BatchError> {
        check_config(cfg)?;
        let path = choose_path(cfg.math)?;
        check_models(models, path)?;
        check_vehicle_count(vehicles.len())?;
        for (i, v) in vehicles.iter().enumerate() {
            check_vehicle(i, v, models.len())?;
        }
        let axes = models[0].aero.table().axes();
        let (cells, exact_models, error_mask) = if path == Path::Exact {
            let ms: Vec<AeroModel> = models.iter().map(|m| m.aero.clone()).collect();
            (None, ms, 0)
        } else {
            let t: Vec<&AeroModel> = models.iter().map(|m| &m.aero).collect();
            let c = CellTable::new(&t);
            let mask = c.error_mask;
            (Some(c), Vec::new(), mask)
        };
        // The exact path reads each model's own policies: the error mask is per model
        // there, so it is taken from model 0 only if all agree.
        let error_mask = if path == Path::Exact {
            let masks: Vec<u8> = models
                .iter()
                .map(|m| {
                    let mut e = 0;
                    for (k, a) in m.aero.table().axes().iter().enumerate() {
                        if a.policy() == OutOfGrid::Error {
                            e |= 1 << k;
                        }
                    }
                    e
                })
                .collect();
            if masks.iter().any(|&m| m != masks[0]) {
                return Err(BatchError::InvalidSetting(
                    "the models' out-of-grid `error` policies differ; give models with the same policies".into(),
                ));
            }
            masks[0]
        } else {
            error_mask
        };
        let duty_axis = axes[0].clone();
        let (duty_lo, duty_hi) = if duty_axis.policy() == OutOfGrid::Extrapolate {
            (0.0, 100.0)
        } else {
            (duty_axis.min().max(0.0), duty_axis.max().min(100.0))
        };
        let n = vehicles.len();
        let mut soa = SagittalArrays::default();
        for v in vehicles {
            let body = &models[v.model].body;
            let p = &v.params;
            let s = &v.initial;
            soa.x.push(s.x_m);
            soa.z.push(s.z_m);
            soa.u.push(s.u_mps);
            soa.w.push(s.w_mps);
            soa.theta.push(s.theta_rad);
            soa.q.push(s.q_radps);
            soa.model.push(v.model);
            soa.inv_mass.push(1.0 / p.mass_kg.unwrap_or(body.mass_kg));
            soa.inv_iyy.push(1.0 / p.iyy_kgm2.unwrap_or(body.iyy_kgm2));
            soa.gravity.push(body.gravity_mps2);
            soa.damping
                .push(p.pitch_damping_per_s.unwrap_or(body.pitch_damping_per_s));
            soa.scale_t.push(p.thrust_scale.unwrap_or(1.0));
            soa.scale_l.push(p.lift_scale.unwrap_or(1.0));
            soa.scale_m.push(p.moment_scale.unwrap_or(1.0));
            soa.wind_x.push(p.wind_x_mps.unwrap_or(0.0));
            soa.wind_z.push(p.wind_z_mps.unwrap_or(0.0));
        }
        soa.status = vec![ST_OK; n];
        soa.event_t = vec![0.0; n];
        soa.oog = vec![0; n];
        soa.ref_ua = vec![f64::NAN; n];
        soa.ref_wa = vec![f64::NAN; n];
        soa.ref_aoa = vec![f64::NAN; n];
        soa.ref_turns = vec![0; n];
        soa.ref_sin = vec![f64::NAN; n];
        soa.ref_cos = vec![f64::NAN; n];
        soa.ref_trig_turns = vec![0; n];
        soa.duty = vec![0.0; n];
        soa.duty_idx = vec![0; n];
        soa.duty_frac = vec![0.0; n];
        soa.duty_out = vec![0; n];
        let threads = Threads::new(cfg.threads, cfg.chunk_size)?;
        let mut b = Self {
            soa,
            cells,
            exact_models,
            error_mask,
            duty_axis,
            duty_lo,
            duty_hi,
            path,
            settings: SagittalSettings {
                h_s: cfg.step_s,
                first_step: 0,
                n_steps: 0,
                max_airspeed_mps: cfg.max_airspeed_mps,
                max_pitch_rate_radps: cfg.max_pitch_rate_radps,
            },
            threads,
            steps_done: 0,
        };
        let duties: Vec<f64> = vehicles.iter().map(|v| v.duty_pct).collect();
        b.set_duty(&duties)?;
        Ok(b)
    }

    /// Checks one vehicle as [`SagittalBatch::new`] does (index `index` in the errors),
    /// against a batch of `n_models` models: for callers that read vehicles from a file
    /// and report the offending row.
    pub fn check_vehicle(
        index: usize,
        vehicle: &BatchVehicle,
        n_models: usize,
    ) -> Result<(), BatchError> {
        check_vehicle(index, vehicle, n_models)
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.soa.x.len()
    }

    /// Always false: a batch has at least one vehicle.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Simulated time since the start, s (steps taken times the step).
    pub fn t_s(&self) -> f64 {
        self.steps_done as f64 * self.settings.h_s
    }

    /// RK4 steps taken since the start.
    pub fn steps_done(&self) -> u64 {
        self.steps_done
    }

    /// The arithmetic that runs: `avx2_fma`, `baseline` or `exact`.
    pub fn path(&self) -> &'static str {
        path_name(self.path)
    }

    /// Sets every vehicle's duty, percent (one value a vehicle, 0 to 100; saturated to
    /// the model's duty grid as the single-vehicle simulator does). Held until the next
    /// call.
    pub fn set_duty(&mut self, duty_pct: &[f64]) -> Result<(), BatchError> {
        if duty_pct.len() != self.len() {
            return Err(BatchError::InvalidSetting(format!(
                "set_duty got {} duties for {} vehicles",
                duty_pct.len(),
                self.len()
            )));
        }
        if let Some(i) = duty_pct
            .iter()
            .position(|d| !(d.is_finite() && (0.0..=100.0).contains(d)))
        {
            return Err(BatchError::Vehicle {
                index: i,
                what: format!("duty_pct must be between 0 and 100, got {}", duty_pct[i]),
            });
        }
        for (i, &d) in duty_pct.iter().enumerate() {
            let d = d.clamp(self.duty_lo, self.duty_hi);
            let l = self.duty_axis.locate(d);
            self.soa.duty[i] = d;
            self.soa.duty_idx[i] = l.index;
            self.soa.duty_frac[i] = l.frac;
            self.soa.duty_out[i] = l.outside as u8;
        }
        Ok(())
    }

    /// Puts vehicle `i` back at `state` and flying (a vector environment's reset); its
    /// out-of-grid count restarts at 0.
    pub fn reset_vehicle(&mut self, i: usize, state: SagittalState) -> Result<(), BatchError> {
        if i >= self.len() {
            return Err(BatchError::InvalidSetting(format!(
                "reset_vehicle {i}: the batch has {} vehicles",
                self.len()
            )));
        }
        let a = state.to_array();
        if let Some(k) = a.iter().position(|v| !v.is_finite()) {
            return Err(BatchError::Vehicle {
                index: i,
                what: format!("reset state component {k} is not finite"),
            });
        }
        let s = &mut self.soa;
        (s.x[i], s.z[i], s.u[i], s.w[i], s.theta[i], s.q[i]) = (a[0], a[1], a[2], a[3], a[4], a[5]);
        s.status[i] = ST_OK;
        s.event_t[i] = 0.0;
        s.oog[i] = 0;
        // A fresh vehicle's first step computes its angle of attack in full.
        (s.ref_ua[i], s.ref_wa[i], s.ref_aoa[i]) = (f64::NAN, f64::NAN, f64::NAN);
        s.ref_turns[i] = 0;
        (s.ref_sin[i], s.ref_cos[i]) = (f64::NAN, f64::NAN);
        s.ref_trig_turns[i] = 0;
        Ok(())
    }

    /// Gives vehicle `i` a new body (mass, inertia, gravity, damping): a vector
    /// environment's domain randomisation at a reset. The body is checked as a model's is.
    pub fn set_body(
        &mut self,
        i: usize,
        body: &crate::models::sagittal::BodyParams,
    ) -> Result<(), BatchError> {
        if i >= self.len() {
            return Err(BatchError::InvalidSetting(format!(
                "set_body {i}: the batch has {} vehicles",
                self.len()
            )));
        }
        body.validate().map_err(|e| BatchError::Vehicle {
            index: i,
            what: e.into(),
        })?;
        let s = &mut self.soa;
        s.inv_mass[i] = 1.0 / body.mass_kg;
        s.inv_iyy[i] = 1.0 / body.iyy_kgm2;
        s.gravity[i] = body.gravity_mps2;
        s.damping[i] = body.pitch_damping_per_s;
        Ok(())
    }

    /// Advances every flying vehicle by `n_steps` RK4 steps (frozen ones stay).
    pub fn step(&mut self, n_steps: u64) -> Result<(), BatchError> {
        check_step_work(n_steps, self.len())?;
        if n_steps == 0 {
            return Ok(());
        }
        let mut s = self.settings;
        s.first_step = self.steps_done;
        s.n_steps = n_steps;
        let lk = match &self.cells {
            Some(c) => Lookup::Cells(c),
            None => Lookup::Models(&self.exact_models, self.error_mask),
        };
        self.threads.run(&mut self.soa, self.path, lk, &s);
        self.steps_done += n_steps;
        Ok(())
    }

    /// Horizontal positions, m, one a vehicle.
    pub fn x_m(&self) -> &[f64] {
        &self.soa.x
    }
    /// Heights (up positive), m.
    pub fn z_m(&self) -> &[f64] {
        &self.soa.z
    }
    /// Body-x velocities, m/s.
    pub fn u_mps(&self) -> &[f64] {
        &self.soa.u
    }
    /// Body-z velocities (down positive), m/s.
    pub fn w_mps(&self) -> &[f64] {
        &self.soa.w
    }
    /// Pitch angles, rad.
    pub fn theta_rad(&self) -> &[f64] {
        &self.soa.theta
    }
    /// Pitch rates, rad/s.
    pub fn q_radps(&self) -> &[f64] {
        &self.soa.q
    }
    /// The duties flown (after saturation), percent.
    pub fn duty_pct(&self) -> &[f64] {
        &self.soa.duty
    }
    /// Look-ups outside the grid so far, per vehicle.
    pub fn out_of_grid_lookups(&self) -> &[u64] {
        &self.soa.oog
    }

    /// Vehicle `i`'s state.
    pub fn state(&self, i: usize) -> SagittalState {
        let s = &self.soa;
        SagittalState {
            x_m: s.x[i],
            z_m: s.z[i],
            u_mps: s.u[i],
            w_mps: s.w[i],
            theta_rad: s.theta[i],
            q_radps: s.q[i],
        }
    }

    /// Whether vehicle `i` still flies.
    pub fn is_flying(&self, i: usize) -> bool {
        self.soa.status[i] == ST_OK
    }

    /// Every vehicle's status.
    pub fn statuses(&self) -> Vec<VehicleStatus> {
        (0..self.len()).map(|i| self.status(i)).collect()
    }

    /// Vehicle `i`'s status (panics for an index outside the batch, as a slice does).
    pub fn status(&self, i: usize) -> VehicleStatus {
        VehicleStatus::from_code(self.soa.status[i], self.soa.event_t[i])
    }
}

/// Flies every vehicle from its initial state for `cfg.duration_s` at its own duty.
///
/// Checks the models, the settings, every vehicle and what they imply (vehicle-steps,
/// recorded samples, memory) against `crate::limits` before the first step.
pub fn fly_sagittal_batch(
    models: &[Vehicle],
    vehicles: &[BatchVehicle],
    cfg: &BatchConfig,
) -> Result<BatchRun, BatchError> {
    check_config(cfg)?;
    let h = cfg.step_s;
    if cfg.duration_s < h {
        return Err(BatchError::InvalidSetting(format!(
            "duration_s {} is shorter than one step ({h} s)",
            cfg.duration_s
        )));
    }
    let n_steps = (cfg.duration_s / h).round();
    let work = n_steps * vehicles.len() as f64;
    if work > crate::limits::MAX_BATCH_VEHICLE_STEPS {
        return Err(BatchError::InvalidSetting(format!(
            "{} vehicles for {} s at {h} s are {} vehicle-steps; the limit is {} (limits::MAX_BATCH_VEHICLE_STEPS)",
            vehicles.len(),
            cfg.duration_s,
            crate::limits::human_count(work),
            crate::limits::human_count(crate::limits::MAX_BATCH_VEHICLE_STEPS)
        )));
    }
    let n_steps = n_steps as u64;
    let every = match cfg.record_every_s {
        None => None,
        Some(r) => {
            if !(r.is_finite() && r > 0.0) {
                return Err(BatchError::InvalidSetting(format!(
                    "record_every_s must be a positive number, got {r}"
                )));
            }
            if r < h * (1.0 - 1e-9) {
                return Err(BatchError::InvalidSetting(format!(
                    "record_every_s {r} is shorter than the step ({h} s); it cannot be obeyed"
                )));
            }
            let every = ((r / h).round() as u64).max(1);
            let samples = ((n_steps / every) as f64 + 2.0) * vehicles.len() as f64;
            if samples > crate::limits::MAX_BATCH_RECORDED_SAMPLES {
                return Err(BatchError::InvalidSetting(format!(
                    "recording {} vehicles every {r} s for {} s is {} samples; the limit is {} (limits::MAX_BATCH_RECORDED_SAMPLES): record fewer vehicles or less often",
                    vehicles.len(),
                    cfg.duration_s,
                    crate::limits::human_count(samples),
                    crate::limits::human_count(crate::limits::MAX_BATCH_RECORDED_SAMPLES)
                )));
            }
            Some(every)
        }
    };
    let mut b = SagittalBatch::new(models, vehicles, cfg)?;
    let trajectories = match every {
        None => {
            b.step(n_steps)?;
            None
        }
        Some(every) => {
            let n = b.len();
            let mut t_s = vec![0.0];
            let mut states: Vec<Vec<SagittalState>> = (0..n).map(|i| vec![b.state(i)]).collect();
            let mut done = 0;
            while done < n_steps {
                let k = every.min(n_steps - done);
                b.step(k)?;
                done += k;
                t_s.push(done as f64 * h);
                for (i, st) in states.iter_mut().enumerate() {
                    if b.is_flying(i) {
                        st.push(b.state(i));
                    }
                }
            }
            Some(Trajectories { t_s, states })
        }
    };
    Ok(BatchRun {
        final_states: (0..b.len()).map(|i| b.state(i)).collect(),
        status: b.statuses(),
        out_of_grid_lookups: b.soa.oog.clone(),
        duty_pct: b.soa.duty.clone(),
        trajectories,
        steps: n_steps,
        path: b.path(),
    })
}
