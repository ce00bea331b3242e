//! The uncertainty study's figures: the 5 to 95 % bands and free-flight error bars
//! `reproduce` puts behind Figures 3.5 to 3.7, and the three figures of `ornithopter
//! uncertainty` (docs/uncertainty.md). The curves, the study and its summary are the
//! library's (`studies::reproduce::uncertainty`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use ornithopter::pipeline::uncertainty_files::FlightSpread;
use ornithopter::pipeline::LoadedModel;
use ornithopter::studies::reproduce::uncertainty::BandCurves;
use ornithopter::studies::reproduce::uncertainty::BandsError;
use ornithopter::studies::reproduce::uncertainty::UncertaintyBands;
use ornithopter::studies::reproduce::uncertainty::BANDS_FILE;
use ornithopter::studies::uncertainty::UncertaintyOptions;
use ornithopter::studies::uncertainty::UncertaintyResult;
use ornithopter::studies::uncertainty_request::UncertaintyRequestError;
use serde_json::json;

pub use ornithopter::studies::reproduce::uncertainty::Quantity;

use crate::plot::looks;
use crate::plot::write_line_plot;
use crate::plot::Line;
use crate::plot::LinePlot;
use crate::plot::Look;
use crate::plot::Marker;
use crate::plot::Series;
use crate::plot::RECONSTRUCTED_NOTE;

/// The y-axis label of a quantity's figure.
fn y_label(q: Quantity) -> &'static str {
    match q {
        Quantity::Airspeed => "Velocity [m/s]",
        Quantity::Aoa => "Angle of attack [deg]",
        Quantity::Pitch => "Pitch [deg]",
    }
}

/// The study's 5 to 95 % band of `q` (file units) as a shaded area in the colour of the
/// simulation it surrounds, labelled with its sample count and method.
fn band_series(c: &BandCurves, opts: &UncertaintyOptions, sim: Look) -> Series {
    Series::area(
        format!(
            "5-95 % band, {} perturbed models ({}, {}; free-flight point {})",
            opts.samples,
            opts.method.as_str(),
            opts.spread.as_str(),
            if opts.point_sigma.is_some() {
                "drawn"
            } else {
                "pinned"
            }
        ),
        &c.p05,
        &c.p95,
        Look {
            line: Line::None,
            marker: Marker::None,
            ..sim
        },
    )
}

/// Error bars of +/- one pooled standard deviation of the free flights (file units).
fn free_flight_bars(spread: &[FlightSpread], q: Quantity) -> Series {
    let bars: Vec<(f64, f64, f64)> = spread.iter().map(|s| q.spread_bar(s)).collect();
    Series::error_bars(
        "",
        &bars,
        Look {
            width: 1,
            ..looks::FREE_FLIGHT
        },
    )
}

/// Legend label and look of the nominal model's simulation, by the kind of its
/// corrections (the study's own labels: "Nominal model", not `reproduce`'s
/// "Simulation").
fn simulation_look(m: &LoadedModel) -> (&'static str, Look) {
    use ornithopter::models::aero::Correction;
    let has = |f: fn(&Correction) -> bool| m.corrections.iter().any(|c| f(&c.correction));
    if has(|c| matches!(c, Correction::AirflowInteraction { .. })) {
        ("Nominal model (calibrated)", looks::CALIBRATED)
    } else if m.corrections.is_empty() {
        ("Nominal model (uncorrected)", looks::UNCORRECTED)
    } else {
        ("Nominal model (report-corrected)", looks::REPORT_CORRECTED)
    }
}

