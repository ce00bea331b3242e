//! Closed-loop tests of the LQR and MPC on the nonlinear model, and of the comparison
//! runner's divergence reporting.

use std::path::Path;

use ornithopter::control::lqr::LqrController;

use ornithopter::control::lqr::LqrDesign;

use ornithopter::control::lqr::LqrKind;

use ornithopter::analysis::linear::ControlStates;
use ornithopter::analysis::linear::LinearModel;
use ornithopter::analysis::trim::solve_trim;
use ornithopter::control::lqr::LqrWeights;
use ornithopter::control::mpc::MpcController;
use ornithopter::control::mpc::MpcSettings;
use ornithopter::control::ControlError;
use ornithopter::control::Controller;
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::simulate;
use ornithopter::sim::SimConfig;
use ornithopter::studies::compare::run_all;
use ornithopter::studies::compare::run_scenario;
use ornithopter::studies::compare::scenarios;
use ornithopter::studies::compare::TaskSettings;

fn h2bird() -> Vehicle {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).unwrap();
    Vehicle {
        body: m.body,
        aero: m.aero,
    }
}

fn perturbed(s: SagittalState) -> SagittalState {
    SagittalState {
        z_m: s.z_m - 0.1,
        u_mps: s.u_mps + 0.05,
        theta_rad: s.theta_rad + 3f64.to_radians(),
        q_radps: 0.5,
        ..s
    }
}

#[test]
fn val_lqr_stabilises_every_trim_it_is_designed_for() {
    let v = h2bird();
    let cfg = SimConfig {
        duration_s: 8.0,
        control_period_s: 0.01,
        ..SimConfig::default()
    };
    for duty in [55.0, 65.0, 75.0, 85.0, 95.0] {
        let trim = solve_trim(&v, duty).unwrap();
        let lm = LinearModel::about(&v, &trim);
        // Altitude is an equilibrium only of level flight (85 % here).
        let level = trim.flight_path_rad.abs() < 1e-6;
        let states = if level {
            ControlStates::AttitudeAltitude
        } else {
            ControlStates::Attitude
        };
        if !level {
            let w = LqrWeights::bryson(ControlStates::AttitudeAltitude);
            assert!(LqrDesign::new(
                &lm,
                ControlStates::AttitudeAltitude,
                &w,
                LqrKind::Continuous
            )
            .is_err());
        }
        for kind in [LqrKind::Continuous, LqrKind::Discrete { period_s: 0.01 }] {
            let d = LqrDesign::new(&lm, states, &LqrWeights::bryson(states), kind).unwrap();
            // Linear closed loop: every rate decays.
            assert!(
                d.closed_loop_rates().iter().all(|l| l.0 < 0.0),
                "{duty} {kind:?}"
            );
            assert!(d.riccati.residual < 1e-8, "residual {}", d.riccati.residual);
            // Nonlinear closed loop from a perturbed start: back to the trim.
            let mut c = LqrController::new(d, 0.0);
            let start = perturbed(trim.state());
            let out = simulate(&v, &mut c, start, &cfg).unwrap();
            let last = out.samples.last().unwrap().state;
            if level {
                assert!(last.z_m.abs() < 0.01, "{duty} % {kind:?}: z {}", last.z_m);
            }
            assert!(
                (last.airspeed_mps() - trim.airspeed_mps).abs() < 0.005,
                "{duty} {kind:?}"
            );
            assert!((last.theta_rad - trim.pitch_rad).abs() < 0.2f64.to_radians());
            assert!(last.q_radps.abs() < 1e-3);
            assert!(out
                .samples
                .iter()
                .all(|p| (0.0..=100.0).contains(&p.duty_pct)));
        }
    }
}

