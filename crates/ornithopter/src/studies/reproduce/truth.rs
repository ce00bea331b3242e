//! The data of `reproduce`'s truth chapter: the blade-element lab's logs, the report
//! and calibrated builds made from them, the comparison with the truth, and the tables
//! behind Figures T.1 to T.8 (the steady states per duty, two resolved flights against
//! the report model's, the still-air thrust against wing-beat frequency), each row with
//! its columns, plus the chapter's summary.
//!
//! The chapter runs in two steps because the pipeline builds from logs on disk: the lab
//! is flown ([`TruthLogs::fly`]), its files are written under [`LAB_DIR`] by the front
//! end, and the study reads them back ([`TruthChapter::run`]).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::analysis::calibrate::CorrectionMethod;
use crate::formats::csv_rows::CsvRow;
use crate::lab::lab_files::lab_files_labelled;
use crate::lab::truth_lab::run_truth_lab;
use crate::lab::truth_lab::TruthLab;
use crate::models::sagittal::BodyParams;
use crate::models::truth::WingDrive;
use crate::models::Vehicle;
use crate::pipeline::model_build::build_model;
use crate::pipeline::model_build::BuildError;
use crate::pipeline::model_build::BuildOptions;
use crate::pipeline::model_build::BuiltModel;
use crate::pipeline::model_build::LAB_CAMPAIGNS;
use crate::studies::truth_bundle::cell;
use crate::studies::truth_bundle::truth_log_label;
use crate::studies::truth_bundle::truth_study;
use crate::studies::truth_compare::time_histories;
use crate::studies::truth_compare::truth_loads;
use crate::studies::truth_compare::HistorySample;
use crate::studies::truth_compare::TruthComparison;
use crate::studies::truth_compare::TruthFlightOptions;
use crate::studies::validate::ModelValidation;

/// Footnote of every figure and table made from the blade-element truth.
pub const TRUTH_NOTE: &str =
    "SYNTHETIC: blade-element H2Bird (docs/truth.md) and models built from its virtual-lab logs, not real data";

/// The folder of the report the lab's logs and the builds go in.
pub const LAB_DIR: &str = "truth_lab";

/// The comparison's table, next to the figures.
pub const COMPARISON_CSV: &str = "truth_comparison.csv";

/// Duties of the resolved flights against the report model's, percent.
pub const HISTORY_DUTIES_PCT: [f64; 2] = [85.0, 100.0];

/// Sampling interval of the resolved flights' tables, s (the motion capture's rate).
const HISTORY_EVERY_S: f64 = 1.0 / 120.0;

/// A speed error beyond which the report model no longer predicts the truth, m/s.
const SPEED_ERROR_LIMIT_MPS: f64 = 0.3;

/// The blade-element lab flown, its logs not yet written.
#[derive(Debug, Clone)]
pub struct TruthLogs {
    /// The lab (the H2Bird's, seed included).
    pub lab: TruthLab,
    /// Its files, relative to [`LAB_DIR`], with their text.
    pub files: Vec<(String, String)>,
}

impl TruthLogs {
    /// Flies the H2Bird's blade-element lab: its tunnel trials and free flights.
    pub fn fly() -> Self {
        let lab = TruthLab::h2bird();
        let o = run_truth_lab(&lab);
        let files = lab_files_labelled(&o, &truth_log_label(lab.seed));
        Self { lab, files }
    }
}

/// Everything the chapter draws and summarises.
#[derive(Debug, Clone)]
pub struct TruthChapter {
    /// The report-corrected build from the logs.
    pub report_build: BuiltModel,
    /// The calibrated build from the same logs.
    pub calibrated_build: BuiltModel,
    /// The table models against the truth.
    pub comparison: TruthComparison,
    /// The steady states per duty (Figures T.1 to T.5).
    pub steady: SteadyTable,
    /// The resolved flights against the report model's, one per
    /// [`HISTORY_DUTIES_PCT`] (Figures T.6 and T.7).
    pub histories: Vec<TruthHistory>,
    /// The truth's still-air thrust per tunnel duty (Figure T.8).
    pub thrust: Vec<ThrustRow>,
}

