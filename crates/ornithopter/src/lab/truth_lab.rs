//! The report's two campaigns flown on the blade-element H2Bird ([`crate::models::truth`]),
//! producing **synthetic** raw logs in today's formats (the same [`LabOutput`] as the
//! reconstructed lab of [`crate::lab::virtual_lab`], so the same writers and the unchanged
//! pipeline take them).
//!
//! - **Wind tunnel**: the vehicle clamped at its centre of mass on a compliant mount
//!   (springs in x, z and pitch with the rig's resonance and damping ratio), the wing
//!   beat resolved. Closed wings at every node of the report's grid (-70 to 90 degrees
//!   by 10, 0 to 3 m/s by 0.5) in a wind with 1 % turbulence, flapping at every duty
//!   node in still air, one tare per mount attitude; the sensor frame, offset, zero
//!   offset and noise of [`TunnelRig`].
//! - **Motion capture**: free flights, wing beat resolved (RK4, `steps_per_frame` steps
//!   per 120 Hz frame), from noisy hand launches near the report's initial condition,
//!   along random headings, with the capture noise of [`MocapRig`]; one flight cut
//!   short by the net.
//!
//! Every random stream is seeded from the lab's seed and the trial or flight index, so
//! the logs do not depend on the thread count.

use nalgebra::Vector3;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::pipeline::mocap::FlightLog;

use crate::integrate::rk4_step;
use crate::lab::reconstruct::H2BirdReconstruction;
use crate::lab::virtual_lab::capture;
use crate::lab::virtual_lab::fmt_node;
use crate::lab::virtual_lab::LabOutput;
use crate::lab::virtual_lab::MocapRig;
use crate::lab::virtual_lab::SyntheticFlight;
use crate::lab::virtual_lab::SyntheticTrial;
use crate::lab::virtual_lab::TunnelRig;
use crate::models::truth::launch_state;
use crate::models::truth::H2BirdTruth;
use crate::models::truth::WingDrive;
use crate::models::truth::FREE_STATES;
use crate::models::truth::MOUNT_STATES;
use crate::pipeline::mocap::FlightSpec;
use crate::pipeline::wind_tunnel::sensor_to_body;
use crate::pipeline::wind_tunnel::TrialSpec;
use crate::pipeline::wind_tunnel::Wings;
use crate::random::gaussian;

/// Seed of the bundled blade-element logs.
pub const TRUTH_LAB_SEED: u64 = 2013;

/// The blade-element lab.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthLab {
    /// The vehicle measured.
    pub truth: H2BirdTruth,
    /// The tunnel (sample rate, windows, sensor, mount resonance and damping).
    pub tunnel: TunnelRig,
    /// The motion-capture system and the launches.
    pub mocap: MocapRig,
    /// Integration steps per sensor sample on the mount. Default 4 (1 kHz: 50 steps
    /// per beat at 20 Hz).
    pub tunnel_substeps: usize,
    /// Integration steps per motion-capture frame. Default 10 (1.2 kHz: 60 steps per
    /// beat at 20 Hz).
    pub steps_per_frame: usize,
    /// Tunnel turbulence: standard deviation of the wind speed per sensor sample, as a
    /// fraction of the wind speed. Default 0.01.
    pub turbulence_intensity: f64,
    /// Angle-of-attack nodes of the closed-wing grid, degrees. Default: the report's.
    pub aoa_nodes_deg: Vec<f64>,
    /// Wind-speed nodes of the closed-wing grid, m/s. Default: the report's.
    pub airspeed_nodes_mps: Vec<f64>,
    /// Seed of every random stream. Default 2013.
    pub seed: u64,
}

impl TruthLab {
    /// The lab with every default.
    pub fn h2bird() -> Self {
        let r = H2BirdReconstruction::default();
        Self {
            truth: H2BirdTruth::h2bird(),
            tunnel: TunnelRig::default(),
            mocap: MocapRig::default(),
            tunnel_substeps: 4,
            steps_per_frame: 10,
            turbulence_intensity: 0.01,
            aoa_nodes_deg: r.aoa_nodes_deg,
            airspeed_nodes_mps: r.airspeed_nodes_mps,
            seed: TRUTH_LAB_SEED,
        }
    }
}

/// The virtual lab's streams, in domains of their own (16 on) so the two labs never
/// share one.
fn stream(seed: u64, domain: u64, index: u64) -> Pcg64 {
    crate::lab::virtual_lab::stream(seed, domain + 16, index)
}

/// Runs both campaigns.
pub fn run_truth_lab(lab: &TruthLab) -> LabOutput {
    LabOutput {
        trials: truth_tunnel_campaign(lab),
        flights: truth_mocap_campaign(lab),
    }
}

/// The wind-tunnel campaign on the mount.
pub fn truth_tunnel_campaign(lab: &TruthLab) -> Vec<SyntheticTrial> {
    let rig = &lab.tunnel;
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
    let tare_name = |a: f64| format!("tare_a{}", fmt_node(a));
    let mut attitudes = lab.aoa_nodes_deg.clone();
    if !attitudes.contains(&0.0) {
        attitudes.push(0.0);
    }
    let mut jobs = Vec::new();
    for &a in &attitudes {
        jobs.push(mk(
            tare_name(a),
            Wings::Tare,
            0.0,
            a.to_radians(),
            0.0,
            rig.tare_window_s,
            String::new(),
        ));
    }
    for &a in &lab.aoa_nodes_deg {
        for &v in &lab.airspeed_nodes_mps {
            jobs.push(mk(
                format!("c_a{}_v{}", fmt_node(a), fmt_node(v)),
                Wings::Closed,
                v,
                a.to_radians(),
                0.0,
                rig.closed_window_s,
                tare_name(a),
            ));
        }
    }
    for &d in &rig.flapping_duty_pct {
        jobs.push(mk(
            format!("f_d{}", fmt_node(d)),
            Wings::Flapping,
            0.0,
            0.0,
            d,
            rig.flapping_window_s,
            tare_name(0.0),
        ));
    }
    jobs.into_par_iter()
        .enumerate()
        .map(|(i, spec)| {
            let (samples, true_mean) = record_trial(lab, &spec, &mut stream(lab.seed, 1, i as u64));
            SyntheticTrial {
                spec,
                samples,
                true_mean,
            }
        })
        .collect()
}

