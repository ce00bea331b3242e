//! What a 3-D trim asks for ([`Trim3dSpec`], the turn as a rate or a radius) and what
//! it gives ([`Trim3d`]), with its errors and limits.

use nalgebra::SMatrix;
use serde::Serialize;
use thiserror::Error;

use crate::analysis::trim::Mode;
use crate::analysis::trim::TrimError;
use crate::models::body3d::Input3d;
use crate::models::body3d::State3d;
use crate::models::body3d::Vehicle3d;

/// The 12 x 12 state matrix of the linearisation (see the module docs for the states).
pub type Matrix12 = SMatrix<f64, 12, 12>;

/// Names of the 12 linearisation states, in order (SI units).
pub const STATE_NAMES_3D: [&str; 12] = [
    "x_m",
    "y_m",
    "z_m",
    "roll_error_rad",
    "pitch_error_rad",
    "yaw_error_rad",
    "u_mps",
    "v_mps",
    "w_mps",
    "p_radps",
    "q_radps",
    "r_radps",
];

/// Elevator range of the maneuver envelope's climb-rate scan, rad (+-20 degrees).
pub const ELEVATOR_RANGE_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// The turn of a trim.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Turn {
    /// Straight flight (turn rate 0).
    Straight,
    /// Heading rate, rad/s (positive: to the right, the heading's sense).
    RateRadps {
        /// The rate, rad/s.
        radps: f64,
    },
    /// Ground-track radius, m; positive turns right, negative left.
    RadiusM {
        /// The signed radius, m.
        m: f64,
    },
}

/// What is given of a 3-D trim: exactly two of duty, elevator and flight-path angle, and
/// the turn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Trim3dSpec {
    /// Wing duty cycle, percent; `None`: an unknown.
    pub duty_pct: Option<f64>,
    /// Elevator deflection from its trim setting, rad; `None`: an unknown.
    pub elevator_rad: Option<f64>,
    /// Flight-path angle (climb positive), rad; `None`: an output.
    pub flight_path_rad: Option<f64>,
    /// The turn.
    pub turn: Turn,
}

impl Trim3dSpec {
    /// Straight flight at a duty with the elevator at its trim setting.
    pub fn straight(duty_pct: f64) -> Self {
        Self {
            duty_pct: Some(duty_pct),
            elevator_rad: Some(0.0),
            flight_path_rad: None,
            turn: Turn::Straight,
        }
    }

    /// A steady turn at a duty and heading rate, elevator at its trim setting.
    pub fn turn_rate(duty_pct: f64, rate_radps: f64) -> Self {
        Self {
            turn: Turn::RateRadps { radps: rate_radps },
            ..Self::straight(duty_pct)
        }
    }

