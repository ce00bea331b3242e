//! The sagittal simulation loop (report Figure 1.2): controller, aerodynamics, body
//! dynamics, integrator.

pub mod batch;
pub mod three_d;

use serde::Serialize;
use thiserror::Error;

use crate::control::ControlError;
use crate::control::Controller;
use crate::integrate::IntegrateError;
use crate::integrate::Integrator;
use crate::models::aero::OutOfGridCounts;
use crate::models::sagittal::AeroForces;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;

/// Settings of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimConfig {
    /// Simulated time, s. Default 15 (the report's Figures 3.1 to 3.4).
    pub duration_s: f64,
    /// Integrator. Default RK4 at 1 ms (the report's 1 kHz).
    pub integrator: Integrator,
    /// Controller period, s; the duty is held between calls. Default 0.001.
    pub control_period_s: f64,
    /// Interval between recorded samples, s. Default 0.01.
    pub record_every_s: f64,
    /// Ground height, m; the run stops when the vehicle descends through it. Default
    /// `None` (no ground, as in the report's Figure 3.1 where z goes negative).
    pub ground_z_m: Option<f64>,
    /// Airspeed above which the run is declared divergent, m/s. Default 50.
    pub max_airspeed_mps: f64,
    /// Pitch rate above which the run is declared divergent, rad/s. Default 200.
    pub max_pitch_rate_radps: f64,
    /// Range the controller's commands are saturated to. Default
    /// [`DutyLimits::ModelGrid`].
    pub duty_limits: DutyLimits,
}

/// Where a controller's duty commands are saturated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DutyLimits {
    /// To the model's duty grid (within 0 to 100 %), unless the model extrapolates in
    /// duty, where only 0 to 100 % applies. Outside the grid a clamping table repeats
    /// its edge values, so the flight is the same; the recorded duty is what was flown.
    #[default]
    ModelGrid,
    /// To the physical 0 to 100 % only; commands outside the grid are flown as the
    /// model's duty policy says and counted in [`DutySaturation`] (the controller
    /// comparison measures them as constraint violations).
    Physical,
}

/// How often the controller's commands were saturated or left the duty grid.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct DutySaturation {
    /// Lowest duty of the model's grid, percent.
    pub grid_min_pct: f64,
    /// Highest duty of the model's grid, percent.
    pub grid_max_pct: f64,
    /// Control steps whose command was below the lower limit (saturated to it under
    /// [`DutyLimits::ModelGrid`], flown below the grid under [`DutyLimits::Physical`]).
    pub below_steps: u64,
    /// Control steps whose command was above the upper limit.
    pub above_steps: u64,
    /// Lower limit the commands were saturated to, percent.
    pub low_limit_pct: f64,
    /// Upper limit the commands were saturated to, percent.
    pub high_limit_pct: f64,
    /// Control steps in the flight.
    pub control_steps: u64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            duration_s: 15.0,
            integrator: Integrator::default(),
            control_period_s: 1e-3,
            record_every_s: 0.01,
            ground_z_m: None,
            max_airspeed_mps: 50.0,
            max_pitch_rate_radps: 200.0,
            duty_limits: DutyLimits::ModelGrid,
        }
    }
}

impl SimConfig {
    /// Checks every setting and what it implies before a flight starts: positive,
    /// finite times, whole control and record intervals of at least one step, and the
    /// flight's steps and recorded rows against [`crate::limits::MAX_SIM_STEPS`] and
    /// [`crate::limits::MAX_RECORDED_ROWS`]; also the body and the initial state.
    pub fn check(&self, vehicle: &Vehicle, initial: &SagittalState) -> Result<(), SimError> {
        use crate::limits::human_bytes;
        use crate::limits::human_count;
        use crate::limits::SimBudget;
        use crate::limits::MAX_RECORDED_ROWS;
        use crate::limits::MAX_SIM_STEPS;
        let bad = |m: String| Err(SimError::InvalidSetting(m));
        self.integrator.validate()?;
        vehicle
            .body
            .validate()
            .map_err(|e| SimError::InvalidSetting(e.into()))?;
        let h = self.integrator.sample_step_s();
        for (name, v) in [
            ("duration_s", self.duration_s),
            ("control_period_s", self.control_period_s),
            ("record_every_s", self.record_every_s),
            ("max_airspeed_mps", self.max_airspeed_mps),
            ("max_pitch_rate_radps", self.max_pitch_rate_radps),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} must be a positive number, got {v}"));
            }
        }
        if self.duration_s < h {
            return bad(format!(
                "duration_s {} is shorter than one step ({h} s)",
                self.duration_s
            ));
        }
        for (name, v) in [
            ("control_period_s", self.control_period_s),
            ("record_every_s", self.record_every_s),
        ] {
            if v < h * (1.0 - 1e-9) {
                return bad(format!(
                    "{name} {v} is shorter than the step ({h} s); it cannot be obeyed"
                ));
            }
        }
        if let Some(zg) = self.ground_z_m {
            if !zg.is_finite() {
                return bad(format!("ground_z_m must be a finite height, got {zg}"));
            }
            if zg > initial.z_m {
                return bad(format!(
                    "ground_z_m {zg} is above the initial height z_m {}: the run starts under the ground",
                    initial.z_m
                ));
            }
        }
        for (name, v) in [
            ("x_m", initial.x_m),
            ("z_m", initial.z_m),
            ("u_mps", initial.u_mps),
            ("w_mps", initial.w_mps),
            ("theta_rad", initial.theta_rad),
            ("q_radps", initial.q_radps),
        ] {
            if !v.is_finite() {
                return bad(format!("initial state {name} must be finite, got {v}"));
            }
        }
        let b = SimBudget::of(self.duration_s, h, self.record_every_s);
        if !b.within_limits() {
            return bad(format!(
                "duration_s {} at a step of {h} s is {} steps and {} recorded rows (about {}); the limits are {} steps and {} rows: raise record_every_s or shorten the flight",
                self.duration_s,
                human_count(b.steps),
                human_count(b.rows),
                human_bytes(b.bytes()),
                human_count(MAX_SIM_STEPS as f64),
                human_count(MAX_RECORDED_ROWS as f64),
            ));
        }
        Ok(())
    }
}

