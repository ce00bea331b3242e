//! The documented generator of the bundled, **reconstructed** H2Bird data set.
//!
//! The report's measurements are not public. This module rebuilds a data set with the
//! same grids, ranges and trends from two ingredients, both documented in
//! `docs/data.md`:
//!
//! 1. **Closed wings in moving air** (report Figures 2.2 to 2.4): a forward physical
//!    model. The folded wings, body and tail act as a flat plate of area
//!    [`H2BirdReconstruction::plate_area_m2`]: a normal force `q S C_N sin(alpha)` on
//!    -z_b, an axial skin-friction force `-q S C_A cos(alpha)` on x_b, and a pitch
//!    moment `q S c (C_m0 - C_ma sin(alpha - alpha_n))` whose slope is stabilising over
//!    the flight range. `q = rho V^2 / 2`.
//! 2. **Flapping wings in still air** (Figures 2.5 and 2.6): reconstructed by
//!    *inverting the trim equations*. For each duty node we take the equilibrium that
//!    the report's simulation reached (Figures 3.5 to 3.7, `SIM_EQUILIBRIA`) and solve
//!    for the flapping forces that make it an equilibrium of the corrected model
//!    (closed-wing table + flapping + the report's airspeed moment term); then we add a
//!    constant [`H2BirdReconstruction::tunnel_bias`], the part of the free-flight forces
//!    a fixed mount cannot see. The report's equilibrium shift removes that bias again,
//!    so the raw data are "nearly consistent" at the free-flight point and the shift
//!    stays small, while the raw model still shows the report's defects (a pitch moment
//!    that falls with airspeed, Figure 2.12).
//!
//! The free-flight reference (Figures 2.9 to 2.11) is a table read off those figures,
//! with the report's finding built in: the corrected simulation stays within 0.3 m/s
//! of it up to 85 % duty and departs above.

use crate::models::aero::Axis;
pub use crate::models::reference::FreeFlightPoint;

use crate::models::aero::ClosedWingTable;

use crate::models::aero::Correction;

use crate::models::aero::CorrectionStep;

use crate::models::aero::FlappingTable;

use crate::models::aero::Interpolation;

use crate::models::aero::OutOfGrid;

use crate::models::aero::RawAero;

use crate::models::aero::Table3;
use crate::models::sagittal::BodyParams;

/// Equilibria of the report's corrected simulation at the flapping-table duty nodes,
/// as `(duty %, airspeed m/s, angle of attack deg, pitch deg)`, read off Figures 3.5 to
/// 3.7 (50 and 60 % continue the trend; the report does not fly them).
pub const SIM_EQUILIBRIA: [(f64, f64, f64, f64); 6] = [
    (50.0, 1.12, 61.0, 52.0),
    (60.0, 1.17, 58.5, 52.5),
    (70.0, 1.22, 56.0, 53.0),
    (80.0, 1.28, 54.5, 53.0),
    (90.0, 1.27, 51.5, 53.5),
    (100.0, 1.15, 48.0, 55.0),
];

/// Free-flight equilibria `(duty %, airspeed m/s, angle of attack deg, pitch deg)`
/// following the report's Figures 2.9 to 2.11.
pub const FREE_FLIGHT: [(f64, f64, f64, f64); 7] = [
    (70.0, 1.00, 60.0, 47.5),
    (75.0, 1.10, 58.0, 49.0),
    (80.0, 1.20, 55.5, 51.0),
    (85.0, 1.30, 53.0, 53.0),
    (90.0, 1.65, 50.0, 53.5),
    (95.0, 1.85, 47.0, 54.0),
    (100.0, 2.10, 44.0, 54.0),
];

/// Parameters of the reconstruction. Every field has the value used for the bundled
/// data as its default.
#[derive(Debug, Clone, PartialEq)]
pub struct H2BirdReconstruction {
    /// Air density, kg/m^3. Default 1.2.
    pub air_density_kgm3: f64,
    /// Flat-plate reference area of the closed wings, body and tail, m^2. Default 0.0186
    /// (26.5 cm span by 7 cm chord).
    pub plate_area_m2: f64,
    /// Normal-force coefficient at 90 degrees, `C_N`. Default 1.8.
    pub normal_coefficient: f64,
    /// Axial (skin friction) coefficient at zero angle of attack, `C_A`. Default 0.5.
    pub axial_coefficient: f64,
    /// Reference length of the pitch moment, m. Default 0.08.
    pub moment_length_m: f64,
    /// Constant pitch-moment coefficient `C_m0`. Default -0.25.
    pub moment_coefficient_zero: f64,
    /// Pitch-stiffness amplitude `C_ma`. Default 1.0.
    pub moment_coefficient_slope: f64,
    /// Angle where the stiffness term vanishes, `alpha_n`, rad. Default 60 degrees.
    pub moment_neutral_aoa_rad: f64,
    /// What the fixed mount misses, added to every flapping node:
    /// `[thrust_n, lift_n, moment_nm]`. Default `[-0.004, -0.008, 0.0013]`.
    pub tunnel_bias: [f64; 3],
    /// Angle-of-attack nodes, degrees. Default -70 to 90 in 10-degree steps (report).
    pub aoa_nodes_deg: Vec<f64>,
    /// Airspeed nodes, m/s. Default 0 to 3 in 0.5 m/s steps (report).
    pub airspeed_nodes_mps: Vec<f64>,
    /// Mass properties used when inverting the trim equations.
    pub body: BodyParams,
}

