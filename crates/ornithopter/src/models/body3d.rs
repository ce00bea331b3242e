//! The 3-D rigid body: the sagittal model of equation 1.1 and the yaw plane's heading
//! model (eq. 1.2) in one six-degree-of-freedom body, with the tail's two controls and
//! the relative wind.
//!
//! # Frames
//!
//! - **World** (positions, wind): x forward (the heading-0 direction, the sagittal
//!   model's x), y to the left, z up. Right-handed; the sagittal plane is y = 0.
//! - **Level**: the world with y and z negated (x forward, y right, z down). Attitude is
//!   the rotation from body to level, so the identity quaternion is level flight at
//!   heading 0, and roll, pitch and heading are its Z-Y-X Euler angles in the usual
//!   aerospace sense: heading positive to the right (clockwise seen from above, as the
//!   report's yaw plane), pitch positive nose up (the sagittal `theta`), roll positive
//!   right wing down.
//! - **Body**: x_b forward along the body, y_b right, z_b down through the belly (the
//!   sagittal body frame plus y_b).
//!
//! # Forces and moments
//!
//! The air's velocity relative to the body is `v_air = v_body - R^T wind`. The tables
//! are looked up at the angle of attack in the symmetry plane, `alpha = atan2(w_air,
//! u_air)`, and at the *full* airspeed `|v_air|` (sideslip included): the tables were
//! measured without sideslip, and at the sideslips of a turn (a few degrees) taking the
//! whole relative wind is the smaller error of the two simple choices. Thrust acts along
//! +x_b and lift along -z_b, as in the sagittal model; the table's pitch moment and the
//! pitch damping `-Iyy c_q q` are unchanged.
//!
//! Lateral-directional terms (all reconstructed; values and sources in
//! [`Body3dParams`] and `docs/3d.md`):
//! - a side force `-m c_v v_air` (the body's and the wings' lateral drag);
//! - roll damping `-Ixx c_p p` and yaw damping `-Izz c_r r`: flapping wings damp body
//!   rotation in proportion to the rates ("flapping counter-torque", Cheng & Deng,
//!   IEEE T-RO 2011), as the pitch damping `c_q` does;
//! - a dihedral effect `L_v v_air` (roll moment from sideslip; the H2Bird's wings are
//!   V-shaped in the clap), which gives the roll-sideslip motion a restoring moment;
//! - the tail propeller under the on-board heading loop. The report identifies that
//!   loop as a whole: heading `psi` follows `K / (1 + R s)` of the commanded heading.
//!   Here the loop is realised as a tail yaw moment that makes the body yaw rate a
//!   first-order servo, `r' = w_h (r_des - r)`, towards the rate `r_des` at which the
//!   Euler heading rate `(q sin(phi) + r cos(phi)) / cos(theta)` equals
//!   `(K psi_c - psi) / R`: `N_tail = Izz w_h (r_des - r) + Izz c_r r + (w x I w)_z`,
//!   the last two terms being what the on-board PID's integral action cancels in a
//!   steady turn. With a fast inner bandwidth `w_h` the heading follows the identified
//!   lag; the yaw damping acts on its own only when the tail saturates. The tail's
//!   moment can be saturated (`max_tail_moment_nm`, unset by default: the report gives
//!   no figure for it).
//! - the tail elevator. The report's correction term `7 V / 3` N mm "is meant to behave
//!   like an elevator": it is taken as the elevator's moment at its trim deflection
//!   and stays in the table. A deflection `delta_e` away from trim adds
//!   `k_e V^2 delta_e` (the tail's moment scales with dynamic pressure), so an elevator
//!   command can trim the vehicle at other speeds. `delta_e = 0` is the sagittal model.
//!
//! With zero sideslip, roll, heading and lateral rates (no yaw command, no lateral
//! wind) the lateral equations stay at zero and the longitudinal ones are term for term
//! equation 1.1.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::models::sagittal::AeroForces;

use crate::models::aero::AeroModel;
use crate::models::sagittal::BodyParams;
use crate::models::vehicle::EvalReport;
use crate::models::vehicle::Rhs;
use crate::models::vehicle::VehicleInput;
use crate::models::vehicle::VehicleModel;
use crate::models::yaw::HeadingModel;

/// Number of state components: position (3), attitude quaternion (4), body velocity
/// (3), body rates (3).
pub const STATE_LEN: usize = 13;

