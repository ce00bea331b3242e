//! The model file (`model.toml`) and its tables, the long-form effective table, and the
//! free-flight reference table. Formats are documented in `docs/data.md`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::formats::csv_table::fmt_axis;

use crate::formats::csv_table::fmt_value;

use crate::formats::csv_table::grid_from_long_form;

use crate::formats::csv_table::read_numeric_csv;

use crate::formats::csv_table::require_increasing;
use crate::formats::error::DataError;
use crate::models::aero::AeroModel;
use crate::models::aero::Axis;
use crate::models::aero::ClosedWingTable;
use crate::models::aero::Correction;
use crate::models::aero::CorrectionStep;
use crate::models::aero::FlappingTable;
use crate::models::aero::Interpolation;
use crate::models::aero::OutOfGrid;
use crate::models::aero::Policies;
use crate::models::aero::RawAero;
use crate::models::aero::Table3;
use crate::models::reference::FreeFlightPoint;
use crate::models::sagittal::BodyParams;

/// Header of the closed-wing table.
pub const CLOSED_WING_COLUMNS: [&str; 5] = [
    "aoa_deg",
    "airspeed_mps",
    "thrust_n",
    "lift_n",
    "moment_nmm",
];
/// Header of the flapping table.
pub const FLAPPING_COLUMNS: [&str; 4] = ["duty_pct", "thrust_n", "lift_n", "moment_nmm"];
/// Header of the long-form effective table (`model export`).
pub const EFFECTIVE_COLUMNS: [&str; 6] = [
    "duty_pct",
    "aoa_deg",
    "airspeed_mps",
    "thrust_n",
    "lift_n",
    "moment_nmm",
];
/// Header of the free-flight reference table.
pub const FREE_FLIGHT_COLUMNS: [&str; 4] = ["duty_pct", "airspeed_mps", "aoa_deg", "pitch_deg"];

/// `model.toml` as written on disk (degrees and N mm, as in the files).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Always `"ornithopter-model"`.
    pub format: String,
    /// Format version; this is version 1.
    pub format_version: u32,
    /// Human-readable name.
    pub name: String,
    /// True for reconstructed (not measured) data.
    #[serde(default)]
    pub reconstructed: bool,
    /// Where the data come from.
    #[serde(default)]
    pub source: String,
    /// Mass properties.
    pub body: BodyParams,
    /// Table files, relative to the model file.
    pub tables: TablesSection,
    /// Interpolation and out-of-grid policies.
    #[serde(default)]
    pub interpolation: InterpolationSection,
    /// Correction steps, applied in order.
    #[serde(default)]
    pub corrections: Vec<CorrectionEntry>,
    /// Where the model came from (written by `model build`; optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<crate::formats::provenance::Provenance>,
}

/// The `[tables]` section: either the raw pair or one effective table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TablesSection {
    /// Closed-wing table (`aoa_deg,airspeed_mps,thrust_n,lift_n,moment_nmm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_wing: Option<String>,
    /// Flapping table (`duty_pct,thrust_n,lift_n,moment_nmm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flapping: Option<String>,
    /// A long-form effective table instead of the raw pair.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effective: Option<String>,
    /// Free-flight reference table (`duty_pct,airspeed_mps,aoa_deg,pitch_deg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_flight: Option<String>,
}

/// The `[interpolation]` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct InterpolationSection {
    /// `linear` (default) or `cubic`.
    #[serde(default)]
    pub method: Interpolation,
    /// Duty-cycle axis policy: `clamp` (default), `extrapolate` or `error`.
    #[serde(default)]
    pub duty: OutOfGrid,
    /// Angle-of-attack axis policy.
    #[serde(default)]
    pub aoa: OutOfGrid,
    /// Airspeed axis policy.
    #[serde(default)]
    pub airspeed: OutOfGrid,
}

/// One `[[corrections]]` entry. (Unknown keys are caught by the flattened kind, which
/// denies them; serde cannot deny them on a struct with a flattened field.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionEntry {
    /// Name shown in reports.
    pub name: String,
    /// Off: skipped but recorded.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// The correction and its parameters.
    #[serde(flatten)]
    pub kind: CorrectionKind,
}

