//! The report's free-flight corrections of the wind-tunnel tables, as named, ordered,
//! recorded steps (report Section 2.3).

use serde::{Deserialize, Serialize};

use crate::models::aero::error::AeroError;
use crate::models::aero::table::Table3;
use crate::models::sagittal::BodyParams;

/// One correction of the combined table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Correction {
    /// Shift every node by a constant so that the free-flight point becomes an exact
    /// equilibrium of equation 1.1: at (`duty_pct`, `aoa_rad`, `airspeed_mps`) thrust
    /// equals `W sin(pitch)`, lift equals `W cos(pitch)` and the moment is zero.
    ///
    /// The report subtracts "the values provided by the wind tunnel at the free flight
    /// provided equilibrium point"; read literally that zeroes the forces, which cannot
    /// balance the weight. We read it as moving the zero of the *net* force and moment
    /// there, which is the only reading under which the point is an equilibrium. The
    /// shift is computed from the table as it stands when the step runs, so it is exact
    /// only if no later step changes the table at that point.
    EquilibriumShift {
        /// Duty cycle of the free-flight point, percent. H2Bird: 85.
        duty_pct: f64,
        /// Angle of attack of the free-flight point, rad. H2Bird: 53 degrees.
        aoa_rad: f64,
        /// Airspeed of the free-flight point, m/s. H2Bird: 1.3.
        airspeed_mps: f64,
        /// Pitch of the free-flight point, rad (fixes the flight-path angle there).
        pitch_rad: f64,
    },
    /// Add `moment_nm_at_reference * airspeed / reference_airspeed_mps` to the pitch
    /// moment: the report's elevator-like term `7 * windspeed / 3.0` N mm, which makes the
    /// moment rise with airspeed as free flight shows.
    PitchMomentAirspeedTerm {
        /// Moment added at the reference airspeed, N m. Report: 7 N mm = 0.007 N m.
        moment_nm_at_reference: f64,
        /// Reference airspeed, m/s. Report: 3.0.
        reference_airspeed_mps: f64,
    },
    /// The calibrated correction (`studies::calibrate`): what flapping in moving air adds
    /// to the still-air flapping forces, which a fixed mount cannot see. Each channel gets
    /// `airspeed * sum_k c[k] * s^k` (k = 0..3) with the scaled duty
    /// `s = clamp((duty - duty_center_pct) / duty_half_range_pct, -1, 1)`. The term
    /// vanishes in still air, so the measured still-air flapping table stays as measured,
    /// and it is held constant outside the duty range it was fitted on.
    AirflowInteraction {
        /// Centre of the duty scaling, percent (the middle of the fitted range).
        duty_center_pct: f64,
        /// Half-width of the duty scaling, percent (must be positive).
        duty_half_range_pct: f64,
        /// Coefficients `[thrust N/(m/s), lift N/(m/s), moment N m/(m/s)]`, each for the
        /// powers 0 to 3 of the scaled duty.
        coefficients: [[f64; 4]; 3],
    },
}

impl Correction {
    /// The name of the kind as written in model files.
    pub fn kind(&self) -> &'static str {
        match self {
            Correction::EquilibriumShift { .. } => "equilibrium_shift",
            Correction::PitchMomentAirspeedTerm { .. } => "pitch_moment_airspeed_term",
            Correction::AirflowInteraction { .. } => "airflow_interaction",
        }
    }
}

/// A correction with its name and on/off switch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionStep {
    /// Free-form name shown in reports.
    pub name: String,
    /// Off: recorded as skipped, table unchanged.
    pub enabled: bool,
    /// What the step does.
    pub correction: Correction,
}

/// What a step did to the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AppliedCorrection {
    /// The step as given.
    pub step: CorrectionStep,
    /// Whether it changed the table (false when disabled).
    pub applied: bool,
    /// Constant added to every thrust node, N (equilibrium shift), else 0.
    pub thrust_offset_n: f64,
    /// Constant added to every lift node, N, else 0.
    pub lift_offset_n: f64,
    /// Constant added to every moment node, N m (the airspeed term is not constant and
    /// reports 0 here).
    pub moment_offset_nm: f64,
}

