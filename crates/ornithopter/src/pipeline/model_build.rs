//! From raw logs to a model folder: the pipeline behind `ornithopter model build`, the
//! writer of the virtual lab's logs, and the regeneration of the bundled H2Bird data.
//!
//! A build reads a wind-tunnel campaign ([`crate::pipeline::wind_tunnel`]) and a free-flight
//! campaign ([`crate::pipeline::mocap`]), corrects the tunnel tables with the free-flight
//! equilibria ([`crate::analysis::calibrate`]) and writes, next to the model file:
//! `closed_wing.csv`, `flapping.csv`, `free_flight.csv` (the model's tables),
//! `closed_wing_std.csv`, `flapping_std.csv` (per-cell uncertainty) and
//! `free_flight_flights.csv` (every flight's equilibrium, or why it has none). The
//! model file's `[provenance]` names the inputs with their checksums, the correction
//! and, for a calibrated model, the fit's residuals. Nothing is written unless the whole
//! build succeeds.

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::formats::csv_table::fmt_axis;

use crate::analysis::calibrate::correction_steps;
use crate::analysis::calibrate::CalibrateError;
use crate::analysis::calibrate::CorrectionMethod;
use crate::analysis::calibrate::ReportOptions;
use crate::formats::csv_table::fmt_value;
use crate::formats::error::DataError;
use crate::formats::io::write_atomic;
use crate::formats::provenance::Provenance;
use crate::models::aero::AeroError;
use crate::models::aero::AeroModel;
use crate::models::aero::ClosedWingTable;
use crate::models::aero::CorrectionStep;
use crate::models::aero::FlappingTable;
use crate::models::aero::Interpolation;
use crate::models::aero::Policies;
use crate::models::aero::RawAero;
use crate::models::sagittal::BodyParams;
use crate::pipeline::mocap::flight_equilibria_csv;
use crate::pipeline::mocap::free_flight_table_csv;
use crate::pipeline::mocap::process_campaign;
use crate::pipeline::mocap::FreeFlightResult;
use crate::pipeline::mocap::MocapProcessing;
use crate::pipeline::model_file::CorrectionEntry;
use crate::pipeline::model_file::InterpolationSection;
use crate::pipeline::model_file::ModelFile;
use crate::pipeline::model_file::TablesSection;
use crate::pipeline::model_file::CLOSED_WING_COLUMNS;
use crate::pipeline::model_file::FLAPPING_COLUMNS;
use crate::pipeline::wind_tunnel::closed_uncertainty_csv;
use crate::pipeline::wind_tunnel::flapping_uncertainty_csv;
use crate::pipeline::wind_tunnel::ingest_campaign;
use crate::pipeline::wind_tunnel::WindTunnelResult;

/// Errors of a build.
#[derive(Debug, Error)]
pub enum BuildError {
    /// Reading or writing a file failed, or an input is malformed.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The correction cannot be computed from these equilibria.
    #[error("correction `{method}`")]
    Correction {
        /// Method name.
        method: &'static str,
        /// Why.
        source: CalibrateError,
    },
    /// The corrected model is invalid.
    #[error(transparent)]
    Aero(#[from] AeroError),
}

/// Name of the H2Bird's model.
pub const H2BIRD_MODEL_NAME: &str = "H2Bird";

/// Options of a build.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildOptions {
    /// The correction.
    pub method: CorrectionMethod,
    /// Settings of the report's method.
    pub report: ReportOptions,
    /// Mass properties (not in the logs: measured on a scale and from CAD).
    pub body: BodyParams,
    /// Model name.
    pub name: String,
    /// Source description; default: generated from the inputs.
    pub source: Option<String>,
    /// Motion-capture processing settings.
    pub mocap: MocapProcessing,
    /// Interpolation of the model.
    pub interpolation: Interpolation,
    /// Out-of-grid policies of the model.
    pub policies: Policies,
}

impl BuildOptions {
    /// Options for the H2Bird: its body, the report's method settings.
    pub fn h2bird(method: CorrectionMethod) -> Self {
        Self {
            method,
            report: ReportOptions::default(),
            body: BodyParams::h2bird(),
            name: H2BIRD_MODEL_NAME.into(),
            source: None,
            mocap: MocapProcessing::default(),
            interpolation: Interpolation::Linear,
            policies: Policies::default(),
        }
    }
}

