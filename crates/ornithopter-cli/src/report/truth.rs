//! The blade-element truth: `lab generate --truth blade-element`, the
//! bundled second data set (`data generate --truth blade-element`) and the comparison
//! section of `reproduce` (Figures T.1 to T.8).

use std::path::Path;

use anyhow::Result;
use clap::ValueEnum;
use ornithopter::analysis::calibrate::CorrectionMethod;
use ornithopter::lab::lab_files::lab_files_labelled;
use ornithopter::lab::truth_lab::run_truth_lab;
use ornithopter::lab::truth_lab::TruthLab;
use ornithopter::models::sagittal::BodyParams;
use ornithopter::models::truth::WingDrive;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::model_build::build_model;
use ornithopter::pipeline::model_build::BuildOptions;
use ornithopter::pipeline::model_build::LAB_CAMPAIGNS;
use ornithopter::studies::truth_bundle::comparison_csv;
use ornithopter::studies::truth_bundle::h2bird_truth_bundle;
use ornithopter::studies::truth_bundle::truth_log_label;
use ornithopter::studies::truth_bundle::truth_study;
use ornithopter::studies::truth_compare::time_histories;
use ornithopter::studies::truth_compare::truth_loads;
use ornithopter::studies::truth_compare::HistorySample;
use ornithopter::studies::truth_compare::TruthComparison;
use ornithopter::studies::truth_compare::TruthFlightOptions;
use ornithopter::studies::validate::ModelValidation;
use serde_json::json;

use crate::plot::looks;
use crate::plot::LinePlot;
use crate::plot::Look;
use crate::plot::Series;
use crate::plot::Style;
use crate::report::FigureEntry;
use crate::report::Figures;

/// Footnote of every figure made from the blade-element truth.
pub const TRUTH_NOTE: &str =
    "SYNTHETIC: blade-element H2Bird (docs/truth.md) and models built from its virtual-lab logs, not real data";

/// The true vehicle of the virtual lab.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TruthArg {
    /// The reconstructed H2Bird whose averaged forces reproduce the report (default).
    Reconstructed,
    /// The blade-element H2Bird from first principles (docs/truth.md).
    BladeElement,
}

/// `lab generate --truth blade-element`.
pub fn generate(out: &Path, seed: u64) -> Result<()> {
    let lab = TruthLab {
        seed,
        ..TruthLab::h2bird()
    };
    let pb = crate::progress::spinner(
        "flying the blade-element H2Bird's tunnel trials and free flights",
    );
    let o = run_truth_lab(&lab);
    pb.finish_and_clear();
    let dirs = crate::output::stage_lab_files(out, lab_files_labelled(&o, &truth_log_label(seed)))?;
    println!(
        "wrote {} wind-tunnel trials and {} free flights of the blade-element H2Bird (SYNTHETIC, seed {seed}) to {}",
        o.trials.len(),
        o.flights.len(),
        dirs.iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(" and ")
    );
    Ok(())
}

