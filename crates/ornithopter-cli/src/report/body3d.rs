//! The 3-D studies of `reproduce`: simulated 3-D paths (the counterpart of the report's
//! Vicon path, Figure 2.7) and the gust response.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use ornithopter::analysis::trim::solve_trim;
use ornithopter::analysis::trim3d::EnvelopeRow;
use ornithopter::analysis::trim3d::Trim3d;
use ornithopter::analysis::trim3d::ELEVATOR_RANGE_RAD;
use ornithopter::formats::csv_rows::csv_text;
use ornithopter::models::body3d::Input3d;
use ornithopter::models::body3d::State3d;
use ornithopter::models::body3d::Vehicle3d;
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::wind::Gust;
use ornithopter::models::wind::WindField;
use ornithopter::models::yaw::DEFAULT_MIN_TURN_RADIUS_M;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::LoadedModel;
use ornithopter::sim::simulate3d::simulate3d;
use ornithopter::sim::simulate3d::Sample3d;
use ornithopter::sim::simulate3d::Sim3dConfig;
use ornithopter::studies::gust::gust_study;
use ornithopter::studies::gust::GustRun;
use ornithopter::studies::gust::GustSettings;
use ornithopter::studies::turn_radius::ManeuverEnvelope;
use ornithopter::studies::turn_radius::ManeuverEnvelopeRequest;
use ornithopter::studies::turn_radius::MinRadiusAtSpeed;
use serde_json::json;

use crate::plot::looks;

use crate::plot::family_look;

use crate::plot::write_panel_plot;

use crate::plot::Line;
use crate::plot::LinePlot;
use crate::plot::Look;
use crate::plot::Marker;

use crate::plot::PanelPlot;

use crate::plot::Series;
use crate::report::FigureEntry;

/// One flight of the path figure.
pub struct Flight3d {
    /// Legend label.
    pub label: String,
    /// The recorded samples.
    pub samples: Vec<Sample3d>,
}

fn vehicles(m: &LoadedModel) -> (Vehicle, Vehicle3d) {
    (
        Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        },
        Vehicle3d::with_default_lateral(m.body, m.aero.clone()),
    )
}

/// The path figure's flights: a 90-degree right turn from the 85 % trim, a climbing
/// right turn at 100 % and a descending left turn at 70 % from the report's hand launch
/// (0.85 m/s level, 40 degrees pitch); heading steps at 0.5 s, 5 s each.
pub fn path_flights(m: &LoadedModel) -> Result<Vec<Flight3d>> {
    let (v2, v3) = vehicles(m);
    let trim = solve_trim(&v2, 85.0).context("the 85 % trim of the 3-D path figure")?;
    let k = v3.heading.k;
    let launch = SagittalState::report_initial();
    let cases = [
        ("85 % from trim, 90 deg right", 85.0, trim.state(), 90.0_f64),
        ("100 % from launch, 90 deg right", 100.0, launch, 90.0),
        ("70 % from launch, 90 deg left", 70.0, launch, -90.0),
    ];
    let cfg = Sim3dConfig {
        duration_s: 5.0,
        record_every_s: 0.02,
        ..Sim3dConfig::default()
    };
    cases
        .iter()
        .map(|&(label, duty, init, turn_deg)| {
            let command = turn_deg.to_radians() / k;
            let mut pilot = |t: f64, _s: &State3d| {
                Ok(Input3d {
                    duty_pct: duty,
                    heading_command_rad: if t >= 0.5 { command } else { 0.0 },
                    elevator_rad: 0.0,
                })
            };
            let out = simulate3d(
                &v3,
                &mut pilot,
                State3d::from_sagittal(&init),
                &WindField::calm(),
                &cfg,
            )
            .with_context(|| format!("3-D flight `{label}`"))?;
            Ok(Flight3d {
                label: label.to_string(),
                samples: out.samples,
            })
        })
        .collect()
}

