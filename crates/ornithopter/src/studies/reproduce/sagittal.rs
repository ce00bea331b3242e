//! The data of `reproduce`'s sagittal chapters (the report's Chapters 2 and 3): the
//! model's tables over its grid ([`ModelTables`]), and the open-loop flights of the
//! report's duty cycles against the free-flight reference ([`OpenLoop`]), with the rows
//! of every table these chapters write and the chapter's summary.

use serde::Serialize;
use thiserror::Error;

use crate::analysis::envelope::TrimInFileUnits;
use crate::analysis::trim::solve_trim;
use crate::analysis::trim::TrimPoint;
use crate::models::aero::AeroError;
use crate::models::aero::AeroModel;
use crate::models::aero::Correction;
use crate::models::aero::FlappingTable;
use crate::models::aero::RawAero;
use crate::models::reference::FreeFlightPoint;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::pipeline::LoadedModel;
use crate::sim::SimConfig;
use crate::sim::SimError;
use crate::studies::reproduce::cells::report_rows;
use crate::studies::sweep::net_loads;
use crate::studies::sweep::net_loads_at_free_flight;
use crate::studies::sweep::open_loop_sweep;
use crate::studies::sweep::report_duties_pct;
use crate::studies::sweep::SweepFlight;

/// Why a sagittal chapter's data cannot be computed.
#[derive(Debug, Error)]
pub enum SagittalError {
    /// A model (the closed wings alone, or a correction stage) cannot be made.
    #[error(transparent)]
    Aero(#[from] AeroError),
    /// An open-loop flight failed.
    #[error("open-loop sweep")]
    Sweep(#[source] SimError),
}

/// Duty cycle of the pitch-moment figures of the corrections (report Figures 2.12 to
/// 2.16), percent.
pub const MOMENT_DUTY_PCT: f64 = 85.0;
/// Angle of attack of the pitch-moment curves (report Figures 2.12, 2.13), degrees.
pub const MOMENT_AOA_DEG: f64 = 53.0;

/// A quantity over a model's grid: `values[i][j]` at angle of attack `aoa_deg[i]` and
/// airspeed `airspeed_mps[j]` (the grid's nodes).
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Airspeed nodes, m/s.
    pub airspeed_mps: Vec<f64>,
    /// Angle-of-attack nodes, degrees.
    pub aoa_deg: Vec<f64>,
    /// The quantity, one row per angle of attack.
    pub values: Vec<Vec<f64>>,
}

impl Surface {
    /// `f(aoa_rad, airspeed_mps)` on `model`'s angle-of-attack and airspeed nodes.
    fn of(model: &AeroModel, f: impl Fn(f64, f64) -> f64) -> Self {
        let axes = model.table().axes();
        let airspeed_mps = axes[2].nodes().to_vec();
        let aoa_rad = axes[1].nodes();
        Surface {
            values: aoa_rad
                .iter()
                .map(|&a| airspeed_mps.iter().map(|&v| f(a, v)).collect())
                .collect(),
            aoa_deg: aoa_rad.iter().map(|a| a.to_degrees()).collect(),
            airspeed_mps,
        }
    }

    /// `(aoa_deg, airspeed_mps, value)` of every node, angle of attack outermost.
    fn cells(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.aoa_deg.iter().zip(&self.values).flat_map(|(&a, row)| {
            self.airspeed_mps
                .iter()
                .zip(row)
                .map(move |(&v, &z)| (a, v, z))
        })
    }
}

/// A row of `closed_wing_world.csv`: the closed wings' loads in world axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedWingRow {
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Wind speed, m/s.
    pub airspeed_mps: f64,
    /// Horizontal force, N.
    pub horizontal_force_n: f64,
    /// Vertical force (weight absent), N.
    pub vertical_force_n: f64,
    /// Pitch moment, N mm.
    pub moment_nmm: f64,
}

