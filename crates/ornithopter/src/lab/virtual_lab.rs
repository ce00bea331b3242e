//! The virtual lab: a "true" H2Bird and the two rigs that measure it the way the report
//! did, producing **synthetic** raw logs in the formats of [`crate::pipeline::wind_tunnel`]
//! and [`crate::pipeline::mocap`]. It exists so that the pipeline from raw logs to a
//! calibrated model runs end to end and so that users see the formats.
//!
//! # The true vehicle
//!
//! Its wing-beat-averaged forces are
//! `F = closed(alpha, V) + flapping(duty) + V g(duty)`:
//!
//! - `closed` and `flapping` are exactly the clean reconstructed tables of
//!   [`H2BirdReconstruction`] (linear in duty between the flapping nodes): what a fixed
//!   mount sees, with the wings closed in moving air or flapping in still air.
//! - `V g(duty)` is the interaction of flapping with the airflow, which the tunnel
//!   cannot see because it never flaps the wings in moving air (report Section 5.1). It
//!   vanishes in still air. `g` is piecewise linear over the free-flight duties and is
//!   designed by inverting the trim equations: at every row of [`FREE_FLIGHT`] it makes
//!   that row an exact equilibrium, so the true vehicle flies like the report's robot.
//!
//! On top of the average, the forces oscillate at the wing-beat frequency, 12 Hz at
//! 50 % duty to 20 Hz at 100 % (report Section 2.1), with amplitudes proportional to
//! duty.
//!
//! # The rigs
//!
//! - **Wind tunnel**: the robot on a sensor mount, pitched to the angle of attack in a
//!   horizontal wind, wings closed (every node of the closed-wing grid) or flapping in
//!   still air (every flapping node), and a tare trial (wind off, wings still) per mount
//!   attitude. The sensor sits below the centre of mass, rotated; it has a zero offset,
//!   white noise, and the mount a damped resonance that the wing beat and the tunnel's
//!   turbulence excite.
//! - **Motion capture**: open-loop flights of the true vehicle (flapping forces
//!   included, RK4 at 8 steps per frame) from noisy hand launches near the report's
//!   initial condition, in a hall without walls or floor, along random headings,
//!   sampled at the capture rate with position and attitude noise. One flight per
//!   campaign is cut short (caught by a net) so that the processing has a flight that
//!   never settles to report.
//!
//! All randomness comes from `rand_pcg::Pcg64` streams seeded from the lab's seed and
//! the trial or flight index, so the logs are identical run to run and thread count
//! does not matter.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::models::aero::AeroModel;

use crate::models::aero::Axis;

use crate::models::aero::Interpolation;

use crate::models::aero::OutOfGrid;

use crate::models::aero::Policies;

use crate::models::aero::RawAero;

use crate::integrate::rk4_step;
use crate::lab::reconstruct::H2BirdReconstruction;
use crate::lab::reconstruct::FREE_FLIGHT;
use crate::models::aero::Table3;
use crate::models::sagittal::state_derivative;
use crate::models::sagittal::AeroForces;
use crate::models::sagittal::BodyParams;
use crate::models::sagittal::SagittalState;
use crate::pipeline::mocap::FlightLog;
use crate::pipeline::mocap::FlightSpec;
use crate::pipeline::wind_tunnel::TrialSpec;
use crate::pipeline::wind_tunnel::Wings;
use crate::random::gaussian;

/// Wing-beat frequency at a duty cycle, Hz: 12 Hz at 50 % to 20 Hz at 100 %, linear
/// (report Section 2.1), extended linearly outside.
pub fn wing_beat_hz(duty_pct: f64) -> f64 {
    12.0 + 8.0 * (duty_pct - 50.0) / 50.0
}

/// The true vehicle (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct TrueVehicle {
    /// Mass properties.
    pub body: BodyParams,
    /// What the tunnel sees: closed wings in moving air and flapping in still air.
    pub tunnel: RawAero,
    /// Duty nodes of the interaction, percent (held constant outside).
    pub interaction_duty_pct: Vec<f64>,
    /// Interaction per unit airspeed at each node, `[N, N, N m]` per (m/s).
    pub interaction_per_mps: Vec<[f64; 3]>,
    /// Wing-beat oscillation amplitudes at 100 % duty `[thrust N, lift N, moment N m]`
    /// (proportional to duty).
    pub beat_amplitude: [f64; 3],
    /// Phases of the lift and moment oscillations behind thrust, rad.
    pub beat_phase_rad: [f64; 2],
}

