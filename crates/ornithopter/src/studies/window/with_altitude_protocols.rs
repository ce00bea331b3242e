//! The report's front and edge hand-launch protocols flown in 3-D and, on the same starts
//! and seeds, in the yaw plane, as a user asks for them (`ornithopter window3d
//! protocols`): [`Window3dProtocolsRequest::check`] checks every value and builds the
//! study; [`Window3dProtocols::run`] flies the shard's launches.
//!
//! The study is `repeats` batches of each protocol: for every repeat the front batch
//! (seed `seed + k`) then the edge batch (seed `seed + 1 + k`), its launches numbered in
//! that order, so a shard's rows carry global launch numbers. The request serialises as
//! a shard sidecar's `settings`, and a merge deserialises them back into it.

use std::collections::BTreeMap;

use crate::limits::MAX_BATCH_STEPS;
use crate::sim::batch::BatchMath;
use crate::sim::request3d::RequestError;
use crate::studies::shard::Shard;
use crate::studies::window::protocol_starts::edge_protocol_starts3d;
use crate::studies::window::protocol_starts::front_protocol_starts;
use crate::studies::window::trials::protocol_trials;
use crate::studies::window::trials::Select;
use crate::studies::window::with_altitude::Window3dBatch;
use crate::studies::window::with_altitude::Window3dSim;
use crate::studies::window::with_altitude::OUTCOME3D_REASONS;
use crate::studies::window::with_altitude_request::steps_per_flight;
use crate::studies::window::with_altitude_request::Window3dRequestError;
use crate::studies::window::with_altitude_request::Window3dSource;
use crate::studies::window::yaw_plane::OUTCOME_REASONS;

/// The protocols' names, in study order.
pub const PROTOCOL_NAMES: [&str; 2] = ["front", "edge"];
/// A shard CSV's header after the index column.
pub const PROTOCOLS_HEADER: &str = "protocol,batch,seed,outcome_3d,outcome_2d";
/// Launches of the edge protocol the limits count before the scenario gives them.
const EDGE_LAUNCHES_BUDGET: u64 = 60;

/// The protocols as asked for. Field names and values are those of a shard sidecar's
/// `settings`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Window3dProtocolsRequest {
    /// Launches of the front protocol, 1 to 100 000.
    pub front_launches: u64,
    /// Batches of each protocol, 1 to 1000.
    pub repeats: u64,
    /// Seed of the first front batch.
    pub seed: u64,
    /// The scenario and the model.
    #[serde(flatten)]
    pub source: Window3dSource,
    /// Launches of the edge protocol the scenario gives (recorded; a merge compares).
    pub edge_launches: Option<u64>,
    /// The batch's arithmetic, recorded as the bits it gives.
    #[serde(
        rename = "arithmetic",
        with = "crate::studies::window::with_altitude_request::arithmetic"
    )]
    pub math: BatchMath,
    /// The shard of the launches to fly (None: all); not recorded.
    #[serde(skip)]
    pub shard: Option<Shard>,
}

/// One batch of the study: which protocol, which repeat, its seed, and the global index
/// of its first launch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Batch {
    /// 0 front, 1 edge.
    pub protocol: usize,
    /// The repeat.
    pub repeat: u64,
    /// Its seed.
    pub seed: u64,
    /// Global index of its first launch.
    pub first: u64,
    /// Its launches.
    pub len: u64,
}

/// Outcome counts of the protocol study.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ProtocolTally {
    /// Per protocol, 3-D outcomes in [`OUTCOME3D_REASONS`] order.
    pub counts: [[u64; 10]; 2],
    /// Per protocol, 2-D successes.
    pub succ2: [u64; 2],
    /// Per protocol, launches.
    pub n: [u64; 2],
}

impl ProtocolTally {
    /// Counts one launch.
    pub fn add(&mut self, protocol: usize, outcome3d: usize, success2d: bool) {
        self.counts[protocol][outcome3d] += 1;
        self.succ2[protocol] += u64::from(success2d);
        self.n[protocol] += 1;
    }
}

