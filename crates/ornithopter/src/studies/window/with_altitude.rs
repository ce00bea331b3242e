//! The window traversal in 3-D: the yaw plane's camera loop flown by the 3-D body
//! of [`crate::models::body3d`], with altitude.
//!
//! # Frames
//!
//! Positions, launches and outcomes are in the 2-D scenario's frame
//! ([`crate::studies::window`]), extended by height: origin at the camera's centre of
//! projection on the floor plane's projection, `+y` towards the window plane, `+x` to
//! the right of a vehicle flying towards the window, `z` up from the floor. The 3-D
//! body's world frame (x forward, y left, z up) maps as `X = y`, `Y = -x`, `Z = z`; the
//! heading conventions then agree (both clockwise seen from above from the forward
//! axis), so the 2-D heading law commands the 3-D body's heading loop unchanged.
//!
//! # The loop
//!
//! Exactly the 2-D schedule on the inner clock (camera frames, capture latency, the
//! 10 Hz guidance, radio latency, lost-track timeout, all whole inner steps), with:
//! - a camera that measures the vehicle's image position in two axes: the same
//!   pinhole ([`Camera`]), square pixels, the vertical field of view following from
//!   the horizontal one and the image aspect, level optical axis at
//!   [`Window3dParams::camera_height_m`], Gaussian pixel noise in both axes. The
//!   vehicle is detected only if both its column and its row are on the sensor;
//! - guidance in two axes: the 2-D P-D law ([`PdGuidance`]) on the horizontal image
//!   error commands the heading, and the same law on the vertical image error
//!   commands the wing duty around its trim (see [`Window3dParams`] for why duty and
//!   not the elevator);
//! - the 3-D body flown with RK4 at the inner clock (300 Hz by default; see
//!   [`Window3dParams::rk4_steps_per_inner_step`]), calm air.
//!
//! A flight succeeds only by crossing the window plane with its lateral and vertical
//! offsets from the opening's centre inside the opening less the clearances.

use nalgebra::UnitQuaternion;
use nalgebra::Vector3;
use rand::Rng;
use serde::Serialize;

use crate::control::guidance::estimate_pose;
use crate::control::guidance::Camera;
use crate::control::guidance::PdGuidance;
use crate::control::guidance::PoseEstimate;
use crate::integrate::Integrator;
use crate::models::body3d::Input3d;
use crate::models::body3d::State3d;
use crate::models::body3d::Vehicle3d;
use crate::models::body3d::STATE_LEN;
use crate::models::sagittal::SagittalState;
use crate::models::wind::WindField;
use crate::random::gaussian;
use crate::sim::batch::Batch3d;
use crate::sim::batch::Batch3dConfig;
use crate::sim::batch::Batch3dVehicle;
use crate::sim::batch::BatchError;
use crate::sim::batch::BatchMath;
use crate::sim::flight::Stepper;
use crate::sim::SimError;
use crate::studies::window::scenario::ScenarioParamError;
use crate::studies::window::scenario::WindowScenario;
use crate::studies::window::station_loop::LoopSchedule;
use crate::studies::window::station_loop::StationLoop;
use crate::studies::window::with_altitude_params::is_zero;
use crate::studies::window::with_altitude_params::Window3dParams;
use crate::studies::window::yaw_plane::Launch;
use crate::studies::window::yaw_plane::WindowSim;

/// A flight faster than this counts as diverged, m/s (the simulators' default).
pub(crate) const MAX_AIRSPEED_MPS: f64 = 50.0;
/// A body rate above this counts as diverged, rad/s (the simulators' default).
pub(crate) const MAX_RATE_RADPS: f64 = 200.0;

/// One 3-D launch, in the scenario's frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Launch3d {
    /// Start x (right), m.
    pub x_m: f64,
    /// Start y (towards the window), m.
    pub y_m: f64,
    /// Start height above the floor, m.
    pub z_m: f64,
    /// Launch heading (from +y, clockwise), rad.
    pub heading_rad: f64,
    /// Launch speed, m/s.
    pub speed_mps: f64,
    /// Launch pitch, rad.
    pub pitch_rad: f64,
    /// Launch flight-path angle, rad (positive climbing).
    pub flight_path_rad: f64,
    /// Launch roll angle, rad (right wing down positive); 0 unless
    /// `window3d.launch_roll_std_deg` is above 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub roll_rad: f64,
    /// Body rates at release (roll, pitch, yaw), rad/s; 0 unless
    /// `window3d.launch_rate_std_dps` is above 0.
    #[serde(skip_serializing_if = "are_zero")]
    pub body_rates_radps: [f64; 3],
}

fn are_zero(x: &[f64; 3]) -> bool {
    x.iter().all(is_zero)
}

/// How a 3-D flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome3d {
    /// Crossed the window plane inside the opening.
    Success {
        /// Time of the crossing, s.
        time_s: f64,
        /// x at the crossing, m.
        cross_x_m: f64,
        /// Height at the crossing, m.
        cross_z_m: f64,
    },
    /// The camera lost the vehicle and did not see it again within the timeout.
    LeftView {
        /// Time of the first frame without the vehicle, s.
        time_s: f64,
        /// Position at that frame, m.
        x_m: f64,
        /// Position at that frame, m.
        y_m: f64,
        /// Position at that frame, m.
        z_m: f64,
    },
    /// Crossed the window plane to the side of the opening.
    Missed {
        /// Time of the crossing, s.
        time_s: f64,
        /// x at the crossing, m.
        cross_x_m: f64,
        /// Height at the crossing, m.
        cross_z_m: f64,
    },
    /// Crossed the window plane within the opening's width but below it.
    Low {
        /// Time of the crossing, s.
        time_s: f64,
        /// x at the crossing, m.
        cross_x_m: f64,
        /// Height at the crossing, m.
        cross_z_m: f64,
    },
    /// Crossed the window plane within the opening's width but above it.
    High {
        /// Time of the crossing, s.
        time_s: f64,
        /// x at the crossing, m.
        cross_x_m: f64,
        /// Height at the crossing, m.
        cross_z_m: f64,
    },
    /// Hit a side or the back wall.
    Wall {
        /// Time of the impact, s.
        time_s: f64,
        /// Position at the impact, m.
        x_m: f64,
        /// Position at the impact, m.
        y_m: f64,
        /// Position at the impact, m.
        z_m: f64,
    },
    /// Hit the floor.
    Floor {
        /// Time of the impact, s.
        time_s: f64,
        /// Position at the impact, m.
        x_m: f64,
        /// Position at the impact, m.
        y_m: f64,
    },
    /// Hit the ceiling.
    Ceiling {
        /// Time of the impact, s.
        time_s: f64,
        /// Position at the impact, m.
        x_m: f64,
        /// Position at the impact, m.
        y_m: f64,
    },
    /// Still flying at the time limit.
    Timeout {
        /// The limit, s.
        time_s: f64,
    },
    /// The body's state left the finite numbers or its rates exceeded 200 rad/s (not
    /// seen with the defaults; kept so that no input can panic the study).
    Diverged {
        /// Time, s.
        time_s: f64,
    },
}

