use ornithopter::aero::{AeroModel, Interpolation, Policies};
use ornithopter::control::ConstantDuty;
use ornithopter::data::reconstruct::*;
use ornithopter::dynamics::sagittal::{BodyParams, SagittalState};
use ornithopter::sim::{simulate, SimConfig, Vehicle};
use ornithopter::studies::trim::solve_trim;

fn main() {
    let mut r = H2BirdReconstruction::default();
    if let Ok(c) = std::env::var("CA") {
        r.axial_coefficient = c.parse().unwrap();
    }
    r.body.pitch_damping_per_s = std::env::var("CQ")
        .map(|c| c.parse().unwrap())
        .unwrap_or(20.0);
    let mut body = BodyParams::h2bird();
    if let Ok(c) = std::env::var("CQ") {
        body.pitch_damping_per_s = c.parse().unwrap();
    }
    let aero = AeroModel::from_raw(
        &r.raw(),
        &report_corrections(),
        &body,
        Interpolation::Linear,
        Policies::default(),
    )
    .unwrap();
    for a in aero.applied_corrections() {
        println!(
            "{} dT {:.4} dL {:.4} dM {:.3} Nmm",
            a.step.name,
            a.thrust_offset_n,
            a.lift_offset_n,
            a.moment_offset_nm * 1e3
        );
    }
    let fl = r.flapping();
    for (d, v) in fl.duty_pct.iter().zip(&fl.values) {
        println!("flap {d}: T {:.4} L {:.4} M {:.3}", v[0], v[1], v[2] * 1e3);
    }
    let veh = Vehicle { body, aero };
    for d in [50.0, 60.0, 70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0] {
        match solve_trim(&veh, d) {
            Ok(t) => {
                print!(
                    "{d:5}: V {:.3} a {:.2} th {:.2} g {:.2} stable {} modes:",
                    t.airspeed_mps,
                    t.aoa_rad.to_degrees(),
                    t.pitch_rad.to_degrees(),
                    t.flight_path_rad.to_degrees(),
                    t.passively_stable
                );
                for m in &t.modes {
                    print!(" ({:.3}{:+.3}i)", m.re_per_s, m.im_radps);
                }
                let out = simulate(
                    &veh,
                    &mut ConstantDuty { duty_pct: d },
                    SagittalState::report_initial(),
                    &SimConfig::default(),
                );
                match out {
                    Ok(o) => {
                        let s = o.samples.last().unwrap();
                        let mut mn = (f64::MAX, f64::MAX, f64::MAX);
                        let mut mx = (f64::MIN, f64::MIN, f64::MIN);
                        for q in &o.samples {
                            let st = q.state;
                            let v = (
                                st.airspeed_mps(),
                                st.aoa_rad().to_degrees(),
                                st.theta_rad.to_degrees(),
                            );
                            mn = (mn.0.min(v.0), mn.1.min(v.1), mn.2.min(v.2));
                            mx = (mx.0.max(v.0), mx.1.max(v.1), mx.2.max(v.2));
                        }
                        println!("\n      sim end V {:.3} a {:.2} th {:.2} z {:.2} x {:.2} oog {}  range V {:.2}-{:.2} a {:.1}-{:.1} th {:.1}-{:.1}", s.state.airspeed_mps(), s.state.aoa_rad().to_degrees(), s.state.theta_rad.to_degrees(), s.state.z_m, s.state.x_m, o.out_of_grid.total(), mn.0, mx.0, mn.1, mx.1, mn.2, mx.2);
                    }
                    Err(e) => println!("\n      sim error {e}"),
                }
            }
            Err(e) => println!("{d}: {e}"),
        }
    }
}
