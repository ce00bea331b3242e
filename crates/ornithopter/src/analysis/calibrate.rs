//! Correcting the wind-tunnel model with free-flight equilibria: the report's two
//! corrections, and a calibrated correction fitted to every equilibrium at once.
//!
//! # The report's method
//!
//! The elevator-like moment term `7 N mm * V / 3 m/s`, then the equilibrium shift to the
//! free-flight point at 85 % duty (report Section 2.3). The report quotes that point
//! rounded, "1.3 m/s and 53 degrees"; by default we round the measured equilibrium the
//! same way (0.1 m/s, 1 degree), so the method is the report's to the digit.
//!
//! # The calibrated correction
//!
//! The tunnel measures closed wings in moving air and flapping wings in still air; what
//! it cannot measure is how the flapping forces change once air flows past the flapping
//! wings. The calibrated model adds exactly that, and nothing else:
//! [`Correction::AirflowInteraction`], `V * sum_k c_k s^k` per channel with the scaled
//! duty `s` and k = 0..3 (12 parameters). Still-air values stay as measured.
//!
//! The parameters make every free-flight equilibrium an equilibrium of the corrected
//! model in the least-squares sense: at the point `i` the model must give thrust
//! `W sin(theta_i)`, lift `W cos(theta_i)` and zero moment. The correction is linear in
//! its parameters and the table interpolation is linear in the node values, so this is
//! a *linear* least-squares problem, solved by SVD. The design matrix is built by
//! applying the correction with one unit parameter to a zero table and interpolating at
//! the equilibria, so the fit sees the correction exactly as the simulator will. Rows
//! are scaled as the trim residual is (forces by the weight, the moment by the weight
//! times 1 cm).
//!
//! Equilibria alone cannot tell how the correction depends on airspeed at a fixed duty
//! (along the free-flight curve, duty and speed move together). Making the term
//! proportional to airspeed fixes that dependence from physics, not from the fit;
//! letting the fit choose it (e.g. a `V^2` term) gave models that fit the equilibria
//! and were speed-unstable.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::models::aero::AeroError;

use crate::models::aero::AeroModel;

use crate::models::aero::Correction;

use crate::models::aero::CorrectionStep;

use crate::models::aero::Interpolation;

use crate::models::aero::Policies;

use crate::formats::provenance::CalibrationRecord;
use crate::formats::provenance::CalibrationResidual;
use crate::models::aero::RawAero;
use crate::models::reference::FreeFlightPoint;
use crate::models::sagittal::BodyParams;

/// Errors of the correction methods.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CalibrateError {
    /// Not enough free-flight equilibria.
    #[error("the {method} correction needs {needed}; the free-flight table has {found}")]
    TooFewPoints {
        /// Method name.
        method: &'static str,
        /// What is needed.
        needed: String,
        /// Points available.
        found: usize,
    },
    /// An equilibrium lies outside the table grid.
    #[error("free-flight equilibrium at {duty_pct} % ({airspeed_mps:.3} m/s, {aoa_deg:.2} deg) lies outside the wind-tunnel grid")]
    OutsideGrid {
        /// Duty, percent.
        duty_pct: f64,
        /// Speed, m/s.
        airspeed_mps: f64,
        /// Angle of attack, degrees.
        aoa_deg: f64,
    },
    /// The least-squares problem is rank deficient.
    #[error("the calibration is underdetermined: the free-flight equilibria do not pin down {0} of the parameters")]
    RankDeficient(usize),
    /// Building the model failed.
    #[error(transparent)]
    Aero(#[from] AeroError),
}

/// How the tunnel model is corrected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CorrectionMethod {
    /// The tunnel tables as measured.
    None,
    /// The report's two corrections.
    Report,
    /// The calibrated airflow-interaction correction.
    Calibrated,
}

impl CorrectionMethod {
    /// The name used on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            CorrectionMethod::None => "none",
            CorrectionMethod::Report => "report",
            CorrectionMethod::Calibrated => "calibrated",
        }
    }
}