/// The lateral-directional and control parameters of the 3-D body (the longitudinal ones
/// are the sagittal [`BodyParams`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Body3dParams {
    /// Roll moment of inertia, kg m^2. Default 2.0e-5 (ASSUMED: the report gives only
    /// Iyy = 3.0e-5; a slender body with light wings of 26.5 cm span).
    pub ixx_kgm2: f64,
    /// Yaw moment of inertia, kg m^2. Default 4.5e-5 (ASSUMED: about Ixx + Iyy, as for
    /// a mass spread in the x-y plane).
    pub izz_kgm2: f64,
    /// Roll-rate damping `c_p`, 1/s. Default 20 (RECONSTRUCTED: equal to the pitch
    /// damping `c_q`; Cheng & Deng 2011 find flapping damping of the same order about
    /// the roll and pitch axes).
    pub roll_damping_per_s: f64,
    /// Yaw-rate damping `c_r`, 1/s. Default 5 (ASSUMED: weaker than roll and pitch,
    /// as Cheng & Deng find for yaw about the stroke plane's normal).
    pub yaw_damping_per_s: f64,
    /// Side-force coefficient `c_v` in `Y = -m c_v v_air`, 1/s. Default 4 (ASSUMED:
    /// a sideslip velocity decays in about 0.25 s).
    pub side_force_per_s: f64,
    /// Dihedral effect `L_v`: roll moment per m/s of sideslip velocity, N m s/m
    /// (negative: a slide to the right rolls the vehicle left). Default -1e-2
    /// (ASSUMED: keeps the sideslip of a 90-degree heading step at the 85 % trim under
    /// 3 degrees; with -2e-3 it reaches 10 degrees).
    pub dihedral_nm_per_mps: f64,
    /// Bandwidth `w_h` of the on-board yaw-rate loop that realises the heading model,
    /// 1/s. Default 100 (ASSUMED: fast against 1/R = 1.6 1/s; the loop runs at 300 Hz).
    pub heading_loop_bandwidth_per_s: f64,
    /// Largest tail-propeller yaw moment, N m; `None` for no limit. Default `None`.
    pub max_tail_moment_nm: Option<f64>,
    /// Elevator effectiveness `k_e`: pitch moment per (m/s)^2 of airspeed per radian of
    /// deflection from trim, N m s^2/m^2. Default 5.1e-3 (ASSUMED: a +-20 degree
    /// deflection at the 1.3 m/s trim moves the moment by as much as the report's
    /// whole elevator term, 7 * 1.3 / 3 = 3.03 N mm).
    pub elevator_nm_per_mps2_rad: f64,
}

impl Default for Body3dParams {
    fn default() -> Self {
        Self {
            ixx_kgm2: 2.0e-5,
            izz_kgm2: 4.5e-5,
            roll_damping_per_s: 20.0,
            yaw_damping_per_s: 5.0,
            side_force_per_s: 4.0,
            dihedral_nm_per_mps: -1e-2,
            heading_loop_bandwidth_per_s: 100.0,
            max_tail_moment_nm: None,
            elevator_nm_per_mps2_rad: 3.03e-3 / (1.3 * 1.3 * 20f64.to_radians()),
        }
    }
}

