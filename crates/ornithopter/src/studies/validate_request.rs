//! What a user asks of `validate`: the free-flight reference to validate a model
//! against (the model's own table, a table file or a campaign folder) and how a free
//! flight's steady segment is found ([`SteadySettings`], shared with `model build`).
//! [`ValidateRequest::run`] refuses a model without raw tables and a setting that does
//! nothing or is out of range, naming the field, the value and the limit, before any
//! flight is read or flown.

use std::path::Path;
use std::path::PathBuf;

use thiserror::Error;

use crate::analysis::calibrate::CalibrateError;
use crate::analysis::calibrate::ReportOptions;
use crate::formats::error::DataError;
use crate::models::reference::FreeFlightPoint;
use crate::pipeline::mocap::process_campaign;
use crate::pipeline::mocap::MocapProcessing;
use crate::pipeline::model_file::read_free_flight;
use crate::pipeline::LoadedModel;
use crate::request::RequestError;
use crate::studies::validate::validate;
use crate::studies::validate::ModelValidation;

/// The steady-segment settings a user gives; the rest are the library's
/// ([`MocapProcessing::default`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SteadySettings {
    /// Width of the moving means of speed and pitch, s.
    pub moving_mean_s: Option<f64>,
    /// Half-width of the band the moving-mean speed stays in, m/s.
    pub steady_speed_tol_mps: Option<f64>,
    /// Half-width of the band the moving-mean pitch stays in, degrees.
    pub steady_angle_tol_deg: Option<f64>,
    /// Shortest steady segment for a flight to count as settled, s.
    pub min_steady_s: Option<f64>,
}

impl SteadySettings {
    /// The library's processing with the settings given, unchecked.
    pub fn processing(&self) -> MocapProcessing {
        let d = MocapProcessing::default();
        MocapProcessing {
            moving_mean_s: self.moving_mean_s.unwrap_or(d.moving_mean_s),
            speed_tolerance_mps: self.steady_speed_tol_mps.unwrap_or(d.speed_tolerance_mps),
            pitch_tolerance_rad: self
                .steady_angle_tol_deg
                .map_or(d.pitch_tolerance_rad, f64::to_radians),
            min_steady_s: self.min_steady_s.unwrap_or(d.min_steady_s),
            ..d
        }
    }

    /// The field of the first setting given, if any.
    pub fn given(&self) -> Option<&'static str> {
        [
            (self.moving_mean_s, "moving_mean_s"),
            (self.steady_speed_tol_mps, "steady_speed_tol_mps"),
            (self.steady_angle_tol_deg, "steady_angle_tol_deg"),
            (self.min_steady_s, "min_steady_s"),
        ]
        .into_iter()
        .find_map(|(v, n)| v.is_some().then_some(n))
    }
}

/// Where the free-flight reference comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum FreeFlightSource {
    /// The table the model names.
    Model,
    /// A free-flight table file (duty_pct,airspeed_mps,aoa_deg,pitch_deg).
    Table(PathBuf),
    /// A campaign folder (with flights.csv), processed with the steady settings.
    Campaign(PathBuf),
}

impl FreeFlightSource {
    /// `path` as given: a file is a table, anything else a campaign folder.
    pub fn of(path: Option<&Path>) -> Self {
        match path {
            None => FreeFlightSource::Model,
            Some(p) if p.is_file() => FreeFlightSource::Table(p.to_path_buf()),
            Some(p) => FreeFlightSource::Campaign(p.to_path_buf()),
        }
    }
}