impl TruthChapter {
    /// Builds the models from the logs of `lab` under `lab_dir` (written from
    /// [`TruthLogs::fly`]), compares them with the truth and flies the tables.
    pub fn run(lab: &TruthLab, lab_dir: &Path) -> Result<Self, BuildError> {
        let (report_build, comparison) = truth_study(lab, lab_dir)?;
        let calibrated_build = build_model(
            &lab_dir.join(LAB_CAMPAIGNS[0]),
            &lab_dir.join(LAB_CAMPAIGNS[1]),
            &BuildOptions::h2bird(CorrectionMethod::Calibrated),
        )?;
        let report_vehicle = Vehicle {
            body: BodyParams::h2bird(),
            aero: report_build.aero.clone(),
        };
        let histories = (HISTORY_DUTIES_PCT.iter())
            .map(|&duty_pct| TruthHistory::fly(lab, &report_vehicle, duty_pct))
            .collect();
        Ok(Self {
            steady: SteadyTable::of(&comparison),
            histories,
            thrust: thrust_rows(lab),
            report_build,
            calibrated_build,
            comparison,
        })
    }

    /// The chapter's entry of summary.json.
    pub fn summary(&self) -> TruthSummary {
        let c = &self.comparison;
        let (errors, first) = report_speed_errors(c);
        let per_model = |f: fn(&ModelValidation) -> f64| {
            (table_models(c).into_iter())
                .map(|m| (m.model.clone(), f(m)))
                .collect()
        };
        TruthSummary {
            note: TRUTH_NOTE,
            raw_logs: LAB_DIR,
            report_speed_error_mps: (errors.into_iter())
                .map(|(duty_pct, speed_error_mps)| SpeedError {
                    duty_pct,
                    speed_error_mps,
                })
                .collect(),
            report_first_duty_over_0_3_mps: first,
            truth_pitch_damping_per_s: (c.duties.iter())
                .map(|d| PitchDamping {
                    duty_pct: d.truth.duty_pct,
                    total: d.pitch_damping_per_s,
                    wings: d.wing_pitch_damping_per_s,
                })
                .collect(),
            truth_wing_yaw_damping_nmm_s_per_rad: (c.duties.iter())
                .map(|d| YawDamping {
                    duty_pct: d.truth.duty_pct,
                    wings: d.wing_yaw_damping_nms * 1e3,
                })
                .collect(),
            table_pitch_damping_per_s: c.table_pitch_damping_per_s,
            report_min_stable_pitch_damping_per_s: (c.duties.iter())
                .zip(&c.report_min_stable_pitch_damping_per_s)
                .map(|(d, m)| MinStableDamping {
                    duty_pct: d.truth.duty_pct,
                    min_stable_per_s: *m,
                })
                .collect(),
            thrust_exponent_truth: c.thrust_exponent_truth,
            thrust_exponent_measured: c.thrust_exponent_measured,
            max_abs_speed_error_mps: per_model(ModelValidation::max_abs_speed_error_mps),
            max_abs_aoa_error_deg: per_model(ModelValidation::max_abs_aoa_error_deg),
            held_out_fit_duties_pct: c.held_out_fit_duties_pct.clone(),
            held_out_error: c.held_out_error.clone(),
            comparison_csv: COMPARISON_CSV,
        }
    }
}

/// The table models of the comparison, the held-out one last.
pub fn table_models(c: &TruthComparison) -> Vec<&ModelValidation> {
    let mut m: Vec<&ModelValidation> = c.models.iter().collect();
    m.extend(&c.held_out);
    m
}

/// The report-corrected model's speed error per duty, and the first duty where it
/// exceeds 0.3 m/s in magnitude (or a flight failed).
pub fn report_speed_errors(c: &TruthComparison) -> (Vec<(f64, Option<f64>)>, Option<f64>) {
    let Some(r) = c.models.iter().find(|m| m.model == "report") else {
        return (Vec::new(), None);
    };
    let e: Vec<(f64, Option<f64>)> = (r.rows.iter())
        .map(|x| (x.duty_pct, x.speed_error_mps))
        .collect();
    let first = (e.iter())
        .find(|(_, v)| v.is_none_or(|v| v.abs() > SPEED_ERROR_LIMIT_MPS))
        .map(|(d, _)| *d);
    (e, first)
}

