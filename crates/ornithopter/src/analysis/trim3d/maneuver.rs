//! The maneuver envelope: the tightest turn at each duty and flight-path angle, the
//! elevator scan, and the envelope table over duties.

use serde::Serialize;

use crate::analysis::trim3d::solve::evaluate;
use crate::analysis::trim3d::solve::finish;
use crate::analysis::trim3d::solve::grid_axes;
use crate::analysis::trim3d::solve::newton;
use crate::analysis::trim3d::solve::radius_of;
use crate::analysis::trim3d::solve::solve_at;
use crate::analysis::trim3d::solve::solve_trim3d;
use crate::analysis::trim3d::solve::straight_start;
use crate::analysis::trim3d::solve::turn_step;
use crate::analysis::trim3d::solve::Eval;
use crate::analysis::trim3d::solve::Params;
use crate::analysis::trim3d::solve::Problem;
use crate::analysis::trim3d::solve::StepOutcome;
use crate::analysis::trim3d::solve::OMEGA_STEP_RADPS;
use crate::analysis::trim3d::spec::Trim3d;
use crate::analysis::trim3d::spec::Trim3dError;
use crate::analysis::trim3d::spec::Trim3dInFileUnits;
use crate::analysis::trim3d::spec::Trim3dSpec;
use crate::analysis::trim3d::spec::Turn;
use crate::analysis::trim3d::spec::ELEVATOR_RANGE_RAD;
use crate::analysis::trim3d::spec::MAX_TURN_RATE_RADPS;
use crate::formats::csv_rows::CsvRow;
use crate::models::body3d::Vehicle3d;

/// What ends the scan towards tighter turns.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TurnBound {
    /// The radius has a minimum over the turn rate: faster turns are wider (the level
    /// turn needs more lift than the duty gives, so the vehicle sinks and slows).
    RadiusMinimum,
    /// The trim's look-up leaves the table's grid.
    Grid {
        /// The axes left.
        axes: String,
    },
    /// No equilibrium converges beyond the last turn rate: the turn's equilibria end
    /// there (the level turn needs more lift than the duty and elevator give).
    NoConvergence,
    /// The tail moment would exceed `max_tail_moment_nm`.
    TailMoment,
    /// The elevator would leave +-[`ELEVATOR_RANGE_RAD`].
    ElevatorRange,
    /// The scan reached [`MAX_TURN_RATE_RADPS`].
    TurnRateLimit,
}

impl TurnBound {
    /// A short description.
    pub fn describe(&self) -> String {
        match self {
            TurnBound::RadiusMinimum => "radius minimum (faster turns are wider)".into(),
            TurnBound::Grid { axes } => format!("table grid ({axes})"),
            TurnBound::NoConvergence => {
                "no equilibrium at a faster turn rate (the turn needs more lift than the duty gives)"
                    .into()
            }
            TurnBound::TailMoment => "tail moment limit".into(),
            TurnBound::ElevatorRange => "elevator range".into(),
            TurnBound::TurnRateLimit => format!("turn-rate cap {MAX_TURN_RATE_RADPS} rad/s"),
        }
    }
}

/// One duty of the maneuver envelope.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Straight flight at the elevator's trim setting.
    pub straight: Trim3d,
    /// The tightest steady level right turn found (elevator trimming it within its
    /// range), or `None` if no turn trim exists.
    pub tightest_turn: Option<Trim3d>,
    /// What bounds the turn.
    pub turn_bound: TurnBound,
    /// Straight flight at the highest climb rate over the elevator range.
    pub max_climb: Trim3d,
    /// Straight flight at the lowest climb rate (fastest descent) over the elevator range.
    pub min_climb: Trim3d,
    /// Elevator range actually covered by straight trims inside the grid, rad (within
    /// +-[`ELEVATOR_RANGE_RAD`]).
    pub elevator_covered_rad: (f64, f64),
    /// What ends the elevator scan below and above (`None`: the range's end).
    pub elevator_bounds: [Option<String>; 2],
}

/// A duty of the maneuver envelope in the units of its files (`envelope3d.json`). Its
/// JSON objects list their keys in alphabetical order, as `serde_json::Value` does,
/// when serialised through one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeRowInFileUnits<'a> {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Straight flight at the elevator's trim setting.
    pub straight: Trim3dInFileUnits<'a>,
    /// The tightest steady level right turn, if any.
    pub tightest_level_turn: Option<Trim3dInFileUnits<'a>>,
    /// What bounds the turn, in words.
    pub turn_bound: String,
    /// Straight flight at the highest climb rate.
    pub max_climb: Trim3dInFileUnits<'a>,
    /// Straight flight at the lowest climb rate.
    pub min_climb: Trim3dInFileUnits<'a>,
    /// What ends the elevator scan below and above.
    pub elevator_scan_bounds: &'a [Option<String>; 2],
}

