//! Reading back what `model build` writes beside a model's tables for uncertainty
//! studies: the per-cell standard deviations of the wind-tunnel tables
//! (`closed_wing_std.csv`, `flapping_std.csv`, written by
//! [`crate::pipeline::wind_tunnel::closed_uncertainty_csv`] and
//! [`crate::pipeline::wind_tunnel::flapping_uncertainty_csv`]) and every free flight's
//! equilibrium (`free_flight_flights.csv`, written by
//! [`crate::pipeline::mocap::flight_equilibria_csv`]). Formats: `docs/raw-data.md`.
//!
//! The file names come from the model file's `[provenance]` when it has one, else the
//! names a build gives them ([`crate::pipeline::model_build::BUILD_TABLE_FILES`]), next to
//! the model file. Each uncertainty table must cover exactly the grid of the table it
//! belongs to, cell for cell in the same order.

use std::path::{Path, PathBuf};

use crate::formats::csv_table::parse_text_csv;
use crate::formats::csv_table::read_numeric_csv;
use crate::formats::error::field_err;
use crate::formats::error::DataError;
use crate::models::aero::RawAero;
use crate::pipeline::mocap::FLIGHT_EQUILIBRIA_COLUMNS;
use crate::pipeline::model_build::BUILD_TABLE_FILES;
use crate::pipeline::model_file::ModelFile;
use crate::pipeline::wind_tunnel::CellUncertainty;
use crate::pipeline::wind_tunnel::CLOSED_UNCERTAINTY_COLUMNS;
use crate::pipeline::wind_tunnel::FLAPPING_UNCERTAINTY_COLUMNS;
use crate::pipeline::LoadedModel;

/// The per-cell uncertainty of a model's two raw tables, in SI units (N, N m), in the
/// tables' own cell order.
#[derive(Debug, Clone, PartialEq)]
pub struct TableUncertainty {
    /// The closed-wing table's cells (`aoa` slowest, airspeed fastest).
    pub closed: CellUncertainty,
    /// The flapping table's cells, by duty.
    pub flapping: CellUncertainty,
    /// The file the closed-wing cells came from.
    pub closed_path: PathBuf,
    /// The file the flapping cells came from.
    pub flapping_path: PathBuf,
}

/// Where a model's side files are: `(closed-wing std, flapping std, flight equilibria)`.
/// A model file without `[provenance]` (written by hand) gets the names a build uses.
pub fn side_file_paths(model_path: &Path) -> Result<(PathBuf, PathBuf, PathBuf), DataError> {
    let base = model_path.parent().unwrap_or_else(|| Path::new("."));
    let text =
        crate::formats::io::read_text_limited(model_path, crate::formats::io::MAX_SETTINGS_BYTES)
            .map_err(|e| DataError::io(model_path, e))?;
    let file: ModelFile =
        toml::from_str(&text).map_err(|e| DataError::file(model_path, e.message().to_string()))?;
    let (c, f, e) = match &file.provenance {
        Some(p) => (
            p.closed_wing_uncertainty.clone(),
            p.flapping_uncertainty.clone(),
            p.free_flight_equilibria.clone(),
        ),
        None => (
            BUILD_TABLE_FILES[3].to_string(),
            BUILD_TABLE_FILES[4].to_string(),
            BUILD_TABLE_FILES[5].to_string(),
        ),
    };
    let name = |s: String, default: &str| {
        if s.is_empty() {
            base.join(default)
        } else {
            base.join(s)
        }
    };
    Ok((
        name(c, BUILD_TABLE_FILES[3]),
        name(f, BUILD_TABLE_FILES[4]),
        name(e, BUILD_TABLE_FILES[5]),
    ))
}

fn exists(p: &Path) -> bool {
    crate::formats::io::bundled_file(p).is_some() || p.is_file()
}

/// Reads the per-cell uncertainty of a model built from raw tables. Refused, naming the
/// file, when the model has no raw tables (an effective table has no cells to perturb),
/// when a file is missing, malformed, or does not match its table's grid.
pub fn load_table_uncertainty(m: &LoadedModel) -> Result<TableUncertainty, DataError> {
    let Some(raw) = &m.raw else {
        return Err(DataError::file(
            &m.path,
            "the model is an effective table, not a raw closed-wing + flapping pair: it has no per-cell standard deviations to draw from (use a model.toml written by `model build`)",
        ));
    };
    let (cp, fp, _) = side_file_paths(&m.path)?;
    for p in [&cp, &fp] {
        if !exists(p) {
            return Err(DataError::file(
                p,
                format!(
                    "the model {} has no per-cell standard deviation table here: an uncertainty study needs both `{}` and `{}` beside it (written by `ornithopter model build`; format in docs/raw-data.md)",
                    m.path.display(),
                    cp.file_name().unwrap_or_default().to_string_lossy(),
                    fp.file_name().unwrap_or_default().to_string_lossy(),
                ),
            ));
        }
    }
    Ok(TableUncertainty {
        closed: read_closed_uncertainty(&cp, raw)?,
        flapping: read_flapping_uncertainty(&fp, raw)?,
        closed_path: cp,
        flapping_path: fp,
    })
}

