//! Controller comparison: four tasks, each a scenario, flown on the nonlinear model by
//! any [`Controller`], with the same measures for all.
//!
//! Tasks (defaults in [`TaskSettings`]):
//! - hold altitude from the report's hand launch (0.85 m/s, 40 degrees pitch);
//! - step the altitude 0.5 m up from level trim;
//! - step the airspeed from level trim (1.30 m/s) to 1.20 m/s on the low-duty branch
//!   (altitude free: with one input, level flight has one speed);
//! - recover from a 300 deg/s pitch-rate kick at level trim, holding altitude.
//!
//! A user's controller runs through the same scenarios with [`run_all`]; the built-in
//! PID, LQR and MPC with [`run_builtin`].

use serde::Serialize;
use thiserror::Error;

use crate::analysis::envelope::duty_scan;
use crate::analysis::envelope::trims_meeting;
use crate::analysis::envelope::TrimCondition;
use crate::analysis::linear::ControlStates;
use crate::analysis::linear::LinearModel;
use crate::analysis::trim::TrimPoint;
use crate::control::airspeed::PiAirspeedHold;
use crate::control::lqr::DesignError;
use crate::control::lqr::LqrController;
use crate::control::lqr::LqrDesign;
use crate::control::lqr::LqrKind;
use crate::control::lqr::LqrWeights;
use crate::control::mpc::MpcController;
use crate::control::mpc::MpcSettings;
use crate::control::mpc::SolveStats;
use crate::control::Controller;
use crate::control::PidAltitudeHold;
use crate::integrate::Integrator;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::sim::simulate;
use crate::sim::Sample;
use crate::sim::SimConfig;

/// The four comparison tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// Hold z = 0 from the report's launch condition.
    HoldAltitude,
    /// Climb to a new altitude from level trim.
    AltitudeStep,
    /// Change airspeed from level trim to a slower trim.
    SpeedStep,
    /// Recover from a pitch-rate kick at level trim, holding altitude.
    PitchDisturbance,
}

impl Task {
    /// All tasks, in report order.
    pub const ALL: [Task; 4] = [
        Task::HoldAltitude,
        Task::AltitudeStep,
        Task::SpeedStep,
        Task::PitchDisturbance,
    ];

    /// Machine name (file names, CSV).
    pub fn name(self) -> &'static str {
        match self {
            Task::HoldAltitude => "hold_altitude",
            Task::AltitudeStep => "altitude_step",
            Task::SpeedStep => "speed_step",
            Task::PitchDisturbance => "pitch_disturbance",
        }
    }

    /// Human title.
    pub fn title(self) -> &'static str {
        match self {
            Task::HoldAltitude => "Hold altitude from the hand launch",
            Task::AltitudeStep => "Step to a new altitude",
            Task::SpeedStep => "Step to a new airspeed",
            Task::PitchDisturbance => "Recover from a pitch disturbance",
        }
    }
}

/// Settings of the task suite.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskSettings {
    /// Altitude step, m. Default 0.5.
    pub altitude_step_m: f64,
    /// Target airspeed of the speed step, m/s. Default 1.20.
    pub target_airspeed_mps: f64,
    /// Pitch-rate kick of the disturbance task, rad/s. Default 300 deg/s (a gust or a
    /// collision; the pitch damping takes most of it out within a tenth of a second).
    pub pitch_kick_radps: f64,
    /// Flight time of each task, s. Default 15.
    pub duration_s: f64,
    /// Controller period for every controller, s. Default 0.02 (50 Hz).
    pub control_period_s: f64,
    /// Duty rate limit counted as a constraint, %/s (the MPC's default). Default 250.
    pub rate_limit_pct_per_s: f64,
}

impl Default for TaskSettings {
    fn default() -> Self {
        Self {
            altitude_step_m: 0.5,
            target_airspeed_mps: 1.2,
            pitch_kick_radps: 300f64.to_radians(),
            duration_s: 15.0,
            control_period_s: 0.02,
            rate_limit_pct_per_s: 250.0,
        }
    }
}

