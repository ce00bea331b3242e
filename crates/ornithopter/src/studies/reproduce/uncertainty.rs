//! The data of `reproduce`'s uncertainty bands (behind Figures 3.5 to 3.7) and of the
//! figures of `ornithopter uncertainty`: the steady quantities in file units, each
//! figure's curves (the 5 to 95 % band, the perturbed models' mean, the nominal model,
//! the free flights and their spread), the study's provenance, and the bands' study
//! itself with its summary (docs/uncertainty.md).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::formats::error::DataError;
use crate::models::reference::FreeFlightPoint;
use crate::pipeline::uncertainty_files::side_file_paths;
use crate::pipeline::uncertainty_files::FlightSpread;
use crate::pipeline::uncertainty_files::TableUncertainty;
use crate::pipeline::LoadedModel;
use crate::studies::reproduce::index::model_label;
use crate::studies::reproduce::index::path_label;
use crate::studies::uncertainty::Band;
use crate::studies::uncertainty::DutyUncertainty;
use crate::studies::uncertainty::UncertaintyError;
use crate::studies::uncertainty::UncertaintyOptions;
use crate::studies::uncertainty::UncertaintyResult;
use crate::studies::uncertainty_request::duties_json;
use crate::studies::uncertainty_request::uncertainty_csv;
use crate::studies::uncertainty_request::UncertaintyRequest;
use crate::studies::uncertainty_request::UncertaintyRequestError;
use crate::studies::uncertainty_request::UncertaintyStudy;

/// Degrees per radian, as the figures have always scaled their angles.
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// Which steady-state quantity a figure shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Airspeed, m/s.
    Airspeed,
    /// Angle of attack, degrees.
    Aoa,
    /// Pitch, degrees.
    Pitch,
}

impl Quantity {
    /// File units per SI unit: 1 for m/s, degrees per radian for an angle.
    fn per_si(self) -> f64 {
        match self {
            Quantity::Airspeed => 1.0,
            _ => DEG,
        }
    }

    /// Index into `[airspeed, aoa, pitch]`.
    fn index(self) -> usize {
        match self {
            Quantity::Airspeed => 0,
            Quantity::Aoa => 1,
            Quantity::Pitch => 2,
        }
    }

    /// The study's band of this quantity at one duty, in file units.
    pub fn band(self, d: &DutyUncertainty) -> Band {
        let b = [d.airspeed_mps, d.aoa_rad, d.pitch_rad][self.index()];
        let k = self.per_si();
        Band {
            mean: b.mean * k,
            p05: b.p05 * k,
            p95: b.p95 * k,
            nominal: b.nominal * k,
        }
    }

    /// A free flight's value of this quantity, in file units.
    pub fn free_flight(self, p: &FreeFlightPoint) -> f64 {
        [p.airspeed_mps, p.aoa_rad, p.pitch_rad][self.index()] * self.per_si()
    }

    /// The free flights' spread at one duty as `(duty_pct, mean - std, mean + std)`, in
    /// file units.
    pub fn spread_bar(self, s: &FlightSpread) -> (f64, f64, f64) {
        let (i, k) = (self.index(), self.per_si());
        (
            s.duty_pct,
            (s.mean[i] - s.std[i]) * k,
            (s.mean[i] + s.std[i]) * k,
        )
    }
}

/// One quantity's curves over the study's duties, `(duty_pct, value)` in file units.
#[derive(Debug, Clone, PartialEq)]
pub struct BandCurves {
    /// 5 % quantile.
    pub p05: Vec<(f64, f64)>,
    /// 95 % quantile.
    pub p95: Vec<(f64, f64)>,
    /// Mean of the perturbed models.
    pub mean: Vec<(f64, f64)>,
    /// The nominal model.
    pub nominal: Vec<(f64, f64)>,
}

impl BandCurves {
    /// The curves of `q` in `r`.
    pub fn of(r: &UncertaintyResult, q: Quantity) -> Self {
        let col = |f: fn(&Band) -> f64| {
            (r.duties.iter())
                .map(|d| (d.duty_pct, f(&q.band(d))))
                .collect()
        };
        Self {
            p05: col(|b| b.p05),
            p95: col(|b| b.p95),
            mean: col(|b| b.mean),
            nominal: col(|b| b.nominal),
        }
    }
}

/// The model a study ran on, in its provenance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelProvenance {
    /// The model's name.
    pub name: String,
    /// Its file, as a report names it.
    pub path: String,
    /// It is the reconstructed data set.
    pub reconstructed: bool,
    /// Where its data came from.
    pub source: String,
}

/// The initial condition of every flight, in the provenance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InitialCondition {
    /// Forward speed, m/s.
    pub vx_mps: f64,
    /// Vertical speed, m/s.
    pub vz_mps: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
}

