//! The sagittal-plane chapters of the report (Chapters 2 and 3): trims, open-loop
//! flights and sweeps against the free-flight reference, the model's surfaces.

use anyhow::{Context, Result};
use indicatif::ProgressBar;
use ornithopter::analysis::trim::solve_trim;
use ornithopter::analysis::trim::TrimPoint;
use ornithopter::models::aero::AeroModel;
use ornithopter::models::aero::Correction;
use ornithopter::models::reference::FreeFlightPoint;
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::LoadedModel;
use ornithopter::sim::SimConfig;
use ornithopter::studies::sweep::net_loads;
use ornithopter::studies::sweep::net_loads_at_free_flight;
use ornithopter::studies::sweep::open_loop_sweep;
use ornithopter::studies::sweep::report_duties_pct;
use ornithopter::studies::sweep::SweepFlight;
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
use crate::shared::trim_json;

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

/// Surface of `f(aoa_rad, airspeed_mps)` on the model's grid nodes: x = airspeed, y = aoa.
fn grid_surface(
    model: &AeroModel,
    z_label: &str,
    f: impl Fn(f64, f64) -> f64,
) -> (SurfacePlot, Vec<Vec<f64>>) {
    let axes = model.table().axes();
    let xs: Vec<f64> = axes[2].nodes().to_vec();
    let ys_rad: Vec<f64> = axes[1].nodes().to_vec();
    let mut z = Vec::new();
    let mut rows = Vec::new();
    for &a in &ys_rad {
        let mut row = Vec::new();
        for &v in &xs {
            let val = f(a, v);
            row.push(val);
            rows.push(vec![a.to_degrees(), v, val]);
        }
        z.push(row);
    }
    (
        SurfacePlot {
            x_label: "Wind speed [m/s]".into(),
            y_label: "AoA [deg]".into(),
            z_label: z_label.into(),
            xs,
            ys: ys_rad.iter().map(|a| a.to_degrees()).collect(),
            z,
            ..SurfacePlot::default()
        },
        rows,
    )
}

