//! The sagittal-plane chapters of the report (Chapters 2 and 3): trims, open-loop
//! flights and sweeps against the free-flight reference, the model's surfaces, drawn
//! from the library's chapter data.

use std::path::Path;

use anyhow::Result;
use indicatif::ProgressBar;
use ornithopter::formats::csv_rows::csv_text;
use ornithopter::formats::csv_rows::CsvRow;
use ornithopter::models::aero::Correction;
use ornithopter::models::reference::FreeFlightPoint;
use ornithopter::pipeline::LoadedModel;
use ornithopter::studies::reproduce::sagittal::FlappingRow;
use ornithopter::studies::reproduce::sagittal::LoadsRow;
use ornithopter::studies::reproduce::sagittal::ModelTables;
use ornithopter::studies::reproduce::sagittal::OpenLoop;
use ornithopter::studies::reproduce::sagittal::ReferenceRow;
use ornithopter::studies::reproduce::sagittal::SteadyRow;
use ornithopter::studies::reproduce::sagittal::Surface;
use ornithopter::studies::sweep::report_duties_pct;
use serde_json::json;

use crate::plot::family_look;
use crate::plot::looks;
use crate::plot::LinePlot;
use crate::plot::Look;
use crate::plot::Series;
use crate::plot::Style;
use crate::plot::SurfacePlot;
use crate::plot::RECONSTRUCTED_NOTE;
use crate::report::Figures;

/// The sagittal chapters' figures and the bar that shows which step is running.
pub struct Report<'a> {
    /// The figures drawn so far (and where they go).
    pub figures: Figures<'a>,
    /// The progress bar of `reproduce`.
    pub pb: ProgressBar,
}

impl<'a> std::ops::Deref for Report<'a> {
    type Target = Figures<'a>;
    fn deref(&self) -> &Figures<'a> {
        &self.figures
    }
}

impl std::ops::DerefMut for Report<'_> {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.figures
    }
}

fn series(label: &str, points: Vec<(f64, f64)>, style: Style) -> Series {
    Series {
        label: label.into(),
        points,
        style,
        look: None,
    }
}

/// Legend label and style-table look of the simulation with the loaded model, by the
/// kind of its corrections (the bundled model is report-corrected).
fn simulation_look(m: &LoadedModel) -> (&'static str, Look) {
    let has = |f: fn(&Correction) -> bool| m.corrections.iter().any(|c| f(&c.correction));
    if has(|c| matches!(c, Correction::AirflowInteraction { .. })) {
        ("Simulation (calibrated model)", looks::CALIBRATED)
    } else if m.corrections.is_empty() {
        ("Simulation (uncorrected model)", looks::UNCORRECTED)
    } else {
        (
            "Simulation (report-corrected model)",
            looks::REPORT_CORRECTED,
        )
    }
}

fn plot(x: &str, y: &str, s: Vec<Series>) -> LinePlot {
    LinePlot {
        x_label: x.into(),
        y_label: y.into(),
        series: s,
        ..LinePlot::default()
    }
}

/// Stages `rows` as the table `name` in the report's folder `out` and returns its name.
pub fn table<R: CsvRow>(out: &Path, name: &str, rows: &[R]) -> Result<String> {
    crate::output::write(&out.join(name), csv_text(rows)?.as_bytes())?;
    Ok(name.to_string())
}

/// `(x, f(row))` of every row.
fn points<R>(rows: &[R], x: fn(&R) -> f64, f: fn(&R) -> f64) -> Vec<(f64, f64)> {
    rows.iter().map(|r| (x(r), f(r))).collect()
}

/// A surface over the wind-tunnel grid: x = airspeed, y = angle of attack.
fn surface_plot(s: &Surface, z_label: &str) -> SurfacePlot {
    SurfacePlot {
        x_label: "Wind speed [m/s]".into(),
        y_label: "AoA [deg]".into(),
        z_label: z_label.into(),
        xs: s.airspeed_mps.clone(),
        ys: s.aoa_deg.clone(),
        z: s.values.clone(),
        ..SurfacePlot::default()
    }
}

