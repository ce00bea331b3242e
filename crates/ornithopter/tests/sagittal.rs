//! Reproduction targets of the report on the bundled reconstructed data, and dynamics
//! cases with known answers.

use std::path::{Path, PathBuf};

use ornithopter::models::aero::AeroModel;

use ornithopter::models::aero::Axis;

use ornithopter::models::aero::Interpolation;

use ornithopter::models::aero::OutOfGrid;

use ornithopter::analysis::trim::solve_trim;
use ornithopter::control::ConstantDuty;
use ornithopter::control::PidAltitudeHold;
use ornithopter::integrate::Integrator;
use ornithopter::lab::lab_files::h2bird_pipeline_bundle;
use ornithopter::lab::reconstruct::H2BirdReconstruction;
use ornithopter::models::aero::Table3;
use ornithopter::models::sagittal::BodyParams;
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::pipeline::LoadedModel;
use ornithopter::sim::simulate;
use ornithopter::sim::SimConfig;
use ornithopter::sim::SimError;
use ornithopter::sim::Termination;
use ornithopter::studies::sweep::open_loop_sweep;
use ornithopter::studies::sweep::report_duties_pct;

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird")
}

fn bundled() -> LoadedModel {
    load_model(&data_dir().join("model.toml")).expect("bundled model loads")
}

fn vehicle() -> Vehicle {
    let m = bundled();
    Vehicle {
        body: m.body,
        aero: m.aero,
    }
}

#[test]
fn regress_bundled_data_regenerate_bit_for_bit() {
    // The bundled tables are what the pipeline makes of the virtual lab's logs (fixed
    // seed), so regenerating them runs the lab and `model build --correction report`.
    let scratch = std::env::temp_dir().join(format!("ornithopter-regen-{}", std::process::id()));
    let files = h2bird_pipeline_bundle(&scratch);
    let _ = std::fs::remove_dir_all(&scratch);
    let files = files.unwrap();
    assert_eq!(files.len(), 7);
    for (name, text) in files {
        let on_disk = std::fs::read_to_string(data_dir().join(&name)).unwrap();
        assert!(
            on_disk == text,
            "data/h2bird/{name} differs from its generator; run `ornithopter data generate`"
        );
    }
}

#[test]
fn val_bundled_files_are_labelled_reconstructed() {
    let m = bundled();
    assert!(m.reconstructed);
    // The label is in the model file, which names every table it covers; the tables
    // themselves start with their header, so pandas reads them with its defaults.
    let toml = std::fs::read_to_string(data_dir().join("model.toml")).unwrap();
    assert!(toml.lines().next().unwrap().contains("RECONSTRUCTED"));
    for name in ["closed_wing.csv", "flapping.csv", "free_flight.csv"] {
        assert!(toml.contains(&format!("\"{name}\"")), "{name} not named");
        let t = std::fs::read_to_string(data_dir().join(name)).unwrap();
        let first = t.lines().next().unwrap();
        assert!(
            !first.starts_with('#') && first.contains("_"),
            "{name}: {first}"
        );
        assert!(!t.lines().any(|l| l.starts_with('#')), "{name}");
    }
}

#[test]
fn val_trim_at_85_pct_is_the_free_flight_point() {
    let t = solve_trim(&vehicle(), 85.0).unwrap();
    assert!((t.airspeed_mps - 1.3).abs() < 1e-6, "{}", t.airspeed_mps);
    assert!(
        (t.aoa_rad.to_degrees() - 53.0).abs() < 1e-5,
        "{}",
        t.aoa_rad.to_degrees()
    );
    assert!(t.passively_stable);
}