impl TrueVehicle {
    /// The H2Bird of the bundled data: clean reconstructed tables plus the interaction
    /// that makes every [`FREE_FLIGHT`] row an equilibrium.
    pub fn h2bird(r: &H2BirdReconstruction) -> Self {
        let tunnel = r.raw();
        let seen = tunnel_model(&tunnel, &r.body);
        let w = r.body.weight_n();
        let mut duty = Vec::new();
        let mut per = Vec::new();
        for &(d, v, a, th) in &FREE_FLIGHT {
            let (f, _) = seen.forces(d, a.to_radians(), v);
            let th = th.to_radians();
            duty.push(d);
            per.push([
                (w * th.sin() - f.thrust_n) / v,
                (w * th.cos() - f.lift_n) / v,
                -f.moment_nm / v,
            ]);
        }
        Self {
            body: r.body,
            tunnel,
            interaction_duty_pct: duty,
            interaction_per_mps: per,
            beat_amplitude: [0.03, 0.05, 0.6e-3],
            beat_phase_rad: [0.7, 1.9],
        }
    }

    /// The interaction per unit airspeed at `duty_pct`.
    pub fn interaction_per_mps_at(&self, duty_pct: f64) -> [f64; 3] {
        let d = &self.interaction_duty_pct;
        let v = &self.interaction_per_mps;
        if d.is_empty() {
            return [0.0; 3];
        }
        if d.len() == 1 {
            return v[0];
        }
        let x = duty_pct.clamp(d[0], d[d.len() - 1]);
        let i = d.partition_point(|&n| n <= x).clamp(1, d.len() - 1);
        let t = (x - d[i - 1]) / (d[i] - d[i - 1]);
        std::array::from_fn(|c| v[i - 1][c] * (1.0 - t) + v[i][c] * t)
    }

    /// The wing-beat-averaged forces as a table on the union of the flapping and
    /// interaction duty nodes. Both parts are linear in duty between those nodes and
    /// the interaction is linear in airspeed, so multilinear interpolation of this table
    /// is the true average exactly.
    pub fn averaged_model(&self) -> AeroModel {
        let seen = tunnel_model(&self.tunnel, &self.body);
        let t = seen.table();
        let ax = t.axes();
        let mut duty: Vec<f64> = ax[0]
            .nodes()
            .iter()
            .chain(&self.interaction_duty_pct)
            .copied()
            .collect();
        duty.sort_by(f64::total_cmp);
        duty.dedup();
        let mut vals = Vec::with_capacity(duty.len() * ax[1].len() * ax[2].len());
        for &d in &duty {
            let g = self.interaction_per_mps_at(d);
            for &a in ax[1].nodes() {
                for &v in ax[2].nodes() {
                    let f = t.lookup([d, a, v]).values;
                    vals.push(std::array::from_fn(|c| f[c] + v * g[c]));
                }
            }
        }
        let table = Table3::new(
            [
                Axis::new("duty_pct", duty, OutOfGrid::Clamp).expect("sorted, distinct duty nodes"),
                ax[1].clone(),
                ax[2].clone(),
            ],
            vals,
            Interpolation::Linear,
        )
        .expect("grid of the tunnel tables");
        AeroModel::from_effective(table)
    }

    /// The wing-beat oscillation `[thrust N, lift N, moment N m]` at time `t_s`.
    pub fn beat(&self, duty_pct: f64, t_s: f64) -> [f64; 3] {
        let k = duty_pct / 100.0;
        let ph = std::f64::consts::TAU * wing_beat_hz(duty_pct) * t_s;
        [
            k * self.beat_amplitude[0] * ph.sin(),
            k * self.beat_amplitude[1] * (ph - self.beat_phase_rad[0]).sin(),
            k * self.beat_amplitude[2] * (ph - self.beat_phase_rad[1]).sin(),
        ]
    }
}

/// The combined tunnel tables without any correction: what the fixed mount sees.
pub fn tunnel_model(raw: &RawAero, body: &BodyParams) -> AeroModel {
    AeroModel::from_raw(raw, &[], body, Interpolation::Linear, Policies::default())
        .expect("the reconstructed tables are a valid grid")
}

