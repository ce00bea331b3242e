//! Aerodynamic look-up tables: grids, interpolation, out-of-grid policies, and the
//! report's corrections.
//!
//! The model is a table of thrust, lift and pitch moment over (duty cycle, angle of
//! attack, airspeed). It is built, as the report builds it, from two measured tables:
//! closed-wing forces over (angle of attack, airspeed) and flapping forces in still air
//! over duty cycle, added together (report Section 2.1), and then corrected with
//! free-flight data by an ordered list of [`corrections::CorrectionStep`]s.

pub mod corrections;
pub mod error;
pub mod grid;
pub mod model;
pub mod table;

pub use corrections::{AppliedCorrection, Correction, CorrectionStep};
pub use grid::{Axis, GridError, Interpolation, OutOfGrid};
pub use model::{
    AeroError, AeroModel, ClosedWingTable, FlappingTable, ForceGradient, OutOfGridCounts, Policies,
    RawAero,
};
pub use table::{Table3, TableLookup};
