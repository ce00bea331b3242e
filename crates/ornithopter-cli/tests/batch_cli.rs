//! End-to-end tests of `ornithopter batch`: the files it writes, agreement with
//! `simulate`, and hostile inputs refused with the file, line and column or the flag,
//! value and limit, with nothing written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .args(args)
        .output()
        .expect("runs")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ornithopter-batch-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn val_flags_mode_writes_one_row_a_vehicle_matching_simulate() {
    let d = scratch("flags");
    let out = d.join("final.csv");
    let o = run(&[
        "batch",
        "--vehicles",
        "3",
        "--duty-pct",
        "80",
        "--duration-s",
        "2",
        "--math",
        "exact",
        "--out",
        s(&out),
    ]);
    ok(&o);
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with("vehicle,status,event_t_s,t_s,x_m,z_m,u_mps,w_mps,theta_deg,q_dps,airspeed_mps,aoa_deg,duty_pct,thrust_n,lift_n,moment_nmm,flight_path_deg"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("wrote {}", out.display())),
        "{stdout}"
    );
    // The exact path is bit for bit `simulate`: the same printed state columns.
    let sim = d.join("sim.csv");
    ok(&run(&[
        "simulate",
        "--duty-pct",
        "80",
        "--duration-s",
        "2",
        "--record-every-s",
        "2",
        "--out",
        s(&sim),
    ]));
    let sim_text = std::fs::read_to_string(&sim).unwrap();
    let last = sim_text.lines().last().unwrap();
    for (i, l) in lines[1..].iter().enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[0], i.to_string());
        assert_eq!(f[1], "ok");
        assert_eq!(f[2], "");
        // t_s .. flight_path_deg are simulate's columns in simulate's format.
        assert_eq!(f[3..17].join(","), last, "vehicle {i}");
    }
}

#[test]
fn val_spec_mode_with_parameters_and_trajectories() {
    let d = scratch("spec");
    let spec = d.join("v.csv");
    std::fs::write(
        &spec,
        "duty_pct,pitch_deg,vx_mps,mass_kg,thrust_scale,wind_x_mps\n70,40,0.85,0.0136,1,0\n95,30,1.0,0.015,1.1,0.3\n",
    )
    .unwrap();
    let out = d.join("final.csv");
    let traj = d.join("traj.csv");
    let o = run(&[
        "batch",
        "--spec",
        s(&spec),
        "--duration-s",
        "1",
        "--record-every-s",
        "0.1",
        "--trajectories",
        s(&traj),
        "--threads",
        "2",
        "--out",
        s(&out),
    ]);
    ok(&o);
    let t = std::fs::read_to_string(&traj).unwrap();
    let lines: Vec<&str> = t.lines().collect();
    assert_eq!(lines[0], "vehicle,t_s,x_m,z_m,u_mps,w_mps,theta_deg,q_dps");
    // 11 samples (0, 0.1, ..., 1.0) for each of the 2 vehicles.
    assert_eq!(lines.len(), 1 + 22);
    assert!(lines[1].starts_with("0,0.0000,"));
    assert!(lines[12].starts_with("1,0.0000,"));
    assert!(lines[22].starts_with("1,1.0000,"));
    let f = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<Vec<&str>> = f.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[1][12], "95.000");
    // The final row's state is the trajectory's last sample.
    let last: Vec<&str> = lines[22].split(',').collect();
    assert_eq!(last[2..8], rows[1][4..10]);
}

