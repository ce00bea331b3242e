//! An uncertainty study as a user asks for it (`ornithopter uncertainty`, and the bands
//! `reproduce` adds to Figures 3.5 to 3.7): the samples, the seed, how the cells' errors
//! are related, which sigma a cell has and the worker threads.
//! [`UncertaintyRequest::check`] checks every value against the limits and the model
//! and loads the tables' uncertainty; [`UncertaintyStudy::run`] runs it on its threads.
//! The study's tables (`uncertainty.csv`, `flights.csv`) and its per-duty JSON are
//! written here, so every front end writes the same bytes.

use std::path::PathBuf;

use serde_json::json;

use crate::formats::error::DataError;
use crate::limits::human_count;
use crate::limits::{MAX_UNCERTAINTY_SAMPLES, MAX_UNCERTAINTY_STEPS};
use crate::models::Vehicle;
use crate::pipeline::uncertainty_files::{
    free_flight_spread, load_table_uncertainty, FlightSpread, TableUncertainty,
};
use crate::pipeline::LoadedModel;
use crate::sim::request3d::RequestError;
use crate::studies::sweep::SteadyState;
use crate::studies::uncertainty::{
    run_uncertainty, Band, Method, Spread, UncertaintyError, UncertaintyOptions, UncertaintyResult,
};

/// A study as asked for; the flights are the report's ([`UncertaintyOptions`]'
/// defaults) at `duties_pct`.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyRequest {
    /// Perturbed models, 1 to `limits::MAX_UNCERTAINTY_SAMPLES`.
    pub samples: u64,
    /// Seed of the generator every perturbation is drawn from.
    pub seed: u64,
    /// Independent cells or correlated surfaces.
    pub method: Method,
    /// The sigma of a cell.
    pub spread: Spread,
    /// Duties flown, percent. Default the report's seven.
    pub duties_pct: Vec<f64>,
    /// Worker threads, 1 to [`MAX_THREADS`] (the results do not depend on it). Default:
    /// every core.
    pub threads: Option<usize>,
}

impl Default for UncertaintyRequest {
    fn default() -> Self {
        let o = UncertaintyOptions::default();
        Self {
            samples: o.samples,
            seed: o.seed,
            method: o.method,
            spread: o.spread,
            duties_pct: o.duties_pct,
            threads: None,
        }
    }
}

/// A study request refused before any work.
#[derive(Debug, thiserror::Error)]
pub enum UncertaintyRequestError {
    /// A field's value.
    #[error(transparent)]
    Field(#[from] RequestError),
    /// The model has no usable std tables (the file named).
    #[error(transparent)]
    Tables(DataError),
    /// The free flights' table exists but cannot be read.
    #[error(transparent)]
    FreeFlights(DataError),
    /// A setting the study refuses.
    #[error(transparent)]
    Study(UncertaintyError),
}

/// A checked study, ready to run.
#[derive(Debug, Clone)]
pub struct UncertaintyStudy {
    /// The study's settings.
    pub opts: UncertaintyOptions,
    /// The tables' per-cell uncertainty.
    pub tables: TableUncertainty,
    /// The free flights' table and spread per duty, if the model has one.
    pub free_flight_spread: Option<(PathBuf, Vec<FlightSpread>)>,
    /// Worker threads.
    pub threads: usize,
}

impl UncertaintyRequest {
    /// The study's settings.
    pub fn options(&self) -> UncertaintyOptions {
        UncertaintyOptions {
            samples: self.samples,
            seed: self.seed,
            method: self.method,
            spread: self.spread,
            duties_pct: self.duties_pct.clone(),
            ..UncertaintyOptions::default()
        }
    }

