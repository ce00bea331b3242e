//! The yaw-plane chapter of the report (Section 1.2 and Chapter 4): the scene drawn
//! under every yaw figure, Figures 4.4 and 4.5 with their CSVs (shared by `yaw
//! reachable`, `yaw montecarlo` and their shard merges), and Figures 4.1 to 4.5 as
//! `reproduce` writes them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use ornithopter::analysis::sysid::describe_steps;
use ornithopter::analysis::sysid::HeadingLog;
use ornithopter::analysis::sysid::InputKind;
use ornithopter::analysis::sysid::Output;
use ornithopter::analysis::sysid::SysIdOptions;
use ornithopter::analysis::sysid::SysIdOutcome;
use ornithopter::analysis::sysid::SysIdRequest;
use ornithopter::formats::csv_rows as rows;
use ornithopter::formats::step_log::parse_heading_log;
use ornithopter::lab::yaw_reconstruction::BUNDLED_YAW_STEP_LOG_CSV;
use ornithopter::studies::reachability::ReachCell;
use ornithopter::studies::window::protocol_starts::edge_protocol_starts;
use ornithopter::studies::window::rows::ProtocolPathRow;
use ornithopter::studies::window::rows::ProtocolRow;
use ornithopter::studies::window::scenario::WindowScenario;
use ornithopter::studies::window::trials::protocol_trials;
use ornithopter::studies::window::trials::without_index;
use ornithopter::studies::window::trials::Select;
use ornithopter::studies::window::yaw_plane::CellResult;
use ornithopter::studies::window::yaw_plane::ProtocolTrial2d;
use ornithopter::studies::window::yaw_plane::WindowSim;
use ornithopter::studies::window::yaw_request::YawFlight;
use ornithopter::studies::window::yaw_request::YawMontecarlo;
use ornithopter::studies::window::yaw_request::YawMontecarloRequest;
use ornithopter::studies::window::yaw_request::YawReachable;
use ornithopter::studies::window::yaw_request::YawReachableRequest;
use rand::SeedableRng;

use crate::plot;
use crate::plot::looks;
use crate::plot::HeatmapPlot;
use crate::plot::LinePlot;
use crate::plot::Series;
use crate::plot::RECONSTRUCTED_NOTE;
use crate::report::FigureEntry;

/// A bar of `len` units of work, labelled `what`.
fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed_precise}")
            .expect("static template"),
    );
    pb.set_prefix(what.to_string());
    pb
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::output::write(path, text.as_bytes())
}

/// Field-of-view edges from the camera to the window plane, the window, and the walls.
fn scene_overlay(sim: &WindowSim) -> Vec<Series> {
    let sc = &sim.scenario;
    let c = &sim.camera;
    let plane = sc.window.plane_y_m;
    let mut fov = Vec::new();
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
        fov.push((c.x_m + range * sa, c.y_m + range * ca));
        if side < 0.0 {
            fov.push((c.x_m, c.y_m));
        }
    }
    let hw = 0.5 * sc.window.width_m;
    vec![
        Series::with_look("Camera field of view", fov, looks::FIELD_OF_VIEW),
        Series::with_look(
            "Window",
            vec![
                (sc.window.center_x_m - hw, plane),
                (sc.window.center_x_m + hw, plane),
            ],
            looks::WINDOW,
        ),
        Series::with_look(
            "Walls",
            vec![
                (sc.room.x_min_m, plane),
                (sc.room.x_min_m, sc.room.y_min_m),
                (sc.room.x_max_m, sc.room.y_min_m),
                (sc.room.x_max_m, plane),
                (sc.room.x_min_m, plane),
            ],
            looks::WALLS,
        ),
    ]
}

/// Plot ranges `(x, y)` of the room, m.
type RoomRanges = (Option<(f64, f64)>, Option<(f64, f64)>);

