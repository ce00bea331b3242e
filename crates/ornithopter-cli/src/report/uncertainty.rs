//! The uncertainty study's figures and summaries: the 5 to 95 % bands and free-flight
//! error bars `reproduce` puts behind Figures 3.5 to 3.7, the three figures of
//! `ornithopter uncertainty`, and the provenance both record (docs/uncertainty.md).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use ornithopter::pipeline::uncertainty_files::side_file_paths;
use ornithopter::pipeline::uncertainty_files::FlightSpread;
use ornithopter::pipeline::uncertainty_files::TableUncertainty;
use ornithopter::pipeline::LoadedModel;
use ornithopter::studies::uncertainty::Band;
use ornithopter::studies::uncertainty::UncertaintyOptions;
use ornithopter::studies::uncertainty::UncertaintyResult;
use ornithopter::studies::uncertainty_request::{duties_json, uncertainty_csv};
use ornithopter::studies::uncertainty_request::{UncertaintyRequest, UncertaintyRequestError};
use serde_json::json;

use crate::plot::looks;
use crate::plot::write_line_plot;
use crate::plot::Line;
use crate::plot::LinePlot;
use crate::plot::Look;
use crate::plot::Marker;
use crate::plot::Series;
use crate::plot::RECONSTRUCTED_NOTE;

/// Which steady-state quantity a figure shows.
#[derive(Debug, Clone, Copy)]
pub enum Quantity {
    /// Airspeed, m/s.
    Airspeed,
    /// Angle of attack, degrees.
    Aoa,
    /// Pitch, degrees.
    Pitch,
}

impl Quantity {
    fn band(self, d: &ornithopter::studies::uncertainty::DutyUncertainty) -> (Band, f64) {
        match self {
            Quantity::Airspeed => (d.airspeed_mps, 1.0),
            Quantity::Aoa => (d.aoa_rad, 180.0 / std::f64::consts::PI),
            Quantity::Pitch => (d.pitch_rad, 180.0 / std::f64::consts::PI),
        }
    }

    fn index(self) -> usize {
        match self {
            Quantity::Airspeed => 0,
            Quantity::Aoa => 1,
            Quantity::Pitch => 2,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Quantity::Airspeed => "Velocity [m/s]",
            Quantity::Aoa => "Angle of attack [deg]",
            Quantity::Pitch => "Pitch [deg]",
        }
    }
}

/// The look of a band in the colour of the simulation it surrounds.
pub fn band_look(sim: Look) -> Look {
    Look {
        line: Line::None,
        marker: Marker::None,
        ..sim
    }
}

/// The study's 5 to 95 % band of `q` (file units) as a shaded area, labelled with its
/// sample count and method.
pub fn band_series(
    r: &UncertaintyResult,
    opts: &UncertaintyOptions,
    q: Quantity,
    sim: Look,
) -> Series {
    type Curve = Vec<(f64, f64)>;
    let (lo, hi): (Curve, Curve) = r
        .duties
        .iter()
        .map(|d| {
            let (b, k) = q.band(d);
            ((d.duty_pct, b.p05 * k), (d.duty_pct, b.p95 * k))
        })
        .unzip();
    Series::area(
        format!(
            "5-95 % band, {} perturbed models ({}, {})",
            opts.samples,
            opts.method.as_str(),
            opts.spread.as_str()
        ),
        &lo,
        &hi,
        band_look(sim),
    )
}

/// Error bars of +/- one pooled standard deviation of the free flights (file units).
pub fn free_flight_bars(spread: &[FlightSpread], q: Quantity) -> Series {
    let k = match q {
        Quantity::Airspeed => 1.0,
        _ => 180.0 / std::f64::consts::PI,
    };
    let i = q.index();
    let bars: Vec<(f64, f64, f64)> = spread
        .iter()
        .map(|s| {
            (
                s.duty_pct,
                (s.mean[i] - s.std[i]) * k,
                (s.mean[i] + s.std[i]) * k,
            )
        })
        .collect();
    Series::error_bars(
        "",
        &bars,
        Look {
            width: 1,
            ..looks::FREE_FLIGHT
        },
    )
}

