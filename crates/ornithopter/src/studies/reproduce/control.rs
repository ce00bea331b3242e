//! The data of `reproduce`'s control chapter: the trim envelope over duty (Figure C.1)
//! with the duties where it claims no equilibrium, the controller comparison (Figures
//! C.2 to C.5) with its summary, and the level trim at 85 % duty. `trim --sweep` and
//! `control compare` write the same envelope and comparison.

use serde::Serialize;

use crate::analysis::envelope::DutyRow;
use crate::analysis::envelope::TrimInFileUnits;
use crate::analysis::trim::solve_trim;
use crate::analysis::trim::TrimPoint;
use crate::control::mpc::SolveStats;
use crate::pipeline::LoadedModel;
use crate::request::RequestError;
use crate::studies::compare::BuiltinOptions;
use crate::studies::compare::CompareError;
use crate::studies::compare::Metrics;
use crate::studies::compare::TaskSettings;
use crate::studies::compare_request::Comparison;
use crate::studies::compare_request::ComparisonRuns;
use crate::studies::reproduce::index::model_label;
use crate::studies::trim_request::TrimEnvelope;
use crate::studies::trim_request::TrimSweepRequest;

/// Duty of the level trim the chapter's summary records, percent.
pub const LEVEL_TRIM_DUTY_PCT: f64 = 85.0;

/// The chapter's data, flown and trimmed on one model.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlChapter {
    /// The trim envelope of the default sweep (0 to 100 % duty, -15 to 10 degrees).
    pub envelope: TrimEnvelope,
    /// The default comparison's settings.
    pub comparison: Comparison,
    /// Its flights: four tasks, PID, LQR and MPC each.
    pub runs: ComparisonRuns,
    /// The trim at [`LEVEL_TRIM_DUTY_PCT`], if the model has one there.
    pub level_trim: Option<TrimPoint>,
}

/// The chapter could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlChapterError {
    /// The sweep's request was refused.
    #[error(transparent)]
    Sweep(#[from] RequestError),
    /// The comparison could not be set up.
    #[error(transparent)]
    Compare(#[from] CompareError),
}

impl ControlChapter {
    /// Sweeps the envelope, flies the default comparison and trims at 85 % duty.
    pub fn run(m: &LoadedModel) -> Result<Self, ControlChapterError> {
        let v = m.vehicle();
        let envelope = TrimSweepRequest::default().check()?.run(&v);
        let comparison = Comparison {
            settings: TaskSettings::default(),
            options: BuiltinOptions::default(),
        };
        let runs = comparison.run(&v)?;
        Ok(Self {
            envelope,
            comparison,
            runs,
            level_trim: solve_trim(&v, LEVEL_TRIM_DUTY_PCT).ok(),
        })
    }

    /// The chapter's part of `summary.json`.
    pub fn summary<'a>(&'a self, m: &LoadedModel) -> ControlSummary<'a> {
        ControlSummary {
            comparison: CompareSummary::new(m, &self.comparison, &self.runs),
            trim_at_85_pct: self.level_trim.as_ref().map(TrimInFileUnits::from),
        }
    }
}

/// The chapter's summary: the comparison's and the level trim in file units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlSummary<'a> {
    /// The comparison, as `control_compare.json` holds it.
    pub comparison: CompareSummary<'a>,
    /// The trim at 85 % duty, `None` where there is none.
    pub trim_at_85_pct: Option<TrimInFileUnits<'a>>,
}

/// A comparison's summary (`control_compare.json`): its settings, the model, and each
/// controller's measures per task. Its JSON objects list their keys in alphabetical
/// order when serialised through a `serde_json::Value`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareSummary<'a> {
    /// The tasks' settings.
    pub settings: &'a TaskSettings,
    /// MPC horizon, steps.
    pub mpc_horizon: usize,
    /// MPC lower duty limit, percent.
    pub mpc_duty_min_pct: f64,
    /// What the solve times are.
    pub note: &'static str,
    /// The model file, as a report names it.
    pub model: String,
    /// The model is the reconstructed data set.
    pub reconstructed: bool,
    /// One per task and controller, tasks in order, PID, LQR, MPC within each.
    pub runs: Vec<RunSummary<'a>>,
}

/// One controller flown through one task, in a comparison's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary<'a> {
    /// The task's machine name.
    pub task: &'static str,
    /// The controller's name.
    pub controller: &'a str,
    /// Why the flight counts as diverged, if it does.
    pub diverged: &'a Option<String>,
    /// Name and unit of the tracked output.
    pub tracked: &'static str,
    /// The flight's measures.
    pub metrics: &'a Option<Metrics>,
    /// The MPC's solve statistics (wall-clock), for the MPC.
    pub mpc_solve_stats: &'a Option<SolveStats>,
}