/// Options of the report's method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportOptions {
    /// Duty of the free-flight point of the shift, percent. Default 85.
    pub shift_duty_pct: f64,
    /// Round the point as the report quotes it (0.1 m/s, 1 degree). Default true.
    pub round_like_the_report: bool,
    /// Moment of the airspeed term at the reference speed, N m. Default 0.007.
    pub moment_nm_at_reference: f64,
    /// Reference speed of the airspeed term, m/s. Default 3.
    pub reference_airspeed_mps: f64,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self {
            shift_duty_pct: 85.0,
            round_like_the_report: true,
            moment_nm_at_reference: 0.007,
            reference_airspeed_mps: 3.0,
        }
    }
}

/// The report's two correction steps for a measured free-flight table.
pub fn report_steps(
    ff: &[FreeFlightPoint],
    o: &ReportOptions,
) -> Result<Vec<CorrectionStep>, CalibrateError> {
    let p = ff
        .iter()
        .find(|p| (p.duty_pct - o.shift_duty_pct).abs() < 1e-9)
        .ok_or_else(|| CalibrateError::TooFewPoints {
            method: "report",
            needed: format!("a free-flight equilibrium at {} % duty", o.shift_duty_pct),
            found: ff.len(),
        })?;
    let (v, a, th) = if o.round_like_the_report {
        (
            (p.airspeed_mps * 10.0).round() / 10.0,
            p.aoa_rad.to_degrees().round(),
            p.pitch_rad.to_degrees().round(),
        )
    } else {
        (
            p.airspeed_mps,
            p.aoa_rad.to_degrees(),
            p.pitch_rad.to_degrees(),
        )
    };
    Ok(vec![
        CorrectionStep {
            name: format!(
                "elevator-like airspeed moment term (report: {} * windspeed / {} N mm)",
                o.moment_nm_at_reference * 1e3,
                o.reference_airspeed_mps
            ),
            enabled: true,
            correction: Correction::PitchMomentAirspeedTerm {
                moment_nm_at_reference: o.moment_nm_at_reference,
                reference_airspeed_mps: o.reference_airspeed_mps,
            },
        },
        CorrectionStep {
            name: format!(
                "equilibrium shift to the free-flight point ({} %, {v} m/s, {a} deg)",
                p.duty_pct
            ),
            enabled: true,
            correction: Correction::EquilibriumShift {
                duty_pct: p.duty_pct,
                airspeed_mps: v,
                aoa_rad: a.to_radians(),
                pitch_rad: th.to_radians(),
            },
        },
    ])
}

/// A fitted calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The correction step to apply to the raw tables.
    pub step: CorrectionStep,
    /// Fit summary and residuals.
    pub record: CalibrationRecord,
}

/// Number of powers of the scaled duty per channel.
pub const POWERS: usize = 4;