fn refused(args: &[&str], out: &Path, needles: &[&str]) {
    let o = run(args);
    assert!(!o.status.success(), "accepted: {args:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

#[test]
fn regress_hostile_spec_files_are_refused_with_file_line_and_column() {
    let d = scratch("hostile");
    let out = d.join("final.csv");
    let cases: &[(&str, &[&str])] = &[
        (
            "duty_pct,pitch_dg\n80,40\n",
            &["line 1, column 2", "unknown column `pitch_dg`"],
        ),
        ("pitch_deg\n40\n", &["line 1", "`duty_pct` is missing"]),
        ("duty_pct,duty_pct\n80,80\n", &["column 2", "appears twice"]),
        (
            "duty_pct,pitch_deg\n80,40\n80,NaN\n",
            &["line 3, column 2 `pitch_deg`", "not a finite number"],
        ),
        (
            "duty_pct\n80\nabc\n",
            &["line 3, column 1 `duty_pct`", "not a number"],
        ),
        (
            "duty_pct\n80\n20\n",
            &[
                "line 3, column 1 `duty_pct`",
                "outside the model's duty grid",
            ],
        ),
        (
            "duty_pct,mass_kg\n80,0\n",
            &["line 2, column 2 `mass_kg`", "mass_kg must be between"],
        ),
        (
            "duty_pct,lift_scale\n80,-1\n",
            &["line 2, column 2 `lift_scale`"],
        ),
        (
            "duty_pct,wind_x_mps\n80,1e9\n",
            &["line 2, column 2 `wind_x_mps`"],
        ),
        (
            "duty_pct,q_dps\n80,1e6\n",
            &["line 2, column 2 `q_dps`", "divergence bound"],
        ),
        (
            "duty_pct,x_m\n80\n",
            &["line 2", "1 fields, the header has 2"],
        ),
        ("duty_pct\n", &["no vehicles"]),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let spec = d.join(format!("spec{i}.csv"));
        std::fs::write(&spec, text).unwrap();
        let mut n: Vec<&str> = needles.to_vec();
        let shown = spec.display().to_string();
        n.push(&shown);
        refused(&["batch", "--spec", s(&spec), "--out", s(&out)], &out, &n);
    }
}

#[test]
fn regress_hostile_flags_are_refused_with_flag_value_and_limit() {
    let d = scratch("flags-hostile");
    let out = d.join("final.csv");
    let o = s(&out);
    let spec = d.join("v.csv");
    std::fs::write(&spec, "duty_pct\n80\n").unwrap();
    let sp = s(&spec);
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--vehicles", "0", "--duty-pct", "80"],
            &["--vehicles", "got 0"],
        ),
        (
            &["--vehicles", "2000000", "--duty-pct", "80"],
            &["--vehicles", "1000000"],
        ),
        (&["--vehicles", "10", "--duty-pct", "NaN"], &["--duty-pct"]),
        (
            &["--vehicles", "10", "--duty-pct", "20"],
            &["outside the model's duty grid"],
        ),
        (&["--vehicles", "10"], &["--duty-pct is required"]),
        (&["--duty-pct", "80"], &["--vehicles N"]),
        (
            &[
                "--vehicles",
                "1000000",
                "--duty-pct",
                "80",
                "--duration-s",
                "1e6",
            ],
            &["vehicle-steps", "MAX_BATCH_VEHICLE_STEPS"],
        ),
        (
            &["--vehicles", "10", "--duty-pct", "80", "--duration-s", "-1"],
            &["--duration-s"],
        ),
        (
            &[
                "--vehicles",
                "10",
                "--duty-pct",
                "80",
                "--duration-s",
                "1e-5",
            ],
            &["shorter than the step"],
        ),
        (
            &["--vehicles", "10", "--duty-pct", "80", "--threads", "0"],
            &["--threads"],
        ),
        (
            &["--vehicles", "10", "--duty-pct", "80", "--pitch-deg", "inf"],
            &["--pitch-deg"],
        ),
        (
            &[
                "--vehicles",
                "10",
                "--duty-pct",
                "80",
                "--record-every-s",
                "0.1",
            ],
            &["--trajectories"],
        ),
        (
            &[
                "--vehicles",
                "10",
                "--duty-pct",
                "80",
                "--trajectories",
                "t.csv",
            ],
            &["--trajectories does nothing"],
        ),
        (
            &[
                "--vehicles",
                "10000",
                "--duty-pct",
                "80",
                "--record-every-s",
                "0.001",
                "--trajectories",
                "t.csv",
            ],
            &["samples", "MAX_BATCH_RECORDED_SAMPLES"],
        ),
        (
            &[
                "--vehicles",
                "2",
                "--duty-pct",
                "80",
                "--duration-s",
                "1",
                "--record-every-s",
                "1e12",
                "--trajectories",
                "t.csv",
            ],
            &["--record-every-s 1e12 is longer than --duration-s 1"],
        ),
        (
            &["--spec", sp, "--duty-pct", "80"],
            &["--duty-pct does nothing with --spec"],
        ),
        (
            &["--spec", sp, "--vehicles", "3"],
            &["--vehicles does nothing with --spec"],
        ),
        (
            &["--spec", sp, "--pitch-deg", "30"],
            &["--pitch-deg does nothing with --spec"],
        ),
    ];
    for (args, needles) in cases {
        let mut a = vec!["batch"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["--out", o]);
        refused(&a, &out, needles);
    }
}