impl Body3dParams {
    /// Checks every parameter; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        let checks: [(&str, f64, bool, &str); 8] = [
            (
                "ixx_kgm2",
                self.ixx_kgm2,
                pos(self.ixx_kgm2) && self.ixx_kgm2 < 1.0,
                "a positive inertia below 1 kg m^2",
            ),
            (
                "izz_kgm2",
                self.izz_kgm2,
                pos(self.izz_kgm2) && self.izz_kgm2 < 1.0,
                "a positive inertia below 1 kg m^2",
            ),
            (
                "roll_damping_per_s",
                self.roll_damping_per_s,
                nonneg(self.roll_damping_per_s) && self.roll_damping_per_s <= 1e4,
                "a non-negative rate up to 1e4 1/s",
            ),
            (
                "yaw_damping_per_s",
                self.yaw_damping_per_s,
                nonneg(self.yaw_damping_per_s) && self.yaw_damping_per_s <= 1e4,
                "a non-negative rate up to 1e4 1/s",
            ),
            (
                "side_force_per_s",
                self.side_force_per_s,
                nonneg(self.side_force_per_s) && self.side_force_per_s <= 1e4,
                "a non-negative rate up to 1e4 1/s",
            ),
            (
                "dihedral_nm_per_mps",
                self.dihedral_nm_per_mps,
                self.dihedral_nm_per_mps.is_finite() && self.dihedral_nm_per_mps.abs() <= 1.0,
                "a finite moment within +-1 N m s/m",
            ),
            (
                "heading_loop_bandwidth_per_s",
                self.heading_loop_bandwidth_per_s,
                pos(self.heading_loop_bandwidth_per_s) && self.heading_loop_bandwidth_per_s <= 1e3,
                "a positive bandwidth up to 1000 1/s (the step must resolve it)",
            ),
            (
                "elevator_nm_per_mps2_rad",
                self.elevator_nm_per_mps2_rad,
                self.elevator_nm_per_mps2_rad.is_finite()
                    && self.elevator_nm_per_mps2_rad.abs() <= 1.0,
                "a finite effectiveness within +-1 N m s^2/m^2",
            ),
        ];
        for (name, value, ok, expected) in checks {
            if !ok {
                return Err(format!("{name} = {value}: expected {expected}"));
            }
        }
        if let Some(m) = self.max_tail_moment_nm {
            if !(pos(m) && m <= 1.0) {
                return Err(format!(
                    "max_tail_moment_nm = {m}: expected a positive moment up to 1 N m"
                ));
            }
        }
        Ok(())
    }
}

/// The 3-D vehicle: longitudinal body, lateral parameters, heading model and tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle3d {
    /// Mass, Iyy, gravity, pitch damping (shared with the sagittal model).
    pub body: BodyParams,
    /// Lateral-directional and control parameters.
    pub lateral: Body3dParams,
    /// The identified heading loop, `K / (1 + R s)`.
    pub heading: HeadingModel,
    /// The effective aerodynamic tables.
    pub aero: AeroModel,
}

/// The three inputs of the 3-D body.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Input3d {
    /// Wing-drive duty cycle, percent.
    pub duty_pct: f64,
    /// Heading command sent to the on-board heading loop, rad (world heading, positive
    /// to the right; not wrapped).
    pub heading_command_rad: f64,
    /// Elevator deflection from its trim setting, rad (positive pitches nose up).
    pub elevator_rad: f64,
}

/// The state of the 3-D body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State3d {
    /// World position (x forward, y left, z up), m.
    pub position_m: [f64; 3],
    /// Attitude: unit quaternion `[w, x, y, z]` from body to the level frame.
    pub attitude: [f64; 4],
    /// Body-frame velocity `(u, v, w)` over ground, m/s.
    pub velocity_body_mps: [f64; 3],
    /// Body rates `(p, q, r)`, rad/s.
    pub rates_body_radps: [f64; 3],
}