/// A checked protocol study, ready to fly.
#[derive(Debug, Clone)]
pub struct Window3dProtocols {
    /// The request, with the scenario, model fingerprint and edge launches resolved.
    pub request: Window3dProtocolsRequest,
    /// The simulation.
    pub sim: Window3dSim,
    /// The front protocol's starts.
    pub front: Vec<(f64, f64, f64)>,
    /// The edge protocol's starts.
    pub edge: Vec<(f64, f64, f64)>,
}

/// The flown launches: the shard's rows with their global index, and the tally.
#[derive(Debug, Clone, PartialEq)]
pub struct ProtocolsRun {
    /// `(global index, row after the index column)`, in index order.
    pub rows: Vec<(u64, String)>,
    /// The shard's outcome counts.
    pub tally: ProtocolTally,
}

fn value(field: &str, message: String) -> Window3dRequestError {
    Window3dRequestError::Value(RequestError::new(field, message))
}

impl Window3dProtocolsRequest {
    /// Checks the request and builds the study.
    pub fn check(&self) -> Result<Window3dProtocols, Window3dRequestError> {
        if !(1..=100_000).contains(&self.front_launches) {
            return Err(value(
                "front_launches",
                format!("{}: expected 1 to 100000", self.front_launches),
            ));
        }
        if !(1..=1000).contains(&self.repeats) {
            return Err(value(
                "repeats",
                format!("{}: expected 1 to 1000", self.repeats),
            ));
        }
        if self.seed.checked_add(self.repeats + 1).is_none() {
            return Err(value(
                "seed",
                format!("{}: too large for {} repeats", self.seed, self.repeats),
            ));
        }
        let (mut sim, fingerprint) = self.source.simulation()?;
        sim.set_batch(Window3dBatch {
            math: self.math,
            ..sim.batch
        })
        .map_err(Window3dRequestError::Math)?;
        let launches = (self.front_launches + EDGE_LAUNCHES_BUDGET) * self.repeats;
        let per_flight = steps_per_flight(&sim);
        let steps = launches as f64 * per_flight;
        if steps > MAX_BATCH_STEPS as f64 {
            return Err(Window3dRequestError::Budget(RequestError::new(
                "repeats",
                format!("{launches} launches of up to {per_flight} steps = {steps} steps: more than the limit of {MAX_BATCH_STEPS}"),
            )));
        }
        let front = front_protocol_starts(&sim, self.front_launches as usize);
        let edge = edge_protocol_starts3d(&sim);
        let units = self.repeats * (front.len() + edge.len()) as u64;
        if let Some(sh) = self.shard {
            sh.check_units(units, "launches")
                .map_err(Window3dRequestError::Shard)?;
        }
        let request = Window3dProtocolsRequest {
            source: self.source.resolved(&sim, &fingerprint),
            edge_launches: Some(edge.len() as u64),
            ..self.clone()
        };
        Ok(Window3dProtocols {
            request,
            sim,
            front,
            edge,
        })
    }
}

impl Window3dProtocols {
    /// Launches of the whole study.
    pub fn units(&self) -> u64 {
        self.batches().iter().map(|b| b.len).sum()
    }

    /// The batches in study order: for every repeat the front batch then the edge batch.
    pub fn batches(&self) -> Vec<Batch> {
        let (front, edge) = (self.front.len() as u64, self.edge.len() as u64);
        let r = &self.request;
        let mut out = Vec::new();
        for k in 0..r.repeats {
            let first = k * (front + edge);
            out.push(Batch {
                protocol: 0,
                repeat: k,
                seed: r.seed + k,
                first,
                len: front,
            });
            out.push(Batch {
                protocol: 1,
                repeat: k,
                seed: r.seed + 1 + k,
                first: first + front,
                len: edge,
            });
        }
        out
    }

    /// The shard sidecar's settings: the resolved request.
    pub fn settings(&self) -> Result<serde_json::Value, serde_json::Error> {
        serde_json::to_value(&self.request)
    }