fn cells(
    path: &Path,
    rows: &[(u64, Vec<f64>)],
    keys: usize,
    columns: &[&str],
) -> Result<CellUncertainty, DataError> {
    let mut u = CellUncertainty::default();
    for (line, r) in rows {
        for (k, &v) in r[keys..keys + 6].iter().enumerate() {
            if v < 0.0 {
                return Err(field_err(
                    path,
                    *line,
                    columns[keys + k],
                    format!("a standard deviation cannot be negative, found {v}"),
                ));
            }
        }
        let s = r[keys + 6];
        if s < 1.0 || s.fract() != 0.0 {
            return Err(field_err(
                path,
                *line,
                "samples",
                format!("expected a whole number of samples of at least 1, found {s}"),
            ));
        }
        let si = |a: f64, b: f64, c: f64| [a, b, c * 1e-3];
        u.std.push(si(r[keys], r[keys + 1], r[keys + 2]));
        u.sem.push(si(r[keys + 3], r[keys + 4], r[keys + 5]));
        u.samples.push(s as usize);
    }
    Ok(u)
}

fn same_axis(path: &Path, line: u64, col: &str, got: f64, want: f64) -> Result<(), DataError> {
    // The files are written with the axis formatter; a millionth covers its rounding.
    if (got - want).abs() > 1e-6 * want.abs().max(1.0) {
        return Err(field_err(
            path,
            line,
            col,
            format!("the cell does not match the table's grid: expected {want}, found {got} (the uncertainty file must list the table's cells in its order)"),
        ));
    }
    Ok(())
}

/// Reads `closed_wing_std.csv` for the closed-wing table of `raw` (N, N m).
pub fn read_closed_uncertainty(path: &Path, raw: &RawAero) -> Result<CellUncertainty, DataError> {
    let t = read_numeric_csv(path, &CLOSED_UNCERTAINTY_COLUMNS)?;
    let c = &raw.closed;
    let nv = c.airspeed_mps.len();
    if t.rows.len() != c.values.len() {
        return Err(DataError::file(
            path,
            format!(
                "{} cells, but the closed-wing table has {} ({} angles of attack x {} airspeeds)",
                t.rows.len(),
                c.values.len(),
                c.aoa_rad.len(),
                nv
            ),
        ));
    }
    for (i, (line, r)) in t.rows.iter().enumerate() {
        same_axis(path, *line, "aoa_deg", r[0], c.aoa_rad[i / nv].to_degrees())?;
        same_axis(path, *line, "airspeed_mps", r[1], c.airspeed_mps[i % nv])?;
    }
    cells(path, &t.rows, 2, &CLOSED_UNCERTAINTY_COLUMNS)
}

/// Reads `flapping_std.csv` for the flapping table of `raw` (N, N m).
pub fn read_flapping_uncertainty(path: &Path, raw: &RawAero) -> Result<CellUncertainty, DataError> {
    let t = read_numeric_csv(path, &FLAPPING_UNCERTAINTY_COLUMNS)?;
    let f = &raw.flapping;
    if t.rows.len() != f.values.len() {
        return Err(DataError::file(
            path,
            format!(
                "{} cells, but the flapping table has {} duty cycles",
                t.rows.len(),
                f.values.len()
            ),
        ));
    }
    for (i, (line, r)) in t.rows.iter().enumerate() {
        same_axis(path, *line, "duty_pct", r[0], f.duty_pct[i])?;
    }
    cells(path, &t.rows, 1, &FLAPPING_UNCERTAINTY_COLUMNS)
}

/// The columns of `free_flight_flights.csv` with the steady segment's start alone, as
/// `cut_s`; still read.
const FLIGHT_EQUILIBRIA_COLUMNS_WITH_CUT: [&str; 12] = [
    "flight",
    "duty_pct",
    "settled",
    "cut_s",
    "steady_s",
    "airspeed_mps",
    "airspeed_std_mps",
    "aoa_deg",
    "aoa_std_deg",
    "pitch_deg",
    "pitch_std_deg",
    "note",
];

