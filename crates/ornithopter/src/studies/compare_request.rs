//! The controller comparison as a user asks for it (`ornithopter control compare`):
//! [`CompareRequest::check`] refuses a value before any flight, naming its field, the
//! value and the limit; [`Comparison::run`] flies PID, LQR and MPC through the four
//! tasks of [`crate::studies::compare`]. The rows of its tables, the measures and the
//! time histories, name their columns ([`CompareRecord`], [`HistoryRecord`]).

use crate::formats::csv_rows::CsvRow;
use crate::limits::human_bytes;
use crate::limits::human_count;
use crate::limits::SimBudget;
use crate::limits::MAX_MPC_HORIZON;
use crate::limits::MAX_POSITION_M;
use crate::limits::MAX_RECORDED_ROWS;
use crate::limits::MAX_SIM_STEPS;
use crate::limits::SAMPLE_BYTES;
use crate::models::Vehicle;
use crate::sim::request3d::positive;
use crate::sim::request3d::within;
use crate::sim::request3d::RequestError;
use crate::sim::Sample;
use crate::sim::SimConfig;
use crate::studies::compare::run_builtin;
use crate::studies::compare::scenarios;
use crate::studies::compare::Builtin;
use crate::studies::compare::BuiltinOptions;
use crate::studies::compare::CompareError;
use crate::studies::compare::Metrics;
use crate::studies::compare::Scenario;
use crate::studies::compare::TaskRun;
use crate::studies::compare::TaskSettings;

/// The comparison as a user asks for it (`ornithopter control compare`): the rate of
/// the controllers, the MPC's horizon, the duty rate limit, and the tasks' flight time,
/// steps and kick. Defaults are [`TaskSettings`]'s and [`BuiltinOptions`]'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareRequest {
    /// Rate of all three controllers, Hz, above 0 and at most 1000.
    pub rate_hz: f64,
    /// MPC horizon, steps, 1 to [`MAX_MPC_HORIZON`].
    pub horizon: usize,
    /// Duty rate limit (enforced by the MPC, counted for all), %/s.
    pub rate_limit_pct_per_s: f64,
    /// Flight time of each task, s.
    pub duration_s: f64,
    /// Altitude step, m.
    pub altitude_step_m: f64,
    /// Target airspeed of the speed step, m/s, at most the divergence bound.
    pub target_airspeed_mps: f64,
    /// Pitch-rate kick of the disturbance task, degrees/s, within the divergence bound.
    pub pitch_kick_dps: f64,
}

impl Default for CompareRequest {
    fn default() -> Self {
        let t = TaskSettings::default();
        Self {
            rate_hz: 1.0 / t.control_period_s,
            horizon: BuiltinOptions::default().mpc_horizon,
            rate_limit_pct_per_s: t.rate_limit_pct_per_s,
            duration_s: t.duration_s,
            altitude_step_m: t.altitude_step_m,
            target_airspeed_mps: t.target_airspeed_mps,
            pitch_kick_dps: t.pitch_kick_radps.to_degrees(),
        }
    }
}

/// A checked comparison, ready to fly.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The tasks' settings.
    pub settings: TaskSettings,
    /// The built-in controllers' tuning.
    pub options: BuiltinOptions,
}

/// Flights of the comparison held together: four tasks, three controllers.
const COMPARE_FLIGHTS: f64 = 12.0;

impl CompareRequest {
    /// Checks every value on its own, then the flights' steps and recorded rows (each
    /// flight at the 1 ms step, recorded every 10 ms, all twelve held together) against
    /// the limits.
    pub fn check(&self) -> Result<Comparison, RequestError> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 1000.0) {
            return Err(RequestError::new(
                "rate_hz",
                format!("must be in (0, 1000], got {}", self.rate_hz),
            ));
        }
        if !(1..=MAX_MPC_HORIZON).contains(&self.horizon) {
            return Err(RequestError::new(
                "horizon",
                format!("must be 1 to {MAX_MPC_HORIZON} steps, got {}", self.horizon),
            ));
        }
        positive("duration_s", self.duration_s)?;
        positive("rate_limit_pct_per_s", self.rate_limit_pct_per_s)?;
        within(
            "altitude_step_m",
            self.altitude_step_m,
            -MAX_POSITION_M,
            MAX_POSITION_M,
            "m",
        )?;
        let bounds = SimConfig::default();
        let v_max = bounds.max_airspeed_mps;
        let v = self.target_airspeed_mps;
        if !(v.is_finite() && v > 0.0 && v <= v_max) {
            return Err(RequestError::new(
                "target_airspeed_mps",
                format!("must be above 0 and at most the divergence bound of {v_max} m/s, got {v}"),
            ));
        }
        let q_max = bounds.max_pitch_rate_radps.to_degrees();
        within(
            "pitch_kick_dps",
            self.pitch_kick_dps,
            -q_max,
            q_max,
            "degrees/s (the divergence bound)",
        )?;
        let b = SimBudget::of(self.duration_s, 1e-3, 0.01);
        let rows = COMPARE_FLIGHTS * b.rows;
        if b.steps > MAX_SIM_STEPS as f64 || rows > MAX_RECORDED_ROWS as f64 {
            return Err(RequestError::new(
                "duration_s",
                format!(
                    "{} is {} steps per flight at the 1 ms step and {} recorded rows over the 12 flights (about {}); the limits are {} steps per flight and {} rows (docs/limits.md): shorten the flights",
                    self.duration_s,
                    human_count(b.steps),
                    human_count(rows),
                    human_bytes(rows * SAMPLE_BYTES as f64),
                    human_count(MAX_SIM_STEPS as f64),
                    human_count(MAX_RECORDED_ROWS as f64),
                ),
            ));
        }
        Ok(Comparison {
            settings: TaskSettings {
                altitude_step_m: self.altitude_step_m,
                target_airspeed_mps: self.target_airspeed_mps,
                pitch_kick_radps: self.pitch_kick_dps.to_radians(),
                duration_s: self.duration_s,
                control_period_s: 1.0 / self.rate_hz,
                rate_limit_pct_per_s: self.rate_limit_pct_per_s,
            },
            options: BuiltinOptions {
                mpc_horizon: self.horizon,
                ..BuiltinOptions::default()
            },
        })
    }
}