/// The reasons in [`Outcome3d::index`] order.
pub const OUTCOME3D_REASONS: [&str; 10] = [
    "success",
    "left_view",
    "missed",
    "low",
    "high",
    "wall",
    "floor",
    "ceiling",
    "timeout",
    "diverged",
];

impl Outcome3d {
    /// Whether the flight went through the opening.
    pub fn is_success(&self) -> bool {
        matches!(self, Outcome3d::Success { .. })
    }

    /// Index of the reason in [`OUTCOME3D_REASONS`].
    pub fn index(&self) -> usize {
        match self {
            Outcome3d::Success { .. } => 0,
            Outcome3d::LeftView { .. } => 1,
            Outcome3d::Missed { .. } => 2,
            Outcome3d::Low { .. } => 3,
            Outcome3d::High { .. } => 4,
            Outcome3d::Wall { .. } => 5,
            Outcome3d::Floor { .. } => 6,
            Outcome3d::Ceiling { .. } => 7,
            Outcome3d::Timeout { .. } => 8,
            Outcome3d::Diverged { .. } => 9,
        }
    }

    /// Short reason as used in files (see [`OUTCOME3D_REASONS`]).
    pub fn reason(&self) -> &'static str {
        OUTCOME3D_REASONS[self.index()]
    }

    /// End time of the flight, s.
    pub fn time_s(&self) -> f64 {
        match *self {
            Outcome3d::Success { time_s, .. }
            | Outcome3d::LeftView { time_s, .. }
            | Outcome3d::Missed { time_s, .. }
            | Outcome3d::Low { time_s, .. }
            | Outcome3d::High { time_s, .. }
            | Outcome3d::Wall { time_s, .. }
            | Outcome3d::Floor { time_s, .. }
            | Outcome3d::Ceiling { time_s, .. }
            | Outcome3d::Timeout { time_s }
            | Outcome3d::Diverged { time_s } => time_s,
        }
    }
}

/// One recorded inner-loop sample of a 3-D flight (scenario frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajectoryPoint3d {
    /// Time since launch, s.
    pub time_s: f64,
    /// Position x (right), m.
    pub x_m: f64,
    /// Position y (towards the window), m.
    pub y_m: f64,
    /// Height, m.
    pub z_m: f64,
    /// Heading (from +y, clockwise), rad.
    pub heading_rad: f64,
    /// Pitch, rad.
    pub pitch_rad: f64,
    /// Roll (right wing down positive), rad.
    pub roll_rad: f64,
    /// Speed over ground, m/s.
    pub speed_mps: f64,
    /// Heading command sent to the on-board loop, rad.
    pub heading_command_rad: f64,
    /// Duty applied, percent.
    pub duty_pct: f64,
}

/// A 3-D window scenario checked and converted to SI and inner-loop steps.
#[derive(Debug, Clone)]
pub struct Window3dSim {
    /// The 2-D part: camera, heading guidance, room, start region, launch noise.
    pub plane: WindowSim,
    /// The third dimension's parameters.
    pub params: Window3dParams,
    /// The vehicle (its heading model is the scenario's `vehicle.k`, `vehicle.r_s`).
    pub vehicle: Vehicle3d,
    /// The vertical P-D law: output duty, percent.
    pub altitude: PdGuidance,
    /// How the Monte Carlo studies fly their launches (chunk size, arithmetic); see
    /// [`Window3dBatch`].
    pub batch: Window3dBatch,
    schedule: LoopSchedule,
}

/// How the Monte Carlo studies ([`crate::studies::window::trials`]) fly their launches: in chunks of
/// `chunk_size` launches over the rayon threads, each chunk's flights stepped together
/// in lockstep. The outcomes do not depend on the chunk size or the thread count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window3dBatch {
    /// Launches stepped together in one chunk (one [`Batch3d`]). Default 256.
    pub chunk_size: usize,
    /// The batch's arithmetic. Default [`BatchMath::Exact`]: the outcomes are
    /// [`Window3dSim::fly`]'s bit for bit, on every processor (docs/3d.md gives the
    /// measurement behind the choice); on `Exact` the launches fly in the same lockstep
    /// on one `Stepper` each, which is faster than the exact batch kernel here.
    pub math: BatchMath,
}

impl Default for Window3dBatch {
    fn default() -> Self {
        Self {
            chunk_size: 256,
            math: BatchMath::Exact,
        }
    }
}

impl Window3dSim {
    /// Sets how the Monte Carlo studies fly; refuses a chunk size of 0 or above
    /// [`crate::limits::MAX_BATCH_VEHICLES`] and an arithmetic this processor does not
    /// run, before any work.
    pub fn set_batch(&mut self, batch: Window3dBatch) -> Result<(), BatchError> {
        if batch.chunk_size == 0 || batch.chunk_size > crate::limits::MAX_BATCH_VEHICLES {
            return Err(BatchError::InvalidSetting(format!(
                "chunk size {}: expected 1 to {} (limits::MAX_BATCH_VEHICLES)",
                batch.chunk_size,
                crate::limits::MAX_BATCH_VEHICLES
            )));
        }
        let l = self.nominal_launch(0.0, 0.0, self.params.launch_height_m, 0.0);
        let probe = Batch3dVehicle::new(
            0,
            Input3d {
                duty_pct: self.params.trim_duty_pct,
                heading_command_rad: 0.0,
                elevator_rad: 0.0,
            },
            self.initial_state(&l),
        );
        let config = Batch3dConfig {
            math: batch.math,
            ..Default::default()
        };
        Batch3d::new(std::slice::from_ref(&self.vehicle), &[probe], &config)?;
        self.batch = batch;
        Ok(())
    }
}