#[test]
fn val_every_report_duty_has_a_stable_trim_that_the_flight_settles_into() {
    let v = vehicle();
    let flights = open_loop_sweep(
        &v,
        &report_duties_pct(),
        SagittalState::report_initial(),
        &SimConfig::default(),
    )
    .unwrap();
    for f in &flights {
        let t = solve_trim(&v, f.duty_pct).unwrap();
        assert!(
            t.passively_stable,
            "{} % not stable: {:?}",
            f.duty_pct, t.modes
        );
        let s = f.steady;
        assert!(s.settled, "{} % did not settle: {s:?}", f.duty_pct);
        assert!(
            (s.airspeed_mps - t.airspeed_mps).abs() < 1e-3,
            "{} %",
            f.duty_pct
        );
        assert!(
            (s.aoa_rad - t.aoa_rad).abs().to_degrees() < 0.05,
            "{} %",
            f.duty_pct
        );
        assert!(
            (s.pitch_rad - t.pitch_rad).abs().to_degrees() < 0.05,
            "{} %",
            f.duty_pct
        );
        assert_eq!(f.outcome.out_of_grid.total(), 0);
        // Ranges of the report's Figures 3.2 to 3.7 over the whole flight.
        for smp in &f.outcome.samples {
            let st = smp.state;
            let pitch = st.theta_rad.to_degrees();
            let aoa = st.aoa_rad().to_degrees();
            assert!(
                (35.0..=65.0).contains(&pitch),
                "{} %: pitch {pitch}",
                f.duty_pct
            );
            assert!((0.5..=2.5).contains(&st.airspeed_mps()), "{} %", f.duty_pct);
            assert!((30.0..=80.0).contains(&aoa), "{} %: aoa {aoa}", f.duty_pct);
        }
        assert!((45.0..=55.0).contains(&s.pitch_rad.to_degrees()));
        assert!((35.0..=75.0).contains(&s.aoa_rad.to_degrees()));
        assert!((1.0..=2.5).contains(&s.airspeed_mps));
    }
}

#[test]
fn val_simulated_speed_tracks_free_flight_up_to_85_pct_and_departs_above() {
    let m = bundled();
    let ff = m.free_flight.clone().unwrap();
    let v = Vehicle {
        body: m.body,
        aero: m.aero,
    };
    for p in &ff {
        let t = solve_trim(&v, p.duty_pct).unwrap();
        let err = (t.airspeed_mps - p.airspeed_mps).abs();
        if p.duty_pct <= 85.0 {
            assert!(err < 0.3, "{} %: {err}", p.duty_pct);
        } else {
            assert!(err > 0.3, "{} %: {err}", p.duty_pct);
            // The report: simulated speed falls above 85 % while the real one rises.
            assert!(t.airspeed_mps < 1.3);
        }
    }
}

#[test]
fn val_raw_data_follow_the_reports_figure_ranges_and_trends() {
    let r = H2BirdReconstruction::default();
    let raw = r.raw();
    for v in &raw.flapping.values {
        assert!((-0.02..=0.12).contains(&v[0]) && (-0.02..=0.12).contains(&v[1]));
        assert!((-1.55e-3..=-0.95e-3).contains(&v[2]), "{}", v[2]);
    }
    let t: Vec<f64> = raw.flapping.values.iter().map(|v| v[0]).collect();
    assert!(t.windows(2).all(|w| w[1] > w[0]), "thrust rises with duty");
    for (i, v) in raw.closed.values.iter().enumerate() {
        let a = raw.closed.aoa_rad[i / raw.closed.airspeed_mps.len()];
        let (s, c) = a.sin_cos();
        let horizontal = v[0] * c - v[1] * s;
        let vertical = v[0] * s + v[1] * c;
        assert!(horizontal.abs() <= 0.2 && vertical.abs() <= 0.2);
        assert!((-10e-3..=6.1e-3).contains(&v[2]));
    }
    // Figure 2.12: the uncorrected moment at 85 %, 53 degrees falls with airspeed; 2.13:
    // the corrected one rises and crosses zero at 1.3 m/s.
    let m = bundled();
    let initial = m.stage(|_| false).unwrap().unwrap();
    let a = 53f64.to_radians();
    let speeds: Vec<f64> = (0..=30).map(|i| 0.1 * i as f64).collect();
    let orig: Vec<f64> = speeds
        .iter()
        .map(|&s| initial.forces(85.0, a, s).0.moment_nm)
        .collect();
    let adj: Vec<f64> = speeds
        .iter()
        .map(|&s| m.aero.forces(85.0, a, s).0.moment_nm)
        .collect();
    assert!(orig.windows(2).all(|w| w[1] <= w[0]));
    assert!(adj.windows(2).all(|w| w[1] >= w[0]));
    assert!(m.aero.forces(85.0, a, 1.3).0.moment_nm.abs() < 1e-15);
}