/// The study's three figures (angle of attack, velocity, pitch) written into `dir`:
/// the band, the perturbed models' mean, the nominal model and the free flights with
/// their spread. Returns the files' names.
pub fn write_figures(
    m: &LoadedModel,
    r: &UncertaintyResult,
    opts: &UncertaintyOptions,
    spread: Option<&(PathBuf, Vec<FlightSpread>)>,
    staging: &Path,
) -> Result<Vec<String>> {
    let (sim_label, sim_look) = simulation_look(m);
    let ff = m.free_flight.clone().unwrap_or_default();
    let mut figures = Vec::new();
    for (q, stem, title) in [
        (
            Quantity::Aoa,
            "uncertainty_aoa",
            "Steady angle of attack with the tables' uncertainty",
        ),
        (
            Quantity::Airspeed,
            "uncertainty_airspeed",
            "Steady velocity with the tables' uncertainty",
        ),
        (
            Quantity::Pitch,
            "uncertainty_pitch",
            "Steady pitch with the tables' uncertainty",
        ),
    ] {
        let c = BandCurves::of(r, q);
        let mut series = vec![band_series(&c, opts, sim_look)];
        series.push(Series::with_look(
            "Mean of the perturbed models",
            c.mean,
            Look {
                line: Line::Dotted,
                marker: Marker::None,
                ..sim_look
            },
        ));
        series.push(Series::with_look(sim_label, c.nominal, sim_look));
        if !ff.is_empty() {
            if let Some((_, s)) = spread {
                series.push(free_flight_bars(s, q));
            }
            series.push(Series::with_look(
                if spread.is_some() {
                    "Free flight (Vicon), +/- 1 std of the flights"
                } else {
                    "Free flight (Vicon)"
                },
                ff.iter().map(|p| (p.duty_pct, q.free_flight(p))).collect(),
                looks::FREE_FLIGHT,
            ));
        }
        let plot = LinePlot {
            title: format!("{title} ({} samples, seed {})", opts.samples, opts.seed),
            x_label: "Duty cycle [%]".into(),
            y_label: y_label(q).into(),
            series,
            note: m.reconstructed.then(|| RECONSTRUCTED_NOTE.to_string()),
            ..LinePlot::default()
        };
        for p in write_line_plot(&plot, &staging.join(stem)).with_context(|| stem.to_string())? {
            figures.push(
                p.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            );
        }
    }
    Ok(figures)
}

/// A study's refusal, its fields spelt by `flag`; the tables' error says the study
/// cannot run on this model.
pub fn study_error(e: UncertaintyRequestError, flag: &dyn Fn(&str) -> String) -> anyhow::Error {
    match e {
        UncertaintyRequestError::Field(e) => crate::checks::request_error(&e, flag),
        UncertaintyRequestError::Tables(e) => {
            anyhow::Error::new(e).context("cannot run an uncertainty study on this model")
        }
        UncertaintyRequestError::FreeFlights(e) => e.into(),
        UncertaintyRequestError::Study(e) => e.into(),
    }
}

/// What `reproduce` adds to Figures 3.5 to 3.7.
pub struct ReproduceBands {
    /// The study's settings.
    pub opts: UncertaintyOptions,
    /// Its result.
    pub result: UncertaintyResult,
    /// The free flights' spread per duty, if the model has a per-flight table.
    pub spread: Option<Vec<FlightSpread>>,
    /// For `summary.json`.
    pub json: serde_json::Value,
}

/// The bands of `reproduce`, at `duties_pct`, written as `uncertainty_bands.csv` into
/// `out`; `None` (with a note on standard error) for a model without std tables.
pub fn reproduce_bands(
    m: &LoadedModel,
    duties_pct: &[f64],
    out: &Path,
) -> Result<Option<(ReproduceBands, String)>> {
    let bands = match UncertaintyBands::run(m, duties_pct) {
        Ok(Ok(b)) => b,
        Ok(Err(why)) => {
            eprintln!("note: Figures 3.5 to 3.7 get no uncertainty bands: {why}");
            return Ok(None);
        }
        Err(BandsError::Request(e)) => return Err(study_error(e, &|f| f.to_string())),
        Err(e) => return Err(e.into()),
    };
    crate::output::write(&out.join(BANDS_FILE), bands.csv().as_bytes())?;
    let json = json!(bands.summary(m));
    Ok(Some((
        ReproduceBands {
            opts: bands.opts,
            result: bands.result,
            spread: bands.spread.map(|(_, s)| s),
            json,
        },
        BANDS_FILE.to_string(),
    )))
}

impl ReproduceBands {
    /// The band and the free-flight error bars of `q`, to put behind a figure's curves.
    pub fn series(&self, q: Quantity, sim: Look) -> Vec<Series> {
        let mut s = vec![band_series(
            &BandCurves::of(&self.result, q),
            &self.opts,
            sim,
        )];
        if let Some(sp) = &self.spread {
            s.push(free_flight_bars(sp, q));
        }
        s
    }
}