impl State3d {
    /// Whether a flight can start from this state: finite, and the attitude a unit
    /// quaternion within 1e-9. `what` names the state in the error ("initial", "reset").
    pub fn check_start(&self, what: &str) -> Result<(), String> {
        let x = self.to_array();
        if x.iter().any(|v| !v.is_finite()) {
            return Err(format!("the {what} state must be finite, got {self:?}"));
        }
        if (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6] - 1.0).abs() > 1e-9 {
            return Err(format!("the {what} attitude must be a unit quaternion"));
        }
        Ok(())
    }

    /// A state from the sagittal one: in the plane y = 0, wings level, heading 0.
    pub fn from_sagittal(s: &crate::models::sagittal::SagittalState) -> Self {
        let (sh, ch) = (0.5 * s.theta_rad).sin_cos();
        Self {
            position_m: [s.x_m, 0.0, s.z_m],
            attitude: [ch, 0.0, sh, 0.0],
            velocity_body_mps: [s.u_mps, 0.0, s.w_mps],
            rates_body_radps: [0.0, s.q_radps, 0.0],
        }
    }

    /// From roll, pitch and heading (rad), position, body velocity and rates.
    pub fn from_euler(
        position_m: [f64; 3],
        roll_rad: f64,
        pitch_rad: f64,
        heading_rad: f64,
        velocity_body_mps: [f64; 3],
        rates_body_radps: [f64; 3],
    ) -> Self {
        let q = UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, heading_rad);
        Self {
            position_m,
            attitude: [q.w, q.i, q.j, q.k],
            velocity_body_mps,
            rates_body_radps,
        }
    }

    /// The integrator's array.
    pub fn to_array(&self) -> [f64; STATE_LEN] {
        let mut a = [0.0; STATE_LEN];
        a[0..3].copy_from_slice(&self.position_m);
        a[3..7].copy_from_slice(&self.attitude);
        a[7..10].copy_from_slice(&self.velocity_body_mps);
        a[10..13].copy_from_slice(&self.rates_body_radps);
        a
    }

    /// From the integrator's array.
    pub fn from_array(a: &[f64; STATE_LEN]) -> Self {
        Self {
            position_m: [a[0], a[1], a[2]],
            attitude: [a[3], a[4], a[5], a[6]],
            velocity_body_mps: [a[7], a[8], a[9]],
            rates_body_radps: [a[10], a[11], a[12]],
        }
    }

    /// The sagittal state this one projects onto (x, z, u, w, pitch, q), for the
    /// sagittal controllers, which command the duty from the longitudinal states.
    pub fn sagittal(&self) -> crate::models::sagittal::SagittalState {
        let (_, pitch, _) = self.euler_rad();
        crate::models::sagittal::SagittalState {
            x_m: self.position_m[0],
            z_m: self.position_m[2],
            u_mps: self.velocity_body_mps[0],
            w_mps: self.velocity_body_mps[2],
            theta_rad: pitch,
            q_radps: self.rates_body_radps[1],
        }
    }

    /// Roll, pitch, heading, rad (heading in (-pi, pi]).
    pub fn euler_rad(&self) -> (f64, f64, f64) {
        quaternion(&self.attitude).euler_angles()
    }
}

/// The heading (unwrapped near `heading_ref_rad`) and the airspeed of a state array in a
/// world-frame wind, without the rest of the right-hand side: what the simulation loop
/// needs between steps.
pub fn heading_and_airspeed(
    x: &[f64; STATE_LEN],
    wind_world_mps: [f64; 3],
    heading_ref_rad: f64,
) -> (f64, f64) {
    let q = quaternion(&[x[3], x[4], x[5], x[6]]);
    let (_, _, psi_wrapped) = q.euler_angles();
    let wind_level = Vector3::new(wind_world_mps[0], -wind_world_mps[1], -wind_world_mps[2]);
    let v_air = Vector3::new(x[7], x[8], x[9]) - q.inverse_transform_vector(&wind_level);
    (unwrap_near(psi_wrapped, heading_ref_rad), v_air.norm())
}

/// `angle_rad` plus the multiple of 2 pi that brings it nearest `reference_rad`.
#[inline]
fn unwrap_near(angle_rad: f64, reference_rad: f64) -> f64 {
    reference_rad
        + (angle_rad - reference_rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI
}

/// The normalised attitude quaternion of a `[w, x, y, z]` array.
#[inline]
fn quaternion(a: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(a[0], a[1], a[2], a[3]))
}

/// Quantities computed with the derivative, for recording.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Aux3d {
    /// Table forces and moment at this condition (before the elevator increment).
    pub forces: AeroForces,
    /// Airspeed `|v_air|`, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack in the symmetry plane, rad.
    pub aoa_rad: f64,
    /// Sideslip `asin(v_air / |v_air|)`, rad.
    pub sideslip_rad: f64,
    /// Heading used by the on-board loop (unwrapped), rad.
    pub heading_rad: f64,
    /// Tail-propeller yaw moment, N m.
    pub tail_moment_nm: f64,
    /// True when the tail moment was saturated.
    pub tail_saturated: bool,
    /// Out-of-grid flags of the table look-up.
    pub outside: u8,
}

impl Vehicle3d {
    /// The 3-D vehicle of a sagittal model: its body and tables, with the default
    /// (reconstructed) lateral parameters and the report's heading model. Model files
    /// carry no lateral section, so this is how every command builds its 3-D vehicle.
    pub fn with_default_lateral(body: BodyParams, aero: AeroModel) -> Self {
        Self {
            body,
            lateral: Body3dParams::default(),
            heading: HeadingModel::default(),
            aero,
        }
    }

