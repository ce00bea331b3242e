//! The batch engine behind `ornithopter.Batch`: many sagittal vehicles sharing one
//! aerodynamic model, each with its own body parameters, state and duty.
//!
//! This is the one Rust type the Python layer steps: a thin wrapper over the library's
//! SIMD batch engine ([`SagittalBatch`], docs/batch.md: structure of arrays, RK4 in
//! blocks, polynomial trigonometry within 1 ulp of libm, AVX2+FMA or AVX-512 chosen at
//! run time, one thread so a Python process uses one core). The contract the Python
//! tests check: `step` equals the library's `simulate` at a constant duty to 1e-9
//! (tests/test_api.py::test_batch_matches_simulate_at_constant_duty), a vehicle that
//! diverged or left an `error` grid axis is frozen with its [`Status`], and the results
//! do not depend on the batch size.

use ornithopter::models::aero::AeroModel;
use ornithopter::models::sagittal::BodyParams;
use ornithopter::models::sagittal::SagittalState;
use ornithopter::models::Vehicle;
use ornithopter::sim::batch::BatchConfig;
use ornithopter::sim::batch::BatchVehicle;
use ornithopter::sim::batch::Divergence;
use ornithopter::sim::batch::SagittalBatch;
use ornithopter::sim::batch::VehicleStatus;

/// Why a vehicle of the batch stopped being stepped (it stays frozen until reset).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Status {
    /// Flying.
    Ok = 0,
    /// Airspeed or pitch rate above the divergence bounds of [`SimConfig`]'s defaults.
    Diverged = 1,
    /// A look-up left the grid on an axis whose policy is `error`.
    OutOfGrid = 2,
    /// The state became NaN or infinite.
    NonFinite = 3,
}

impl From<VehicleStatus> for Status {
    fn from(s: VehicleStatus) -> Self {
        match s {
            VehicleStatus::Ok => Status::Ok,
            VehicleStatus::Diverged {
                reason: Divergence::NonFinite,
                ..
            } => Status::NonFinite,
            VehicleStatus::Diverged { .. } => Status::Diverged,
            VehicleStatus::OutOfGrid { .. } => Status::OutOfGrid,
        }
    }
}

/// Many vehicles stepped together.
#[derive(Debug)]
pub struct BatchEngine {
    batch: SagittalBatch,
    aero: AeroModel,
    body: Vec<BodyParams>,
    /// Integration step, s.
    step_s: f64,
    /// Out-of-grid look-ups of vehicles since reset (the engine restarts a vehicle's
    /// count at its reset; the total since construction keeps them).
    retired_out_of_grid: u64,
}

impl BatchEngine {
    /// `n` copies of `vehicle`, at rest at the origin, integrated with RK4 at `step_s`.
    /// Fails for a batch the engine refuses (size, step, model).
    pub fn new(vehicle: &Vehicle, n: usize, step_s: f64) -> Result<Self, String> {
        let at_rest = SagittalState::from_array(&[0.0; 6]);
        let vehicles = vec![BatchVehicle::new(0, 0.0, at_rest); n];
        let cfg = BatchConfig {
            step_s,
            threads: 1,
            ..BatchConfig::default()
        };
        let batch = SagittalBatch::new(std::slice::from_ref(vehicle), &vehicles, &cfg)
            .map_err(|e| e.to_string())?;
        Ok(Self {
            batch,
            aero: vehicle.aero.clone(),
            body: vec![vehicle.body; n],
            step_s,
            retired_out_of_grid: 0,
        })
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.body.len()
    }

    /// True for an empty batch.
    pub fn is_empty(&self) -> bool {
        self.body.is_empty()
    }

    /// The aerodynamic model shared by every vehicle.
    pub fn aero(&self) -> &AeroModel {
        &self.aero
    }

    /// Integration step, s.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Sets vehicle `i`'s state `[x_m, z_m, u_mps, w_mps, theta_rad, q_radps]` and
    /// marks it flying (the caller checked it finite).
    pub fn set_state(&mut self, i: usize, s: [f64; 6]) {
        self.retired_out_of_grid += self.batch.out_of_grid_lookups()[i];
        self.batch
            .reset_vehicle(i, SagittalState::from_array(&s))
            .expect("a finite state of a vehicle of the batch");
    }

    /// Sets vehicle `i`'s body parameters (domain randomisation; the caller drew them
    /// inside the body's limits).
    pub fn set_body(&mut self, i: usize, b: BodyParams) {
        self.batch
            .set_body(i, &b)
            .expect("a valid body of a vehicle of the batch");
        self.body[i] = b;
    }

    /// Vehicle `i`'s body parameters.
    pub fn body(&self, i: usize) -> BodyParams {
        self.body[i]
    }

    /// Vehicle `i`'s state.
    #[inline]
    pub fn state(&self, i: usize) -> [f64; 6] {
        self.batch.state(i).to_array()
    }

    /// Vehicle `i`'s status.
    #[inline]
    pub fn status(&self, i: usize) -> Status {
        Status::from(self.batch.status(i))
    }

    /// Table look-ups that fell outside the model grid since construction.
    pub fn out_of_grid_lookups(&self) -> u64 {
        self.retired_out_of_grid + self.batch.out_of_grid_lookups().iter().sum::<u64>()
    }

    /// Advances every flying vehicle by `substeps` RK4 steps at its duty `duty_pct[i]`
    /// (percent, already checked finite and inside the duty range by the caller).
    pub fn step(&mut self, duty_pct: &[f64], substeps: u32) {
        assert_eq!(duty_pct.len(), self.len(), "one duty per vehicle");
        self.batch
            .set_duty(duty_pct)
            .expect("duties checked by the caller");
        self.batch
            .step(u64::from(substeps))
            .expect("a step within the batch limits");
    }
}
