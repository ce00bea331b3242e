//! Wind: a steady vector, discrete 1-cosine gusts and Dryden turbulence.
//!
//! Every wind here is a world-frame velocity of the air (x forward, y left, z up, m/s).
//! The aerodynamics see the *relative* wind: the airspeed vector is the ground velocity
//! minus the wind, so airspeed and ground speed stay apart everywhere.
//!
//! # Gusts (MIL-F-8785C, 3.7.4)
//!
//! The discrete gust of MIL-F-8785C is `v = (v_m / 2) (1 - cos(pi x / d_m))` over the
//! gust's ramp length `d_m`. [`Gust`] is the full 1-cosine shape that rises over `d_m`
//! and falls back over another `d_m` (total length `2 d_m`), the form used for gust
//! response studies. It is penetrated at a reference airspeed (the trim speed), so it is
//! a function of time: duration `2 d_m / V`.
//!
//! # Dryden turbulence (MIL-F-8785C 3.7.2; MIL-HDBK-1797 appendix, low altitude)
//!
//! Three independent stationary Gaussian processes, shaped from unit white noise by
//!
//! ```text
//! H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)
//! H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2
//! H_w(s) = sigma_w sqrt(L_w / (pi V)) (1 + sqrt(3) (L_w / V) s) / (1 + (L_w / V) s)^2
//! ```
//!
//! with, below 1000 ft (altitude `h` in feet, as in the standard),
//! `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`,
//! `sigma_w = 0.1 W_20`, `sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4`, and
//! `W_20` the wind speed at 20 ft: 15 kt (light), 30 kt (moderate), 45 kt (severe).
//! The standard defines the low-altitude model from 10 ft up; below that the scale
//! lengths and intensities of 10 ft are used (a flapping MAV flies at 1 to 3 m).
//! `u` is along the mean flight direction (horizontal), `v` horizontal to its left,
//! `w` vertical (up here, so that all three are world-frame components after the
//! rotation by the flight direction).
//!
//! **Frozen turbulence and a slow vehicle.** The transfer functions turn the spatial
//! spectrum into a time spectrum through Taylor's hypothesis: the vehicle flies through a
//! frozen field at speed `V`, fast against the gusts. A 1.3 m/s vehicle in a light
//! turbulence of `sigma` around 1 m/s is not fast against them: the eddies move past it
//! at a speed of the same order as its own. So the time scale uses the speed at which the
//! field passes the vehicle, `V_eff = sqrt(V^2 + sigma_u^2 + sigma_v^2 + sigma_w^2)`
//! (the airspeed plus the eddies' own velocity, in quadrature), which reduces to `V` when
//! `V >> sigma` and stays finite at hover. The intensities are kept; only the
//! correlation times `L / V_eff` change. This is an engineering choice, stated as such:
//! the standard gives no model for a vehicle slower than its gusts.
//!
//! **Discretisation.** Each filter is written in state space and discretised exactly for
//! white noise held over a step (Van Loan's method for the noise covariance), so the
//! sampled process has exactly the continuous one's variance and correlation at the
//! sample times, whatever the step. The series is generated once for the whole flight
//! from one seeded generator and linearly interpolated between samples, so the wind is a
//! deterministic function of time that an RK4 stage can evaluate anywhere.

use nalgebra::{Matrix2, Matrix4, Vector2};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// Metres per foot (the standard's formulas are in feet).
const M_PER_FT: f64 = 0.3048;
/// Metres per second per knot.
const MPS_PER_KT: f64 = 0.514_444;
/// Lowest altitude of the standard's low-altitude model, ft.
const MIN_ALTITUDE_FT: f64 = 10.0;

/// Invalid wind parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindError {
    /// A parameter is out of range.
    #[error("invalid wind parameter `{name}` = {value}: {expected}")]
    InvalidParameter {
        /// Parameter name as on the command line or in a file.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
}