/// A table model of the steady table.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyModel {
    /// Its name in the comparison (`uncorrected`, `report`, ...).
    pub name: String,
    /// Whether it settles at no duty cycle (it tumbles everywhere).
    pub settles_at_no_duty: bool,
}

/// One table model's steady state at a duty (NaN where it has none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelSteady {
    /// Steady airspeed, m/s.
    pub airspeed_mps: f64,
    /// Steady angle of attack, degrees.
    pub aoa_deg: f64,
    /// Steady pitch, degrees.
    pub pitch_deg: f64,
    /// The model's pitch moment at the truth's equilibrium, N mm.
    pub moment_at_truth_nmm: f64,
}

/// The truth's and every table model's steady state at one duty.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyRow {
    /// Duty, percent.
    pub duty_pct: f64,
    /// The truth's wing-beat-averaged steady airspeed, m/s.
    pub truth_airspeed_mps: f64,
    /// Its angle of attack, degrees.
    pub truth_aoa_deg: f64,
    /// Its pitch, degrees.
    pub truth_pitch_deg: f64,
    /// Its equivalent pitch damping, 1/s.
    pub truth_pitch_damping_per_s: f64,
    /// The wings' share of it, 1/s.
    pub truth_wing_pitch_damping_per_s: f64,
    /// What superposing the tunnel experiments misses in thrust, N.
    pub interaction_thrust_n: f64,
    /// ... in lift, N.
    pub interaction_lift_n: f64,
    /// ... in pitch moment, N mm.
    pub interaction_moment_nmm: f64,
    /// Each table model's, in the order of [`SteadyTable::models`].
    pub models: Vec<ModelSteady>,
}

/// `truth_steady.csv`: its columns depend on the comparison's models, so it is a
/// table of its own rather than a [`CsvRow`].
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyTable {
    /// The table models, the held-out one last.
    pub models: Vec<SteadyModel>,
    /// One row per compared duty.
    pub rows: Vec<SteadyRow>,
}

impl SteadyTable {
    /// The steady states of the comparison `c`.
    pub fn of(c: &TruthComparison) -> Self {
        let ms = table_models(c);
        let rows = (c.duties.iter().enumerate())
            .map(|(i, d)| {
                let t = &d.truth;
                SteadyRow {
                    duty_pct: t.duty_pct,
                    truth_airspeed_mps: t.airspeed_mps,
                    truth_aoa_deg: t.aoa_rad.to_degrees(),
                    truth_pitch_deg: t.pitch_rad.to_degrees(),
                    truth_pitch_damping_per_s: d.pitch_damping_per_s,
                    truth_wing_pitch_damping_per_s: d.wing_pitch_damping_per_s,
                    interaction_thrust_n: d.interaction[0],
                    interaction_lift_n: d.interaction[1],
                    interaction_moment_nmm: d.interaction[2] * 1e3,
                    models: (ms.iter())
                        .map(|m| {
                            let row = m.rows.get(i);
                            let s = row.and_then(|r| r.simulated);
                            ModelSteady {
                                airspeed_mps: s.map_or(f64::NAN, |s| s.airspeed_mps),
                                aoa_deg: s.map_or(f64::NAN, |s| s.aoa_rad.to_degrees()),
                                pitch_deg: s.map_or(f64::NAN, |s| s.pitch_rad.to_degrees()),
                                moment_at_truth_nmm: row
                                    .map_or(f64::NAN, |r| r.loads_at_free_flight.moment_nm * 1e3),
                            }
                        })
                        .collect(),
                }
            })
            .collect();
        let models = (ms.iter())
            .map(|m| SteadyModel {
                name: m.model.clone(),
                settles_at_no_duty: m.rows.iter().all(|r| r.status != "settled"),
            })
            .collect();
        Self { models, rows }
    }

