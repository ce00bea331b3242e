//! The one vehicle interface: code written once against `VehicleModel`, `Trimmable` and
//! `Linearize` (trim, linearise, design an LQR, fly the nonlinear loop) runs on the
//! sagittal body and on the 3-D body alike, and the generic loop is what `simulate` and
//! `simulate3d` fly.

use nalgebra::{DMatrix, DVector};
use ornithopter::analysis::linear::Linearize;
use ornithopter::analysis::trim::Trimmable;
use ornithopter::analysis::trim3d::Trim3dSpec;
use ornithopter::control::lqr::{design_lqr, LqrKind};
use ornithopter::control::ConstantDuty;
use ornithopter::models::body3d::{Input3d, State3d, Vehicle3d};
use ornithopter::models::vehicle::VehicleInput;

use ornithopter::models::wind::WindField;
use ornithopter::models::Vehicle;
use ornithopter::pipeline::load_model;
use ornithopter::sim::{fly, simulate, FlightConfig, SimConfig, SimError};

fn bodies() -> (Vehicle, Vehicle3d) {
    let m = load_model(std::path::Path::new(
        ornithopter::formats::io::BUNDLED_MODEL,
    ))
    .unwrap();
    (
        Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        },
        Vehicle3d::with_default_lateral(m.body, m.aero),
    )
}

/// Written once for any body: trim it, linearise it there, design a continuous LQR on
/// the states `feedback` with every input (Bryson weights: `q_max` the acceptable
/// deviation of each fed-back state, `u_max` of each input), then fly the nonlinear body under
/// `u = u_trim - K (x - x_trim)` from `x_trim + kick` for `duration_s`. Returns the
/// closed-loop eigenvalues and the largest deviation at the start and at the end.
#[allow(clippy::too_many_arguments)] // one test helper; a settings struct would hide the two calls' shape
fn lqr_recovery<const N: usize, V>(
    vehicle: &V,
    spec: &V::Spec,
    feedback: &[usize],
    q_max: &[f64],
    u_max: &[f64],
    kick: &[(usize, f64)],
    duration_s: f64,
    input_of: fn(V::Input, &[f64]) -> V::Input,
    deviation: fn(&V::State, &V::State) -> Vec<f64>,
) -> (Vec<(f64, f64)>, f64, f64)
where
    V: Linearize<N>,
{
    let trim = vehicle.solve_trim(spec).expect("a trim");
    let sys = vehicle.linear_system(&trim);
    let m = sys.b.ncols();
    let inputs: Vec<usize> = (0..m).collect();
    assert_eq!((q_max.len(), u_max.len()), (feedback.len(), m));
    let q = DMatrix::from_diagonal(&DVector::from_iterator(
        q_max.len(),
        q_max.iter().map(|x| 1.0 / (x * x)),
    ));
    let r = DMatrix::from_diagonal(&DVector::from_iterator(
        m,
        u_max.iter().map(|x| 1.0 / (x * x)),
    ));
    let sol = design_lqr(&sys, feedback, &inputs, &q, &r, LqrKind::Continuous).unwrap();
    let x_trim = V::trim_state(&trim);
    let u_trim = vehicle.trim_input(&trim);
    let mut x0 = V::to_array(&x_trim);
    for &(i, dx) in kick {
        x0[i] += dx;
    }
    let k = sol.k.clone();
    let mut pilot = |_t: f64, s: &V::State| {
        let dx = DVector::from_vec(deviation(s, &x_trim));
        let sel = DVector::from_iterator(feedback.len(), feedback.iter().map(|&i| dx[i]));
        let du = -(&k * sel);
        Ok(input_of(u_trim, du.as_slice()))
    };
    let mut first = None;
    let mut last = None;
    let cfg = FlightConfig {
        duration_s,
        ..FlightConfig::default()
    };
    fly(
        vehicle,
        &mut pilot,
        V::from_array(&x0),
        &WindField::calm(),
        &cfg,
        &mut |s| {
            let d = deviation(&s.state, &x_trim);
            let big = feedback.iter().fold(0.0_f64, |a, &i| a.max(d[i].abs()));
            first.get_or_insert(big);
            last = Some(big);
        },
    )
    .unwrap();
    (sol.closed_loop, first.unwrap(), last.unwrap())
}