/// One recorded sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Time, s.
    pub t_s: f64,
    /// State.
    pub state: SagittalState,
    /// Duty cycle applied (after saturation), percent.
    pub duty_pct: f64,
    /// Aerodynamic forces at this state and duty.
    pub forces: AeroForces,
}

/// Why a run ended without error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Termination {
    /// Ran for the full duration.
    Completed,
    /// Descended through the ground plane at `t_s`.
    GroundContact {
        /// Time of contact (linear interpolation inside the step), s.
        t_s: f64,
    },
}

/// A finished run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimOutcome {
    /// Recorded samples, including t = 0 and the final state.
    pub samples: Vec<Sample>,
    /// Out-of-grid look-ups over the whole run (every integrator stage counts).
    pub out_of_grid: OutOfGridCounts,
    /// Controller outputs that had to be saturated to 0 to 100 %.
    pub saturated_commands: u64,
    /// Controller outputs against the duty grid and the saturation limits.
    pub duty_saturation: DutySaturation,
    /// How the run ended.
    pub termination: Termination,
}

/// Errors that stop a simulation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// Invalid settings.
    #[error("invalid simulation setting: {0}")]
    InvalidSetting(String),
    /// The integrator failed (NaN, step collapse).
    #[error(transparent)]
    Integrate(#[from] IntegrateError),
    /// The state left the physical range.
    #[error("simulation diverged at t = {t_s:.3} s: {what}")]
    Diverged {
        /// Time, s.
        t_s: f64,
        /// What exceeded its bound.
        what: String,
    },
    /// A look-up left the grid on an axis whose policy is `error`.
    #[error("look-up outside the model grid at t = {t_s:.3} s on axis `{axis}` (value {value}, grid {min} to {max}); the model's policy for this axis is `error`")]
    OutOfGrid {
        /// Time, s.
        t_s: f64,
        /// Axis name.
        axis: String,
        /// The coordinate, in the axis unit (percent, degrees, m/s).
        value: f64,
        /// Axis minimum, same unit.
        min: f64,
        /// Axis maximum, same unit.
        max: f64,
    },
    /// The controller failed or returned NaN.
    #[error(transparent)]
    Control(#[from] ControlError),
}

/// Runs one flight from `initial` under `controller`.
pub fn simulate(
    vehicle: &Vehicle,
    controller: &mut dyn Controller,
    initial: SagittalState,
    cfg: &SimConfig,
) -> Result<SimOutcome, SimError> {
    let mut samples = Vec::new();
    let mut out = simulate_into(vehicle, controller, initial, cfg, &mut |s| samples.push(*s))?;
    out.samples = samples;
    Ok(out)
}

/// [`simulate`] that hands each recorded sample to `sink` as it is taken instead of
/// keeping them: memory stays bounded however long the flight (a caller streams them to
/// a file). The returned outcome's `samples` holds only the final sample.
pub fn simulate_into(
    vehicle: &Vehicle,
    controller: &mut dyn Controller,
    initial: SagittalState,
    cfg: &SimConfig,
    sink: &mut dyn FnMut(&Sample),
) -> Result<SimOutcome, SimError> {
    cfg.check(vehicle, &initial)?;
    let h = cfg.integrator.sample_step_s();
    let n_steps = (cfg.duration_s / h).round() as u64;
    let control_every = ((cfg.control_period_s / h).round() as u64).max(1);
    let record_every = ((cfg.record_every_s / h).round() as u64).max(1);
    let duty_axis = &vehicle.aero.table().axes()[0];
    let (grid_lo, grid_hi) = (duty_axis.min(), duty_axis.max());
    let (lo, hi) = match cfg.duty_limits {
        DutyLimits::ModelGrid
            if duty_axis.policy() != crate::models::aero::OutOfGrid::Extrapolate =>
        {
            (grid_lo.max(0.0), grid_hi.min(100.0))
        }
        _ => (0.0, 100.0),
    };
    let mut sat_counts = DutySaturation {
        grid_min_pct: grid_lo,
        grid_max_pct: grid_hi,
        low_limit_pct: lo,
        high_limit_pct: hi,
        ..DutySaturation::default()
    };

    let mut y = initial.to_array();
    let mut counts = OutOfGridCounts::default();
    let mut saturated = 0u64;
    let mut duty = 0.0;
    let mut last: Option<Sample> = None;
    let mut termination = Termination::Completed;

    let mut record = |t: f64, y: &[f64; 6], duty: f64| {
        let (_, f, _) = vehicle.derivative(duty, y);
        let s = Sample {
            t_s: t,
            state: SagittalState::from_array(y),
            duty_pct: duty,
            forces: f,
        };
        sink(&s);
        last = Some(s);
    };

    let kernel = vehicle.kernel();
    for step in 0..n_steps {
        let t = step as f64 * h;
        if step % control_every == 0 {
            let cmd = controller.duty_pct(t, &SagittalState::from_array(&y))?;
            if cmd.is_nan() {
                return Err(ControlError::Failed {
                    t_s: t,
                    reason: "commanded duty is NaN".into(),
                }
                .into());
            }
            if cmd.clamp(0.0, 100.0) != cmd {
                saturated += 1;
            }
            sat_counts.control_steps += 1;
            let below = if cfg.duty_limits == DutyLimits::Physical {
                grid_lo
            } else {
                lo
            };
            let above = if cfg.duty_limits == DutyLimits::Physical {
                grid_hi
            } else {
                hi
            };
            if cmd < below {
                sat_counts.below_steps += 1;
            } else if cmd > above {
                sat_counts.above_steps += 1;
            }
            duty = cmd.clamp(lo, hi);
        }
        if step % record_every == 0 {
            record(t, &y, duty);
        }
        let mut err_flags = 0u8;
        let mut err_x = [0.0; 3];
        let mut on_outside = |flags: u8, x: [f64; 3]| {
            counts.record(flags, x, &vehicle.aero);
            let e = vehicle.aero.error_axes(flags);
            if e != 0 && err_flags == 0 {
                err_flags = e;
                err_x = x;
            }
        };
        let prev = y;
        let mut f = |_t: f64, s: &[f64; 6]| {
            let (d, _, flags) = kernel.derivative(duty, s);
            if flags != 0 {
                on_outside(
                    flags,
                    [duty, s[3].atan2(s[2]), (s[2] * s[2] + s[3] * s[3]).sqrt()],
                );
            }
            d
        };
        y = cfg.integrator.advance(&mut f, t, &y, h)?;
        if err_flags != 0 {
            return Err(out_of_grid_error(vehicle, t, err_flags, err_x));
        }
        let t_next = t + h;
        let airspeed = y[2].hypot(y[3]);
        if airspeed > cfg.max_airspeed_mps {
            return Err(SimError::Diverged {
                t_s: t_next,
                what: format!(
                    "airspeed {airspeed:.2} m/s exceeds {} m/s",
                    cfg.max_airspeed_mps
                ),
            });
        }
        if y[5].abs() > cfg.max_pitch_rate_radps {
            return Err(SimError::Diverged {
                t_s: t_next,
                what: format!(
                    "pitch rate {:.1} deg/s exceeds {:.1} deg/s",
                    y[5].to_degrees(),
                    cfg.max_pitch_rate_radps.to_degrees()
                ),
            });
        }
        if let Some(zg) = cfg.ground_z_m {
            if y[1] < zg && prev[1] >= zg {
                let frac = (prev[1] - zg) / (prev[1] - y[1]);
                termination = Termination::GroundContact { t_s: t + frac * h };
                record(t_next, &y, duty);
                break;
            }
        }
        if step + 1 == n_steps {
            record(t_next, &y, duty);
        }
    }
    Ok(SimOutcome {
        samples: last.into_iter().collect(),
        out_of_grid: counts,
        saturated_commands: saturated,
        duty_saturation: sat_counts,
        termination,
    })
}

fn out_of_grid_error(vehicle: &Vehicle, t_s: f64, flags: u8, x: [f64; 3]) -> SimError {
    let axes = vehicle.aero.table().axes();
    let k = (0..3).find(|k| flags & (1 << k) != 0).unwrap_or(0);
    let (name, scale) = match k {
        0 => ("duty_pct", 1.0),
        1 => ("aoa_deg", 180.0 / std::f64::consts::PI),
        _ => ("airspeed_mps", 1.0),
    };
    SimError::OutOfGrid {
        t_s,
        axis: name.into(),
        value: x[k] * scale,
        min: axes[k].min() * scale,
        max: axes[k].max() * scale,
    }
}
