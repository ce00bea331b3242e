//! The data of `reproduce`'s body3d chapter: the three 3-D flights of the path figure,
//! the maneuver envelope, the gust response (an updraft and a side gust, open loop and
//! under each altitude hold), their CSV rows and the chapter's summary; and the
//! envelope's own summary file (`envelope3d.json`, also `trim3d --envelope`'s).

use serde::Serialize;
use serde_json::json;

use crate::analysis::trim::solve_trim;
use crate::analysis::trim::TrimError;
use crate::analysis::trim3d::EnvelopeRow;
use crate::analysis::trim3d::EnvelopeSettings;
use crate::analysis::trim3d::ELEVATOR_RANGE_RAD;
use crate::formats::csv_rows::texts;
use crate::formats::csv_rows::CsvRow;
use crate::formats::csv_rows::Value;
use crate::models::body3d::Input3d;
use crate::models::body3d::State3d;
use crate::models::body3d::Vehicle3d;
use crate::models::sagittal::SagittalState;
use crate::models::wind::Gust;
use crate::models::wind::WindField;
use crate::models::yaw::DEFAULT_MIN_TURN_RADIUS_M;
use crate::models::Vehicle;
use crate::pipeline::LoadedModel;
use crate::sim::request3d::RequestError;
use crate::sim::simulate3d::simulate3d;
use crate::sim::simulate3d::Sample3d;
use crate::sim::simulate3d::Sim3dConfig;
use crate::sim::SimError;
use crate::studies::gust::gust_study;
use crate::studies::gust::GustError;
use crate::studies::gust::GustRun;
use crate::studies::gust::GustSettings;
use crate::studies::turn_radius::ManeuverEnvelope;
use crate::studies::turn_radius::ManeuverEnvelopeError;
use crate::studies::turn_radius::ManeuverEnvelopeRequest;
use crate::studies::turn_radius::MinRadiusAtSpeed;

/// Peak of the side gust, m/s (towards the vehicle's left, +y).
pub const SIDE_GUST_PEAK_MPS: f64 = 0.3;

/// The report's minimum turn radius at 1.2 m/s, m, as the summary quotes it.
const REPORT_MIN_TURN_RADIUS_M: f64 = 1.07;

/// Why the chapter could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Body3dError {
    /// No 85 % level trim to start the first path from.
    #[error("the 85 % trim of the 3-D path figure")]
    Trim(#[source] TrimError),
    /// A path flight failed.
    #[error("3-D flight `{label}`")]
    Flight {
        /// The flight's legend label.
        label: String,
        /// Why.
        #[source]
        source: SimError,
    },
    /// The model cannot have a maneuver envelope (its duty grid misses 50 to 100 %).
    #[error("{0}")]
    EnvelopeRefused(RequestError),
    /// The maneuver envelope failed.
    #[error(transparent)]
    Envelope(ManeuverEnvelopeError),
    /// A gust flight failed.
    #[error(transparent)]
    Gust(GustError),
}

/// One flight of the path figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight3d {
    /// Legend label.
    pub label: String,
    /// The recorded samples.
    pub samples: Vec<Sample3d>,
}

/// The gust response: the same study flown into an updraft and into a side gust.
#[derive(Debug, Clone, PartialEq)]
pub struct GustResponse {
    /// The updraft's settings (the study's defaults); the side gust differs only in
    /// its direction.
    pub settings: GustSettings,
    /// The flights into the updraft, one per controller.
    pub updraft: Vec<GustRun>,
    /// The flights into the side gust, one per controller.
    pub side: Vec<GustRun>,
}

/// Everything the chapter draws and summarises.
#[derive(Debug, Clone, PartialEq)]
pub struct Body3dChapter {
    /// The 3-D vehicle flown (the model with the default lateral parameters).
    pub vehicle: Vehicle3d,
    /// The path figure's flights.
    pub paths: Vec<Flight3d>,
    /// The maneuver envelope over duty and the minimum radius at 1.2 m/s.
    pub envelope: ManeuverEnvelope,
    /// The envelope's settings (the default request's).
    pub envelope_settings: EnvelopeSettings,
    /// The gust response.
    pub gust: GustResponse,
}