/// How a study was drawn and flown, for its summaries: the model, the std tables, the
/// generator and the flights. Its JSON objects list their keys in alphabetical order
/// when serialised through a `serde_json::Value`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Provenance {
    /// The model.
    pub model: ModelProvenance,
    /// The closed-wing and flapping std tables.
    pub std_tables: [String; 2],
    /// The generator's seed.
    pub seed: u64,
    /// Perturbed models drawn.
    pub samples: u64,
    /// How the cells' errors are related.
    pub method: &'static str,
    /// The sigma of a cell.
    pub spread: &'static str,
    /// The generator and the order of its draws.
    pub generator: &'static str,
    /// How a perturbed model is rebuilt.
    pub rebuild: &'static str,
    /// Duties flown, percent.
    pub duties_pct: Vec<f64>,
    /// Initial state of every flight.
    pub initial_condition: InitialCondition,
    /// Flight time, s.
    pub duration_s: f64,
    /// Recorded step, s.
    pub step_s: f64,
    /// The steady state's window at the end of each flight, s.
    pub steady_window_s: f64,
    /// How the quantiles are taken.
    pub quantiles: &'static str,
    /// Which flights make up a band.
    pub band_population: &'static str,
    /// What the stable probability counts.
    pub stable_probability: &'static str,
    /// Whether each sample draws the free-flight point the equilibrium shift pins, and
    /// with which spread, or pins the nominal point (a zero-width band at its duty).
    pub free_flight_point: String,
    /// The correction constants held at their values in every sample.
    pub held_constants: &'static str,
}

/// What a study does with the free-flight point, in words for its summary.
pub fn point_text(opts: &UncertaintyOptions) -> String {
    match opts.point_sigma {
        Some([v, a, p]) => format!(
            "drawn per sample from a normal around the model's point with sd {v:.4} m/s airspeed, {:.3} deg angle of attack, {:.3} deg pitch (the settled free flights at the shift's duty: pooled spread, over the square root of their number with spread sem); the shift is solved at the drawn point",
            a.to_degrees(),
            p.to_degrees()
        ),
        None => "pinned: no free flights at the equilibrium shift's duty (or no shift), so every sample's shift puts the equilibrium on the nominal point and the band at that duty has no width by construction".into(),
    }
}

impl Provenance {
    /// The provenance of a study with `opts` on `m` and its tables `u`.
    pub fn new(m: &LoadedModel, u: &TableUncertainty, opts: &UncertaintyOptions) -> Self {
        Self {
            model: ModelProvenance {
                name: m.name.clone(),
                path: model_label(m),
                reconstructed: m.reconstructed,
                source: m.source.clone(),
            },
            std_tables: [path_label(&u.closed_path), path_label(&u.flapping_path)],
            seed: opts.seed,
            samples: opts.samples,
            method: opts.method.as_str(),
            spread: opts.spread.as_str(),
            generator: "rand_pcg::Pcg64::seed_from_u64(seed); standard normals by Box-Muller (ornithopter::random::gaussian), drawn in sample order: closed-wing cells then flapping cells, thrust, lift, moment per cell (independent), or 3 closed-wing then 3 flapping draws (correlated); then, when the free-flight point is drawn, its airspeed, angle of attack and pitch",
            rebuild: "AeroModel::from_raw with the model's correction steps, body, interpolation and policies",
            duties_pct: opts.duties_pct.clone(),
            initial_condition: InitialCondition {
                vx_mps: 0.85,
                vz_mps: 0.0,
                pitch_deg: 40.0,
            },
            duration_s: opts.sim.duration_s,
            step_s: opts.sim.integrator.sample_step_s(),
            steady_window_s: opts.steady_window_s,
            quantiles: "5 and 95 % by linear interpolation between order statistics (numpy's default)",
            band_population: "flights that finished, settled (last 3 s: airspeed spread below 0.02 m/s, pitch spread below 0.5 deg) and made no look-up outside the grid; the others are counted (flights_failed, flights_unsettled, flights_out_of_grid) and left out",
            stable_probability: "share of the samples whose trim (analysis::trim::solve_trim) exists and is passively stable",
            free_flight_point: point_text(opts),
            held_constants: "the elevator-like airspeed term (7 N mm at 3 m/s) and any calibrated coefficients: their fit error is not in the files, so it is not drawn",
        }
    }
}

/// Perturbed models `reproduce` draws for the bands of Figures 3.5 to 3.7: 100 samples
/// (707 flights and as many trims; docs/uncertainty.md).
pub const REPRODUCE_SAMPLES: u64 = 100;

/// Seed of `reproduce`'s bands.
pub const REPRODUCE_SEED: u64 = 2013;

/// The table `reproduce` writes the bands into.
pub const BANDS_FILE: &str = "uncertainty_bands.csv";