/// Errors setting up the comparison.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CompareError {
    /// A task's trim does not exist.
    #[error("task `{task}`: {reason}")]
    NoTrim {
        /// Task name.
        task: &'static str,
        /// Why.
        reason: String,
    },
    /// A controller could not be designed.
    #[error("controller `{controller}` for task `{task}`")]
    Design {
        /// Controller name.
        controller: String,
        /// Task name.
        task: &'static str,
        /// The design error.
        source: DesignError,
    },
    /// Invalid settings.
    #[error("invalid comparison setting: {0}")]
    InvalidSetting(String),
}

/// One task, ready to fly.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scenario {
    /// Which task.
    pub task: Task,
    /// Initial state.
    pub initial: SagittalState,
    /// The trim the task ends at, and the one linear controllers are designed about.
    pub design_trim: TrimPoint,
    /// Altitude set-point, m, for altitude tasks.
    pub target_z_m: Option<f64>,
    /// Airspeed set-point, m/s, for the speed task.
    pub target_airspeed_mps: Option<f64>,
    /// Flight time, s.
    pub duration_s: f64,
    /// Controller period, s.
    pub control_period_s: f64,
    /// Duty rate limit counted as a constraint, %/s.
    pub rate_limit_pct_per_s: f64,
    /// Lowest duty of the model's grid, percent (commands below it are counted).
    pub grid_duty_min_pct: f64,
    /// Duty flown before t = 0 (the initial trim's), percent; `None` for the hand launch.
    pub initial_duty_pct: Option<f64>,
}

impl Scenario {
    /// The states a linear controller should feed back: with z for altitude tasks.
    pub fn control_states(&self) -> ControlStates {
        if self.target_z_m.is_some() {
            ControlStates::AttitudeAltitude
        } else {
            ControlStates::Attitude
        }
    }

    /// The tracked output at `s` (altitude or airspeed) and its name with unit.
    pub fn tracked(&self, s: &SagittalState) -> f64 {
        if self.target_z_m.is_some() {
            s.z_m
        } else {
            s.airspeed_mps()
        }
    }

    /// Name and unit of the tracked output.
    pub fn tracked_label(&self) -> &'static str {
        if self.target_z_m.is_some() {
            "z_m"
        } else {
            "airspeed_mps"
        }
    }

    /// Set-point of the tracked output.
    pub fn reference(&self) -> f64 {
        self.target_z_m.or(self.target_airspeed_mps).unwrap_or(0.0)
    }

    /// The simulation settings of the task (RK4 at 1 ms as in the report).
    pub fn sim_config(&self) -> SimConfig {
        SimConfig {
            duration_s: self.duration_s,
            integrator: Integrator::default(),
            control_period_s: self.control_period_s,
            record_every_s: 0.01,
            // Commands below the grid are measured as constraint violations.
            duty_limits: crate::sim::DutyLimits::Physical,
            ..SimConfig::default()
        }
    }
}