/// The sagittal and the 3-D vehicle of a model (the 3-D one with the default lateral
/// parameters).
pub fn vehicles(m: &LoadedModel) -> (Vehicle, Vehicle3d) {
    (
        Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        },
        Vehicle3d::with_default_lateral(m.body, m.aero.clone()),
    )
}

/// The path figure's flights: a 90-degree right turn from the 85 % trim, a climbing
/// right turn at 100 % and a descending left turn at 70 % from the report's hand launch
/// (0.85 m/s level, 40 degrees pitch); heading steps at 0.5 s, 5 s each.
pub fn path_flights(v2: &Vehicle, v3: &Vehicle3d) -> Result<Vec<Flight3d>, Body3dError> {
    let trim = solve_trim(v2, 85.0).map_err(Body3dError::Trim)?;
    let k = v3.heading.k;
    let launch = SagittalState::report_initial();
    let cases = [
        ("85 % from trim, 90 deg right", 85.0, trim.state(), 90.0_f64),
        ("100 % from launch, 90 deg right", 100.0, launch, 90.0),
        ("70 % from launch, 90 deg left", 70.0, launch, -90.0),
    ];
    let cfg = Sim3dConfig {
        duration_s: 5.0,
        record_every_s: 0.02,
        ..Sim3dConfig::default()
    };
    cases
        .iter()
        .map(|&(label, duty, init, turn_deg)| {
            let command = turn_deg.to_radians() / k;
            let mut pilot = |t: f64, _s: &State3d| {
                Ok(Input3d {
                    duty_pct: duty,
                    heading_command_rad: if t >= 0.5 { command } else { 0.0 },
                    elevator_rad: 0.0,
                })
            };
            let out = simulate3d(
                v3,
                &mut pilot,
                State3d::from_sagittal(&init),
                &WindField::calm(),
                &cfg,
            )
            .map_err(|source| Body3dError::Flight {
                label: label.to_string(),
                source,
            })?;
            Ok(Flight3d {
                label: label.to_string(),
                samples: out.samples,
            })
        })
        .collect()
}

impl GustResponse {
    /// The gust study's default updraft and the same gust from the side.
    pub fn run(v2: &Vehicle, v3: &Vehicle3d) -> Result<Self, GustError> {
        let settings = GustSettings::default();
        let updraft = gust_study(v2, v3, &settings)?;
        let side_settings = GustSettings {
            gust: Gust {
                amplitude_mps: [0.0, SIDE_GUST_PEAK_MPS, 0.0],
                ..settings.gust
            },
            ..settings.clone()
        };
        let side = gust_study(v2, v3, &side_settings)?;
        Ok(Self {
            settings,
            updraft,
            side,
        })
    }

    /// How long the gust takes to rise and fall at its nominal penetration speed, s.
    pub fn ramp_time_s(&self) -> f64 {
        let g = &self.settings.gust;
        2.0 * g.ramp_length_m / g.penetration_speed_mps
    }

    /// The rows of `gust_response.csv`: the updraft's flights, then the side gust's.
    pub fn rows(&self) -> Vec<GustRow<'_>> {
        [("updraft", &self.updraft), ("side", &self.side)]
            .into_iter()
            .flat_map(|(gust, runs)| {
                runs.iter().flat_map(move |r| {
                    r.samples.iter().map(move |sample| GustRow {
                        gust,
                        controller: r.controller,
                        sample,
                    })
                })
            })
            .collect()
    }
}

impl Body3dChapter {
    /// Flies the paths, scans the envelope (the default request) and flies the gusts.
    pub fn run(m: &LoadedModel) -> Result<Self, Body3dError> {
        let (v2, v3) = vehicles(m);
        let paths = path_flights(&v2, &v3)?;
        let request = ManeuverEnvelopeRequest::default();
        let envelope = (request.check(&v3))
            .map_err(Body3dError::EnvelopeRefused)?
            .run(&v3)
            .map_err(Body3dError::Envelope)?;
        let gust = GustResponse::run(&v2, &v3).map_err(Body3dError::Gust)?;
        Ok(Self {
            vehicle: v3,
            paths,
            envelope,
            envelope_settings: request.settings,
            gust,
        })
    }