impl EnvelopeRow {
    /// This duty in the units of its files.
    pub fn in_file_units(&self) -> EnvelopeRowInFileUnits<'_> {
        EnvelopeRowInFileUnits {
            duty_pct: self.duty_pct,
            straight: self.straight.in_file_units(),
            tightest_level_turn: self.tightest_turn.as_ref().map(Trim3d::in_file_units),
            turn_bound: self.turn_bound.describe(),
            max_climb: self.max_climb.in_file_units(),
            min_climb: self.min_climb.in_file_units(),
            elevator_scan_bounds: &self.elevator_bounds,
        }
    }
}

impl CsvRow for EnvelopeRow {
    const COLUMNS: &'static [&'static str] = &[
        "duty_pct",
        "min_turn_radius_m",
        "turn_rate_at_min_radius_dps",
        "bank_at_min_radius_deg",
        "airspeed_at_min_radius_mps",
        "aoa_at_min_radius_deg",
        "sideslip_at_min_radius_deg",
        "elevator_at_min_radius_deg",
        "tail_moment_at_min_radius_nmm",
        "turn_stable",
        "turn_bound",
        "straight_airspeed_mps",
        "straight_aoa_deg",
        "straight_flight_path_deg",
        "straight_climb_rate_mps",
        "straight_stable",
        "max_climb_rate_mps",
        "elevator_at_max_climb_deg",
        "min_climb_rate_mps",
        "elevator_at_min_climb_deg",
        "elevator_scan_low_deg",
        "elevator_scan_high_deg",
    ];

    /// The tightest turn's quantities are empty where the duty has no turn trim.
    fn values(&self) -> Vec<String> {
        let t = self.tightest_turn.as_ref();
        let turn = |f: fn(&Trim3d) -> f64| t.map_or(String::new(), |t| format!("{:.6}", f(t)));
        let (s, hi, lo) = (&self.straight, &self.max_climb, &self.min_climb);
        vec![
            self.duty_pct.to_string(),
            (t.and_then(|t| t.turn_radius_m)).map_or(String::new(), |r| format!("{r:.6}")),
            turn(|t| t.turn_rate_radps.to_degrees()),
            turn(|t| t.roll_rad.to_degrees()),
            turn(|t| t.airspeed_mps),
            turn(|t| t.aoa_rad.to_degrees()),
            turn(|t| t.sideslip_rad.to_degrees()),
            turn(|t| t.elevator_rad.to_degrees()),
            turn(|t| t.tail_moment_nm * 1e3),
            t.map_or(String::new(), |t| t.stable.to_string()),
            self.turn_bound.describe(),
            format!("{:.6}", s.airspeed_mps),
            format!("{:.6}", s.aoa_rad.to_degrees()),
            format!("{:.6}", s.flight_path_rad.to_degrees()),
            format!("{:.6}", s.climb_rate_mps),
            s.stable.to_string(),
            format!("{:.6}", hi.climb_rate_mps),
            format!("{:.4}", hi.elevator_rad.to_degrees()),
            format!("{:.6}", lo.climb_rate_mps),
            format!("{:.4}", lo.elevator_rad.to_degrees()),
            format!("{:.4}", self.elevator_covered_rad.0.to_degrees()),
            format!("{:.4}", self.elevator_covered_rad.1.to_degrees()),
        ]
    }
}

/// Settings of the envelope scan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnvelopeSettings {
    /// Turn-rate step of the continuation, rad/s. Default 0.05.
    pub turn_rate_step_radps: f64,
    /// Elevator step of the climb scan, rad. Default 1 degree.
    pub elevator_step_rad: f64,
}

impl Default for EnvelopeSettings {
    fn default() -> Self {
        Self {
            turn_rate_step_radps: OMEGA_STEP_RADPS,
            elevator_step_rad: 1f64.to_radians(),
        }
    }
}

