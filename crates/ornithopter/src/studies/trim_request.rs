//! Trims as a user asks for them: one sagittal trim at a duty (`ornithopter trim`), the
//! sagittal trim envelope over duty and flight-path angle (`trim --sweep`), the linear
//! model about one trim (`linearize`, written in file units by [`LinearInFileUnits`])
//! and one steady 3-D flight (`trim3d`). Each request's `check` refuses a value before
//! any work, naming its field, the value and the limit, and builds what its `run`
//! computes.
//!
//! An error whose field is empty concerns the request as a whole (no trim asked for,
//! too many unknowns fixed); its message names the fields in backticks.

use serde::Serialize;
use thiserror::Error;

use crate::analysis::envelope::duty_envelope;
use crate::analysis::envelope::duty_scan;
use crate::analysis::envelope::trims_meeting;
use crate::analysis::envelope::ConditionRow;
use crate::analysis::envelope::DutyRecord;
use crate::analysis::envelope::DutyRow;
use crate::analysis::envelope::FlightPathRecord;
use crate::analysis::envelope::TrimCondition;
use crate::analysis::envelope::TrimInFileUnits;
use crate::analysis::linear::LinearModel;
use crate::analysis::linear::STATE_NAMES;
use crate::analysis::trim::solve_trim;
use crate::analysis::trim::TrimError;
use crate::analysis::trim::TrimPoint;
use crate::analysis::trim3d::solve_trim3d;
use crate::analysis::trim3d::Trim3d;
use crate::analysis::trim3d::Trim3dError;
use crate::analysis::trim3d::Trim3dSpec;
use crate::analysis::trim3d::Turn;
use crate::analysis::trim3d::ELEVATOR_RANGE_RAD;
use crate::analysis::trim3d::MAX_TURN_RATE_RADPS;
use crate::analysis::trim3d::MIN_TURN_RADIUS_M;
use crate::limits::fmt_value;
use crate::models::aero::AeroModel;
use crate::models::body3d::Vehicle3d;
use crate::models::Vehicle;
use crate::sim::request3d::duty_range_pct;
use crate::sim::request3d::within;
use crate::sim::request3d::RequestError;

/// Most points of one axis of a sweep.
pub const MAX_SWEEP_POINTS: f64 = 10_000.0;

/// The trim envelope as asked for: duties and commanded flight-path angles, each from,
/// to and step. Defaults: 0 to 100 % in 2.5 % steps, -15 to 10 degrees in 1 degree steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimSweepRequest {
    /// Lowest duty, percent, within 0 to 100.
    pub duty_from_pct: f64,
    /// Highest duty, percent, within 0 to 100.
    pub duty_to_pct: f64,
    /// Duty step, percent.
    pub duty_step_pct: f64,
    /// Lowest commanded flight-path angle, degrees (descent negative), within +-90.
    pub gamma_from_deg: f64,
    /// Highest commanded flight-path angle, degrees, within +-90.
    pub gamma_to_deg: f64,
    /// Flight-path step, degrees.
    pub gamma_step_deg: f64,
}

impl Default for TrimSweepRequest {
    fn default() -> Self {
        Self {
            duty_from_pct: 0.0,
            duty_to_pct: 100.0,
            duty_step_pct: 2.5,
            gamma_from_deg: -15.0,
            gamma_to_deg: 10.0,
            gamma_step_deg: 1.0,
        }
    }
}

/// A checked sweep: the duties and flight-path angles it trims at.
#[derive(Debug, Clone, PartialEq)]
pub struct TrimSweep {
    /// Duties, percent, increasing.
    pub duties_pct: Vec<f64>,
    /// Commanded flight-path angles, degrees, increasing.
    pub gammas_deg: Vec<f64>,
}

