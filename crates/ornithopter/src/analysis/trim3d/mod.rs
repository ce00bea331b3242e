//! Trim and linearisation of the 3-D body ([`crate::models::body3d`]), and the
//! maneuver envelope: the steady turns and climbs that the vehicle can hold at each duty.
//!
//! # Steady flight in 3-D
//!
//! A steady flight of the 3-D body is a helix: body velocities `(u, v, w)`, body rates
//! `(p, q, r)`, roll `phi` and pitch `theta` constant, heading ramping at a constant rate
//! `Omega` (zero: straight flight). Seen in a frame that turns with the vehicle the
//! state is constant, and the body rates are the turn rate about the vertical,
//! `(p, q, r) = Omega (-sin theta, sin phi cos theta, cos phi cos theta)`. The trim
//! equations are then the six body-frame equations of motion (three forces, three
//! moments) with all derivatives zero.
//!
//! The heading loop's command ramps in a turn, so the trim does not go through it: the
//! tail-propeller yaw moment `N_tail` is an unknown of the trim, whatever the yaw balance
//! needs (the yaw damping and the gyroscopic moment of the turn), and is then checked
//! against `max_tail_moment_nm` if one is set. The on-board loop holds that moment when
//! its command is `psi_c = (psi + R Omega) / K` (from `psi' = (K psi_c - psi) / R`); the
//! linearisation uses that command, so its modes are those of the vehicle flying with
//! its heading loop.
//!
//! Unknowns and equations: `(u, v, w, phi, theta, N_tail)` against the six equations,
//! plus, per kind of trim, two of (duty, elevator, flight-path angle) given and the third
//! an unknown (the flight-path angle needs one more equation when it is given), and the
//! turn given as a rate `Omega` or as a ground-track radius `V_h / |Omega|` (then
//! `Omega` is an unknown too). The air is calm, so airspeed and ground speed agree.
//!
//! Newton's method on the normalised residual (forces over the weight, moments over the
//! weight times 1 cm, angles in rad, speeds in m/s) with a forward-difference Jacobian
//! and a halving line search; the start is the sagittal trim ([`solve_trim`]), and turns
//! are reached by continuation in the turn rate from straight flight. A trim counts only
//! with its table look-up inside the grid (no clamped or extrapolated values).
//!
//! # Linearisation
//!
//! Central differences of [`Vehicle3d::derivative`] over 12 independent states: world
//! position (3), a body-frame attitude error `delta` with `q = q_trim (sqrt(1 -
//! |delta|^2 / 4), delta / 2)` (3), body velocity (3), body rates (3). The attitude error
//! is taken against the *turning* reference attitude, so its rate is
//! `2 vec(q_trim^* q' - (0, w_trim) dq / 2)` and the linear model is time-invariant. The
//! position never feeds back (calm air) and adds three zero eigenvalues that say nothing
//! about stability; the modes are those of the other nine states.

mod linearize;
mod maneuver;
mod solve;
mod spec;

pub use linearize::{linearize3d, linearize3d_ab, modes3d, INPUT_NAMES, TANGENT_STATE_NAMES};
pub use maneuver::{
    elevator_scan, maneuver_envelope, tightest_turn, ElevatorScan, EnvelopeRow,
    EnvelopeRowInFileUnits, EnvelopeSettings, TurnBound,
};
pub use solve::{grid_axes, solve_trim3d};
pub use spec::{
    Eigenvalue, Matrix12, Trim3d, Trim3dError, Trim3dInFileUnits, Trim3dSpec, Turn,
    ELEVATOR_RANGE_RAD, MAX_TURN_RATE_RADPS, MIN_TURN_RADIUS_M, STATE_NAMES_3D,
};

#[cfg(test)]
mod tests {
    use super::solve::*;
    use super::*;
    use crate::analysis::trim::solve_trim;
    use crate::models::body3d::Input3d;
    use crate::models::body3d::State3d;
    use crate::models::body3d::Vehicle3d;
    use crate::models::Vehicle;

    fn vehicle() -> Vehicle3d {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        let m = crate::pipeline::load_model(&path).unwrap();
        Vehicle3d::with_default_lateral(m.body, m.aero)
    }

    fn sagittal() -> Vehicle {
        let v = vehicle();
        Vehicle {
            body: v.body,
            aero: v.aero,
        }
    }

    #[test]
    fn val_straight_level_trim_at_85_pct_is_the_sagittal_trim() {
        let v = vehicle();
        let s = solve_trim(&sagittal(), 85.0).unwrap();
        let t = solve_trim3d(&v, &Trim3dSpec::straight(85.0)).unwrap();
        assert!(
            (s.airspeed_mps - 1.3).abs() < 1e-9 && (s.aoa_rad.to_degrees() - 53.0).abs() < 1e-9
        );
        assert!(
            (t.airspeed_mps - s.airspeed_mps).abs() < 1e-9,
            "{}",
            t.airspeed_mps
        );
        assert!((t.aoa_rad - s.aoa_rad).abs() < 1e-9);
        assert!((t.pitch_rad - s.pitch_rad).abs() < 1e-9);
        assert!((t.flight_path_rad - s.flight_path_rad).abs() < 1e-9);
        assert!(t.flight_path_rad.abs() < 1e-9);
        assert_eq!(
            (t.roll_rad, t.sideslip_rad, t.tail_moment_nm),
            (0.0, 0.0, 0.0)
        );
        assert!(t.turn_radius_m.is_none() && t.residual < 1e-9);
    }