/// `data generate --truth blade-element`: the second bundled data set.
pub fn generate_bundle(out: &Path) -> Result<()> {
    let scratch =
        std::env::temp_dir().join(format!("ornithopter-truth-bundle-{}", std::process::id()));
    crate::output::register_scratch(&scratch);
    let pb = crate::progress::spinner(
        "the blade-element H2Bird's campaigns, the pipeline and the comparison",
    );
    let files = h2bird_truth_bundle(&scratch);
    pb.finish_and_clear();
    let _ = std::fs::remove_dir_all(&scratch);
    crate::output::forget_scratch(&scratch);
    let files = files?;
    let refs: Vec<(String, &str)> = files.iter().map(|(n, t)| (n.clone(), t.as_str())).collect();
    let written = crate::output::stage_files(out, &refs)?;
    crate::output::commit()?;
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// A table of a truth figure with its JSON sidecar saying it is synthetic.
fn synthetic_csv(
    f: &Figures,
    name: &str,
    header: &[&str],
    rows: &[Vec<f64>],
    what: &str,
) -> Result<String> {
    let name = f.csv(name, &header.join(","), rows)?;
    let side = json!({
        "synthetic": true,
        "label": TRUTH_NOTE,
        "content": what,
        "generated_by": format!("ornithopter {} reproduce", env!("CARGO_PKG_VERSION")),
    });
    crate::output::write(
        &f.out.join(format!("{name}.json")),
        (serde_json::to_string_pretty(&side)? + "\n").as_bytes(),
    )?;
    Ok(name)
}

/// The style-table look of a table model, by its name in the comparison.
fn model_look(model: &str) -> Look {
    match model {
        "uncorrected" => looks::UNCORRECTED,
        "report" => looks::REPORT_CORRECTED,
        "calibrated" => looks::CALIBRATED,
        _ => looks::HELD_OUT,
    }
}

fn panel(x: &str, y: &str, series: Vec<Series>) -> LinePlot {
    LinePlot {
        x_label: x.into(),
        y_label: y.into(),
        series,
        ..LinePlot::default()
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

fn models(c: &TruthComparison) -> Vec<&ModelValidation> {
    let mut m: Vec<&ModelValidation> = c.models.iter().collect();
    if let Some(h) = &c.held_out {
        m.push(h);
    }
    m
}

/// The report-corrected model's speed error per duty, and the first duty where it
/// exceeds 0.3 m/s in magnitude (or a flight failed).
pub fn report_speed_errors(c: &TruthComparison) -> (Vec<(f64, Option<f64>)>, Option<f64>) {
    let Some(r) = c.models.iter().find(|m| m.model == "report") else {
        return (Vec::new(), None);
    };
    let e: Vec<(f64, Option<f64>)> = r
        .rows
        .iter()
        .map(|x| (x.duty_pct, x.speed_error_mps))
        .collect();
    let first = e
        .iter()
        .find(|(_, v)| v.is_none_or(|v| v.abs() > 0.3))
        .map(|(d, _)| *d);
    (e, first)
}

/// The comparison section of `reproduce`: the blade-element lab's logs into
/// `OUT/truth_lab`, the report and calibrated builds, the comparison and Figures T.1 to
/// T.8. Returns the figures and the summary's `blade_element_truth` entry.
pub fn reproduce(out: &Path) -> Result<(Vec<FigureEntry>, serde_json::Value)> {
    let lab_dir = out.join("truth_lab");
    let lab = TruthLab::h2bird();
    let o = run_truth_lab(&lab);
    for (name, text) in lab_files_labelled(&o, &truth_log_label(lab.seed)) {
        crate::output::write(&lab_dir.join(name), text.as_bytes())?;
    }
    let (report_build, c) = truth_study(&lab, &lab_dir)?;
    crate::shared::stage_build(
        &lab_dir.join("model_report").join("model.toml"),
        &report_build,
    )?;
    let cal = build_model(
        &lab_dir.join(LAB_CAMPAIGNS[0]),
        &lab_dir.join(LAB_CAMPAIGNS[1]),
        &BuildOptions::h2bird(CorrectionMethod::Calibrated),
    )?;
    crate::shared::stage_build(&lab_dir.join("model_calibrated").join("model.toml"), &cal)?;
    let (csv, side) = comparison_csv(&c, lab.seed);
    crate::output::write(&out.join("truth_comparison.csv"), csv.as_bytes())?;
    crate::output::write(&out.join("truth_comparison.csv.json"), side.as_bytes())?;
    let mut f = Figures::new(out, Some(TRUTH_NOTE));
    steady_figures(&mut f, &c)?;
    let report_vehicle = Vehicle {
        body: BodyParams::h2bird(),
        aero: report_build.aero.clone(),
    };
    for (id, d) in [("T.6", 85.0), ("T.7", 100.0)] {
        history_figure(&mut f, &lab, &report_vehicle, id, d)?;
    }
    thrust_figure(&mut f, &lab, &c)?;
    let (errs, first) = report_speed_errors(&c);
    let summary = json!({
        "note": TRUTH_NOTE,
        "raw_logs": "truth_lab",
        "report_speed_error_mps": errs.iter().map(|(d, e)| json!({"duty_pct": d, "speed_error_mps": e})).collect::<Vec<_>>(),
        "report_first_duty_over_0_3_mps": first,
        "truth_pitch_damping_per_s": c.duties.iter().map(|d| json!({"duty_pct": d.truth.duty_pct, "total": d.pitch_damping_per_s, "wings": d.wing_pitch_damping_per_s})).collect::<Vec<_>>(),
        "truth_wing_yaw_damping_nmm_s_per_rad": c.duties.iter().map(|d| json!({"duty_pct": d.truth.duty_pct, "wings": d.wing_yaw_damping_nms * 1e3})).collect::<Vec<_>>(),
        "table_pitch_damping_per_s": c.table_pitch_damping_per_s,
        "report_min_stable_pitch_damping_per_s": c.duties.iter().zip(&c.report_min_stable_pitch_damping_per_s).map(|(d, m)| json!({"duty_pct": d.truth.duty_pct, "min_stable_per_s": m})).collect::<Vec<_>>(),
        "thrust_exponent_truth": c.thrust_exponent_truth,
        "thrust_exponent_measured": c.thrust_exponent_measured,
        "max_abs_speed_error_mps": models(&c).iter().map(|m| (m.model.clone(), json!(m.max_abs_speed_error_mps()))).collect::<serde_json::Map<_, _>>(),
        "max_abs_aoa_error_deg": models(&c).iter().map(|m| (m.model.clone(), json!(m.max_abs_aoa_error_deg()))).collect::<serde_json::Map<_, _>>(),
        "held_out_fit_duties_pct": c.held_out_fit_duties_pct,
        "held_out_error": c.held_out_error,
        "comparison_csv": "truth_comparison.csv",
    });
    Ok((f.list, summary))
}

fn steady_figures(f: &mut Figures, c: &TruthComparison) -> Result<()> {
    let ms = models(c);
    let mut header: Vec<String> = [
        "duty_pct",
        "truth_airspeed_mps",
        "truth_aoa_deg",
        "truth_pitch_deg",
        "truth_pitch_damping_per_s",
        "truth_wing_pitch_damping_per_s",
        "interaction_thrust_n",
        "interaction_lift_n",
        "interaction_moment_nmm",
    ]
    .map(String::from)
    .to_vec();
    for m in &ms {
        let n = m.model.replace(", held out", "_held_out");
        for q in [
            "airspeed_mps",
            "aoa_deg",
            "pitch_deg",
            "moment_at_truth_nmm",
        ] {
            header.push(format!("{n}_{q}"));
        }
    }
    let rows: Vec<Vec<f64>> = c
        .duties
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let t = &d.truth;
            let mut r = vec![
                t.duty_pct,
                t.airspeed_mps,
                t.aoa_rad.to_degrees(),
                t.pitch_rad.to_degrees(),
                d.pitch_damping_per_s,
                d.wing_pitch_damping_per_s,
                d.interaction[0],
                d.interaction[1],
                d.interaction[2] * 1e3,
            ];
            for m in &ms {
                let row = &m.rows[i];
                let s = row.simulated;
                r.push(s.map_or(f64::NAN, |s| s.airspeed_mps));
                r.push(s.map_or(f64::NAN, |s| s.aoa_rad.to_degrees()));
                r.push(s.map_or(f64::NAN, |s| s.pitch_rad.to_degrees()));
                r.push(row.loads_at_free_flight.moment_nm * 1e3);
            }
            r
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    let csv = synthetic_csv(
        f,
        "truth_steady.csv",
        &h,
        &rows,
        "steady states of the blade-element truth and of the table models built from its logs, per duty",
    )?;
    let col = |k: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .filter(|r| r[k].is_finite())
            .map(|r| (r[0], r[k]))
            .collect()
    };
    // A model that settles at no duty cycle has no steady state to compare: the means
    // of its last 3 s (a tumbling flight: speeds up to 5 m/s, pitch angles of thousands
    // of degrees) run off the scale, marked at its edge, instead of setting it.
    let unsettled: Vec<bool> = ms
        .iter()
        .map(|m| m.rows.iter().all(|r| r.status != "settled"))
        .collect();
    let model_series = |k: usize| -> Vec<Series> {
        ms.iter()
            .enumerate()
            .map(|(j, m)| {
                let label = if unsettled[j] {
                    format!("Table model, {}: settles at no duty (off scale)", m.model)
                } else {
                    format!("Table model, {}", m.model)
                };
                Series::with_look(label, col(9 + 4 * j + k), model_look(&m.model))
            })
            .collect()
    };
    // What a caption says of the models left off the scale: their values, for the record.
    let off_scale_note = |k: usize, unit: &str| -> String {
        let parts: Vec<String> = ms
            .iter()
            .enumerate()
            .filter(|&(j, _)| unsettled[j])
            .filter_map(|(j, m)| {
                let v: Vec<f64> = col(9 + 4 * j + k).iter().map(|p| p.1).collect();
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                v.first().map(|_| {
                    format!(
                        " The {} table model settles at no duty cycle (it tumbles): the means of its last 3 s, {lo:.2} to {hi:.2} {unit}, lie off the scale, marked by triangles at its edge (truth_steady.csv holds them).",
                        m.model
                    )
                })
            })
            .collect();
        parts.concat()
    };
    for (id, title, cap, y, tk, mk, unit) in [
        ("T.1", "Velocity: blade-element truth and the table models", "Wing-beat-averaged steady speed of the blade-element truth (flown from the report's launch) and the steady speed of the uncorrected, report-corrected, calibrated and held-out calibrated table models built by the unchanged pipeline from the truth's own tunnel and motion-capture logs.", "Velocity [m/s]", 1, 0, "m/s"),
        ("T.2", "Angle of attack: blade-element truth and the table models", "Steady angle of attack of the truth and of the table models; the report's single-point shift fixes 85 % and drifts away from it on both sides.", "Angle of attack [deg]", 2, 1, "degrees"),
        ("T.3", "Pitch: blade-element truth and the table models", "Steady pitch of the truth and of the table models.", "Pitch [deg]", 3, 2, "degrees"),
    ] {
        let mut s = vec![Series::with_look(
            "Blade-element truth",
            col(tk),
            looks::FREE_FLIGHT,
        )];
        s.extend(model_series(mk));
        let mut p = panel("Duty cycle [%]", y, s);
        p.y_range = p.y_range_of(|s| !s.label.ends_with("(off scale)"));
        let cap = format!("{cap}{}", off_scale_note(mk, unit));
        f.panels(id, (title, &cap), vec![p], vec![csv.clone()])?;
    }
    // The interaction's loads in looks of their own, apart from the report model's.
    let at_points = |k: usize| Look {
        marker_gap_px: 0,
        ..crate::plot::family_look(k)
    };
    let mut moments = vec![Series::with_look(
        "Interaction, pitch moment",
        col(8),
        at_points(5),
    )];
    if let Some(j) = ms.iter().position(|m| m.model == "report") {
        moments.push(Series::with_look(
            "Report model's moment at the truth's equilibrium",
            col(9 + 4 * j + 3),
            looks::REPORT_CORRECTED,
        ));
    }
    let forces = vec![
        Series::with_look("Interaction, thrust", col(6), at_points(1)),
        Series::with_look("Interaction, lift", col(7), at_points(3)),
    ];
    f.panels(
        "T.4",
        (
            "What superposing the tunnel experiments misses",
            "At the truth's equilibrium of each duty: its wing-beat-averaged load minus the tunnel's view of the same point (closed wings in that wind plus flapping in still air), pitch moment (top) and forces (bottom), and the pitch moment the report-corrected model is left with there (zero if the truth's equilibrium were one of the model's).",
        ),
        vec![
            panel("Duty cycle [%]", "Pitch moment [N mm]", moments),
            panel("Duty cycle [%]", "Force [N]", forces),
        ],
        vec![csv.clone()],
    )?;
    f.line(
        "T.5",
        "Equivalent pitch damping of the truth against the table model's c_q",
        "-dM/dq / Iyy of the truth's wing-beat-averaged loads at its equilibrium (central difference, +-0.2 rad/s), total and the flapping wings' share, against the c_q = 20 1/s that the table model assumes and the least c_q at which the report-corrected table model's trim is passively stable (bisection to 0.01 1/s; its values are in truth_comparison.csv).",
        "Duty cycle [%]",
        "Pitch damping [1/s]",
        vec![
            series("Truth, total", col(4), Style::LineMarkers),
            series("Truth, flapping wings only", col(5), Style::LineMarkers),
            series(
                "Least c_q for a stable trim of the report model",
                c.duties
                    .iter()
                    .zip(&c.report_min_stable_pitch_damping_per_s)
                    .filter_map(|(d, m)| m.map(|m| (d.truth.duty_pct, m)))
                    .collect(),
                Style::LineMarkers,
            ),
            series(
                "Table model c_q",
                rows.iter().map(|r| (r[0], c.table_pitch_damping_per_s)).collect(),
                Style::Dashed,
            ),
        ],
        &csv,
    )?;
    Ok(())
}

fn history_figure(
    f: &mut Figures,
    lab: &TruthLab,
    table: &Vehicle,
    id: &str,
    duty: f64,
) -> Result<()> {
    let o = TruthFlightOptions::default();
    let (tr, tb) = time_histories(&lab.truth, table, duty, &o, 1.0 / 120.0);
    let n = tr.len().max(tb.len());
    let at =
        |v: &[HistorySample], i: usize, k: fn(&HistorySample) -> f64| v.get(i).map_or(f64::NAN, k);
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            vec![
                at(&tr, i, |s| s.t_s),
                at(&tr, i, |s| s.airspeed_mps),
                at(&tr, i, |s| s.pitch_rad.to_degrees()),
                at(&tr, i, |s| s.aoa_rad.to_degrees()),
                at(&tr, i, |s| s.z_m),
                at(&tb, i, |s| s.t_s),
                at(&tb, i, |s| s.airspeed_mps),
                at(&tb, i, |s| s.pitch_rad.to_degrees()),
                at(&tb, i, |s| s.aoa_rad.to_degrees()),
                at(&tb, i, |s| s.z_m),
            ]
        })
        .collect();
    let name = format!("truth_history_d{duty}.csv");
    let csv = synthetic_csv(
        f,
        &name,
        &[
            "truth_time_s",
            "truth_airspeed_mps",
            "truth_pitch_deg",
            "truth_aoa_deg",
            "truth_z_m",
            "table_time_s",
            "table_airspeed_mps",
            "table_pitch_deg",
            "table_aoa_deg",
            "table_z_m",
        ],
        &rows,
        &format!("a resolved truth flight and the report-corrected table model's flight at {duty} % duty from the same launch"),
    )?;
    let pts = |t: usize, k: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .filter(|r| r[t].is_finite() && r[k].is_finite())
            .map(|r| (r[t], r[k]))
            .collect()
    };
    let model = Look {
        marker_gap_px: 90,
        ..looks::REPORT_CORRECTED
    };
    let pair = |y: &str, truth: Vec<(f64, f64)>, table: Vec<(f64, f64)>| {
        panel(
            "Time [s]",
            y,
            vec![
                Series::with_look("Blade-element truth", truth, looks::TRUTH_HISTORY),
                Series::with_look("Table model, report-corrected", table, model),
            ],
        )
    };
    f.panels(
        id,
        (
            &format!("Truth flight against the table model's flight, {duty} % duty"),
            &format!("Speed (top) and pitch (bottom) of the blade-element truth (wing beat resolved) and of the report-corrected table model, both launched at 0.85 m/s level with 40 degrees pitch at {duty} % duty."),
        ),
        vec![
            pair("Speed [m/s]", pts(0, 1), pts(5, 6)),
            pair("Pitch [deg]", pts(0, 2), pts(5, 7)),
        ],
        vec![csv.clone()],
    )
}