#[test]
fn val_one_lqr_recovery_written_once_flies_both_bodies() {
    let (v2, v3) = bodies();

    // Sagittal: (u, w, theta, q) fed back through the duty alone, kicked 0.2 m/s in u.
    let (eig2, start2, end2) = lqr_recovery(
        &v2,
        &85.0,
        &[2, 3, 4, 5],
        &[0.1, 0.1, 0.1, 1.0],
        &[10.0],
        &[(2, 0.2)],
        8.0,
        |u, du| u + du[0],
        |s, t| {
            vec![
                s.x_m - t.x_m,
                s.z_m - t.z_m,
                s.u_mps - t.u_mps,
                s.w_mps - t.w_mps,
                s.theta_rad - t.theta_rad,
                s.q_radps - t.q_radps,
            ]
        },
    );
    assert!(
        eig2.iter().all(|e| e.0 < 0.0),
        "sagittal closed loop {eig2:?}"
    );
    assert!(
        start2 >= 0.2 - 1e-12 && end2 < 1e-3 * start2,
        "{start2} -> {end2}"
    );

    // 3-D: the nine states that feed back (attitude error, body velocity, body rates)
    // through duty, heading command and elevator, kicked 5 degrees in roll.
    let dev3 = |s: &State3d, t: &State3d| -> Vec<f64> {
        let (r, p, y) = s.euler_rad();
        let (rt, pt, yt) = t.euler_rad();
        let mut d = vec![0.0; 12];
        for k in 0..3 {
            d[k] = s.position_m[k] - t.position_m[k];
            d[6 + k] = s.velocity_body_mps[k] - t.velocity_body_mps[k];
            d[9 + k] = s.rates_body_radps[k] - t.rates_body_radps[k];
        }
        // Small angles: the tangent attitude error is the Euler difference to first order.
        d[3] = r - rt;
        d[4] = p - pt;
        d[5] = y - yt;
        d
    };
    let x_kick = {
        let trim = v3.solve_trim(&Trim3dSpec::straight(85.0)).unwrap();
        let s = trim.state();
        let (r, p, y) = s.euler_rad();
        let kicked = State3d::from_euler(
            s.position_m,
            r + 5f64.to_radians(),
            p,
            y,
            s.velocity_body_mps,
            s.rates_body_radps,
        );
        let (a, b) = (s.to_array(), kicked.to_array());
        (0..13).map(|i| (i, b[i] - a[i])).collect::<Vec<_>>()
    };
    let (eig3, start3, end3) = lqr_recovery(
        &v3,
        &Trim3dSpec::straight(85.0),
        &[3, 4, 5, 6, 7, 8, 9, 10, 11],
        &[0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0],
        &[10.0, 0.5, 0.1],
        &x_kick,
        8.0,
        |u: Input3d, du| Input3d {
            duty_pct: u.duty_pct + du[0],
            heading_command_rad: u.heading_command_rad + du[1],
            elevator_rad: u.elevator_rad + du[2],
        },
        dev3,
    );
    assert!(eig3.iter().all(|e| e.0 < 0.0), "3-D closed loop {eig3:?}");
    assert!(
        start3 > 0.08 && end3 < 1e-2 * start3,
        "3-D recovery {start3} -> {end3}"
    );
}

#[test]
fn val_the_generic_loop_is_what_simulate_flies() {
    let (v2, _) = bodies();
    let x0 = ornithopter::models::sagittal::SagittalState::report_initial();
    let out = simulate(
        &v2,
        &mut ConstantDuty { duty_pct: 85.0 },
        x0,
        &SimConfig::default(),
    )
    .unwrap();
    let mut last = None;
    fly(
        &v2,
        &mut |_, _| Ok(85.0),
        x0,
        &WindField::calm(),
        &FlightConfig::default(),
        &mut |s| last = Some(*s),
    )
    .unwrap();
    let (a, b) = (out.samples.last().unwrap(), last.unwrap());
    assert_eq!(a.state, b.state);
    assert_eq!(a.duty_pct, b.input.duty_pct());
}

#[test]
fn regress_the_sagittal_body_refuses_a_wind_it_cannot_feel() {
    let (v2, _) = bodies();
    let wind = WindField {
        steady_mps: [1.0, 0.0, 0.0],
        ..WindField::default()
    };
    let e = fly(
        &v2,
        &mut |_, _| Ok(85.0),
        ornithopter::models::sagittal::SagittalState::report_initial(),
        &wind,
        &FlightConfig::default(),
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(&e, SimError::InvalidSetting(m) if m.contains("still air")),
        "{e}"
    );
    // The 3-D body flies in it, through the same loop: in a 1 m/s tail wind its ground
    // speed exceeds its airspeed by the wind.
    let (_, v3) = bodies();
    let trim = v3.solve_trim(&Trim3dSpec::straight(85.0)).unwrap();
    let mut last = None;
    fly(
        &v3,
        &mut |_, _| Ok(v3.trim_input(&trim)),
        trim.state(),
        &wind,
        &FlightConfig {
            duration_s: 10.0,
            ..FlightConfig::default()
        },
        &mut |s| last = Some(*s),
    )
    .unwrap();
    let s = last.unwrap();
    let ground_speed = s
        .state
        .velocity_body_mps
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    assert!(
        (ground_speed - s.eval.airspeed_mps - 1.0).abs() < 0.05,
        "ground {ground_speed} air {}",
        s.eval.airspeed_mps
    );
}
