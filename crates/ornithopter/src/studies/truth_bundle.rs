//! The second bundled data set, `data/h2bird-truth/`: the blade-element H2Bird's
//! synthetic logs ([`crate::lab::truth_lab`]) through `model build --correction
//! report`, plus the comparison of [`crate::studies::truth_compare`] as
//! `truth_comparison.csv` with its provenance in `truth_comparison.csv.json`.

use std::path::Path;

use serde_json::json;

use crate::pipeline::mocap::process_campaign;

use crate::analysis::calibrate::CorrectionMethod;
use crate::lab::lab_files::lab_files_labelled;
use crate::lab::lab_files::write_lab_files;
use crate::lab::truth_lab::run_truth_lab;
use crate::lab::truth_lab::TruthLab;
use crate::models::aero::RawAero;
use crate::models::sagittal::BodyParams;
use crate::pipeline::mocap::MocapProcessing;
use crate::pipeline::model_build::build_model;
use crate::pipeline::model_build::BuildError;
use crate::pipeline::model_build::BuildOptions;
use crate::pipeline::model_build::LAB_CAMPAIGNS;
use crate::studies::truth_compare::compare;
use crate::studies::truth_compare::TruthComparison;
use crate::studies::truth_compare::TruthFlightOptions;

/// Provenance label of the blade-element logs of seed `seed`.
pub fn truth_log_label(seed: u64) -> String {
    format!(
        "SYNTHETIC virtual-lab log, not a measurement: `ornithopter lab generate --truth blade-element` (seed {seed}), true vehicle = blade-element H2Bird (docs/truth.md); format: docs/raw-data.md"
    )
}

/// Source line of the bundled blade-element model.
pub const H2BIRD_TRUTH_SOURCE: &str = "SYNTHETIC, not measured: virtual-lab logs of the blade-element H2Bird (`ornithopter lab generate --truth blade-element`, seed 2013; docs/truth.md), processed by `ornithopter model build --correction report`";

/// Duties of the comparison, percent: the report's free-flight duties.
pub const COMPARISON_DUTIES_PCT: [f64; 7] = [70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0];

/// Duties the held-out calibration is fitted on, percent (the others are predicted).
pub const HELD_OUT_FIT_DUTIES_PCT: [f64; 4] = [70.0, 80.0, 90.0, 100.0];

/// Builds the report-corrected model from the blade-element logs under `lab_dir` (as
/// written from [`run_truth_lab`] with [`truth_log_label`]) and compares it and the other
/// table models with the truth. Returns the build and the comparison.
pub fn truth_study(
    lab: &TruthLab,
    lab_dir: &Path,
) -> Result<(crate::pipeline::model_build::BuiltModel, TruthComparison), BuildError> {
    let mut opts = BuildOptions::h2bird(CorrectionMethod::Report);
    opts.name = "H2Bird (blade-element truth, SYNTHETIC)".into();
    opts.source = Some(H2BIRD_TRUTH_SOURCE.into());
    let b = build_model(
        &lab_dir.join(LAB_CAMPAIGNS[0]),
        &lab_dir.join(LAB_CAMPAIGNS[1]),
        &opts,
    )?;
    let raw = RawAero {
        closed: b.wind_tunnel.closed.clone(),
        flapping: b.wind_tunnel.flapping.clone(),
    };
    let ff = process_campaign(&lab_dir.join(LAB_CAMPAIGNS[1]), &MocapProcessing::default())?;
    let c = compare(
        &lab.truth,
        &raw,
        &ff.points(),
        &BodyParams::h2bird(),
        &COMPARISON_DUTIES_PCT,
        &HELD_OUT_FIT_DUTIES_PCT,
        &TruthFlightOptions::default(),
    )
    .map_err(|source| BuildError::Correction {
        method: "comparison",
        source,
    })?;
    Ok((b, c))
}

/// A number of the truth's tables, rounded to 1e-9 (so conversion noise does not show);
/// empty when missing or not finite, so pandas reads it as NaN.
pub fn cell(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{}", (v * 1e9).round() / 1e9),
        _ => String::new(),
    }
}

