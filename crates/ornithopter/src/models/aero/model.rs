//! The combined aerodynamic model over (duty cycle, angle of attack, airspeed).

use serde::Serialize;

use crate::models::aero::corrections::apply_steps;

use crate::models::aero::corrections::AppliedCorrection;

use crate::models::aero::corrections::CorrectionStep;
use crate::models::aero::grid::Axis;
use crate::models::aero::grid::GridError;
use crate::models::aero::grid::Interpolation;
use crate::models::aero::grid::OutOfGrid;
use crate::models::aero::table::Table3;
use crate::models::aero::table::OUTSIDE_AXIS;
use crate::models::sagittal::AeroForces;
use crate::models::sagittal::BodyParams;

pub use crate::models::aero::error::{implausible, AeroError};

/// Closed, stationary wings in moving air (report Figures 2.2 to 2.4): body-frame
/// thrust and lift and the pitch moment over (angle of attack, airspeed).
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedWingTable {
    /// Angle-of-attack nodes, rad.
    pub aoa_rad: Vec<f64>,
    /// Airspeed nodes, m/s.
    pub airspeed_mps: Vec<f64>,
    /// `[thrust_n, lift_n, moment_nm]` per node, airspeed fastest.
    pub values: Vec<[f64; 3]>,
}

/// Flapping wings in still air (report Figures 2.5 and 2.6): thrust, lift and pitch
/// moment over duty cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct FlappingTable {
    /// Duty-cycle nodes, percent.
    pub duty_pct: Vec<f64>,
    /// `[thrust_n, lift_n, moment_nm]` per node.
    pub values: Vec<[f64; 3]>,
}

/// The two measured tables before they are combined.
#[derive(Debug, Clone, PartialEq)]
pub struct RawAero {
    /// Closed-wing table.
    pub closed: ClosedWingTable,
    /// Flapping table.
    pub flapping: FlappingTable,
}

/// Out-of-grid policies of the three axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, Default)]
pub struct Policies {
    /// Duty-cycle axis. Default clamp.
    pub duty: OutOfGrid,
    /// Angle-of-attack axis. Default clamp.
    pub aoa: OutOfGrid,
    /// Airspeed axis. Default clamp.
    pub airspeed: OutOfGrid,
}

impl RawAero {
    /// Adds the two tables on the product grid, as the report does: the flapping forces
    /// in still air plus the closed-wing forces at the flow condition.
    pub fn combine(&self, interpolation: Interpolation, p: Policies) -> Result<Table3, GridError> {
        let c = &self.closed;
        let f = &self.flapping;
        let (na, nv) = (c.aoa_rad.len(), c.airspeed_mps.len());
        if c.values.len() != na * nv {
            return Err(GridError::WrongSize {
                expected: na * nv,
                got: c.values.len(),
            });
        }
        if f.values.len() != f.duty_pct.len() {
            return Err(GridError::WrongSize {
                expected: f.duty_pct.len(),
                got: f.values.len(),
            });
        }
        let mut vals = Vec::with_capacity(f.duty_pct.len() * na * nv);
        for fv in &f.values {
            for cv in &c.values {
                vals.push([fv[0] + cv[0], fv[1] + cv[1], fv[2] + cv[2]]);
            }
        }
        Table3::new(
            [
                Axis::new("duty_pct", f.duty_pct.clone(), p.duty)?,
                Axis::new("aoa_rad", c.aoa_rad.clone(), p.aoa)?,
                Axis::new("airspeed_mps", c.airspeed_mps.clone(), p.airspeed)?,
            ],
            vals,
            interpolation,
        )
    }
}

/// How many look-ups fell outside each axis, below and above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct OutOfGridCounts {
    /// Look-ups with duty below / above the axis.
    pub duty: [u64; 2],
    /// Look-ups with angle of attack below / above the axis.
    pub aoa: [u64; 2],
    /// Look-ups with airspeed below / above the axis.
    pub airspeed: [u64; 2],
}

impl OutOfGridCounts {
    /// Total out-of-grid look-ups (a look-up outside two axes counts twice).
    pub fn total(&self) -> u64 {
        self.duty
            .iter()
            .chain(&self.aoa)
            .chain(&self.airspeed)
            .sum()
    }

    /// Adds one look-up's flags.
    #[inline]
    pub fn record(&mut self, outside: u8, x: [f64; 3], model: &AeroModel) {
        if outside == 0 {
            return;
        }
        let axes = model.table.axes();
        let slots = [&mut self.duty, &mut self.aoa, &mut self.airspeed];
        for (k, slot) in slots.into_iter().enumerate() {
            if outside & OUTSIDE_AXIS[k] != 0 {
                let hi = x[k] > axes[k].max();
                slot[hi as usize] += 1;
            }
        }
    }
}

