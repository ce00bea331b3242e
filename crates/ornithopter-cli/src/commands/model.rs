//! `model show|build|export`: inspect, build or export an aerodynamic model.

use crate::shared::load;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Subcommand;
use ornithopter::pipeline::model_file::effective_csv;
use ornithopter::pipeline::LoadedModel;
use serde_json::json;

use crate::args::Format;

use crate::args::ModelArg;

/// `model` subcommands.
#[derive(Subcommand, Debug)]
pub enum ModelCommand {
    /// Print the body parameters, the table grid and policies, and the correction steps.
    Show {
        #[command(flatten)]
        model: ModelArg,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Build a model from raw wind-tunnel and motion-capture logs.
    Build(crate::commands::lab::BuildArgs),
    /// Write the effective model (corrections applied) on its grid in long form:
    /// duty_pct,aoa_deg,airspeed_mps,thrust_n,lift_n,moment_nmm.
    Export {
        #[command(flatten)]
        model: ModelArg,
        /// Export an intermediate stage: the combined raw table with only the first K
        /// correction steps applied (0 = uncorrected). Default: every step (the effective
        /// model). Needs a model built from raw tables.
        #[arg(long, value_name = "K")]
        stage: Option<usize>,
        /// Output CSV file.
        #[arg(long, value_name = "FILE.csv")]
        out: PathBuf,
    },
}

fn model_json(m: &LoadedModel) -> serde_json::Value {
    let axes = m.aero.table().axes();
    json!({
        "name": m.name,
        "path": m.path,
        "reconstructed": m.reconstructed,
        "source": m.source,
        "mass_kg": m.body.mass_kg,
        "iyy_kgm2": m.body.iyy_kgm2,
        "pitch_damping_per_s": m.body.pitch_damping_per_s,
        "gravity_mps2": m.body.gravity_mps2,
        "interpolation": m.interpolation.as_str(),
        "grid": {
            "duty_pct": axes[0].nodes(),
            "aoa_deg": axes[1].nodes().iter().map(|a| (a.to_degrees() * 1e9).round() / 1e9).collect::<Vec<_>>(),
            "airspeed_mps": axes[2].nodes(),
        },
        "out_of_grid": {
            "duty": m.policies.duty.as_str(),
            "aoa": m.policies.aoa.as_str(),
            "airspeed": m.policies.airspeed.as_str(),
        },
        "corrections": m.aero.applied_corrections().iter().map(|c| json!({
            "name": c.step.name,
            "kind": c.step.correction.kind(),
            "enabled": c.step.enabled,
            "applied": c.applied,
            "parameters": serde_json::to_value(ornithopter::pipeline::model_file::CorrectionEntry::from_step(&c.step).kind).unwrap_or_default(),
            "thrust_offset_n": c.thrust_offset_n,
            "lift_offset_n": c.lift_offset_n,
            "moment_offset_nmm": c.moment_offset_nm * 1e3,
        })).collect::<Vec<_>>(),
    })
}

/// `ornithopter model ...`.
pub fn model(c: ModelCommand) -> Result<()> {
    match c {
        ModelCommand::Build(a) => crate::commands::lab::build(a)?,
        ModelCommand::Show { model, format } => {
            let m = load(&model)?;
            let mut j = model_json(&m);
            let provenance = if m.path.extension().is_some_and(|e| e == "toml") {
                ornithopter::formats::provenance::read_model_provenance(&m.path)?
            } else {
                None
            };
            j["provenance"] = serde_json::to_value(&provenance)?;
            match format {
                Format::Json => println!("{}", serde_json::to_string_pretty(&j)?),
                Format::Text => {
                    println!(
                        "{}{}",
                        m.name,
                        if m.reconstructed {
                            "  [RECONSTRUCTED data, not measurements]"
                        } else {
                            ""
                        }
                    );
                    println!("  file: {}", m.path.display());
                    if !m.source.is_empty() {
                        println!("  source: {}", m.source);
                    }
                    println!(
                        "  mass_kg {}  iyy_kgm2 {}  gravity_mps2 {}  pitch_damping_per_s {}",
                        m.body.mass_kg,
                        m.body.iyy_kgm2,
                        m.body.gravity_mps2,
                        m.body.pitch_damping_per_s
                    );
                    let g = &j["grid"];
                    println!(
                        "  grid: duty_pct {}  aoa_deg {}  airspeed_mps {}",
                        g["duty_pct"], g["aoa_deg"], g["airspeed_mps"]
                    );
                    println!(
                        "  interpolation {}; out of grid: duty {}, aoa {}, airspeed {}",
                        m.interpolation.as_str(),
                        m.policies.duty.as_str(),
                        m.policies.aoa.as_str(),
                        m.policies.airspeed.as_str()
                    );
                    if let Some(p) = &provenance {
                        println!(
                            "  built by {} with correction `{}` from:",
                            p.built_by, p.correction
                        );
                        for (what, c) in [
                            ("wind tunnel", &p.wind_tunnel),
                            ("free flight", &p.free_flight),
                        ] {
                            println!(
                                "    {what}: {} ({} logs{}), manifest FNV-1a {}, logs FNV-1a {}",
                                c.manifest,
                                c.files,
                                if c.synthetic { ", SYNTHETIC" } else { "" },
                                c.manifest_fnv1a64,
                                c.files_fnv1a64
                            );
                            if let Some(b) = c.body_x.as_deref().filter(|b| !b.is_empty()) {
                                println!("      body x (the pitch is its elevation): {b}");
                            }
                        }
                        if !p.unsettled_flights.is_empty() {
                            println!(
                                "    flights left out (never settled): {}",
                                p.unsettled_flights.join(", ")
                            );
                        }
                    }
                    if m.aero.applied_corrections().is_empty() {
                        println!(
                            "  corrections: none (an effective table has them applied already)"
                        );
                    }
                    for (i, c) in m.aero.applied_corrections().iter().enumerate() {
                        println!(
                            "  correction {}: {} [{}]{}",
                            i + 1,
                            c.step.name,
                            c.step.correction.kind(),
                            if c.applied { "" } else { "  (disabled)" }
                        );
                        if c.applied && c.step.correction.kind() == "equilibrium_shift" {
                            println!("      offsets added: thrust {:+.5} N, lift {:+.5} N, moment {:+.4} N mm",
                                c.thrust_offset_n, c.lift_offset_n, c.moment_offset_nm * 1e3);
                        }
                    }
                }
            }
        }
        ModelCommand::Export { model, stage, out } => {
            let m = load(&model)?;
            let (aero, what) = match stage {
                None => (m.aero.clone(), "effective model".to_string()),
                Some(k) => {
                    if k > m.corrections.len() {
                        bail!(
                            "--stage {k}: the model has only {} correction steps",
                            m.corrections.len()
                        );
                    }
                    let staged = m.stage(|i| i < k).context(
                        "--stage needs a model built from raw tables (closed_wing + flapping)",
                    )??;
                    (
                        staged,
                        format!("model after the first {k} correction step(s)"),
                    )
                }
            };
            let provenance = format!(
                "{what} exported from {}{}",
                ornithopter::studies::reproduce::index::model_label(&m),
                if m.reconstructed {
                    " (RECONSTRUCTED H2Bird data, not measurements)"
                } else {
                    ""
                }
            );
            let sidecar = ornithopter::formats::io::sidecar_path(&out);
            crate::output::write(&out, effective_csv(&aero).as_bytes())?;
            crate::output::write(
                &sidecar,
                ornithopter::formats::io::sidecar_json(&provenance, m.reconstructed).as_bytes(),
            )?;
            crate::output::commit()?;
            println!(
                "wrote {} ({what}, {} grid nodes) and its provenance {}",
                out.display(),
                aero.nodes().count(),
                sidecar.display()
            );
        }
    }
    Ok(())
}
