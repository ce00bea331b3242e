//! A batch as a user asks for it (`ornithopter batch`): N identical vehicles from an
//! initial condition, or one vehicle a row of a spec file, of either body, for a
//! duration, optionally recording every vehicle's state at an interval.
//! [`BatchRequest::check`] checks every value before any work and builds the vehicles;
//! [`BatchFlight::run`] flies them and hands back the rows to write.
//!
//! The checks run in the order of `request3d`: settings that do nothing in the chosen
//! mode, then each value on its own, then the relations between values (the step inside
//! the flight, the record interval against the step and the flight), then the values
//! against the model (the duty grid, a spec file's rows) and the work budget. Other
//! fields in a message are in backticks so each front end spells them its own way; a
//! spec file's errors name the file, line, column and limit.

use std::path::PathBuf;

use crate::limits::{
    fmt_value, human_count, MAX_BATCH_RECORDED_SAMPLES, MAX_BATCH_VEHICLES,
    MAX_BATCH_VEHICLE_STEPS, MAX_POSITION_M,
};
use crate::models::body3d::{Input3d, State3d, Vehicle3d};
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::sim::batch::rows::{
    Batch3dFinalRow, Batch3dTrajectoryRow, BatchFinalRow, BatchTrajectoryRow,
};
pub use crate::sim::batch::spec::{initial_state, BatchRequestError, Initial, INITIAL_DEFAULT};
use crate::sim::batch::spec::{read_body3d, read_sagittal};
use crate::sim::batch::{
    Batch3d, Batch3dConfig, Batch3dVehicle, BatchConfig, BatchError, BatchMath, BatchVehicle,
    SagittalBatch, VehicleStatus,
};
use crate::sim::request3d::{duty_range_pct, positive, within, RequestError};
use crate::sim::simulate3d::Sample3d;
use crate::sim::SimConfig;

/// The body a batch flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatchBody {
    /// The sagittal body of equation 1.1.
    Sagittal,
    /// The 3-D body.
    ThreeD,
}

/// The request's initial-condition fields, in [`Initial`]'s order.
const INITIAL_FIELDS: [&str; 6] = ["x_m", "z_m", "vx_mps", "vz_mps", "pitch_deg", "q_dps"];

/// A batch as asked for. Defaults are `batch`'s.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchRequest {
    /// The body.
    pub body: BatchBody,
    /// Number of identical vehicles, 1 to `limits::MAX_BATCH_VEHICLES` (not with a spec).
    pub vehicles: Option<usize>,
    /// Duty of every vehicle, percent, inside the model's duty grid (not with a spec).
    pub duty_pct: Option<f64>,
    /// A spec file: one vehicle a row (`spec::SpecTable`'s columns).
    pub spec: Option<PathBuf>,
    /// Simulated time, s. Default 15.
    pub duration_s: f64,
    /// Initial horizontal position, m (not with a spec). Default 0.
    pub x_m: Option<f64>,
    /// Initial height, m. Default 0.
    pub z_m: Option<f64>,
    /// Initial horizontal world speed, m/s. Default 0.85.
    pub vx_mps: Option<f64>,
    /// Initial vertical world speed, m/s, up positive. Default 0.
    pub vz_mps: Option<f64>,
    /// Initial pitch, degrees. Default 40.
    pub pitch_deg: Option<f64>,
    /// Initial pitch rate, degrees/s. Default 0.
    pub q_dps: Option<f64>,
    /// Worker threads, 1 to `limits::MAX_THREADS`. Default: every core.
    pub threads: Option<usize>,
    /// Arithmetic.
    pub math: BatchMath,
    /// Record every vehicle's state at this interval, s (with `trajectories`).
    pub record_every_s: Option<f64>,
    /// Whether the trajectories are written somewhere (with `record_every_s`).
    pub trajectories: bool,
}