pub fn sagittal(
    m: &LoadedModel,
    ff: &[FreeFlightPoint],
    r: &mut Report,
) -> Result<serde_json::Value> {
    chapter2(m, ff, r)?;

    r.pb.set_message("sagittal: open-loop flights (Figures 3.1 to 3.4)");
    let flights = OpenLoop::fly(m, ff)?;
    chapter3_flights(&flights, r)?;
    r.pb.set_message("sagittal: uncertainty bands (Figures 3.5 to 3.7)");
    let bands = crate::report::uncertainty::reproduce_bands(m, &report_duties_pct(), r.out)?;
    chapter3_steady(&flights, ff, simulation_look(m), bands.as_ref(), r)?;

    let mut summary = serde_json::to_value(flights.summary(m))?;
    summary["uncertainty"] = json!(bands.as_ref().map(|(b, _)| b.json.clone()));
    summary["note"] = json!(if m.reconstructed {
        RECONSTRUCTED_NOTE
    } else {
        ""
    });
    Ok(summary)
}

fn chapter2(m: &LoadedModel, ff: &[FreeFlightPoint], r: &mut Report) -> Result<()> {
    r.pb.set_message("sagittal: model surfaces (Chapter 2)");
    let tables = ModelTables::of(m, ff)?;
    if let Some(raw) = &tables.raw {
        let c = table(r.out, "closed_wing_world.csv", &raw.closed_wing)?;
        r.surface("2.2", "Closed-wing horizontal force, world frame", "Aerodynamic horizontal force of the closed, stationary wings over angle of attack and wind speed, in world coordinates, weight absent (report Figure 2.2).", surface_plot(&raw.closed_horizontal_n, "Horizontal force [N]"), vec![c.clone()])?;
        r.surface("2.3", "Closed-wing vertical force, world frame", "Aerodynamic vertical force of the closed wings, world coordinates, weight absent (report Figure 2.3).", surface_plot(&raw.closed_vertical_n, "Vertical force [N]"), vec![c.clone()])?;
        r.surface(
            "2.4",
            "Closed-wing pitch moment",
            "Aerodynamic pitch moment of the closed wings (report Figure 2.4).",
            surface_plot(&raw.closed_moment_nmm, "Pitch moment [N mm]"),
            vec![c],
        )?;

        let c = table(r.out, "flapping.csv", &raw.flapping)?;
        let pts = |f: fn(&FlappingRow) -> f64| points(&raw.flapping, |r| r.duty_pct, f);
        r.plot("2.5", "Flapping thrust and lift in still air", "Thrust (blue) and lift (orange) of the flapping wings in still air against duty cycle (report Figure 2.5).",
            plot("Duty cycle [%]", "Thrust and lift [N]", vec![series("Thrust", pts(|r| r.thrust_n), Style::LineMarkers), series("Lift", pts(|r| r.lift_n), Style::LineMarkers)]), vec![c.clone()])?;
        r.plot("2.6", "Flapping pitch moment in still air", "Pitch moment of the flapping wings in still air against duty cycle (report Figure 2.6).",
            plot("Duty cycle [%]", "Pitch moment [N mm]", vec![series("", pts(|r| r.moment_nmm), Style::LineMarkers)]), vec![c])?;
    } else {
        eprintln!("note: the model is an effective table; Figures 2.2 to 2.6 and 2.12 to 2.16 need the raw tables and are skipped");
    }

    let c = table(r.out, "free_flight.csv", &tables.free_flight)?;
    let pts = |f: fn(&ReferenceRow) -> f64| points(&tables.free_flight, |r| r.duty_pct, f);
    let p = plot(
        "Duty cycle [%]",
        "Pitch [deg]",
        vec![Series::with_look(
            "",
            pts(|r| r.pitch_deg),
            looks::FREE_FLIGHT,
        )],
    );
    r.plot(
        "2.9",
        "Free-flight pitch",
        "Free-flight pitch angle against duty cycle (report Figure 2.9).",
        p,
        vec![c.clone()],
    )?;
    let p = plot(
        "Duty cycle [%]",
        "Angle of attack [deg]",
        vec![Series::with_look(
            "",
            pts(|r| r.aoa_deg),
            looks::FREE_FLIGHT,
        )],
    );
    r.plot(
        "2.10",
        "Free-flight angle of attack",
        "Free-flight angle of attack against duty cycle (report Figure 2.10).",
        p,
        vec![c.clone()],
    )?;
    let p = plot(
        "Duty cycle [%]",
        "Velocity [m/s]",
        vec![Series::with_look(
            "",
            pts(|r| r.airspeed_mps),
            looks::FREE_FLIGHT,
        )],
    );
    r.plot(
        "2.11",
        "Free-flight velocity",
        "Free-flight velocity magnitude against duty cycle (report Figure 2.11).",
        p,
        vec![c],
    )?;

    if let Some(raw) = &tables.raw {
        let curve = &raw.moment_curve;
        let c0 = points(curve, |r| r.airspeed_mps, |r| r.original_moment_nmm);
        let c1 = points(curve, |r| r.airspeed_mps, |r| r.adjusted_moment_nmm);
        // The models' markers every 0.5 m/s, so the dense curves stay lines.
        let sparse = |l: Look| Look {
            marker_every: 10,
            ..l
        };
        let c = table(r.out, "pitch_moment_85pct_53deg.csv", curve)?;
        r.plot("2.12", "Original pitch moment at 85 % duty, 53 deg", "Uncorrected total pitch moment (closed wings + flapping) at 85 % duty and 53 degrees angle of attack against wind speed: it falls as the speed rises (report Figure 2.12).",
            plot("Wind speed [m/s]", "Pitch moment [N mm]", vec![Series::with_look("", c0, sparse(looks::UNCORRECTED))]), vec![c.clone()])?;
        r.plot("2.13", "Adjusted pitch moment at 85 % duty, 53 deg", "Corrected pitch moment at the same point: the airspeed term makes it rise with speed, and the shift puts its zero at 1.3 m/s (report Figure 2.13).",
            plot("Wind speed [m/s]", "Pitch moment [N mm]", vec![Series::with_look("", c1, sparse(simulation_look(m).1))]), vec![c])?;
        let stages: [(&str, &str, &str); 3] = [
            ("2.14", "Initial total pitch moment (85 % duty)", "Total pitch moment at 85 % duty before any correction (report Figure 2.14)."),
            ("2.15", "Equilibrium-shifted total pitch moment (85 % duty)", "Total pitch moment after the equilibrium shift alone (report Figure 2.15; the airspeed term switched off)."),
            ("2.16", "Final adjusted total pitch moment (85 % duty)", "Total pitch moment with every correction step applied, as simulated (report Figure 2.16)."),
        ];
        let c = table(r.out, "pitch_moment_stages_85pct.csv", &raw.moment_stages)?;
        for ((id, title, caption), s) in stages.iter().zip(&raw.moment_stages_nmm) {
            let p = surface_plot(s, "Pitch moment [N mm]");
            r.surface(id, title, caption, p, vec![c.clone()])?;
        }
    }
    Ok(())
}

