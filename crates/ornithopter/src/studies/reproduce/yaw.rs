//! The data of `reproduce`'s yaw chapter (report Section 1.2 and Chapter 4): the fit of
//! the bundled step log (Figure 4.1), the two simulated hand-launch protocols (Figures
//! 4.2 and 4.3), the backward reachable set (Figure 4.4) and the Monte Carlo success map
//! (Figure 4.5), with the numbers of `summary.json`; and the scene and the map grid the
//! yaw figures draw (shared with `yaw simulate`, `yaw reachable`, `yaw montecarlo`).

use std::fmt::Write as _;

use rand::SeedableRng;

use crate::analysis::sysid::HeadingLog;
use crate::analysis::sysid::Output;
use crate::analysis::sysid::SysIdError;
use crate::analysis::sysid::SysIdOptions;
use crate::analysis::sysid::SysIdOutcome;
use crate::analysis::sysid::SysIdRequest;
use crate::formats::csv_rows::csv_text;
use crate::formats::step_log::parse_heading_log;
use crate::formats::step_log::StepLogError;
use crate::lab::yaw_reconstruction::BUNDLED_YAW_STEP_LOG_CSV;
use crate::studies::reachability::ReachCell;
use crate::studies::window::protocol_starts::edge_protocol_starts;
use crate::studies::window::rows::ProtocolPathRow;
use crate::studies::window::rows::ProtocolRow;
use crate::studies::window::scenario::ScenarioParamError;
use crate::studies::window::scenario::WindowScenario;
use crate::studies::window::trials::protocol_trials;
use crate::studies::window::trials::success_rate;
use crate::studies::window::trials::without_index;
use crate::studies::window::trials::Select;
use crate::studies::window::yaw_plane::CellResult;
use crate::studies::window::yaw_plane::ProtocolTrial2d;
use crate::studies::window::yaw_plane::SuccessMapOptions;
use crate::studies::window::yaw_plane::TrajectoryPoint;
use crate::studies::window::yaw_plane::WindowSim;
use crate::studies::window::yaw_request::YawMontecarloRequest;
use crate::studies::window::yaw_request::YawReachableRequest;
use crate::studies::window::yaw_request::YawRequestError;

/// Seed of the front protocol's launch noise (Figure 4.2).
pub const FRONT_PROTOCOL_SEED: u64 = 42;
/// Seed of the edge protocol's launch noise (Figure 4.3).
pub const EDGE_PROTOCOL_SEED: u64 = 43;
/// Where the front protocol launches, `(x, y)` m: 0.8 m in front of the camera.
pub const FRONT_LAUNCH_M: (f64, f64) = (0.0, 0.8);
/// Launches of the front protocol.
pub const FRONT_LAUNCHES: usize = 20;
/// Radius of the front protocol's launch region as Figure 4.5 marks it, m.
pub const FRONT_REGION_RADIUS_M: f64 = 0.15;
/// A protocol's path CSV keeps every this many inner-loop samples.
const PATH_CSV_EVERY: usize = 10;

