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
use crate::formats::csv_rows::CsvRow;
use crate::integrate::Integrator;
use crate::limits::human_bytes;
use crate::limits::human_count;
use crate::limits::SimBudget;
use crate::limits::MAX_MPC_HORIZON;
use crate::limits::MAX_POSITION_M;
use crate::limits::MAX_RECORDED_ROWS;
use crate::limits::MAX_SIM_STEPS;
use crate::limits::SAMPLE_BYTES;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::sim::request3d::positive;
use crate::sim::request3d::within;
use crate::sim::request3d::RequestError;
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

/// The comparison as a user asks for it (`ornithopter control compare`): the rate of
/// the controllers, the MPC's horizon, the duty rate limit, and the tasks' flight time,
/// steps and kick. Defaults are [`TaskSettings`]'s and [`BuiltinOptions`]'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareRequest {
    /// Rate of all three controllers, Hz, above 0 and at most 1000.
    pub rate_hz: f64,
    /// MPC horizon, steps, 1 to [`MAX_MPC_HORIZON`].
    pub horizon: usize,
    /// Duty rate limit (enforced by the MPC, counted for all), %/s.
    pub rate_limit_pct_per_s: f64,
    /// Flight time of each task, s.
    pub duration_s: f64,
    /// Altitude step, m.
    pub altitude_step_m: f64,
    /// Target airspeed of the speed step, m/s, at most the divergence bound.
    pub target_airspeed_mps: f64,
    /// Pitch-rate kick of the disturbance task, degrees/s, within the divergence bound.
    pub pitch_kick_dps: f64,
}

impl Default for CompareRequest {
    fn default() -> Self {
        let t = TaskSettings::default();
        Self {
            rate_hz: 1.0 / t.control_period_s,
            horizon: BuiltinOptions::default().mpc_horizon,
            rate_limit_pct_per_s: t.rate_limit_pct_per_s,
            duration_s: t.duration_s,
            altitude_step_m: t.altitude_step_m,
            target_airspeed_mps: t.target_airspeed_mps,
            pitch_kick_dps: t.pitch_kick_radps.to_degrees(),
        }
    }
}

/// A checked comparison, ready to fly.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The tasks' settings.
    pub settings: TaskSettings,
    /// The built-in controllers' tuning.
    pub options: BuiltinOptions,
}

/// Flights of the comparison held together: four tasks, three controllers.
const COMPARE_FLIGHTS: f64 = 12.0;

impl CompareRequest {
    /// Checks every value on its own, then the flights' steps and recorded rows (each
    /// flight at the 1 ms step, recorded every 10 ms, all twelve held together) against
    /// the limits.
    pub fn check(&self) -> Result<Comparison, RequestError> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 1000.0) {
            return Err(RequestError::new(
                "rate_hz",
                format!("must be in (0, 1000], got {}", self.rate_hz),
            ));
        }
        if !(1..=MAX_MPC_HORIZON).contains(&self.horizon) {
            return Err(RequestError::new(
                "horizon",
                format!("must be 1 to {MAX_MPC_HORIZON} steps, got {}", self.horizon),
            ));
        }
        positive("duration_s", self.duration_s)?;
        positive("rate_limit_pct_per_s", self.rate_limit_pct_per_s)?;
        within(
            "altitude_step_m",
            self.altitude_step_m,
            -MAX_POSITION_M,
            MAX_POSITION_M,
            "m",
        )?;
        let bounds = SimConfig::default();
        let v_max = bounds.max_airspeed_mps;
        let v = self.target_airspeed_mps;
        if !(v.is_finite() && v > 0.0 && v <= v_max) {
            return Err(RequestError::new(
                "target_airspeed_mps",
                format!("must be above 0 and at most the divergence bound of {v_max} m/s, got {v}"),
            ));
        }
        let q_max = bounds.max_pitch_rate_radps.to_degrees();
        within(
            "pitch_kick_dps",
            self.pitch_kick_dps,
            -q_max,
            q_max,
            "degrees/s (the divergence bound)",
        )?;
        let b = SimBudget::of(self.duration_s, 1e-3, 0.01);
        let rows = COMPARE_FLIGHTS * b.rows;
        if b.steps > MAX_SIM_STEPS as f64 || rows > MAX_RECORDED_ROWS as f64 {
            return Err(RequestError::new(
                "duration_s",
                format!(
                    "{} is {} steps per flight at the 1 ms step and {} recorded rows over the 12 flights (about {}); the limits are {} steps per flight and {} rows (docs/limits.md): shorten the flights",
                    self.duration_s,
                    human_count(b.steps),
                    human_count(rows),
                    human_bytes(rows * SAMPLE_BYTES as f64),
                    human_count(MAX_SIM_STEPS as f64),
                    human_count(MAX_RECORDED_ROWS as f64),
                ),
            ));
        }
        Ok(Comparison {
            settings: TaskSettings {
                altitude_step_m: self.altitude_step_m,
                target_airspeed_mps: self.target_airspeed_mps,
                pitch_kick_radps: self.pitch_kick_dps.to_radians(),
                duration_s: self.duration_s,
                control_period_s: 1.0 / self.rate_hz,
                rate_limit_pct_per_s: self.rate_limit_pct_per_s,
            },
            options: BuiltinOptions {
                mpc_horizon: self.horizon,
                ..BuiltinOptions::default()
            },
        })
    }
}

