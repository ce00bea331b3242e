//! The trim envelope: equilibria over the duty-cycle range, and over commanded
//! flight-path (climb or descent) angles with the duty cycle as an unknown.
//!
//! At a commanded flight-path angle `gamma` three equations fix (duty, alpha, V): the
//! aerodynamic force balances the weight, the moment vanishes, and
//! `theta - alpha = gamma` with `theta = atan2(T, L)`. A scan of the duty range brackets
//! the solutions; Newton's method with the exact table gradient refines each. Where no
//! duty inside the table's grid reaches `gamma` the envelope says so, with the range
//! that is reachable, instead of returning a clamped or extrapolated point.

use serde::Serialize;

use crate::analysis::linear::jacobians;
use crate::analysis::trim::find_equilibria;
use crate::analysis::trim::modes_of;
use crate::analysis::trim::TrimPoint;
use crate::analysis::trim3d::Eigenvalue;
use crate::formats::csv_rows::CsvRow;
use crate::models::aero::OutOfGrid;
use crate::models::Vehicle;

/// One duty cycle of the envelope.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DutyRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Every equilibrium found, passively stable ones first (empty: none).
    pub equilibria: Vec<TrimPoint>,
    /// The duty lies outside the table's duty axis.
    pub outside_grid: bool,
    /// Why there is no equilibrium, when there is none.
    pub reason: Option<String>,
}

impl DutyRow {
    /// The equilibrium a long open-loop flight settles into (stable first), if any.
    pub fn primary(&self) -> Option<&TrimPoint> {
        self.equilibria.first()
    }
}

/// Equilibria at each of `duties_pct`.
///
/// Below or above the table's duty axis a clamped (or `error`) axis only repeats its
/// edge values, so an "equilibrium" there would be the edge's, relabelled: the row is
/// reported as outside the grid with no equilibrium. Under the `extrapolate` policy the
/// model does say something there, so the equilibria are solved and flagged.
pub fn duty_envelope(v: &Vehicle, duties_pct: &[f64]) -> Vec<DutyRow> {
    let ax = &v.aero.table().axes()[0];
    duties_pct
        .iter()
        .map(|&d| {
            let outside = d < ax.min() || d > ax.max();
            if outside && ax.policy() != OutOfGrid::Extrapolate {
                return DutyRow {
                    duty_pct: d,
                    equilibria: Vec::new(),
                    outside_grid: true,
                    reason: Some(format!(
                        "duty {d} % is outside the model's duty grid ({} to {} %); the model only repeats its edge values there (policy `{}`), so no equilibrium is claimed",
                        ax.min(),
                        ax.max(),
                        ax.policy().as_str()
                    )),
                };
            }
            let eq = find_equilibria(v, d);
            let reason = eq.is_empty().then(|| {
                format!(
                    "no (angle of attack, airspeed) in the grid balances the weight {:.4} N with zero moment at {d} %",
                    v.body.weight_n()
                )
            });
            DutyRow {
                duty_pct: d,
                equilibria: eq,
                outside_grid: outside,
                reason,
            }
        })
        .collect()
}

/// The third trim condition besides force and moment balance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TrimCondition {
    /// Flight-path angle `theta - alpha`, rad (climb positive).
    FlightPath {
        /// The angle, rad.
        rad: f64,
    },
    /// Airspeed, m/s.
    Airspeed {
        /// The speed, m/s.
        mps: f64,
    },
}

impl TrimCondition {
    fn of(&self, t: &TrimPoint) -> f64 {
        match self {
            TrimCondition::FlightPath { .. } => t.flight_path_rad,
            TrimCondition::Airspeed { .. } => t.airspeed_mps,
        }
    }
    fn target(&self) -> f64 {
        match *self {
            TrimCondition::FlightPath { rad } => rad,
            TrimCondition::Airspeed { mps } => mps,
        }
    }
    fn describe(&self, x: f64) -> String {
        match self {
            TrimCondition::FlightPath { .. } => {
                format!("flight-path angle {:.3} deg", x.to_degrees())
            }
            TrimCondition::Airspeed { .. } => format!("airspeed {x:.4} m/s"),
        }
    }
}