fn check(
    ok: bool,
    name: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<(), WindError> {
    if ok {
        Ok(())
    } else {
        Err(WindError::InvalidParameter {
            name,
            value,
            expected,
        })
    }
}

/// A discrete 1-cosine gust (MIL-F-8785C shape), in world axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gust {
    /// Time at which the vehicle enters the gust, s.
    pub start_s: f64,
    /// Ramp length `d_m`: the gust rises to its peak over `d_m` and falls back over
    /// another `d_m`, m.
    pub ramp_length_m: f64,
    /// Peak gust velocity `v_m` (world x, y, z; z up), m/s.
    pub amplitude_mps: [f64; 3],
    /// Speed at which the vehicle penetrates the gust (its trim airspeed), m/s.
    pub penetration_speed_mps: f64,
}

impl Gust {
    /// Checks every field is finite and the lengths and speeds positive.
    pub fn validate(&self) -> Result<(), WindError> {
        check(
            self.start_s.is_finite() && self.start_s >= 0.0,
            "gust start_s",
            self.start_s,
            "a non-negative time in s",
        )?;
        check(
            self.ramp_length_m.is_finite() && self.ramp_length_m > 0.0,
            "gust ramp_length_m",
            self.ramp_length_m,
            "a positive length in m",
        )?;
        check(
            self.penetration_speed_mps.is_finite() && self.penetration_speed_mps > 0.0,
            "gust penetration_speed_mps",
            self.penetration_speed_mps,
            "a positive speed in m/s",
        )?;
        for a in self.amplitude_mps {
            check(
                a.is_finite() && a.abs() <= MAX_WIND_MPS,
                "gust amplitude_mps",
                a,
                "a finite speed within +-50 m/s",
            )?;
        }
        Ok(())
    }

    /// Duration of the whole gust, s.
    pub fn duration_s(&self) -> f64 {
        2.0 * self.ramp_length_m / self.penetration_speed_mps
    }

    /// Gust velocity at time `t_s`, m/s (world).
    pub fn velocity_mps(&self, t_s: f64) -> [f64; 3] {
        let tau = t_s - self.start_s;
        let d = self.duration_s();
        if !(0.0..=d).contains(&tau) {
            return [0.0; 3];
        }
        let shape = 0.5 * (1.0 - (std::f64::consts::TAU * tau / d).cos());
        self.amplitude_mps.map(|a| a * shape)
    }
}

/// Largest steady, gust or turbulence speed accepted, m/s (a wind of this order would
/// blow a 13.6 g vehicle anywhere; larger values are surely a unit mistake).
pub const MAX_WIND_MPS: f64 = 50.0;

/// MIL-F-8785C turbulence severities (probability of exceedance 1e-2, 1e-3, 1e-5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// W_20 = 15 kt.
    Light,
    /// W_20 = 30 kt.
    Moderate,
    /// W_20 = 45 kt.
    Severe,
}

impl Severity {
    /// Wind speed at 20 ft, m/s.
    pub fn w20_mps(self) -> f64 {
        MPS_PER_KT
            * match self {
                Severity::Light => 15.0,
                Severity::Moderate => 30.0,
                Severity::Severe => 45.0,
            }
    }
}

/// Intensities and scale lengths of the low-altitude Dryden model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrydenParams {
    /// Standard deviations (u along the flight, v to its left, w up), m/s.
    pub sigma_mps: [f64; 3],
    /// Scale lengths L_u, L_v, L_w, m.
    pub scale_length_m: [f64; 3],
}

impl DrydenParams {
    /// The MIL-F-8785C / MIL-HDBK-1797 low-altitude values at altitude `altitude_m`
    /// (clamped below at the standard's 10 ft) for a severity.
    pub fn low_altitude(severity: Severity, altitude_m: f64) -> Result<Self, WindError> {
        check(
            altitude_m.is_finite() && altitude_m <= 1000.0 * M_PER_FT,
            "turbulence altitude_m",
            altitude_m,
            "a finite altitude below 1000 ft (304.8 m), the low-altitude model's range",
        )?;
        let h_ft = (altitude_m / M_PER_FT).max(MIN_ALTITUDE_FT);
        let d = 0.177 + 0.000823 * h_ft;
        let l_uv = h_ft / d.powf(1.2) * M_PER_FT;
        let l_w = h_ft * M_PER_FT;
        let sigma_w = 0.1 * severity.w20_mps();
        let sigma_uv = sigma_w / d.powf(0.4);
        Ok(Self {
            sigma_mps: [sigma_uv, sigma_uv, sigma_w],
            scale_length_m: [l_uv, l_uv, l_w],
        })
    }

