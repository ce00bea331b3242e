//! # ornithopter
//!
//! Flight simulation of flapping-wing micro air vehicles from measured data, after
//! C. Rose and R. S. Fearing, *Flight Simulation of an Ornithopter*, UC Berkeley
//! EECS-2013-60 (2013).
//!
//! The crate is built in layers. Each imports only from the layers below it (a test,
//! `tests/layering.rs`, checks every import and that no two files import each other):
//!
//! 0. [`limits`], [`integrate`], [`random`], [`request`]: the limits every input is
//!    checked against, fixed-step RK4 and adaptive Dormand-Prince from Butcher tables,
//!    seeded sampling, and the refusal every request gives ([`request::RequestError`]).
//! 1. [`formats`]: reading and writing bytes, with no physics: CSV tables whose columns
//!    carry units, size-limited reads, the bundled data, atomic writes, provenance.
//! 2. [`models`]: the physics, with no I/O: aerodynamic tables and the report's
//!    corrections, the sagittal body (equation 1.1), the 3-D body, the heading lag (1.2)
//!    and the Dubins car (1.3), wind, the blade-element truth, and the one vehicle
//!    interface ([`models::vehicle::VehicleModel`]) both bodies implement.
//! 3. [`analysis`]: trim, the trim envelope, linearisation, identification of the
//!    heading model, calibration of the corrections, Riccati solvers.
//! 4. [`control`]: the controllers (PID, LQR, MPC, guidance).
//! 5. [`sim`]: the simulation loop, for either body.
//! 6. [`pipeline`]: from raw wind-tunnel and motion-capture logs to a model file, and
//!    the model file read back ([`pipeline::load_model`]).
//! 7. [`lab`]: the virtual labs and the documented generators of the bundled,
//!    *reconstructed* data sets.
//! 8. [`studies`]: the report's studies on top.
//!
//! Units are SI inside (metres, seconds, newtons, newton metres, radians); degrees,
//! percent and N mm appear only in files and at the command line, and every such
//! quantity carries its unit in its name.
//!
//! ```
//! use ornithopter::control::{ControlError, Controller};
//! use ornithopter::pipeline::load_model;
//! use ornithopter::models::sagittal::SagittalState;
//! use ornithopter::models::Vehicle;
//! use ornithopter::sim::{simulate, SimConfig};
//! use ornithopter::analysis::trim::solve_trim;
//!
//! // The bundled, reconstructed H2Bird model (compiled in: works from any folder).
//! let path = std::path::Path::new(ornithopter::formats::io::BUNDLED_MODEL);
//! let m = load_model(path)?;
//! let vehicle = Vehicle { body: m.body, aero: m.aero };
//!
//! // Its equilibrium at 85 % duty is the report's free-flight point.
//! let trim = solve_trim(&vehicle, 85.0)?;
//! assert!((trim.airspeed_mps - 1.3).abs() < 1e-6 && trim.passively_stable);
//!
//! // A controller is one method: state in, duty cycle out.
//! struct BangBang;
//! impl Controller for BangBang {
//!     fn duty_pct(&mut self, _t_s: f64, s: &SagittalState) -> Result<f64, ControlError> {
//!         Ok(if s.z_m < 0.0 { 100.0 } else { 80.0 })
//!     }
//! }
//! let cfg = SimConfig { duration_s: 2.0, ..SimConfig::default() };
//! let out = simulate(&vehicle, &mut BangBang, trim.state(), &cfg)?;
//! assert_eq!(out.out_of_grid.total(), 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod analysis;
pub mod control;
pub mod formats;
pub mod integrate;
pub mod lab;
pub mod limits;
pub mod models;
pub mod pipeline;
pub mod random;
pub mod request;
pub mod sim;
pub mod studies;

/// Standard gravity used by the report, m/s^2.
pub const G_MPS2: f64 = 9.81;
