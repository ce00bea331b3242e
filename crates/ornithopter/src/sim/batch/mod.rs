//! The batch engine: many sagittal vehicles (equation 1.1) stepped together by RK4, in a
//! structure-of-arrays layout, with vector lanes over vehicles and threads over chunks.
//!
//! Two ways in:
//! - [`fly_sagittal_batch`]: every vehicle from its initial state for a duration at its
//!   own open-loop duty; final states, statuses and, optionally, recorded trajectories.
//! - [`SagittalBatch`]: a stepping object for a controller or a vector environment:
//!   [`SagittalBatch::set_duty`] with one duty a vehicle, [`SagittalBatch::step`] by a
//!   number of RK4 steps, the states read back as slices.
//!
//! Each vehicle names its model (an index into the models given), so vehicles may share
//! one model or each fly its own (perturbed tables, say); per-vehicle mass, inertia,
//! pitch damping, a scale factor per table channel and a steady wind override the
//! model's values ([`VehicleParams`]). A vehicle that diverges (non-finite state,
//! airspeed or pitch rate above the bounds) or looks up outside an axis whose policy is
//! `error` is flagged with the time and frozen at its last good state; the others fly on.
//!
//! Arithmetic ([`BatchMath`]): the fast paths use the polynomial `atan2` and `sin_cos`
//! of [`vmath`] (within [`vmath::ATAN2_MAX_ULP`] and [`vmath::SIN_COS_MAX_ULP`] of libm)
//! and hardware `sqrt`, compiled for AVX2 + FMA (chosen at run time when the processor
//! has both) and for baseline x86-64; [`BatchMath::Exact`] is the reference (libm, the
//! model's own look-up, the single-vehicle simulator's order of operations) and agrees
//! bit for bit with [`crate::sim::simulate`] under a constant duty. Results never depend
//! on the thread count or the chunk size. See `docs/batch.md`.
//!
//! The 3-D body flies on the same engine ([`batch3d`]), the yaw plane on its own small
//! batch ([`yaw`]). Both bodies' kernels (`kernel.rs`, `kernel3d.rs`) share the table
//! layout and cached cells (`cells.rs`), the choice of compiled path and its dispatch
//! (`dispatch.rs`) and the threads loop (`driver.rs`).

pub mod batch3d;
mod cells;
mod dispatch;
mod driver;
mod kernel;
mod kernel3d;
pub mod request;
pub mod rows;
mod sagittal;
pub mod spec;
pub mod vmath;
pub mod yaw;

pub use batch3d::{
    fly_batch3d, Batch3d, Batch3dConfig, Batch3dResult, Batch3dVehicle, Vehicle3dParams,
};
pub use dispatch::{avx2_fma_available, avx512_available};
pub use sagittal::{
    fly_sagittal_batch, max_models, model_table_bytes, BatchConfig, BatchRun, BatchVehicle,
    SagittalBatch, Trajectories, VehicleParams,
};

use serde::Serialize;
use thiserror::Error;

use crate::models::aero::AeroModel;
use crate::models::aero::Interpolation;
use crate::models::aero::OutOfGrid;
use crate::sim::batch::cells::CELL_BYTES;
use crate::sim::batch::dispatch::choose_path;
use crate::sim::batch::dispatch::Path;

/// The arithmetic of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BatchMath {
    /// The fastest fast path this processor runs: AVX-512, else AVX2 + FMA, else
    /// baseline.
    #[default]
    Auto,
    /// Polynomial trigonometry with fused multiply-adds, AVX-512 vectors (the same
    /// results as `Avx2Fma`); refused on a processor without AVX-512 F, DQ and VL.
    Avx512,
    /// Polynomial trigonometry with fused multiply-adds, AVX2 vectors; refused on a
    /// processor without AVX2 and FMA.
    Avx2Fma,
    /// Polynomial trigonometry, baseline x86-64 (SSE2) vectors, no fused operations.
    Baseline,
    /// The reference: libm, the model's own look-up (also cubic tables and any grid),
    /// bit for bit the single-vehicle simulator.
    Exact,
}