impl Default for BatchRequest {
    fn default() -> Self {
        Self {
            body: BatchBody::Sagittal,
            vehicles: None,
            duty_pct: None,
            spec: None,
            duration_s: 15.0,
            x_m: None,
            z_m: None,
            vx_mps: None,
            vz_mps: None,
            pitch_deg: None,
            q_dps: None,
            threads: None,
            math: BatchMath::Auto,
            record_every_s: None,
            trajectories: false,
        }
    }
}

fn field(name: &str, message: impl Into<String>) -> BatchRequestError {
    RequestError::new(name, message).into()
}

fn unused(name: &str, given: bool, why: &str) -> Result<(), BatchRequestError> {
    if given {
        return Err(field(name, format!("does nothing {why}; remove it")));
    }
    Ok(())
}

/// The vehicles of a checked batch and the models they fly.
#[derive(Debug, Clone)]
enum Fleet {
    Sagittal(Vehicle, Vec<BatchVehicle>),
    ThreeD(Vehicle3d, Vec<Batch3dVehicle>),
}

/// A checked batch, ready to fly.
#[derive(Debug, Clone)]
pub struct BatchFlight {
    fleet: Fleet,
    /// Simulated time, s.
    pub duration_s: f64,
    /// RK4 step, s.
    pub step_s: f64,
    /// Steps to fly.
    pub n_steps: u64,
    /// Worker threads.
    pub threads: usize,
    /// Record interval in steps, if recording.
    pub record_every: Option<u64>,
    /// Vehicle-steps.
    pub work: f64,
    math: BatchMath,
}

impl BatchRequest {
    /// Checks every value against `model` and the limits, reads the spec file, and
    /// builds the vehicles.
    pub fn check(&self, model: &Vehicle) -> Result<BatchFlight, BatchRequestError> {
        let h = match self.body {
            BatchBody::Sagittal => BatchConfig::default().step_s,
            BatchBody::ThreeD => Batch3dConfig::default().step_s,
        };
        let spec = self.spec.is_some();
        unused(
            "vehicles",
            self.vehicles.is_some() && spec,
            "with `spec` (one vehicle a row)",
        )?;
        unused(
            "duty_pct",
            self.duty_pct.is_some() && spec,
            "with `spec` (it has a duty_pct column)",
        )?;
        for (name, v) in INITIAL_FIELDS.iter().zip(self.initial_given()) {
            unused(
                name,
                v.is_some() && spec,
                "with `spec` (its columns give the initial conditions)",
            )?;
        }
        unused(
            "trajectories",
            self.trajectories && self.record_every_s.is_none(),
            "without `record_every_s`",
        )?;
        if self.record_every_s.is_some() && !self.trajectories {
            return Err(field(
                "record_every_s",
                "needs `trajectories` FILE.csv to write them to",
            ));
        }
        positive("duration_s", self.duration_s)?;
        if self.duration_s < h {
            return Err(field(
                "duration_s",
                format!("{} is shorter than the step, {h} s", self.duration_s),
            ));
        }
        let threads = crate::request::threads("threads", self.threads)?;
        let every = self.record_steps(h)?;
        let n_steps = (self.duration_s / h).round();
        if let Some(n) = self.vehicles {
            if n == 0 || n > MAX_BATCH_VEHICLES {
                return Err(field(
                    "vehicles",
                    format!(
                        "must be 1 to {MAX_BATCH_VEHICLES} (limits::MAX_BATCH_VEHICLES), got {n}"
                    ),
                ));
            }
        } else if !spec {
            return Err(BatchRequestError::Request(
                "give `vehicles` N with `duty_pct` P, or `spec` FILE.csv".into(),
            ));
        }
        let duty = duty_range_pct(&model.aero);
        let fleet = match self.body {
            BatchBody::Sagittal => {
                let model = Vehicle {
                    body: model.body,
                    aero: model.aero.clone(),
                };
                let vehicles = match &self.spec {
                    Some(p) => read_sagittal(p, duty)?,
                    None => {
                        let (d, ic) = self.identical(duty)?;
                        vec![BatchVehicle::new(0, d, initial_state(&ic)); self.count()]
                    }
                };
                Fleet::Sagittal(model, vehicles)
            }
            BatchBody::ThreeD => {
                let models = [Vehicle3d::with_default_lateral(
                    model.body,
                    model.aero.clone(),
                )];
                let vehicles = match &self.spec {
                    Some(p) => read_body3d(p, duty, &models)?,
                    None => {
                        let (d, ic) = self.identical(duty)?;
                        let init = State3d::from_sagittal(&initial_state(&ic));
                        let input = Input3d {
                            duty_pct: d,
                            heading_command_rad: 0.0,
                            elevator_rad: 0.0,
                        };
                        vec![Batch3dVehicle::new(0, input, init); self.count()]
                    }
                };
                let [m] = models;
                Fleet::ThreeD(m, vehicles)
            }
        };
        let n = match &fleet {
            Fleet::Sagittal(_, v) => v.len(),
            Fleet::ThreeD(_, v) => v.len(),
        };
        let work = n_steps * n as f64;
        if work > MAX_BATCH_VEHICLE_STEPS {
            return Err(BatchRequestError::Request(format!(
                "{n} vehicles for `duration_s` {} are {} vehicle-steps at {h} s; the limit is {} (limits::MAX_BATCH_VEHICLE_STEPS, docs/limits.md)",
                fmt_value(self.duration_s),
                human_count(work),
                human_count(MAX_BATCH_VEHICLE_STEPS)
            )));
        }
        if let Some(e) = every {
            let samples = ((n_steps as u64 / e) as f64 + 2.0) * n as f64;
            if samples > MAX_BATCH_RECORDED_SAMPLES {
                return Err(field(
                    "record_every_s",
                    format!(
                        "{} for {n} vehicles over {} s is {} samples; the limit is {} (limits::MAX_BATCH_RECORDED_SAMPLES, docs/limits.md): record less often or fewer vehicles",
                        fmt_value(self.record_every_s.unwrap_or(0.0)),
                        fmt_value(self.duration_s),
                        human_count(samples),
                        human_count(MAX_BATCH_RECORDED_SAMPLES)
                    ),
                ));
            }
        }
        Ok(BatchFlight {
            fleet,
            duration_s: self.duration_s,
            step_s: h,
            n_steps: n_steps as u64,
            threads,
            record_every: every,
            work,
            math: self.math,
        })
    }