/// The bands `reproduce` puts behind Figures 3.5 to 3.7.
#[derive(Debug, Clone)]
pub struct UncertaintyBands {
    /// The study's settings.
    pub opts: UncertaintyOptions,
    /// Its result.
    pub result: UncertaintyResult,
    /// The tables' per-cell uncertainty it drew from.
    pub tables: TableUncertainty,
    /// The free flights' table and spread per duty, if the model has a per-flight table.
    pub spread: Option<(PathBuf, Vec<FlightSpread>)>,
}

/// The bands could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum BandsError {
    /// The model's side files cannot be found.
    #[error(transparent)]
    Files(DataError),
    /// The study's request was refused.
    #[error(transparent)]
    Request(UncertaintyRequestError),
    /// The study failed.
    #[error(transparent)]
    Study(UncertaintyError),
}

/// Why `m` gets no bands (`None`: it has std tables to perturb). A model without std
/// tables (hand-written, or an effective table) gets none; std tables that exist but
/// are malformed are an error of the study, as for any input.
pub fn why_no_bands(m: &LoadedModel) -> Result<Option<String>, DataError> {
    let is_csv = m
        .path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if m.raw.is_none() || is_csv {
        return Ok(Some(
            "the model is an effective table, with no raw cells to perturb".to_string(),
        ));
    }
    let present = |p: &Path| crate::formats::io::bundled_file(p).is_some() || p.is_file();
    let (c, f, _) = side_file_paths(&m.path)?;
    Ok([c, f]
        .iter()
        .find(|p| !present(p))
        .map(|p| format!("{} does not exist", p.display())))
}

impl UncertaintyBands {
    /// `reproduce`'s study ([`REPRODUCE_SAMPLES`] at [`REPRODUCE_SEED`]) on `m` at
    /// `duties_pct`, or why the model gets no bands.
    pub fn run(m: &LoadedModel, duties_pct: &[f64]) -> Result<Result<Self, String>, BandsError> {
        if let Some(why) = why_no_bands(m).map_err(BandsError::Files)? {
            return Ok(Err(why));
        }
        let study = UncertaintyRequest {
            samples: REPRODUCE_SAMPLES,
            seed: REPRODUCE_SEED,
            duties_pct: duties_pct.to_vec(),
            ..UncertaintyRequest::default()
        }
        .check(m)
        .map_err(BandsError::Request)?;
        let result = study.run(m, &|_| {}).map_err(BandsError::Study)?;
        Ok(Ok(Self {
            opts: study.opts,
            result,
            tables: study.tables,
            spread: study.free_flight_spread,
        }))
    }

    /// The bands' table, [`BANDS_FILE`].
    pub fn csv(&self) -> String {
        uncertainty_csv(&self.result)
    }

    /// The bands' part of `summary.json`.
    pub fn summary(&self, m: &LoadedModel) -> BandsSummary {
        BandsSummary {
            provenance: Provenance::new(m, &self.tables, &self.opts),
            free_flight_spread: self.spread.as_ref().map(|(p, _)| path_label(p)),
            free_flight_error_bars: "+/- 1 pooled standard deviation of the settled flights' steady parts (law of total variance, flights weighted equally)",
            duties: duties_json(&self.result),
            file: BANDS_FILE,
        }
    }
}

/// The bands' summary: the provenance, the free flights' spread and the per-duty
/// results (file units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandsSummary {
    /// How the study was drawn and flown.
    pub provenance: Provenance,
    /// The free flights' per-flight table, if the model has one.
    pub free_flight_spread: Option<String>,
    /// What the error bars are.
    pub free_flight_error_bars: &'static str,
    /// Per duty, as `uncertainty_request::duties_json` writes it.
    pub duties: serde_json::Value,
    /// The bands' table.
    pub file: &'static str,
}

/// A sample whose perturbed tables the model refused, in a study's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RejectedSample<'a> {
    /// The sample's index.
    pub sample: u64,
    /// Why the model refused it.
    pub reason: &'a str,
}

/// The summary of `ornithopter uncertainty` (its `summary.json`): the command, the
/// provenance, the per-duty results, the rejected samples and the files written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudySummary<'a> {
    /// The command that wrote it.
    pub command: &'static str,
    /// The program's version.
    pub version: &'static str,
    /// How the study was drawn and flown.
    pub provenance: Provenance,
    /// The free flights' per-flight table, if the model has one.
    pub free_flight_spread: Option<String>,
    /// Per duty, as `uncertainty_request::duties_json` writes it.
    pub duties: serde_json::Value,
    /// Samples the model refused.
    pub models_rejected: Vec<RejectedSample<'a>>,
    /// The files written, the summary last.
    pub files: Vec<String>,
}