fn room_ranges(sim: &WindowSim) -> RoomRanges {
    let r = &sim.scenario.room;
    (
        Some((r.x_min_m - 0.1, r.x_max_m + 0.1)),
        Some((r.y_min_m - 0.1, sim.scenario.window.plane_y_m + 0.3)),
    )
}

/// The picture of one approach of `yaw simulate`: the scene and the flight, in the
/// look of its outcome; returns its files.
pub fn flight_figure(sim: &WindowSim, flight: &YawFlight, stem: &Path) -> Result<Vec<PathBuf>> {
    let mut series = scene_overlay(sim);
    series.push(Series::with_look(
        format!("Flight ({})", flight.outcome.reason()),
        flight.points.iter().map(|p| (p.x_m, p.y_m)).collect(),
        if flight.outcome.is_success() {
            looks::SUCCESS
        } else {
            looks::FAILURE
        },
    ));
    let (xr, yr) = room_ranges(sim);
    Ok(plot::write_line_plot(
        &LinePlot {
            title: "Window approach".into(),
            x_label: "x [m]".into(),
            y_label: "y [m] (camera at origin)".into(),
            series,
            note: None,
            x_range: xr,
            y_range: yr,
            equal_aspect: true,
            ..Default::default()
        },
        stem,
    )?)
}

fn figure_4_4(sim: &WindowSim, cells: &[ReachCell], stem: &Path) -> Result<Vec<PathBuf>> {
    let pick = |f: &dyn Fn(&ReachCell) -> bool| {
        cells
            .iter()
            .filter(|c| f(c))
            .map(|c| (c.x_m, c.y_m))
            .collect::<Vec<_>>()
    };
    let mut series = vec![
        Series::with_look(
            "Feasible region",
            pick(&|c| c.geometric_feasible && c.closed_loop_success),
            looks::FEASIBLE,
        ),
        Series::with_look(
            "Geometric and simulation infeasible region",
            pick(&|c| !c.geometric_feasible),
            looks::GEOMETRIC_INFEASIBLE,
        ),
        Series::with_look(
            "Simulation infeasible region",
            pick(&|c| c.geometric_feasible && !c.closed_loop_success),
            looks::SIMULATION_INFEASIBLE,
        ),
    ];
    series.extend(scene_overlay(sim));
    let (xr, yr) = room_ranges(sim);
    Ok(plot::write_line_plot(
        &LinePlot {
            title: format!(
                "Figure 4.4: Backward reachable set, launch facing the window (r_min = {:.2} m)",
                sim.scenario.vehicle.min_radius_m()
            ),
            x_label: "x [m]".into(),
            y_label: "y [m] (camera at origin)".into(),
            series,
            note: None,
            x_range: xr,
            y_range: yr,
            equal_aspect: true,
            ..Default::default()
        },
        stem,
    )?)
}

fn figure_4_5(
    sim: &WindowSim,
    cells: &[CellResult],
    grid_m: f64,
    trials: u64,
    stem: &Path,
) -> Result<Vec<PathBuf>> {
    let ix = |v: f64| (v / grid_m).round() as i64;
    let (i0, i1) = cells.iter().fold((i64::MAX, i64::MIN), |(a, b), c| {
        (a.min(ix(c.x_m)), b.max(ix(c.x_m)))
    });
    let (j0, j1) = cells.iter().fold((i64::MAX, i64::MIN), |(a, b), c| {
        (a.min(ix(c.y_m)), b.max(ix(c.y_m)))
    });
    let xs: Vec<f64> = (i0..=i1).map(|i| i as f64 * grid_m).collect();
    let ys: Vec<f64> = (j0..=j1).map(|j| j as f64 * grid_m).collect();
    let mut values = vec![vec![f64::NAN; xs.len()]; ys.len()];
    for c in cells {
        values[(ix(c.y_m) - j0) as usize][(ix(c.x_m) - i0) as usize] = c.probability;
    }
    let mut overlay = scene_overlay(sim);
    overlay.pop(); // walls clutter the map
    let circle: Vec<(f64, f64)> = (0..=48)
        .map(|k| {
            let a = k as f64 / 48.0 * std::f64::consts::TAU;
            (0.15 * a.cos(), 0.8 + 0.15 * a.sin())
        })
        .collect();
    overlay.push(Series::with_look(
        "Launch region of Figure 4.2",
        circle,
        looks::REGION,
    ));
    let st = &sim.scenario.study;
    Ok(plot::write_heatmap(
        &HeatmapPlot {
            title: format!(
                "Figure 4.5: Probability of success, {trials} trials per cell, heading U({:.0}, {:.0}) deg",
                st.heading_min_deg, st.heading_max_deg
            ),
            x_label: "x [m]".into(),
            y_label: "y [m] (camera at origin)".into(),
            colorbar_label: "P(success)".into(),
            xs,
            ys,
            values,
            value_range: Some((0.0, 1.0)),
            overlay,
            note: None,
        },
        stem,
    )?)
}