    fn initial_given(&self) -> [Option<f64>; 6] {
        [
            self.x_m,
            self.z_m,
            self.vx_mps,
            self.vz_mps,
            self.pitch_deg,
            self.q_dps,
        ]
    }

    fn count(&self) -> usize {
        self.vehicles.unwrap_or(1)
    }

    /// The duty and initial condition of identical vehicles, checked as `simulate`
    /// checks them.
    fn identical(&self, duty: (f64, f64)) -> Result<(f64, Initial), BatchRequestError> {
        let Some(d) = self.duty_pct else {
            return Err(field("duty_pct", "is required with `vehicles`"));
        };
        if !(d.is_finite() && d >= duty.0 && d <= duty.1) {
            return Err(field(
                "duty_pct",
                format!(
                    "{d} is outside the model's duty grid, {} to {} % (outside it the tables only repeat their edge values); choose a duty in the grid",
                    duty.0, duty.1
                ),
            ));
        }
        let given = self.initial_given();
        let ic: Initial = std::array::from_fn(|k| given[k].unwrap_or(INITIAL_DEFAULT[k]));
        let v = SimConfig::default().max_airspeed_mps;
        let q = SimConfig::default().max_pitch_rate_radps.to_degrees();
        let speed = "m/s (the divergence bound)";
        let limits = [
            (MAX_POSITION_M, "m"),
            (MAX_POSITION_M, "m"),
            (v, speed),
            (v, speed),
            (crate::limits::MAX_ANGLE_DEG, "degrees"),
            (q, "degrees/s (the divergence bound)"),
        ];
        for (k, (hi, unit)) in limits.into_iter().enumerate() {
            within(INITIAL_FIELDS[k], ic[k], -hi, hi, unit)?;
        }
        Ok((d, ic))
    }

