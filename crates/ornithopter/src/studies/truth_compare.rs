//! The report's question answered on the blade-element truth: does the tunnel model,
//! corrected as the report does, predict the truth's free flight?
//!
//! Inputs are what the pipeline made of the truth's campaigns (the tunnel tables and
//! the motion-capture free-flight table); the reference is the truth itself, flown
//! noise-free from the report's initial condition (0.85 m/s level, 40 degrees pitch)
//! and averaged over whole wing beats at the end of the flight. For every duty:
//! the truth's steady state, the uncorrected, report-corrected and calibrated table
//! models' steady states and their errors ([`crate::studies::validate`]), the loads
//! each model leaves at the truth's equilibrium, the truth's flapping-airflow
//! interaction there (its beat-averaged load minus what the tunnel measures: closed
//! wings in that wind plus flapping in still air), and the truth's equivalent pitch
//! damping. Also a held-out calibration (fit on some duties, predict the others), the
//! thrust-frequency exponent, and time histories of the truth against the table model
//! from the same launch.

use rayon::prelude::*;
use serde::Serialize;

use crate::models::aero::AeroModel;

use crate::models::aero::Interpolation;

use crate::models::aero::Policies;

use crate::analysis::calibrate::calibrate;
use crate::analysis::calibrate::CalibrateError;
use crate::analysis::calibrate::ReportOptions;
use crate::control::ConstantDuty;
use crate::models::aero::RawAero;
use crate::models::reference::FreeFlightPoint;
use crate::models::sagittal::BodyParams;
use crate::models::sagittal::SagittalState;
use crate::models::truth::fly_free;
use crate::models::truth::launch_state;
use crate::models::truth::H2BirdTruth;
use crate::models::truth::WingDrive;
use crate::models::Vehicle;
use crate::sim::simulate;
use crate::sim::SimConfig;
use crate::studies::validate::three_models;
use crate::studies::validate::validate_model;
use crate::studies::validate::ModelValidation;

/// The truth's wing-beat-averaged steady state at one duty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TruthSteady {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Mean airspeed, m/s.
    pub airspeed_mps: f64,
    /// Mean angle of attack, rad.
    pub aoa_rad: f64,
    /// Mean pitch, rad.
    pub pitch_rad: f64,
    /// Mean climb rate, m/s.
    pub climb_mps: f64,
    /// Peak-to-peak airspeed within the averaging window (the wing beat), m/s.
    pub beat_speed_spread_mps: f64,
    /// Change of the mean airspeed between the two halves of the window, m/s.
    pub drift_mps: f64,
    /// Mean body-frame velocity `(u, w)`, m/s.
    pub uw_mps: [f64; 2],
}

impl TruthSteady {
    /// As a free-flight point.
    pub fn point(&self) -> FreeFlightPoint {
        FreeFlightPoint {
            duty_pct: self.duty_pct,
            airspeed_mps: self.airspeed_mps,
            aoa_rad: self.aoa_rad,
            pitch_rad: self.pitch_rad,
        }
    }
}

/// Settings of the truth's reference flights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthFlightOptions {
    /// Flight length, s. Default 15 (as the validation's table flights).
    pub duration_s: f64,
    /// Averaging window at the end, s (rounded down to whole wing beats). Default 3.
    pub window_s: f64,
    /// Integration step, s. Default 1/1200.
    pub step_s: f64,
}

impl Default for TruthFlightOptions {
    fn default() -> Self {
        Self {
            duration_s: 15.0,
            window_s: 3.0,
            step_s: 1.0 / 1200.0,
        }
    }
}

/// One resolved truth flight from the report's initial condition: `(t, state)` at
/// every step.
pub fn truth_flight(
    truth: &H2BirdTruth,
    duty_pct: f64,
    o: &TruthFlightOptions,
) -> Vec<(f64, [f64; 8])> {
    let y0 = launch_state(0.0, 0.0, 0.85, 0.0, 40f64.to_radians(), 0.0);
    fly_free(
        truth,
        WingDrive::Flapping(duty_pct),
        y0,
        o.duration_s,
        o.step_s,
        1,
    )
}

