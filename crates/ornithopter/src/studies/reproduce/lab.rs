//! The data of `reproduce`'s virtual-lab chapter: the lab's synthetic raw logs
//! ([`lab_logs`]), and from them the report-corrected and calibrated builds, the
//! validation of every model against the pipeline's free-flight table, and the rows of
//! the chapter's tables ([`LabChapter`]).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use thiserror::Error;

use crate::analysis::calibrate::CalibrateError;
use crate::analysis::calibrate::CorrectionMethod;
use crate::analysis::calibrate::ReportOptions;
use crate::formats::error::DataError;
use crate::formats::io::read_text_limited;
use crate::formats::io::MAX_TABLE_BYTES;
use crate::formats::provenance::CalibrationRecord;
use crate::lab::lab_files::lab_files;
use crate::lab::virtual_lab::run_lab;
use crate::lab::virtual_lab::VirtualLab;
use crate::models::aero::Interpolation;
use crate::models::aero::Policies;
use crate::models::aero::RawAero;
use crate::models::reference::FreeFlightPoint;
use crate::models::sagittal::BodyParams;
use crate::pipeline::model_build::build_model;
use crate::pipeline::model_build::BuildError;
use crate::pipeline::model_build::BuildOptions;
use crate::pipeline::model_build::BuiltModel;
use crate::pipeline::model_build::LAB_CAMPAIGNS;
use crate::pipeline::wind_tunnel::parse_trial;
use crate::studies::reproduce::cells::cell;
use crate::studies::reproduce::cells::report_rows;
use crate::studies::reproduce::sagittal::ReferenceRow;
use crate::studies::validate::validate;
use crate::studies::validate::validation_report;
use crate::studies::validate::ModelValidation;
use crate::studies::validate::ModelValidationReport;

/// Footnote of every figure made from virtual-lab data.
pub const SYNTHETIC_NOTE: &str =
    "SYNTHETIC: virtual-lab measurements of the reconstructed H2Bird, not real data";

/// The folder of the lab's logs inside the report's folder.
pub const LAB_FOLDER: &str = "lab";

/// The tunnel trial shown raw (flapping at 80 % in still air), in the tunnel campaign.
pub const TRIAL_SHOWN: &str = "trials/f_d80.csv";

/// The flight shown raw (the first at 80 %); the campaign's first flight if it has none.
pub const FLIGHT_SHOWN: &str = "ff_d80_1";

/// Samples of the shown tunnel trial in its table (its first second).
pub const TRIAL_SAMPLES_SHOWN: usize = 250;

/// The builds of the chapter, in order.
pub const METHODS: [CorrectionMethod; 2] = [CorrectionMethod::Report, CorrectionMethod::Calibrated];

/// Why the lab chapter's data cannot be computed.
#[derive(Debug, Error)]
pub enum LabError {
    /// A build from the lab's logs failed.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The validation failed.
    #[error(transparent)]
    Validate(#[from] CalibrateError),
    /// The shown trial cannot be read.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The shown trial is malformed.
    #[error(transparent)]
    Data(#[from] DataError),
}

/// The H2Bird's virtual lab run with its own seed: every log file as `(path relative to
/// the lab folder, text)`.
pub fn lab_logs() -> Vec<(String, String)> {
    let lab = VirtualLab::h2bird();
    lab_files(&run_lab(&lab), lab.seed)
}

/// A row of `lab_tunnel_trial_f_d80.csv`: one sample of the raw force-torque log, in
/// the sensor's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialRow {
    /// Time, s.
    pub time_s: f64,
    /// Force along the sensor's x, N.
    pub fx_n: f64,
    /// Force along y, N.
    pub fy_n: f64,
    /// Force along z, N.
    pub fz_n: f64,
    /// Torque about x, N mm.
    pub tx_nmm: f64,
}

/// A row of `lab_flight_ff_d80_1.csv`: one sample of a processed motion-capture flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightRow {
    /// Time, s.
    pub time_s: f64,
    /// Position x, m.
    pub x_m: f64,
    /// Position y, m.
    pub y_m: f64,
    /// Position z, m.
    pub z_m: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
}

/// A row of `lab_flight_equilibria.csv`: one settled flight's equilibrium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquilibriumRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Mean speed, m/s.
    pub airspeed_mps: f64,
    /// Standard deviation of the speed within the flight, m/s.
    pub airspeed_std_mps: f64,
    /// Mean angle of attack, degrees.
    pub aoa_deg: f64,
    /// Mean pitch, degrees.
    pub pitch_deg: f64,
    /// Mean speed minus the free-flight table's speed at this duty (empty without one),
    /// m/s.
    pub airspeed_minus_table_mps: f64,
}

