//! Sagittal-plane benchmarks: one look-up, one RK4 step, a 15 s flight, and the
//! report's whole sagittal study (7 open-loop flights, 7 trims).
//!
//! Run: `cargo bench -p ornithopter --bench sagittal`. Results: docs/performance.md.

use std::hint::black_box;
use std::path::Path;

use ornithopter::analysis::trim::solve_trim;
use ornithopter::control::ConstantDuty;
use ornithopter::integrate::rk4_step;
use ornithopter::models::aero::Interpolation;
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::simulate;
use ornithopter::sim::SimConfig;
use ornithopter::studies::sweep::open_loop_sweep;
use ornithopter::studies::sweep::report_duties_pct;

fn main() {
    divan::main();
}

fn vehicle(method: Interpolation) -> Vehicle {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).expect("bundled model");
    let mut aero = m.aero;
    let mut table = aero.table().clone();
    table.set_interpolation(method);
    aero = ornithopter::models::aero::AeroModel::from_effective(table);
    Vehicle { body: m.body, aero }
}

#[divan::bench(args = [Interpolation::Linear, Interpolation::Cubic])]
fn model_lookup(b: divan::Bencher, method: Interpolation) {
    let v = vehicle(method);
    let mut a = 0.9_f64;
    b.bench_local(|| {
        // Vary the point so the branch predictor cannot learn one cell.
        a = if a > 1.0 { 0.80 } else { a + 0.0137 };
        black_box(
            v.aero
                .forces(black_box(83.0), black_box(a), black_box(1.27)),
        )
    });
}

#[divan::bench(args = [Interpolation::Linear, Interpolation::Cubic])]
fn rk4_step_1ms(b: divan::Bencher, method: Interpolation) {
    let v = vehicle(method);
    let y0 = SagittalState::report_initial().to_array();
    let k = v.kernel();
    b.bench_local(|| {
        let mut f = |_t: f64, s: &[f64; 6]| k.derivative(85.0, s).0;
        black_box(rk4_step(&mut f, 0.0, black_box(&y0), 1e-3))
    });
}

#[divan::bench]
fn flight_15s(b: divan::Bencher) {
    let v = vehicle(Interpolation::Linear);
    let cfg = SimConfig::default();
    b.bench_local(|| {
        simulate(
            &v,
            &mut ConstantDuty { duty_pct: 85.0 },
            SagittalState::report_initial(),
            &cfg,
        )
        .unwrap()
    });
}

#[divan::bench]
fn flight_15s_no_recording(b: divan::Bencher) {
    let v = vehicle(Interpolation::Linear);
    let cfg = SimConfig {
        record_every_s: 15.0,
        ..SimConfig::default()
    };
    b.bench_local(|| {
        simulate(
            &v,
            &mut ConstantDuty { duty_pct: 85.0 },
            SagittalState::report_initial(),
            &cfg,
        )
        .unwrap()
    });
}

#[divan::bench(sample_count = 20)]
fn sagittal_study(b: divan::Bencher) {
    let v = vehicle(Interpolation::Linear);
    let cfg = SimConfig::default();
    b.bench_local(|| {
        let flights = open_loop_sweep(
            &v,
            &report_duties_pct(),
            SagittalState::report_initial(),
            &cfg,
        )
        .unwrap();
        let trims: Vec<_> = report_duties_pct()
            .iter()
            .map(|&d| solve_trim(&v, d).unwrap())
            .collect();
        (flights, trims)
    });
}

#[divan::bench(sample_count = 20)]
fn trim_one_duty(b: divan::Bencher) {
    let v = vehicle(Interpolation::Linear);
    b.bench_local(|| solve_trim(&v, black_box(92.0)).unwrap());
}