/// A finished build, not yet written.
#[derive(Debug, Clone)]
pub struct BuiltModel {
    /// Files to write, `(name, contents)`; the model file first.
    pub files: Vec<(String, String)>,
    /// The ingested tunnel campaign.
    pub wind_tunnel: WindTunnelResult,
    /// The processed free flights.
    pub free_flight: FreeFlightResult,
    /// The correction steps.
    pub steps: Vec<CorrectionStep>,
    /// The effective model.
    pub aero: AeroModel,
    /// The provenance written into the model file.
    pub provenance: Provenance,
}

/// Names of the table files a build writes next to the model file.
pub const BUILD_TABLE_FILES: [&str; 6] = [
    "closed_wing.csv",
    "flapping.csv",
    "free_flight.csv",
    "closed_wing_std.csv",
    "flapping_std.csv",
    "free_flight_flights.csv",
];

/// The closed-wing table in the model format.
pub fn closed_wing_csv(c: &ClosedWingTable) -> String {
    let mut s = String::new();
    s.push_str(&CLOSED_WING_COLUMNS.join(","));
    s.push('\n');
    let nv = c.airspeed_mps.len();
    for (i, v) in c.values.iter().enumerate() {
        s.push_str(&format!(
            "{},{},{},{},{}\n",
            fmt_axis(c.aoa_rad[i / nv].to_degrees()),
            fmt_axis(c.airspeed_mps[i % nv]),
            fmt_value(v[0]),
            fmt_value(v[1]),
            fmt_value(v[2] * 1e3)
        ));
    }
    s
}

/// The flapping table in the model format.
pub fn flapping_csv(f: &FlappingTable) -> String {
    let mut s = String::new();
    s.push_str(&FLAPPING_COLUMNS.join(","));
    s.push('\n');
    for (d, v) in f.duty_pct.iter().zip(&f.values) {
        s.push_str(&format!(
            "{},{},{},{}\n",
            fmt_axis(*d),
            fmt_value(v[0]),
            fmt_value(v[1]),
            fmt_value(v[2] * 1e3)
        ));
    }
    s
}

/// Runs the pipeline; `model_file` is the name the model file will have (the tables are
/// named relative to it).
pub fn build_model(
    wind_tunnel_dir: &Path,
    free_flight_dir: &Path,
    opts: &BuildOptions,
) -> Result<BuiltModel, BuildError> {
    let wt = ingest_campaign(wind_tunnel_dir)?;
    let ff = process_campaign(free_flight_dir, &opts.mocap)?;
    let raw = RawAero {
        closed: wt.closed.clone(),
        flapping: wt.flapping.clone(),
    };
    let points = ff.points();
    let (steps, calibration) = correction_steps(
        opts.method,
        &raw,
        &opts.body,
        opts.interpolation,
        opts.policies,
        &points,
        &opts.report,
    )
    .map_err(|source| BuildError::Correction {
        method: opts.method.as_str(),
        source,
    })?;
    let aero = AeroModel::from_raw(&raw, &steps, &opts.body, opts.interpolation, opts.policies)?;
    if opts.method == CorrectionMethod::Calibrated {
        let v = crate::models::Vehicle {
            body: opts.body,
            aero: aero.clone(),
        };
        crate::analysis::calibrate::check_calibrated(&v, &points).map_err(|source| {
            BuildError::Correction {
                method: opts.method.as_str(),
                source,
            }
        })?;
    }
    let synthetic = wt.campaign.synthetic || ff.campaign.synthetic;
    let label = if synthetic {
        "RECONSTRUCTED data (SYNTHETIC virtual-lab measurements, not real ones): built by `ornithopter model build`; see docs/raw-data.md"
    } else {
        "built by `ornithopter model build` from wind-tunnel and motion-capture logs; see docs/raw-data.md"
    };
    let provenance = Provenance {
        built_by: format!("ornithopter {} model build", env!("CARGO_PKG_VERSION")),
        correction: opts.method.as_str().into(),
        wind_tunnel: wt.campaign.clone(),
        free_flight: ff.campaign.clone(),
        unsettled_flights: ff.unsettled(),
        closed_wing_uncertainty: BUILD_TABLE_FILES[3].into(),
        flapping_uncertainty: BUILD_TABLE_FILES[4].into(),
        free_flight_equilibria: BUILD_TABLE_FILES[5].into(),
        calibration,
    };
    let source = opts.source.clone().unwrap_or_else(|| {
        format!(
            "{}raw logs: wind-tunnel campaign of {} trials (manifest fnv1a64 {}), free-flight campaign of {} flights (manifest fnv1a64 {}); correction `{}`",
            if synthetic { "SYNTHETIC " } else { "" },
            wt.campaign.files,
            wt.campaign.manifest_fnv1a64,
            ff.campaign.files,
            ff.campaign.manifest_fnv1a64,
            opts.method.as_str()
        )
    });
    let file = ModelFile {
        format: "ornithopter-model".into(),
        format_version: 1,
        name: opts.name.clone(),
        reconstructed: synthetic,
        source,
        body: opts.body,
        tables: TablesSection {
            closed_wing: Some(BUILD_TABLE_FILES[0].into()),
            flapping: Some(BUILD_TABLE_FILES[1].into()),
            effective: None,
            free_flight: Some(BUILD_TABLE_FILES[2].into()),
        },
        interpolation: InterpolationSection {
            method: opts.interpolation,
            duty: opts.policies.duty,
            aoa: opts.policies.aoa,
            airspeed: opts.policies.airspeed,
        },
        corrections: steps.iter().map(CorrectionEntry::from_step).collect(),
        provenance: Some(provenance.clone()),
    };
    let toml_text = format!(
        "# {label}. Format: docs/data.md and docs/raw-data.md.\n{}",
        toml::to_string(&file).map_err(|e| DataError::file("model.toml", e.to_string()))?
    );
    let files = vec![
        ("model.toml".to_string(), toml_text),
        (BUILD_TABLE_FILES[0].into(), closed_wing_csv(&wt.closed)),
        (BUILD_TABLE_FILES[1].into(), flapping_csv(&wt.flapping)),
        (
            BUILD_TABLE_FILES[2].into(),
            free_flight_table_csv(&ff.table),
        ),
        (BUILD_TABLE_FILES[3].into(), closed_uncertainty_csv(&wt)),
        (BUILD_TABLE_FILES[4].into(), flapping_uncertainty_csv(&wt)),
        (
            BUILD_TABLE_FILES[5].into(),
            flight_equilibria_csv(&ff.flights),
        ),
    ];
    Ok(BuiltModel {
        files,
        wind_tunnel: wt,
        free_flight: ff,
        steps,
        aero,
        provenance,
    })
}