/// A row of `flapping.csv`: the flapping wings in still air.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlappingRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Thrust, N.
    pub thrust_n: f64,
    /// Lift, N.
    pub lift_n: f64,
    /// Pitch moment, N mm.
    pub moment_nmm: f64,
}

/// A row of `free_flight.csv`: one free-flight equilibrium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
}

/// A row of `pitch_moment_85pct_53deg.csv`: the pitch moment at 85 % and 53 degrees
/// against wind speed, before and after the corrections.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentCurveRow {
    /// Wind speed, m/s.
    pub airspeed_mps: f64,
    /// Uncorrected pitch moment, N mm.
    pub original_moment_nmm: f64,
    /// Pitch moment with every correction, N mm.
    pub adjusted_moment_nmm: f64,
}

/// A row of `pitch_moment_stages_85pct.csv`: the pitch moment at 85 % after each stage
/// of the corrections.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentStagesRow {
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Wind speed, m/s.
    pub airspeed_mps: f64,
    /// No correction, N mm.
    pub initial_moment_nmm: f64,
    /// The equilibrium shift alone, N mm.
    pub shifted_moment_nmm: f64,
    /// Every correction, N mm.
    pub final_moment_nmm: f64,
}

/// A row of `open_loop_flights.csv`: one sample of an open-loop flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLoopRow {
    /// Duty cycle of the flight, percent.
    pub duty_pct: f64,
    /// Time, s.
    pub t_s: f64,
    /// Forward position, m.
    pub x_m: f64,
    /// Height, m.
    pub z_m: f64,
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
}

/// A row of `steady_state.csv`: a flight's steady state against free flight (empty
/// cells where free flight has no point at that duty).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Simulated airspeed, m/s.
    pub sim_airspeed_mps: f64,
    /// Simulated angle of attack, degrees.
    pub sim_aoa_deg: f64,
    /// Simulated pitch, degrees.
    pub sim_pitch_deg: f64,
    /// Free-flight airspeed, m/s.
    pub free_flight_airspeed_mps: f64,
    /// Free-flight angle of attack, degrees.
    pub free_flight_aoa_deg: f64,
    /// Free-flight pitch, degrees.
    pub free_flight_pitch_deg: f64,
}

/// A row of `equilibrium_loads.csv`: the net loads at the free-flight and at the
/// simulated equilibrium of one duty cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadsRow {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Horizontal force at the free-flight equilibrium, N.
    pub free_flight_horizontal_n: f64,
    /// Vertical force minus weight there, N.
    pub free_flight_vertical_net_n: f64,
    /// Pitch moment there, N mm.
    pub free_flight_moment_nmm: f64,
    /// Horizontal force at the simulated equilibrium, N.
    pub sim_horizontal_n: f64,
    /// Vertical force minus weight there, N.
    pub sim_vertical_net_n: f64,
    /// Pitch moment there, N mm.
    pub sim_moment_nmm: f64,
}

report_rows! {
    ClosedWingRow { aoa_deg, airspeed_mps, horizontal_force_n, vertical_force_n, moment_nmm }
    FlappingRow { duty_pct, thrust_n, lift_n, moment_nmm }
    ReferenceRow { duty_pct, airspeed_mps, aoa_deg, pitch_deg }
    MomentCurveRow { airspeed_mps, original_moment_nmm, adjusted_moment_nmm }
    MomentStagesRow { aoa_deg, airspeed_mps, initial_moment_nmm, shifted_moment_nmm, final_moment_nmm }
    OpenLoopRow { duty_pct, t_s, x_m, z_m, airspeed_mps, aoa_deg, pitch_deg }
    SteadyRow {
        duty_pct, sim_airspeed_mps, sim_aoa_deg, sim_pitch_deg,
        free_flight_airspeed_mps, free_flight_aoa_deg, free_flight_pitch_deg
    }
    LoadsRow {
        duty_pct, free_flight_horizontal_n, free_flight_vertical_net_n, free_flight_moment_nmm,
        sim_horizontal_n, sim_vertical_net_n, sim_moment_nmm
    }
}

