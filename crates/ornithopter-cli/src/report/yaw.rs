//! The yaw-plane chapter of the report (Section 1.2 and Chapter 4) as figures: the
//! scene drawn under every yaw figure, Figures 4.4 and 4.5 with their CSVs (shared by
//! `yaw reachable`, `yaw montecarlo` and their shard merges), and Figures 4.1 to 4.5 as
//! `reproduce` writes them from `studies::reproduce::yaw`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use ornithopter::analysis::sysid::describe_steps;
use ornithopter::analysis::sysid::InputKind;
use ornithopter::analysis::sysid::Output;
use ornithopter::analysis::sysid::SysIdOutcome;
use ornithopter::formats::csv_rows as rows;
use ornithopter::studies::reachability::ReachCell;
use ornithopter::studies::reproduce::yaw::fit_curves_csv;
use ornithopter::studies::reproduce::yaw::front_region_outline_m;
use ornithopter::studies::reproduce::yaw::ProbabilityGrid;
use ornithopter::studies::reproduce::yaw::ProtocolFlights;
use ornithopter::studies::reproduce::yaw::ReachCounts;
use ornithopter::studies::reproduce::yaw::ReachRegion;
use ornithopter::studies::reproduce::yaw::SceneLines;
use ornithopter::studies::reproduce::yaw::YawChapter;
use ornithopter::studies::window::yaw_plane::CellResult;
use ornithopter::studies::window::yaw_plane::WindowSim;
use ornithopter::studies::window::yaw_request::YawFlight;
use ornithopter::studies::window::yaw_request::YawMontecarlo;
use ornithopter::studies::window::yaw_request::YawReachable;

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
    let l = SceneLines::of(sim);
    vec![
        Series::with_look("Camera field of view", l.fov_m, looks::FIELD_OF_VIEW),
        Series::with_look("Window", l.window_m, looks::WINDOW),
        Series::with_look("Walls", l.walls_m, looks::WALLS),
    ]
}

/// A plot of the room seen from above, with the camera at the origin.
fn room_plot(
    sim: &WindowSim,
    title: String,
    series: Vec<Series>,
    note: Option<String>,
) -> LinePlot {
    let (r, plane) = (&sim.scenario.room, sim.scenario.window.plane_y_m);
    LinePlot {
        title,
        x_label: "x [m]".into(),
        y_label: "y [m] (camera at origin)".into(),
        series,
        note,
        x_range: Some((r.x_min_m - 0.1, r.x_max_m + 0.1)),
        y_range: Some((r.y_min_m - 0.1, plane + 0.3)),
        equal_aspect: true,
        ..Default::default()
    }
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
    let plot = room_plot(sim, "Window approach".into(), series, None);
    Ok(plot::write_line_plot(&plot, stem)?)
}