/// The trims meeting one condition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionRow {
    /// The condition.
    pub condition: TrimCondition,
    /// Every trim found (by increasing duty); empty when none exists.
    pub trims: Vec<TrimPoint>,
    /// Why there is none, when there is none.
    pub reason: Option<String>,
}

/// Duty step of the scan that brackets the solutions of [`trims_meeting`], percent.
pub const BRACKET_STEP_PCT: f64 = 1.0;

/// The primary trim at duties from the grid's lowest to its highest duty in steps of
/// [`BRACKET_STEP_PCT`] (the scan [`trims_meeting`] brackets on).
pub fn duty_scan(v: &Vehicle) -> Vec<TrimPoint> {
    let ax = &v.aero.table().axes()[0];
    let n = ((ax.max() - ax.min()) / BRACKET_STEP_PCT).ceil() as usize;
    (0..=n)
        .map(|i| (ax.min() + i as f64 * BRACKET_STEP_PCT).min(ax.max()))
        .filter_map(|d| find_equilibria(v, d).into_iter().next())
        .collect()
}

/// Every trim inside the duty grid meeting each of `conditions`, from a precomputed
/// [`duty_scan`].
pub fn trims_meeting(
    v: &Vehicle,
    scan: &[TrimPoint],
    conditions: &[TrimCondition],
) -> Vec<ConditionRow> {
    conditions
        .iter()
        .map(|c| {
            let target = c.target();
            let mut trims = Vec::new();
            for w in scan.windows(2) {
                let (f0, f1) = (c.of(&w[0]) - target, c.of(&w[1]) - target);
                if f0 == 0.0 {
                    trims.push(w[0].clone());
                    continue;
                }
                if f0 * f1 > 0.0 || (w[1].duty_pct - w[0].duty_pct) > 2.0 * BRACKET_STEP_PCT {
                    continue;
                }
                let s = f0 / (f0 - f1);
                let lerp = |a: f64, b: f64| a + (b - a) * s;
                let y0 = [
                    lerp(w[0].duty_pct, w[1].duty_pct),
                    lerp(w[0].aoa_rad, w[1].aoa_rad),
                    lerp(w[0].airspeed_mps, w[1].airspeed_mps),
                ];
                if let Some(t) = newton3(v, *c, y0) {
                    if !trims
                        .iter()
                        .any(|p: &TrimPoint| (p.duty_pct - t.duty_pct).abs() < 1e-6)
                    {
                        trims.push(t);
                    }
                }
            }
            if let Some(last) = scan.last() {
                if c.of(last) == target && !trims.iter().any(|p| p.duty_pct == last.duty_pct) {
                    trims.push(last.clone());
                }
            }
            let reason = trims.is_empty().then(|| {
                let lo = scan.iter().map(|t| c.of(t)).fold(f64::INFINITY, f64::min);
                let hi = scan
                    .iter()
                    .map(|t| c.of(t))
                    .fold(f64::NEG_INFINITY, f64::max);
                let ax = &v.aero.table().axes()[0];
                if scan.is_empty() {
                    format!(
                        "no equilibrium at any duty of the grid ({} to {} %)",
                        ax.min(),
                        ax.max()
                    )
                } else {
                    format!(
                        "no duty in the grid ({} to {} %) reaches {}: the equilibria span {} to {}",
                        ax.min(),
                        ax.max(),
                        c.describe(target),
                        c.describe(lo),
                        c.describe(hi)
                    )
                }
            });
            ConditionRow {
                condition: *c,
                trims,
                reason,
            }
        })
        .collect()
}