/// A file as the summaries name it: `bundled data/h2bird/...` for a compiled-in one.
pub fn path_label(p: &Path) -> String {
    let s = p.to_string_lossy();
    match s.strip_prefix(ornithopter::formats::io::BUNDLED_PREFIX) {
        Some(rest) => format!("bundled {rest}"),
        None => s.into_owned(),
    }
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

/// Provenance of a study, for summaries.
pub fn provenance_json(
    m: &LoadedModel,
    u: &TableUncertainty,
    opts: &UncertaintyOptions,
) -> serde_json::Value {
    json!({
        "model": {
            "name": m.name,
            "path": crate::report::model_label(m),
            "reconstructed": m.reconstructed,
            "source": m.source,
        },
        "std_tables": [path_label(&u.closed_path), path_label(&u.flapping_path)],
        "seed": opts.seed,
        "samples": opts.samples,
        "method": opts.method.as_str(),
        "spread": opts.spread.as_str(),
        "generator": "rand_pcg::Pcg64::seed_from_u64(seed); standard normals by Box-Muller (ornithopter::random::gaussian), drawn in sample order: closed-wing cells then flapping cells, thrust, lift, moment per cell (independent), or 3 closed-wing then 3 flapping draws (correlated)",
        "rebuild": "AeroModel::from_raw with the model's correction steps, body, interpolation and policies",
        "duties_pct": opts.duties_pct,
        "initial_condition": { "vx_mps": 0.85, "vz_mps": 0.0, "pitch_deg": 40.0 },
        "duration_s": opts.sim.duration_s,
        "step_s": opts.sim.integrator.sample_step_s(),
        "steady_window_s": opts.steady_window_s,
        "quantiles": "5 and 95 % by linear interpolation between order statistics (numpy's default)",
        "band_population": "flights that finished, settled (last 3 s: airspeed spread below 0.02 m/s, pitch spread below 0.5 deg) and made no look-up outside the grid; the others are counted (flights_failed, flights_unsettled, flights_out_of_grid) and left out",
        "stable_probability": "share of the samples whose trim (analysis::trim::solve_trim) exists and is passively stable",
    })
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
        let (k, i) = match q {
            Quantity::Airspeed => (1.0, 0),
            Quantity::Aoa => (180.0 / std::f64::consts::PI, 1),
            Quantity::Pitch => (180.0 / std::f64::consts::PI, 2),
        };
        let mut series = vec![band_series(r, opts, q, sim_look)];
        let col = |f: fn(&Band) -> f64| {
            r.duties
                .iter()
                .map(|d| (d.duty_pct, f(&q.band(d).0) * q.band(d).1))
                .collect::<Vec<_>>()
        };
        series.push(Series::with_look(
            "Mean of the perturbed models",
            col(|b| b.mean),
            Look {
                line: Line::Dotted,
                marker: Marker::None,
                ..sim_look
            },
        ));
        series.push(Series::with_look(sim_label, col(|b| b.nominal), sim_look));
        if !ff.is_empty() {
            if let Some((_, s)) = spread {
                series.push(free_flight_bars(s, q));
            }
            let pts = ff
                .iter()
                .map(|p| (p.duty_pct, [p.airspeed_mps, p.aoa_rad, p.pitch_rad][i] * k))
                .collect();
            series.push(Series::with_look(
                if spread.is_some() {
                    "Free flight (Vicon), +/- 1 std of the flights"
                } else {
                    "Free flight (Vicon)"
                },
                pts,
                looks::FREE_FLIGHT,
            ));
        }
        let plot = LinePlot {
            title: format!("{title} ({} samples, seed {})", opts.samples, opts.seed),
            x_label: "Duty cycle [%]".into(),
            y_label: q.label().into(),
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

/// Perturbed models `reproduce` draws for the bands of Figures 3.5 to 3.7: 100 samples
/// (707 flights and as many trims; docs/uncertainty.md).
pub const REPRODUCE_SAMPLES: u64 = 100;

/// Seed of `reproduce`'s bands.
pub const REPRODUCE_SEED: u64 = 2013;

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
    // A model without std tables (hand-written, or an effective table) gets no bands;
    // std tables that exist but are malformed are an error, as for any input.
    let is_csv = m
        .path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let present = |p: &Path| ornithopter::formats::io::bundled_file(p).is_some() || p.is_file();
    let missing = if m.raw.is_none() || is_csv {
        Some("the model is an effective table, with no raw cells to perturb".to_string())
    } else {
        let (c, f, _) = side_file_paths(&m.path)?;
        [c, f]
            .iter()
            .find(|p| !present(p))
            .map(|p| format!("{} does not exist", p.display()))
    };
    if let Some(why) = missing {
        eprintln!("note: Figures 3.5 to 3.7 get no uncertainty bands: {why}");
        return Ok(None);
    }
    let request = UncertaintyRequest {
        samples: REPRODUCE_SAMPLES,
        seed: REPRODUCE_SEED,
        duties_pct: duties_pct.to_vec(),
        ..UncertaintyRequest::default()
    };
    let study = request
        .check(m)
        .map_err(|e| study_error(e, &|f| f.to_string()))?;
    let result = study.run(m, &|_| {})?;
    let (opts, u, spread) = (study.opts, study.tables, study.free_flight_spread);
    let name = "uncertainty_bands.csv";
    crate::output::write(&out.join(name), uncertainty_csv(&result).as_bytes())?;
    let json = json!({
        "provenance": provenance_json(m, &u, &opts),
        "free_flight_spread": spread.as_ref().map(|(p, _)| path_label(p)),
        "free_flight_error_bars": "+/- 1 pooled standard deviation of the settled flights' steady parts (law of total variance, flights weighted equally)",
        "duties": duties_json(&result),
        "file": name,
    });
    Ok(Some((
        ReproduceBands {
            opts,
            result,
            spread: spread.map(|(_, s)| s),
            json,
        },
        name.to_string(),
    )))
}

impl ReproduceBands {
    /// The band and the free-flight error bars of `q`, to put behind a figure's curves.
    pub fn series(&self, q: Quantity, sim: Look) -> Vec<Series> {
        let mut s = vec![band_series(&self.result, &self.opts, q, sim)];
        if let Some(sp) = &self.spread {
            s.push(free_flight_bars(sp, q));
        }
        s
    }
}
