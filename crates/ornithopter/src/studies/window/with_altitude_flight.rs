//! One recorded 3-D window approach as a user asks for it (`ornithopter window3d
//! simulate`): the launch position, height and heading, and a seed for the scenario's
//! launch and pixel noise. [`Window3dFlightRequest::check`] checks the values on their
//! own, then the scenario, then their place in its room; [`Window3dFlight::run`] flies
//! it and returns the trajectory, whose rows know their columns
//! ([`TRAJECTORY_COLUMNS`]).

use std::fmt::Write as _;

use rand::SeedableRng;

use crate::limits::principal_deg;
use crate::limits::MAX_WINDOW3D_RECORDED_STEPS;
use crate::sim::request3d::RequestError;
use crate::studies::window::with_altitude::Launch3d;
use crate::studies::window::with_altitude::Outcome3d;
use crate::studies::window::with_altitude::TrajectoryPoint3d;
use crate::studies::window::with_altitude::Window3dSim;
use crate::studies::window::with_altitude_request::steps_per_flight;
use crate::studies::window::with_altitude_request::Window3dRequestError;
use crate::studies::window::with_altitude_request::Window3dSource;

/// The columns of a recorded 3-D window flight, in order.
pub const TRAJECTORY_COLUMNS: [&str; 10] = [
    "time_s",
    "x_m",
    "y_m",
    "z_m",
    "heading_deg",
    "pitch_deg",
    "roll_deg",
    "speed_mps",
    "heading_command_deg",
    "duty_pct",
];

/// One 3-D window approach as asked for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Window3dFlightRequest {
    /// The scenario and the model.
    pub source: Window3dSource,
    /// Launch x in the scenario frame, m.
    pub x_m: f64,
    /// Launch y (distance in front of the camera), m.
    pub y_m: f64,
    /// Launch height above the floor, m. Default: `window3d.launch_height_m`.
    pub z_m: Option<f64>,
    /// Launch heading, degrees, within +-360 (0 faces the window).
    pub heading_deg: f64,
    /// Draw the scenario's launch noise and pixel noise from this seed.
    pub seed: Option<u64>,
}

/// A checked flight, ready to fly.
#[derive(Debug, Clone)]
pub struct Window3dFlight {
    /// The simulation.
    pub sim: Window3dSim,
    /// The nominal launch.
    pub nominal: Launch3d,
    /// The seed of the noise.
    pub seed: Option<u64>,
}

fn value(field: &str, message: String) -> Window3dRequestError {
    Window3dRequestError::Value(RequestError::new(field, message))
}

impl Window3dFlightRequest {
    /// Checks the request and builds the flight.
    pub fn check(&self) -> Result<Window3dFlight, Window3dRequestError> {
        for (name, v) in [
            ("x_m", self.x_m),
            ("y_m", self.y_m),
            ("z_m", self.z_m.unwrap_or(0.0)),
            ("heading_deg", self.heading_deg),
        ] {
            if !v.is_finite() {
                return Err(value(name, format!("must be a finite number, got {v}")));
            }
        }
        if self.heading_deg.abs() > 360.0 {
            return Err(value(
                "heading_deg",
                format!("{} must lie within +-360 degrees", self.heading_deg),
            ));
        }
        let (sim, _) = self.source.simulation()?;
        let z = self.z_m.unwrap_or(sim.params.launch_height_m);
        let sc = &sim.plane.scenario;
        let (x, y) = (self.x_m, self.y_m);
        if !(y < sc.window.plane_y_m && y > sc.room.y_min_m) {
            return Err(value(
                "y_m",
                format!(
                    "{y} must lie between the back wall (room.y_min_m = {} m) and the window plane (window.plane_y_m = {} m)",
                    sc.room.y_min_m, sc.window.plane_y_m
                ),
            ));
        }
        if !(x > sc.room.x_min_m && x < sc.room.x_max_m) {
            return Err(value(
                "x_m",
                format!(
                    "{x} must lie between the side walls (room.x_min_m = {} m, room.x_max_m = {} m)",
                    sc.room.x_min_m, sc.room.x_max_m
                ),
            ));
        }
        if !(z > 0.0 && z < sim.params.ceiling_height_m) {
            return Err(value(
                "z_m",
                format!(
                    "{z} must lie between the floor (0 m) and the ceiling (window3d.ceiling_height_m = {} m)",
                    sim.params.ceiling_height_m
                ),
            ));
        }
        let steps = steps_per_flight(&sim);
        if steps > MAX_WINDOW3D_RECORDED_STEPS {
            return Err(Window3dRequestError::Budget(RequestError::new(
                "study.max_flight_s",
                format!("study.max_flight_s x vehicle.inner_loop_hz x window3d.rk4_steps_per_inner_step = {steps} steps: more than the limit of {MAX_WINDOW3D_RECORDED_STEPS} for a recorded flight"),
            )));
        }
        let nominal = sim.nominal_launch(x, y, z, principal_deg(self.heading_deg).to_radians());
        Ok(Window3dFlight {
            sim,
            nominal,
            seed: self.seed,
        })
    }
}

