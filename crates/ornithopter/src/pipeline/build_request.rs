//! What a user asks of `model build`: the correction, the body the logs do not hold, the
//! report method's shift point and the steady-segment settings. [`BuildRequest::check`]
//! refuses a value before any file is read, naming the field, the value and the limit,
//! and yields the [`BuildOptions`] the build runs with.

use crate::analysis::calibrate::CorrectionMethod;
use crate::analysis::calibrate::ReportOptions;
use crate::models::sagittal::BodyParams;
use crate::pipeline::mocap::MocapProcessing;
use crate::pipeline::model_build::BuildOptions;
use crate::pipeline::model_build::H2BIRD_MODEL_NAME;
use crate::request::{unused, within, RequestError};

/// The fields of [`BodyParams`] a refusal of the body names.
pub const BODY_FIELDS: [&str; 4] = ["mass_kg", "iyy_kgm2", "gravity_mps2", "pitch_damping_per_s"];

/// A model build as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildRequest {
    /// How the tunnel tables are corrected with the free-flight equilibria.
    pub method: CorrectionMethod,
    /// Model name.
    pub name: String,
    /// Mass properties and damping (not in the logs).
    pub body: BodyParams,
    /// Report method: duty of the free-flight point of the equilibrium shift, percent
    /// (`None`: the duty nearest the middle of the flights' range).
    pub shift_duty_pct: Option<f64>,
    /// Report method: shift to the measured point exactly instead of rounding it as the
    /// report quotes it.
    pub exact_shift_point: bool,
    /// How a free flight's steady segment is found.
    pub mocap: MocapProcessing,
}

impl BuildRequest {
    /// The H2Bird's body and name, the library's steady-segment settings.
    pub fn h2bird(method: CorrectionMethod) -> Self {
        Self {
            method,
            name: H2BIRD_MODEL_NAME.into(),
            body: BodyParams::h2bird(),
            shift_duty_pct: None,
            exact_shift_point: false,
            mocap: MocapProcessing::default(),
        }
    }

    /// Refuses a body parameter out of range, a shift duty outside 0 to 100 %, a
    /// steady-segment setting out of range, and the shift settings with another method
    /// than the report's (they would do nothing); else the build's options.
    pub fn check(&self) -> Result<BuildOptions, RequestError> {
        // The body's and the processing's own checks start their messages with the
        // setting's name; it becomes the field.
        let named = |m: &str| {
            let (field, rest) = m.split_once(' ').unwrap_or((m, ""));
            RequestError::new(field.trim_start_matches("--").replace('-', "_"), rest)
        };
        self.body.validate().map_err(named)?;
        if let Some(d) = self.shift_duty_pct {
            within("shift_duty_pct", d, 0.0, 100.0, "%")?;
        }
        self.mocap.check().map_err(|m| named(&m))?;
        if self.method != CorrectionMethod::Report {
            let needs = "correction report";
            unused("shift_duty_pct", self.shift_duty_pct.is_some(), needs)?;
            unused("exact_shift_point", self.exact_shift_point, needs)?;
        }
        let mut opts = BuildOptions::h2bird(self.method);
        opts.body = self.body;
        opts.name = self.name.clone();
        opts.mocap = self.mocap;
        opts.report = ReportOptions {
            shift_duty_pct: self.shift_duty_pct,
            round_like_the_report: !self.exact_shift_point,
            ..ReportOptions::default()
        };
        Ok(opts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_h2bird_build_passes_with_its_defaults() {
        let o = BuildRequest::h2bird(CorrectionMethod::Report)
            .check()
            .unwrap();
        assert_eq!(o.name, "H2Bird");
        assert_eq!(o.body, BodyParams::h2bird());
        assert!(o.report.round_like_the_report);
        assert_eq!(o.report.shift_duty_pct, None);
    }

    #[test]
    fn refusals_name_the_field_the_value_and_the_limit() {
        let mut r = BuildRequest::h2bird(CorrectionMethod::Report);
        r.body.mass_kg = f64::NAN;
        let e = r.check().unwrap_err();
        assert_eq!(e.field, "mass_kg");
        assert_eq!(e.message, "must be a positive number");
        assert!(BODY_FIELDS.contains(&e.field.as_str()));

        let mut r = BuildRequest::h2bird(CorrectionMethod::Report);
        r.shift_duty_pct = Some(120.0);
        let e = r.check().unwrap_err();
        assert_eq!(e.field, "shift_duty_pct");
        assert_eq!(e.message, "must be between 0 and 100 %, got 120");

        let mut r = BuildRequest::h2bird(CorrectionMethod::Report);
        r.mocap.moving_mean_s = 0.0;
        let e = r.check().unwrap_err();
        assert_eq!(e.field, "moving_mean_s");
        assert!(e.message.contains("0.01 to 60 s, got 0"), "{}", e.message);

        let mut r = BuildRequest::h2bird(CorrectionMethod::Calibrated);
        r.exact_shift_point = true;
        let e = r.check().unwrap_err();
        assert_eq!(e.field, "exact_shift_point");
        assert_eq!(
            e.message,
            "does nothing without `correction report`; remove it"
        );
        r.exact_shift_point = false;
        r.shift_duty_pct = Some(50.0);
        assert_eq!(r.check().unwrap_err().field, "shift_duty_pct");
    }
}