/// Why the chapter could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum YawChapterError {
    /// The bundled step log.
    #[error(transparent)]
    Log(#[from] StepLogError),
    /// Its identification.
    #[error(transparent)]
    SysId(#[from] SysIdError),
    /// The default scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioParamError),
    /// A study's request.
    #[error(transparent)]
    Request(#[from] YawRequestError),
    /// The Monte Carlo map's worker pool.
    #[error(transparent)]
    Threads(#[from] rayon::ThreadPoolBuildError),
}

/// The bundled, reconstructed step log.
pub fn bundled_log() -> Result<HeadingLog, StepLogError> {
    parse_heading_log(BUNDLED_YAW_STEP_LOG_CSV, "bundled yaw_step_response.csv")
}

/// The CSV of a fit's curves: time, input, measured and fitted output, each column
/// named with its unit (which depend on the fit's input and output), six decimals.
pub fn fit_curves_csv(out: &SysIdOutcome) -> String {
    let (f, c) = (&out.fit, &out.series);
    let (measured, fitted) = match f.output {
        Output::Heading => ("measured_heading_rad", "fitted_heading_rad"),
        Output::HeadingRate => ("measured_rate_radps", "fitted_rate_radps"),
    };
    let mut csv = format!("time_s,{},{measured},{fitted}\n", f.input.si_column());
    for i in 0..c.time_s.len() {
        let _ = writeln!(
            csv,
            "{:.6},{:.6},{:.6},{:.6}",
            c.time_s[i], c.input[i], c.measured[i], c.fitted[i]
        );
    }
    csv
}

/// The lines of the scene under every yaw figure, `(x, y)` m in the scenario frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneLines {
    /// The camera's field of view: its left edge from where it meets the window plane
    /// or a side wall to the camera, then the right edge out again.
    pub fov_m: Vec<(f64, f64)>,
    /// The window opening, along its plane.
    pub window_m: Vec<(f64, f64)>,
    /// The room's walls up to the window plane, closed.
    pub walls_m: Vec<(f64, f64)>,
}

impl SceneLines {
    /// The scene of `sim`.
    pub fn of(sim: &WindowSim) -> Self {
        let (sc, c) = (&sim.scenario, &sim.camera);
        let plane = sc.window.plane_y_m;
        let mut fov_m = Vec::new();
        for side in [-1.0, 1.0] {
            let a = c.heading_rad + side * 0.5 * c.hfov_rad;
            let (sa, ca) = a.sin_cos();
            // Run the edge to the window plane or the side wall, whichever comes first.
            let mut range = if ca > 1e-9 {
                (plane - c.y_m) / ca
            } else {
                10.0
            };
            if sa.abs() > 1e-9 {
                let wall = if sa > 0.0 {
                    sc.room.x_max_m
                } else {
                    sc.room.x_min_m
                };
                range = range.min((wall - c.x_m) / sa);
            }
            fov_m.push((c.x_m + range * sa, c.y_m + range * ca));
            if side < 0.0 {
                fov_m.push((c.x_m, c.y_m));
            }
        }
        let (hw, r) = (0.5 * sc.window.width_m, &sc.room);
        Self {
            fov_m,
            window_m: vec![
                (sc.window.center_x_m - hw, plane),
                (sc.window.center_x_m + hw, plane),
            ],
            walls_m: vec![
                (r.x_min_m, plane),
                (r.x_min_m, r.y_min_m),
                (r.x_max_m, r.y_min_m),
                (r.x_max_m, plane),
                (r.x_min_m, plane),
            ],
        }
    }
}

/// A success map's probabilities on its grid, for a heat map: `p[j][i]` is the cell at
/// `(xs_m[i], ys_m[j])`, NaN where the map has no cell.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbabilityGrid {
    /// Cell centres in x, m, ascending.
    pub xs_m: Vec<f64>,
    /// Cell centres in y, m, ascending.
    pub ys_m: Vec<f64>,
    /// P(success) per cell, rows by y.
    pub p: Vec<Vec<f64>>,
}

impl ProbabilityGrid {
    /// The grid spanned by `cells` at spacing `grid_m`.
    pub fn of(cells: &[CellResult], grid_m: f64) -> Self {
        let ix = |v: f64| (v / grid_m).round() as i64;
        let span = |f: fn(&CellResult) -> f64| {
            cells.iter().fold((i64::MAX, i64::MIN), |(a, b), c| {
                (a.min(ix(f(c))), b.max(ix(f(c))))
            })
        };
        let ((i0, i1), (j0, j1)) = (span(|c| c.x_m), span(|c| c.y_m));
        let xs_m: Vec<f64> = (i0..=i1).map(|i| i as f64 * grid_m).collect();
        let ys_m: Vec<f64> = (j0..=j1).map(|j| j as f64 * grid_m).collect();
        let mut p = vec![vec![f64::NAN; xs_m.len()]; ys_m.len()];
        for c in cells {
            p[(ix(c.y_m) - j0) as usize][(ix(c.x_m) - i0) as usize] = c.probability;
        }
        Self { xs_m, ys_m, p }
    }
}

/// The outline of the front protocol's launch region as Figure 4.5 marks it: a circle of
/// [`FRONT_REGION_RADIUS_M`] around [`FRONT_LAUNCH_M`], closed, `(x, y)` m.
pub fn front_region_outline_m() -> Vec<(f64, f64)> {
    let ((x0, y0), r) = (FRONT_LAUNCH_M, FRONT_REGION_RADIUS_M);
    (0..=48)
        .map(|k| {
            let a = k as f64 / 48.0 * std::f64::consts::TAU;
            (x0 + r * a.cos(), y0 + r * a.sin())
        })
        .collect()
}

/// Figure 4.4's regions of a reachable cell, in the order the figure draws them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReachRegion {
    /// A turn of the minimum radius reaches the window and the closed loop gets through.
    Feasible,
    /// No turn of the minimum radius reaches the window (nor does the closed loop).
    GeometricInfeasible,
    /// Geometrically feasible, but the noise-free closed loop fails.
    SimulationInfeasible,
}