/// Every task of a comparison with the runs of its controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonRuns {
    /// Each task's scenario and its runs, PID, LQR, MPC.
    pub tasks: Vec<(Scenario, Vec<TaskRun>)>,
}

impl Comparison {
    /// Flies PID, LQR and MPC through the four tasks.
    pub fn run(&self, v: &Vehicle) -> Result<ComparisonRuns, CompareError> {
        let mut tasks = Vec::new();
        for sc in scenarios(v, &self.settings)? {
            let runs = (Builtin::ALL.iter())
                .map(|&k| run_builtin(v, &sc, k, &self.options))
                .collect::<Result<Vec<_>, _>>()?;
            tasks.push((sc, runs));
        }
        Ok(ComparisonRuns { tasks })
    }
}

impl ComparisonRuns {
    /// The lines of the table of measures, one per task and controller.
    pub fn records(&self) -> Vec<CompareRecord<'_>> {
        (self.tasks.iter())
            .flat_map(|(scenario, runs)| {
                runs.iter().map(move |run| CompareRecord { scenario, run })
            })
            .collect()
    }
}

/// One line of the table of measures (`control_compare.csv`): a controller flown
/// through a task. The errors are in the tracked output's unit, metres for an altitude
/// task and m/s for an airspeed task; each has a column per unit, and a line fills the
/// one of its task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareRecord<'a> {
    /// The task.
    pub scenario: &'a Scenario,
    /// The controller's run.
    pub run: &'a TaskRun,
}

/// A measure with six decimals, empty where there is none.
fn opt6(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:.6}"))
}

impl CsvRow for CompareRecord<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "task",
        "controller",
        "diverged",
        "tracked",
        "rise_time_s",
        "overshoot_pct",
        "peak_error_m",
        "peak_error_mps",
        "settling_time_s",
        "settle_band_m",
        "settle_band_mps",
        "final_error_m",
        "final_error_mps",
        "effort_rms_pct",
        "duty_travel_pct",
        "saturated_steps",
        "rate_violations",
        "below_grid_steps",
        "constraint_violations",
        "out_of_grid_lookups",
        "mpc_solves",
        "mpc_mean_solve_ms",
        "mpc_max_solve_ms",
        "mpc_mean_iterations",
    ];

    fn values(&self) -> Vec<String> {
        let (sc, r) = (self.scenario, self.run);
        let mm = r.metrics;
        let st = r.solve_stats;
        let in_m = sc.tracked_label() == "z_m";
        let by_unit = |v: Option<f64>| {
            if in_m {
                [opt6(v), String::new()]
            } else {
                [String::new(), opt6(v)]
            }
        };
        let count = |f: fn(&Metrics) -> u64| mm.map_or(String::new(), |m| f(&m).to_string());
        let mut v = vec![
            sc.task.name().to_string(),
            r.controller.clone(),
            r.diverged.clone().unwrap_or_default(),
            sc.tracked_label().to_string(),
            opt6(mm.and_then(|m| m.rise_time_s)),
            opt6(mm.and_then(|m| m.overshoot_pct)),
        ];
        v.extend(by_unit(mm.map(|m| m.peak_error)));
        v.push(opt6(mm.and_then(|m| m.settling_time_s)));
        v.extend(by_unit(mm.map(|m| m.settle_band)));
        v.extend(by_unit(mm.map(|m| m.final_error)));
        v.extend([
            opt6(mm.map(|m| m.effort_rms_pct)),
            opt6(mm.map(|m| m.duty_travel_pct)),
            count(|m| m.saturated_steps),
            count(|m| m.rate_violations),
            count(|m| m.below_grid_steps),
            count(|m| m.constraint_violations),
            count(|m| m.out_of_grid_lookups),
            st.map_or(String::new(), |s| s.solves.to_string()),
            opt6(st.map(|s| s.mean_s * 1e3)),
            opt6(st.map(|s| s.max_s * 1e3)),
            opt6(st.map(|s| s.mean_iterations)),
        ]);
        v
    }
}

