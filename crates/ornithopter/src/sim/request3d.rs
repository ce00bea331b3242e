//! One 3-D flight as a user asks for it (`ornithopter simulate3d`, Python `simulate3d`):
//! the duty, the heading loop's command or step, the elevator, wind, the initial state in
//! degrees, and the flight's timing. [`Simulate3dRequest::check`] checks every value
//! before any work and builds the flight; [`Simulate3dFlight::run`] flies it.
//!
//! The checks run in dependency order: every value on its own first (finite, in range),
//! then the relations between values (exclusions, the step inside the flight, the
//! budget), then the values against the model (the duty grid); a value is checked only
//! when the flight uses it, and an error names the value the user gave, never a default
//! derived from another one.
//!
//! Angles are reduced to their principal value (`limits::principal_deg`), so an angle
//! and the same angle plus or minus 360 degrees fly the same flight bit for bit (see
//! docs/limits.md): the initial heading, pitch and the heading step to (-180, 180]; a
//! constant heading command to the equivalent within half a turn of the command that
//! holds the initial heading (`limits::command_near_deg`), so the loop steers the short
//! way round, as it does for a step.

use crate::analysis::trim::solve_trim;
use crate::limits::fmt_value;
use crate::limits::human_bytes;
use crate::limits::human_count;
use crate::limits::principal_deg;
use crate::limits::SimBudget;
use crate::limits::MAX_ANGLE_DEG;
use crate::limits::MAX_POSITION_M;
use crate::limits::MAX_RECORDED_ROWS;
use crate::limits::MAX_SIM_STEPS;
use crate::models::aero::AeroModel;
use crate::models::aero::OutOfGrid;
use crate::models::body3d::Input3d;
use crate::models::body3d::State3d;
use crate::models::body3d::Vehicle3d;
use crate::models::sagittal::SagittalState;
use crate::models::wind::DrydenParams;
use crate::models::wind::Gust;
use crate::models::wind::Severity;
use crate::models::wind::TurbulenceSeries;
use crate::models::wind::WindField;
use crate::models::wind::MAX_WIND_MPS;
use crate::models::Vehicle;
use crate::sim::simulate3d::simulate3d_into;
use crate::sim::simulate3d::Sample3d;
use crate::sim::simulate3d::Sim3dConfig;
use crate::sim::simulate3d::Sim3dOutcome;
use crate::sim::SimError;

pub use crate::request::RequestError;

/// The range of duties a flight may hold on `aero`: its duty grid (within 0 to 100 %),
/// or 0 to 100 % when the model extrapolates in duty.
pub fn duty_range_pct(aero: &AeroModel) -> (f64, f64) {
    let axis = &aero.table().axes()[0];
    if axis.policy() == OutOfGrid::Extrapolate {
        (0.0, 100.0)
    } else {
        (axis.min().max(0.0), axis.max().min(100.0))
    }
}

/// A gust of a request: the time it is entered, its ramp length and its peak world
/// velocity; it is penetrated at the duty's trim airspeed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GustRequest {
    /// Time the vehicle enters the gust, s.
    pub start_s: f64,
    /// Ramp length, m.
    pub ramp_length_m: f64,
    /// Peak velocity (world x forward, y left, z up), m/s.
    pub amplitude_mps: [f64; 3],
}