impl ReachRegion {
    /// Every region, in drawing order.
    pub const ALL: [ReachRegion; 3] = [
        ReachRegion::Feasible,
        ReachRegion::GeometricInfeasible,
        ReachRegion::SimulationInfeasible,
    ];

    /// The region of `c`; a cell without a feasible turn is geometrically infeasible
    /// whatever its closed loop did.
    pub fn of(c: &ReachCell) -> Self {
        match (c.geometric_feasible, c.closed_loop_success) {
            (true, true) => Self::Feasible,
            (false, _) => Self::GeometricInfeasible,
            (true, false) => Self::SimulationInfeasible,
        }
    }

    /// The positions `(x, y)` m of the cells in this region.
    pub fn points(self, cells: &[ReachCell]) -> Vec<(f64, f64)> {
        cells
            .iter()
            .filter(|c| Self::of(c) == self)
            .map(|c| (c.x_m, c.y_m))
            .collect()
    }
}

/// The counts of a reachable set that `yaw reachable` prints and the chapter reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct ReachCounts {
    /// Cells.
    pub cells: usize,
    /// Cells a turn of the minimum radius can reach the window from.
    pub geometric_feasible: usize,
    /// Cells whose noise-free closed loop flies through the window.
    pub closed_loop_success: usize,
    /// Cells no turn of the minimum radius reaches the window from.
    pub geometric_infeasible: usize,
    /// Geometrically feasible cells whose closed loop fails all the same.
    pub closed_loop_infeasible_only: usize,
}

impl ReachCounts {
    /// The counts of `cells`.
    pub fn of(cells: &[ReachCell]) -> Self {
        let n = |f: &dyn Fn(&ReachCell) -> bool| cells.iter().filter(|c| f(c)).count();
        Self {
            cells: cells.len(),
            geometric_feasible: n(&|c| c.geometric_feasible),
            closed_loop_success: n(&|c| c.closed_loop_success),
            geometric_infeasible: n(&|c| !c.geometric_feasible),
            closed_loop_infeasible_only: n(&|c| c.geometric_feasible && !c.closed_loop_success),
        }
    }
}

/// One simulated hand-launch protocol: its launches, their recorded paths and the
/// fraction that succeeded.
#[derive(Debug, Clone)]
pub struct ProtocolFlights {
    /// The launches flown, with their outcomes, in order.
    pub trials: Vec<ProtocolTrial2d>,
    /// Every inner-loop sample of each launch's path, as `trials`.
    pub paths: Vec<Vec<TrajectoryPoint>>,
    /// Fraction of the launches that succeeded, 0 to 1.
    pub success_rate: f64,
}

impl ProtocolFlights {
    /// Flies a launch from each of `starts` with the scenario's launch noise drawn from
    /// `seed`, then each again on its own noise to record its path.
    pub fn fly(sim: &WindowSim, starts: &[(f64, f64)], seed: u64) -> Self {
        let trials = without_index(protocol_trials(sim, starts, seed, Select::All));
        let paths = trials
            .iter()
            .map(|t| {
                let mut rec = Vec::new();
                let mut rng = rand_pcg::Pcg64::seed_from_u64(t.noise_seed);
                sim.fly(&t.launch, Some(&mut rng), Some(&mut rec));
                rec
            })
            .collect();
        Self {
            success_rate: success_rate(&trials),
            trials,
            paths,
        }
    }

    /// The launches' CSV, one [`ProtocolRow`] per launch.
    pub fn launches_csv(&self) -> Result<String, csv::Error> {
        let rows: Vec<ProtocolRow> = (0..)
            .zip(&self.trials)
            .map(|(trial, flown)| ProtocolRow { trial, flown })
            .collect();
        csv_text(&rows)
    }

