//! The pipeline (layer 6): from raw logs to a model and back. Wind-tunnel balance logs
//! and motion-capture runs in, the model file (`model.toml` and its tables) out, and the
//! model file read back for everyone else.

pub mod build_request;
pub mod import;
pub mod mocap;
pub mod model_build;
pub mod model_file;
pub mod uncertainty_files;
pub mod wind_tunnel;

pub use model_file::{load_model, LoadedModel};
