//! A batch's spec file: one vehicle a row, its columns found by their header names in a
//! table of (name, default, range) for each body. The sagittal body takes `simulate`'s
//! initial-condition columns, the 3-D body `simulate3d`'s state columns and its two
//! other inputs; both take the duty (required) and per-vehicle parameters, whose ranges
//! the engine checks. Every bad value is named by file, line, column and limit.

use std::path::{Path, PathBuf};

use crate::formats::io::{read_text_limited, MAX_TABLE_BYTES};
use crate::limits::MAX_BATCH_VEHICLES;
use crate::limits::{
    fmt_value, principal_deg, MAX_ANGLE_DEG, MAX_BATCH3D_HEADING_RAD, MAX_POSITION_M,
};
use crate::models::body3d::{Input3d, State3d, Vehicle3d};
use crate::models::sagittal::SagittalState;
use crate::sim::batch::{
    Batch3d, Batch3dVehicle, BatchError, BatchVehicle, SagittalBatch, Vehicle3dParams,
    VehicleParams,
};
use crate::sim::request3d::RequestError;
use crate::sim::simulate3d::Sim3dConfig;
use crate::sim::SimConfig;

/// Initial conditions: `(x_m, z_m, vx_mps, vz_mps, pitch_deg, q_dps)`.
pub type Initial = [f64; 6];

/// `simulate`'s initial condition: 0.85 m/s forward at 40 degrees pitch.
pub const INITIAL_DEFAULT: Initial = [0.0, 0.0, 0.85, 0.0, 40.0, 0.0];

/// A batch request refused before any work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchRequestError {
    /// A field's value: `field` and what is wrong with it.
    #[error(transparent)]
    Field(#[from] RequestError),
    /// What is missing or too much, fields in backticks.
    #[error("{0}")]
    Request(String),
    /// The spec file cannot be read.
    #[error("cannot read spec {}: {cause}", path.display())]
    SpecUnreadable {
        /// The file.
        path: PathBuf,
        /// Why, with its causes.
        cause: String,
    },
    /// A spec file's header or row: the file, line, column, value and limit.
    #[error("{0}")]
    Spec(String),
}

/// The sagittal state of an initial condition; the pitch reduced to (-180, 180], since
/// a pitch and the same plus 360 degrees fly alike.
pub fn initial_state(ic: &Initial) -> SagittalState {
    SagittalState::from_world_velocity(
        ic[0],
        ic[1],
        ic[2],
        ic[3],
        principal_deg(ic[4]).to_radians(),
        ic[5].to_radians(),
    )
}

/// One column a spec file may have.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpecColumn {
    /// Header name, with its unit.
    pub name: &'static str,
    /// The value of a row without the column.
    pub default: f64,
    /// `(lo, hi, unit)` a given value must lie in (`None`: the engine checks it).
    pub range: Option<(f64, f64, &'static str)>,
}

const fn column(name: &'static str, default: f64, range: (f64, f64, &'static str)) -> SpecColumn {
    SpecColumn {
        name,
        default,
        range: Some(range),
    }
}

const fn param(name: &'static str, default: f64) -> SpecColumn {
    SpecColumn {
        name,
        default,
        range: None,
    }
}

/// The columns of one body's spec file: the duty first, then the initial condition and
/// inputs, then from `first_param` the per-vehicle parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecTable {
    /// The columns.
    pub columns: Vec<SpecColumn>,
    /// Index of the first parameter column.
    pub first_param: usize,
    /// Said after an unknown column's name (which body's columns these are).
    pub body_note: &'static str,
}

const POSITION: (f64, f64, &str) = (-MAX_POSITION_M, MAX_POSITION_M, "m");
const ANGLE: (f64, f64, &str) = (-MAX_ANGLE_DEG, MAX_ANGLE_DEG, "degrees");
const SPEED_UNIT: &str = "m/s (the divergence bound)";
const RATE_UNIT: &str = "degrees/s (the divergence bound)";

