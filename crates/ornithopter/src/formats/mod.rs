//! Formats (layer 1): reading and writing bytes, with no physics. CSV tables whose
//! columns carry their units, size-limited reads, the bundled data compiled into the
//! binary, atomic writes, provenance digests, yaw step logs, and errors that name the
//! file, line and column.

pub mod csv_rows;
pub mod csv_table;
pub mod error;
pub mod io;
pub mod logs;
pub mod mapping;
pub mod presets;
pub mod provenance;
pub mod step_log;

pub use error::DataError;