/// Fits the calibrated correction (see the module documentation).
pub fn calibrate(
    raw: &RawAero,
    body: &BodyParams,
    interpolation: Interpolation,
    policies: Policies,
    ff: &[FreeFlightPoint],
) -> Result<Calibration, CalibrateError> {
    let base = AeroModel::from_raw(raw, &[], body, interpolation, policies)?;
    let mut duties: Vec<f64> = ff.iter().map(|p| p.duty_pct).collect();
    duties.sort_by(f64::total_cmp);
    duties.dedup();
    if duties.len() < POWERS {
        return Err(CalibrateError::TooFewPoints {
            method: "calibrated",
            needed: format!("equilibria at {POWERS} or more distinct duty cycles"),
            found: duties.len(),
        });
    }
    let (lo, hi) = (duties[0], duties[duties.len() - 1]);
    let center = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo);
    let axes = base.table().axes();
    for p in ff {
        let x = [p.duty_pct, p.aoa_rad, p.airspeed_mps];
        if (0..3).any(|k| x[k] < axes[k].min() || x[k] > axes[k].max()) {
            return Err(CalibrateError::OutsideGrid {
                duty_pct: p.duty_pct,
                airspeed_mps: p.airspeed_mps,
                aoa_deg: p.aoa_rad.to_degrees(),
            });
        }
    }
    let np = 3 * POWERS;
    let step_with = |coefficients: [[f64; POWERS]; 3]| {
        CorrectionStep {
        name: format!(
            "calibrated airflow interaction (fitted to {} free-flight equilibria, {lo} to {hi} % duty)",
            ff.len()
        ),
        enabled: true,
        correction: Correction::AirflowInteraction {
            duty_center_pct: center,
            duty_half_range_pct: half,
            coefficients,
        },
    }
    };
    let mut zero = base.table().clone();
    zero.values_mut().iter_mut().for_each(|v| *v = [0.0; 3]);
    let basis: Vec<AeroModel> = (0..np)
        .map(|b| {
            let mut c = [[0.0; POWERS]; 3];
            c[b / POWERS][b % POWERS] = 1.0;
            let mut t = zero.clone();
            crate::models::aero::corrections::apply_steps(&mut t, &[step_with(c)], body)?;
            Ok(AeroModel::from_effective(t))
        })
        .collect::<Result<_, AeroError>>()?;
    let w = body.weight_n();
    let scale = [w, w, w * 0.01];
    let mut a = DMatrix::zeros(3 * ff.len(), np);
    let mut y = DVector::zeros(3 * ff.len());
    for (i, p) in ff.iter().enumerate() {
        let (f, _) = base.forces(p.duty_pct, p.aoa_rad, p.airspeed_mps);
        let need = [
            w * p.pitch_rad.sin() - f.thrust_n,
            w * p.pitch_rad.cos() - f.lift_n,
            -f.moment_nm,
        ];
        for (b, m) in basis.iter().enumerate() {
            let (g, _) = m.forces(p.duty_pct, p.aoa_rad, p.airspeed_mps);
            let g = [g.thrust_n, g.lift_n, g.moment_nm];
            for c in 0..3 {
                a[(3 * i + c, b)] = g[c] / scale[c];
            }
        }
        for c in 0..3 {
            y[3 * i + c] = need[c] / scale[c];
        }
    }
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let tol = smax * 1e-10;
    let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
    if rank < np {
        return Err(CalibrateError::RankDeficient(np - rank));
    }
    let p = svd
        .solve(&y, tol)
        .map_err(|_| CalibrateError::RankDeficient(np - rank))?;
    let mut coefficients = [[0.0; POWERS]; 3];
    for b in 0..np {
        coefficients[b / POWERS][b % POWERS] = p[b];
    }
    let r = &a * &p - &y;
    let residuals: Vec<CalibrationResidual> = ff
        .iter()
        .enumerate()
        .map(|(i, q)| CalibrationResidual {
            duty_pct: q.duty_pct,
            thrust_n: r[3 * i] * scale[0],
            lift_n: r[3 * i + 1] * scale[1],
            moment_nmm: r[3 * i + 2] * scale[2] * 1e3,
        })
        .collect();
    let rms = |f: fn(&CalibrationResidual) -> f64| {
        (residuals.iter().map(|x| f(x).powi(2)).sum::<f64>() / residuals.len() as f64).sqrt()
    };
    Ok(Calibration {
        step: step_with(coefficients),
        record: CalibrationRecord {
            method: "linear least squares (SVD) of the equilibrium conditions at every free-flight point; \
                     rows scaled by the weight (forces) and the weight x 1 cm (moment)"
                .into(),
            parameters: np,
            equations: 3 * ff.len(),
            rms_thrust_n: rms(|x| x.thrust_n),
            rms_lift_n: rms(|x| x.lift_n),
            rms_moment_nmm: rms(|x| x.moment_nmm),
            residuals,
        },
    })
}

