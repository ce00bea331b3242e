//! Control benchmarks: one MPC solve (50-step horizon, the default) and a 15 s MPC
//! flight at 50 Hz, plus the LQR design for scale.
//!
//! Run: `cargo bench -p ornithopter --bench control`. Results: docs/control.md.

use std::hint::black_box;
use std::path::Path;

use ornithopter::control::lqr::LqrDesign;

use ornithopter::control::lqr::LqrKind;

use ornithopter::analysis::linear::ControlStates;
use ornithopter::analysis::linear::LinearModel;
use ornithopter::analysis::trim::solve_trim;
use ornithopter::control::lqr::LqrWeights;
use ornithopter::control::mpc::MpcController;
use ornithopter::control::mpc::MpcSettings;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::simulate;
use ornithopter::sim::SimConfig;

fn main() {
    divan::main();
}

fn setup() -> (Vehicle, LinearModel) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).expect("bundled model");
    let v = Vehicle {
        body: m.body,
        aero: m.aero,
    };
    let lm = LinearModel::about(&v, &solve_trim(&v, 85.0).expect("trim"));
    (v, lm)
}

#[divan::bench(args = [25, 50, 100])]
fn mpc_one_solve(b: divan::Bencher, horizon: usize) {
    let (_, lm) = setup();
    let states = ControlStates::AttitudeAltitude;
    let mut c = MpcController::new(
        &lm,
        states,
        0.3,
        MpcSettings {
            horizon,
            ..MpcSettings::new(states)
        },
    )
    .expect("mpc");
    let s = lm.trim.state();
    b.bench_local(|| black_box(c.plan(0.0, black_box(&s), 85.0).expect("solve")));
}

#[divan::bench(sample_count = 10)]
fn mpc_flight_15s(b: divan::Bencher) {
    let (v, lm) = setup();
    let states = ControlStates::AttitudeAltitude;
    let cfg = SimConfig {
        control_period_s: 0.02,
        ..SimConfig::default()
    };
    b.bench_local(|| {
        let mut c = MpcController::new(&lm, states, 0.5, MpcSettings::new(states)).expect("mpc");
        black_box(simulate(&v, &mut c, lm.trim.state(), &cfg).expect("flight"))
    });
}

#[divan::bench]
fn lqr_design_continuous(b: divan::Bencher) {
    let (_, lm) = setup();
    let states = ControlStates::AttitudeAltitude;
    let w = LqrWeights::bryson(states);
    b.bench_local(|| black_box(LqrDesign::new(&lm, states, &w, LqrKind::Continuous).expect("lqr")));
}
