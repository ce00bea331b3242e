//! The raw-data chapter of the report: the virtual lab's logs, the report-corrected and
//! calibrated builds, the validation, Figures L.1 to L.4 and V.5 to V.10.

use crate::shared::stage_build;
use std::path::Path;

use anyhow::Result;
use ornithopter::analysis::calibrate::CorrectionMethod;
use ornithopter::analysis::calibrate::ReportOptions;
use ornithopter::lab::lab_files::lab_files;
use ornithopter::lab::virtual_lab::run_lab;
use ornithopter::lab::virtual_lab::LabOutput;
use ornithopter::lab::virtual_lab::VirtualLab;
use ornithopter::models::reference::FreeFlightPoint;
use ornithopter::models::sagittal::BodyParams;
use ornithopter::pipeline::mocap::FreeFlightResult;
use ornithopter::pipeline::mocap::MocapProcessing;
use ornithopter::pipeline::model_build::build_model;
use ornithopter::pipeline::model_build::BuildOptions;
use ornithopter::pipeline::model_build::LAB_CAMPAIGNS;
use ornithopter::pipeline::wind_tunnel::parse_trial;
use ornithopter::studies::validate::validate as run_validation;
use ornithopter::studies::validate::ModelValidation;
use serde_json::json;

use crate::plot::looks;

use crate::plot::Look;

use crate::plot::Series;

use crate::plot::Style;
use crate::report::FigureEntry;
use crate::report::Figures;

use crate::commands::lab::{validation_json, SYNTHETIC_NOTE};
use ornithopter::studies::validate::validation_text;