fn flights_csv(flights: &[Flight3d]) -> String {
    let mut s = String::from(
        "flight,t_s,x_m,y_m,z_m,roll_deg,pitch_deg,heading_deg,airspeed_mps,sideslip_deg\n",
    );
    for f in flights {
        for x in &f.samples {
            let (roll, pitch, _) = x.state.euler_rad();
            let p = x.state.position_m;
            let _ = writeln!(
                s,
                "\"{}\",{:.3},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{:.4},{:.3}",
                f.label,
                x.t_s,
                p[0],
                p[1],
                p[2],
                roll.to_degrees(),
                pitch.to_degrees(),
                x.aux.heading_rad.to_degrees(),
                x.aux.airspeed_mps,
                x.aux.sideslip_rad.to_degrees()
            );
        }
    }
    s
}

fn gust_csv(runs: &[(&str, Vec<GustRun>)]) -> String {
    let mut s = String::from("gust,controller,t_s,z_m,y_m,roll_deg,heading_deg,airspeed_mps\n");
    for (gust, rs) in runs {
        for r in rs {
            for x in &r.samples {
                let (roll, _, _) = x.state.euler_rad();
                let _ = writeln!(
                    s,
                    "{gust},{},{:.3},{:.5},{:.5},{:.4},{:.5},{:.4}",
                    r.controller,
                    x.t_s,
                    x.state.position_m[2],
                    x.state.position_m[1],
                    roll.to_degrees(),
                    x.aux.heading_rad.to_degrees(),
                    x.aux.airspeed_mps
                );
            }
        }
    }
    s
}

/// The top view of Figure 3D.1, from `(right, forward)` points: forward up the page and
/// the vehicle's right to the right, as seen from above, so the paths (a few metres
/// forward, several to either side) fill the wide panel at equal scales instead of
/// being squeezed into a tall narrow strip of it.
fn top_view(series: Vec<Series>) -> LinePlot {
    LinePlot {
        x_label: "Right (-y) [m]".into(),
        y_label: "Forward (x) [m]".into(),
        series,
        equal_aspect: true,
        ..LinePlot::default()
    }
}

fn controller_look(name: &str, i: usize) -> crate::plot::Look {
    match name {
        "PID" => looks::PID,
        "LQR" => looks::LQR,
        "MPC" => looks::MPC,
        _ => family_look(i),
    }
}

