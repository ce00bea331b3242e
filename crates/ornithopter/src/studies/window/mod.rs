//! The window-traversal task (report Section 1.2, Chapter 4): a vehicle launched in a
//! room flies through a window, guided by a ground-station camera. Two studies share
//! the scenario, the station's loop and the Monte Carlo driver:
//! - [`yaw_plane`]: the report's model, the heading lag and Dubins car in the yaw plane
//!   with altitude assumed matched, asked for as the requests of [`yaw_request`] and
//!   written as the rows of [`rows`];
//! - [`with_altitude`]: the same loop flown by the 3-D body, which adds the height of the
//!   opening as a failure mode (its parameters in [`with_altitude_params`], their
//!   scenario keys in [`with_altitude_keys`], its many-flight drivers in
//!   [`with_altitude_batch`], what a user asks of it as requests: a recorded flight in
//!   [`with_altitude_flight`], the Monte Carlo map in [`with_altitude_request`], the
//!   protocols in [`with_altitude_protocols`]).

pub mod episode;
pub mod protocol_starts;
pub mod rows;
pub mod scenario;
pub mod scenario_checks;
pub mod scenario_file;
pub mod station_loop;
pub mod trials;
pub mod with_altitude;
pub mod with_altitude_batch;
pub mod with_altitude_flight;
pub mod with_altitude_keys;
pub mod with_altitude_params;
pub mod with_altitude_protocols;
pub mod with_altitude_request;
pub mod yaw_plane;
pub mod yaw_request;
