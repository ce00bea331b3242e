//! The report's studies (layer 8, on top): duty sweeps and validation against free
//! flight, controller comparisons, the window task in 2-D and 3-D, reachability, Monte
//! Carlo and the gust study.

pub mod compare;
pub mod compare_request;
pub mod gust;
pub mod montecarlo;
pub mod reachability;
pub mod read_back;
pub mod reproduce;
pub mod shard;
pub mod shard_file;
pub mod sweep;
pub mod trim_request;
pub mod truth_bundle;
pub mod truth_compare;
pub mod turn_radius;
pub mod uncertainty;
pub mod uncertainty_request;
pub mod validate;
pub mod validate_request;
pub mod window;