    /// Checks the body and lateral parameters.
    pub fn validate(&self) -> Result<(), String> {
        self.body.validate().map_err(str::to_string)?;
        self.lateral.validate()?;
        self.heading.validate().map_err(|e| e.to_string())
    }

    /// State derivative at a state array, for held inputs and a world-frame wind
    /// (x, y, z up; m/s). `heading_ref_rad` is an unwrapped heading near the current
    /// one (the previous step's), so that the heading loop sees a continuous angle.
    pub fn derivative(
        &self,
        x: &[f64; STATE_LEN],
        input: &Input3d,
        wind_world_mps: [f64; 3],
        heading_ref_rad: f64,
    ) -> ([f64; STATE_LEN], Aux3d) {
        let q = quaternion(&[x[3], x[4], x[5], x[6]]);
        let r_lb: Matrix3<f64> = q.to_rotation_matrix().into_inner();
        let v_b = Vector3::new(x[7], x[8], x[9]);
        let w_b = Vector3::new(x[10], x[11], x[12]);
        let (p, qr, r) = (w_b.x, w_b.y, w_b.z);
        let wind_level = Vector3::new(wind_world_mps[0], -wind_world_mps[1], -wind_world_mps[2]);
        let v_air = v_b - r_lb.transpose() * wind_level;
        let (ua, va, wa) = (v_air.x, v_air.y, v_air.z);
        let airspeed = (ua * ua + va * va + wa * wa).sqrt();
        let aoa = wa.atan2(ua);
        let sideslip = if airspeed > 0.0 {
            (va / airspeed).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        let (f, outside) = self.aero.forces(input.duty_pct, aoa, airspeed);
        let b = &self.body;
        let l = &self.lateral;
        let m = b.mass_kg;
        let g_body = r_lb.transpose() * Vector3::new(0.0, 0.0, b.gravity_mps2);

        // Forces per unit mass in the body frame.
        let fx = f.thrust_n / m;
        let fy = -l.side_force_per_s * va;
        let fz = -f.lift_n / m;
        let acc = Vector3::new(fx, fy, fz) + g_body - w_b.cross(&v_b);

        // Euler angles for the heading loop.
        let (phi, theta, psi_wrapped) = q.euler_angles();
        let psi = unwrap_near(psi_wrapped, heading_ref_rad);
        let psi_dot_des = self.heading.rate_radps(psi, input.heading_command_rad);
        let (sphi, cphi) = phi.sin_cos();
        let ctheta = theta.cos();
        // Body yaw rate that gives the desired Euler heading rate at the current p, q.
        let r_des = if cphi.abs() > 1e-6 {
            (psi_dot_des * ctheta - qr * sphi) / cphi
        } else {
            r
        };
        let (ixx, iyy, izz) = (l.ixx_kgm2, b.iyy_kgm2, l.izz_kgm2);
        let iw = Vector3::new(ixx * p, iyy * qr, izz * r);
        let gyro = w_b.cross(&iw);
        // The on-board loop's integral action rejects the airframe's yaw damping and
        // gyroscopic moment, so the inner loop is a first-order rate servo.
        let mut n_tail = izz * l.heading_loop_bandwidth_per_s * (r_des - r)
            + izz * l.yaw_damping_per_s * r
            + gyro.z;
        let mut tail_saturated = false;
        if let Some(max) = l.max_tail_moment_nm {
            if n_tail.abs() > max {
                n_tail = max.copysign(n_tail);
                tail_saturated = true;
            }
        }

        let moment = Vector3::new(
            l.dihedral_nm_per_mps * va - ixx * l.roll_damping_per_s * p,
            f.moment_nm + l.elevator_nm_per_mps2_rad * airspeed * airspeed * input.elevator_rad
                - iyy * b.pitch_damping_per_s * qr,
            n_tail - izz * l.yaw_damping_per_s * r,
        );
        // Euler's equations for principal axes: I w' = M - w x (I w).
        let wdot = Vector3::new(
            (moment.x - gyro.x) / ixx,
            (moment.y - gyro.y) / iyy,
            (moment.z - gyro.z) / izz,
        );

        // Position: level-frame velocity, then to the world's y left, z up.
        let v_level = r_lb * v_b;
        // Quaternion kinematics q' = q (0, w) / 2, plus a term that pulls |q| back to 1
        // so integration error cannot grow the norm (zero on the unit sphere).
        let qa = [x[3], x[4], x[5], x[6]];
        let norm_err = 1.0 - (qa[0] * qa[0] + qa[1] * qa[1] + qa[2] * qa[2] + qa[3] * qa[3]);
        let k_norm = 1.0;
        let qdot = [
            0.5 * (-qa[1] * p - qa[2] * qr - qa[3] * r) + k_norm * norm_err * qa[0],
            0.5 * (qa[0] * p + qa[2] * r - qa[3] * qr) + k_norm * norm_err * qa[1],
            0.5 * (qa[0] * qr - qa[1] * r + qa[3] * p) + k_norm * norm_err * qa[2],
            0.5 * (qa[0] * r + qa[1] * qr - qa[2] * p) + k_norm * norm_err * qa[3],
        ];
        let d = [
            v_level.x, -v_level.y, -v_level.z, qdot[0], qdot[1], qdot[2], qdot[3], acc.x, acc.y,
            acc.z, wdot.x, wdot.y, wdot.z,
        ];
        (
            d,
            Aux3d {
                forces: f,
                airspeed_mps: airspeed,
                aoa_rad: aoa,
                sideslip_rad: sideslip,
                heading_rad: psi,
                tail_moment_nm: n_tail,
                tail_saturated,
                outside,
            },
        )
    }
}

impl EvalReport for Aux3d {
    fn forces(&self) -> AeroForces {
        self.forces
    }
    fn outside(&self) -> u8 {
        self.outside
    }
    fn actuator_saturated(&self) -> bool {
        self.tail_saturated
    }
}

impl VehicleInput for Input3d {
    fn duty_pct(&self) -> f64 {
        self.duty_pct
    }
    fn with_duty_pct(self, duty_pct: f64) -> Self {
        Self { duty_pct, ..self }
    }
    fn is_finite(&self) -> bool {
        self.duty_pct.is_finite()
            && self.heading_command_rad.is_finite()
            && self.elevator_rad.is_finite()
    }
}

impl Rhs<STATE_LEN, Input3d, f64, Aux3d> for &Vehicle3d {
    #[inline]
    fn eval(
        &self,
        x: &[f64; STATE_LEN],
        input: &Input3d,
        wind_world_mps: [f64; 3],
        heading_ref_rad: &f64,
    ) -> ([f64; STATE_LEN], Aux3d) {
        self.derivative(x, input, wind_world_mps, *heading_ref_rad)
    }
}

impl VehicleModel<STATE_LEN> for Vehicle3d {
    type State = State3d;
    type Input = Input3d;
    type Eval = Aux3d;
    /// The unwrapped heading of the previous step, rad.
    type Memory = f64;
    const FLIES_IN_WIND: bool = true;
    type Rhs<'a> = &'a Vehicle3d;

