//! The raw-data pipeline end to end on the virtual lab's logs: recovery of the true
//! forces within the added noise, the three-model validation, format round trips and
//! refusal of bad input.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ornithopter::models::aero::Interpolation;

use ornithopter::models::aero::Policies;

use ornithopter::analysis::calibrate::CorrectionMethod;
use ornithopter::analysis::calibrate::ReportOptions;
use ornithopter::formats::provenance::read_model_provenance;
use ornithopter::lab::lab_files::write_lab;
use ornithopter::lab::virtual_lab::run_lab;
use ornithopter::lab::virtual_lab::LabOutput;
use ornithopter::lab::virtual_lab::VirtualLab;
use ornithopter::models::aero::RawAero;
use ornithopter::pipeline::load_model;
use ornithopter::pipeline::mocap::MocapProcessing;
use ornithopter::pipeline::model_build::build_model;
use ornithopter::pipeline::model_build::write_build;
use ornithopter::pipeline::model_build::BuildOptions;
use ornithopter::pipeline::wind_tunnel::ingest_campaign;
use ornithopter::pipeline::wind_tunnel::Wings;
use ornithopter::studies::validate::validate;

struct Lab {
    dir: PathBuf,
    out: LabOutput,
}

fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("ornithopter-pipeline-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let l = VirtualLab::h2bird();
        let out = run_lab(&l);
        write_lab(&dir, &out, l.seed).unwrap();
        Lab { dir, out }
    })
}

fn wt() -> PathBuf {
    lab().dir.join("wind_tunnel")
}
fn ff() -> PathBuf {
    lab().dir.join("free_flight")
}

