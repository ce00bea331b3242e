//! The rows a batch writes: one a vehicle with its final state and status, and one a
//! recorded sample of a vehicle's trajectory, for either body. Each row type knows its
//! column names and writes its values with each column's decimals, so every front end
//! writes the same bytes.

use std::fmt::Write as _;

use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::sim::batch::{BatchVehicle, VehicleStatus};
use crate::sim::simulate3d::Sample3d;

/// The final state of one sagittal vehicle: `simulate`'s columns with the vehicle, its
/// status and event time. Airspeed, angle of attack and forces are relative to the
/// vehicle's air (its wind) and scaled by its table scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchFinalRow {
    /// Vehicle index.
    pub vehicle: usize,
    /// How its flight ended.
    pub status: VehicleStatus,
    /// Time of the state, s.
    pub t_s: f64,
    /// The state.
    pub state: SagittalState,
    /// Airspeed in the vehicle's air, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack in the vehicle's air, rad.
    pub aoa_rad: f64,
    /// Duty flown, percent.
    pub duty_pct: f64,
    /// Thrust, N.
    pub thrust_n: f64,
    /// Lift, N.
    pub lift_n: f64,
    /// Pitching moment, N m.
    pub moment_nm: f64,
    /// Look-ups outside the model's grid.
    pub out_of_grid_lookups: u64,
}

impl BatchFinalRow {
    /// Column names, in the order [`BatchFinalRow::write_csv`] writes them.
    pub const COLUMNS: [&'static str; 18] = [
        "vehicle",
        "status",
        "event_t_s",
        "t_s",
        "x_m",
        "z_m",
        "u_mps",
        "w_mps",
        "theta_deg",
        "q_dps",
        "airspeed_mps",
        "aoa_deg",
        "duty_pct",
        "thrust_n",
        "lift_n",
        "moment_nmm",
        "flight_path_deg",
        "out_of_grid_lookups",
    ];

    /// The row of vehicle `i` of `v`, in state `state` at `t_s`, flying `model` at
    /// `duty_pct`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        vehicle: usize,
        status: VehicleStatus,
        t_s: f64,
        state: SagittalState,
        model: &Vehicle,
        v: &BatchVehicle,
        duty_pct: f64,
        out_of_grid_lookups: u64,
    ) -> Self {
        let p = &v.params;
        let (wx, wz) = (p.wind_x_mps.unwrap_or(0.0), p.wind_z_mps.unwrap_or(0.0));
        let (sn, cs) = state.theta_rad.sin_cos();
        let ua = state.u_mps - (wx * cs + wz * sn);
        let wa = state.w_mps - (wx * sn - wz * cs);
        let aoa = wa.atan2(ua);
        let airspeed = ua.hypot(wa);
        let (f, _) = model.aero.forces(duty_pct, aoa, airspeed);
        Self {
            vehicle,
            status,
            t_s,
            state,
            airspeed_mps: airspeed,
            aoa_rad: aoa,
            duty_pct,
            thrust_n: f.thrust_n * p.thrust_scale.unwrap_or(1.0),
            lift_n: f.lift_n * p.lift_scale.unwrap_or(1.0),
            moment_nm: f.moment_nm * p.moment_scale.unwrap_or(1.0),
            out_of_grid_lookups,
        }
    }

    /// Appends the row, with its line end.
    pub fn write_csv(&self, s: &mut String) {
        let st = &self.state;
        let _ = writeln!(
            s,
            "{},{},{},{:.4},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.6},{:.4},{:.3},{:.6},{:.6},{:.5},{:.4},{}",
            self.vehicle,
            self.status.as_str(),
            event(&self.status),
            self.t_s,
            st.x_m,
            st.z_m,
            st.u_mps,
            st.w_mps,
            st.theta_rad.to_degrees(),
            st.q_radps.to_degrees(),
            self.airspeed_mps,
            self.aoa_rad.to_degrees(),
            self.duty_pct,
            self.thrust_n,
            self.lift_n,
            self.moment_nm * 1e3,
            (st.theta_rad - self.aoa_rad).to_degrees(),
            self.out_of_grid_lookups
        );
    }
}