/// Builds the four scenarios on `v`.
pub fn scenarios(v: &Vehicle, s: &TaskSettings) -> Result<Vec<Scenario>, CompareError> {
    for (name, x) in [
        ("duration_s", s.duration_s),
        ("control_period_s", s.control_period_s),
        ("rate_limit_pct_per_s", s.rate_limit_pct_per_s),
        ("target_airspeed_mps", s.target_airspeed_mps),
    ] {
        if !(x.is_finite() && x > 0.0) {
            return Err(CompareError::InvalidSetting(format!(
                "{name} must be positive, got {x}"
            )));
        }
    }
    let bad = |m: String| Err(CompareError::InvalidSetting(m));
    let limits = SimConfig::default();
    if !(s.altitude_step_m.is_finite() && s.altitude_step_m.abs() <= crate::limits::MAX_POSITION_M)
    {
        return bad(format!(
            "altitude_step_m must be a finite step of at most {} m, got {}",
            crate::limits::MAX_POSITION_M,
            s.altitude_step_m
        ));
    }
    if s.target_airspeed_mps > limits.max_airspeed_mps {
        return bad(format!(
            "target_airspeed_mps {} is above the divergence bound of {} m/s",
            s.target_airspeed_mps, limits.max_airspeed_mps
        ));
    }
    if !(s.pitch_kick_radps.is_finite() && s.pitch_kick_radps.abs() <= limits.max_pitch_rate_radps)
    {
        return bad(format!(
            "pitch_kick_radps must be finite and at most the divergence bound of {} rad/s, got {}",
            limits.max_pitch_rate_radps, s.pitch_kick_radps
        ));
    }
    let h = limits.integrator.sample_step_s();
    if s.control_period_s < h * (1.0 - 1e-9) {
        return bad(format!(
            "control_period_s {} is shorter than the {h} s step",
            s.control_period_s
        ));
    }
    // Twelve flights (four tasks, three controllers) are held in memory together.
    let b = crate::limits::SimBudget::of(s.duration_s, h, 0.01);
    let flights = 12.0;
    if b.steps > crate::limits::MAX_SIM_STEPS as f64
        || b.rows * flights > crate::limits::MAX_RECORDED_ROWS as f64
    {
        return bad(format!(
            "duration_s {} is {} steps per flight and {} recorded rows over the 12 flights (about {}); the limits are {} steps per flight and {} rows",
            s.duration_s,
            crate::limits::human_count(b.steps),
            crate::limits::human_count(b.rows * flights),
            crate::limits::human_bytes(b.bytes() * flights),
            crate::limits::human_count(crate::limits::MAX_SIM_STEPS as f64),
            crate::limits::human_count(crate::limits::MAX_RECORDED_ROWS as f64),
        ));
    }
    let scan = duty_scan(v);
    let conds = [
        TrimCondition::FlightPath { rad: 0.0 },
        TrimCondition::Airspeed {
            mps: s.target_airspeed_mps,
        },
    ];
    let rows = trims_meeting(v, &scan, &conds);
    let level = rows[0]
        .trims
        .iter()
        .find(|t| t.passively_stable)
        .or(rows[0].trims.first())
        .cloned()
        .ok_or_else(|| CompareError::NoTrim {
            task: "level flight",
            reason: rows[0].reason.clone().unwrap_or_default(),
        })?;
    // The slower trim closest in duty below the level one, else the closest at all.
    let speed = rows[1]
        .trims
        .iter()
        .filter(|t| t.duty_pct < level.duty_pct)
        .max_by(|a, b| a.duty_pct.total_cmp(&b.duty_pct))
        .or_else(|| {
            rows[1].trims.iter().min_by(|a, b| {
                (a.duty_pct - level.duty_pct)
                    .abs()
                    .total_cmp(&(b.duty_pct - level.duty_pct).abs())
            })
        })
        .cloned()
        .ok_or_else(|| CompareError::NoTrim {
            task: Task::SpeedStep.name(),
            reason: rows[1].reason.clone().unwrap_or_default(),
        })?;
    let grid_duty_min_pct = v.aero.table().axes()[0].min();
    let d_level = level.duty_pct;
    let base = |task, initial, design_trim, z: Option<f64>, vv: Option<f64>| Scenario {
        task,
        initial,
        design_trim,
        target_z_m: z,
        target_airspeed_mps: vv,
        duration_s: s.duration_s,
        control_period_s: s.control_period_s,
        rate_limit_pct_per_s: s.rate_limit_pct_per_s,
        grid_duty_min_pct,
        initial_duty_pct: (task != Task::HoldAltitude).then_some(d_level),
    };
    let mut kicked = level.state();
    kicked.q_radps += s.pitch_kick_radps;
    Ok(vec![
        base(
            Task::HoldAltitude,
            SagittalState::report_initial(),
            level.clone(),
            Some(0.0),
            None,
        ),
        base(
            Task::AltitudeStep,
            level.state(),
            level.clone(),
            Some(s.altitude_step_m),
            None,
        ),
        base(
            Task::SpeedStep,
            level.state(),
            speed,
            None,
            Some(s.target_airspeed_mps),
        ),
        base(Task::PitchDisturbance, kicked, level, Some(0.0), None),
    ])
}