    /// The record interval in steps of `h` s, if recording.
    fn record_steps(&self, h: f64) -> Result<Option<u64>, BatchRequestError> {
        let Some(r) = self.record_every_s else {
            return Ok(None);
        };
        positive("record_every_s", r)?;
        if r < h * (1.0 - 1e-9) {
            return Err(field(
                "record_every_s",
                format!("{r} is shorter than the step, {h} s: rows are recorded on steps"),
            ));
        }
        // Longer than the flight it would record only the start and the end, which is
        // not what the setting asks for.
        if r > self.duration_s * (1.0 + 1e-9) {
            return Err(field(
                "record_every_s",
                format!(
                    "{} is longer than `duration_s` {}: no sample falls between the start and the end",
                    fmt_value(r),
                    fmt_value(self.duration_s)
                ),
            ));
        }
        Ok(Some(((r / h).round() as u64).max(1)))
    }
}

/// One recorded sample of a 3-D vehicle: what a `simulate3d` row is computed from.
#[derive(Debug, Clone, Copy)]
struct Snapshot {
    t_s: f64,
    x: [f64; 13],
    heading_ref_rad: f64,
    input: Input3d,
}

/// A flown batch.
enum Flown {
    Sagittal {
        batch: Box<SagittalBatch>,
        /// Record times and each vehicle's recorded states.
        traj: Option<(Vec<f64>, Vec<Vec<SagittalState>>)>,
    },
    ThreeD {
        batch: Box<Batch3d>,
        traj: Option<Vec<Vec<Snapshot>>>,
    },
}

/// The outcome of a batch: each vehicle's final row and recorded rows.
pub struct BatchOutcome<'a> {
    flight: &'a BatchFlight,
    flown: Flown,
    /// Wall time of the stepping, s.
    pub stepping_s: f64,
}

/// Most steps flown between two progress reports.
const PIECE_STEPS: u64 = 250;

impl BatchFlight {
    /// Number of vehicles.
    pub fn len(&self) -> usize {
        match &self.fleet {
            Fleet::Sagittal(_, v) => v.len(),
            Fleet::ThreeD(_, v) => v.len(),
        }
    }

