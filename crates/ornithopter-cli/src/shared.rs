//! Helpers every command uses: loading the `--model`, and printing a trim.

use anyhow::{Context, Result};
use ornithopter::analysis::envelope::TrimInFileUnits;
use ornithopter::analysis::trim::TrimPoint;
use ornithopter::pipeline::load_model;
use ornithopter::pipeline::LoadedModel;
use serde_json::json;

use std::path::{Path, PathBuf};

use ornithopter::pipeline::model_build::build_files;
use ornithopter::pipeline::model_build::BuiltModel;

use crate::args::ModelArg;
use crate::output::stage_files;

/// Loads the model named by `--model`, with context.
pub fn load(m: &ModelArg) -> Result<LoadedModel> {
    let p = m.path();
    load_model(&p).context("cannot load the model")
}

/// A trim point as JSON with file units.
pub fn trim_json(t: &TrimPoint) -> serde_json::Value {
    // Through a `Value`, so the keys come out in its (alphabetical) order.
    json!(TrimInFileUnits::from(t))
}

/// Prints one line a linear mode: its eigenvalue, and its damping and period or its
/// time constant.
pub fn print_mode_lines(modes: &[ornithopter::analysis::trim::Mode]) {
    for md in modes {
        match md.period_s {
            Some(p) => println!(
                "    {:+.4} +/- {:.4}i 1/s  damping ratio {:.3}, period {:.3} s",
                md.re_per_s, md.im_radps, md.damping_ratio, p
            ),
            None => println!(
                "    {:+.4} 1/s (real; time constant {:.3} s)",
                md.re_per_s,
                -1.0 / md.re_per_s
            ),
        }
    }
}

/// Prints the linear modes of a trim and whether it is passively stable.
pub fn print_modes(modes: &[ornithopter::analysis::trim::Mode], passively_stable: bool) {
    println!("  modes of (u, w, theta, Q) (x and z add two zero eigenvalues):");
    print_mode_lines(modes);
    println!(
        "  passively stable: {}",
        if passively_stable {
            "yes (every mode decays)"
        } else {
            "NO (a mode grows)"
        }
    );
}

/// Stages a build: the model file at `model_path`, its tables next to it.
pub fn stage_build(model_path: &Path, b: &BuiltModel) -> Result<Vec<PathBuf>> {
    let (dir, files) = build_files(model_path, b);
    stage_files(&dir, &files)
}