/// The columns of `truth_comparison.csv` with their meaning.
pub fn comparison_columns(c: &TruthComparison) -> Vec<(String, String)> {
    let mut cols: Vec<(String, String)> = vec![
        ("duty_pct".into(), "duty cycle, percent".into()),
        ("truth_airspeed_mps".into(), "truth: wing-beat-averaged steady airspeed, m/s".into()),
        ("truth_aoa_deg".into(), "truth: steady angle of attack, degrees".into()),
        ("truth_pitch_deg".into(), "truth: steady pitch, degrees".into()),
        ("truth_climb_mps".into(), "truth: steady climb rate, m/s".into()),
        ("truth_pitch_damping_per_s".into(), "truth: equivalent pitch damping -dM/dq/Iyy at its equilibrium, 1/s".into()),
        ("truth_wing_pitch_damping_per_s".into(), "truth: the wings' share of it, 1/s".into()),
        ("interaction_thrust_n".into(), "truth's beat-averaged thrust at its equilibrium minus closed wings in that wind minus flapping in still air, N".into()),
        ("interaction_lift_n".into(), "the same for lift, N".into()),
        ("interaction_moment_nmm".into(), "the same for the pitch moment, N mm".into()),
        ("interaction_wings_thrust_n".into(), "the flapping wings' share of interaction_thrust_n (the rest: tail, elevator, body in the wake), N".into()),
        ("interaction_wings_lift_n".into(), "the wings' share of interaction_lift_n, N".into()),
        ("interaction_wings_moment_nmm".into(), "the wings' share of interaction_moment_nmm, N mm".into()),
        ("truth_wing_yaw_damping_nmm_s_per_rad".into(), "truth: yaw-rate damping -dN/dr of the flapping wings at its equilibrium, N mm s/rad".into()),
        ("report_min_stable_pitch_damping_per_s".into(), "least pitch damping at which the report-corrected table model's trim is passively stable (0 to 40 searched; empty: none), 1/s".into()),
    ];
    let mut models: Vec<&str> = c.models.iter().map(|m| m.model.as_str()).collect();
    if c.held_out.is_some() {
        models.push("held_out");
    }
    for m in models {
        let m = m.replace(", held out", "_held_out");
        for (q, what) in [
            ("airspeed_mps", "steady airspeed, m/s"),
            ("speed_error_mps", "steady airspeed minus the truth's, m/s"),
            (
                "aoa_error_deg",
                "steady angle of attack minus the truth's, degrees",
            ),
            ("pitch_error_deg", "steady pitch minus the truth's, degrees"),
            (
                "thrust_at_truth_n",
                "net horizontal force of the model at the truth's equilibrium, N",
            ),
            (
                "lift_at_truth_n",
                "net vertical force of the model at the truth's equilibrium, N",
            ),
            (
                "moment_at_truth_nmm",
                "pitch moment of the model at the truth's equilibrium, N mm",
            ),
        ] {
            cols.push((format!("{m}_{q}"), format!("{m} table model: {what}")));
        }
    }
    cols
}

/// `truth_comparison.csv` (header first, units in every column name) and its sidecar.
pub fn comparison_csv(c: &TruthComparison, seed: u64) -> (String, String) {
    let cols = comparison_columns(c);
    let mut s = cols
        .iter()
        .map(|c| c.0.as_str())
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    let mut models: Vec<_> = c.models.iter().collect();
    if let Some(h) = &c.held_out {
        models.push(h);
    }
    for (i, d) in c.duties.iter().enumerate() {
        let t = &d.truth;
        let mut r = vec![
            cell(Some(t.duty_pct)),
            cell(Some(t.airspeed_mps)),
            cell(Some(t.aoa_rad.to_degrees())),
            cell(Some(t.pitch_rad.to_degrees())),
            cell(Some(t.climb_mps)),
            cell(Some(d.pitch_damping_per_s)),
            cell(Some(d.wing_pitch_damping_per_s)),
            cell(Some(d.interaction[0])),
            cell(Some(d.interaction[1])),
            cell(Some(d.interaction[2] * 1e3)),
            cell(Some(d.interaction_wings[0])),
            cell(Some(d.interaction_wings[1])),
            cell(Some(d.interaction_wings[2] * 1e3)),
            cell(Some(d.wing_yaw_damping_nms * 1e3)),
            cell(
                c.report_min_stable_pitch_damping_per_s
                    .get(i)
                    .copied()
                    .flatten(),
            ),
        ];
        for m in &models {
            let row = &m.rows[i];
            r.push(cell(row.simulated.map(|s| s.airspeed_mps)));
            r.push(cell(row.speed_error_mps));
            r.push(cell(row.aoa_error_deg));
            r.push(cell(row.pitch_error_deg));
            r.push(cell(Some(row.loads_at_free_flight.horizontal_n)));
            r.push(cell(Some(row.loads_at_free_flight.vertical_net_n)));
            r.push(cell(Some(row.loads_at_free_flight.moment_nm * 1e3)));
        }
        s.push_str(&r.join(","));
        s.push('\n');
    }
    let sidecar = json!({
        "synthetic": true,
        "label": "SYNTHETIC: the blade-element H2Bird (docs/truth.md) and table models built from its synthetic virtual-lab logs; not real data",
        "generated_by": format!("ornithopter {} data generate --truth blade-element (seed {seed})", env!("CARGO_PKG_VERSION")),
        "reference": "truth flown noise-free for 15 s from 0.85 m/s level, 40 deg pitch; mean over whole wing beats in the last 3 s",
        "table_models": "built by the unchanged pipeline from the truth's campaigns; corrections fitted to the motion-capture free-flight table; body pitch damping c_q = 20 1/s",
        "held_out_fit_duties_pct": c.held_out_fit_duties_pct,
        "held_out_error": c.held_out_error,
        "thrust_exponent_truth": c.thrust_exponent_truth,
        "thrust_exponent_measured": c.thrust_exponent_measured,
        "table_pitch_damping_per_s": c.table_pitch_damping_per_s,
        "columns": cols.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
    });
    (
        s,
        serde_json::to_string_pretty(&sidecar).expect("plain JSON") + "\n",
    )
}

/// The files of `data/h2bird-truth`: the report-corrected model built from the
/// blade-element logs (written to `scratch`) and the comparison.
pub fn h2bird_truth_bundle(scratch: &Path) -> Result<Vec<(String, String)>, BuildError> {
    let lab = TruthLab::h2bird();
    let out = run_truth_lab(&lab);
    write_lab_files(
        scratch,
        lab_files_labelled(&out, &truth_log_label(lab.seed)),
    )?;
    let (b, c) = truth_study(&lab, scratch)?;
    let mut files = b.files;
    let (csv, side) = comparison_csv(&c, lab.seed);
    files.push(("truth_comparison.csv".into(), csv));
    files.push(("truth_comparison.csv.json".into(), side));
    Ok(files)
}