fn yes() -> bool {
    true
}

/// The kinds of correction, with file units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CorrectionKind {
    /// See [`Correction::EquilibriumShift`].
    EquilibriumShift {
        /// Percent.
        duty_pct: f64,
        /// m/s.
        airspeed_mps: f64,
        /// Degrees.
        aoa_deg: f64,
        /// Degrees.
        pitch_deg: f64,
    },
    /// See [`Correction::PitchMomentAirspeedTerm`].
    PitchMomentAirspeedTerm {
        /// N mm.
        moment_nmm_at_reference: f64,
        /// m/s.
        reference_airspeed_mps: f64,
    },
    /// See [`Correction::AirflowInteraction`].
    AirflowInteraction {
        /// Percent.
        duty_center_pct: f64,
        /// Percent.
        duty_half_range_pct: f64,
        /// Thrust coefficients for the powers 0 to 3 of the scaled duty, N/(m/s).
        thrust_n_per_mps: [f64; 4],
        /// Lift coefficients, N/(m/s).
        lift_n_per_mps: [f64; 4],
        /// Pitch-moment coefficients, N mm/(m/s).
        moment_nmm_per_mps: [f64; 4],
    },
}

impl CorrectionEntry {
    /// To the library's SI form.
    pub fn to_step(&self) -> CorrectionStep {
        let correction = match self.kind {
            CorrectionKind::EquilibriumShift {
                duty_pct,
                airspeed_mps,
                aoa_deg,
                pitch_deg,
            } => Correction::EquilibriumShift {
                duty_pct,
                airspeed_mps,
                aoa_rad: aoa_deg.to_radians(),
                pitch_rad: pitch_deg.to_radians(),
            },
            CorrectionKind::PitchMomentAirspeedTerm {
                moment_nmm_at_reference,
                reference_airspeed_mps,
            } => Correction::PitchMomentAirspeedTerm {
                moment_nm_at_reference: moment_nmm_at_reference * 1e-3,
                reference_airspeed_mps,
            },
            CorrectionKind::AirflowInteraction {
                duty_center_pct,
                duty_half_range_pct,
                thrust_n_per_mps,
                lift_n_per_mps,
                moment_nmm_per_mps,
            } => Correction::AirflowInteraction {
                duty_center_pct,
                duty_half_range_pct,
                coefficients: [
                    thrust_n_per_mps,
                    lift_n_per_mps,
                    moment_nmm_per_mps.map(|c| c * 1e-3),
                ],
            },
        };
        CorrectionStep {
            name: self.name.clone(),
            enabled: self.enabled,
            correction,
        }
    }

    /// From the library's SI form.
    pub fn from_step(s: &CorrectionStep) -> Self {
        let kind = match s.correction {
            Correction::EquilibriumShift {
                duty_pct,
                airspeed_mps,
                aoa_rad,
                pitch_rad,
            } => CorrectionKind::EquilibriumShift {
                duty_pct,
                airspeed_mps,
                aoa_deg: (aoa_rad.to_degrees() * 1e9).round() / 1e9,
                pitch_deg: (pitch_rad.to_degrees() * 1e9).round() / 1e9,
            },
            Correction::PitchMomentAirspeedTerm {
                moment_nm_at_reference,
                reference_airspeed_mps,
            } => CorrectionKind::PitchMomentAirspeedTerm {
                moment_nmm_at_reference: (moment_nm_at_reference * 1e12).round() / 1e9,
                reference_airspeed_mps,
            },
            Correction::AirflowInteraction {
                duty_center_pct,
                duty_half_range_pct,
                coefficients,
            } => CorrectionKind::AirflowInteraction {
                duty_center_pct,
                duty_half_range_pct,
                thrust_n_per_mps: coefficients[0],
                lift_n_per_mps: coefficients[1],
                moment_nmm_per_mps: coefficients[2].map(|c| c * 1e3),
            },
        };
        Self {
            name: s.name.clone(),
            enabled: s.enabled,
            kind,
        }
    }
}