/// One 3-D flight as asked for. Defaults are `simulate3d`'s.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulate3dRequest {
    /// Wing-drive duty, percent, inside the model's duty grid.
    pub duty_pct: f64,
    /// Constant heading command, degrees. Default: the command that holds the initial
    /// heading (the heading divided by the loop's gain K).
    pub heading_command_deg: Option<f64>,
    /// A step of the heading command by this many degrees at `heading_step_at_s`.
    pub heading_step_deg: Option<f64>,
    /// Time of the step, s. Default 0.5 (with a step only).
    pub heading_step_at_s: Option<f64>,
    /// Elevator from its trim setting, degrees, within +-45.
    pub elevator_deg: f64,
    /// Steady wind (world), m/s.
    pub wind_mps: Option<[f64; 3]>,
    /// Gusts.
    pub gusts: Vec<GustRequest>,
    /// Dryden turbulence of this severity.
    pub turbulence: Option<Severity>,
    /// Altitude of the turbulence model, m. Default 2 (with turbulence only).
    pub turbulence_altitude_m: Option<f64>,
    /// Seed of the turbulence. Default 2013 (with turbulence only).
    pub seed: Option<u64>,
    /// Simulated time, s. Default 15.
    pub duration_s: f64,
    /// Initial position, m (x forward, y left, z up).
    pub x_m: f64,
    /// Initial y, m.
    pub y_m: f64,
    /// Initial height, m.
    pub z_m: f64,
    /// Initial horizontal speed along the initial heading, m/s. Default 0.85.
    pub vx_mps: f64,
    /// Initial vertical speed, m/s. Default 0.
    pub vz_mps: f64,
    /// Initial pitch, degrees. Default 40.
    pub pitch_deg: f64,
    /// Initial pitch rate, degrees/s.
    pub q_dps: f64,
    /// Initial heading, degrees, positive to the right.
    pub heading_deg: f64,
    /// RK4 step, s. Default 0.001.
    pub step_s: f64,
    /// Interval between recorded samples, s. Default (`None`) 0.01.
    pub record_every_s: Option<f64>,
}

impl Default for Simulate3dRequest {
    fn default() -> Self {
        Self {
            duty_pct: f64::NAN,
            heading_command_deg: None,
            heading_step_deg: None,
            heading_step_at_s: None,
            elevator_deg: 0.0,
            wind_mps: None,
            gusts: Vec::new(),
            turbulence: None,
            turbulence_altitude_m: None,
            seed: None,
            duration_s: 15.0,
            x_m: 0.0,
            y_m: 0.0,
            z_m: 0.0,
            vx_mps: 0.85,
            vz_mps: 0.0,
            pitch_deg: 40.0,
            q_dps: 0.0,
            heading_deg: 0.0,
            step_s: 0.001,
            record_every_s: None,
        }
    }
}

/// Default interval between recorded samples, s.
pub const DEFAULT_RECORD_EVERY_S: f64 = 0.01;
/// Default time of a heading step, s.
pub const DEFAULT_STEP_AT_S: f64 = 0.5;
/// Default altitude of the turbulence model, m.
pub const DEFAULT_TURBULENCE_ALTITUDE_M: f64 = 2.0;
/// Default seed of the turbulence.
pub const DEFAULT_TURBULENCE_SEED: u64 = 2013;
/// Largest initial speed component, m/s (the divergence bound).
const MAX_SPEED_MPS: f64 = 50.0;
/// Largest elevator deflection, degrees.
const MAX_ELEVATOR_DEG: f64 = 45.0;
/// Largest heading command or step before reduction, degrees (ten turns).
pub const MAX_HEADING_COMMAND_DEG: f64 = 3600.0;
/// Highest altitude of the low-altitude turbulence model, m (1000 ft).
const MAX_TURBULENCE_ALTITUDE_M: f64 = 304.8;

/// A checked flight, ready to fly.
#[derive(Debug, Clone)]
pub struct Simulate3dFlight {
    /// The vehicle (the model with the default lateral parameters).
    pub vehicle: Vehicle3d,
    /// The initial state.
    pub initial: State3d,
    /// The wind.
    pub wind: WindField,
    /// The loop's settings.
    pub config: Sim3dConfig,
    /// Airspeed gusts and turbulence are penetrated at, m/s (the duty's trim airspeed,
    /// or the initial airspeed without a trim).
    pub reference_speed_mps: f64,
    /// Largest one-sigma intensity of the turbulence, m/s (`None` without).
    pub turbulence_sigma_mps: Option<f64>,
    duty_pct: f64,
    elevator_rad: f64,
    hold_rad: f64,
    command_rad: Option<f64>,
    step: Option<(f64, f64)>,
}

pub(crate) use crate::request::{positive, unused, within};