/// The truth's steady state at a duty (see [`TruthSteady`]).
pub fn truth_steady(truth: &H2BirdTruth, duty_pct: f64, o: &TruthFlightOptions) -> TruthSteady {
    let tr = truth_flight(truth, duty_pct, o);
    let period = 1.0 / truth.stroke.frequency_hz(duty_pct);
    let beats = (o.window_s / period).floor().max(2.0);
    let steps = ((beats * period / o.step_s).round() as usize).clamp(2, tr.len());
    let tail = &tr[tr.len() - steps..];
    let n = tail.len() as f64;
    let mean = |f: &dyn Fn(&[f64; 8]) -> f64| tail.iter().map(|(_, y)| f(y)).sum::<f64>() / n;
    let speed = |y: &[f64; 8]| y[2].hypot(y[3]);
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (_, y)| {
            (l.min(speed(y)), h.max(speed(y)))
        });
    let half = tail.len() / 2;
    let m1 = tail[..half].iter().map(|(_, y)| speed(y)).sum::<f64>() / half as f64;
    let m2 = tail[half..].iter().map(|(_, y)| speed(y)).sum::<f64>() / (tail.len() - half) as f64;
    let u = mean(&|y| y[2]);
    let w = mean(&|y| y[3]);
    TruthSteady {
        duty_pct,
        airspeed_mps: mean(&speed),
        aoa_rad: mean(&|y| y[3].atan2(y[2])),
        pitch_rad: mean(&|y| y[4]),
        climb_mps: mean(&|y| {
            let (s, c) = y[4].sin_cos();
            y[2] * s - y[3] * c
        }),
        beat_speed_spread_mps: hi - lo,
        drift_mps: m2 - m1,
        uw_mps: [u, w],
    }
}

/// Beat-averaged loads `[thrust N, lift N, moment N m]` of the truth at `(duty, alpha,
/// V)`, with no pitch rate.
pub fn truth_loads(
    truth: &H2BirdTruth,
    drive: WingDrive,
    aoa_rad: f64,
    airspeed_mps: f64,
) -> [f64; 3] {
    truth_loads_split(truth, drive, aoa_rad, airspeed_mps).0
}

/// [`truth_loads`] and the wings' share of it.
pub fn truth_loads_split(
    truth: &H2BirdTruth,
    drive: WingDrive,
    aoa_rad: f64,
    airspeed_mps: f64,
) -> ([f64; 3], [f64; 3]) {
    let (s, c) = aoa_rad.sin_cos();
    let (l, w) = truth.averaged_loads(drive, airspeed_mps * c, airspeed_mps * s, 0.0);
    ([l[0], -l[1], l[2]], [w[0], -w[1], w[2]])
}

/// What the comparison finds at one duty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DutyFinding {
    /// The truth's steady state.
    pub truth: TruthSteady,
    /// The truth's beat-averaged load at its equilibrium minus the tunnel's view of the
    /// same point (closed wings in that wind plus flapping in still air), `[thrust N,
    /// lift N, moment N m]`: what superposing the two tunnel experiments misses.
    pub interaction: [f64; 3],
    /// The wings' share of [`Self::interaction`] (the rest is the tail, elevator and
    /// body in the wings' wake), `[thrust N, lift N, moment N m]`.
    pub interaction_wings: [f64; 3],
    /// Equivalent pitch damping of the truth at its equilibrium, 1/s (total).
    pub pitch_damping_per_s: f64,
    /// The wings' share of it, 1/s.
    pub wing_pitch_damping_per_s: f64,
    /// Yaw-rate damping `-dN/dr` of the flapping wings at the equilibrium, N m s/rad.
    pub wing_yaw_damping_nms: f64,
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthComparison {
    /// Per duty, the truth's side.
    pub duties: Vec<DutyFinding>,
    /// The three table models against the truth's steady states (uncorrected, report,
    /// calibrated; corrections fitted to the pipeline's free-flight table).
    pub models: Vec<ModelValidation>,
    /// Duties the held-out calibration was fitted on.
    pub held_out_fit_duties_pct: Vec<f64>,
    /// The held-out calibrated model against the truth at every duty.
    pub held_out: Option<ModelValidation>,
    /// Why the held-out calibration failed, if it did.
    pub held_out_error: Option<String>,
    /// Exponent `n` of `thrust ~ f^n` of the truth's still-air flapping thrust (exact
    /// beat averages at the tunnel's duty nodes).
    pub thrust_exponent_truth: f64,
    /// The same exponent from the pipeline's flapping table (measured).
    pub thrust_exponent_measured: f64,
    /// The table models' pitch damping, 1/s.
    pub table_pitch_damping_per_s: f64,
    /// Per duty, the least pitch damping (1/s, to 0.01) at which the report-corrected
    /// table model's trim is passively stable, searched in 0 to 40 1/s (`None`: no trim,
    /// or not stable even at 40).
    pub report_min_stable_pitch_damping_per_s: Vec<Option<f64>>,
}