    /// Checks the threads and the samples against the limits and the study against
    /// `m`, and loads the tables' uncertainty and the free flights' spread.
    pub fn check(&self, m: &LoadedModel) -> Result<UncertaintyStudy, UncertaintyRequestError> {
        let threads = crate::request::threads("threads", self.threads)?;
        let mut opts = self.options();
        let samples = self.samples;
        if samples == 0 || samples > MAX_UNCERTAINTY_SAMPLES {
            return Err(RequestError::new(
                "samples",
                format!("must be 1 to {MAX_UNCERTAINTY_SAMPLES} (docs/limits.md), got {samples}"),
            )
            .into());
        }
        let steps = opts.total_steps();
        if steps > MAX_UNCERTAINTY_STEPS as f64 {
            return Err(RequestError::new(
                "samples",
                format!(
                    "{samples} (plus the nominal model) x {} duties is {} integration steps, above the limit of {} (docs/limits.md)",
                    opts.duties_pct.len(),
                    human_count(steps),
                    human_count(MAX_UNCERTAINTY_STEPS as f64)
                ),
            )
            .into());
        }
        let tables = load_table_uncertainty(m).map_err(UncertaintyRequestError::Tables)?;
        let nominal = Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        };
        opts.check(&nominal).map_err(|e| match e {
            UncertaintyError::Budget { field, message } => RequestError::new(field, message).into(),
            e => UncertaintyRequestError::Study(e),
        })?;
        let free_flight_spread =
            free_flight_spread(m).map_err(UncertaintyRequestError::FreeFlights)?;
        opts.point_sigma = free_flight_spread
            .as_ref()
            .and_then(|(_, spread)| point_sigma(m, spread, self.spread));
        Ok(UncertaintyStudy {
            opts,
            tables,
            free_flight_spread,
            threads,
        })
    }
}

/// The standard deviation of the free-flight point `m`'s equilibrium shift pins, from the
/// settled free flights at the shift's duty: their pooled spread over the square root of
/// their number ([`Spread::Sem`], the uncertainty of their mean) or the spread itself
/// ([`Spread::Std`]). `None` when the model has no enabled shift or no flight at its duty.
pub fn point_sigma(m: &LoadedModel, spread: &[FlightSpread], kind: Spread) -> Option<[f64; 3]> {
    let duty = m.corrections.iter().find_map(|c| match c.correction {
        crate::models::aero::Correction::EquilibriumShift { duty_pct, .. } if c.enabled => {
            Some(duty_pct)
        }
        _ => None,
    })?;
    let f = spread
        .iter()
        .find(|f| (f.duty_pct - duty).abs() < 1e-9 && f.flights > 0)?;
    let scale = match kind {
        Spread::Sem => 1.0 / (f.flights as f64).sqrt(),
        Spread::Std => 1.0,
    };
    Some(f.std.map(|s| s * scale))
}

impl UncertaintyStudy {
    /// Runs the study on `m` on its worker threads; `progress` receives the finished
    /// flights (of `(samples + 1) x duties`).
    pub fn run(
        &self,
        m: &LoadedModel,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<UncertaintyResult, UncertaintyError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads)
            .build()
            .map_err(|e| UncertaintyError::InvalidSetting(format!("worker threads: {e}")))?;
        pool.install(|| run_uncertainty(m, &self.tables, &self.opts, progress))
    }

    /// Flights the study flies: `(samples + 1) x duties`.
    pub fn flights(&self) -> u64 {
        (self.opts.samples + 1) * self.opts.duties_pct.len() as u64
    }
}

/// A number as the study's tables write it: to 1e-9, empty when not finite.
fn fmt(v: f64) -> String {
    if v.is_finite() {
        format!("{}", (v * 1e9).round() / 1e9)
    } else {
        String::new()
    }
}

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// Columns of `uncertainty.csv`: one row per duty, units in every name.
pub const UNCERTAINTY_COLUMNS: [&str; 23] = [
    "duty_pct",
    "airspeed_mean_mps",
    "airspeed_p05_mps",
    "airspeed_p95_mps",
    "airspeed_nominal_mps",
    "aoa_mean_deg",
    "aoa_p05_deg",
    "aoa_p95_deg",
    "aoa_nominal_deg",
    "pitch_mean_deg",
    "pitch_p05_deg",
    "pitch_p95_deg",
    "pitch_nominal_deg",
    "stable_probability",
    "nominal_stable",
    "samples",
    "flights_in_band",
    "flights_finished",
    "flights_failed",
    "flights_unsettled",
    "flights_out_of_grid",
    "models_rejected",
    "trims_found",
];