/// The points of one axis (`what`: `duty`, `flight-path`) whose fields are
/// `{name}_{from,to,step}_{unit}`: each value checked on its own first (within
/// `[lo, hi]`, the step positive), then their relation and the number of points.
fn sweep_axis(
    (name, unit, what): (&str, &str, &str),
    (from, to, step): (f64, f64, f64),
    (lo, hi): (f64, f64),
) -> Result<Vec<f64>, RequestError> {
    let field = |w: &str| format!("{name}_{w}_{unit}");
    let words = if unit == "pct" { "%" } else { "degrees" };
    for (w, v) in [("from", from), ("to", to)] {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(RequestError::new(
                field(w),
                format!(
                    "{}: the {what} sweep must stay within {lo} to {hi} {words}",
                    fmt_value(v)
                ),
            ));
        }
    }
    if !(step.is_finite() && step > 0.0) {
        return Err(RequestError::new(
            field("step"),
            format!("must be a positive step, got {}", fmt_value(step)),
        ));
    }
    if to < from {
        return Err(RequestError::new(
            field("to"),
            format!(
                "{to} is below `{}` {from}: the {what} sweep runs upwards",
                field("from")
            ),
        ));
    }
    let n = ((to - from) / step + 1e-9).floor();
    if n > MAX_SWEEP_POINTS {
        return Err(RequestError::new(
            field("step"),
            format!("{step} from {from} to {to} is {n} points: too many (at most 10000)"),
        ));
    }
    Ok((0..=n as usize).map(|i| from + i as f64 * step).collect())
}

impl TrimSweepRequest {
    /// Checks the duty axis, then the flight-path axis (beyond +-90 degrees is no climb
    /// or descent: refused, not wrapped).
    pub fn check(&self) -> Result<TrimSweep, RequestError> {
        Ok(TrimSweep {
            duties_pct: sweep_axis(
                ("duty", "pct", "duty"),
                (self.duty_from_pct, self.duty_to_pct, self.duty_step_pct),
                (0.0, 100.0),
            )?,
            gammas_deg: sweep_axis(
                ("gamma", "deg", "flight-path"),
                (self.gamma_from_deg, self.gamma_to_deg, self.gamma_step_deg),
                (-90.0, 90.0),
            )?,
        })
    }
}

/// The trim envelope: the equilibria of each duty and the trims of each flight-path
/// angle.
#[derive(Debug, Clone, PartialEq)]
pub struct TrimEnvelope {
    /// One row per duty.
    pub by_duty: Vec<DutyRow>,
    /// The flight-path angles, degrees, with their rows.
    pub by_flight_path: Vec<(f64, ConditionRow)>,
}

impl TrimSweep {
    /// Trims at every duty and every flight-path angle.
    pub fn run(&self, v: &Vehicle) -> TrimEnvelope {
        let conds: Vec<TrimCondition> = (self.gammas_deg.iter())
            .map(|g| TrimCondition::FlightPath {
                rad: g.to_radians(),
            })
            .collect();
        let rows = trims_meeting(v, &duty_scan(v), &conds);
        TrimEnvelope {
            by_duty: duty_envelope(v, &self.duties_pct),
            by_flight_path: self.gammas_deg.iter().copied().zip(rows).collect(),
        }
    }
}

impl TrimEnvelope {
    /// The lines of the duty table.
    pub fn duty_records(&self) -> Vec<DutyRecord<'_>> {
        self.by_duty.iter().flat_map(DutyRow::records).collect()
    }

    /// The lines of the flight-path table.
    pub fn flight_path_records(&self) -> Vec<FlightPathRecord<'_>> {
        (self.by_flight_path.iter())
            .flat_map(|(g, r)| r.records(*g))
            .collect()
    }

    /// Duties with an equilibrium.
    pub fn duties_trimmed(&self) -> usize {
        self.by_duty
            .iter()
            .filter(|r| r.primary().is_some())
            .count()
    }

    /// Trims found over all flight-path angles.
    pub fn flight_path_trims(&self) -> usize {
        self.by_flight_path.iter().map(|(_, r)| r.trims.len()).sum()
    }
}

/// One sagittal trim as asked for (`ornithopter trim`): the equilibrium at a duty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimRequest {
    /// Duty cycle, percent, within 0 to 100 (outside the model's duty grid the trim
    /// itself reports that no equilibrium is claimed).
    pub duty_pct: f64,
}

/// A checked trim: the duty it solves at, percent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimAt(pub f64);

impl TrimRequest {
    /// Checks the duty against 0 to 100 %.
    pub fn check(&self) -> Result<TrimAt, RequestError> {
        within("duty_pct", self.duty_pct, 0.0, 100.0, "%")?;
        Ok(TrimAt(self.duty_pct))
    }
}

