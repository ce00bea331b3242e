//! The virtual lab's logs on disk: its two campaign folders in the pipeline's raw
//! formats (`docs/raw-data.md`), and the bundled H2Bird data set regenerated from them.

use std::path::{Path, PathBuf};

use crate::analysis::calibrate::CorrectionMethod;
use crate::formats::error::DataError;
use crate::lab::virtual_lab::run_lab;
use crate::lab::virtual_lab::LabOutput;
use crate::lab::virtual_lab::VirtualLab;
use crate::pipeline::mocap::flight_csv;
use crate::pipeline::mocap::flights_csv;
use crate::pipeline::model_build::build_model;
use crate::pipeline::model_build::BuildError;
use crate::pipeline::model_build::BuildOptions;
use crate::pipeline::model_build::LAB_CAMPAIGNS;
use crate::pipeline::wind_tunnel::manifest_csv;
use crate::pipeline::wind_tunnel::trial_csv;

/// The lab's logs as `(relative path, contents)`: `wind_tunnel/manifest.csv`,
/// `wind_tunnel/trials/*.csv`, `free_flight/flights.csv`, `free_flight/flights/*.csv`.
pub fn lab_files(out: &LabOutput, seed: u64) -> Vec<(String, String)> {
    lab_files_labelled(
        out,
        &format!(
            "SYNTHETIC virtual-lab log, not a measurement: `ornithopter lab generate` (seed {seed}), true vehicle = reconstructed H2Bird; format: docs/raw-data.md"
        ),
    )
}

/// [`lab_files`] with a given provenance label (it must say SYNTHETIC).
pub fn lab_files_labelled(out: &LabOutput, label: &str) -> Vec<(String, String)> {
    let label = label.to_string();
    let mut files = Vec::with_capacity(out.trials.len() + out.flights.len() + 2);
    let specs: Vec<_> = out.trials.iter().map(|t| t.spec.clone()).collect();
    files.push(("wind_tunnel/manifest.csv".to_string(), manifest_csv(&specs)));
    files.push((
        "wind_tunnel/manifest.csv.json".to_string(),
        crate::formats::io::sidecar_json(&label, true),
    ));
    for t in &out.trials {
        files.push((
            format!("wind_tunnel/{}", t.spec.file),
            trial_csv(&t.samples),
        ));
    }
    let fspecs: Vec<_> = out.flights.iter().map(|f| f.spec.clone()).collect();
    files.push(("free_flight/flights.csv".to_string(), flights_csv(&fspecs)));
    files.push((
        "free_flight/flights.csv.json".to_string(),
        crate::formats::io::sidecar_json(&label, true),
    ));
    for f in &out.flights {
        files.push((format!("free_flight/{}", f.spec.file), flight_csv(&f.log)));
    }
    files
}

/// Writes the lab's two campaign folders under `dir`, each built in a temporary folder
/// and renamed into place (an older campaign folder of the same name is replaced).
pub fn write_lab(dir: &Path, out: &LabOutput, seed: u64) -> Result<Vec<PathBuf>, DataError> {
    write_lab_files(dir, lab_files(out, seed))
}

/// Writes campaign files as made by [`lab_files`] or [`lab_files_labelled`], like
/// [`write_lab`].
pub fn write_lab_files(
    dir: &Path,
    files: Vec<(String, String)>,
) -> Result<Vec<PathBuf>, DataError> {
    std::fs::create_dir_all(dir).map_err(|e| DataError::io(dir, e))?;
    let tmp = dir.join(format!(".ornithopter-lab.{}.tmp", std::process::id()));
    let result = (|| {
        for (name, text) in files {
            let p = tmp.join(&name);
            if let Some(parent) = p.parent() {
                std::fs::create_dir_all(parent).map_err(|e| DataError::io(parent, e))?;
            }
            std::fs::write(&p, text.as_bytes()).map_err(|e| DataError::io(&p, e))?;
        }
        let mut written = Vec::new();
        for c in LAB_CAMPAIGNS {
            let to = dir.join(c);
            let old = dir.join(format!(".{c}.old.{}", std::process::id()));
            if to.exists() {
                std::fs::rename(&to, &old).map_err(|e| DataError::io(&to, e))?;
            }
            std::fs::rename(tmp.join(c), &to).map_err(|e| DataError::io(&to, e))?;
            let _ = std::fs::remove_dir_all(&old);
            written.push(to);
        }
        Ok(written)
    })();
    let _ = std::fs::remove_dir_all(&tmp);
    result
}

/// Source line of the bundled H2Bird model.
pub const H2BIRD_SOURCE: &str = "RECONSTRUCTED, not measured: synthetic virtual-lab logs (`ornithopter lab generate`, seed 2013) of a true vehicle built from the reconstructed H2Bird (flat-plate closed wings, flapping table inverted from the equilibria of Rose & Fearing, UCB/EECS-2013-60, Figures 3.5-3.7, plus a flapping-airflow interaction), processed by `ornithopter model build --correction report`; see docs/raw-data.md";

/// The bundled H2Bird data set, regenerated: the lab's logs written to a scratch
/// folder, then built with the report's correction. Returns the files of `data/h2bird`.
pub fn h2bird_pipeline_bundle(scratch: &Path) -> Result<Vec<(String, String)>, BuildError> {
    let lab = VirtualLab::h2bird();
    let out = run_lab(&lab);
    write_lab(scratch, &out, lab.seed)?;
    let mut opts = BuildOptions::h2bird(CorrectionMethod::Report);
    opts.name = "H2Bird (reconstructed)".into();
    opts.source = Some(H2BIRD_SOURCE.into());
    let b = build_model(
        &scratch.join(LAB_CAMPAIGNS[0]),
        &scratch.join(LAB_CAMPAIGNS[1]),
        &opts,
    )?;
    Ok(b.files)
}
