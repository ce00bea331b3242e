//! The batch engine behind `ornithopter.Batch`: many sagittal vehicles sharing one
//! aerodynamic model, each with its own body parameters, state and duty, stored as
//! structure of arrays.
//!
//! This is the one Rust type the Python layer steps. Until the SIMD engine
//! (`ornithopter::sim::batch`) lands it is a scalar loop over the library's right-hand
//! side ([`AeroModel::forces`] + [`state_derivative`], the same equation 1.1 as
//! `Vehicle::kernel()`) integrated with the library's RK4 ([`rk4_step`]). Swapping the
//! engine means re-implementing this type's methods on top of the new one:
//! [`BatchEngine::new`], [`BatchEngine::len`], [`BatchEngine::set_state`],
//! [`BatchEngine::set_body`], [`BatchEngine::body`], [`BatchEngine::state`],
//! [`BatchEngine::status`], [`BatchEngine::step`], [`BatchEngine::step_s`],
//! [`BatchEngine::out_of_grid_lookups`]; nothing above this file knows how the vehicles
//! are stepped (`batch.rs` reads states back per vehicle after each `step`). The
//! contract the Python tests check: `step` equals the library's `simulate` at a constant
//! duty to 1e-9 (tests/test_api.py::test_batch_matches_simulate_at_constant_duty), a
//! vehicle that diverged or left an `error` grid axis is frozen with its [`Status`], and
//! the results do not depend on the batch size.

use ornithopter::integrate::rk4_step;
use ornithopter::models::aero::AeroModel;
use ornithopter::models::sagittal::state_derivative;
use ornithopter::models::sagittal::BodyParams;
use ornithopter::models::Vehicle;
use ornithopter::sim::SimConfig;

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

/// Many vehicles stepped together (structure of arrays).
#[derive(Debug, Clone)]
pub struct BatchEngine {
    aero: AeroModel,
    body: Vec<BodyParams>,
    /// State columns x_m, z_m, u_mps, w_mps, theta_rad, q_radps, one entry per vehicle.
    cols: [Vec<f64>; 6],
    status: Vec<Status>,
    /// Integration step, s.
    step_s: f64,
    max_airspeed_mps: f64,
    max_pitch_rate_radps: f64,
    /// Table look-ups outside the grid (any axis, any RK4 stage) since construction.
    out_of_grid_lookups: u64,
}

impl BatchEngine {
    /// `n` copies of `vehicle`, at rest at the origin, integrated with RK4 at `step_s`.
    pub fn new(vehicle: &Vehicle, n: usize, step_s: f64) -> Self {
        let d = SimConfig::default();
        Self {
            aero: vehicle.aero.clone(),
            body: vec![vehicle.body; n],
            cols: std::array::from_fn(|_| vec![0.0; n]),
            status: vec![Status::Ok; n],
            step_s,
            max_airspeed_mps: d.max_airspeed_mps,
            max_pitch_rate_radps: d.max_pitch_rate_radps,
            out_of_grid_lookups: 0,
        }
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.status.len()
    }

    /// True for an empty batch.
    pub fn is_empty(&self) -> bool {
        self.status.is_empty()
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
    /// marks it flying.
    pub fn set_state(&mut self, i: usize, s: [f64; 6]) {
        for (c, v) in self.cols.iter_mut().zip(s) {
            c[i] = v;
        }
        self.status[i] = Status::Ok;
    }

    /// Sets vehicle `i`'s body parameters (domain randomisation).
    pub fn set_body(&mut self, i: usize, b: BodyParams) {
        self.body[i] = b;
    }

    /// Vehicle `i`'s body parameters.
    pub fn body(&self, i: usize) -> BodyParams {
        self.body[i]
    }

    /// Vehicle `i`'s state.
    #[inline]
    pub fn state(&self, i: usize) -> [f64; 6] {
        std::array::from_fn(|k| self.cols[k][i])
    }

    /// Vehicle `i`'s status.
    #[inline]
    pub fn status(&self, i: usize) -> Status {
        self.status[i]
    }

    /// Table look-ups that fell outside the model grid since construction.
    pub fn out_of_grid_lookups(&self) -> u64 {
        self.out_of_grid_lookups
    }

    /// Advances every flying vehicle by `substeps` RK4 steps at its duty `duty_pct[i]`
    /// (percent, already checked finite and inside the duty range by the caller).
    pub fn step(&mut self, duty_pct: &[f64], substeps: u32) {
        assert_eq!(duty_pct.len(), self.len(), "one duty per vehicle");
        let aero = &self.aero;
        let mut outside_total = 0u64;
        for (i, &duty) in duty_pct.iter().enumerate() {
            if self.status[i] != Status::Ok {
                continue;
            }
            let body = self.body[i];
            let mut y: [f64; 6] = std::array::from_fn(|k| self.cols[k][i]);
            let err = std::cell::Cell::new(0u8);
            let mut f = |_t: f64, s: &[f64; 6]| {
                let (forces, flags) =
                    aero.forces(duty, s[3].atan2(s[2]), (s[2] * s[2] + s[3] * s[3]).sqrt());
                if flags != 0 {
                    outside_total += 1;
                    err.set(err.get() | aero.error_axes(flags));
                }
                state_derivative(&body, s, &forces)
            };
            let mut status = Status::Ok;
            for _ in 0..substeps {
                y = rk4_step(&mut f, 0.0, &y, self.step_s);
                if err.get() != 0 {
                    status = Status::OutOfGrid;
                    break;
                }
                if !y.iter().all(|v| v.is_finite()) {
                    status = Status::NonFinite;
                    break;
                }
                if y[2].hypot(y[3]) > self.max_airspeed_mps
                    || y[5].abs() > self.max_pitch_rate_radps
                {
                    status = Status::Diverged;
                    break;
                }
            }
            self.status[i] = status;
            for (c, v) in self.cols.iter_mut().zip(y) {
                c[i] = v;
            }
        }
        self.out_of_grid_lookups += outside_total;
    }
}