/// The tightest steady right turn at a duty on a given flight path (0: level), the
/// elevator trimming it within +-[`ELEVATOR_RANGE_RAD`], and what bounds it.
///
/// With the elevator held at trim instead, a faster turn only sinks faster: the turn
/// tightens into a spiral dive until the turn-rate cap, so the flight path is what makes
/// the question well posed.
pub fn tightest_turn(
    v: &Vehicle3d,
    duty_pct: f64,
    flight_path_rad: f64,
    step_radps: f64,
) -> Result<(Option<Trim3d>, TurnBound), Trim3dError> {
    let spec = Trim3dSpec {
        duty_pct: Some(duty_pct),
        elevator_rad: None,
        flight_path_rad: Some(flight_path_rad),
        turn: Turn::Straight,
    };
    v.validate().map_err(Trim3dError::Vehicle)?;
    spec.validate(v)?;
    if !(step_radps.is_finite() && step_radps > 0.0 && step_radps <= 1.0) {
        return Err(Trim3dError::InvalidInput {
            name: "turn_rate_step_radps",
            value: step_radps,
            expected: "a positive step up to 1 rad/s".into(),
        });
    }
    let p0 = straight_start(v, &spec)?;
    let (mut p, _, _) = solve_at(v, &spec, p0, 0.0)?;
    let mut best: Option<(Params, Eval, usize, f64)> = None;
    let mut w = 0.0;
    let bound = loop {
        let next = w + step_radps;
        if next > MAX_TURN_RATE_RADPS {
            break TurnBound::TurnRateLimit;
        }
        match turn_step(v, &spec, p, next) {
            StepOutcome::Ok(q, e, it) => {
                let r = radius_of(&e, next).unwrap_or(f64::INFINITY);
                if let Some(b) = &best {
                    if r > b.3 {
                        break TurnBound::RadiusMinimum;
                    }
                }
                best = Some((q, e, it, r));
                p = q;
                w = next;
            }
            StepOutcome::NoConvergence => break TurnBound::NoConvergence,
            StepOutcome::OutsideGrid(e) => {
                break TurnBound::Grid {
                    axes: grid_axes(e.outside),
                }
            }
            StepOutcome::TailLimit(..) => break TurnBound::TailMoment,
            StepOutcome::ElevatorRange(..) => break TurnBound::ElevatorRange,
        }
    };
    // Refine the bound by bisection on the turn rate between the last good and the first
    // failing step (for a radius minimum, golden-section search on the radius).
    let refined = match (&bound, best) {
        (_, None) => None,
        (TurnBound::RadiusMinimum, Some(b)) => {
            let pr = Problem::new(&spec, false);
            let radius_at = |start: Params, w: f64| {
                let mut s = start;
                s.omega = w;
                newton(v, &pr, s)
                    .filter(|(_, e, _)| e.outside == 0)
                    .map(|(q, e, it)| (q, e, it, radius_of(&e, w).unwrap_or(f64::INFINITY)))
            };
            let (mut lo, mut hi) = ((b.0.omega - step_radps).max(0.0), b.0.omega + step_radps);
            let gr = 0.5 * (5f64.sqrt() - 1.0);
            let mut best = b;
            for _ in 0..40 {
                let m1 = hi - gr * (hi - lo);
                let m2 = lo + gr * (hi - lo);
                let (r1, r2) = (radius_at(best.0, m1), radius_at(best.0, m2));
                match (r1, r2) {
                    (Some(a), Some(c)) => {
                        if a.3 < c.3 {
                            hi = m2;
                            if a.3 < best.3 {
                                best = a;
                            }
                        } else {
                            lo = m1;
                            if c.3 < best.3 {
                                best = c;
                            }
                        }
                    }
                    _ => break,
                }
            }
            Some(best)
        }
        (_, Some(b)) => {
            let (mut lo, mut hi) = (b.0.omega, b.0.omega + step_radps);
            let mut best = b;
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                match turn_step(v, &spec, best.0, mid) {
                    StepOutcome::Ok(q, e, it) => {
                        let r = radius_of(&e, mid).unwrap_or(f64::INFINITY);
                        if r <= best.3 {
                            best = (q, e, it, r);
                        }
                        lo = mid;
                    }
                    _ => hi = mid,
                }
            }
            Some(best)
        }
    };
    let trim = match refined {
        Some((q, e, it, _)) => Some(finish(v, &q, &e, it)?),
        None => None,
    };
    Ok((trim, bound))
}

/// Straight trims over the elevator range at a duty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElevatorScan {
    /// The trims by increasing elevator, each inside the grid.
    pub trims: Vec<Trim3d>,
    /// What ends the scan towards negative and positive elevator: `None` when it reached
    /// the end of the range.
    pub bounds: [Option<String>; 2],
}