    /// The column names, with their units: the truth's, then four per model.
    pub fn columns(&self) -> Vec<String> {
        let mut cols: Vec<String> = [
            "duty_pct",
            "truth_airspeed_mps",
            "truth_aoa_deg",
            "truth_pitch_deg",
            "truth_pitch_damping_per_s",
            "truth_wing_pitch_damping_per_s",
            "interaction_thrust_n",
            "interaction_lift_n",
            "interaction_moment_nmm",
        ]
        .map(String::from)
        .to_vec();
        for m in &self.models {
            let n = m.name.replace(", held out", "_held_out");
            for q in [
                "airspeed_mps",
                "aoa_deg",
                "pitch_deg",
                "moment_at_truth_nmm",
            ] {
                cols.push(format!("{n}_{q}"));
            }
        }
        cols
    }

    /// The table as CSV: numbers rounded to 1e-9, a missing value an empty cell.
    pub fn csv_text(&self) -> String {
        let mut s = self.columns().join(",");
        s.push('\n');
        for r in &self.rows {
            let mut v = vec![
                r.duty_pct,
                r.truth_airspeed_mps,
                r.truth_aoa_deg,
                r.truth_pitch_deg,
                r.truth_pitch_damping_per_s,
                r.truth_wing_pitch_damping_per_s,
                r.interaction_thrust_n,
                r.interaction_lift_n,
                r.interaction_moment_nmm,
            ];
            for m in &r.models {
                v.extend([
                    m.airspeed_mps,
                    m.aoa_deg,
                    m.pitch_deg,
                    m.moment_at_truth_nmm,
                ]);
            }
            let cells: Vec<String> = v.into_iter().map(|x| cell(Some(x))).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }
}

/// A resolved truth flight and the report model's flight from the same launch.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthHistory {
    /// Duty, percent.
    pub duty_pct: f64,
    /// The truth's flight (wing beat resolved).
    pub truth: Vec<HistorySample>,
    /// The table model's.
    pub table: Vec<HistorySample>,
}

impl TruthHistory {
    /// Flies the truth of `lab` and `table` at `duty_pct` from the report's launch.
    pub fn fly(lab: &TruthLab, table: &Vehicle, duty_pct: f64) -> Self {
        let o = TruthFlightOptions::default();
        let (truth, table) = time_histories(&lab.truth, table, duty_pct, &o, HISTORY_EVERY_S);
        Self {
            duty_pct,
            truth,
            table,
        }
    }

    /// The rows of its table: sample by sample, the shorter flight's cells empty
    /// after its end.
    pub fn rows(&self) -> Vec<HistoryRow<'_>> {
        (0..self.truth.len().max(self.table.len()))
            .map(|i| HistoryRow {
                truth: self.truth.get(i),
                table: self.table.get(i),
            })
            .collect()
    }
}

/// One line of a resolved-flight table: the i-th sample of each flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryRow<'a> {
    /// The truth's sample, if its flight lasts that long.
    pub truth: Option<&'a HistorySample>,
    /// The table model's.
    pub table: Option<&'a HistorySample>,
}

fn history_cells(s: Option<&HistorySample>) -> [String; 5] {
    let c = |f: fn(&HistorySample) -> f64| cell(s.map(f));
    [
        c(|s| s.t_s),
        c(|s| s.airspeed_mps),
        c(|s| s.pitch_rad.to_degrees()),
        c(|s| s.aoa_rad.to_degrees()),
        c(|s| s.z_m),
    ]
}

impl CsvRow for HistoryRow<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "truth_time_s",
        "truth_airspeed_mps",
        "truth_pitch_deg",
        "truth_aoa_deg",
        "truth_z_m",
        "table_time_s",
        "table_airspeed_mps",
        "table_pitch_deg",
        "table_aoa_deg",
        "table_z_m",
    ];
    fn values(&self) -> Vec<String> {
        let mut v = history_cells(self.truth).to_vec();
        v.extend(history_cells(self.table));
        v
    }
}