/// One recorded sample of a sagittal vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchTrajectoryRow {
    /// Vehicle index.
    pub vehicle: usize,
    /// Time, s.
    pub t_s: f64,
    /// The state.
    pub state: SagittalState,
}

impl BatchTrajectoryRow {
    /// Column names, in the order [`BatchTrajectoryRow::write_csv`] writes them.
    pub const COLUMNS: [&'static str; 8] = [
        "vehicle",
        "t_s",
        "x_m",
        "z_m",
        "u_mps",
        "w_mps",
        "theta_deg",
        "q_dps",
    ];

    /// Appends the row, with its line end.
    pub fn write_csv(&self, out: &mut String) {
        let s = &self.state;
        let _ = writeln!(
            out,
            "{},{:.4},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4}",
            self.vehicle,
            self.t_s,
            s.x_m,
            s.z_m,
            s.u_mps,
            s.w_mps,
            s.theta_rad.to_degrees(),
            s.q_radps.to_degrees()
        );
    }
}

/// The final state of one 3-D vehicle: `simulate3d`'s columns with the vehicle, its
/// status and event time, and its look-ups outside the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Batch3dFinalRow {
    /// Vehicle index.
    pub vehicle: usize,
    /// How its flight ended.
    pub status: VehicleStatus,
    /// The final state as `simulate3d` writes it, in the vehicle's own air.
    pub sample: Sample3d,
    /// Look-ups outside the model's grid.
    pub out_of_grid_lookups: u64,
}

impl Batch3dFinalRow {
    /// Column names, in the order [`Batch3dFinalRow::write_csv`] writes them.
    pub fn columns() -> Vec<&'static str> {
        let mut c = vec!["vehicle", "status", "event_t_s"];
        c.extend(Sample3d::COLUMNS.iter().map(|c| c.name));
        c.push("out_of_grid_lookups");
        c
    }

    /// Appends the row, with its line end.
    pub fn write_csv(&self, s: &mut String) {
        let _ = write!(
            s,
            "{},{},{},",
            self.vehicle,
            self.status.as_str(),
            event(&self.status)
        );
        sample3d_values(s, &self.sample);
        let _ = writeln!(s, ",{}", self.out_of_grid_lookups);
    }
}

/// One recorded sample of a 3-D vehicle: its vehicle and `simulate3d`'s row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Batch3dTrajectoryRow {
    /// Vehicle index.
    pub vehicle: usize,
    /// The sample, in the vehicle's own air.
    pub sample: Sample3d,
}

impl Batch3dTrajectoryRow {
    /// Column names, in the order [`Batch3dTrajectoryRow::write_csv`] writes them.
    pub fn columns() -> Vec<&'static str> {
        let mut c = vec!["vehicle"];
        c.extend(Sample3d::COLUMNS.iter().map(|c| c.name));
        c
    }

    /// Appends the row, with its line end.
    pub fn write_csv(&self, s: &mut String) {
        let _ = write!(s, "{},", self.vehicle);
        sample3d_values(s, &self.sample);
        s.push('\n');
    }
}

/// The event time of a status, 4 decimals, empty while flying.
fn event(st: &VehicleStatus) -> String {
    st.event_t_s().map_or(String::new(), |t| format!("{t:.4}"))
}

/// A 3-D sample's values with [`Sample3d::COLUMNS`]' decimals, comma-separated.
fn sample3d_values(row: &mut String, s: &Sample3d) {
    for (i, (v, c)) in s.values().iter().zip(Sample3d::COLUMNS).enumerate() {
        if i > 0 {
            row.push(',');
        }
        let _ = write!(row, "{v:.*}", c.decimals);
    }
}

/// A header line of `columns`, with its line end.
pub fn header(columns: &[&str]) -> String {
    format!("{}\n", columns.join(","))
}