impl Window3dSim {
    /// Checks the scenario and the 3-D parameters and prepares a simulation. The
    /// vehicle's heading model is replaced by the scenario's (`vehicle.k`,
    /// `vehicle.r_s`); `vehicle.speed_mps` is not used (the 3-D body flies at the
    /// speed its dynamics give).
    pub fn new(
        scenario: &WindowScenario,
        params: &Window3dParams,
        vehicle: &Vehicle3d,
    ) -> Result<Self, ScenarioParamError> {
        let plane = WindowSim::new(scenario)?;
        let axis = &vehicle.aero.table().axes()[0];
        params.validate(scenario, (axis.min(), axis.max()))?;
        let mut vehicle = vehicle.clone();
        vehicle.heading.k = scenario.vehicle.k;
        vehicle.heading.r_s = scenario.vehicle.r_s;
        if let Err(e) = vehicle.validate() {
            return Err(ScenarioParamError::Invalid {
                field: "vehicle",
                value: e,
                expected: "a valid 3-D vehicle".into(),
            });
        }
        let c = &scenario.camera;
        let g = &scenario.guidance;
        let hz = scenario.vehicle.inner_loop_hz;
        let steps = |sec: f64| (sec * hz).round().max(0.0) as u64;
        // The approach line is level at the window centre's height; the station takes
        // its elevation at the assumed range, as the 2-D law takes its image angle.
        let w = &scenario.window;
        let (depth, _) = plane
            .camera
            .to_camera(w.center_x_m, w.plane_y_m - g.assumed_range_m);
        let reference = (params.window_center_height_m - params.camera_height_m).atan2(depth);
        let per_deg = 180.0 / std::f64::consts::PI;
        // A vehicle above the line (positive elevation error) needs less duty.
        let altitude = PdGuidance::with_reference(
            params.kp_duty_pct_per_deg * per_deg,
            params.kd_duty_pct_s_per_deg * per_deg,
            params.trim_duty_pct,
            f64::INFINITY,
            reference,
            -1.0,
        );
        Ok(Self {
            schedule: LoopSchedule {
                frame_every: steps(1.0 / c.frame_rate_hz).max(1),
                guidance_every: steps(1.0 / g.rate_hz).max(1),
                camera_latency_steps: steps(c.latency_s),
                radio_latency_steps: steps(g.radio_latency_s),
                lost_track_steps: steps(c.lost_track_timeout_s),
                max_steps: steps(scenario.study.max_flight_s).max(1),
            },
            plane,
            batch: Window3dBatch::default(),
            params: params.clone(),
            vehicle,
            altitude,
        })
    }

    /// The camera (horizontal geometry; its height is `params.camera_height_m`).
    pub fn camera(&self) -> &Camera {
        &self.plane.camera
    }

    /// Image column and row of a point, pixels (rows grow downwards); `None` behind
    /// the camera.
    #[inline]
    pub fn project_px(&self, x_m: f64, y_m: f64, z_m: f64) -> Option<(f64, f64)> {
        let c = &self.plane.camera;
        let (depth, right) = c.to_camera(x_m, y_m);
        (depth > 1e-9).then(|| {
            let f = c.focal_px();
            (
                c.centre_px() + f * right / depth,
                0.5 * c.height_px as f64 - f * (z_m - self.params.camera_height_m) / depth,
            )
        })
    }

    /// Whether an image point lies on the sensor.
    #[inline]
    fn on_sensor(&self, u_px: f64, v_px: f64) -> bool {
        let c = &self.plane.camera;
        c.column_in_image(u_px) && (0.0..=c.height_px as f64).contains(&v_px)
    }

    /// Whether the camera sees a point (both image axes).
    pub fn sees(&self, x_m: f64, y_m: f64, z_m: f64) -> bool {
        self.project_px(x_m, y_m, z_m)
            .is_some_and(|(u, v)| self.on_sensor(u, v))
    }

    /// Full vertical field of view, rad (from the horizontal one and the aspect).
    pub fn vfov_rad(&self) -> f64 {
        let c = &self.plane.camera;
        2.0 * (0.5 * c.height_px as f64 / c.focal_px()).atan()
    }

    /// Whether a point is a valid start: a 2-D start (room, distance, horizontal view),
    /// at least `study.wall_margin_m` from the floor and the ceiling, and in the
    /// vertical view if `study.inside_view`.
    pub fn is_start(&self, x_m: f64, y_m: f64, z_m: f64) -> bool {
        let s = &self.plane.scenario;
        let m = s.study.wall_margin_m;
        self.plane.is_start(x_m, y_m)
            && z_m >= m
            && z_m <= self.params.ceiling_height_m - m
            && (!s.study.inside_view || self.sees(x_m, y_m, z_m))
    }

    /// The nominal launch at a point with a heading: the parameters' speed, pitch and
    /// flight path.
    pub fn nominal_launch(&self, x_m: f64, y_m: f64, z_m: f64, heading_rad: f64) -> Launch3d {
        let p = &self.params;
        Launch3d {
            x_m,
            y_m,
            z_m,
            // A launch heading is a direction: reduced to (-pi, pi], as the 2-D launch.
            heading_rad: crate::limits::principal_rad(heading_rad),
            speed_mps: p.launch_speed_mps,
            pitch_rad: p.launch_pitch_deg.to_radians(),
            flight_path_rad: p.launch_flight_path_deg.to_radians(),
            roll_rad: 0.0,
            body_rates_radps: [0.0; 3],
        }
    }

    /// Adds the launch noise: the 2-D scenario's (x, y, heading, speed, drawn as the
    /// 2-D study draws them), then height, pitch and flight path.
    pub fn perturb_launch<R: Rng>(&self, launch: &Launch3d, rng: &mut R) -> Launch3d {
        let flat = self.plane.perturb_launch(
            &Launch {
                x_m: launch.x_m,
                y_m: launch.y_m,
                heading_rad: launch.heading_rad,
                speed_mps: launch.speed_mps,
            },
            rng,
        );
        let l = &self.plane.scenario.launch;
        let p = &self.params;
        Launch3d {
            x_m: flat.x_m,
            y_m: flat.y_m,
            z_m: launch.z_m + l.position_std_m * gaussian(rng),
            heading_rad: flat.heading_rad,
            // The 2-D draw floors the speed at 10 % of its 1.2 m/s; a floor of 10 %
            // of this launch's speed on top keeps any launch speed flying forwards.
            speed_mps: flat.speed_mps.max(0.1 * launch.speed_mps),
            pitch_rad: launch.pitch_rad + p.launch_pitch_std_deg.to_radians() * gaussian(rng),
            flight_path_rad: launch.flight_path_rad
                + p.launch_flight_path_std_deg.to_radians() * gaussian(rng),
            roll_rad: if p.launch_roll_std_deg > 0.0 {
                launch.roll_rad + p.launch_roll_std_deg.to_radians() * gaussian(rng)
            } else {
                launch.roll_rad
            },
            body_rates_radps: if p.launch_rate_std_dps > 0.0 {
                let sd = p.launch_rate_std_dps.to_radians();
                let r = launch.body_rates_radps;
                [
                    r[0] + sd * gaussian(rng),
                    r[1] + sd * gaussian(rng),
                    r[2] + sd * gaussian(rng),
                ]
            } else {
                launch.body_rates_radps
            },
        }
    }