    /// Checks intensities and lengths.
    pub fn validate(&self) -> Result<(), WindError> {
        for s in self.sigma_mps {
            check(
                s.is_finite() && (0.0..=MAX_WIND_MPS).contains(&s),
                "turbulence sigma_mps",
                s,
                "a non-negative intensity up to 50 m/s",
            )?;
        }
        for l in self.scale_length_m {
            check(
                l.is_finite() && l > 0.0 && l <= 1e4,
                "turbulence scale_length_m",
                l,
                "a positive length up to 10 km",
            )?;
        }
        Ok(())
    }

    /// The speed at which the frozen field passes a vehicle of airspeed `v_mps`, m/s
    /// (see the module documentation).
    pub fn effective_speed_mps(&self, v_mps: f64) -> f64 {
        let s2: f64 = self.sigma_mps.iter().map(|s| s * s).sum();
        (v_mps * v_mps + s2).sqrt()
    }
}

/// One Dryden filter in state space, `x' = A x + B n`, `y = C x`, discretised exactly.
#[derive(Debug, Clone, Copy)]
struct DiscreteFilter {
    /// State transition over one step.
    phi: Matrix2<f64>,
    /// Lower Cholesky factor of the discrete noise covariance.
    noise_chol: Matrix2<f64>,
    /// Output row.
    c: Vector2<f64>,
    /// Stationary state covariance's Cholesky factor (start in steady state).
    stationary_chol: Matrix2<f64>,
}

impl DiscreteFilter {
    /// The first-order (u) or second-order (v, w) Dryden filter for an output of
    /// standard deviation `sigma`, correlation time `length_m / speed_mps`, step `dt_s`.
    fn new(first_order: bool, sigma: f64, length_m: f64, speed_mps: f64, dt_s: f64) -> Self {
        let tau = length_m / speed_mps;
        // Driven by unit white noise (E[n(t) n(t')] = delta(t - t')), scaled so that the
        // output variance is sigma^2, which is what the standard's sigma means.
        let (a, b, c) = if first_order {
            // y' = -y / tau + sigma sqrt(2 / tau) n: Var y = b^2 tau / 2 = sigma^2. The
            // second state is unused (no noise, zero output weight).
            (
                Matrix2::new(-1.0 / tau, 0.0, 0.0, -1.0 / tau),
                Vector2::new(sigma * (2.0 / tau).sqrt(), 0.0),
                Vector2::new(1.0, 0.0),
            )
        } else {
            // H = k (1 + sqrt3 tau s) / (1 + tau s)^2 has Var = k^2 / tau under unit
            // white noise, so k = sigma sqrt(tau). Controllable form with p = 1 / tau:
            // x1' = x2, x2' = -p^2 x1 - 2 p x2 + n, y = k p^2 (x1 + sqrt3 tau x2).
            let p = 1.0 / tau;
            let k = sigma * tau.sqrt();
            (
                Matrix2::new(0.0, 1.0, -p * p, -2.0 * p),
                Vector2::new(0.0, 1.0),
                Vector2::new(k * p * p, k * p * p * 3f64.sqrt() * tau),
            )
        };
        // Van Loan: exp([[-A, B B^T], [0, A^T]] dt) = [[., F12], [0, F22]];
        // Phi = F22^T, Q = Phi F12.
        let bbt = b * b.transpose();
        let mut m = Matrix4::zeros();
        m.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-a * dt_s));
        m.fixed_view_mut::<2, 2>(0, 2).copy_from(&(bbt * dt_s));
        m.fixed_view_mut::<2, 2>(2, 2)
            .copy_from(&(a.transpose() * dt_s));
        let e = m.exp();
        let phi: Matrix2<f64> = e.fixed_view::<2, 2>(2, 2).transpose();
        let f12: Matrix2<f64> = e.fixed_view::<2, 2>(0, 2).into();
        let q = phi * f12;
        let q = 0.5 * (q + q.transpose());
        // Stationary covariance P solves A P + P A^T + B B^T = 0 (2x2 Lyapunov, by
        // Kronecker form).
        let stationary = lyapunov2(&a, &bbt);
        Self {
            phi,
            noise_chol: chol2(&q),
            c,
            stationary_chol: chol2(&stationary),
        }
    }
}