fn chapter3_flights(o: &OpenLoop, r: &mut Report) -> Result<()> {
    let c = table(r.out, "open_loop_flights.csv", &o.paths)?;
    let per = |f: &dyn Fn(&ornithopter::sim::Sample) -> (f64, f64)| -> Vec<Series> {
        o.flights
            .iter()
            .enumerate()
            .map(|(i, fl)| {
                Series::with_look(
                    format!("{}", fl.duty_pct),
                    fl.outcome.samples.iter().map(f).collect(),
                    family_look(i),
                )
            })
            .collect()
    };
    // The legend's entries are bare duty cycles; its title says so.
    let plot = |x: &str, y: &str, s: Vec<Series>| LinePlot {
        legend_title: "Duty [%]".into(),
        ..plot(x, y, s)
    };
    r.plot("3.1", "Simulated paths", "Simulated paths in the sagittal plane for duty cycles 70 to 100 % from the report's initial condition (0.85 m/s level, 40 degrees pitch), open loop, no ground (report Figure 3.1).",
        plot("x [m]", "z [m]", per(&|s| (s.state.x_m, s.state.z_m))), vec![c.clone()])?;
    r.plot(
        "3.2",
        "Simulated pitch angle",
        "Pitch angle against time for each duty cycle (report Figure 3.2).",
        plot(
            "Time [s]",
            "Pitch [deg]",
            per(&|s| (s.t_s, s.state.theta_rad.to_degrees())),
        ),
        vec![c.clone()],
    )?;
    r.plot(
        "3.3",
        "Simulated velocity",
        "Velocity magnitude against time for each duty cycle (report Figure 3.3).",
        plot(
            "Time [s]",
            "Velocity [m/s]",
            per(&|s| (s.t_s, s.state.airspeed_mps())),
        ),
        vec![c.clone()],
    )?;
    r.plot(
        "3.4",
        "Simulated angle of attack",
        "Angle of attack against time for each duty cycle (report Figure 3.4).",
        plot(
            "Time [s]",
            "Angle of attack [deg]",
            per(&|s| (s.t_s, s.state.aoa_rad().to_degrees())),
        ),
        vec![c],
    )?;
    Ok(())
}

