//! The blade-element truth: `lab generate --truth blade-element`, the
//! bundled second data set (`data generate --truth blade-element`) and the comparison
//! section of `reproduce` (Figures T.1 to T.8).

use std::path::Path;

use anyhow::Result;
use clap::ValueEnum;
use ornithopter::formats::csv_rows::csv_text;
use ornithopter::lab::lab_files::lab_files_labelled;
use ornithopter::lab::truth_lab::run_truth_lab;
use ornithopter::lab::truth_lab::TruthLab;
use ornithopter::studies::reproduce::truth::ModelSteady;
use ornithopter::studies::reproduce::truth::SteadyRow;
use ornithopter::studies::reproduce::truth::TruthChapter;
use ornithopter::studies::reproduce::truth::TruthHistory;
use ornithopter::studies::reproduce::truth::TruthLogs;
use ornithopter::studies::reproduce::truth::COMPARISON_CSV;
use ornithopter::studies::reproduce::truth::LAB_DIR;
use ornithopter::studies::reproduce::truth::TRUTH_NOTE;
use ornithopter::studies::truth_bundle::comparison_csv;
use ornithopter::studies::truth_bundle::h2bird_truth_bundle;
use ornithopter::studies::truth_bundle::truth_log_label;
use ornithopter::studies::truth_compare::HistorySample;
use ornithopter::studies::truth_compare::TruthComparison;
use serde_json::json;

use crate::plot::looks;
use crate::plot::LinePlot;
use crate::plot::Look;
use crate::plot::Series;
use crate::plot::Style;
use crate::report::FigureEntry;
use crate::report::Figures;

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

/// Stages the table `name` of a truth figure, `text`, with its JSON sidecar saying it
/// is synthetic; returns its name.
fn synthetic_csv(f: &Figures, name: &str, text: &str, what: &str) -> Result<String> {
    crate::output::write(&f.out.join(name), text.as_bytes())?;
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
    Ok(name.to_string())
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

/// The comparison section of `reproduce`: the blade-element lab's logs into
/// `OUT/truth_lab`, the report and calibrated builds, the comparison and Figures T.1 to
/// T.8. Returns the figures and the summary's `blade_element_truth` entry.
pub fn reproduce(out: &Path) -> Result<(Vec<FigureEntry>, serde_json::Value)> {
    let lab_dir = out.join(LAB_DIR);
    let logs = TruthLogs::fly();
    for (name, text) in &logs.files {
        crate::output::write(&lab_dir.join(name), text.as_bytes())?;
    }
    let c = TruthChapter::run(&logs.lab, &lab_dir)?;
    crate::shared::stage_build(
        &lab_dir.join("model_report").join("model.toml"),
        &c.report_build,
    )?;
    crate::shared::stage_build(
        &lab_dir.join("model_calibrated").join("model.toml"),
        &c.calibrated_build,
    )?;
    let (csv, side) = comparison_csv(&c.comparison, logs.lab.seed);
    crate::output::write(&out.join(COMPARISON_CSV), csv.as_bytes())?;
    crate::output::write(&out.join(format!("{COMPARISON_CSV}.json")), side.as_bytes())?;
    let mut f = Figures::new(out, Some(TRUTH_NOTE));
    steady_figures(&mut f, &c)?;
    for (id, h) in ["T.6", "T.7"].into_iter().zip(&c.histories) {
        history_figure(&mut f, h, id)?;
    }
    thrust_figure(&mut f, &c)?;
    Ok((f.list, serde_json::to_value(c.summary())?))
}

/// `(duty, value)` of the rows where the value is finite.
fn pts(rows: &[SteadyRow], v: impl Fn(&SteadyRow) -> f64) -> Vec<(f64, f64)> {
    (rows.iter())
        .map(|r| (r.duty_pct, v(r)))
        .filter(|p| p.1.is_finite())
        .collect()
}

fn steady_figures(f: &mut Figures, chapter: &TruthChapter) -> Result<()> {
    let (c, table): (&TruthComparison, _) = (&chapter.comparison, &chapter.steady);
    let (ms, rows) = (&table.models, &table.rows[..]);
    let csv = synthetic_csv(
        f,
        "truth_steady.csv",
        &table.csv_text(),
        "steady states of the blade-element truth and of the table models built from its logs, per duty",
    )?;
    let model_pts = |j: usize, q: fn(&ModelSteady) -> f64| pts(rows, |r| q(&r.models[j]));
    // A model that settles at no duty cycle has no steady state to compare: the means
    // of its last 3 s (a tumbling flight: speeds up to 5 m/s, pitch angles of thousands
    // of degrees) run off the scale, marked at its edge, instead of setting it.
    let model_series = |q: fn(&ModelSteady) -> f64| -> Vec<Series> {
        (ms.iter().enumerate())
            .map(|(j, m)| {
                let label = if m.settles_at_no_duty {
                    format!("Table model, {}: settles at no duty (off scale)", m.name)
                } else {
                    format!("Table model, {}", m.name)
                };
                Series::with_look(label, model_pts(j, q), model_look(&m.name))
            })
            .collect()
    };
    // What a caption says of the models left off the scale: their values, for the record.
    let off_scale_note = |q: fn(&ModelSteady) -> f64, unit: &str| -> String {
        let parts: Vec<String> = (ms.iter().enumerate())
            .filter(|(_, m)| m.settles_at_no_duty)
            .filter_map(|(j, m)| {
                let v: Vec<f64> = model_pts(j, q).iter().map(|p| p.1).collect();
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                v.first().map(|_| {
                    format!(
                        " The {} table model settles at no duty cycle (it tumbles): the means of its last 3 s, {lo:.2} to {hi:.2} {unit}, lie off the scale, marked by triangles at its edge (truth_steady.csv holds them).",
                        m.name
                    )
                })
            })
            .collect();
        parts.concat()
    };
    type Truth = fn(&SteadyRow) -> f64;
    type Model = fn(&ModelSteady) -> f64;
    let quantities: [(&str, &str, &str, &str, Truth, Model, &str); 3] = [
        ("T.1", "Velocity: blade-element truth and the table models", "Wing-beat-averaged steady speed of the blade-element truth (flown from the report's launch) and the steady speed of the uncorrected, report-corrected, calibrated and held-out calibrated table models built by the unchanged pipeline from the truth's own tunnel and motion-capture logs.", "Velocity [m/s]", |r| r.truth_airspeed_mps, |m| m.airspeed_mps, "m/s"),
        ("T.2", "Angle of attack: blade-element truth and the table models", "Steady angle of attack of the truth and of the table models; the report's single-point shift fixes 85 % and drifts away from it on both sides.", "Angle of attack [deg]", |r| r.truth_aoa_deg, |m| m.aoa_deg, "degrees"),
        ("T.3", "Pitch: blade-element truth and the table models", "Steady pitch of the truth and of the table models.", "Pitch [deg]", |r| r.truth_pitch_deg, |m| m.pitch_deg, "degrees"),
    ];
    for (id, title, cap, y, truth, model, unit) in quantities {
        let mut s = vec![Series::with_look(
            "Blade-element truth",
            pts(rows, truth),
            looks::FREE_FLIGHT,
        )];
        s.extend(model_series(model));
        let mut p = panel("Duty cycle [%]", y, s);
        p.y_range = p.y_range_of(|s| !s.label.ends_with("(off scale)"));
        let cap = format!("{cap}{}", off_scale_note(model, unit));
        f.panels(id, (title, &cap), vec![p], vec![csv.clone()])?;
    }
    // The interaction's loads in looks of their own, apart from the report model's.
    let at_points = |k: usize| Look {
        marker_gap_px: 0,
        ..crate::plot::family_look(k)
    };
    let mut moments = vec![Series::with_look(
        "Interaction, pitch moment",
        pts(rows, |r| r.interaction_moment_nmm),
        at_points(5),
    )];
    if let Some(j) = ms.iter().position(|m| m.name == "report") {
        moments.push(Series::with_look(
            "Report model's moment at the truth's equilibrium",
            model_pts(j, |m| m.moment_at_truth_nmm),
            looks::REPORT_CORRECTED,
        ));
    }
    let forces = vec![
        Series::with_look(
            "Interaction, thrust",
            pts(rows, |r| r.interaction_thrust_n),
            at_points(1),
        ),
        Series::with_look(
            "Interaction, lift",
            pts(rows, |r| r.interaction_lift_n),
            at_points(3),
        ),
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
            series("Truth, total", pts(rows, |r| r.truth_pitch_damping_per_s), Style::LineMarkers),
            series(
                "Truth, flapping wings only",
                pts(rows, |r| r.truth_wing_pitch_damping_per_s),
                Style::LineMarkers,
            ),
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
                rows.iter().map(|r| (r.duty_pct, c.table_pitch_damping_per_s)).collect(),
                Style::Dashed,
            ),
        ],
        &csv,
    )?;
    Ok(())
}