/// Newton's method on (duty, alpha, V) with the exact table gradient.
fn newton3(v: &Vehicle, c: TrimCondition, mut y: [f64; 3]) -> Option<TrimPoint> {
    let axes = v.aero.table().axes();
    let w = v.body.weight_n();
    let target = c.target();
    let res = |y: [f64; 3]| -> ([f64; 3], [[f64; 3]; 3]) {
        let (f, g, _) = v.aero.forces_with_gradient(y[0], y[1], y[2]);
        let mag = f.thrust_n.hypot(f.lift_n);
        let cols = [g.d_duty, g.d_aoa, g.d_airspeed];
        let mut j = [[0.0; 3]; 3];
        for (k, col) in cols.iter().enumerate() {
            j[0][k] = (f.thrust_n * col.thrust_n + f.lift_n * col.lift_n) / (mag * w);
            j[1][k] = col.moment_nm / (w * 0.01);
            j[2][k] = match c {
                TrimCondition::FlightPath { .. } => {
                    (f.lift_n * col.thrust_n - f.thrust_n * col.lift_n) / (mag * mag)
                }
                TrimCondition::Airspeed { .. } => 0.0,
            };
        }
        let third = match c {
            TrimCondition::FlightPath { .. } => {
                j[2][1] -= 1.0;
                f.thrust_n.atan2(f.lift_n) - y[1] - target
            }
            TrimCondition::Airspeed { .. } => {
                j[2][2] = 1.0;
                y[2] - target
            }
        };
        ([(mag - w) / w, f.moment_nm / (w * 0.01), third], j)
    };
    let norm = |r: [f64; 3]| r.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _ in 0..60 {
        let (r, j) = res(y);
        let n0 = norm(r);
        if n0 < 1e-12 {
            break;
        }
        let jm = nalgebra::Matrix3::from_fn(|a, b| j[a][b]);
        let step = jm.lu().solve(&nalgebra::Vector3::new(r[0], r[1], r[2]))?;
        let mut lambda = 1.0;
        let mut improved = false;
        for _ in 0..30 {
            let cand = [
                y[0] - lambda * step[0],
                y[1] - lambda * step[1],
                y[2] - lambda * step[2],
            ];
            if cand.iter().all(|x| x.is_finite()) && cand[2] > 0.0 && norm(res(cand).0) < n0 {
                y = cand;
                improved = true;
                break;
            }
            lambda *= 0.5;
        }
        if !improved {
            break;
        }
    }
    let (r, _) = res(y);
    let inside = (0..3).all(|k| y[k] >= axes[k].min() - 1e-9 && y[k] <= axes[k].max() + 1e-9);
    if norm(r) > 1e-9 || !inside {
        return None;
    }
    Some(trim_point(v, y[0], y[1], y[2], r))
}

/// Builds a [`TrimPoint`] at an exact solution (modes from the exact Jacobian).
fn trim_point(
    v: &Vehicle,
    duty_pct: f64,
    aoa_rad: f64,
    airspeed_mps: f64,
    r: [f64; 3],
) -> TrimPoint {
    let (f, _) = v.aero.forces(duty_pct, aoa_rad, airspeed_mps);
    let pitch_rad = f.thrust_n.atan2(f.lift_n);
    let (u_mps, w_mps) = (airspeed_mps * aoa_rad.cos(), airspeed_mps * aoa_rad.sin());
    let mut t = TrimPoint {
        duty_pct,
        airspeed_mps,
        aoa_rad,
        pitch_rad,
        flight_path_rad: pitch_rad - aoa_rad,
        u_mps,
        w_mps,
        forces: f,
        residual: r[0].abs().max(r[1].abs()),
        modes: Vec::new(),
        passively_stable: false,
    };
    let (a, _, _) = jacobians(v, duty_pct, &t.state());
    t.modes = modes_of(&a);
    t.passively_stable = t.modes.iter().all(|m| m.re_per_s < 0.0);
    t
}

/// A sagittal trim in the units of its files (degrees, N mm), as `trim`, `linearize`
/// and the report write it. Its JSON objects list their keys in alphabetical order, as
/// `serde_json::Value` does, when serialised through one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimInFileUnits<'a> {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Flight-path angle, degrees.
    pub flight_path_deg: f64,
    /// Body velocity along x, m/s.
    pub u_mps: f64,
    /// Body velocity along z, m/s.
    pub w_mps: f64,
    /// Thrust, N.
    pub thrust_n: f64,
    /// Lift, N.
    pub lift_n: f64,
    /// Pitch moment, N mm.
    pub moment_nmm: f64,
    /// Largest residual of the trim equations.
    pub residual: f64,
    /// Every mode decays.
    pub passively_stable: bool,
    /// Every eigenvalue of the four states that feed back, a complex pair as both.
    pub eigenvalues: Vec<Eigenvalue>,
    /// The modes, one per complex pair.
    pub modes: &'a [crate::analysis::trim::Mode],
    /// What the eigenvalues leave out.
    pub neutral_states: &'static str,
}

