//! # ornithopter
//!
//! Flight simulation of flapping-wing micro air vehicles from measured data, after
//! C. Rose and R. S. Fearing, *Flight Simulation of an Ornithopter*, UC Berkeley
//! EECS-2013-60 (2013).
//!
//! The crate is split the way the report's system is:
//!
//! - [`aero`]: look-up tables of thrust, lift and pitch moment over duty cycle, angle
//!   of attack and airspeed, their interpolation and out-of-grid policies, and the
//!   report's free-flight corrections as ordered, recorded steps.
//! - [`dynamics`]: the sagittal rigid body of the report's equation 1.1, the
//!   first-order yaw model (1.2) and the Dubins car (1.3).
//! - [`integrate`]: fixed-step RK4 and adaptive Dormand-Prince, both from Butcher tables.
//! - [`control`]: the controller interface (output: wing-drive duty cycle) and the
//!   controllers the report and its predecessors use.
//! - [`sim`]: the sagittal simulation loop with events and out-of-grid accounting.
//! - [`studies`]: trim, duty sweeps, system identification, reachability, Monte Carlo.
//! - [`data`]: file formats (model files, CSV tables) and the documented generator of
//!   the bundled, *reconstructed* H2Bird data set.
//!
//! Units are SI inside (metres, seconds, newtons, newton metres, radians); degrees,
//! percent and N mm appear only in files and at the command line, and every such
//! quantity carries its unit in its name.
//!
//! Physics modules never do I/O: everything under [`data`] reads and writes, the rest
//! computes.

pub mod aero;
pub mod control;
pub mod data;
pub mod dynamics;
pub mod integrate;
pub mod sim;
pub mod studies;

/// Standard gravity used by the report, m/s^2.
pub const G_MPS2: f64 = 9.81;
