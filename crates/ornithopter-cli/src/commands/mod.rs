//! One module a command: each maps its flags to the library's request, runs it and writes
//! or prints the result. Shared arguments are in `crate::args`; the report's chapters are
//! in `crate::report`.

pub mod batch;
pub mod control;
pub mod data;
pub mod import;
pub mod import_tunnel;
pub mod lab;
pub mod merge_shards;
pub mod model;
pub mod reproduce;
pub mod simulate;
pub mod simulate3d;
pub mod sysid;
pub mod trim;
pub mod trim3d;
pub mod uncertainty;
pub mod window3d;
pub mod yaw;