/// Why a vehicle diverged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Divergence {
    /// A state became NaN or infinite.
    NonFinite,
    /// The airspeed exceeded [`BatchConfig::max_airspeed_mps`].
    Airspeed,
    /// The pitch rate exceeded [`BatchConfig::max_pitch_rate_radps`].
    PitchRate,
    /// The 3-D body's largest body rate exceeded [`Batch3dConfig::max_rate_radps`].
    BodyRate,
}

/// A look-up axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GridAxis {
    /// Duty cycle.
    Duty,
    /// Angle of attack.
    Aoa,
    /// Airspeed.
    Airspeed,
}

/// How a vehicle's flight stands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum VehicleStatus {
    /// Flying (or flew the whole duration).
    Ok,
    /// Diverged at the end of the step ending at `t_s`; frozen at the state before it.
    Diverged {
        /// Time, s.
        t_s: f64,
        /// What exceeded its bound.
        reason: Divergence,
    },
    /// Looked up outside `axis`, whose policy is `error`, in the step starting at
    /// `t_s`; frozen at the state before that step.
    OutOfGrid {
        /// Time, s.
        t_s: f64,
        /// The axis.
        axis: GridAxis,
    },
}

impl VehicleStatus {
    /// Short name for files: `ok`, `diverged_non_finite`, `diverged_airspeed`,
    /// `diverged_pitch_rate`, `diverged_body_rate`, `out_of_grid_duty`, `out_of_grid_aoa`,
    /// `out_of_grid_airspeed`.
    pub fn as_str(&self) -> &'static str {
        match self {
            VehicleStatus::Ok => "ok",
            VehicleStatus::Diverged { reason, .. } => match reason {
                Divergence::NonFinite => "diverged_non_finite",
                Divergence::Airspeed => "diverged_airspeed",
                Divergence::PitchRate => "diverged_pitch_rate",
                Divergence::BodyRate => "diverged_body_rate",
            },
            VehicleStatus::OutOfGrid { axis, .. } => match axis {
                GridAxis::Duty => "out_of_grid_duty",
                GridAxis::Aoa => "out_of_grid_aoa",
                GridAxis::Airspeed => "out_of_grid_airspeed",
            },
        }
    }

    /// Time of the event, s (`None` while flying).
    pub fn event_t_s(&self) -> Option<f64> {
        match *self {
            VehicleStatus::Ok => None,
            VehicleStatus::Diverged { t_s, .. } | VehicleStatus::OutOfGrid { t_s, .. } => Some(t_s),
        }
    }

    fn from_code(code: u8, t_s: f64) -> Self {
        match code {
            kernel::ST_OK => VehicleStatus::Ok,
            kernel::ST_NON_FINITE => VehicleStatus::Diverged {
                t_s,
                reason: Divergence::NonFinite,
            },
            kernel::ST_AIRSPEED => VehicleStatus::Diverged {
                t_s,
                reason: Divergence::Airspeed,
            },
            kernel::ST_PITCH_RATE => VehicleStatus::Diverged {
                t_s,
                reason: Divergence::PitchRate,
            },
            kernel3d::ST_BODY_RATE => VehicleStatus::Diverged {
                t_s,
                reason: Divergence::BodyRate,
            },
            c => VehicleStatus::OutOfGrid {
                t_s,
                axis: match c - kernel::ST_OUT_OF_GRID {
                    0 => GridAxis::Duty,
                    1 => GridAxis::Aoa,
                    _ => GridAxis::Airspeed,
                },
            },
        }
    }
}

/// Errors of a batch, found before any step is taken.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BatchError {
    /// A setting is out of range or implies too much work.
    #[error("invalid batch setting: {0}")]
    InvalidSetting(String),
    /// A vehicle's value is out of range.
    #[error("vehicle {index}: {what}")]
    Vehicle {
        /// Zero-based vehicle index.
        index: usize,
        /// What is wrong.
        what: String,
    },
    /// A model cannot fly in the batch (or not on the chosen path).
    #[error("model {index}: {what}")]
    Model {
        /// Zero-based model index.
        index: usize,
        /// What is wrong.
        what: String,
    },
}

