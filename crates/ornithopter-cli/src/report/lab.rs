//! The raw-data chapter of the report: the virtual lab's logs, the report-corrected and
//! calibrated builds, the validation, Figures L.1 to L.4 and V.5 to V.10, drawn from the
//! library's chapter data.

use crate::shared::stage_build;
use std::path::Path;

use anyhow::Result;
use ornithopter::pipeline::mocap::MocapProcessing;
use ornithopter::studies::reproduce::lab::lab_logs;
use ornithopter::studies::reproduce::lab::validation_csv;
use ornithopter::studies::reproduce::lab::LabChapter;
use ornithopter::studies::reproduce::lab::ModelPoint;
use ornithopter::studies::reproduce::lab::ValidationPoint;
use ornithopter::studies::reproduce::lab::LAB_FOLDER;
use ornithopter::studies::reproduce::lab::METHODS;
use ornithopter::studies::reproduce::lab::SYNTHETIC_NOTE;
use ornithopter::studies::reproduce::sagittal::ReferenceRow;
use ornithopter::studies::validate::validation_text;

use crate::plot::looks;
use crate::plot::Look;
use crate::plot::Series;
use crate::plot::Style;
use crate::report::sagittal::table;
use crate::report::FigureEntry;
use crate::report::Figures;

fn series(label: &str, points: Vec<(f64, f64)>, style: Style) -> Series {
    Series {
        label: label.into(),
        points,
        style,
        look: None,
    }
}

/// Legend label and style-table look of a model of the validation study.
fn model_look(name: &str) -> (String, Option<Look>) {
    match name {
        "uncorrected" => ("Simulation, uncorrected".into(), Some(looks::UNCORRECTED)),
        "report" => (
            "Simulation, report-corrected".into(),
            Some(looks::REPORT_CORRECTED),
        ),
        "calibrated" => ("Simulation, calibrated".into(), Some(looks::CALIBRATED)),
        other => (format!("Simulation, {other}"), None),
    }
}

/// The raw-data part of `reproduce`: the lab's logs into `OUT/lab`, the report and
/// calibrated builds, the validation, and Figures L.1 to L.4 and V.5 to V.10. Returns
/// the figures and the summary's `validation` entry.
pub fn chapter(out: &Path) -> Result<(Vec<FigureEntry>, serde_json::Value)> {
    let lab_dir = out.join(LAB_FOLDER);
    for (name, text) in lab_logs() {
        crate::output::write(&lab_dir.join(name), text.as_bytes())?;
    }
    let c = LabChapter::from_logs(&lab_dir)?;
    for (m, b) in METHODS.iter().zip(&c.builds) {
        let file = lab_dir.join(format!("model_{}", m.as_str()));
        stage_build(&file.join("model.toml"), b)?;
    }
    // No comment line in the tables: summary.json says the lab data are synthetic
    // (docs/files.md).
    let mut f = Figures::new(out, Some(SYNTHETIC_NOTE));
    raw_figures(&mut f, &c)?;
    validation_figures(&mut f, &c)?;
    let text = validation_text(&c.validation);
    crate::output::write(&out.join("validation.txt"), text.as_bytes())?;
    Ok((f.list, serde_json::to_value(c.summary())?))
}