impl SpecTable {
    /// The sagittal body's columns: `simulate`'s initial condition (with its defaults)
    /// and [`VehicleParams`].
    pub fn sagittal() -> Self {
        let v = SimConfig::default().max_airspeed_mps;
        let q = SimConfig::default().max_pitch_rate_radps.to_degrees();
        let d = INITIAL_DEFAULT;
        let nan = f64::NAN;
        Self {
            columns: vec![
                param("duty_pct", nan),
                column("x_m", d[0], POSITION),
                column("z_m", d[1], POSITION),
                column("vx_mps", d[2], (-v, v, SPEED_UNIT)),
                column("vz_mps", d[3], (-v, v, SPEED_UNIT)),
                column("pitch_deg", d[4], ANGLE),
                column("q_dps", d[5], (-q, q, RATE_UNIT)),
                param("mass_kg", nan),
                param("iyy_kgm2", nan),
                param("pitch_damping_per_s", nan),
                param("thrust_scale", nan),
                param("lift_scale", nan),
                param("moment_scale", nan),
                param("wind_x_mps", nan),
                param("wind_z_mps", nan),
            ],
            first_param: 7,
            body_note: "",
        }
    }

    /// The 3-D body's columns: `simulate3d`'s state columns as the initial condition
    /// (defaults: `simulate3d`'s initial state, the report's 0.85 m/s forward at 40
    /// degrees pitch, wings level at heading 0, built from the same numbers), the heading
    /// command and elevator, and [`Vehicle3dParams`].
    pub fn body3d() -> Self {
        let cfg = Sim3dConfig::default();
        let v = cfg.max_airspeed_mps;
        let w = cfg.max_rate_radps.to_degrees();
        let pitch_deg = INITIAL_DEFAULT[4];
        let s = SagittalState::from_world_velocity(
            0.0,
            0.0,
            INITIAL_DEFAULT[2],
            0.0,
            pitch_deg.to_radians(),
            0.0,
        );
        let h = MAX_BATCH3D_HEADING_RAD.to_degrees();
        let speed = (-v, v, SPEED_UNIT);
        let rate = (-w, w, RATE_UNIT);
        Self {
            columns: vec![
                param("duty_pct", 0.0),
                column("x_m", 0.0, POSITION),
                column("y_m", 0.0, POSITION),
                column("z_m", 0.0, POSITION),
                column("roll_deg", 0.0, ANGLE),
                column("pitch_deg", pitch_deg, ANGLE),
                column("heading_deg", 0.0, ANGLE),
                column("u_mps", s.u_mps, speed),
                column("v_mps", 0.0, speed),
                column("w_mps", s.w_mps, speed),
                column("p_dps", 0.0, rate),
                column("q_dps", 0.0, rate),
                column("r_dps", 0.0, rate),
                column(
                    "heading_command_deg",
                    0.0,
                    (-h, h, "degrees (limits::MAX_BATCH3D_HEADING_RAD)"),
                ),
                column("elevator_deg", 0.0, (-90.0, 90.0, "degrees")),
                param("mass_kg", 0.0),
                param("ixx_kgm2", 0.0),
                param("iyy_kgm2", 0.0),
                param("izz_kgm2", 0.0),
                param("pitch_damping_per_s", 0.0),
                param("thrust_scale", 0.0),
                param("lift_scale", 0.0),
                param("moment_scale", 0.0),
                param("wind_x_mps", 0.0),
                param("wind_y_mps", 0.0),
                param("wind_z_mps", 0.0),
            ],
            first_param: 15,
            body_note: " for --body 3d",
        }
    }

    fn names(&self) -> Vec<&'static str> {
        self.columns.iter().map(|c| c.name).collect()
    }
}

/// One row's values in the table's order (a column's default where not given) and which
/// were given.
pub struct SpecRow<'a> {
    /// Values.
    pub v: &'a [f64],
    /// Given in the file.
    pub given: &'a [bool],
}

impl SpecRow<'_> {
    fn opt(&self, k: usize) -> Option<f64> {
        self.given[k].then_some(self.v[k])
    }
}

