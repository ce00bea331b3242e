//! End-to-end tests of `ornithopter batch --body 3d`: the final-state file in
//! `simulate3d`'s columns, agreement with `simulate3d` row for row on the exact path,
//! and hostile spec files and flags refused with the file, line and column or the flag,
//! with nothing written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .args(args)
        .output()
        .expect("runs")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ornithopter-batch3d-{tag}-{}", std::process::id()));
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

fn refused(o: &Output, needles: &[&str]) {
    assert!(!o.status.success(), "should fail");
    let err = String::from_utf8_lossy(&o.stderr);
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

#[test]
fn val_spec_rows_on_the_exact_path_are_simulate3d_final_rows() {
    let d = scratch("exact");
    let spec = d.join("vehicles.csv");
    std::fs::write(
        &spec,
        "duty_pct,heading_command_deg,elevator_deg,wind_x_mps,wind_y_mps,wind_z_mps\n85,20,2,0.3,-0.2,0.1\n90,0,0,0,0,0\n",
    )
    .unwrap();
    let out = d.join("final.csv");
    let o = run(&[
        "batch",
        "--body",
        "3d",
        "--spec",
        s(&spec),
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
    assert_eq!(lines.len(), 3);
    assert_eq!(
        lines[0],
        "vehicle,status,event_t_s,t_s,x_m,y_m,z_m,roll_deg,pitch_deg,heading_deg,u_mps,v_mps,w_mps,p_dps,q_dps,r_dps,airspeed_mps,aoa_deg,sideslip_deg,duty_pct,heading_command_deg,elevator_deg,out_of_grid_lookups"
    );
    for (i, (duty, cmd, elev, wind)) in [("85", "20", "2", "0.3,-0.2,0.1"), ("90", "0", "0", "")]
        .iter()
        .enumerate()
    {
        let single = d.join(format!("single{i}.csv"));
        let mut args = vec![
            "simulate3d",
            "--duty-pct",
            duty,
            "--heading-command-deg",
            cmd,
            "--elevator-deg",
            elev,
            "--duration-s",
            "2",
            "--out",
            s(&single),
        ];
        if !wind.is_empty() {
            args.extend(["--wind-mps", wind]);
        }
        ok(&run(&args));
        let st = std::fs::read_to_string(&single).unwrap();
        let last = st.lines().last().unwrap();
        let row: Vec<&str> = lines[1 + i].split(',').collect();
        assert_eq!(row[0], i.to_string());
        assert_eq!(row[1], "ok");
        assert_eq!(row[2], "");
        assert_eq!(row[3..row.len() - 1].join(","), last, "vehicle {i}");
    }
}

#[test]
fn val_flags_mode_flies_identical_vehicles_and_names_the_file() {
    let d = scratch("flags");
    let out = d.join("final.csv");
    let o = run(&[
        "batch",
        "--body",
        "3d",
        "--vehicles",
        "5",
        "--duty-pct",
        "80",
        "--duration-s",
        "1",
        "--threads",
        "2",
        "--out",
        s(&out),
    ]);
    ok(&o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("wrote {}", out.display())),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 5);
    let tail = |r: &str| r.split_once(',').unwrap().1.to_string();
    assert!(rows.iter().all(|r| tail(r) == tail(rows[0])));
    assert!(rows[0].starts_with("0,ok,,1.0000,"));
}

#[test]
fn regress_hostile_spec_files_are_refused_with_file_line_and_column() {
    let d = scratch("hostile");
    let out = d.join("final.csv");
    let cases: [(&str, &[&str]); 8] = [
        (
            "duty_pct,bogus_m\n85,1\n",
            &["line 1, column 2", "unknown column `bogus_m`"],
        ),
        (
            "heading_command_deg\n10\n",
            &["line 1", "`duty_pct` is missing"],
        ),
        (
            "duty_pct,heading_command_deg\n85,0\n85,nan\n",
            &["line 3, column 2 `heading_command_deg`", "not a finite"],
        ),
        (
            "duty_pct,roll_deg\n85,400\n",
            &["line 2, column 2 `roll_deg`", "-360 and 360"],
        ),
        (
            "duty_pct\n120\n",
            &["line 2, column 1 `duty_pct`", "duty grid"],
        ),
        (
            "duty_pct,y_m,izz_kgm2\n85,0,-1\n",
            &["line 2, column 3 `izz_kgm2`"],
        ),
        (
            "duty_pct,wind_y_mps\n85,70\n",
            &["line 2, column 2 `wind_y_mps`"],
        ),
        (
            "duty_pct,x_m\n85\n",
            &["line 2", "1 fields, the header has 2"],
        ),
    ];
    for (k, (text, needles)) in cases.iter().enumerate() {
        let spec = d.join(format!("spec{k}.csv"));
        std::fs::write(&spec, text).unwrap();
        let o = run(&[
            "batch",
            "--body",
            "3d",
            "--spec",
            s(&spec),
            "--out",
            s(&out),
        ]);
        let mut n = needles.to_vec();
        let shown = spec.display().to_string();
        n.push(&shown);
        refused(&o, &n);
        assert!(!out.exists(), "case {k} wrote a file");
    }
}

#[test]
fn regress_flags_that_do_nothing_for_the_3d_body_are_errors() {
    let d = scratch("flags-bad");
    let out = d.join("final.csv");
    let o = run(&[
        "batch",
        "--body",
        "3d",
        "--vehicles",
        "2",
        "--duty-pct",
        "80",
        "--record-every-s",
        "0.1",
        "--trajectories",
        s(&d.join("t.csv")),
        "--out",
        s(&out),
    ]);
    refused(&o, &["--record-every-s does nothing with --body 3d"]);
    let spec = d.join("v.csv");
    std::fs::write(&spec, "duty_pct\n85\n").unwrap();
    let o = run(&[
        "batch",
        "--body",
        "3d",
        "--spec",
        s(&spec),
        "--pitch-deg",
        "30",
        "--out",
        s(&out),
    ]);
    refused(&o, &["--pitch-deg does nothing with --spec"]);
    let o = run(&[
        "batch",
        "--body",
        "4d",
        "--spec",
        s(&spec),
        "--out",
        s(&out),
    ]);
    refused(&o, &["4d"]);
    assert!(!out.exists());
}