/// One settled flight's equilibrium as read from `free_flight_flights.csv`, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightEquilibriumRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Mean airspeed over the steady part, m/s.
    pub airspeed_mps: f64,
    /// Its standard deviation over the steady part, m/s.
    pub airspeed_std_mps: f64,
    /// Mean angle of attack, rad.
    pub aoa_rad: f64,
    /// Its standard deviation, rad.
    pub aoa_std_rad: f64,
    /// Mean pitch, rad.
    pub pitch_rad: f64,
    /// Its standard deviation, rad.
    pub pitch_std_rad: f64,
}

/// Reads the settled flights of `free_flight_flights.csv` (flights that never settled
/// have empty numbers and are skipped: they have no equilibrium).
pub fn read_flight_equilibria(path: &Path) -> Result<Vec<FlightEquilibriumRow>, DataError> {
    let text = crate::formats::io::read_text_limited(path, crate::formats::io::MAX_TABLE_BYTES)
        .map_err(|e| DataError::io(path, e))?;
    let mut out = Vec::new();
    // Files written before the steady segment had an end have `cut_s` for its start.
    let (rows, off) = match parse_text_csv(path, &text, &FLIGHT_EQUILIBRIA_COLUMNS) {
        Ok(r) => (r, 1),
        Err(e) => match parse_text_csv(path, &text, &FLIGHT_EQUILIBRIA_COLUMNS_WITH_CUT) {
            Ok(r) => (r, 0),
            Err(_) => return Err(e),
        },
    };
    for (line, rec) in rows {
        let settled = match &rec[2] {
            "true" => true,
            "false" => false,
            other => {
                return Err(field_err(
                    path,
                    line,
                    "settled",
                    format!("expected `true` or `false`, found `{other}`"),
                ))
            }
        };
        let num = |i: usize| -> Result<f64, DataError> {
            let i = if i >= 4 { i + off } else { i };
            match rec[i].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(field_err(
                    path,
                    line,
                    if off == 1 {
                        FLIGHT_EQUILIBRIA_COLUMNS[i]
                    } else {
                        FLIGHT_EQUILIBRIA_COLUMNS_WITH_CUT[i]
                    },
                    format!("expected a finite number, found `{}`", &rec[i]),
                )),
            }
        };
        let duty_pct = num(1)?;
        if !settled {
            continue;
        }
        out.push(FlightEquilibriumRow {
            duty_pct,
            airspeed_mps: num(5)?,
            airspeed_std_mps: num(6)?,
            aoa_rad: num(7)?.to_radians(),
            aoa_std_rad: num(8)?.to_radians(),
            pitch_rad: num(9)?.to_radians(),
            pitch_std_rad: num(10)?.to_radians(),
        });
    }
    Ok(out)
}

/// The spread of the free flights at one duty: mean and pooled standard deviation of
/// each quantity over every settled flight's steady part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSpread {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Settled flights at this duty.
    pub flights: usize,
    /// `[airspeed m/s, aoa rad, pitch rad]`: the mean of the flights' equilibria (the
    /// free-flight table's value).
    pub mean: [f64; 3],
    /// Same units: the pooled standard deviation, `sqrt(mean within-flight variance +
    /// variance of the flights' means)` (the law of total variance with every flight
    /// weighted equally): how far a sample of steady free flight at this duty strays.
    pub std: [f64; 3],
}

/// [`FlightSpread`] per duty, duties increasing.
pub fn flight_spread(rows: &[FlightEquilibriumRow]) -> Vec<FlightSpread> {
    let mut duties: Vec<f64> = rows.iter().map(|r| r.duty_pct).collect();
    duties.sort_by(f64::total_cmp);
    duties.dedup();
    duties
        .into_iter()
        .map(|d| {
            let at: Vec<&FlightEquilibriumRow> = rows.iter().filter(|r| r.duty_pct == d).collect();
            let n = at.len() as f64;
            let q = |r: &FlightEquilibriumRow| {
                [
                    (r.airspeed_mps, r.airspeed_std_mps),
                    (r.aoa_rad, r.aoa_std_rad),
                    (r.pitch_rad, r.pitch_std_rad),
                ]
            };
            let mean: [f64; 3] =
                std::array::from_fn(|k| at.iter().map(|r| q(r)[k].0).sum::<f64>() / n);
            let std: [f64; 3] = std::array::from_fn(|k| {
                let within = at.iter().map(|r| q(r)[k].1.powi(2)).sum::<f64>() / n;
                let between = at
                    .iter()
                    .map(|r| (q(r)[k].0 - mean[k]).powi(2))
                    .sum::<f64>()
                    / n;
                (within + between).sqrt()
            });
            FlightSpread {
                duty_pct: d,
                flights: at.len(),
                mean,
                std,
            }
        })
        .collect()
}