report_rows! {
    TrialRow { time_s, fx_n, fy_n, fz_n, tx_nmm }
    FlightRow { time_s, x_m, y_m, z_m, speed_mps, pitch_deg, aoa_deg }
    EquilibriumRow {
        duty_pct, airspeed_mps, airspeed_std_mps, aoa_deg, pitch_deg, airspeed_minus_table_mps
    }
}

/// The shown flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightTrace {
    /// Every sample.
    pub rows: Vec<FlightRow>,
    /// Start of the steady segment, s (NaN without one).
    pub steady_start_s: f64,
    /// Its end, s (NaN without one).
    pub steady_end_s: f64,
}

/// One model's steady state and loads at one free-flight point (NaN where its flight
/// failed or the model has no row).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelPoint {
    /// Simulated airspeed, m/s.
    pub airspeed_mps: f64,
    /// Simulated angle of attack, degrees.
    pub aoa_deg: f64,
    /// Simulated pitch, degrees.
    pub pitch_deg: f64,
    /// Net horizontal force at the free-flight equilibrium, N.
    pub horizontal_at_free_flight_n: f64,
    /// Net vertical force (minus weight) there, N.
    pub vertical_net_at_free_flight_n: f64,
    /// Pitch moment there, N mm.
    pub moment_at_free_flight_nmm: f64,
}

impl ModelPoint {
    /// The per-model columns of `validation.csv`, each prefixed with the model's name.
    pub const COLUMNS: [&'static str; 6] = [
        "airspeed_mps",
        "aoa_deg",
        "pitch_deg",
        "horizontal_at_free_flight_n",
        "vertical_net_at_free_flight_n",
        "moment_at_free_flight_nmm",
    ];

    fn values(&self) -> [f64; 6] {
        [
            self.airspeed_mps,
            self.aoa_deg,
            self.pitch_deg,
            self.horizontal_at_free_flight_n,
            self.vertical_net_at_free_flight_n,
            self.moment_at_free_flight_nmm,
        ]
    }
}

/// One free-flight point of the validation, with every model at it.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationPoint {
    /// The free-flight equilibrium.
    pub free_flight: ReferenceRow,
    /// Each model, in the validation's order.
    pub models: Vec<ModelPoint>,
}

/// Every free-flight point with every model of `v` at it.
pub fn validation_points(v: &[ModelValidation], ff: &[FreeFlightPoint]) -> Vec<ValidationPoint> {
    ff.iter()
        .enumerate()
        .map(|(i, p)| ValidationPoint {
            free_flight: ReferenceRow {
                duty_pct: p.duty_pct,
                airspeed_mps: p.airspeed_mps,
                aoa_deg: p.aoa_rad.to_degrees(),
                pitch_deg: p.pitch_rad.to_degrees(),
            },
            models: v
                .iter()
                .map(|m| match m.rows.get(i) {
                    Some(row) => {
                        let s = row.simulated;
                        let l = row.loads_at_free_flight;
                        ModelPoint {
                            airspeed_mps: s.map_or(f64::NAN, |s| s.airspeed_mps),
                            aoa_deg: s.map_or(f64::NAN, |s| s.aoa_rad.to_degrees()),
                            pitch_deg: s.map_or(f64::NAN, |s| s.pitch_rad.to_degrees()),
                            horizontal_at_free_flight_n: l.horizontal_n,
                            vertical_net_at_free_flight_n: l.vertical_net_n,
                            moment_at_free_flight_nmm: l.moment_nm * 1e3,
                        }
                    }
                    None => ModelPoint {
                        airspeed_mps: f64::NAN,
                        aoa_deg: f64::NAN,
                        pitch_deg: f64::NAN,
                        horizontal_at_free_flight_n: f64::NAN,
                        vertical_net_at_free_flight_n: f64::NAN,
                        moment_at_free_flight_nmm: f64::NAN,
                    },
                })
                .collect(),
        })
        .collect()
}