/// The least pitch damping in `[0, 40]` 1/s at which the trim of `v` at `duty_pct` is
/// passively stable (bisection to 0.01 1/s, assuming stability once reached persists).
pub fn min_stable_pitch_damping(v: &Vehicle, duty_pct: f64) -> Option<f64> {
    let stable = |c: f64| {
        let w = Vehicle {
            body: BodyParams {
                pitch_damping_per_s: c,
                ..v.body
            },
            aero: v.aero.clone(),
        };
        crate::analysis::trim::solve_trim(&w, duty_pct)
            .map(|t| t.passively_stable)
            .unwrap_or(false)
    };
    let (mut lo, mut hi) = (0.0, 40.0);
    if stable(lo) {
        return Some(0.0);
    }
    if !stable(hi) {
        return None;
    }
    while hi - lo > 0.01 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// Least-squares slope of `ln y` against `ln x`.
pub fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// Runs the comparison. `raw` and `measured_ff` are the pipeline's output on the
/// truth's campaigns; `body` the table models' body (the H2Bird with c_q = 20 1/s);
/// `duties` the duties compared; `held_out_fit` the duties the held-out calibration is
/// fitted on.
#[allow(clippy::too_many_arguments)]
pub fn compare(
    truth: &H2BirdTruth,
    raw: &RawAero,
    measured_ff: &[FreeFlightPoint],
    body: &BodyParams,
    duties: &[f64],
    held_out_fit: &[f64],
    o: &TruthFlightOptions,
) -> Result<TruthComparison, CalibrateError> {
    let duties_found: Vec<DutyFinding> = duties
        .par_iter()
        .map(|&d| {
            let s = truth_steady(truth, d, o);
            let (full, full_w) =
                truth_loads_split(truth, WingDrive::Flapping(d), s.aoa_rad, s.airspeed_mps);
            let (closed, closed_w) =
                truth_loads_split(truth, WingDrive::Closed, s.aoa_rad, s.airspeed_mps);
            let (still, still_w) = truth_loads_split(truth, WingDrive::Flapping(d), 0.0, 0.0);
            let (cq, cqw) =
                truth.equivalent_pitch_damping(WingDrive::Flapping(d), s.uw_mps[0], s.uw_mps[1]);
            DutyFinding {
                truth: s,
                interaction: std::array::from_fn(|c| full[c] - closed[c] - still[c]),
                interaction_wings: std::array::from_fn(|c| full_w[c] - closed_w[c] - still_w[c]),
                pitch_damping_per_s: cq,
                wing_pitch_damping_per_s: cqw,
                wing_yaw_damping_nms: truth.wing_yaw_damping_nms(
                    WingDrive::Flapping(d),
                    s.uw_mps[0],
                    s.uw_mps[1],
                ),
            }
        })
        .collect();
    let reference: Vec<FreeFlightPoint> = duties_found.iter().map(|f| f.truth.point()).collect();
    let (interp, pol) = (Interpolation::Linear, Policies::default());
    let vehicles = three_models(
        raw,
        body,
        interp,
        pol,
        measured_ff,
        &ReportOptions::default(),
    )?;
    let models: Vec<ModelValidation> = vehicles
        .iter()
        .map(|(n, v)| validate_model(n, v, &reference))
        .collect();
    let fit: Vec<FreeFlightPoint> = measured_ff
        .iter()
        .filter(|p| held_out_fit.iter().any(|d| (d - p.duty_pct).abs() < 1e-9))
        .copied()
        .collect();
    let (held_out, held_out_error) = match calibrate(raw, body, interp, pol, &fit) {
        Ok(c) => {
            let aero = AeroModel::from_raw(raw, &[c.step], body, interp, pol)?;
            let v = Vehicle { body: *body, aero };
            (
                Some(validate_model("calibrated, held out", &v, &reference)),
                None,
            )
        }
        Err(e) => (None, Some(e.to_string())),
    };
    let truth_thrust: Vec<(f64, f64)> = raw
        .flapping
        .duty_pct
        .iter()
        .map(|&d| {
            (
                truth.stroke.frequency_hz(d),
                truth_loads(truth, WingDrive::Flapping(d), 0.0, 0.0)[0],
            )
        })
        .collect();
    let measured: Vec<(f64, f64)> = raw
        .flapping
        .duty_pct
        .iter()
        .zip(&raw.flapping.values)
        .map(|(&d, v)| (truth.stroke.frequency_hz(d), v[0]))
        .collect();
    Ok(TruthComparison {
        duties: duties_found,
        models,
        held_out_fit_duties_pct: held_out_fit.to_vec(),
        held_out,
        held_out_error,
        thrust_exponent_truth: log_log_slope(&truth_thrust),
        thrust_exponent_measured: log_log_slope(&measured),
        table_pitch_damping_per_s: body.pitch_damping_per_s,
        report_min_stable_pitch_damping_per_s: vehicles
            .iter()
            .find(|(n, _)| *n == "report")
            .map(|(_, v)| {
                duties
                    .par_iter()
                    .map(|&d| min_stable_pitch_damping(v, d))
                    .collect()
            })
            .unwrap_or_default(),
    })
}

/// One sample of a compared time history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HistorySample {
    /// Time, s.
    pub t_s: f64,
    /// Horizontal position, m.
    pub x_m: f64,
    /// Height, m.
    pub z_m: f64,
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, rad.
    pub aoa_rad: f64,
    /// Pitch, rad.
    pub pitch_rad: f64,
}