/// A model loaded from disk, with everything needed to rebuild its stages.
#[derive(Debug, Clone)]
pub struct LoadedModel {
    /// The file it came from.
    pub path: PathBuf,
    /// Name.
    pub name: String,
    /// True for reconstructed data.
    pub reconstructed: bool,
    /// Source description.
    pub source: String,
    /// Mass properties.
    pub body: BodyParams,
    /// The raw tables, if the model was built from them.
    pub raw: Option<RawAero>,
    /// Interpolation method.
    pub interpolation: Interpolation,
    /// Out-of-grid policies.
    pub policies: Policies,
    /// Correction steps.
    pub corrections: Vec<CorrectionStep>,
    /// The effective model.
    pub aero: AeroModel,
    /// The free-flight reference, if the model names one.
    pub free_flight: Option<Vec<FreeFlightPoint>>,
}

impl LoadedModel {
    /// The sagittal vehicle of this model: its body with its effective tables.
    pub fn vehicle(&self) -> crate::models::Vehicle {
        crate::models::Vehicle {
            body: self.body,
            aero: self.aero.clone(),
        }
    }

    /// The model with only the correction steps for which `keep(index)` is true
    /// enabled (for the report's stage-by-stage Figures 2.14 to 2.16). `None` for a model
    /// loaded from an effective table.
    pub fn stage(
        &self,
        keep: impl Fn(usize) -> bool,
    ) -> Option<Result<AeroModel, crate::models::aero::AeroError>> {
        let raw = self.raw.as_ref()?;
        let steps: Vec<CorrectionStep> = self
            .corrections
            .iter()
            .enumerate()
            .map(|(i, s)| CorrectionStep {
                enabled: s.enabled && keep(i),
                ..s.clone()
            })
            .collect();
        Some(AeroModel::from_raw(
            raw,
            &steps,
            &self.body,
            self.interpolation,
            self.policies,
        ))
    }
}

/// Loads a model: a `model.toml`, or a long-form effective CSV (as written by
/// `model export`), which gets the H2Bird body parameters and clamp policies.
pub fn load_model(path: &Path) -> Result<LoadedModel, DataError> {
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv {
        let aero = read_effective_csv(path, Interpolation::Linear, Policies::default())?;
        return Ok(LoadedModel {
            path: path.into(),
            name: path.display().to_string(),
            reconstructed: false,
            source: "long-form effective table; body parameters are the H2Bird defaults".into(),
            body: BodyParams::h2bird(),
            raw: None,
            interpolation: Interpolation::Linear,
            policies: Policies::default(),
            corrections: Vec::new(),
            aero,
            free_flight: None,
        });
    }
    let text = crate::formats::io::read_text_limited(path, crate::formats::io::MAX_SETTINGS_BYTES)
        .map_err(|e| DataError::io(path, e))?;
    let file: ModelFile =
        toml::from_str(&text).map_err(|e| DataError::file(path, toml_message(&e, &text)))?;
    if file.format != "ornithopter-model" || file.format_version != 1 {
        return Err(DataError::file(
            path,
            format!(
                "expected format = \"ornithopter-model\" and format_version = 1, found {:?} version {}",
                file.format, file.format_version
            ),
        ));
    }
    file.body
        .validate()
        .map_err(|m| DataError::file(path, format!("[body]: {m}")))?;
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    let policies = Policies {
        duty: file.interpolation.duty,
        aoa: file.interpolation.aoa,
        airspeed: file.interpolation.airspeed,
    };
    let corrections: Vec<CorrectionStep> = file
        .corrections
        .iter()
        .map(CorrectionEntry::to_step)
        .collect();
    let free_flight = match &file.tables.free_flight {
        Some(f) => Some(read_free_flight(&base.join(f))?),
        None => None,
    };
    let (raw, aero) = match (
        &file.tables.closed_wing,
        &file.tables.flapping,
        &file.tables.effective,
    ) {
        (Some(c), Some(f), None) => {
            let raw = RawAero {
                closed: read_closed_wing(&base.join(c))?,
                flapping: read_flapping(&base.join(f))?,
            };
            let aero = AeroModel::from_raw(
                &raw,
                &corrections,
                &file.body,
                file.interpolation.method,
                policies,
            )
            .map_err(|e| DataError::file(path, e.to_string()))?;
            (Some(raw), aero)
        }
        (None, None, Some(e)) => {
            if !corrections.is_empty() {
                return Err(DataError::file(
                    path,
                    "[tables] effective: an effective table already has its corrections applied; remove the [[corrections]] entries",
                ));
            }
            (
                None,
                read_effective_csv(&base.join(e), file.interpolation.method, policies)?,
            )
        }
        _ => {
            return Err(DataError::file(
                path,
                "[tables]: expected either both `closed_wing` and `flapping`, or `effective` alone",
            ))
        }
    };
    Ok(LoadedModel {
        path: path.into(),
        name: file.name,
        reconstructed: file.reconstructed,
        source: file.source,
        body: file.body,
        raw,
        interpolation: file.interpolation.method,
        policies,
        corrections,
        aero,
        free_flight,
    })
}