/// Every task of a comparison with the runs of its controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonRuns {
    /// Each task's scenario and its runs, PID, LQR, MPC.
    pub tasks: Vec<(Scenario, Vec<TaskRun>)>,
}

impl Comparison {
    /// Flies PID, LQR and MPC through the four tasks.
    pub fn run(&self, v: &Vehicle) -> Result<ComparisonRuns, CompareError> {
        let mut tasks = Vec::new();
        for sc in scenarios(v, &self.settings)? {
            let runs = (Builtin::ALL.iter())
                .map(|&k| run_builtin(v, &sc, k, &self.options))
                .collect::<Result<Vec<_>, _>>()?;
            tasks.push((sc, runs));
        }
        Ok(ComparisonRuns { tasks })
    }
}

impl ComparisonRuns {
    /// The lines of the table of measures, one per task and controller.
    pub fn records(&self) -> Vec<CompareRecord<'_>> {
        (self.tasks.iter())
            .flat_map(|(scenario, runs)| {
                runs.iter().map(move |run| CompareRecord { scenario, run })
            })
            .collect()
    }
}

/// One line of the table of measures (`control_compare.csv`): a controller flown
/// through a task. The errors are in the tracked output's unit, metres for an altitude
/// task and m/s for an airspeed task; each has a column per unit, and a line fills the
/// one of its task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareRecord<'a> {
    /// The task.
    pub scenario: &'a Scenario,
    /// The controller's run.
    pub run: &'a TaskRun,
}

/// A measure with six decimals, empty where there is none.
fn opt6(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:.6}"))
}

impl CsvRow for CompareRecord<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "task",
        "controller",
        "diverged",
        "tracked",
        "rise_time_s",
        "overshoot_pct",
        "peak_error_m",
        "peak_error_mps",
        "settling_time_s",
        "settle_band_m",
        "settle_band_mps",
        "final_error_m",
        "final_error_mps",
        "effort_rms_pct",
        "duty_travel_pct",
        "saturated_steps",
        "rate_violations",
        "below_grid_steps",
        "constraint_violations",
        "out_of_grid_lookups",
        "mpc_solves",
        "mpc_mean_solve_ms",
        "mpc_max_solve_ms",
        "mpc_mean_iterations",
    ];

    fn values(&self) -> Vec<String> {
        let (sc, r) = (self.scenario, self.run);
        let mm = r.metrics;
        let st = r.solve_stats;
        let in_m = sc.tracked_label() == "z_m";
        let by_unit = |v: Option<f64>| {
            if in_m {
                [opt6(v), String::new()]
            } else {
                [String::new(), opt6(v)]
            }
        };
        let count = |f: fn(&Metrics) -> u64| mm.map_or(String::new(), |m| f(&m).to_string());
        let mut v = vec![
            sc.task.name().to_string(),
            r.controller.clone(),
            r.diverged.clone().unwrap_or_default(),
            sc.tracked_label().to_string(),
            opt6(mm.and_then(|m| m.rise_time_s)),
            opt6(mm.and_then(|m| m.overshoot_pct)),
        ];
        v.extend(by_unit(mm.map(|m| m.peak_error)));
        v.push(opt6(mm.and_then(|m| m.settling_time_s)));
        v.extend(by_unit(mm.map(|m| m.settle_band)));
        v.extend(by_unit(mm.map(|m| m.final_error)));
        v.extend([
            opt6(mm.map(|m| m.effort_rms_pct)),
            opt6(mm.map(|m| m.duty_travel_pct)),
            count(|m| m.saturated_steps),
            count(|m| m.rate_violations),
            count(|m| m.below_grid_steps),
            count(|m| m.constraint_violations),
            count(|m| m.out_of_grid_lookups),
            st.map_or(String::new(), |s| s.solves.to_string()),
            opt6(st.map(|s| s.mean_s * 1e3)),
            opt6(st.map(|s| s.max_s * 1e3)),
            opt6(st.map(|s| s.mean_iterations)),
        ]);
        v
    }
}

