//! Studies built on the models: trim, sweeps, system identification, reachability and
//! Monte Carlo.

pub mod montecarlo;
pub mod reachability;
pub mod sysid;
pub mod window;