/// The 3-D figures, their CSV and the summary numbers.
pub fn reproduce(m: &LoadedModel, out: &Path) -> Result<(Vec<FigureEntry>, serde_json::Value)> {
    let flights = path_flights(m)?;
    crate::output::write(&out.join("paths3d.csv"), flights_csv(&flights).as_bytes())?;
    let path_series = |f: &dyn Fn(&Sample3d) -> (f64, f64)| -> Vec<Series> {
        flights
            .iter()
            .enumerate()
            .map(|(i, fl)| {
                Series::with_look(
                    fl.label.clone(),
                    fl.samples.iter().map(f).collect(),
                    family_look(i),
                )
            })
            .collect()
    };
    let top = top_view(path_series(&|s| {
        (-s.state.position_m[1], s.state.position_m[0])
    }));
    let side = LinePlot {
        x_label: "Time [s]".into(),
        y_label: "Altitude z (up) [m]".into(),
        series: path_series(&|s| (s.t_s, s.state.position_m[2])),
        ..LinePlot::default()
    };
    let bank = LinePlot {
        x_label: "Time [s]".into(),
        y_label: "Roll (bank) [deg]".into(),
        series: path_series(&|s| (s.t_s, s.state.euler_rad().0.to_degrees())),
        ..LinePlot::default()
    };
    write_panel_plot(
        &PanelPlot {
            title: "Figure 3D.1: Simulated 3-D paths (top view, altitude, bank)".into(),
            panels: vec![top, side, bank],
            note: m
                .reconstructed
                .then(|| crate::plot::RECONSTRUCTED_NOTE.to_string()),
        },
        &out.join("fig3d_1"),
    )?;
    let mut figs = vec![FigureEntry {
        id: "3D.1".into(),
        title: "Simulated 3-D paths".into(),
        caption: "Three flights of the 3-D body, 5 s each, with a heading-command step at 0.5 s: a 90-degree right turn from the 85 % level trim, a climbing right turn at 100 % and a descending left turn at 70 % from the report's hand launch (0.85 m/s level, 40 degrees pitch). Top view (equal scales; forward up, the vehicle's right to the right), altitude and bank angle against time. The simulated counterpart of the report's Vicon path (Figure 2.7); paths3d.csv holds the paths and attitudes.".into(),
        stem: "fig3d_1".into(),
        csv: vec!["paths3d.csv".into()],
    }];

    let (v2, v3) = vehicles(m);
    let (envelope, _) = envelope_outputs(m, &v3, out)?;
    let (envelope_rows, at_speed) = (&envelope.rows, &envelope.at_speed);
    let radius_at = |duty: f64| {
        envelope_rows
            .iter()
            .find(|r| (r.duty_pct - duty).abs() < 1e-9)
            .and_then(|r| r.tightest_turn.as_ref())
            .and_then(|t| t.turn_radius_m)
    };
    figs.push(FigureEntry {
        id: "3D.2".into(),
        title: "Maneuver envelope".into(),
        caption: format!(
            "Which maneuvers are possible (report Section 5.3): for each duty cycle the tightest steady level turn of the 3-D body (the elevator trims it within +-20 degrees) and the straight climb-rate range over the elevator. The tightest level turn is {} m at 85 % duty; at 1.2 m/s the report's rule (v t_rise / (pi/2) on the 3-D heading step) gives {} m against the report's 1.07 m. envelope3d.csv and envelope3d.json hold the numbers.",
            radius_at(85.0).map_or("none".into(), |r| format!("{r:.3}")),
            at_speed
                .first()
                .map_or("none".into(), |s| format!("{:.3}", s.step_rule.radius_m)),
        ),
        stem: crate::report::figure_stem("3D.2"),
        csv: vec!["envelope3d.csv".into(), "envelope3d.json".into()],
    });
    let settings = GustSettings::default();
    let updraft = gust_study(&v2, &v3, &settings)?;
    let side_settings = GustSettings {
        gust: Gust {
            amplitude_mps: [0.0, 0.3, 0.0],
            ..settings.gust
        },
        ..settings.clone()
    };
    let side_gust = gust_study(&v2, &v3, &side_settings)?;
    let runs = [("updraft", updraft), ("side", side_gust)];
    crate::output::write(&out.join("gust_response.csv"), gust_csv(&runs).as_bytes())?;
    let per = |rs: &[GustRun], f: &dyn Fn(&Sample3d) -> f64| -> Vec<Series> {
        rs.iter()
            .enumerate()
            .map(|(i, r)| {
                Series::with_look(
                    crate::plot::sentence_case(r.controller),
                    r.samples.iter().map(|x| (x.t_s, f(x))).collect(),
                    controller_look(r.controller, i),
                )
            })
            .collect()
    };
    let g = &settings.gust;
    write_panel_plot(
        &PanelPlot {
            title: "Figure 3D.3: Gust response of the 85 % level trim".into(),
            panels: vec![
                LinePlot {
                    x_label: "Time [s]".into(),
                    y_label: "Altitude after an updraft [m]".into(),
                    series: per(&runs[0].1, &|x| x.state.position_m[2]),
                    ..LinePlot::default()
                },
                LinePlot {
                    x_label: "Time [s]".into(),
                    y_label: "Lateral drift y after a side gust [m]".into(),
                    series: per(&runs[1].1, &|x| x.state.position_m[1]),
                    ..LinePlot::default()
                },
                LinePlot {
                    x_label: "Time [s]".into(),
                    y_label: "Roll after a side gust [deg]".into(),
                    series: per(&runs[1].1, &|x| x.state.euler_rad().0.to_degrees()),
                    ..LinePlot::default()
                },
            ],
            note: m
                .reconstructed
                .then(|| crate::plot::RECONSTRUCTED_NOTE.to_string()),
        },
        &out.join("fig3d_3"),
    )?;
    figs.push(FigureEntry {
        id: "3D.3".into(),
        title: "Gust response".into(),
        caption: format!(
            "The 85 % level trim flies into a MIL-F-8785C 1-cosine gust entered at {} s, ramp length {} m (rising and falling over {:.2} s at the trim speed), peak 0.3 m/s: an updraft (top) and a gust towards the left (middle, bottom). Open loop (trim duty held) and under the PID, LQR and MPC altitude holds; the on-board heading loop holds heading 0 in every flight. gust_response.csv holds the histories; summary.json the peak excursions and recovery times.",
            g.start_s,
            g.ramp_length_m,
            2.0 * g.ramp_length_m / 1.3
        ),
        stem: "fig3d_3".into(),
        csv: vec!["gust_response.csv".into()],
    });
    let summary_runs = |rs: &[GustRun]| -> Vec<serde_json::Value> {
        rs.iter()
            .map(|r| {
                json!({
                    "controller": r.controller,
                    "peak_altitude_excursion_m": r.peak_altitude_excursion_m,
                    "peak_heading_excursion_deg": r.peak_heading_excursion_rad.to_degrees(),
                    "peak_roll_deg": r.peak_roll_rad.to_degrees(),
                    "peak_lateral_drift_m": r.peak_lateral_drift_m,
                    "recovery_time_s": r.recovery_time_s,
                    "final_altitude_m": r.final_altitude_m,
                })
            })
            .collect()
    };
    let final_heading: Vec<serde_json::Value> = flights
        .iter()
        .map(|f| {
            let last = f.samples.last();
            json!({
                "flight": f.label,
                "final_heading_deg": last.map(|x| x.aux.heading_rad.to_degrees()),
                "peak_roll_deg": f.samples.iter().map(|x| x.state.euler_rad().0.abs().to_degrees()).fold(0.0, f64::max),
            })
        })
        .collect();
    let (window_figs, window3d) = crate::commands::window3d::reproduce(m, out)?;
    figs.extend(window_figs);
    figs.sort_by(|a, b| a.id.cmp(&b.id));
    Ok((
        figs,
        json!({
            "window3d": window3d,
            "min_turn_radius_at_1_2_mps": at_speed.iter().map(|s| json!({
                "duty_pct": s.duty_pct,
                "step_rule_radius_m": s.step_rule.radius_m,
                "step_rule_rise_time_s": s.step_rule.rise_time_s,
                "tightest_level_turn_radius_m": s.tightest_turn.as_ref().and_then(|t| t.turn_radius_m),
                "report_m": 1.07,
            })).collect::<Vec<_>>(),
            "paths": final_heading,
            "gust": {
                "settings": {
                    "start_s": g.start_s, "ramp_length_m": g.ramp_length_m,
                    "peak_mps": 0.3, "duty_pct": settings.duty_pct,
                    "duration_s": settings.duration_s, "recovery_band_m": settings.recovery_band_m,
                },
                "updraft": summary_runs(&runs[0].1),
                "side": summary_runs(&runs[1].1),
            },
        }),
    ))
}