/// Cholesky factor of a symmetric positive semi-definite 2x2 matrix (zero where it is
/// singular, e.g. the unused second state of the first-order filter).
fn chol2(p: &Matrix2<f64>) -> Matrix2<f64> {
    let l11 = p[(0, 0)].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { p[(1, 0)] / l11 } else { 0.0 };
    let l22 = (p[(1, 1)] - l21 * l21).max(0.0).sqrt();
    Matrix2::new(l11, 0.0, l21, l22)
}

/// Solves `A P + P A^T + Q = 0` for a stable 2x2 `A`.
fn lyapunov2(a: &Matrix2<f64>, q: &Matrix2<f64>) -> Matrix2<f64> {
    let i = Matrix2::<f64>::identity();
    let k = a.kronecker(&i) + i.kronecker(a);
    let vec_q = nalgebra::Vector4::new(q[(0, 0)], q[(1, 0)], q[(0, 1)], q[(1, 1)]);
    let p = k
        .lu()
        .solve(&(-vec_q))
        .unwrap_or_else(nalgebra::Vector4::zeros);
    Matrix2::new(p[0], p[2], p[1], p[3])
}

/// A sampled Dryden turbulence series in world axes, interpolated in time.
#[derive(Debug, Clone, PartialEq)]
pub struct TurbulenceSeries {
    /// Sample spacing, s.
    pub dt_s: f64,
    /// World-frame samples `[x, y, z]`, m/s, at `k dt_s`.
    pub samples_mps: Vec<[f64; 3]>,
}

impl TurbulenceSeries {
    /// Generates `duration_s` of turbulence at spacing `dt_s` from `seed`, for a vehicle
    /// flying at `airspeed_mps` towards `course_rad` (world heading of the mean flight
    /// direction, from +x towards +y). Starts in the stationary distribution.
    ///
    /// The number of samples is `duration_s / dt_s + 2`: callers bound it first.
    pub fn generate(
        params: &DrydenParams,
        airspeed_mps: f64,
        course_rad: f64,
        duration_s: f64,
        dt_s: f64,
        seed: u64,
    ) -> Result<Self, WindError> {
        params.validate()?;
        check(
            airspeed_mps.is_finite() && airspeed_mps >= 0.0,
            "turbulence airspeed_mps",
            airspeed_mps,
            "a non-negative speed in m/s",
        )?;
        check(
            course_rad.is_finite(),
            "turbulence course",
            course_rad,
            "a finite angle",
        )?;
        check(
            dt_s.is_finite() && dt_s > 0.0,
            "turbulence dt_s",
            dt_s,
            "a positive step in s",
        )?;
        check(
            duration_s.is_finite() && duration_s >= 0.0,
            "turbulence duration_s",
            duration_s,
            "a non-negative duration in s",
        )?;
        let v = params.effective_speed_mps(airspeed_mps);
        let n = (duration_s / dt_s).ceil() as usize + 2;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut normal = || -> f64 { crate::random::gaussian(&mut rng) };
        let filters: Vec<DiscreteFilter> = (0..3)
            .map(|i| {
                DiscreteFilter::new(
                    i == 0,
                    params.sigma_mps[i],
                    params.scale_length_m[i],
                    v.max(f64::MIN_POSITIVE),
                    dt_s,
                )
            })
            .collect();
        let mut states: Vec<Vector2<f64>> = filters
            .iter()
            .map(|f| f.stationary_chol * Vector2::new(normal(), normal()))
            .collect();
        let (s, c) = course_rad.sin_cos();
        let mut samples = Vec::with_capacity(n);
        for _ in 0..n {
            let y: Vec<f64> = filters
                .iter()
                .zip(&states)
                .map(|(f, x)| f.c.dot(x))
                .collect();
            // u along the course, v to its left, w up.
            samples.push([y[0] * c - y[1] * s, y[0] * s + y[1] * c, y[2]]);
            for (f, x) in filters.iter().zip(states.iter_mut()) {
                let w = Vector2::new(normal(), normal());
                *x = f.phi * *x + f.noise_chol * w;
            }
        }
        Ok(Self {
            dt_s,
            samples_mps: samples,
        })
    }