pub fn sagittal(
    m: &LoadedModel,
    ff: &[FreeFlightPoint],
    r: &mut Report,
) -> Result<serde_json::Value> {
    let vehicle = Vehicle {
        body: m.body,
        aero: m.aero.clone(),
    };
    chapter2(m, ff, r)?;

    r.pb.set_message("sagittal: open-loop flights (Figures 3.1 to 3.4)");
    let duties = report_duties_pct();
    let flights = open_loop_sweep(
        &vehicle,
        &duties,
        SagittalState::report_initial(),
        &SimConfig::default(),
    )
    .context("open-loop sweep")?;
    chapter3_flights(&flights, r)?;
    let trims: Vec<Option<TrimPoint>> = duties
        .iter()
        .map(|&d| solve_trim(&vehicle, d).ok())
        .collect();
    r.pb.set_message("sagittal: uncertainty bands (Figures 3.5 to 3.7)");
    let bands = crate::report::uncertainty::reproduce_bands(m, &duties, r.out)?;
    chapter3_steady(
        &vehicle,
        &flights,
        ff,
        simulation_look(m),
        bands.as_ref(),
        r,
    )?;

    let ff_at = |d: f64| ff.iter().find(|p| (p.duty_pct - d).abs() < 1e-9);
    let rows: Vec<serde_json::Value> = flights
        .iter()
        .zip(&trims)
        .map(|(f, t)| {
            let s = f.steady;
            let reference = ff_at(f.duty_pct);
            json!({
                "duty_pct": f.duty_pct,
                "simulated": {
                    "airspeed_mps": s.airspeed_mps,
                    "aoa_deg": s.aoa_rad.to_degrees(),
                    "pitch_deg": s.pitch_rad.to_degrees(),
                    "flight_path_deg": s.flight_path_rad.to_degrees(),
                    "settled": s.settled,
                    "airspeed_spread_mps": s.airspeed_spread_mps,
                    "out_of_grid_lookups": f.outcome.out_of_grid.total(),
                },
                "free_flight": reference.map(|p| json!({
                    "airspeed_mps": p.airspeed_mps,
                    "aoa_deg": p.aoa_rad.to_degrees(),
                    "pitch_deg": p.pitch_rad.to_degrees(),
                })),
                "speed_error_mps": reference.map(|p| s.airspeed_mps - p.airspeed_mps),
                "aoa_error_deg": reference.map(|p| (s.aoa_rad - p.aoa_rad).to_degrees()),
                "pitch_error_deg": reference.map(|p| (s.pitch_rad - p.pitch_rad).to_degrees()),
                "trim": t.as_ref().map(trim_json),
            })
        })
        .collect();
    let err = |lo: f64, hi: f64| {
        flights
            .iter()
            .filter(|f| f.duty_pct >= lo && f.duty_pct <= hi)
            .filter_map(|f| {
                ff_at(f.duty_pct).map(|p| (f.steady.airspeed_mps - p.airspeed_mps).abs())
            })
            .fold(0.0_f64, f64::max)
    };
    let uncertainty = bands.as_ref().map(|(b, _)| b.json.clone());
    Ok(json!({
        "uncertainty": uncertainty,
        "model": { "name": m.name, "path": m.path, "reconstructed": m.reconstructed, "source": m.source },
        "note": if m.reconstructed { RECONSTRUCTED_NOTE } else { "" },
        "initial_condition": { "vx_mps": 0.85, "vz_mps": 0.0, "pitch_deg": 40.0, "duration_s": 15.0, "step_s": 0.001 },
        "duty_cycles": rows,
        "findings": {
            "max_speed_error_up_to_85_pct_mps": err(0.0, 85.0),
            "max_speed_error_above_85_pct_mps": err(85.0 + 1e-9, 100.0),
            "all_flights_settled": flights.iter().all(|f| f.steady.settled),
        },
    }))
}