    /// Flies the shard's launches in 3-D and in the yaw plane.
    pub fn run(&self) -> ProtocolsRun {
        let sh = self.request.shard.unwrap_or(Shard::WHOLE);
        let flat = |v: &[(f64, f64, f64)]| v.iter().map(|&(x, y, _)| (x, y)).collect::<Vec<_>>();
        let (front2, edge2) = (flat(&self.front), flat(&self.edge));
        let mut rows = Vec::new();
        let mut tally = ProtocolTally::default();
        for b in &self.batches() {
            let (starts3, starts2) = if b.protocol == 0 {
                (&self.front, &front2)
            } else {
                (&self.edge, &edge2)
            };
            let keep = |i: usize| sh.owns(b.first + i as u64);
            let t3 = protocol_trials(&self.sim, starts3, b.seed, Select::Only(&keep));
            let t2 = protocol_trials(&self.sim.plane, starts2, b.seed, Select::Only(&keep));
            for ((i, t3), (_, t2)) in t3.iter().zip(&t2) {
                tally.add(b.protocol, t3.outcome.index(), t2.outcome.is_success());
                rows.push((
                    b.first + *i as u64,
                    row(b, t3.outcome.reason(), t2.outcome.reason()),
                ));
            }
        }
        ProtocolsRun { rows, tally }
    }

    /// Launch `g` of batch `b` read back from a shard row's fields by column name: its
    /// 3-D outcome's index, whether it succeeded in 2-D, and the row as this study writes
    /// it, for the caller to compare with the row read. None: an unknown outcome.
    pub fn read_row(b: &Batch, fields: &BTreeMap<String, String>) -> Option<(usize, bool, String)> {
        let outcome = |k: &str| fields.get(k).map_or("", String::as_str);
        let (o3, o2) = (outcome("outcome_3d"), outcome("outcome_2d"));
        let i3 = OUTCOME3D_REASONS.iter().position(|r| *r == o3)?;
        if !OUTCOME_REASONS.contains(&o2) {
            return None;
        }
        Some((i3, o2 == "success", row(b, o3, o2)))
    }
}

fn row(b: &Batch, outcome_3d: &str, outcome_2d: &str) -> String {
    format!(
        "{},{},{},{outcome_3d},{outcome_2d}",
        PROTOCOL_NAMES[b.protocol], b.repeat, b.seed
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request() -> Window3dProtocolsRequest {
        Window3dProtocolsRequest {
            front_launches: 20,
            repeats: 1,
            seed: 42,
            math: BatchMath::Exact,
            ..Default::default()
        }
    }

    fn field_and_message(r: Window3dProtocolsRequest) -> (String, String) {
        match r.check() {
            Err(Window3dRequestError::Value(e)) => (e.field, e.message),
            other => panic!("not a value error: {:?}", other.map(|_| ())),
        }
    }

    #[test]
    fn refused_counts_name_their_field_value_and_limit() {
        let (f, m) = field_and_message(Window3dProtocolsRequest {
            front_launches: 0,
            ..request()
        });
        assert_eq!(
            (f.as_str(), m.as_str()),
            ("front_launches", "0: expected 1 to 100000")
        );
        let (f, m) = field_and_message(Window3dProtocolsRequest {
            repeats: 1001,
            ..request()
        });
        assert_eq!(
            (f.as_str(), m.as_str()),
            ("repeats", "1001: expected 1 to 1000")
        );
        let (f, m) = field_and_message(Window3dProtocolsRequest {
            seed: u64::MAX,
            ..request()
        });
        assert_eq!(f, "seed");
        assert!(m.ends_with("too large for 1 repeats"), "{m}");
    }

    #[test]
    fn batches_number_the_launches_front_then_edge_per_repeat() {
        let study = Window3dProtocolsRequest {
            repeats: 2,
            ..request()
        }
        .check()
        .unwrap();
        let b = study.batches();
        let edge = study.edge.len() as u64;
        assert_eq!(b.len(), 4);
        assert_eq!((b[1].protocol, b[1].seed, b[1].first), (1, 43, 20));
        assert_eq!((b[2].protocol, b[2].seed, b[2].first), (0, 43, 20 + edge));
        assert_eq!(study.units(), 2 * (20 + edge));
        let back: Window3dProtocolsRequest =
            serde_json::from_value(study.settings().unwrap()).unwrap();
        assert_eq!(back, study.request);
        assert_eq!(back.edge_launches, Some(edge));
    }
}