/// `uncertainty.csv`: one row per duty in [`UNCERTAINTY_COLUMNS`].
pub fn uncertainty_csv(r: &UncertaintyResult) -> String {
    let mut s = UNCERTAINTY_COLUMNS.join(",");
    s.push('\n');
    for d in &r.duties {
        let mut cols = vec![fmt(d.duty_pct)];
        for (b, k) in [(d.airspeed_mps, 1.0), (d.aoa_rad, DEG), (d.pitch_rad, DEG)] {
            cols.extend([b.mean, b.p05, b.p95, b.nominal].map(|v| fmt(v * k)));
        }
        cols.push(fmt(d.stable_probability));
        cols.push(d.nominal_stable.map_or(String::new(), |b| b.to_string()));
        for n in [
            d.samples,
            d.in_band,
            d.finished,
            d.failed,
            d.unsettled,
            d.out_of_grid,
            d.models_rejected,
            d.trims_found,
        ] {
            cols.push(n.to_string());
        }
        s.push_str(&cols.join(","));
        s.push('\n');
    }
    s
}

/// Columns of `flights.csv`: every perturbed flight, sample-major.
pub const FLIGHTS_COLUMNS: [&str; 10] = [
    "sample",
    "duty_pct",
    "status",
    "airspeed_mps",
    "aoa_deg",
    "pitch_deg",
    "settled",
    "out_of_grid_lookups",
    "trim_passively_stable",
    "failure",
];

/// `flights.csv`: one row a perturbed flight in [`FLIGHTS_COLUMNS`].
pub fn flights_csv(r: &UncertaintyResult) -> String {
    let mut s = FLIGHTS_COLUMNS.join(",");
    s.push('\n');
    for f in &r.flights {
        let (status, st, oog) = match &f.end {
            None => ("model_rejected", None, 0),
            Some(e) => match e.steady {
                Some(st) => ("finished", Some(st), e.out_of_grid_lookups),
                None => ("failed", None, e.out_of_grid_lookups),
            },
        };
        let v = |g: fn(&SteadyState) -> f64| st.as_ref().map_or(String::new(), |s| fmt(g(s)));
        let why = f
            .end
            .as_ref()
            .and_then(|e| e.failure.as_ref())
            .map_or(String::new(), |w| format!("\"{}\"", w.replace('"', "'")));
        s.push_str(&format!(
            "{},{},{status},{},{},{},{},{oog},{},{why}\n",
            f.sample,
            fmt(f.duty_pct),
            v(|s| s.airspeed_mps),
            v(|s| s.aoa_rad.to_degrees()),
            v(|s| s.pitch_rad.to_degrees()),
            st.map_or(String::new(), |s| s.settled.to_string()),
            f.trim_stable.map_or(String::new(), |b| b.to_string()),
        ));
    }
    s
}