/// The wind-tunnel rig.
#[derive(Debug, Clone, PartialEq)]
pub struct TunnelRig {
    /// Sensor sample rate, Hz. Default 250.
    pub sample_rate_hz: f64,
    /// Recording before the averaging window, s. Default 0.2.
    pub lead_in_s: f64,
    /// Window of closed-wing trials, s. Default 3 (report).
    pub closed_window_s: f64,
    /// Window of flapping trials, s. Default 5 (report).
    pub flapping_window_s: f64,
    /// Window of tare trials, s. Default 2.
    pub tare_window_s: f64,
    /// White noise of each force channel, N. Default 0.003 (about the Nano17's resolution).
    pub force_noise_n: f64,
    /// White noise of each torque channel, N m. Default 1.5e-5.
    pub torque_noise_nm: f64,
    /// Sensor zero offset `[fx, fy, fz` N`, tx, ty, tz` N m`]`.
    pub bias: [f64; 6],
    /// Mount resonance, Hz. Default 35.
    pub resonance_hz: f64,
    /// Damping ratio of the mount (foam). Default 0.1.
    pub damping_ratio: f64,
    /// Tunnel turbulence: standard deviation of the force fluctuation as a fraction of
    /// the mean closed-wing load. Default 0.03.
    pub turbulence: f64,
    /// Sensor origin relative to the centre of mass, body axes, m. Default 12 mm below.
    pub offset_m: [f64; 3],
    /// Sensor-to-body rotation `[roll, pitch, yaw]`, rad. Default upside down (roll
    /// 180 degrees) and turned by 90 degrees of yaw.
    pub rotation_rad: [f64; 3],
    /// Flapping duty nodes measured, percent. Default 50 to 100 in 10 % steps (report).
    pub flapping_duty_pct: Vec<f64>,
}

impl Default for TunnelRig {
    fn default() -> Self {
        Self {
            sample_rate_hz: 250.0,
            lead_in_s: 0.2,
            closed_window_s: 3.0,
            flapping_window_s: 5.0,
            tare_window_s: 2.0,
            force_noise_n: 0.003,
            torque_noise_nm: 1.5e-5,
            bias: [0.021, -0.013, 0.048, 2.1e-4, -1.7e-4, 0.9e-4],
            resonance_hz: 35.0,
            damping_ratio: 0.1,
            turbulence: 0.03,
            offset_m: [0.002, 0.0, 0.012],
            rotation_rad: [std::f64::consts::PI, 0.0, std::f64::consts::FRAC_PI_2],
            flapping_duty_pct: (0..6).map(|i| 50.0 + 10.0 * i as f64).collect(),
        }
    }
}

/// The motion-capture rig and the launches.
#[derive(Debug, Clone, PartialEq)]
pub struct MocapRig {
    /// Frame rate, Hz. Default 120.
    pub rate_hz: f64,
    /// Position noise per axis, m. Default 0.001.
    pub position_noise_m: f64,
    /// Attitude noise per body axis, rad. Default 0.5 degree.
    pub attitude_noise_rad: f64,
    /// Flight length, s. Default 12.
    pub flight_s: f64,
    /// Flights per duty cycle. Default 2.
    pub flights_per_duty: usize,
    /// Duty cycles flown, percent. Default 70 to 100 in 5 % steps (report).
    pub duty_pct: Vec<f64>,
    /// Launch speed mean and standard deviation, m/s. Default 0.85 and 0.08.
    pub launch_speed_mps: (f64, f64),
    /// Launch pitch mean and standard deviation, rad. Default 40 and 3 degrees.
    pub launch_pitch_rad: (f64, f64),
    /// Launch pitch-rate standard deviation, rad/s. Default 0.2.
    pub launch_rate_std_radps: f64,
    /// Launch height, m. Default 1.5.
    pub launch_height_m: f64,
    /// A flight cut short: `(duty %, length s)`. Default 90 %, 3.5 s.
    pub aborted: Option<(f64, f64)>,
}

impl Default for MocapRig {
    fn default() -> Self {
        Self {
            rate_hz: 120.0,
            position_noise_m: 0.001,
            attitude_noise_rad: 0.5f64.to_radians(),
            flight_s: 12.0,
            flights_per_duty: 2,
            duty_pct: (0..7).map(|i| 70.0 + 5.0 * i as f64).collect(),
            launch_speed_mps: (0.85, 0.08),
            launch_pitch_rad: (40f64.to_radians(), 3f64.to_radians()),
            launch_rate_std_radps: 0.2,
            launch_height_m: 1.5,
            aborted: Some((90.0, 3.5)),
        }
    }
}

/// The whole lab.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualLab {
    /// The vehicle measured.
    pub vehicle: TrueVehicle,
    /// The tunnel.
    pub tunnel: TunnelRig,
    /// The motion-capture system.
    pub mocap: MocapRig,
    /// Seed of every random stream. Default 2013.
    pub seed: u64,
}