    /// The 3-D body's state at a launch: the launch's roll, pitch and heading, velocity
    /// along the heading at the flight-path angle (the hand's throw, whatever the roll),
    /// the launch's body rates.
    pub fn initial_state(&self, l: &Launch3d) -> State3d {
        let s = SagittalState::from_world_velocity(
            0.0,
            0.0,
            l.speed_mps * l.flight_path_rad.cos(),
            l.speed_mps * l.flight_path_rad.sin(),
            l.pitch_rad,
            0.0,
        );
        let level = [s.u_mps, 0.0, s.w_mps];
        let velocity_body_mps = if l.roll_rad == 0.0 {
            level
        } else {
            // The same world velocity seen from the rolled body.
            let q0 = UnitQuaternion::from_euler_angles(0.0, l.pitch_rad, l.heading_rad);
            let q = UnitQuaternion::from_euler_angles(l.roll_rad, l.pitch_rad, l.heading_rad);
            let v = q.inverse() * (q0 * Vector3::from(level));
            [v.x, v.y, v.z]
        };
        State3d::from_euler(
            [l.y_m, -l.x_m, l.z_m],
            l.roll_rad,
            l.pitch_rad,
            l.heading_rad,
            velocity_body_mps,
            l.body_rates_radps,
        )
    }

    /// Flies one launch. `rng` supplies pixel noise (`None`: noise-free); `record`, if
    /// given, receives every inner step. This is [`Flight3d`] over one
    /// [`Stepper`]; the Monte Carlo studies drive many of them over a batch.
    pub fn fly(
        &self,
        launch: &Launch3d,
        rng: Option<&mut rand_pcg::Pcg64>,
        mut record: Option<&mut Vec<TrajectoryPoint3d>>,
    ) -> Outcome3d {
        let calm = WindField::calm();
        let mut flight = Flight3d::new(self, launch, rng);
        let mut st = self.stepper(&calm, flight.initial_state(), launch.heading_rad);
        loop {
            let input = match flight.before_step(&st.x) {
                Ok(input) => input,
                Err(o) => return o,
            };
            if let Some(rec) = record.as_deref_mut() {
                rec.push(flight.point(&st.x, st.memory));
            }
            let y0 = st.x;
            st.input = input;
            let t = flight.time_s();
            if let Err(o) = self.inner_step(&mut st, t) {
                return o;
            }
            if let Some(o) = flight.after_step(&y0, &st.x) {
                return o;
            }
        }
    }

    /// The body's stepper for one flight at `x`, its heading loop at `heading_ref_rad`.
    pub(crate) fn stepper<'a>(
        &'a self,
        calm: &'a WindField,
        x: [f64; STATE_LEN],
        heading_ref_rad: f64,
    ) -> Stepper<'a, STATE_LEN, Vehicle3d> {
        let h = self.plane.dt_s / self.params.rk4_steps_per_inner_step.max(1) as f64;
        let mut st = Stepper::new(
            &self.vehicle,
            x,
            calm,
            Integrator::rk4_with_fixed_step_s(h),
            MAX_AIRSPEED_MPS,
            MAX_RATE_RADPS,
        );
        st.memory = heading_ref_rad;
        st
    }

    /// One inner-loop step from `t_s`: the RK4 steps of one inner period with the held
    /// inputs, or how the flight ended in them (diverged).
    pub(crate) fn inner_step(
        &self,
        st: &mut Stepper<'_, STATE_LEN, Vehicle3d>,
        t_s: f64,
    ) -> Result<(), Outcome3d> {
        let sub = self.params.rk4_steps_per_inner_step.max(1);
        let h = self.plane.dt_s / sub as f64;
        for j in 0..sub {
            if let Err(e) = st.step(t_s + j as f64 * h, h) {
                let time_s = match e {
                    SimError::Diverged { t_s, .. } | SimError::OutOfGrid { t_s, .. } => t_s,
                    _ => t_s + (j + 1) as f64 * h,
                };
                return Err(Outcome3d::Diverged { time_s });
            }
        }
        Ok(())
    }

    /// How the flight ends in the inner step from `y0` (at `t_s`) to `y1`, if it does:
    /// through the window plane (inside the opening or not), on the floor or ceiling, or
    /// at a wall.
    pub(crate) fn end_of_step(
        &self,
        t_s: f64,
        y0: &[f64; STATE_LEN],
        y1: &[f64; STATE_LEN],
    ) -> Option<Outcome3d> {
        let sc = &self.plane.scenario;
        let p = &self.params;
        let dt = self.plane.dt_s;
        let plane_y = sc.window.plane_y_m;
        let half_w = sc.window.usable_half_width_m();
        let half_h = 0.5 * sc.window.height_m - p.vertical_clearance_m;
        let (cx, cz) = (sc.window.center_x_m, p.window_center_height_m);
        let (xmin, xmax, ymin) = (sc.room.x_min_m, sc.room.x_max_m, sc.room.y_min_m);
        // Scenario-frame position of the 3-D state.
        let pos = |y: &[f64; STATE_LEN]| [-y[1], y[0], y[2]];
        let [x0, y0w, z0] = pos(y0);
        let [x1, y1w, z1] = pos(y1);
        let t1 = t_s + dt;
        if y1w >= plane_y && y0w < plane_y {
            let f = (plane_y - y0w) / (y1w - y0w);
            let xc = x0 + f * (x1 - x0);
            let zc = z0 + f * (z1 - z0);
            let (time_s, cross_x_m, cross_z_m) = (t_s + f * dt, xc, zc);
            return Some(if (xc - cx).abs() > half_w {
                Outcome3d::Missed {
                    time_s,
                    cross_x_m,
                    cross_z_m,
                }
            } else if zc < cz - half_h {
                Outcome3d::Low {
                    time_s,
                    cross_x_m,
                    cross_z_m,
                }
            } else if zc > cz + half_h {
                Outcome3d::High {
                    time_s,
                    cross_x_m,
                    cross_z_m,
                }
            } else {
                Outcome3d::Success {
                    time_s,
                    cross_x_m,
                    cross_z_m,
                }
            });
        }
        if z1 <= 0.0 {
            return Some(Outcome3d::Floor {
                time_s: t1,
                x_m: x1,
                y_m: y1w,
            });
        }
        if z1 >= p.ceiling_height_m {
            return Some(Outcome3d::Ceiling {
                time_s: t1,
                x_m: x1,
                y_m: y1w,
            });
        }
        if x1 <= xmin || x1 >= xmax || y1w <= ymin {
            return Some(Outcome3d::Wall {
                time_s: t1,
                x_m: x1,
                y_m: y1w,
                z_m: z1,
            });
        }
        None
    }

    /// Start cells of the position map (Figure 4.5 in 3-D): the 2-D grid of
    /// [`WindowSim::start_cells`] at the nominal launch height, kept if
    /// [`Self::is_start`].
    pub fn position_cells(&self, grid_m: f64) -> Vec<(f64, f64, f64)> {
        let z = self.params.launch_height_m;
        self.plane
            .start_cells(grid_m)
            .into_iter()
            .filter(|&(x, y)| self.is_start(x, y, z))
            .map(|(x, y)| (x, y, z))
            .collect()
    }

    /// Start cells of the launch-height map: a vertical slice at `params.height_map_x_m`,
    /// `y` on multiples of `grid_m`, heights on multiples of `params.height_grid_m`,
    /// kept if [`Self::is_start`]; ordered by y then height.
    pub fn height_cells(&self, grid_m: f64) -> Vec<(f64, f64, f64)> {
        let s = &self.plane.scenario;
        let x = self.params.height_map_x_m;
        let dz = self.params.height_grid_m;
        let j_min = (s.room.y_min_m / grid_m).floor() as i64;
        let j_max = (s.window.plane_y_m / grid_m).ceil() as i64;
        let n_max = (self.params.ceiling_height_m / dz).ceil() as i64;
        let mut cells = Vec::new();
        for j in j_min..=j_max {
            for n in 0..=n_max {
                let (y, z) = (j as f64 * grid_m, n as f64 * dz);
                if self.is_start(x, y, z) {
                    cells.push((x, y, z));
                }
            }
        }
        cells
    }
}

