//! The control chapter of `reproduce`: the trim envelope (Figure C.1) and the
//! controller comparison (Figures C.2 to C.5) drawn, with their tables and summary
//! staged; `trim --sweep` and `control compare` draw and write the same figures and
//! tables. The flights, trims and summary are `studies::reproduce::control`'s.

use std::path::Path;

use anyhow::Result;
use ornithopter::analysis::envelope::DutyRow;
use ornithopter::analysis::trim::TrimPoint;
use ornithopter::formats::csv_rows::csv_text;
use ornithopter::formats::csv_rows::CsvRow;
use ornithopter::pipeline::LoadedModel;
use ornithopter::sim::Sample;
use ornithopter::studies::compare_request::Comparison;
use ornithopter::studies::compare_request::ComparisonRuns;
use ornithopter::studies::compare_request::HistoryRecord;
use ornithopter::studies::reproduce::control::no_equilibrium_bands;
use ornithopter::studies::reproduce::control::CompareSummary;
use ornithopter::studies::reproduce::control::ControlChapter;
use ornithopter::studies::trim_request::TrimEnvelope;
use serde_json::json;

use crate::plot::looks;
use crate::plot::write_panel_plot;
use crate::plot::LinePlot;
use crate::plot::PanelPlot;
use crate::plot::Series;
use crate::plot::Style;
use crate::plot::RECONSTRUCTED_NOTE;
use crate::report::FigureEntry;

fn note(m: &LoadedModel) -> Option<String> {
    m.reconstructed.then(|| RECONSTRUCTED_NOTE.to_string())
}

/// Stages a table in the command's output set.
fn write_table<'a, R: CsvRow + 'a>(
    path: &Path,
    rows: impl IntoIterator<Item = &'a R>,
) -> Result<()> {
    crate::output::write(path, csv_text(rows)?.as_bytes())
}

/// Draws the trim envelope's figure `{stem}` and then stages its tables,
/// `trim_envelope.csv` and `trim_flight_path.csv`, in `dir`: a figure failure must not
/// leave the tables half updated beside it.
pub fn write_trim_envelope(
    m: &LoadedModel,
    env: &TrimEnvelope,
    title: &str,
    dir: &Path,
    stem: &str,
) -> Result<()> {
    envelope_figure(m, &env.by_duty, title, &dir.join(stem))?;
    write_table(&dir.join("trim_envelope.csv"), &env.duty_records())?;
    write_table(
        &dir.join("trim_flight_path.csv"),
        &env.flight_path_records(),
    )
}

fn envelope_figure(m: &LoadedModel, rows: &[DutyRow], title: &str, stem: &Path) -> Result<()> {
    let pts = |f: &dyn Fn(&TrimPoint) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .map(|r| (r.duty_pct, r.primary().map_or(f64::NAN, f)))
            .collect()
    };
    // Duty cycles without an equilibrium are shaded in every panel, not drawn as data;
    // the duty axis spans the equilibria found, so the band shows as a strip at its edge
    // rather than taking half the figure.
    let none = no_equilibrium_bands(rows);
    // The band's legend entry is given once, in the top panel.
    let panel = |y: &str, s: Vec<(f64, f64)>, label: &str, band_label: &str| {
        let mut series = Vec::new();
        if !none.is_empty() {
            series.push(Series::bands(
                band_label,
                none.clone(),
                looks::NO_EQUILIBRIUM,
            ));
        }
        series.push(Series {
            label: label.into(),
            points: s,
            style: Style::LineMarkers,
            look: None,
        });
        LinePlot {
            x_label: "Duty cycle [%]".into(),
            y_label: y.into(),
            series,
            ..LinePlot::default()
        }
    };
    let speed = panel(
        "Airspeed [m/s]",
        pts(&|t| t.airspeed_mps),
        "Equilibrium",
        "No equilibrium claimed (outside the duty grid, or none)",
    );
    let aoa = panel(
        "Angle of attack [deg]",
        pts(&|t| t.aoa_rad.to_degrees()),
        "Angle of attack",
        "",
    );
    let gamma = panel(
        "Flight-path angle [deg]",
        pts(&|t| t.flight_path_rad.to_degrees()),
        "Flight-path angle",
        "",
    );
    let pitch = panel(
        "Pitch [deg]",
        pts(&|t| t.pitch_rad.to_degrees()),
        "Pitch",
        "",
    );
    write_panel_plot(
        &PanelPlot {
            title: title.into(),
            panels: vec![speed, aoa, gamma, pitch],
            note: note(m),
        },
        stem,
    )?;
    Ok(())
}

/// The style-table look of a built-in controller (by its name), so PID, LQR and MPC keep
/// theirs in every figure and the LQR stays visible under a coinciding MPC.
fn controller_look(name: &str) -> Option<crate::plot::Look> {
    match name {
        "PID" => Some(looks::PID),
        "LQR" => Some(looks::LQR),
        "MPC" => Some(looks::MPC),
        _ => None,
    }
}