fn chapter2(m: &LoadedModel, ff: &[FreeFlightPoint], r: &mut Report) -> Result<()> {
    r.pb.set_message("sagittal: model surfaces (Chapter 2)");
    if let Some(raw) = &m.raw {
        let closed = AeroModel::from_raw(
            &ornithopter::models::aero::RawAero {
                closed: raw.closed.clone(),
                flapping: ornithopter::models::aero::FlappingTable {
                    duty_pct: vec![0.0, 1.0],
                    values: vec![[0.0; 3]; 2],
                },
            },
            &[],
            &m.body,
            m.interpolation,
            m.policies,
        )?;
        // In the tunnel the body axis is pitched by the angle of attack against a
        // horizontal wind, so world components use theta = alpha.
        let world = |a: f64, v: f64| {
            let (f, _) = closed.forces(0.0, a, v);
            let (s, c) = a.sin_cos();
            (
                f.thrust_n * c - f.lift_n * s,
                f.thrust_n * s + f.lift_n * c,
                f.moment_nm * 1e3,
            )
        };
        let (p1, rows) = grid_surface(&closed, "Horizontal force [N]", |a, v| world(a, v).0);
        let all: Vec<Vec<f64>> = rows
            .iter()
            .map(|row| {
                let w = world(row[0].to_radians(), row[1]);
                vec![row[0], row[1], w.0, w.1, w.2]
            })
            .collect();
        let c = r.csv(
            "closed_wing_world.csv",
            "aoa_deg,airspeed_mps,horizontal_force_n,vertical_force_n,moment_nmm",
            &all,
        )?;
        r.surface("2.2", "Closed-wing horizontal force, world frame", "Aerodynamic horizontal force of the closed, stationary wings over angle of attack and wind speed, in world coordinates, weight absent (report Figure 2.2).", p1, vec![c.clone()])?;
        let (p2, _) = grid_surface(&closed, "Vertical force [N]", |a, v| world(a, v).1);
        r.surface("2.3", "Closed-wing vertical force, world frame", "Aerodynamic vertical force of the closed wings, world coordinates, weight absent (report Figure 2.3).", p2, vec![c.clone()])?;
        let (p3, _) = grid_surface(&closed, "Pitch moment [N mm]", |a, v| world(a, v).2);
        r.surface(
            "2.4",
            "Closed-wing pitch moment",
            "Aerodynamic pitch moment of the closed wings (report Figure 2.4).",
            p3,
            vec![c],
        )?;

        let fl = &raw.flapping;
        let rows: Vec<Vec<f64>> = fl
            .duty_pct
            .iter()
            .zip(&fl.values)
            .map(|(d, v)| vec![*d, v[0], v[1], v[2] * 1e3])
            .collect();
        let c = r.csv("flapping.csv", "duty_pct,thrust_n,lift_n,moment_nmm", &rows)?;
        let pts = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
        r.plot("2.5", "Flapping thrust and lift in still air", "Thrust (blue) and lift (orange) of the flapping wings in still air against duty cycle (report Figure 2.5).",
            plot("Duty cycle [%]", "Thrust and lift [N]", vec![series("Thrust", pts(1), Style::LineMarkers), series("Lift", pts(2), Style::LineMarkers)]), vec![c.clone()])?;
        r.plot("2.6", "Flapping pitch moment in still air", "Pitch moment of the flapping wings in still air against duty cycle (report Figure 2.6).",
            plot("Duty cycle [%]", "Pitch moment [N mm]", vec![series("", pts(3), Style::LineMarkers)]), vec![c])?;
    } else {
        eprintln!("note: the model is an effective table; Figures 2.2 to 2.6 and 2.12 to 2.16 need the raw tables and are skipped");
    }

    let rows: Vec<Vec<f64>> = ff
        .iter()
        .map(|p| {
            vec![
                p.duty_pct,
                p.airspeed_mps,
                p.aoa_rad.to_degrees(),
                p.pitch_rad.to_degrees(),
            ]
        })
        .collect();
    let c = r.csv(
        "free_flight.csv",
        "duty_pct,airspeed_mps,aoa_deg,pitch_deg",
        &rows,
    )?;
    let pts = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
    let p = plot(
        "Duty cycle [%]",
        "Pitch [deg]",
        vec![Series::with_look("", pts(3), looks::FREE_FLIGHT)],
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
        vec![Series::with_look("", pts(2), looks::FREE_FLIGHT)],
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
        vec![Series::with_look("", pts(1), looks::FREE_FLIGHT)],
    );
    r.plot(
        "2.11",
        "Free-flight velocity",
        "Free-flight velocity magnitude against duty cycle (report Figure 2.11).",
        p,
        vec![c],
    )?;

    if m.raw.is_some() {
        let shift_only = |i: usize| {
            matches!(
                m.corrections[i].correction,
                Correction::EquilibriumShift { .. }
            )
        };
        let initial = m.stage(|_| false).expect("raw tables present")?;
        let shifted = m.stage(shift_only).expect("raw tables present")?;
        let finale = &m.aero;
        let (d, a) = (85.0, 53f64.to_radians());
        let speeds: Vec<f64> = (0..=60).map(|i| i as f64 * 0.05).collect();
        let curve = |mm: &AeroModel| {
            speeds
                .iter()
                .map(|&v| (v, mm.forces(d, a, v).0.moment_nm * 1e3))
                .collect::<Vec<_>>()
        };
        let (c0, c1) = (curve(&initial), curve(finale));
        // The models' markers every 0.5 m/s, so the dense curves stay lines.
        let sparse = |l: Look| Look {
            marker_every: 10,
            ..l
        };
        let rows: Vec<Vec<f64>> = c0
            .iter()
            .zip(&c1)
            .map(|(p, q)| vec![p.0, p.1, q.1])
            .collect();
        let c = r.csv(
            "pitch_moment_85pct_53deg.csv",
            "airspeed_mps,original_moment_nmm,adjusted_moment_nmm",
            &rows,
        )?;
        r.plot("2.12", "Original pitch moment at 85 % duty, 53 deg", "Uncorrected total pitch moment (closed wings + flapping) at 85 % duty and 53 degrees angle of attack against wind speed: it falls as the speed rises (report Figure 2.12).",
            plot("Wind speed [m/s]", "Pitch moment [N mm]", vec![Series::with_look("", c0, sparse(looks::UNCORRECTED))]), vec![c.clone()])?;
        r.plot("2.13", "Adjusted pitch moment at 85 % duty, 53 deg", "Corrected pitch moment at the same point: the airspeed term makes it rise with speed, and the shift puts its zero at 1.3 m/s (report Figure 2.13).",
            plot("Wind speed [m/s]", "Pitch moment [N mm]", vec![Series::with_look("", c1, sparse(simulation_look(m).1))]), vec![c])?;
        let stages: [(&str, &str, &str, &AeroModel); 3] = [
            ("2.14", "Initial total pitch moment (85 % duty)", "Total pitch moment at 85 % duty before any correction (report Figure 2.14).", &initial),
            ("2.15", "Equilibrium-shifted total pitch moment (85 % duty)", "Total pitch moment after the equilibrium shift alone (report Figure 2.15; the airspeed term switched off).", &shifted),
            ("2.16", "Final adjusted total pitch moment (85 % duty)", "Total pitch moment with every correction step applied, as simulated (report Figure 2.16).", finale),
        ];
        let mut all = Vec::new();
        let mut plots = Vec::new();
        for (_, _, _, mm) in &stages {
            let (p, rows) = grid_surface(mm, "Pitch moment [N mm]", |a, v| {
                mm.forces(d, a, v).0.moment_nm * 1e3
            });
            plots.push(p);
            all.push(rows);
        }
        let rows: Vec<Vec<f64>> = (0..all[0].len())
            .map(|i| {
                vec![
                    all[0][i][0],
                    all[0][i][1],
                    all[0][i][2],
                    all[1][i][2],
                    all[2][i][2],
                ]
            })
            .collect();
        let c = r.csv(
            "pitch_moment_stages_85pct.csv",
            "aoa_deg,airspeed_mps,initial_moment_nmm,shifted_moment_nmm,final_moment_nmm",
            &rows,
        )?;
        for ((id, title, caption, _), p) in stages.iter().zip(plots) {
            r.surface(id, title, caption, p, vec![c.clone()])?;
        }
    }
    Ok(())
}