/// A 3-D trim as JSON with file units.
pub fn trim3d_json(t: &Trim3d) -> serde_json::Value {
    // Through a `Value`, so the keys come out in its (alphabetical) order.
    json!(t.in_file_units())
}

/// Figure 3D.2: the tightest level turn and the climb-rate range against duty.
fn envelope_figure(
    rows: &[EnvelopeRow],
    at_speed: &[MinRadiusAtSpeed],
    m: &LoadedModel,
) -> PanelPlot {
    let pts = |f: &dyn Fn(&EnvelopeRow) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| f(r).map(|y| (r.duty_pct, y)))
            .collect()
    };
    // The report's radius is drawn across the duty cycles swept, so the axis spans them.
    let duties = (
        rows.iter()
            .map(|r| r.duty_pct)
            .fold(f64::INFINITY, f64::min),
        rows.iter()
            .map(|r| r.duty_pct)
            .fold(f64::NEG_INFINITY, f64::max),
    );
    let mut radius = vec![Series::with_look(
        "Tightest steady level turn",
        pts(&|r| r.tightest_turn.as_ref().and_then(|t| t.turn_radius_m)),
        looks::FITTED,
    )];
    radius.push(Series::with_look(
        "The report's r_min = 1.07 m (at 1.2 m/s)",
        vec![
            (duties.0, DEFAULT_MIN_TURN_RADIUS_M),
            (duties.1, DEFAULT_MIN_TURN_RADIUS_M),
        ],
        looks::SET_POINT,
    ));
    radius.push(Series::with_look(
        "Step rule v t_rise / (pi/2) at 1.2 m/s (3-D step)",
        at_speed
            .iter()
            .map(|s| (s.duty_pct, s.step_rule.radius_m))
            .collect(),
        Look {
            line: Line::None,
            marker: Marker::HollowCircle,
            marker_size: 7,
            ..looks::REFERENCE
        },
    ));
    radius.push(Series::with_look(
        "Tightest level turn at the 1.2 m/s trim duty",
        at_speed
            .iter()
            .filter_map(|s| {
                s.tightest_turn
                    .as_ref()
                    .and_then(|t| t.turn_radius_m)
                    .map(|r| (s.duty_pct, r))
            })
            .collect(),
        Look {
            line: Line::None,
            marker: Marker::Diamond,
            marker_size: 6,
            ..looks::CALIBRATED
        },
    ));
    let climb = vec![
        Series::with_look(
            "Highest climb rate, elevator within +-20 deg",
            pts(&|r| Some(r.max_climb.climb_rate_mps)),
            looks::LQR,
        ),
        Series::with_look(
            "Elevator at trim (0 deg)",
            pts(&|r| Some(r.straight.climb_rate_mps)),
            looks::REFERENCE,
        ),
        Series::with_look(
            "Lowest climb rate, elevator within +-20 deg",
            pts(&|r| Some(r.min_climb.climb_rate_mps)),
            looks::MPC,
        ),
    ];
    PanelPlot {
        title: "Figure 3D.2: Maneuver envelope of the 3-D body against duty cycle".into(),
        panels: vec![
            LinePlot {
                x_label: "Duty cycle [%]".into(),
                y_label: "Tightest turn radius [m]".into(),
                series: radius,
                ..LinePlot::default()
            },
            LinePlot {
                x_label: "Duty cycle [%]".into(),
                y_label: "Straight climb rate [m/s]".into(),
                series: climb,
                ..LinePlot::default()
            },
        ],
        note: m
            .reconstructed
            .then(|| crate::plot::RECONSTRUCTED_NOTE.to_string()),
    }
}