/// The sagittal vehicle of a spec row of [`SpecTable::sagittal`].
pub fn sagittal_vehicle(r: &SpecRow) -> BatchVehicle {
    let ic: [f64; 6] = std::array::from_fn(|k| r.v[1 + k]);
    BatchVehicle {
        model: 0,
        duty_pct: r.v[0],
        initial: initial_state(&ic),
        params: VehicleParams {
            mass_kg: r.opt(7),
            iyy_kgm2: r.opt(8),
            pitch_damping_per_s: r.opt(9),
            thrust_scale: r.opt(10),
            lift_scale: r.opt(11),
            moment_scale: r.opt(12),
            wind_x_mps: r.opt(13),
            wind_z_mps: r.opt(14),
        },
    }
}

/// The 3-D vehicle of a spec row of [`SpecTable::body3d`]. Roll, pitch and heading are
/// reduced to (-180, 180] and a given heading command to its equivalent within half a
/// turn of the command that holds the row's heading (gain `k`), as `simulate3d` does, so
/// equivalent angles fly the same flight (docs/limits.md).
pub fn vehicle3d(r: &SpecRow, k: f64) -> Batch3dVehicle {
    use crate::limits::{command_near_deg, principal_deg};
    let v = r.v;
    let wind = (23..26)
        .any(|k| r.given[k])
        .then(|| [23, 24, 25].map(|k| r.opt(k).unwrap_or(0.0)));
    let rad = |k: usize| v[k].to_radians();
    let angle = |k: usize| principal_deg(v[k]).to_radians();
    let heading_deg = principal_deg(v[6]);
    let command_deg = if r.given[13] {
        command_near_deg(v[13], heading_deg / k)
    } else {
        v[13]
    };
    Batch3dVehicle {
        model: 0,
        input: Input3d {
            duty_pct: v[0],
            heading_command_rad: command_deg.to_radians(),
            elevator_rad: rad(14),
        },
        initial: State3d::from_euler(
            [v[1], v[2], v[3]],
            angle(4),
            angle(5),
            heading_deg.to_radians(),
            [v[7], v[8], v[9]],
            [rad(10), rad(11), rad(12)],
        ),
        params: Vehicle3dParams {
            mass_kg: r.opt(15),
            ixx_kgm2: r.opt(16),
            iyy_kgm2: r.opt(17),
            izz_kgm2: r.opt(18),
            pitch_damping_per_s: r.opt(19),
            thrust_scale: r.opt(20),
            lift_scale: r.opt(21),
            moment_scale: r.opt(22),
            wind_world_mps: wind,
        },
    }
}

/// The sagittal vehicles of a spec file, each checked as the engine checks it.
pub fn read_sagittal(
    path: &Path,
    duty: (f64, f64),
) -> Result<Vec<BatchVehicle>, BatchRequestError> {
    read_spec(path, &SpecTable::sagittal(), duty, &|r| {
        let bv = sagittal_vehicle(r);
        let checked = SagittalBatch::check_vehicle(0, &bv, 1);
        (bv, checked)
    })
}

/// The 3-D vehicles of a spec file for `models`, each checked as the engine checks it.
pub fn read_body3d(
    path: &Path,
    duty: (f64, f64),
    models: &[Vehicle3d],
) -> Result<Vec<Batch3dVehicle>, BatchRequestError> {
    read_spec(path, &SpecTable::body3d(), duty, &|r| {
        let bv = vehicle3d(r, models[0].heading.k);
        let checked = Batch3d::check_vehicle(0, &bv, models);
        (bv, checked)
    })
}

/// An error and its causes as `cause: its cause: ...`.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(&format!(": {c}"));
        cause = c.source();
    }
    s
}

/// Builds a row's vehicle and returns it with the engine's check of it.
pub type BuildVehicle<'a, V> = dyn Fn(&SpecRow) -> (V, Result<(), BatchError>) + 'a;