/// Measures of one flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// 10 to 90 % rise time of a step task, s (`None` for regulation tasks, or if the
    /// output never got there).
    pub rise_time_s: Option<f64>,
    /// Overshoot beyond the set-point in percent of the step (step tasks).
    pub overshoot_pct: Option<f64>,
    /// Largest |output - set-point| after the start, in the output's unit (m or m/s).
    pub peak_error: f64,
    /// Time after which the output stays within `settle_band` of the set-point, s;
    /// `None` if it is outside the band at the end.
    pub settling_time_s: Option<f64>,
    /// The settling band: 5 % of the step, or 2.5 cm for altitude regulation.
    pub settle_band: f64,
    /// |output - set-point| at the end.
    pub final_error: f64,
    /// RMS of the duty's deviation from the task's final trim duty, percent.
    pub effort_rms_pct: f64,
    /// Total duty travel sum |delta duty|, percent.
    pub duty_travel_pct: f64,
    /// Control steps at 0 or 100 % (saturated to the physical range), plus commands the
    /// simulator had to saturate.
    pub saturated_steps: u64,
    /// Duty changes faster than the rate limit.
    pub rate_violations: u64,
    /// Control steps with the duty below the model grid (where the tables only repeat
    /// their edge values).
    pub below_grid_steps: u64,
    /// `rate_violations + below_grid_steps` plus commands outside 0 to 100 %.
    pub constraint_violations: u64,
    /// Out-of-grid look-ups of the whole flight (all axes, all integrator stages).
    pub out_of_grid_lookups: u64,
}

/// One controller flown through one task.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskRun {
    /// The task.
    pub task: Task,
    /// Controller name.
    pub controller: String,
    /// Recorded samples (empty when the simulation stopped with an error).
    pub samples: Vec<Sample>,
    /// Why the flight counts as diverged, if it does: a simulation error (divergence,
    /// NaN, controller failure), the output leaving the task's envelope (3 m of
    /// altitude error, 0.5 m/s of airspeed error, or 60 degrees from the trim pitch), or
    /// ending farther from the set-point than 1.5 times the initial error and 10 times
    /// the settling band.
    pub diverged: Option<String>,
    /// Measures (present whenever samples are).
    pub metrics: Option<Metrics>,
    /// MPC solve statistics, for the MPC.
    pub solve_stats: Option<SolveStats>,
}

/// Flies `controller` through `sc` and measures the flight.
pub fn run_scenario(
    v: &Vehicle,
    sc: &Scenario,
    controller_name: &str,
    controller: &mut dyn Controller,
) -> TaskRun {
    let mut run = TaskRun {
        task: sc.task,
        controller: controller_name.into(),
        samples: Vec::new(),
        diverged: None,
        metrics: None,
        solve_stats: None,
    };
    match simulate(v, controller, sc.initial, &sc.sim_config()) {
        Err(e) => run.diverged = Some(e.to_string()),
        Ok(out) => {
            let r = sc.reference();
            let limit = if sc.target_z_m.is_some() { 3.0 } else { 0.5 };
            if let Some(p) = out.samples.iter().find(|p| {
                (sc.tracked(&p.state) - r).abs() > limit
                    || (p.state.theta_rad - sc.design_trim.pitch_rad).abs() > 60f64.to_radians()
            }) {
                run.diverged = Some(format!(
                    "left the task envelope at t = {:.2} s ({} = {:.3}, pitch {:.1} deg)",
                    p.t_s,
                    sc.tracked_label(),
                    sc.tracked(&p.state),
                    p.state.theta_rad.to_degrees()
                ));
            }
            let m = measure(
                sc,
                &out.samples,
                out.saturated_commands,
                out.out_of_grid.total(),
            );
            let e0 = out
                .samples
                .first()
                .map_or(0.0, |p| (sc.tracked(&p.state) - r).abs());
            if run.diverged.is_none() && m.final_error > (1.5 * e0).max(10.0 * m.settle_band) {
                run.diverged = Some(format!(
                    "ended farther from the set-point than it started ({} error {:.3} at the end, {:.3} at the start)",
                    sc.tracked_label(),
                    m.final_error,
                    e0
                ));
            }
            run.metrics = Some(m);
            run.samples = out.samples;
        }
    }
    run
}

