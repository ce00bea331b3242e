//! End-to-end tests of the `ornithopter yaw` commands.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ornithopter::random::gaussian;
use rand::{Rng, SeedableRng};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .args(args)
        .output()
        .expect("runs")
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `yaw sysid --format json ARGS` in `dir`, which must succeed.
fn sysid_json(dir: &Path, args: &[&str]) -> serde_json::Value {
    let mut a = vec!["yaw", "sysid", "--format", "json"];
    a.extend_from_slice(args);
    let o = run_in(dir, &a);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn num(j: &serde_json::Value, k: &str) -> f64 {
    j[k].as_f64().unwrap_or_else(|| panic!("{k} in {j}"))
}

/// A heading log from a known K, R (and delay): the closed-form response to held steps
/// at jittered sample times, with Gaussian noise, headings wrapped to +-180 degrees.
struct Gen {
    /// `reference_heading_deg` or `tail_command_pct`.
    input: &'static str,
    k: f64,
    r: f64,
    delay: f64,
    /// Input before the first step (degrees or percent) and the steps (time, size).
    u0: f64,
    steps: Vec<(f64, f64)>,
    start: f64,
    end: f64,
    /// Measured sample rate, Hz, with 30 % jitter of the interval.
    hz: f64,
    /// The input on its own time base at this rate.
    input_hz: Option<f64>,
    /// Heading noise, degrees.
    noise_deg: f64,
    seed: u64,
}

impl Default for Gen {
    fn default() -> Self {
        Self {
            input: "reference_heading_deg",
            k: 0.95,
            r: 0.62,
            delay: 0.0,
            u0: 0.0,
            steps: vec![(0.0, 90.0)],
            start: -1.0,
            end: 4.0,
            hz: 150.0,
            input_hz: None,
            noise_deg: 1.0,
            seed: 1,
        }
    }
}

fn wrap_deg(v: f64) -> f64 {
    v - 360.0 * ((v + 180.0) / 360.0).floor()
}

impl Gen {
    fn times(&self, rng: &mut rand_pcg::Pcg64, hz: f64, start: f64) -> Vec<f64> {
        let mut t = start;
        let mut out = Vec::new();
        while t <= self.end {
            out.push((t * 1e6).round() / 1e6);
            t += (1.0 + 0.3 * (2.0 * rng.random::<f64>() - 1.0)) / hz;
        }
        out
    }

    /// Input times and values, measured times and headings (degrees, wrapped).
    fn signals(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(self.seed);
        let ty = self.times(&mut rng, self.hz, self.start);
        let tu = match self.input_hz {
            Some(hz) => self.times(&mut rng, hz, self.start - 0.05),
            None => ty.clone(),
        };
        // Held between samples, a step acts from the first input sample at or after it.
        let eff: Vec<(f64, f64)> = self
            .steps
            .iter()
            .map(|&(ts, a)| (tu[tu.partition_point(|&t| t < ts)], a))
            .collect();
        let heading = self.input == "reference_heading_deg";
        let u = tu
            .iter()
            .map(|&t| {
                let v = self.u0 + eff.iter().filter(|s| t >= s.0).map(|s| s.1).sum::<f64>();
                if heading {
                    wrap_deg(v)
                } else {
                    v
                }
            })
            .collect();
        let y0 = if heading { self.k * self.u0 } else { 30.0 };
        let y = ty
            .iter()
            .map(|&t| {
                let mut y = y0;
                for &(s, a) in &eff {
                    let te = t - s - self.delay;
                    if te > 0.0 {
                        let e = (-te / self.r).exp();
                        y += if heading {
                            self.k * a * (1.0 - e)
                        } else {
                            self.k * a * (te - self.r * (1.0 - e))
                        };
                    }
                }
                wrap_deg(y + self.noise_deg * gaussian(&mut rng))
            })
            .collect();
        (tu, u, ty, y)
    }

    /// One file, one time base (needs `input_hz: None`).
    fn common_csv(&self) -> String {
        let (tu, u, ty, y) = self.signals();
        assert_eq!(tu, ty);
        let mut s = format!(
            "time_s,{},measured_heading_deg
",
            self.input
        );
        for i in 0..ty.len() {
            s.push_str(&format!(
                "{},{:.4},{:.4}
",
                ty[i], u[i], y[i]
            ));
        }
        s
    }

    /// One file, each signal with its own time column (empty cells where it has none).
    fn separate_csv(&self) -> String {
        let (tu, u, ty, y) = self.signals();
        let mut s = format!(
            "input_time_s,{},measured_time_s,measured_heading_deg
",
            self.input
        );
        for i in 0..tu.len().max(ty.len()) {
            let a = tu
                .get(i)
                .map(|t| format!("{t},{:.4}", u[i]))
                .unwrap_or(",".into());
            let b = ty
                .get(i)
                .map(|t| format!("{t},{:.4}", y[i]))
                .unwrap_or(",".into());
            s.push_str(&format!(
                "{a},{b}
"
            ));
        }
        s
    }

    fn measured_csv(&self) -> String {
        let (_, _, ty, y) = self.signals();
        let mut s = String::from(
            "time_s,measured_heading_deg
",
        );
        for i in 0..ty.len() {
            s.push_str(&format!(
                "{},{:.4}
",
                ty[i], y[i]
            ));
        }
        s
    }

    fn input_csv(&self) -> String {
        let (tu, u, _, _) = self.signals();
        let mut s = format!(
            "time_s,{}
",
            self.input
        );
        for i in 0..tu.len() {
            s.push_str(&format!(
                "{},{:.4}
",
                tu[i], u[i]
            ));
        }
        s
    }
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ornithopter-yaw-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn val_sysid_of_bundled_log_gives_report_values_within_2_percent() {
    let d = scratch("sysid");
    let fig = d.join("fig4_1");
    let o = run_in(
        &d,
        &[
            "yaw",
            "sysid",
            "--format",
            "json",
            "--figure",
            fig.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "k",
        "r_s",
        "delay_s",
        "rise_time_s",
        "min_turn_radius_m",
        "residual_rad",
        "r_squared",
        "rms_residual_fraction",
    ] {
        assert!(j[k].is_f64(), "missing {k}");
    }
    assert!((j["k"].as_f64().unwrap() / 0.95 - 1.0).abs() < 0.02);
    assert!((j["r_s"].as_f64().unwrap() / 0.62 - 1.0).abs() < 0.02);
    for ext in ["svg", "png", "csv", "csv.json"] {
        assert!(d.join(format!("fig4_1.{ext}")).is_file(), "{ext}");
    }
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("fig4_1.csv.json")).unwrap()).unwrap();
    assert_eq!(side["synthetic"], true);
    assert_eq!(side["fit"]["k"], j["k"]);
    let svg = std::fs::read_to_string(d.join("fig4_1.svg")).unwrap();
    assert!(svg.contains("90-degree clockwise turn"), "title");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_sysid_writes_nothing_unless_a_figure_is_asked_for() {
    let d = scratch("sysid-quiet");
    for args in [
        &["yaw", "sysid", "--format", "json"][..],
        &["yaw", "sysid"][..],
    ] {
        let o = run_in(&d, args);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!stdout(&o).contains("wrote") && !stderr(&o).contains("wrote"));
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert!(left.is_empty(), "{args:?} wrote {left:?}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_a_figure_that_would_replace_the_log_is_refused() {
    let d = scratch("sysid-clobber");
    let log = Gen::default().common_csv();
    std::fs::write(d.join("x.csv"), &log).unwrap();
    std::fs::write(d.join("m.csv"), Gen::default().measured_csv()).unwrap();
    std::fs::write(d.join("i.csv"), Gen::default().input_csv()).unwrap();
    for args in [
        &["--log", "x.csv", "--figure", "x"][..],
        &["--log", "./x.csv", "--figure", "x.svg"][..],
        &["--log", "m.csv", "--input-log", "i.csv", "--figure", "i"][..],
    ] {
        let mut a = vec!["yaw", "sysid"];
        a.extend_from_slice(args);
        let o = run_in(&d, &a);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(
            stderr(&o).contains("would replace what the command reads"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(std::fs::read_to_string(d.join("x.csv")).unwrap(), log);
    assert!(!d.join("x.svg").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_sysid_recovers_k_and_r_within_2_percent_on_wrapped_noisy_jittered_logs() {
    let d = scratch("sysid-recover");
    for (i, (k, r, hz, from, to)) in [
        (0.95, 0.62, 100.0, 135.0, 225.0),
        (0.95, 0.62, 200.0, -170.0, 100.0),
        (0.85, 0.40, 150.0, 10.0, -80.0),
        (1.00, 0.90, 120.0, 170.0, 350.0),
    ]
    .into_iter()
    .enumerate()
    {
        let g = Gen {
            k,
            r,
            u0: from,
            steps: vec![(0.0, to - from)],
            hz,
            seed: 100 + i as u64,
            ..Gen::default()
        };
        let f = d.join(format!("w{i}.csv"));
        std::fs::write(&f, g.common_csv()).unwrap();
        let j = sysid_json(&d, &["--log", f.to_str().unwrap()]);
        let (fk, fr) = (num(&j, "k"), num(&j, "r_s"));
        assert!((fk / k - 1.0).abs() < 0.02, "{i}: K = {fk}, truth {k}");
        assert!((fr / r - 1.0).abs() < 0.02, "{i}: R = {fr}, truth {r}");
        assert!((num(&j, "step_amplitude_rad") - (to - from).to_radians()).abs() < 1e-6);
        // Every case but 10 -> -80 degrees crosses +-180 degrees.
        assert_eq!(
            j["unwrapped_input_wraps"].as_u64().unwrap() >= 1,
            i != 2,
            "{i}"
        );
        assert_eq!(j["poor_fit"], false);
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_ramp_noise_and_constant_references_are_refused_with_what_to_change() {
    let d = scratch("sysid-refuse");
    let g = Gen::default();
    let (tu, _, ty, y) = g.signals();
    let write = |name: &str, u: &dyn Fn(f64) -> f64| {
        let mut s = String::from("time_s,reference_heading_deg,measured_heading_deg\n");
        for (t, y) in tu.iter().zip(&y) {
            s.push_str(&format!("{t},{},{y}\n", u(*t)));
        }
        assert_eq!(tu, ty);
        std::fs::write(d.join(name), s).unwrap();
    };
    write("ramp.csv", &|t| (10.0 * t).clamp(-20.0, 90.0));
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let noise: Vec<f64> = (0..tu.len()).map(|_| 20.0 * gaussian(&mut rng)).collect();
    let mut s = String::from("time_s,reference_heading_deg,measured_heading_deg\n");
    for i in 0..tu.len() {
        s.push_str(&format!("{},{},{}\n", tu[i], noise[i], y[i]));
    }
    std::fs::write(d.join("noise.csv"), s).unwrap();
    write("constant.csv", &|_| 30.0);
    for (f, want) in [
        ("ramp.csv", "a ramp"),
        ("noise.csv", "noise"),
        ("constant.csv", "constant"),
    ] {
        let o = run_in(&d, &["yaw", "sysid", "--log", f, "--figure", "fig"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{f}: {e}");
        assert!(
            e.contains("is not a step") && e.contains(want) && e.contains("--t0-s/--t1-s"),
            "{f}: {e}"
        );
        assert!(!d.join("fig.svg").exists());
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_delay_fit_converges_at_zero_and_finds_a_planted_delay() {
    let d = scratch("sysid-delay");
    // Three logs without delay and one with 50 ms: every fit converges to within 10 ms
    // of the truth; the 95 % interval holds it (for the zero delays in at least 2 of 3,
    // so one unlucky draw in twenty cannot fail the test).
    let mut covered = 0;
    for (i, delay) in [0.0, 0.0, 0.0, 0.05].into_iter().enumerate() {
        let g = Gen {
            delay,
            seed: 40 + i as u64,
            ..Gen::default()
        };
        let f = d.join(format!("d{i}.csv"));
        std::fs::write(&f, g.common_csv()).unwrap();
        let j = sysid_json(&d, &["--log", f.to_str().unwrap(), "--delay"]);
        let ci = j["delay_ci95_s"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        let est = num(&j, "delay_s");
        assert!(lo <= est && est <= hi && hi - lo < 0.03, "{i}: {j}");
        assert!((est - delay).abs() < 0.01, "{i}: {est}");
        covered += usize::from(lo <= delay && delay <= hi);
        if delay > 0.0 {
            assert!(lo <= delay && delay <= hi, "{j}");
        }
        assert!((num(&j, "k") / 0.95 - 1.0).abs() < 0.02, "{i}");
        assert!((num(&j, "r_s") / 0.62 - 1.0).abs() < 0.02, "{i}");
    }
    assert!(covered >= 3, "{covered}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_t0_t1_pick_a_segment_and_are_checked() {
    let d = scratch("sysid-seg");
    let g = Gen {
        steps: vec![(0.0, 90.0), (4.0, -45.0)],
        end: 8.0,
        ..Gen::default()
    };
    std::fs::write(d.join("two.csv"), g.common_csv()).unwrap();
    let both = sysid_json(&d, &["--log", "two.csv"]);
    assert_eq!(both["steps"].as_array().unwrap().len(), 2);
    let second = sysid_json(&d, &["--log", "two.csv", "--t0-s", "3.5", "--t1-s", "7.9"]);
    let steps = second["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 1);
    assert!((steps[0]["amplitude"].as_f64().unwrap() + 45f64.to_radians()).abs() < 1e-6);
    for j in [&both, &second] {
        assert!((num(j, "k") / 0.95 - 1.0).abs() < 0.02, "{j}");
        assert!((num(j, "r_s") / 0.62 - 1.0).abs() < 0.02, "{j}");
    }
    for (args, want) in [
        (
            &["--t0-s", "nan"][..],
            "--t0-s NaN: must be a finite number",
        ),
        (&["--t0-s", "-9"][..], "--t0-s -9: before the log's start"),
        (&["--t1-s", "99"][..], "--t1-s 99: after the log's end"),
        (&["--t0-s", "2", "--t1-s", "1"][..], "--t1-s 1: not after"),
        (
            &["--t0-s", "1", "--t1-s", "1.1"][..],
            "measured samples in the segment",
        ),
        (
            &["--t0-s", "0.5", "--t1-s", "3"][..],
            "is constant over the segment",
        ),
        (
            &["--t0-s", "3.95", "--t1-s", "7.9"][..],
            "before the first step",
        ),
    ] {
        let mut a = vec!["yaw", "sysid", "--log", "two.csv"];
        a.extend_from_slice(args);
        let o = run_in(&d, &a);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_reference_and_measurement_on_separate_time_bases_one_file_or_two() {
    let d = scratch("sysid-bases");
    // Reference at 10 Hz (a ground station), heading at 200 Hz with jitter (on board).
    let g = Gen {
        steps: vec![(0.02, 90.0)],
        u0: 170.0,
        hz: 200.0,
        input_hz: Some(10.0),
        seed: 8,
        ..Gen::default()
    };
    let (one, meas, input) = (g.separate_csv(), g.measured_csv(), g.input_csv());
    std::fs::write(d.join("one.csv"), one).unwrap();
    std::fs::write(d.join("m.csv"), meas).unwrap();
    std::fs::write(d.join("i.csv"), input).unwrap();
    let a = sysid_json(&d, &["--log", "one.csv"]);
    let b = sysid_json(&d, &["--log", "m.csv", "--input-log", "i.csv"]);
    for j in [&a, &b] {
        assert!((num(j, "k") / 0.95 - 1.0).abs() < 0.02, "{j}");
        assert!((num(j, "r_s") / 0.62 - 1.0).abs() < 0.02, "{j}");
    }
    assert_eq!(a["k"], b["k"]);
    // The two files must not both carry the input.
    let o = run_in(
        &d,
        &["yaw", "sysid", "--log", "one.csv", "--input-log", "i.csv"],
    );
    assert!(
        stderr(&o).contains("gives the measurement only"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_tail_command_input_identifies_the_heading_rate_lag() {
    let d = scratch("sysid-tail");
    // A 20 % tail-command step turning the vehicle at 1.5 deg/s per %: the heading is the
    // integral of the lagged rate.
    let g = Gen {
        input: "tail_command_pct",
        k: 1.5,
        r: 0.3,
        u0: 5.0,
        steps: vec![(0.0, 20.0)],
        end: 3.0,
        hz: 120.0,
        seed: 12,
        ..Gen::default()
    };
    std::fs::write(d.join("tail.csv"), g.common_csv()).unwrap();
    let j = sysid_json(&d, &["--log", "tail.csv"]);
    assert_eq!(j["k_unit"], "rad/s per %");
    assert!((num(&j, "k").to_degrees() / 1.5 - 1.0).abs() < 0.02, "{j}");
    assert!((num(&j, "r_s") / 0.3 - 1.0).abs() < 0.02, "{j}");
    assert!(j["min_turn_radius_m"].is_null());
    let o = run_in(
        &d,
        &["yaw", "sysid", "--log", "tail.csv", "--speed-mps", "1.2"],
    );
    assert!(
        stderr(&o).contains("--speed-mps 1.2") && stderr(&o).contains("only the heading model"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_poor_fit_is_printed_and_the_step_size_comes_from_the_data() {
    let d = scratch("sysid-poor");
    // A 45-degree step followed by a heading that overshoots: no first-order lag fits.
    let mut s = String::from("time_s,reference_heading_deg,measured_heading_deg\n");
    for i in 0..500 {
        let t = -1.0 + 0.01 * i as f64;
        let (z, w) = (0.3f64, 4.0f64);
        let wd = w * (1.0 - z * z).sqrt();
        let tp = t.max(0.0);
        let e = (-z * w * tp).exp() * ((wd * tp).cos() + z * w / wd * (wd * tp).sin());
        let r = if t >= 0.0 { 45.0 } else { 0.0 };
        s.push_str(&format!("{t:.2},{r},{}\n", 45.0 * (1.0 - e)));
    }
    std::fs::write(d.join("osc.csv"), s).unwrap();
    let o = run_in(&d, &["yaw", "sysid", "--log", "osc.csv", "--figure", "fig"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("warning: poor fit") && e.contains("5 % threshold"),
        "{e}"
    );
    assert!(stdout(&o).contains("R^2 ="), "{}", stdout(&o));
    let svg = std::fs::read_to_string(d.join("fig.svg")).unwrap();
    assert!(svg.contains("45-degree clockwise turn") && !svg.contains("90-degree"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_montecarlo_csv_is_identical_on_one_and_two_threads() {
    let d = scratch("mc");
    let a = d.join("a.csv");
    let b = d.join("b.csv");
    for (p, t) in [(&a, "1"), (&b, "2")] {
        let o = run(&[
            "yaw",
            "montecarlo",
            "--grid-m",
            "0.3",
            "--trials",
            "8",
            "--seed",
            "7",
            "--threads",
            t,
            "--out",
            p.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let ta = std::fs::read_to_string(&a).unwrap();
    assert!(ta
        .lines()
        .next()
        .unwrap()
        .starts_with("x_m,y_m,trials,successes,probability"));
    assert!(ta.lines().count() > 10);
    assert_eq!(ta, std::fs::read_to_string(&b).unwrap());
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn val_reachable_csv_has_documented_columns_and_geometry_bounds_closed_loop() {
    let d = scratch("reach");
    let p = d.join("r.csv");
    let o = run(&[
        "yaw",
        "reachable",
        "--grid-m",
        "0.2",
        "--out",
        p.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = std::fs::read_to_string(&p).unwrap();
    let mut lines = t.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("x_m,y_m,geometric_feasible,closed_loop_success"));
    let mut n = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        // A start the geometry rules out never succeeds in closed loop.
        if f[2] == "false" || f[2] == "0" {
            assert!(f[3] == "false" || f[3] == "0", "{l}");
        }
        n += 1;
    }
    assert!(n > 20);
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn regress_bad_override_exits_non_zero_with_the_key() {
    let o = run(&[
        "yaw",
        "montecarlo",
        "--set",
        "guidance.no_such_gain=1",
        "--out",
        "/tmp/never.csv",
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no_such_gain"), "{e}");
}

#[test]
fn regress_a_yaw_sidecar_missing_or_adding_a_setting_is_refused_naming_file_and_key() {
    let d = scratch("sidecar-keys");
    for i in 0..2 {
        let sh = format!("{i}/2");
        let out = format!("r{i}.csv");
        let a = [
            "yaw",
            "reachable",
            "--grid-m",
            "0.5",
            "--shard",
            &sh,
            "--out",
            &out,
        ];
        let o = run_in(&d, &a);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let side = std::fs::read_to_string(d.join("r0.csv.json")).unwrap();
    let side1 = std::fs::read_to_string(d.join("r1.csv.json")).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Map<String, serde_json::Value>)| {
        for (k, s) in [&side, &side1].iter().enumerate() {
            let mut v: serde_json::Value = serde_json::from_str(s).unwrap();
            f(v["shard"]["settings"].as_object_mut().unwrap());
            let text = serde_json::to_string_pretty(&v).unwrap();
            std::fs::write(d.join(format!("r{k}.csv.json")), text).unwrap();
        }
    };
    let merge = ["merge-shards", "--out", "m.csv", "r0.csv", "r1.csv"];
    edit(&|s| {
        s.remove("grid_m");
    });
    let o = run_in(&d, &merge);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("r0.csv.json") && e.contains("missing field `grid_m`"),
        "{e}"
    );
    edit(&|s| {
        s.insert("trials".into(), 40.into());
    });
    let e = stderr(&run_in(&d, &merge));
    assert!(
        e.contains("r0.csv.json") && e.contains("unknown field `trials`"),
        "{e}"
    );
    assert!(!d.join("m.csv").exists());
    let _ = std::fs::remove_dir_all(d);
}