    /// The tightest steady level turn at `duty_pct`, m, if the envelope has that duty
    /// and a turn there.
    pub fn tightest_turn_radius_m(&self, duty_pct: f64) -> Option<f64> {
        (self.envelope.rows.iter())
            .find(|r| (r.duty_pct - duty_pct).abs() < 1e-9)
            .and_then(|r| r.tightest_turn.as_ref())
            .and_then(|t| t.turn_radius_m)
    }

    /// The rows of `paths3d.csv`, flight after flight.
    pub fn path_rows(&self) -> Vec<PathRow<'_>> {
        (self.paths.iter())
            .flat_map(|f| {
                f.samples.iter().map(move |sample| PathRow {
                    flight: &f.label,
                    sample,
                })
            })
            .collect()
    }

    /// The chapter's entry of summary.json (without the 3-D window, which is the
    /// window study's).
    pub fn summary(&self) -> Body3dSummary<'_> {
        let g = &self.gust.settings;
        Body3dSummary {
            min_turn_radius_at_1_2_mps: (self.envelope.at_speed.iter())
                .map(|s| AtSpeedSummary {
                    duty_pct: s.duty_pct,
                    step_rule_radius_m: s.step_rule.radius_m,
                    step_rule_rise_time_s: s.step_rule.rise_time_s,
                    tightest_level_turn_radius_m: s
                        .tightest_turn
                        .as_ref()
                        .and_then(|t| t.turn_radius_m),
                    report_m: REPORT_MIN_TURN_RADIUS_M,
                })
                .collect(),
            paths: (self.paths.iter())
                .map(|f| PathSummary {
                    flight: &f.label,
                    final_heading_deg: f.samples.last().map(|x| x.aux.heading_rad.to_degrees()),
                    peak_roll_deg: (f.samples.iter())
                        .map(|x| x.state.euler_rad().0.abs().to_degrees())
                        .fold(0.0, f64::max),
                })
                .collect(),
            gust: GustSummary {
                settings: GustSettingsSummary {
                    start_s: g.gust.start_s,
                    ramp_length_m: g.gust.ramp_length_m,
                    peak_mps: SIDE_GUST_PEAK_MPS,
                    duty_pct: g.duty_pct,
                    duration_s: g.duration_s,
                    recovery_band_m: g.recovery_band_m,
                },
                updraft: self.gust.updraft.iter().map(GustRunSummary::of).collect(),
                side: self.gust.side.iter().map(GustRunSummary::of).collect(),
            },
        }
    }
}

/// One sample of a path flight, a row of `paths3d.csv`.
#[derive(Debug, Clone, Copy)]
pub struct PathRow<'a> {
    /// The flight's label.
    pub flight: &'a str,
    /// The sample.
    pub sample: &'a Sample3d,
}

impl CsvRow for PathRow<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "flight",
        "t_s",
        "x_m",
        "y_m",
        "z_m",
        "roll_deg",
        "pitch_deg",
        "heading_deg",
        "airspeed_mps",
        "sideslip_deg",
    ];
    fn values(&self) -> Vec<String> {
        let x = self.sample;
        let (roll, pitch, _) = x.state.euler_rad();
        let p = x.state.position_m;
        let mut v = vec![self.flight.to_string()];
        v.extend(texts([
            Value::Real(x.t_s, 3),
            Value::Real(p[0], 4),
            Value::Real(p[1], 4),
            Value::Real(p[2], 4),
            Value::Real(roll.to_degrees(), 3),
            Value::Real(pitch.to_degrees(), 3),
            Value::Real(x.aux.heading_rad.to_degrees(), 3),
            Value::Real(x.aux.airspeed_mps, 4),
            Value::Real(x.aux.sideslip_rad.to_degrees(), 3),
        ]));
        v
    }
}

/// One sample of a gust flight, a row of `gust_response.csv`.
#[derive(Debug, Clone, Copy)]
pub struct GustRow<'a> {
    /// `updraft` or `side`.
    pub gust: &'static str,
    /// The controller flying it.
    pub controller: &'static str,
    /// The sample.
    pub sample: &'a Sample3d,
}