/// The truth's still-air flapping thrust at one tunnel duty against the square law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustRow {
    /// Duty, percent.
    pub duty_pct: f64,
    /// Wing-beat frequency, Hz.
    pub frequency_hz: f64,
    /// Wing-beat-averaged thrust in still air, N.
    pub truth_still_air_thrust_n: f64,
    /// The square law in frequency through the first duty's thrust, N.
    pub square_law_thrust_n: f64,
}

impl CsvRow for ThrustRow {
    const COLUMNS: &'static [&'static str] = &[
        "duty_pct",
        "frequency_hz",
        "truth_still_air_thrust_n",
        "square_law_thrust_n",
    ];
    fn values(&self) -> Vec<String> {
        [
            self.duty_pct,
            self.frequency_hz,
            self.truth_still_air_thrust_n,
            self.square_law_thrust_n,
        ]
        .map(|x| cell(Some(x)))
        .to_vec()
    }
}

/// The still-air thrust of `lab`'s truth at the tunnel's flapping duties.
pub fn thrust_rows(lab: &TruthLab) -> Vec<ThrustRow> {
    let t = &lab.truth;
    let duties = &lab.tunnel.flapping_duty_pct;
    let thrust = |d: f64| truth_loads(t, WingDrive::Flapping(d), 0.0, 0.0)[0];
    let Some(&first) = duties.first() else {
        return Vec::new();
    };
    let (ref_f, ref_t) = (t.stroke.frequency_hz(first), thrust(first));
    (duties.iter())
        .map(|&d| {
            let hz = t.stroke.frequency_hz(d);
            ThrustRow {
                duty_pct: d,
                frequency_hz: hz,
                truth_still_air_thrust_n: thrust(d),
                square_law_thrust_n: ref_t * (hz / ref_f).powi(2),
            }
        })
        .collect()
}

/// The chapter's entry of summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct TruthSummary {
    /// What the numbers are made from.
    pub note: &'static str,
    /// The folder of the lab's logs and the builds.
    pub raw_logs: &'static str,
    /// The report-corrected model's speed error per duty.
    pub report_speed_error_mps: Vec<SpeedError>,
    /// The first duty where that error exceeds 0.3 m/s (or the flight failed), percent.
    pub report_first_duty_over_0_3_mps: Option<f64>,
    /// The truth's equivalent pitch damping per duty.
    pub truth_pitch_damping_per_s: Vec<PitchDamping>,
    /// The wings' yaw-rate damping per duty, N mm s/rad.
    pub truth_wing_yaw_damping_nmm_s_per_rad: Vec<YawDamping>,
    /// The table models' pitch damping, 1/s.
    pub table_pitch_damping_per_s: f64,
    /// The least pitch damping for a stable report-model trim, per duty.
    pub report_min_stable_pitch_damping_per_s: Vec<MinStableDamping>,
    /// Exponent of thrust against frequency, the truth's.
    pub thrust_exponent_truth: f64,
    /// The same from the measured flapping table.
    pub thrust_exponent_measured: f64,
    /// Per table model, its largest |speed error|, m/s (null: a flight failed).
    pub max_abs_speed_error_mps: BTreeMap<String, f64>,
    /// Per table model, its largest |angle-of-attack error|, degrees.
    pub max_abs_aoa_error_deg: BTreeMap<String, f64>,
    /// Duties the held-out calibration is fitted on, percent.
    pub held_out_fit_duties_pct: Vec<f64>,
    /// Why the held-out calibration failed, if it did.
    pub held_out_error: Option<String>,
    /// The comparison's table.
    pub comparison_csv: &'static str,
}

/// The report model's speed error at a duty.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SpeedError {
    /// Duty, percent.
    pub duty_pct: f64,
    /// Steady airspeed minus the truth's, m/s (`None`: no steady state).
    pub speed_error_mps: Option<f64>,
}

/// The truth's pitch damping at a duty.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PitchDamping {
    /// Duty, percent.
    pub duty_pct: f64,
    /// Total, 1/s.
    pub total: f64,
    /// The wings' share, 1/s.
    pub wings: f64,
}