/// Flies `study` behind a progress bar; the cells with their indices, in order.
pub fn run_reachable(study: &YawReachable) -> Vec<(u64, ReachCell)> {
    let pb = progress_bar(study.work(), "reachable");
    let cells = study.run(&|d| pb.set_position(d));
    pb.finish_and_clear();
    cells
}

/// Flies `study` on its threads behind a progress bar; the cells with their indices, in
/// order.
pub fn run_montecarlo(study: &YawMontecarlo) -> Result<Vec<(usize, CellResult)>> {
    let pb = progress_bar(study.work(), "monte carlo");
    let cells = study.run(&|d| pb.set_position(d))?;
    pb.finish_and_clear();
    Ok(cells)
}

/// Stages `yaw reachable`'s CSV and Figure 4.4 at `out` (the command, the merge of its
/// shards); returns the figure's files.
pub fn write_reachable(sim: &WindowSim, cells: &[ReachCell], out: &Path) -> Result<Vec<PathBuf>> {
    write_text(out, &rows::csv_text(cells)?)?;
    figure_4_4(sim, cells, &out.with_extension(""))
}

/// Stages `yaw montecarlo`'s CSV and Figure 4.5 at `out` (the command, the merge of its
/// shards); returns the figure's files.
pub fn write_montecarlo(
    sim: &WindowSim,
    cells: &[CellResult],
    grid_m: f64,
    trials: u64,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    write_text(out, &rows::csv_text(cells)?)?;
    figure_4_5(sim, cells, grid_m, trials, &out.with_extension(""))
}

// ----- reproduce -----

/// Seeds of the simulated experiment protocols (Figures 4.2 and 4.3).
const FRONT_PROTOCOL_SEED: u64 = 42;
const EDGE_PROTOCOL_SEED: u64 = 43;

/// One series per trajectory, in the look of its outcome; all successes share one legend
/// entry and all failures another, each with its launch point marked.
fn outcome_series(mut trajectories: Vec<(bool, Vec<(f64, f64)>)>) -> Vec<Series> {
    // Successes first, so the legend lists them first and failures are drawn on top.
    trajectories.sort_by_key(|(ok, _)| !*ok);
    trajectories
        .into_iter()
        .map(|(ok, points)| {
            if ok {
                Series::with_look("Success (launch point marked)", points, looks::SUCCESS)
            } else {
                Series::with_look("Failure (launch point marked)", points, looks::FAILURE)
            }
        })
        .collect()
}