fn history_figure(f: &mut Figures, h: &TruthHistory, id: &str) -> Result<()> {
    let duty = h.duty_pct;
    let csv = synthetic_csv(
        f,
        &format!("truth_history_d{duty}.csv"),
        &csv_text(&h.rows())?,
        &format!("a resolved truth flight and the report-corrected table model's flight at {duty} % duty from the same launch"),
    )?;
    let pts = |v: &[HistorySample], y: fn(&HistorySample) -> f64| -> Vec<(f64, f64)> {
        (v.iter())
            .map(|s| (s.t_s, y(s)))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect()
    };
    let model = Look {
        marker_gap_px: 90,
        ..looks::REPORT_CORRECTED
    };
    let pair = |y: &str, q: fn(&HistorySample) -> f64| {
        panel(
            "Time [s]",
            y,
            vec![
                Series::with_look(
                    "Blade-element truth",
                    pts(&h.truth, q),
                    looks::TRUTH_HISTORY,
                ),
                Series::with_look("Table model, report-corrected", pts(&h.table, q), model),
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
            pair("Speed [m/s]", |s| s.airspeed_mps),
            pair("Pitch [deg]", |s| s.pitch_rad.to_degrees()),
        ],
        vec![csv.clone()],
    )
}

fn thrust_figure(f: &mut Figures, c: &TruthChapter) -> Result<()> {
    let csv = synthetic_csv(
        f,
        "truth_thrust_frequency.csv",
        &csv_text(&c.thrust)?,
        "still-air flapping thrust of the truth against wing-beat frequency, and the square law through its first point",
    )?;
    let rows = &c.thrust;
    f.line(
        "T.8",
        "Flapping thrust against wing-beat frequency",
        &format!(
            "Wing-beat-averaged still-air thrust of the truth on the mount (the tunnel's flapping trials) against frequency, 12 Hz at 50 % to 20 Hz at 100 %; fitted exponent {:.2} (truth) and {:.2} (the pipeline's measured flapping table), against the square law.",
            c.comparison.thrust_exponent_truth, c.comparison.thrust_exponent_measured
        ),
        "Wing-beat frequency [Hz]",
        "Thrust [N]",
        vec![
            series("Truth", rows.iter().map(|r| (r.frequency_hz, r.truth_still_air_thrust_n)).collect(), Style::LineMarkers),
            series("Square law", rows.iter().map(|r| (r.frequency_hz, r.square_law_thrust_n)).collect(), Style::Dashed),
        ],
        &csv,
    )
}
