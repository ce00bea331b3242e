//! Errors of the aerodynamic model, and the plausibility check every table passes.

use thiserror::Error;

use crate::models::aero::grid::GridError;
use crate::models::aero::table::Table3;

/// Errors building or using an aerodynamic model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AeroError {
    /// The grid or its values are malformed.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// A table value is beyond the physical range of `crate::limits`.
    #[error("implausible model: {0}")]
    Implausible(String),
    /// A correction cannot be applied.
    #[error("correction `{name}`: {reason}")]
    Correction {
        /// Step name.
        name: String,
        /// What is wrong.
        reason: String,
    },
}

/// Describes the first implausible entry of `t` (see [`Table3::first_implausible`]).
pub fn implausible(t: &Table3) -> Option<String> {
    let (x, c, v) = t.first_implausible()?;
    let (name, limit, unit, scale) = match c {
        0 => ("thrust", crate::limits::MAX_FORCE_N, "N", 1.0),
        1 => ("lift", crate::limits::MAX_FORCE_N, "N", 1.0),
        _ => (
            "pitch moment",
            crate::limits::MAX_MOMENT_NM * 1e3,
            "N mm",
            1e3,
        ),
    };
    Some(format!(
        "{name} {} {unit} at duty {} %, angle of attack {:.2} deg, airspeed {} m/s; the limit is {limit} {unit} in magnitude (docs/limits.md)",
        crate::limits::fmt_value(v * scale),
        x[0],
        x[1].to_degrees(),
        x[2]
    ))
}