impl Window3dFlight {
    /// Flies the approach: the launch flown (perturbed with a seed), the outcome and the
    /// recorded trajectory.
    pub fn run(&self) -> (Launch3d, Outcome3d, Vec<TrajectoryPoint3d>) {
        let mut rec = Vec::new();
        let sim = &self.sim;
        let (launch, outcome) = match self.seed {
            Some(seed) => {
                let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
                let l = sim.perturb_launch(&self.nominal, &mut rng);
                (l, sim.fly(&l, Some(&mut rng), Some(&mut rec)))
            }
            None => (self.nominal, sim.fly(&self.nominal, None, Some(&mut rec))),
        };
        (launch, outcome, rec)
    }
}

/// The trajectory as CSV: [`TRAJECTORY_COLUMNS`], angles in degrees.
pub fn trajectory_csv(points: &[TrajectoryPoint3d]) -> String {
    let mut s = TRAJECTORY_COLUMNS.join(",");
    s.push('\n');
    for p in points {
        let _ = writeln!(
            s,
            "{:.5},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.5},{:.4},{:.3}",
            p.time_s,
            p.x_m,
            p.y_m,
            p.z_m,
            p.heading_rad.to_degrees(),
            p.pitch_rad.to_degrees(),
            p.roll_rad.to_degrees(),
            p.speed_mps,
            p.heading_command_rad.to_degrees(),
            p.duty_pct
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refusal(r: Window3dFlightRequest) -> RequestError {
        match r.check() {
            Err(Window3dRequestError::Value(e)) => e,
            other => panic!("not a value error: {:?}", other.map(|_| ())),
        }
    }

    fn launch() -> Window3dFlightRequest {
        Window3dFlightRequest {
            y_m: 0.8,
            ..Default::default()
        }
    }

    #[test]
    fn refused_launches_name_their_field_value_and_limit() {
        let e = refusal(Window3dFlightRequest {
            x_m: f64::NAN,
            ..launch()
        });
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("x_m", "must be a finite number, got NaN")
        );
        let e = refusal(Window3dFlightRequest {
            heading_deg: 400.0,
            ..launch()
        });
        assert_eq!(e.field, "heading_deg");
        assert!(
            e.message.starts_with("400 must lie within +-360"),
            "{}",
            e.message
        );
        let e = refusal(Window3dFlightRequest {
            z_m: Some(9.0),
            ..launch()
        });
        assert_eq!(e.field, "z_m");
        assert!(
            e.message.contains("window3d.ceiling_height_m"),
            "{}",
            e.message
        );
    }

    #[test]
    fn a_flight_records_one_row_a_point_under_the_columns() {
        let (_, _, rec) = launch().check().unwrap().run();
        let csv = trajectory_csv(&rec);
        assert_eq!(csv.lines().count(), rec.len() + 1);
        assert!(csv.starts_with("time_s,x_m,y_m,z_m,heading_deg,"));
    }
}
