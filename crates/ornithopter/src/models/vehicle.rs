//! The one vehicle interface, [`VehicleModel`], and the sagittal vehicle of equation 1.1
//! (body and aerodynamic model) with its right-hand side ready to evaluate in a loop.
//!
//! The simulation loop ([`crate::sim::fly`]), linearisation
//! ([`crate::analysis::linear::linearize_vehicle`]) and what is built on them take any
//! `VehicleModel`: the sagittal [`Vehicle`] (6 states) and the 3-D
//! [`crate::models::body3d::Vehicle3d`] (13 states) implement it, so the 3-D body has no
//! second copy of the loop. The state length is a const parameter `N` of the trait
//! rather than an associated constant, so that generic code can name `[f64; N]` on stable
//! Rust; each body implements the trait for one `N`, which the compiler infers.

use crate::models::aero::AeroModel;
use crate::models::sagittal::state_derivative;
use crate::models::sagittal::AeroForces;
use crate::models::sagittal::BodyParams;
use crate::models::sagittal::SagittalState;

/// A vehicle: mass properties and its aerodynamic model.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    /// Mass, inertia, gravity, damping.
    pub body: BodyParams,
    /// The effective aerodynamic model.
    pub aero: AeroModel,
}

impl Vehicle {
    /// State derivative at duty `duty_pct`, with the forces used and the look-up's
    /// out-of-grid flags.
    #[inline]
    pub fn derivative(&self, duty_pct: f64, s: &[f64; 6]) -> ([f64; 6], AeroForces, u8) {
        self.kernel().derivative(duty_pct, s)
    }

    /// The right-hand side with the body's reciprocals precomputed, for loops that
    /// evaluate it many times.
    #[inline]
    pub fn kernel(&self) -> Kernel<'_> {
        Kernel {
            aero: &self.aero,
            inv_mass_per_kg: 1.0 / self.body.mass_kg,
            inv_iyy_per_kgm2: 1.0 / self.body.iyy_kgm2,
            g_mps2: self.body.gravity_mps2,
            c_q_per_s: self.body.pitch_damping_per_s,
        }
    }
}

/// Equation 1.1 ready to evaluate: the model and the body's constants, with the two
/// divisions of the right-hand side turned into multiplications.
#[derive(Debug, Clone, Copy)]
pub struct Kernel<'a> {
    aero: &'a AeroModel,
    inv_mass_per_kg: f64,
    inv_iyy_per_kgm2: f64,
    g_mps2: f64,
    c_q_per_s: f64,
}

impl Kernel<'_> {
    /// State derivative, forces and out-of-grid flags (see [`Vehicle::derivative`]).
    #[inline]
    pub fn derivative(&self, duty_pct: f64, s: &[f64; 6]) -> ([f64; 6], AeroForces, u8) {
        let (sin_t, cos_t) = s[4].sin_cos();
        self.eval(duty_pct, s, s[3].atan2(s[2]), sin_t, cos_t)
    }

    #[inline]
    fn eval(
        &self,
        duty_pct: f64,
        s: &[f64; 6],
        aoa_rad: f64,
        sin_t: f64,
        cos_t: f64,
    ) -> ([f64; 6], AeroForces, u8) {
        let (u, w, q) = (s[2], s[3], s[5]);
        // sqrt rather than hypot: no overflow is possible at flight speeds and hypot costs
        // several times more in this inner loop.
        let (f, outside) = self.aero.forces(duty_pct, aoa_rad, (u * u + w * w).sqrt());
        let g = self.g_mps2;
        let d = [
            u * cos_t + w * sin_t,
            u * sin_t - w * cos_t,
            -w * q + f.thrust_n * self.inv_mass_per_kg - g * sin_t,
            u * q - f.lift_n * self.inv_mass_per_kg + g * cos_t,
            q,
            f.moment_nm * self.inv_iyy_per_kgm2 - self.c_q_per_s * q,
        ];
        debug_assert!({
            let r = state_derivative(
                &BodyParams {
                    mass_kg: 1.0 / self.inv_mass_per_kg,
                    iyy_kgm2: 1.0 / self.inv_iyy_per_kgm2,
                    gravity_mps2: g,
                    pitch_damping_per_s: self.c_q_per_s,
                },
                s,
                &f,
            );
            r.iter()
                .zip(&d)
                .all(|(a, b)| (a - b).abs() <= 1e-9 * a.abs().max(1.0))
        });
        (d, f, outside)
    }
}

/// What one evaluation of the right-hand side reports beside the derivative.
pub trait EvalReport: Copy + core::fmt::Debug {
    /// The table forces and moment used.
    fn forces(&self) -> AeroForces;
    /// Out-of-grid flags of the table look-up (bit k: axis k, duty / aoa / airspeed).
    fn outside(&self) -> u8;
    /// True when an actuator (the 3-D body's tail) was saturated in this evaluation.
    fn actuator_saturated(&self) -> bool {
        false
    }
}

/// Inputs the pilot sets and the loop holds between control ticks. Every body's input
/// has a wing-drive duty cycle, which the loop saturates to the model's grid.
pub trait VehicleInput: Copy + Default + core::fmt::Debug {
    /// Wing-drive duty cycle, percent.
    fn duty_pct(&self) -> f64;
    /// The input with its duty replaced.
    fn with_duty_pct(self, duty_pct: f64) -> Self;
    /// True when every component is finite.
    fn is_finite(&self) -> bool;
}

impl VehicleInput for f64 {
    fn duty_pct(&self) -> f64 {
        *self
    }
    fn with_duty_pct(self, duty_pct: f64) -> Self {
        duty_pct
    }
    fn is_finite(&self) -> bool {
        f64::is_finite(*self)
    }
}