/// The tables of a model built from the raw tunnel tables (report Chapter 2).
#[derive(Debug, Clone, PartialEq)]
pub struct RawTables {
    /// The closed wings' horizontal force in world axes, N.
    pub closed_horizontal_n: Surface,
    /// Their vertical force in world axes (weight absent), N.
    pub closed_vertical_n: Surface,
    /// Their pitch moment, N mm.
    pub closed_moment_nmm: Surface,
    /// The three closed-wing quantities at every node.
    pub closed_wing: Vec<ClosedWingRow>,
    /// The flapping table.
    pub flapping: Vec<FlappingRow>,
    /// Pitch moment at 85 % and 53 degrees from 0 to 3 m/s, before and after the
    /// corrections.
    pub moment_curve: Vec<MomentCurveRow>,
    /// Total pitch moment at 85 % with no correction, the equilibrium shift alone and
    /// every correction, N mm.
    pub moment_stages_nmm: [Surface; 3],
    /// The three stages at every node.
    pub moment_stages: Vec<MomentStagesRow>,
}

/// The data of the report's Chapter 2.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelTables {
    /// The raw tables' figures; `None` for a model loaded from an effective table.
    pub raw: Option<RawTables>,
    /// The free-flight reference.
    pub free_flight: Vec<ReferenceRow>,
}

impl ModelTables {
    /// The tables of `m` and the free-flight reference `ff`.
    pub fn of(m: &LoadedModel, ff: &[FreeFlightPoint]) -> Result<Self, SagittalError> {
        Ok(ModelTables {
            raw: m.raw.as_ref().map(|raw| raw_tables(m, raw)).transpose()?,
            free_flight: ff
                .iter()
                .map(|p| ReferenceRow {
                    duty_pct: p.duty_pct,
                    airspeed_mps: p.airspeed_mps,
                    aoa_deg: p.aoa_rad.to_degrees(),
                    pitch_deg: p.pitch_rad.to_degrees(),
                })
                .collect(),
        })
    }
}