/// A copy of a campaign folder to break.
fn copy_campaign(src: &Path, tag: &str) -> PathBuf {
    let dst = std::env::temp_dir().join(format!("ornithopter-bad-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dst);
    for e in walk(src) {
        let rel = e.strip_prefix(src).unwrap();
        let to = dst.join(rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(&e, &to).unwrap();
    }
    dst
}

fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn val_pipeline_recovers_the_labs_true_averaged_forces_within_the_added_noise() {
    let r = ingest_campaign(&wt()).unwrap();
    let mut z2 = 0.0;
    let mut n = 0.0;
    for t in &lab().out.trials {
        if t.spec.wings == Wings::Tare {
            continue;
        }
        let a = r
            .trials
            .iter()
            .find(|a| a.spec.trial == t.spec.trial)
            .unwrap();
        for c in 0..3 {
            let z = (a.mean[c] - t.true_mean[c]) / a.sem[c];
            assert!(
                z.abs() < 5.0,
                "{} channel {c}: {} vs true {} (sem {})",
                t.spec.trial,
                a.mean[c],
                t.true_mean[c],
                a.sem[c]
            );
            z2 += z * z;
            n += 1.0;
        }
        // The noise left after averaging is small against the loads (up to 0.2 N and
        // 6 N mm), so the tables stay close to the clean ones.
        assert!(
            (a.mean[0] - t.true_mean[0]).abs() < 1.5e-3,
            "{}",
            t.spec.trial
        );
        assert!(
            (a.mean[1] - t.true_mean[1]).abs() < 1.5e-3,
            "{}",
            t.spec.trial
        );
        assert!(
            (a.mean[2] - t.true_mean[2]).abs() < 3e-5,
            "{}",
            t.spec.trial
        );
    }
    // The stated uncertainty is honest: errors are about one standard error.
    let rms = (z2 / n).sqrt();
    assert!((0.5..2.0).contains(&rms), "rms of error / sem = {rms}");
    assert_eq!(r.closed.aoa_rad.len(), 17);
    assert_eq!(r.closed.airspeed_mps.len(), 7);
    assert_eq!(
        r.flapping.duty_pct,
        vec![50.0, 60.0, 70.0, 80.0, 90.0, 100.0]
    );
}

#[test]
fn val_motion_capture_equilibria_match_the_true_vehicle_and_the_short_flight_is_reported() {
    let b = build_model(
        &wt(),
        &ff(),
        &BuildOptions::h2bird(CorrectionMethod::Report),
    )
    .unwrap();
    assert_eq!(b.free_flight.unsettled(), vec!["ff_d90_net".to_string()]);
    for (row, want) in b
        .free_flight
        .table
        .iter()
        .zip(ornithopter::lab::reconstruct::FREE_FLIGHT)
    {
        assert_eq!(row.point.duty_pct, want.0);
        assert_eq!(row.flights, 2);
        assert!((row.point.airspeed_mps - want.1).abs() < 0.005, "{row:?}");
        assert!(
            (row.point.aoa_rad.to_degrees() - want.2).abs() < 0.3,
            "{row:?}"
        );
        assert!(
            (row.point.pitch_rad.to_degrees() - want.3).abs() < 0.1,
            "{row:?}"
        );
    }
    assert!(b.provenance.calibration.is_none());
}

#[test]
fn val_calibrated_model_meets_the_target_where_the_reports_misses_it() {
    let r = ingest_campaign(&wt()).unwrap();
    let f =
        ornithopter::pipeline::mocap::process_campaign(&ff(), &MocapProcessing::default()).unwrap();
    let raw = RawAero {
        closed: r.closed,
        flapping: r.flapping,
    };
    let body = ornithopter::models::sagittal::BodyParams::h2bird();
    let v = validate(
        &raw,
        &body,
        Interpolation::Linear,
        Policies::default(),
        &f.points(),
        &ReportOptions::default(),
    )
    .unwrap();
    let names: Vec<&str> = v.iter().map(|m| m.model.as_str()).collect();
    assert_eq!(names, ["uncorrected", "report", "calibrated"]);
    let cal = &v[2];
    for row in &cal.rows {
        assert_eq!(row.status, "settled");
        assert!(row.speed_error_mps.unwrap().abs() <= 0.1, "{row:?}");
        assert!(row.aoa_error_deg.unwrap().abs() <= 2.0, "{row:?}");
    }
    for row in &v[1].rows {
        let e = row.speed_error_mps.unwrap();
        if row.duty_pct <= 85.0 {
            assert!(e.abs() < 0.3, "{row:?}");
        } else {
            assert!(e < -0.3, "report model too slow above 85 %: {row:?}");
        }
    }
    // The uncorrected tunnel model is far off (the report's motivation for correcting).
    assert!(v[0].max_abs_aoa_error_deg() > 10.0);
}

#[test]
fn val_a_calibrated_build_round_trips_with_its_parameters_and_provenance() {
    let out = std::env::temp_dir().join(format!("ornithopter-cal-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let b = build_model(
        &wt(),
        &ff(),
        &BuildOptions::h2bird(CorrectionMethod::Calibrated),
    )
    .unwrap();
    write_build(&out.join("model.toml"), &b).unwrap();
    let m = load_model(&out.join("model.toml")).unwrap();
    assert!(m.reconstructed);
    assert_eq!(m.corrections.len(), 1);
    assert_eq!(m.corrections[0].correction.kind(), "airflow_interaction");
    // The model as loaded is the model as built (coefficients survive the N mm round trip).
    for (x, v) in b.aero.nodes() {
        let (f, _) = m.aero.forces(x[0], x[1], x[2]);
        assert!((f.thrust_n - v[0]).abs() < 1e-12 && (f.moment_nm - v[2]).abs() < 1e-15);
    }
    let p = read_model_provenance(&out.join("model.toml"))
        .unwrap()
        .unwrap();
    assert_eq!(p.correction, "calibrated");
    assert_eq!(p.wind_tunnel.files, 142);
    assert!(p.wind_tunnel.synthetic && p.free_flight.synthetic);
    let c = p.calibration.unwrap();
    assert_eq!((c.parameters, c.equations, c.residuals.len()), (12, 21, 7));
    assert!(c.rms_moment_nmm < 0.1, "{}", c.rms_moment_nmm);
    // A model without provenance (the format's version 1 files) still loads.
    assert!(read_model_provenance(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml")
    )
    .unwrap()
    .is_some());
    let _ = std::fs::remove_dir_all(&out);
}

/// Breaks one file of a copied campaign and checks the build refuses it with the
/// expected words and writes nothing.
fn refused(campaign: &str, tag: &str, file: &str, edit: impl Fn(String) -> String, words: &[&str]) {
    let src = if campaign == "wind_tunnel" {
        wt()
    } else {
        ff()
    };
    let bad = copy_campaign(&src, tag);
    let p = bad.join(file);
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, edit(text)).unwrap();
    let (w, f) = if campaign == "wind_tunnel" {
        (bad.clone(), ff())
    } else {
        (wt(), bad.clone())
    };
    let out = bad.join("out");
    let e = build_model(&w, &f, &BuildOptions::h2bird(CorrectionMethod::Report))
        .and_then(|b| Ok(write_build(&out.join("model.toml"), &b)?))
        .unwrap_err()
        .to_string();
    for word in words {
        assert!(e.contains(word), "{tag}: `{word}` not in: {e}");
    }
    assert!(!out.exists(), "{tag}: output written");
    let _ = std::fs::remove_dir_all(&bad);
}

#[test]
fn regress_bad_raw_input_is_refused_with_file_line_and_expectation() {
    // A truncated log: the last row lost its fields.
    refused(
        "wind_tunnel",
        "truncated",
        "trials/c_a50_v1.5.csv",
        |t| {
            let mut t = t.trim_end().to_string();
            t.truncate(t.len() - 20);
            t
        },
        &["c_a50_v1.5.csv, line 801", "expected 7 fields"],
    );
    // A non-monotonic time column.
    refused(
        "wind_tunnel",
        "time",
        "trials/f_d80.csv",
        |t| t.replacen("\n0.0080,", "\n0.0020,", 1),
        &["f_d80.csv, line 4", "time_s", "increase strictly"],
    );
    // A NaN sample.
    refused(
        "free_flight",
        "nan",
        "flights/ff_d85_1.csv",
        |t| {
            let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
            let cells: Vec<&str> = lines[10].split(',').collect();
            lines[10] = format!("{},NaN,{}", cells[0], cells[2..].join(","));
            lines.join("\n")
        },
        &["ff_d85_1.csv, line 11", "x_m", "finite number"],
    );
    // A manifest naming a missing file.
    refused(
        "wind_tunnel",
        "missing",
        "manifest.csv",
        |t| t.replace("trials/c_a20_v2.csv", "trials/c_a20_v2_lost.csv"),
        &[
            "manifest.csv, line",
            "column `file`",
            "c_a20_v2_lost.csv",
            "does not exist",
        ],
    );
    // A wrong unit in a header.
    refused(
        "wind_tunnel",
        "unit",
        "trials/tare_a0.csv",
        |t| t.replace("ty_nmm", "ty_nm"),
        &["tare_a0.csv, line 1", "expected columns", "ty_nmm"],
    );
    refused(
        "free_flight",
        "unit",
        "flights.csv",
        |t| t.replace("duty_pct", "duty"),
        &["flights.csv, line 1", "flight,file,duty_pct"],
    );
    // A trial too short for its window, reported by name.
    refused(
        "wind_tunnel",
        "short",
        "trials/f_d60.csv",
        |t| t.lines().take(400).collect::<Vec<_>>().join("\n"),
        &["`f_d60`", "too short for its 5 s window"],
    );
}