/// The lab's logs under `dir`, which is inside `reproduce`'s staged folder already.
fn stage_lab_inside(dir: &Path, o: &LabOutput, seed: u64) -> Result<()> {
    for (name, text) in lab_files(o, seed) {
        crate::output::write(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}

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
    let lab_dir = out.join("lab");
    let lab = VirtualLab::h2bird();
    let o = run_lab(&lab);
    stage_lab_inside(&lab_dir, &o, lab.seed)?;
    let (wt, ffd) = (
        lab_dir.join(LAB_CAMPAIGNS[0]),
        lab_dir.join(LAB_CAMPAIGNS[1]),
    );
    let mut built = Vec::new();
    for m in [CorrectionMethod::Report, CorrectionMethod::Calibrated] {
        let b = build_model(&wt, &ffd, &BuildOptions::h2bird(m))?;
        stage_build(
            &lab_dir
                .join(format!("model_{}", m.as_str()))
                .join("model.toml"),
            &b,
        )?;
        built.push(b);
    }
    let b = &built[0];
    let raw = ornithopter::models::aero::RawAero {
        closed: b.wind_tunnel.closed.clone(),
        flapping: b.wind_tunnel.flapping.clone(),
    };
    let ff = b.free_flight.points();
    let v = run_validation(
        &raw,
        &BodyParams::h2bird(),
        ornithopter::models::aero::Interpolation::Linear,
        ornithopter::models::aero::Policies::default(),
        &ff,
        &ReportOptions::default(),
    )?;
    // No comment line in the tables: summary.json says the lab data are synthetic
    // (docs/files.md).
    let mut f = Figures::new(out, Some(SYNTHETIC_NOTE));
    raw_figures(&mut f, &wt, &b.free_flight)?;
    validation_figures(&mut f, &v, &ff)?;
    crate::output::write(&out.join("validation.txt"), validation_text(&v).as_bytes())?;
    let summary = json!({
        "note": SYNTHETIC_NOTE,
        "raw_logs": "lab",
        "errors": validation_json(&v)?,
        "max_abs_speed_error_mps": v.iter().map(|m| (m.model.clone(), json!(m.max_abs_speed_error_mps()))).collect::<serde_json::Map<_, _>>(),
        "max_abs_aoa_error_deg": v.iter().map(|m| (m.model.clone(), json!(m.max_abs_aoa_error_deg()))).collect::<serde_json::Map<_, _>>(),
        "unsettled_flights": b.free_flight.unsettled(),
        "calibration": built[1].provenance.calibration,
    });
    Ok((f.list, summary))
}

fn raw_figures(f: &mut Figures, wt: &Path, ff: &FreeFlightResult) -> Result<()> {
    let trial = wt.join("trials/f_d80.csv");
    let text = ornithopter::formats::io::read_text_limited(
        &trial,
        ornithopter::formats::io::MAX_TABLE_BYTES,
    )?;
    let log = parse_trial(&trial, &text)?;
    let n = log.time_s.len().min(250);
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let fz = log.force_n[i];
            vec![
                log.time_s[i],
                fz[0],
                fz[1],
                fz[2],
                log.torque_nm[i][0] * 1e3,
            ]
        })
        .collect();
    let c = f.csv(
        "lab_tunnel_trial_f_d80.csv",
        "time_s,fx_n,fy_n,fz_n,tx_nmm",
        &rows,
    )?;
    let col = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
    f.line(
        "L.1",
        "Raw force-torque log, flapping at 80 % in still air",
        "First second of a synthetic wind-tunnel trial as the sensor logs it, in the sensor's frame (mounted upside down and turned 90 degrees): the 17.6 Hz wing beat through the mount's 35 Hz resonance, the robot's weight and the sensor's zero offset, removed later by the tare trial.",
        "Time [s]",
        "Sensor force fx, fy, fz [N]",
        vec![
            series("fx", col(1), Style::Line),
            series("fy", col(2), Style::Line),
            series("fz", col(3), Style::Line),
        ],
        &c,
    )?;
    let Some(fl) = ff
        .flights
        .iter()
        .find(|x| x.spec.flight == "ff_d80_1")
        .or_else(|| ff.flights.first())
    else {
        return Ok(());
    };
    let rows: Vec<Vec<f64>> = fl
        .samples
        .iter()
        .map(|s| {
            vec![
                s.t_s,
                s.position_m[0],
                s.position_m[1],
                s.position_m[2],
                s.speed_mps,
                s.pitch_rad.to_degrees(),
                s.aoa_rad.to_degrees(),
            ]
        })
        .collect();
    let c = f.csv(
        "lab_flight_ff_d80_1.csv",
        "time_s,x_m,y_m,z_m,speed_mps,pitch_deg,aoa_deg",
        &rows,
    )?;
    let col = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
    let (cut, end) = fl
        .segment
        .map_or((f64::NAN, f64::NAN), |g| (g.start_s, g.end_s));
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
            series("Pitch", col(5), Style::Line),
            series("Angle of attack", col(6), Style::Line),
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
            series("Speed", col(4), Style::Line),
            Series::with_look("Steady segment", vec![(cut, 0.6), (cut, 1.6)], looks::EVENT),
            Series::with_look("", vec![(end, 0.6), (end, 1.6)], looks::EVENT),
        ],
        &c,
    )?;
    // The table is the mean of the flights at each duty, so on a speed axis the flights'
    // markers sit under the table's; what the figure shows is how far each flight lies
    // from the table, against the speed's own spread within a flight.
    let table_at = |d: f64| {
        ff.table
            .iter()
            .find(|r| (r.point.duty_pct - d).abs() < 1e-9)
    };
    let rows: Vec<Vec<f64>> = ff
        .flights
        .iter()
        .filter_map(|x| {
            x.equilibrium.map(|e| {
                let diff = table_at(x.spec.duty_pct)
                    .map_or(f64::NAN, |r| e.airspeed_mps - r.point.airspeed_mps);
                vec![
                    x.spec.duty_pct,
                    e.airspeed_mps,
                    e.airspeed_std_mps,
                    e.aoa_rad.to_degrees(),
                    e.pitch_rad.to_degrees(),
                    diff,
                ]
            })
        })
        .collect();
    let c = f.csv(
        "lab_flight_equilibria.csv",
        "duty_pct,airspeed_mps,airspeed_std_mps,aoa_deg,pitch_deg,airspeed_minus_table_mps",
        &rows,
    )?;
    let zero: Vec<(f64, f64)> = ff.table.iter().map(|r| (r.point.duty_pct, 0.0)).collect();
    let (spread_lo, spread_hi) = ff
        .table
        .iter()
        .map(|r| r.airspeed_std_mps)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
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
                rows.iter().map(|r| (r[0], r[5])).collect(),
                looks::SINGLE_FLIGHTS,
            ),
        ],
        &c,
    )?;
    Ok(())
}