impl BatchMath {
    /// The arithmetic this choice runs on this processor, as the bits it gives: `"exact"`
    /// (libm), `"fused"` (the AVX-512 and AVX2 + FMA paths, which agree bit for bit) or
    /// `"baseline"`. Two runs of a study give the same bits when these agree, so sharded
    /// studies record it and refuse to merge shards that differ. Errors as the batch
    /// itself would: a path this processor does not run.
    pub fn arithmetic(self) -> Result<&'static str, BatchError> {
        Ok(match choose_path(self)? {
            Path::Avx512 | Path::Avx2Fma => "fused",
            Path::Baseline => "baseline",
            Path::Exact => "exact",
        })
    }
}

/// What every body's batch needs of its models' tables: at least one; the same
/// out-of-grid `error` policies; on the fast paths linear interpolation, one grid for
/// all and a cell layout within `limits::MAX_BATCH_TABLE_BYTES`. Returns the `error`
/// axes as look-up flag bits.
pub(crate) fn check_tables(tables: &[&AeroModel], path: Path) -> Result<u8, BatchError> {
    let Some(first) = tables.first() else {
        return Err(BatchError::InvalidSetting("no models given".into()));
    };
    let mask_of = |m: &AeroModel| {
        let mut e = 0u8;
        for (k, a) in m.table().axes().iter().enumerate() {
            if a.policy() == OutOfGrid::Error {
                e |= 1 << k;
            }
        }
        e
    };
    let mask = mask_of(first);
    for (i, m) in tables.iter().enumerate() {
        if mask_of(m) != mask {
            return Err(BatchError::Model {
                index: i,
                what: "its out-of-grid `error` policies differ from model 0's; give models with the same policies".into(),
            });
        }
        if path == Path::Exact {
            continue;
        }
        if m.table().interpolation() != Interpolation::Linear {
            return Err(BatchError::Model {
                index: i,
                what: "cubic interpolation runs only on the exact path (math exact)".into(),
            });
        }
        if m.table().axes() != first.table().axes() {
            return Err(BatchError::Model {
                index: i,
                what: "its grid or out-of-grid policies differ from model 0's; the fast paths need one grid for all models (or use math exact)".into(),
            });
        }
    }
    if path != Path::Exact {
        let bytes = tables.len() as f64
            * first
                .table()
                .axes()
                .iter()
                .map(|a| (a.len() - 1) as f64)
                .product::<f64>()
            * CELL_BYTES;
        if bytes > crate::limits::MAX_BATCH_TABLE_BYTES {
            return Err(BatchError::InvalidSetting(format!(
                "{} models take {} in the batch layout; the limit is {} (limits::MAX_BATCH_TABLE_BYTES)",
                tables.len(),
                crate::limits::human_bytes(bytes),
                crate::limits::human_bytes(crate::limits::MAX_BATCH_TABLE_BYTES)
            )));
        }
    }
    Ok(mask)
}

/// The settings every batch shares: `positive` finite and above 0, the step at most
/// 1 s, threads and the chunk size within the limits.
pub(crate) fn check_settings(
    positive: &[(&str, f64)],
    step_s: f64,
    threads: usize,
    chunk_size: usize,
) -> Result<(), BatchError> {
    let bad = |m: String| Err(BatchError::InvalidSetting(m));
    for &(name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return bad(format!("{name} must be a positive number, got {v}"));
        }
    }
    if step_s > 1.0 {
        return bad(format!(
            "step_s {step_s} is above 1 s: RK4 at that step is meaningless for this body"
        ));
    }
    if threads == 0 || threads > crate::limits::MAX_THREADS {
        return bad(format!(
            "threads must be 1 to {}, got {threads}",
            crate::limits::MAX_THREADS
        ));
    }
    if chunk_size == 0 || chunk_size > crate::limits::MAX_BATCH_VEHICLES {
        return bad(format!(
            "chunk_size must be 1 to {}, got {chunk_size}",
            crate::limits::MAX_BATCH_VEHICLES
        ));
    }
    Ok(())
}