/// Why a validation cannot run.
#[derive(Debug, Error)]
pub enum ValidateError {
    /// A setting is refused.
    #[error(transparent)]
    Request(#[from] RequestError),
    /// The model is an effective table.
    #[error("validate needs a model built from the raw tables (closed_wing + flapping), not an effective table")]
    NotRaw,
    /// No reference given and the model names none.
    #[error("the model names no free-flight table; pass --free-flight")]
    NoReference,
    /// The free-flight table cannot be read.
    #[error(transparent)]
    Table(Box<DataError>),
    /// The campaign cannot be processed.
    #[error("cannot process the free-flight campaign {}", path.display())]
    Campaign {
        /// The campaign folder.
        path: PathBuf,
        /// Why.
        source: Box<DataError>,
    },
    /// The validation itself failed.
    #[error(transparent)]
    Validate(#[from] CalibrateError),
}

/// A validation as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidateRequest {
    /// The free-flight reference.
    pub free_flight: FreeFlightSource,
    /// How a campaign's steady segments are found.
    pub steady: SteadySettings,
}

impl ValidateRequest {
    /// Refuses steady settings without a campaign to apply them to, and settings out of
    /// range; else the processing a campaign is read with.
    pub fn check(&self) -> Result<MocapProcessing, RequestError> {
        if !matches!(self.free_flight, FreeFlightSource::Campaign(_)) {
            if let Some(field) = self.steady.given() {
                return Err(RequestError::new(
                    field,
                    "applies to a free-flight campaign folder (`free_flight` DIR), not to a free-flight table",
                ));
            }
        }
        let p = self.steady.processing();
        // The processing's check starts its message with the setting's flag; it becomes
        // the field.
        p.check().map_err(|m| {
            let (field, rest) = m.split_once(' ').unwrap_or((&m, ""));
            RequestError::new(field.trim_start_matches("--").replace('-', "_"), rest)
        })?;
        Ok(p)
    }

    /// The free-flight reference of model `m`.
    fn reference(&self, m: &LoadedModel) -> Result<Vec<FreeFlightPoint>, ValidateError> {
        match &self.free_flight {
            FreeFlightSource::Model => m.free_flight.clone().ok_or(ValidateError::NoReference),
            FreeFlightSource::Table(p) => {
                read_free_flight(p).map_err(|e| ValidateError::Table(Box::new(e)))
            }
            FreeFlightSource::Campaign(p) => process_campaign(p, &self.steady.processing())
                .map(|r| r.points())
                .map_err(|source| ValidateError::Campaign {
                    path: p.clone(),
                    source: Box::new(source),
                }),
        }
    }

    /// Validates every model of `m`'s raw tables (uncorrected, report-corrected,
    /// calibrated) against the reference.
    pub fn run(&self, m: &LoadedModel) -> Result<Vec<ModelValidation>, ValidateError> {
        let raw = m.raw.as_ref().ok_or(ValidateError::NotRaw)?;
        self.check()?;
        let ff = self.reference(m)?;
        Ok(validate(
            raw,
            &m.body,
            m.interpolation,
            m.policies,
            &ff,
            &ReportOptions::default(),
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn campaign(steady: SteadySettings) -> ValidateRequest {
        ValidateRequest {
            free_flight: FreeFlightSource::Campaign("flights".into()),
            steady,
        }
    }

    #[test]
    fn the_library_defaults_pass_and_given_settings_replace_them() {
        let p = campaign(SteadySettings::default()).check().unwrap();
        assert_eq!(p, MocapProcessing::default());
        let s = SteadySettings {
            steady_angle_tol_deg: Some(3.0),
            ..SteadySettings::default()
        };
        let p = campaign(s).check().unwrap();
        assert!((p.pitch_tolerance_rad - 3f64.to_radians()).abs() < 1e-15);
        assert_eq!(s.given(), Some("steady_angle_tol_deg"));
    }

    #[test]
    fn a_setting_out_of_range_names_its_field_value_and_limits() {
        let s = SteadySettings {
            moving_mean_s: Some(-1.0),
            ..SteadySettings::default()
        };
        let e = campaign(s).check().unwrap_err();
        assert_eq!(e.field, "moving_mean_s");
        assert_eq!(e.message, "must be from 0.01 to 60 s, got -1");
    }

    #[test]
    fn a_setting_without_a_campaign_is_refused_by_name() {
        let r = ValidateRequest {
            free_flight: FreeFlightSource::Model,
            steady: SteadySettings {
                min_steady_s: Some(3.0),
                ..SteadySettings::default()
            },
        };
        let e = r.check().unwrap_err();
        assert_eq!(e.field, "min_steady_s");
        assert!(e.message.contains("`free_flight` DIR"));
        assert_eq!(
            e.render_message(&|f| format!("--{}", f.replace('_', "-"))),
            "applies to a free-flight campaign folder (--free-flight DIR), not to a free-flight table"
        );
    }
}