fn sample_of(t_s: f64, s: &SagittalState) -> HistorySample {
    HistorySample {
        t_s,
        x_m: s.x_m,
        z_m: s.z_m,
        airspeed_mps: s.airspeed_mps(),
        aoa_rad: s.aoa_rad(),
        pitch_rad: s.theta_rad,
    }
}

/// The truth's flight and a table model's flight from the same launch (the report's
/// initial condition), sampled every `every_s`.
pub fn time_histories(
    truth: &H2BirdTruth,
    table: &Vehicle,
    duty_pct: f64,
    o: &TruthFlightOptions,
    every_s: f64,
) -> (Vec<HistorySample>, Vec<HistorySample>) {
    let k = ((every_s / o.step_s).round() as usize).max(1);
    let tr: Vec<HistorySample> = truth_flight(truth, duty_pct, o)
        .iter()
        .step_by(k)
        .map(|(t, y)| {
            sample_of(
                *t,
                &SagittalState::from_array(&[y[0], y[1], y[2], y[3], y[4], y[5]]),
            )
        })
        .collect();
    let cfg = SimConfig {
        duration_s: o.duration_s,
        ..SimConfig::default()
    };
    let table_hist = match simulate(
        table,
        &mut ConstantDuty { duty_pct },
        SagittalState::report_initial(),
        &cfg,
    ) {
        Ok(out) => {
            let mut next = 0.0;
            let mut v = Vec::new();
            for s in &out.samples {
                if s.t_s + 1e-9 >= next {
                    v.push(sample_of(s.t_s, &s.state));
                    next += every_s;
                }
            }
            v
        }
        Err(_) => Vec::new(),
    };
    (tr, table_hist)
}