/// `validation.csv`: the free-flight columns, then [`ModelPoint::COLUMNS`] of each of
/// `models` (named `{model}_{column}`). Its columns depend on the models, so it is
/// written here rather than as a fixed [`CsvRow`](crate::formats::csv_rows::CsvRow).
pub fn validation_csv(models: &[String], points: &[ValidationPoint]) -> String {
    let mut s =
        String::from("duty_pct,free_flight_airspeed_mps,free_flight_aoa_deg,free_flight_pitch_deg");
    for m in models {
        for q in ModelPoint::COLUMNS {
            s.push_str(&format!(",{m}_{q}"));
        }
    }
    s.push('\n');
    for p in points {
        let f = p.free_flight;
        let mut cells = vec![f.duty_pct, f.airspeed_mps, f.aoa_deg, f.pitch_deg];
        for m in &p.models {
            cells.extend(m.values());
        }
        let cells: Vec<String> = cells.into_iter().map(cell).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// Everything the lab chapter shows, computed from the lab's logs.
#[derive(Debug, Clone)]
pub struct LabChapter {
    /// The builds of [`METHODS`], in that order.
    pub builds: Vec<BuiltModel>,
    /// The pipeline's free-flight table (of the report-corrected build).
    pub free_flight: Vec<FreeFlightPoint>,
    /// Every model validated against it.
    pub validation: Vec<ModelValidation>,
    /// The same, one entry per free-flight point.
    pub points: Vec<ValidationPoint>,
    /// The first second of the shown tunnel trial.
    pub trial: Vec<TrialRow>,
    /// The shown flight; `None` for a campaign without flights.
    pub flight: Option<FlightTrace>,
    /// Every settled flight's equilibrium against the table.
    pub equilibria: Vec<EquilibriumRow>,
    /// Smallest and largest speed standard deviation within a flight over the table's
    /// duties, m/s.
    pub speed_spread_mps: (f64, f64),
}

impl LabChapter {
    /// The builds, the validation and the tables from the lab's logs in `lab_dir` (as
    /// [`lab_logs`] writes them).
    pub fn from_logs(lab_dir: &Path) -> Result<Self, LabError> {
        let (wt, ffd) = (
            lab_dir.join(LAB_CAMPAIGNS[0]),
            lab_dir.join(LAB_CAMPAIGNS[1]),
        );
        let builds = METHODS
            .iter()
            .map(|&m| build_model(&wt, &ffd, &BuildOptions::h2bird(m)))
            .collect::<Result<Vec<_>, _>>()?;
        let b = &builds[0];
        let raw = RawAero {
            closed: b.wind_tunnel.closed.clone(),
            flapping: b.wind_tunnel.flapping.clone(),
        };
        let free_flight = b.free_flight.points();
        let validation = validate(
            &raw,
            &BodyParams::h2bird(),
            Interpolation::Linear,
            Policies::default(),
            &free_flight,
            &ReportOptions::default(),
        )?;
        let path = wt.join(TRIAL_SHOWN);
        let log = parse_trial(&path, &read_text_limited(&path, MAX_TABLE_BYTES)?)?;
        let trial = (0..log.time_s.len().min(TRIAL_SAMPLES_SHOWN))
            .map(|i| TrialRow {
                time_s: log.time_s[i],
                fx_n: log.force_n[i][0],
                fy_n: log.force_n[i][1],
                fz_n: log.force_n[i][2],
                tx_nmm: log.torque_nm[i][0] * 1e3,
            })
            .collect();
        let ff = &b.free_flight;
        let flight = ff
            .flights
            .iter()
            .find(|x| x.spec.flight == FLIGHT_SHOWN)
            .or_else(|| ff.flights.first())
            .map(|fl| FlightTrace {
                rows: fl
                    .samples
                    .iter()
                    .map(|s| FlightRow {
                        time_s: s.t_s,
                        x_m: s.position_m[0],
                        y_m: s.position_m[1],
                        z_m: s.position_m[2],
                        speed_mps: s.speed_mps,
                        pitch_deg: s.pitch_rad.to_degrees(),
                        aoa_deg: s.aoa_rad.to_degrees(),
                    })
                    .collect(),
                steady_start_s: fl.segment.map_or(f64::NAN, |g| g.start_s),
                steady_end_s: fl.segment.map_or(f64::NAN, |g| g.end_s),
            });
        let table_at = |d: f64| {
            ff.table
                .iter()
                .find(|r| (r.point.duty_pct - d).abs() < 1e-9)
        };
        let equilibria = ff
            .flights
            .iter()
            .filter_map(|x| {
                x.equilibrium.map(|e| EquilibriumRow {
                    duty_pct: x.spec.duty_pct,
                    airspeed_mps: e.airspeed_mps,
                    airspeed_std_mps: e.airspeed_std_mps,
                    aoa_deg: e.aoa_rad.to_degrees(),
                    pitch_deg: e.pitch_rad.to_degrees(),
                    airspeed_minus_table_mps: table_at(x.spec.duty_pct)
                        .map_or(f64::NAN, |r| e.airspeed_mps - r.point.airspeed_mps),
                })
            })
            .collect();
        let speed_spread_mps = ff
            .table
            .iter()
            .map(|r| r.airspeed_std_mps)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let points = validation_points(&validation, &free_flight);
        Ok(LabChapter {
            builds,
            free_flight,
            validation,
            points,
            trial,
            flight,
            equilibria,
            speed_spread_mps,
        })
    }

    /// The chapter's entry of `summary.json`.
    pub fn summary(&self) -> LabSummary<'_> {
        let per_model = |f: fn(&ModelValidation) -> f64| {
            self.validation
                .iter()
                .map(|m| (m.model.clone(), f(m)))
                .collect()
        };
        LabSummary {
            note: SYNTHETIC_NOTE,
            raw_logs: LAB_FOLDER,
            errors: validation_report(&self.validation),
            max_abs_speed_error_mps: per_model(ModelValidation::max_abs_speed_error_mps),
            max_abs_aoa_error_deg: per_model(ModelValidation::max_abs_aoa_error_deg),
            unsettled_flights: self.builds[0].free_flight.unsettled(),
            calibration: self.builds[1].provenance.calibration.as_ref(),
        }
    }
}

/// The lab chapter's entry of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LabSummary<'a> {
    /// That the data are synthetic.
    pub note: &'static str,
    /// Folder of the raw logs in the report's folder.
    pub raw_logs: &'static str,
    /// Every model's validation rows.
    pub errors: BTreeMap<String, ModelValidationReport>,
    /// Each model's largest speed error, m/s (null where a flight failed).
    pub max_abs_speed_error_mps: BTreeMap<String, f64>,
    /// Each model's largest angle-of-attack error, degrees.
    pub max_abs_aoa_error_deg: BTreeMap<String, f64>,
    /// Flights that never settled.
    pub unsettled_flights: Vec<String>,
    /// The calibrated build's calibration.
    pub calibration: Option<&'a CalibrationRecord>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_rows::csv_text;

    /// The lab's logs written into a fresh folder.
    fn logs_in(dir: &Path) {
        for (name, text) in lab_logs() {
            let p = dir.join(name);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
    }

    #[test]
    fn the_chapter_builds_both_models_and_validates_three_against_the_lab() {
        let dir = std::env::temp_dir().join(format!("orn-lab-chapter-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        logs_in(&dir);
        let c = LabChapter::from_logs(&dir);
        let _ = std::fs::remove_dir_all(&dir);
        let c = c.unwrap();
        assert_eq!(c.builds.len(), 2);
        assert!(c.builds[1].provenance.calibration.is_some());
        assert_eq!(c.trial.len(), TRIAL_SAMPLES_SHOWN);
        assert!(c
            .flight
            .as_ref()
            .is_some_and(|f| f.steady_start_s < f.steady_end_s));
        assert_eq!(c.points.len(), c.free_flight.len());
        assert!(c
            .points
            .iter()
            .all(|p| p.models.len() == c.validation.len()));
        // Each settled flight lies near the table, which is the mean of the flights.
        assert!(c
            .equilibria
            .iter()
            .all(|e| e.airspeed_minus_table_mps.abs() < 0.1));
        assert!(c.speed_spread_mps.0 <= c.speed_spread_mps.1);
        let names: Vec<String> = c.validation.iter().map(|m| m.model.clone()).collect();
        let text = validation_csv(&names, &c.points);
        let header = text.lines().next().unwrap();
        assert_eq!(header.split(',').count(), 4 + 6 * names.len());
        assert!(header.contains(",calibrated_moment_at_free_flight_nmm"));
        assert_eq!(text.lines().count(), 1 + c.free_flight.len());
        // The calibrated model matches free flight within 0.1 m/s (docs/raw-data.md).
        let s = c.summary();
        assert!(s.max_abs_speed_error_mps["calibrated"] < 0.1);
        assert!(csv_text(&c.trial)
            .unwrap()
            .starts_with("time_s,fx_n,fy_n,fz_n,tx_nmm\n"));
    }

    #[test]
    fn a_missing_model_row_is_written_as_empty_cells() {
        let ff = [FreeFlightPoint {
            duty_pct: 80.0,
            airspeed_mps: 1.2,
            aoa_rad: 0.5,
            pitch_rad: 0.9,
        }];
        let v = [ModelValidation {
            model: "none".into(),
            rows: Vec::new(),
            unavailable: Some("no data".into()),
        }];
        let p = validation_points(&v, &ff);
        let text = validation_csv(&["none".into()], &p);
        let row = text.lines().nth(1).unwrap();
        assert!(row.starts_with("80,1.2,"));
        assert!(row.ends_with(",,,,,,"));
    }
}