fn speeds(field: &str, v: [f64; 3]) -> Result<(), RequestError> {
    for x in v {
        if !(x.is_finite() && x.abs() <= MAX_WIND_MPS) {
            return Err(RequestError::new(
                field,
                format!(
                    "component {} must be a finite speed within +-{MAX_WIND_MPS} m/s",
                    fmt_value(x)
                ),
            ));
        }
    }
    Ok(())
}

impl Simulate3dRequest {
    /// Checks every value and builds the flight of `model` (see the module
    /// documentation for the order of the checks).
    pub fn check(&self, model: &Vehicle) -> Result<Simulate3dFlight, RequestError> {
        let record_every_s = self.record_every_s.unwrap_or(DEFAULT_RECORD_EVERY_S);
        // Each value on its own.
        if !self.duty_pct.is_finite() {
            return Err(RequestError::new(
                "duty_pct",
                format!(
                    "must be a finite duty in %, got {}",
                    fmt_value(self.duty_pct)
                ),
            ));
        }
        positive("duration_s", self.duration_s)?;
        positive("step_s", self.step_s)?;
        positive("record_every_s", record_every_s)?;
        for (f, v) in [("x_m", self.x_m), ("y_m", self.y_m), ("z_m", self.z_m)] {
            within(f, v, -MAX_POSITION_M, MAX_POSITION_M, "m")?;
        }
        for (f, v) in [("vx_mps", self.vx_mps), ("vz_mps", self.vz_mps)] {
            within(
                f,
                v,
                -MAX_SPEED_MPS,
                MAX_SPEED_MPS,
                "m/s (the divergence bound)",
            )?;
        }
        within(
            "pitch_deg",
            self.pitch_deg,
            -MAX_ANGLE_DEG,
            MAX_ANGLE_DEG,
            "degrees",
        )?;
        within(
            "heading_deg",
            self.heading_deg,
            -MAX_ANGLE_DEG,
            MAX_ANGLE_DEG,
            "degrees",
        )?;
        let max_q = Sim3dConfig::default().max_rate_radps.to_degrees();
        within(
            "q_dps",
            self.q_dps,
            -max_q,
            max_q,
            "degrees/s (the divergence bound)",
        )?;
        within(
            "elevator_deg",
            self.elevator_deg,
            -MAX_ELEVATOR_DEG,
            MAX_ELEVATOR_DEG,
            "degrees",
        )?;
        for (f, v) in [
            ("heading_command_deg", self.heading_command_deg),
            ("heading_step_deg", self.heading_step_deg),
        ] {
            if let Some(h) = v {
                within(
                    f,
                    h,
                    -MAX_HEADING_COMMAND_DEG,
                    MAX_HEADING_COMMAND_DEG,
                    "degrees",
                )?;
            }
        }
        unused(
            "heading_step_at_s",
            self.heading_step_at_s.is_some() && self.heading_step_deg.is_none(),
            "heading_step_deg",
        )?;
        if let Some(t) = self.heading_step_at_s {
            if !(t.is_finite() && t >= 0.0) {
                return Err(RequestError::new(
                    "heading_step_at_s",
                    format!("must be a non-negative time in s, got {}", fmt_value(t)),
                ));
            }
        }
        if let Some(w) = self.wind_mps {
            speeds("wind_mps", w)?;
        }
        for (k, g) in self.gusts.iter().enumerate() {
            let f = format!("gusts[{k}]");
            if !(g.start_s.is_finite() && g.start_s >= 0.0) {
                return Err(RequestError::new(
                    f,
                    format!(
                        "start_s {} must be a non-negative time in s",
                        fmt_value(g.start_s)
                    ),
                ));
            }
            if !(g.ramp_length_m.is_finite()
                && g.ramp_length_m > 0.0
                && g.ramp_length_m <= MAX_POSITION_M)
            {
                return Err(RequestError::new(
                    f,
                    format!(
                        "ramp_length_m {} must be a positive length of at most {MAX_POSITION_M} m",
                        fmt_value(g.ramp_length_m)
                    ),
                ));
            }
            speeds(&f, g.amplitude_mps)?;
        }
        unused(
            "seed",
            self.seed.is_some() && self.turbulence.is_none(),
            "turbulence",
        )?;
        unused(
            "turbulence_altitude_m",
            self.turbulence_altitude_m.is_some() && self.turbulence.is_none(),
            "turbulence",
        )?;
        if let Some(alt) = self.turbulence_altitude_m {
            within(
                "turbulence_altitude_m",
                alt,
                0.0,
                MAX_TURBULENCE_ALTITUDE_M,
                "m (the low-altitude model's range, 1000 ft)",
            )?;
        }

        // Relations between values.
        if self.heading_command_deg.is_some() && self.heading_step_deg.is_some() {
            return Err(RequestError::new(
                "heading_command_deg",
                "and `heading_step_deg` exclude each other: give a constant command or a step",
            ));
        }
        if self.step_s > 1.0 {
            return Err(RequestError::new(
                "step_s",
                format!(
                    "{} is above 1 s: RK4 at that step is meaningless for this body",
                    fmt_value(self.step_s)
                ),
            ));
        }
        if self.duration_s < self.step_s {
            return Err(RequestError::new(
                "duration_s",
                format!(
                    "{} is shorter than `step_s` {}",
                    fmt_value(self.duration_s),
                    fmt_value(self.step_s)
                ),
            ));
        }
        if record_every_s < self.step_s * (1.0 - 1e-9) {
            return Err(match self.record_every_s {
                Some(r) => RequestError::new(
                    "record_every_s",
                    format!(
                        "{} is shorter than `step_s` {}: rows are recorded on steps",
                        fmt_value(r),
                        fmt_value(self.step_s)
                    ),
                ),
                None => RequestError::new(
                    "step_s",
                    format!(
                        "{} is longer than the default `record_every_s` of {DEFAULT_RECORD_EVERY_S} s (rows are recorded on steps): give `record_every_s` of at least the step",
                        fmt_value(self.step_s)
                    ),
                ),
            });
        }
        let b = SimBudget::of(self.duration_s, self.step_s, record_every_s);
        if !b.within_limits() {
            return Err(RequestError::new(
                "duration_s",
                format!(
                    "{} at `step_s` {} is {} steps and {} recorded rows (about {}); the limits are {} steps and {} rows (docs/limits.md): raise the step or `record_every_s`, or shorten the flight",
                    fmt_value(self.duration_s),
                    fmt_value(self.step_s),
                    human_count(b.steps),
                    human_count(b.rows),
                    human_bytes(b.bytes()),
                    human_count(MAX_SIM_STEPS as f64),
                    human_count(MAX_RECORDED_ROWS as f64),
                ),
            ));
        }
        let step_at_s = self.heading_step_at_s.unwrap_or(DEFAULT_STEP_AT_S);
        if self.heading_step_deg.is_some() && step_at_s > self.duration_s {
            return Err(match self.heading_step_at_s {
                Some(t) => RequestError::new(
                    "heading_step_at_s",
                    format!(
                        "{} s is after the end of the flight (`duration_s` {} s): give a time inside it",
                        fmt_value(t),
                        fmt_value(self.duration_s)
                    ),
                ),
                None => RequestError::new(
                    "heading_step_deg",
                    format!(
                        "comes at the default `heading_step_at_s` of {DEFAULT_STEP_AT_S} s, after the end of the flight (`duration_s` {} s): give `heading_step_at_s` inside the flight, or a longer flight",
                        fmt_value(self.duration_s)
                    ),
                ),
            });
        }
        for (k, g) in self.gusts.iter().enumerate() {
            if g.start_s >= self.duration_s {
                return Err(RequestError::new(
                    format!("gusts[{k}]"),
                    format!(
                        "starts at {} s, at or after the end of the flight (`duration_s` {}): it would do nothing",
                        fmt_value(g.start_s),
                        fmt_value(self.duration_s)
                    ),
                ));
            }
        }

        // Against the model.
        let (lo, hi) = duty_range_pct(&model.aero);
        if !(self.duty_pct >= lo && self.duty_pct <= hi) {
            return Err(RequestError::new(
                "duty_pct",
                format!(
                    "{} is outside the model's duty grid, {lo} to {hi} % (outside it the tables only repeat their edge values); choose a duty in the grid",
                    fmt_value(self.duty_pct)
                ),
            ));
        }
        self.build(model, step_at_s, record_every_s)
    }