/// The sagittal body's evaluation report: forces and out-of-grid flags.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SagittalEval {
    /// Table forces and moment.
    pub forces: AeroForces,
    /// Out-of-grid flags.
    pub outside: u8,
}

impl EvalReport for SagittalEval {
    fn forces(&self) -> AeroForces {
        self.forces
    }
    fn outside(&self) -> u8 {
        self.outside
    }
}

/// A flying body with `N` states: what the simulation loop, linearisation and the
/// studies need of it. States are SI (m, m/s, rad, rad/s); the world frame is x forward,
/// z up, for every body.
pub trait VehicleModel<const N: usize>: Sync {
    /// The typed state.
    type State: Copy + core::fmt::Debug;
    /// The inputs (the sagittal body: the duty cycle alone).
    type Input: VehicleInput;
    /// What one evaluation reports.
    type Eval: EvalReport;
    /// What the loop carries between steps besides the state (the 3-D body: the
    /// unwrapped heading its heading loop sees; the sagittal body: nothing).
    type Memory: Copy + core::fmt::Debug;
    /// True when the body sees a wind (the 3-D body); the sagittal equation 1.1 has no
    /// wind term, and the loop refuses a wind for it rather than ignore one.
    const FLIES_IN_WIND: bool;
    /// The right-hand side prepared for many evaluations (constants precomputed).
    type Rhs<'a>: Rhs<N, Self::Input, Self::Memory, Self::Eval>
    where
        Self: 'a;

    /// The right-hand side, ready to evaluate.
    fn rhs(&self) -> Self::Rhs<'_>;
    /// The aerodynamic model (for out-of-grid accounting and the duty grid).
    fn aero(&self) -> &AeroModel;
    /// Checks the body's parameters.
    fn validate(&self) -> Result<(), String>;
    /// The state as the integrator's array.
    fn to_array(s: &Self::State) -> [f64; N];
    /// The typed state of an integrator's array.
    fn from_array(x: &[f64; N]) -> Self::State;
    /// Checks an initial state (finite; for the 3-D body, a unit quaternion).
    fn check_initial(&self, x: &[f64; N]) -> Result<(), String>;
    /// The loop's memory at the start of a flight.
    fn initial_memory(&self, x: &[f64; N]) -> Self::Memory;
    /// The table look-up point `(duty %, aoa rad, airspeed m/s)` of an evaluation, for
    /// the out-of-grid record (called only when the look-up left the grid).
    fn lookup_point(x: &[f64; N], input: &Self::Input, eval: &Self::Eval) -> [f64; 3];
    /// After a step: renormalise what must stay normalised, update the memory in the
    /// wind at the new time, and return `(airspeed m/s, largest |body rate| rad/s)`
    /// for the loop's divergence checks. `None` if the state is no longer valid.
    fn after_step(
        &self,
        x: &mut [f64; N],
        memory: &mut Self::Memory,
        wind_world_mps: [f64; 3],
    ) -> Option<(f64, f64)>;
    /// Height above the world origin, m (z up), for the ground plane.
    fn height_m(x: &[f64; N]) -> f64;
}

/// A right-hand side ready to evaluate: the state derivative at held inputs, a
/// world-frame wind (x, y, z up; m/s) and the loop's memory.
pub trait Rhs<const N: usize, I, M, E> {
    /// `(dx/dt, report)`.
    fn eval(&self, x: &[f64; N], input: &I, wind_world_mps: [f64; 3], memory: &M) -> ([f64; N], E);
}

impl Rhs<6, f64, (), SagittalEval> for Kernel<'_> {
    #[inline]
    fn eval(
        &self,
        x: &[f64; 6],
        duty_pct: &f64,
        wind_world_mps: [f64; 3],
        _: &(),
    ) -> ([f64; 6], SagittalEval) {
        // Equation 1.1 has no wind term; the loop refuses a wind for this body
        // (FLIES_IN_WIND), so `wind_world_mps` is always zero here.
        let _ = wind_world_mps;
        let (d, forces, outside) = self.derivative(*duty_pct, x);
        (d, SagittalEval { forces, outside })
    }
}

impl VehicleModel<6> for Vehicle {
    type State = SagittalState;
    type Input = f64;
    type Eval = SagittalEval;
    type Memory = ();
    const FLIES_IN_WIND: bool = false;
    type Rhs<'a> = Kernel<'a>;

    fn rhs(&self) -> Kernel<'_> {
        self.kernel()
    }
    fn aero(&self) -> &AeroModel {
        &self.aero
    }
    fn validate(&self) -> Result<(), String> {
        self.body.validate().map_err(str::to_string)
    }
    fn to_array(s: &SagittalState) -> [f64; 6] {
        s.to_array()
    }
    fn from_array(x: &[f64; 6]) -> SagittalState {
        SagittalState::from_array(x)
    }
    fn check_initial(&self, x: &[f64; 6]) -> Result<(), String> {
        const NAMES: [&str; 6] = ["x_m", "z_m", "u_mps", "w_mps", "theta_rad", "q_radps"];
        match x.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(format!(
                "initial state {} must be finite, got {}",
                NAMES[i], x[i]
            )),
            None => Ok(()),
        }
    }
    fn initial_memory(&self, _: &[f64; 6]) {}
    fn lookup_point(x: &[f64; 6], duty_pct: &f64, _: &SagittalEval) -> [f64; 3] {
        [
            *duty_pct,
            x[3].atan2(x[2]),
            (x[2] * x[2] + x[3] * x[3]).sqrt(),
        ]
    }
    fn after_step(&self, x: &mut [f64; 6], _: &mut (), _: [f64; 3]) -> Option<(f64, f64)> {
        Some((x[2].hypot(x[3]), x[5].abs()))
    }
    fn height_m(x: &[f64; 6]) -> f64 {
        x[1]
    }
}
