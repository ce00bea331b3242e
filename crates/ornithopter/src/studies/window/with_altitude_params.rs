//! The parameters the 3-D window study adds to the scenario (the `window3d.` keys) and
//! their checks.

use serde::{Deserialize, Serialize};

use crate::studies::window::scenario::ScenarioParamError;
use crate::studies::window::scenario::WindowScenario;
use crate::studies::window::scenario_checks::check;

/// The parameters the third dimension adds to a [`WindowScenario`]. Every field has a
/// default; the ones the report does not give are marked ASSUMED.
///
/// **Altitude through the duty, not the elevator.** The report's vehicle has no
/// elevator command (its elevator-like moment is a fixed correction term), and all of
/// its altitude controllers act on the wing duty; the 3-D body's elevator
/// effectiveness is itself an assumption. So the vertical loop commands the duty
/// within the model's duty grid. Its authority is small: between 60 % and 100 % the
/// level-trim climb rate spans only -0.12 to +0.12 m/s, which is what makes altitude a
/// new failure mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Window3dParams {
    /// Height of the opening's centre above the floor, m. Default 1.0 (ASSUMED: the
    /// report gives only the opening, 0.66 m by 0.94 m).
    pub window_center_height_m: f64,
    /// Clearance the vehicle needs above and below its centre when crossing, m.
    /// Default 0 (a point vehicle, as `window.clearance_m`).
    pub vertical_clearance_m: f64,
    /// Height of the camera's centre of projection, m; its optical axis is level.
    /// Default 1.0 (ASSUMED: level with the window's centre, so the approach line is
    /// the optical axis in both image axes, as the 2-D default has it in one).
    pub camera_height_m: f64,
    /// Ceiling height, m (the floor is z = 0). Default 2.5 (ASSUMED: an indoor room).
    pub ceiling_height_m: f64,
    /// Nominal launch height, m. Default 1.0 (ASSUMED: the window centre's height,
    /// the 2-D study's "altitude matched").
    pub launch_height_m: f64,
    /// Nominal launch airspeed, m/s. Default 0.85 (the report's initial condition,
    /// Section 3.2: a hand launch slower than the 1.3 m/s trim).
    pub launch_speed_mps: f64,
    /// Nominal launch pitch, degrees. Default 40 (the report's initial condition;
    /// the 85 % trim pitch is 53).
    pub launch_pitch_deg: f64,
    /// Nominal launch flight-path angle (velocity above the horizontal), degrees.
    /// Default 0 (the report's initial condition: a level throw).
    pub launch_flight_path_deg: f64,
    /// Standard deviation of the launch pitch, degrees. Default 5 (ASSUMED: a hand
    /// launch "begins flight in an erratic manner", report Section 5.2).
    pub launch_pitch_std_deg: f64,
    /// Standard deviation of the launch flight-path angle, degrees. Default 5
    /// (ASSUMED, as the pitch). The launch position noise is `launch.position_std_m`
    /// in all three axes, the speed noise `launch.speed_std_mps`.
    pub launch_flight_path_std_deg: f64,
    /// Standard deviation of the launch roll angle, degrees. Default 0 (wings level at
    /// release; see docs/3d.md, "Launch dispersion", for the sweep over it). Drawn only
    /// when above 0, after every other launch draw, so a zero leaves the other draws as
    /// they are.
    #[serde(skip_serializing_if = "is_zero")]
    pub launch_roll_std_deg: f64,
    /// Standard deviation of each body rate (roll, pitch, yaw) at release, degrees per
    /// second. Default 0 (no rates at release; see docs/3d.md, "Launch dispersion").
    /// Drawn only when above 0, after the roll.
    #[serde(skip_serializing_if = "is_zero")]
    pub launch_rate_std_dps: f64,
    /// Whether the ground station commands the duty from the vertical image error.
    /// Default true; false holds the trim duty (the 2-D study's assumption that the
    /// altitude looks after itself).
    pub altitude_guidance: bool,
    /// Duty flown before the first command and around which the vertical loop acts,
    /// percent. Default 85 (the model's level trim at 1.3 m/s).
    pub trim_duty_pct: f64,
    /// Lowest duty the vertical loop commands, percent. Default 60 (ASSUMED: a 0.12
    /// m/s descent at trim; inside the model's duty grid, which is checked).
    pub min_duty_pct: f64,
    /// Highest duty the vertical loop commands, percent. Default 100 (the wing drive's
    /// limit and the grid's top; a 0.12 m/s climb at trim).
    pub max_duty_pct: f64,
    /// Proportional gain of the vertical loop, percent duty per degree of vertical
    /// image error. Default 4 (ASSUMED; tuned, see docs/3d.md).
    pub kp_duty_pct_per_deg: f64,
    /// Derivative gain of the vertical loop, percent duty per degree per second of
    /// vertical image error. Default 1 (ASSUMED; tuned, see docs/3d.md).
    pub kd_duty_pct_s_per_deg: f64,
    /// RK4 steps per inner-loop step. Default 1 (one RK4 step of 1/300 s; 3 gives
    /// 1/900 s, about the sagittal simulator's 1 ms, and changes crossing points by
    /// well under a millimetre, see the tests).
    pub rk4_steps_per_inner_step: u32,
    /// Lateral position `x` of the launch-height map's vertical slice, m. Default 0
    /// (the window's centre line).
    pub height_map_x_m: f64,
    /// Height spacing of the launch-height map, m. Default 0.1.
    pub height_grid_m: f64,
}