fn raw_tables(m: &LoadedModel, raw: &RawAero) -> Result<RawTables, SagittalError> {
    // The closed wings alone: a flapping table of zeros over a dummy duty axis.
    let closed = AeroModel::from_raw(
        &RawAero {
            closed: raw.closed.clone(),
            flapping: FlappingTable {
                duty_pct: vec![0.0, 1.0],
                values: vec![[0.0; 3]; 2],
            },
        },
        &[],
        &m.body,
        m.interpolation,
        m.policies,
    )?;
    // In the tunnel the body axis is pitched by the angle of attack against a
    // horizontal wind, so world components use theta = alpha.
    let world = |a: f64, v: f64| {
        let (f, _) = closed.forces(0.0, a, v);
        let (s, c) = a.sin_cos();
        (
            f.thrust_n * c - f.lift_n * s,
            f.thrust_n * s + f.lift_n * c,
            f.moment_nm * 1e3,
        )
    };
    let closed_horizontal_n = Surface::of(&closed, |a, v| world(a, v).0);
    // The table's loads at each node's angle as written (degrees back to radians).
    let closed_wing = closed_horizontal_n
        .cells()
        .map(|(aoa_deg, airspeed_mps, _)| {
            let w = world(aoa_deg.to_radians(), airspeed_mps);
            ClosedWingRow {
                aoa_deg,
                airspeed_mps,
                horizontal_force_n: w.0,
                vertical_force_n: w.1,
                moment_nmm: w.2,
            }
        })
        .collect();
    let fl = &raw.flapping;
    let flapping = fl
        .duty_pct
        .iter()
        .zip(&fl.values)
        .map(|(&duty_pct, v)| FlappingRow {
            duty_pct,
            thrust_n: v[0],
            lift_n: v[1],
            moment_nmm: v[2] * 1e3,
        })
        .collect();

    let shift_only = |i: usize| {
        matches!(
            m.corrections[i].correction,
            Correction::EquilibriumShift { .. }
        )
    };
    let stage = |keep: &dyn Fn(usize) -> bool| -> Result<AeroModel, AeroError> {
        m.stage(keep).unwrap_or_else(|| Ok(m.aero.clone()))
    };
    let initial = stage(&|_| false)?;
    let shifted = stage(&shift_only)?;
    let finale = &m.aero;
    let (d, a) = (MOMENT_DUTY_PCT, MOMENT_AOA_DEG.to_radians());
    let moment = |mm: &AeroModel, a: f64, v: f64| mm.forces(d, a, v).0.moment_nm * 1e3;
    let moment_curve = (0..=60)
        .map(|i| {
            let v = i as f64 * 0.05;
            MomentCurveRow {
                airspeed_mps: v,
                original_moment_nmm: moment(&initial, a, v),
                adjusted_moment_nmm: moment(finale, a, v),
            }
        })
        .collect();
    let moment_stages_nmm =
        [&initial, &shifted, finale].map(|mm| Surface::of(mm, |a, v| moment(mm, a, v)));
    let [s0, s1, s2] = &moment_stages_nmm;
    let moment_stages = s0
        .cells()
        .zip(s1.cells())
        .zip(s2.cells())
        .map(
            |(((aoa_deg, airspeed_mps, z0), (_, _, z1)), (_, _, z2))| MomentStagesRow {
                aoa_deg,
                airspeed_mps,
                initial_moment_nmm: z0,
                shifted_moment_nmm: z1,
                final_moment_nmm: z2,
            },
        )
        .collect();
    Ok(RawTables {
        closed_vertical_n: Surface::of(&closed, |a, v| world(a, v).1),
        closed_moment_nmm: Surface::of(&closed, |a, v| world(a, v).2),
        closed_horizontal_n,
        closed_wing,
        flapping,
        moment_curve,
        moment_stages_nmm,
        moment_stages,
    })
}

/// The report's open-loop flights (Chapter 3): every report duty cycle flown from the
/// report's initial condition, against the free-flight reference.
#[derive(Debug, Clone)]
pub struct OpenLoop {
    /// The flights, by increasing duty.
    pub flights: Vec<SweepFlight>,
    /// The trim at each flight's duty, where one exists.
    pub trims: Vec<Option<TrimPoint>>,
    /// Every sample of every flight.
    pub paths: Vec<OpenLoopRow>,
    /// Each flight's steady state against free flight.
    pub steady: Vec<SteadyRow>,
    /// The net loads at each duty's free-flight and simulated equilibria.
    pub loads: Vec<LoadsRow>,
    free_flight: Vec<FreeFlightPoint>,
}

/// The free-flight point at `duty_pct`, if the reference has one.
fn reference_at(ff: &[FreeFlightPoint], duty_pct: f64) -> Option<&FreeFlightPoint> {
    ff.iter().find(|p| (p.duty_pct - duty_pct).abs() < 1e-9)
}

