//! `ornithopter yaw sysid`: the heading model identified from a heading log (report
//! Section 4.1, Figure 4.1; docs/yaw.md). The library's `analysis::sysid` does the work;
//! this maps the flags, prints the fit and writes the figure when asked.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use ornithopter::analysis::sysid::text::fit_text;
use ornithopter::analysis::sysid::SegmentBound;
use ornithopter::analysis::sysid::SysIdError;
use ornithopter::analysis::sysid::SysIdFit;
use ornithopter::analysis::sysid::SysIdOptions;
use ornithopter::analysis::sysid::SysIdRequest;
use ornithopter::formats::step_log::read_heading_log;

use crate::args::Format;
use crate::report::yaw::figure_4_1;
use ornithopter::studies::reproduce::yaw::bundled_log;

/// `yaw sysid`.
#[derive(clap::Args, Debug)]
pub struct SysidArgs {
    /// Heading log (CSV; docs/yaw.md): an input column (reference_heading_rad|deg,
    /// reference_rate_radps|dps or tail_command_pct), a measurement
    /// (measured_heading_rad|deg and/or measured_rate_radps|dps) and times (time_s, or
    /// input_time_s and measured_time_s). [default: the bundled reconstructed H2Bird log]
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Read the input from this file instead (its own time_s); --log then holds the
    /// measurement only.
    #[arg(long, value_name = "FILE", requires = "log")]
    pub input_log: Option<PathBuf>,
    /// Also fit a pure input delay (a bounded search from 0 to half the shortest hold,
    /// with its 95 % profile-likelihood interval).
    #[arg(long)]
    pub delay: bool,
    /// Start of the segment to fit, s. [default: the first time with both the input and
    /// the measurement]
    #[arg(long, allow_negative_numbers = true)]
    pub t0_s: Option<f64>,
    /// End of the segment to fit, s. [default: the last measured sample]
    #[arg(long, allow_negative_numbers = true)]
    pub t1_s: Option<f64>,
    /// Speed for the minimum turning radius (reference-heading logs only), m/s.
    /// [default: 1.2, the report's]
    #[arg(long, allow_negative_numbers = true)]
    pub speed_mps: Option<f64>,
    /// Output format on standard output.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Write the figure: STEM.svg, STEM.png, STEM.csv (the fitted curves) and
    /// STEM.csv.json (the fit and its provenance). A trailing .svg, .png or .csv is
    /// taken off first. Without it nothing is written.
    #[arg(long, value_name = "STEM")]
    pub figure: Option<PathBuf>,
}

fn sysid_json(f: &SysIdFit) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(f)?;
    // Also under the name it has always had.
    v["residual_rad"] = serde_json::json!(f.rms_residual_rad);
    Ok(v)
}

/// A library error in the command's own flag names.
pub fn sysid_error(e: SysIdError) -> anyhow::Error {
    match e {
        SysIdError::Segment {
            bound,
            value,
            reason,
        } => anyhow::anyhow!(
            "--{} {value}: {reason}",
            match bound {
                SegmentBound::Start => "t0-s",
                SegmentBound::End => "t1-s",
            }
        ),
        SysIdError::Speed { value, reason } => anyhow::anyhow!("--speed-mps {value}: {reason}"),
        e => anyhow::anyhow!(
            "{}",
            e.to_string()
                .replace("t0_s", "--t0-s")
                .replace("t1_s", "--t1-s")
        ),
    }
}

/// The files `--figure STEM` writes.
fn figure_files(stem: &Path) -> Vec<PathBuf> {
    let csv = crate::output::with_suffix(stem, "csv");
    vec![
        crate::output::with_suffix(stem, "svg"),
        crate::output::with_suffix(stem, "png"),
        ornithopter::formats::io::sidecar_path(&csv),
        csv,
    ]
}

/// Refuses a figure file that is one of the logs (it would replace the data it fits).
fn refuse_overwriting_a_log(outputs: &[PathBuf], logs: &[&Path]) -> Result<()> {
    for o in outputs {
        let Ok(out) = std::fs::canonicalize(o) else {
            continue;
        };
        for l in logs {
            if std::fs::canonicalize(l).is_ok_and(|l| l == out) {
                anyhow::bail!(
                    "--figure would write {}, which is the log {}: choose another stem",
                    o.display(),
                    l.display()
                );
            }
        }
    }
    Ok(())
}

pub fn sysid(a: SysidArgs) -> Result<()> {
    if let Some(f) = &a.figure {
        let logs: Vec<&Path> = [a.log.as_deref(), a.input_log.as_deref()]
            .into_iter()
            .flatten()
            .collect();
        refuse_overwriting_a_log(&figure_files(&crate::output::figure_stem(f)), &logs)?;
    }
    let (log, name) = match &a.log {
        Some(p) => (
            read_heading_log(p, a.input_log.as_deref())?,
            match &a.input_log {
                Some(i) => format!("{} with the input of {}", p.display(), i.display()),
                None => p.display().to_string(),
            },
        ),
        None => (bundled_log()?, "the bundled log".into()),
    };
    let request = SysIdRequest {
        log,
        options: SysIdOptions {
            fit_delay: a.delay,
            speed_mps: a.speed_mps,
            t0_s: a.t0_s,
            t1_s: a.t1_s,
        },
    };
    request.check().map_err(sysid_error)?;
    let out = request
        .run()
        .map_err(sysid_error)
        .with_context(|| format!("cannot fit {name}"))?;
    let fit = &out.fit;
    for w in &fit.warnings {
        eprintln!("warning: {w}");
    }
    let files = match &a.figure {
        Some(f) => {
            let stem = crate::output::figure_stem(f);
            let mut files = figure_4_1(&out, &stem, "", a.log.is_none())?;
            let csv = crate::output::with_suffix(&stem, "csv");
            let sidecar = ornithopter::formats::io::sidecar_path(&csv);
            let provenance = format!(
                "`ornithopter yaw sysid` fit of {name}{}",
                if a.log.is_none() {
                    " (RECONSTRUCTED H2Bird log, not measurements)"
                } else {
                    ""
                }
            );
            let mut side: serde_json::Value = serde_json::from_str(
                &ornithopter::formats::io::sidecar_json(&provenance, a.log.is_none()),
            )?;
            side["fit"] = sysid_json(fit)?;
            write_text(&sidecar, &(serde_json::to_string_pretty(&side)? + "\n"))?;
            files.push(sidecar);
            files
        }
        None => Vec::new(),
    };
    crate::output::commit()?;
    match a.format {
        Format::Json => {
            println!("{}", serde_json::to_string_pretty(&sysid_json(fit)?)?);
            // Standard output stays pure JSON; the files are named on standard error.
            if !files.is_empty() {
                eprintln!("wrote {}", join_paths(&files));
            }
        }
        Format::Text => {
            print!("{}", fit_text(fit));
            if !files.is_empty() {
                println!("wrote {}", join_paths(&files));
            }
        }
    }
    Ok(())
}

/// The written files as one comma-separated list for a status line.
fn join_paths(files: &[PathBuf]) -> String {
    files
        .iter()
        .map(|f| f.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::output::write(path, text.as_bytes())
}