impl TrimAt {
    /// Solves the equilibrium of `v` at the duty.
    pub fn run(&self, v: &Vehicle) -> Result<TrimPoint, TrimError> {
        solve_trim(v, self.0)
    }
}

/// The trim to linearise about: at a duty, or at a commanded flight-path angle with
/// the duty solved for (give one).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinearizeRequest {
    /// Duty cycle, percent, inside the model's duty grid.
    pub duty_pct: Option<f64>,
    /// Commanded flight-path angle, degrees (climb positive), within +-90.
    pub flight_path_deg: Option<f64>,
}

/// A checked linearisation: the trim condition it solves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Linearization {
    /// At this duty, percent.
    Duty(f64),
    /// At this flight-path angle, degrees.
    FlightPath(f64),
}

/// No trim to linearise about.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("no trim to linearise about: {0}")]
pub struct NoTrim(pub String);

/// A linear model and the trims it could have been taken about.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearized {
    /// The model, about the first trim (lowest duty) of the condition.
    pub model: LinearModel,
    /// How many trims meet the condition.
    pub trims_found: usize,
}

/// `what` (the field's value as given, `85`) must lie in the duty grid of `aero`:
/// outside it a clamping table only repeats its edge values.
fn duty_in_grid(field: &str, what: String, v: f64, aero: &AeroModel) -> Result<(), RequestError> {
    let (lo, hi) = duty_range_pct(aero);
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(RequestError::new(
            field,
            format!("{what} is outside the model's duty grid, {lo} to {hi} % (outside it the tables only repeat their edge values); choose a duty in the grid"),
        ));
    }
    Ok(())
}

impl LinearizeRequest {
    /// Checks the one value given against its range and the model.
    pub fn check(&self, v: &Vehicle) -> Result<Linearization, RequestError> {
        match (self.duty_pct, self.flight_path_deg) {
            (Some(d), None) => {
                if !(0.0..=100.0).contains(&d) {
                    return Err(RequestError::new(
                        "duty_pct",
                        format!("must be between 0 and 100, got {d}"),
                    ));
                }
                duty_in_grid("duty_pct", d.to_string(), d, &v.aero)?;
                Ok(Linearization::Duty(d))
            }
            (None, Some(g)) => {
                within("flight_path_deg", g, -90.0, 90.0, "degrees")?;
                Ok(Linearization::FlightPath(g))
            }
            (Some(_), Some(_)) => Err(RequestError::new(
                "duty_pct",
                "and `flight_path_deg` are mutually exclusive: give one",
            )),
            (None, None) => Err(RequestError::new(
                "",
                "give `duty_pct` or `flight_path_deg`",
            )),
        }
    }
}

impl Linearization {
    /// Solves the trim and linearises about it.
    pub fn run(&self, v: &Vehicle) -> Result<Linearized, NoTrim> {
        let (trims, reason): (Vec<TrimPoint>, Option<String>) = match *self {
            Linearization::Duty(d) => {
                let row = duty_envelope(v, &[d]).swap_remove(0);
                (row.primary().into_iter().cloned().collect(), row.reason)
            }
            Linearization::FlightPath(g) => {
                let cond = TrimCondition::FlightPath {
                    rad: g.to_radians(),
                };
                let row = trims_meeting(v, &duty_scan(v), &[cond]).swap_remove(0);
                (row.trims, row.reason)
            }
        };
        match trims.first() {
            Some(t) => Ok(Linearized {
                model: LinearModel::about(v, t),
                trims_found: trims.len(),
            }),
            None => Err(NoTrim(reason.unwrap_or_default())),
        }
    }
}