/// One 3-D flight as a state machine over the inner clock: the station's camera
/// frames, latencies and lost-track timeout ([`StationLoop`]), the two P-D laws, the
/// held input and the end conditions; everything but the physics. A driver alternates
/// [`Flight3d::before_step`] (which gives the input to hold), one inner step of the
/// body (by [`Window3dSim::inner_step`] or on a batch) and [`Flight3d::after_step`],
/// until one of them returns the outcome.
#[derive(Debug, Clone)]
pub struct Flight3d<'a, R> {
    sim: &'a Window3dSim,
    station: StationLoop<(f64, f64), (f64, f64), [f64; 3]>,
    heading_law: PdGuidance,
    altitude_law: PdGuidance,
    pub(crate) input: Input3d,
    rng: Option<R>,
    initial: [f64; STATE_LEN],
    k: u64,
}

/// Scenario-frame position `[x, y, z]` of a 3-D state.
#[inline]
fn scenario_position(y: &[f64; STATE_LEN]) -> [f64; 3] {
    [-y[1], y[0], y[2]]
}

impl<'a, R: Rng> Flight3d<'a, R> {
    /// The flight of `launch` before its first step; `rng` supplies the pixel noise
    /// (`None`: noise-free).
    pub fn new(sim: &'a Window3dSim, launch: &Launch3d, rng: Option<R>) -> Self {
        let mut heading_law = sim.plane.guidance;
        heading_law.reset();
        let mut altitude_law = sim.altitude;
        altitude_law.reset();
        Self {
            sim,
            station: StationLoop::new(),
            heading_law,
            altitude_law,
            input: Input3d {
                duty_pct: sim.params.trim_duty_pct,
                heading_command_rad: launch.heading_rad / sim.vehicle.heading.k,
                elevator_rad: 0.0,
            },
            rng,
            initial: sim.initial_state(launch).to_array(),
            k: 0,
        }
    }

    /// The body's state at launch ([`State3d::to_array`] layout); its heading loop
    /// starts at the launch heading.
    pub fn initial_state(&self) -> [f64; STATE_LEN] {
        self.initial
    }

    /// Time at the start of the next inner step, s.
    pub fn time_s(&self) -> f64 {
        self.k as f64 * self.sim.plane.dt_s
    }

    /// The station's work before the next inner step with the body at `x`: camera
    /// frame, guidance, arrived commands. Returns the input to hold over the step, or
    /// the outcome if the camera lost the vehicle for the timeout.
    pub fn before_step(&mut self, x: &[f64; STATE_LEN]) -> Result<Input3d, Outcome3d> {
        let sim = self.sim;
        let p = &sim.params;
        let dt = sim.plane.dt_s;
        let noise_px = sim.plane.scenario.camera.pixel_noise_std_px;
        let cam = &sim.plane.camera;
        let k = self.k;
        let pos = scenario_position(x);
        let rng = &mut self.rng;
        let heading_law = &mut self.heading_law;
        let altitude_law = &mut self.altitude_law;
        let arrived = self.station.before_step(
            &sim.schedule,
            k,
            k as f64 * dt,
            || {
                let (u, v) = sim
                    .project_px(pos[0], pos[1], pos[2])
                    .filter(|&(u, v)| sim.on_sensor(u, v))?;
                Some(match rng.as_mut() {
                    Some(r) if noise_px > 0.0 => {
                        (u + noise_px * gaussian(r), v + noise_px * gaussian(r))
                    }
                    _ => (u, v),
                })
            },
            || pos,
            |(u, v), tc| {
                let heading = heading_law.update(&estimate_pose(cam, u, tc));
                let duty = if p.altitude_guidance {
                    let elevation = ((0.5 * cam.height_px as f64 - v) / cam.focal_px()).atan();
                    altitude_law
                        .update(&PoseEstimate {
                            image_angle_rad: elevation,
                            ray_heading_rad: elevation,
                            capture_time_s: tc,
                        })
                        .clamp(p.min_duty_pct, p.max_duty_pct)
                } else {
                    p.trim_duty_pct
                };
                (heading, duty)
            },
        );
        match arrived {
            Ok(Some((heading, duty))) => {
                self.input.heading_command_rad = heading;
                self.input.duty_pct = duty;
            }
            Ok(None) => {}
            Err((k0, p0)) => {
                return Err(Outcome3d::LeftView {
                    time_s: k0 as f64 * dt,
                    x_m: p0[0],
                    y_m: p0[1],
                    z_m: p0[2],
                })
            }
        }
        Ok(self.input)
    }

