use ornithopter::aero::*;
use ornithopter::data::model_build::*;
use ornithopter::studies::calibrate::*;
use ornithopter::studies::validate::*;
use ornithopter::studies::virtual_lab::*;
fn main() {
    let t0 = std::time::Instant::now();
    let lab = VirtualLab::h2bird();
    let out = run_lab(&lab);
    println!("lab {:?}", t0.elapsed());
    let dir = std::path::Path::new("/tmp/probe/lab");
    write_lab(dir, &out, lab.seed).unwrap();
    println!("written {:?}", t0.elapsed());
    let b = build_model(
        &dir.join("wind_tunnel"),
        &dir.join("free_flight"),
        &BuildOptions::h2bird(CorrectionMethod::Report),
    )
    .unwrap();
    println!("built {:?}", t0.elapsed());
    // recovery
    let mut worst: f64 = 0.0;
    let mut chi = 0.0;
    let mut n = 0.0;
    for (t, a) in out
        .trials
        .iter()
        .filter(|t| t.spec.wings != ornithopter::data::wind_tunnel::Wings::Tare)
        .zip(
            b.wind_tunnel
                .trials
                .iter()
                .filter(|t| t.spec.wings != ornithopter::data::wind_tunnel::Wings::Tare),
        )
    {
        for c in 0..3 {
            let z = (a.mean[c] - t.true_mean[c]) / a.sem[c];
            worst = worst.max(z.abs());
            chi += z * z;
            n += 1.0;
        }
    }
    println!("recovery worst z {worst:.2} rms z {:.2}", (chi / n).sqrt());
    for f in &b.free_flight.flights {
        match &f.equilibrium {
            Some(e) => println!(
                "{} cut {:.2} V {:.4}±{:.3} a {:.3} th {:.3}",
                f.spec.flight,
                f.cut_s.unwrap(),
                e.airspeed_mps,
                e.airspeed_std_mps,
                e.aoa_rad.to_degrees(),
                e.pitch_rad.to_degrees()
            ),
            None => println!("{} unsettled {:?}", f.spec.flight, f.unsettled_reason),
        }
    }
    for r in &b.free_flight.table {
        println!(
            "table {} V {:.4} a {:.3} th {:.3}",
            r.point.duty_pct,
            r.point.airspeed_mps,
            r.point.aoa_rad.to_degrees(),
            r.point.pitch_rad.to_degrees()
        );
    }
    let raw = RawAero {
        closed: b.wind_tunnel.closed.clone(),
        flapping: b.wind_tunnel.flapping.clone(),
    };
    let v = validate(
        &raw,
        &lab.vehicle.body,
        Interpolation::Linear,
        Policies::default(),
        &b.free_flight.points(),
        &ReportOptions::default(),
    )
    .unwrap();
    for m in &v {
        for r in &m.rows {
            println!(
                "{} {} dV {:?} da {:?} dth {:?} {}",
                m.model,
                r.duty_pct,
                r.speed_error_mps,
                r.aoa_error_deg,
                r.pitch_error_deg,
                r.status
            );
        }
    }
    println!("done {:?}", t0.elapsed());
}