/// Seed of the bundled H2Bird logs.
pub const H2BIRD_LAB_SEED: u64 = 2013;

impl VirtualLab {
    /// The lab behind the bundled H2Bird data.
    pub fn h2bird() -> Self {
        Self {
            vehicle: TrueVehicle::h2bird(&H2BirdReconstruction::default()),
            tunnel: TunnelRig::default(),
            mocap: MocapRig::default(),
            seed: H2BIRD_LAB_SEED,
        }
    }
}

/// One synthetic trial: its manifest row and its samples `[t, fx, fy, fz, tx, ty, tz]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticTrial {
    /// The manifest row.
    pub spec: TrialSpec,
    /// Samples in the sensor frame (N, N m).
    pub samples: Vec<[f64; 7]>,
    /// The wing-beat-averaged body load the trial measures `[thrust N, lift N, moment N m]`.
    pub true_mean: [f64; 3],
}

/// One synthetic flight.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticFlight {
    /// The manifest row.
    pub spec: FlightSpec,
    /// The capture.
    pub log: FlightLog,
}

/// What the lab produces.
#[derive(Debug, Clone, PartialEq)]
pub struct LabOutput {
    /// Wind-tunnel trials, tares first, then closed wings by angle and speed, then flapping.
    pub trials: Vec<SyntheticTrial>,
    /// Free flights.
    pub flights: Vec<SyntheticFlight>,
}

/// A generator of its own for each (domain, index) of a lab, from the lab's seed:
/// distinct, reproducible streams that do not depend on the order of the work.
pub(crate) fn stream(seed: u64, domain: u64, index: u64) -> Pcg64 {
    Pcg64::seed_from_u64(
        seed ^ domain.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03),
    )
}

pub(crate) fn fmt_node(x: f64) -> String {
    crate::formats::csv_table::fmt_axis(x)
}

/// Runs both rigs.
pub fn run_lab(lab: &VirtualLab) -> LabOutput {
    LabOutput {
        trials: tunnel_campaign(lab),
        flights: mocap_campaign(lab),
    }
}

/// The wind-tunnel campaign.
pub fn tunnel_campaign(lab: &VirtualLab) -> Vec<SyntheticTrial> {
    let rig = &lab.tunnel;
    let v = &lab.vehicle;
    let closed = &v.tunnel.closed;
    let mk = |name: String, wings, wind, aoa_rad: f64, duty, window_s, tare: String| TrialSpec {
        file: format!("trials/{name}.csv"),
        trial: name,
        wings,
        wind_speed_mps: wind,
        aoa_rad,
        duty_pct: duty,
        window_s,
        offset_m: rig.offset_m,
        rotation_rad: rig.rotation_rad,
        tare,
    };
    let tare_name = |a: f64| format!("tare_a{}", fmt_node(a.to_degrees()));
    let mut jobs: Vec<(TrialSpec, [f64; 3])> = Vec::new();
    let mut attitudes: Vec<f64> = closed.aoa_rad.clone();
    if !attitudes.contains(&0.0) {
        attitudes.push(0.0);
    }
    for &a in &attitudes {
        jobs.push((
            mk(
                tare_name(a),
                Wings::Tare,
                0.0,
                a,
                0.0,
                rig.tare_window_s,
                String::new(),
            ),
            [0.0; 3],
        ));
    }
    let nv = closed.airspeed_mps.len();
    for (i, val) in closed.values.iter().enumerate() {
        let a = closed.aoa_rad[i / nv];
        let w = closed.airspeed_mps[i % nv];
        let name = format!("c_a{}_v{}", fmt_node(a.to_degrees()), fmt_node(w));
        jobs.push((
            mk(
                name,
                Wings::Closed,
                w,
                a,
                0.0,
                rig.closed_window_s,
                tare_name(a),
            ),
            *val,
        ));
    }
    let seen = tunnel_model(&v.tunnel, &v.body);
    for &d in &rig.flapping_duty_pct {
        let f = seen.forces(d, 0.0, 0.0).0;
        jobs.push((
            mk(
                format!("f_d{}", fmt_node(d)),
                Wings::Flapping,
                0.0,
                0.0,
                d,
                rig.flapping_window_s,
                tare_name(0.0),
            ),
            [f.thrust_n, f.lift_n, f.moment_nm],
        ));
    }
    jobs.into_par_iter()
        .enumerate()
        .map(|(i, (spec, mean))| {
            let samples = record_trial(lab, &spec, mean, &mut stream(lab.seed, 1, i as u64));
            SyntheticTrial {
                spec,
                samples,
                true_mean: mean,
            }
        })
        .collect()
}