/// Computes the maneuver envelope and stages its CSV, JSON and Figure 3D.2 in `out`
/// (committed by the caller); returns the envelope and the JSON summary.
pub fn envelope_outputs(
    m: &LoadedModel,
    v: &Vehicle3d,
    out: &Path,
) -> Result<(ManeuverEnvelope, serde_json::Value)> {
    let request = ManeuverEnvelopeRequest::default();
    let env = (request.check(v))
        .map_err(|e| crate::commands::control::refusal(&e))?
        .run(v)?;
    let (rows, at_speed) = (&env.rows, &env.at_speed);
    let summary = json!({
        "model": m.name,
        "reconstructed": m.reconstructed,
        "model_source": m.source,
        "lateral_parameters": v.lateral,
        "heading_model": v.heading,
        "settings": request.settings,
        "elevator_range_deg": ELEVATOR_RANGE_RAD.to_degrees(),
        "min_turn_radius": "tightest steady level turn (flight-path angle 0) at the duty, the elevator trimming it within +-20 deg; right turns (left turns mirror them)",
        "climb_rate": "straight flight at the duty over the elevator range +-20 deg (where the trim stays inside the table's grid)",
        "report_min_turn_radius_m": DEFAULT_MIN_TURN_RADIUS_M,
        "min_turn_radius_at_1_2_mps": at_speed.iter().map(MinRadiusAtSpeed::in_file_units).collect::<Vec<_>>(),
        "rows": rows.iter().map(EnvelopeRow::in_file_units).collect::<Vec<_>>(),
    });
    write_panel_plot(
        &envelope_figure(rows, at_speed, m),
        &out.join(crate::report::figure_stem("3D.2")),
    )
    .context("Figure 3D.2")?;
    crate::output::write(&out.join("envelope3d.csv"), csv_text(rows)?.as_bytes())?;
    crate::output::write(
        &out.join("envelope3d.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok((env, summary))
}