/// Reads a spec file of `table`, one vehicle a row built by `vehicle` (which also returns
/// the engine's check of it); the duty must lie in `duty`, a value with a range in it.
pub fn read_spec<V>(
    path: &Path,
    table: &SpecTable,
    duty: (f64, f64),
    vehicle: &BuildVehicle<'_, V>,
) -> Result<Vec<V>, BatchRequestError> {
    let p = path.display();
    let spec = |m: String| BatchRequestError::Spec(m);
    let text = read_text_limited(path, MAX_TABLE_BYTES).map_err(|e| {
        BatchRequestError::SpecUnreadable {
            path: path.to_path_buf(),
            cause: chain(&e),
        }
    })?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| {
            spec(format!(
                "{p}, line 1: cannot read the header: {}",
                chain(&e)
            ))
        })?
        .iter()
        .map(str::to_owned)
        .collect();
    let names = table.names();
    let n_cols = names.len();
    let mut col = vec![usize::MAX; n_cols];
    for (i, h) in header.iter().enumerate() {
        let Some(k) = names.iter().position(|c| c == h) else {
            return Err(spec(format!(
                "{p}, line 1, column {}: unknown column `{h}`{}; the columns are {} (docs/batch.md)",
                i + 1,
                table.body_note,
                names.join(", ")
            )));
        };
        if col[k] != usize::MAX {
            return Err(spec(format!(
                "{p}, line 1, column {}: column `{h}` appears twice",
                i + 1
            )));
        }
        col[k] = i;
    }
    if col[0] == usize::MAX {
        return Err(spec(format!(
            "{p}, line 1: the required column `duty_pct` is missing (found `{}`)",
            header.join(",")
        )));
    }
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| spec(format!("{p}: malformed record: {}", chain(&e))))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != header.len() {
            return Err(spec(format!(
                "{p}, line {line}: {} fields, the header has {}",
                rec.len(),
                header.len()
            )));
        }
        if out.len() >= MAX_BATCH_VEHICLES {
            return Err(spec(format!(
                "{p}, line {line}: more than {MAX_BATCH_VEHICLES} vehicles (limits::MAX_BATCH_VEHICLES)"
            )));
        }
        let mut v: Vec<f64> = table.columns.iter().map(|c| c.default).collect();
        let mut given = vec![false; n_cols];
        for (k, &c) in col.iter().enumerate() {
            if c == usize::MAX {
                continue;
            }
            let field = &rec[c];
            let at = format!("{p}, line {line}, column {} `{}`", c + 1, names[k]);
            let x: f64 = field
                .parse()
                .map_err(|_| spec(format!("{at}: `{field}` is not a number")))?;
            if !x.is_finite() {
                return Err(spec(format!("{at}: {field} is not a finite number")));
            }
            v[k] = x;
            given[k] = true;
        }
        let at = |k: usize| format!("{p}, line {line}, column {} `{}`", col[k] + 1, names[k]);
        if !(v[0] >= duty.0 && v[0] <= duty.1) {
            return Err(spec(format!(
                "{}: duty {} % is outside the model's duty grid, {} to {} % (outside it the tables only repeat their edge values)",
                at(0),
                v[0],
                duty.0,
                duty.1
            )));
        }
        for (k, c) in table.columns.iter().enumerate() {
            if let (true, Some((lo, hi, unit))) = (given[k], c.range) {
                if !(v[k] >= lo && v[k] <= hi) {
                    return Err(spec(format!(
                        "{}: must be between {} and {} {unit}, got {}",
                        at(k),
                        fmt_value(lo),
                        fmt_value(hi),
                        fmt_value(v[k])
                    )));
                }
            }
        }
        let (bv, checked) = vehicle(&SpecRow {
            v: &v,
            given: &given,
        });
        // The engine's own range checks, reported at this row's column.
        if let Err(e) = checked {
            let what = e.to_string();
            let k = (table.first_param..n_cols)
                .find(|&k| given[k] && what.contains(names[k]))
                .unwrap_or(0);
            let what = what.trim_start_matches("vehicle 0: ");
            return Err(spec(format!("{}: {what}", at(k))));
        }
        out.push(bv);
    }
    if out.is_empty() {
        return Err(spec(format!("{p}: no vehicles (only a header)")));
    }
    Ok(out)
}
