//! The validation study: steady states of the uncorrected, report-corrected and
//! calibrated models against free flight (the report's Figures 3.5 to 3.10, for three
//! models instead of one).
//!
//! Every model is flown open loop for 15 s from the report's initial condition (0.85
//! m/s level, 40 degrees pitch) at every free-flight duty cycle; its steady state is
//! the mean of the last 3 s ([`crate::studies::sweep::steady_state`]). Errors are
//! simulation minus free flight. A flight that diverges or never settles is recorded as
//! such, with no error values.

use rayon::prelude::*;
use serde::Serialize;

use crate::models::aero::AeroModel;

use crate::models::aero::Interpolation;

use crate::models::aero::Policies;

use crate::analysis::calibrate::correction_steps;
use crate::analysis::calibrate::CalibrateError;
use crate::analysis::calibrate::CorrectionMethod;
use crate::analysis::calibrate::ReportOptions;
use crate::control::ConstantDuty;
use crate::models::aero::RawAero;
use crate::models::reference::FreeFlightPoint;
use crate::models::sagittal::BodyParams;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::sim::simulate;
use crate::sim::SimConfig;
use crate::studies::sweep::net_loads;
use crate::studies::sweep::steady_state;
use crate::studies::sweep::NetLoads;
use crate::studies::sweep::SteadyState;

/// One duty cycle of one model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// The simulated steady state, if the flight completed.
    pub simulated: Option<SteadyState>,
    /// The free-flight equilibrium.
    pub free_flight: FreeFlightPoint,
    /// Simulated minus free-flight speed, m/s.
    pub speed_error_mps: Option<f64>,
    /// Simulated minus free-flight angle of attack, degrees.
    pub aoa_error_deg: Option<f64>,
    /// Simulated minus free-flight pitch, degrees.
    pub pitch_error_deg: Option<f64>,
    /// `settled`, `not settled` (errors still given), or why the flight failed.
    pub status: String,
    /// The model's net loads at the free-flight equilibrium (zero if it is one).
    pub loads_at_free_flight: NetLoads,
    /// The model's net loads at its own simulated steady state.
    pub loads_at_simulated: Option<NetLoads>,
}

/// The validation of one model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelValidation {
    /// `uncorrected`, `report` or `calibrated`.
    pub model: String,
    /// One row per free-flight duty cycle.
    pub rows: Vec<ValidationRow>,
    /// Why the model could not be made from these data (then there are no rows).
    pub unavailable: Option<String>,
}

impl ModelValidation {
    /// Largest absolute speed error over the rows with one, m/s (infinite if a flight failed).
    pub fn max_abs_speed_error_mps(&self) -> f64 {
        self.rows
            .iter()
            .map(|r| r.speed_error_mps.map_or(f64::INFINITY, f64::abs))
            .fold(0.0, f64::max)
    }
    /// Largest absolute angle-of-attack error, degrees (infinite if a flight failed).
    pub fn max_abs_aoa_error_deg(&self) -> f64 {
        self.rows
            .iter()
            .map(|r| r.aoa_error_deg.map_or(f64::INFINITY, f64::abs))
            .fold(0.0, f64::max)
    }
}

/// Flies one model at every free-flight duty cycle.
pub fn validate_model(name: &str, v: &Vehicle, ff: &[FreeFlightPoint]) -> ModelValidation {
    let cfg = SimConfig::default();
    let rows = ff
        .par_iter()
        .map(|p| {
            let d = p.duty_pct;
            let at_ff = net_loads(v, d, p.aoa_rad, p.airspeed_mps, p.pitch_rad);
            let out = simulate(
                v,
                &mut ConstantDuty { duty_pct: d },
                SagittalState::report_initial(),
                &cfg,
            );
            let loops = |s: &SteadyState| match s.pitch_turns {
                0 => String::new(),
                n => format!(
                    " after {} full pitch turn{}",
                    n.abs(),
                    if n.abs() == 1 { "" } else { "s" }
                ),
            };
            let (steady, status) = match out {
                Ok(o) => match steady_state(&o.samples, 3.0) {
                    Some(s) if s.settled => (Some(s), format!("settled{}", loops(&s))),
                    Some(s) => (Some(s), format!("not settled{}", loops(&s))),
                    None => (None, "flight too short".to_string()),
                },
                Err(e) => (None, format!("failed: {e}")),
            };
            ValidationRow {
                duty_pct: d,
                simulated: steady,
                free_flight: *p,
                speed_error_mps: steady.map(|s| s.airspeed_mps - p.airspeed_mps),
                aoa_error_deg: steady.map(|s| (s.aoa_rad - p.aoa_rad).to_degrees()),
                pitch_error_deg: steady.map(|s| (s.pitch_rad - p.pitch_rad).to_degrees()),
                status,
                loads_at_free_flight: at_ff,
                loads_at_simulated: steady
                    .map(|s| net_loads(v, d, s.aoa_rad, s.airspeed_mps, s.pitch_rad)),
            }
        })
        .collect();
    ModelValidation {
        model: name.into(),
        rows,
        unavailable: None,
    }
}