impl OpenLoop {
    /// The duty cycles of the report flown with `m`'s vehicle, against `ff`.
    pub fn fly(m: &LoadedModel, ff: &[FreeFlightPoint]) -> Result<Self, SagittalError> {
        let vehicle = Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        };
        let duties = report_duties_pct();
        let flights = open_loop_sweep(
            &vehicle,
            &duties,
            SagittalState::report_initial(),
            &SimConfig::default(),
        )
        .map_err(SagittalError::Sweep)?;
        let trims = duties
            .iter()
            .map(|&d| solve_trim(&vehicle, d).ok())
            .collect();
        let paths = flights
            .iter()
            .flat_map(|f| {
                f.outcome.samples.iter().map(|s| OpenLoopRow {
                    duty_pct: f.duty_pct,
                    t_s: s.t_s,
                    x_m: s.state.x_m,
                    z_m: s.state.z_m,
                    airspeed_mps: s.state.airspeed_mps(),
                    aoa_deg: s.state.aoa_rad().to_degrees(),
                    pitch_deg: s.state.theta_rad.to_degrees(),
                })
            })
            .collect();
        let steady = flights
            .iter()
            .map(|f| {
                let s = f.steady;
                let p = reference_at(ff, f.duty_pct);
                SteadyRow {
                    duty_pct: f.duty_pct,
                    sim_airspeed_mps: s.airspeed_mps,
                    sim_aoa_deg: s.aoa_rad.to_degrees(),
                    sim_pitch_deg: s.pitch_rad.to_degrees(),
                    free_flight_airspeed_mps: p.map_or(f64::NAN, |p| p.airspeed_mps),
                    free_flight_aoa_deg: p.map_or(f64::NAN, |p| p.aoa_rad.to_degrees()),
                    free_flight_pitch_deg: p.map_or(f64::NAN, |p| p.pitch_rad.to_degrees()),
                }
            })
            .collect();
        let at_ff = net_loads_at_free_flight(&vehicle, ff);
        let loads = flights
            .iter()
            .map(|f| {
                let s = net_loads(
                    &vehicle,
                    f.duty_pct,
                    f.steady.aoa_rad,
                    f.steady.airspeed_mps,
                    f.steady.pitch_rad,
                );
                let p = at_ff
                    .iter()
                    .find(|p| (p.duty_pct - s.duty_pct).abs() < 1e-9);
                LoadsRow {
                    duty_pct: s.duty_pct,
                    free_flight_horizontal_n: p.map_or(f64::NAN, |p| p.horizontal_n),
                    free_flight_vertical_net_n: p.map_or(f64::NAN, |p| p.vertical_net_n),
                    free_flight_moment_nmm: p.map_or(f64::NAN, |p| p.moment_nm * 1e3),
                    sim_horizontal_n: s.horizontal_n,
                    sim_vertical_net_n: s.vertical_net_n,
                    sim_moment_nmm: s.moment_nm * 1e3,
                }
            })
            .collect();
        Ok(OpenLoop {
            flights,
            trims,
            paths,
            steady,
            loads,
            free_flight: ff.to_vec(),
        })
    }

    /// Largest |simulated - free-flight| steady speed over the duties in `lo..=hi`, m/s
    /// (0 where free flight has none).
    pub fn max_speed_error_mps(&self, lo: f64, hi: f64) -> f64 {
        self.flights
            .iter()
            .filter(|f| f.duty_pct >= lo && f.duty_pct <= hi)
            .filter_map(|f| {
                reference_at(&self.free_flight, f.duty_pct)
                    .map(|p| (f.steady.airspeed_mps - p.airspeed_mps).abs())
            })
            .fold(0.0_f64, f64::max)
    }

    /// The chapter's entry of `summary.json` for model `m` (its `uncertainty` and `note`
    /// are the front end's).
    pub fn summary<'a>(&'a self, m: &'a LoadedModel) -> SagittalSummary<'a> {
        let duty_cycles = self
            .flights
            .iter()
            .zip(&self.trims)
            .map(|(f, t)| {
                let s = f.steady;
                let reference = reference_at(&self.free_flight, f.duty_pct);
                DutySummary {
                    duty_pct: f.duty_pct,
                    simulated: SimulatedSteady {
                        airspeed_mps: s.airspeed_mps,
                        aoa_deg: s.aoa_rad.to_degrees(),
                        pitch_deg: s.pitch_rad.to_degrees(),
                        flight_path_deg: s.flight_path_rad.to_degrees(),
                        settled: s.settled,
                        airspeed_spread_mps: s.airspeed_spread_mps,
                        out_of_grid_lookups: f.outcome.out_of_grid.total(),
                    },
                    free_flight: reference.map(|p| ReferenceSummary {
                        airspeed_mps: p.airspeed_mps,
                        aoa_deg: p.aoa_rad.to_degrees(),
                        pitch_deg: p.pitch_rad.to_degrees(),
                    }),
                    speed_error_mps: reference.map(|p| s.airspeed_mps - p.airspeed_mps),
                    aoa_error_deg: reference.map(|p| (s.aoa_rad - p.aoa_rad).to_degrees()),
                    pitch_error_deg: reference.map(|p| (s.pitch_rad - p.pitch_rad).to_degrees()),
                    trim: t.as_ref().map(TrimInFileUnits::from),
                }
            })
            .collect();
        SagittalSummary {
            model: ModelSummary {
                name: &m.name,
                path: &m.path,
                reconstructed: m.reconstructed,
                source: &m.source,
            },
            initial_condition: InitialCondition::REPORT,
            duty_cycles,
            findings: Findings {
                max_speed_error_up_to_85_pct_mps: self.max_speed_error_mps(0.0, 85.0),
                max_speed_error_above_85_pct_mps: self.max_speed_error_mps(85.0 + 1e-9, 100.0),
                all_flights_settled: self.flights.iter().all(|f| f.steady.settled),
            },
        }
    }
}

