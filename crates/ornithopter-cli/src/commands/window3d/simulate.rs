//! `window3d simulate`: one camera-loop flight of the 3-D body and its trajectory.

use super::*;
use ornithopter::studies::window::with_altitude_flight::trajectory_csv;
use ornithopter::studies::window::with_altitude_flight::Window3dFlightRequest;

pub(super) fn simulate(a: SimulateArgs) -> Result<()> {
    let flight = Window3dFlightRequest {
        source: source(&a.scenario, &a.model),
        x_m: a.x_m,
        y_m: a.y_m,
        z_m: a.z_m,
        heading_deg: a.heading_deg,
        seed: a.seed,
    }
    .check()
    .map_err(|e| refusal(e, ""))?;
    let name = file_name(&a.out)?;
    let (launch, outcome, rec) = flight.run();
    let sim = &flight.sim;
    let sc = &sim.plane.scenario;
    let stage = Staging::new(&a.out)?;
    let csv = stage.path(&name);
    write_text(&csv, &trajectory_csv(&rec))?;
    let stem = csv.with_extension("");
    let look = if outcome.is_success() {
        looks::SUCCESS
    } else {
        looks::FAILURE
    };
    let label = format!("Flight ({})", outcome.reason());
    let w = &sc.window;
    let (hw, hh) = (0.5 * w.width_m, 0.5 * w.height_m);
    let zc = sim.params.window_center_height_m;
    let mut files = vec![csv.clone()];
    files.extend(plot::write_line_plot(
        &LinePlot {
            title: "Figure 3D.7: Window approach in 3-D, seen from above".into(),
            x_label: "x [m]".into(),
            y_label: "y [m] (camera at origin)".into(),
            series: vec![
                Series::with_look(
                    "Window",
                    vec![
                        (w.center_x_m - hw, w.plane_y_m),
                        (w.center_x_m + hw, w.plane_y_m),
                    ],
                    looks::WINDOW,
                ),
                Series::with_look(
                    label.clone(),
                    rec.iter().map(|p| (p.x_m, p.y_m)).collect(),
                    look,
                ),
            ],
            equal_aspect: true,
            ..Default::default()
        },
        &stem,
    )?);
    let side = stem.with_file_name(format!(
        "{}_side",
        stem.file_name().unwrap_or_default().to_string_lossy()
    ));
    files.extend(plot::write_line_plot(
        &LinePlot {
            title: "Figure 3D.8: Window approach in 3-D, side view".into(),
            x_label: "y [m] (camera at origin)".into(),
            y_label: "z [m] (floor at 0)".into(),
            series: vec![
                Series::with_look(
                    "Window opening",
                    vec![(w.plane_y_m, zc - hh), (w.plane_y_m, zc + hh)],
                    looks::WINDOW,
                ),
                Series::with_look(label, rec.iter().map(|p| (p.y_m, p.z_m)).collect(), look),
            ],
            ..Default::default()
        },
        &side,
    )?);
    let written = stage.commit(&files)?;
    println!(
        "launch x = {:.3} m, y = {:.3} m, z = {:.3} m, heading = {:.2} deg, speed = {:.3} m/s, pitch = {:.2} deg, flight path = {:.2} deg",
        launch.x_m,
        launch.y_m,
        launch.z_m,
        launch.heading_rad.to_degrees(),
        launch.speed_mps,
        launch.pitch_rad.to_degrees(),
        launch.flight_path_rad.to_degrees()
    );
    println!(
        "outcome: {} after {:.3} s ({:?})",
        outcome.reason(),
        outcome.time_s(),
        outcome
    );
    println!("wrote {}", join_paths(&written));
    Ok(())
}