/// The three models of the study from the raw tables and the free-flight equilibria
/// `ff`, in the order uncorrected, report, calibrated.
pub fn three_models(
    raw: &RawAero,
    body: &BodyParams,
    interpolation: Interpolation,
    policies: Policies,
    ff: &[FreeFlightPoint],
    report: &ReportOptions,
) -> Result<Vec<(&'static str, Vehicle)>, CalibrateError> {
    [
        ("uncorrected", CorrectionMethod::None),
        ("report", CorrectionMethod::Report),
        ("calibrated", CorrectionMethod::Calibrated),
    ]
    .into_iter()
    .map(|(name, m)| {
        let (steps, _) = correction_steps(m, raw, body, interpolation, policies, ff, report)?;
        let aero = AeroModel::from_raw(raw, &steps, body, interpolation, policies)?;
        Ok((name, Vehicle { body: *body, aero }))
    })
    .collect()
}

/// The whole study, at whatever duties the free flights have. A model that these data
/// cannot make (the calibrated one from fewer than four duties, or a fit that does not
/// fly its free flights) is reported as unavailable, with the reason, and the others
/// are still flown.
pub fn validate(
    raw: &RawAero,
    body: &BodyParams,
    interpolation: Interpolation,
    policies: Policies,
    ff: &[FreeFlightPoint],
    report: &ReportOptions,
) -> Result<Vec<ModelValidation>, CalibrateError> {
    if ff.is_empty() {
        return Err(CalibrateError::TooFewPoints {
            method: "validation",
            needed: "one free-flight equilibrium or more".into(),
            found: 0,
        });
    }
    let models = [
        ("uncorrected", CorrectionMethod::None),
        ("report", CorrectionMethod::Report),
        ("calibrated", CorrectionMethod::Calibrated),
    ];
    Ok(models
        .iter()
        .map(|&(name, m)| {
            let vehicle = correction_steps(m, raw, body, interpolation, policies, ff, report)
                .and_then(|(steps, _)| {
                    Ok(Vehicle {
                        body: *body,
                        aero: AeroModel::from_raw(raw, &steps, body, interpolation, policies)?,
                    })
                })
                .and_then(|v| {
                    if m == CorrectionMethod::Calibrated {
                        crate::analysis::calibrate::check_calibrated(&v, ff)?;
                    }
                    Ok(v)
                });
            match vehicle {
                Ok(v) => validate_model(name, &v, ff),
                Err(e) => ModelValidation {
                    model: name.into(),
                    rows: Vec::new(),
                    unavailable: Some(e.to_string()),
                },
            }
        })
        .collect())
}

/// A steady state or a free-flight equilibrium as a user reads it, angles in degrees.
/// Fields in alphabetical order, the order a JSON object of the validation keeps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EquilibriumReport {
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
}

impl EquilibriumReport {
    fn new(airspeed_mps: f64, aoa_rad: f64, pitch_rad: f64) -> Self {
        Self {
            airspeed_mps,
            aoa_deg: aoa_rad.to_degrees(),
            pitch_deg: pitch_rad.to_degrees(),
        }
    }
}

/// One row of the validation as the front ends report it (fields in alphabetical order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationRowReport {
    /// Angle-of-attack error, degrees.
    pub aoa_error_deg: Option<f64>,
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// The free-flight equilibrium.
    pub free_flight: EquilibriumReport,
    /// Net pitch moment at the free-flight equilibrium, N mm.
    pub moment_at_free_flight_nmm: f64,
    /// Pitch error, degrees.
    pub pitch_error_deg: Option<f64>,
    /// The simulated steady state, if the flight settled.
    pub simulated: Option<EquilibriumReport>,
    /// Speed error, m/s.
    pub speed_error_mps: Option<f64>,
    /// How the flight ended.
    pub status: String,
}

