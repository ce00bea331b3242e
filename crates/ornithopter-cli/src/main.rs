//! The `ornithopter` command line: reproduce the report's studies, simulate, trim and
//! inspect models. Physics lives in the `ornithopter` library; this crate parses
//! arguments, draws figures and writes reports.

// Every `println!`/`print!` in this crate goes through the output module, so a closed
// pipe (`ornithopter ... | head`) silences standard output instead of panicking. Defined
// before the modules so they see these instead of the standard macros.
macro_rules! println {
    () => { $crate::output::print_stdout(format_args!("\n")) };
    ($($t:tt)*) => { $crate::output::print_stdout(format_args!("{}\n", format_args!($($t)*))) };
}
macro_rules! print {
    ($($t:tt)*) => { $crate::output::print_stdout(format_args!($($t)*)) };
}
// The same for standard error (`ornithopter ... 2>&1 | head`).
macro_rules! eprintln {
    ($($t:tt)*) => { $crate::output::print_stderr(format_args!("{}\n", format_args!($($t)*))) };
}

mod args;
mod checks;
mod cli;
mod commands;
mod html;
mod output;
mod plans;
mod plot;
mod progress;
mod report;
mod shard;
mod shared;

use std::process::ExitCode;

use cli::Command;
use commands::{
    batch, control, data, import, lab, merge_shards, model, reproduce, simulate, simulate3d, trim,
    trim3d, uncertainty, window3d, yaw,
};

fn main() -> ExitCode {
    let cli = cli::parse();
    if let Err(e) = output::install_signal_handler() {
        eprintln!("error: {e:#}");
        return ExitCode::FAILURE;
    }
    // Colliding outputs and an output that is an input are refused before any work.
    if let Err(e) = plans::of(&cli.command).and_then(|p| p.check()) {
        eprintln!("error: {e:#}");
        return ExitCode::FAILURE;
    }
    // A panic must not leave staged files behind either.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(cli)));
    let result = match result {
        Ok(r) => r.and_then(|()| output::commit().map(|_| ())),
        Err(_) => {
            output::discard();
            return ExitCode::from(101);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            output::discard();
            eprintln!("error: {e:#}");
            if e.downcast_ref::<output::MissingOutput>().is_some() {
                eprintln!("\nFor more information, try '--help'.");
                return ExitCode::from(2);
            }
            let missing = output::missing_flags();
            if !missing.is_empty() {
                eprintln!(
                    "note: the required {} not given either",
                    if missing.len() > 1 {
                        format!("arguments {} were", missing.join(", "))
                    } else {
                        format!("argument {} was", missing[0])
                    }
                );
            }
            ExitCode::FAILURE
        }
    }
}

fn run(cli: cli::Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Reproduce(a) => reproduce::run(a),
        Command::Simulate(a) => simulate::simulate(a),
        Command::Batch(a) => batch::run(a),
        Command::Simulate3d(a) => simulate3d::simulate3d(a),
        Command::Trim(a) => trim::trim(a),
        Command::Trim3d(a) => trim3d::run(a),
        Command::Model { command } => model::model(command),
        Command::Data { command } => data::data(command),
        Command::Yaw(a) => yaw::run(a),
        Command::Window3d(a) => window3d::run(a),
        Command::Import(a) => import::run(a),
        Command::Lab(a) => lab::lab(a),
        Command::Validate(a) => lab::validate(a),
        Command::Linearize(a) => control::linearize(a),
        Command::Control { command } => control::run(command),
        Command::Uncertainty(a) => uncertainty::run(a),
        Command::MergeShards(a) => merge_shards::run(a),
    }
}