    /// The paths' CSV, every tenth sample of each launch as a [`ProtocolPathRow`].
    pub fn paths_csv(&self) -> Result<String, csv::Error> {
        let rows: Vec<ProtocolPathRow> = (0..)
            .zip(&self.paths)
            .flat_map(|(trial, path)| {
                path.iter()
                    .step_by(PATH_CSV_EVERY)
                    .map(move |&point| ProtocolPathRow { trial, point })
            })
            .collect();
        csv_text(&rows)
    }
}

/// The chapter's data, every figure's.
#[derive(Debug, Clone)]
pub struct YawChapter {
    /// The simulation of the report's scenario, the one every study flies.
    pub sim: WindowSim,
    /// Figure 4.1: the heading model fitted to the bundled step log.
    pub fit: SysIdOutcome,
    /// Figure 4.2: 20 launches 0.8 m in front of the camera.
    pub front: ProtocolFlights,
    /// Figure 4.3: launches along the edges of the view.
    pub edge: ProtocolFlights,
    /// Figure 4.4: the grid spacing of the reachable set, m.
    pub reachable_grid_m: f64,
    /// Figure 4.4: the reachable set's cells, in grid order.
    pub reachable: Vec<ReachCell>,
    /// Figure 4.5: the Monte Carlo map's grid, trials and seed.
    pub montecarlo_options: SuccessMapOptions,
    /// Figure 4.5: the map's cells, in grid order.
    pub montecarlo: Vec<CellResult>,
}

impl YawChapter {
    /// Computes the chapter on the report's scenario and the studies' defaults.
    /// `progress` gets the grid studies' work as `(study, done, of)`: the reachable set
    /// (`reachable`, cells) before the map (`monte carlo`, flights).
    pub fn run(progress: &(dyn Fn(&str, u64, u64) + Sync)) -> Result<Self, YawChapterError> {
        let fit = SysIdRequest {
            log: bundled_log()?,
            options: SysIdOptions::default(),
        }
        .run()?;
        let sim = WindowSim::new(&WindowScenario::default())?;
        let front =
            ProtocolFlights::fly(&sim, &[FRONT_LAUNCH_M; FRONT_LAUNCHES], FRONT_PROTOCOL_SEED);
        let edge = ProtocolFlights::fly(&sim, &edge_protocol_starts(&sim), EDGE_PROTOCOL_SEED);
        let reach = YawReachableRequest::default().check()?;
        let work = reach.work();
        let reachable = reach.run(&|d| progress("reachable", d, work));
        let reachable = reachable.into_iter().map(|(_, c)| c).collect();
        let map = YawMontecarloRequest::default().check()?;
        let work = map.work();
        let montecarlo = without_index(map.run(&|d| progress("monte carlo", d, work))?);
        Ok(Self {
            sim,
            fit,
            front,
            edge,
            reachable_grid_m: reach.grid_m,
            reachable,
            montecarlo_options: map.options,
            montecarlo,
        })
    }

    /// P(success) of the map's cell at the front protocol's launch point, if the grid
    /// has one there.
    pub fn p_front(&self) -> Option<f64> {
        let (x, y) = FRONT_LAUNCH_M;
        self.montecarlo
            .iter()
            .find(|c| (c.x_m - x).abs() < 1e-9 && (c.y_m - y).abs() < 1e-9)
            .map(|c| c.probability)
    }

    /// The chapter's numbers for `summary.json`.
    pub fn summary(&self) -> YawSummary {
        let f = &self.fit.fit;
        let reach = ReachCounts::of(&self.reachable);
        let o = &self.montecarlo_options;
        YawSummary {
            sysid: SysIdSummary {
                k: f.k,
                k_std: f.k_std,
                r_s: f.r_s,
                r_s_std: f.r_s_std,
                rise_time_s: f.rise_time_s,
                min_turn_radius_m: f.min_turn_radius_m.unwrap_or(f64::NAN),
                r_squared: f.r_squared,
                rms_residual_fraction: f.rms_residual_fraction,
                report: REPORT_SYSID,
            },
            protocol_success: ProtocolSummary {
                front_0p8m: self.front.success_rate,
                front_report: REPORT_FRONT_SUCCESS,
                view_edges: self.edge.success_rate,
                view_edges_report: REPORT_EDGE_SUCCESS,
            },
            reachable: ReachableSummary {
                grid_m: self.reachable_grid_m,
                cells: reach.cells,
                geometric_infeasible: reach.geometric_infeasible,
                closed_loop_infeasible_only: reach.closed_loop_infeasible_only,
            },
            montecarlo: MontecarloSummary {
                grid_m: o.grid_m,
                trials_per_cell: o.trials,
                seed: o.seed,
                cells: self.montecarlo.len(),
                p_success_0p8m_front: self.p_front(),
            },
        }
    }
}