/// The correction steps of a method, and the calibration record if it fits one.
pub fn correction_steps(
    method: CorrectionMethod,
    raw: &RawAero,
    body: &BodyParams,
    interpolation: Interpolation,
    policies: Policies,
    ff: &[FreeFlightPoint],
    report: &ReportOptions,
) -> Result<(Vec<CorrectionStep>, Option<CalibrationRecord>), CalibrateError> {
    Ok(match method {
        CorrectionMethod::None => (Vec::new(), None),
        CorrectionMethod::Report => (report_steps(ff, report)?, None),
        CorrectionMethod::Calibrated => {
            let c = calibrate(raw, body, interpolation, policies, ff)?;
            (vec![c.step], Some(c.record))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::trim::solve_trim;
    use crate::lab::reconstruct::H2BirdReconstruction;
    use crate::models::Vehicle;

    #[test]
    fn val_calibration_recovers_planted_parameters() {
        let r = H2BirdReconstruction::default();
        let raw = r.raw();
        let planted = [
            [0.003, 0.007, -0.0025, 0.0004],
            [0.004, -0.021, 0.0023, 0.001],
            [1.25e-3, -0.45e-3, -0.2e-3, 0.05e-3],
        ];
        let truth_step = CorrectionStep {
            name: "planted".into(),
            enabled: true,
            correction: Correction::AirflowInteraction {
                duty_center_pct: 85.0,
                duty_half_range_pct: 15.0,
                coefficients: planted,
            },
        };
        let truth = Vehicle {
            body: r.body,
            aero: AeroModel::from_raw(
                &raw,
                &[truth_step],
                &r.body,
                Interpolation::Linear,
                Policies::default(),
            )
            .unwrap(),
        };
        // The planted vehicle's own equilibria are the free-flight data.
        let ff: Vec<FreeFlightPoint> = (0..7)
            .map(|i| {
                let d = 70.0 + 5.0 * i as f64;
                let t = solve_trim(&truth, d).unwrap();
                FreeFlightPoint {
                    duty_pct: d,
                    airspeed_mps: t.airspeed_mps,
                    aoa_rad: t.aoa_rad,
                    pitch_rad: t.pitch_rad,
                }
            })
            .collect();
        let c = calibrate(
            &raw,
            &r.body,
            Interpolation::Linear,
            Policies::default(),
            &ff,
        )
        .unwrap();
        let Correction::AirflowInteraction {
            duty_center_pct,
            duty_half_range_pct,
            coefficients,
        } = c.step.correction
        else {
            panic!("wrong kind")
        };
        assert_eq!((duty_center_pct, duty_half_range_pct), (85.0, 15.0));
        for ch in 0..3 {
            for k in 0..POWERS {
                let (got, want) = (coefficients[ch][k], planted[ch][k]);
                assert!(
                    (got - want).abs() <= 1e-6 * planted[ch][0].abs(),
                    "channel {ch} power {k}: {got} vs {want}"
                );
            }
        }
        assert!(c.record.rms_moment_nmm < 1e-9 && c.record.rms_lift_n < 1e-9);
    }

    #[test]
    fn val_report_steps_round_the_point_like_the_report() {
        let ff = [FreeFlightPoint {
            duty_pct: 85.0,
            airspeed_mps: 1.3021,
            aoa_rad: 53.04f64.to_radians(),
            pitch_rad: 52.97f64.to_radians(),
        }];
        let s = report_steps(&ff, &ReportOptions::default()).unwrap();
        match s[1].correction {
            Correction::EquilibriumShift {
                airspeed_mps,
                aoa_rad,
                pitch_rad,
                ..
            } => {
                assert_eq!(airspeed_mps, 1.3);
                assert_eq!(aoa_rad, 53f64.to_radians());
                assert_eq!(pitch_rad, 53f64.to_radians());
            }
            _ => panic!(),
        }
        let e = report_steps(&ff[..0], &ReportOptions::default()).unwrap_err();
        assert!(e.to_string().contains("85 % duty"), "{e}");
    }
}