/// A linear model as `linearize` writes it: the trim in file units, the matrices in SI
/// units per state unit (the input is the duty in percent), and how they were taken.
/// Its JSON objects list their keys in alphabetical order when serialised through a
/// `serde_json::Value`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinearInFileUnits<'a> {
    /// The trim linearised about.
    pub trim: TrimInFileUnits<'a>,
    /// The states, in the matrices' order.
    pub states: [&'static str; 6],
    /// The one input.
    pub input: &'static str,
    /// State matrix, row by row.
    pub a: Vec<Vec<f64>>,
    /// Input matrix, per percent of duty.
    pub b: Vec<f64>,
    /// The matrices' units.
    pub units: &'static str,
    /// How the derivatives were taken.
    pub differentiation: &'static str,
    /// Axes on which the trim lies on a table node.
    pub kinks: &'a [&'static str],
    /// The trim's look-up lies outside the grid on some axis.
    pub out_of_grid: bool,
    /// Modes of the (u, w, theta, Q) block, least stable first.
    pub modes: &'a [crate::analysis::trim::Mode],
    /// Every mode decays.
    pub passively_stable: bool,
}

impl<'a> From<&'a LinearModel> for LinearInFileUnits<'a> {
    fn from(lm: &'a LinearModel) -> Self {
        Self {
            trim: TrimInFileUnits::from(&lm.trim),
            states: STATE_NAMES,
            input: "duty_pct",
            a: (0..6).map(|r| (0..6).map(|c| lm.a[(r, c)]).collect()).collect(),
            b: lm.b.iter().copied().collect(),
            units: "A in SI per state unit (e.g. 1/s, m/s^2 per rad); B per percent of duty",
            differentiation: "exact: analytic gradient of the interpolated table chained through alpha = atan2(w, u), V = |(u, w)|",
            kinks: &lm.kinks,
            out_of_grid: lm.out_of_grid,
            modes: &lm.modes,
            passively_stable: lm.passively_stable,
        }
    }
}

/// One steady 3-D flight as asked for: two of duty, elevator and flight-path angle (the
/// third solved for; with only the duty or only the flight path, the elevator is at its
/// trim setting), and at most one of a turn radius and a turn rate (neither: straight).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Trim3dRequest {
    /// Wing duty cycle, percent, inside the model's duty grid.
    pub duty_pct: Option<f64>,
    /// Ground-track radius of a steady turn, m (positive turns right), of
    /// [`MIN_TURN_RADIUS_M`] to 1e6 m in magnitude.
    pub turn_radius_m: Option<f64>,
    /// Heading rate of a steady turn, degrees/s (positive right, 0 straight), within
    /// [`MAX_TURN_RATE_RADPS`].
    pub turn_rate_dps: Option<f64>,
    /// Flight-path angle, degrees (climb positive), within +-80.
    pub flight_path_deg: Option<f64>,
    /// Elevator from its trim setting, degrees, within the elevator's range.
    pub elevator_deg: Option<f64>,
}

/// A checked 3-D trim, ready to solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim3dTask {
    /// What is given of the trim.
    pub spec: Trim3dSpec,
}

impl Trim3dRequest {
    /// Checks every value on its own (the duty against the model), then which of them
    /// are given together.
    pub fn check(&self, v: &Vehicle3d) -> Result<Trim3dTask, RequestError> {
        if let Some(d) = self.duty_pct {
            duty_in_grid("duty_pct", fmt_value(d), d, &v.aero)?;
        }
        if let Some(e) = self.elevator_deg {
            let lim = ELEVATOR_RANGE_RAD.to_degrees();
            within(
                "elevator_deg",
                e,
                -lim,
                lim,
                "degrees (the elevator's range)",
            )?;
        }
        if let Some(g) = self.flight_path_deg {
            within("flight_path_deg", g, -80.0, 80.0, "degrees")?;
        }
        let turn = match (self.turn_radius_m, self.turn_rate_dps) {
            (Some(_), Some(_)) => {
                return Err(RequestError::new(
                    "turn_radius_m",
                    "and `turn_rate_dps` are mutually exclusive: give one",
                ))
            }
            (Some(r), None) => {
                if !(r.is_finite() && r.abs() >= MIN_TURN_RADIUS_M && r.abs() <= 1e6) {
                    return Err(RequestError::new(
                        "turn_radius_m",
                        format!(
                            "must be a finite radius of {MIN_TURN_RADIUS_M} to 1e6 m in magnitude (negative turns left), got {}",
                            fmt_value(r)
                        ),
                    ));
                }
                Turn::RadiusM { m: r }
            }
            (None, Some(w)) => {
                // The cap in degrees/s, rounded down to what a user can type.
                let lim = (MAX_TURN_RATE_RADPS.to_degrees() * 10.0).floor() / 10.0;
                within("turn_rate_dps", w, -lim, lim, "degrees/s")?;
                if w == 0.0 {
                    Turn::Straight
                } else {
                    Turn::RateRadps {
                        radps: w.to_radians(),
                    }
                }
            }
            (None, None) => Turn::Straight,
        };
        let (duty, elevator, gamma) = (self.duty_pct, self.elevator_deg, self.flight_path_deg);
        if duty.is_some() && elevator.is_some() && gamma.is_some() {
            return Err(RequestError::new(
                "",
                "`duty_pct`, `elevator_deg` and `flight_path_deg` all given: two fix the trim, give at most two",
            ));
        }
        if duty.is_none() && gamma.is_none() {
            return Err(RequestError::new(
                "",
                "give `duty_pct` or `flight_path_deg` (or both), or `envelope`",
            ));
        }
        let elevator_rad = match (elevator, duty.is_some() && gamma.is_some()) {
            (Some(e), _) => Some(e.to_radians()),
            (None, true) => None,
            (None, false) => Some(0.0),
        };
        Ok(Trim3dTask {
            spec: Trim3dSpec {
                duty_pct: duty,
                elevator_rad,
                flight_path_rad: gamma.map(f64::to_radians),
                turn,
            },
        })
    }
}