fn protocol_figure(
    sim: &WindowSim,
    trials: &[ProtocolTrial2d],
    id: &str,
    title: &str,
    out_dir: &Path,
) -> Result<(FigureEntry, f64)> {
    let stem = format!("fig{}", id.replace('.', "_"));
    let mut series = scene_overlay(sim);
    let mut trajectories = Vec::new();
    let mut paths = Vec::new();
    for (trial, t) in trials.iter().enumerate() {
        let mut rec = Vec::new();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(t.noise_seed);
        sim.fly(&t.launch, Some(&mut rng), Some(&mut rec));
        paths.extend(
            rec.iter()
                .step_by(10)
                .map(|&point| ProtocolPathRow { trial, point }),
        );
        let points = rec.iter().step_by(5).map(|p| (p.x_m, p.y_m)).collect();
        trajectories.push((t.outcome.is_success(), points));
    }
    let successes = trajectories.iter().filter(|(ok, _)| *ok).count();
    let rate = successes as f64 / trials.len().max(1) as f64;
    series.extend(outcome_series(trajectories));
    let launches: Vec<ProtocolRow> = (0..)
        .zip(trials)
        .map(|(trial, flown)| ProtocolRow { trial, flown })
        .collect();
    write_text(
        &out_dir.join(format!("{stem}.csv")),
        &rows::csv_text(&launches)?,
    )?;
    write_text(
        &out_dir.join(format!("{stem}_trajectories.csv")),
        &rows::csv_text(&paths)?,
    )?;
    let (xr, yr) = room_ranges(sim);
    plot::write_line_plot(
        &LinePlot {
            title: format!(
                "Figure {id}: {title}: {:.0} % success (simulated)",
                100.0 * rate
            ),
            x_label: "x [m]".into(),
            y_label: "y [m] (camera at origin)".into(),
            series,
            note: Some("Simulated stand-in for the report's flight experiments".into()),
            x_range: xr,
            y_range: yr,
            equal_aspect: true,
            ..Default::default()
        },
        &out_dir.join(&stem),
    )?;
    Ok((
        FigureEntry {
            id: id.into(),
            title: title.into(),
            caption: String::new(),
            stem: stem.clone(),
            csv: vec![format!("{stem}.csv"), format!("{stem}_trajectories.csv")],
        },
        rate,
    ))
}

/// Writes the figure of a fit at `stem` (SVG, PNG and the curves as CSV), titled
/// `prefix` + the steps and the fit; returns the files.
pub fn figure_4_1(
    out: &SysIdOutcome,
    stem: &Path,
    prefix: &str,
    reconstructed: bool,
) -> Result<Vec<PathBuf>> {
    let (f, c) = (&out.fit, &out.series);
    let (measured_col, fitted_col, y_label) = match f.output {
        Output::Heading => (
            "measured_heading_rad",
            "fitted_heading_rad",
            "Yaw rotation [rad]",
        ),
        Output::HeadingRate => (
            "measured_rate_radps",
            "fitted_rate_radps",
            "Yaw rate [rad/s]",
        ),
    };
    let mut csv = format!(
        "time_s,{},{measured_col},{fitted_col}\n",
        f.input.si_column()
    );
    for i in 0..c.time_s.len() {
        let _ = writeln!(
            csv,
            "{:.6},{:.6},{:.6},{:.6}",
            c.time_s[i], c.input[i], c.measured[i], c.fitted[i]
        );
    }
    let csv_path = crate::output::with_suffix(stem, "csv");
    crate::output::write(&csv_path, csv.as_bytes())?;
    let pts = |v: &[f64]| {
        c.time_s
            .iter()
            .copied()
            .zip(v.iter().copied())
            .collect::<Vec<_>>()
    };
    // Measured points first and hollow, so the fit drawn over them stays visible.
    let mut series = vec![Series::with_look(
        "Measured yaw",
        pts(&c.measured),
        looks::MEASURED,
    )];
    // Only a reference heading shares the measurement's axis.
    if f.input == InputKind::ReferenceHeading {
        series.push(Series::with_look(
            "Reference yaw",
            pts(&c.input),
            looks::REFERENCE,
        ));
    }
    series.push(Series::with_look(
        "Fitted model",
        pts(&c.fitted),
        looks::FITTED,
    ));
    let k = if f.input == InputKind::TailCommand {
        format!("{:.3} deg/s per %", f.k.to_degrees())
    } else {
        format!("{:.3}", f.k)
    };
    let mut files = plot::write_line_plot(
        &LinePlot {
            title: format!(
                "{prefix}Step response to {}: K = {k}, R = {:.3} s",
                describe_steps(f),
                f.r_s
            ),
            x_label: "Time [s]".into(),
            y_label: y_label.into(),
            series,
            note: reconstructed.then(|| RECONSTRUCTED_NOTE.to_string()),
            ..Default::default()
        },
        stem,
    )?;
    files.push(csv_path);
    Ok(files)
}