/// One line of a task's time history (`control_{task}.csv`): a sample of one
/// controller's flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryRecord<'a> {
    /// The controller's name.
    pub controller: &'a str,
    /// The sample.
    pub sample: &'a Sample,
}

impl TaskRun {
    /// This run's lines of its task's time history.
    pub fn history(&self) -> impl Iterator<Item = HistoryRecord<'_>> {
        (self.samples.iter()).map(|sample| HistoryRecord {
            controller: &self.controller,
            sample,
        })
    }
}

impl CsvRow for HistoryRecord<'_> {
    const COLUMNS: &'static [&'static str] = &[
        "controller",
        "t_s",
        "x_m",
        "z_m",
        "airspeed_mps",
        "aoa_deg",
        "pitch_deg",
        "q_dps",
        "duty_pct",
    ];

    fn values(&self) -> Vec<String> {
        let (p, s) = (self.sample, self.sample.state);
        vec![
            self.controller.to_string(),
            format!("{:.3}", p.t_s),
            format!("{:.5}", s.x_m),
            format!("{:.5}", s.z_m),
            format!("{:.5}", s.airspeed_mps()),
            format!("{:.4}", s.aoa_rad().to_degrees()),
            format!("{:.4}", s.theta_rad.to_degrees()),
            format!("{:.4}", s.q_radps.to_degrees()),
            format!("{:.4}", p.duty_pct),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(r: CompareRequest) -> RequestError {
        r.check().unwrap_err()
    }

    #[test]
    fn the_default_request_is_the_default_comparison() {
        let c = CompareRequest::default().check().unwrap();
        assert_eq!(c.settings, TaskSettings::default());
        assert_eq!(c.options, BuiltinOptions::default());
    }

    #[test]
    fn a_refused_value_names_its_field_and_limit() {
        let d = CompareRequest::default();
        let e = refused(CompareRequest {
            rate_hz: 2000.0,
            ..d
        });
        assert_eq!(e.field, "rate_hz");
        assert_eq!(e.message, "must be in (0, 1000], got 2000");
        let e = refused(CompareRequest { horizon: 0, ..d });
        assert_eq!(e.field, "horizon");
        assert!(
            e.message.contains(&format!("1 to {MAX_MPC_HORIZON} steps")),
            "{e}"
        );
        let e = refused(CompareRequest {
            target_airspeed_mps: -1.0,
            ..d
        });
        assert_eq!(e.field, "target_airspeed_mps");
        assert!(e.message.contains("divergence bound"), "{e}");
        let e = refused(CompareRequest {
            pitch_kick_dps: 1e6,
            ..d
        });
        assert_eq!(e.field, "pitch_kick_dps");
        assert!(e.message.starts_with("must be between -"), "{e}");
        let e = refused(CompareRequest {
            duration_s: 1e7,
            ..d
        });
        assert_eq!(e.field, "duration_s");
        assert!(e.message.contains("the limits are"), "{e}");
        let e = refused(CompareRequest {
            altitude_step_m: f64::NAN,
            ..d
        });
        assert_eq!(e.field, "altitude_step_m");
    }

    #[test]
    fn a_line_of_the_table_fills_the_unit_of_its_task() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&path).unwrap();
        let v = Vehicle {
            body: m.body,
            aero: m.aero,
        };
        let sc = scenarios(&v, &TaskSettings::default()).unwrap();
        let speed = sc.iter().find(|s| s.tracked_label() != "z_m").unwrap();
        let run = TaskRun {
            task: speed.task,
            controller: "PID".into(),
            samples: Vec::new(),
            diverged: Some("left, the envelope".into()),
            metrics: None,
            solve_stats: None,
        };
        let line = crate::formats::csv_rows::csv_text(&[CompareRecord {
            scenario: speed,
            run: &run,
        }])
        .unwrap();
        let record = line.lines().nth(1).unwrap();
        assert!(
            record.starts_with("speed_step,PID,\"left, the envelope\","),
            "{record}"
        );
        assert_eq!(
            record.matches(',').count(),
            // the separators and the comma inside the quoted reason
            CompareRecord::COLUMNS.len(),
            "{record}"
        );
    }
}