/// Keeps a launch dispersion left at its default of 0 out of a shard's settings and a
/// launch's JSON, so those of a study without it read as they always have.
pub(crate) fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for Window3dParams {
    fn default() -> Self {
        Self {
            window_center_height_m: 1.0,
            vertical_clearance_m: 0.0,
            camera_height_m: 1.0,
            ceiling_height_m: 2.5,
            launch_height_m: 1.0,
            launch_speed_mps: 0.85,
            launch_pitch_deg: 40.0,
            launch_flight_path_deg: 0.0,
            launch_pitch_std_deg: 5.0,
            launch_flight_path_std_deg: 5.0,
            launch_roll_std_deg: 0.0,
            launch_rate_std_dps: 0.0,
            altitude_guidance: true,
            trim_duty_pct: 85.0,
            min_duty_pct: 60.0,
            max_duty_pct: 100.0,
            kp_duty_pct_per_deg: 4.0,
            kd_duty_pct_s_per_deg: 1.0,
            rk4_steps_per_inner_step: 1,
            height_map_x_m: 0.0,
            height_grid_m: 0.1,
        }
    }
}

impl Window3dParams {
    /// Checks every field against itself and the scenario; errors name the key as
    /// `window3d.<field>`.
    pub fn validate(
        &self,
        scenario: &WindowScenario,
        duty_grid_pct: (f64, f64),
    ) -> Result<(), ScenarioParamError> {
        let fin = |x: f64| x.is_finite();
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        let p = self;
        check(
            pos(p.ceiling_height_m) && p.ceiling_height_m <= 100.0,
            "window3d.ceiling_height_m",
            p.ceiling_height_m,
            "a positive height up to 100 m",
        )?;
        let half_h = 0.5 * scenario.window.height_m;
        check(
            pos(scenario.window.height_m),
            "window.height_m",
            scenario.window.height_m,
            "a positive height in m",
        )?;
        check(
            nonneg(p.vertical_clearance_m) && p.vertical_clearance_m < half_h,
            "window3d.vertical_clearance_m",
            p.vertical_clearance_m,
            "a clearance in m, at least 0 and below half of window.height_m",
        )?;
        check(
            fin(p.window_center_height_m)
                && p.window_center_height_m - half_h >= 0.0
                && p.window_center_height_m + half_h <= p.ceiling_height_m,
            "window3d.window_center_height_m",
            p.window_center_height_m,
            "a height that puts the whole opening between the floor and the ceiling",
        )?;
        check(
            fin(p.camera_height_m)
                && p.camera_height_m > 0.0
                && p.camera_height_m < p.ceiling_height_m,
            "window3d.camera_height_m",
            p.camera_height_m,
            "a height between the floor and the ceiling",
        )?;
        check(
            fin(p.launch_height_m)
                && p.launch_height_m > 0.0
                && p.launch_height_m < p.ceiling_height_m,
            "window3d.launch_height_m",
            p.launch_height_m,
            "a height between the floor and the ceiling",
        )?;
        check(
            pos(p.launch_speed_mps) && p.launch_speed_mps <= 10.0,
            "window3d.launch_speed_mps",
            p.launch_speed_mps,
            "a positive speed up to 10 m/s",
        )?;
        check(
            fin(p.launch_pitch_deg) && p.launch_pitch_deg.abs() <= 89.0,
            "window3d.launch_pitch_deg",
            p.launch_pitch_deg,
            "an angle within +-89 degrees",
        )?;
        check(
            fin(p.launch_flight_path_deg) && p.launch_flight_path_deg.abs() <= 89.0,
            "window3d.launch_flight_path_deg",
            p.launch_flight_path_deg,
            "an angle within +-89 degrees",
        )?;
        check(
            nonneg(p.launch_pitch_std_deg) && p.launch_pitch_std_deg <= 45.0,
            "window3d.launch_pitch_std_deg",
            p.launch_pitch_std_deg,
            "a standard deviation from 0 to 45 degrees",
        )?;
        check(
            nonneg(p.launch_flight_path_std_deg) && p.launch_flight_path_std_deg <= 45.0,
            "window3d.launch_flight_path_std_deg",
            p.launch_flight_path_std_deg,
            "a standard deviation from 0 to 45 degrees",
        )?;
        check(
            nonneg(p.launch_roll_std_deg) && p.launch_roll_std_deg <= 45.0,
            "window3d.launch_roll_std_deg",
            p.launch_roll_std_deg,
            "a standard deviation from 0 to 45 degrees",
        )?;
        check(
            nonneg(p.launch_rate_std_dps) && p.launch_rate_std_dps <= 720.0,
            "window3d.launch_rate_std_dps",
            p.launch_rate_std_dps,
            "a standard deviation from 0 to 720 degrees per second",
        )?;
        let (g0, g1) = duty_grid_pct;
        check(
            fin(p.min_duty_pct) && p.min_duty_pct >= g0 && p.min_duty_pct <= g1,
            "window3d.min_duty_pct",
            p.min_duty_pct,
            "a duty inside the model's duty grid",
        )?;
        check(
            fin(p.max_duty_pct) && p.max_duty_pct >= p.min_duty_pct && p.max_duty_pct <= g1,
            "window3d.max_duty_pct",
            p.max_duty_pct,
            "a duty inside the model's duty grid, at least window3d.min_duty_pct",
        )?;
        check(
            fin(p.trim_duty_pct)
                && p.trim_duty_pct >= p.min_duty_pct
                && p.trim_duty_pct <= p.max_duty_pct,
            "window3d.trim_duty_pct",
            p.trim_duty_pct,
            "a duty from window3d.min_duty_pct to window3d.max_duty_pct",
        )?;
        check(
            fin(p.kp_duty_pct_per_deg) && p.kp_duty_pct_per_deg.abs() <= 1e3,
            "window3d.kp_duty_pct_per_deg",
            p.kp_duty_pct_per_deg,
            "a finite gain within +-1000 %/deg",
        )?;
        check(
            fin(p.kd_duty_pct_s_per_deg) && p.kd_duty_pct_s_per_deg.abs() <= 1e3,
            "window3d.kd_duty_pct_s_per_deg",
            p.kd_duty_pct_s_per_deg,
            "a finite gain within +-1000 % s/deg",
        )?;
        check(
            (1..=100).contains(&p.rk4_steps_per_inner_step),
            "window3d.rk4_steps_per_inner_step",
            p.rk4_steps_per_inner_step,
            "1 to 100 steps",
        )?;
        check(
            fin(p.height_map_x_m),
            "window3d.height_map_x_m",
            p.height_map_x_m,
            "a finite position in m",
        )?;
        check(
            pos(p.height_grid_m) && p.ceiling_height_m / p.height_grid_m <= 10_000.0,
            "window3d.height_grid_m",
            p.height_grid_m,
            "a positive spacing, at most 10000 rows up to the ceiling",
        )?;
        check(
            scenario.vehicle.max_steering_deg.is_none(),
            "vehicle.max_steering_deg",
            format!("{:?}", scenario.vehicle.max_steering_deg),
            "unset: the 3-D body's turn is limited by its own dynamics",
        )?;
        Ok(())
    }
}