/// The bundled, reconstructed step log.
pub fn bundled_log() -> Result<HeadingLog> {
    Ok(parse_heading_log(
        BUNDLED_YAW_STEP_LOG_CSV,
        "bundled yaw_step_response.csv",
    )?)
}

/// Writes Figures 4.1 to 4.5 into `out_dir`; returns their entries and the numbers for
/// `summary.json`.
pub fn reproduce(out_dir: &Path) -> Result<(Vec<FigureEntry>, serde_json::Value)> {
    let mut figs = Vec::new();
    // 4.1: identification of the bundled log.
    let out = SysIdRequest {
        log: bundled_log()?,
        options: SysIdOptions::default(),
    }
    .run()?;
    figure_4_1(&out, &out_dir.join("fig4_1"), "Figure 4.1: ", true)?;
    let fit = out.fit;
    let radius = fit.min_turn_radius_m.unwrap_or(f64::NAN);
    figs.push(FigureEntry {
        id: "4.1".into(),
        title: "Yaw step response and fitted heading model".into(),
        caption: format!(
            "Step response to {} (reconstructed log) and the fitted model K/(1+Rs): K = {:.3} +- {:.3}, R = {:.3} +- {:.3} s (report: 0.95, 0.62 s); R^2 = {:.4}, RMS residual {:.1} % of the step; 10-90 % rise time {:.2} s, minimum turning radius {:.2} m at 1.2 m/s (report: 1.4 s, 1.07 m).",
            describe_steps(&fit), fit.k, fit.k_std, fit.r_s, fit.r_s_std, fit.r_squared, 100.0 * fit.rms_residual_fraction, fit.rise_time_s, radius
        ),
        stem: "fig4_1".into(),
        csv: vec!["fig4_1.csv".into()],
    });
    let sim = WindowSim::new(&WindowScenario::default())?;
    // 4.2 and 4.3: the report's experiment protocols, in simulation.
    let front = protocol_trials(&sim, &[(0.0, 0.8); 20], FRONT_PROTOCOL_SEED, Select::All);
    let front = without_index(front);
    let (mut e, rate) = protocol_figure(
        &sim,
        &front,
        "4.2",
        "20 launches 0.8 m in front of the camera",
        out_dir,
    )?;
    let front_rate = rate;
    e.caption = format!("Camera field of view and 20 simulated hand launches from 0.8 m in front of the camera, facing the window with the scenario's launch noise: {:.0} % succeed (report's flight experiments: 80 %). Successful flights are solid green, failed ones dashed red-orange; a dot or a cross marks each launch point.", 100.0 * rate);
    figs.push(e);
    let edge = protocol_trials(
        &sim,
        &edge_protocol_starts(&sim),
        EDGE_PROTOCOL_SEED,
        Select::All,
    );
    let edge = without_index(edge);
    let (mut e, rate) = protocol_figure(
        &sim,
        &edge,
        "4.3",
        "60 launches along the edges of the view",
        out_dir,
    )?;
    let edge_rate = rate;
    e.caption = format!("Camera field of view and 60 simulated launches along its edges in 5 cm steps of distance from the window plane: {:.0} % succeed (report's flight experiments: 50 %). Successful flights are solid green, failed ones dashed red-orange; a dot or a cross marks each launch point.", 100.0 * rate);
    figs.push(e);
    // 4.4: reachable sets.
    let reach = YawReachableRequest::default().check()?;
    let grid = reach.grid_m;
    let cells: Vec<ReachCell> = run_reachable(&reach).into_iter().map(|(_, c)| c).collect();
    write_reachable(&sim, &cells, &out_dir.join("fig4_4.csv"))?;
    let geo_bad = cells.iter().filter(|c| !c.geometric_feasible).count();
    let sim_bad = cells
        .iter()
        .filter(|c| c.geometric_feasible && !c.closed_loop_success)
        .count();
    figs.push(FigureEntry {
        id: "4.4".into(),
        title: "Backward reachable set".into(),
        caption: format!(
            "Starts on a {:.0} cm grid in the camera view, launched facing the window: {} cells, {} geometrically infeasible (minimum turning radius {:.2} m), {} more where the noise-free closed loop fails.",
            grid * 100.0, cells.len(), geo_bad, sim.scenario.vehicle.min_radius_m(), sim_bad
        ),
        stem: "fig4_4".into(),
        csv: vec!["fig4_4.csv".into()],
    });
    // 4.5: Monte Carlo.
    let st = &sim.scenario.study;
    let map = YawMontecarloRequest::default().check()?;
    let opts = map.options;
    let mc = without_index(run_montecarlo(&map)?);
    write_montecarlo(
        &sim,
        &mc,
        opts.grid_m,
        opts.trials,
        &out_dir.join("fig4_5.csv"),
    )?;
    let p_front = mc
        .iter()
        .find(|c| c.x_m.abs() < 1e-9 && (c.y_m - 0.8).abs() < 1e-9)
        .map(|c| c.probability);
    figs.push(FigureEntry {
        id: "4.5".into(),
        title: "Monte Carlo probability of success".into(),
        caption: format!(
            "Probability of success per {:.0} cm cell, {} trials each, launch heading uniform in [{:.0}, {:.0}] degrees plus launch noise (seed {}). At 0.8 m in front of the camera: {}. The circle marks the launch region of Figure 4.2.",
            opts.grid_m * 100.0, opts.trials, st.heading_min_deg, st.heading_max_deg, opts.seed,
            p_front.map(|p| format!("{:.0} %", 100.0 * p)).unwrap_or_else(|| "no cell".into())
        ),
        stem: "fig4_5".into(),
        csv: vec!["fig4_5.csv".into()],
    });
    let summary = serde_json::json!({
        "sysid": {
            "k": fit.k, "k_std": fit.k_std, "r_s": fit.r_s, "r_s_std": fit.r_s_std,
            "rise_time_s": fit.rise_time_s, "min_turn_radius_m": radius,
            "r_squared": fit.r_squared, "rms_residual_fraction": fit.rms_residual_fraction,
            "report": { "k": 0.95, "r_s": 0.62, "rise_time_s": 1.4, "min_turn_radius_m": 1.07 },
        },
        "protocol_success": {
            "front_0p8m": front_rate, "front_report": 0.8,
            "view_edges": edge_rate, "view_edges_report": 0.5,
        },
        "reachable": { "grid_m": grid, "cells": cells.len(), "geometric_infeasible": geo_bad, "closed_loop_infeasible_only": sim_bad },
        "montecarlo": { "grid_m": opts.grid_m, "trials_per_cell": opts.trials, "seed": opts.seed, "cells": mc.len(), "p_success_0p8m_front": p_front },
    });
    Ok((figs, summary))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn protocol_figures_have_one_legend_entry_per_kind() {
        let sim = WindowSim::new(&WindowScenario::default()).unwrap();
        let mut series = scene_overlay(&sim);
        // Sixty trajectories, as in Figure 4.3, of both outcomes in mixed order.
        let trajectories = (0..60)
            .map(|k| (k % 3 != 0, vec![(0.01 * k as f64, 1.0), (0.0, 3.0)]))
            .collect();
        series.extend(outcome_series(trajectories));
        assert_eq!(series.len(), 63);
        assert_eq!(
            plot::legend_labels(&series),
            [
                "Camera field of view",
                "Window",
                "Walls",
                "Success (launch point marked)",
                "Failure (launch point marked)"
            ]
        );
    }
}