    /// Whether the batch has no vehicles (a checked one always has some).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flies every vehicle for the duration, recording at the interval; `progress`
    /// hears the steps done after each piece of at most 250 steps (or the record
    /// interval). The flight is the same however it is cut (the engine's tests check it).
    pub fn run(&self, progress: &dyn Fn(u64)) -> Result<BatchOutcome<'_>, BatchError> {
        let (n_steps, every, n, h) = (self.n_steps, self.record_every, self.len(), self.step_s);
        // Steps `done` flown by `step(k, done)`; `record(done)` after each piece.
        let fly = |step: &mut dyn FnMut(u64, u64) -> Result<(), BatchError>,
                   record: &mut dyn FnMut(u64)|
         -> Result<f64, BatchError> {
            let started = std::time::Instant::now();
            let (mut done, mut since_record) = (0u64, 0u64);
            while done < n_steps {
                let k = PIECE_STEPS.min(n_steps - done);
                let k = every.map_or(k, |e| k.min(e - since_record));
                step(k, done)?;
                done += k;
                since_record += k;
                progress(done);
                if every.is_some_and(|e| since_record == e || done == n_steps) {
                    since_record = 0;
                    record(done);
                }
            }
            Ok(started.elapsed().as_secs_f64())
        };
        let (flown, stepping_s) = match &self.fleet {
            Fleet::Sagittal(model, vehicles) => {
                let cfg = BatchConfig {
                    duration_s: self.duration_s,
                    threads: self.threads,
                    math: self.math,
                    ..BatchConfig::default()
                };
                let mut batch = SagittalBatch::new(std::slice::from_ref(model), vehicles, &cfg)?;
                let mut traj = every.map(|_| {
                    (
                        vec![0.0],
                        (0..n).map(|i| vec![batch.state(i)]).collect::<Vec<_>>(),
                    )
                });
                let batch_cell = std::cell::RefCell::new(&mut batch);
                let s = fly(&mut |k, _| batch_cell.borrow_mut().step(k), &mut |_| {
                    let b = batch_cell.borrow();
                    if let Some((t, st)) = traj.as_mut() {
                        t.push(b.t_s());
                        for (i, s) in st.iter_mut().enumerate() {
                            if b.is_flying(i) {
                                s.push(b.state(i));
                            }
                        }
                    }
                })?;
                (
                    Flown::Sagittal {
                        batch: Box::new(batch),
                        traj,
                    },
                    s,
                )
            }
            Fleet::ThreeD(model, vehicles) => {
                let cfg = Batch3dConfig {
                    threads: self.threads,
                    math: self.math,
                    ..Batch3dConfig::default()
                };
                let mut batch = Batch3d::new(std::slice::from_ref(model), vehicles, &cfg)?;
                let snapshot = |b: &Batch3d, i: usize, t_s: f64| Snapshot {
                    t_s,
                    x: b.state(i),
                    heading_ref_rad: b.heading_ref_rad(i),
                    input: b.input(i),
                };
                let mut traj: Option<Vec<Vec<Snapshot>>> =
                    every.map(|_| (0..n).map(|i| vec![snapshot(&batch, i, 0.0)]).collect());
                let batch_cell = std::cell::RefCell::new(&mut batch);
                let s = fly(
                    &mut |k, done| batch_cell.borrow_mut().step(k, done as f64 * h),
                    &mut |done| {
                        let b = batch_cell.borrow();
                        if let Some(tr) = traj.as_mut() {
                            for (i, s) in tr.iter_mut().enumerate() {
                                if b.is_flying(i) {
                                    s.push(snapshot(&b, i, done as f64 * h));
                                }
                            }
                        }
                    },
                )?;
                (
                    Flown::ThreeD {
                        batch: Box::new(batch),
                        traj,
                    },
                    s,
                )
            }
        };
        Ok(BatchOutcome {
            flight: self,
            flown,
            stepping_s,
        })
    }
}

