//! The sagittal-plane rigid body of the report's equation 1.1.
//!
//! Frames (see `docs/dynamics.md`): the world frame has x forward and z **up**; the
//! body frame has x_b along the body's longitudinal axis and z_b pointing **down**
//! through the belly, so that `z' = u sin(theta) - w cos(theta)`. Pitch `theta` is
//! positive nose-up. Thrust `T` acts along +x_b, lift `L` along -z_b (up when level),
//! the pitch moment `M` is positive nose-up. The angle of attack is `atan2(w, u)` and
//! the flight-path angle `theta - alpha`.

use serde::{Deserialize, Serialize};

/// Mass properties and damping of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyParams {
    /// Mass, kg. H2Bird: 0.0136 (report, measured on a scale).
    pub mass_kg: f64,
    /// Pitch moment of inertia about the centre of mass, kg m^2. H2Bird: 3.0e-5 (report,
    /// from SolidWorks).
    pub iyy_kgm2: f64,
    /// Gravitational acceleration, m/s^2. Default 9.81.
    pub gravity_mps2: f64,
    /// Linear pitch-rate damping `c_q` in `Q' = M / Iyy - c_q Q`, 1/s. The report writes
    /// only "damping"; the H2Bird value is a reconstruction (see `docs/data.md`).
    pub pitch_damping_per_s: f64,
}

impl BodyParams {
    /// The H2Bird of the report with the reconstructed pitch damping.
    pub fn h2bird() -> Self {
        Self {
            mass_kg: 0.0136,
            iyy_kgm2: 3.0e-5,
            gravity_mps2: crate::G_MPS2,
            pitch_damping_per_s: H2BIRD_PITCH_DAMPING_PER_S,
        }
    }

    /// Weight, N.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * self.gravity_mps2
    }

    /// Checks that every parameter is finite and in its physical range (see
    /// `crate::limits`); the message names the offending field.
    pub fn validate(&self) -> Result<(), &'static str> {
        use crate::limits::MAX_GRAVITY_MPS2;
        use crate::limits::MAX_IYY_KGM2;
        use crate::limits::MAX_MASS_KG;
        use crate::limits::MAX_PITCH_DAMPING_PER_S;
        if !(self.mass_kg.is_finite() && self.mass_kg > 0.0) {
            return Err("mass_kg must be a positive number");
        }
        if self.mass_kg > MAX_MASS_KG {
            return Err("mass_kg must be at most 100 kg (limits::MAX_MASS_KG)");
        }
        if !(self.iyy_kgm2.is_finite() && self.iyy_kgm2 > 0.0) {
            return Err("iyy_kgm2 must be a positive number (zero inertia makes Q' infinite)");
        }
        if self.iyy_kgm2 > MAX_IYY_KGM2 {
            return Err("iyy_kgm2 must be at most 100 kg m^2 (limits::MAX_IYY_KGM2)");
        }
        if !(self.gravity_mps2.is_finite() && self.gravity_mps2 >= 0.0) {
            return Err("gravity_mps2 must be a non-negative number");
        }
        if self.gravity_mps2 > MAX_GRAVITY_MPS2 {
            return Err("gravity_mps2 must be at most 100 m/s^2 (limits::MAX_GRAVITY_MPS2)");
        }
        if !(self.pitch_damping_per_s.is_finite() && self.pitch_damping_per_s >= 0.0) {
            return Err("pitch_damping_per_s must be a non-negative number");
        }
        if self.pitch_damping_per_s > MAX_PITCH_DAMPING_PER_S {
            return Err(
                "pitch_damping_per_s must be at most 10000 1/s (limits::MAX_PITCH_DAMPING_PER_S)",
            );
        }
        Ok(())
    }
}

/// Pitch-rate damping of the reconstructed H2Bird, 1/s.
pub const H2BIRD_PITCH_DAMPING_PER_S: f64 = 20.0;

/// Body-frame aerodynamic forces and moment at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AeroForces {
    /// Thrust along +x_b, N.
    pub thrust_n: f64,
    /// Lift along -z_b, N.
    pub lift_n: f64,
    /// Pitch moment about the centre of mass, nose-up positive, N m.
    pub moment_nm: f64,
}

/// The six states of equation 1.1.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SagittalState {
    /// Horizontal world position, m.
    pub x_m: f64,
    /// Vertical world position (up positive), m.
    pub z_m: f64,
    /// Body-x velocity, m/s.
    pub u_mps: f64,
    /// Body-z velocity (down positive), m/s.
    pub w_mps: f64,
    /// Pitch angle, nose-up positive, rad.
    pub theta_rad: f64,
    /// Pitch rate, rad/s.
    pub q_radps: f64,
}

