//! The minimum turn radius at a trim speed, by the report's rule on a flown 90-degree
//! heading step and by the tightest steady level turn of the 3-D trim
//! ([`crate::analysis::trim3d`]).

use serde::Serialize;

use crate::analysis::envelope::duty_scan;
use crate::analysis::envelope::trims_meeting;
use crate::analysis::envelope::TrimCondition;
use crate::analysis::trim3d::maneuver_envelope;
use crate::analysis::trim3d::solve_trim3d;
use crate::analysis::trim3d::tightest_turn;
use crate::analysis::trim3d::EnvelopeRow;
use crate::analysis::trim3d::EnvelopeSettings;
use crate::analysis::trim3d::Trim3d;
use crate::analysis::trim3d::Trim3dError;
use crate::analysis::trim3d::Trim3dInFileUnits;
use crate::analysis::trim3d::Trim3dSpec;
use crate::analysis::trim3d::TurnBound;
use crate::models::body3d::Input3d;
use crate::models::body3d::State3d;
use crate::models::body3d::Vehicle3d;
use crate::models::wind::WindField;
use crate::models::yaw::DEFAULT_SPEED_MPS;
use crate::models::Vehicle;
use crate::sim::request3d::RequestError;
use crate::sim::simulate3d::simulate3d;
use crate::sim::simulate3d::Sim3dConfig;

/// The minimum turn radius at a trim speed by the report's rule: `r = v t_rise / (pi/2)`
/// with `t_rise` the 10-90 % rise time of a 90-degree heading step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRule {
    /// Duty of the straight trim, percent.
    pub duty_pct: f64,
    /// Airspeed of the trim, m/s.
    pub airspeed_mps: f64,
    /// 10-90 % rise time of the 3-D heading step, s.
    pub rise_time_s: f64,
    /// `v t_rise / (pi / 2)`, m.
    pub radius_m: f64,
}

/// Flies a 90-degree heading step from the straight trim at `duty_pct` (8 s at 1 kHz)
/// and applies the report's rule to its rise time.
pub fn step_rule_radius(v: &Vehicle3d, duty_pct: f64) -> Result<StepRule, Trim3dError> {
    let trim = solve_trim3d(v, &Trim3dSpec::straight(duty_pct))?;
    let step = std::f64::consts::FRAC_PI_2;
    let t_step = 0.5;
    let k = v.heading.k;
    let mut pilot = |t: f64, _s: &State3d| {
        Ok(Input3d {
            duty_pct,
            heading_command_rad: if t >= t_step { step / k } else { 0.0 },
            elevator_rad: 0.0,
        })
    };
    let cfg = Sim3dConfig {
        duration_s: t_step + 12.0 * v.heading.r_s,
        ..Sim3dConfig::default()
    };
    let out = simulate3d(v, &mut pilot, trim.state(), &WindField::calm(), &cfg).map_err(|e| {
        Trim3dError::NoTrim {
            reason: format!("the heading step's flight failed: {e}"),
        }
    })?;
    let h: Vec<(f64, f64)> = out
        .samples
        .iter()
        .map(|s| (s.t_s, s.aux.heading_rad))
        .collect();
    let cross = |frac: f64| {
        h.windows(2)
            .find(|w| w[0].1 < frac * step && w[1].1 >= frac * step)
            .map(|w| w[0].0 + (frac * step - w[0].1) / (w[1].1 - w[0].1) * (w[1].0 - w[0].0))
    };
    let (Some(t10), Some(t90)) = (cross(0.1), cross(0.9)) else {
        return Err(Trim3dError::NoTrim {
            reason: "the heading step never reached 90 % of the step".into(),
        });
    };
    let rise = t90 - t10;
    Ok(StepRule {
        duty_pct,
        airspeed_mps: trim.airspeed_mps,
        rise_time_s: rise,
        radius_m: trim.airspeed_mps * rise / std::f64::consts::FRAC_PI_2,
    })
}