#[test]
fn val_mpc_respects_duty_and_rate_limits_in_every_step() {
    let v = h2bird();
    let trim = solve_trim(&v, 85.0).unwrap();
    let lm = LinearModel::about(&v, &trim);
    let states = ControlStates::AttitudeAltitude;
    let settings = MpcSettings {
        horizon: 25,
        duty_min_pct: 70.0,
        duty_max_pct: 95.0,
        rate_limit_pct_per_s: 100.0,
        ..MpcSettings::new(states)
    };
    let period = settings.period_s;
    // A big altitude step drives the duty into both limits.
    let mut c = MpcController::new(&lm, states, 0.4, settings).unwrap();
    let cfg = SimConfig {
        duration_s: 6.0,
        control_period_s: period,
        record_every_s: period,
        ..SimConfig::default()
    };
    let out = simulate(&v, &mut c, trim.state(), &cfg).unwrap();
    let mut prev = trim.duty_pct;
    let mut hit_max = false;
    for p in &out.samples {
        assert!(
            p.duty_pct >= 70.0 - 1e-12 && p.duty_pct <= 95.0 + 1e-12,
            "{}",
            p.duty_pct
        );
        assert!(
            (p.duty_pct - prev).abs() <= 100.0 * period + 1e-9,
            "rate at {}",
            p.t_s
        );
        hit_max |= p.duty_pct > 95.0 - 1e-6;
        prev = p.duty_pct;
    }
    assert!(hit_max, "the step should reach the upper limit");
    let st = c.stats();
    assert_eq!(st.solves as usize, out.samples.len() - 1);
    assert!(st.mean_iterations > 0.0);
    assert!(out.samples.last().unwrap().state.z_m > 0.3);
}

#[test]
fn val_mpc_plans_within_limits_from_far_off_states() {
    let v = h2bird();
    let trim = solve_trim(&v, 85.0).unwrap();
    let lm = LinearModel::about(&v, &trim);
    let s = MpcSettings::new(ControlStates::AttitudeAltitude);
    let (lo, hi, step) = (
        s.duty_min_pct,
        s.duty_max_pct,
        s.rate_limit_pct_per_s * s.period_s,
    );
    let mut c = MpcController::new(&lm, ControlStates::AttitudeAltitude, 2.0, s).unwrap();
    let plan = c.plan(0.0, &trim.state(), 85.0).unwrap();
    let mut prev = 85.0;
    for d in plan {
        assert!(d >= lo - 1e-6 && d <= hi + 1e-6);
        assert!((d - prev).abs() <= step + 1e-6);
        prev = d;
    }
}

#[test]
fn regress_a_diverging_controller_is_reported_as_diverged() {
    let v = h2bird();
    let settings = TaskSettings {
        duration_s: 6.0,
        ..TaskSettings::default()
    };
    let tasks = scenarios(&v, &settings).unwrap();
    // Positive feedback on altitude error: climbs when high, dives when low.
    let runs = run_all(&v, &tasks[1..2], "wrong sign", |sc| {
        let d0 = sc.design_trim.duty_pct;
        let z = sc.target_z_m.unwrap_or(0.0);
        Ok(
            Box::new(move |_t: f64, s: &SagittalState| d0 - 400.0 * (z - s.z_m))
                as Box<dyn Controller>,
        )
    })
    .unwrap();
    assert!(runs[0].diverged.is_some(), "{:?}", runs[0].metrics);
    // A controller that fails is reported too, not a panic.
    struct Fails;
    impl Controller for Fails {
        fn duty_pct(&mut self, t_s: f64, _s: &SagittalState) -> Result<f64, ControlError> {
            Err(ControlError::Failed {
                t_s,
                reason: "test".into(),
            })
        }
    }
    let r = run_scenario(&v, &tasks[0], "fails", &mut Fails);
    assert!(r.diverged.as_deref().unwrap().contains("test"));
    assert!(r.samples.is_empty() && r.metrics.is_none());
}

#[test]
fn val_scenarios_start_where_the_tasks_say() {
    let v = h2bird();
    let tasks = scenarios(&v, &TaskSettings::default()).unwrap();
    assert_eq!(tasks.len(), 4);
    let level = &tasks[1].design_trim;
    assert!(level.flight_path_rad.abs() < 1e-9 && (level.duty_pct - 85.0).abs() < 1e-6);
    assert_eq!(tasks[1].target_z_m, Some(0.5));
    let slow = &tasks[2].design_trim;
    assert!((slow.airspeed_mps - 1.2).abs() < 1e-9 && slow.duty_pct < 85.0);
    assert!((tasks[3].initial.q_radps - 300f64.to_radians()).abs() < 1e-12);
}
