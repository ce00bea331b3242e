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

mod common;
use common::whole;

fn main() {
    if let Err(e) = run() {
        eprintln!("batch_probe: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() > 5 {
        return Err(format!(
            "at most 4 arguments (N S math K), got {}",
            args.len() - 1
        ));
    }
    // The batch itself refuses N S beyond limits::MAX_BATCH_VEHICLE_STEPS a call.
    let n = whole(&args, 1, "vehicles N", 1000, 1, 1_000_000)? as usize;
    let steps = whole(&args, 2, "steps S", 200, 0, 1_000_000_000)?;
    let math = match args.get(3).map(String::as_str).unwrap_or("auto") {
        "auto" => BatchMath::Auto,
        "baseline" => BatchMath::Baseline,
        "exact" => BatchMath::Exact,
        "avx2_fma" => BatchMath::Avx2Fma,
        m => {
            return Err(format!(
                "math must be auto, avx2_fma, baseline or exact, got {m:?}"
            ))
        }
    };
    let per_call = whole(&args, 4, "steps a call K", steps.max(1), 1, 1_000_000_000)?;
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).map_err(|e| e.to_string())?;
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
    let mut s = SagittalBatch::new(&models, &vehicles, &cfg).map_err(|e| e.to_string())?;
    let mut left = steps;
    while left > 0 {
        let k = left.min(per_call);
        s.step(k).map_err(|e| e.to_string())?;
        left -= k;
    }
    black_box(s.x_m()[0]);
    println!(
        "{} {:?} x0 = {:.17e}",
        s.path(),
        s.statuses()[0],
        s.x_m()[0]
    );
    Ok(())
}