fn toml_message(e: &toml::de::Error, text: &str) -> String {
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: {}", e.message())
        }
        None => e.message().to_string(),
    }
}

/// Physical bounds of a table's grid and reference columns, by column name: an angle of
/// attack or pitch within a half turn either way, a duty within 0 to 100 %, an airspeed
/// from 0 up to [`crate::limits::MAX_TABLE_AIRSPEED_MPS`]. A table beyond them (a unit
/// mistake, an axis times 100) is refused at the first offending row.
fn physical_bounds(column: &str) -> Option<(f64, f64, &'static str)> {
    use crate::limits::{MAX_AOA_DEG, MAX_TABLE_AIRSPEED_MPS};
    match column {
        "aoa_deg" | "pitch_deg" => Some((-MAX_AOA_DEG, MAX_AOA_DEG, "degrees")),
        "duty_pct" => Some((0.0, 100.0, "%")),
        "airspeed_mps" => Some((0.0, MAX_TABLE_AIRSPEED_MPS, "m/s")),
        _ => None,
    }
}

/// Refuses a row whose grid or reference column lies outside its physical bounds
/// ([`physical_bounds`]), naming the file, line, column, value and limit.
fn check_physical(
    path: &Path,
    t: &crate::formats::csv_table::NumericTable,
) -> Result<(), DataError> {
    for (k, name) in t.columns.iter().enumerate() {
        let Some((lo, hi, unit)) = physical_bounds(name) else {
            continue;
        };
        for (line, r) in &t.rows {
            let v = r[k];
            if !(v >= lo && v <= hi) {
                return Err(DataError::Field {
                    path: path.into(),
                    line: *line,
                    column: name.clone(),
                    message: format!(
                        "{} (field {}) is outside {lo} to {hi} {unit}, the physical range of `{name}`; is the column in the right unit?",
                        crate::limits::fmt_value(v),
                        k + 1
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Reads a closed-wing table.
pub fn read_closed_wing(path: &Path) -> Result<ClosedWingTable, DataError> {
    let t = read_numeric_csv(path, &CLOSED_WING_COLUMNS)?;
    check_physical(path, &t)?;
    let (axes, vals) = grid_from_long_form(path, &t, 2)?;
    Ok(ClosedWingTable {
        aoa_rad: axes[0].iter().map(|d| d.to_radians()).collect(),
        airspeed_mps: axes[1].clone(),
        values: vals.iter().map(|v| [v[0], v[1], v[2] * 1e-3]).collect(),
    })
}

/// Reads a flapping table.
pub fn read_flapping(path: &Path) -> Result<FlappingTable, DataError> {
    let t = read_numeric_csv(path, &FLAPPING_COLUMNS)?;
    check_physical(path, &t)?;
    let (axes, vals) = grid_from_long_form(path, &t, 1)?;
    Ok(FlappingTable {
        duty_pct: axes[0].clone(),
        values: vals.iter().map(|v| [v[0], v[1], v[2] * 1e-3]).collect(),
    })
}

/// Reads a long-form effective table.
pub fn read_effective_csv(
    path: &Path,
    method: Interpolation,
    p: Policies,
) -> Result<AeroModel, DataError> {
    let t = read_numeric_csv(path, &EFFECTIVE_COLUMNS)?;
    check_physical(path, &t)?;
    let (axes, vals) = grid_from_long_form(path, &t, 3)?;
    let grid_err = |e: crate::models::aero::GridError| DataError::file(path, e.to_string());
    let table = Table3::new(
        [
            Axis::new("duty_pct", axes[0].clone(), p.duty).map_err(grid_err)?,
            Axis::new(
                "aoa_rad",
                axes[1].iter().map(|d| d.to_radians()).collect(),
                p.aoa,
            )
            .map_err(grid_err)?,
            Axis::new("airspeed_mps", axes[2].clone(), p.airspeed).map_err(grid_err)?,
        ],
        vals.iter().map(|v| [v[0], v[1], v[2] * 1e-3]).collect(),
        method,
    )
    .map_err(grid_err)?;
    if let Some(e) = crate::models::aero::model::implausible(&table) {
        return Err(DataError::file(path, format!("implausible model: {e}")));
    }
    Ok(AeroModel::from_effective(table))
}

/// Reads a free-flight reference table.
pub fn read_free_flight(path: &Path) -> Result<Vec<FreeFlightPoint>, DataError> {
    let t = read_numeric_csv(path, &FREE_FLIGHT_COLUMNS)?;
    check_physical(path, &t)?;
    require_increasing(path, &t, 0)?;
    let mut out = Vec::with_capacity(t.rows.len());
    for (_, r) in &t.rows {
        out.push(FreeFlightPoint {
            duty_pct: r[0],
            airspeed_mps: r[1],
            aoa_rad: r[2].to_radians(),
            pitch_rad: r[3].to_radians(),
        });
    }
    Ok(out)
}

/// A fingerprint of what a simulation flies with a model: FNV-1a 64 (hex) of the body
/// parameters serialised as JSON, the interpolation and out-of-grid policies, and the
/// effective table as `model export` writes it. Shard sidecars record it so that a merge
/// can tell the model it is given from the one the shards flew.
pub fn model_fingerprint(body: &BodyParams, aero: &AeroModel) -> String {
    let settings = serde_json::json!({
        "body": body,
        "interpolation": aero.table().interpolation(),
        "policies": aero.policies(),
    });
    let text = format!("{settings}\n{}", effective_csv(aero));
    format!(
        "{:016x}",
        crate::formats::provenance::fnv1a64(text.as_bytes())
    )
}

/// The effective model on its grid in long form
/// (`duty_pct,aoa_deg,airspeed_mps,thrust_n,lift_n,moment_nmm`).
pub fn effective_csv(model: &AeroModel) -> String {
    let mut s = String::new();
    s.push_str(&EFFECTIVE_COLUMNS.join(","));
    s.push('\n');
    for (x, v) in model.nodes() {
        s.push_str(&format!(
            "{},{},{},{},{},{}\n",
            fmt_axis(x[0]),
            fmt_axis(x[1].to_degrees()),
            fmt_axis(x[2]),
            fmt_value(v[0]),
            fmt_value(v[1]),
            fmt_value(v[2] * 1e3)
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::io::BUNDLED_MODEL;

    #[test]
    fn val_model_fingerprint_tells_models_apart_and_repeats() {
        let m = load_model(Path::new(BUNDLED_MODEL)).unwrap();
        let f = model_fingerprint(&m.body, &m.aero);
        assert_eq!(f.len(), 16);
        assert_eq!(f, model_fingerprint(&m.body, &m.aero));
        let again = load_model(Path::new(BUNDLED_MODEL)).unwrap();
        assert_eq!(f, model_fingerprint(&again.body, &again.aero));
        let mut heavier = m.body;
        heavier.mass_kg *= 1.0 + 1e-12;
        assert_ne!(f, model_fingerprint(&heavier, &m.aero));
        let truth = load_model(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird-truth/model.toml"),
        )
        .unwrap();
        assert_ne!(f, model_fingerprint(&m.body, &truth.aero));
    }
}
