//! The bundled H2Bird data set's files (`data/h2bird`), written from the reconstruction.

use std::path::{Path, PathBuf};

use crate::formats::csv_table::fmt_axis;
use crate::formats::csv_table::fmt_value;
use crate::formats::error::DataError;
use crate::lab::reconstruct::report_corrections;
use crate::lab::reconstruct::H2BirdReconstruction;
use crate::pipeline::model_file::CorrectionEntry;
use crate::pipeline::model_file::InterpolationSection;
use crate::pipeline::model_file::ModelFile;
use crate::pipeline::model_file::TablesSection;
use crate::pipeline::model_file::CLOSED_WING_COLUMNS;
use crate::pipeline::model_file::FLAPPING_COLUMNS;
use crate::pipeline::model_file::FREE_FLIGHT_COLUMNS;

/// The files of the bundled H2Bird data set, as `(file name, contents)`.
pub fn h2bird_bundle(r: &H2BirdReconstruction) -> Vec<(&'static str, String)> {
    let raw = r.raw();
    // No comment lines: the model file says the set is reconstructed (docs/files.md).
    let mut closed = format!("{}\n", CLOSED_WING_COLUMNS.join(","));
    let nv = raw.closed.airspeed_mps.len();
    for (i, v) in raw.closed.values.iter().enumerate() {
        closed.push_str(&format!(
            "{},{},{},{},{}\n",
            fmt_axis(raw.closed.aoa_rad[i / nv].to_degrees()),
            fmt_axis(raw.closed.airspeed_mps[i % nv]),
            fmt_value(v[0]),
            fmt_value(v[1]),
            fmt_value(v[2] * 1e3)
        ));
    }
    let mut flap = format!("{}\n", FLAPPING_COLUMNS.join(","));
    for (d, v) in raw.flapping.duty_pct.iter().zip(&raw.flapping.values) {
        flap.push_str(&format!(
            "{},{},{},{}\n",
            fmt_axis(*d),
            fmt_value(v[0]),
            fmt_value(v[1]),
            fmt_value(v[2] * 1e3)
        ));
    }
    let mut ff = format!("{}\n", FREE_FLIGHT_COLUMNS.join(","));
    for p in r.free_flight() {
        ff.push_str(&format!(
            "{},{},{},{}\n",
            fmt_axis(p.duty_pct),
            fmt_axis(p.airspeed_mps),
            fmt_axis(p.aoa_rad.to_degrees()),
            fmt_axis(p.pitch_rad.to_degrees())
        ));
    }
    let file = ModelFile {
        format: "ornithopter-model".into(),
        format_version: 1,
        name: "H2Bird (reconstructed)".into(),
        reconstructed: true,
        source: "RECONSTRUCTED, not measured: closed-wing flat-plate model and flapping table inverted from the \
                 equilibria of Rose & Fearing, UCB/EECS-2013-60, Figures 3.5-3.7; see docs/data.md"
            .into(),
        body: r.body,
        tables: TablesSection {
            closed_wing: Some("closed_wing.csv".into()),
            flapping: Some("flapping.csv".into()),
            effective: None,
            free_flight: Some("free_flight.csv".into()),
        },
        interpolation: InterpolationSection::default(),
        corrections: report_corrections().iter().map(CorrectionEntry::from_step).collect(),
        provenance: None,
    };
    let toml_text = format!(
        "# RECONSTRUCTED H2Bird model (not the report's measurements). Format: docs/data.md.\n{}",
        toml::to_string(&file).expect("model file serialises")
    );
    vec![
        ("model.toml", toml_text),
        ("closed_wing.csv", closed),
        ("flapping.csv", flap),
        ("free_flight.csv", ff),
    ]
}

/// Writes the bundled data set into `dir`, each file atomically.
pub fn write_h2bird_bundle(
    dir: &Path,
    r: &H2BirdReconstruction,
) -> Result<Vec<PathBuf>, DataError> {
    let mut out = Vec::new();
    for (name, text) in h2bird_bundle(r) {
        let p = dir.join(name);
        crate::formats::io::write_atomic(&p, text.as_bytes()).map_err(|e| DataError::io(&p, e))?;
        out.push(p);
    }
    Ok(out)
}