/// The wings' yaw damping at a duty.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct YawDamping {
    /// Duty, percent.
    pub duty_pct: f64,
    /// N mm s/rad.
    pub wings: f64,
}

/// The least stabilising pitch damping at a duty.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MinStableDamping {
    /// Duty, percent.
    pub duty_pct: f64,
    /// 1/s (`None`: no trim, or not stable even at 40 1/s).
    pub min_stable_per_s: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_rows::csv_text;

    #[test]
    fn the_square_law_passes_through_the_first_duty_and_thrust_rises_with_frequency() {
        let rows = thrust_rows(&TruthLab::h2bird());
        assert_eq!(
            rows.len(),
            TruthLab::h2bird().tunnel.flapping_duty_pct.len()
        );
        let first = rows[0];
        assert!((first.square_law_thrust_n - first.truth_still_air_thrust_n).abs() < 1e-15);
        for w in rows.windows(2) {
            assert!(w[1].frequency_hz > w[0].frequency_hz);
            assert!(w[1].truth_still_air_thrust_n > w[0].truth_still_air_thrust_n);
        }
        let text = csv_text(&rows).unwrap();
        assert!(text.starts_with(
            "duty_pct,frequency_hz,truth_still_air_thrust_n,square_law_thrust_n\n50,12,"
        ));
    }

    #[test]
    fn a_history_row_leaves_the_shorter_flight_empty() {
        let s = |t_s: f64| HistorySample {
            t_s,
            x_m: 0.0,
            z_m: -0.25,
            airspeed_mps: 1.0 / 3.0,
            aoa_rad: 0.0,
            pitch_rad: std::f64::consts::FRAC_PI_2,
        };
        let h = TruthHistory {
            duty_pct: 85.0,
            truth: vec![s(0.0), s(0.5)],
            table: vec![s(0.0)],
        };
        let text = csv_text(&h.rows()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], HistoryRow::COLUMNS.join(","));
        assert_eq!(
            lines[1],
            "0,0.333333333,90,0,-0.25,0,0.333333333,90,0,-0.25"
        );
        assert_eq!(lines[2], "0.5,0.333333333,90,0,-0.25,,,,,");
    }

    #[test]
    fn the_steady_table_names_four_columns_per_model_and_empties_missing_states() {
        let table = SteadyTable {
            models: vec![
                SteadyModel {
                    name: "report".into(),
                    settles_at_no_duty: false,
                },
                SteadyModel {
                    name: "calibrated, held out".into(),
                    settles_at_no_duty: true,
                },
            ],
            rows: vec![SteadyRow {
                duty_pct: 85.0,
                truth_airspeed_mps: 1.3,
                truth_aoa_deg: 5.0,
                truth_pitch_deg: 10.0,
                truth_pitch_damping_per_s: 20.0,
                truth_wing_pitch_damping_per_s: 15.0,
                interaction_thrust_n: 0.01,
                interaction_lift_n: -0.02,
                interaction_moment_nmm: 0.5,
                models: vec![
                    ModelSteady {
                        airspeed_mps: 1.25,
                        aoa_deg: 6.0,
                        pitch_deg: 11.0,
                        moment_at_truth_nmm: 0.1,
                    },
                    ModelSteady {
                        airspeed_mps: f64::NAN,
                        aoa_deg: f64::NAN,
                        pitch_deg: f64::NAN,
                        moment_at_truth_nmm: -0.3,
                    },
                ],
            }],
        };
        let cols = table.columns();
        assert_eq!(cols.len(), 9 + 2 * 4);
        assert_eq!(cols[9], "report_airspeed_mps");
        assert_eq!(cols[13], "calibrated_held_out_airspeed_mps");
        let text = table.csv_text();
        let line = text.lines().nth(1).unwrap();
        assert_eq!(
            line,
            "85,1.3,5,10,20,15,0.01,-0.02,0.5,1.25,6,11,0.1,,,,-0.3"
        );
    }
}
