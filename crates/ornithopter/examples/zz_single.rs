use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::batch::{BatchConfig, BatchMath, BatchVehicle, SagittalBatch};
use std::path::Path;
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
    let m = load_model(&p).unwrap();
    let models = [Vehicle {
        body: m.body,
        aero: m.aero,
    }];
    let vehicles: Vec<BatchVehicle> = (0..n)
        .map(|i| {
            let f = i as f64 / n as f64;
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
        math: BatchMath::Auto,
        threads: 1,
        ..BatchConfig::default()
    };
    let mut s = SagittalBatch::new(&models, &vehicles, &cfg).unwrap();
    let steps = (2_000_000 / n).max(20) as u64;
    let mut best = f64::MAX;
    for _ in 0..15 {
        let t = std::time::Instant::now();
        s.step(steps).unwrap();
        best = best.min(t.elapsed().as_secs_f64() / (steps as f64 * n as f64) * 1e9);
    }
    println!("N={n}: best {best:.1} ns/vehicle-step");
}