fn record_trial(
    lab: &VirtualLab,
    spec: &TrialSpec,
    mean: [f64; 3],
    rng: &mut Pcg64,
) -> Vec<[f64; 7]> {
    let rig = &lab.tunnel;
    let v = &lab.vehicle;
    let dt = 1.0 / rig.sample_rate_hz;
    let n = ((spec.window_s + rig.lead_in_s) * rig.sample_rate_hz).round() as usize;
    let sub = 4;
    let h = dt / sub as f64;
    let wn = std::f64::consts::TAU * rig.resonance_hz;
    let zeta = rig.damping_ratio;
    let rot = crate::pipeline::wind_tunnel::sensor_to_body(spec.rotation_rad);
    let r = nalgebra::Vector3::from(spec.offset_m);
    let w = v.body.weight_n();
    let (sa, ca) = spec.aoa_rad.sin_cos();
    // Weight in body axes with the body pitched by the angle of attack.
    let weight_b = nalgebra::Vector3::new(-w * sa, 0.0, w * ca);
    let turb: [f64; 3] = std::array::from_fn(|c| {
        if spec.wings == Wings::Closed {
            rig.turbulence * mean[c].abs()
        } else {
            0.0
        }
    });
    // Mount resonance per body channel, started at rest on the mean load.
    let mut y = mean;
    let mut yd = [0.0; 3];
    let mut gust = [0.0; 3];
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * dt;
        for (c, g) in gust.iter_mut().enumerate() {
            *g = turb[c] * gaussian(rng);
        }
        for s in 0..sub {
            let ts = t + s as f64 * h;
            let beat = if spec.wings == Wings::Flapping {
                v.beat(spec.duty_pct, ts)
            } else {
                [0.0; 3]
            };
            for c in 0..3 {
                let u = mean[c] + beat[c] + gust[c];
                // Semi-implicit Euler keeps the static gain exactly 1.
                yd[c] += h * (wn * wn * (u - y[c]) - 2.0 * zeta * wn * yd[c]);
                y[c] += h * yd[c];
            }
        }
        let fb = nalgebra::Vector3::new(y[0], 0.0, -y[1]) + weight_b;
        let mb = nalgebra::Vector3::new(0.0, y[2], 0.0) - r.cross(&fb);
        let fs = rot.inverse() * fb;
        let ms = rot.inverse() * mb;
        let b = rig.bias;
        out.push([
            t,
            fs.x + b[0] + rig.force_noise_n * gaussian(rng),
            fs.y + b[1] + rig.force_noise_n * gaussian(rng),
            fs.z + b[2] + rig.force_noise_n * gaussian(rng),
            ms.x + b[3] + rig.torque_noise_nm * gaussian(rng),
            ms.y + b[4] + rig.torque_noise_nm * gaussian(rng),
            ms.z + b[5] + rig.torque_noise_nm * gaussian(rng),
        ]);
    }
    out
}

/// The free-flight campaign.
pub fn mocap_campaign(lab: &VirtualLab) -> Vec<SyntheticFlight> {
    let rig = &lab.mocap;
    let mut jobs: Vec<(String, f64, f64)> = Vec::new();
    for &d in &rig.duty_pct {
        for k in 0..rig.flights_per_duty {
            jobs.push((format!("ff_d{}_{}", fmt_node(d), k + 1), d, rig.flight_s));
        }
    }
    if let Some((d, secs)) = rig.aborted {
        jobs.push((format!("ff_d{}_net", fmt_node(d)), d, secs));
    }
    let model = lab.vehicle.averaged_model();
    jobs.into_par_iter()
        .enumerate()
        .map(|(i, (name, d, secs))| {
            let mut rng = stream(lab.seed, 2, i as u64);
            SyntheticFlight {
                spec: FlightSpec {
                    file: format!("flights/{name}.csv"),
                    flight: name,
                    duty_pct: d,
                },
                log: fly(lab, &model, d, secs, &mut rng),
            }
        })
        .collect()
}