fn measure(sc: &Scenario, samples: &[Sample], sim_saturated: u64, oog: u64) -> Metrics {
    let r = sc.reference();
    let y: Vec<f64> = samples.iter().map(|p| sc.tracked(&p.state)).collect();
    let y0 = y.first().copied().unwrap_or(r);
    let step = r - y0;
    let is_step = matches!(sc.task, Task::AltitudeStep | Task::SpeedStep) && step.abs() > 1e-9;
    let band = if is_step {
        0.05 * step.abs()
    } else if sc.target_z_m.is_some() {
        0.025
    } else {
        0.005
    };
    let t = |i: usize| samples[i].t_s;
    let (mut rise, mut overshoot) = (None, None);
    if is_step {
        let frac = |yy: f64| (yy - y0) / step;
        let t10 = y.iter().position(|&yy| frac(yy) >= 0.1);
        let t90 = y.iter().position(|&yy| frac(yy) >= 0.9);
        if let (Some(a), Some(b)) = (t10, t90) {
            rise = Some(t(b) - t(a));
        }
        let peak = y
            .iter()
            .map(|&yy| frac(yy))
            .fold(f64::NEG_INFINITY, f64::max);
        overshoot = Some(100.0 * (peak - 1.0).max(0.0));
    }
    let err: Vec<f64> = y.iter().map(|yy| (yy - r).abs()).collect();
    let peak_error = err.iter().copied().fold(0.0, f64::max);
    let final_error = err.last().copied().unwrap_or(0.0);
    let settling = match err.iter().rposition(|&e| e > band) {
        None => Some(0.0),
        Some(i) if i + 1 < samples.len() => Some(t(i + 1)),
        Some(_) => None,
    };
    let d_trim = sc.design_trim.duty_pct;
    let n = samples.len().max(1) as f64;
    let effort = (samples
        .iter()
        .map(|p| (p.duty_pct - d_trim).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    // Duty is held between control steps, so the control-step values are the samples at
    // the control instants; the recorder runs at least as fast.
    let every = ((sc.control_period_s / 0.01).round() as usize).max(1);
    let duties: Vec<f64> = samples.iter().step_by(every).map(|p| p.duty_pct).collect();
    let travel: f64 = duties.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    let step_max = sc.rate_limit_pct_per_s * sc.control_period_s.max(0.01 * every as f64) + 1e-9;
    // The first command is compared with the duty flown before the start, if any.
    let mut prev = sc
        .initial_duty_pct
        .unwrap_or_else(|| duties.first().copied().unwrap_or(d_trim));
    let mut rate = 0;
    for &d in &duties {
        if (d - prev).abs() > step_max {
            rate += 1;
        }
        prev = d;
    }
    let saturated =
        duties.iter().filter(|&&d| d <= 0.0 || d >= 100.0).count() as u64 + sim_saturated;
    let below = duties
        .iter()
        .filter(|&&d| d < sc.grid_duty_min_pct - 1e-9)
        .count() as u64;
    Metrics {
        rise_time_s: rise,
        overshoot_pct: overshoot,
        peak_error,
        settling_time_s: settling,
        settle_band: band,
        final_error,
        effort_rms_pct: effort,
        duty_travel_pct: travel,
        saturated_steps: saturated,
        rate_violations: rate,
        below_grid_steps: below,
        constraint_violations: rate + below + sim_saturated,
        out_of_grid_lookups: oog,
    }
}

/// Flies the controllers `make` builds through every scenario. `make` is called once per
/// scenario and may read it (design trim, set-points, period) to set itself up.
pub fn run_all<F>(
    v: &Vehicle,
    scenarios: &[Scenario],
    controller_name: &str,
    mut make: F,
) -> Result<Vec<TaskRun>, CompareError>
where
    F: FnMut(&Scenario) -> Result<Box<dyn Controller>, DesignError>,
{
    scenarios
        .iter()
        .map(|sc| {
            let mut c = make(sc).map_err(|source| CompareError::Design {
                controller: controller_name.into(),
                task: sc.task.name(),
                source,
            })?;
            Ok(run_scenario(v, sc, controller_name, c.as_mut()))
        })
        .collect()
}

/// The built-in controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Builtin {
    /// PID altitude hold (altitude tasks) or PI airspeed hold (speed task), feed-forward
    /// of the design trim's duty.
    Pid,
    /// Continuous-time LQR with Bryson weights, saturated to 0 to 100 %.
    Lqr,
    /// Linear MPC, 50 Hz, 1 s horizon, duty 50 to 100 %, 250 %/s.
    Mpc,
}

impl Builtin {
    /// All three.
    pub const ALL: [Builtin; 3] = [Builtin::Pid, Builtin::Lqr, Builtin::Mpc];

    /// Display name.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Pid => "PID",
            Builtin::Lqr => "LQR",
            Builtin::Mpc => "MPC",
        }
    }
}