    /// Checks the values and that exactly two of duty, elevator, flight path are given.
    pub fn validate(&self, v: &Vehicle3d) -> Result<(), Trim3dError> {
        let duty_axis = &v.aero.table().axes()[0];
        if let Some(d) = self.duty_pct {
            if !(d.is_finite() && d >= duty_axis.min() && d <= duty_axis.max()) {
                return Err(Trim3dError::InvalidInput {
                    name: "duty_pct",
                    value: d,
                    expected: format!(
                        "a duty inside the model's duty grid, {} to {} %",
                        duty_axis.min(),
                        duty_axis.max()
                    ),
                });
            }
        }
        if let Some(e) = self.elevator_rad {
            if !(e.is_finite() && e.abs() <= 1.0) {
                return Err(Trim3dError::InvalidInput {
                    name: "elevator_rad",
                    value: e,
                    expected: "a finite deflection within +-1 rad (+-57 degrees)".into(),
                });
            }
        }
        if let Some(g) = self.flight_path_rad {
            if !(g.is_finite() && g.abs() < 1.5) {
                return Err(Trim3dError::InvalidInput {
                    name: "flight_path_rad",
                    value: g,
                    expected: "a finite angle within +-1.5 rad (+-86 degrees)".into(),
                });
            }
        }
        match self.turn {
            Turn::Straight => {}
            Turn::RateRadps { radps } => {
                if !(radps.is_finite() && radps.abs() <= MAX_TURN_RATE_RADPS) {
                    return Err(Trim3dError::InvalidInput {
                        name: "turn_rate_radps",
                        value: radps,
                        expected: format!(
                            "a finite heading rate within +-{MAX_TURN_RATE_RADPS} rad/s"
                        ),
                    });
                }
            }
            Turn::RadiusM { m } => {
                if !(m.is_finite() && m.abs() >= MIN_TURN_RADIUS_M) {
                    return Err(Trim3dError::InvalidInput {
                        name: "turn_radius_m",
                        value: m,
                        expected: format!(
                            "a finite signed radius of at least {MIN_TURN_RADIUS_M} m in magnitude"
                        ),
                    });
                }
            }
        }
        let given = [
            self.duty_pct.is_some(),
            self.elevator_rad.is_some(),
            self.flight_path_rad.is_some(),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if given != 2 {
            return Err(Trim3dError::Conditions { given });
        }
        Ok(())
    }
}

/// Largest heading rate a trim is attempted at, rad/s (a full turn in 0.3 s).
pub const MAX_TURN_RATE_RADPS: f64 = 20.0;
/// Smallest turn radius a trim is attempted at, m.
pub const MIN_TURN_RADIUS_M: f64 = 0.01;

/// Errors of the 3-D trim.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Trim3dError {
    /// An input is not a finite number in its range.
    #[error("invalid trim input `{name}` = {value}: expected {expected}")]
    InvalidInput {
        /// The input's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What was expected.
        expected: String,
    },
    /// Not exactly two of duty, elevator and flight-path angle were given.
    #[error("a 3-D trim needs exactly two of duty, elevator and flight-path angle, got {given}")]
    Conditions {
        /// How many were given.
        given: usize,
    },
    /// The vehicle's parameters are invalid.
    #[error("invalid vehicle: {0}")]
    Vehicle(String),
    /// The sagittal trim that starts the solver does not exist.
    #[error("no sagittal trim to start from: {0}")]
    NoStart(#[from] TrimError),
    /// Newton's method found no steady flight (or only one outside the table's grid).
    #[error("no steady flight: {reason}")]
    NoTrim {
        /// Why, with the closest point reached.
        reason: String,
    },
    /// The turn is tighter than any steady turn the vehicle holds at these inputs.
    #[error(
        "no steady turn at {requested}: the continuation from straight flight ends at {reached} ({bound})"
    )]
    TurnTooTight {
        /// The turn asked for.
        requested: String,
        /// The last steady turn of the continuation from straight flight.
        reached: String,
        /// What stops the turn there.
        bound: String,
    },
    /// The tail moment needed exceeds `max_tail_moment_nm`.
    #[error("the trim needs a tail moment of {required_nm:.3e} N m, beyond the limit {limit_nm:.3e} N m")]
    TailMomentLimit {
        /// Moment the yaw balance needs, N m.
        required_nm: f64,
        /// The vehicle's limit, N m.
        limit_nm: f64,
    },
}

/// A steady flight of the 3-D body.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trim3d {
    /// Wing duty cycle, percent.
    pub duty_pct: f64,
    /// Elevator deflection from its trim setting, rad.
    pub elevator_rad: f64,
    /// Airspeed (= ground speed, calm air), m/s.
    pub airspeed_mps: f64,
    /// Angle of attack in the symmetry plane, rad.
    pub aoa_rad: f64,
    /// Sideslip, rad (positive: air from the right).
    pub sideslip_rad: f64,
    /// Roll (bank), rad, positive right wing down.
    pub roll_rad: f64,
    /// Pitch, rad, positive nose up.
    pub pitch_rad: f64,
    /// Flight-path angle, rad, climb positive.
    pub flight_path_rad: f64,
    /// Climb rate, m/s (descent negative).
    pub climb_rate_mps: f64,
    /// Heading rate, rad/s (positive right).
    pub turn_rate_radps: f64,
    /// Ground-track radius `V_h / |Omega|`, m; `None` in straight flight.
    pub turn_radius_m: Option<f64>,
    /// Tail-propeller yaw moment, N m.
    pub tail_moment_nm: f64,
    /// Body velocity (u, v, w), m/s.
    pub velocity_body_mps: [f64; 3],
    /// Body rates (p, q, r), rad/s.
    pub rates_body_radps: [f64; 3],
    /// Largest normalised residual of the trim equations at the solution.
    pub residual: f64,
    /// Newton iterations of the final solve.
    pub iterations: usize,
    /// Modes of the linearisation (nine states: attitude, velocity, rates), least
    /// stable first, one per complex pair.
    pub modes: Vec<Mode>,
    /// Every eigenvalue of the nine-state block, `(re 1/s, im rad/s)`.
    pub eigenvalues: Vec<(f64, f64)>,
    /// All modes decay.
    pub stable: bool,
}