/// Derivatives of thrust, lift and moment with respect to the look-up coordinates; each
/// field holds `(dT, dL, dM)` per unit of its coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ForceGradient {
    /// Per percent of duty cycle (N/%, N/%, N m/%).
    pub d_duty: AeroForces,
    /// Per radian of angle of attack (N/rad, N/rad, N m/rad).
    pub d_aoa: AeroForces,
    /// Per m/s of airspeed (N s/m, N s/m, N s).
    pub d_airspeed: AeroForces,
}

/// The effective aerodynamic model: the table the simulator looks up, plus the record of
/// how it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct AeroModel {
    table: Table3,
    applied: Vec<AppliedCorrection>,
}

impl AeroModel {
    /// Combines the raw tables and applies the enabled correction steps in order.
    pub fn from_raw(
        raw: &RawAero,
        steps: &[CorrectionStep],
        body: &BodyParams,
        interpolation: Interpolation,
        policies: Policies,
    ) -> Result<Self, AeroError> {
        let mut table = raw.combine(interpolation, policies)?;
        if let Some(e) = implausible(&table) {
            return Err(AeroError::Implausible(format!(
                "the combined raw tables have {e}"
            )));
        }
        let vals = table.values();
        for (c, name) in ["thrust", "lift", "pitch moment"].iter().enumerate() {
            if vals.len() > 1 && vals.iter().all(|v| (v[c] - vals[0][c]).abs() <= 1e-12) {
                return Err(AeroError::Implausible(format!(
                    "the combined raw tables give the same {name} ({:.3e}) at every node: they carry no aerodynamics (were the trials tared against themselves?)",
                    vals[0][c]
                )));
            }
        }
        let applied = apply_steps(&mut table, steps, body)?;
        Ok(Self { table, applied })
    }

    /// Wraps an already-effective table (e.g. a long-form export edited by hand).
    pub fn from_effective(table: Table3) -> Self {
        Self {
            table,
            applied: Vec::new(),
        }
    }

    /// The effective table (duty_pct, aoa_rad, airspeed_mps) -> (N, N, N m).
    pub fn table(&self) -> &Table3 {
        &self.table
    }

    /// The correction steps as they were applied.
    pub fn applied_corrections(&self) -> &[AppliedCorrection] {
        &self.applied
    }

    /// The axes' out-of-grid policies.
    pub fn policies(&self) -> Policies {
        let a = self.table.axes();
        Policies {
            duty: a[0].policy(),
            aoa: a[1].policy(),
            airspeed: a[2].policy(),
        }
    }

    /// Forces and moment at a flight condition, and the out-of-grid flags of the look-up
    /// (bit 0 duty, bit 1 angle of attack, bit 2 airspeed).
    #[inline]
    pub fn forces(&self, duty_pct: f64, aoa_rad: f64, airspeed_mps: f64) -> (AeroForces, u8) {
        let r = self.table.lookup([duty_pct, aoa_rad, airspeed_mps]);
        (
            AeroForces {
                thrust_n: r.values[0],
                lift_n: r.values[1],
                moment_nm: r.values[2],
            },
            r.outside,
        )
    }

    /// Forces and moment at a flight condition with their exact derivatives with
    /// respect to the three look-up coordinates (see [`Table3::lookup_with_gradient`]),
    /// and the out-of-grid flags.
    pub fn forces_with_gradient(
        &self,
        duty_pct: f64,
        aoa_rad: f64,
        airspeed_mps: f64,
    ) -> (AeroForces, ForceGradient, u8) {
        let (r, g) = self
            .table
            .lookup_with_gradient([duty_pct, aoa_rad, airspeed_mps]);
        let col = |k: usize| AeroForces {
            thrust_n: g[0][k],
            lift_n: g[1][k],
            moment_nm: g[2][k],
        };
        (
            AeroForces {
                thrust_n: r.values[0],
                lift_n: r.values[1],
                moment_nm: r.values[2],
            },
            ForceGradient {
                d_duty: col(0),
                d_aoa: col(1),
                d_airspeed: col(2),
            },
            r.outside,
        )
    }

    /// The flags of a look-up whose axis policy is [`OutOfGrid::Error`].
    #[inline]
    pub fn error_axes(&self, outside: u8) -> u8 {
        let mut e = 0;
        for (k, a) in self.table.axes().iter().enumerate() {
            if a.policy() == OutOfGrid::Error {
                e |= outside & OUTSIDE_AXIS[k];
            }
        }
        e
    }

    /// Grid coordinates `(duty_pct, aoa_rad, airspeed_mps)` of every node with its
    /// values `[thrust_n, lift_n, moment_nm]`, in table order.
    pub fn nodes(&self) -> impl Iterator<Item = ([f64; 3], [f64; 3])> + '_ {
        let a = self.table.axes();
        let (n0, n1, n2) = (a[0].len(), a[1].len(), a[2].len());
        (0..n0).flat_map(move |i| {
            (0..n1).flat_map(move |j| {
                (0..n2).map(move |k| {
                    (
                        self.table.node(i, j, k),
                        self.table.values()[self.table.flat(i, j, k)],
                    )
                })
            })
        })
    }
}