impl<'a> StudySummary<'a> {
    /// The summary of `study`'s result `r` on `m`, which wrote `files`.
    pub fn new(
        m: &LoadedModel,
        study: &UncertaintyStudy,
        r: &'a UncertaintyResult,
        files: Vec<String>,
    ) -> Self {
        Self {
            command: "ornithopter uncertainty",
            version: env!("CARGO_PKG_VERSION"),
            provenance: Provenance::new(m, &study.tables, &study.opts),
            free_flight_spread: (study.free_flight_spread.as_ref()).map(|(p, _)| path_label(p)),
            duties: duties_json(r),
            models_rejected: (r.rejected.iter())
                .map(|(sample, reason)| RejectedSample {
                    sample: *sample,
                    reason,
                })
                .collect(),
            files,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> LoadedModel {
        crate::pipeline::load_model(Path::new(crate::formats::io::BUNDLED_MODEL)).unwrap()
    }

    fn small_study(m: &LoadedModel) -> (UncertaintyStudy, UncertaintyResult) {
        let study = UncertaintyRequest {
            samples: 3,
            duties_pct: vec![80.0, 90.0],
            ..UncertaintyRequest::default()
        }
        .check(m)
        .unwrap();
        let r = study.run(m, &|_| {}).unwrap();
        (study, r)
    }

    #[test]
    fn curves_are_in_file_units_and_the_band_holds_its_mean() {
        let m = model();
        let (_, r) = small_study(&m);
        let d = &r.duties[0];
        let aoa = Quantity::Aoa.band(d);
        assert_eq!(aoa.nominal, d.aoa_rad.nominal * DEG);
        assert_eq!(Quantity::Airspeed.band(d), d.airspeed_mps);
        for q in [Quantity::Airspeed, Quantity::Aoa, Quantity::Pitch] {
            let c = BandCurves::of(&r, q);
            assert_eq!(c.p05.len(), 2);
            assert_eq!(c.nominal[1].0, 90.0);
            for ((lo, hi), mean) in c.p05.iter().zip(&c.p95).zip(&c.mean) {
                assert!(lo.1 <= mean.1 && mean.1 <= hi.1, "{lo:?} {mean:?} {hi:?}");
            }
        }
        // Steady flight at 80 % is around 1 m/s and tens of degrees of pitch.
        let v = Quantity::Airspeed.band(d).nominal;
        assert!(v > 0.5 && v < 2.0, "{v}");
        let p = FreeFlightPoint {
            duty_pct: 80.0,
            airspeed_mps: 1.2,
            aoa_rad: 0.5,
            pitch_rad: 0.25,
        };
        assert_eq!(Quantity::Aoa.free_flight(&p), 0.5 * DEG);
        let s = FlightSpread {
            duty_pct: 80.0,
            flights: 2,
            mean: [1.0, 0.5, 0.25],
            std: [0.1, 0.01, 0.02],
        };
        assert_eq!(
            Quantity::Airspeed.spread_bar(&s),
            (80.0, 1.0 - 0.1, 1.0 + 0.1)
        );
        assert_eq!(Quantity::Pitch.spread_bar(&s).2, (0.25 + 0.02) * DEG);
    }

    #[test]
    fn the_provenance_names_the_bundled_tables_and_the_flights() {
        let m = model();
        let (study, _) = small_study(&m);
        let p = Provenance::new(&m, &study.tables, &study.opts);
        assert_eq!(p.model.path, "bundled data/h2bird/model.toml");
        assert!(
            p.std_tables[0].starts_with("bundled data/h2bird/"),
            "{:?}",
            p.std_tables
        );
        assert_eq!((p.samples, p.seed), (3, 2013));
        assert_eq!(p.duties_pct, [80.0, 90.0]);
        assert_eq!(p.duration_s, 15.0);
        let j = serde_json::to_value(&p).unwrap();
        assert_eq!(j["initial_condition"]["pitch_deg"], 40.0);
        let (study, r) = small_study(&m);
        let s = StudySummary::new(&m, &study, &r, vec!["summary.json".into()]);
        assert_eq!(s.command, "ornithopter uncertainty");
        assert_eq!(s.duties.as_array().map(Vec::len), Some(2));
        assert!(s.models_rejected.is_empty());
        assert_eq!(s.provenance, p);
    }

    #[test]
    fn the_bundled_model_has_tables_to_perturb_and_an_effective_one_none() {
        let m = model();
        assert_eq!(why_no_bands(&m).unwrap(), None);
        let mut e = m.clone();
        e.raw = None;
        assert!(why_no_bands(&e)
            .unwrap()
            .unwrap()
            .contains("effective table"));
        assert!(UncertaintyBands::run(&e, &[80.0]).unwrap().is_err());
    }
}
