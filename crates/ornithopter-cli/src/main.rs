//! The `ornithopter` command line.

mod plot;
mod report;
mod yaw_cmd;

fn main() {}