fn drive_of(spec: &TrialSpec) -> WingDrive {
    match spec.wings {
        Wings::Flapping => WingDrive::Flapping(spec.duty_pct),
        _ => WingDrive::Closed,
    }
}

/// One trial: the sensor samples and the wing-beat-averaged load it measures
/// `[thrust N, lift N, moment N m]`.
fn record_trial(lab: &TruthLab, spec: &TrialSpec, rng: &mut Pcg64) -> (Vec<[f64; 7]>, [f64; 3]) {
    let rig = &lab.tunnel;
    let t = &lab.truth;
    let drive = drive_of(spec);
    let (sa, ca) = spec.aoa_rad.sin_cos();
    let v = spec.wind_speed_mps;
    let (mean, wing_mean) = t.averaged_loads(drive, v * ca, v * sa, 0.0);
    let wt = t.body.weight_n();
    let wn = std::f64::consts::TAU * rig.resonance_hz;
    let (m, iy) = (t.body.mass_kg, t.body.iyy_kgm2);
    // Start deflected by the mean load, the wake at its mean: the lead-in then only
    // has to settle the beat.
    let mut y = [0.0; MOUNT_STATES];
    y[0] = (mean[0] - wt * sa) / (m * wn * wn);
    y[1] = (mean[1] + wt * ca) / (m * wn * wn);
    y[2] = mean[2] / (iy * wn * wn);
    y[6] = wing_mean[0];
    y[7] = wing_mean[1];
    let dt = 1.0 / rig.sample_rate_hz;
    let n = ((spec.window_s + rig.lead_in_s) * rig.sample_rate_hz).round() as usize;
    let sub = lab.tunnel_substeps.max(1);
    let h = dt / sub as f64;
    let rot_inv = sensor_to_body(spec.rotation_rad).inverse();
    let r = Vector3::from(spec.offset_m);
    let zeta = rig.damping_ratio;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t0 = k as f64 * dt;
        let l = t.mount_load(&y, rig.resonance_hz, zeta);
        let fb = Vector3::new(l[0], 0.0, l[1]);
        let mb = Vector3::new(0.0, l[2], 0.0) - r.cross(&fb);
        let fs = rot_inv * fb;
        let ms = rot_inv * mb;
        let b = rig.bias;
        out.push([
            t0,
            fs.x + b[0] + rig.force_noise_n * gaussian(rng),
            fs.y + b[1] + rig.force_noise_n * gaussian(rng),
            fs.z + b[2] + rig.force_noise_n * gaussian(rng),
            ms.x + b[3] + rig.torque_noise_nm * gaussian(rng),
            ms.y + b[4] + rig.torque_noise_nm * gaussian(rng),
            ms.z + b[5] + rig.torque_noise_nm * gaussian(rng),
        ]);
        let wind = v * (1.0 + lab.turbulence_intensity * gaussian(rng));
        let mut f = |ts: f64, s: &[f64; MOUNT_STATES]| {
            t.mount_derivative(drive, ts, s, spec.aoa_rad, wind, rig.resonance_hz, zeta)
        };
        for j in 0..sub {
            y = rk4_step(&mut f, t0 + j as f64 * h, &y, h);
        }
    }
    (out, [mean[0], -mean[1], mean[2]])
}

/// The free-flight campaign.
pub fn truth_mocap_campaign(lab: &TruthLab) -> Vec<SyntheticFlight> {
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
                log: fly(lab, d, secs, &mut rng),
            }
        })
        .collect()
}

fn fly(lab: &TruthLab, duty: f64, secs: f64, rng: &mut Pcg64) -> FlightLog {
    let rig = &lab.mocap;
    let speed = rig.launch_speed_mps.0 + rig.launch_speed_mps.1 * gaussian(rng);
    let pitch = rig.launch_pitch_rad.0 + rig.launch_pitch_rad.1 * gaussian(rng);
    let q0 = rig.launch_rate_std_radps * gaussian(rng);
    let heading = std::f64::consts::TAU * rand::Rng::random::<f64>(rng);
    // The wing beat starts at a random phase, as it would on a hand launch.
    let phase_s = rand::Rng::random::<f64>(rng) / lab.truth.stroke.frequency_hz(duty);
    let y = launch_state(0.0, rig.launch_height_m, speed, 0.0, pitch, q0);
    let sub = lab.steps_per_frame.max(1);
    let frame = 1.0 / rig.rate_hz;
    let frames = (secs * rig.rate_hz).round() as usize;
    let drive = WingDrive::Flapping(duty);
    let mut f = |t: f64, s: &[f64; FREE_STATES]| lab.truth.free_derivative(drive, t + phase_s, s);
    capture(rig, heading, frames, frame, sub, y, &mut f, rng)
}