/// Applies `steps` in order to `table`, returning the record of each.
pub fn apply_steps(
    table: &mut Table3,
    steps: &[CorrectionStep],
    body: &BodyParams,
) -> Result<Vec<AppliedCorrection>, AeroError> {
    let mut out = Vec::with_capacity(steps.len());
    for step in steps {
        let mut rec = AppliedCorrection {
            step: step.clone(),
            applied: false,
            thrust_offset_n: 0.0,
            lift_offset_n: 0.0,
            moment_offset_nm: 0.0,
        };
        if step.enabled {
            match step.correction {
                Correction::EquilibriumShift {
                    duty_pct,
                    aoa_rad,
                    airspeed_mps,
                    pitch_rad,
                } => {
                    let r = table.lookup([duty_pct, aoa_rad, airspeed_mps]);
                    if r.outside != 0 {
                        return Err(AeroError::Correction {
                            name: step.name.clone(),
                            reason: format!(
                                "the free-flight point ({duty_pct} %, {:.1} deg, {airspeed_mps} m/s) \
                                 is outside the table's grid",
                                aoa_rad.to_degrees()
                            ),
                        });
                    }
                    if ![duty_pct, aoa_rad, airspeed_mps, pitch_rad]
                        .iter()
                        .all(|x| x.is_finite())
                    {
                        return Err(AeroError::Correction {
                            name: step.name.clone(),
                            reason: "the free-flight point must be finite".into(),
                        });
                    }
                    let w = body.weight_n();
                    rec.thrust_offset_n = w * pitch_rad.sin() - r.values[0];
                    rec.lift_offset_n = w * pitch_rad.cos() - r.values[1];
                    rec.moment_offset_nm = -r.values[2];
                    let d = [rec.thrust_offset_n, rec.lift_offset_n, rec.moment_offset_nm];
                    for v in table.values_mut() {
                        for c in 0..3 {
                            v[c] += d[c];
                        }
                    }
                }
                Correction::PitchMomentAirspeedTerm {
                    moment_nm_at_reference,
                    reference_airspeed_mps,
                } => {
                    if !(reference_airspeed_mps > 0.0 && moment_nm_at_reference.is_finite()) {
                        return Err(AeroError::Correction {
                            name: step.name.clone(),
                            reason: "reference airspeed must be positive and the moment finite"
                                .into(),
                        });
                    }
                    let gain = moment_nm_at_reference / reference_airspeed_mps;
                    let axes = table.axes().clone();
                    let (n0, n1, n2) = (axes[0].len(), axes[1].len(), axes[2].len());
                    for i in 0..n0 {
                        for j in 0..n1 {
                            for (k, &v) in axes[2].nodes().iter().enumerate().take(n2) {
                                let f = table.flat(i, j, k);
                                table.values_mut()[f][2] += gain * v;
                            }
                        }
                    }
                }
                Correction::AirflowInteraction {
                    duty_center_pct,
                    duty_half_range_pct,
                    coefficients,
                } => {
                    let finite = coefficients.iter().flatten().all(|c| c.is_finite());
                    if !(duty_half_range_pct > 0.0 && duty_center_pct.is_finite() && finite) {
                        return Err(AeroError::Correction {
                            name: step.name.clone(),
                            reason:
                                "duty_half_range_pct must be positive and every coefficient finite"
                                    .into(),
                        });
                    }
                    let axes = table.axes().clone();
                    for i in 0..axes[0].len() {
                        let s = ((axes[0].nodes()[i] - duty_center_pct) / duty_half_range_pct)
                            .clamp(-1.0, 1.0);
                        let powers = [1.0, s, s * s, s * s * s];
                        let per_mps: [f64; 3] = std::array::from_fn(|c| {
                            (0..4).map(|k| coefficients[c][k] * powers[k]).sum()
                        });
                        for j in 0..axes[1].len() {
                            for (k, &v) in axes[2].nodes().iter().enumerate() {
                                let f = table.flat(i, j, k);
                                for (c, g) in per_mps.iter().enumerate() {
                                    table.values_mut()[f][c] += g * v;
                                }
                            }
                        }
                    }
                }
            }
            rec.applied = true;
            if let Some(e) = crate::models::aero::error::implausible(table) {
                return Err(AeroError::Correction {
                    name: step.name.clone(),
                    reason: format!("after this step the table has {e}"),
                });
            }
            let vals = table.values();
            if vals.len() > 1
                && vals
                    .iter()
                    .all(|v| (0..3).all(|c| (v[c] - vals[0][c]).abs() <= 1e-12))
            {
                return Err(AeroError::Correction {
                    name: step.name.clone(),
                    reason: format!(
                        "after this step every entry of the table is the same (thrust {:.3e} N, lift {:.3e} N, moment {:.3e} N mm at every node): the tables carry no aerodynamics",
                        vals[0][0], vals[0][1], vals[0][2] * 1e3
                    ),
                });
            }
        }
        out.push(rec);
    }
    Ok(out)
}