impl<'a> From<&'a TrimPoint> for TrimInFileUnits<'a> {
    fn from(t: &'a TrimPoint) -> Self {
        let eigenvalues = (t.modes.iter())
            .flat_map(|m| {
                let e = |im_radps| Eigenvalue {
                    re_per_s: m.re_per_s,
                    im_radps,
                };
                std::iter::once(e(m.im_radps)).chain((m.im_radps > 0.0).then(|| e(-m.im_radps)))
            })
            .collect();
        Self {
            duty_pct: t.duty_pct,
            airspeed_mps: t.airspeed_mps,
            aoa_deg: t.aoa_rad.to_degrees(),
            pitch_deg: t.pitch_rad.to_degrees(),
            flight_path_deg: t.flight_path_rad.to_degrees(),
            u_mps: t.u_mps,
            w_mps: t.w_mps,
            thrust_n: t.forces.thrust_n,
            lift_n: t.forces.lift_n,
            moment_nmm: t.forces.moment_nm * 1e3,
            residual: t.residual,
            passively_stable: t.passively_stable,
            eigenvalues,
            modes: &t.modes,
            neutral_states: "x and z do not feed back: two zero eigenvalues, omitted",
        }
    }
}

/// One line of the duty table of the trim envelope (`trim_envelope.csv`): an
/// equilibrium of a duty, or a duty without one and the reason.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DutyRecord<'a> {
    /// The duty's row.
    pub row: &'a DutyRow,
    /// The equilibrium of this line and its index in the row (`None`: the row has none).
    pub equilibrium: Option<(usize, &'a TrimPoint)>,
}

impl DutyRow {
    /// The lines of this duty in the duty table: one per equilibrium, or one saying
    /// there is none.
    pub fn records(&self) -> Vec<DutyRecord<'_>> {
        if self.equilibria.is_empty() {
            return vec![DutyRecord {
                row: self,
                equilibrium: None,
            }];
        }
        (self.equilibria.iter().enumerate())
            .map(|(i, t)| DutyRecord {
                row: self,
                equilibrium: Some((i, t)),
            })
            .collect()
    }
}

impl CsvRow for DutyRecord<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "duty_pct",
        "status",
        "equilibrium",
        "airspeed_mps",
        "aoa_deg",
        "pitch_deg",
        "flight_path_deg",
        "passively_stable",
        "out_of_grid",
        "reason",
    ];

    fn values(&self) -> Vec<String> {
        let r = self.row;
        match self.equilibrium {
            None => {
                let mut v = vec![r.duty_pct.to_string(), "none".into()];
                v.extend(std::iter::repeat_n(String::new(), 6));
                v.push(r.outside_grid.to_string());
                v.push(r.reason.clone().unwrap_or_default());
                v
            }
            Some((i, t)) => vec![
                r.duty_pct.to_string(),
                "trimmed".into(),
                i.to_string(),
                format!("{:.6}", t.airspeed_mps),
                format!("{:.4}", t.aoa_rad.to_degrees()),
                format!("{:.4}", t.pitch_rad.to_degrees()),
                format!("{:.4}", t.flight_path_rad.to_degrees()),
                t.passively_stable.to_string(),
                r.outside_grid.to_string(),
                String::new(),
            ],
        }
    }
}

/// One line of the flight-path table of the trim envelope (`trim_flight_path.csv`): a
/// trim reaching a commanded flight-path angle, or the angle without one and the reason.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightPathRecord<'a> {
    /// The commanded angle as asked for, degrees.
    pub flight_path_deg: f64,
    /// The trim of this line (`None`: the angle has none).
    pub trim: Option<&'a TrimPoint>,
    /// Why there is none, when there is none.
    pub reason: Option<&'a str>,
}

impl ConditionRow {
    /// The lines of this row in the flight-path table, its angle given in degrees as
    /// asked for: one per trim, or one saying there is none.
    pub fn records(&self, flight_path_deg: f64) -> Vec<FlightPathRecord<'_>> {
        if self.trims.is_empty() {
            return vec![FlightPathRecord {
                flight_path_deg,
                trim: None,
                reason: self.reason.as_deref(),
            }];
        }
        (self.trims.iter())
            .map(|t| FlightPathRecord {
                flight_path_deg,
                trim: Some(t),
                reason: None,
            })
            .collect()
    }
}