/// Writes the comparison's table, time histories, figures and summary
/// (`control_compare.json`) into `out`; returns the figure entries (ids `C.2` to `C.5`)
/// and the summary.
pub fn write_comparison<'a>(
    m: &LoadedModel,
    c: &'a Comparison,
    runs: &'a ComparisonRuns,
    out: &Path,
) -> Result<(Vec<FigureEntry>, CompareSummary<'a>)> {
    let mut figs = Vec::new();
    for (i, (sc, rs)) in runs.tasks.iter().enumerate() {
        let id = format!("C.{}", i + 2);
        // The figure is named by its number, as every figure; the time history keeps
        // its task's name.
        let stem = crate::report::figure_stem(&id);
        let history = format!("control_{}.csv", sc.task.name());
        let tracked = |p: &Sample| sc.tracked(&p.state);
        let panel = |y: &str, f: &dyn Fn(&Sample) -> f64, with_ref: Option<f64>| {
            let mut series: Vec<Series> = rs
                .iter()
                .map(|r| Series {
                    look: controller_look(&r.controller),
                    label: format!(
                        "{}{}",
                        r.controller,
                        if r.diverged.is_some() {
                            " (diverged)"
                        } else {
                            ""
                        }
                    ),
                    points: r.samples.iter().step_by(2).map(|p| (p.t_s, f(p))).collect(),
                    style: Style::Line,
                })
                .collect();
            if let Some(rv) = with_ref {
                series.push(Series::with_look(
                    "Set-point",
                    vec![(0.0, rv), (sc.duration_s, rv)],
                    looks::SET_POINT,
                ));
            }
            LinePlot {
                x_label: "Time [s]".into(),
                y_label: y.into(),
                series,
                ..LinePlot::default()
            }
        };
        let y_label = if sc.target_z_m.is_some() {
            "Altitude z [m]"
        } else {
            "Airspeed [m/s]"
        };
        let panels = vec![
            panel(y_label, &tracked, Some(sc.reference())),
            panel("Pitch [deg]", &|p| p.state.theta_rad.to_degrees(), None),
            panel("Duty cycle [%]", &|p| p.duty_pct, None),
        ];
        let title = format!("Figure {id}: {} (PID, LQR, MPC)", sc.task.title());
        write_panel_plot(
            &PanelPlot {
                title: title.clone(),
                panels,
                note: note(m),
            },
            &out.join(&stem),
        )?;
        let lines: Vec<HistoryRecord> = rs.iter().flat_map(|r| r.history()).collect();
        write_table(&out.join(&history), &lines)?;
        let summary: Vec<String> = rs
            .iter()
            .map(|r| match (&r.diverged, &r.metrics) {
                (Some(d), _) => format!("{} diverged ({d})", r.controller),
                (None, Some(mm)) => format!(
                    "{} settles in {}",
                    r.controller,
                    mm.settling_time_s
                        .map_or("never".into(), |t| format!("{t:.2} s"))
                ),
                _ => String::new(),
            })
            .collect();
        figs.push(FigureEntry {
            id,
            title: sc.task.title().into(),
            caption: format!(
                "{}: design trim {:.2} % duty, {:.3} m/s; controllers at {:.0} Hz. {}. Table: control_compare.csv.",
                sc.task.title(),
                sc.design_trim.duty_pct,
                sc.design_trim.airspeed_mps,
                1.0 / sc.control_period_s,
                summary.join("; ")
            ),
            stem: stem.clone(),
            csv: vec![history, "control_compare.csv".into()],
        });
    }
    write_table(&out.join("control_compare.csv"), &runs.records())?;
    let summary = CompareSummary::new(m, c, runs);
    crate::output::write(
        &out.join("control_compare.json"),
        serde_json::to_string_pretty(&json!(summary))?.as_bytes(),
    )?;
    Ok((figs, summary))
}

/// The control study of `reproduce`: the trim envelope (Figure C.1) and the comparison
/// (Figures C.2 to C.5), written into `out`; returns the figures and a summary.
pub fn reproduce(m: &LoadedModel, out: &Path) -> Result<(Vec<FigureEntry>, serde_json::Value)> {
    let chapter = ControlChapter::run(m)?;
    write_trim_envelope(
        m,
        &chapter.envelope,
        "Figure C.1: Trim envelope over duty cycle",
        out,
        "figC_1",
    )?;
    let mut figs = vec![FigureEntry {
        id: "C.1".into(),
        title: "Trim envelope".into(),
        caption: "Equilibrium airspeed, angle of attack, flight-path angle and pitch over duty cycle (passively stable equilibrium where there are several), from top to bottom. Below the model's lowest duty the tables only repeat their edge values, so no equilibrium is claimed there (shaded at the left edge; trim_envelope.csv gives the reason for each duty from 0 %). trim_flight_path.csv lists the trims over commanded flight-path angles, and says where none exists.".into(),
        stem: "figC_1".into(),
        csv: vec!["trim_envelope.csv".into(), "trim_flight_path.csv".into()],
    }];
    let (f, _) = write_comparison(m, &chapter.comparison, &chapter.runs, out)?;
    figs.extend(f);
    Ok((figs, json!(chapter.summary(m))))
}