/// One line of a task's time history (`control_{task}.csv`): a sample of one
/// controller's flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryRecord<'a> {
    /// The controller's name.
    pub controller: &'a str,
    /// The sample.
    pub sample: &'a Sample,
}

impl TaskRun {
    /// This run's lines of its task's time history.
    pub fn history(&self) -> impl Iterator<Item = HistoryRecord<'_>> {
        (self.samples.iter()).map(|sample| HistoryRecord {
            controller: &self.controller,
            sample,
        })
    }
}

impl CsvRow for HistoryRecord<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "controller",
        "t_s",
        "x_m",
        "z_m",
        "airspeed_mps",
        "aoa_deg",
        "pitch_deg",
        "q_dps",
        "duty_pct",
    ];

    fn values(&self) -> Vec<String> {
        let (p, s) = (self.sample, self.sample.state);
        vec![
            self.controller.to_string(),
            format!("{:.3}", p.t_s),
            format!("{:.5}", s.x_m),
            format!("{:.5}", s.z_m),
            format!("{:.5}", s.airspeed_mps()),
            format!("{:.4}", s.aoa_rad().to_degrees()),
            format!("{:.4}", s.theta_rad.to_degrees()),
            format!("{:.4}", s.q_radps.to_degrees()),
            format!("{:.4}", p.duty_pct),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(r: CompareRequest) -> RequestError {
        r.check().unwrap_err()
    }

    #[test]
    fn the_default_request_is_the_default_comparison() {
        let c = CompareRequest::default().check().unwrap();
        assert_eq!(c.settings, TaskSettings::default());
        assert_eq!(c.options, BuiltinOptions::default());
    }

    #[test]
    fn a_refused_value_names_its_field_and_limit() {
        let d = CompareRequest::default();
        let e = refused(CompareRequest {
            rate_hz: 2000.0,
            ..d
        });
        assert_eq!(e.field, "rate_hz");
        assert_eq!(e.message, "must be in (0, 1000], got 2000");
        let e = refused(CompareRequest { horizon: 0, ..d });
        assert_eq!(e.field, "horizon");
        assert!(
            e.message.contains(&format!("1 to {MAX_MPC_HORIZON} steps")),
            "{e}"
        );
        let e = refused(CompareRequest {
            target_airspeed_mps: -1.0,
            ..d
        });
        assert_eq!(e.field, "target_airspeed_mps");
        assert!(e.message.contains("divergence bound"), "{e}");
        let e = refused(CompareRequest {
            pitch_kick_dps: 1e6,
            ..d
        });
        assert_eq!(e.field, "pitch_kick_dps");
        assert!(e.message.starts_with("must be between -"), "{e}");
        let e = refused(CompareRequest {
            duration_s: 1e7,
            ..d
        });
        assert_eq!(e.field, "duration_s");
        assert!(e.message.contains("the limits are"), "{e}");
        let e = refused(CompareRequest {
            altitude_step_m: f64::NAN,
            ..d
        });
        assert_eq!(e.field, "altitude_step_m");
    }

    #[test]
    fn a_line_of_the_table_fills_the_unit_of_its_task() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&path).unwrap();
        let v = Vehicle {
            body: m.body,
            aero: m.aero,
        };
        let sc = scenarios(&v, &TaskSettings::default()).unwrap();
        let speed = sc.iter().find(|s| s.tracked_label() != "z_m").unwrap();
        let run = TaskRun {
            task: speed.task,
            controller: "PID".into(),
            samples: Vec::new(),
            diverged: Some("left, the envelope".into()),
            metrics: None,
            solve_stats: None,
        };
        let line = crate::formats::csv_rows::csv_text(&[CompareRecord {
            scenario: speed,
            run: &run,
        }])
        .unwrap();
        let record = line.lines().nth(1).unwrap();
        assert!(
            record.starts_with("speed_step,PID,\"left, the envelope\","),
            "{record}"
        );
        assert_eq!(
            record.matches(',').count(),
            // the separators and the comma inside the quoted reason
            CompareRecord::COLUMNS.len(),
            "{record}"
        );
    }
}