/// Straight trims over the elevator range at a duty, by continuation from the elevator
/// at trim in steps of `step_rad`.
pub fn elevator_scan(
    v: &Vehicle3d,
    duty_pct: f64,
    step_rad: f64,
) -> Result<ElevatorScan, Trim3dError> {
    let spec = Trim3dSpec::straight(duty_pct);
    v.validate().map_err(Trim3dError::Vehicle)?;
    spec.validate(v)?;
    if !(step_rad.is_finite() && step_rad > 1e-4 && step_rad <= ELEVATOR_RANGE_RAD) {
        return Err(Trim3dError::InvalidInput {
            name: "elevator_step_rad",
            value: step_rad,
            expected: format!("a step from 1e-4 to {ELEVATOR_RANGE_RAD} rad"),
        });
    }
    let p0 = straight_start(v, &spec)?;
    let (p, e, it) = solve_at(v, &spec, p0, 0.0)?;
    let n = (ELEVATOR_RANGE_RAD / step_rad).round() as usize;
    let mut out = vec![finish(v, &p, &e, it)?];
    let mut bounds = [None, None];
    for (side, dir) in [-1.0, 1.0].into_iter().enumerate() {
        let mut q = p;
        for i in 1..=n {
            let el = dir * ELEVATOR_RANGE_RAD * i as f64 / n as f64;
            let mut s = spec;
            s.elevator_rad = Some(el);
            q.elevator = el;
            match newton(v, &Problem::new(&s, false), q) {
                Some((r, e, it)) if e.outside == 0 => {
                    q = r;
                    out.push(finish(v, &r, &e, it)?);
                }
                Some((_, e, _)) => {
                    bounds[side] = Some(format!(
                        "at {:.1} deg the trim leaves the table's grid ({}: angle of attack {:.2} deg, airspeed {:.3} m/s)",
                        el.to_degrees(),
                        grid_axes(e.outside),
                        e.aoa.to_degrees(),
                        e.airspeed
                    ));
                    break;
                }
                None => {
                    let axes = v.aero.table().axes();
                    let last = evaluate(v, &Problem::new(&spec, false), &q);
                    bounds[side] = Some(format!(
                        "no straight equilibrium at {:.1} deg; the last one, at {:.1} deg, flies at angle of attack {:.2} deg and airspeed {:.3} m/s (grid: {:.0} to {:.0} deg, {} to {} m/s)",
                        el.to_degrees(),
                        (el - dir * ELEVATOR_RANGE_RAD / n as f64).to_degrees(),
                        last.aoa.to_degrees(),
                        last.airspeed,
                        axes[1].min().to_degrees(),
                        axes[1].max().to_degrees(),
                        axes[2].min(),
                        axes[2].max()
                    ));
                    break;
                }
            }
        }
    }
    out.sort_by(|a, b| a.elevator_rad.total_cmp(&b.elevator_rad));
    Ok(ElevatorScan { trims: out, bounds })
}

/// The maneuver envelope at each of `duties_pct`.
pub fn maneuver_envelope(
    v: &Vehicle3d,
    duties_pct: &[f64],
    settings: &EnvelopeSettings,
) -> Result<Vec<EnvelopeRow>, Trim3dError> {
    duties_pct
        .iter()
        .map(|&d| {
            let straight = solve_trim3d(v, &Trim3dSpec::straight(d))?;
            let (tightest_turn, turn_bound) =
                tightest_turn(v, d, 0.0, settings.turn_rate_step_radps)?;
            let es = elevator_scan(v, d, settings.elevator_step_rad)?;
            let scan = &es.trims;
            let max_climb = scan
                .iter()
                .max_by(|a, b| a.climb_rate_mps.total_cmp(&b.climb_rate_mps))
                .cloned()
                .unwrap_or_else(|| straight.clone());
            let min_climb = scan
                .iter()
                .min_by(|a, b| a.climb_rate_mps.total_cmp(&b.climb_rate_mps))
                .cloned()
                .unwrap_or_else(|| straight.clone());
            let elevator_covered_rad = (
                scan.first().map_or(0.0, |t| t.elevator_rad),
                scan.last().map_or(0.0, |t| t.elevator_rad),
            );
            Ok(EnvelopeRow {
                duty_pct: d,
                straight,
                tightest_turn,
                turn_bound,
                max_climb,
                min_climb,
                elevator_covered_rad,
                elevator_bounds: es.bounds,
            })
        })
        .collect()
}
