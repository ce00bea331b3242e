//! Aerodynamic look-up tables: grids, interpolation, out-of-grid policies, and the
//! report's corrections.