/// The free flights' spread per duty, if the model names a per-flight table that
/// exists (`None` for an effective table or a model without one).
pub fn free_flight_spread(
    m: &LoadedModel,
) -> Result<Option<(PathBuf, Vec<FlightSpread>)>, DataError> {
    if m.path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
    {
        return Ok(None);
    }
    let (_, _, e) = side_file_paths(&m.path)?;
    if crate::formats::io::bundled_file(&e).is_none() && !e.is_file() {
        return Ok(None);
    }
    Ok(Some((
        e.clone(),
        flight_spread(&read_flight_equilibria(&e)?),
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::io::BUNDLED_MODEL;
    use crate::pipeline::load_model;

    #[test]
    fn val_the_bundled_model_has_std_tables_matching_its_grids() {
        let m = load_model(Path::new(BUNDLED_MODEL)).unwrap();
        let u = load_table_uncertainty(&m).unwrap();
        let raw = m.raw.as_ref().unwrap();
        assert_eq!(u.closed.std.len(), raw.closed.values.len());
        assert_eq!(u.flapping.std.len(), raw.flapping.values.len());
        // First flapping row of data/h2bird/flapping_std.csv: thrust std 0.01242 N,
        // moment std 0.2423 N mm.
        assert!((u.flapping.std[0][0] - 0.012416449525746734).abs() < 1e-15);
        assert!((u.flapping.std[0][2] - 0.2423185172963034e-3).abs() < 1e-15);
        assert!(u.flapping.sem[0][0] > 0.0 && u.flapping.sem[0][0] < u.flapping.std[0][0]);
    }

    #[test]
    fn val_flight_spread_pools_within_and_between_flights() {
        let (_, _, e) = side_file_paths(Path::new(BUNDLED_MODEL)).unwrap();
        let rows = read_flight_equilibria(&e).unwrap();
        // 15 flights in data/h2bird/free_flight_flights.csv, one of them unsettled.
        assert_eq!(rows.len(), 14);
        let s = flight_spread(&rows);
        assert_eq!(s.len(), 7);
        // 70 %: airspeeds 0.999409 and 0.995795 m/s, stds 0.007619 and 0.012076.
        let within = (0.007619f64.powi(2) + 0.012076f64.powi(2)) / 2.0;
        let between = (0.003614f64 / 2.0).powi(2);
        assert_eq!(s[0].flights, 2);
        assert!((s[0].mean[0] - 0.997602).abs() < 1e-9);
        assert!((s[0].std[0] - (within + between).sqrt()).abs() < 1e-9);
        // The table's mean is the free-flight table's point.
        let m = load_model(Path::new(BUNDLED_MODEL)).unwrap();
        let ff = m.free_flight.unwrap();
        for (a, b) in s.iter().zip(&ff) {
            assert_eq!(a.duty_pct, b.duty_pct);
            assert!((a.mean[0] - b.airspeed_mps).abs() < 1e-5);
        }
    }

    #[test]
    fn regress_a_std_table_off_the_grid_is_refused_with_its_line() {
        let m = load_model(Path::new(BUNDLED_MODEL)).unwrap();
        let raw = m.raw.as_ref().unwrap();
        let d = std::env::temp_dir().join(format!("orn-ustd-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("flapping_std.csv");
        let file = |shift: f64, thrust_std: f64| {
            let mut text = format!("{}\n", FLAPPING_UNCERTAINTY_COLUMNS.join(","));
            for (i, dty) in raw.flapping.duty_pct.iter().enumerate() {
                let (dty, t) = if i == 2 {
                    (dty + shift, thrust_std)
                } else {
                    (*dty, 0.01)
                };
                text.push_str(&format!("{dty},{t},0.01,0.1,0.001,0.001,0.01,100\n"));
            }
            std::fs::write(&p, &text).unwrap();
        };
        file(1.0, 0.01);
        let e = read_flapping_uncertainty(&p, raw).unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("duty_pct"), "{e}");
        file(0.0, -0.01);
        let e = read_flapping_uncertainty(&p, raw).unwrap_err().to_string();
        assert!(
            e.contains("line 4") && e.contains("thrust_std_n") && e.contains("negative"),
            "{e}"
        );
        file(0.0, 0.01);
        assert_eq!(
            read_flapping_uncertainty(&p, raw).unwrap().std.len(),
            raw.flapping.values.len()
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