fn zero_model() -> AeroModel {
    let ax = |n: &str| Axis::new(n, vec![-10.0, 100.0], OutOfGrid::Clamp).unwrap();
    AeroModel::from_effective(
        Table3::new(
            [ax("duty_pct"), ax("aoa_rad"), ax("airspeed_mps")],
            vec![[0.0; 3]; 8],
            Interpolation::Linear,
        )
        .unwrap(),
    )
}

fn constant_model(f: [f64; 3]) -> AeroModel {
    let ax = |n: &str, lo: f64, hi: f64| Axis::new(n, vec![lo, hi], OutOfGrid::Clamp).unwrap();
    AeroModel::from_effective(
        Table3::new(
            [
                ax("duty_pct", 0.0, 100.0),
                ax("aoa_rad", -4.0, 4.0),
                ax("airspeed_mps", 0.0, 100.0),
            ],
            vec![f; 8],
            Interpolation::Linear,
        )
        .unwrap(),
    )
}

#[test]
fn val_ballistic_flight_with_aerodynamics_off_is_a_parabola() {
    let v = Vehicle {
        body: BodyParams::h2bird(),
        aero: zero_model(),
    };
    let init = SagittalState::from_world_velocity(0.0, 0.0, 2.0, 3.0, 0.4, 0.0);
    let cfg = SimConfig {
        duration_s: 1.0,
        ..SimConfig::default()
    };
    let out = simulate(&v, &mut ConstantDuty { duty_pct: 50.0 }, init, &cfg).unwrap();
    let s = out.samples.last().unwrap();
    let t = s.t_s;
    assert!((t - 1.0).abs() < 1e-12);
    assert!((s.state.x_m - 2.0 * t).abs() < 1e-9, "{}", s.state.x_m);
    assert!(
        (s.state.z_m - (3.0 * t - 0.5 * 9.81 * t * t)).abs() < 1e-9,
        "{}",
        s.state.z_m
    );
    assert!((s.state.theta_rad - 0.4).abs() < 1e-15);
}

#[test]
fn val_pure_rotation_under_constant_moment_and_damping() {
    let mut body = BodyParams::h2bird();
    body.gravity_mps2 = 0.0;
    let m_nm = 1e-4;
    let v = Vehicle {
        body,
        aero: constant_model([0.0, 0.0, m_nm]),
    };
    let cfg = SimConfig {
        duration_s: 0.5,
        ..SimConfig::default()
    };
    let out = simulate(
        &v,
        &mut ConstantDuty { duty_pct: 50.0 },
        SagittalState::default(),
        &cfg,
    )
    .unwrap();
    let s = out.samples.last().unwrap().state;
    let (c, a) = (body.pitch_damping_per_s, m_nm / body.iyy_kgm2);
    let t: f64 = 0.5;
    let q = a / c * (1.0 - (-c * t).exp());
    let theta = a / c * (t - (1.0 - (-c * t).exp()) / c);
    assert!(
        (s.q_radps - q).abs() < 1e-9 * q.abs().max(1.0),
        "{} vs {q}",
        s.q_radps
    );
    assert!(
        (s.theta_rad - theta).abs() < 1e-9,
        "{} vs {theta}",
        s.theta_rad
    );
    assert!(s.x_m.abs() < 1e-15 && s.z_m.abs() < 1e-15);
}

