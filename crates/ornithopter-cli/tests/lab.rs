//! End-to-end tests of `lab generate`, `model build` and `validate`.

use std::path::PathBuf;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .args(args)
        .output()
        .expect("runs")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ornithopter-lab-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn bundled(name: &str) -> String {
    std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/h2bird")
            .join(name),
    )
    .unwrap()
}

#[test]
fn val_lab_build_validate_end_to_end() {
    let d = scratch("e2e");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let o = run(&["lab", "generate", "--out", &s(&d)]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let m = d.join("model").join("model.toml");
    let o = run(&[
        "model",
        "build",
        "--wind-tunnel",
        &s(&d.join("wind_tunnel")),
        "--free-flight",
        &s(&d.join("free_flight")),
        "--correction",
        "report",
        "--name",
        "H2Bird (reconstructed)",
        "--out",
        &s(&m),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("ff_d90_net"),
        "unsettled flight reported"
    );
    // The bundled tables are exactly what the build makes of the bundled lab's logs.
    for t in [
        "closed_wing.csv",
        "flapping.csv",
        "free_flight.csv",
        "closed_wing_std.csv",
    ] {
        assert_eq!(
            std::fs::read_to_string(d.join("model").join(t)).unwrap(),
            bundled(t),
            "{t}"
        );
    }
    let o = run(&[
        "validate",
        "--model",
        &s(&m),
        "--free-flight",
        &s(&d.join("free_flight")),
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    for model in ["uncorrected", "report", "calibrated"] {
        let rows = j[model].as_array().unwrap();
        assert_eq!(rows.len(), 7, "{model}");
        for r in rows {
            for k in [
                "duty_pct",
                "speed_error_mps",
                "aoa_error_deg",
                "pitch_error_deg",
            ] {
                assert!(r[k].is_f64(), "{model}: {k}");
            }
        }
    }
    for r in j["calibrated"].as_array().unwrap() {
        assert!(r["speed_error_mps"].as_f64().unwrap().abs() <= 0.1);
        assert!(r["aoa_error_deg"].as_f64().unwrap().abs() <= 2.0);
    }
    let o = run(&["validate", "--model", &s(&m)]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout)
        .contains("calibrated model (|speed| <= 0.1 m/s and |aoa| <= 2 deg at every duty): met"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_build_from_a_broken_campaign_fails_and_writes_nothing() {
    let d = scratch("broken");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    assert!(run(&["lab", "generate", "--out", &s(&d)]).status.success());
    std::fs::remove_file(d.join("wind_tunnel/trials/c_a0_v3.csv")).unwrap();
    let out = d.join("out");
    let o = run(&[
        "model",
        "build",
        "--wind-tunnel",
        &s(&d.join("wind_tunnel")),
        "--free-flight",
        &s(&d.join("free_flight")),
        "--correction",
        "calibrated",
        "--out",
        &s(&out.join("model.toml")),
    ]);
    assert!(!o.status.success());
    let e = text(&o.stderr);
    assert!(
        e.contains("manifest.csv, line")
            && e.contains("c_a0_v3.csv")
            && e.contains("does not exist"),
        "{e}"
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}
