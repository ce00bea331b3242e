//! The vehicles: the sagittal vehicle of equation 1.1 (body and aerodynamic model) and
//! its right-hand side ready to evaluate in a loop.

use crate::models::aero::AeroModel;
use crate::models::sagittal::state_derivative;
use crate::models::sagittal::AeroForces;
use crate::models::sagittal::BodyParams;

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