/// The report's identified heading model (Section 1.2).
pub const REPORT_SYSID: ReportSysId = ReportSysId {
    k: 0.95,
    r_s: 0.62,
    rise_time_s: 1.4,
    min_turn_radius_m: 1.07,
};
/// Fraction of the report's front launches that succeeded.
pub const REPORT_FRONT_SUCCESS: f64 = 0.8;
/// Fraction of the report's launches along the view's edges that succeeded.
pub const REPORT_EDGE_SUCCESS: f64 = 0.5;

/// The chapter's `summary.json` object.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct YawSummary {
    /// Figure 4.1's fit.
    pub sysid: SysIdSummary,
    /// Figures 4.2 and 4.3's success rates.
    pub protocol_success: ProtocolSummary,
    /// Figure 4.4's counts.
    pub reachable: ReachableSummary,
    /// Figure 4.5's map.
    pub montecarlo: MontecarloSummary,
}

/// The fitted heading model K/(1+Rs) and the report's.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SysIdSummary {
    /// Gain K (rad per rad, or per unit of command).
    pub k: f64,
    /// Its standard error.
    pub k_std: f64,
    /// Time constant R, s.
    pub r_s: f64,
    /// Its standard error, s.
    pub r_s_std: f64,
    /// 10-90 % rise time, s.
    pub rise_time_s: f64,
    /// Minimum turning radius at the fit's speed, m (NaN: none).
    pub min_turn_radius_m: f64,
    /// Coefficient of determination.
    pub r_squared: f64,
    /// RMS residual as a fraction of the step.
    pub rms_residual_fraction: f64,
    /// The report's values.
    pub report: ReportSysId,
}

/// The report's identified heading model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReportSysId {
    /// Gain K.
    pub k: f64,
    /// Time constant R, s.
    pub r_s: f64,
    /// Rise time, s.
    pub rise_time_s: f64,
    /// Minimum turning radius, m.
    pub min_turn_radius_m: f64,
}

/// The protocols' success rates, simulated and the report's, 0 to 1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ProtocolSummary {
    /// Launches 0.8 m in front of the camera.
    pub front_0p8m: f64,
    /// The report's.
    pub front_report: f64,
    /// Launches along the view's edges.
    pub view_edges: f64,
    /// The report's.
    pub view_edges_report: f64,
}

/// The reachable set's counts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReachableSummary {
    /// Grid spacing, m.
    pub grid_m: f64,
    /// Cells.
    pub cells: usize,
    /// Cells no turn of the minimum radius reaches the window from.
    pub geometric_infeasible: usize,
    /// Geometrically feasible cells whose closed loop fails.
    pub closed_loop_infeasible_only: usize,
}