impl BatchOutcome<'_> {
    /// The compiled path that flew the batch.
    pub fn path(&self) -> &'static str {
        match &self.flown {
            Flown::Sagittal { batch, .. } => batch.path(),
            Flown::ThreeD { batch, .. } => batch.path(),
        }
    }

    fn status(&self, i: usize) -> VehicleStatus {
        match &self.flown {
            Flown::Sagittal { batch, .. } => batch.status(i),
            Flown::ThreeD { batch, .. } => batch.status(i),
        }
    }

    /// Vehicles frozen before the end (diverged or out of the grid).
    pub fn frozen(&self) -> usize {
        (0..self.flight.len())
            .filter(|&i| self.status(i) != VehicleStatus::Ok)
            .count()
    }

    /// The final rows' header line.
    pub fn final_header(&self) -> String {
        match &self.flown {
            Flown::Sagittal { .. } => super::rows::header(&BatchFinalRow::COLUMNS),
            Flown::ThreeD { .. } => super::rows::header(&Batch3dFinalRow::columns()),
        }
    }

    /// The trajectories' header line.
    pub fn trajectory_header(&self) -> String {
        match &self.flown {
            Flown::Sagittal { .. } => super::rows::header(&BatchTrajectoryRow::COLUMNS),
            Flown::ThreeD { .. } => super::rows::header(&Batch3dTrajectoryRow::columns()),
        }
    }

    /// Appends vehicle `i`'s final row: its state at the end, or the last good one of a
    /// frozen vehicle at that time.
    pub fn write_final_row(&self, i: usize, out: &mut String) {
        let h = self.flight.step_s;
        let st = self.status(i);
        let t_end = match &self.flown {
            Flown::Sagittal { batch, .. } => batch.t_s(),
            Flown::ThreeD { .. } => self.flight.n_steps as f64 * h,
        };
        let t = match st {
            VehicleStatus::Ok => t_end,
            VehicleStatus::Diverged { t_s, .. } => t_s - h,
            VehicleStatus::OutOfGrid { t_s, .. } => t_s,
        };
        match (&self.flown, &self.flight.fleet) {
            (Flown::Sagittal { batch, .. }, Fleet::Sagittal(model, vehicles)) => {
                BatchFinalRow::new(
                    i,
                    st,
                    t,
                    batch.state(i),
                    model,
                    &vehicles[i],
                    batch.duty_pct()[i],
                    batch.out_of_grid_lookups()[i],
                )
                .write_csv(out)
            }
            (Flown::ThreeD { batch, .. }, Fleet::ThreeD(model, vehicles)) => {
                let snap = Snapshot {
                    t_s: t,
                    x: batch.state(i),
                    heading_ref_rad: batch.heading_ref_rad(i),
                    input: batch.input(i),
                };
                Batch3dFinalRow {
                    vehicle: i,
                    status: st,
                    sample: sample3d(model, &vehicles[i], &snap),
                    out_of_grid_lookups: batch.out_of_grid_lookups()[i],
                }
                .write_csv(out)
            }
            _ => unreachable!("a batch flies the fleet it was built from"),
        }
    }

    /// Recorded samples of vehicle `i` (0 without recording).
    pub fn trajectory_len(&self, i: usize) -> usize {
        match &self.flown {
            Flown::Sagittal { traj, .. } => traj.as_ref().map_or(0, |(_, st)| st[i].len()),
            Flown::ThreeD { traj, .. } => traj.as_ref().map_or(0, |tr| tr[i].len()),
        }
    }

    /// Appends the row of vehicle `i`'s recorded sample `k`.
    pub fn write_trajectory_row(&self, i: usize, k: usize, out: &mut String) {
        match (&self.flown, &self.flight.fleet) {
            (
                Flown::Sagittal {
                    traj: Some((t, st)),
                    ..
                },
                _,
            ) => BatchTrajectoryRow {
                vehicle: i,
                t_s: t[k],
                state: st[i][k],
            }
            .write_csv(out),
            (Flown::ThreeD { traj: Some(tr), .. }, Fleet::ThreeD(model, vehicles)) => {
                Batch3dTrajectoryRow {
                    vehicle: i,
                    sample: sample3d(model, &vehicles[i], &tr[i][k]),
                }
                .write_csv(out)
            }
            _ => {}
        }
    }
}

