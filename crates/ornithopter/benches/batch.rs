//! Batch engine benchmarks: vehicle-steps of `sim::batch` against N, on each arithmetic
//! path, on one and two threads. Each iteration flies every vehicle for 20 RK4 steps
//! (20 ms); divide the time by 20 N for the cost of one vehicle-step.
//!
//! The `body3d_*` groups do the same for the 3-D body (`Batch3d`).
//!
//! Run: `cargo bench -p ornithopter --bench batch`. Results: docs/performance.md.

use std::hint::black_box;
use std::path::Path;

use ornithopter::models::body3d::{Input3d, State3d, Vehicle3d};
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::batch::{Batch3d, Batch3dConfig, Batch3dVehicle};
use ornithopter::sim::batch::{BatchConfig, BatchMath, BatchVehicle, SagittalBatch};

fn main() {
    divan::main();
}

const STEPS: u64 = 20;

fn batch(n: usize, math: BatchMath, threads: usize) -> SagittalBatch {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).expect("bundled model");
    let models = [Vehicle {
        body: m.body,
        aero: m.aero,
    }];
    let vehicles: Vec<BatchVehicle> = (0..n)
        .map(|i| {
            let f = i as f64 / n.max(1) as f64;
            let init = SagittalState::from_world_velocity(
                0.0,
                0.0,
                0.85 + 0.5 * f,
                0.0,
                (30.0 + 20.0 * f).to_radians(),
                0.0,
            );
            BatchVehicle::new(0, 70.0 + 30.0 * f, init)
        })
        .collect();
    let cfg = BatchConfig {
        math,
        threads,
        // Long flights: 1,000 s of simulated time is never reached by the benchmark.
        ..BatchConfig::default()
    };
    SagittalBatch::new(&models, &vehicles, &cfg).expect("batch")
}

fn run(b: divan::Bencher, n: usize, math: BatchMath, threads: usize) {
    let mut s = batch(n, math, threads);
    b.counter(divan::counter::ItemsCount::new(n * STEPS as usize))
        .bench_local(|| {
            s.step(STEPS).expect("step");
            black_box(s.x_m()[0]);
        });
}

/// One thread, the fastest path of this processor (AVX2 + FMA when present).
#[divan::bench(args = [1, 4, 16, 64, 256, 1_000, 10_000, 100_000], sample_count = 20)]
fn auto_1_thread(b: divan::Bencher, n: usize) {
    run(b, n, BatchMath::Auto, 1);
}

/// Two threads, fastest path.
#[divan::bench(args = [1_000, 10_000, 100_000], sample_count = 20)]
fn auto_2_threads(b: divan::Bencher, n: usize) {
    run(b, n, BatchMath::Auto, 2);
}

/// One thread, baseline x86-64 vectors (no FMA).
#[divan::bench(args = [1, 10_000], sample_count = 10)]
fn baseline_1_thread(b: divan::Bencher, n: usize) {
    run(b, n, BatchMath::Baseline, 1);
}

/// One thread, the exact reference path (libm, the model's own look-up).
#[divan::bench(args = [1, 10_000], sample_count = 10)]
fn exact_1_thread(b: divan::Bencher, n: usize) {
    run(b, n, BatchMath::Exact, 1);
}

// The 3-D body (`Batch3d`): 13 states, the heading loop, in still air, each vehicle at
// its own duty and heading command (a turn in progress). Same iteration: 20 RK4 steps.

fn batch3d(n: usize, math: BatchMath, threads: usize) -> Batch3d {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).expect("bundled model");
    let models = [Vehicle3d::with_default_lateral(m.body, m.aero)];
    let vehicles: Vec<Batch3dVehicle> = (0..n)
        .map(|i| {
            let f = i as f64 / n.max(1) as f64;
            let init = State3d::from_sagittal(&SagittalState::from_world_velocity(
                0.0,
                0.0,
                0.85 + 0.5 * f,
                0.0,
                (30.0 + 20.0 * f).to_radians(),
                0.0,
            ));
            let input = Input3d {
                duty_pct: 70.0 + 30.0 * f,
                heading_command_rad: (60.0 * f - 30.0).to_radians(),
                elevator_rad: 0.0,
            };
            Batch3dVehicle::new(0, input, init)
        })
        .collect();
    let cfg = Batch3dConfig {
        math,
        threads,
        ..Batch3dConfig::default()
    };
    Batch3d::new(&models, &vehicles, &cfg).expect("batch")
}

fn run3d(b: divan::Bencher, n: usize, math: BatchMath, threads: usize) {
    let mut s = batch3d(n, math, threads);
    let mut t = 0.0;
    b.counter(divan::counter::ItemsCount::new(n * STEPS as usize))
        .bench_local(|| {
            s.step(STEPS, t).expect("step");
            t += STEPS as f64 * 1e-3;
            black_box(s.state(0)[0]);
        });
}

/// 3-D body, one thread, fastest path.
#[divan::bench(args = [1, 64, 1_000, 10_000], sample_count = 20)]
fn body3d_auto_1_thread(b: divan::Bencher, n: usize) {
    run3d(b, n, BatchMath::Auto, 1);
}

/// 3-D body, two threads, fastest path.
#[divan::bench(args = [1, 64, 1_000, 10_000], sample_count = 20)]
fn body3d_auto_2_threads(b: divan::Bencher, n: usize) {
    run3d(b, n, BatchMath::Auto, 2);
}

/// 3-D body, one thread, the exact reference path.
#[divan::bench(args = [1, 1_000], sample_count = 10)]
fn body3d_exact_1_thread(b: divan::Bencher, n: usize) {
    run3d(b, n, BatchMath::Exact, 1);
}