    fn build(
        &self,
        model: &Vehicle,
        step_at_s: f64,
        record_every_s: f64,
    ) -> Result<Simulate3dFlight, RequestError> {
        let vehicle = Vehicle3d::with_default_lateral(model.body, model.aero.clone());
        // Gusts and turbulence are penetrated at the duty's trim airspeed (the initial
        // airspeed if the duty has no trim).
        let reference_speed = solve_trim(model, self.duty_pct)
            .map(|t| t.airspeed_mps)
            .unwrap_or(self.vx_mps.hypot(self.vz_mps))
            .max(0.1);
        let gusts: Vec<Gust> = self
            .gusts
            .iter()
            .map(|g| Gust {
                start_s: g.start_s,
                ramp_length_m: g.ramp_length_m,
                amplitude_mps: g.amplitude_mps,
                penetration_speed_mps: reference_speed,
            })
            .collect();
        for (k, g) in gusts.iter().enumerate() {
            g.validate()
                .map_err(|e| RequestError::new(format!("gusts[{k}]"), e.to_string()))?;
        }
        let heading_deg = principal_deg(self.heading_deg);
        let heading0 = heading_deg.to_radians();
        let mut sigma = None;
        let turbulence = match self.turbulence {
            None => None,
            Some(severity) => {
                let alt = self
                    .turbulence_altitude_m
                    .unwrap_or(DEFAULT_TURBULENCE_ALTITUDE_M);
                let p = DrydenParams::low_altitude(severity, alt)
                    .map_err(|e| RequestError::new("turbulence_altitude_m", e.to_string()))?;
                sigma = Some(p.sigma_mps.iter().cloned().fold(0.0, f64::max));
                // Sampled at 100 Hz (the Dryden spectra have no power near it at these
                // speeds) and interpolated at the integration stages. The world course
                // is measured from +x towards +y (left); heading is to the right.
                Some(
                    TurbulenceSeries::generate(
                        &p,
                        reference_speed,
                        -heading0,
                        self.duration_s,
                        self.step_s.max(0.01),
                        self.seed.unwrap_or(DEFAULT_TURBULENCE_SEED),
                    )
                    .map_err(|e| RequestError::new("turbulence", e.to_string()))?,
                )
            }
        };
        let wind = WindField {
            steady_mps: self.wind_mps.unwrap_or([0.0; 3]),
            gusts,
            turbulence,
        };
        wind.validate()
            .map_err(|e| RequestError::new("wind_mps", e.to_string()))?;
        let k = vehicle.heading.k;
        let hold = heading0 / k;
        let command_rad = self
            .heading_command_deg
            .map(|c| crate::limits::command_near_deg(c, heading_deg / k).to_radians());
        let step = self
            .heading_step_deg
            .map(|s| (step_at_s, hold + principal_deg(s).to_radians()));
        let planar = SagittalState::from_world_velocity(
            self.x_m,
            self.z_m,
            self.vx_mps,
            self.vz_mps,
            principal_deg(self.pitch_deg).to_radians(),
            self.q_dps.to_radians(),
        );
        let initial = State3d::from_euler(
            [self.x_m, self.y_m, self.z_m],
            0.0,
            planar.theta_rad,
            heading0,
            [planar.u_mps, 0.0, planar.w_mps],
            [0.0, planar.q_radps, 0.0],
        );
        let config = Sim3dConfig {
            duration_s: self.duration_s,
            step_s: self.step_s,
            control_period_s: self.step_s,
            record_every_s,
            ..Sim3dConfig::default()
        };
        Ok(Simulate3dFlight {
            vehicle,
            initial,
            wind,
            config,
            reference_speed_mps: reference_speed,
            turbulence_sigma_mps: sigma,
            duty_pct: self.duty_pct,
            elevator_rad: self.elevator_deg.to_radians(),
            hold_rad: hold,
            command_rad,
            step,
        })
    }
}