impl CsvRow for GustRow<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "gust",
        "controller",
        "t_s",
        "z_m",
        "y_m",
        "roll_deg",
        "heading_deg",
        "airspeed_mps",
    ];
    fn values(&self) -> Vec<String> {
        let x = self.sample;
        let (roll, _, _) = x.state.euler_rad();
        texts([
            Value::Word(self.gust),
            Value::Word(self.controller),
            Value::Real(x.t_s, 3),
            Value::Real(x.state.position_m[2], 5),
            Value::Real(x.state.position_m[1], 5),
            Value::Real(roll.to_degrees(), 4),
            Value::Real(x.aux.heading_rad.to_degrees(), 5),
            Value::Real(x.aux.airspeed_mps, 4),
        ])
    }
}

/// The chapter's entry of summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Body3dSummary<'a> {
    /// The minimum turn radius at 1.2 m/s, per duty trimming at that speed.
    pub min_turn_radius_at_1_2_mps: Vec<AtSpeedSummary>,
    /// Where each path flight ends up.
    pub paths: Vec<PathSummary<'a>>,
    /// The gust response.
    pub gust: GustSummary,
}

/// The minimum turn radius at 1.2 m/s at one duty, against the report's.
#[derive(Debug, Clone, Serialize)]
pub struct AtSpeedSummary {
    /// Duty, percent.
    pub duty_pct: f64,
    /// The report's rule `v t_rise / (pi/2)` on the 3-D heading step, m.
    pub step_rule_radius_m: f64,
    /// The step's 10-90 % rise time, s.
    pub step_rule_rise_time_s: f64,
    /// The tightest steady level turn at the duty, m (`None`: none).
    pub tightest_level_turn_radius_m: Option<f64>,
    /// The report's radius, m.
    pub report_m: f64,
}

/// The end of one path flight.
#[derive(Debug, Clone, Serialize)]
pub struct PathSummary<'a> {
    /// The flight's label.
    pub flight: &'a str,
    /// Heading at the last sample, degrees (`None`: no samples).
    pub final_heading_deg: Option<f64>,
    /// Largest |roll|, degrees.
    pub peak_roll_deg: f64,
}

/// The gust response's summary.
#[derive(Debug, Clone, Serialize)]
pub struct GustSummary {
    /// The gust and the flights.
    pub settings: GustSettingsSummary,
    /// The updraft's flights.
    pub updraft: Vec<GustRunSummary>,
    /// The side gust's flights.
    pub side: Vec<GustRunSummary>,
}

/// The gust study's settings as the summary states them.
#[derive(Debug, Clone, Serialize)]
pub struct GustSettingsSummary {
    /// When the gust is entered, s.
    pub start_s: f64,
    /// Its ramp length, m.
    pub ramp_length_m: f64,
    /// Its peak, m/s.
    pub peak_mps: f64,
    /// Duty of the trim flown into it, percent.
    pub duty_pct: f64,
    /// Flight time, s.
    pub duration_s: f64,
    /// Altitude band of the recovery time, m.
    pub recovery_band_m: f64,
}

/// One gust flight's excursions.
#[derive(Debug, Clone, Serialize)]
pub struct GustRunSummary {
    /// The controller.
    pub controller: &'static str,
    /// Largest |z| after the gust starts, m.
    pub peak_altitude_excursion_m: f64,
    /// Largest |heading|, degrees.
    pub peak_heading_excursion_deg: f64,
    /// Largest |roll|, degrees.
    pub peak_roll_deg: f64,
    /// Largest |y|, m.
    pub peak_lateral_drift_m: f64,
    /// Recovery time, s (`None`: never settles).
    pub recovery_time_s: Option<f64>,
    /// Altitude at the end, m.
    pub final_altitude_m: f64,
}

impl GustRunSummary {
    fn of(r: &GustRun) -> Self {
        Self {
            controller: r.controller,
            peak_altitude_excursion_m: r.peak_altitude_excursion_m,
            peak_heading_excursion_deg: r.peak_heading_excursion_rad.to_degrees(),
            peak_roll_deg: r.peak_roll_rad.to_degrees(),
            peak_lateral_drift_m: r.peak_lateral_drift_m,
            recovery_time_s: r.recovery_time_s,
            final_altitude_m: r.final_altitude_m,
        }
    }
}