    /// The recorded sample before the next inner step with the body at `x` and its
    /// heading loop at `heading_ref_rad` (call after [`Self::before_step`]).
    pub fn point(&self, x: &[f64; STATE_LEN], heading_ref_rad: f64) -> TrajectoryPoint3d {
        let [px, py, pz] = scenario_position(x);
        let s = State3d::from_array(x);
        let (roll, pitch, _) = s.euler_rad();
        let v = s.velocity_body_mps;
        TrajectoryPoint3d {
            time_s: self.time_s(),
            x_m: px,
            y_m: py,
            z_m: pz,
            heading_rad: heading_ref_rad,
            pitch_rad: pitch,
            roll_rad: roll,
            speed_mps: (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
            heading_command_rad: self.input.heading_command_rad,
            duty_pct: self.input.duty_pct,
        }
    }

    /// Ends the inner step that took the body from `y0` to `y1`: the outcome if the
    /// flight ended in it (window plane, floor, ceiling, wall) or reached the time
    /// limit.
    pub fn after_step(
        &mut self,
        y0: &[f64; STATE_LEN],
        y1: &[f64; STATE_LEN],
    ) -> Option<Outcome3d> {
        let t = self.time_s();
        if let Some(o) = self.sim.end_of_step(t, y0, y1) {
            return Some(o);
        }
        self.k += 1;
        let max = self.sim.schedule.max_steps;
        (self.k >= max).then_some(Outcome3d::Timeout {
            time_s: max as f64 * self.sim.plane.dt_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::shard::Shard;
    use crate::studies::window::protocol_starts::front_protocol_starts;
    use crate::studies::window::trials::without_index;
    use crate::studies::window::trials::MapOptions as SuccessMap3dOptions;
    use crate::studies::window::trials::Select;
    use crate::studies::window::with_altitude_batch::fly_lockstep_batch;
    use crate::studies::window::with_altitude_batch::fly_lockstep_steppers;
    use crate::studies::window::with_altitude_batch::Cell3dResult;
    use crate::studies::window::with_altitude_batch::ProtocolTrial3d;
    use rand::SeedableRng;

    fn success_map3d(
        s: &Window3dSim,
        cells: &[(f64, f64, f64)],
        o: &SuccessMap3dOptions,
        p: &(dyn Fn(u64) + Sync),
    ) -> Vec<Cell3dResult> {
        without_index(success_map3d_sharded(s, cells, o, Shard::WHOLE, p))
    }

    fn success_map3d_sharded(
        s: &Window3dSim,
        cells: &[(f64, f64, f64)],
        o: &SuccessMap3dOptions,
        sh: Shard,
        p: &(dyn Fn(u64) + Sync),
    ) -> Vec<(usize, Cell3dResult)> {
        crate::studies::window::trials::success_map(s, cells, o, Select::Shard(sh), p)
    }

    fn protocol_trials3d(
        s: &Window3dSim,
        starts: &[(f64, f64, f64)],
        seed: u64,
    ) -> Vec<ProtocolTrial3d> {
        without_index(protocol_trials3d_sharded(s, starts, seed, Shard::WHOLE))
    }

    fn protocol_trials3d_sharded(
        s: &Window3dSim,
        starts: &[(f64, f64, f64)],
        seed: u64,
        sh: Shard,
    ) -> Vec<(usize, ProtocolTrial3d)> {
        crate::studies::window::trials::protocol_trials(s, starts, seed, Select::Shard(sh))
    }

    fn vehicle() -> Vehicle3d {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&path).unwrap();
        Vehicle3d::with_default_lateral(m.body, m.aero)
    }

    fn sim_with(p: Window3dParams) -> Window3dSim {
        Window3dSim::new(&WindowScenario::default(), &p, &vehicle()).unwrap()
    }

    #[test]
    fn a_rolled_launch_keeps_the_thrown_velocity_and_carries_its_rates() {
        let s = sim();
        let mut l = s.nominal_launch(0.2, 0.5, 1.0, 0.3);
        let level = s.initial_state(&l);
        l.roll_rad = 0.4;
        l.body_rates_radps = [0.5, -0.2, 1.0];
        let rolled = s.initial_state(&l);
        let world = |x: &State3d| {
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                x.attitude[0],
                x.attitude[1],
                x.attitude[2],
                x.attitude[3],
            ));
            q * Vector3::from(x.velocity_body_mps)
        };
        assert!((world(&rolled) - world(&level)).norm() < 1e-12);
        assert!((rolled.euler_rad().0 - 0.4).abs() < 1e-12);
        assert!(rolled.velocity_body_mps[1].abs() > 0.01);
        assert_eq!(rolled.rates_body_radps, [0.5, -0.2, 1.0]);
        assert_eq!(level.rates_body_radps, [0.0; 3]);
    }

    #[test]
    fn roll_and_rate_dispersion_leave_the_other_draws_as_they_are() {
        let plain = sim();
        let dispersed = sim_with(Window3dParams {
            launch_roll_std_deg: 20.0,
            launch_rate_std_dps: 90.0,
            ..Window3dParams::default()
        });
        let l0 = plain.nominal_launch(0.0, 0.5, 1.0, 0.0);
        let a = plain.perturb_launch(&l0, &mut rand_pcg::Pcg64::seed_from_u64(7));
        let b = dispersed.perturb_launch(&l0, &mut rand_pcg::Pcg64::seed_from_u64(7));
        assert_eq!((a.roll_rad, a.body_rates_radps), (0.0, [0.0; 3]));
        assert_eq!(
            Launch3d {
                roll_rad: 0.0,
                body_rates_radps: [0.0; 3],
                ..b
            },
            a
        );
        assert!(b.roll_rad != 0.0 && b.body_rates_radps.iter().all(|r| *r != 0.0));
        // Over many draws the spread is the one asked for.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let n = 4000;
        let rolls: Vec<f64> = (0..n)
            .map(|_| {
                dispersed
                    .perturb_launch(&l0, &mut rng)
                    .roll_rad
                    .to_degrees()
            })
            .collect();
        let sd = (rolls.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt();
        assert!((sd - 20.0).abs() < 1.0, "{sd}");
    }

    #[test]
    fn roll_and_rate_dispersion_are_refused_out_of_range_naming_the_key() {
        for (p, key) in [
            (
                Window3dParams {
                    launch_roll_std_deg: 50.0,
                    ..Window3dParams::default()
                },
                "window3d.launch_roll_std_deg",
            ),
            (
                Window3dParams {
                    launch_rate_std_dps: f64::NAN,
                    ..Window3dParams::default()
                },
                "window3d.launch_rate_std_dps",
            ),
        ] {
            let e = Window3dSim::new(&WindowScenario::default(), &p, &vehicle())
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{e}");
        }
    }

    fn sim() -> Window3dSim {
        sim_with(Window3dParams::default())
    }

    #[test]
    fn val_launch_at_the_window_centre_succeeds_near_the_centre() {
        let s = sim();
        let o = s.fly(&s.nominal_launch(0.0, 0.8, 1.0, 0.0), None, None);
        match o {
            Outcome3d::Success {
                cross_x_m,
                cross_z_m,
                ..
            } => {
                assert!(cross_x_m.abs() < 1e-6, "{o:?}");
                assert!((cross_z_m - 1.0).abs() < 0.1, "{o:?}");
            }
            other => panic!("expected success, got {other:?}"),
        }
    }

    #[test]
    fn val_zero_heading_launch_stays_in_the_vertical_plane() {
        let s = sim();
        let mut rec = Vec::new();
        s.fly(&s.nominal_launch(0.0, 0.8, 1.0, 0.0), None, Some(&mut rec));
        assert!(rec.len() > 300);
        for p in &rec {
            assert!(p.x_m.abs() < 1e-9 && p.heading_rad.abs() < 1e-9, "{p:?}");
        }
    }

    #[test]
    fn val_launches_aimed_high_or_low_miss_the_opening_vertically() {
        // 1.1 m before the window the duty's +-0.12 m/s cannot bring a launch 0.7 m off
        // the centre height back inside the opening's +-0.47 m.
        let s = sim();
        let o = s.fly(&s.nominal_launch(0.0, 2.5, 1.7, 0.0), None, None);
        match o {
            Outcome3d::High { cross_z_m, .. } => assert!(cross_z_m > 1.47, "{o:?}"),
            other => panic!("expected high, got {other:?}"),
        }
        let o = s.fly(&s.nominal_launch(0.0, 2.5, 0.3, 0.0), None, None);
        match o {
            Outcome3d::Low { cross_z_m, .. } => assert!(cross_z_m < 0.53, "{o:?}"),
            other => panic!("expected low, got {other:?}"),
        }
    }

    #[test]
    fn val_wide_launch_leaves_the_view() {
        let s = sim();
        let o = s.fly(
            &s.nominal_launch(0.3, 0.8, 1.0, 90f64.to_radians()),
            None,
            None,
        );
        assert_eq!(o.reason(), "left_view", "{o:?}");
        assert!(o.time_s() < 0.5, "{o:?}");
    }

    #[test]
    fn val_low_launch_needs_the_altitude_loop() {
        // 0.4 m below the centre line at 1.5 m: the launch transient loses 0.1 m.
        let launch = |s: &Window3dSim| s.nominal_launch(0.0, 1.5, 0.6, 0.0);
        let on = sim();
        let o = on.fly(&launch(&on), None, None);
        assert!(o.is_success(), "{o:?}");
        let off = sim_with(Window3dParams {
            altitude_guidance: false,
            ..Window3dParams::default()
        });
        let o = off.fly(&launch(&off), None, None);
        assert!(
            matches!(o, Outcome3d::Low { .. } | Outcome3d::Floor { .. }),
            "{o:?}"
        );
    }

    #[test]
    fn val_inner_step_of_one_300th_agrees_with_a_finer_step() {
        // RK4 at 1/300 s against 1/900 s (about the sagittal simulator's 1 ms), same
        // schedule: the crossing points agree to well under a millimetre.
        let coarse = sim();
        let fine = sim_with(Window3dParams {
            rk4_steps_per_inner_step: 3,
            ..Window3dParams::default()
        });
        for (x, y, z, h) in [
            (0.0, 0.8, 1.0, 0.0),
            (0.5, 1.0, 1.2, 0.3),
            (-0.6, 1.4, 0.8, -0.5),
        ] {
            let a = coarse.fly(&coarse.nominal_launch(x, y, z, h), None, None);
            let b = fine.fly(&fine.nominal_launch(x, y, z, h), None, None);
            match (a, b) {
                (
                    Outcome3d::Success {
                        cross_x_m: xa,
                        cross_z_m: za,
                        ..
                    },
                    Outcome3d::Success {
                        cross_x_m: xb,
                        cross_z_m: zb,
                        ..
                    },
                ) => assert!(
                    (xa - xb).abs() < 1e-5 && (za - zb).abs() < 1e-5,
                    "{a:?} {b:?}"
                ),
                other => panic!("expected two successes, got {other:?}"),
            }
        }
    }

    #[test]
    fn val_maps_identical_on_one_and_two_threads() {
        let s = sim();
        let mut cells = s.position_cells(0.8);
        cells.extend(s.height_cells(1.2));
        assert!(cells.len() > 8, "{}", cells.len());
        let opts = SuccessMap3dOptions {
            trials: 3,
            seed: 99,
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| success_map3d(&s, &cells, &opts, &|_| {}));
        let b = two.install(|| success_map3d(&s, &cells, &opts, &|_| {}));
        assert_eq!(a, b);
        let other = success_map3d(
            &s,
            &cells,
            &SuccessMap3dOptions { seed: 100, ..opts },
            &|_| {},
        );
        assert_ne!(a, other, "a different seed must draw different trials");
        assert!(a.iter().all(|c| c.trials == 3));
    }

    #[test]
    fn val_front_cell_succeeds_less_in_3d_than_in_2d() {
        // Measured (400 trials, seeds 1, 7, 2013): 3-D 84-87 %, 2-D 99-100 %. The 3-D
        // launch transient (0.85 m/s at 40 degrees surges to 1.6 m/s) carries wide
        // launches out of the view before the heading loop turns them.
        let s = sim();
        let seed = 2013;
        let trials = 40;
        let c3 = success_map3d(
            &s,
            &[(0.0, 0.8, 1.0)],
            &SuccessMap3dOptions { trials, seed },
            &|_| {},
        );
        let cells2 = s.plane.start_cells(0.8);
        let c2 = crate::studies::window::trials::success_map(
            &s.plane,
            &cells2,
            &SuccessMap3dOptions { trials, seed },
            Select::All,
            &|_| {},
        );
        let c2 = without_index(c2);
        let p2 = c2
            .iter()
            .find(|c| c.x_m == 0.0 && c.y_m == 0.8)
            .unwrap()
            .probability;
        let p3 = c3[0].probability;
        assert!(p2 >= 0.95 && p3 + 0.05 < p2, "3-D {p3}, 2-D {p2}");
    }

    #[test]
    fn regress_invalid_3d_parameters_are_named() {
        let v = vehicle();
        let sc = WindowScenario::default();
        let bad = |p: Window3dParams| Window3dSim::new(&sc, &p, &v).unwrap_err().to_string();
        let e = bad(Window3dParams {
            camera_height_m: f64::NAN,
            ..Window3dParams::default()
        });
        assert!(e.contains("window3d.camera_height_m"), "{e}");
        let e = bad(Window3dParams {
            max_duty_pct: 120.0,
            ..Window3dParams::default()
        });
        assert!(
            e.contains("window3d.max_duty_pct") && e.contains("120"),
            "{e}"
        );
        let e = bad(Window3dParams {
            window_center_height_m: 0.2,
            ..Window3dParams::default()
        });
        assert!(e.contains("window3d.window_center_height_m"), "{e}");
        let mut sc2 = WindowScenario::default();
        sc2.vehicle.max_steering_deg = Some(45.0);
        let e = Window3dSim::new(&sc2, &Window3dParams::default(), &v)
            .unwrap_err()
            .to_string();
        assert!(e.contains("vehicle.max_steering_deg"), "{e}");
    }

    #[test]
    fn regress_camera_sees_both_axes() {
        let s = sim();
        // Vertical half field of view: atan(0.75 tan 30 deg) = 23.4 degrees.
        assert!((s.vfov_rad().to_degrees() - 46.83).abs() < 0.01);
        let half = 0.5 * s.vfov_rad();
        let d = 2.0;
        assert!(s.sees(0.0, d, 1.0 + 0.99 * d * half.tan()));
        assert!(!s.sees(0.0, d, 1.0 + 1.01 * d * half.tan()));
        assert!(!s.sees(0.0, d, 1.0 - 1.01 * d * half.tan()));
        assert!(!s.is_start(0.0, 0.8, 0.5), "below the view at 0.8 m");
    }

    #[test]
    fn val_merged_shards_equal_the_whole_map_and_protocol_on_one_and_two_threads() {
        let s = sim();
        let cells = s.position_cells(0.8);
        assert!(cells.len() >= 3, "{}", cells.len());
        let opts = SuccessMap3dOptions { trials: 2, seed: 5 };
        let whole = success_map3d(&s, &cells, &opts, &|_| {});
        let starts = front_protocol_starts(&s, 5);
        let whole_p = protocol_trials3d(&s, &starts, 42);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for count in 1..=3u64 {
                let mut m: Vec<(usize, Cell3dResult)> = Vec::new();
                let mut p: Vec<(usize, ProtocolTrial3d)> = Vec::new();
                for i in 0..count {
                    let sh = Shard::new(i, count).unwrap();
                    m.extend(
                        pool.install(|| success_map3d_sharded(&s, &cells, &opts, sh, &|_| {})),
                    );
                    p.extend(pool.install(|| protocol_trials3d_sharded(&s, &starts, 42, sh)));
                }
                m.sort_by_key(|(i, _)| *i);
                p.sort_by_key(|(i, _)| *i);
                assert_eq!(
                    m.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
                    (0..cells.len()).collect::<Vec<_>>()
                );
                let m: Vec<Cell3dResult> = m.into_iter().map(|(_, c)| c).collect();
                assert_eq!(m, whole, "{count} shards, {threads} threads");
                let p: Vec<ProtocolTrial3d> = p.into_iter().map(|(_, t)| t).collect();
                assert_eq!(p, whole_p, "{count} shards, {threads} threads");
            }
        }
    }

    /// Launches as the map draws them (heading range, launch noise, noise seeds).
    fn map_launches(s: &Window3dSim, grid_m: f64, trials: u64) -> Vec<(Launch3d, Option<u64>)> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let st = &s.plane.scenario.study;
        let (h0, h1) = (
            st.heading_min_deg.to_radians(),
            st.heading_max_deg.to_radians(),
        );
        let mut out = Vec::new();
        for (x, y, z) in s.position_cells(grid_m) {
            for t in 0..trials {
                let heading = h0 + (h1 - h0) * rng.random::<f64>();
                let l = s.perturb_launch(&s.nominal_launch(x, y, z, heading), &mut rng);
                let seed = (t % 4 != 0).then(|| rng.random::<u64>());
                out.push((l, seed));
            }
        }
        out
    }