impl Simulate3dFlight {
    /// The heading command at time `t_s`, rad.
    pub fn heading_command_rad(&self, t_s: f64) -> f64 {
        match (self.command_rad, self.step) {
            (Some(c), _) => c,
            (None, Some((at, c))) if t_s >= at => c,
            _ => self.hold_rad,
        }
    }

    /// Flies the flight, handing every recorded sample to `sink` as it is taken.
    pub fn run(&self, sink: &mut dyn FnMut(&Sample3d)) -> Result<Sim3dOutcome, SimError> {
        let mut pilot = |t: f64, _s: &State3d| {
            Ok(Input3d {
                duty_pct: self.duty_pct,
                heading_command_rad: self.heading_command_rad(t),
                elevator_rad: self.elevator_rad,
            })
        };
        simulate3d_into(
            &self.vehicle,
            &mut pilot,
            self.initial,
            &self.wind,
            &self.config,
            sink,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Vehicle {
        let m =
            crate::pipeline::load_model(std::path::Path::new(crate::formats::io::BUNDLED_MODEL))
                .unwrap();
        Vehicle {
            body: m.body,
            aero: m.aero,
        }
    }

    fn fly(r: &Simulate3dRequest) -> Vec<Sample3d> {
        let mut v = Vec::new();
        r.check(&model()).unwrap().run(&mut |s| v.push(*s)).unwrap();
        v
    }

    #[test]
    fn regress_equivalent_angles_fly_the_same_flight() {
        let base = Simulate3dRequest {
            duty_pct: 80.0,
            duration_s: 1.0,
            ..Default::default()
        };
        for (a, b) in [
            (
                Simulate3dRequest {
                    heading_deg: 270.0,
                    ..base.clone()
                },
                Simulate3dRequest {
                    heading_deg: -90.0,
                    ..base.clone()
                },
            ),
            (
                Simulate3dRequest {
                    heading_deg: 360.0,
                    ..base.clone()
                },
                base.clone(),
            ),
            (
                Simulate3dRequest {
                    heading_step_deg: Some(270.0),
                    ..base.clone()
                },
                Simulate3dRequest {
                    heading_step_deg: Some(-90.0),
                    ..base.clone()
                },
            ),
            (
                Simulate3dRequest {
                    heading_command_deg: Some(380.0),
                    ..base.clone()
                },
                Simulate3dRequest {
                    heading_command_deg: Some(20.0),
                    ..base.clone()
                },
            ),
            (
                Simulate3dRequest {
                    pitch_deg: -320.0,
                    ..base.clone()
                },
                Simulate3dRequest {
                    pitch_deg: 40.0,
                    ..base.clone()
                },
            ),
        ] {
            assert_eq!(fly(&a), fly(&b), "{a:?} against {b:?}");
        }
        // An initial heading of 270 degrees holds it: no turn, no bank.
        let f = fly(&Simulate3dRequest {
            heading_deg: 270.0,
            ..base.clone()
        });
        let (roll, _, _) = f.last().unwrap().state.euler_rad();
        assert!(roll.abs() < 1e-9, "{roll}");
    }

    #[test]
    fn regress_a_defaulted_step_time_is_not_blamed() {
        let m = model();
        for d in [0.3, f64::NAN, -5.0, 0.0] {
            let e = Simulate3dRequest {
                duty_pct: 80.0,
                duration_s: d,
                ..Default::default()
            }
            .check(&m);
            if d == 0.3 {
                assert!(e.is_ok(), "{e:?}");
            } else {
                assert_eq!(e.unwrap_err().field, "duration_s");
            }
        }
        let e = Simulate3dRequest {
            duty_pct: 80.0,
            duration_s: 0.3,
            heading_step_deg: Some(10.0),
            ..Default::default()
        }
        .check(&m)
        .unwrap_err();
        assert_eq!(e.field, "heading_step_deg", "{e}");
        let r = e.render_message(&|f| format!("--{}", f.replace('_', "-")));
        assert!(r.contains("--heading-step-at-s of 0.5 s"), "{r}");
    }
}