/// The per-duty results as JSON (file units).
pub fn duties_json(r: &UncertaintyResult) -> serde_json::Value {
    let b = |b: Band, k: f64| json!({ "mean": b.mean * k, "p05": b.p05 * k, "p95": b.p95 * k, "nominal": b.nominal * k });
    json!(r
        .duties
        .iter()
        .map(|d| json!({
            "duty_pct": d.duty_pct,
            "airspeed_mps": b(d.airspeed_mps, 1.0),
            "aoa_deg": b(d.aoa_rad, DEG),
            "pitch_deg": b(d.pitch_rad, DEG),
            "stable_probability": d.stable_probability,
            "nominal_stable": d.nominal_stable,
            "samples": d.samples,
            "flights_in_band": d.in_band,
            "flights_finished": d.finished,
            "flights_failed": d.failed,
            "flights_unsettled": d.unsettled,
            "flights_out_of_grid": d.out_of_grid,
            "models_rejected": d.models_rejected,
            "trims_found": d.trims_found,
        }))
        .collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::{default_threads, MAX_THREADS};
    use crate::pipeline::load_model;

    #[test]
    fn the_bundled_model_draws_its_free_flight_point_from_the_85_pct_flights() {
        let m = load_model(std::path::Path::new(crate::formats::io::BUNDLED_MODEL)).unwrap();
        let study = UncertaintyRequest::default().check(&m).unwrap();
        let (_, spread) = study.free_flight_spread.as_ref().unwrap();
        let f = spread.iter().find(|f| f.duty_pct == 85.0).unwrap();
        let want = f.std.map(|s| s / (f.flights as f64).sqrt());
        assert_eq!(study.opts.point_sigma, Some(want));
        assert!(want.iter().all(|s| *s > 0.0));
        let std = UncertaintyRequest {
            spread: Spread::Std,
            ..UncertaintyRequest::default()
        };
        assert_eq!(std.check(&m).unwrap().opts.point_sigma, Some(f.std));
    }

    fn refused(r: &UncertaintyRequest) -> RequestError {
        let m = load_model(std::path::Path::new(crate::formats::io::BUNDLED_MODEL)).unwrap();
        match r.check(&m).unwrap_err() {
            UncertaintyRequestError::Field(e) => e,
            e => panic!("expected a field's error, got {e}"),
        }
    }

    #[test]
    fn regress_refused_samples_name_the_field_and_limit() {
        let e = refused(&UncertaintyRequest {
            samples: 0,
            ..UncertaintyRequest::default()
        });
        assert_eq!(e.field, "samples");
        assert_eq!(e.message, "must be 1 to 10000 (docs/limits.md), got 0");
        let e = refused(&UncertaintyRequest {
            samples: MAX_UNCERTAINTY_SAMPLES + 1,
            ..UncertaintyRequest::default()
        });
        assert_eq!(e.field, "samples");
        assert!(e.message.starts_with("must be 1 to"), "{}", e.message);
    }

    #[test]
    fn refused_threads_name_the_field_and_limit() {
        let e = refused(&UncertaintyRequest {
            threads: Some(0),
            ..UncertaintyRequest::default()
        });
        assert_eq!(e.field, "threads");
        assert_eq!(e.message, "must be at least 1, got 0");
        let e = refused(&UncertaintyRequest {
            threads: Some(MAX_THREADS + 1),
            samples: 0,
            ..UncertaintyRequest::default()
        });
        // The threads are checked first, before the samples.
        assert_eq!(e.field, "threads");
        assert_eq!(
            e.message,
            "257 is above the limit of 256 threads (docs/limits.md)"
        );
    }

    #[test]
    fn val_a_checked_study_has_the_bundled_tables_and_its_flights() {
        let m = load_model(std::path::Path::new(crate::formats::io::BUNDLED_MODEL)).unwrap();
        let s = UncertaintyRequest {
            samples: 3,
            ..UncertaintyRequest::default()
        }
        .check(&m)
        .unwrap();
        assert_eq!(s.flights(), 4 * 7);
        assert_eq!(s.threads, default_threads());
        assert_eq!(s.opts.samples, 3);
        assert!(s.free_flight_spread.is_some());
        assert_eq!(
            UNCERTAINTY_COLUMNS.len(),
            uncertainty_csv(&UncertaintyResult {
                duties: vec![],
                flights: vec![],
                nominal: vec![],
                rejected: vec![],
            })
            .trim_end()
            .split(',')
            .count()
        );
    }
}