fn chapter3_steady(
    o: &OpenLoop,
    ff: &[FreeFlightPoint],
    (sim_label, sim_look): (&str, Look),
    bands: Option<&(crate::report::uncertainty::ReproduceBands, String)>,
    r: &mut Report,
) -> Result<()> {
    let c = table(r.out, "steady_state.csv", &o.steady)?;
    let ffp =
        |f: fn(&FreeFlightPoint) -> f64| ff.iter().map(|p| (p.duty_pct, f(p))).collect::<Vec<_>>();
    let sim = |f: fn(&SteadyRow) -> f64| points(&o.steady, |r| r.duty_pct, f);
    let cmp = |y: &str, a: Vec<(f64, f64)>, b: Vec<(f64, f64)>| {
        plot(
            "Duty cycle [%]",
            y,
            vec![
                Series::with_look("Free flight (Vicon)", a, looks::FREE_FLIGHT),
                Series::with_look(sim_label, b, sim_look),
            ],
        )
    };
    // The tables' uncertainty behind the curves (docs/uncertainty.md): the 5-95 % band
    // of the perturbed models and the free flights' spread as error bars.
    use crate::report::uncertainty::Quantity;
    let with_band = |q: Quantity, mut p: LinePlot| {
        if let Some((b, _)) = bands {
            let mut s = b.series(q, sim_look);
            s.append(&mut p.series);
            p.series = s;
        }
        p
    };
    let band_csv = |c: &String| {
        let mut v = vec![c.clone()];
        v.extend(bands.map(|(_, n)| n.clone()));
        v
    };
    let band_note = bands.map_or(String::new(), |(b, _)| {
        format!(
            " Shaded: the 5-95 % band of {} models perturbed by the wind-tunnel tables' per-cell standard error ({} cells, seed {}); error bars: +/- 1 standard deviation of the free flights' steady parts (docs/uncertainty.md).",
            b.opts.samples,
            b.opts.method.as_str(),
            b.opts.seed
        )
    });
    r.plot("3.5", "Angle of attack: free flight and simulation", &format!("Steady-state angle of attack, free flight against simulation (mean of the last 3 s of each 15 s flight) (report Figure 3.5).{band_note}"),
        with_band(Quantity::Aoa, cmp("Angle of attack [deg]", ffp(|p| p.aoa_rad.to_degrees()), sim(|r| r.sim_aoa_deg))), band_csv(&c))?;
    r.plot("3.6", "Velocity: free flight and simulation", &format!("Steady-state velocity magnitude, free flight against simulation: within 0.3 m/s up to 85 % duty, diverging above, where the simulated speed falls and the real one rises (report Figure 3.6).{band_note}"),
        with_band(Quantity::Airspeed, cmp("Velocity [m/s]", ffp(|p| p.airspeed_mps), sim(|r| r.sim_airspeed_mps))), band_csv(&c))?;
    r.plot(
        "3.7",
        "Pitch: free flight and simulation",
        &format!("Steady-state pitch angle, free flight against simulation (report Figure 3.7).{band_note}"),
        with_band(Quantity::Pitch, cmp("Pitch [deg]", ffp(|p| p.pitch_rad.to_degrees()), sim(|r| r.sim_pitch_deg))),
        band_csv(&c),
    )?;

    let c = table(r.out, "equilibrium_loads.csv", &o.loads)?;
    let col = |f: fn(&LoadsRow) -> f64| points(&o.loads, |r| r.duty_pct, f);
    r.plot("3.8", "Horizontal force at equilibrium", "Net horizontal force from the look-up table at the free-flight equilibria (Vicon) and at the simulated ones (report Figure 3.8).",
        cmp("Forward force [N]", col(|r| r.free_flight_horizontal_n), col(|r| r.sim_horizontal_n)), vec![c.clone()])?;
    r.plot("3.9", "Vertical force at equilibrium", "Net vertical force (aerodynamic force minus weight) at the free-flight and simulated equilibria (report Figure 3.9).",
        cmp("Vertical force [N]", col(|r| r.free_flight_vertical_net_n), col(|r| r.sim_vertical_net_n)), vec![c.clone()])?;
    r.plot("3.10", "Pitch moment at equilibrium", "Pitch moment at the free-flight and simulated equilibria: zero in simulation, clearly non-zero in free flight above 85 % (report Figure 3.10).",
        cmp("Pitch moment [N mm]", col(|r| r.free_flight_moment_nmm), col(|r| r.sim_moment_nmm)), vec![c])?;
    Ok(())
}