    fn rhs(&self) -> &Vehicle3d {
        self
    }
    fn aero(&self) -> &AeroModel {
        &self.aero
    }
    fn validate(&self) -> Result<(), String> {
        Vehicle3d::validate(self)
    }
    fn to_array(s: &State3d) -> [f64; STATE_LEN] {
        s.to_array()
    }
    fn from_array(x: &[f64; STATE_LEN]) -> State3d {
        State3d::from_array(x)
    }
    fn check_initial(&self, x: &[f64; STATE_LEN]) -> Result<(), String> {
        State3d::from_array(x).check_start("initial")
    }
    fn initial_memory(&self, x: &[f64; STATE_LEN]) -> f64 {
        State3d::from_array(x).euler_rad().2
    }
    fn lookup_point(_: &[f64; STATE_LEN], input: &Input3d, eval: &Aux3d) -> [f64; 3] {
        [input.duty_pct, eval.aoa_rad, eval.airspeed_mps]
    }
    fn after_step(
        &self,
        x: &mut [f64; STATE_LEN],
        heading_ref_rad: &mut f64,
        wind_world_mps: [f64; 3],
    ) -> Option<(f64, f64)> {
        // Renormalise the quaternion; keep the heading loop's angle continuous.
        let n = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]).sqrt();
        if !(n.is_finite() && n > 0.0) || x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        for v in &mut x[3..7] {
            *v /= n;
        }
        let (heading, airspeed) = heading_and_airspeed(x, wind_world_mps, *heading_ref_rad);
        *heading_ref_rad = heading;
        let rate = x[10..13].iter().fold(0.0_f64, |m, w| m.max(w.abs()));
        Some((airspeed, rate))
    }
    fn height_m(x: &[f64; STATE_LEN]) -> f64 {
        x[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::sagittal::SagittalState;

    fn vehicle() -> Vehicle3d {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&path).unwrap();
        Vehicle3d::with_default_lateral(m.body, m.aero)
    }

    #[test]
    fn val_planar_state_gives_the_sagittal_derivative_term_for_term() {
        let v = vehicle();
        let sv = crate::models::Vehicle {
            body: v.body,
            aero: v.aero.clone(),
        };
        let s = SagittalState::from_world_velocity(0.3, -0.2, 1.1, 0.15, 0.8, 0.4);
        let (d2, _, _) = sv.derivative(85.0, &s.to_array());
        let x = State3d::from_sagittal(&s).to_array();
        let input = Input3d {
            duty_pct: 85.0,
            heading_command_rad: 0.0,
            elevator_rad: 0.0,
        };
        let (d3, aux) = v.derivative(&x, &input, [0.0; 3], 0.0);
        let tol = 1e-12;
        assert!((d3[0] - d2[0]).abs() < tol, "x' {} {}", d3[0], d2[0]);
        assert!((d3[2] - d2[1]).abs() < tol, "z' {} {}", d3[2], d2[1]);
        assert!((d3[7] - d2[2]).abs() < tol, "u' {} {}", d3[7], d2[2]);
        assert!((d3[9] - d2[3]).abs() < tol, "w' {} {}", d3[9], d2[3]);
        assert!((d3[11] - d2[5]).abs() < tol, "q' {} {}", d3[11], d2[5]);
        // Quaternion of a pure pitch: theta' = 2 (q_w q_y' - q_y q_w') = q.
        let theta_dot = 2.0 * (x[3] * d3[5] - x[5] * d3[3]);
        assert!((theta_dot - d2[4]).abs() < tol);
        // Lateral derivatives vanish.
        for k in [1, 4, 6, 8, 10, 12] {
            assert!(d3[k].abs() < tol, "component {k}: {}", d3[k]);
        }
        assert!(aux.sideslip_rad.abs() < tol);
    }

    #[test]
    fn val_heading_loop_turns_right_for_a_positive_command() {
        let v = vehicle();
        let x = State3d::from_euler([0.0; 3], 0.0, 0.5, 0.0, [1.2, 0.0, 0.6], [0.0; 3]).to_array();
        let input = Input3d {
            duty_pct: 85.0,
            heading_command_rad: 0.5,
            elevator_rad: 0.0,
        };
        let (d, aux) = v.derivative(&x, &input, [0.0; 3], 0.0);
        // Positive heading is to the right: the body yaw rate accelerates positive.
        assert!(d[12] > 0.0 && aux.tail_moment_nm > 0.0);
    }

    #[test]
    fn val_wind_enters_as_relative_air() {
        let v = vehicle();
        // Hovering in a 1.3 m/s headwind (wind towards -x) is flying at 1.3 m/s.
        let still = State3d::from_euler([0.0; 3], 0.0, 0.0, 0.0, [0.0; 3], [0.0; 3]).to_array();
        let input = Input3d {
            duty_pct: 85.0,
            ..Input3d::default()
        };
        let (_, aux) = v.derivative(&still, &input, [-1.3, 0.0, 0.0], 0.0);
        assert!((aux.airspeed_mps - 1.3).abs() < 1e-12 && aux.aoa_rad.abs() < 1e-12);
        // A wind blowing to the right (world -y) comes from the left: the body moves left
        // through the air, a negative sideslip.
        let (_, aux) = v.derivative(&still, &input, [0.0, -0.5, 0.0], 0.0);
        assert!(aux.sideslip_rad < 0.0, "{}", aux.sideslip_rad);
    }

    #[test]
    fn regress_invalid_lateral_parameters_are_named() {
        let p = Body3dParams {
            izz_kgm2: f64::NAN,
            ..Body3dParams::default()
        };
        assert!(p.validate().unwrap_err().contains("izz_kgm2"));
        let p = Body3dParams {
            max_tail_moment_nm: Some(0.0),
            ..Body3dParams::default()
        };
        assert!(p.validate().unwrap_err().contains("max_tail_moment_nm"));
    }
}