/// Tuning of the built-in controllers that the scenarios do not fix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BuiltinOptions {
    /// MPC horizon, steps. Default 50 (1 s at 50 Hz).
    pub mpc_horizon: usize,
    /// MPC lower duty limit, percent. Default 50 (the bundled grid's lowest duty).
    pub mpc_duty_min_pct: f64,
}

impl Default for BuiltinOptions {
    fn default() -> Self {
        Self {
            mpc_horizon: 50,
            mpc_duty_min_pct: 50.0,
        }
    }
}

/// Designs `kind` for `sc` and flies it.
pub fn run_builtin(
    v: &Vehicle,
    sc: &Scenario,
    kind: Builtin,
    opts: &BuiltinOptions,
) -> Result<TaskRun, CompareError> {
    let err = |source| CompareError::Design {
        controller: kind.name().into(),
        task: sc.task.name(),
        source,
    };
    let lm = LinearModel::about(v, &sc.design_trim);
    let states = sc.control_states();
    let z = sc.target_z_m.unwrap_or(0.0);
    Ok(match kind {
        Builtin::Pid => {
            let d0 = sc.design_trim.duty_pct;
            let mut c: Box<dyn Controller> = match sc.target_airspeed_mps {
                Some(vt) => Box::new(PiAirspeedHold::new(vt, d0)),
                None => Box::new(PidAltitudeHold::new(z, d0)),
            };
            run_scenario(v, sc, kind.name(), c.as_mut())
        }
        Builtin::Lqr => {
            let d = LqrDesign::new(
                &lm,
                states,
                &LqrWeights::bryson(states),
                LqrKind::Continuous,
            )
            .map_err(err)?;
            let mut c = LqrController::new(d, z);
            run_scenario(v, sc, kind.name(), &mut c)
        }
        Builtin::Mpc => {
            let settings = MpcSettings {
                period_s: sc.control_period_s,
                rate_limit_pct_per_s: sc.rate_limit_pct_per_s,
                horizon: opts.mpc_horizon,
                duty_min_pct: opts.mpc_duty_min_pct,
                ..MpcSettings::new(states)
            };
            let mut c = MpcController::new(&lm, states, z, settings).map_err(err)?;
            if let Some(d) = sc.initial_duty_pct {
                c.set_previous_duty(d);
            }
            let mut run = run_scenario(v, sc, kind.name(), &mut c);
            run.solve_stats = Some(c.stats());
            run
        }
    })
}