fn fly(lab: &VirtualLab, model: &AeroModel, duty: f64, secs: f64, rng: &mut Pcg64) -> FlightLog {
    let rig = &lab.mocap;
    let v = &lab.vehicle;
    let body = v.body;
    let speed = rig.launch_speed_mps.0 + rig.launch_speed_mps.1 * gaussian(rng);
    let pitch = rig.launch_pitch_rad.0 + rig.launch_pitch_rad.1 * gaussian(rng);
    let q0 = rig.launch_rate_std_radps * gaussian(rng);
    let heading = std::f64::consts::TAU * rand::Rng::random::<f64>(rng);
    let y = SagittalState::from_world_velocity(0.0, rig.launch_height_m, speed, 0.0, pitch, q0)
        .to_array();
    let sub = 8;
    let frame = 1.0 / rig.rate_hz;
    let frames = (secs * rig.rate_hz).round() as usize;
    let mut f = |t: f64, s: &[f64; 6]| {
        let (a, _) = model.forces(duty, s[3].atan2(s[2]), (s[2] * s[2] + s[3] * s[3]).sqrt());
        let b = v.beat(duty, t);
        let forces = AeroForces {
            thrust_n: a.thrust_n + b[0],
            lift_n: a.lift_n + b[1],
            moment_nm: a.moment_nm + b[2],
        };
        state_derivative(&body, s, &forces)
    };
    capture(rig, heading, frames, frame, sub, y, &mut f, rng)
}

/// The motion-capture record of a sagittal flight in a launch heading: the body's
/// position and attitude at every frame with the rig's noise, the state advanced by
/// `sub` RK4 steps of `f` between frames. The state's first six entries are the sagittal
/// state `(x, z, u, w, theta, q)`; a body with more (the truth's wake) carries them along.
#[allow(clippy::too_many_arguments)] // the rig, the flight's schedule and its dynamics
pub(crate) fn capture<const N: usize>(
    rig: &MocapRig,
    heading: f64,
    frames: usize,
    frame: f64,
    sub: usize,
    mut y: [f64; N],
    f: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    rng: &mut Pcg64,
) -> FlightLog {
    use nalgebra::{Rotation3, UnitQuaternion, Vector3};
    let h = frame / sub as f64;
    let (sh, ch) = heading.sin_cos();
    let mut log = FlightLog {
        time_s: Vec::with_capacity(frames),
        position_m: Vec::with_capacity(frames),
        attitude: Vec::with_capacity(frames),
    };
    for k in 0..frames {
        let t = k as f64 * frame;
        let pn = [0, 1, 2].map(|_| rig.position_noise_m * gaussian(rng));
        log.time_s.push(t);
        log.position_m
            .push([y[0] * ch + pn[0], y[0] * sh + pn[1], y[1] + pn[2]]);
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), heading)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), -y[4])
            * Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let noise = Rotation3::new(Vector3::new(
            rig.attitude_noise_rad * gaussian(rng),
            rig.attitude_noise_rad * gaussian(rng),
            rig.attitude_noise_rad * gaussian(rng),
        ));
        let q = UnitQuaternion::from_rotation_matrix(&(r * noise));
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        log.attitude.push([s * q.w, s * q.i, s * q.j, s * q.k]);
        for j in 0..sub {
            y = rk4_step(f, t + j as f64 * h, &y, h);
        }
    }
    log
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::trim::solve_trim;
    use crate::models::Vehicle;

    #[test]
    fn val_true_vehicle_flies_at_the_free_flight_equilibria() {
        let tv = TrueVehicle::h2bird(&H2BirdReconstruction::default());
        let veh = Vehicle {
            body: tv.body,
            aero: tv.averaged_model(),
        };
        for &(d, v, a, th) in &FREE_FLIGHT {
            let t = solve_trim(&veh, d).unwrap();
            assert!(t.passively_stable, "{d} %");
            assert!(
                (t.airspeed_mps - v).abs() < 1e-6,
                "{d} %: {}",
                t.airspeed_mps
            );
            assert!((t.aoa_rad.to_degrees() - a).abs() < 1e-5);
            assert!((t.pitch_rad.to_degrees() - th).abs() < 1e-5);
        }
        // The tunnel cannot see the interaction: zero in still air.
        let m = tv.averaged_model();
        let seen = tunnel_model(&tv.tunnel, &tv.body);
        for d in [50.0, 75.0, 100.0] {
            assert_eq!(m.forces(d, 0.3, 0.0).0, seen.forces(d, 0.3, 0.0).0);
        }
    }

    #[test]
    fn val_wing_beat_spans_12_to_20_hz() {
        assert_eq!(wing_beat_hz(50.0), 12.0);
        assert_eq!(wing_beat_hz(100.0), 20.0);
    }
}