    #[test]
    fn val_3d_modes_include_the_sagittal_modes() {
        let v = vehicle();
        for duty in [70.0, 85.0, 100.0] {
            let s = solve_trim(&sagittal(), duty).unwrap();
            let t = solve_trim3d(&v, &Trim3dSpec::straight(duty)).unwrap();
            assert_eq!(t.eigenvalues.len(), 9);
            for m in &s.modes {
                let nearest = t
                    .eigenvalues
                    .iter()
                    .map(|&(re, im)| (re - m.re_per_s).hypot(im - m.im_radps))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    nearest < 1e-4,
                    "duty {duty}: sagittal mode {m:?} off by {nearest}"
                );
            }
        }
    }

    #[test]
    fn val_steady_turn_is_an_equilibrium_banked_into_the_turn() {
        let v = vehicle();
        for rate in [1.0, -1.0] {
            let t = solve_trim3d(&v, &Trim3dSpec::turn_rate(85.0, rate)).unwrap();
            assert!(t.residual < 1e-9, "residual {}", t.residual);
            assert_eq!(t.roll_rad.signum(), rate.signum(), "bank {}", t.roll_rad);
            assert!(t.roll_rad.abs() > 0.1);
            // The heading loop, commanded R Omega / K at heading 0, holds the trim: the
            // full 3-D derivative is the turn's (no acceleration, no angular acceleration).
            let (d, aux) = v.derivative(&t.state().to_array(), &t.input(&v), [0.0; 3], 0.0);
            for (k, dk) in d.iter().enumerate().skip(7) {
                assert!(dk.abs() < 1e-8, "component {k}: {dk}");
            }
            assert!((aux.tail_moment_nm - t.tail_moment_nm).abs() < 1e-12);
            // The radius form of the same turn finds the same rate.
            let r = t.turn_radius_m.unwrap() * rate.signum();
            let spec = Trim3dSpec {
                turn: Turn::RadiusM { m: r },
                ..Trim3dSpec::straight(85.0)
            };
            let tr = solve_trim3d(&v, &spec).unwrap();
            assert!(
                (tr.turn_rate_radps - rate).abs() < 1e-7,
                "{}",
                tr.turn_rate_radps
            );
            assert!(tr.residual < 1e-9);
        }
    }

    #[test]
    fn val_climb_trims_agree_with_the_sagittal_envelope_and_each_other() {
        let v = vehicle();
        let at95 = solve_trim(&sagittal(), 95.0).unwrap();
        // Flight path given, duty unknown.
        let spec = Trim3dSpec {
            duty_pct: None,
            elevator_rad: Some(0.0),
            flight_path_rad: Some(at95.flight_path_rad),
            turn: Turn::Straight,
        };
        let t = solve_trim3d(&v, &spec).unwrap();
        assert!((t.duty_pct - 95.0).abs() < 1e-6, "duty {}", t.duty_pct);
        // Duty and flight path given, elevator out; then that elevator gives the path back.
        let spec = Trim3dSpec {
            duty_pct: Some(85.0),
            elevator_rad: None,
            flight_path_rad: Some(5f64.to_radians()),
            turn: Turn::Straight,
        };
        let t = solve_trim3d(&v, &spec).unwrap();
        assert!((t.flight_path_rad.to_degrees() - 5.0).abs() < 1e-7 && t.elevator_rad != 0.0);
        let back = solve_trim3d(
            &v,
            &Trim3dSpec {
                elevator_rad: Some(t.elevator_rad),
                ..Trim3dSpec::straight(85.0)
            },
        )
        .unwrap();
        assert!((back.flight_path_rad - t.flight_path_rad).abs() < 1e-7);
    }

    #[test]
    fn regress_hostile_inputs_are_refused_by_name() {
        let v = vehicle();
        let e = solve_trim3d(&v, &Trim3dSpec::straight(f64::NAN)).unwrap_err();
        assert!(
            matches!(
                e,
                Trim3dError::InvalidInput {
                    name: "duty_pct",
                    ..
                }
            ),
            "{e}"
        );
        let e = solve_trim3d(&v, &Trim3dSpec::turn_rate(85.0, f64::INFINITY)).unwrap_err();
        assert!(matches!(
            e,
            Trim3dError::InvalidInput {
                name: "turn_rate_radps",
                ..
            }
        ));
        let e = solve_trim3d(&v, &Trim3dSpec::straight(30.0)).unwrap_err();
        assert!(matches!(
            e,
            Trim3dError::InvalidInput {
                name: "duty_pct",
                ..
            }
        ));
        let mut all = Trim3dSpec::straight(85.0);
        all.flight_path_rad = Some(0.0);
        assert_eq!(
            solve_trim3d(&v, &all).unwrap_err(),
            Trim3dError::Conditions { given: 3 }
        );
        // A level turn faster than any duty holds.
        for duty in [50.0, 100.0] {
            let spec = Trim3dSpec {
                duty_pct: Some(duty),
                elevator_rad: None,
                flight_path_rad: Some(0.0),
                turn: Turn::RateRadps { radps: 6.0 },
            };
            let e = solve_trim3d(&v, &spec).unwrap_err();
            assert!(matches!(e, Trim3dError::TurnTooTight { .. }), "{e}");
        }
        let spec = Trim3dSpec {
            duty_pct: Some(85.0),
            elevator_rad: None,
            flight_path_rad: Some(0.0),
            turn: Turn::RadiusM { m: 0.2 },
        };
        let e = solve_trim3d(&v, &spec).unwrap_err();
        assert!(matches!(e, Trim3dError::TurnTooTight { .. }), "{e}");
        // A tail too weak for the turn's yaw balance.
        let mut weak = vehicle();
        weak.lateral.max_tail_moment_nm = Some(1e-5);
        let e = solve_trim3d(&weak, &Trim3dSpec::turn_rate(85.0, 1.0)).unwrap_err();
        assert!(matches!(e, Trim3dError::TailMomentLimit { .. }), "{e}");
    }

    #[test]
    fn val_maneuver_envelope_row() {
        let v = vehicle();
        let rows = maneuver_envelope(&v, &[85.0], &EnvelopeSettings::default()).unwrap();
        let r = &rows[0];
        let t = r.tightest_turn.as_ref().expect("a level turn");
        assert!(t.flight_path_rad.abs() < 1e-9 && t.residual < 1e-9);
        assert!(t.elevator_rad.abs() <= ELEVATOR_RANGE_RAD);
        let radius = t.turn_radius_m.unwrap();
        // Any slower level turn is wider.
        let slower = Trim3dSpec {
            duty_pct: Some(85.0),
            elevator_rad: None,
            flight_path_rad: Some(0.0),
            turn: Turn::RateRadps {
                radps: 0.8 * t.turn_rate_radps,
            },
        };
        assert!(solve_trim3d(&v, &slower).unwrap().turn_radius_m.unwrap() > radius);
        assert!(r.max_climb.climb_rate_mps > r.straight.climb_rate_mps);
        assert!(r.min_climb.climb_rate_mps < r.straight.climb_rate_mps);
    }

    #[test]
    fn val_a_flight_from_a_level_turn_trim_stays_in_the_turn() {
        use crate::models::wind::WindField;
        use crate::sim::simulate3d::simulate3d;
        use crate::sim::simulate3d::Sim3dConfig;
        let v = vehicle();
        let spec = Trim3dSpec {
            duty_pct: Some(85.0),
            elevator_rad: None,
            flight_path_rad: Some(0.0),
            turn: Turn::RateRadps { radps: 1.2 },
        };
        let t = solve_trim3d(&v, &spec).unwrap();
        let (k, r) = (v.heading.k, v.heading.r_s);
        let omega = t.turn_rate_radps;
        // The loop's command ramps with the heading: psi_c = (Omega t + R Omega) / K.
        let mut pilot = |time: f64, _s: &State3d| {
            Ok(Input3d {
                duty_pct: t.duty_pct,
                heading_command_rad: (omega * time + r * omega) / k,
                elevator_rad: t.elevator_rad,
            })
        };
        let cfg = Sim3dConfig {
            duration_s: 2.0,
            ..Sim3dConfig::default()
        };
        let out = simulate3d(&v, &mut pilot, t.state(), &WindField::calm(), &cfg).unwrap();
        for s in &out.samples {
            let (roll, pitch, _) = s.state.euler_rad();
            assert!((roll - t.roll_rad).abs() < 1e-3, "t {}: roll {roll}", s.t_s);
            assert!(
                (pitch - t.pitch_rad).abs() < 1e-3,
                "t {}: pitch {pitch}",
                s.t_s
            );
            assert!((s.aux.airspeed_mps - t.airspeed_mps).abs() < 1e-3);
            assert!(
                (s.aux.heading_rad - omega * s.t_s).abs() < 2e-3,
                "t {}",
                s.t_s
            );
            // Level: the height stays put.
            assert!(
                s.state.position_m[2].abs() < 1e-3,
                "t {}: z {}",
                s.t_s,
                s.state.position_m[2]
            );
        }
    }

    #[test]
    fn val_a_tail_limit_bounds_the_envelope_turn() {
        let mut v = vehicle();
        v.lateral.max_tail_moment_nm = Some(1.5e-4);
        let (t, bound) = tightest_turn(&v, 85.0, 0.0, 0.05).unwrap();
        assert_eq!(bound, TurnBound::TailMoment);
        let t = t.unwrap();
        assert!(
            t.tail_moment_nm <= 1.5e-4 && t.tail_moment_nm > 1.4e-4,
            "{}",
            t.tail_moment_nm
        );
        let free = tightest_turn(&vehicle(), 85.0, 0.0, 0.05)
            .unwrap()
            .0
            .unwrap();
        assert!(t.turn_radius_m.unwrap() > free.turn_radius_m.unwrap());
    }
}
