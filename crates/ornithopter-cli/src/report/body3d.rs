//! The 3-D studies of `reproduce`: simulated 3-D paths (the counterpart of the report's
//! Vicon path, Figure 2.7) and the gust response.

use std::path::Path;

use anyhow::{Context, Result};
use ornithopter::analysis::trim3d::EnvelopeRow;
use ornithopter::analysis::trim3d::EnvelopeSettings;
use ornithopter::formats::csv_rows::csv_text;
use ornithopter::models::body3d::Vehicle3d;
use ornithopter::models::yaw::DEFAULT_MIN_TURN_RADIUS_M;
use ornithopter::pipeline::LoadedModel;
use ornithopter::sim::simulate3d::Sample3d;
use ornithopter::studies::gust::GustRun;
use ornithopter::studies::reproduce::body3d::envelope_summary;
use ornithopter::studies::reproduce::body3d::Body3dChapter;
use ornithopter::studies::reproduce::body3d::Body3dError;
use ornithopter::studies::turn_radius::ManeuverEnvelope;
use ornithopter::studies::turn_radius::MinRadiusAtSpeed;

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
    let c = Body3dChapter::run(m).map_err(|e| match e {
        Body3dError::EnvelopeRefused(r) => crate::commands::control::refusal(&r),
        e => e.into(),
    })?;
    crate::output::write(
        &out.join("paths3d.csv"),
        csv_text(&c.path_rows())?.as_bytes(),
    )?;
    let path_series = |f: &dyn Fn(&Sample3d) -> (f64, f64)| -> Vec<Series> {
        (c.paths.iter())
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
            note: note(m),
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
    envelope_outputs(m, &c.vehicle, &c.envelope_settings, &c.envelope, out)?;
    figs.push(FigureEntry {
        id: "3D.2".into(),
        title: "Maneuver envelope".into(),
        caption: format!(
            "Which maneuvers are possible (report Section 5.3): for each duty cycle the tightest steady level turn of the 3-D body (the elevator trims it within +-20 degrees) and the straight climb-rate range over the elevator. The tightest level turn is {} m at 85 % duty; at 1.2 m/s the report's rule (v t_rise / (pi/2) on the 3-D heading step) gives {} m against the report's 1.07 m. envelope3d.csv and envelope3d.json hold the numbers.",
            c.tightest_turn_radius_m(85.0).map_or("none".into(), |r| format!("{r:.3}")),
            (c.envelope.at_speed.first())
                .map_or("none".into(), |s| format!("{:.3}", s.step_rule.radius_m)),
        ),
        stem: crate::report::figure_stem("3D.2"),
        csv: vec!["envelope3d.csv".into(), "envelope3d.json".into()],
    });
    let gust = &c.gust;
    crate::output::write(
        &out.join("gust_response.csv"),
        csv_text(&gust.rows())?.as_bytes(),
    )?;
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
    let panel = |y: &str, series| LinePlot {
        x_label: "Time [s]".into(),
        y_label: y.into(),
        series,
        ..LinePlot::default()
    };
    write_panel_plot(
        &PanelPlot {
            title: "Figure 3D.3: Gust response of the 85 % level trim".into(),
            panels: vec![
                panel(
                    "Altitude after an updraft [m]",
                    per(&gust.updraft, &|x| x.state.position_m[2]),
                ),
                panel(
                    "Lateral drift y after a side gust [m]",
                    per(&gust.side, &|x| x.state.position_m[1]),
                ),
                panel(
                    "Roll after a side gust [deg]",
                    per(&gust.side, &|x| x.state.euler_rad().0.to_degrees()),
                ),
            ],
            note: note(m),
        },
        &out.join("fig3d_3"),
    )?;
    let g = &gust.settings.gust;
    figs.push(FigureEntry {
        id: "3D.3".into(),
        title: "Gust response".into(),
        caption: format!(
            "The 85 % level trim flies into a MIL-F-8785C 1-cosine gust entered at {} s, ramp length {} m (rising and falling over {:.2} s at the trim speed), peak 0.3 m/s: an updraft (top) and a gust towards the left (middle, bottom). Open loop (trim duty held) and under the PID, LQR and MPC altitude holds; the on-board heading loop holds heading 0 in every flight. gust_response.csv holds the histories; summary.json the peak excursions and recovery times.",
            g.start_s,
            g.ramp_length_m,
            gust.ramp_time_s()
        ),
        stem: "fig3d_3".into(),
        csv: vec!["gust_response.csv".into()],
    });
    let (window_figs, window3d) = crate::commands::window3d::reproduce(m, out)?;
    figs.extend(window_figs);
    figs.sort_by(|a, b| a.id.cmp(&b.id));
    let mut summary = serde_json::to_value(c.summary())?;
    summary["window3d"] = window3d;
    Ok((figs, summary))
}

fn note(m: &LoadedModel) -> Option<String> {
    m.reconstructed
        .then(|| crate::plot::RECONSTRUCTED_NOTE.to_string())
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
        note: note(m),
    }
}

/// Stages the maneuver envelope `env` of `v` (made from `m` with `settings`) in `out`:
/// its CSV, its JSON and Figure 3D.2 (committed by the caller); returns the JSON.
pub fn envelope_outputs(
    m: &LoadedModel,
    v: &Vehicle3d,
    settings: &EnvelopeSettings,
    env: &ManeuverEnvelope,
    out: &Path,
) -> Result<serde_json::Value> {
    let summary = envelope_summary(m, v, settings, env);
    write_panel_plot(
        &envelope_figure(&env.rows, &env.at_speed, m),
        &out.join(crate::report::figure_stem("3D.2")),
    )
    .context("Figure 3D.2")?;
    crate::output::write(&out.join("envelope3d.csv"), csv_text(&env.rows)?.as_bytes())?;
    crate::output::write(
        &out.join("envelope3d.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}