/// The minimum turn radius at one trim speed by both rules.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MinRadiusAtSpeed {
    /// Duty whose straight trim flies at the speed, percent.
    pub duty_pct: f64,
    /// The report's rule on the 3-D heading step.
    pub step_rule: StepRule,
    /// The tightest steady level turn at that duty.
    pub tightest_turn: Option<Trim3d>,
    /// What bounds it.
    pub turn_bound: TurnBound,
}

/// The step rule in the units of its files, the rise named for its percentages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepRuleInFileUnits {
    /// Airspeed of the trim, m/s.
    pub airspeed_mps: f64,
    /// 10-90 % rise time of the 3-D heading step, s.
    pub rise_time_10_90_s: f64,
    /// `v t_rise / (pi / 2)`, m.
    pub radius_m: f64,
}

/// The minimum radius at a speed in the units of its files (`envelope3d.json`). Its
/// JSON objects list their keys in alphabetical order, as `serde_json::Value` does,
/// when serialised through one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MinRadiusInFileUnits<'a> {
    /// Duty whose straight trim flies at the speed, percent.
    pub duty_pct: f64,
    /// The report's rule on the 3-D heading step.
    pub step_rule: StepRuleInFileUnits,
    /// The tightest steady level turn at that duty.
    pub tightest_level_turn: Option<Trim3dInFileUnits<'a>>,
    /// What bounds it, in words.
    pub turn_bound: String,
}

impl MinRadiusAtSpeed {
    /// This radius in the units of its files.
    pub fn in_file_units(&self) -> MinRadiusInFileUnits<'_> {
        MinRadiusInFileUnits {
            duty_pct: self.duty_pct,
            step_rule: StepRuleInFileUnits {
                airspeed_mps: self.step_rule.airspeed_mps,
                rise_time_10_90_s: self.step_rule.rise_time_s,
                radius_m: self.step_rule.radius_m,
            },
            tightest_level_turn: self.tightest_turn.as_ref().map(Trim3d::in_file_units),
            turn_bound: self.turn_bound.describe(),
        }
    }
}

/// The minimum turn radius at every duty whose straight trim flies at `speed_mps`, by
/// the step rule and by the tightest steady level turn.
pub fn min_radius_at_speed(
    v: &Vehicle3d,
    speed_mps: f64,
    step_radps: f64,
) -> Result<Vec<MinRadiusAtSpeed>, Trim3dError> {
    if !(speed_mps.is_finite() && speed_mps > 0.0) {
        return Err(Trim3dError::InvalidInput {
            name: "speed_mps",
            value: speed_mps,
            expected: "a positive speed".into(),
        });
    }
    let sv = Vehicle {
        body: v.body,
        aero: v.aero.clone(),
    };
    let scan = duty_scan(&sv);
    let rows = trims_meeting(&sv, &scan, &[TrimCondition::Airspeed { mps: speed_mps }]);
    rows[0]
        .trims
        .iter()
        .map(|t| {
            let step_rule = step_rule_radius(v, t.duty_pct)?;
            let (tightest_turn, turn_bound) = tightest_turn(v, t.duty_pct, 0.0, step_radps)?;
            Ok(MinRadiusAtSpeed {
                duty_pct: t.duty_pct,
                step_rule,
                tightest_turn,
                turn_bound,
            })
        })
        .collect()
}

/// Duty step of the maneuver envelope between the grid's nodes, percent.
pub const ENVELOPE_DUTY_STEP_PCT: f64 = 2.5;

/// The maneuver envelope of the 3-D body as asked for (`ornithopter trim3d
/// --envelope`): every node of the model's duty grid from 50 to 100 % and the duties
/// between them in steps of [`ENVELOPE_DUTY_STEP_PCT`] (the tables interpolate linearly
/// in duty), with the minimum turn radius at [`DEFAULT_SPEED_MPS`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ManeuverEnvelopeRequest {
    /// The scan's settings.
    pub settings: EnvelopeSettings,
}

/// A checked maneuver envelope: its duties.
#[derive(Debug, Clone, PartialEq)]
pub struct ManeuverEnvelopeScan {
    /// Duties, percent, increasing.
    pub duties_pct: Vec<f64>,
    /// The scan's settings.
    pub settings: EnvelopeSettings,
}