fn validation_figures(
    f: &mut Figures,
    v: &[ModelValidation],
    ff: &[FreeFlightPoint],
) -> Result<()> {
    let mut rows = Vec::new();
    for (i, p) in ff.iter().enumerate() {
        let mut r = vec![
            p.duty_pct,
            p.airspeed_mps,
            p.aoa_rad.to_degrees(),
            p.pitch_rad.to_degrees(),
        ];
        for m in v {
            let row = &m.rows[i];
            let s = row.simulated;
            r.push(s.map_or(f64::NAN, |s| s.airspeed_mps));
            r.push(s.map_or(f64::NAN, |s| s.aoa_rad.to_degrees()));
            r.push(s.map_or(f64::NAN, |s| s.pitch_rad.to_degrees()));
            r.push(row.loads_at_free_flight.horizontal_n);
            r.push(row.loads_at_free_flight.vertical_net_n);
            r.push(row.loads_at_free_flight.moment_nm * 1e3);
        }
        rows.push(r);
    }
    let mut header =
        String::from("duty_pct,free_flight_airspeed_mps,free_flight_aoa_deg,free_flight_pitch_deg");
    for m in v {
        for q in [
            "airspeed_mps",
            "aoa_deg",
            "pitch_deg",
            "horizontal_at_free_flight_n",
            "vertical_net_at_free_flight_n",
            "moment_at_free_flight_nmm",
        ] {
            header.push_str(&format!(",{}_{q}", m.model));
        }
    }
    let c = f.csv("validation.csv", &header, &rows)?;
    let col = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
    let model_cols = |k: usize| -> Vec<Series> {
        v.iter()
            .enumerate()
            .map(|(j, m)| {
                let (label, look) = model_look(&m.model);
                Series {
                    look,
                    ..series(&label, col(4 + 6 * j + k), Style::LineMarkers)
                }
            })
            .collect()
    };
    let figs: [(&str, &str, &str, &str, usize, usize); 3] = [
        ("V.5", "Angle of attack: free flight and the three models", "Steady-state angle of attack of free flight (pipeline output) and of the simulation with the uncorrected, report-corrected and calibrated models (report Figure 3.5).", "Angle of attack [deg]", 2, 1),
        ("V.6", "Velocity: free flight and the three models", "Steady-state speed: the report's model departs from free flight by more than 0.3 m/s above 85 % as in the report's Figure 3.6; the calibrated model stays within 0.1 m/s at every duty cycle.", "Velocity [m/s]", 1, 0),
        ("V.7", "Pitch: free flight and the three models", "Steady-state pitch of free flight and of the three models (report Figure 3.7).", "Pitch [deg]", 3, 2),
    ];
    for (id, title, cap, y, ffk, mk) in figs {
        let mut s = vec![Series::with_look(
            "Free flight (motion capture)",
            col(ffk),
            looks::FREE_FLIGHT,
        )];
        s.extend(model_cols(mk));
        f.line(id, title, cap, "Duty cycle [%]", y, s, &c)?;
    }
    let loads: [(&str, &str, &str, &str, usize); 3] = [
        ("V.8", "Horizontal force at the free-flight equilibria", "Net horizontal force each model gives at the free-flight equilibria (report Figure 3.8); zero where the free-flight point is an equilibrium of the model.", "Forward force [N]", 3),
        ("V.9", "Vertical force at the free-flight equilibria", "Net vertical force (aerodynamic force minus weight) of each model at the free-flight equilibria (report Figure 3.9).", "Vertical force [N]", 4),
        ("V.10", "Pitch moment at the free-flight equilibria", "Pitch moment of each model at the free-flight equilibria (report Figure 3.10): the report's model leaves about 1 N mm above 85 %, the calibrated one almost none.", "Pitch moment [N mm]", 5),
    ];
    for (id, title, cap, y, k) in loads {
        f.line(id, title, cap, "Duty cycle [%]", y, model_cols(k), &c)?;
    }
    Ok(())
}