impl SagittalState {
    /// The report's initial condition: at the origin, 0.85 m/s horizontal, 40 degrees
    /// pitch, no pitch rate.
    pub fn report_initial() -> Self {
        Self::from_world_velocity(0.0, 0.0, 0.85, 0.0, 40f64.to_radians(), 0.0)
    }

    /// Builds a state from a world-frame velocity (`vx` forward, `vz` up).
    pub fn from_world_velocity(
        x_m: f64,
        z_m: f64,
        vx_mps: f64,
        vz_mps: f64,
        theta_rad: f64,
        q_radps: f64,
    ) -> Self {
        let (s, c) = theta_rad.sin_cos();
        Self {
            x_m,
            z_m,
            u_mps: vx_mps * c + vz_mps * s,
            w_mps: vx_mps * s - vz_mps * c,
            theta_rad,
            q_radps,
        }
    }

    /// As the integrator's array `[x, z, u, w, theta, Q]`.
    #[inline]
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.x_m,
            self.z_m,
            self.u_mps,
            self.w_mps,
            self.theta_rad,
            self.q_radps,
        ]
    }

    /// From the integrator's array.
    #[inline]
    pub fn from_array(a: &[f64; 6]) -> Self {
        Self {
            x_m: a[0],
            z_m: a[1],
            u_mps: a[2],
            w_mps: a[3],
            theta_rad: a[4],
            q_radps: a[5],
        }
    }

    /// Airspeed |(u, w)|, m/s (still air).
    #[inline]
    pub fn airspeed_mps(&self) -> f64 {
        self.u_mps.hypot(self.w_mps)
    }

    /// Angle of attack atan2(w, u), rad.
    #[inline]
    pub fn aoa_rad(&self) -> f64 {
        self.w_mps.atan2(self.u_mps)
    }

    /// Flight-path angle theta - alpha, rad (climb positive).
    #[inline]
    pub fn flight_path_rad(&self) -> f64 {
        self.theta_rad - self.aoa_rad()
    }

    /// World-frame velocity `(x', z')`, m/s.
    #[inline]
    pub fn world_velocity_mps(&self) -> (f64, f64) {
        let (s, c) = self.theta_rad.sin_cos();
        (
            self.u_mps * c + self.w_mps * s,
            self.u_mps * s - self.w_mps * c,
        )
    }
}

/// Right-hand side of equation 1.1 with linear pitch damping, for state array `s`.
#[inline]
pub fn state_derivative(body: &BodyParams, s: &[f64; 6], f: &AeroForces) -> [f64; 6] {
    let (u, w, q) = (s[2], s[3], s[5]);
    let (sin_t, cos_t) = s[4].sin_cos();
    let inv_m = 1.0 / body.mass_kg;
    let g = body.gravity_mps2;
    [
        u * cos_t + w * sin_t,
        u * sin_t - w * cos_t,
        -w * q + f.thrust_n * inv_m - g * sin_t,
        u * q - f.lift_n * inv_m + g * cos_t,
        q,
        f.moment_nm / body.iyy_kgm2 - body.pitch_damping_per_s * q,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_world_velocity_round_trip() {
        let s = SagittalState::from_world_velocity(0.0, 0.0, 1.2, -0.3, 0.7, 0.0);
        let (vx, vz) = s.world_velocity_mps();
        assert!((vx - 1.2).abs() < 1e-12 && (vz + 0.3).abs() < 1e-12);
        // Level flight at 40 degrees pitch: the air meets the belly, alpha = theta.
        let r = SagittalState::report_initial();
        assert!((r.aoa_rad() - 40f64.to_radians()).abs() < 1e-12);
        assert!(r.flight_path_rad().abs() < 1e-12);
    }

    #[test]
    fn val_gravity_only_accelerates_down_in_the_world() {
        let body = BodyParams::h2bird();
        let s = SagittalState::from_world_velocity(0.0, 0.0, 0.0, 0.0, 0.6, 0.0).to_array();
        let d = state_derivative(&body, &s, &AeroForces::default());
        // Body accelerations rotated to the world: (du cos + dw sin, du sin - dw cos).
        let (st, ct) = 0.6f64.sin_cos();
        let ax = d[2] * ct + d[3] * st;
        let az = d[2] * st - d[3] * ct;
        assert!(ax.abs() < 1e-12);
        assert!((az + 9.81).abs() < 1e-12);
    }
}