/// Writes a build: the model file at `model_path`, the tables next to it. Every file is
/// first written into a hidden temporary folder beside them and then renamed into
/// place, so a failure leaves no partial set.
pub fn write_build(model_path: &Path, b: &BuiltModel) -> Result<Vec<PathBuf>, DataError> {
    let (dir, files) = build_files(model_path, b);
    write_file_set(&dir, &files)
}

/// The files of a build as `(folder, [(relative name, contents)])`: the model file named
/// as `model_path`, the tables next to it.
pub fn build_files<'a>(model_path: &Path, b: &'a BuiltModel) -> (PathBuf, Vec<(String, &'a str)>) {
    let dir = model_path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| Path::new("."));
    let model_name = model_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model.toml".into());
    let files: Vec<(String, &str)> = b
        .files
        .iter()
        .map(|(n, t)| {
            let name = if n == "model.toml" {
                model_name.clone()
            } else {
                n.clone()
            };
            (name, t.as_str())
        })
        .collect();
    (dir.to_path_buf(), files)
}

/// Writes `(relative name, contents)` pairs under `dir` through a temporary folder.
pub fn write_file_set(dir: &Path, files: &[(String, &str)]) -> Result<Vec<PathBuf>, DataError> {
    std::fs::create_dir_all(dir).map_err(|e| DataError::io(dir, e))?;
    let tmp = dir.join(format!(".ornithopter-build.{}.tmp", std::process::id()));
    let result = (|| {
        for (name, text) in files {
            let p = tmp.join(name);
            write_atomic(&p, text.as_bytes()).map_err(|e| DataError::io(&p, e))?;
        }
        let mut out = Vec::new();
        for (name, _) in files {
            let to = dir.join(name);
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(|e| DataError::io(parent, e))?;
            }
            std::fs::rename(tmp.join(name), &to).map_err(|e| DataError::io(&to, e))?;
            out.push(to);
        }
        Ok(out)
    })();
    let _ = std::fs::remove_dir_all(&tmp);
    result
}

/// The folder names of the lab's two campaigns.
pub const LAB_CAMPAIGNS: [&str; 2] = ["wind_tunnel", "free_flight"];