impl Default for H2BirdReconstruction {
    fn default() -> Self {
        Self {
            air_density_kgm3: 1.2,
            plate_area_m2: 0.0186,
            normal_coefficient: 1.8,
            axial_coefficient: 0.5,
            moment_length_m: 0.08,
            moment_coefficient_zero: -0.25,
            moment_coefficient_slope: 1.0,
            moment_neutral_aoa_rad: 60f64.to_radians(),
            tunnel_bias: [-0.004, -0.008, 0.0013],
            aoa_nodes_deg: (0..17).map(|i| -70.0 + 10.0 * i as f64).collect(),
            airspeed_nodes_mps: (0..7).map(|i| 0.5 * i as f64).collect(),
            body: BodyParams::h2bird(),
        }
    }
}

/// The report's two corrections in the order that keeps the free-flight point an exact
/// equilibrium: the airspeed moment term first, then the shift (see
/// [`Correction::EquilibriumShift`]).
pub fn report_corrections() -> Vec<CorrectionStep> {
    let ff = FREE_FLIGHT[3];
    vec![
        CorrectionStep {
            name: "elevator-like airspeed moment term (report: 7 * windspeed / 3.0 N mm)".into(),
            enabled: true,
            correction: Correction::PitchMomentAirspeedTerm {
                moment_nm_at_reference: 0.007,
                reference_airspeed_mps: 3.0,
            },
        },
        CorrectionStep {
            name: "equilibrium shift to the free-flight point (85 %, 1.3 m/s, 53 deg)".into(),
            enabled: true,
            correction: Correction::EquilibriumShift {
                duty_pct: ff.0,
                airspeed_mps: ff.1,
                aoa_rad: ff.2.to_radians(),
                pitch_rad: ff.3.to_radians(),
            },
        },
    ]
}

impl H2BirdReconstruction {
    /// Closed-wing forces and moment at one flow condition: `[thrust_n, lift_n,
    /// moment_nm]`.
    pub fn closed_wing_at(&self, aoa_rad: f64, airspeed_mps: f64) -> [f64; 3] {
        let qs = 0.5 * self.air_density_kgm3 * airspeed_mps * airspeed_mps * self.plate_area_m2;
        let cm = self.moment_coefficient_zero
            - self.moment_coefficient_slope * (aoa_rad - self.moment_neutral_aoa_rad).sin();
        [
            -qs * self.axial_coefficient * aoa_rad.cos(),
            qs * self.normal_coefficient * aoa_rad.sin(),
            qs * self.moment_length_m * cm,
        ]
    }

    /// The closed-wing table on the report's grid.
    pub fn closed_wing(&self) -> ClosedWingTable {
        let aoa_rad: Vec<f64> = self.aoa_nodes_deg.iter().map(|d| d.to_radians()).collect();
        let mut values = Vec::with_capacity(aoa_rad.len() * self.airspeed_nodes_mps.len());
        for &a in &aoa_rad {
            for &v in &self.airspeed_nodes_mps {
                values.push(self.closed_wing_at(a, v));
            }
        }
        ClosedWingTable {
            aoa_rad,
            airspeed_mps: self.airspeed_nodes_mps.clone(),
            values,
        }
    }

    /// The flapping table: the inverted trim equations at [`SIM_EQUILIBRIA`] plus the
    /// tunnel bias. The closed-wing contribution is taken from the *interpolated* table,
    /// so the inversion is exact for the model the simulator actually uses.
    pub fn flapping(&self) -> FlappingTable {
        let closed = self.closed_wing();
        let interp = closed_wing_interpolator(&closed);
        let w = self.body.weight_n();
        let k_nm_per_mps = 0.007 / 3.0;
        let mut duty_pct = Vec::new();
        let mut values = Vec::new();
        for &(d, v, a_deg, th_deg) in &SIM_EQUILIBRIA {
            let c = interp.lookup([0.0, a_deg.to_radians(), v]).values;
            let th = th_deg.to_radians();
            duty_pct.push(d);
            values.push([
                w * th.sin() - c[0] + self.tunnel_bias[0],
                w * th.cos() - c[1] + self.tunnel_bias[1],
                -c[2] - k_nm_per_mps * v + self.tunnel_bias[2],
            ]);
        }
        FlappingTable { duty_pct, values }
    }

    /// Both raw tables.
    pub fn raw(&self) -> RawAero {
        RawAero {
            closed: self.closed_wing(),
            flapping: self.flapping(),
        }
    }

    /// The free-flight reference table.
    pub fn free_flight(&self) -> Vec<FreeFlightPoint> {
        FREE_FLIGHT
            .iter()
            .map(|&(d, v, a, t)| FreeFlightPoint {
                duty_pct: d,
                airspeed_mps: v,
                aoa_rad: a.to_radians(),
                pitch_rad: t.to_radians(),
            })
            .collect()
    }
}

fn closed_wing_interpolator(c: &ClosedWingTable) -> Table3 {
    let axes = [
        Axis::new("duty_pct", vec![0.0, 1.0], OutOfGrid::Clamp).expect("fixed axis"),
        Axis::new("aoa_rad", c.aoa_rad.clone(), OutOfGrid::Clamp).expect("generator grid"),
        Axis::new("airspeed_mps", c.airspeed_mps.clone(), OutOfGrid::Clamp)
            .expect("generator grid"),
    ];
    let mut vals = c.values.clone();
    vals.extend_from_slice(&c.values);
    Table3::new(axes, vals, Interpolation::Linear).expect("generator table")
}