/// An eigenvalue, `re` 1/s and `im` rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Eigenvalue {
    /// Real part, 1/s.
    pub re_per_s: f64,
    /// Imaginary part, rad/s.
    pub im_radps: f64,
}

/// A 3-D trim in the units of its files (degrees, degrees/s, N mm), as `trim3d` and the
/// maneuver envelope write it. Its JSON objects list their keys in alphabetical order,
/// as `serde_json::Value` does, when serialised through one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trim3dInFileUnits<'a> {
    /// Wing duty cycle, percent.
    pub duty_pct: f64,
    /// Elevator from its trim setting, degrees.
    pub elevator_deg: f64,
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Sideslip, degrees.
    pub sideslip_deg: f64,
    /// Roll (bank), degrees.
    pub roll_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Flight-path angle, degrees.
    pub flight_path_deg: f64,
    /// Climb rate, m/s.
    pub climb_rate_mps: f64,
    /// Heading rate, degrees/s.
    pub turn_rate_dps: f64,
    /// Ground-track radius, m; `None` in straight flight.
    pub turn_radius_m: Option<f64>,
    /// Tail-propeller yaw moment, N mm.
    pub tail_moment_nmm: f64,
    /// Body velocity (u, v, w), m/s.
    pub velocity_body_mps: [f64; 3],
    /// Body rates (p, q, r), degrees/s.
    pub rates_body_dps: [f64; 3],
    /// Largest normalised residual of the trim equations.
    pub residual: f64,
    /// Newton iterations of the final solve.
    pub newton_iterations: usize,
    /// All modes decay.
    pub stable: bool,
    /// Every eigenvalue of the nine states that feed back.
    pub eigenvalues: Vec<Eigenvalue>,
    /// The modes, least stable first.
    pub modes: &'a [Mode],
    /// What the eigenvalues leave out.
    pub neutral_states: &'static str,
}

impl Trim3d {
    /// This trim in the units of its files.
    pub fn in_file_units(&self) -> Trim3dInFileUnits<'_> {
        Trim3dInFileUnits {
            duty_pct: self.duty_pct,
            elevator_deg: self.elevator_rad.to_degrees(),
            airspeed_mps: self.airspeed_mps,
            aoa_deg: self.aoa_rad.to_degrees(),
            sideslip_deg: self.sideslip_rad.to_degrees(),
            roll_deg: self.roll_rad.to_degrees(),
            pitch_deg: self.pitch_rad.to_degrees(),
            flight_path_deg: self.flight_path_rad.to_degrees(),
            climb_rate_mps: self.climb_rate_mps,
            turn_rate_dps: self.turn_rate_radps.to_degrees(),
            turn_radius_m: self.turn_radius_m,
            tail_moment_nmm: self.tail_moment_nm * 1e3,
            velocity_body_mps: self.velocity_body_mps,
            rates_body_dps: self.rates_body_radps.map(f64::to_degrees),
            residual: self.residual,
            newton_iterations: self.iterations,
            stable: self.stable,
            eigenvalues: (self.eigenvalues.iter())
                .map(|&(re_per_s, im_radps)| Eigenvalue { re_per_s, im_radps })
                .collect(),
            modes: &self.modes,
            neutral_states: "x, y, z do not feed back: three zero eigenvalues, omitted",
        }
    }
}

impl Trim3d {
    /// The trim as a 3-D state at the origin with heading 0.
    pub fn state(&self) -> State3d {
        State3d::from_euler(
            [0.0; 3],
            self.roll_rad,
            self.pitch_rad,
            0.0,
            self.velocity_body_mps,
            self.rates_body_radps,
        )
    }

    /// The inputs that hold the trim at heading 0: the heading command is the loop's
    /// `R Omega / K` at that instant (it ramps with the heading in a turn).
    pub fn input(&self, v: &Vehicle3d) -> Input3d {
        Input3d {
            duty_pct: self.duty_pct,
            heading_command_rad: v.heading.r_s * self.turn_rate_radps / v.heading.k,
            elevator_rad: self.elevator_rad,
        }
    }
}