/// The sagittal chapters' entry of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SagittalSummary<'a> {
    /// The model flown.
    pub model: ModelSummary<'a>,
    /// Where every flight starts.
    pub initial_condition: InitialCondition,
    /// One entry per duty cycle.
    pub duty_cycles: Vec<DutySummary<'a>>,
    /// How far the flights land from free flight.
    pub findings: Findings,
}

/// The model of a summary.
#[derive(Debug, Clone, Serialize)]
pub struct ModelSummary<'a> {
    /// Its name.
    pub name: &'a str,
    /// Its file.
    pub path: &'a std::path::Path,
    /// True for reconstructed data.
    pub reconstructed: bool,
    /// Where its data come from.
    pub source: &'a str,
}

/// The report's initial condition and step, as `summary.json` states them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InitialCondition {
    /// Forward speed, m/s.
    pub vx_mps: f64,
    /// Vertical speed, m/s.
    pub vz_mps: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Flight time, s.
    pub duration_s: f64,
    /// Integration step, s.
    pub step_s: f64,
}

impl InitialCondition {
    /// [`SagittalState::report_initial`] and [`SimConfig::default`] in round numbers.
    pub const REPORT: Self = InitialCondition {
        vx_mps: 0.85,
        vz_mps: 0.0,
        pitch_deg: 40.0,
        duration_s: 15.0,
        step_s: 0.001,
    };
}

/// One duty cycle of a summary.
#[derive(Debug, Clone, Serialize)]
pub struct DutySummary<'a> {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// The flight's steady state.
    pub simulated: SimulatedSteady,
    /// The free-flight equilibrium, if there is one at this duty.
    pub free_flight: Option<ReferenceSummary>,
    /// Simulated minus free-flight speed, m/s.
    pub speed_error_mps: Option<f64>,
    /// Simulated minus free-flight angle of attack, degrees.
    pub aoa_error_deg: Option<f64>,
    /// Simulated minus free-flight pitch, degrees.
    pub pitch_error_deg: Option<f64>,
    /// The trim, if one exists.
    pub trim: Option<TrimInFileUnits<'a>>,
}

/// A flight's steady state in a summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimulatedSteady {
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Flight-path angle, degrees.
    pub flight_path_deg: f64,
    /// Whether the flight settled.
    pub settled: bool,
    /// Peak-to-peak airspeed over the steady window, m/s.
    pub airspeed_spread_mps: f64,
    /// Out-of-grid look-ups over the flight.
    pub out_of_grid_lookups: u64,
}

/// A free-flight equilibrium in a summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceSummary {
    /// Airspeed, m/s.
    pub airspeed_mps: f64,
    /// Angle of attack, degrees.
    pub aoa_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
}

