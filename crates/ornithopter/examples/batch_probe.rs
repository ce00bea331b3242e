//! A fixed amount of batch-engine work for instruction counting (the kernel is tuned on
//! callgrind's counts, which the load of a shared machine does not disturb):
//!
//! ```text
//! cargo build --release -p ornithopter --example batch_probe
//! valgrind --tool=callgrind target/release/examples/batch_probe 1000 200 auto
//! ```
//!
//! Arguments: vehicles N, RK4 steps S, math (`auto`, `avx2_fma`, `baseline` or `exact`), and
//! optionally the steps a `step` call K (default: all S in one call). Instructions a
//! vehicle-step = (total - the same run with S = 0) / (N S). N = 1 is the fast single
//! vehicle (a batch of one).

use std::hint::black_box;
use std::path::Path;

use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::batch::{BatchConfig, BatchMath, BatchVehicle, SagittalBatch};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1000);
    let steps: u64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(200);
    let math = match args.get(3).map(String::as_str).unwrap_or("auto") {
        "baseline" => BatchMath::Baseline,
        "exact" => BatchMath::Exact,
        "avx2_fma" => BatchMath::Avx2Fma,
        _ => BatchMath::Auto,
    };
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
        ..BatchConfig::default()
    };
    let per_call: u64 = args
        .get(4)
        .and_then(|a| a.parse().ok())
        .unwrap_or(steps)
        .max(1);
    let mut s = SagittalBatch::new(&models, &vehicles, &cfg).expect("batch");
    let mut left = steps;
    while left > 0 {
        let k = left.min(per_call);
        s.step(k).expect("step");
        left -= k;
    }
    black_box(s.x_m()[0]);
    println!(
        "{} {:?} x0 = {:.17e}",
        s.path(),
        s.statuses()[0],
        s.x_m()[0]
    );
}