/// The `simulate3d` sample of a recorded state, in the vehicle's own air.
fn sample3d(model: &Vehicle3d, v: &Batch3dVehicle, s: &Snapshot) -> Sample3d {
    let wind = v.params.wind_world_mps.unwrap_or([0.0; 3]);
    let (_, aux) = model.derivative(&s.x, &s.input, wind, s.heading_ref_rad);
    Sample3d {
        t_s: s.t_s,
        state: State3d::from_array(&s.x),
        input: s.input,
        aux,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::load_model;

    fn vehicle() -> Vehicle {
        let m = load_model(std::path::Path::new(crate::formats::io::BUNDLED_MODEL)).unwrap();
        Vehicle {
            body: m.body,
            aero: m.aero,
        }
    }

    fn identical(n: usize) -> BatchRequest {
        BatchRequest {
            vehicles: Some(n),
            duty_pct: Some(85.0),
            duration_s: 0.1,
            threads: Some(1),
            ..BatchRequest::default()
        }
    }

    fn refused(r: &BatchRequest) -> (String, String) {
        match r.check(&vehicle()).unwrap_err() {
            BatchRequestError::Field(e) => (e.field, e.message),
            e => panic!("expected a field's error, got {e}"),
        }
    }

    #[test]
    fn regress_refused_values_name_their_field_and_limit() {
        let (f, m) = refused(&BatchRequest {
            vehicles: Some(0),
            ..identical(1)
        });
        assert_eq!(f, "vehicles");
        assert!(
            m.contains("must be 1 to 1000000") && m.ends_with("got 0"),
            "{m}"
        );
        let (f, m) = refused(&BatchRequest {
            pitch_deg: Some(400.0),
            ..identical(1)
        });
        assert_eq!(f, "pitch_deg");
        assert_eq!(m, "must be between -360 and 360 degrees, got 400");
        let (f, m) = refused(&BatchRequest {
            duration_s: -1.0,
            ..identical(1)
        });
        assert_eq!(
            (f.as_str(), m.as_str()),
            ("duration_s", "must be a positive number, got -1")
        );
        let (f, m) = refused(&BatchRequest {
            threads: Some(0),
            ..identical(1)
        });
        assert_eq!(
            (f.as_str(), m.as_str()),
            ("threads", "must be at least 1, got 0")
        );
        let (f, m) = refused(&BatchRequest {
            duty_pct: Some(150.0),
            ..identical(1)
        });
        assert_eq!(f, "duty_pct");
        assert!(m.starts_with("150 is outside the model's duty grid"), "{m}");
        let (f, m) = refused(&BatchRequest {
            record_every_s: Some(1.0),
            trajectories: true,
            ..identical(1)
        });
        assert_eq!(f, "record_every_s");
        assert!(m.contains("longer than `duration_s` 0.1"), "{m}");
        let (f, m) = refused(&BatchRequest {
            spec: Some("x.csv".into()),
            ..identical(1)
        });
        assert_eq!(f, "vehicles");
        assert_eq!(m, "does nothing with `spec` (one vehicle a row); remove it");
    }

    #[test]
    fn regress_work_over_the_budget_is_refused_with_the_limit() {
        let r = BatchRequest {
            duration_s: 1e6,
            ..identical(1_000_000)
        };
        let BatchRequestError::Request(m) = r.check(&vehicle()).unwrap_err() else {
            panic!("expected the budget's error");
        };
        assert!(m.contains("limits::MAX_BATCH_VEHICLE_STEPS"), "{m}");
        assert!(
            m.starts_with("1000000 vehicles for `duration_s` 1000000"),
            "{m}"
        );
    }

    #[test]
    fn regress_a_spec_row_out_of_range_names_file_line_column_and_limit() {
        let dir = std::env::temp_dir().join(format!("orn-batch-spec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("spec.csv");
        std::fs::write(&p, "duty_pct,x_m\n85,0\n85,20000\n").unwrap();
        let r = BatchRequest {
            spec: Some(p.clone()),
            duration_s: 0.1,
            ..BatchRequest::default()
        };
        let e = r.check(&vehicle()).unwrap_err();
        let _ = std::fs::remove_dir_all(&dir);
        let BatchRequestError::Spec(m) = e else {
            panic!("expected a spec error, got {e}");
        };
        assert!(
            m.ends_with(
                "spec.csv, line 3, column 2 `x_m`: must be between -10000 and 10000 m, got 20000"
            ),
            "{m}"
        );
    }

    #[test]
    fn val_identical_vehicles_fly_both_bodies_and_write_their_rows() {
        for body in [BatchBody::Sagittal, BatchBody::ThreeD] {
            let f = BatchRequest {
                body,
                record_every_s: Some(0.05),
                trajectories: true,
                ..identical(3)
            }
            .check(&vehicle())
            .unwrap();
            assert_eq!((f.len(), f.n_steps, f.record_every), (3, 100, Some(50)));
            let r = f.run(&|_| {}).unwrap();
            assert_eq!(r.frozen(), 0);
            let cols = r.final_header().trim_end().split(',').count();
            let mut row = String::new();
            r.write_final_row(2, &mut row);
            assert!(row.starts_with("2,ok,,0.1000,"), "{row}");
            assert_eq!(row.trim_end().split(',').count(), cols);
            // The start, one interval and the end.
            assert_eq!(r.trajectory_len(1), 3);
            let mut t = String::new();
            r.write_trajectory_row(1, 2, &mut t);
            assert!(t.starts_with("1,0.1000,"), "{t}");
        }
    }
}