/// The summary's findings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Findings {
    /// Largest steady-speed error up to 85 % duty, m/s.
    pub max_speed_error_up_to_85_pct_mps: f64,
    /// Largest steady-speed error above 85 % duty, m/s.
    pub max_speed_error_above_85_pct_mps: f64,
    /// Whether every flight settled.
    pub all_flights_settled: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_rows::csv_text;
    use crate::pipeline::load_model;

    fn bundled() -> LoadedModel {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/h2bird/model.toml");
        load_model(&path).expect("the bundled model loads")
    }

    #[test]
    fn the_initial_condition_stated_is_the_one_flown() {
        let s = SagittalState::report_initial();
        let c = InitialCondition::REPORT;
        assert!((s.theta_rad.to_degrees() - c.pitch_deg).abs() < 1e-12);
        assert!((s.airspeed_mps() - c.vx_mps).abs() < 1e-12);
        let cfg = SimConfig::default();
        assert_eq!(cfg.duration_s, c.duration_s);
        assert!(matches!(
            cfg.integrator,
            crate::integrate::Integrator::Rk4 { step_s } if step_s == c.step_s
        ));
    }

    #[test]
    fn the_model_tables_cover_the_grid_and_end_at_the_model_flown() {
        let m = bundled();
        let ff = m.free_flight.clone().expect("bundled free flight");
        let t = ModelTables::of(&m, &ff).unwrap();
        assert_eq!(t.free_flight.len(), ff.len());
        let raw = t.raw.expect("the bundled model has raw tables");
        let g = &raw.closed_horizontal_n;
        assert_eq!(
            raw.closed_wing.len(),
            g.aoa_deg.len() * g.airspeed_mps.len()
        );
        assert_eq!(raw.moment_stages.len(), raw.closed_wing.len());
        assert_eq!(raw.moment_curve.len(), 61);
        assert!((raw.moment_curve[60].airspeed_mps - 3.0).abs() < 1e-12);
        // The table's rows are the figures' nodes, and the last stage is the model flown.
        for (r, (a, v, z)) in raw.closed_wing.iter().zip(g.cells()) {
            assert_eq!((r.aoa_deg, r.airspeed_mps), (a, v));
            assert!((r.horizontal_force_n - z).abs() < 1e-12);
        }
        for r in &raw.moment_stages {
            let (f, _) = m
                .aero
                .forces(MOMENT_DUTY_PCT, r.aoa_deg.to_radians(), r.airspeed_mps);
            assert!((r.final_moment_nmm - f.moment_nm * 1e3).abs() < 1e-9);
        }
        let text = csv_text(&raw.flapping).unwrap();
        assert!(text.starts_with("duty_pct,thrust_n,lift_n,moment_nmm\n"));
    }

    #[test]
    fn the_open_loop_flights_fly_every_report_duty_for_fifteen_seconds() {
        let m = bundled();
        let ff = m.free_flight.clone().expect("bundled free flight");
        let o = OpenLoop::fly(&m, &ff).unwrap();
        assert_eq!(o.flights.len(), 7);
        assert_eq!(o.steady.len(), 7);
        assert_eq!(o.loads.len(), 7);
        let per_flight = o.flights[0].outcome.samples.len();
        assert_eq!(o.paths.len(), 7 * per_flight);
        assert!((o.paths[per_flight - 1].t_s - 15.0).abs() < 1e-9);
        // A simulated equilibrium carries no net pitch moment.
        for l in &o.loads {
            assert!(l.sim_moment_nmm.abs() < 0.05, "{l:?}");
        }
        let s = o.summary(&m);
        assert!(s.findings.max_speed_error_up_to_85_pct_mps < 0.3);
        let v = serde_json::to_value(&s).unwrap();
        assert_eq!(v["duty_cycles"].as_array().unwrap().len(), 7);
        assert_eq!(v["initial_condition"]["pitch_deg"], 40.0);
    }
}