fn raw_figures(f: &mut Figures, ch: &LabChapter) -> Result<()> {
    let c = table(f.out, "lab_tunnel_trial_f_d80.csv", &ch.trial)?;
    let col = |g: fn(&ornithopter::studies::reproduce::lab::TrialRow) -> f64| {
        ch.trial
            .iter()
            .map(|r| (r.time_s, g(r)))
            .collect::<Vec<_>>()
    };
    f.line(
        "L.1",
        "Raw force-torque log, flapping at 80 % in still air",
        "First second of a synthetic wind-tunnel trial as the sensor logs it, in the sensor's frame (mounted upside down and turned 90 degrees): the 17.6 Hz wing beat through the mount's 35 Hz resonance, the robot's weight and the sensor's zero offset, removed later by the tare trial.",
        "Time [s]",
        "Sensor force fx, fy, fz [N]",
        vec![
            series("fx", col(|r| r.fx_n), Style::Line),
            series("fy", col(|r| r.fy_n), Style::Line),
            series("fz", col(|r| r.fz_n), Style::Line),
        ],
        &c,
    )?;
    let Some(fl) = &ch.flight else {
        return Ok(());
    };
    let c = table(f.out, "lab_flight_ff_d80_1.csv", &fl.rows)?;
    let col = |g: fn(&ornithopter::studies::reproduce::lab::FlightRow) -> f64| {
        fl.rows.iter().map(|r| (r.time_s, g(r))).collect::<Vec<_>>()
    };
    let (cut, end) = (fl.steady_start_s, fl.steady_end_s);
    let cfg = MocapProcessing::default();
    f.line(
        "L.2",
        "Motion-capture flight at 80 %: pitch and angle of attack",
        &format!(
            "Pitch and angle of attack of a synthetic 120 Hz motion-capture flight at 80 % duty, with the wing-beat oscillation and the capture noise; the steady segment runs from {cut:.2} s to {end:.2} s (dashed): the longest stretch in which the {} s moving means of speed and pitch stay within +-{} m/s and +-{} degrees (report Figure 2.8).",
            cfg.moving_mean_s,
            cfg.speed_tolerance_mps,
            cfg.pitch_tolerance_rad.to_degrees()
        ),
        "Time [s]",
        "Pitch and angle of attack [deg]",
        vec![
            series("Pitch", col(|r| r.pitch_deg), Style::Line),
            series("Angle of attack", col(|r| r.aoa_deg), Style::Line),
            Series::with_look("Steady segment", vec![(cut, 30.0), (cut, 70.0)], looks::EVENT),
            Series::with_look("", vec![(end, 30.0), (end, 70.0)], looks::EVENT),
        ],
        &c,
    )?;
    f.line(
        "L.3",
        "Motion-capture flight at 80 %: speed",
        "Speed from the smoothing differentiator (0.2 s local least-squares lines) of the same flight (report Figure 2.8).",
        "Time [s]",
        "Speed [m/s]",
        vec![
            series("Speed", col(|r| r.speed_mps), Style::Line),
            Series::with_look("Steady segment", vec![(cut, 0.6), (cut, 1.6)], looks::EVENT),
            Series::with_look("", vec![(end, 0.6), (end, 1.6)], looks::EVENT),
        ],
        &c,
    )?;
    // The table is the mean of the flights at each duty, so on a speed axis the flights'
    // markers sit under the table's; what the figure shows is how far each flight lies
    // from the table, against the speed's own spread within a flight.
    let c = table(f.out, "lab_flight_equilibria.csv", &ch.equilibria)?;
    let ff = &ch.builds[0].free_flight;
    let zero: Vec<(f64, f64)> = ff.table.iter().map(|r| (r.point.duty_pct, 0.0)).collect();
    let (spread_lo, spread_hi) = ch.speed_spread_mps;
    let table_speeds: Vec<String> = ff
        .table
        .iter()
        .map(|r| format!("{:.0} %: {:.2} m/s", r.point.duty_pct, r.point.airspeed_mps))
        .collect();
    f.line(
        "L.4",
        "Free-flight speed from the motion-capture pipeline: each flight against the table",
        &format!(
            "Equilibrium speed of every settled synthetic flight minus the free-flight table's speed at its duty cycle (markers), as the pipeline computes them (report Figure 2.11); the table is the mean of these flights (zero line). For scale, the speed's standard deviation within one flight is {:.1} to {:.1} mm/s. Table speeds: {}. Flights that never settled, not averaged: {}.",
            spread_lo * 1e3,
            spread_hi * 1e3,
            table_speeds.join(", "),
            ff.unsettled().join(", ")
        ),
        "Duty cycle [%]",
        "Flight speed minus table speed [m/s]",
        vec![
            Series::with_look("Free-flight table (mean of the flights)", zero, looks::FREE_FLIGHT),
            Series::with_look(
                "Flights",
                ch.equilibria
                    .iter()
                    .map(|r| (r.duty_pct, r.airspeed_minus_table_mps))
                    .collect(),
                looks::SINGLE_FLIGHTS,
            ),
        ],
        &c,
    )?;
    Ok(())
}