    /// Turbulence at time `t_s`, linearly interpolated, m/s (world); the last sample
    /// is held past the end.
    pub fn velocity_mps(&self, t_s: f64) -> [f64; 3] {
        let n = self.samples_mps.len();
        if n == 0 {
            return [0.0; 3];
        }
        let x = (t_s / self.dt_s).max(0.0);
        let i = x as usize;
        if i + 1 >= n {
            return self.samples_mps[n - 1];
        }
        let f = x - i as f64;
        let (a, b) = (self.samples_mps[i], self.samples_mps[i + 1]);
        [0, 1, 2].map(|k| a[k] + f * (b[k] - a[k]))
    }
}

/// The air's velocity over a flight: steady wind, gusts and turbulence, summed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WindField {
    /// Steady wind, m/s (world). Default zero.
    pub steady_mps: [f64; 3],
    /// Discrete gusts. Default none.
    pub gusts: Vec<Gust>,
    /// Turbulence series. Default none.
    pub turbulence: Option<TurbulenceSeries>,
}

impl WindField {
    /// Still air.
    pub fn calm() -> Self {
        Self::default()
    }

    /// True when there is no wind at all (lets the simulators skip the wind terms and
    /// stay bit-identical to the still-air model).
    pub fn is_calm(&self) -> bool {
        self.steady_mps == [0.0; 3] && self.gusts.is_empty() && self.turbulence.is_none()
    }

    /// Checks the steady wind and every gust.
    pub fn validate(&self) -> Result<(), WindError> {
        for w in self.steady_mps {
            check(
                w.is_finite() && w.abs() <= MAX_WIND_MPS,
                "steady wind_mps",
                w,
                "a finite speed within +-50 m/s",
            )?;
        }
        self.gusts.iter().try_for_each(Gust::validate)
    }