impl<'a> CompareSummary<'a> {
    /// The summary of `runs`, flown with `c` on `m`.
    pub fn new(m: &LoadedModel, c: &'a Comparison, runs: &'a ComparisonRuns) -> Self {
        let runs = (runs.records().iter())
            .map(|l| RunSummary {
                task: l.scenario.task.name(),
                controller: &l.run.controller,
                diverged: &l.run.diverged,
                tracked: l.scenario.tracked_label(),
                metrics: &l.run.metrics,
                mpc_solve_stats: &l.run.solve_stats,
            })
            .collect();
        Self {
            settings: &c.settings,
            mpc_horizon: c.options.mpc_horizon,
            mpc_duty_min_pct: c.options.mpc_duty_min_pct,
            note: "MPC solve times are wall-clock times of this run (debug or release build as invoked)",
            model: model_label(m),
            reconstructed: m.reconstructed,
            runs,
        }
    }
}

/// Duty intervals `(from, to)`, percent, of consecutive rows without an equilibrium,
/// each row covering half the way to its neighbours, clamped to 0 to 100 %: where a
/// figure of the envelope shades that no equilibrium is claimed.
pub fn no_equilibrium_bands(rows: &[DutyRow]) -> Vec<(f64, f64)> {
    let half = |i: usize, j: usize| 0.5 * (rows[i].duty_pct + rows[j].duty_pct);
    let mut bands: Vec<(f64, f64)> = Vec::new();
    let mut open: Option<f64> = None;
    for i in 0..rows.len() {
        let lo = if i == 0 {
            rows[0].duty_pct
        } else {
            half(i - 1, i)
        };
        let hi = if i + 1 == rows.len() {
            rows[i].duty_pct
        } else {
            half(i, i + 1)
        };
        match (rows[i].primary().is_none(), open) {
            (true, None) => open = Some(lo),
            (false, Some(start)) => {
                bands.push((start.max(0.0), lo.min(100.0)));
                open = None;
            }
            _ => {}
        }
        if i + 1 == rows.len() {
            if let Some(start) = open.take() {
                bands.push((start.max(0.0), hi.min(100.0)));
            }
        }
    }
    bands
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::envelope::duty_envelope;

    fn model() -> LoadedModel {
        crate::pipeline::load_model(std::path::Path::new(crate::formats::io::BUNDLED_MODEL))
            .unwrap()
    }

    #[test]
    fn duties_without_an_equilibrium_become_bands() {
        let m = model();
        let duties = TrimSweepRequest::default().check().unwrap().duties_pct;
        let mut rows = duty_envelope(&m.vehicle(), &duties);
        // The bundled tables start at 50 %: one band from 0 to half-way to 50 %.
        assert_eq!(no_equilibrium_bands(&rows), [(0.0, 48.75)]);
        // A gap inside the sweep and one at its end get bands of their own, reaching
        // half-way to their neighbours and no further than the sweep.
        let gap = duties.iter().position(|&d| d == 70.0).unwrap();
        rows[gap].equilibria.clear();
        rows.last_mut().unwrap().equilibria.clear();
        assert_eq!(
            no_equilibrium_bands(&rows),
            [(0.0, 48.75), (68.75, 71.25), (98.75, 100.0)]
        );
        assert!(no_equilibrium_bands(&rows[20..22]).is_empty());
    }

    #[test]
    fn the_chapter_sweeps_flies_twelve_runs_and_trims_level() {
        let m = model();
        let c = ControlChapter::run(&m).unwrap();
        // 0 to 100 % in 2.5 % steps; equilibria from the grid's 50 % up.
        assert_eq!(c.envelope.by_duty.len(), 41);
        assert_eq!(c.envelope.duties_trimmed(), 21);
        assert_eq!(c.envelope.by_flight_path.len(), 26);
        assert_eq!(c.runs.tasks.len(), 4);
        let s = c.summary(&m);
        assert_eq!(s.comparison.runs.len(), 12);
        assert_eq!(s.comparison.model, "bundled data/h2bird/model.toml");
        let names: Vec<&str> = s.comparison.runs[..3]
            .iter()
            .map(|r| r.controller)
            .collect();
        assert_eq!(names, ["PID", "LQR", "MPC"]);
        // The level trim: at 85 % the report's flight is steady near 1 m/s.
        let t = s.trim_at_85_pct.unwrap();
        assert_eq!(t.duty_pct, LEVEL_TRIM_DUTY_PCT);
        assert!(
            t.airspeed_mps > 0.5 && t.airspeed_mps < 2.0,
            "{}",
            t.airspeed_mps
        );
        assert!(t.residual < 1e-6, "{}", t.residual);
    }
}