fn thrust_figure(f: &mut Figures, lab: &TruthLab, c: &TruthComparison) -> Result<()> {
    let t = &lab.truth;
    let duties: Vec<f64> = lab.tunnel.flapping_duty_pct.clone();
    let ref_f = t.stroke.frequency_hz(duties[0]);
    let ref_t = truth_loads(t, WingDrive::Flapping(duties[0]), 0.0, 0.0)[0];
    let rows: Vec<Vec<f64>> = duties
        .iter()
        .map(|&d| {
            let hz = t.stroke.frequency_hz(d);
            vec![
                d,
                hz,
                truth_loads(t, WingDrive::Flapping(d), 0.0, 0.0)[0],
                ref_t * (hz / ref_f).powi(2),
            ]
        })
        .collect();
    let csv = synthetic_csv(
        f,
        "truth_thrust_frequency.csv",
        &["duty_pct", "frequency_hz", "truth_still_air_thrust_n", "square_law_thrust_n"],
        &rows,
        "still-air flapping thrust of the truth against wing-beat frequency, and the square law through its first point",
    )?;
    f.line(
        "T.8",
        "Flapping thrust against wing-beat frequency",
        &format!(
            "Wing-beat-averaged still-air thrust of the truth on the mount (the tunnel's flapping trials) against frequency, 12 Hz at 50 % to 20 Hz at 100 %; fitted exponent {:.2} (truth) and {:.2} (the pipeline's measured flapping table), against the square law.",
            c.thrust_exponent_truth, c.thrust_exponent_measured
        ),
        "Wing-beat frequency [Hz]",
        "Thrust [N]",
        vec![
            series("Truth", rows.iter().map(|r| (r[1], r[2])).collect(), Style::LineMarkers),
            series("Square law", rows.iter().map(|r| (r[1], r[3])).collect(), Style::Dashed),
        ],
        &csv,
    )
}