    /// The air's velocity at time `t_s`, m/s (world).
    pub fn velocity_mps(&self, t_s: f64) -> [f64; 3] {
        let mut v = self.steady_mps;
        for g in &self.gusts {
            let gv = g.velocity_mps(t_s);
            for k in 0..3 {
                v[k] += gv[k];
            }
        }
        if let Some(t) = &self.turbulence {
            let tv = t.velocity_mps(t_s);
            for k in 0..3 {
                v[k] += tv[k];
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_gust_is_one_minus_cosine_with_peak_at_the_ramp_length() {
        let g = Gust {
            start_s: 1.0,
            ramp_length_m: 0.65,
            amplitude_mps: [0.0, 0.5, -0.2],
            penetration_speed_mps: 1.3,
        };
        assert!((g.duration_s() - 1.0).abs() < 1e-12);
        assert_eq!(g.velocity_mps(0.99), [0.0; 3]);
        assert_eq!(g.velocity_mps(2.01), [0.0; 3]);
        let peak = g.velocity_mps(1.5);
        assert!((peak[1] - 0.5).abs() < 1e-12 && (peak[2] + 0.2).abs() < 1e-12);
        // Quarter way: (1 - cos(pi/2)) / 2 = 0.5 of the peak.
        assert!((g.velocity_mps(1.25)[1] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn val_low_altitude_parameters_follow_the_standard() {
        // At 10 ft and above: L_w = h, sigma_w = 0.1 W20.
        let p = DrydenParams::low_altitude(Severity::Light, 100.0 * M_PER_FT).unwrap();
        assert!((p.scale_length_m[2] - 100.0 * M_PER_FT).abs() < 1e-9);
        assert!((p.sigma_mps[2] - 0.1 * 15.0 * MPS_PER_KT).abs() < 1e-12);
        let d: f64 = 0.177 + 0.000823 * 100.0;
        assert!((p.scale_length_m[0] - 100.0 / d.powf(1.2) * M_PER_FT).abs() < 1e-9);
        assert!((p.sigma_mps[0] - p.sigma_mps[2] / d.powf(0.4)).abs() < 1e-12);
        // Below 10 ft the 10 ft values hold.
        let lo = DrydenParams::low_altitude(Severity::Severe, 0.5).unwrap();
        let ten = DrydenParams::low_altitude(Severity::Severe, 10.0 * M_PER_FT).unwrap();
        assert_eq!(lo, ten);
        assert!(DrydenParams::low_altitude(Severity::Light, f64::NAN).is_err());
        assert!(DrydenParams::low_altitude(Severity::Light, 1e6).is_err());
    }

    /// Sample variance and lag-k autocorrelation of one component.
    fn stats(s: &TurbulenceSeries, k: usize, lag: usize) -> (f64, f64) {
        let x: Vec<f64> = s.samples_mps.iter().map(|v| v[k]).collect();
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let var = x.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n;
        let cov = x
            .iter()
            .zip(&x[lag..])
            .map(|(a, b)| (a - mean) * (b - mean))
            .sum::<f64>()
            / (n - lag as f64);
        (var, cov / var)
    }

    #[test]
    fn val_dryden_series_has_the_standard_variance_and_correlation() {
        let p = DrydenParams {
            sigma_mps: [0.4, 0.3, 0.2],
            scale_length_m: [2.0, 2.0, 1.0],
        };
        let v = 1.3;
        let dt = 0.01;
        // Course 0: u along world x, v along world y, w along z.
        let s = TurbulenceSeries::generate(&p, v, 0.0, 4000.0, dt, 7).unwrap();
        let ve = p.effective_speed_mps(v);
        for k in 0..3 {
            let (var, _) = stats(&s, k, 1);
            let rel = (var.sqrt() - p.sigma_mps[k]).abs() / p.sigma_mps[k];
            assert!(
                rel < 0.05,
                "component {k}: sigma {} vs {}",
                var.sqrt(),
                p.sigma_mps[k]
            );
        }
        // u is first order: correlation exp(-V tau / L) at lag tau.
        let lag = 50;
        let (_, rho) = stats(&s, 0, lag);
        let expect = (-ve * lag as f64 * dt / p.scale_length_m[0]).exp();
        assert!((rho - expect).abs() < 0.05, "rho_u {rho} vs {expect}");
        // w: the Dryden lateral correlation (1 - x/2) e^-x with x = V tau / L.
        let x = ve * lag as f64 * dt / p.scale_length_m[2];
        let (_, rho_w) = stats(&s, 2, lag);
        let expect_w = (1.0 - 0.5 * x) * (-x).exp();
        assert!(
            (rho_w - expect_w).abs() < 0.05,
            "rho_w {rho_w} vs {expect_w}"
        );
    }

    #[test]
    fn val_series_is_seeded_and_independent_of_nothing_else() {
        let p = DrydenParams::low_altitude(Severity::Moderate, 2.0).unwrap();
        let a = TurbulenceSeries::generate(&p, 1.3, 0.3, 5.0, 0.001, 42).unwrap();
        let b = TurbulenceSeries::generate(&p, 1.3, 0.3, 5.0, 0.001, 42).unwrap();
        let c = TurbulenceSeries::generate(&p, 1.3, 0.3, 5.0, 0.001, 43).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn val_course_rotates_u_into_the_world() {
        let p = DrydenParams {
            sigma_mps: [0.5, 0.0, 0.0],
            scale_length_m: [2.0, 2.0, 2.0],
        };
        let s =
            TurbulenceSeries::generate(&p, 1.0, std::f64::consts::FRAC_PI_2, 2.0, 0.01, 1).unwrap();
        // Course +90 degrees: u lies along world +y; x stays zero.
        for v in &s.samples_mps {
            assert!(v[0].abs() < 1e-12 && v[2] == 0.0);
        }
        assert!(s.samples_mps.iter().any(|v| v[1].abs() > 0.01));
    }

    #[test]
    fn regress_bad_parameters_are_refused() {
        let g = Gust {
            start_s: 0.0,
            ramp_length_m: f64::INFINITY,
            amplitude_mps: [0.0; 3],
            penetration_speed_mps: 1.0,
        };
        assert!(g.validate().is_err());
        let w = WindField {
            steady_mps: [f64::NAN, 0.0, 0.0],
            ..WindField::default()
        };
        assert!(w.validate().is_err());
        let p = DrydenParams {
            sigma_mps: [0.1, -1.0, 0.1],
            scale_length_m: [1.0; 3],
        };
        assert!(TurbulenceSeries::generate(&p, 1.0, 0.0, 1.0, 0.01, 0).is_err());
        assert!(WindField::calm().is_calm());
    }
}