impl Trim3dTask {
    /// Solves the trim and its linear modes.
    pub fn run(&self, v: &Vehicle3d) -> Result<Trim3d, Trim3dError> {
        solve_trim3d(v, &self.spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> crate::pipeline::LoadedModel {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        crate::pipeline::load_model(&path).unwrap()
    }

    #[test]
    fn a_trim_refuses_a_duty_outside_0_to_100_and_solves_inside() {
        for d in [f64::NAN, -1.0, 150.0, f64::NEG_INFINITY] {
            let e = TrimRequest { duty_pct: d }.check().unwrap_err();
            assert_eq!(e.field, "duty_pct");
            assert!(
                e.message.starts_with("must be between 0 and 100 %, got"),
                "{e}"
            );
        }
        let v = model().vehicle();
        let t = TrimRequest { duty_pct: 85.0 }
            .check()
            .unwrap()
            .run(&v)
            .unwrap();
        assert_eq!(t.duty_pct, 85.0);
        assert!(
            t.airspeed_mps > 0.5 && t.airspeed_mps < 3.0,
            "{}",
            t.airspeed_mps
        );
        // Inside 0 to 100 but below the bundled grid's 50 %: checked, then refused by
        // the trim itself, naming the grid.
        let e = TrimRequest { duty_pct: 30.0 }
            .check()
            .unwrap()
            .run(&v)
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("outside the model's duty grid (50 to 100 %)"),
            "{e}"
        );
    }

    #[test]
    fn the_default_sweep_has_its_documented_points() {
        let s = TrimSweepRequest::default().check().unwrap();
        assert_eq!(s.duties_pct.len(), 41);
        assert_eq!(s.duties_pct[40], 100.0);
        assert_eq!(s.gammas_deg.len(), 26);
        assert_eq!(s.gammas_deg[0], -15.0);
    }

    #[test]
    fn a_refused_sweep_value_names_its_field_and_limit() {
        let d = TrimSweepRequest::default();
        let e = TrimSweepRequest {
            duty_to_pct: 120.0,
            ..d
        }
        .check()
        .unwrap_err();
        assert_eq!(e.field, "duty_to_pct");
        assert_eq!(e.message, "120: the duty sweep must stay within 0 to 100 %");
        let e = TrimSweepRequest {
            gamma_from_deg: -91.0,
            ..d
        }
        .check()
        .unwrap_err();
        assert_eq!(e.field, "gamma_from_deg");
        assert!(e.message.contains("within -90 to 90 degrees"), "{e}");
        let e = TrimSweepRequest {
            duty_step_pct: 0.0,
            ..d
        }
        .check()
        .unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("duty_step_pct", "must be a positive step, got 0")
        );
        let e = TrimSweepRequest {
            duty_from_pct: 60.0,
            duty_to_pct: 50.0,
            ..d
        }
        .check()
        .unwrap_err();
        assert_eq!(e.field, "duty_to_pct");
        assert_eq!(
            e.render_message(&|f| format!("--{}", f.replace('_', "-"))),
            "50 is below --duty-from-pct 60: the duty sweep runs upwards"
        );
        let e = TrimSweepRequest {
            gamma_step_deg: 1e-4,
            ..d
        }
        .check()
        .unwrap_err();
        assert_eq!(e.field, "gamma_step_deg");
        assert!(e.message.contains("too many (at most 10000)"), "{e}");
    }