/// One model of the validation report: its rows, or why it could not be made.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ModelValidationReport {
    /// One row per free-flight duty cycle.
    Rows(Vec<ValidationRowReport>),
    /// Why the model could not be made from these data.
    Unavailable {
        /// The reason.
        unavailable: String,
    },
}

/// The validation keyed by model name (a later model of the same name replaces an
/// earlier one), as JSON and the Python package return it.
pub fn validation_report(
    v: &[ModelValidation],
) -> std::collections::BTreeMap<String, ModelValidationReport> {
    v.iter()
        .map(|m| {
            let report = match &m.unavailable {
                Some(why) => ModelValidationReport::Unavailable {
                    unavailable: why.clone(),
                },
                None => ModelValidationReport::Rows(
                    m.rows
                        .iter()
                        .map(|r| ValidationRowReport {
                            aoa_error_deg: r.aoa_error_deg,
                            duty_pct: r.duty_pct,
                            free_flight: EquilibriumReport::new(
                                r.free_flight.airspeed_mps,
                                r.free_flight.aoa_rad,
                                r.free_flight.pitch_rad,
                            ),
                            moment_at_free_flight_nmm: r.loads_at_free_flight.moment_nm * 1e3,
                            pitch_error_deg: r.pitch_error_deg,
                            simulated: r.simulated.map(|s| {
                                EquilibriumReport::new(s.airspeed_mps, s.aoa_rad, s.pitch_rad)
                            }),
                            speed_error_mps: r.speed_error_mps,
                            status: r.status.clone(),
                        })
                        .collect(),
                ),
            };
            (m.model.clone(), report)
        })
        .collect()
}

/// The validation as a text table.
pub fn validation_text(v: &[ModelValidation]) -> String {
    let mut s = String::from(
        "Steady state of the simulation minus free flight (15 s open loop from 0.85 m/s level, 40 deg pitch; mean of the last 3 s)\n\
         model         duty %   speed m/s   aoa deg   pitch deg   status\n",
    );
    let f = |x: Option<f64>, p: usize| x.map_or("     -".to_string(), |x| format!("{x:+.p$}"));
    for m in v {
        if let Some(why) = &m.unavailable {
            s.push_str(&format!(
                "{:<12} not made from these data: {why}\n",
                m.model
            ));
        }
        for r in &m.rows {
            s.push_str(&format!(
                "{:<12} {:>6}   {:>9}   {:>7}   {:>9}   {}\n",
                m.model,
                r.duty_pct,
                f(r.speed_error_mps, 3),
                f(r.aoa_error_deg, 2),
                f(r.pitch_error_deg, 2),
                r.status
            ));
        }
    }
    for m in v.iter().filter(|m| m.unavailable.is_none()) {
        s.push_str(&format!(
            "{:<12} max |speed error| {:.3} m/s, max |aoa error| {:.2} deg\n",
            m.model,
            m.max_abs_speed_error_mps(),
            m.max_abs_aoa_error_deg()
        ));
    }
    if let Some(c) = v
        .iter()
        .find(|m| m.model == "calibrated" && m.unavailable.is_none())
    {
        let met = c.max_abs_speed_error_mps() <= 0.1 && c.max_abs_aoa_error_deg() <= 2.0;
        s.push_str(&format!(
            "target of the calibrated model (|speed| <= 0.1 m/s and |aoa| <= 2 deg at every duty): {}\n",
            if met { "met" } else { "NOT met" }
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_keys_models_by_name_and_says_why_one_is_missing() {
        let v = [
            ModelValidation {
                model: "uncorrected".into(),
                rows: Vec::new(),
                unavailable: None,
            },
            ModelValidation {
                model: "calibrated".into(),
                rows: Vec::new(),
                unavailable: Some("too few duty cycles".into()),
            },
        ];
        assert_eq!(
            serde_json::to_string(&validation_report(&v)).unwrap(),
            r#"{"calibrated":{"unavailable":"too few duty cycles"},"uncorrected":[]}"#
        );
    }
}