/// A quantity of a row.
type Quantity<R> = fn(&R) -> f64;

/// A figure of the validation: id, title, caption, y label, and the quantity of free
/// flight and of the models it shows.
type ValidationFigure = (
    &'static str,
    &'static str,
    &'static str,
    &'static str,
    Quantity<ReferenceRow>,
    Quantity<ModelPoint>,
);

fn validation_figures(f: &mut Figures, ch: &LabChapter) -> Result<()> {
    let names: Vec<String> = ch.validation.iter().map(|m| m.model.clone()).collect();
    let name = "validation.csv";
    crate::output::write(
        &f.out.join(name),
        validation_csv(&names, &ch.points).as_bytes(),
    )?;
    let c = name.to_string();
    let col = |g: &dyn Fn(&ValidationPoint) -> f64| {
        ch.points
            .iter()
            .map(|p| (p.free_flight.duty_pct, g(p)))
            .collect::<Vec<_>>()
    };
    let model_cols = |k: fn(&ModelPoint) -> f64| -> Vec<Series> {
        ch.validation
            .iter()
            .enumerate()
            .map(|(j, m)| {
                let (label, look) = model_look(&m.model);
                Series {
                    look,
                    ..series(&label, col(&|p| k(&p.models[j])), Style::LineMarkers)
                }
            })
            .collect()
    };
    let figs: [ValidationFigure; 3] = [
        ("V.5", "Angle of attack: free flight and the three models", "Steady-state angle of attack of free flight (pipeline output) and of the simulation with the uncorrected, report-corrected and calibrated models (report Figure 3.5).", "Angle of attack [deg]", |p| p.aoa_deg, |m| m.aoa_deg),
        ("V.6", "Velocity: free flight and the three models", "Steady-state speed: the report's model departs from free flight by more than 0.3 m/s above 85 % as in the report's Figure 3.6; the calibrated model stays within 0.1 m/s at every duty cycle.", "Velocity [m/s]", |p| p.airspeed_mps, |m| m.airspeed_mps),
        ("V.7", "Pitch: free flight and the three models", "Steady-state pitch of free flight and of the three models (report Figure 3.7).", "Pitch [deg]", |p| p.pitch_deg, |m| m.pitch_deg),
    ];
    for (id, title, cap, y, ffk, mk) in figs {
        let mut s = vec![Series::with_look(
            "Free flight (motion capture)",
            col(&|p| ffk(&p.free_flight)),
            looks::FREE_FLIGHT,
        )];
        s.extend(model_cols(mk));
        f.line(id, title, cap, "Duty cycle [%]", y, s, &c)?;
    }
    let loads: [(&str, &str, &str, &str, Quantity<ModelPoint>); 3] = [
        ("V.8", "Horizontal force at the free-flight equilibria", "Net horizontal force each model gives at the free-flight equilibria (report Figure 3.8); zero where the free-flight point is an equilibrium of the model.", "Forward force [N]", |m| m.horizontal_at_free_flight_n),
        ("V.9", "Vertical force at the free-flight equilibria", "Net vertical force (aerodynamic force minus weight) of each model at the free-flight equilibria (report Figure 3.9).", "Vertical force [N]", |m| m.vertical_net_at_free_flight_n),
        ("V.10", "Pitch moment at the free-flight equilibria", "Pitch moment of each model at the free-flight equilibria (report Figure 3.10): the report's model leaves about 1 N mm above 85 %, the calibrated one almost none.", "Pitch moment [N mm]", |m| m.moment_at_free_flight_nmm),
    ];
    for (id, title, cap, y, k) in loads {
        f.line(id, title, cap, "Duty cycle [%]", y, model_cols(k), &c)?;
    }
    Ok(())
}
