//! Analysis (layer 3): reusable computations on a model: trim and its envelope,
//! linearisation, system identification of the heading model, calibration of the
//! corrections against free flight, and the Riccati solvers. Nothing here flies a
//! simulation or reads a file.

pub mod calibrate;
pub mod envelope;
pub mod linear;
pub mod riccati;
pub mod sysid;
pub mod trim;
pub mod trim3d;