    #[test]
    fn the_envelope_tables_have_a_line_per_trim_or_per_refusal() {
        let m = model();
        let v = Vehicle {
            body: m.body,
            aero: m.aero,
        };
        let env = TrimSweepRequest::default().check().unwrap().run(&v);
        let lines = env.duty_records();
        assert!(lines.len() >= env.by_duty.len());
        // The bundled tables start at 50 %: 0 % has no equilibrium, and says why.
        assert!(lines[0].equilibrium.is_none());
        assert!(env.by_duty[0].reason.is_some());
        assert_eq!(
            env.flight_path_records()
                .iter()
                .filter(|r| r.trim.is_some())
                .count(),
            env.flight_path_trims()
        );
    }

    #[test]
    fn a_refused_linearisation_names_its_field_and_limit() {
        let m = model();
        let v = Vehicle {
            body: m.body,
            aero: m.aero,
        };
        let at = |duty_pct, flight_path_deg| {
            LinearizeRequest {
                duty_pct,
                flight_path_deg,
            }
            .check(&v)
        };
        let e = at(Some(120.0), None).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("duty_pct", "must be between 0 and 100, got 120")
        );
        let e = at(Some(10.0), None).unwrap_err();
        assert!(
            e.message
                .starts_with("10 is outside the model's duty grid, 50 to 100 %"),
            "{e}"
        );
        let e = at(None, Some(95.0)).unwrap_err();
        assert_eq!(e.field, "flight_path_deg");
        assert!(e.message.contains("between -90 and 90 degrees"), "{e}");
        assert_eq!(at(None, None).unwrap_err().field, "");
        let l = at(Some(85.0), None).unwrap().run(&v).unwrap();
        assert_eq!(l.model.trim.duty_pct, 85.0);
        assert_eq!(l.trims_found, 1);
    }

    #[test]
    fn a_refused_3d_trim_names_its_field_and_limit() {
        let m = model();
        let v = Vehicle3d::with_default_lateral(m.body, m.aero);
        let check = |r: Trim3dRequest| r.check(&v);
        let d = Trim3dRequest {
            duty_pct: Some(85.0),
            ..Trim3dRequest::default()
        };
        let e = check(Trim3dRequest {
            elevator_deg: Some(30.0),
            ..d
        })
        .unwrap_err();
        assert_eq!(e.field, "elevator_deg");
        assert!(e.message.contains("(the elevator's range)"), "{e}");
        let e = check(Trim3dRequest {
            turn_radius_m: Some(0.001),
            ..d
        })
        .unwrap_err();
        assert_eq!(e.field, "turn_radius_m");
        assert!(e.message.contains("of 0.01 to 1e6 m"), "{e}");
        let e = check(Trim3dRequest {
            turn_radius_m: Some(2.0),
            turn_rate_dps: Some(10.0),
            ..d
        })
        .unwrap_err();
        assert_eq!(e.field, "turn_radius_m");
        let e = check(Trim3dRequest {
            turn_rate_dps: Some(5000.0),
            ..d
        })
        .unwrap_err();
        assert_eq!(e.field, "turn_rate_dps");
        assert!(e.message.contains("degrees/s"), "{e}");
        let e = check(Trim3dRequest {
            duty_pct: Some(20.0),
            ..d
        })
        .unwrap_err();
        assert!(
            e.message.starts_with("20 is outside the model's duty grid"),
            "{e}"
        );
        let e = check(Trim3dRequest::default()).unwrap_err();
        assert_eq!(e.field, "");
        let t = check(d).unwrap();
        assert_eq!(t.spec.elevator_rad, Some(0.0));
        assert_eq!(t.spec.turn, Turn::Straight);
    }
}