fn figure_4_4(sim: &WindowSim, cells: &[ReachCell], stem: &Path) -> Result<Vec<PathBuf>> {
    let looks = [
        ("Feasible region", looks::FEASIBLE),
        (
            "Geometric and simulation infeasible region",
            looks::GEOMETRIC_INFEASIBLE,
        ),
        ("Simulation infeasible region", looks::SIMULATION_INFEASIBLE),
    ];
    let mut series: Vec<Series> = (ReachRegion::ALL.iter().zip(looks))
        .map(|(r, (label, look))| Series::with_look(label, r.points(cells), look))
        .collect();
    series.extend(scene_overlay(sim));
    let title = format!(
        "Figure 4.4: Backward reachable set, launch facing the window (r_min = {:.2} m)",
        sim.scenario.vehicle.min_radius_m()
    );
    Ok(plot::write_line_plot(
        &room_plot(sim, title, series, None),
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
    let grid = ProbabilityGrid::of(cells, grid_m);
    let mut overlay = scene_overlay(sim);
    overlay.pop(); // walls clutter the map
    let region = front_region_outline_m();
    overlay.push(Series::with_look(
        "Launch region of Figure 4.2",
        region,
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
            xs: grid.xs_m,
            ys: grid.ys_m,
            values: grid.p,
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

/// Stages a protocol's figure and its CSVs; its entry, captioned `caption`.
fn protocol_figure(
    sim: &WindowSim,
    p: &ProtocolFlights,
    (id, title, caption): (&str, &str, String),
    out_dir: &Path,
) -> Result<FigureEntry> {
    let stem = format!("fig{}", id.replace('.', "_"));
    let mut series = scene_overlay(sim);
    let trajectories = p.trials.iter().zip(&p.paths).map(|(t, path)| {
        let points = path.iter().step_by(5).map(|p| (p.x_m, p.y_m)).collect();
        (t.outcome.is_success(), points)
    });
    series.extend(outcome_series(trajectories.collect()));
    let csv = [format!("{stem}.csv"), format!("{stem}_trajectories.csv")];
    write_text(&out_dir.join(&csv[0]), &p.launches_csv()?)?;
    write_text(&out_dir.join(&csv[1]), &p.paths_csv()?)?;
    let title_rate = format!(
        "Figure {id}: {title}: {:.0} % success (simulated)",
        100.0 * p.success_rate
    );
    let note = Some("Simulated stand-in for the report's flight experiments".into());
    plot::write_line_plot(
        &room_plot(sim, title_rate, series, note),
        &out_dir.join(&stem),
    )?;
    Ok(FigureEntry {
        id: id.into(),
        title: title.into(),
        caption,
        stem,
        csv: csv.into(),
    })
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
    let y_label = match f.output {
        Output::Heading => "Yaw rotation [rad]",
        Output::HeadingRate => "Yaw rate [rad/s]",
    };
    let csv_path = crate::output::with_suffix(stem, "csv");
    crate::output::write(&csv_path, fit_curves_csv(out).as_bytes())?;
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

/// Flies the chapter behind one bar, restarted for each grid study.
fn run_chapter() -> Result<YawChapter> {
    let pb = progress_bar(0, "reachable");
    let chapter = YawChapter::run(&|what, done, of| {
        if pb.prefix() != what {
            pb.reset();
            pb.set_prefix(what.to_string());
        }
        pb.set_length(of);
        pb.set_position(done);
    });
    pb.finish_and_clear();
    Ok(chapter?)
}

/// Writes Figures 4.1 to 4.5 into `out_dir`; returns their entries and the numbers for
/// `summary.json`.
pub fn reproduce(out_dir: &Path) -> Result<(Vec<FigureEntry>, serde_json::Value)> {
    let ch = run_chapter()?;
    let (sim, summary) = (&ch.sim, ch.summary());
    figure_4_1(&ch.fit, &out_dir.join("fig4_1"), "Figure 4.1: ", true)?;
    let fit = &ch.fit.fit;
    let entry = |id: &str, title: &str, caption: String| FigureEntry {
        id: id.into(),
        title: title.into(),
        caption,
        stem: format!("fig{}", id.replace('.', "_")),
        csv: vec![format!("fig{}.csv", id.replace('.', "_"))],
    };
    let mut figs = vec![entry(
        "4.1",
        "Yaw step response and fitted heading model",
        format!(
            "Step response to {} (reconstructed log) and the fitted model K/(1+Rs): K = {:.3} +- {:.3}, R = {:.3} +- {:.3} s (report: 0.95, 0.62 s); R^2 = {:.4}, RMS residual {:.1} % of the step; 10-90 % rise time {:.2} s, minimum turning radius {:.2} m at 1.2 m/s (report: 1.4 s, 1.07 m).",
            describe_steps(fit), fit.k, fit.k_std, fit.r_s, fit.r_s_std, fit.r_squared, 100.0 * fit.rms_residual_fraction, fit.rise_time_s, summary.sysid.min_turn_radius_m
        ),
    )];
    // 4.2 and 4.3: the report's experiment protocols, in simulation.
    let caption = format!("Camera field of view and 20 simulated hand launches from 0.8 m in front of the camera, facing the window with the scenario's launch noise: {:.0} % succeed (report's flight experiments: 80 %). Successful flights are solid green, failed ones dashed red-orange; a dot or a cross marks each launch point.", 100.0 * ch.front.success_rate);
    let what = ("4.2", "20 launches 0.8 m in front of the camera", caption);
    figs.push(protocol_figure(sim, &ch.front, what, out_dir)?);
    let caption = format!("Camera field of view and 60 simulated launches along its edges in 5 cm steps of distance from the window plane: {:.0} % succeed (report's flight experiments: 50 %). Successful flights are solid green, failed ones dashed red-orange; a dot or a cross marks each launch point.", 100.0 * ch.edge.success_rate);
    let what = ("4.3", "60 launches along the edges of the view", caption);
    figs.push(protocol_figure(sim, &ch.edge, what, out_dir)?);
    write_reachable(sim, &ch.reachable, &out_dir.join("fig4_4.csv"))?;
    let n = ReachCounts::of(&ch.reachable);
    figs.push(entry("4.4", "Backward reachable set", format!(
        "Starts on a {:.0} cm grid in the camera view, launched facing the window: {} cells, {} geometrically infeasible (minimum turning radius {:.2} m), {} more where the noise-free closed loop fails.",
        ch.reachable_grid_m * 100.0, n.cells, n.geometric_infeasible, sim.scenario.vehicle.min_radius_m(), n.closed_loop_infeasible_only
    )));
    let (st, opts) = (&sim.scenario.study, ch.montecarlo_options);
    write_montecarlo(
        sim,
        &ch.montecarlo,
        opts.grid_m,
        opts.trials,
        &out_dir.join("fig4_5.csv"),
    )?;
    figs.push(entry("4.5", "Monte Carlo probability of success", format!(
        "Probability of success per {:.0} cm cell, {} trials each, launch heading uniform in [{:.0}, {:.0}] degrees plus launch noise (seed {}). At 0.8 m in front of the camera: {}. The circle marks the launch region of Figure 4.2.",
        opts.grid_m * 100.0, opts.trials, st.heading_min_deg, st.heading_max_deg, opts.seed,
        ch.p_front().map(|p| format!("{:.0} %", 100.0 * p)).unwrap_or_else(|| "no cell".into())
    )));
    Ok((figs, serde_json::to_value(summary)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ornithopter::studies::window::scenario::WindowScenario;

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