/// `envelope3d.json`: the envelope of `v` (made from model `m` with `settings`), what
/// its columns mean, and the report's radius, as a JSON object with its keys in
/// alphabetical order.
pub fn envelope_summary(
    m: &LoadedModel,
    v: &Vehicle3d,
    settings: &EnvelopeSettings,
    env: &ManeuverEnvelope,
) -> serde_json::Value {
    json!({
        "model": m.name,
        "reconstructed": m.reconstructed,
        "model_source": m.source,
        "lateral_parameters": v.lateral,
        "heading_model": v.heading,
        "settings": settings,
        "elevator_range_deg": ELEVATOR_RANGE_RAD.to_degrees(),
        "min_turn_radius": "tightest steady level turn (flight-path angle 0) at the duty, the elevator trimming it within +-20 deg; right turns (left turns mirror them)",
        "climb_rate": "straight flight at the duty over the elevator range +-20 deg (where the trim stays inside the table's grid)",
        "report_min_turn_radius_m": DEFAULT_MIN_TURN_RADIUS_M,
        "min_turn_radius_at_1_2_mps": env.at_speed.iter().map(MinRadiusAtSpeed::in_file_units).collect::<Vec<_>>(),
        "rows": env.rows.iter().map(EnvelopeRow::in_file_units).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_rows::csv_text;

    fn model() -> LoadedModel {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        crate::pipeline::load_model(&path).unwrap()
    }

    #[test]
    fn the_paths_fly_5_s_and_turn_the_way_they_are_told() {
        let (v2, v3) = vehicles(&model());
        let paths = path_flights(&v2, &v3).unwrap();
        assert_eq!(paths.len(), 3);
        for f in &paths {
            // 5 s recorded every 0.02 s, both ends included.
            assert_eq!(f.samples.len(), 251, "{}", f.label);
            let last = f.samples.last().unwrap();
            assert!((last.t_s - 5.0).abs() < 1e-9);
            let heading = last.aux.heading_rad.to_degrees();
            let right = f.label.ends_with("right");
            // The heading loop turns towards the command (positive: right).
            assert!(
                if right {
                    heading > 45.0
                } else {
                    heading < -45.0
                },
                "{}: heading {heading}",
                f.label
            );
        }
        // The 85 % flight starts at its level trim: it holds its height before the turn.
        let trim = &paths[0].samples;
        assert!(trim
            .iter()
            .take(25)
            .all(|x| x.state.position_m[2].abs() < 0.01));
    }

    #[test]
    fn a_path_row_has_its_columns_and_quotes_the_label() {
        let (v2, v3) = vehicles(&model());
        let paths = path_flights(&v2, &v3).unwrap();
        let chapter_rows: Vec<PathRow> = (paths.iter())
            .flat_map(|f| {
                f.samples.iter().map(move |s| PathRow {
                    flight: &f.label,
                    sample: s,
                })
            })
            .collect();
        let text = csv_text(&chapter_rows).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("flight,t_s,x_m,y_m,z_m,roll_deg,pitch_deg,heading_deg,airspeed_mps,sideslip_deg")
        );
        let first = lines.next().unwrap();
        assert!(
            first.starts_with("\"85 % from trim, 90 deg right\",0.000,0.0000,"),
            "{first}"
        );
        assert_eq!(text.lines().count(), 1 + 3 * 251);
    }

    #[test]
    fn the_gust_rows_follow_the_flights_updraft_first() {
        let (v2, v3) = vehicles(&model());
        let g = GustResponse::run(&v2, &v3).unwrap();
        assert!((g.ramp_time_s() - 1.0).abs() < 1e-12);
        let rows = g.rows();
        let n: usize = g
            .updraft
            .iter()
            .chain(&g.side)
            .map(|r| r.samples.len())
            .sum();
        assert_eq!(rows.len(), n);
        assert_eq!(rows[0].gust, "updraft");
        assert_eq!(rows[n - 1].gust, "side");
        assert_eq!(rows[0].values().len(), GustRow::COLUMNS.len());
        // The side gust pushes the vehicle sideways; the updraft barely does.
        let drift = |rs: &[GustRun]| {
            rs.iter()
                .map(|r| r.peak_lateral_drift_m)
                .fold(0.0, f64::max)
        };
        assert!(
            drift(&g.side) > 10.0 * drift(&g.updraft).max(1e-6),
            "{}",
            drift(&g.side)
        );
    }
}