#[test]
fn val_dormand_prince_and_rk4_agree_on_an_open_loop_flight() {
    let v = vehicle();
    let init = SagittalState::report_initial();
    let run = |i: Integrator| {
        let cfg = SimConfig {
            duration_s: 5.0,
            integrator: i,
            ..SimConfig::default()
        };
        simulate(&v, &mut ConstantDuty { duty_pct: 80.0 }, init, &cfg).unwrap()
    };
    let a = run(Integrator::default()).samples.last().unwrap().state;
    let b = run(Integrator::dormand_prince())
        .samples
        .last()
        .unwrap()
        .state;
    assert!((a.x_m - b.x_m).abs() < 1e-6 && (a.z_m - b.z_m).abs() < 1e-6);
    assert!((a.theta_rad - b.theta_rad).abs() < 1e-6);
}

#[test]
fn val_ground_plane_stops_the_run_at_contact() {
    let v = vehicle();
    let cfg = SimConfig {
        ground_z_m: Some(-0.5),
        ..SimConfig::default()
    };
    let out = simulate(
        &v,
        &mut ConstantDuty { duty_pct: 70.0 },
        SagittalState::report_initial(),
        &cfg,
    )
    .unwrap();
    match out.termination {
        Termination::GroundContact { t_s } => assert!(t_s > 1.0 && t_s < 15.0, "{t_s}"),
        t => panic!("expected ground contact, got {t:?}"),
    }
    assert!(out.samples.last().unwrap().state.z_m < -0.5);
}

#[test]
fn regress_divergence_is_an_error_not_output() {
    let v = Vehicle {
        body: BodyParams::h2bird(),
        aero: constant_model([1.0, 0.0, 0.0]),
    };
    let err = simulate(
        &v,
        &mut ConstantDuty { duty_pct: 50.0 },
        SagittalState::default(),
        &SimConfig::default(),
    )
    .unwrap_err();
    assert!(matches!(err, SimError::Diverged { .. }), "{err}");
}

#[test]
fn val_out_of_grid_lookups_are_counted_and_error_policy_stops_the_run() {
    let mut v = vehicle();
    // Commands are flown as given (not saturated to the grid) so the look-ups leave it.
    let cfg = SimConfig {
        duration_s: 1.0,
        duty_limits: ornithopter::sim::DutyLimits::Physical,
        ..SimConfig::default()
    };
    let out = simulate(
        &v,
        &mut ConstantDuty { duty_pct: 30.0 },
        SagittalState::report_initial(),
        &cfg,
    )
    .unwrap();
    // Four RK4 stages per step, every one below the duty axis.
    assert_eq!(out.out_of_grid.duty[0], 4 * 1000);
    assert_eq!(out.out_of_grid.duty[1], 0);
    let mut table = v.aero.table().clone();
    table.axes_mut()[0].set_policy(OutOfGrid::Error);
    v.aero = AeroModel::from_effective(table);
    let err = simulate(
        &v,
        &mut ConstantDuty { duty_pct: 30.0 },
        SagittalState::report_initial(),
        &cfg,
    )
    .unwrap_err();
    match err {
        SimError::OutOfGrid {
            axis, value, min, ..
        } => {
            assert_eq!(axis, "duty_pct");
            assert_eq!(value, 30.0);
            assert_eq!(min, 50.0);
        }
        e => panic!("{e}"),
    }
}

#[test]
fn val_pid_altitude_hold_reaches_and_holds_its_set_point() {
    let v = vehicle();
    let trim = solve_trim(&v, 85.0).unwrap();
    let mut pid = PidAltitudeHold::new(1.0, 85.0);
    let cfg = SimConfig {
        duration_s: 40.0,
        control_period_s: 0.01,
        ..SimConfig::default()
    };
    let out = simulate(&v, &mut pid, trim.state(), &cfg).unwrap();
    let tail: Vec<_> = out.samples.iter().filter(|s| s.t_s > 25.0).collect();
    for s in tail {
        assert!(
            (s.state.z_m - 1.0).abs() < 0.03,
            "z = {} at {}",
            s.state.z_m,
            s.t_s
        );
    }
}