fn chapter3_flights(flights: &[SweepFlight], r: &mut Report) -> Result<()> {
    let mut rows = Vec::new();
    for f in flights {
        for s in &f.outcome.samples {
            let st = s.state;
            rows.push(vec![
                f.duty_pct,
                s.t_s,
                st.x_m,
                st.z_m,
                st.airspeed_mps(),
                st.aoa_rad().to_degrees(),
                st.theta_rad.to_degrees(),
            ]);
        }
    }
    let c = r.csv(
        "open_loop_flights.csv",
        "duty_pct,t_s,x_m,z_m,airspeed_mps,aoa_deg,pitch_deg",
        &rows,
    )?;
    let per = |f: &dyn Fn(&ornithopter::sim::Sample) -> (f64, f64)| -> Vec<Series> {
        flights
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
    v: &Vehicle,
    flights: &[SweepFlight],
    ff: &[FreeFlightPoint],
    (sim_label, sim_look): (&str, Look),
    bands: Option<&(crate::report::uncertainty::ReproduceBands, String)>,
    r: &mut Report,
) -> Result<()> {
    let rows: Vec<Vec<f64>> = flights
        .iter()
        .map(|f| {
            let s = f.steady;
            let p = ff.iter().find(|p| (p.duty_pct - f.duty_pct).abs() < 1e-9);
            vec![
                f.duty_pct,
                s.airspeed_mps,
                s.aoa_rad.to_degrees(),
                s.pitch_rad.to_degrees(),
                p.map_or(f64::NAN, |p| p.airspeed_mps),
                p.map_or(f64::NAN, |p| p.aoa_rad.to_degrees()),
                p.map_or(f64::NAN, |p| p.pitch_rad.to_degrees()),
            ]
        })
        .collect();
    let c = r.csv(
        "steady_state.csv",
        "duty_pct,sim_airspeed_mps,sim_aoa_deg,sim_pitch_deg,free_flight_airspeed_mps,free_flight_aoa_deg,free_flight_pitch_deg",
        &rows,
    )?;
    let ffp =
        |f: fn(&FreeFlightPoint) -> f64| ff.iter().map(|p| (p.duty_pct, f(p))).collect::<Vec<_>>();
    let sim = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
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
        with_band(Quantity::Aoa, cmp("Angle of attack [deg]", ffp(|p| p.aoa_rad.to_degrees()), sim(2))), band_csv(&c))?;
    r.plot("3.6", "Velocity: free flight and simulation", &format!("Steady-state velocity magnitude, free flight against simulation: within 0.3 m/s up to 85 % duty, diverging above, where the simulated speed falls and the real one rises (report Figure 3.6).{band_note}"),
        with_band(Quantity::Airspeed, cmp("Velocity [m/s]", ffp(|p| p.airspeed_mps), sim(1))), band_csv(&c))?;
    r.plot(
        "3.7",
        "Pitch: free flight and simulation",
        &format!("Steady-state pitch angle, free flight against simulation (report Figure 3.7).{band_note}"),
        with_band(Quantity::Pitch, cmp("Pitch [deg]", ffp(|p| p.pitch_rad.to_degrees()), sim(3))),
        band_csv(&c),
    )?;

    let at_ff = net_loads_at_free_flight(v, ff);
    let at_sim: Vec<_> = flights
        .iter()
        .map(|f| {
            net_loads(
                v,
                f.duty_pct,
                f.steady.aoa_rad,
                f.steady.airspeed_mps,
                f.steady.pitch_rad,
            )
        })
        .collect();
    let rows: Vec<Vec<f64>> = at_sim
        .iter()
        .map(|s| {
            let p = at_ff
                .iter()
                .find(|p| (p.duty_pct - s.duty_pct).abs() < 1e-9);
            vec![
                s.duty_pct,
                p.map_or(f64::NAN, |p| p.horizontal_n),
                p.map_or(f64::NAN, |p| p.vertical_net_n),
                p.map_or(f64::NAN, |p| p.moment_nm * 1e3),
                s.horizontal_n,
                s.vertical_net_n,
                s.moment_nm * 1e3,
            ]
        })
        .collect();
    let c = r.csv(
        "equilibrium_loads.csv",
        "duty_pct,free_flight_horizontal_n,free_flight_vertical_net_n,free_flight_moment_nmm,sim_horizontal_n,sim_vertical_net_n,sim_moment_nmm",
        &rows,
    )?;
    let col = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
    r.plot("3.8", "Horizontal force at equilibrium", "Net horizontal force from the look-up table at the free-flight equilibria (Vicon) and at the simulated ones (report Figure 3.8).",
        cmp("Forward force [N]", col(1), col(4)), vec![c.clone()])?;
    r.plot("3.9", "Vertical force at equilibrium", "Net vertical force (aerodynamic force minus weight) at the free-flight and simulated equilibria (report Figure 3.9).",
        cmp("Vertical force [N]", col(2), col(5)), vec![c.clone()])?;
    r.plot("3.10", "Pitch moment at equilibrium", "Pitch moment at the free-flight and simulated equilibria: zero in simulation, clearly non-zero in free flight above 85 % (report Figure 3.10).",
        cmp("Pitch moment [N mm]", col(3), col(6)), vec![c])?;
    Ok(())
}