/// The Monte Carlo map's set-up and its value at the front launch point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MontecarloSummary {
    /// Grid spacing, m.
    pub grid_m: f64,
    /// Trials per cell.
    pub trials_per_cell: u64,
    /// Seed.
    pub seed: u64,
    /// Cells.
    pub cells: usize,
    /// P(success) 0.8 m in front of the camera (None: no cell there).
    pub p_success_0p8m_front: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_rows::CsvRow;

    fn sim() -> WindowSim {
        WindowSim::new(&WindowScenario::default()).unwrap()
    }

    #[test]
    fn the_bundled_fit_is_near_the_reports_model_and_writes_its_curves() {
        let out = SysIdRequest {
            log: bundled_log().unwrap(),
            options: SysIdOptions::default(),
        }
        .run()
        .unwrap();
        assert!((out.fit.k - REPORT_SYSID.k).abs() < 0.2, "{}", out.fit.k);
        assert!(
            (out.fit.r_s - REPORT_SYSID.r_s).abs() < 0.2,
            "{}",
            out.fit.r_s
        );
        let csv = fit_curves_csv(&out);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), out.series.time_s.len() + 1);
        assert!(lines[0].starts_with("time_s,"), "{}", lines[0]);
        assert!(lines[0].ends_with("_heading_rad") || lines[0].ends_with("_rate_radps"));
        assert_eq!(lines[1].split(',').count(), 4);
    }

    #[test]
    fn the_scene_runs_the_view_from_the_camera_to_the_window_plane() {
        let s = sim();
        let l = SceneLines::of(&s);
        let plane = s.scenario.window.plane_y_m;
        assert_eq!(l.fov_m.len(), 3);
        assert_eq!(l.fov_m[1], (s.camera.x_m, s.camera.y_m));
        for &(x, y) in [l.fov_m[0], l.fov_m[2]].iter() {
            let on_plane = (y - plane).abs() < 1e-9;
            let on_wall = (x - s.scenario.room.x_min_m).abs() < 1e-9
                || (x - s.scenario.room.x_max_m).abs() < 1e-9;
            assert!(on_plane || on_wall, "({x}, {y})");
        }
        assert_eq!(l.walls_m.first(), l.walls_m.last());
        let w = l.window_m[1].0 - l.window_m[0].0;
        assert!((w - s.scenario.window.width_m).abs() < 1e-12);
    }

    #[test]
    fn the_probability_grid_puts_each_cell_in_its_place() {
        let cell = |x_m: f64, y_m: f64, probability: f64| CellResult {
            x_m,
            y_m,
            trials: 4,
            successes: (probability * 4.0) as u64,
            probability,
            outcome_counts: [0; 5],
        };
        let g = ProbabilityGrid::of(&[cell(-0.1, 0.2, 0.25), cell(0.1, 0.3, 1.0)], 0.1);
        assert_eq!(g.xs_m.len(), 3);
        assert_eq!(g.ys_m.len(), 2);
        assert_eq!(g.p[0][0], 0.25);
        assert_eq!(g.p[1][2], 1.0);
        assert!(g.p[0][1].is_nan() && g.p[1][0].is_nan());
    }

    #[test]
    fn the_launch_region_is_a_closed_circle_around_the_front_launch() {
        let o = front_region_outline_m();
        assert_eq!(o.first().map(|p| p.0), o.last().map(|p| p.0));
        for (x, y) in o {
            let r = (x - FRONT_LAUNCH_M.0).hypot(y - FRONT_LAUNCH_M.1);
            assert!((r - FRONT_REGION_RADIUS_M).abs() < 1e-12);
        }
    }

    #[test]
    fn reach_counts_split_the_cells_into_their_regions() {
        let c = |g: bool, cl: bool| ReachCell {
            x_m: 0.0,
            y_m: 0.0,
            geometric_feasible: g,
            closed_loop_success: cl,
            outcome: "missed",
        };
        let cells = [c(true, true), c(true, false), c(false, false)];
        let pts: Vec<usize> = ReachRegion::ALL
            .iter()
            .map(|r| r.points(&cells).len())
            .collect();
        assert_eq!(pts, [1, 1, 1]);
        assert_eq!(
            ReachRegion::of(&cells[1]),
            ReachRegion::SimulationInfeasible
        );
        let n = ReachCounts::of(&cells);
        assert_eq!(n.cells, 3);
        assert_eq!((n.geometric_feasible, n.closed_loop_success), (2, 1));
        assert_eq!(
            (n.geometric_infeasible, n.closed_loop_infeasible_only),
            (1, 1)
        );
    }

    #[test]
    fn a_protocol_records_every_launchs_path_and_writes_its_rows() {
        let s = sim();
        let p = ProtocolFlights::fly(&s, &[FRONT_LAUNCH_M; 3], FRONT_PROTOCOL_SEED);
        assert_eq!((p.trials.len(), p.paths.len()), (3, 3));
        let ok = p.trials.iter().filter(|t| t.outcome.is_success()).count();
        assert_eq!(p.success_rate, ok as f64 / 3.0);
        for (t, path) in p.trials.iter().zip(&p.paths) {
            // The recorded flight ends where the protocol's did.
            let last = path.last().unwrap();
            assert!((last.time_s - t.outcome.time_s()).abs() < 0.05, "{last:?}");
        }
        let launches = p.launches_csv().unwrap();
        assert_eq!(launches.lines().count(), 4);
        assert_eq!(
            launches.lines().next().unwrap(),
            ProtocolRow::COLUMNS.join(",")
        );
        let samples: usize = p.paths.iter().map(|r| r.len().div_ceil(10)).sum();
        assert_eq!(p.paths_csv().unwrap().lines().count(), samples + 1);
    }
}
