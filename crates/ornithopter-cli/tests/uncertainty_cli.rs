//! End-to-end tests of `ornithopter uncertainty`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .args(args)
        .output()
        .expect("runs")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ornithopter-unc-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird")
}

#[test]
fn val_writes_the_documented_files_and_the_same_bytes_on_one_and_two_threads() {
    let d = scratch("threads");
    let (a, b) = (d.join("one"), d.join("two"));
    for (dir, k) in [(&a, "1"), (&b, "2")] {
        let o = run(&[
            "uncertainty",
            "--samples",
            "6",
            "--seed",
            "5",
            "--threads",
            k,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    for f in ["uncertainty.csv", "flights.csv", "summary.json"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between 1 and 2 threads"
        );
    }
    for f in [
        "uncertainty_airspeed.svg",
        "uncertainty_aoa.png",
        "uncertainty_pitch.svg",
    ] {
        assert!(a.join(f).is_file(), "{f}");
    }
    let text = std::fs::read_to_string(a.join("uncertainty.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in [
        "duty_pct",
        "airspeed_mean_mps",
        "airspeed_p05_mps",
        "airspeed_p95_mps",
        "aoa_p05_deg",
        "pitch_p95_deg",
        "stable_probability",
        "flights_unsettled",
        "flights_out_of_grid",
    ] {
        assert!(header.contains(&c), "missing column {c}: {header:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // The seven duties of Figures 3.5 to 3.7.
    let duties: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(duties, vec![70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0]);
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    for r in &rows {
        let v = |n: &str| r[col(n)].parse::<f64>().unwrap();
        assert!(v("airspeed_p05_mps") <= v("airspeed_mean_mps"));
        assert!(v("airspeed_mean_mps") <= v("airspeed_p95_mps"));
        assert!((0.0..=1.0).contains(&v("stable_probability")));
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["provenance"]["seed"], 5);
    assert_eq!(s["provenance"]["samples"], 6);
    assert_eq!(s["provenance"]["method"], "independent");
    assert_eq!(s["provenance"]["spread"], "sem");
    let flights = std::fs::read_to_string(a.join("flights.csv")).unwrap();
    assert_eq!(flights.lines().count(), 1 + 6 * 7);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_hostile_inputs_are_refused_and_nothing_is_written() {
    let d = scratch("hostile");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    // A model without its std tables: the model and its tables, nothing else.
    let bare = d.join("bare");
    std::fs::create_dir_all(&bare).unwrap();
    for f in [
        "model.toml",
        "closed_wing.csv",
        "flapping.csv",
        "free_flight.csv",
    ] {
        std::fs::copy(data_dir().join(f), bare.join(f)).unwrap();
    }
    let bare_model = bare.join("model.toml");
    let bm = bare_model.to_str().unwrap();
    // An effective table (no raw cells to perturb).
    let eff = d.join("effective.csv");
    let e = run(&["model", "export", "--out", eff.to_str().unwrap()]);
    assert!(e.status.success(), "{}", stderr(&e));
    let ef = eff.to_str().unwrap();
    // A folder of other files.
    let busy = d.join("busy");
    std::fs::create_dir_all(&busy).unwrap();
    std::fs::write(busy.join("notes.txt"), "mine").unwrap();
    let bz = busy.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--samples", "0", "--seed", "1", "--out", o],
            "--samples",
        ),
        (
            vec!["--samples", "10001", "--seed", "1", "--out", o],
            "10000",
        ),
        (
            vec!["--samples", "-3", "--seed", "1", "--out", o],
            "--samples",
        ),
        (
            vec!["--samples", "1e9", "--seed", "1", "--out", o],
            "--samples",
        ),
        (
            vec!["--samples", "NaN", "--seed", "1", "--out", o],
            "--samples",
        ),
        (vec!["--samples", "4", "--seed", "-1", "--out", o], "--seed"),
        (
            vec![
                "--samples",
                "4",
                "--seed",
                "1",
                "--threads",
                "0",
                "--out",
                o,
            ],
            "--threads",
        ),
        (
            vec![
                "--samples",
                "4",
                "--seed",
                "1",
                "--threads",
                "100000",
                "--out",
                o,
            ],
            "--threads",
        ),
        (
            vec![
                "--samples",
                "4",
                "--seed",
                "1",
                "--method",
                "magic",
                "--out",
                o,
            ],
            "--method",
        ),
        (
            vec![
                "--samples",
                "4",
                "--seed",
                "1",
                "--spread",
                "wide",
                "--out",
                o,
            ],
            "--spread",
        ),
        (vec!["--samples", "4", "--seed", "1"], "--out"),
        (vec!["--samples", "4", "--out", o], "--seed"),
        (
            vec!["--samples", "4", "--seed", "1", "--model", bm, "--out", o],
            "closed_wing_std.csv",
        ),
        (
            vec!["--samples", "4", "--seed", "1", "--model", ef, "--out", o],
            "effective table",
        ),
        (
            vec!["--samples", "4", "--seed", "1", "--out", bz],
            "not empty",
        ),
    ];
    for (args, needle) in cases {
        let mut full = vec!["uncertainty"];
        full.extend(&args);
        let r = run(&full);
        let msg = stderr(&r);
        assert!(!r.status.success(), "{args:?} was accepted");
        assert!(
            msg.contains(needle),
            "{args:?}: expected `{needle}` in: {msg}"
        );
        assert!(!msg.contains("panicked"), "{args:?}: {msg}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // The busy folder is untouched, and nothing staged is left beside it.
    assert_eq!(std::fs::read_dir(&busy).unwrap().count(), 1);
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "staged leftovers: {left:?}");
    let _ = std::fs::remove_dir_all(&d);
}