impl CsvRow for FlightPathRecord<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "flight_path_deg",
        "status",
        "duty_pct",
        "airspeed_mps",
        "aoa_deg",
        "pitch_deg",
        "passively_stable",
        "reason",
    ];

    fn values(&self) -> Vec<String> {
        let g = self.flight_path_deg.to_string();
        match self.trim {
            None => {
                let mut v = vec![g, "none".into()];
                v.extend(std::iter::repeat_n(String::new(), 5));
                v.push(self.reason.unwrap_or_default().to_string());
                v
            }
            Some(t) => vec![
                g,
                "trimmed".into(),
                format!("{:.6}", t.duty_pct),
                format!("{:.6}", t.airspeed_mps),
                format!("{:.4}", t.aoa_rad.to_degrees()),
                format!("{:.4}", t.pitch_rad.to_degrees()),
                t.passively_stable.to_string(),
                String::new(),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::trim::solve_trim;

    fn h2bird() -> Vehicle {
        let p =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&p).unwrap();
        Vehicle {
            body: m.body,
            aero: m.aero,
        }
    }

    #[test]
    fn val_level_flight_trim_is_the_free_flight_point() {
        // The equilibrium shift makes (85 %, 53 deg, 1.3 m/s, 53 deg pitch) level flight.
        let v = h2bird();
        let scan = duty_scan(&v);
        let rows = trims_meeting(&v, &scan, &[TrimCondition::FlightPath { rad: 0.0 }]);
        assert_eq!(rows[0].trims.len(), 1, "{:?}", rows[0].reason);
        let t = &rows[0].trims[0];
        assert!((t.duty_pct - 85.0).abs() < 1e-6, "duty {}", t.duty_pct);
        assert!((t.aoa_rad.to_degrees() - 53.0).abs() < 1e-6);
        assert!((t.airspeed_mps - 1.3).abs() < 1e-6);
        assert!(t.flight_path_rad.abs() < 1e-9);
    }

    #[test]
    fn val_climb_trim_agrees_with_the_duty_trim() {
        let v = h2bird();
        let at95 = solve_trim(&v, 95.0).unwrap();
        let scan = duty_scan(&v);
        let rows = trims_meeting(
            &v,
            &scan,
            &[TrimCondition::FlightPath {
                rad: at95.flight_path_rad,
            }],
        );
        let t = rows[0]
            .trims
            .iter()
            .find(|t| (t.duty_pct - 95.0).abs() < 0.5)
            .expect("the 95 % trim");
        assert!((t.duty_pct - 95.0).abs() < 1e-6);
        assert!((t.airspeed_mps - at95.airspeed_mps).abs() < 1e-6);
    }

    #[test]
    fn val_unreachable_climb_and_duty_below_grid_are_reported_not_solved() {
        let v = h2bird();
        let scan = duty_scan(&v);
        let rows = trims_meeting(&v, &scan, &[TrimCondition::FlightPath { rad: 0.5 }]);
        assert!(rows[0].trims.is_empty());
        assert!(rows[0].reason.as_deref().unwrap().contains("reaches"));
        let d = duty_envelope(&v, &[30.0, 85.0]);
        assert!(d[0].outside_grid && d[0].equilibria.is_empty() && d[0].reason.is_some());
        assert!(!d[1].outside_grid && d[1].primary().is_some());
    }

    #[test]
    fn val_airspeed_trims_on_both_branches() {
        // Airspeed peaks near 80-85 %: 1.2 m/s is met once below and once above.
        let v = h2bird();
        let scan = duty_scan(&v);
        let rows = trims_meeting(&v, &scan, &[TrimCondition::Airspeed { mps: 1.2 }]);
        let duties: Vec<f64> = rows[0].trims.iter().map(|t| t.duty_pct).collect();
        assert_eq!(duties.len(), 2, "{duties:?}");
        assert!(duties[0] < 85.0 && duties[1] > 85.0);
        for t in &rows[0].trims {
            assert!((t.airspeed_mps - 1.2).abs() < 1e-9 && t.residual < 1e-9);
        }
    }
}