    fn one_flight_loop(s: &Window3dSim, launches: &[(Launch3d, Option<u64>)]) -> Vec<Outcome3d> {
        launches
            .iter()
            .map(|(l, seed)| match seed {
                Some(k) => s.fly(l, Some(&mut rand_pcg::Pcg64::seed_from_u64(*k)), None),
                None => s.fly(l, None, None),
            })
            .collect()
    }

    #[test]
    fn val_lockstep_flights_equal_the_one_flight_loop_bit_for_bit() {
        let s = sim();
        let launches = map_launches(&s, 0.5, 3);
        assert!(launches.len() > 20, "{}", launches.len());
        let one = one_flight_loop(&s, &launches);
        assert_eq!(fly_lockstep_steppers(&s, &launches), one);
        let kinds: std::collections::BTreeSet<usize> = one.iter().map(|o| o.index()).collect();
        assert!(kinds.len() >= 2, "{kinds:?}");
    }

    #[test]
    fn val_map_and_protocol_identical_for_any_chunk_size() {
        let mut s = sim();
        let cells = s.position_cells(0.8);
        let opts = SuccessMap3dOptions { trials: 3, seed: 5 };
        let starts = front_protocol_starts(&s, 5);
        let map = success_map3d(&s, &cells, &opts, &|_| {});
        let prot = protocol_trials3d(&s, &starts, 42);
        for chunk in [1, 5, 100_000] {
            s.batch.chunk_size = chunk;
            assert_eq!(
                success_map3d(&s, &cells, &opts, &|_| {}),
                map,
                "chunk {chunk}"
            );
            assert_eq!(protocol_trials3d(&s, &starts, 42), prot, "chunk {chunk}");
        }
    }

    #[test]
    fn val_exact_batch_flights_equal_the_one_flight_loop_bit_for_bit() {
        let s = sim();
        let launches = map_launches(&s, 0.5, 3);
        let one = one_flight_loop(&s, &launches);
        let batch = fly_lockstep_batch(&s, &launches, BatchMath::Exact).unwrap();
        for (i, (b, o)) in batch.iter().zip(&one).enumerate() {
            assert_eq!(b, o, "launch {i}: {:?}", launches[i]);
        }
        // Two RK4 steps an inner step, too.
        let s2 = sim_with(Window3dParams {
            rk4_steps_per_inner_step: 2,
            ..Default::default()
        });
        let l2 = &launches[..12];
        assert_eq!(
            fly_lockstep_batch(&s2, l2, BatchMath::Exact).unwrap(),
            one_flight_loop(&s2, l2)
        );
    }
}
