//! A fixed amount of 3-D batch work for `valgrind --tool=callgrind` instruction counts
//! (docs/performance.md, "3-D batch"): `N` vehicles (the benchmark's set) stepped `S`
//! RK4 steps on path `MATH` (`auto`, `baseline` or `exact`). Two runs with different `S`
//! give the instructions of one vehicle-step as the difference over `N (S2 - S1)`, free
//! of the set-up.
//!
//! `cargo run --release --example batch3d_callgrind -- N S MATH`

use std::path::Path;

use ornithopter::models::body3d::{Input3d, State3d, Vehicle3d};
use ornithopter::models::sagittal::SagittalState;
use ornithopter::pipeline::load_model;
use ornithopter::sim::batch::{Batch3d, Batch3dConfig, Batch3dVehicle, BatchMath};

mod common;
use common::whole;

fn main() {
    if let Err(e) = run() {
        eprintln!("batch3d_callgrind: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() > 4 {
        return Err(format!(
            "at most 3 arguments (N S MATH), got {}",
            args.len() - 1
        ));
    }
    // The batch itself refuses N S beyond limits::MAX_BATCH_VEHICLE_STEPS a call.
    let n = whole(&args, 1, "vehicles N", 1000, 1, 1_000_000)? as usize;
    let steps = whole(&args, 2, "steps S", 20, 0, 1_000_000_000)?;
    let math = match args.get(3).map(String::as_str).unwrap_or("auto") {
        "auto" => BatchMath::Auto,
        "baseline" => BatchMath::Baseline,
        "exact" => BatchMath::Exact,
        m => return Err(format!("MATH must be auto, baseline or exact, got {m:?}")),
    };
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).map_err(|e| e.to_string())?;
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
        ..Batch3dConfig::default()
    };
    let mut b = Batch3d::new(&models, &vehicles, &cfg).map_err(|e| e.to_string())?;
    b.step(steps, 0.0).map_err(|e| e.to_string())?;
    println!("{} {}", b.path(), b.state(0)[0]);
    Ok(())
}
