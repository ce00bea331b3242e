//! File formats and ingestion. Everything that touches the file system lives here.

pub mod io;
pub mod scenario;
pub mod step_log;
pub mod yaw_reconstruction;