/// The maneuver envelope and the minimum turn radius at the report's speed.
#[derive(Debug, Clone, PartialEq)]
pub struct ManeuverEnvelope {
    /// One row per duty.
    pub rows: Vec<EnvelopeRow>,
    /// The minimum radius at each duty trimming at [`DEFAULT_SPEED_MPS`].
    pub at_speed: Vec<MinRadiusAtSpeed>,
}

/// Which part of the maneuver envelope failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManeuverEnvelopeError {
    /// The envelope over duty.
    #[error("maneuver envelope")]
    Envelope(#[source] Trim3dError),
    /// The minimum radius at the report's speed.
    #[error("minimum turn radius at {DEFAULT_SPEED_MPS} m/s")]
    AtSpeed(#[source] Trim3dError),
}

impl ManeuverEnvelopeRequest {
    /// The duties of `v`'s grid the envelope covers; refused (for the model as a whole,
    /// so the error's field is empty) when the grid has no node from 50 to 100 %.
    pub fn check(&self, v: &Vehicle3d) -> Result<ManeuverEnvelopeScan, RequestError> {
        let ax = &v.aero.table().axes()[0];
        let (lo, hi) = (ax.min().max(50.0), ax.max().min(100.0));
        let mut duties: Vec<f64> = (ax.nodes().iter().copied())
            .filter(|d| (lo..=hi).contains(d))
            .collect();
        if hi >= lo {
            let n = ((hi - lo) / ENVELOPE_DUTY_STEP_PCT).floor() as usize;
            duties.extend((0..=n).map(|i| lo + i as f64 * ENVELOPE_DUTY_STEP_PCT));
            duties.push(hi);
        }
        duties.sort_by(f64::total_cmp);
        duties.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        if duties.is_empty() {
            return Err(RequestError::new(
                "",
                format!(
                    "the model's duty grid ({} to {} %) has no node from 50 to 100 %",
                    ax.min(),
                    ax.max()
                ),
            ));
        }
        Ok(ManeuverEnvelopeScan {
            duties_pct: duties,
            settings: self.settings,
        })
    }
}

impl ManeuverEnvelopeScan {
    /// Trims every duty's straight flight, tightest level turn and climb range, then the
    /// minimum radius at the report's speed.
    pub fn run(&self, v: &Vehicle3d) -> Result<ManeuverEnvelope, ManeuverEnvelopeError> {
        let rows = maneuver_envelope(v, &self.duties_pct, &self.settings)
            .map_err(ManeuverEnvelopeError::Envelope)?;
        let at_speed =
            min_radius_at_speed(v, DEFAULT_SPEED_MPS, self.settings.turn_rate_step_radps)
                .map_err(ManeuverEnvelopeError::AtSpeed)?;
        Ok(ManeuverEnvelope { rows, at_speed })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_the_step_rule_rise_is_the_heading_lag() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&path).unwrap();
        let v = Vehicle3d::with_default_lateral(m.body, m.aero);
        // The report's rule on the 3-D step: the rise is the lag's R ln 9 within 3 %.
        let s = step_rule_radius(&v, 85.0).unwrap();
        let lag = v.heading.rise_time_10_90_s();
        assert!(
            (s.rise_time_s - lag).abs() < 0.03 * lag,
            "rise {}",
            s.rise_time_s
        );
        let expect = s.airspeed_mps * s.rise_time_s / std::f64::consts::FRAC_PI_2;
        assert!((s.radius_m - expect).abs() < 1e-12);
    }

    #[test]
    fn the_envelope_covers_the_grid_from_50_to_100_pct() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&path).unwrap();
        let v = Vehicle3d::with_default_lateral(m.body, m.aero);
        let scan = ManeuverEnvelopeRequest::default().check(&v).unwrap();
        assert_eq!(scan.duties_pct.first(), Some(&50.0));
        assert_eq!(scan.duties_pct.last(), Some(&100.0));
        assert!(scan
            .duties_pct
            .windows(2)
            .all(|w| w[1] - w[0] <= ENVELOPE_DUTY_STEP_PCT));
    }
}
